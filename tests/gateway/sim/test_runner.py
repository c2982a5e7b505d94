"""The real-time simulator on real ptys, read by the real gateway in the same process.

Device-level checks run without real time (the transmission schedule: latency, delay, UART
queueing, faults, chunking). Then one ~5 s run: the gateway (``gateway.daemon.Gateway``) reads
three devices and records; a fourth, slow device is read directly to see its bytes arrive spread
over the sentence's transmission time. Checked: rates, stamps (latency, the bytes of an epoch's
sentences following each other at the baud rate), values against the physics at the measurement
times (latency and delay accounted), the injected faults in the gateway's counters and events,
and the truth file.
"""

from __future__ import annotations

import asyncio
import itertools
import math
import os
import select
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from drivers.nmea0183 import make_driver
from gateway.config import parse_config
from gateway.daemon import Gateway
from gateway.recording import iter_messages
from gateway.sim.devices import DeviceSim, SimModel
from gateway.sim.runner import SimRunner, Simulation
from gateway.sim.scenario import Scenario, demo_scenario, parse_scenario

pytestmark = pytest.mark.timeout(120)

ROOT = Path(__file__).resolve().parents[3]

SCENARIO = """\
seed = 7
wave_components = 120

[[sea]]
hs = 2.5
tp = 8.0
dir_to_deg = 150.0

[vessel]
speed_m_s = 5.0
current_speed_m_s = 0.5
current_dir_to_deg = 80.0
rate_of_turn_deg_s = 3.0
turn_accel_deg_s2 = 3.0

[[vessel.heading]]
t = 0
heading_deg = 10.0

[[vessel.heading]]
t = 0.5
heading_deg = 100.0

[[devices]]
name = "gyro"
formats = ["HDT", "ROT"]
rate_hz = 10
baudrate = 38400
latency_s = 0.02
delay_s = 0.3
noise = { heading_deg = 0.02, rot_deg_s = 0.01 }

[[devices]]
name = "gps"
formats = ["RMC", "VTG", "GGA", "ZDA"]
rate_hz = 5
format_rate_hz = { ZDA = 1 }
baudrate = 115200
lever_arm = [-4.5, 1.2, -12.0]
latency_s = 0.05
noise = { velocity_m_s = 0.01 }

[[devices]]
name = "mru"
formats = ["PASHR"]
rate_hz = 10
baudrate = 115200
lever_arm = [3.0, 0.5, 1.5]
latency_s = 0.005
noise = { heave_m = 0.01, roll_deg = 0.01, pitch_deg = 0.01 }

[[devices]]
name = "slow"
formats = ["HDT"]
rate_hz = 4
baudrate = 4800
latency_s = 0.01

[[faults]]
t = 3.02
device = "gyro"
kind = "checksum"
count = 3

[[faults]]
t = 3.13
device = "gps"
kind = "garbage"
count = 2
length = 20

[[faults]]
t = 3.0
device = "mru"
kind = "unplug"
duration = 1.0

[[faults]]
t = 4.0
device = "gps"
kind = "stop"
duration = 0.6
"""

RUN_S = 5.6  # simulated seconds the live test runs (faults from 3 s)
CLEAN = (0.3, 2.95)  # window without faults, for rates and values


def scenario() -> Scenario:
    return parse_scenario(SCENARIO, "<test scenario>", base=ROOT)


# --- the schedule, without real time -----------------------------------------------------------


