"""Load and cost of a real ``gateway run`` process: CPU and memory at the demo's load and at ten
times it, receive-to-record latency, and a throughput ramp to the ceiling and beyond.

Run: ``.venv/bin/python benchmarks/bench_load.py [--seconds 60] [--repeats 3] [--slice-ms 2]
[--mults 1,10] [--no-sync] [--steps 1000,2000,5000,10000,20000,50000] [--step-s 20] [--hold-s 60]
[--ramp-nonblocking] [--ramp-no-sync] [--ramp-stock] [--ramp-no-read]
[--only cpu,latency,ramp] [--keep]``

Every part runs the gateway as its own process on real ptys, fed from this process; the machine
has 2 cores and is shared, so CPU % is the gateway's own (``utime + stime`` of
``/proc/PID/stat``, all threads) and medians over ``--repeats`` runs are printed.

a. CPU and memory (``cpu``). The demo scenario's devices (``config/sim/demo.toml``: gyro HDT+ROT
   at 10 Hz, GPS RMC+VTG+GGA at 5 Hz and ZDA at 1 Hz, MRU PASHR at 10 Hz; the demo has no CAN
   or MAVLink device, so there is nothing of that kind to carry across processes — python-can's
   ``virtual`` bus would not reach another process anyway) run by
   :class:`~gateway.sim.runner.SimRunner` in this process on ptys, byte-paced at their baud
   rates, read by ``.venv/bin/gateway run -c CONFIG`` (unmodified) with the config
   :func:`~gateway.sim.runner.gateway_config_text` makes for them: recording, ``[sync]`` with the
   automatic GPS-compass delay, and both estimators. After a 5 s warm-up, ``--seconds`` of CPU
   (% of one core), RSS at the end (``VmRSS``) and the peak (``VmHWM``). "10x" is the same
   scenario with every device's ``rate_hz`` (and the ZDA rate) multiplied by 10, made only here
   (the gyro's baud rate raised from 38400 to 115200, which could not carry HDT+ROT at 100 Hz);
   same devices and sensors, ten times the frames. Note that the estimators' windows (563 s for
   the motion-RAO one) do not fill in a 60 s run: ``bench_soak.py`` gives the CPU over a whole
   hour of the demo. The first 60 s of the demo are station keeping.
b. Receive-to-record latency (``latency``) at the demo's load: as ``bench_spine.py`` measures it
   (the time from a raw record's first-byte stamp ``t_rx``, its ``log_time``, to the moment the
   writer thread has added it to the open MCAP chunk), taken in a gateway process that is
   ``gateway run`` (``gateway.cli.main(["run", ...])``) with ``Recorder._write_batch`` wrapped
   to note ``clock.utc_ns(monotonic_ns())`` after each batch, for the batch's raw records.
   Because SimRunner paces every byte at the line's baud rate (2 ms slices, as a UART's FIFO
   would hand them over), a frame's last byte arrives ``(len - 1) * 10 / baud`` or more after its
   first (6.5 ms for a 75-byte PASHR at 115200 Bd, 5 ms for HDT at 38400 Bd), so the figure holds
   the transmission time. Also printed, "after the last read": from the stamp of the read that
   completed the frame (``Recorder.submit`` and ``SensorPipeline.on_data`` wrapped too) to the
   same moment, i.e. the gateway's own part. p50/p99/max per run, medians of the runs; the
   number of reads per frame and bytes per read.
c. Throughput ramp (``ramp``): four ptys written by four threads of this process, blocking writes
   (so a full pty blocks the writer: the kernel's backpressure, nothing is lost in the pty):
   ``gyro`` (NMEA HDT+ROT), ``gps`` (NMEA RMC+VTG+GGA), ``tss1`` (TSS1, 27 ASCII bytes) and
   ``em3000`` (EM3000, 10 binary bytes), a quarter of the total frame rate each, frames from a
   200 Hz simulation of the demo's sea (20 s, cycled: their own time fields jump back every
   cycle). Read by one gateway process (the latency-hooked ``gateway run`` of b.) with
   recording, ``[sync]`` (gyro, gps, tss1) and both estimators, and a ``tcp_json`` output of
   ``/gateway/status`` only, which this process reads to follow the counters live (the recording
   holds them too; see below). Steps of ``--step-s`` at each total rate of ``--steps``, then
   ``--hold-s`` more at the last one. Per step: offered (the target) and achieved (frames the
   writers got wholly into the ptys) frames/s, frames/s the drivers decoded (``/gateway/status``),
   raw frames/s in the recording (by ``log_time``), records/s written; the loss counters
   (recorder ``dropped``, bus drops, recorder queue depth, checksum errors/resyncs) as deltas
   over the step; receive-to-record latency p50/p99/max (the lag, within ~10 %: log-spaced
   histogram); RSS at the end and the peak; gateway CPU %. Afterwards the books are checked:
   records the bus delivered to the recorder = written + dropped + queued (final status), and
   messages in the file vs ``messages_written``; frames decoded vs raw frames recorded.
   ``--ramp-nonblocking``: the writers do not wait for a full pty (as a real UART, which has no
   backpressure): what the tty refuses is lost and counted here, and the gateway sees cut frames
   (resyncs, garbage). ``--ramp-no-sync``: the same without ``[sync]`` (no processors).
   ``--ramp-stock``: the unmodified ``gateway run`` (no latency hook, whose own lists take
   ~20 MiB); ``--ramp-no-read``: the live status only (reading 10^7 messages takes minutes).
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _proc  # benchmarks/ is not a package: found through sys.path

# The latency-hooked `gateway run` (parts b and c): argv = OUT.json LASTBYTE(0|1) CONFIG
LAT_CHILD = r"""
import atexit, json, math, sys, time
import gateway.clock as gclock
import gateway.recorder as grec
import gateway.pipeline as gpipe
from gateway.cli import main

