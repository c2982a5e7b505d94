"""Faults of the clock (issue 10): the system clock stepped forwards and backwards under a running
`gateway run`, without touching the machine's clock.

The daemon runs under libfaketime (``LD_PRELOAD``) with ``FAKETIME_DONT_FAKE_MONOTONIC=1``: only
the wall clock (``CLOCK_REALTIME``, hence ``time.time_ns``) is faked, by the offset in a timestamp
file that the test rewrites while it runs (``FAKETIME_TIMESTAMP_FILE``, ``FAKETIME_NO_CACHE=1``):
``+0``, then ``+3600`` (a step forwards of an hour), then ``-7200`` (back by three hours). The
library comes from the PyPI package ``libfaketime`` (the ``test`` extra), else from Debian's
``faketime``; without either the tests are skipped.

What must hold (``gateway/clock.py``): frames are stamped on the monotonic clock, and UTC is
``mono + offset`` with the offset re-measured every status tick, so in the order the records were
written the monotonic stamps recovered from the recording (``log_time - offset``, with the offset
each ``/gateway/status`` carries) never go back; the UTC stamps follow each step exactly once, by
the injected amount, from the first status tick after it on; each step is one ``clock_step``
event with its ``delta_s``; nothing is lost or doubled; `gateway inspect` and `gateway replay`
work on the result.

Rotation by age is measured on the monotonic clock (a step neither cuts a file nor holds it
open), and `gateway inspect` shows the counters of the status last written (its monotonic
stamp and boot id order the statuses), not the one last in UTC.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from gateway.sim.ports import VirtualSerialPort, nmea_sentence
from tests.faults_common import (
    gateway,
    inspect_events,
    inspect_sensors,
    nmea_config,
    read_recording,
    run_cli,
    validate_schemas,
    write_all,
)

pytestmark = pytest.mark.timeout(120)

SEC = 1_000_000_000
DEBIAN_LIB = Path("/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1")


def faketime_lib() -> Path | None:
    """libfaketime's preload library: the PyPI package's bundled build, else Debian's."""
    spec = importlib.util.find_spec("libfaketime")
    if spec is not None and spec.origin is not None:
        p = Path(spec.origin).parent / "vendor" / "libfaketime" / "src" / "libfaketime.so.1"
        if p.is_file():
            return p
    return DEBIAN_LIB if DEBIAN_LIB.is_file() else None


@pytest.fixture(scope="module")
def faketime(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, str], Path]:
    """The environment that fakes a process's wall clock by the offset in the returned file."""
    lib = faketime_lib()
    if lib is None:
        pytest.skip("libfaketime not found: pip install -e '.[test]' (PyPI libfaketime) or "
                    "apt-get install faketime")
    offset_file = tmp_path_factory.mktemp("faketime") / "offset"
    offset_file.write_text("+0\n")
    env = {"LD_PRELOAD": str(lib), "FAKETIME_TIMESTAMP_FILE": str(offset_file),
           "FAKETIME_NO_CACHE": "1", "FAKETIME_DONT_FAKE_MONOTONIC": "1",
           # Without this, libfaketime rewrites the deadlines of pthread_cond_timedwait on
           # CLOCK_MONOTONIC (CPython's GIL hand-over among them) and the event loop then waits
           # up to a second for the GIL: frames read in bursts, a libfaketime artefact
           # (python-libfaketime sets it too).
           "FAKETIME_FORCE_MONOTONIC_FIX": "0"}
    # the library works here: the wall clock moves by the file's offset, the monotonic one not
    probe = ("import time; print(time.time_ns(), time.monotonic_ns(), flush=True); "
             f"open({str(offset_file)!r}, 'w').write('+3600\\n'); "
             "print(time.time_ns(), time.monotonic_ns())")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       env={**os.environ, **env}, timeout=30)
    assert r.returncode == 0, r.stderr
    (w0, m0), (w1, m1) = (map(int, ln.split()) for ln in r.stdout.split("\n")[:2])
    assert abs((w1 - w0) - (m1 - m0) - 3600 * SEC) < 0.1 * SEC, r.stdout
    offset_file.write_text("+0\n")
    return env, offset_file


def _set_offset(path: Path, text: str) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text + "\n")
    os.replace(tmp, path)  # atomic: the library never reads a half-written file


