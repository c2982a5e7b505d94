"""The sea-state fusion (issue 19): each source's sigma from its own uncertainty, the
inverse-variance weights, a missing or stale source, the direction on the circle, and the GPS
ambiguities the motion-RAO direction decides (or leaves flagged)."""

from __future__ import annotations

import math
from dataclasses import replace

import jsonschema
import numpy as np
import pytest

from gateway.constants import G_M_S2 as G
from gateway.estimators.gps_velocity.results import (
    Alternative,
    FittedSystem,
    GpsWaveEstimate,
    SeaFit,
    WaveComponent,
)
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.estimators.sea_state import (
    SeaStateFuser,
    SeaStateParams,
    fuse_sea_state,
    gps_figures,
    inverse_variance,
    motion_figures,
    resolve_gps,
    welch_dof,
)
from gateway.recording.schemas import SCHEMAS
from gateway.spectra import jonswap

T0_NS = 1_767_225_600_000_000_000
DW = 0.02  # rad/s
N_BINS = 60


def _motion(hs_m: float = 2.0, tp_s: float = 10.0, dir_from_deg: float = 30.0,
            heading_deg: float = 0.0, end_ns: int = T0_NS, n_windows: int = 1,
            misfit: float = 0.1, ambiguous: bool = False) -> WaveEstimate:
    """A flat (box) spectrum of N_BINS bins holding Hs: sigmas in closed form."""
    omega = 0.3 + DW * np.arange(N_BINS)
    c = (hs_m / 4.0) ** 2 / (N_BINS * DW)
    dir_to = (dir_from_deg + 180.0) % 360.0
    return WaveEstimate(
        hs_m=hs_m, tp_s=tp_s, wp_rad_s=2 * math.pi / tp_s,
        rel_dir_deg=((dir_to - heading_deg + 180.0) % 360.0) - 180.0, dir_to_deg=dir_to,
        dir_from_deg=dir_from_deg, omega_rad_s=omega, spectrum_m2_s=np.full(N_BINS, c),
        window_start_ns=end_ns - 400_000_000_000, window_end_ns=end_ns, steady=True,
        heading_deg=heading_deg, method="gateway", misfit=misfit, confidence=0.8,
        n_windows=n_windows, ambiguous=ambiguous)


def _component(period_s: float = 10.0, amplitude_m: float = 1.0, dir_from_deg: float = 30.0,
               heading_deg: float = 0.0, sigma_meas_m: float = 0.03, sigma_samp_m: float = 0.04,
               direction_ambiguous: bool = False, following: bool = False,
               alternatives: tuple[Alternative, ...] = ()) -> WaveComponent:
    dir_to = (dir_from_deg + 180.0) % 360.0
    return WaveComponent(
        period_s=period_s, amplitude_m=amplitude_m, height_m=2 * amplitude_m,
        rel_dir_deg=((dir_to - heading_deg + 180.0) % 360.0) - 180.0, dir_to_deg=dir_to,
        dir_from_deg=dir_from_deg, sigma_amplitude_m=sigma_meas_m, sigma_sampling_m=sigma_samp_m,
        encounter_period_s=period_s, f_lo_hz=0.08, f_hi_hz=0.12, n_bins=9,
        velocity_amplitude_m_s=0.6, branch="single", following_sea_ambiguous=following,
        direction_ambiguous=direction_ambiguous, polarisation=0.9, alternatives=alternatives)


def _gps(components: tuple[WaveComponent, ...], end_ns: int = T0_NS,
         heading_deg: float = 0.0) -> GpsWaveEstimate:
    m0 = sum(c.amplitude_m**2 / 2 for c in components)
    f = 0.005 * np.arange(10, 60)
    return GpsWaveEstimate(
        t_ns=end_ns, window_start_ns=end_ns - 400_000_000_000, window_end_ns=end_ns,
        current_speed_m_s=0.3, current_dir_to_deg=90.0, sigma_current_m_s=0.02,
        current_observable=True, hs_m=4 * math.sqrt(m0), components=components,
        heading_deg=heading_deg, speed_through_water_m_s=0.0, water_speed_source="model",
        water_speed_model="drifting", steady=True, flags=(), frequency_hz=f,
        velocity_spectrum_m2_s2=np.zeros(f.size))


