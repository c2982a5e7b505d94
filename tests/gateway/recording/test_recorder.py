"""The MCAP recorder and the schemas: real files in tmp_path, read back through gateway.recording.

Covers the schema round trip (every message validates against the schema stored in its file),
rotation by size, by time and on request, the flush timer (a copy of the open file is salvageable),
a real SIGKILL, queue overflow, write errors, and the directory checks.
"""

from __future__ import annotations

import base64
import dataclasses
import errno
import io
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import jsonschema
import pytest
from mcap.reader import make_reader

from drivers.base import (
    DeviceTime,
    Heading,
    Motion,
    Position,
    Velocity,
    WaterSpeed,
    payload_dict,
)
from gateway.errors import RecorderError
from gateway.recording import (
    SCHEMAS,
    Recorder,
    dataclass_schema,
    encode_message,
    file_name,
    iter_messages,
    payload_types,
    read_file_metadata,
    schema_for_payload,
)
from gateway.samples import Record

ROOT = Path(__file__).resolve().parents[3]
T0 = 1_765_000_000_000_000_000  # 2025-12-06T05:46:40Z
NAME_RE = re.compile(r"^gateway_\d{8}T\d{6}\.\d{3}Z(_\d+)?\.mcap$")


def wait_until(cond: Callable[[], bool], timeout: float = 5.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.005)


class FakeClock:
    """A UTC clock the test moves by hand."""

    def __init__(self, t: int = T0) -> None:
        self.t = t

    def __call__(self) -> int:
        return self.t


def tick(i: int, topic: str = "/test/tick", t: int | None = None) -> Record:
    ts = T0 + i * 1_000_000 if t is None else t
    return Record(topic, "gateway.Event", ts, ts, {"kind": "tick", "n": i})


def numbers(paths: list[Path]) -> list[int]:
    return [int(m.message["n"]) for m in iter_messages(paths) if m.topic == "/test/tick"]


# ------------------------------------------------------------------------------------ schemas


def test_every_schema_is_valid_draft_2020_12() -> None:
    for name, schema in SCHEMAS.items():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["title"] == name
    for t in (Heading, Motion, Velocity, Position, DeviceTime):
        assert schema_for_payload(t) in SCHEMAS
    assert {"gateway.Raw", "gateway.RawCan", "gateway.Status", "gateway.Event"} <= set(SCHEMAS)


def test_payload_schemas_are_derived_from_the_dataclass_fields() -> None:
    pos = SCHEMAS["gateway.Position"]
    assert pos["required"] == ["lat_deg", "lon_deg"]
    assert pos["properties"]["alt_m"] == {"type": "number"}
    assert pos["properties"]["n_sat"] == {"type": "integer"}
    assert pos["properties"]["source"] == {"type": "string"}
    assert SCHEMAS["gateway.Heading"]["properties"]["magnetic"] == {"type": "boolean"}
    assert set(SCHEMAS["gateway.Motion"]["properties"]) == {
        f.name for f in dataclasses.fields(Motion)
    }
    assert set(payload_types()) >= {Heading, Motion, Velocity, Position, DeviceTime}

    @dataclasses.dataclass(frozen=True)
    class Waves:
        """A payload type added later."""

        hs_m: float
        tp_s: float | None = None
        omega_rad_s: tuple[float, ...] = ()
        steady: bool = False

    s = dataclass_schema(Waves)
    jsonschema.Draft202012Validator.check_schema(s)
    assert s["title"] == "gateway.Waves" and s["required"] == ["hs_m"]
    assert s["properties"]["omega_rad_s"] == {"type": "array", "items": {"type": "number"}}
    jsonschema.validate({"hs_m": 1.0, "omega_rad_s": [0.1, 0.2]}, s)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"tp_s": 1.0}, s)
    with pytest.raises(KeyError):
        schema_for_payload(Waves)


