"""The online calibration of the GPS-velocity estimator's lags (issue 19; Arai et al. 2011 eq. 7's
T_lon, T_lat) against the motion-RAO spectrum: the prediction's closed forms, exact recovery from
spectra made with known lags, the estimator's measured spectra and ``set_lags``, and the
recovery of the simulator's hull (its surge and sway time constants, ``T = 2 pi tau``) from the
real chain: the S-175 under way at 10 kn and the demo's research vessel keeping station."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gateway.config import parse_config
from gateway.estimators.gps_velocity import GpsVelocityEstimator, GpsVelocityParams
from gateway.estimators.gps_velocity.results import GpsWaveEstimate
from gateway.estimators.lag_calibration import (
    LagCalibration,
    LagCalibrationParams,
    LagCalibrator,
    calibrate_lags,
    lag_power,
    predicted_velocity_spectra,
)
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.processing import SyncProcessor
from gateway.processor import Processor
from gateway.recording import iter_messages, read_file_metadata
from gateway.replay import Replayer
from gateway.samples import Record, Sample
from gateway.spectra import jonswap
from tests.corpus import corpus_file

ROOT = Path(__file__).resolve().parents[3]
GP = GpsVelocityParams()
_F_ALL = np.asarray(np.fft.rfftfreq(GP.n_fft, 1.0 / GP.fs_hz), dtype=np.float64)
_LO_HZ, _HI_HZ = GP.band_hz[0] - 1e-12, GP.band_hz[1] + 1e-12
F_HZ = _F_ALL[(_F_ALL >= _LO_HZ) & (_F_ALL <= _HI_HZ)]
OMEGA = np.linspace(0.2, 2.0, 91)


def _motion(t_ns: int, dir_to_deg: float, speed_m_s: float = math.nan, hs_m: float = 3.0,
            tp_s: float = 9.0) -> WaveEstimate:
    s = jonswap(OMEGA, hs_m, tp_s)
    return WaveEstimate(hs_m=hs_m, tp_s=tp_s, wp_rad_s=2 * math.pi / tp_s, rel_dir_deg=math.nan,
                        dir_to_deg=dir_to_deg, dir_from_deg=(dir_to_deg + 180) % 360,
                        omega_rad_s=OMEGA, spectrum_m2_s=s, window_start_ns=t_ns - 600 * 10**9,
                        window_end_ns=t_ns, steady=True, heading_deg=0.0, method="gateway",
                        misfit=0.0, confidence=1.0, n_windows=20, speed_m_s=speed_m_s,
                        speed_source="log" if math.isfinite(speed_m_s) else "")


def _gps(t_ns: int, heading_deg: float, c_uu: np.ndarray | None = None,
         c_vv: np.ndarray | None = None, c_uv: np.ndarray | None = None) -> GpsWaveEstimate:
    z = np.zeros(F_HZ.size)
    uu = z if c_uu is None else c_uu
    vv = z if c_vv is None else c_vv
    return GpsWaveEstimate(
        t_ns=t_ns, window_start_ns=t_ns - 255 * 10**9, window_end_ns=t_ns,
        current_speed_m_s=0.0, current_dir_to_deg=0.0, sigma_current_m_s=0.01,
        current_observable=True, hs_m=math.nan, components=(), heading_deg=heading_deg,
        speed_through_water_m_s=0.0, water_speed_source="model", water_speed_model="drifting",
        steady=True, flags=(), frequency_hz=F_HZ, velocity_spectrum_m2_s2=uu + vv,
        surge_spectrum_m2_s2=uu, sway_spectrum_m2_s2=vv, cross_spectrum_m2_s2=c_uv,
        spectra_dof=2.0)


# -- the prediction --------------------------------------------------------------------------

@pytest.mark.parametrize("beta_deg", [180.0, 135.0, 90.0, 30.0])
def test_surge_plus_sway_does_not_depend_on_the_direction_at_zero_speed(beta_deg: float) -> None:
    """``S_uu + S_vv = w^2 S(w)``: the band's total is the particle-velocity variance (x 2, the
    GPS spectra's A_k^2 units) through the splitter, for any direction."""
    m = _motion(0, dir_to_deg=beta_deg)
    mu, mv, cos2 = predicted_velocity_spectra(_gps(0, 0.0), m, GP, 4.0)
    assert cos2 == pytest.approx(math.cos(2 * math.radians(beta_deg)), abs=1e-12)
    w = np.linspace(0.2, 2.0, 20001)
    f = w / (2 * math.pi)
    hp = 1.0 - 1.0 / (1.0 + (f / GP.current_cutoff_hz) ** (2 * GP.lowpass_order))
    inside = (f >= F_HZ[0]) & (f <= F_HZ[-1])
    want = 2.0 * np.trapezoid(np.where(inside, w**2 * jonswap(w, 3.0, 9.0) * hp**2, 0.0), w)
    assert float(np.sum(mu + mv)) == pytest.approx(want, rel=0.01)
    head = predicted_velocity_spectra(_gps(0, 0.0), _motion(0, 180.0), GP, 4.0)
    np.testing.assert_allclose(mu + mv, head[0] + head[1], rtol=1e-9, atol=1e-12)