def test_the_motion_rao_sigma_is_the_welch_chi_square_variance_of_m0() -> None:
    p = SeaStateParams(motion_sigma_rel=0.0)
    for k in (1, 4, 16):
        f = motion_figures(_motion(hs_m=2.0, n_windows=k), p)
        # box spectrum: var m0 / m0^2 = (2 / nu) (35/18) / N; sigma_Hs = Hs / 2 sqrt(that)
        want = 2.0 / 2 * math.sqrt(2.0 / welch_dof(k, 0.75) * 35.0 / 18.0 / N_BINS)
        assert f.sigma_hs_m == pytest.approx(want, rel=1e-12)
        assert f.sigma_wp_rad_s == pytest.approx(DW)
        # the model's part in quadrature (the default: 10 % of Hs)
        g = motion_figures(_motion(hs_m=2.0, n_windows=k), SeaStateParams())
        assert g.sigma_hs_m == pytest.approx(math.hypot(want, 0.1 * 2.0), rel=1e-12)
    p = SeaStateParams()
    # overlapping segments are worth less than independent ones, never more
    assert welch_dof(8, 0.0) == pytest.approx(16.0)
    assert 8.0 < welch_dof(8, 0.75) < 16.0
    # more segments, a smaller direction sigma (Bendat & Piersol's phase error)
    d1 = motion_figures(_motion(n_windows=1, misfit=0.2), p).sigma_dir_deg
    d16 = motion_figures(_motion(n_windows=16, misfit=0.2), p).sigma_dir_deg
    assert d1 == pytest.approx(math.degrees(math.sqrt(0.2 / (2 * 0.8))))
    assert d16 == pytest.approx(d1 / 4.0)


def test_the_gps_sigma_combines_eqs_10_13_and_the_sampling_sigma() -> None:
    g = _gps((_component(amplitude_m=1.0, sigma_meas_m=0.03, sigma_samp_m=0.04),))
    # (the band's share of a 10 s sea outside it, 0.05-0.30 Hz, is left out here: below)
    p0 = SeaStateParams(gps_sigma_rel=0.0, unseen_sigma_rel=0.0)
    f = gps_figures(g, resolve_gps(g, None, p0), p0)
    # one component: sigma_Hs = Hs sigma_A / A, sigma_A = hypot(0.03, 0.04) = 0.05
    assert f.hs_m == pytest.approx(4 * math.sqrt(0.5))
    assert f.sigma_hs_m == pytest.approx(f.hs_m * 0.05)
    # the model's part in quadrature (the default: 10 % of Hs)
    p1 = SeaStateParams(unseen_sigma_rel=0.0)
    d = gps_figures(g, resolve_gps(g, None, p1), p1)
    assert d.sigma_hs_m == pytest.approx(f.hs_m * math.hypot(0.05, 0.1))
    f = gps_figures(g, resolve_gps(g, None, SeaStateParams()), SeaStateParams())
    # eq. 12 at zero speed: the encounter bin 0.005 Hz in rad/s
    assert f.sigma_wp_rad_s == pytest.approx(2 * math.pi * 0.005)


