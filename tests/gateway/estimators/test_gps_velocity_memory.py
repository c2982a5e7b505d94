"""The GPS-velocity estimator's memory of a stationary sea (the 180-degree and eq. 6 root
decisions carried from windows the vertical velocity decided) and eq. 6's caustic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gateway.constants import G_M_S2 as G
from gateway.encounter import wave_frequency_roots
from gateway.estimators.gps_velocity import GpsVelocityEstimator, GpsVelocityParams, GpsWaveEstimate
from gateway.estimators.gps_velocity.fft_part import _CAUSTIC_MARGIN, _at_caustic

_P = GpsVelocityParams.preset("paper-1hz", t_lon_s=0.0, t_lat_s=0.0, water_speed="drifting",
                              encounter_velocity="ground")
SPEED_M_S = 4.0
WAVE_DIR_TO_DEG = 60.0
PERIOD_S = 10.0


def _voyage(legs: list[tuple[float, float]], duration_s: float, vertical_until_s: float,
            seed: int = 3) -> tuple[np.ndarray, ...]:
    """A ship at 4 m/s on legs (start s, heading deg; turns at 2 deg/s) in one long-crested
    10 s wave travelling to 060, fixed in the earth frame; the hull follows the surface, and
    the vertical velocity is there until ``vertical_until_s`` only (NaN after: a GPS without
    ``vd``, a heave channel lost)."""
    t = np.arange(0.0, duration_s, 1.0)
    hdg = np.full(t.size, legs[0][1])
    for (t1, h1), (_, h0) in zip(legs[1:], legs[:-1], strict=True):
        d = (h1 - h0 + 180.0) % 360.0 - 180.0
        hdg = np.where(t >= t1, h0 + d * np.clip((t - t1) * 2.0 / abs(d), 0.0, 1.0), hdg)
    psi = np.radians(hdg)
    w, a, th = 2 * math.pi / PERIOD_S, 0.5, math.radians(WAVE_DIR_TO_DEG)
    k = w * w / G
    xn = np.cumsum(SPEED_M_S * np.cos(psi))
    ye = np.cumsum(SPEED_M_S * np.sin(psi))
    ph = w * t - k * (xn * math.cos(th) + ye * math.sin(th))
    vw = w * a * np.cos(ph)
    rng = np.random.default_rng(seed)
    vn = SPEED_M_S * np.cos(psi) + vw * math.cos(th) + rng.normal(0, 0.01, t.size)
    ve = SPEED_M_S * np.sin(psi) + vw * math.sin(th) + rng.normal(0, 0.01, t.size)
    u = vn * np.cos(psi) + ve * np.sin(psi)
    v = -vn * np.sin(psi) + ve * np.cos(psi)
    w_down = -np.gradient(a * np.cos(ph), t)  # the hull follows the surface: -d zeta / dt
    w_down[t >= vertical_until_s] = np.nan
    return (t * 1e9).astype(np.int64), u, v, np.mod(hdg, 360.0), w_down


def _run(p: GpsVelocityParams, *args: np.ndarray) -> list[GpsWaveEstimate]:
    t, u, v, h, wd = args
    est = GpsVelocityEstimator(p)
    return est.update(t, u, v, h, w_down_m_s=wd)


def _late(estimates: list[GpsWaveEstimate], after_s: float) -> list[GpsWaveEstimate]:
    return [e for e in estimates if e.window_start_ns >= after_s * 1e9 and e.steady]


def test_a_turn_into_a_following_sea_keeps_the_direction_the_vertical_velocity_decided() -> None:
    """Head sea with the vertical velocity, then a turn into the following sea without it: the
    earlier decision (earth frame) decides the 180-degree reading and the root of eq. 6;
    without the memory the bow prior reads the wave from ahead, flagged ambiguous."""
    # within memory_max_age_s (1800 s) of the last decided window
    args = _voyage([(0.0, 240.0), (1500.0, 60.0)], 3200.0, vertical_until_s=1500.0)
    early = [e for e in _run(_P, *args) if e.window_end_ns < 1500e9 and e.steady]
    assert early and all(e.components[0].direction_basis == "vertical_velocity" for e in early)
    late = _late(_run(_P, *args), 1700.0)
    assert len(late) >= 20
    for e in late:
        c = e.components[0]
        assert c.direction_basis == "previous_estimate" and not c.direction_ambiguous
        assert abs(c.rel_dir_deg) < 3.0  # following
        assert abs((c.dir_to_deg - WAVE_DIR_TO_DEG + 180) % 360 - 180) < 3.0
        # three roots of eq. 6; the remembered 10 s wave decides
        assert c.branch == "low" and c.branch_basis == "previous_estimate"
        assert not c.following_sea_ambiguous
        assert c.period_s == pytest.approx(PERIOD_S, rel=0.05)
        assert {a.branch for a in c.alternatives if a.kind == "branch"} == {"high", "outrun"}
        assert "previous_estimate_used" in e.flags and "direction_ambiguous" not in e.flags
    forgetful = _late(_run(_P.with_(memory_max_age_s=0.0), *args), 1700.0)
    assert len(forgetful) == len(late)
    for e in forgetful:
        c = e.components[0]
        assert c.direction_basis == "prior" and c.direction_ambiguous
        assert abs(c.rel_dir_deg) > 177.0  # the bow reading
        assert c.branch_basis == "single_root"  # from ahead: one root
        assert "previous_estimate_used" not in e.flags


def test_the_memory_ends_at_its_age_limit() -> None:
    """A remembered decision serves ``memory_max_age_s`` after its window ended, no longer; it
    takes two remembered readings to decide (:func:`test_a_remembered_reading_needs_a_majority`),
    so the memory ends that long after the last but one."""
    args = _voyage([(0.0, 240.0), (1500.0, 60.0)], 3300.0, vertical_until_s=1500.0)
    p = _P.with_(memory_max_age_s=600.0)
    # only steady windows are remembered
    ends = sorted(e.window_end_ns for e in _run(p, *args)
                  if e.components[0].direction_basis == "vertical_velocity" and e.steady)
    late = _late(_run(p, *args), 1700.0)
    within = [e for e in late if e.window_end_ns - ends[-2] <= 600e9]
    beyond = [e for e in late if e.window_end_ns - ends[-2] > 600e9]
    assert within and beyond
    assert all(e.components[0].direction_basis == "previous_estimate" for e in within)
    assert all(e.components[0].direction_basis == "prior" for e in beyond)


def test_reset_forgets_the_sea() -> None:
    args = _voyage([(0.0, 240.0)], 1400.0, vertical_until_s=1400.0)
    est = GpsVelocityEstimator(_P)
    t, u, v, h, wd = args
    est.update(t, u, v, h, w_down_m_s=wd)
    assert est._memory  # the state reset() must clear
    est.reset()
    assert est._memory == []


def test_a_remembered_reading_needs_a_majority() -> None:
    """Remembered readings that disagree in equal numbers decide nothing; a reading supported
    by more than twice as many as the other is taken (a wrong decision or two do not carry)."""
    from gateway.estimators.gps_velocity.results import Remembered

    t, u, v, h, wd = _voyage([(0.0, 240.0), (1500.0, 60.0)], 3200.0, vertical_until_s=1500.0)
    first = t < 1500e9

    def late_bases(n_opposite_of_three: int) -> list[tuple[str, float]]:
        est = GpsVelocityEstimator(_P)
        est.update(t[first], u[first], v[first], h[first], w_down_m_s=wd[first])
        good = list(est._memory)  # planting readings
        assert len(good) >= 12
        # the opposite direction at the period of the bow reading under way (15.6 s)
        opposite = [Remembered(m.t_ns, (m.dir_from_deg + 180.0) % 360.0, 15.6) for m in good]
        est._memory = good + opposite[: len(good) * n_opposite_of_three // 3]
        out = est.update(t[~first], u[~first], v[~first], h[~first], w_down_m_s=wd[~first])
        return [(e.components[0].direction_basis, e.components[0].rel_dir_deg)
                for e in out if e.window_start_ns >= 1700e9 and e.steady]

    tied = late_bases(3)
    assert tied and all(b == "prior" and abs(r) > 177.0 for b, r in tied)
    outvoted = late_bases(1)
    assert outvoted and all(b == "previous_estimate" and abs(r) < 3.0 for b, r in outvoted)


def test_encounter_frequencies_just_above_the_maximum_read_at_the_caustic() -> None:
    """Eq. 6's w_e = w - w^2 U cos(beta) / g peaks at g / (4 U cos beta); up to
    ``_CAUSTIC_MARGIN`` above it the low and high roots are the double root g / (2 U cos beta);
    beyond, and below the maximum, the roots are eq. 6's own."""
    ua = 5.0
    w_max = G / (4.0 * ua)
    we = np.array([0.5 * w_max, 0.999 * w_max, 1.05 * w_max, (1 + _CAUSTIC_MARGIN) * w_max,
                   (1 + _CAUSTIC_MARGIN) * 1.01 * w_max])
    raw = wave_frequency_roots(we, ua)
    out = _at_caustic(we, ua, raw)
    np.testing.assert_array_equal(out[:2], raw[:2])
    np.testing.assert_allclose(out[2:4, :2], 2.0 * w_max)
    assert np.isnan(out[4, :2]).all()
    np.testing.assert_array_equal(out[:, 2], raw[:, 2])  # the outrun root untouched
    # head seas have no maximum
    np.testing.assert_array_equal(_at_caustic(we, -ua, wave_frequency_roots(we, -ua)),
                                  wave_frequency_roots(we, -ua))
    # a scalar
    assert _at_caustic(1.05 * w_max, ua, wave_frequency_roots(1.05 * w_max, ua))[0] == \
        pytest.approx(2.0 * w_max)