class HeadingTalker(threading.Thread):
    """HDT at 20 Hz (unique values) and a VTG + RMC epoch at 5 Hz with the real UTC time."""

    def __init__(self, gyro: VirtualSerialPort, gps: VirtualSerialPort) -> None:
        super().__init__(daemon=True)
        self.gyro, self.gps = gyro, gps
        self.stop = threading.Event()
        self.sent: list[tuple[int, bytes]] = []  # (real wall ns, sentence)
        self.sent_gps: list[bytes] = []

    def run(self) -> None:
        i = 0
        while not self.stop.is_set():
            s = nmea_sentence(f"HEHDT,{(10 + i * 0.3) % 360:.2f},T")
            self.sent.append((time.time_ns(), s))
            write_all(self.gyro, s)
            if i % 4 == 0:
                t = time.time()
                hms = time.strftime("%H%M%S", time.gmtime(t)) + f".{int(t * 100) % 100:02d}"
                date = time.strftime("%d%m%y", time.gmtime(t))
                for g in (nmea_sentence("GPVTG,12.0,T,,M,6.000,N,11.112,K,D"),
                          nmea_sentence(f"GPRMC,{hms},A,6325.0000,N,01024.0000,E,6.000,12.0,"
                                        f"{date},,,D")):
                    write_all(self.gps, g)
                    self.sent_gps.append(g)
            i += 1
            time.sleep(0.05)


def _run_with_steps(tmp_path: Path, env: dict[str, str], offset_file: Path, record: str,
                    steps: list[tuple[float, str]], end_s: float
                    ) -> tuple[HeadingTalker, list[tuple[int, int, int]], str]:
    """`gateway run` under faketime; at each (time, offset) the offset file is rewritten.
    Returns the talker, (real wall ns before, after, offset s) of each change, and the log."""
    gyro = VirtualSerialPort(tmp_path / "gyro", 38400)
    gps = VirtualSerialPort(tmp_path / "gps", 115200)
    gyro.plug()
    gps.plug()
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(nmea_config(
        {"gyro": (gyro, "expected_interval = 0.05\n"), "gps": (gps, "latency = 0.05\n")},
        '[sync]\nheading = "gyro"\nvelocity = "gps"\n'
        f'[record]\ndir = "rec"\nflush_interval = 0.2\n{record}\n[status]\ninterval = 0.25\n'))
    talker = HeadingTalker(gyro, gps)
    changes: list[tuple[int, int, int]] = []
    _set_offset(offset_file, "+0")
    try:
        with gateway(cfg, env) as gw:
            gw.wait_connected(2)
            t0 = time.monotonic()
            talker.start()
            for at, offset in steps:
                time.sleep(max(0.0, t0 + at - time.monotonic()))
                before = time.time_ns()
                _set_offset(offset_file, offset)
                changes.append((before, time.time_ns(), int(offset)))
            time.sleep(max(0.0, t0 + end_s - time.monotonic()))
            talker.stop.set()
            talker.join()
            time.sleep(0.4)
            gw.stop()
            log = gw.text()
    finally:
        talker.stop.set()
        gyro.unplug()
        gps.unplug()
    return talker, changes, log


@dataclass
class SteppedRun:
    dir: Path
    talker: HeadingTalker
    changes: list[tuple[int, int, int]]
    log: str


@pytest.fixture(scope="module")
def stepped(tmp_path_factory: pytest.TempPathFactory,
            faketime: tuple[dict[str, str], Path]) -> SteppedRun:
    """One run: the wall clock +1 h after 1.5 s, then -3 h (to -2 h) after 3 s; 4.5 s long."""
    d = tmp_path_factory.mktemp("stepped")
    env, offset_file = faketime
    talker, changes, log = _run_with_steps(d, env, offset_file, "rotate_minutes = 0",
                                           [(1.5, "+3600"), (3.0, "-7200")], 4.5)
    return SteppedRun(d, talker, changes, log)