def test_two_sources_give_the_inverse_variance_mean_and_sigma() -> None:
    p = SeaStateParams()
    m = _motion(hs_m=2.0, tp_s=10.0, dir_from_deg=30.0, n_windows=4)
    g = _gps((_component(period_s=10.5, amplitude_m=0.8, dir_from_deg=40.0),))
    fm, fg = motion_figures(m, p), gps_figures(g, resolve_gps(g, None, p), p)
    st = fuse_sea_state(m, g, p)
    assert st is not None and st.sources == ("motion_rao", "gps_velocity")
    wm, wg = 1 / fm.sigma_hs_m**2, 1 / fg.sigma_hs_m**2
    assert st.hs_m == pytest.approx((wm * fm.hs_m + wg * fg.hs_m) / (wm + wg), rel=1e-12)
    assert st.sigma_hs_m == pytest.approx((wm + wg) ** -0.5, rel=1e-12)
    assert st.weights["hs"]["motion_rao"] == pytest.approx(wm / (wm + wg))
    assert sum(st.weights["hs"].values()) == pytest.approx(1.0)
    assert min(fm.hs_m, fg.hs_m) < st.hs_m < max(fm.hs_m, fg.hs_m)
    assert st.sigma_hs_m < min(fm.sigma_hs_m, fg.sigma_hs_m)
    vm, vg = 1 / fm.sigma_wp_rad_s**2, 1 / fg.sigma_wp_rad_s**2
    assert st.wp_rad_s == pytest.approx((vm * fm.wp_rad_s + vg * fg.wp_rad_s) / (vm + vg))
    assert st.tp_s == pytest.approx(2 * math.pi / st.wp_rad_s)
    assert st.sigma_tp_s == pytest.approx(2 * math.pi * st.sigma_wp_rad_s / st.wp_rad_s**2)
    assert 30.0 < st.dir_from_deg < 40.0 and not st.flags and st.steady
    # the spectrum: the motion-RAO's shape on its grid, holding the fused Hs
    assert st.spectrum_source == "motion_rao"
    assert np.array_equal(st.omega_rad_s, m.omega_rad_s)
    assert 4 * math.sqrt(float(np.sum(st.spectrum_m2_s)) * DW) == pytest.approx(st.hs_m)
    jsonschema.validate(st.to_message(), SCHEMAS["gateway.WavesSeaState"])
    assert inverse_variance([1.0, math.nan], [0.1, 0.1])[2] == [1.0, 0.0]


def test_directions_are_fused_on_the_circle() -> None:
    m = _motion(dir_from_deg=350.0, misfit=0.1, n_windows=4)
    g = _gps((_component(dir_from_deg=10.0),))
    st = fuse_sea_state(m, g)
    assert st is not None
    assert abs(((st.dir_from_deg + 180.0) % 360.0) - 180.0) < 10.0  # near north, not south
    assert st.rel_dir_deg == pytest.approx(((st.dir_to_deg + 180.0) % 360.0) - 180.0)


def test_one_source_missing_or_stale_gives_the_other_alone_with_weight_1() -> None:
    m = _motion()
    st = fuse_sea_state(m, None)
    assert st is not None and st.sources == ("motion_rao",)
    assert st.weights == {"hs": {"motion_rao": 1.0}, "wp": {"motion_rao": 1.0},
                          "dir": {"motion_rao": 1.0}}
    assert st.hs_m == m.hs_m and st.sigma_hs_m == motion_figures(m, SeaStateParams()).sigma_hs_m
    fuser = SeaStateFuser(SeaStateParams(max_age_s=60.0))
    assert fuser.update(motion=m) is not None
    g = _gps((_component(),), end_ns=T0_NS + 50_000_000_000)
    assert fuser.update(gps=g).sources == ("motion_rao", "gps_velocity")  # type: ignore[union-attr]
    g2 = _gps((_component(),), end_ns=T0_NS + 61_000_000_000)
    st2 = fuser.update(gps=g2)
    assert st2 is not None and st2.sources == ("gps_velocity",)
    assert st2.weights["hs"] == {"gps_velocity": 1.0} and st2.hs_m == g2.hs_m
    assert st2.spectrum_source == "jonswap"  # the GPS has no elevation spectrum
    assert 4 * math.sqrt(np.trapezoid(st2.spectrum_m2_s, st2.omega_rad_s)) == pytest.approx(
        st2.hs_m, rel=0.02)
    fuser.reset()
    assert fuser.update() is None and fuser.motion is None and fuser.gps is None


