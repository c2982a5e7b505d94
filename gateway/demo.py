"""``gateway demo``: the embedded default — the simulated vessel, the real daemon, a live view.

Live (the default): the simulator's devices (:func:`gateway.sim.scenario.demo_scenario`, the ~30 m
research vessel in a swell and a wind sea) run on virtual serial ports in a private directory,
byte-paced at their baud rates; the daemon is configured on those links exactly as it would be on
``/dev/serial/by-id/...``, reads them through the same transports and drivers, records under
``recordings/`` (with the simulator's ``/truth/...`` topics in the same file) and shows, once a
second, each sensor's rate and errors, the synchronisation figures and the estimators' progress
beside the truth. On a terminal the view is a rich ``Live`` display redrawn in place and fitted to
the terminal's width (long lines wrap inside it, so a redraw never leaves a line behind); on
anything else, a plain line every few seconds.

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
from typing import TYPE_CHECKING, Any, TextIO

from rich.console import Console, Group
from rich.live import Live
from rich.table import Table
from rich.text import Text

from gateway.config import parse_config
from gateway.daemon import Gateway, install_signal_handlers
from gateway.samples import Record

if TYPE_CHECKING:
    from gateway.sim.specs import Scenario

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


def _current(m: Mapping[str, Any] | None) -> str:
    """The estimated current with its sigma, or ``unknown`` while the estimator says it cannot be
    observed (on a straight leg without a log only its cross-track part is): a number there
    would read as an answer."""
    flags = None if m is None else m.get("flags")
    if m is not None and (m.get("current_observable") is False
                          or (isinstance(flags, list) and "current_unobservable" in flags)):
        sigma = _num(m, "sigma_current_m_s", ".2f", " m/s")
        return "unknown" + ("" if sigma == "-" else f" (±{sigma})")
    sigma = _num(m, "sigma_current_m_s", ".2f")
    return (f"{_num(m, 'current_speed_m_s', '.2f', ' m/s')} to "
            f"{_num(m, 'current_dir_to_deg', '.0f', '°')}"
            + ("" if sigma == "-" else f" (±{sigma})"))


def _sea_state_line(m: Mapping[str, Any]) -> str:
    """The fused sea state, right under the two estimators: each figure with its sigma, the
    weights of the motion RAO (M) and the GPS velocity (G) in its Hs, and what stays ambiguous
    or disagrees (never shown as settled)."""
    w = m.get("weights")
    hs_w = w.get("hs") if isinstance(w, Mapping) else None
    hs_w = hs_w if isinstance(hs_w, Mapping) else {}
    flags = m.get("flags")
    shown = [f for f in flags if isinstance(f, str)] if isinstance(flags, list) else []
    return (f"sea state:  Hs {_num(m, 'hs_m', '.2f')} ±{_num(m, 'sigma_hs_m', '.2f', ' m')}  "
            f"Tp {_num(m, 'tp_s', '.1f')} ±{_num(m, 'sigma_tp_s', '.1f', ' s')}  from "
            f"{_num(m, 'dir_from_deg', '.0f', '°')} ±{_num(m, 'sigma_dir_deg', '.0f', '°')}"
            f"{'?' if m.get('ambiguous') else ''}  weights M {_num(hs_w, 'motion_rao', '.2f')}"
            f" | G {_num(hs_w, 'gps_velocity', '.2f')}  "
            f"{'steady' if m.get('steady') else 'settling'}"
            + (f"  ({', '.join(shown)})" if shown else ""))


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
                       f"{_num(ves, 'current_dir_to_deg', '.0f', '°')}  speed "
                       f"{_num(ves, 'stw_m_s', '.1f', ' m/s')}  gyro delay "
                       f"{_num(delay, 'gps_compass_delay_s', '.3f', ' s')}")
        nav, dly = g("/nav/body_velocity"), g("/nav/gps_compass_delay")
        if nav is not None or dly is not None:
            out.append(f"sync:       u {_num(nav, 'u_m_s', '.3f')}  v {_num(nav, 'v_m_s', '.3f')}"
                       f" m/s (±{_num(nav, 'sigma_u_m_s', '.3f')})  delay "
                       f"{_num(dly, 'delay_s', '.3f', ' s')}"
                       f" {'' if dly is None else dly.get('status', '')}")
        mr, gv = g("/waves/motion_rao"), g("/waves/gps_velocity")
        if mr is not None:
            # under way (motion_rao.underway): the speed the RAOs were taken at, and its source
            speed = (f"  at {_num(mr, 'speed_m_s', '.1f', ' m/s')} ({mr.get('speed_source')})"
                     if "speed_m_s" in mr else "")
            alts = "  ambiguous" if mr.get("ambiguous") else ""
            out.append(f"motion RAO: Hs {_num(mr, 'hs_m', '.2f', ' m')}  Tp "
                       f"{_num(mr, 'tp_s', '.1f', ' s')}  from "
                       f"{_num(mr, 'dir_from_deg', '.0f', '°')}  beta "
                       f"{_num(mr, 'rel_dir_deg', '.0f', '°')}  "
                       f"{'steady' if mr.get('steady') else 'settling'}{speed}{alts}")
        dom = _dominant(gv)
        if gv is not None:
            out.append(f"GPS vel.:   Hs {_num(gv, 'hs_m', '.2f', ' m')}  T "
                       f"{_num(dom, 'period_s', '.1f', ' s')}  from {_dir_from(dom)}  current "
                       f"{_current(gv)}")
            fit = gv.get("fit")
            if isinstance(fit, Mapping):
                # under way: the directional fit, the figures the sea state takes when accepted
                systems = fit.get("systems")
                n = len(systems) if isinstance(systems, list) else 0
                out.append(f"  GPS fit:  Hs {_num(fit, 'hs_m', '.2f')} "
                           f"±{_num(fit, 'sigma_hs_m', '.2f', ' m')}  Tp "
                           f"{_num(fit, 'tp_s', '.1f', ' s')}  from "
                           f"{_num(fit, 'dir_from_deg', '.0f', '°')}"
                           f"{'?' if fit.get('direction_ambiguous') else ''}  spread "
                           f"{_num(fit, 'spread_deg', '.0f', '°')}  {n} system"
                           f"{'s' if n != 1 else ''}  "
                           f"{'accepted' if fit.get('accepted') else 'rejected'} (misfit "
                           f"{_num(fit, 'misfit', '.2f')})")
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
        ss = g("/waves/sea_state")
        if ss is not None:
            out.append(_sea_state_line(ss))
        if mr is None and gv is None:
            out.append("estimators: warming up (an estimate needs several minutes of data; "
                       "`gateway demo --fast` shows converged ones within a minute)")
        return out


#: The sensor table's columns: title, and whether it is numeric (right-aligned).
_COLUMNS = (("sensor", False), ("state", False), ("rate Hz", True), ("frames", True),
            ("cksum", True), ("resync", True), ("garbage", True), ("reconn", True))


class LiveView:
    """Per-sensor rates and errors, then truth, synchronisation and estimates.

    On a terminal a :class:`rich.live.Live` display, redrawn on each status tick (the daemon's
    ``on_status``, once a second) and fitted to the terminal's current width; otherwise a plain
    line every 5 s. :meth:`start` and :meth:`stop` bracket the live part; :meth:`print` writes
    a line above it (or plainly).

    Parameters
    ----------
    latest : Latest
        Where the truth, synchronisation and estimates come from.
    stream : TextIO, optional
        Where to draw (default ``sys.stdout``).
    """

    def __init__(self, latest: Latest, stream: TextIO | None = None) -> None:
        self.latest = latest
        self.out: TextIO = stream or sys.stdout
        self.tty = self.out.isatty()
        self.prev: dict[str, int] = {}
        self.prev_t = time.monotonic()
        self.last_plain = 0.0
        self.console = Console(file=self.out, highlight=False) if self.tty else None
        self.live: Live | None = None
        self._log_streams: list[tuple[logging.StreamHandler[TextIO], TextIO]] = []

    def print(self, line: str) -> None:
        """One line of text: wrapped at words to the terminal's width, above the live view."""
        if self.console is not None:
            self.console.print(Text(line))
        else:
            print(line, file=self.out, flush=True)

    def start(self) -> None:
        """Start the live display (on a terminal; nothing otherwise)."""
        if self.console is None or self.live is not None:
            return
        before = sys.stderr
        # No refresh thread: the view is redrawn on the daemon's tick, from the loop's thread.
        self.live = Live(console=self.console, auto_refresh=False, transient=False,
                         redirect_stdout=True, redirect_stderr=True)
        self.live.start()
        # Log records (warnings) would tear the view: the handlers writing to the terminal's
        # stderr write through the live display's proxy instead, which prints above the view.
        for h in logging.getLogger().handlers:
            if (isinstance(h, logging.StreamHandler) and h.stream is before
                    and sys.stderr is not before):
                self._log_streams.append((h, before))
                h.setStream(sys.stderr)

    def stop(self) -> None:
        """Stop the live display, leaving its last state on the screen."""
        for h, stream in self._log_streams:
            h.setStream(stream)
        self._log_streams.clear()
        if self.live is not None:
            self.live.stop()
            self.live = None

    def _sensor_rows(self, status: dict[str, object], dt: float) -> list[tuple[str, ...]]:
        sensors = status["sensors"]
        assert isinstance(sensors, dict)
        rows: list[tuple[str, ...]] = []
        for name, s in sensors.items():
            rate = (s["frames"] - self.prev.get(name, s["frames"])) / dt
            self.prev[name] = s["frames"]
            state = ("silent" if s.get("silent") else "up") if s["connected"] else "DOWN"
            rows.append((str(name), state, f"{rate:.1f}", str(s["frames"]),
                         str(s["checksum_errors"]), str(s["resyncs"]), str(s["garbage_bytes"]),
                         str(s["reconnects"])))
        return rows

    def __call__(self, status: dict[str, object]) -> None:
        now = time.monotonic()
        if not self.tty and now - self.last_plain < 5.0 and self.prev:
            return
        self.last_plain = now
        # rates over the time since the last line drawn (1 s on a terminal, 5 s otherwise)
        dt = max(1e-3, now - self.prev_t)
        self.prev_t = now
        sensors = self._sensor_rows(status, dt)
        text: list[str] = []
        rec = status.get("recorder")
        if isinstance(rec, dict):
            text.append(f"recording {rec['file']}: {rec['messages_written']} messages, "
                        f"{rec['bytes_written'] / 1024:.0f} KiB, dropped {rec['dropped']}")
        text += self.latest.lines()
        if self.console is None:
            cells = [f"{r[0]:<8} {r[1]:<7} {r[2]:>8} {r[3]:>8} {r[4]:>6} {r[5]:>6} {r[6]:>8} "
                     f"{r[7]:>6}" for r in sensors]
            self.out.write(" | ".join(cells + text) + "\n")
            self.out.flush()
            return
        table = Table(box=None, pad_edge=False, show_edge=False, header_style="bold")
        for title, numeric in _COLUMNS:
            table.add_column(title, justify="right" if numeric else "left", no_wrap=True)
        for r in sensors:
            table.add_row(*r, style=None if r[1] == "up" else "bold red")
        view = Group(table, *(Text(t) for t in text))
        if self.live is None:
            self.start()
        assert self.live is not None
        self.live.update(view, refresh=True)


