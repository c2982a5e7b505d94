"""The hull's lags calibrated in the pipeline (issue 19): the S-175 at 10 kn (head sea, then a
bow sea; tau 4 s and 3 s, T_lon 25.1 s, T_lat 18.8 s) simulated offline and replayed with
``vessel.t_lon = vessel.t_lat = "auto"``: ``/waves/lag_calibration`` is published, converges to
the hull's lags, is applied to the GPS-velocity estimator, and its waves come out nearer the
truth than with the default lags; with numbers in the config it is published, never applied;
the daemon's batches give the same calibrations."""

from __future__ import annotations

import math
import re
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
from tests.corpus import corpus_file
from tests.pipeline import daemon_batches, messages, one_at_a_time, recorded_samples

ROOT = Path(__file__).resolve().parents[2]
T_LON_S, T_LAT_S = 2 * math.pi * 4.0, 2 * math.pi * 3.0


def _gateway(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def _scenario(tmp: Path) -> Path:
    corpus_file("mss/s175.re1")  # skips without the corpus
    s = (ROOT / "config" / "sim" / "s175_short_crested.toml").read_text()
    s = s.replace("duration = 8100 ", "duration = 2400 ")
    s = s.replace("wave_components = 2000 ", "wave_components = 150 ")
    s = s.replace("rate_of_turn_deg_s = 0.3", "rate_of_turn_deg_s = 3.0")
    s = s.replace("turn_accel_deg_s2 = 0.05", "turn_accel_deg_s2 = 1.0")
    i, j = s.index("[[vessel.heading]]"), s.index("[[devices]]")
    s = (s[:i] + "[[vessel.heading]]\nt = 0\nheading_deg = 0.0\n\n"
         "[[vessel.heading]]\nt = 1200\nheading_deg = 45.0\n\n" + s[j:])
    assert "duration = 2400" in s and "wave_components = 150 " in s
    assert "surge_time_const_s = 4.0" in s and "sway_time_const_s = 3.0" in s
    path = tmp / "s175_two_legs.toml"
    path.write_text(s)
    return path


def _config(sim: Path, lags: str | None) -> str:
    """The recording's config with the vessel's lags set to ``lags`` (None: the estimator's
    default, 2 pi)."""
    text = read_file_metadata(sim)["gateway.config"]["toml"]
    text, n = re.subn(r"(?m)^t_lon = .*\n^t_lat = .*\n",
                      "" if lags is None else f"t_lon = {lags}\nt_lat = {lags}\n", text)
    assert n == 1
    return text + "\n[motion_rao]\nunderway = true\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("lag_cal")
    sim = tmp / "sim.mcap"
    _gateway("simulate", "--offline", str(sim), "-c", str(_scenario(tmp)))
    out: dict[str, Any] = {"sim": sim, "tmp": tmp}
    for name, lags in (("auto", '"auto"'), ("default", None)):
        cfg = tmp / f"{name}.toml"
        cfg.write_text(_config(sim, lags))
        rep = tmp / f"{name}.mcap"
        _gateway("replay", str(sim), "--fast", "-o", str(rep), "-c", str(cfg))
        topics = ["/waves/lag_calibration", "/waves/gps_velocity", "/waves/sea_state",
                  "/truth/motion"]
        msgs: dict[str, list[tuple[int, dict[str, Any]]]] = {t: [] for t in topics}
        for m in iter_messages([rep, sim] if name == "auto" else [rep], topics):
            msgs[m.topic].append((m.log_time_ns, m.message))
        out[name] = msgs
        out[f"{name}_cfg"] = cfg
    return out


def test_auto_lags_converge_to_the_hulls_and_are_applied(run: dict[str, Any]) -> None:
    cal = run["auto"]["/waves/lag_calibration"]
    assert len(cal) >= 10
    for _t, m in cal:
        jsonschema.validate(m, SCHEMAS["gateway.LagCalibration"])
    applied = [m for _t, m in cal if m["applied"]]
    assert applied, "never applied"
    assert all(m["valid"] and m["t_lon_auto"] and m["t_lat_auto"] for m in applied)
    last = cal[-1][1]
    assert last["t_lon_s"] == pytest.approx(T_LON_S, rel=0.25)
    assert last["t_lat_s"] == pytest.approx(T_LAT_S, rel=0.25)
    # the sigma says how far it may be: the truth within three of them
    assert abs(last["t_lon_s"] - T_LON_S) <= 3 * last["sigma_t_lon_s"]
    assert (last["t_lon_used_s"], last["t_lat_used_s"]) == (last["t_lon_s"], last["t_lat_s"])
    # before the first valid calibration the estimator runs on the default
    first = cal[0][1]
    if not first["applied"]:
        assert first["t_lon_used_s"] == pytest.approx(2 * math.pi)


def _hs_errors(msgs: dict[str, list[tuple[int, dict[str, Any]]]],
               truth: list[tuple[int, dict[str, Any]]], after_ns: int) -> list[float]:
    t = np.array([tt for tt, _ in truth], dtype=np.int64)
    e = np.array([m["elevation_m"] for _, m in truth])
    out = []
    for _, g in msgs["/waves/gps_velocity"]:
        if g["window_end_ns"] < after_ns or not g["steady"] or g["hs_m"] is None:
            continue
        i, j = np.searchsorted(t, [g["window_start_ns"], g["window_end_ns"]])
        hs = 4.0 * float(np.std(e[i:j]))
        out.append(abs(g["hs_m"] - hs) / hs)
    return out


def test_calibrated_lags_bring_the_gps_waves_nearer_the_truth(run: dict[str, Any]) -> None:
    cal = run["auto"]["/waves/lag_calibration"]
    t_applied = next(t for t, m in cal if m["applied"])
    truth = run["auto"]["/truth/motion"]
    auto = _hs_errors(run["auto"], truth, t_applied)
    default = _hs_errors(run["default"], truth, t_applied)
    assert len(auto) >= 5 and len(auto) == len(default)
    # the default 2 pi s is a small craft's lag: the S-175's waves read far too low with it
    assert float(np.median(auto)) < 0.5 * float(np.median(default))
    assert float(np.median(auto)) < 0.2


def test_the_sea_state_takes_the_calibrations_own_lag_sigma(run: dict[str, Any]) -> None:
    """Once applied, the calibration's relative sigma replaces the prior lag_sigma_rel (0.3) in
    the fuser (the GPS estimate's Hs sigma); with fixed lags the prior stays."""
    for name, auto in (("auto", True), ("default", False)):
        cfg = parse_config(run[f"{name}_cfg"].read_text(), str(run["tmp"]))
        proc = SyncProcessor(cfg)
        recs = [r for s in recorded_samples(cfg, run["sim"]) for r in proc.process([s])]
        recs += proc.finish()
        assert proc.sea_state is not None
        applied = [m for _t, m in messages(recs, "/waves/lag_calibration") if m["applied"]]
        if not auto:
            assert not applied and proc.sea_state.params.lag_sigma_rel == 0.3
            continue
        last = applied[-1]
        rel = max(float(last["sigma_t_lon_s"]) / float(last["t_lon_s"]),  # type: ignore[arg-type]
                  float(last["sigma_t_lat_s"]) / float(last["t_lat_s"]))  # type: ignore[arg-type]
        assert 0.0 < rel < 0.3
        assert proc.sea_state.params.lag_sigma_rel == rel


def test_numbers_in_the_config_are_published_against_never_replaced(run: dict[str, Any]) -> None:
    cal = run["default"]["/waves/lag_calibration"]
    assert cal and not any(m["applied"] for _t, m in cal)
    assert all(m["t_lon_used_s"] == pytest.approx(2 * math.pi) for _t, m in cal)
    # the calibration still finds the hull's lags, a check on the configured value
    assert cal[-1][1]["t_lon_s"] == pytest.approx(T_LON_S, rel=0.25)


def test_the_daemons_batches_give_the_replays_calibrations(run: dict[str, Any]) -> None:
    cfg = parse_config(run["auto_cfg"].read_text(), str(run["tmp"]))
    samples = recorded_samples(cfg, run["sim"])
    topic = "/waves/lag_calibration"
    want = messages(one_at_a_time(cfg, samples), topic)
    assert len(want) >= 10
    assert messages(daemon_batches(cfg, samples, seed=5, most=400), topic) == want