def test_an_ambiguous_gps_direction_is_resolved_by_the_motion_rao_direction() -> None:
    # the GPS reads waves from 200 deg or (the 180 alternative) from 20 deg
    alt = Alternative("180", "single", 10.0, 1.0, rel_dir_deg=160.0, dir_from_deg=20.0)
    amb = _gps((_component(dir_from_deg=200.0, direction_ambiguous=True,
                           alternatives=(alt,)),))
    st = fuse_sea_state(_motion(dir_from_deg=30.0, n_windows=4), amb)
    assert st is not None and st.resolved == ("direction_ambiguous",)
    assert "direction_ambiguous" not in st.flags and not st.ambiguous and not st.alternatives
    assert st.inputs["gps_velocity"].dir_to_deg == pytest.approx(200.0)  # from 20
    assert st.weights["dir"]["gps_velocity"] > 0 and 20.0 < st.dir_from_deg < 30.0
    # without the motion-RAO estimate it stays flagged, with the alternative
    alone = fuse_sea_state(None, amb)
    assert alone is not None and alone.flags == ("direction_ambiguous",) and alone.ambiguous
    assert alone.resolved == () and alone.alternatives[0]["dir_from_deg"] == 20.0
    assert alone.dir_from_deg == pytest.approx(200.0)
    jsonschema.validate(alone.to_message(), SCHEMAS["gateway.WavesSeaState"])
    # nor by an ambiguous motion-RAO direction: the GPS's is left out, both flagged
    both = fuse_sea_state(_motion(dir_from_deg=30.0, ambiguous=True), amb)
    assert both is not None and both.resolved == ()
    assert {"direction_ambiguous", "motion_rao_ambiguous"} <= set(both.flags)


def test_a_following_sea_branch_is_resolved_by_the_motion_rao_period() -> None:
    alt = Alternative("branch", "high", 6.0, 0.5, rel_dir_deg=10.0, dir_from_deg=190.0)
    g = _gps((_component(period_s=14.0, amplitude_m=1.0, dir_from_deg=190.0, following=True,
                         alternatives=(alt,)),))
    st = fuse_sea_state(_motion(tp_s=6.2, dir_from_deg=185.0, n_windows=4), g)
    assert st is not None and st.resolved == ("following_sea_ambiguous",)
    gf = st.inputs["gps_velocity"]
    assert 2 * math.pi / gf.wp_rad_s == pytest.approx(6.0)
    assert gf.hs_m == pytest.approx(4 * math.sqrt(0.5**2 / 2))  # the chosen amplitude's energy
    left = fuse_sea_state(None, g)
    assert left is not None and left.flags == ("following_sea_ambiguous",)
    assert [a["kind"] for a in left.alternatives] == ["branch"]


def test_an_ambiguity_left_open_widens_the_gps_sigmas_by_the_alternatives_difference() -> None:
    p = SeaStateParams()
    alt = Alternative("branch", "high", 6.0, 0.5, rel_dir_deg=10.0, dir_from_deg=190.0)
    g = _gps((_component(period_s=14.0, amplitude_m=1.0, dir_from_deg=190.0, following=True,
                         alternatives=(alt,)),))
    closed = _gps((_component(period_s=14.0, amplitude_m=1.0, dir_from_deg=190.0),))
    f0 = gps_figures(closed, resolve_gps(closed, None, p), p)
    r = resolve_gps(g, None, p)  # no motion-RAO estimate: the branch stays open
    assert r is not None and r.following_sea_ambiguous and r.alternatives
    f = gps_figures(g, r, p)
    assert f.hs_m == pytest.approx(f0.hs_m) and f.wp_rad_s == pytest.approx(f0.wp_rad_s)
    # reporting one of two readings: the RMS error is the difference over sqrt 2
    d_hs = 4 * math.sqrt(0.5) - 4 * math.sqrt(0.5**2 / 2)
    d_wp = 2 * math.pi / 6.0 - 2 * math.pi / 14.0
    assert f.sigma_hs_m == pytest.approx(math.hypot(f0.sigma_hs_m, d_hs / math.sqrt(2)))
    assert f.sigma_wp_rad_s == pytest.approx(math.hypot(f0.sigma_wp_rad_s, d_wp / math.sqrt(2)))
    # once the motion-RAO period decides the branch, nothing is left open: no widening
    m = _motion(tp_s=13.5, dir_from_deg=185.0, n_windows=4)
    decided = resolve_gps(g, motion_figures(m, p), p)
    assert decided is not None and not decided.alternatives
    assert gps_figures(g, decided, p).sigma_hs_m == pytest.approx(f0.sigma_hs_m)