def _scenario(underway: bool) -> Scenario:
    from gateway.sim.scenario import demo_scenario, underway_scenario

    return underway_scenario() if underway else demo_scenario()


def _config_text(sc: Scenario, run_dir: str | Path, recordings: Path, underway: bool) -> str:
    from gateway.sim.runner import gateway_config_text

    text = gateway_config_text(sc, run_dir, str(recordings))
    # under way the motion-RAO estimator is fed at every speed (off by default: docs/interfaces)
    return text + "\n[motion_rao]\nunderway = true\n" if underway else text


#: The Foxglove live view of the demo: the ``foxglove`` output's default port.
FOXGLOVE_PORT = 8765
#: The layout shipped for it (``config/foxglove/``), named in what the demo prints.
FOXGLOVE_LAYOUT = "config/foxglove/gateway-layout.json"


async def run_live(duration_s: float | None, recordings: Path, underway: bool = False,
                   foxglove_port: int | None = FOXGLOVE_PORT) -> int:
    from gateway.sim.runner import SimRunner

    sc = _scenario(underway)
    with tempfile.TemporaryDirectory(prefix="gateway-demo-") as tmp:
        text = _config_text(sc, tmp, recordings, underway).replace(
            "[record]", '[record]\nprefix = "demo"', 1)
        if foxglove_port is not None:
            # the live view in Foxglove beside the terminal's (loopback, the output's default)
            text += f'\n[[outputs]]\nkind = "foxglove"\nport = {foxglove_port}\n'
        cfg = parse_config(text, "<demo>", base=Path.cwd())
        latest = Latest()
        view = LiveView(latest)
        gw = Gateway(cfg, on_status=view)
        for out in gw.outputs:
            if hasattr(out, "any_port_if_busy"):
                # another demo or gateway holds the port: a free one instead (printed when ready)
                out.any_port_if_busy = True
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
        view.print(f"gateway demo: simulated {sc.name}; devices on {tmp}; recording to "
                   f"{recordings}" + ("" if duration_s is None
                                      else f"; stopping after {duration_s:g} s")
                   + "; Ctrl-C to stop")
        for line in runner.describe():
            view.print(line)
        if duration_s is not None:
            loop.call_later(duration_s, stop.set)
        view.start()

        def ready() -> None:
            for out in gw.outputs:
                url = getattr(out, "url", None)
                if isinstance(url, str):
                    view.print(f"live view in Foxglove or Lichtblick: Open connection > Foxglove "
                               f"WebSocket > {url}; layout {FOXGLOVE_LAYOUT}")

        try:
            await gw.run(stop, on_ready=ready)
        finally:
            view.stop()
            runner.stop()
        files = gw.recorder.stats.files_written if gw.recorder else []
        view.print("\nrecorded: " + ", ".join(str(f) for f in files))
        if files:
            view.print(f"look inside with: gateway inspect {files[-1]}")
    return 0


def run_fast(sim_duration_s: float, recordings: Path, underway: bool = False) -> int:
    from gateway.processing import processors_for
    from gateway.replay import replay
    from gateway.sim.offline import write_recording
    from gateway.sim.scenario import DEFAULT_RUN_DIR

    sc = _scenario(underway)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    sim_file = recordings / f"demo-sim_{stamp}.mcap"
    out_file = recordings / f"demo-replay_{stamp}.mcap"
    text = _config_text(sc, DEFAULT_RUN_DIR, recordings, underway)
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


async def run_demo(duration_s: float | None = None, recordings: str = "recordings",
                   underway: bool = False, foxglove_port: int | None = FOXGLOVE_PORT) -> int:
    rec_dir = Path(recordings).resolve()
    rec_dir.mkdir(parents=True, exist_ok=True)
    return await run_live(duration_s, rec_dir, underway, foxglove_port)