def test_schedule_latency_queueing_and_chunk_invariance() -> None:
    sc = scenario()
    whole = Simulation(sc, 0, 6.0)
    a = whole.next_chunk(10.0)
    pieces = Simulation(sc, 0, 6.0)
    parts: dict[str, list[object]] = {d.name: [] for d in sc.devices}
    while not pieces.done:
        ch = pieces.next_chunk(0.37)
        for k, v in ch.transmissions.items():
            parts[k] += v
    assert parts == a.transmissions  # same bytes, same times, however the run is cut

    gyro = [t for t in a.transmissions["gyro"] if t.kind != "garbage"]
    byte = 10.0 / 38400
    for hdt_tx, rot_tx in zip(gyro[::2], gyro[1::2], strict=True):
        assert hdt_tx.kind == "HDT" and rot_tx.kind == "ROT"
        assert hdt_tx.t_s == pytest.approx(hdt_tx.t_epoch_s + 0.02, abs=1e-12)
        # ROT queued behind HDT on the line
        assert rot_tx.t_s == pytest.approx(hdt_tx.t_s + len(hdt_tx.data) * byte, abs=1e-12)
    kinds = [t.kind for t in a.transmissions["gps"]]
    # the stop eats the epochs at 4.0, 4.2, 4.4 (ZDA at 4.0 with them)
    assert kinds.count("ZDA") == 6 - 1 and kinds.count("RMC") == 30 - 3
    assert kinds.count("garbage") == 2
    assert sum(t.corrupt for t in a.transmissions["gyro"]) == 3
    assert [t.corrupt for t in gyro if t.t_epoch_s >= 3.02][:4] == [True, True, True, False]
    bursts = [t for t in a.transmissions["gps"] if t.kind == "garbage"]
    assert all(len(b.data) == 20 and not set(b.data) & set(b"$!\r\n") for b in bursts)
    # one line each: a transmission starts when the previous one's last byte is out
    for d in sc.devices:
        txs = a.transmissions[d.name]
        for x, y in itertools.pairwise(txs):
            assert y.t_s >= x.t_s + len(x.data) * 10.0 / d.baudrate - 1e-12, d.name
    assert [e.plugged for e in whole.port_events] == [False, True]


def _value(sentence: bytes, name: str) -> float:
    """Field ``name`` of the first payload the real driver decodes from ``sentence``."""
    d = make_driver({})
    return float(getattr(d.decode(d.feed(sentence, 0)[0])[0], name))


def test_gyro_data_lag_by_its_delay_and_gps_sees_the_lever_arm() -> None:
    text = SCENARIO.replace("noise = { heading_deg = 0.02, rot_deg_s = 0.01 }", "")
    sc = parse_scenario(text.replace("noise = { velocity_m_s = 0.01 }", ""), "<t>", base=ROOT)
    model = SimModel(sc)
    gyro = DeviceSim(sc.device("gyro"), 0, model, (), 0)
    gps = DeviceSim(sc.device("gps"), 1, model, (), 0)
    txs = gyro.advance(4.0)
    hdt = [t for t in txs if t.kind == "HDT"]
    te = np.array([t.t_epoch_s for t in hdt])
    got = np.array([_value(t.data, "heading_deg") for t in hdt])
    want = model.motion(te - 0.3).heading_deg
    assert np.max(np.abs(got - want)) <= 0.005 + 1e-9
    # without the delay it would be 3 deg/s x 0.3 s off in the turn
    assert np.max(np.abs(got - model.motion(te).heading_deg)) > 0.8
    vtg = [t for t in gps.advance(4.0) if t.kind == "VTG"]
    te = np.array([t.t_epoch_s for t in vtg])
    sog = np.array([_value(t.data, "sog_m_s") for t in vtg])
    sm = model.motion(te).sensor_motion(sc.device("gps").lever_arm)
    assert np.max(np.abs(sog - np.hypot(sm.vn_m_s, sm.ve_m_s))) <= 0.0005 * 1852 / 3600 + 1e-9
    vm = model.motion(te)
    ref = np.hypot(vm.vn_m_s, vm.ve_m_s)
    assert np.max(np.abs(sog - ref)) > 0.05  # the antenna 12 m up moves with roll and pitch


# --- live ---------------------------------------------------------------------------------------