def sample_of_every_schema() -> list[Record]:
    t = T0
    msgs: list[tuple[str, str, dict[str, object]]] = [
        ("/raw/gps", "gateway.Raw", {"data": b"$GPHDT,123.4,T*00\r\n"}),
        ("/raw/n2k", "gateway.RawCan", {"id": 0x09F80103, "data": bytes(range(8))}),
        ("/gyro/heading", "gateway.Heading", payload_dict(Heading(123.4, -0.5))),
        ("/mru/motion", "gateway.Motion", payload_dict(Motion(0.1, 2.0, -1.0, valid=False))),
        ("/gps/velocity", "gateway.Velocity", payload_dict(Velocity(5.0, 90.0, 0.0, 5.0, 0.0))),
        ("/gps/position", "gateway.Position", payload_dict(Position(63.4, 10.4, 12.0, 4, 9, 0.8))),
        ("/gps/time", "gateway.DeviceTime", payload_dict(DeviceTime(T0, source="ZDA"))),
        ("/log/water_speed", "gateway.WaterSpeed", payload_dict(WaterSpeed(stw_m_s=5.1))),
        ("/nav/body_velocity", "gateway.BodyVelocity",
         {"u_m_s": 5.01, "v_m_s": -0.02, "sigma_u_m_s": 0.011, "sigma_v_m_s": 0.016,
          "heading_deg": 30.0, "rot_deg_s": 0.5, "delay_s": 0.3, "full_lever_arm": True}),
        ("/nav/gps_compass_delay", "gateway.GpsCompassDelay",
         {"delay_s": 0.3, "sigma_s": None, "observable": False, "status": "not observable",
          "estimated": False}),
        ("/nav/motion_ref", "gateway.MotionRef", {"roll_deg": 1.5, "pitch_deg": -0.5}),
        ("/waves/motion_rao", "gateway.WavesMotionRao",
         {"hs_m": 2.01, "tp_s": 12.0, "wp_rad_s": 0.523, "rel_dir_deg": 150.0,
          "dir_to_deg": 180.0, "dir_from_deg": 0.0, "omega_rad_s": [0.5, 0.53],
          "spectrum_m2_s": [1.2, None], "window_start_ns": 1, "window_end_ns": 2,
          "steady": True, "heading_deg": 30.0, "method": "gateway", "misfit": 0.01,
          "confidence": 0.9, "n_windows": 8}),
        ("/waves/gps_velocity", "gateway.WavesGpsVelocity",
         {"current_speed_m_s": 0.5, "current_dir_to_deg": 45.0, "hs_m": 1.9,
          "components": [{"period_s": 11.0, "amplitude_m": 0.7, "height_m": 1.4,
                          "rel_dir_deg": -130.0, "dir_from_deg": 20.0,
                          "sigma_amplitude_m": 0.01}],
          "current_observable": True, "water_speed_source": "model", "steady": True,
          "flags": [], "window_start_ns": 1, "window_end_ns": 2}),
        ("/waves/sea_state", "gateway.WavesSeaState",
         {"hs_m": 1.95, "sigma_hs_m": 0.1, "tp_s": 11.0, "sigma_tp_s": 0.4, "wp_rad_s": 0.571,
          "sigma_wp_rad_s": 0.02, "rel_dir_deg": 150.0, "dir_to_deg": 180.0,
          "dir_from_deg": 0.0, "sigma_dir_deg": 4.0, "heading_deg": 30.0,
          "omega_rad_s": [0.5, 0.53], "spectrum_m2_s": [1.2, None],
          "spectrum_source": "motion_rao", "sources": ["motion_rao", "gps_velocity"],
          "weights": {"hs": {"motion_rao": 0.6, "gps_velocity": 0.4},
                      "wp": {"motion_rao": 0.5, "gps_velocity": 0.5},
                      "dir": {"motion_rao": 1.0, "gps_velocity": 0.0}},
          "inputs": {"motion_rao": {"hs_m": 2.01, "sigma_hs_m": 0.13, "window_end_ns": 2}},
          "steady": True, "ambiguous": False, "flags": ["dir_disagree"], "resolved": [],
          "alternatives": [], "window_start_ns": 1, "window_end_ns": 2, "gps_component": 0}),
        ("/waves/lag_calibration", "gateway.LagCalibration",
         {"t_lon_s": 25.0, "t_lat_s": 19.0, "sigma_t_lon_s": 3.0, "sigma_t_lat_s": 2.5,
          "t_common_s": 22.0, "sigma_t_common_s": 2.0, "split": True, "valid": True,
          "n_windows": 12, "weight": 4.5, "dispersion": 1.1, "flags": [], "applied": True,
          "t_lon_auto": True, "t_lat_auto": True, "t_lon_used_s": 25.0, "t_lat_used_s": 19.0,
          "window_end_ns": 2}),
        ("/nav/time_offset", "gateway.TimeOffset",
         {"status": "tracking", "verdict": "ok", "raw_offset_s": 0.001, "n_used": 5,
          "rejected": 0, "offset_s": 0.001}),
        (
            "/gateway/status",
            "gateway.Status",
            {
                "sensors": {
                    "gps": {
                        "frames": 10,
                        "bytes": 700,
                        "checksum_errors": 1,
                        "resyncs": 0,
                        "gaps": 0,
                        "reconnects": 0,
                        "connected": True,
                        "last_frame_age_s": 0.1,
                        "garbage_bytes": 3,
                        "by_kind": {"GPHDT": 10},
                    },
                    "mru": {"frames": 0, "connected": False, "last_frame_age_s": None},
                },
                "recorder": {"recording": True, "dropped": 0, "current_path": "x.mcap"},
                "bus": {"records": {"dropped": 0}},
                "clock": {"offset_ns": 12},
            },
        ),
        (
            "/gateway/events",
            "gateway.Event",
            {"kind": "clock_step", "detail": "moved", "delta_s": 0.25},
        ),
        ("/gateway/events", "gateway.Event", {"kind": "disconnected", "sensor": "gps"}),
    ]
    return [Record(topic, schema, t + i, t + i, m) for i, (topic, schema, m) in enumerate(msgs)]


