"""Tests of the GPS-velocity estimator (seed 2, section 3): each equation against hand-computed
values, the splitter, the water-speed model, the online machinery, an end-to-end transit and
the message format of ``/waves/gps_velocity`` (``docs/interfaces.md``)."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.base import WaterSpeed
from gateway.estimators.gps_velocity import (
    BRANCHES,
    G,
    GpsVelocityEstimator,
    GpsVelocityParams,
    amplitude_sigma,
    averaged_sigma,
    bins_in_period_band,
    encounter_frequency,
    estimate_gps_velocity,
    frequency_sigma,
    response_complex,
    response_magnitude,
    velocity_direction,
    wave_amplitude,
    wave_frequency_roots,
)
from gateway.samples import Sample

# ---------------------------------------------------------------------------------------------
# Eq. 7
# ---------------------------------------------------------------------------------------------


def test_eq7_response_hand_values() -> None:
    # T w / 2 pi = 1 -> 1 / sqrt(2)
    assert response_magnitude(1.0, 2.0 * math.pi) == pytest.approx(1.0 / math.sqrt(2.0))
    # T = 10 s, w = 0.5: x = 5 / (2 pi) = 0.795775, F = 1 / sqrt(1.633257) = 0.782479
    assert response_magnitude(0.5, 10.0) == pytest.approx(0.782479, abs=1e-6)
    assert response_magnitude(3.0, 0.0) == 1.0
    # the complex lag: magnitude eq. 7, phase -atan(T w / 2 pi)
    h = complex(response_complex(0.5, 10.0))
    assert abs(h) == pytest.approx(0.782479, abs=1e-6)
    assert math.degrees(math.atan2(h.imag, h.real)) == pytest.approx(-38.5119, abs=1e-3)


def test_eq7_is_the_simulators_lag() -> None:
    # gateway.sim.vessel: 1 / (1 + i w tau) with T = 2 pi tau
    tau, w = 1.3, np.linspace(0.1, 3.0, 7)
    assert np.allclose(response_complex(w, 2.0 * math.pi * tau), 1.0 / (1.0 + 1j * w * tau))


# ---------------------------------------------------------------------------------------------
# Eq. 6 and its inversion
# ---------------------------------------------------------------------------------------------


def test_eq6_encounter_frequency_hand_values() -> None:
    # w = 0.6, U = 5: w^2 U / g = 0.36 * 5 / 9.81 = 0.183486
    assert encounter_frequency(0.6, 5.0, 180.0) == pytest.approx(0.783486, abs=1e-6)
    assert encounter_frequency(0.6, 5.0, 90.0) == pytest.approx(0.6, abs=1e-12)
    assert encounter_frequency(0.6, 5.0, 0.0) == pytest.approx(0.416514, abs=1e-6)
    assert encounter_frequency(0.6, 0.0, 0.0) == pytest.approx(0.6)


def test_eq6_inversion_head_sea_single_root() -> None:
    r = wave_frequency_roots(0.783486, 5.0 * math.cos(math.pi))
    assert r[0] == pytest.approx(0.6, abs=1e-6)
    assert np.isnan(r[1]) and np.isnan(r[2])


def test_eq6_inversion_following_sea_triple_root() -> None:
    # a = U / g = 5 / 9.81 = 0.509684, |w_e| = 0.382: disc = 1 - 4 a w_e = 0.221197
    # low  = 2 w_e / (1 + sqrt(disc)) = 0.764 / 1.470317 = 0.519612
    # high = (1 + sqrt(disc)) / (2 a) = 1.470317 / 1.019368 = 1.442382
    # outrun = (1 + sqrt(1 + 4 a w_e)) / (2 a) = (1 + 1.333706) / 1.019368 = 2.289372
    r = wave_frequency_roots(0.382, 5.0)
    assert r == pytest.approx([0.519612, 1.442382, 2.289372], abs=1e-5)
    a = 5.0 / G
    assert r[0] - a * r[0] ** 2 == pytest.approx(0.382)  # w_e > 0
    assert r[1] - a * r[1] ** 2 == pytest.approx(0.382)
    assert r[2] - a * r[2] ** 2 == pytest.approx(-0.382)  # the ship outruns it
    # the implausible roots are dropped
    r2 = wave_frequency_roots(0.382, 5.0, max_wave_freq_rad_s=2.0)
    assert np.isfinite(r2[:2]).all() and np.isnan(r2[2])


def test_eq6_inversion_turning_point_and_beyond() -> None:
    a = 5.0 / G
    we = 1.0 / (4.0 * a)  # the maximum w_e > 0 reachable in a following sea
    r = wave_frequency_roots(we, 5.0)
    assert r[0] == pytest.approx(1.0 / (2.0 * a)) and r[1] == pytest.approx(1.0 / (2.0 * a))
    r = wave_frequency_roots(1.1 * we, 5.0)  # beyond: only the outrun root
    assert np.isnan(r[0]) and np.isnan(r[1]) and np.isfinite(r[2])
    assert BRANCHES == ("low", "high", "outrun")


@settings(max_examples=200, deadline=None)
@given(w=st.floats(0.2, 3.0), u=st.floats(0.0, 8.0), beta=st.floats(-180.0, 180.0))
def test_eq6_inversion_recovers_the_wave(w: float, u: float, beta: float) -> None:
    we = float(encounter_frequency(w, u, beta))
    if abs(we) < 1e-3:
        return
    r = wave_frequency_roots(abs(we), u * math.cos(math.radians(beta)))
    assert np.nanmin(np.abs(r - w)) < 1e-6 * max(1.0, w)


# ---------------------------------------------------------------------------------------------
# Eqs. 8-9
# ---------------------------------------------------------------------------------------------


def test_eq8_eq9_hand_values() -> None:
    v, b = velocity_direction(0.3, 0.4, True)
    assert float(v) == pytest.approx(0.5) and float(b) == pytest.approx(53.130102, abs=1e-6)
    v, b = velocity_direction(0.3, 0.4, False)
    assert float(b) == pytest.approx(-53.130102, abs=1e-6)
    v, b = velocity_direction(0.0, 0.4, False)  # pure sway: the axis is +-90
    assert float(b) == pytest.approx(90.0)
    assert wave_amplitude(0.5, 0.5, 0.8) == pytest.approx(1.25)  # 0.5 / (0.8 * 0.5)


def _two_waves(t: np.ndarray, p: GpsVelocityParams,
               waves: list[tuple[float, float, float, float]]) -> tuple[np.ndarray, ...]:
    """Surge, sway, vertical (down) of long-crested waves (w, A, beta_deg, phase) at zero speed:
    particle velocity w A along beta through the lags of eq. 7; the hull follows the surface."""
    u = np.zeros_like(t)
    v = np.zeros_like(t)
    wd = np.zeros_like(t)
    for w, a, beta, ph in waves:
        e = np.exp(1j * (w * t + ph))
        b = math.radians(beta)
        u += (complex(response_complex(w, p.t_lon_s)) * w * a * math.cos(b) * e).real
        v += (complex(response_complex(w, p.t_lat_s)) * w * a * math.sin(b) * e).real
        wd += (-1j * w * a * e).real  # heave rate down = -d zeta / dt
    return u, v, wd


def test_eq8_eq9_two_component_synthetic() -> None:
    """Two regular waves on exact bins, different lags per axis: periods, amplitudes and
    directions back, the 180 deg ambiguity decided by the vertical velocity."""
    p = GpsVelocityParams.preset("paper-1hz", t_lon_s=8.0, t_lat_s=4.0, water_speed="drifting")
    n = p.window_samples + p.margin_samples + 40
    t = np.arange(n) / p.fs_hz
    df = p.fs_hz / p.n_fft
    w1, w2 = 2 * math.pi * 20 * df, 2 * math.pi * 45 * df  # 12.8 s and 5.7 s
    # the window ends at the record's end: put the bins in the window's own time base
    t0 = t - t[-p.n_fft]
    u, v, wd = _two_waves(t0, p, [(w1, 0.8, 150.0, 0.3), (w2, 0.3, -60.0, 1.9)])
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, np.full(n, 40.0), params=p,
                              w_down_m_s=wd)
    assert len(e.components) >= 2
    c1, c2 = e.components[0], e.components[1]
    # the peak is the centroid of the elevation lobe (A_k^2 = E_k / w_k^2 weighs the lower
    # side bin of the Hann main lobe a little more): within a fifth of a bin
    assert abs(1 / c1.encounter_period_s - w1 / (2 * math.pi)) < 0.2 * df
    assert abs(1 / c2.encounter_period_s - w2 / (2 * math.pi)) < 0.2 * df
    assert c1.period_s == pytest.approx(2 * math.pi / w1, rel=5e-3)
    assert c1.amplitude_m == pytest.approx(0.8, rel=0.01)
    assert c2.amplitude_m == pytest.approx(0.3, rel=0.01)
    assert c1.height_m == pytest.approx(2 * c1.amplitude_m)
    assert c1.rel_dir_deg == pytest.approx(150.0, abs=0.5)
    assert c2.rel_dir_deg == pytest.approx(-60.0, abs=0.5)
    assert c1.dir_to_deg == pytest.approx(190.0, abs=0.5)
    assert c1.dir_from_deg == pytest.approx(10.0, abs=0.5)
    assert not c1.direction_ambiguous and not c2.direction_ambiguous
    assert "vertical_used" in e.flags
    # Hs from the components: 4 sqrt((0.8^2 + 0.3^2) / 2)
    assert e.hs_m == pytest.approx(4 * math.sqrt((0.8**2 + 0.3**2) / 2), rel=0.01)
    # without the vertical velocity: the prior picks one of the two and says so
    e2 = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, np.full(n, 40.0), params=p)
    c = e2.components[0]
    assert c.direction_ambiguous and "direction_ambiguous" in e2.flags
    assert abs(c.rel_dir_deg) >= 90.0  # "bow" prior
    assert c.rel_dir_deg == pytest.approx(150.0, abs=0.5)
    alt = [a for a in c.alternatives if a.kind == "180"]
    assert alt and alt[0].rel_dir_deg == pytest.approx(-30.0, abs=0.5)
    c2b = next(x for x in e2.components if x.period_s < 8)
    assert c2b.period_s == pytest.approx(c2.period_s)
    assert c2b.rel_dir_deg == pytest.approx(120.0, abs=0.5)  # -60 mirrored to the bow
    assert c2b.amplitude_m == pytest.approx(0.3, rel=0.01)  # same at zero speed


def test_following_sea_ambiguity_is_reported() -> None:
    """A following swell at 5 m/s: the three roots of eq. 6 are published as alternatives."""
    p = GpsVelocityParams.preset("paper-1hz", water_speed="drifting", t_lon_s=0.0, t_lat_s=0.0)
    n = p.window_samples + p.margin_samples + 40
    t = np.arange(n) / p.fs_hz
    df = p.fs_hz / p.n_fft
    we = 2 * math.pi * 16 * df  # the encounter bin (16 s)
    speed = 5.0
    w = float(wave_frequency_roots(we, speed)[0])  # the wave that gives it, 0.52 rad/s
    t0 = t - t[-p.n_fft]
    a, beta = 0.5, 0.0
    u = w * a * np.cos(we * t0) * math.cos(math.radians(beta)) + speed
    v = np.zeros(n)
    # "drifting" takes U_TW = 0: tell eq. 6 the speed through the water via the ground speed
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, np.zeros(n),
                              params=p.with_(encounter_velocity="ground"),
                              w_down_m_s=we * a * np.sin(we * t0))  # -d zeta / dt
    c = e.components[0]
    assert c.following_sea_ambiguous and "following_sea_ambiguous" in e.flags
    assert c.branch == "low"
    # the encounter peak within a fifth of a bin; eq. 6 stretches it by |dw / dw_e| = 2.2
    assert abs(1 / c.encounter_period_s - we / (2 * math.pi)) < 0.2 * df
    assert c.period_s == pytest.approx(2 * math.pi / w, rel=1e-2)
    assert c.rel_dir_deg == pytest.approx(0.0, abs=0.5)
    assert not c.direction_ambiguous
    assert c.amplitude_m == pytest.approx(a, rel=0.01)
    roots = wave_frequency_roots(we, speed, p.max_wave_freq_rad_s)
    alts = {x.branch: x for x in c.alternatives if x.kind == "branch"}
    assert set(alts) == {"high", "outrun"}
    # the alternatives' periods are the roots at the component's centre of energy
    assert alts["high"].period_s == pytest.approx(2 * math.pi / roots[1], rel=2e-2)
    assert alts["outrun"].period_s == pytest.approx(2 * math.pi / roots[2], rel=2e-2)
    # the same velocity amplitude means a smaller wave at a higher frequency (eq. 9)
    assert alts["high"].amplitude_m == pytest.approx(a * w / roots[1], rel=0.03)


def test_hull_lag_at_the_encounter_frequency() -> None:
    """``lag_frequency = "encounter"``: a following swell at 5 m/s, the hull's surge lagged at the
    encounter frequency (as a hull at speed responds), is taken back through that lag (it used to
    fail on a shape mismatch); the lag at the wave frequency gets the amplitude wrong."""
    p = GpsVelocityParams.preset("paper-1hz", water_speed="drifting", t_lon_s=20.0,
                                 t_lat_s=20.0, encounter_velocity="ground")
    n = p.window_samples + p.margin_samples + 40
    t = np.arange(n) / p.fs_hz
    df = p.fs_hz / p.n_fft
    we = 2 * math.pi * 16 * df
    speed = 5.0
    w = float(wave_frequency_roots(we, speed)[0])
    t0 = t - t[-p.n_fft]
    a = 0.5
    lag = complex(response_complex(we, p.t_lon_s))
    u = (lag * w * a * np.exp(1j * we * t0)).real + speed
    args = ((t * 1e9).astype(np.int64), u, np.zeros(n), np.zeros(n))
    wd = we * a * np.sin(we * t0)
    enc = estimate_gps_velocity(*args, params=p.with_(lag_frequency="encounter"), w_down_m_s=wd)
    wave = estimate_gps_velocity(*args, params=p.with_(lag_frequency="wave"), w_down_m_s=wd)
    c = enc.components[0]
    assert c.amplitude_m == pytest.approx(a, rel=0.01)
    assert c.period_s == pytest.approx(2 * math.pi / w, rel=1e-2)
    assert c.rel_dir_deg == pytest.approx(0.0, abs=0.5)
    assert abs(wave.components[0].amplitude_m - a) > 0.03


# ---------------------------------------------------------------------------------------------
# Eqs. 10-13
# ---------------------------------------------------------------------------------------------


def test_eq12_frequency_sigma() -> None:
    assert frequency_sigma(5.0, 1024) == pytest.approx(0.0306796, abs=1e-7)
    assert frequency_sigma(1.0, 256) == pytest.approx(0.0245437, abs=1e-7)


def test_eq10_eq11_amplitude_sigma_hand_values() -> None:
    # A 0.5, w 0.6, F 0.8, sigma_U 0.01, sigma_w 0.0307:
    # sqrt(1e-4 / 0.64 + 0.25 * 0.0307^2) / 0.6 = sqrt(1.5625e-4 + 2.35623e-4) / 0.6
    assert amplitude_sigma(0.5, 0.6, 0.8, 0.01, 0.0307) == pytest.approx(0.032992, abs=1e-6)
    # as printed in the paper (sigma_U^2 / F): sqrt(1.25e-4 + 2.35623e-4) / 0.6
    assert amplitude_sigma(0.5, 0.6, 0.8, 0.01, 0.0307, paper_form=True) == pytest.approx(
        0.031650, abs=1e-6)
    # eq. 10 by finite differences: A = U / (F w)
    f, w, uu = 0.8, 0.6, 0.24
    dadu = 1.0 / (f * w)
    dadw = -uu / (f * w**2)
    a = uu / (f * w)
    assert dadw == pytest.approx(-a / w)
    assert amplitude_sigma(a, w, f, 0.01, 0.03) == pytest.approx(
        math.hypot(dadu * 0.01, dadw * 0.03))


def test_eq13_bins_in_period_band() -> None:
    # T = 5 s, Delta T = 1 s, N = 256, 1 Hz: 4 / 99 * 256 = 10.34 -> 10 bins
    assert int(bins_in_period_band(5.0, 1.0, 256, 1.0)) == 10
    f = np.arange(129) / 256.0
    n = np.count_nonzero((f >= 1 / 5.5) & (f <= 1 / 4.5))
    assert n == 10
    # T = 10 s, Delta T = 1 s, 5 Hz, 1024: 4 / 399 * 1024 * 0.2 = 2.05 -> 2
    assert int(bins_in_period_band(10.0, 1.0, 1024, 5.0)) == 2
    assert int(bins_in_period_band(40.0, 1.0, 256, 1.0)) == 1  # at least one
    assert averaged_sigma(0.03, 10) == pytest.approx(0.03 / math.sqrt(10))


# ---------------------------------------------------------------------------------------------
# Parameters and the message
# ---------------------------------------------------------------------------------------------


def test_presets_table3() -> None:
    p1 = GpsVelocityParams.preset("paper-1hz")
    p5 = GpsVelocityParams.preset("paper-5hz")
    assert (p1.fs_hz, p1.n_fft, p1.segment_s) == (1.0, 256, 256.0)
    assert (p5.fs_hz, p5.n_fft, p5.segment_s) == (5.0, 1024, 204.8)
    assert p1.current_cutoff_hz == pytest.approx(1 / 60)
    assert GpsVelocityParams.preset("paper-5hz", window="boxcar").window == "boxcar"
    with pytest.raises(dataclasses.FrozenInstanceError):
        p1.fs_hz = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        GpsVelocityParams.preset("nope")
    with pytest.raises(ValueError):
        GpsVelocityParams(current_cutoff_hz=0.6)
    with pytest.raises(ValueError):
        GpsVelocityParams(water_speed="mmg")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Synthetic transit: current + waves, turns
# ---------------------------------------------------------------------------------------------


def _synthetic(duration: float, headings: list[tuple[float, float]], speed: float,
               cur: tuple[float, float], fs: float = 1.0, seed: int = 0,
               wave: tuple[float, float, float] = (2 * math.pi / 10.0, 0.6, 60.0)
               ) -> tuple[np.ndarray, ...]:
    """A ship at constant speed through the water with instantaneous-ish heading changes
    (ramped at 1 deg/s), a current over ground and one long-crested wave fixed in the earth
    frame (dir_to), as surge/sway over ground on the heading axes."""
    t = np.arange(0.0, duration, 1.0 / fs)
    hdg = np.full(t.size, headings[0][1])
    for (t1, h1), (_, h0) in zip(headings[1:], headings[:-1], strict=True):
        d = (h1 - h0 + 180) % 360 - 180
        ramp = np.clip((t - t1) / abs(d), 0, 1) if d else np.zeros(t.size)
        hdg = np.where(t >= t1, h0 + d * ramp, hdg)
    psi = np.radians(hdg)
    cn = cur[0] * math.cos(math.radians(cur[1]))
    ce = cur[0] * math.sin(math.radians(cur[1]))
    w, a, th = wave
    k = w * w / G
    # position through the water (for the wave's phase)
    xn = np.cumsum(speed * np.cos(psi)) / fs
    ye = np.cumsum(speed * np.sin(psi)) / fs
    ph = w * t - k * (xn * math.cos(math.radians(th)) + ye * math.sin(math.radians(th)))
    vw = w * a * np.cos(ph)  # no lag (T = 0)
    vn = speed * np.cos(psi) + cn + vw * math.cos(math.radians(th))
    ve = speed * np.sin(psi) + ce + vw * math.sin(math.radians(th))
    rng = np.random.default_rng(seed)
    vn += rng.normal(0, 0.01, t.size)
    ve += rng.normal(0, 0.01, t.size)
    u = vn * np.cos(psi) + ve * np.sin(psi)
    v = -vn * np.sin(psi) + ve * np.cos(psi)
    return t, u, v, np.mod(hdg, 360.0)


def test_splitter_current_and_waves_with_turns() -> None:
    """Current from course changes (constant-speed model) and the wave part from the rest."""
    p = GpsVelocityParams.preset("paper-1hz", t_lon_s=0.0, t_lat_s=0.0)
    t, u, v, h = _synthetic(1500.0, [(0.0, 20.0), (400.0, 110.0), (800.0, 230.0)], 4.0,
                            (0.45, 300.0))
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, h, params=p)
    assert e.current_observable and "current_unobservable" not in e.flags
    assert e.current_speed_m_s == pytest.approx(0.45, abs=0.02)
    assert abs((e.current_dir_to_deg - 300.0 + 180) % 360 - 180) < 3.0
    assert e.speed_through_water_m_s == pytest.approx(4.0, abs=0.03)
    assert e.water_speed_source == "model" and e.water_speed_model == "constant-speed"
    # the wave: w = 0.628, beta = 60 - 230 = -170 (head sea from starboard)
    c = e.components[0]
    assert c.period_s == pytest.approx(10.0, rel=0.05)
    assert c.amplitude_m == pytest.approx(0.6, rel=0.1)
    assert c.rel_dir_deg == pytest.approx(-170.0, abs=3.0)


def test_current_unobservable_on_a_straight_course_without_log() -> None:
    p = GpsVelocityParams.preset("paper-1hz", t_lon_s=0.0, t_lat_s=0.0)
    t, u, v, h = _synthetic(900.0, [(0.0, 20.0)], 4.0, (0.45, 300.0))
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, h, params=p)
    assert not e.current_observable and "current_unobservable" in e.flags
    # the cross-track part is observed all the same: current set 300 vs track 20 deg
    cross = 0.45 * math.sin(math.radians(300.0 - 20.0))
    est_cross = e.current_speed_m_s * math.sin(math.radians(e.current_dir_to_deg - 20.0))
    assert est_cross == pytest.approx(cross, abs=0.02)
    # with a log the current is observable on a straight course
    stw = np.full(t.size, 4.0)
    e2 = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, h, stw, p)
    assert e2.water_speed_source == "log" and e2.current_observable
    assert e2.current_speed_m_s == pytest.approx(0.45, abs=0.03)
    # "drifting" says so
    e3 = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, h, params=p.with_(
        water_speed="drifting"))
    assert e3.water_speed_model == "drifting" and e3.speed_through_water_m_s == 0.0
    assert e3.current_speed_m_s == pytest.approx(math.hypot(4.0, 0.45), abs=0.6)


# ---------------------------------------------------------------------------------------------
# Online machinery
# ---------------------------------------------------------------------------------------------


def test_online_equals_batch_and_chunks_do_not_matter() -> None:
    p = GpsVelocityParams.preset("paper-1hz", publish_period_s=100.0, t_lon_s=0.0, t_lat_s=0.0)
    t, u, v, h = _synthetic(1000.0, [(0.0, 20.0), (350.0, 110.0)], 4.0, (0.3, 200.0))
    tn = (t * 1e9).astype(np.int64)
    one = GpsVelocityEstimator(p).update(tn, u, v, h)
    est = GpsVelocityEstimator(p)
    many = []
    for i in range(0, t.size, 37):
        many += est.update(tn[i:i + 37], u[i:i + 37], v[i:i + 37], h[i:i + 37])
    assert [e.t_ns for e in one] == [e.t_ns for e in many]
    # the first full window (256 s at 1 Hz) ends at 255 s: publish times 300, 400, ...
    assert [e.t_ns for e in one] == [int(x * 1e9) for x in range(300, 1000, 100)]
    for a, b in zip(one, many, strict=True):
        assert a.to_message() == b.to_message()
    k = int(np.searchsorted(t, 900.0)) + 1
    batch = estimate_gps_velocity(tn[:k], u[:k], v[:k], h[:k], params=p)
    assert batch.to_message() == one[-1].to_message()
    est.reset()
    assert est.estimate() is None


def test_gaps_are_never_bridged_by_zeros() -> None:
    p = GpsVelocityParams.preset("paper-1hz", publish_period_s=60.0, max_gap_s=3.0,
                                 t_lon_s=0.0, t_lat_s=0.0)
    t, u, v, h = _synthetic(1400.0, [(0.0, 20.0)], 4.0, (0.3, 200.0))
    keep = (t < 500.0) | (t >= 520.0)  # a 20 s gap
    tn = (t[keep] * 1e9).astype(np.int64)
    out = GpsVelocityEstimator(p).update(tn, u[keep], v[keep], h[keep])
    assert out
    for e in out:  # no window spans the gap
        assert e.window_end_ns < 500e9 or e.window_start_ns >= 520e9
    after = [e for e in out if e.window_start_ns >= 520e9]
    assert after and after[0].window_end_ns >= (520 + p.window_samples - 1) * 1e9
    # a short gap is bridged by interpolation: windows span it
    keep2 = (t < 500.0) | (t >= 502.0)
    out2 = GpsVelocityEstimator(p).update((t[keep2] * 1e9).astype(np.int64), u[keep2],
                                          v[keep2], h[keep2])
    assert any(e.window_start_ns < 500e9 < e.window_end_ns for e in out2)
    short = (t >= 520.0) & (t < 700.0)  # 180 s after the gap: less than one window
    ks = np.flatnonzero(keep & (t < 700.0))
    with pytest.raises(ValueError, match="gap-free"):
        estimate_gps_velocity((t[ks] * 1e9).astype(np.int64), u[ks], v[ks], h[ks], params=p)
    assert np.count_nonzero(short) < p.window_samples


def test_update_samples_body_velocity_and_log() -> None:
    p = GpsVelocityParams.preset("paper-1hz", publish_period_s=math.inf, t_lon_s=0.0,
                                 t_lat_s=0.0)
    t, u, v, h = _synthetic(700.0, [(0.0, 20.0)], 4.0, (0.3, 200.0))
    samples: list[object] = []
    for i in range(t.size):
        tn = int(t[i] * 1e9)
        if i % 2 == 0:
            samples.append(Sample("log", tn, tn, tn, WaterSpeed(stw_m_s=4.0)))
        samples.append(SimpleNamespace(t_valid_ns=tn, u_m_s=float(u[i]), v_m_s=float(v[i]),
                                       heading_deg=float(h[i]), sigma_u_m_s=0.01,
                                       sigma_v_m_s=0.01, rot_deg_s=0.0))
    est = GpsVelocityEstimator(p)
    assert est.update_samples(samples) == []
    e = est.estimate()
    assert e is not None
    assert e.water_speed_source == "log" and e.current_observable
    assert e.current_speed_m_s == pytest.approx(0.3, abs=0.03)


# ---------------------------------------------------------------------------------------------
# End to end on the simulator
# ---------------------------------------------------------------------------------------------


def test_end_to_end_simulated_transit() -> None:
    """gateway.sim: the example vessel at 5 m/s with two course changes, a swell and a wind
    sea, a 0.6 m/s current, VI-GPS noise 1 cm/s at the reference point (the sync's output)."""
    from gateway.sim.rao_model import research_vessel_table
    from gateway.sim.sea import Sea, WaveSystem
    from gateway.sim.vessel import HeadingSchedule, Vessel

    sched = HeadingSchedule([(0.0, 30.0), (350.0, 130.0), (700.0, 60.0)])
    vessel = Vessel(research_vessel_table(), heading=sched, speed_m_s=5.0,
                    current_speed_m_s=0.6, current_dir_to_deg=250.0)
    swell = WaveSystem("jonswap", hs_m=1.5, tp_s=12.0, dir_to_deg=200.0)
    wind = WaveSystem("jonswap", hs_m=0.8, tp_s=5.5, dir_to_deg=330.0)
    sea = Sea((swell, wind), seed=11, n_components=150)
    p = GpsVelocityParams.preset("paper-1hz")
    t = np.arange(0.0, 1100.0, 0.2)
    m = vessel.motion(sea, t)
    hr = np.radians(m.heading_deg)
    rng = np.random.default_rng(4)
    vn = m.vn_m_s + rng.normal(0, 0.01, t.size)
    ve = m.ve_m_s + rng.normal(0, 0.01, t.size)
    u = vn * np.cos(hr) + ve * np.sin(hr)
    v = -vn * np.sin(hr) + ve * np.cos(hr)
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, m.heading_deg, params=p,
                              w_down_m_s=m.vd_m_s + rng.normal(0, 0.02, t.size))
    assert e.current_observable
    assert e.current_speed_m_s == pytest.approx(0.6, abs=0.05)
    assert abs((e.current_dir_to_deg - 250.0 + 180) % 360 - 180) < 10.0
    assert e.speed_through_water_m_s == pytest.approx(5.0, abs=0.05)
    assert e.steady and e.heading_deg == pytest.approx(60.0, abs=0.5)
    # truth in the same window and bins: the elevation at the ship
    z = m.elevation_m[::5][-p.n_fft:]
    from scipy import signal

    win = signal.get_window("hann", p.n_fft)
    ez = np.abs(np.fft.rfft(win * (z - z.mean()))) ** 2 * 4 / (p.n_fft * np.sum(win**2))
    f = np.fft.rfftfreq(p.n_fft, 1 / p.fs_hz)
    lo, hi = p.band_hz
    hs_true = 4 * math.sqrt(np.sum(ez[(f >= lo) & (f <= hi)]) / 2)
    assert e.hs_m == pytest.approx(hs_true, rel=0.15)
    # the swell: beta = 200 - 60 = 140, w_e from eq. 6
    we = float(encounter_frequency(2 * math.pi / 12.0, 5.0, 140.0))
    df = p.fs_hz / p.n_fft
    sw = [c for c in e.components if c.f_lo_hz - df <= we / (2 * math.pi) <= c.f_hi_hz + df]
    assert sw
    c = max(sw, key=lambda x: x.amplitude_m)
    assert abs(1 / c.encounter_period_s - we / (2 * math.pi)) <= 3 * df
    sel = (f >= c.f_lo_hz - 1e-9) & (f <= c.f_hi_hz + 1e-9)
    assert c.amplitude_m == pytest.approx(math.sqrt(np.sum(ez[sel])), abs=0.1)
    assert abs((c.rel_dir_deg - 140.0 + 180) % 360 - 180) < 25.0
    assert 0 < c.sigma_amplitude_m < 0.1