def test_two_wave_systems_are_not_averaged_into_a_period_between_them() -> None:
    p = SeaStateParams()
    m = _motion(tp_s=11.0, dir_from_deg=20.0, n_windows=8)
    wind_sea = _component(period_s=6.0, amplitude_m=0.9, dir_from_deg=110.0)
    swell = _component(period_s=11.2, amplitude_m=0.8, dir_from_deg=25.0)
    # the GPS's largest component is the wind sea: the swell component is read instead
    st = fuse_sea_state(m, _gps((wind_sea, swell)), p)
    assert st is not None and st.gps_component == 1 and "wp_disagree" not in st.flags
    assert 10.9 < st.tp_s < 11.2
    # with only the wind sea: the motion-RAO's peak alone (the reference), flagged
    st1 = fuse_sea_state(m, _gps((wind_sea,)), p)
    assert st1 is not None and "wp_disagree" in st1.flags
    assert st1.weights["wp"] == {"motion_rao": 1.0, "gps_velocity": 0.0}
    assert st1.tp_s == pytest.approx(11.0)
    # unless the motion-RAO estimate is the ambiguous one
    st2 = fuse_sea_state(replace(m, ambiguous=True), _gps((wind_sea,)), p)
    assert st2 is not None and st2.weights["wp"] == {"motion_rao": 0.0, "gps_velocity": 1.0}


def test_an_hs_the_sigmas_cannot_reconcile_is_not_blended() -> None:
    m = _motion(hs_m=3.0, n_windows=16)
    g = _gps((_component(amplitude_m=0.4),))  # Hs 1.13 m, its sigma 5 %
    st = fuse_sea_state(m, g)
    assert st is not None and "hs_disagree" in st.flags
    assert st.hs_m == 3.0 and st.weights["hs"] == {"motion_rao": 1.0, "gps_velocity": 0.0}
    assert st.sigma_hs_m == motion_figures(m, SeaStateParams()).sigma_hs_m


def test_the_gps_hs_sigma_holds_the_uncertainty_of_the_hulls_lags() -> None:
    c = _component(period_s=10.0, amplitude_m=1.0, dir_from_deg=180.0)  # beta 180: T_lon
    base = _gps((c,))
    lagged = replace(base, t_lon_s=20.0, t_lat_s=30.0, lag_frequency="wave")
    p = SeaStateParams(lag_sigma_rel=0.3, unseen_sigma_rel=0.0)
    s0 = gps_figures(base, resolve_gps(base, None, p), p).sigma_hs_m
    s1 = gps_figures(lagged, resolve_gps(lagged, None, p), p).sigma_hs_m
    x2 = (20.0 * (2 * math.pi / 10.0) / (2 * math.pi)) ** 2  # x = T w / 2 pi = 2
    lag_m0 = 0.3 * 1.0 * x2 / (1 + x2)  # sigma of m0 from the lag, A^2 k
    m0 = 0.5
    hs = 4 * math.sqrt(m0)
    want = hs * math.hypot(2 * m0 * s0 / hs, lag_m0) / (2 * m0)
    assert s1 == pytest.approx(want, rel=1e-9) and s1 > s0
    assert gps_figures(lagged, None, replace(p, lag_sigma_rel=0.0)).sigma_hs_m == \
        pytest.approx(s0)


def test_bad_params_are_rejected() -> None:
    for bad in ({"max_age_s": -1.0}, {"stall_s": math.nan}, {"motion_overlap": 1.0},
                {"gamma": 0.5}, {"n_omega": 1}, {"omega_max_rad_s": 0.1}):
        with pytest.raises(ValueError):
            replace(SeaStateParams(), **bad)


