"""Benchmark of the Foxglove live view: the daemon's CPU at the demo's load with 0, 1 and 5 viewers.

Run: ``.venv/bin/python benchmarks/bench_foxglove.py [--runs 3] [--phase 8]`` (about 40 s a run).

Each run: the demo's simulated devices (:func:`gateway.sim.scenario.demo_scenario`: gyro 10 Hz,
GPS 5 Hz, MRU 10 Hz on ptys, byte-paced) and ``gateway run`` (a real process) on them, recording,
with one ``foxglove`` output on loopback. After a warm-up, three phases of ``--phase`` seconds
each: no viewer, one viewer, five viewers; each viewer (a ``websockets`` client in this process,
on a thread of its own) subscribes to every channel as it is advertised and reads everything. The
daemon's CPU is ``utime + stime`` of all its threads (the SDK's included) over each phase, in % of
one core. Printed: each run's figures, the median over the runs, and the messages a viewer got per
second. The estimators' updates (every few seconds) fall in every phase alike.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import json
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _proc import cpu_s, free_port

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import websockets  # noqa: E402
from websockets.typing import Subprotocol  # noqa: E402

from gateway.sim.runner import SimRunner, gateway_config_text  # noqa: E402
from gateway.sim.scenario import demo_scenario  # noqa: E402


class Viewers:
    """Viewers on an event loop of their own thread; each reads all and counts messages."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.counts: list[int] = []
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.tasks: list[concurrent.futures.Future[None]] = []

    async def _one(self, i: int) -> None:
        async with websockets.connect(self.url, subprotocols=[Subprotocol("foxglove.sdk.v1")],
                                      max_size=None) as ws:
            subscribed: set[int] = set()
            async for raw in ws:
                if isinstance(raw, str):
                    msg = json.loads(raw)
                    if msg.get("op") == "advertise":
                        new = [c["id"] for c in msg["channels"] if c["id"] not in subscribed]
                        subscribed.update(new)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c, "channelId": c} for c in new]}))
                else:
                    self.counts[i] += 1

    def add(self, n: int) -> None:
        for _ in range(n):
            self.counts.append(0)
            self.tasks.append(asyncio.run_coroutine_threadsafe(
                self._one(len(self.counts) - 1), self.loop))

    def close(self) -> None:
        for t in self.tasks:
            t.cancel()
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)


def one_run(phase_s: float, warmup_s: float) -> tuple[list[float], float]:
    """CPU % of one core with 0, 1, 5 viewers; and messages a second one viewer got."""
    with tempfile.TemporaryDirectory(prefix="bench-foxglove-") as tmp:
        work = Path(tmp)
        sc = demo_scenario()
        runner = SimRunner(sc, work / "dev")
        port = free_port()
        cfg = work / "gateway.toml"
        cfg.write_text(gateway_config_text(sc, work / "dev", str(work / "rec"))
                       + f'\n[[outputs]]\nkind = "foxglove"\nport = {port}\n')
        log = work / "gateway.log"
        runner.start()
        viewers: Viewers | None = None
        try:
            with log.open("w") as logf:
                proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "run", "-c",
                                         str(cfg)], stdout=logf, stderr=subprocess.STDOUT)
            t_end = time.monotonic() + 30
            while not re.search(r"foxglove: serving on", log.read_text()):
                if time.monotonic() > t_end or proc.poll() is not None:
                    raise RuntimeError(log.read_text())
                time.sleep(0.1)
            time.sleep(warmup_s)
            viewers = Viewers(f"ws://127.0.0.1:{port}")
            cpu = []
            rate = 0.0
            for add in (0, 1, 4):
                viewers.add(add)
                time.sleep(1.0 if add else 0.0)  # connected and subscribed
                n0 = list(viewers.counts)
                c0, t0 = cpu_s(proc.pid), time.monotonic()
                time.sleep(phase_s)
                dt = time.monotonic() - t0
                cpu.append(100.0 * (cpu_s(proc.pid) - c0) / dt)
                if add == 1:
                    rate = (viewers.counts[0] - n0[0]) / dt
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
        finally:
            if viewers is not None:
                viewers.close()
            runner.stop()
    return cpu, rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--phase", type=float, default=8.0, help="seconds per phase")
    ap.add_argument("--warmup", type=float, default=4.0)
    args = ap.parse_args()
    runs = []
    for i in range(args.runs):
        cpu, rate = one_run(args.phase, args.warmup)
        runs.append((cpu, rate))
        print(f"run {i + 1}: daemon CPU 0 viewers {cpu[0]:5.1f} %, 1 viewer {cpu[1]:5.1f} %, "
              f"5 viewers {cpu[2]:5.1f} % of a core; a viewer got {rate:.0f} messages/s",
              flush=True)
    med = [statistics.median(r[0][k] for r in runs) for k in range(3)]
    print(f"median of {args.runs}: 0 viewers {med[0]:.1f} %, 1 viewer {med[1]:.1f} %, "
          f"5 viewers {med[2]:.1f} % of a core "
          f"(+{med[1] - med[0]:.1f} and +{med[2] - med[0]:.1f} points); "
          f"{statistics.median(r[1] for r in runs):.0f} messages/s a viewer")


if __name__ == "__main__":
    main()
