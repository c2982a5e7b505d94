"""``gateway demo``: the embedded default — the simulated vessel, the real daemon, a live view.

Live (the default): the simulator's devices (:func:`gateway.sim.scenario.demo_scenario`, the ~30 m
research vessel in a swell and a wind sea) run on virtual serial ports in a private directory,
byte-paced at their baud rates; the daemon is configured on those links exactly as it would be on
``/dev/serial/by-id/...``, reads them through the same transports and drivers, records under
``recordings/`` (with the simulator's ``/truth/...`` topics in the same file) and shows, once a
second, each sensor's rate and errors, the synchronisation figures and the estimators' progress
beside the truth.

Fast (``--fast``): the same scenario simulated offline for ``--sim-duration`` seconds (half an hour
by default) into an MCAP file as the gateway would have recorded it, then replayed through the
drivers, synchronisation and estimators at full speed: converged estimates within a minute.
"""

from __future__ import annotations

import asyncio
import logging
import math
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from gateway.config import parse_config
from gateway.daemon import Gateway, install_signal_handlers
from gateway.samples import Record

WATCHED = ("/truth/", "/waves/", "/nav/")


def _num(m: Mapping[str, Any] | None, key: str, fmt: str, unit: str = "") -> str:
    v = None if m is None else m.get(key)
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return format(v, fmt) + unit
    return "-"


def _dominant(gv: Mapping[str, Any] | None) -> Mapping[str, Any] | None:
    """The largest wave component of a ``/waves/gps_velocity`` message (they come sorted)."""
    comps = None if gv is None else gv.get("components")
    return comps[0] if isinstance(comps, list) and comps and isinstance(comps[0], dict) else None


def _dir_from(c: Mapping[str, Any] | None) -> str:
    """A component's direction; ``?`` when the 180-degree ambiguity was not resolved."""
    return _num(c, "dir_from_deg", ".0f", "°") + ("?" if c and c.get("direction_ambiguous")
                                                   else "")


def _end(m: Mapping[str, Any]) -> int:
    v = m.get("window_end_ns")
    return v if isinstance(v, int) else 0


def _age(now_ns: int, m: Mapping[str, Any]) -> str:
    end = _end(m)
    return "-" if not end else f"{(now_ns - end) / 60e9:.0f} min"