# ---------------------------------------------------------------------------------------------
# The message
# ---------------------------------------------------------------------------------------------


def test_to_message_matches_interfaces() -> None:
    p = GpsVelocityParams.preset("paper-1hz", t_lon_s=0.0, t_lat_s=0.0)
    t, u, v, h = _synthetic(1000.0, [(0.0, 20.0), (400.0, 110.0)], 4.0, (0.3, 200.0))
    e = estimate_gps_velocity((t * 1e9).astype(np.int64), u, v, h, params=p)
    msg = e.to_message()
    json.dumps(msg, allow_nan=False)
    # docs/interfaces.md: /waves/gps_velocity (current_speed_m_s, current_dir_to_deg, hs_m,
    # components[] of {period_s, amplitude_m, height_m, rel_dir_deg, dir_from_deg,
    # sigma_amplitude_m})
    assert {"current_speed_m_s", "current_dir_to_deg", "hs_m", "components"} <= set(msg)
    assert list(msg)[:4] == ["current_speed_m_s", "current_dir_to_deg", "hs_m", "components"]
    assert msg["components"]
    required = ["period_s", "amplitude_m", "height_m", "rel_dir_deg", "dir_from_deg",
                "sigma_amplitude_m"]
    for c in msg["components"]:
        assert list(c)[:6] == required
        assert all(isinstance(c[k], float) for k in required)
        assert -180.0 < c["rel_dir_deg"] <= 180.0 and 0.0 <= c["dir_from_deg"] < 360.0
        assert isinstance(c["direction_ambiguous"], bool)
        assert isinstance(c["following_sea_ambiguous"], bool)
    assert msg["water_speed_source"] in ("log", "model")
    assert msg["water_speed_model"] in ("log", "constant-speed", "drifting")
    # every key with a unit suffix carries one of INTERFACES' units
    units = ("_m", "_s", "_deg", "_deg_s", "_m_s", "_rad_s", "_hz", "_ns")
    for k, val in msg.items():
        if isinstance(val, float):
            assert k.endswith(units), k
    # non-finite numbers become null
    bad = dataclasses.replace(e, current_dir_to_deg=math.nan)
    assert bad.to_message()["current_dir_to_deg"] is None