def _read_raw(path: Path, stop: threading.Event, out: list[tuple[int, bytes]]) -> None:
    """Read a port directly, stamping every read."""
    fd = os.open(path, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        while not stop.is_set():
            r, _w, _x = select.select([fd], [], [], 0.05)
            if r:
                t = time.monotonic_ns()
                try:
                    data = os.read(fd, 4096)
                except BlockingIOError:
                    continue
                out.append((t, data))
    finally:
        os.close(fd)


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    tmp = tmp_path_factory.mktemp("live")
    sc = scenario()
    runner = SimRunner(sc, tmp / "dev", truth_path=tmp / "truth.mcap",
                       start_utc_ns=time.time_ns() + 600_000_000)
    runner.start()
    cfg_text = "\n".join(
        f'[[sensors]]\nname = "{d.name}"\ndriver = "nmea0183"\nport = "{runner.paths()[d.name]}"\n'
        f"baudrate = {d.baudrate}\nlever_arm = {list(d.lever_arm)}\nlatency = {d.latency_s}\n"
        for d in sc.devices if d.name != "slow")
    cfg_text += '\n[record]\ndir = "rec"\nflush_interval = 0.2\n[status]\ninterval = 0.5\n'
    cfg = parse_config(cfg_text, str(tmp / "gateway.toml"))
    raw: list[tuple[int, bytes]] = []
    raw_stop = threading.Event()
    reader = threading.Thread(target=_read_raw, args=(runner.paths()["slow"], raw_stop, raw))
    reader.start()

    async def main() -> Gateway:
        gw = Gateway(cfg)
        stop = asyncio.Event()
        task = asyncio.create_task(gw.run(stop))
        while runner.sim_time() < RUN_S:
            await asyncio.sleep(0.05)
        stop.set()
        await task
        return gw

    try:
        gw = asyncio.run(main())
    finally:
        raw_stop.set()
        reader.join()
        runner.stop()
    assert runner.error is None
    files = sorted((tmp / "rec").glob("*.mcap"))
    assert len(files) == 1
    msgs = list(iter_messages(files))
    return {"runner": runner, "gw": gw, "msgs": msgs, "raw": raw, "sc": sc,
            "truth": tmp / "truth.mcap"}


def _sim_t(live: dict[str, object], t_ns: int) -> float:
    runner = live["runner"]
    assert isinstance(runner, SimRunner)
    return (t_ns - runner.start_utc_ns) / 1e9


def _frames(live: dict[str, object], sensor: str) -> list[tuple[float, bytes]]:
    msgs = live["msgs"]
    assert isinstance(msgs, list)
    return [(_sim_t(live, m.log_time_ns), m.raw_bytes()) for m in msgs
            if m.topic == f"/raw/{sensor}"]


def _kind(data: bytes) -> str:
    head = data[1:].split(b",")[0].decode()
    return head if head.startswith("P") else head[2:]


def test_live_rates(live: dict[str, object]) -> None:
    want = {("gyro", "HDT"): 10, ("gyro", "ROT"): 10, ("gps", "RMC"): 5, ("gps", "VTG"): 5,
            ("gps", "GGA"): 5, ("gps", "ZDA"): 1, ("mru", "PASHR"): 10}
    for (sensor, kind), rate in want.items():
        ts = [t for t, d in _frames(live, sensor) if _kind(d) == kind and CLEAN[0] <= t]
        clean = [t for t in ts if t < CLEAN[1]]
        assert len(clean) >= round((CLEAN[1] - CLEAN[0]) * rate) - 1, (sensor, kind)
        measured = (len(clean) - 1) / (clean[-1] - clean[0])
        assert measured == pytest.approx(rate, rel=0.02), (sensor, kind, measured)


def test_live_stamps_latency_and_byte_pacing(live: dict[str, object]) -> None:
    sc = live["sc"]
    assert isinstance(sc, Scenario)
    # Robust statistics: the stamps are the gateway's read times on a shared (possibly busy)
    # machine, so single reads may come late; the bulk must be on time.
    lags: list[float] = []
    follow: list[float] = []
    for sensor in ("gyro", "gps", "mru"):
        d = sc.device(sensor)
        frames = [(t, x) for t, x in _frames(live, sensor) if CLEAN[0] <= t < CLEAN[1]]
        epochs: dict[int, list[tuple[float, bytes]]] = {}
        for t, x in frames:
            k = round((t - d.latency_s) * d.rate_hz)
            epochs.setdefault(k, []).append((t, x))
        for k, ep in epochs.items():
            t0 = k / d.rate_hz + d.latency_s  # when the epoch's first byte leaves
            lags.append(ep[0][0] - t0)
            # each further sentence starts when the previous one's bytes are through
            for (ta, xa), (tb, _xb) in itertools.pairwise(ep):
                follow.append(tb - ta - len(xa) * 10 / d.baudrate)
    lag = np.array(lags)
    assert np.all(lag > -0.0005) and np.median(lag) < 0.002 and np.percentile(lag, 80) < 0.005
    fol = np.abs(np.array(follow))
    # a read woken one scheduler tick late (4 ms at HZ=250) is the machine's load, not the
    # pacing: most within a tick and a bit, the median within 1 ms (seen on a loaded 2-core CI:
    # 73 % within 2.5 ms, the rest at 3.9-4.0 ms)
    assert len(fol) > 45 and np.median(fol) < 0.001 and np.mean(fol < 0.0055) > 0.8

    # the slow device, read directly: a 4800 Bd sentence (2.08 ms/byte) arrives in pieces,
    # spread over its transmission time
    raw = live["raw"]
    assert isinstance(raw, list)
    runner = live["runner"]
    assert isinstance(runner, SimRunner)
    sentences: list[list[tuple[int, bytes]]] = []
    for t, data in raw:
        for i in range(len(data)):
            b = data[i : i + 1]
            if b == b"$":
                sentences.append([])
            if sentences:
                sentences[-1].append((t, b))
    spread_err, reads, first = [], [], []
    for sen in sentences[1:-1]:
        reads.append(len({t for t, _b in sen}))
        spread_err.append((sen[-1][0] - sen[0][0]) / 1e9 - (len(sen) - 1) * 10 / 4800)
        t_first = (sen[0][0] - runner.mono0_ns) / 1e9 - 0.01  # less the latency
        first.append(t_first - round(t_first * 4) / 4)  # on the 4 Hz epochs
    assert len(reads) >= 15
    assert np.median(reads) >= 10 and min(reads) >= 3  # 20 bytes in many pieces
    assert np.median(np.abs(spread_err)) < 0.002  # over (n - 1) byte times at 4800 Bd
    assert np.median(np.abs(first)) < 0.002


def test_live_values_match_the_truth_at_the_measurement_times(live: dict[str, object]) -> None:
    sc = live["sc"]
    assert isinstance(sc, Scenario)
    model = SimModel(sc)
    d = make_driver({})
    gyro, gps, mru = sc.device("gyro"), sc.device("gps"), sc.device("mru")

    def decoded(sensor: str, kind: str, rate: float, latency: float,
                *names: str) -> tuple[np.ndarray, list[np.ndarray]]:
        """Epochs of the sensor's ``kind`` frames and the decoded fields ``names``."""
        te: list[float] = []
        vals: list[list[float]] = [[] for _ in names]
        for t, x in _frames(live, sensor):
            if _kind(x) == kind and CLEAN[0] <= t < CLEAN[1]:
                te.append(round((t - latency) * rate) / rate)
                p = d.decode(d.feed(x, 0)[0])[0]
                for v, n in zip(vals, names, strict=True):
                    v.append(float(getattr(p, n)))
        return np.array(te), [np.array(v) for v in vals]

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x**2)))

    te, (h,) = decoded("gyro", "HDT", 10, gyro.latency_s, "heading_deg")
    err = (h - model.motion(te - gyro.delay_s).heading_deg + 180) % 360 - 180
    assert np.max(np.abs(err)) < 5 * 0.02 + 0.005 and abs(np.mean(err)) < 0.02
    assert 0.01 < np.std(err) < 0.03
    err_nodelay = (h - model.motion(te).heading_deg + 180) % 360 - 180
    assert np.mean(np.abs(err_nodelay)) > 0.5  # 3 deg/s x 0.3 s in the turn

    te, (r,) = decoded("gyro", "ROT", 10, gyro.latency_s, "rot_deg_s")
    assert np.max(np.abs(r - model.motion(te - 0.3).rot_deg_s)) < 5 * 0.01 + 0.001

    te, (sog, cog) = decoded("gps", "VTG", 5, gps.latency_s, "sog_m_s", "cog_deg")
    sm = model.motion(te).sensor_motion(gps.lever_arm)
    e_sog = sog - np.hypot(sm.vn_m_s, sm.ve_m_s)
    e_cog = (cog - np.degrees(np.arctan2(sm.ve_m_s, sm.vn_m_s)) + 180) % 360 - 180
    assert np.max(np.abs(e_sog)) < 0.05 and abs(np.mean(e_sog)) < 0.01
    assert np.max(np.abs(e_cog)) < math.degrees(0.05 / 4.0)

    te, (heave, roll, pitch) = decoded("mru", "PASHR", 10, mru.latency_s, "heave_m", "roll_deg",
                                       "pitch_deg")
    vm = model.motion(te)
    sm = vm.sensor_motion(mru.lever_arm)
    assert np.max(np.abs(heave - sm.heave_m)) < 5 * 0.01 + 0.001
    assert np.max(np.abs(roll - vm.roll_deg)) < 5 * 0.01 + 0.005
    assert np.max(np.abs(pitch - vm.pitch_deg)) < 5 * 0.01 + 0.005
    # the MRU is off the reference point: its heave is not the reference point's
    assert rms(heave - vm.heave_m) > 2.5 * rms(heave - sm.heave_m)