def test_of_two_that_disagree_the_one_nearer_the_previous_sea_state_is_kept() -> None:
    """A stationary sea: when the motion-RAO Hs jumps away from the sea state before it and the
    GPS stays, the GPS is kept; with no previous sea state (or one too old), the motion-RAO
    estimate, as before."""
    g = _gps((_component(amplitude_m=1.2),))  # Hs 3.39 m
    steady = _motion(hs_m=3.4, n_windows=16)
    astray = _motion(hs_m=6.0, n_windows=16, end_ns=T0_NS + 30_000_000_000)
    g2 = replace(g, window_end_ns=T0_NS + 30_000_000_000, t_ns=T0_NS + 30_000_000_000)
    alone = fuse_sea_state(astray, g2)
    assert alone is not None and "hs_disagree" in alone.flags
    assert alone.weights["hs"] == {"motion_rao": 1.0, "gps_velocity": 0.0}
    fuser = SeaStateFuser()
    first = fuser.update(motion=steady, gps=g)
    assert first is not None and "hs_disagree" not in first.flags
    st = fuser.update(motion=astray, gps=g2)
    assert st is not None and "hs_disagree" in st.flags
    assert st.weights["hs"] == {"motion_rao": 0.0, "gps_velocity": 1.0}
    assert st.hs_m == pytest.approx(g.hs_m)
    # the previous sea state older than previous_max_age_s: not used
    old = SeaStateFuser(SeaStateParams(previous_max_age_s=10.0))
    old.update(motion=steady, gps=g)
    st_old = old.update(motion=astray, gps=g2)
    assert st_old is not None and st_old.weights["hs"]["motion_rao"] == 1.0
    # reset forgets it
    fuser.reset()
    assert fuser.last is None
    st_reset = fuser.update(motion=astray, gps=g2)
    assert st_reset is not None and st_reset.weights["hs"]["motion_rao"] == 1.0


# -- the GPS estimate's directional fit (issue 19, under way) ------------------------------------

def _fit(hs_m: float = 2.4, tp_s: float = 10.0, dir_from_deg: float = 30.0,
         accepted: bool = True, ambiguous: bool = False) -> SeaFit:
    dir_to = (dir_from_deg + 180.0) % 360.0
    rel = ((dir_to + 180.0) % 360.0) - 180.0  # heading 0
    s = FittedSystem(hs_m=hs_m, tp_s=tp_s, rel_dir_deg=rel, dir_to_deg=dir_to,
                     dir_from_deg=dir_from_deg, spread_deg=25.0, sigma_hs_m=0.05,
                     sigma_tp_s=0.3, sigma_dir_deg=4.0, mirror_nll=0.5,
                     direction_basis="ambiguous" if ambiguous else "encounter_spectrum")
    return SeaFit(hs_m=hs_m, sigma_hs_m=0.05, tp_s=tp_s, sigma_tp_s=0.3,
                  wp_rad_s=2 * math.pi / tp_s, rel_dir_deg=rel, dir_to_deg=dir_to,
                  dir_from_deg=dir_from_deg, sigma_dir_deg=4.0, spread_deg=25.0,
                  direction_ambiguous=ambiguous, systems=(s,), misfit=0.9, accepted=accepted,
                  n_evaluations=300)


def test_an_accepted_fit_is_the_gps_figures() -> None:
    p = SeaStateParams()
    g = replace(_gps((_component(period_s=8.0, amplitude_m=0.5),)), fit=_fit())
    st = fuse_sea_state(None, g, p)
    assert st is not None and st.sources == ("gps_velocity",)
    assert st.hs_m == pytest.approx(2.4) and st.tp_s == pytest.approx(10.0)
    assert st.dir_from_deg == pytest.approx(30.0)
    # the fit's sigma and gps_sigma_rel in quadrature (no lags in this estimate)
    assert st.sigma_hs_m == pytest.approx(math.hypot(0.05, 0.1 * 2.4), rel=1e-9)
    assert st.gps_component == -1
    # a rejected fit: eq. 9's component again
    rej = fuse_sea_state(None, replace(g, fit=_fit(accepted=False)), p)
    assert rej is not None and rej.tp_s == pytest.approx(8.0) and rej.gps_component == 0