def test_a_cos_2s_spread_shares_the_energy_as_s_over_s_plus_1() -> None:
    """Head sea: ``E[cos^2] / E[sin^2] = (1 + rho) / (1 - rho)`` with ``rho = E[cos 2 delta] =
    s (s - 1) / ((s + 1) (s + 2))`` for ``D ~ cos^2s(delta / 2)`` (s = 1: an even share)."""
    for s in (1.0, 4.0, 15.0):
        mu, mv, _ = predicted_velocity_spectra(_gps(0, 0.0), _motion(0, 180.0), GP, s)
        rho = s * (s - 1.0) / ((s + 1.0) * (s + 2.0))
        assert float(np.sum(mu) / np.sum(mv)) == pytest.approx((1 + rho) / (1 - rho), rel=1e-3)


def test_under_way_the_head_sea_is_met_higher_and_the_following_sea_lower() -> None:
    """Eq. 6: the same spectrum at 5 m/s moves up in encounter frequency into a head sea and
    down in a following sea; the variance is kept where it stays in the band."""
    def centroid(dir_to: float) -> float:
        mu, mv, _ = predicted_velocity_spectra(_gps(0, 0.0), _motion(0, dir_to, 5.0), GP, 40.0)
        e = mu + mv
        return float(np.sum(F_HZ * e) / np.sum(e))

    still = predicted_velocity_spectra(_gps(0, 0.0), _motion(0, 90.0), GP, 40.0)
    f0 = float(np.sum(F_HZ * (still[0] + still[1])) / np.sum(still[0] + still[1]))
    assert centroid(180.0) > 1.2 * f0
    assert centroid(0.0) < 0.8 * f0
    assert centroid(90.0) == pytest.approx(f0, rel=0.05)  # beam sea: hardly any Doppler


def test_lag_power_is_eq7_squared() -> None:
    w = np.array([0.3, 0.7, 1.2])
    t = np.array([0.0, 6.0, 25.0])
    want = 1.0 / (1.0 + (t[:, None] * w[None, :] / (2 * math.pi)) ** 2)
    np.testing.assert_allclose(lag_power(w, t), want, rtol=1e-14)


# -- the fit ---------------------------------------------------------------------------------

def _exact_windows(t_lon_s: float, t_lat_s: float, dirs_to: Sequence[float],
                   per_heading: int = 12, spreading_s: float = 15.0
                   ) -> list[tuple[GpsWaveEstimate, WaveEstimate]]:
    """GPS spectra made with known lags from the prediction itself (zero speed), every 30 s,
    with the cross-spectrum ``H_lon conj(H_lat) E[cos beta sin beta] (M_uu + M_vv)``."""
    pairs = []
    w = 2 * math.pi * F_HZ
    h_lon = 1.0 / (1.0 + 1j * t_lon_s * w / (2 * math.pi))  # eq. 7 with its phase
    h_lat = 1.0 / (1.0 + 1j * t_lat_s * w / (2 * math.pi))
    rho = spreading_s * (spreading_s - 1) / ((spreading_s + 1) * (spreading_s + 2))
    k = 0
    for d in dirs_to:
        for _ in range(per_heading):
            t = (1000 + 30 * k) * 10**9
            m = _motion(t, d)
            mu, mv, _ = predicted_velocity_spectra(_gps(t, 0.0), m, GP, spreading_s)
            cuv = h_lon * np.conj(h_lat) * 0.5 * rho * math.sin(2 * math.radians(d)) * (mu + mv)
            pairs.append((_gps(t, 0.0, np.abs(h_lon) ** 2 * mu, np.abs(h_lat) ** 2 * mv, cuv), m))
            k += 1
    return pairs