def test_clock_stepped_forwards_and_backwards(stepped: SteppedRun) -> None:
    tmp_path, talker, changes, log = stepped.dir, stepped.talker, stepped.changes, stepped.log
    assert "Traceback" not in log and "failed" not in log, log
    injected = [0] + [off for _a, _b, off in changes]  # the wall clock's offset, s, in turn

    files = sorted((tmp_path / "rec").glob("*.mcap"))
    assert len(files) == 1  # rotation off: the steps do not start files
    rec = read_recording(files, write_order=True)
    assert not rec.truncated
    # nothing lost or doubled across the steps
    assert rec.raw["gyro"] == [s for _t, s in talker.sent]
    assert rec.raw["gps"] == talker.sent_gps

    # one clock_step event per step, by the injected amount
    steps = [(t, e) for t, e in rec.events if e["kind"] == "clock_step"]
    assert len(steps) == len(changes), steps
    for k, (_t, e) in enumerate(steps):
        assert abs(float(e["delta_s"]) - (injected[k + 1] - injected[k])) < 0.05, e  # type: ignore[arg-type]

    # Walk the records in the order they were written: each /gateway/status carries the offset
    # in force from then on (it is re-measured right before), so log_time - offset is the
    # monotonic stamp of each frame.
    offsets = [int(s["clock"]["offset_ns"]) for s in rec.statuses]  # type: ignore[index]
    base = offsets[0]  # the wall clock's own offset to monotonic, before any step

    def plateau(off: int) -> int:
        """Which injected offset (s) a measured one is."""
        k = min(range(len(injected)), key=lambda j: abs(off - base - injected[j] * SEC))
        assert abs(off - base - injected[k] * SEC) < 0.05 * SEC, (off - base) / SEC
        return k

    levels = [plateau(o) for o in offsets]
    assert levels == sorted(levels) and levels[-1] == len(changes)  # 0, then 1, then 2
    assert [int(s["clock"]["steps"]) for s in rec.statuses] == levels  # type: ignore[index]
    cur = offsets[0]
    sent = iter(talker.sent)
    last_mono = None
    level_of_frame = []
    for m in rec.ordered:
        if m.topic == "/gateway/status":
            cur = int(m.message["clock"]["offset_ns"])  # type: ignore[index]
        elif m.topic == "/raw/gyro":
            t_sent, s = next(sent)
            assert m.raw_bytes() == s
            mono = m.log_time_ns - cur
            # the monotonic stamps never go back (allowing for the offset's re-measurement
            # under the 5 ms step threshold)
            assert last_mono is None or mono >= last_mono - 5_000_000, (mono - last_mono) / SEC
            last_mono = mono
            k = plateau(cur)
            level_of_frame.append((t_sent, k))
            # the UTC stamp is the real receive time moved by the offset in force
            lag = m.log_time_ns - (t_sent + injected[k] * SEC)
            assert -0.02 * SEC < lag < 0.3 * SEC, (k, lag / SEC)
    assert next(sent, None) is None
    # every frame sent before a change is on the old offset; every frame from a status tick
    # after it (0.25 s, plus slack) on the new one: the UTC stamps follow each step once
    for k, (t_before, t_after, _off) in enumerate(changes, start=1):
        assert all(lv < k for t, lv in level_of_frame if t < t_before)
        assert all(lv >= k for t, lv in level_of_frame if t > t_after + 0.75 * SEC)
    # each clock_step event is stamped at its detection (the first status tick after the
    # change), on the new offset
    for (t, e), (t_before, _t_after, _off), k in zip(steps, changes, range(1, 3), strict=True):
        assert 0 <= t - (t_before + injected[k] * SEC) < 0.75 * SEC, (e, t - t_before)

    r = run_cli("inspect", str(files[0]))
    assert r.returncode == 0, r.stderr
    assert inspect_events(r.stdout).get("clock_step") == 2, r.stdout
    out = tmp_path / "replayed.mcap"
    r = run_cli("replay", str(files[0]), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert not read_recording([out]).truncated
    assert validate_schemas([files[0], out]) > 100


def test_inspect_shows_the_final_counters_after_a_backward_step(stepped: SteppedRun) -> None:
    _out, table = inspect_sensors(sorted((stepped.dir / "rec").glob("*.mcap")))
    assert table["gyro"]["frames"] == str(len(stepped.talker.sent))
    assert table["gps"]["frames"] == str(len(stepped.talker.sent_gps))


@pytest.mark.parametrize("step", [
    pytest.param([], id="no-step"),
    pytest.param([(0.5, "-7200")], id="back-2h"),
])
def test_rotation_by_time_survives_a_backward_step(
        tmp_path: Path, faketime: tuple[dict[str, str], Path], step: list[tuple[float, str]]
) -> None:
    """rotate_minutes = 0.03 (1.8 s): a run of 3 s or more gives two files or more, whatever
    the wall clock did (``no-step`` is the control; ``back-2h`` steps it back by 2 h after
    0.5 s)."""
    env, offset_file = faketime
    _talker, _changes, log = _run_with_steps(tmp_path, env, offset_file, "rotate_minutes = 0.03",
                                             step, 3.0)
    assert "Traceback" not in log, log
    files = sorted((tmp_path / "rec").glob("*.mcap"))
    assert len(files) >= 2, [f.name for f in files]
