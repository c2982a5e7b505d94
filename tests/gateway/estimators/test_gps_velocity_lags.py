"""The hull's lags of the GPS-velocity estimator (issue 19): Arai et al. 2011 eq. 7,
``F = 1 / sqrt(1 + (T w / 2 pi)^2)``, at the encounter frequency of eq. 6 as the paper writes it
(``lag_frequency = "encounter"``, the default), against closed forms and through the estimator on
synthetic surge and sway records lagged at w_e, where the old ``"wave"`` setting is off by
``F(w_e) / F(w)``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gateway.constants import G_M_S2
from gateway.estimators.gps_velocity import GpsVelocityParams, estimate_gps_velocity
from gateway.estimators.gps_velocity.equations import (
    encounter_frequency,
    response_complex,
    response_magnitude,
    wave_frequency_roots,
)
from gateway.estimators.gps_velocity.results import GpsWaveEstimate

T_LON_S = 20.0  # a ship's surge lag: F(w_e) and F(w) differ a lot under way

#: Times (ns), surge and sway over ground, heading: what estimate_gps_velocity takes first.
Args = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _f_closed(t_s: float, w_rad_s: float) -> float:
    """Eq. 7 written out."""
    return 1.0 / math.sqrt(1.0 + (t_s * w_rad_s / (2.0 * math.pi)) ** 2)


# -- eq. 7 at the encounter frequency: closed forms -------------------------------------------

def test_the_default_is_eq7_as_written() -> None:
    assert GpsVelocityParams().lag_frequency == "encounter"
    assert GpsVelocityParams(lag_frequency="wave").lag_frequency == "wave"
    with pytest.raises(ValueError, match="lag_frequency"):
        GpsVelocityParams(lag_frequency="both")  # type: ignore[arg-type]


def test_head_sea() -> None:
    # w = 0.6 rad/s, U = 5 m/s, beta = 180: w_e = 0.6 + 0.36 * 5 / 9.81 = 0.783486
    # T w_e / 2 pi = 20 * 0.783486 / 6.283185 = 2.493914; F = 1 / sqrt(1 + 6.219608) = 0.372172
    we = float(encounter_frequency(0.6, 5.0, 180.0))
    assert we == pytest.approx(0.6 + 0.36 * 5.0 / G_M_S2, abs=1e-12)
    assert we == pytest.approx(0.783486, abs=1e-6)
    f = float(response_magnitude(we, T_LON_S))
    assert f == pytest.approx(_f_closed(T_LON_S, we), rel=1e-12)
    assert f == pytest.approx(0.372172, abs=1e-6)
    # at the wave frequency it would be 1 / sqrt(1 + (20 * 0.6 / 2 pi)^2) = 0.463860: the
    # hull meets the wave faster than it passes a fixed point, so it lags more
    assert float(response_magnitude(0.6, T_LON_S)) == pytest.approx(0.463860, abs=1e-6)


def test_following_sea_outrun() -> None:
    # w = 2.5 rad/s, U = 5 m/s, beta = 0: w_e = 2.5 - 6.25 * 5 / 9.81 = -0.685525 < 0 (the
    # ship outruns the wave); the lag of a real signal at |w_e|: the same magnitude, the
    # conjugate phase
    we = float(encounter_frequency(2.5, 5.0, 0.0))
    assert we == pytest.approx(2.5 - 6.25 * 5.0 / G_M_S2, abs=1e-12)
    assert we == pytest.approx(-0.685525, abs=1e-6)
    assert float(response_magnitude(we, T_LON_S)) == pytest.approx(
        _f_closed(T_LON_S, abs(we)), rel=1e-12)
    h_neg = complex(response_complex(we, T_LON_S))
    h_pos = complex(response_complex(abs(we), T_LON_S))
    assert h_neg == pytest.approx(h_pos.conjugate(), abs=1e-15)
    assert math.atan2(h_neg.imag, h_neg.real) == pytest.approx(
        math.atan(T_LON_S * abs(we) / (2.0 * math.pi)), abs=1e-12)  # a phase lead of +atan


def test_three_branches_meet_the_hull_at_one_frequency() -> None:
    # a following sea at U = 5: |w_e| = 0.3 < g / (4 U) = 0.490 has three roots; eq. 6 maps
    # each to +-0.3, so eq. 7 at the encounter frequency is one number for all three, while at
    # the wave frequency it differs per branch
    we_abs, u = 0.3, 5.0
    roots = wave_frequency_roots(we_abs, u)
    assert np.all(np.isfinite(roots))
    # closed forms of the roots: w - w^2 U / g = +0.3 (two) and = -0.3 (one)
    a = u / G_M_S2
    low = (1.0 - math.sqrt(1.0 - 4.0 * a * we_abs)) / (2.0 * a)
    high = (1.0 + math.sqrt(1.0 - 4.0 * a * we_abs)) / (2.0 * a)
    outrun = (1.0 + math.sqrt(1.0 + 4.0 * a * we_abs)) / (2.0 * a)
    assert roots == pytest.approx([low, high, outrun], rel=1e-9)
    we = encounter_frequency(roots, u, 0.0)
    assert we == pytest.approx([we_abs, we_abs, -we_abs], abs=1e-9)
    f_enc = response_magnitude(we, T_LON_S)
    assert f_enc == pytest.approx([_f_closed(T_LON_S, we_abs)] * 3, rel=1e-9)
    f_wave = response_magnitude(roots, T_LON_S)
    assert f_wave == pytest.approx([_f_closed(T_LON_S, w) for w in (low, high, outrun)],
                                   rel=1e-12)
    assert f_wave[0] > f_wave[1] > f_wave[2]


# -- through the estimator ---------------------------------------------------------------------

def _record(p: GpsVelocityParams, bin_k: int, speed_m_s: float, beta_deg: float,
            branch: int, amp_m: float) -> tuple[Args, np.ndarray, float, float]:
    """A regular long-crested wave met at encounter bin ``bin_k`` by a hull at ``speed_m_s``
    (through the water = over ground: no current), the wave of eq. 6's root ``branch``: surge
    and sway over ground with the hull's lags of eq. 7 applied at the signed w_e (as
    :mod:`gateway.sim.vessel` models a hull under way), and the vertical velocity of a hull
    following the surface. Returns the estimator's arguments, ``w_down_m_s``, w and w_e."""
    n = p.window_samples + p.margin_samples + 40
    t = np.arange(n) / p.fs_hz
    t0 = t - t[-p.n_fft]  # the window's own time base: the bin exact
    we_abs = 2.0 * math.pi * bin_k * p.fs_hz / p.n_fft
    b = math.radians(beta_deg)
    w = float(wave_frequency_roots(we_abs, speed_m_s * math.cos(b))[branch])
    assert math.isfinite(w)
    we = float(encounter_frequency(w, speed_m_s, beta_deg))
    assert abs(abs(we) - we_abs) < 1e-9
    e = w * amp_m * np.exp(1j * we * t0)  # particle velocity along the propagation direction
    u = (complex(response_complex(we, p.t_lon_s)) * math.cos(b) * e).real + speed_m_s
    v = (complex(response_complex(we, p.t_lat_s)) * math.sin(b) * e).real
    w_down = amp_m * we * np.sin(we * t0)  # -d zeta / dt, zeta = a cos(w_e t)
    args: Args = ((t * 1e9).astype(np.int64), u, v, np.zeros(n))
    return args, w_down, w, we