def test_an_ambiguous_fit_is_decided_by_the_motions_or_left_with_its_mirror() -> None:
    g = replace(_gps((_component(),)), fit=_fit(dir_from_deg=210.0, ambiguous=True))
    st = fuse_sea_state(_motion(dir_from_deg=35.0, n_windows=4), g)
    assert st is not None and "direction_ambiguous" in st.resolved
    assert "direction_ambiguous" not in st.flags and not st.alternatives
    alone = fuse_sea_state(None, g)
    assert alone is not None and "direction_ambiguous" in alone.flags
    (alt,) = alone.alternatives
    assert alt["kind"] == "180" and alt["dir_from_deg"] == pytest.approx(30.0)
    # the amplitude of a sine of the fit's variance: Hs / (2 sqrt 2)
    assert alt["amplitude_m"] == pytest.approx(2.4 / (2 * math.sqrt(2.0)))


def test_the_extrapolated_part_of_the_motion_rao_m0_adds_to_its_sigma() -> None:
    p = SeaStateParams(motion_sigma_rel=0.0)
    seen = motion_figures(_motion(hs_m=2.0, n_windows=16), p)
    half = motion_figures(replace(_motion(hs_m=2.0, n_windows=16), extrapolated_fraction=0.5), p)
    m0 = (2.0 / 4) ** 2
    # var m0 += (k x m0)^2, sigma_Hs = Hs sigma_m0 / (2 m0)
    var = (seen.sigma_hs_m * 2 * m0 / 2.0) ** 2 + (p.unseen_sigma_rel * 0.5 * m0) ** 2
    assert half.sigma_hs_m == pytest.approx(2.0 * math.sqrt(var) / (2 * m0))
    assert half.sigma_hs_m > 4 * seen.sigma_hs_m  # 16 segments: the sampling part is small
    none = motion_figures(replace(_motion(hs_m=2.0, n_windows=16), extrapolated_fraction=0.5),
                          replace(p, unseen_sigma_rel=0.0))
    assert none.sigma_hs_m == pytest.approx(seen.sigma_hs_m)


def test_waves_met_outside_the_band_add_to_the_gps_sigma() -> None:
    """A following sea at 20 kn is met below the band (0.05-0.30 Hz here): eq. 9 cannot have
    counted it, and the sigma says so; head on, the same sea is met inside it."""
    p = SeaStateParams()
    p0 = replace(p, unseen_sigma_rel=0.0)
    for rel, more in ((0.0, True), (180.0, False)):
        dir_from = (rel + 180.0) % 360.0
        g = replace(_gps((_component(period_s=11.0, dir_from_deg=dir_from),)),
                    speed_through_water_m_s=10.3)
        r = resolve_gps(g, None, p)
        with_part, without = gps_figures(g, r, p).sigma_hs_m, gps_figures(g, r, p0).sigma_hs_m
        # the share by hand: JONSWAP Tp 11 s, |w_e| of eq. 6 outside the band's edges
        w = np.linspace(0.3, 6.0, 600) * 2 * math.pi / 11.0
        s = jonswap(w, 1.0, 11.0)
        w_e = np.abs(w - w**2 * 10.3 * math.cos(math.radians(rel)) / G)
        lo, hi = 2 * math.pi * (0.05 - 0.0025), 2 * math.pi * (0.295 + 0.0025)
        share = float(np.sum(s[(w_e < lo) | (w_e > hi)]) / np.sum(s))
        m0, hs = 0.5, 4 * math.sqrt(0.5)
        var = (2 * m0 * math.sqrt(max(without**2 - (0.1 * hs) ** 2, 0.0)) / hs) ** 2
        want = math.hypot(hs * math.sqrt(var + (share * m0) ** 2) / (2 * m0), 0.1 * hs)
        assert with_part == pytest.approx(want, rel=1e-6)
        assert (share > 0.3) == more and (with_part > 1.5 * without) == more