# the spreading the spectra were made with, known well (the default prior is looser: 0.3)
NARROW = LagCalibrationParams(spreading_s=15.0, spreading_sigma=0.1)


@pytest.mark.parametrize(("t_lon_s", "t_lat_s"), [(25.0, 12.0), (6.3, 9.0)])
def test_known_lags_come_back_from_spectra_made_with_them(t_lon_s: float, t_lat_s: float) -> None:
    r = calibrate_lags(_exact_windows(t_lon_s, t_lat_s, [180.0, 90.0, 135.0]), GP, NARROW)
    assert r is not None and r.valid and r.split
    assert r.t_lon_s == pytest.approx(t_lon_s, rel=0.02)
    assert r.t_lat_s == pytest.approx(t_lat_s, rel=0.02)
    # the sigmas are mostly the reference's scale uncertainty (20 % in energy), which weighs
    # more on a short lag (|F| near 1 hardly changes with T): 30 % of 6.3 s, 15 % of 25 s
    assert 0 < r.sigma_t_lon_s < 0.35 * t_lon_s and 0 < r.sigma_t_lat_s < 0.35 * t_lat_s
    assert r.n_windows == 36 and r.flags == ()
    msg = r.to_message()
    assert msg["t_lon_s"] == r.t_lon_s and msg["split"] is True


def test_a_biased_reference_moves_the_lags_within_their_sigma() -> None:
    """A reference spectrum 20 % high in energy: eq. 7 reads the GPS as more attenuated, so the
    lags come out longer, and ``reference_scale_sigma`` (0.2) keeps the truth within the
    sigmas; the ratio T_lon / T_lat does not move (the bias is common to surge and sway)."""
    pairs = _exact_windows(25.0, 12.0, [180.0, 90.0, 135.0])
    biased = [(g, dataclasses.replace(m, spectrum_m2_s=1.2 * m.spectrum_m2_s))
              for g, m in pairs]
    r = calibrate_lags(biased, GP, NARROW)
    assert r is not None and r.split
    assert 25.0 < r.t_lon_s <= 25.0 + 1.5 * r.sigma_t_lon_s
    assert 12.0 < r.t_lat_s <= 12.0 + 1.5 * r.sigma_t_lat_s
    assert r.t_lon_s / r.t_lat_s == pytest.approx(25.0 / 12.0, rel=0.03)


def test_one_heading_only_gives_one_common_lag_when_the_split_is_not_resolved() -> None:
    """Head seas only: sway holds a tenth of the energy and its share rests on the assumed
    spreading; with a loose prior on it the split is not resolved and one T is reported."""
    pairs = _exact_windows(20.0, 20.0, [180.0], per_heading=20, spreading_s=4.0)
    r = calibrate_lags(pairs, GP, LagCalibrationParams(spreading_sigma=0.3))
    assert r is not None and not r.split and "common_t" in r.flags
    assert r.t_lon_s == r.t_lat_s == r.t_common_s
    assert r.t_common_s == pytest.approx(20.0, rel=0.05)


def test_evidence_is_forgotten_and_reset() -> None:
    cal = LagCalibrator(GP, dataclasses.replace(NARROW, forget_s=120.0))
    for g, m in _exact_windows(25.0, 25.0, [180.0, 90.0]):
        cal.update(motion=m)
        cal.update(gps=g)
    old = cal.result
    assert old is not None
    # a new hull (or loading): after a few forgetting times the new lags win
    pairs = _exact_windows(8.0, 8.0, [180.0, 90.0], per_heading=40)
    shift = old.t_ns + 30 * 10**9 - pairs[0][0].window_end_ns
    for g, m in pairs:
        g2 = dataclasses.replace(g, window_end_ns=g.window_end_ns + shift,
                                 window_start_ns=g.window_start_ns + shift)
        m2 = dataclasses.replace(m, window_end_ns=m.window_end_ns + shift)
        cal.update(motion=m2, gps=g2)
    new = cal.result
    assert new is not None and new.t_common_s == pytest.approx(8.0, rel=0.05)
    assert new.weight < old.weight + 40 * 0.12  # decayed, not summed
    cal.reset()
    assert cal.result is None