def _both(p: GpsVelocityParams, args: Args,
          w_down: np.ndarray) -> tuple[GpsWaveEstimate, GpsWaveEstimate]:
    enc = estimate_gps_velocity(*args, params=p, w_down_m_s=w_down)
    wave = estimate_gps_velocity(*args, params=p.with_(lag_frequency="wave"), w_down_m_s=w_down)
    return enc, wave


# "drifting" takes U_TW = 0: eq. 6 gets the speed from the velocity over ground
_P = GpsVelocityParams.preset("paper-1hz", water_speed="drifting", encounter_velocity="ground",
                              t_lon_s=T_LON_S, t_lat_s=12.0)


def test_head_sea_amplitude_through_the_lag_at_we() -> None:
    """Head sea at 5 m/s (w_e = 0.49 rad/s, a 15.5 s wave met every 12.8 s): the encounter
    setting gives the amplitude back; the wave setting under-corrects by F(w_e) / F(w) = 0.88."""
    a = 0.8
    args, wd, w, we = _record(_P, 20, 5.0, 180.0, 0, a)
    enc, wave = _both(_P, args, wd)
    c = enc.components[0]
    assert c.branch == "low" and not c.direction_ambiguous
    assert c.rel_dir_deg == pytest.approx(180.0, abs=0.5) or \
        c.rel_dir_deg == pytest.approx(-180.0, abs=0.5)
    assert c.period_s == pytest.approx(2.0 * math.pi / w, rel=5e-3)
    assert c.amplitude_m == pytest.approx(a, rel=0.01)
    factor = _f_closed(T_LON_S, we) / _f_closed(T_LON_S, w)
    assert factor == pytest.approx(0.88, abs=0.01)
    assert wave.components[0].amplitude_m == pytest.approx(a * factor, rel=0.01)
    assert enc.hs_m == pytest.approx(4.0 * math.sqrt(a**2 / 2.0), rel=0.01)


def _outrun_reading(e: GpsWaveEstimate) -> tuple[float, float, float]:
    """(amplitude, period, rel_dir_deg) of the outrun reading of the first component: the
    published one or an alternative (which is published is the 180 deg decision's and, this
    close above eq. 6's maximum, the caustic reading's, not eq. 7's)."""
    c = e.components[0]
    if c.branch == "outrun":
        return c.amplitude_m, c.period_s, c.rel_dir_deg
    alt = min((x for x in c.alternatives if x.branch == "outrun"),
              key=lambda x: abs(x.rel_dir_deg))
    return alt.amplitude_m, alt.period_s, alt.rel_dir_deg