class Latest:
    """The newest message of each watched topic (truth, estimates, synchronisation)."""

    def __init__(self) -> None:
        self.msgs: dict[str, Mapping[str, Any]] = {}
        self.counts: dict[str, int] = {}

    def offer(self, batch: Sequence[Record]) -> bool:
        for r in batch:
            if r.topic.startswith(WATCHED):
                self.msgs[r.topic] = r.message
                self.counts[r.topic] = self.counts.get(r.topic, 0) + 1
        return True

    def lines(self) -> list[str]:
        g = self.msgs.get
        sea, ves, delay = g("/truth/sea"), g("/truth/vessel"), g("/truth/delay")
        out = []
        if sea is not None or ves is not None:
            beta = ves.get("rel_dir_deg") if ves else None
            b0 = beta[0] if isinstance(beta, list) and beta else None
            out.append(f"truth:      Hs {_num(sea, 'hs_m', '.2f', ' m')}  heading "
                       f"{_num(ves, 'heading_deg', '.1f', '°')}  beta(swell) "
                       f"{'-' if b0 is None else format(b0, '.0f') + '°'}  current "
                       f"{_num(ves, 'current_speed_m_s', '.2f', ' m/s')} to "
                       f"{_num(ves, 'current_dir_to_deg', '.0f', '°')}  gyro delay "
                       f"{_num(delay, 'gps_compass_delay_s', '.3f', ' s')}")
        nav, dly = g("/nav/body_velocity"), g("/nav/gps_compass_delay")
        if nav is not None or dly is not None:
            out.append(f"sync:       u {_num(nav, 'u_m_s', '.3f')}  v {_num(nav, 'v_m_s', '.3f')}"
                       f" m/s (±{_num(nav, 'sigma_u_m_s', '.3f')})  delay "
                       f"{_num(dly, 'delay_s', '.3f', ' s')}"
                       f" {'' if dly is None else dly.get('status', '')}")
        mr, gv = g("/waves/motion_rao"), g("/waves/gps_velocity")
        if mr is not None:
            out.append(f"motion RAO: Hs {_num(mr, 'hs_m', '.2f', ' m')}  Tp "
                       f"{_num(mr, 'tp_s', '.1f', ' s')}  from "
                       f"{_num(mr, 'dir_from_deg', '.0f', '°')}  beta "
                       f"{_num(mr, 'rel_dir_deg', '.0f', '°')}  "
                       f"{'steady' if mr.get('steady') else 'settling'}")
        dom = _dominant(gv)
        if gv is not None:
            out.append(f"GPS vel.:   Hs {_num(gv, 'hs_m', '.2f', ' m')}  T "
                       f"{_num(dom, 'period_s', '.1f', ' s')}  from {_dir_from(dom)}  current "
                       f"{_num(gv, 'current_speed_m_s', '.2f', ' m/s')} to "
                       f"{_num(gv, 'current_dir_to_deg', '.0f', '°')}")
        if mr is not None and gv is not None:
            # the two papers' answers to the same question, with the age of each: the motion
            # estimator only runs while the ship keeps station, so its newest may be older
            now = max(_end(mr), _end(gv))
            out.append(f"side by side (motion RAO | GPS vel.{' | truth' if sea else ''}): Hs "
                       f"{_num(mr, 'hs_m', '.2f')} | {_num(gv, 'hs_m', '.2f')}"
                       f"{' | ' + _num(sea, 'hs_m', '.2f') if sea else ''} m;  T "
                       f"{_num(mr, 'tp_s', '.1f')} | {_num(dom, 'period_s', '.1f')} s;  from "
                       f"{_num(mr, 'dir_from_deg', '.0f', '°')} | {_dir_from(dom)};  age "
                       f"{_age(now, mr)} | {_age(now, gv)}")
        if mr is None and gv is None:
            out.append("estimators: warming up (an estimate needs several minutes of data; "
                       "`gateway demo --fast` shows converged ones within a minute)")
        return out


class LiveView:
    """Per-sensor rates and errors, then truth, synchronisation and estimates; redrawn in place
    on a terminal, a line every few seconds otherwise."""

    def __init__(self, latest: Latest, stream: TextIO | None = None) -> None:
        self.latest = latest
        self.out: TextIO = stream or sys.stdout
        self.tty = self.out.isatty()
        self.prev: dict[str, int] = {}
        self.prev_t = time.monotonic()
        self.lines = 0
        self.last_plain = 0.0

    def __call__(self, status: dict[str, object]) -> None:
        now = time.monotonic()
        if not self.tty and now - self.last_plain < 5.0 and self.prev:
            return
        self.last_plain = now
        # rates over the time since the last line drawn (1 s on a terminal, 5 s otherwise)
        dt = max(1e-3, now - self.prev_t)
        self.prev_t = now
        sensors = status["sensors"]
        assert isinstance(sensors, dict)
        rows = [f"{'sensor':<8} {'state':<7} {'rate Hz':>8} {'frames':>8} {'cksum':>6} "
                f"{'resync':>6} {'garbage':>8} {'reconn':>6}"]
        for name, s in sensors.items():
            rate = (s["frames"] - self.prev.get(name, s["frames"])) / dt
            self.prev[name] = s["frames"]
            state = ("silent" if s.get("silent") else "up") if s["connected"] else "DOWN"
            rows.append(f"{name:<8} {state:<7} {rate:8.1f} {s['frames']:8d} "
                        f"{s['checksum_errors']:6d} {s['resyncs']:6d} {s['garbage_bytes']:8d} "
                        f"{s['reconnects']:6d}")
        rec = status.get("recorder")
        if isinstance(rec, dict):
            rows.append(f"recording {rec['file']}: {rec['messages_written']} messages, "
                        f"{rec['bytes_written'] / 1024:.0f} KiB, dropped {rec['dropped']}")
        rows += self.latest.lines()
        if self.tty:
            up = f"\x1b[{self.lines}F" if self.lines else ""
            self.out.write(up + "".join(r + "\x1b[K\n" for r in rows))
            self.lines = len(rows)
        else:
            self.out.write(" | ".join(rows[1:]) + "\n")
        self.out.flush()