def test_live_faults_reach_the_gateway_counters(live: dict[str, object]) -> None:
    msgs = live["msgs"]
    assert isinstance(msgs, list)
    final = [m.message for m in msgs if m.topic == "/gateway/status"][-1]["sensors"]
    assert final["gyro"]["checksum_errors"] == 3
    assert final["gps"]["garbage_bytes"] == 40 and final["gps"]["resyncs"] == 2
    assert final["gps"]["checksum_errors"] == 0 and final["mru"]["checksum_errors"] == 0
    assert final["mru"]["reconnects"] == 1 and final["mru"]["gaps"] == 1
    events = [m.message for m in msgs if m.topic == "/gateway/events"
              and m.message.get("sensor") == "mru"]
    kinds = [e["kind"] for e in events]
    assert kinds == ["connected", "disconnected", "reconnected"], events
    assert 0.9 < events[-1]["gap_s"] < 1.6
    mru_t = [t for t, _x in _frames(live, "mru")]
    assert not [t for t in mru_t if 3.01 < t < 4.0]
    assert [t for t in mru_t if t > 4.1]  # back after the replug
    gps_t = [t for t, _x in _frames(live, "gps")]
    assert not [t for t in gps_t if 4.06 < t < 4.6] and [t for t in gps_t if t > 4.65]
    runner = live["runner"]
    assert isinstance(runner, SimRunner)
    st = runner.stats
    assert st["mru"].unplugs == 1 and st["mru"].dropped_bytes > 0
    assert st["gps"].by_kind["garbage"] == 2