def test_a_later_reference_given_first_does_not_change_the_pairing() -> None:
    """Live, a motion-RAO estimate may come before a GPS estimate of an earlier time: each GPS
    window is paired with the newest reference ending at or before it, whatever the order."""
    pairs = _exact_windows(25.0, 12.0, [180.0, 90.0], per_heading=4)
    in_order, early = LagCalibrator(GP, NARROW), LagCalibrator(GP, NARROW)
    a, b = [], []
    for g, m in pairs:
        a.append(in_order.update(motion=m, gps=g))
        later = dataclasses.replace(m, window_end_ns=m.window_end_ns + 20 * 10**9,
                                    spectrum_m2_s=2.0 * m.spectrum_m2_s, dir_to_deg=45.0)
        early.update(motion=m)
        b.append(early.update(motion=later, gps=g))  # the later one first, then this window
    assert a == b and all(r is not None for r in a)


def test_another_speed_starts_the_evidence_afresh() -> None:
    """Station keeping, then under way at 5 m/s (more than ``max_speed_change_m_s``): the hull
    may respond otherwise, so the windows at zero speed no longer count."""
    cal = LagCalibrator(GP, NARROW)
    pairs = _exact_windows(20.0, 20.0, [180.0], per_heading=6)
    for g, m in pairs[:4]:
        cal.update(motion=m, gps=g)
    assert cal.result is not None and cal.result.n_windows == 4
    for k, (g, m) in enumerate(pairs[4:]):
        r = cal.update(motion=dataclasses.replace(m, speed_m_s=5.0, speed_source="log"), gps=g)
        assert r is not None and r.n_windows == k + 1
    near = LagCalibrator(GP, NARROW)  # 1.5 m/s after zero: within 2 m/s, one hull response
    for k, (g, m) in enumerate(pairs):
        near.update(motion=dataclasses.replace(m, speed_m_s=0.0 if k < 4 else 1.5,
                                               speed_source="log"), gps=g)
    assert near.result is not None and near.result.n_windows == 6


def test_windows_that_cannot_be_compared_are_skipped() -> None:
    cal = LagCalibrator(GP)
    g, m = _exact_windows(25.0, 12.0, [180.0], per_heading=1)[0]
    assert cal.update(gps=g) is None  # no reference yet
    far = dataclasses.replace(m, window_end_ns=m.window_end_ns - 10**12)
    assert cal.update(motion=far, gps=g) is None  # 1000 s apart
    amb = dataclasses.replace(m, ambiguous=True)
    assert cal.update(motion=amb, gps=g) is None  # following-sea alternatives
    turning = dataclasses.replace(g, steady=False)
    assert cal.update(motion=m, gps=turning) is None
    first = cal.update(motion=m, gps=g)
    assert isinstance(first, LagCalibration) and first.n_windows == 1
    assert "few_windows" in first.flags and not first.valid
    with pytest.raises(ValueError, match="surge and sway spectra"):
        cal.update(gps=dataclasses.replace(g, surge_spectrum_m2_s2=None))


@pytest.mark.parametrize(("key", "value"), [("forget_s", 0.0), ("t_min_s", -1.0),
                                            ("n_grid", 3), ("spreading_s", math.nan),
                                            ("min_energy_fraction", 1.0),
                                            ("max_split_sigma", 0.0)])
def test_bad_parameters_are_refused_by_name(key: str, value: float) -> None:
    with pytest.raises(ValueError, match=key):
        kwargs: dict[str, Any] = {key: value}
        LagCalibrationParams(**kwargs)


# -- what the GPS-velocity estimator gives it ------------------------------------------------

