"""``/waves/sea_state`` through the whole pipeline (issue 19): the demo scenario simulated
offline (900 s), replayed with its own config (both estimators run), and fed to the processor
the daemon's way (random batches, the updates taken as jobs)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

from gateway.config import parse_config
from gateway.processing import SyncProcessor
from gateway.recording import iter_messages, read_file_metadata
from gateway.recording.schemas import SCHEMAS
from gateway.samples import Record
from tests.pipeline import (
    arrival_order,
    daemon_batches,
    in_chunks,
    messages,
    one_at_a_time,
    recorded_samples,
)

ROOT = Path(__file__).resolve().parents[2]
WAVES = ("/waves/motion_rao", "/waves/gps_velocity", "/waves/sea_state")


def _gateway(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                       text=True, timeout=180, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("sea_state")
    sim, rep = tmp / "sim.mcap", tmp / "replay.mcap"
    _gateway("simulate", "--offline", str(sim), "--duration", "900")
    _gateway("replay", str(sim), "--fast", "-o", str(rep))
    msgs: dict[str, list[tuple[int, int, dict[str, Any]]]] = {t: [] for t in WAVES}
    for m in iter_messages(rep, list(WAVES)):
        msgs[m.topic].append((m.log_time_ns, m.publish_time_ns, m.message))
    return {"sim": sim, "tmp": tmp, "msgs": msgs}


def test_the_replay_publishes_sea_states_that_validate(run: dict[str, Any]) -> None:
    states = run["msgs"]["/waves/sea_state"]
    assert len(states) >= 20
    schema = SCHEMAS["gateway.WavesSeaState"]
    for log_ns, pub_ns, m in states:
        jsonschema.validate(m, schema)
        assert log_ns == pub_ns  # the rule of every /waves/ record
    # one per estimate time of either estimator, at that time
    times = {t for topic in WAVES[:2] for t, _, _ in run["msgs"][topic]}
    assert {t for t, _, _ in states} <= times
    assert len({t for t, _, _ in states}) == len(states)
    both = [m for _, _, m in states if m["sources"] == ["motion_rao", "gps_velocity"]]
    assert len(both) >= 10, "both estimators never fused"


def test_the_fused_hs_is_the_weighted_mean_of_the_sources(run: dict[str, Any]) -> None:
    motion = {t: m for t, _, m in run["msgs"]["/waves/motion_rao"]}
    gps = {t: m for t, _, m in run["msgs"]["/waves/gps_velocity"]}
    n = 0
    for _t, _, m in run["msgs"]["/waves/sea_state"]:
        ins, w = m["inputs"], m["weights"]["hs"]
        assert sum(w.values()) == pytest.approx(1.0)
        # the inputs are the published estimates (the GPS's Hs may count another reading of
        # its main component after a resolved ambiguity)
        if "motion_rao" in ins:
            assert ins["motion_rao"]["hs_m"] == motion[ins["motion_rao"]["window_end_ns"]]["hs_m"]
        if "gps_velocity" in ins and not m["resolved"]:
            assert ins["gps_velocity"]["hs_m"] == pytest.approx(
                gps[ins["gps_velocity"]["window_end_ns"]]["hs_m"])
        want = sum(w[s] * ins[s]["hs_m"] for s in w)
        assert m["hs_m"] == pytest.approx(want, rel=1e-12)
        if len(m["sources"]) == 2:
            lo, hi = sorted(ins[s]["hs_m"] for s in ins)
            assert lo <= m["hs_m"] <= hi
            inv = sum(ins[s]["sigma_hs_m"] ** -2 for s in ins)
            assert m["sigma_hs_m"] == pytest.approx(inv ** -0.5)
            assert 0.0 < w["motion_rao"] < 1.0
            n += 1
        else:
            assert list(w.values()) == [1.0]
        assert m["tp_s"] == pytest.approx(2 * math.pi / m["wp_rad_s"])
    assert n >= 10


def test_live_batches_on_the_worker_thread_give_the_replay_sea_states(
        run: dict[str, Any]) -> None:
    """The estimator updates taken as jobs (motion-RAO and GPS-velocity updates that replay ran
    apart, run together, in either order of their due times) give the same sea states, to the
    bit, as one sample at a time."""
    sim = run["sim"]
    cfg = parse_config(read_file_metadata(sim)["gateway.config"]["toml"], str(run["tmp"]))
    samples = recorded_samples(cfg, sim)
    want = messages(one_at_a_time(cfg, samples), "/waves/sea_state")
    assert want == [(t, m) for t, _, m in run["msgs"]["/waves/sea_state"]]  # == the replay's
    for seed, most in ((3, 300), (5, 3000)):
        assert messages(daemon_batches(cfg, samples, seed, most), "/waves/sea_state") == want


def test_another_arrival_order_gives_the_same_waves_at_zero_speed(run: dict[str, Any]) -> None:
    """The demo keeps station: its samples arriving otherwise (each delayed at random by up to
    0.5 s, each sensor's own order kept, as frames on several ports may) give every estimate
    and sea state to the bit: a motion sample takes the heading and the gate's decision at its
    own time, not those of the frames that happened to come before it."""
    sim = run["sim"]
    cfg = parse_config(read_file_metadata(sim)["gateway.config"]["toml"], str(run["tmp"]))
    samples = recorded_samples(cfg, sim)
    mixed = arrival_order(samples, seed=11)
    assert mixed != samples
    got = in_chunks(cfg, mixed, 9)
    for topic in WAVES:
        want = [(t, m) for t, _, m in run["msgs"][topic]]
        assert len(want) >= 10 and messages(got, topic) == want, topic


def test_sea_states_are_written_within_the_readers_reorder_window(run: dict[str, Any]) -> None:
    """A sea state waits for both estimators to reach its time, never so long that a reader
    would find it out of log-time order."""
    stream = iter_messages(run["tmp"] / "replay.mcap")
    n = sum(1 for m in stream if m.topic == "/waves/sea_state")
    assert n >= 20
    assert [f.out_of_order for f in stream.files] == [0]


def test_inspect_report_and_the_api_show_it_beside_the_other_two(run: dict[str, Any]) -> None:
    rep = run["tmp"] / "replay.mcap"
    r = subprocess.run([sys.executable, "-m", "gateway.cli", "inspect", str(rep)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.strip().startswith("/waves/")]
    fields = {(row[0], row[1]) for row in rows if len(row) > 2}
    assert {("/waves/motion_rao", "hs_m"), ("/waves/gps_velocity", "hs_m"),
            ("/waves/sea_state", "hs_m"), ("/waves/sea_state", "sigma_hs_m"),
            ("/waves/sea_state", "weights.hs.motion_rao")} <= fields
    states = [m for _, _, m in run["msgs"]["/waves/sea_state"]]
    w_last = next(row for row in rows if row[1] == "weights.hs.motion_rao")[3]
    assert float(w_last) == pytest.approx(states[-1]["weights"]["hs"].get("motion_rao", 0.0),
                                          abs=5e-4)

    from gateway.api import open_recording

    rec = open_recording(rep)
    waves = rec.waves()
    assert set(waves) == set(WAVES)
    s = waves["/waves/sea_state"]
    assert list(s["hs_m"]) == [m["hs_m"] for m in states]
    both = s["n_sources"] == 2
    assert both.sum() >= 10
    assert np.allclose(s["w_hs_motion_rao"] + s["w_hs_gps_velocity"], 1.0)

    pytest.importorskip("matplotlib")
    from gateway.report import _read, _Values

    _rao, _gps, fused, _truth, _t0 = _read([rep], _Values(), [])
    assert fused.hs == [m["hs_m"] for m in states] and len(fused.sigma_hs) == len(states)
    out = run["tmp"] / "report.png"
    r = subprocess.run([sys.executable, "-m", "gateway.cli", "report", str(rep), "-o", str(out)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0 and out.stat().st_size > 10_000, r.stderr


def test_under_way_with_a_log_live_equals_replay_and_estimates_come_at_their_time(
        tmp_path: Path) -> None:
    """The S-175 at 10 kn with a speed log (``config/sim/s175_short_crested.toml``, 900 s, 150
    wave components), both estimators, ``[motion_rao] underway = true``: the daemon's batches
    give the sea states of one sample at a time, each once; every estimate (a log reading
    beside the velocities no longer makes the GPS-velocity feed due before its velocity
    reaches the boundary) and every sea state are recorded within the readers' reorder
    window."""
    from tests.corpus import corpus_file

    corpus_file("mss/s175.re1")  # skips without the corpus
    s = (ROOT / "config" / "sim" / "s175_short_crested.toml").read_text()
    s = s.replace("duration = 8100 ", "duration = 900 ").replace(
        "wave_components = 2000 ", "wave_components = 150 ")
    assert "duration = 900 " in s and "wave_components = 150 " in s
    scen, sim = tmp_path / "s175.toml", tmp_path / "sim.mcap"
    scen.write_text(s)
    _gateway("simulate", "--offline", str(sim), "-c", str(scen))
    text = read_file_metadata(sim)["gateway.config"]["toml"]
    assert 'water_speed = "log"' in text
    cfg = parse_config(text + "\n[motion_rao]\nunderway = true\npublish_period = 60\n",
                       str(tmp_path))
    samples = recorded_samples(cfg, sim)
    one = SyncProcessor(cfg)
    recs: list[Record] = []
    late_s = 0.0
    newest = 0
    for smp in samples:
        for r in one.process([smp]):
            recs.append(r)
            if r.topic.startswith("/waves/"):
                late_s = max(late_s, (newest - r.log_time_ns) * 1e-9)
            newest = max(newest, r.log_time_ns)
    recs += one.finish()
    assert late_s < 10.0  # the readers' reorder window
    want = [(r.log_time_ns, dict(r.message)) for r in recs if r.topic == "/waves/sea_state"]
    assert len(want) >= 10 and len({t for t, _ in want}) == len(want)
    assert any(m["sources"] == ["motion_rao", "gps_velocity"] for _, m in want)
    assert messages(daemon_batches(cfg, samples, seed=11, most=500), "/waves/sea_state") == want
