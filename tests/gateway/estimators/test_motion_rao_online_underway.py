"""The online motion-RAO estimator under way (issue 18, ``MotionRaoParams.underway``): fed the
S-175's simulated motions at 10 kn with the speed through the water, it solves each window under
way at the window's speed; a speed change restarts the window; at zero speed it is the
zero-speed estimator, bit for bit; without ``underway`` the message has today's fields only."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gateway.estimators.motion_rao import MotionRaoEstimator, MotionRaoParams
from gateway.rao import RaoSpeeds, read_shipx_re1_speeds
from gateway.sim.sea import Sea, WaveSystem
from gateway.sim.vessel import Vessel
from tests.corpus import corpus_file

U_M_S = 5.144444  # 10 kn, a tabulated speed of the file
HS_M, TP_S = 4.0, 11.0
DT_S = 0.1
T0_NS = 1_700_000_000_000_000_000
OLD_FIELDS = {"hs_m", "tp_s", "wp_rad_s", "rel_dir_deg", "dir_to_deg", "dir_from_deg",
              "omega_rad_s", "spectrum_m2_s", "window_start_ns", "window_end_ns", "steady",
              "heading_deg", "method", "misfit", "confidence", "n_windows", "extrapolated_fraction"}
NEW_FIELDS = {"speed_m_s", "speed_source", "rao_speed_m_s", "ambiguous", "alternatives", "flags"}
PARAMS = MotionRaoParams(underway=True, publish_period_s=200.0)


@pytest.fixture(scope="module")
def speeds() -> RaoSpeeds:
    return read_shipx_re1_speeds(corpus_file("mss/s175.re1"))


def _motions(speeds: RaoSpeeds, heading_deg: float, speed_m_s: float | list[tuple[float, float]],
             duration_s: float) -> tuple[np.ndarray, ...]:
    """Heave, roll, pitch of the S-175 in a long-crested sea going north (heading 0: head sea
    ... 180: following sea), with its times (ns) and the speed through the water."""
    sea = Sea(WaveSystem("jonswap", HS_M, TP_S, 3.3, 180.0), seed=7, n_components=150)
    v = Vessel(speeds.tables[0], heading=heading_deg, speed_m_s=speed_m_s, rao_speeds=speeds)
    t = np.arange(0.0, duration_s, DT_S)
    m = v.motion(sea, t)
    if isinstance(speed_m_s, float):
        u = np.full(t.size, speed_m_s)
    else:
        kt, ku = zip(*speed_m_s, strict=True)
        u = np.interp(t, kt, ku)
    return (T0_NS + np.round(t * 1e9).astype(np.int64), m.heave_m, m.roll_deg, m.pitch_deg,
            np.full(t.size, heading_deg), u)


def test_head_sea_at_10_kn_is_solved_under_way_at_the_window_speed(speeds: RaoSpeeds) -> None:
    t, z, r, p, h, u = _motions(speeds, 0.0, U_M_S, 800.0)
    est = MotionRaoEstimator(speeds.tables[0], PARAMS, rao_speeds=speeds)
    out = est.update(t, z, r, p, h, u, speed_source="log")
    assert out, "no estimate under way"
    last = out[-1].to_message()
    assert set(last) == OLD_FIELDS | NEW_FIELDS
    assert last["method"] == "underway" and last["speed_source"] == "log"
    # the tail above the last node the motions see is extrapolated, and says how much it holds
    assert 0.0 < last["extrapolated_fraction"] < 0.5
    assert last["speed_m_s"] == pytest.approx(U_M_S, abs=1e-9)
    assert last["rao_speed_m_s"] == pytest.approx(U_M_S, abs=1e-9)  # the file's 10 kn table
    assert last["hs_m"] == pytest.approx(HS_M, rel=0.2)
    assert abs(last["rel_dir_deg"]) > 150.0  # head sea (beta 180)
    assert last["flags"] == [] and last["steady"]
    assert last["ambiguous"] == bool(last["alternatives"])


def test_a_speed_change_restarts_the_window(speeds: RaoSpeeds) -> None:
    knots = [(0.0, U_M_S), (500.0, U_M_S), (505.0, 7.716667)]
    t, z, r, p, h, u = _motions(speeds, 0.0, knots, 1000.0)
    est = MotionRaoEstimator(speeds.tables[0], PARAMS, rao_speeds=speeds)
    out = est.update(t, z, r, p, h, u, speed_source="log")
    before = [e for e in out if e.window_end_ns < T0_NS + 500_000_000_000]
    after = [e for e in out if e.window_start_ns > T0_NS + 500_000_000_000]
    assert before and after
    assert all(e.window_start_ns == T0_NS for e in before)
    assert after[-1].speed_m_s == pytest.approx(7.716667, abs=0.01)
    assert not after[0].steady  # a new window: not yet n_avg segments at the new speed
    assert after[-1].window_start_ns < T0_NS + 510_000_000_000


def test_one_speed_table_at_another_speed_is_flagged(speeds: RaoSpeeds) -> None:
    t, z, r, p, h, u = _motions(speeds, 0.0, U_M_S, 500.0)
    est = MotionRaoEstimator(speeds.tables[0], PARAMS)  # the 0 kn table only
    out = est.update(t, z, r, p, h, u, speed_source="ground")
    assert out
    assert set(out[-1].flags) == {"speed_over_ground", "rao_speed_mismatch"}
    assert out[-1].to_message()["speed_source"] == "ground"


def test_at_zero_speed_it_is_the_zero_speed_estimator_bit_for_bit(speeds: RaoSpeeds) -> None:
    t, z, r, p, h, _u = _motions(speeds, 30.0, 0.0, 700.0)
    base = MotionRaoEstimator(speeds.tables[0], replace(PARAMS, underway=False))
    under = MotionRaoEstimator(speeds.tables[0], PARAMS, rao_speeds=speeds)
    a = base.update(t, z, r, p, h)
    b = under.update(t, z, r, p, h, np.zeros(t.size), speed_source="log")
    assert a and len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        mx, my = x.to_message(), y.to_message()
        assert set(mx) == OLD_FIELDS  # without underway: today's message
        assert 0.0 <= mx["extrapolated_fraction"] < 1.0  # the zero-speed method's tail
        assert my.pop("speed_m_s") == 0.0 and my.pop("speed_source") == "log"
        for k in NEW_FIELDS - {"speed_m_s", "speed_source"}:
            my.pop(k)
        assert mx == my


def test_params_reject_bad_speed_settings() -> None:
    with pytest.raises(ValueError, match="speed_tol_m_s"):
        MotionRaoParams(speed_tol_m_s=0.0)
    with pytest.raises(ValueError, match="min_speed_m_s"):
        MotionRaoParams(min_speed_m_s=-1.0)
    assert MotionRaoParams().underway is False


def test_paper_method_under_way_solves_its_record_under_way(speeds: RaoSpeeds) -> None:
    t, z, r, p, h, u = _motions(speeds, 0.0, U_M_S, 800.0)
    est = MotionRaoEstimator(speeds.tables[0], replace(PARAMS, method="paper"),
                             rao_speeds=speeds)
    out = est.update(t, z, r, p, h, u, speed_source="gps_velocity")
    assert out and all(e.method == "underway" for e in out)
    assert out[-1].steady and out[-1].speed_source == "gps_velocity"
    assert out[-1].hs_m == pytest.approx(HS_M, rel=0.2)