def _sea_record(n_s: int) -> tuple[np.ndarray, ...]:
    """Surge and sway of a few waves from the bow quarter, 1 Hz, with a little noise."""
    rng = np.random.default_rng(7)
    t = np.arange(n_s, dtype=np.float64)
    u = np.full(n_s, 5.0)
    for a, w, p in ((0.4, 0.6, 0.1), (0.3, 0.8, 1.0), (0.2, 1.1, 2.0)):
        u = u + a * np.cos(w * t + p)
    v = 0.5 * (u - 5.0) + 0.01 * rng.standard_normal(t.size)
    return (t * 1e9).astype(np.int64), u, v, np.zeros(t.size)


def test_the_estimate_carries_its_measured_spectra_and_lags() -> None:
    t, u, v, h = _sea_record(900)
    est = GpsVelocityEstimator(GpsVelocityParams(water_speed="drifting"))
    out = est.update(t, u, v, h)
    assert out
    e = out[-1]
    assert e.surge_spectrum_m2_s2 is not None and e.sway_spectrum_m2_s2 is not None
    np.testing.assert_array_equal(e.surge_spectrum_m2_s2 + e.sway_spectrum_m2_s2,
                                  e.velocity_spectrum_m2_s2)
    assert e.cross_spectrum_m2_s2 is not None and np.iscomplexobj(e.cross_spectrum_m2_s2)
    assert e.spectra_dof == 2.0 * GpsVelocityParams().n_avg  # 2 per segment
    assert (e.t_lon_s, e.t_lat_s) == (GP.t_lon_s, GP.t_lat_s)
    # sway is half the surge here: the ratio of the measured spectra at the peak says so
    k = int(np.argmax(e.surge_spectrum_m2_s2))
    assert e.sway_spectrum_m2_s2[k] / e.surge_spectrum_m2_s2[k] == pytest.approx(0.25, rel=0.05)


def test_the_message_has_no_new_field() -> None:
    # the spectra the calibration reads stay attributes; "fit" is the directional fit's (null
    # at rest, as here)
    t, u, v, h = _sea_record(600)
    e = GpsVelocityEstimator(GpsVelocityParams(water_speed="drifting")).update(t, u, v, h)[-1]
    msg = e.to_message()
    assert set(msg) == {
        "current_speed_m_s", "current_dir_to_deg", "hs_m", "components", "sigma_current_m_s",
        "current_observable", "heading_deg", "speed_through_water_m_s", "water_speed_source",
        "water_speed_model", "steady", "flags", "window_start_ns", "window_end_ns", "fit"}
    assert msg["fit"] is None


def test_set_lags_applies_from_the_next_estimate_never_to_the_past() -> None:
    t, u, v, h = _sea_record(1200)
    est = GpsVelocityEstimator(GpsVelocityParams(water_speed="drifting"))
    ref = GpsVelocityEstimator(GpsVelocityParams(water_speed="drifting", t_lon_s=20.0,
                                                 t_lat_s=15.0))
    first = est.update(t[:600], u[:600], v[:600], h[:600])
    assert first
    before = [e.to_message() for e in first]
    est.set_lags(20.0, 15.0)
    assert [e.to_message() for e in first] == before  # the past stays as it was
    assert all((e.t_lon_s, e.t_lat_s) == (GP.t_lon_s, GP.t_lat_s) for e in first)
    later = est.update(t[600:], u[600:], v[600:], h[600:])
    want = [e for e in ref.update(t, u, v, h) if e.t_ns > first[-1].t_ns]
    assert later and [e.t_ns for e in later] == [e.t_ns for e in want]
    assert [e.to_message() for e in later] == [e.to_message() for e in want]
    assert all((e.t_lon_s, e.t_lat_s) == (20.0, 15.0) for e in later)
    assert later[-1].hs_m > 1.5 * first[-1].hs_m  # longer lags: the waves read larger
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="t_lat_s"):
            est.set_lags(20.0, bad)


# -- the simulator's hull through the real chain ---------------------------------------------

class _Collect(Processor):
    def __init__(self) -> None:
        self.samples: list[Sample] = []

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        self.samples += samples
        return []


