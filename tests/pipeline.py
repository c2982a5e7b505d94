"""What the pipeline tests share: ``gateway run`` on the simulator's devices for a while; a
recording's samples as the processors get them, and the three ways of feeding them that must
give the same records to the bit: one sample at a time (replay), the daemon's way (random
batches, the estimator updates taken as jobs) and another arrival order of the same frames
(each sensor delayed at random, its own order kept)."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from gateway.config import GatewayConfig
from gateway.processing import SyncProcessor
from gateway.processor import Processor
from gateway.recording import iter_messages
from gateway.replay import Replayer
from gateway.samples import Record, Sample
from gateway.sim.runner import SimRunner


def run_gateway(runner: SimRunner, cfg: Path, seconds: float, rec_dir: Path,
                log: Path) -> list[Path]:
    """``gateway run -c cfg`` (a real process) while ``runner``'s devices send, stopped by
    SIGTERM after ``seconds`` (it must exit 0 within 30 s); the recordings it left in
    ``rec_dir``, oldest first. The runner is started here and always stopped."""
    runner.start()
    try:
        with log.open("w") as logf:
            proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "run", "-c", str(cfg)],
                                    stdout=logf, stderr=subprocess.STDOUT)
        time.sleep(seconds)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0, log.read_text()
    finally:
        runner.stop()
    return sorted(rec_dir.glob("*.mcap"))


class _Collect(Processor):
    def __init__(self) -> None:
        self.samples: list[Sample] = []

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        self.samples += samples
        return []


def recorded_samples(cfg: GatewayConfig, recording: Path,
                     until_ns: int | None = None) -> list[Sample]:
    """The samples replay hands the processors for ``recording`` (its raw topics up to log time
    ``until_ns``), in replay's order."""
    col = _Collect()
    rp = Replayer(cfg, lambda b: None, processors=[col])
    for m in iter_messages(recording, [f"/raw/{s.name}" for s in cfg.sensors]):
        if until_ns is not None and m.log_time_ns > until_ns:
            break
        rp.feed(m)
    return col.samples


def one_at_a_time(cfg: GatewayConfig, samples: Sequence[Sample]) -> list[Record]:
    """Replay's way: each sample alone, the updates inline."""
    proc = SyncProcessor(cfg)
    return [r for s in samples for r in proc.process([s])] + proc.finish()


def daemon_batches(cfg: GatewayConfig, samples: Sequence[Sample], seed: int,
                   most: int) -> list[Record]:
    """The daemon's way: batches of 1..``most`` samples, the due updates taken as a job after
    each batch and run at once."""
    proc = SyncProcessor(cfg)
    proc.defer_heavy = True
    got: list[Record] = []
    rng, i = random.Random(seed), 0
    while i < len(samples):
        n = rng.randint(1, most)
        got += proc.process(samples[i:i + n])
        job = proc.take_heavy()
        if job is not None:
            got += job()
        i += n
    return got + proc.finish()


def arrival_order(samples: Sequence[Sample], seed: int,
                  max_delay_ns: int = 500_000_000) -> list[Sample]:
    """The same samples as frames arriving on several ports might: each delayed at random by
    up to ``max_delay_ns``, each sensor's own order kept."""
    rng = random.Random(seed)
    arrival: dict[str, int] = {}
    keyed = []
    for n, s in enumerate(samples):
        a = max(arrival.get(s.sensor, 0), s.t_valid_ns + rng.randrange(max_delay_ns))
        arrival[s.sensor] = a
        keyed.append((a, n, s))
    return [s for _, _, s in sorted(keyed, key=lambda x: x[:2])]


def in_chunks(cfg: GatewayConfig, samples: Sequence[Sample], size: int) -> list[Record]:
    """``samples`` in consecutive batches of ``size``, the updates inline."""
    proc = SyncProcessor(cfg)
    got: list[Record] = []
    for i in range(0, len(samples), size):
        got += proc.process(samples[i:i + size])
    return got + proc.finish()


def messages(recs: Sequence[Record], topic: str) -> list[tuple[int, dict[str, object]]]:
    """(log time, message) of the records on ``topic``."""
    return [(r.log_time_ns, dict(r.message)) for r in recs if r.topic == topic]