out_path, lastbyte, cfg = sys.argv[1], sys.argv[2] == "1", sys.argv[3]
clocks = []
_init = gclock.Clock.__init__

def _clock_init(self, *a, **k):
    _init(self, *a, **k)
    clocks.append(self)

gclock.Clock.__init__ = _clock_init
mono = time.monotonic_ns
NB = 200                # log-spaced bins: 25 a decade from 1 us
exact, exact_last = [], []
CAP = 300_000
hist = {}               # UTC second of the write -> [count, max_ns, bins...]
read_of = {}            # id(raw record) -> monotonic stamp of the read that completed its frame
cur_read = [0]
_wb = grec.Recorder._write_batch

def _bin(ns):
    return 0 if ns < 1000 else min(NB - 1, int((math.log10(ns) - 3.0) * 25))

def _write_batch(self, f, batch, start=0):
    end = _wb(self, f, batch, start)
    if not clocks:
        return end
    m = mono()
    now = clocks[0].utc_ns(m)
    h = hist.get(now // 1_000_000_000)
    if h is None:
        h = hist[now // 1_000_000_000] = [0, 0] + [0] * NB
    for r in batch[start:end]:
        if not r.topic.startswith("/raw/"):
            continue
        lat = now - r.log_time_ns
        h[0] += 1
        if lat > h[1]:
            h[1] = lat
        h[2 + _bin(lat)] += 1
        if len(exact) < CAP:
            exact.append(lat)
        if lastbyte:
            t_read = read_of.pop(id(r), None)
            if t_read is not None:
                exact_last.append(m - t_read)
    return end

grec.Recorder._write_batch = _write_batch
_submit = grec.Recorder.submit

def _submit_noting(self, records):
    t = cur_read[0]
    if t:
        for r in records:
            if r.topic.startswith("/raw/"):
                read_of[id(r)] = t
    _submit(self, records)

if lastbyte:
    grec.Recorder.submit = _submit_noting
reads = [0, 0]
_od = gpipe.SensorPipeline.on_data

def _on_data(self, data, t):
    reads[0] += 1
    reads[1] += len(data)
    cur_read[0] = t
    try:
        _od(self, data, t)
    finally:
        cur_read[0] = 0

gpipe.SensorPipeline.on_data = _on_data

# Where the writer thread and the GIL go: (monotonic start ns, duration ns) of the recorder's
# chunk flushes, its fsyncs, the processors' on-loop part and their estimator jobs (first CAP
# of each).
spans = {"flush": [], "fsync": [], "process": [], "heavy": []}

def _timed(kind, fn):
    def wrapper(*a, **k):
        t = mono()
        try:
            return fn(*a, **k)
        finally:
            if len(spans[kind]) < CAP:
                spans[kind].append((t, mono() - t))
    return wrapper

import os as _os
import gateway.daemon as gdaemon
grec.Recorder._flush = _timed("flush", grec.Recorder._flush)
_os.fsync = _timed("fsync", _os.fsync)
gdaemon.Gateway._process = _timed("process", gdaemon.Gateway._process)
gdaemon.Gateway._run_heavy = staticmethod(_timed("heavy", gdaemon.Gateway._run_heavy))
exact_t = []
_wb2 = grec.Recorder._write_batch

def _write_batch_t(self, f, batch, start=0):
    end = _wb2(self, f, batch, start)
    if len(exact_t) < CAP:
        m = mono()
        exact_t.extend(m for r in batch[start:end] if r.topic.startswith("/raw/"))
    return end

grec.Recorder._write_batch = _write_batch_t

def _dump():
    with open(out_path, "w") as fo:
        json.dump({"exact": exact, "exact_last": exact_last, "exact_t": exact_t,
                   "reads": reads[0], "read_bytes": reads[1], "spans": spans,
                   "hist": {str(k): v for k, v in hist.items()}, "nb": NB}, fo)

atexit.register(_dump)
sys.exit(main(["run", "-c", cfg]))
"""


def hist_pcts(hist: dict[str, list[int]], nb: int, t0_s: float, t1_s: float
              ) -> tuple[int, float, float, float]:
    """(count, p50, p99, max) in ms of the raw records written in UTC seconds [t0, t1)."""
    bins = [0] * nb
    n = 0
    mx = 0
    for k, h in hist.items():
        if t0_s <= int(k) < t1_s:
            n += h[0]
            mx = max(mx, h[1])
            for i in range(nb):
                bins[i] += h[2 + i]
    if n == 0:
        return 0, float("nan"), float("nan"), float("nan")

    def q(frac: float) -> float:
        want = frac * n
        acc = 0
        for i, c in enumerate(bins):
            acc += c
            if acc >= want:
                return float(10 ** (3.0 + (i + 0.5) / 25) / 1e6)  # the bin's middle, ms
        return mx / 1e6

    return n, q(0.5), q(0.99), mx / 1e6


# ---------------------------------------------------------------------------------------------
# a, b: the demo's devices through SimRunner
# ---------------------------------------------------------------------------------------------


def scaled_scenario(mult: float) -> Any:
    """The demo scenario with every device's rates times ``mult`` (made here only)."""
    from gateway.sim.scenario import DEMO_SCENARIO, DEMO_SCENARIO_PATH, parse_scenario

    text = DEMO_SCENARIO
    if mult != 1:
        head, truth = text.split("[truth]", 1)
        head, n = re.subn(r"^rate_hz = (\d+(?:\.\d+)?)", lambda m: f"rate_hz = "
                          f"{float(m[1]) * mult:g}", head, flags=re.M)
        assert n == 3, n
        head = head.replace("format_rate_hz = { ZDA = 1 }",
                            f"format_rate_hz = {{ ZDA = {mult:g} }}")
        head = head.replace("baudrate = 38400", "baudrate = 115200")
        text = head + "[truth]" + truth
    return parse_scenario(text, f"<demo scenario x{mult:g}>", base=DEMO_SCENARIO_PATH.parent)


def _without_sync(text: str) -> str:
    """A gateway config without its ``[sync]`` table (no processors)."""
    out = re.sub(r"\n\[sync\]\n(?:[a-z_]+ = .*\n)+", "\n", text)
    assert "[sync]" not in out
    return out


class _SimGateway:
    """The scenario's devices (SimRunner, this process) and a gateway process reading them."""

    def __init__(self, mult: float, hooked: bool, slice_s: float = 0.002,
                 sync: bool = True) -> None:
        from gateway.sim.runner import SimRunner, gateway_config_text

        self.work = Path(tempfile.mkdtemp(prefix="bench_load_"))
        self.sc = scaled_scenario(mult)
        run_dir = self.work / "sim"
        self.rec_dir = self.work / "rec"
        self.cfg = self.work / "gateway.toml"
        text = gateway_config_text(self.sc, run_dir, str(self.rec_dir))
        self.cfg.write_text(text if sync else _without_sync(text))
        self.runner = SimRunner(self.sc, run_dir, slice_s=slice_s)
        self.log = self.work / "gateway.log"
        self.lat_out = self.work / "latency.json"
        self.hooked = hooked
        self.proc: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> _SimGateway:
        self.runner.start()
        argv = None
        if self.hooked:
            argv = [sys.executable, "-c", LAT_CHILD, str(self.lat_out), "1", str(self.cfg)]
        self.proc = _proc.start_gateway(self.cfg, self.log, argv)
        _proc.wait_ready(self.log, self.proc)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc is not None:
            _proc.stop_gateway(self.proc)
        self.runner.stop()

    def cleanup(self) -> None:
        shutil.rmtree(self.work, ignore_errors=True)


def cpu_run(mult: float, seconds: float, slice_s: float, sync: bool,
            warm: float = 5.0) -> dict[str, Any]:
    g = _SimGateway(mult, hooked=False, slice_s=slice_s, sync=sync)
    try:
        with g:
            assert g.proc is not None
            pid = g.proc.pid
            time.sleep(warm)
            a = _proc.sample(pid)
            t_end = a.t + seconds
            while time.monotonic() < t_end:
                time.sleep(min(1.0, max(0.0, t_end - time.monotonic())))
            b = _proc.sample(pid)
            sim_sent = {n: s.sentences for n, s in g.runner.stats.items()}
        sc = _proc.scan(_proc.recording_files(g.rec_dir))
        st, raw = sc.statuses, sc.raw
        last = _proc.counters(st[-1][1]) if st else {}
        return {"cpu": _proc.cpu_pct(a, b), "rss": b.rss_mib, "hwm": b.hwm_mib,
                "frames": sum(len(v) for v in raw.values()), "sent": sum(sim_sent.values()),
                "losses": {k: v for k, v in last.items()
                           if v and not k.endswith(("_frames", "_resyncs", "_garbage_bytes"))},
                "resyncs": sum(v for k, v in last.items() if k.endswith("_resyncs"))}
    finally:
        g.cleanup()


def part_cpu(seconds: float, repeats: int, slice_s: float, mults: Sequence[float],
             sync: bool) -> None:
    print(f"a. CPU and memory of `gateway run` on the demo's devices (SimRunner ptys, bytes "
          f"paced in {slice_s * 1e3:g} ms slices" + ("" if sync else "; WITHOUT [sync]")
          + f"), {seconds:g} s after a 5 s warm-up, {repeats} runs each", flush=True)
    for mult in mults:
        runs = []
        for i in range(repeats):
            r = cpu_run(mult, seconds, slice_s, sync)
            runs.append(r)
            print(f"  x{mult:g} run {i + 1}: CPU {r['cpu']:.2f} % of one core, RSS {r['rss']:.1f} "
                  f"MiB at the end, peak {r['hwm']:.1f} MiB; {r['frames']} raw frames recorded "
                  f"(of {r['sent']} sent); loss counters "
                  f"{r['losses'] or 'all 0'}; resyncs {r['resyncs']} (the cut first sentence)",
                  flush=True)
        print(f"  x{mult:g}: median CPU {statistics.median(r['cpu'] for r in runs):.2f} % of one "
              f"core (min {min(r['cpu'] for r in runs):.2f}, max "
              f"{max(r['cpu'] for r in runs):.2f}); median RSS at the end "
              f"{statistics.median(r['rss'] for r in runs):.1f} MiB, peak "
              f"{max(r['hwm'] for r in runs):.1f} MiB (aim: < 2 % of one core at x1)",
              flush=True)


def _stalls(d: dict[str, Any]) -> None:
    """What the frames over 2 ms after their last read were written behind."""
    spans = d["spans"]
    for kind in ("flush", "fsync", "process", "heavy"):
        durs = [x[1] / 1e6 for x in spans[kind]]
        if durs:
            wall = max(1e-9, (spans[kind][-1][0] - spans[kind][0][0]) / 1e6)
            print(f"    {kind}: {len(durs)} calls, median {statistics.median(durs):.2f} ms, p99 "
                  f"{_proc.pct(durs, 0.99):.2f} ms, max {max(durs):.2f} ms; inside them "
                  f"{100 * sum(durs) / wall:.2f} % of the time", flush=True)
    slow = [(t, lat) for t, lat in zip(d["exact_t"], d["exact_last"], strict=False)
            if lat > 2_000_000]
    if not slow:
        return
    why: dict[str, int] = {}
    for t, lat in slow:
        hit = "none of these"
        for kind in ("fsync", "flush", "process"):
            # overlapping the frame's wait: [t - lat, t]
            if any(s0 < t and s0 + du > t - lat for s0, du in spans[kind]):
                hit = kind
                break
        why[hit] = why.get(hit, 0) + 1
    print(f"    {len(slow)} frames over 2 ms after their last read; their wait overlapped: "
          f"{why}", flush=True)


def part_latency(seconds: float, repeats: int, slice_s: float, sync: bool) -> None:
    print(f"b. receive-to-record latency at the demo's load (latency-hooked `gateway run`, "
          f"bytes paced in {slice_s * 1e3:g} ms slices" + ("" if sync else ", WITHOUT [sync]")
          + f", {seconds:g} s, {repeats} runs)", flush=True)
    res = []
    for i in range(repeats):
        g = _SimGateway(1.0, hooked=True, slice_s=slice_s, sync=sync)
        try:
            with g:
                assert g.proc is not None
                pid = g.proc.pid
                time.sleep(5.0)
                a = _proc.sample(pid)
                time.sleep(seconds)
                b = _proc.sample(pid)
            d = json.loads(g.lat_out.read_text())
        finally:
            g.cleanup()
        lat = [x / 1e6 for x in d["exact"]]
        wire = [x / 1e6 for x in d["exact_last"]]
        r = {"n": len(lat), "p50": _proc.pct(lat, 0.5), "p99": _proc.pct(lat, 0.99),
             "max": max(lat), "w50": _proc.pct(wire, 0.5), "w99": _proc.pct(wire, 0.99),
             "wmax": max(wire), "reads_frame": d["reads"] / max(1, len(lat)),
             "bytes_read": d["read_bytes"] / max(1, d["reads"]), "cpu": _proc.cpu_pct(a, b)}
        res.append(r)
        _stalls(d)
        print(f"  run {i + 1}: {r['n']} raw frames; first byte -> in chunk p50 {r['p50']:.2f} ms, "
              f"p99 {r['p99']:.2f} ms, max {r['max']:.2f} ms; after the last read p50 "
              f"{r['w50']:.2f} ms, p99 {r['w99']:.2f} ms, max {r['wmax']:.2f} ms; "
              f"{r['reads_frame']:.1f} reads per frame, {r['bytes_read']:.1f} bytes per read; "
              f"CPU {r['cpu']:.2f} %",
              flush=True)
    med = {k: statistics.median(r[k] for r in res) for k in res[0]}
    print(f"  median of {repeats}: first byte -> in chunk p50 {med['p50']:.2f} ms, p99 "
          f"{med['p99']:.2f} ms, max {med['max']:.2f} ms; after the last read p50 "
          f"{med['w50']:.2f} ms, p99 {med['w99']:.2f} ms, max {med['wmax']:.2f} ms (aim: p99 < 2 "
          "ms)", flush=True)


# ---------------------------------------------------------------------------------------------
# c: the ramp
# ---------------------------------------------------------------------------------------------

RAMP_DEVICES = """
[[devices]]
name = "gyro"
formats = ["HDT", "ROT"]
rate_hz = 200
baudrate = 921600
noise = { heading_deg = 0.02, rot_deg_s = 0.01 }

[[devices]]
name = "gps"
formats = ["RMC", "VTG", "GGA"]
rate_hz = 200
baudrate = 921600
lever_arm = [-4.5, 1.2, -12.0]
noise = { velocity_m_s = 0.01, vd_m_s = 0.02, position_m = 0.02, alt_m = 0.03 }

[[devices]]
name = "tss1"
formats = ["TSS1"]
rate_hz = 200
baudrate = 921600
lever_arm = [3.0, 0.5, 1.5]
noise = { heave_m = 0.01, roll_deg = 0.01, pitch_deg = 0.01 }

[[devices]]
name = "em3000"
formats = ["EM3000"]
rate_hz = 200
baudrate = 921600
lever_arm = [3.0, -0.5, 1.5]
noise = { heave_m = 0.01, roll_deg = 0.01, pitch_deg = 0.01, heading_deg = 0.05 }
"""


def ramp_frames(seconds: float = 20.0) -> tuple[Any, dict[str, list[bytes]]]:
    """The four devices' frames over ``seconds`` of the demo's sea (station keeping)."""
    from gateway.sim.runner import Simulation
    from gateway.sim.scenario import DEMO_SCENARIO, DEMO_SCENARIO_PATH, parse_scenario

    head = DEMO_SCENARIO.split("[[devices]]", 1)[0]
    sc = parse_scenario(head + RAMP_DEVICES, "<ramp>", base=DEMO_SCENARIO_PATH.parent)
    sim = Simulation(sc, time.time_ns() // 1_000_000_000 * 1_000_000_000, seconds)
    ch = sim.next_chunk(seconds)
    return sc, {n: [tx.data for tx in txs] for n, txs in ch.transmissions.items()}


class _Writer(threading.Thread):
    """One port: cycles its frames at ``rate`` frames/s with blocking writes."""

    def __init__(self, fd: int, frames: Sequence[bytes], blocking: bool = True) -> None:
        super().__init__(daemon=True)
        self.fd = fd
        self.blocking = blocking
        self.dropped_bytes = 0
        self.n = len(frames)
        self.big = memoryview(b"".join(frames) * 2)
        offs = [0]
        for f in list(frames) * 2:
            offs.append(offs[-1] + len(f))
        self.offs = offs
        self.rate = 0.0
        self.sent = 0          # frames written whole
        self.offered = 0       # frames the writer tried
        self.sent_bytes = 0
        self.stop = threading.Event()

    def run(self) -> None:
        i = 0
        owed = 0.0
        last = time.monotonic()
        while not self.stop.is_set():
            now = time.monotonic()
            rate = self.rate
            # Owed frames beyond 0.1 s worth are given up: not offered (the writer was blocked).
            owed = min(owed + rate * (now - last), max(1.0, rate * 0.1))
            last = now
            k = min(int(owed), self.n)
            if k:
                a, b = self.offs[i], self.offs[i + k]
                mv = self.big[a:b]
                full = k
                while mv:
                    try:
                        w = os.write(self.fd, mv)
                    except BlockingIOError:
                        w = 0
                    except OSError:
                        return
                    mv = mv[w:]
                    if not self.blocking and mv:  # a UART: what the tty does not take is lost
                        self.dropped_bytes += len(mv)
                        # frames wholly written; the one cut and the rest are lost
                        full = bisect.bisect_right(self.offs, b - len(mv)) - 1 - i
                        break
                self.sent += full
                self.offered += k
                self.sent_bytes += b - a - len(mv)
                owed -= k
                i = (i + k) % self.n
            time.sleep(0.002)


class _StatusReader(threading.Thread):
    """Reads the gateway's tcp_json output (``/gateway/status`` only)."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.items: list[tuple[int, dict[str, Any]]] = []
        self.stop = threading.Event()

    def run(self) -> None:
        sock = None
        while not self.stop.is_set() and sock is None:
            try:
                sock = socket.create_connection(("127.0.0.1", self.port), timeout=1.0)
            except OSError:
                time.sleep(0.2)
        if sock is None:
            return
        sock.settimeout(0.5)
        buf = b""
        with sock:
            while not self.stop.is_set():
                try:
                    data = sock.recv(65536)
                except TimeoutError:
                    continue
                except OSError:
                    return
                if not data:
                    return
                buf += data
                *lines, buf = buf.split(b"\n")
                for ln in lines:
                    d = json.loads(ln)
                    self.items.append((int(d["log_time_ns"]), d["message"]))

    def at(self, t_ns: int) -> tuple[int, dict[str, Any] | None]:
        """The last status at or before ``t_ns``, with its time."""
        best: tuple[int, dict[str, Any] | None] = (t_ns, None)
        for t, m in self.items:
            if t <= t_ns:
                best = (t, m)
        return best


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _tot(st: dict[str, Any] | None) -> dict[str, int]:
    """Totals of a status: frames decoded, records written, the loss counters."""
    if st is None:
        return {}
    c = _proc.counters(st)
    rec = st.get("recorder") or {}
    out = {"frames": sum(v for k, v in c.items() if k.endswith("_frames")),
           "written": int(rec.get("messages_written", 0)),
           "rec_dropped": c["recorder_dropped"], "queue": c["recorder_queue"],
           "bus_dropped": sum(v for k, v in c.items() if k.startswith("bus_")),
           "errors": sum(v for k, v in c.items()
                         if k.endswith(("_checksum_errors", "_resyncs", "_too_long",
                                        "_malformed")))}
    return out


def part_ramp(steps: Sequence[int], step_s: float, hold_s: float, *, blocking: bool = True,
              sync: bool = True, stock: bool = False, read_recording: bool = True) -> None:
    from gateway.sim.ports import VirtualSerialPort
    from gateway.sim.runner import gateway_config_text

    sc, frames = ramp_frames()
    work = Path(tempfile.mkdtemp(prefix="bench_load_ramp_"))
    run_dir, rec_dir = work / "sim", work / "rec"
    ports = {d.name: VirtualSerialPort(d.link_path(run_dir), d.baudrate) for d in sc.devices}
    run_dir.mkdir(parents=True)
    for p in ports.values():
        p.plug()
        assert p.master is not None
        os.set_blocking(p.master, blocking)
    text = gateway_config_text(sc, run_dir, str(rec_dir))
    if not sync:
        text = _without_sync(text)
    text = re.sub(r"^expected_interval = .*\n", "", text, flags=re.M)  # silence default 5 s
    tcp = _free_port()
    text += (f'\n[[outputs]]\nkind = "tcp_json"\nport = {tcp}\nbind = "127.0.0.1"\n'
             'topics = ["/gateway/status"]\n')
    cfg = work / "gateway.toml"
    cfg.write_text(text)
    log = work / "gateway.log"
    lat_out = work / "latency.json"
    argv = None if stock else [sys.executable, "-c", LAT_CHILD, str(lat_out), "0", str(cfg)]
    gw = _proc.start_gateway(cfg, log, argv)
    writers = {n: _Writer(p.master, frames[n], blocking) for n, p in ports.items()
               if p.master is not None}
    reader = _StatusReader(tcp)
    schedule = [(r, step_s) for r in steps] + ([(steps[-1], hold_s)] if hold_s > 0 else [])
    print("c. throughput ramp: 4 ptys (gyro NMEA HDT+ROT, gps NMEA RMC+VTG+GGA, tss1 TSS1, "
          "em3000 EM3000), a quarter of the rate each, "
          + ("blocking writes (pty backpressure)" if blocking else
             "non-blocking writes (a UART: bytes the tty refuses are lost, counted here)")
          + ("; unmodified `gateway run` (no latency figures)" if stock else
             "; latency-hooked `gateway run`") + " with recording"
          + (", sync and both estimators" if sync else ", no [sync] (no processors)")
          + f"; steps of {step_s:g} s"
          + (f", then {hold_s:g} s more at {steps[-1]}" if hold_s > 0 else ""), flush=True)
    rows: list[dict[str, Any]] = []
    mem_trace: list[tuple[float, float]] = []
    try:
        _proc.wait_ready(log, gw)
        reader.start()
        for w in writers.values():
            w.start()
        time.sleep(2.0)
        pid = gw.pid
        t_run0 = time.monotonic()
        for rate, dur in schedule:
            for w in writers.values():
                w.rate = rate / len(writers)
            s0 = _proc.sample(pid)
            sent0 = sum(w.sent for w in writers.values())
            lost0 = sum(w.dropped_bytes for w in writers.values())
            u0 = time.time_ns()
            t_end = s0.t + dur
            while time.monotonic() < t_end:
                time.sleep(min(1.0, max(0.0, t_end - time.monotonic())))
                s = _proc.sample(pid)
                mem_trace.append((s.t - t_run0, s.rss_mib))
            s1 = _proc.sample(pid)
            sent1 = sum(w.sent for w in writers.values())
            lost1 = sum(w.dropped_bytes for w in writers.values())
            u1 = time.time_ns()
            rows.append({"rate": rate, "dur": s1.t - s0.t, "u0": u0, "u1": u1,
                         "sent": sent1 - sent0, "lost": lost1 - lost0,
                         "cpu": _proc.cpu_pct(s0, s1),
                         "rss": s1.rss_mib, "hwm": s1.hwm_mib})
            print(f"  step {rate:>6}/s: achieved {(sent1 - sent0) / (s1.t - s0.t):8.0f} frames/s "
                  f"into the ptys" + ("" if blocking else f" ({lost1 - lost0} bytes refused)")
                  + f"; gateway CPU {rows[-1]['cpu']:5.1f} %, RSS {s1.rss_mib:.0f} MiB "
                  f"(peak {s1.hwm_mib:.0f})", flush=True)
        for w in writers.values():
            w.rate = 0.0
        time.sleep(3.0)  # let the gateway drain what is in the ptys and queues
        drained = _proc.sample(pid)
        sent_total = {n: w.sent for n, w in writers.items()}
    finally:
        for w in writers.values():
            w.stop.set()
        rc = _proc.stop_gateway(gw, timeout=120)
        reader.stop.set()
        for p in ports.values():
            p.unplug()
    files = _proc.recording_files(rec_dir)
    t_scan = time.perf_counter()
    rscan = _proc.scan(files) if read_recording else _proc.Scan({}, [], 0)
    raw = rscan.raw
    raw_all = sorted(t for v in raw.values() for t in v)
    file_status = rscan.statuses
    lat = json.loads(lat_out.read_text()) if lat_out.is_file() else {"hist": {}, "nb": 200}

    print("  step    offered  achieved   decoded  recorded  written/s  rec.dropped  bus.dropped"
          "  queue  errors  lat p50/p99/max ms        RSS  peak   CPU")
    for r in rows:
        ta, sa = reader.at(r["u0"])
        tb, sb = reader.at(r["u1"])
        a, b = _tot(sa), _tot(sb)
        dt = r["dur"]
        dts = max(1e-9, (tb - ta) / 1e9)  # the statuses' own interval, for their counters
        n_raw = bisect.bisect_left(raw_all, r["u1"]) - bisect.bisect_left(raw_all, r["u0"])
        _n, p50, p99, mx = hist_pcts(lat["hist"], lat["nb"], r["u0"] / 1e9, r["u1"] / 1e9)

        def d(k: str, a: dict[str, int] = a, b: dict[str, int] = b) -> int:
            return b.get(k, 0) - a.get(k, 0)

        print(f"  {r['rate']:>6} {r['rate']:>9} {r['sent'] / dt:>9.0f} {d('frames') / dts:>9.0f} "
              f"{n_raw / dt:>9.0f} {d('written') / dts:>10.0f} {d('rec_dropped'):>12} "
              f"{d('bus_dropped'):>12} {b.get('queue', 0):>6} {d('errors'):>7}  "
              f"{p50:6.2f}/{p99:7.1f}/{mx:7.1f}  {r['rss']:>8.0f} {r['hwm']:>5.0f} "
              f"{r['cpu']:>5.0f}")
    final_live = reader.items[-1][1] if reader.items else None
    final_file = file_status[-1][1] if file_status else None
    n_file = rscan.messages
    t_scan = time.perf_counter() - t_scan
    print(f"  after the ramp: gateway exit status {rc}; RSS {drained.rss_mib:.0f} MiB after 3 s "
          f"idle, peak {drained.hwm_mib:.0f} MiB; frames written into the ptys "
          f"{sum(sent_total.values())} {sent_total}")
    if mem_trace:
        hold = [m for m in mem_trace if m[0] >= mem_trace[-1][0] - hold_s] if hold_s else []
        if len(hold) > 2:
            nh = len(hold)
            marks = ", ".join(f"{int(q * 100)} % {hold[min(nh - 1, round(q * nh))][1]:.0f}"
                              for q in (0.0, 0.1, 0.5, 0.9, 1.0))
            print(f"  RSS over the last {hold_s:g} s at {steps[-1]}/s: "
                  f"{min(m[1] for m in hold):.0f}..{max(m[1] for m in hold):.0f} MiB (at {marks}), "
                  f"slope {_proc.slope_per_h([m[0] for m in hold], [m[1] for m in hold]):+.0f} "
                  "MiB/h")
    for label, st in (("last status received live", final_live),
                      ("last status in the recording", final_file)):
        if st is None:
            print(f"  {label}: none")
            continue
        rec = st.get("recorder") or {}
        bus = st.get("bus") or {}
        deliv = bus.get("records", {}).get("recorder", {}).get("delivered", 0)
        acc = rec.get("messages_written", 0) + rec.get("dropped", 0) + rec.get("queue_depth", 0)
        sensors = {n: {k: s[k] for k in ("frames", "checksum_errors", "resyncs", "garbage_bytes")}
                   for n, s in (st.get("sensors") or {}).items()}
        print(f"  {label}: recorder written {rec.get('messages_written')}, dropped "
              f"{rec.get('dropped')}, queue {rec.get('queue_depth')}; bus -> recorder delivered "
              f"{deliv} (= written + dropped + queued: {acc}, difference {deliv - acc}); bus "
              f"{bus}; sensors {sensors}")
    frames_final = sum(s.get("frames", 0) for s in ((final_file or {}).get("sensors") or {}
                                                     ).values())
    print(f"  recording: {len(files)} files, {n_file} messages (vs messages_written in the last "
          f"status {((final_file or {}).get('recorder') or {}).get('messages_written')}), "
          f"{len(file_status)} statuses (of ~{int(sum(r['dur'] for r in rows)) + 10} seconds), "
          f"raw frames {len(raw_all)} (vs frames decoded {frames_final}; "
          f"raw {({k[5:]: len(v) for k, v in raw.items()})})")
    print(f"  (the recording read in {t_scan:.0f} s) work dir {work} (log, config, recording); "
          "removed unless --keep", flush=True)
    if not KEEP:
        shutil.rmtree(work, ignore_errors=True)


KEEP = False


def main() -> None:
    global KEEP
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="a, b: seconds per run")
    ap.add_argument("--repeats", type=int, default=3, help="a, b: runs per figure")
    ap.add_argument("--steps", default="1000,2000,5000,10000,20000,50000",
                    help="c: total frames/s of each step")
    ap.add_argument("--step-s", type=float, default=20.0, help="c: seconds per step")
    ap.add_argument("--hold-s", type=float, default=60.0, help="c: seconds more at the last step")
    ap.add_argument("--slice-ms", type=float, default=2.0,
                    help="a, b: the simulator's pacing slice (SimRunner's default 2 ms; a USB "
                         "adapter's latency timer hands bytes over every 1-16 ms)")
    ap.add_argument("--mults", default="1,10", help="a: load multipliers")
    ap.add_argument("--no-sync", action="store_true",
                    help="a, b: without [sync] (no processors), to see what they cost")
    ap.add_argument("--ramp-nonblocking", action="store_true",
                    help="c: non-blocking writes, as a UART (no backpressure; refused bytes lost)")
    ap.add_argument("--ramp-no-sync", action="store_true",
                    help="c: without [sync] (no processors): the spine alone")
    ap.add_argument("--ramp-stock", action="store_true",
                    help="c: the unmodified `gateway run` (no latency hook)")
    ap.add_argument("--ramp-no-read", action="store_true",
                    help="c: do not read the recording afterwards (live status only; a big "
                         "recording takes minutes to read)")
    ap.add_argument("--only", default="cpu,latency,ramp", help="parts to run")
    ap.add_argument("--keep", action="store_true", help="c: keep the work directory")
    args = ap.parse_args()
    KEEP = args.keep
    parts = set(args.only.split(","))
    if "cpu" in parts:
        part_cpu(args.seconds, args.repeats, args.slice_ms / 1e3,
                 [float(x) for x in args.mults.split(",")], not args.no_sync)
    if "latency" in parts:
        part_latency(args.seconds, args.repeats, args.slice_ms / 1e3, not args.no_sync)
    if "ramp" in parts:
        part_ramp([int(x) for x in args.steps.split(",")], args.step_s, args.hold_s,
                  blocking=not args.ramp_nonblocking, sync=not args.ramp_no_sync,
                  stock=args.ramp_stock, read_recording=not args.ramp_no_read)


if __name__ == "__main__":
    main()