def test_round_trip_of_every_schema_validates_against_the_schema_in_the_file(
    tmp_path: Path,
) -> None:
    from gateway.sim.truth import TRUTH_SCHEMAS

    records = sample_of_every_schema()
    # the simulator's truth messages are validated against their schemas in tests/gateway/sim
    assert {r.schema for r in records} == set(SCHEMAS) - set(TRUTH_SCHEMAS)
    rec = Recorder(tmp_path, utc_now_ns=FakeClock())
    rec.start()
    rec.declare("/raw/gps", "gateway.Raw", {"driver": "nmea0183", "config": '{"baudrate": 4800}'})
    rec.submit(records)
    rec.close()
    [path] = rec.stats.files_written
    got = list(iter_messages(path))
    assert len(got) == len(records)
    for r, m in zip(records, got, strict=True):
        assert (m.topic, m.schema, m.log_time_ns, m.publish_time_ns) == (
            r.topic,
            r.schema,
            r.log_time_ns,
            r.publish_time_ns,
        )
        assert m.channel.schema == SCHEMAS[r.schema]
        assert m.channel.schema_encoding == "jsonschema"
        assert m.channel.message_encoding == "json"
        assert m.channel.schema is not None
        jsonschema.Draft202012Validator(m.channel.schema).validate(m.message)
    assert got[0].metadata == {"driver": "nmea0183", "config": '{"baudrate": 4800}'}
    assert got[0].raw_bytes() == b"$GPHDT,123.4,T*00\r\n"
    assert got[1].message["id"] == 0x09F80103 and got[1].raw_bytes() == bytes(range(8))
    assert got[2].metadata == {}  # undeclared: registered on its first message


def test_complete_file_opens_with_the_mcap_library_reader(tmp_path: Path) -> None:
    with Recorder(tmp_path, utc_now_ns=FakeClock()) as rec:
        rec.submit(sample_of_every_schema())
    [path] = rec.stats.files_written
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(sample_of_every_schema())
        assert summary.chunk_indexes and summary.chunk_indexes[0].compression == "zstd"
        assert sum(1 for _ in reader.iter_messages()) == len(sample_of_every_schema())