def _simulate(scenario: Path, out: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", "simulate", "--offline", str(out),
                        "-c", str(scenario)], capture_output=True, text=True, timeout=180,
                       cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def _estimates(sim: Path, extra: str, tmp: Path) -> tuple[list[GpsWaveEstimate],
                                                          list[WaveEstimate]]:
    """Both estimators' results of a replay of ``sim`` through :class:`SyncProcessor` (the
    estimators' own update calls are wrapped to keep the result objects)."""
    cfg = parse_config(read_file_metadata(sim)["gateway.config"]["toml"] + extra, str(tmp))
    col = _Collect()
    rp = Replayer(cfg, lambda b: None, processors=[col])
    for m in iter_messages(sim, [f"/raw/{s.name}" for s in cfg.sensors]):
        rp.feed(m)
    sp = SyncProcessor(cfg)
    assert sp.gps_velocity is not None and sp.motion_rao is not None
    gps: list[GpsWaveEstimate] = []
    motion: list[WaveEstimate] = []
    g_update, m_update = sp.gps_velocity.update_samples, sp.motion_rao.update

    def g_wrap(*a: Any, **k: Any) -> list[GpsWaveEstimate]:
        out = g_update(*a, **k)
        gps.extend(out)
        return out

    def m_wrap(*a: Any, **k: Any) -> list[WaveEstimate]:
        out = m_update(*a, **k)
        motion.extend(out)
        return out

    sp.gps_velocity.update_samples = g_wrap  # type: ignore[method-assign]
    sp.motion_rao.update = m_wrap  # type: ignore[method-assign]
    for i in range(0, len(col.samples), 500):
        sp.process(col.samples[i:i + 500])
    sp.finish()
    return gps, motion


def _s175(tmp: Path) -> Path:
    """The S-175 at 10 kn, 1800 s: head sea, then (a quick turn at 900 s) a bow sea from port;
    the hull's tau 4 s and 3 s (T_lon 25.1 s, T_lat 18.8 s)."""
    corpus_file("mss/s175.re1")  # skips without the corpus
    s = (ROOT / "config" / "sim" / "s175_short_crested.toml").read_text()
    s = s.replace("duration = 8100 ", "duration = 1800 ")
    s = s.replace("wave_components = 2000 ", "wave_components = 150 ")
    s = s.replace("rate_of_turn_deg_s = 0.3", "rate_of_turn_deg_s = 3.0")
    s = s.replace("turn_accel_deg_s2 = 0.05", "turn_accel_deg_s2 = 1.0")
    i, j = s.index("[[vessel.heading]]"), s.index("[[devices]]")
    s = (s[:i] + "[[vessel.heading]]\nt = 0\nheading_deg = 0.0\n\n"
         "[[vessel.heading]]\nt = 900\nheading_deg = 45.0\n\n" + s[j:])
    assert "duration = 1800" in s and "surge_time_const_s = 4.0" in s
    assert "wave_components = 150 " in s
    path = tmp / "s175_two_legs.toml"
    path.write_text(s)
    return path


def _s175_long(tmp: Path) -> Path:
    """The S-175 at 17.5 kn in the long-crested swell of ``s175_long_crested.toml`` (Hs 6 m,
    Tp 13 s), another seed, 2400 s: head sea, then a bow sea from port from 1500 s; another
    hull, tau 5 s and 2 s (T_lon 31.4 s, T_lat 12.6 s)."""
    corpus_file("mss/s175.re1")
    s = (ROOT / "config" / "sim" / "s175_long_crested.toml").read_text()
    s = s.replace("duration = 8100 ", "duration = 2400 ")
    s = s.replace("wave_components = 300", "wave_components = 150")
    s = s.replace("seed = ", "seed = 9", 1)
    s = s.replace("surge_time_const_s = 4.0", "surge_time_const_s = 5.0")
    s = s.replace("sway_time_const_s = 3.0", "sway_time_const_s = 2.0")
    assert "duration = 2400" in s and "sway_time_const_s = 2.0" in s and "seed = 9" in s
    path = tmp / "s175_long.toml"
    path.write_text(s)
    return path


