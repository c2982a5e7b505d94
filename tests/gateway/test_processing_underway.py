"""The motion-RAO estimator under way through the whole pipeline (issue 18): the S-175
short-crested scenario (``config/sim/s175_short_crested.toml``, RAOs read in place from the
corpus) shortened to three legs in the test's tmp dir (head sea at 10 kn, following sea at 10 kn,
following sea at 15 kn), simulated offline, then replayed with ``[motion_rao] underway = true``
and with the default config."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from gateway.config import parse_config
from gateway.recording import iter_messages, read_file_metadata
from gateway.recording.schemas import SCHEMAS
from tests.corpus import corpus_file
from tests.pipeline import (
    arrival_order,
    daemon_batches,
    in_chunks,
    messages,
    one_at_a_time,
    recorded_samples,
)

ROOT = Path(__file__).resolve().parents[2]
KN = 1852.0 / 3600.0
HS_M = 4.0
# (first, last) second of each leg's window ends, the set speed, beta of the sea
LEGS = [((0.0, 700.0), 10 * KN, "head"), ((760.0, 1400.0), 10 * KN, "following"),
        ((1420.0, 2000.0), 15 * KN, "following")]


def _scenario(tmp: Path) -> Path:
    """The S-175 short-crested scenario, 2000 s: head sea to 700 s, a quick turn to a following
    sea, a speed change from 10 to 15 kn at 1400-1420 s."""
    s = (ROOT / "config" / "sim" / "s175_short_crested.toml").read_text()
    s = s.replace("duration = 8100 ", "duration = 2000 ")
    s = s.replace("wave_components = 2000 ", "wave_components = 150 ")
    s = s.replace("speed_m_s = 5.144444 ",
                  "speed_m_s = [[0, 5.144444], [1400, 5.144444], [1420, 7.716667]] ")
    s = s.replace("rate_of_turn_deg_s = 0.3", "rate_of_turn_deg_s = 3.0")
    s = s.replace("turn_accel_deg_s2 = 0.05", "turn_accel_deg_s2 = 1.0")
    i, j = s.index("[[vessel.heading]]"), s.index("[[devices]]")
    s = (s[:i] + "[[vessel.heading]]\nt = 0\nheading_deg = 0.0\n\n"
         "[[vessel.heading]]\nt = 700\nheading_deg = 180.0\n\n" + s[j:])
    assert "duration = 2000" in s and "[1420, 7.716667]" in s and "components = 150 " in s
    path = tmp / "s175_legs.toml"
    path.write_text(s)
    return path


def _gateway(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                       text=True, timeout=180, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    corpus_file("mss/s175.re1")  # skips without the corpus
    tmp = tmp_path_factory.mktemp("underway")
    sim = tmp / "sim.mcap"
    _gateway("simulate", "--offline", str(sim), "-c", str(_scenario(tmp)))
    cfg = tmp / "underway.toml"
    cfg.write_text(read_file_metadata(sim)["gateway.config"]["toml"]
                   + "\n[motion_rao]\nunderway = true\npublish_period = 60\n")
    out: dict[str, Any] = {"sim": sim, "cfg": cfg}
    for name, extra in (("underway", ["-c", str(cfg)]), ("default", [])):
        rep = tmp / f"{name}.mcap"
        _gateway("replay", str(sim), "--fast", "-o", str(rep), *extra)
        out[name] = [(m.publish_time_ns, m.message)
                     for m in iter_messages(rep, ["/waves/motion_rao"])]
    t0 = min(m.log_time_ns for m in iter_messages(sim, ["/truth/vessel"]))
    out["t0_ns"] = t0 - t0 % 1_000_000_000
    return out


def _leg(runs: dict[str, Any], span: tuple[float, float]) -> list[dict[str, Any]]:
    t0 = runs["t0_ns"]
    return [m for t, m in runs["underway"] if span[0] <= (t - t0) * 1e-9 < span[1]]


@pytest.mark.parametrize(("span", "speed_m_s", "sea"), LEGS)
def test_an_estimate_in_every_leg_at_the_set_speed(runs: dict[str, Any],
                                                   span: tuple[float, float], speed_m_s: float,
                                                   sea: str) -> None:
    leg = _leg(runs, span)
    assert leg, f"no estimate in the {sea} leg at {speed_m_s:.2f} m/s"
    for m in leg:
        assert m["method"] == "underway" and m["speed_source"] == "log"
        assert m["speed_m_s"] == pytest.approx(speed_m_s, abs=0.05)
        assert m["ambiguous"] == bool(m["alternatives"])
        for a in m["alternatives"]:
            assert set(a) == {"kind", "hs_m", "tp_s", "rel_dir_deg", "dir_from_deg"}
    # the longest window of the leg: a loose bound (the benchmark reports the real figures)
    assert leg[-1]["hs_m"] == pytest.approx(HS_M, rel=0.2)
    beta = abs(leg[-1]["rel_dir_deg"])
    assert beta > 120.0 if sea == "head" else beta < 60.0


def test_estimates_under_way_validate_against_their_schema(runs: dict[str, Any]) -> None:
    schema = SCHEMAS["gateway.WavesMotionRao"]
    for name in ("speed_m_s", "speed_source", "ambiguous", "alternatives"):
        assert name in schema["properties"]
    for _t, m in runs["underway"]:
        jsonschema.validate(m, schema)


def test_following_sea_legs_are_flagged_when_ambiguous(runs: dict[str, Any]) -> None:
    following = [m for span, _u, sea in LEGS if sea == "following" for m in _leg(runs, span)]
    flagged = [m for m in following if m["ambiguous"]]
    assert flagged, "no following-sea estimate with alternatives"
    assert any(a["kind"] in ("low-branch", "high-branch")
               for m in flagged for a in m["alternatives"])


def test_a_speed_change_restarts_the_window(runs: dict[str, Any]) -> None:
    t0 = runs["t0_ns"]
    leg = _leg(runs, LEGS[2][0])
    assert all(m["window_start_ns"] >= t0 + 1_400_000_000_000 for m in leg)
    assert not leg[0]["steady"]


def test_default_config_publishes_no_estimate_under_way(runs: dict[str, Any]) -> None:
    assert runs["default"] == []


def _differing(a: list[tuple[int, dict[str, Any]]],
               b: list[tuple[int, dict[str, Any]]]) -> list[tuple[int, str, Any, Any]]:
    """The fields that differ between two lists of estimates (time, field, a, b)."""
    return [(t, k, x[k], y.get(k)) for (t, x), (_, y) in zip(a, b, strict=True)
            for k in x if x[k] != y.get(k)][:10]


def test_live_batches_on_the_worker_thread_give_the_replay_estimates(
        runs: dict[str, Any], tmp_path: Path) -> None:
    """The daemon's way (random batches, the estimator updates taken as jobs) and another
    interleaving of the sensors' samples give the estimates of one sample at a time exactly, with
    the same speed and source (the first 900 s)."""
    cfg = parse_config(runs["cfg"].read_text(), str(tmp_path))
    samples = recorded_samples(cfg, runs["sim"], runs["t0_ns"] + 900 * 10**9)
    topic = "/waves/motion_rao"
    want = messages(one_at_a_time(cfg, samples), topic)
    have = messages(daemon_batches(cfg, samples, seed=3, most=300), topic)
    assert len(want) >= 5 and [t for t, _ in have] == [t for t, _ in want]
    assert {a["speed_source"] for _, a in want} == {"log"}
    assert have == want, _differing(have, want)  # every field, to the bit

    # The sensors' samples interleaved otherwise, as frames arriving live on several ports
    # may be: each delayed at random by up to 0.5 s (each sensor's own order kept). The same
    # estimates, to the bit.
    mixed = arrival_order(samples, seed=4)
    assert mixed != samples
    have = messages(in_chunks(cfg, mixed, 7), topic)
    assert have == want, _differing(have, want)