def test_outrun_following_sea_amplitude_through_the_conjugate_lag() -> None:
    """Following sea at 5 m/s, |w_e| = 0.52 > g / (4 U): eq. 6's one root is a 2.6 s wave the
    ship outruns (w_e < 0). The encounter setting takes the lag at |w_e| back; the wave setting
    divides by F at 2.4 rad/s and reads 4 times too high."""
    a = 0.2
    args, wd, w, we = _record(_P, 21, 5.0, 0.0, 2, a)
    assert we < 0
    assert np.isnan(wave_frequency_roots(abs(we), 5.0)[:2]).all()  # the outrun root alone
    enc, wave = _both(_P, args, wd)
    amp, period, rel = _outrun_reading(enc)
    assert rel == pytest.approx(0.0, abs=0.5)
    assert period == pytest.approx(2.0 * math.pi / w, rel=5e-3)
    assert amp == pytest.approx(a, rel=0.01)
    factor = _f_closed(T_LON_S, abs(we)) / _f_closed(T_LON_S, w)
    assert factor == pytest.approx(4.0, abs=0.1)
    assert _outrun_reading(wave)[0] == pytest.approx(a * factor, rel=0.02)


def test_outrun_direction_decided_by_the_vertical_velocity_with_a_large_lag() -> None:
    """The same outrun wave: with the lag's phase removed as the hull applied it, the vertical
    velocity decides the 180 deg question (with the conjugate lag it did for T = 5 s, where the
    phase error is under 90 deg, and failed for T = 20 s). Its |w_e| is 6 % above eq. 6's
    maximum, where a spread following sea's energy piles up: the published reading is the
    caustic's, and the outrun wave stays an alternative in the same direction, flagged."""
    args, wd, w, _ = _record(_P, 21, 5.0, 0.0, 2, 0.2)
    c = estimate_gps_velocity(*args, params=_P, w_down_m_s=wd).components[0]
    assert c.direction_basis == "vertical_velocity" and not c.direction_ambiguous
    assert c.rel_dir_deg == pytest.approx(0.0, abs=0.5)
    assert c.following_sea_ambiguous and c.branch_basis == "lowest_root"
    out = next(x for x in c.alternatives if x.kind == "branch" and x.branch == "outrun")
    assert out.rel_dir_deg == pytest.approx(0.0, abs=0.5)
    assert out.period_s == pytest.approx(2.0 * math.pi / w, rel=5e-3)


def test_oblique_sea_both_lags() -> None:
    """Bow-quartering sea (beta = 135) at 5 m/s: surge and sway through their own lags at w_e
    (T_lon 20 s, T_lat 12 s); the encounter setting gives amplitude and direction back."""
    a = 0.5
    args, wd, w, we = _record(_P, 24, 5.0, 135.0, 0, a)
    enc, wave = _both(_P, args, wd)
    c = enc.components[0]
    assert c.rel_dir_deg == pytest.approx(135.0, abs=0.5)
    assert c.period_s == pytest.approx(2.0 * math.pi / w, rel=5e-3)
    assert c.amplitude_m == pytest.approx(a, rel=0.01)
    # the wave setting: both axes under-corrected, in energy
    b = math.radians(135.0)
    factor = math.sqrt((math.cos(b) * _f_closed(T_LON_S, we) / _f_closed(T_LON_S, w)) ** 2
                       + (math.sin(b) * _f_closed(12.0, we) / _f_closed(12.0, w)) ** 2)
    assert factor < 0.95
    assert wave.components[0].amplitude_m == pytest.approx(a * factor, rel=0.03)


def test_following_sea_branches_share_the_lag() -> None:
    """Three roots (|w_e| = 0.39 at 5 m/s following): the published low-branch reading and its
    alternatives. At the encounter frequency every branch divides by the same F(|w_e|), so their
    amplitudes go as 1 / w (eq. 9); at the wave frequency each divides by its own F(w)."""
    a = 0.5
    args, wd, w, we = _record(_P, 16, 5.0, 0.0, 0, a)
    roots = wave_frequency_roots(we, 5.0, _P.max_wave_freq_rad_s)
    enc, wave = _both(_P, args, wd)
    for est, at_we in ((enc, True), (wave, False)):
        c = est.components[0]
        assert c.branch == "low" and c.following_sea_ambiguous
        alts = {x.branch: x for x in c.alternatives if x.kind == "branch"}
        assert set(alts) == {"high", "outrun"}
        for name, w_br in (("high", roots[1]), ("outrun", roots[2])):
            f_lo, f_br = ((1.0, 1.0) if at_we else
                          (_f_closed(T_LON_S, roots[0]), _f_closed(T_LON_S, w_br)))
            expected = (f_lo * roots[0]) / (f_br * w_br)
            assert alts[name].amplitude_m / c.amplitude_m == pytest.approx(expected, rel=0.03), \
                (at_we, name)
    assert enc.components[0].amplitude_m == pytest.approx(a, rel=0.01)
    assert wave.components[0].amplitude_m == pytest.approx(
        a * _f_closed(T_LON_S, we) / _f_closed(T_LON_S, w), rel=0.01)