async def run_live(duration_s: float | None, recordings: Path) -> int:
    from gateway.sim.runner import SimRunner, gateway_config_text
    from gateway.sim.scenario import demo_scenario

    sc = demo_scenario()
    with tempfile.TemporaryDirectory(prefix="gateway-demo-") as tmp:
        text = gateway_config_text(sc, tmp, str(recordings)).replace(
            "[record]", '[record]\nprefix = "demo"', 1)
        cfg = parse_config(text, "<demo>", base=Path.cwd())
        latest = Latest()
        view = LiveView(latest)
        gw = Gateway(cfg, on_status=view)
        gw.records.subscribe("demo-view", latest.offer)
        loop = asyncio.get_running_loop()

        def on_truth(batch: Sequence[Record]) -> None:
            # called on the simulator's pacer thread: hand over to the loop that owns the bus
            loop.call_soon_threadsafe(gw.records.publish, list(batch))

        runner = SimRunner(sc, tmp, on_truth=on_truth)
        stop = asyncio.Event()
        install_signal_handlers(stop, gw)
        if view.tty:  # log lines would tear the redrawn view; warnings still show
            logging.getLogger("gateway").setLevel(logging.WARNING)
        runner.start()
        print(f"gateway demo: simulated {sc.name}; devices on {tmp}; recording to {recordings}"
              + ("" if duration_s is None else f"; stopping after {duration_s:g} s")
              + "; Ctrl-C to stop", flush=True)
        for line in runner.describe():
            print(line, flush=True)
        if duration_s is not None:
            loop.call_later(duration_s, stop.set)
        try:
            await gw.run(stop)
        finally:
            runner.stop()
        files = gw.recorder.stats.files_written if gw.recorder else []
        print("\nrecorded: " + ", ".join(str(f) for f in files))
        if files:
            print(f"look inside with: gateway inspect {files[-1]}")
    return 0


def run_fast(sim_duration_s: float, recordings: Path) -> int:
    from gateway.processing import processors_for
    from gateway.replay import replay
    from gateway.sim.offline import write_recording
    from gateway.sim.runner import gateway_config_text
    from gateway.sim.scenario import DEFAULT_RUN_DIR, demo_scenario

    sc = demo_scenario()
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    sim_file = recordings / f"demo-sim_{stamp}.mcap"
    out_file = recordings / f"demo-replay_{stamp}.mcap"
    text = gateway_config_text(sc, DEFAULT_RUN_DIR, str(recordings))
    print(f"gateway demo --fast: simulating {sim_duration_s:g} s of {sc.name} -> {sim_file}",
          flush=True)
    r = write_recording(sc, text, sim_file, sim_duration_s, run_dir=DEFAULT_RUN_DIR)
    print(f"  simulated in {r.elapsed_s:.1f} s; replaying through the drivers, synchronisation "
          "and estimators", flush=True)
    latest = Latest()
    t0 = time.perf_counter()
    st = replay([sim_file], out_file, processors_factory=processors_for, progress=None,
                on_records=latest.offer)
    wall = time.perf_counter() - t0
    print(f"  replayed {st.span_s:.0f} s of recording in {wall:.1f} s "
          f"({st.span_s / max(wall, 1e-9):.0f}x real time) -> {out_file}")
    for line in latest.lines():
        print("  " + line)
    print(f"look inside with: gateway inspect {out_file}")
    return 0


async def run_demo(duration_s: float | None = None, recordings: str = "recordings") -> int:
    rec_dir = Path(recordings).resolve()
    rec_dir.mkdir(parents=True, exist_ok=True)
    return await run_live(duration_s, rec_dir)