def test_encoding_bytes_nan_and_mappings() -> None:
    from types import MappingProxyType

    out = encode_message({"data": b"\x00\xff", "x": math.nan, "inf": [1.0, math.inf], "t": (1, 2)})
    assert out == b'{"data":"AP8=","x":null,"inf":[1.0,null],"t":[1,2]}'
    assert encode_message({"m": MappingProxyType({"a": 1})}) == b'{"m":{"a":1}}'
    with pytest.raises(TypeError):
        encode_message({"o": object()})


# ------------------------------------------------------------------------------- files, names


def test_file_name_carries_the_utc_start() -> None:
    assert file_name("gateway", T0) == "gateway_20251206T054640.000Z.mcap"
    assert file_name("x", T0 + 123_456_789, 2) == "x_20251206T054640.123Z_2.mcap"


def test_file_metadata_and_declared_channels_are_in_every_file(tmp_path: Path) -> None:
    clock = FakeClock()
    meta = {
        "gateway.config": {"toml": "[vessel]\nname = 'x'\n", "path": "/etc/g.toml", "version": "1"}
    }
    rec = Recorder(tmp_path, file_metadata=meta, utc_now_ns=clock, flush_s=0.05)
    rec.start()
    rec.declare("/raw/gps", "gateway.Raw", {"driver": "nmea0183"})
    rec.submit([Record("/raw/gps", "gateway.Raw", T0, T0, {"data": b"a"})])
    rec.rotate()
    rec.submit([Record("/raw/gps", "gateway.Raw", T0 + 1, T0 + 1, {"data": b"b"})])
    rec.close()
    files = rec.stats.files_written
    assert len(files) == 2
    for i, p in enumerate(files):
        md = read_file_metadata(p)
        assert md["gateway.config"] == meta["gateway.config"]
        assert md["gateway.recording"]["segment"] == str(i)
        [m] = list(iter_messages(p))
        assert m.metadata == {"driver": "nmea0183"}
    assert read_file_metadata(files[1])["gateway.recording"]["previous"] == files[0].name


# ----------------------------------------------------------------------------------- rotation


def test_rotation_by_size_gives_unique_names_and_loses_nothing(tmp_path: Path) -> None:
    # A clock that never moves: every file starts in the same millisecond and needs a suffix.
    rec = Recorder(
        tmp_path, rotate_bytes=6000, rotate_s=None, chunk_size=1500, utc_now_ns=FakeClock()
    )
    rec.start()
    n = 2000
    for i in range(0, n, 20):
        rec.submit([tick(j) for j in range(i, i + 20)])
    rec.close()
    files = rec.stats.files_written
    assert len(files) >= 4
    assert all(NAME_RE.match(p.name) for p in files)
    assert len({p.name for p in files}) == len(files)
    assert files[1].name.endswith("Z_1.mcap")
    assert sorted(tmp_path.iterdir()) == sorted(files)
    assert numbers(files) == list(range(n))  # exactly once, in order, across the files
    assert numbers(list(reversed(files))) == list(range(n))  # merged whatever the order given
    assert rec.stats.messages_written == n and rec.stats.dropped == 0
    assert rec.stats.bytes_written == sum(p.stat().st_size for p in files)


def test_rotation_by_time_names_each_file_by_its_start(tmp_path: Path) -> None:
    clock = FakeClock()
    rec = Recorder(tmp_path, rotate_s=10.0, rotate_bytes=None, utc_now_ns=clock,
                   mono_now_ns=clock, flush_s=0.05)
    rec.start()
    for k in range(3):
        if k:
            clock.t += 11_000_000_000
        rec.submit([tick(10 * k + j) for j in range(10)])
        wait_until(lambda k=k: rec.stats.messages_written == 10 * (k + 1))  # type: ignore[misc]
    rec.close()
    files = rec.stats.files_written
    assert [p.name for p in files] == [
        "gateway_20251206T054640.000Z.mcap",
        "gateway_20251206T054651.000Z.mcap",
        "gateway_20251206T054702.000Z.mcap",
    ]
    assert [numbers([p]) for p in files] == [
        list(range(0, 10)),
        list(range(10, 20)),
        list(range(20, 30)),
    ]