def test_live_truth_file(live: dict[str, object]) -> None:
    path = live["truth"]
    assert isinstance(path, Path) and path.is_file()
    counts: dict[str, int] = {}
    schemas = {}
    for m in iter_messages(path):
        counts[m.topic] = counts.get(m.topic, 0) + 1
        schemas[m.topic] = m.schema
    assert counts["/truth/vessel"] >= RUN_S * 10 - 3 and counts["/truth/sea"] >= RUN_S - 1
    assert counts["/truth/motion"] == counts["/truth/vessel"] == counts["/truth/delay"]
    assert schemas["/truth/delay"] == "gateway.TruthDelay"
    delay = next(m.message for m in iter_messages(path, ["/truth/delay"]))
    assert delay["gps_compass_delay_s"] == 0.3 and delay["compass"] == "gyro"


def test_run_in_asyncio_with_duration(tmp_path: Path) -> None:
    sc = demo_scenario()
    runner = SimRunner(sc, tmp_path, duration_s=0.5, start_utc_ns=time.time_ns() + 200_000_000)

    async def main() -> None:
        await asyncio.wait_for(runner.run(asyncio.Event()), timeout=10)

    asyncio.run(main())
    assert runner.wait(0) and runner.error is None
    assert runner.stats["gyro"].by_kind == {"HDT": 5, "ROT": 5}
    assert not any(p.exists() for p in runner.paths().values())  # links removed at stop