def _demo(tau_x_s: float, tau_y_s: float) -> Callable[[Path], Path]:
    """The demo's research vessel keeping station (the first 1300 s), in its wind sea only
    (one system: the reference gives one mean direction), with the hull's tau_x, tau_y instead
    of its 1 s; its headings give a beam and a quartering sea."""

    def make(tmp: Path) -> Path:
        s = (ROOT / "config" / "sim" / "demo.toml").read_text()
        s = s.replace("duration = 2700 ", "duration = 1300 ")
        i = s.index("[[sea]]")
        j = s.index("[[sea]]", i + 1)
        s = s[:i] + s[j:]
        s = s.replace("current_speed_m_s = 0.5", f"current_speed_m_s = 0.5\nsurge_time_const_s = "
                      f"{tau_x_s}\nsway_time_const_s = {tau_y_s}")
        assert "duration = 1300" in s and s.count("[[sea]]") == 1 and "sway_time_const_s" in s
        path = tmp / "demo_station.toml"
        path.write_text(s)
        return path

    return make


UNDERWAY = "\n[motion_rao]\nunderway = true\npublish_period = 60\n"
CASES: dict[str, tuple[Callable[[Path], Path], str, float, float, bool | None]] = {
    # name: (scenario, extra config, true tau_x, tau_y, the split resolved (None: either))
    "s175_10kn_short_crested": (_s175, UNDERWAY, 4.0, 3.0, True),
    "s175_17kn_long_crested": (_s175_long, UNDERWAY, 5.0, 2.0, True),
    "demo_station_equal": (_demo(2.0, 2.0), "", 2.0, 2.0, None),
    # one wind sea on the beam and quarter: the split rests on its unknown spreading
    "demo_station_unequal": (_demo(2.5, 1.5), "", 2.5, 1.5, None),
}


def _windows_to_converge(results: list[LagCalibration], truth: tuple[float, float]) -> int:
    """Windows until the result is valid and within 25 % of the truth from then on."""
    n = len(results)
    for i in range(len(results) - 1, -1, -1):
        r = results[i]
        ok = r.valid and all(abs(x - t) <= 0.25 * t
                             for x, t in zip((r.t_lon_s, r.t_lat_s), truth, strict=True))
        if not ok:
            break
        n = i
    return results[n].n_windows if n < len(results) else -1


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_simulated_hull_is_recovered(case: str, tmp_path: Path) -> None:
    make, extra, tau_x, tau_y, want_split = CASES[case]
    sim = tmp_path / "sim.mcap"
    _simulate(make(tmp_path), sim)
    gps, motion = _estimates(sim, extra, tmp_path)
    assert gps and motion
    # the estimators run with other lags than the hull's: the calibration does not use them
    cal = LagCalibrator(GpsVelocityParams())
    events = sorted([(g.window_end_ns, 1, g) for g in gps]
                    + [(m.window_end_ns, 0, m) for m in motion], key=lambda x: x[:2])
    results = []
    for _t, kind, e in events:
        r = cal.update(gps=e) if kind else cal.update(motion=e)  # type: ignore[arg-type]
        if r is not None:
            results.append(r)
    r = results[-1]
    truth = (2 * math.pi * tau_x, 2 * math.pi * tau_y)
    print(f"\n{case}: T_lon {r.t_lon_s:.1f} +- {r.sigma_t_lon_s:.1f} s (true {truth[0]:.1f}), "
          f"T_lat {r.t_lat_s:.1f} +- {r.sigma_t_lat_s:.1f} s (true {truth[1]:.1f}), common "
          f"{r.t_common_s:.1f} +- {r.sigma_t_common_s:.1f}, split {r.split}, {r.n_windows} "
          f"windows (weight {r.weight:.2f}), within 25 % from window "
          f"{_windows_to_converge(results, truth)}, dispersion {r.dispersion:.2f}")
    assert r.valid
    if want_split is not None:
        assert r.split == want_split
    if r.split:
        for got, sig, want in ((r.t_lon_s, r.sigma_t_lon_s, truth[0]),
                               (r.t_lat_s, r.sigma_t_lat_s, truth[1])):
            assert abs(got - want) <= 3.0 * sig
            assert got == pytest.approx(want, rel=0.3)
            assert sig < 0.3 * want
    else:
        # one common T: the flag says so, and it lies between the two, within its sigma
        assert "common_t" in r.flags and r.t_lon_s == r.t_lat_s == r.t_common_s
        sig = r.sigma_t_common_s
        assert min(truth) - 2.0 * sig <= r.t_common_s <= max(truth) + 2.0 * sig
        assert sig < 0.3 * min(truth)