def test_rotate_from_another_thread_loses_nothing(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, utc_now_ns=time.time_ns, flush_s=0.02)
    rec.start()
    n = 6000

    def produce() -> None:
        for i in range(0, n, 6):
            rec.submit([tick(j) for j in range(i, i + 6)])
            if i % 600 == 0:
                time.sleep(0.005)

    def rotate() -> None:
        for _ in range(5):
            time.sleep(0.01)
            rec.rotate()

    threads = [threading.Thread(target=produce), threading.Thread(target=rotate)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    rec.close()
    files = rec.stats.files_written
    assert len(files) == 6
    assert numbers(files) == list(range(n))
    assert rec.stats.dropped == 0


# ------------------------------------------------------------------------------ crash safety


def test_flush_timer_leaves_a_salvageable_file_on_disk(tmp_path: Path) -> None:
    rec = Recorder(tmp_path / "rec", flush_s=0.1)
    rec.start()
    try:
        rec.submit([tick(i) for i in range(50)])
        time.sleep(0.25)  # ~2 x flush_s
        rec.submit([tick(i) for i in range(50, 60)])  # may or may not be flushed yet
        path = rec.stats.current_path
        assert path is not None
        copy = tmp_path / "crash.mcap"
        copy.write_bytes(path.read_bytes())  # the file as a crash would leave it
    finally:
        rec.close()
    stream = iter_messages(copy)
    got = [int(m.message["n"]) for m in stream]
    assert got[:50] == list(range(50))
    assert got == list(range(len(got)))
    assert stream.files[0].truncated and stream.files[0].error is not None
    assert "gateway.recording" in read_file_metadata(copy)


CHILD = r"""
import sys, time
from pathlib import Path
from gateway.recording import Recorder
from gateway.samples import Record
rec = Recorder(Path(sys.argv[1]), flush_s=0.5)
rec.start()
rec.declare("/raw/tick", "gateway.Raw", {"driver": "test"})
print("ready", flush=True)
n = 0
due = time.monotonic()
while True:
    n += 1
    t = time.time_ns()
    rec.submit([Record("/raw/tick", "gateway.Raw", t, t, {"data": str(n).encode()})])
    print(n, time.time(), flush=True)
    due += 0.01
    time.sleep(max(0.0, due - time.monotonic()))
"""


def test_sigkill_loses_at_most_the_last_second(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=env,
    )
    assert proc.stdout is not None
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("ready"):
                ready.set()
            else:
                lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert ready.wait(20), proc.stderr.read() if proc.stderr else ""
        time.sleep(2.0)
        t_kill = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(5)
    assert proc.returncode == -signal.SIGKILL
    # Only whole lines: the kill can cut the child's last line anywhere ("1234 176500" parses).
    submitted = [(int(a), float(b)) for a, b in (ln.split() for ln in lines if ln.endswith("\n"))]
    assert len(submitted) > 150  # ~100 msg/s for ~2 s
    must_have = {n for n, t in submitted if t <= t_kill - 1.0}
    [path] = list(tmp_path.glob("*.mcap"))
    stream = iter_messages(path)
    got = [int(m.raw_bytes()) for m in stream]
    assert stream.files[0].truncated  # no summary: it was killed
    assert got == list(range(1, len(got) + 1))  # a prefix, in order, nothing twice
    assert must_have <= set(got), (max(must_have), len(got))


class _FullDisk(io.FileIO):
    """A file whose writes fail with ENOSPC while ``full`` is set (class-wide)."""

    full = False

    def write(self, b: Any) -> int:
        if _FullDisk.full:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(b)


class _FlakyRecorder(Recorder):
    def _open_stream(self, path: Path) -> IO[bytes]:
        return io.BufferedWriter(_FullDisk(path, "x"))


def test_disk_full_is_counted_and_recording_resumes(tmp_path: Path) -> None:
    _FullDisk.full = False
    rec = _FlakyRecorder(tmp_path, flush_s=0.02, retry_s=0.1)
    rec.start()
    try:
        header = rec.stats.bytes_written  # the file's header and metadata, flushed by start()
        rec.submit([tick(i) for i in range(10)])
        wait_until(lambda: rec.stats.messages_written == 10)
        # flushed by the timer (bytes_written moves at each flush): wait for it, not a fixed time
        wait_until(lambda: rec.stats.bytes_written > header)
        _FullDisk.full = True
        rec.submit([tick(i) for i in range(10, 20)])
        wait_until(lambda: rec.stats.write_errors >= 1 and not rec.stats.recording)
        st = rec.stats
        assert st.last_error is not None and "No space" in st.last_error
        assert st.dropped == 10 and st.messages_written == 10
        rec.submit([tick(i) for i in range(20, 30)])  # queued while the disk is full
        time.sleep(0.3)  # a few retries fail
        assert not rec.stats.recording
        _FullDisk.full = False
        wait_until(lambda: rec.stats.recording)
        rec.submit([tick(i) for i in range(30, 40)])
        wait_until(lambda: rec.stats.messages_written == 30)
    finally:
        _FullDisk.full = False
        rec.close()
    st = rec.stats
    assert st.write_errors >= 2  # the failed flush, then at least one failed retry
    assert st.dropped == 10
    assert numbers(st.files_written) == list(range(10)) + list(range(20, 40))


# -------------------------------------------------------------------------- directory checks


def test_directory_that_cannot_be_created_or_written_raises(tmp_path: Path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    for bad in (afile / "rec", afile, tmp_path / "missing" / "rec"):
        rec = Recorder(bad)
        with pytest.raises(RecorderError, match=re.escape(str(bad))):
            rec.start()
        rec.close()
    if Path("/proc/self").is_dir():  # not writable even for root
        with pytest.raises(RecorderError, match="/proc/gateway-recordings"):
            Recorder(Path("/proc/gateway-recordings")).start()


def test_directory_is_created_when_its_parent_exists(tmp_path: Path) -> None:
    with Recorder(tmp_path / "new") as rec:
        assert rec.stats.recording
    assert (tmp_path / "new").is_dir() and len(rec.stats.files_written) == 1


# ---------------------------------------------------------------------------- queue and close


def test_queue_overflow_drops_whole_batches_and_never_blocks(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, queue_size=100)  # not started: nothing drains the queue
    worst = 0.0
    for k in range(15):
        t = time.perf_counter()
        rec.submit([tick(10 * k + j) for j in range(10)])
        worst = max(worst, time.perf_counter() - t)
    assert worst < 0.01
    assert rec.stats.queue_depth == 100 and rec.stats.dropped == 50
    rec.start()
    rec.close()
    assert rec.stats.messages_written == 100
    assert numbers(rec.stats.files_written) == list(range(100))


class _SlowDisk(io.FileIO):
    """A file whose every write takes ``delay_s`` (a disk that cannot keep up)."""

    delay_s = 0.02

    def write(self, b: Any) -> int:
        time.sleep(self.delay_s)
        return super().write(b)


class _SlowRecorder(Recorder):
    """Writes through a :class:`_SlowDisk` of ``disk_delay_s`` per write."""

    disk_delay_s = 0.02

    def _open_stream(self, path: Path) -> IO[bytes]:
        f = _SlowDisk(path, "x")
        f.delay_s = self.disk_delay_s
        return f


def test_overflow_while_running_counts_every_record(tmp_path: Path) -> None:
    # Small chunks: they fill while the writer thread is stuck writing, batches queue up behind
    # them, and past queue_size they are dropped; submit never waits for the disk.
    rec = _SlowRecorder(tmp_path, queue_size=500, chunk_size=4000)
    rec.start()
    worst = 0.0
    total = 0
    for _k in range(300):
        batch = [tick(total + j) for j in range(50)]
        t = time.perf_counter()
        rec.submit(batch)
        worst = max(worst, time.perf_counter() - t)
        total += 50
    rec.close()
    st = rec.stats
    assert worst < 0.01
    assert st.dropped > 0 and st.messages_written + st.dropped == total
    assert len(numbers(st.files_written)) == st.messages_written
    assert st.queue_depth == 0


def test_caught_up_batches_go_to_the_open_chunk_at_once_and_nothing_overtakes_the_queue(
        tmp_path: Path) -> None:
    # Once the writer thread has caught up, submit() adds a batch to the open chunk itself: it is
    # counted as written when submit() returns, before any wake-up of the writer thread.
    rec = Recorder(tmp_path, flush_s=0.02)
    rec.start()
    f = rec._file
    assert f is not None
    wait_until(lambda: f.inline)
    rec.submit([tick(0), tick(1)])
    assert rec.stats.messages_written == 2 and rec.stats.queue_depth == 0
    # A channel declared now comes before the next batch, which goes to it.
    rec.declare("/raw/x", "gateway.Raw", {"driver": "nmea0183"})
    rec.submit([Record("/raw/x", "gateway.Raw", T0, T0, {"data": b"$X*00\r\n"})])
    rec.close()
    msgs = list(iter_messages(rec.stats.files_written))
    assert [m.metadata for m in msgs if m.topic == "/raw/x"] == [{"driver": "nmea0183"}]
    # With small chunks on a slow disk, batches switch between the open chunk (writer caught
    # up) and the queue (a chunk full, the writer busy writing it) all the time: each record
    # is still written once, in submission order (one log time for all: reading keeps the write
    # order of ties, where it would otherwise sort by log time).
    rec = _SlowRecorder(tmp_path / "slow", chunk_size=1500, flush_s=0.01, queue_size=10**6)
    rec.disk_delay_s = 0.003
    rec.start()
    total = 0
    queued = 0
    for k in range(200):
        rec.submit([tick(total + j, t=T0) for j in range(7)])
        total += 7
        queued += rec.stats.queue_depth > 0
        if k % 20 == 0:
            time.sleep(0.02)
    rec.close()
    st = rec.stats
    assert 0 < queued < 200
    assert st.dropped == 0 and st.messages_written == total
    assert numbers(st.files_written) == list(range(total))


class _DrowsyEvent(threading.Event):
    """The writer thread's wake-up event, whose every wait starts with a short sleep."""

    def wait(self, timeout: float | None = None) -> bool:
        time.sleep(0.002)
        return super().wait(timeout)


def test_a_drain_cut_short_by_the_flush_timer_lets_no_batch_overtake_the_queue(
        tmp_path: Path) -> None:
    # The writer leaves its drain for the flush timer with batches still queued (a flush
    # interval shorter than a disk write): it must not let submit() add in place again until
    # the queue is empty, or a later batch lands before the queued ones.
    rec = _SlowRecorder(tmp_path, chunk_size=1500, flush_s=0.001, queue_size=10**6)
    rec.disk_delay_s = 0.002
    rec._wake = _DrowsyEvent()  # the writer descheduled between two turns: submit() runs then
    rec.start()
    total = 0
    for _k in range(600):
        rec.submit([tick(total + j, t=T0) for j in range(7)])
        total += 7
        time.sleep(0.0003)  # a steady stream: batches arrive while the writer is between turns
    rec.close()
    st = rec.stats
    assert st.dropped == 0 and st.messages_written == total
    assert numbers(st.files_written) == list(range(total))


def test_close_is_idempotent_and_submit_after_close_is_counted(tmp_path: Path) -> None:
    rec = Recorder(tmp_path)
    rec.start()
    rec.submit([tick(0)])
    rec.close()
    rec.close()
    rec.submit([tick(1)])
    st = rec.stats
    assert not st.recording and st.current_path is None and st.dropped == 1
    stream = iter_messages(st.files_written)
    assert numbers(st.files_written) == [0]
    list(stream)
    assert stream.files[0].complete
    with pytest.raises(RecorderError):
        rec.start()
    never = Recorder(tmp_path / "never")
    never.close()
    never.close()
    assert not (tmp_path / "never").exists()


def test_status_dict_validates_against_the_status_schema(tmp_path: Path) -> None:
    with Recorder(tmp_path) as rec:
        rec.submit([tick(0)])
    status = {"sensors": {}, "recorder": rec.stats.as_dict()}
    jsonschema.validate(status, SCHEMAS["gateway.Status"])


def test_base64_in_file_is_standard_base64(tmp_path: Path) -> None:
    data = bytes(range(256))
    with Recorder(tmp_path) as rec:
        rec.submit([Record("/raw/x", "gateway.Raw", T0, T0, {"data": data})])
    [m] = list(iter_messages(rec.stats.files_written))
    assert m.message["data"] == base64.b64encode(data).decode()


def test_bytes_written_and_current_path(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, flush_s=0.02)
    rec.start()
    rec.submit([tick(i) for i in range(100)])
    wait_until(lambda: rec.stats.messages_written == 100)
    st = rec.stats
    assert st.current_path == st.files_written[-1] and st.recording
    rec.close()
    assert rec.stats.bytes_written == st.files_written[-1].stat().st_size


def test_bad_records_are_dropped_and_counted_not_fatal(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, flush_s=0.02, retry_s=0.05)
    rec.start()
    try:
        rec.submit(
            [
                tick(0),
                Record("/x", "gateway.Event", 1.5, 2, {"kind": "float time"}),  # type: ignore[arg-type]
                Record("/x", "gateway.Event", -1, 2, {"kind": "negative time"}),
                Record("/x", "gateway.Event", T0, T0, {"kind": object()}),
                tick(1),
            ]
        )
        wait_until(lambda: rec.stats.messages_written == 2)
        assert rec.stats.encode_errors == 3 and rec.stats.dropped == 3
        time.sleep(0.1)  # flushed by the timer
        # A record mcap chokes on (an upstream bug): the file is abandoned, not the thread.
        rec.submit([Record(None, "gateway.Event", T0, T0, {"kind": "x"})])  # type: ignore[arg-type]
        wait_until(lambda: rec.stats.write_errors == 1)
        rec.submit([tick(2)])
        wait_until(lambda: rec.stats.recording and rec.stats.messages_written >= 1)
    finally:
        rec.close()
    files = rec.stats.files_written
    assert len(files) == 2
    assert rec.stats.queue_depth == 0
    assert numbers(files) == [0, 1, 2]


# ------------------------------------------------------------------------ chunks and counters


def test_chunks_close_at_the_chunk_size_and_the_mcap_reader_checks_them(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, chunk_size=3000, utc_now_ns=FakeClock())
    rec.start()
    rec.declare("/raw/gps", "gateway.Raw", {"driver": "nmea0183"})
    raw = [Record("/raw/gps", "gateway.Raw", T0 + i, T0 + i, {"data": b"$GPHDT,%d.0,T*00\r\n" % i})
           for i in range(500)]
    for i in range(0, 500, 50):
        rec.submit([x for j in range(i, i + 50) for x in (raw[j], tick(j))])
    rec.close()
    [path] = rec.stats.files_written
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 1000
        assert len(summary.chunk_indexes) > 10
        # a chunk is closed by the first message that takes it to chunk_size
        assert all(c.uncompressed_size < 3000 + 200 for c in summary.chunk_indexes)
        got = [(c.topic, m.sequence) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert got == [x for j in range(500) for x in (("/raw/gps", j + 1), ("/test/tick", j + 1))]
    msgs = list(iter_messages(path))
    assert [m.raw_bytes() for m in msgs if m.topic == "/raw/gps"] == [
        r.message["data"] for r in raw]


def test_disk_full_at_a_chunk_flush_inside_a_batch_loses_only_what_it_says(tmp_path: Path) -> None:
    _FullDisk.full = False
    rec = _FlakyRecorder(tmp_path, chunk_size=2000, flush_s=5.0, retry_s=0.05)
    rec.start()
    try:
        rec.submit([tick(i) for i in range(100)])
        wait_until(lambda: rec.stats.messages_written == 100)
        _FullDisk.full = True
        rec.submit([tick(i) for i in range(100, 400)])  # flushes at chunk_size fail half-way
        wait_until(lambda: rec.stats.write_errors >= 1)
        _FullDisk.full = False
        wait_until(lambda: rec.stats.recording)
    finally:
        _FullDisk.full = False
        rec.close()
    st = rec.stats
    assert st.queue_depth == 0
    assert st.messages_written + st.dropped == 400
    got = numbers(st.files_written)
    assert len(got) == st.messages_written
    # what reached the disk before it filled: a prefix (the chunks flushed at chunk_size)
    assert got == list(range(len(got))) and len(got) >= 60
