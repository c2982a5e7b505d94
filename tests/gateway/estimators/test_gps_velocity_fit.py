"""The GPS-velocity estimator's directional fit (issue 19, under way): the forward model against
closed forms (eq. 6's encounter frequency, energy at rest), the Whittle fit recovering known seas
from spectra drawn as the estimator measures them (complex Wishart, 3 segments), the choice of
one or two systems, the 180-degree decision, the sigmas, and the fit through the estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gateway.constants import G_M_S2
from gateway.estimators.gps_velocity import GpsVelocityParams, estimate_gps_velocity
from gateway.estimators.gps_velocity.fit import VelocityModel, _Likelihood, fit_sea
from gateway.estimators.gps_velocity.results import SeaFit

P = GpsVelocityParams(t_lon_s=20.0, t_lat_s=15.0)
F_HZ = np.arange(8, 116) * P.fs_hz / P.n_fft  # the default band's bins
NOISE = 4.0 * P.sigma_velocity_m_s**2 / P.n_fft  # the GPS's white noise, per bin


def _draw(model: VelocityModel, systems: list[tuple[float, float, float, float]],
          rng: np.random.Generator, n_seg: int = 3) -> tuple[np.ndarray, ...]:
    """Spectra as the estimator measures them: each bin the mean of ``n_seg`` periodograms of
    a complex Gaussian (u, v) with the model's cross-spectral matrix plus the GPS's noise."""
    uu, vv, uv = model.spectra(systems)
    c11, c22, c12 = (np.empty(F_HZ.size) for _ in range(3))
    c12 = np.empty(F_HZ.size, dtype=complex)
    for k in range(F_HZ.size):
        s = np.array([[uu[k] + NOISE, uv[k]], [np.conj(uv[k]), vv[k] + NOISE]])
        chol = np.linalg.cholesky(s)
        z = chol @ ((rng.normal(size=(2, n_seg)) + 1j * rng.normal(size=(2, n_seg)))
                    / math.sqrt(2.0))
        c = z @ z.conj().T / n_seg
        c11[k], c22[k], c12[k] = c[0, 0].real, c[1, 1].real, c[0, 1]
    return c11, c22, c12


def _fit(c: tuple[np.ndarray, ...], u: float, p: GpsVelocityParams = P,
         **kw: object) -> SeaFit:
    r = fit_sea(F_HZ, c[0], c[1], c[2], 6.0, heading_deg=0.0, u_lon_m_s=u, u_lat_m_s=0.0,
                params=p, **kw)  # type: ignore[arg-type]
    assert r is not None
    return r


def _circ(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


# -- the forward model: closed forms ------------------------------------------------------------

def test_at_rest_the_velocity_energy_is_w2_s_whatever_the_direction() -> None:
    p = GpsVelocityParams(t_lon_s=0.0, t_lat_s=0.0)
    m = VelocityModel(F_HZ, 0.0, 0.0, p)
    ref = None
    for b0 in (0.0, 0.8, math.pi / 2, 2.5, -2.0):
        uu, vv, _ = m.spectra([(2.0, 9.0, b0, 0.4)])
        tot = uu + vv
        if ref is None:
            ref = tot
        np.testing.assert_allclose(tot, ref, rtol=1e-9, atol=1e-15)
    assert ref is not None
    w = 2.0 * math.pi * F_HZ
    # eq. 9 summed over the band gives the sea's variance (the tail outside the band aside)
    assert 4.0 * math.sqrt(float(np.sum(ref / w**2)) / 2.0) == pytest.approx(2.0, rel=0.02)


def test_a_head_sea_is_met_at_the_encounter_frequency_of_eq6() -> None:
    u = 6.0
    m = VelocityModel(F_HZ, u, 0.0, GpsVelocityParams(t_lon_s=0.0, t_lat_s=0.0))
    wp = 2.0 * math.pi / 10.0
    uu, vv, _ = m.spectra([(2.0, 10.0, math.pi, 0.2)])
    # the velocity spectrum w^2 S(w) peaks a little above wp; its encounter frequency (eq. 6)
    w = np.linspace(0.3, 1.5, 20001)
    sh = w**-3.0 * np.exp(-1.25 * (wp / w) ** 4)  # w^2 x Pierson-Moskowitz: the peak's place
    w_pk = float(w[np.argmax(sh * 3.3 ** np.exp(-((w - wp) ** 2) / (2 * 0.07**2 * wp**2)))])
    f_e = (w_pk + w_pk**2 * u / G_M_S2) / (2.0 * math.pi)
    df = P.fs_hz / P.n_fft
    assert abs(float(F_HZ[np.argmax(uu)]) - f_e) <= 2 * df
    # a head sea is surge: little sway
    assert float(np.sum(vv)) < 0.05 * float(np.sum(uu))


def test_the_hull_lags_scale_each_channel_by_eq7() -> None:
    m0 = VelocityModel(F_HZ, 4.0, 0.0, GpsVelocityParams(t_lon_s=0.0, t_lat_s=0.0))
    m1 = VelocityModel(F_HZ, 4.0, 0.0, GpsVelocityParams(t_lon_s=20.0, t_lat_s=10.0))
    sys_ = [(2.0, 9.0, 2.3, 0.4)]
    (u0, v0, x0), (u1, v1, x1) = m0.spectra(sys_), m1.spectra(sys_)
    w = 2.0 * math.pi * F_HZ
    fl2 = 1.0 / (1.0 + (20.0 * w / (2 * math.pi)) ** 2)  # eq. 7, squared
    ft2 = 1.0 / (1.0 + (10.0 * w / (2 * math.pi)) ** 2)
    big = u0 > 1e-3 * u0.max()
    # the lag is taken at each cell's encounter frequency: within the bin's leakage of the bin's
    np.testing.assert_allclose((u1 / u0)[big], fl2[big], rtol=0.05)
    np.testing.assert_allclose((v1 / v0)[big], ft2[big], rtol=0.05)
    assert np.all(np.abs(x1[big]) <= np.abs(x0[big]) * 1.0001)


def test_the_gradient_is_the_likelihoods() -> None:
    m = VelocityModel(F_HZ, 5.0, 0.0, P)
    c = _draw(m, [(3.0, 10.0, 2.0, 0.35), (1.2, 6.0, -0.5, 0.5)], np.random.default_rng(1))
    lik = _Likelihood(m, c[0], c[1], c[2], 3.0, NOISE, NOISE)
    x = np.array([math.log(2.5), math.log(9.0), 1.8, math.log(6.0),
                  math.log(1.0), math.log(6.5), -0.3, math.log(3.0)])
    f, g = lik(x)
    assert f == pytest.approx(lik.value(x), rel=1e-12)
    for i in range(x.size):
        h = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        assert g[i] == pytest.approx((lik.value(xp) - lik.value(xm)) / (2 * h), rel=2e-3,
                                     abs=1e-3 * max(1.0, abs(g[i])))


# -- recovering known seas ------------------------------------------------------------------------

@pytest.mark.parametrize(("speed", "rel_dir_deg"), [(5.0, 180.0), (5.0, 135.0), (5.0, 45.0),
                                                    (10.0, 135.0)])
def test_one_short_crested_sea_under_way(speed: float, rel_dir_deg: float) -> None:
    m = VelocityModel(F_HZ, speed, 0.0, P)
    truth = (3.0, 10.0, math.radians(rel_dir_deg), 0.45)  # spread 26 deg: cos-2s, s = 9
    rng = np.random.default_rng(7)
    errs, dirs, inside = [], [], 0
    for _ in range(8):
        r = _fit(_draw(m, [truth], rng), speed)
        errs.append(abs(r.hs_m - 3.0) / 3.0)
        dirs.append(_circ(r.rel_dir_deg, rel_dir_deg))
        assert r.tp_s == pytest.approx(10.0, rel=0.12)
        inside += abs(r.hs_m - 3.0) <= 2.0 * r.sigma_hs_m
    assert float(np.median(errs)) < 0.06 and max(errs) < 0.15
    assert max(dirs) < 15.0
    # the sigmas say what the errors are (2 sigma: 95 % for a good sigma; a few misses allowed)
    assert inside >= 6


def test_a_swell_and_a_wind_sea_met_at_one_encounter_frequency_are_two_systems() -> None:
    # at 5 m/s a following wind sea of 6 s meets the ship near a beam swell of 12 s
    swell = (2.0, 12.0, math.radians(90.0), 0.25)
    wind = (1.5, 6.0, math.radians(-20.0), 0.45)
    m = VelocityModel(F_HZ, 5.0, 0.0, P)
    rng = np.random.default_rng(3)
    hs_true = math.hypot(2.0, 1.5)
    n_two, errs = 0, []
    for _ in range(6):
        r = _fit(_draw(m, [swell, wind], rng), 5.0)
        n_two += len(r.systems) == 2
        errs.append(abs(r.hs_m - hs_true) / hs_true)
        if len(r.systems) == 2:
            periods = sorted(s.tp_s for s in r.systems)
            assert periods[0] == pytest.approx(6.0, rel=0.2)
            assert periods[1] == pytest.approx(12.0, rel=0.15)
    assert n_two >= 4
    assert float(np.median(errs)) < 0.08
    # one system only: the Hs of a single JONSWAP cannot cover both
    one = [_fit(_draw(m, [swell, wind], rng), 5.0, GpsVelocityParams(
        t_lon_s=20.0, t_lat_s=15.0, fit_systems=1)) for _ in range(3)]
    assert all(len(r.systems) == 1 for r in one)


def test_a_sea_read_two_ways_publishes_the_other_reading_and_its_sigmas_take_it_in() -> None:
    # the bench's worst case: at 10 kn a beam swell of 12 s and a following-quartering wind sea
    # of 6.5 s, both met at about 12 s; one system of 9-10 s fits the windows almost as well
    swell = (2.5, 12.0, math.radians(-90.0), 0.35)
    wind = (1.5, 6.5, math.radians(-20.0), 0.6)
    m = VelocityModel(F_HZ, 5.14, 0.0, P)
    rng = np.random.default_rng(1)
    n_alt = 0
    for _ in range(6):
        r = _fit(_draw(m, [swell, wind], rng), 5.14)
        readings = [(r.tp_s, r.rel_dir_deg)] + [(a.tp_s, a.rel_dir_deg) for a in r.alternatives]
        # the swell is the published reading or one of the others
        assert any(abs(tp / 12.0 - 1.0) <= 0.1 and min(_circ(d, -90.0), _circ(d, 90.0)) <= 20.0
                   for tp, d in readings), readings
        n_alt += bool(r.alternatives)
        for a in r.alternatives:
            assert 0.0 <= a.nll <= P.fit_ambiguity_nll
            # the sigmas cover the RMS error of reporting one of two readings alike
            assert r.sigma_tp_s >= abs(a.tp_s - r.tp_s) / math.sqrt(2.0) - 1e-9
            assert r.sigma_hs_m >= abs(a.hs_m - r.hs_m) / math.sqrt(2.0) - 1e-9
        assert len(r.alternatives) <= 3
        assert len(r.to_message()["alternatives"]) == len(r.alternatives)
    assert n_alt >= 4


def test_a_single_sea_has_no_alternative_reading() -> None:
    m = VelocityModel(F_HZ, 5.0, 0.0, P)
    rng = np.random.default_rng(5)
    fits = [_fit(_draw(m, [(3.0, 10.0, math.radians(150.0), 0.45)], rng), 5.0)
            for _ in range(4)]
    assert sum(bool(r.alternatives) for r in fits) <= 1
    assert all(r.sigma_tp_s < 1.0 for r in fits if not r.alternatives)


def test_one_system_is_not_split_in_two() -> None:
    m = VelocityModel(F_HZ, 5.0, 0.0, P)
    rng = np.random.default_rng(11)
    n_one = sum(len(_fit(_draw(m, [(3.0, 9.0, 2.4, 0.45)], rng), 5.0).systems) == 1
                for _ in range(6))
    assert n_one >= 4


# -- the 180-degree decision --------------------------------------------------------------------

def test_at_rest_a_direction_and_its_opposite_fit_alike() -> None:
    m = VelocityModel(F_HZ, 0.0, 0.0, P)
    c = _draw(m, [(2.5, 10.0, math.radians(60.0), 0.4)], np.random.default_rng(5))
    r = _fit(c, 0.0)
    s = r.systems[0]
    assert s.mirror_nll < 1.0 and s.direction_basis == "ambiguous" and r.direction_ambiguous
    assert min(_circ(r.rel_dir_deg, 60.0), _circ(r.rel_dir_deg, -120.0)) < 10.0
    # a reading the vertical velocity decided, of the same period, picks the side
    for truth in (60.0, -120.0):
        r2 = _fit(c, 0.0, readings=[(10.2, truth + 5.0, 1.0, True)])
        assert r2.systems[0].direction_basis == "vertical_velocity"
        assert _circ(r2.rel_dir_deg, truth) < 10.0
        assert not r2.direction_ambiguous
    # an undecided reading, or one of another period, does not
    for rd in ((10.2, -115.0, 1.0, False), (4.0, -115.0, 1.0, True)):
        assert _fit(c, 0.0, readings=[rd]).direction_ambiguous


def test_under_way_the_encounter_spectrum_decides_a_head_sea() -> None:
    m = VelocityModel(F_HZ, 8.0, 0.0, P)
    c = _draw(m, [(3.0, 10.0, math.radians(170.0), 0.4)], np.random.default_rng(2))
    # even against a wrong reading: the following-sea reading of these spectra fits far worse
    r = _fit(c, 8.0, readings=[(10.0, -10.0, 1.5, True)])
    assert r.systems[0].direction_basis == "encounter_spectrum"
    assert r.systems[0].mirror_nll > P.fit_ambiguity_nll
    assert _circ(r.rel_dir_deg, 170.0) < 10.0


# -- the gate, the message, the estimator ---------------------------------------------------------

def test_a_sea_the_model_cannot_describe_is_not_accepted() -> None:
    m = VelocityModel(F_HZ, 5.0, 0.0, P)
    rng = np.random.default_rng(9)
    good = _fit(_draw(m, [(3.0, 10.0, 2.5, 0.45)], rng), 5.0)
    assert good.accepted and 0.5 < good.misfit < P.fit_max_misfit
    # a long-crested sea (spread 3 deg), narrower than the model's narrowest cos-2s (13 deg)
    narrow = _fit(_draw(m, [(3.0, 10.0, 2.5, 0.05)], rng), 5.0)
    assert narrow.misfit > P.fit_max_misfit and not narrow.accepted
    msg = good.to_message()
    assert msg["accepted"] is True and len(msg["systems"]) == len(good.systems)
    assert set(msg["systems"][0]) >= {"hs_m", "tp_s", "rel_dir_deg", "dir_from_deg",
                                      "spread_deg", "sigma_hs_m", "direction_basis"}


def test_no_energy_no_fit() -> None:
    z = np.zeros(F_HZ.size)
    assert fit_sea(F_HZ, z, z, z.astype(np.complex128), 6.0, heading_deg=0.0, u_lon_m_s=5.0,
                   u_lat_m_s=0.0, params=P) is None


@pytest.mark.parametrize("bad", [{"fit_systems": 3}, {"fit_systems": -1},
                                 {"fit_min_speed_m_s": -1.0}, {"fit_min_speed_m_s": math.nan},
                                 {"fit_ambiguity_nll": math.inf}, {"fit_max_misfit": 0.0}])
def test_bad_fit_settings(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="fit_"):
        GpsVelocityParams(**bad)  # type: ignore[arg-type]


def _transit(speed: float, rel_dir_deg: float) -> tuple[np.ndarray, ...]:
    """The simulator's example vessel on a steady heading in a short-crested sea, its GPS
    velocity on the heading axes (1 cm/s noise)."""
    from gateway.sim.rao_model import research_vessel_table
    from gateway.sim.sea import Sea, WaveSystem
    from gateway.sim.vessel import HeadingSchedule, Vessel

    heading = 40.0
    vessel = Vessel(research_vessel_table(), heading=HeadingSchedule([(0.0, heading)]),
                    speed_m_s=speed)
    sea = Sea((WaveSystem("jonswap", hs_m=2.0, tp_s=9.0, dir_to_deg=heading + rel_dir_deg,
                          spreading_s=6.0),), seed=21, n_components=600)
    t = np.arange(0.0, 900.0, 0.2)
    mo = vessel.motion(sea, t)
    hr = np.radians(mo.heading_deg)
    rng = np.random.default_rng(4)
    vn = mo.vn_m_s + rng.normal(0, 0.01, t.size)
    ve = mo.ve_m_s + rng.normal(0, 0.01, t.size)
    return ((t * 1e9).astype(np.int64), vn * np.cos(hr) + ve * np.sin(hr),
            -vn * np.sin(hr) + ve * np.cos(hr), mo.heading_deg, mo.elevation_m)


def test_the_estimator_fits_under_way_and_not_at_rest() -> None:
    p = GpsVelocityParams(t_lon_s=2 * math.pi, t_lat_s=2 * math.pi)
    t, u, v, h, z = _transit(5.0, 160.0)
    e = estimate_gps_velocity(t, u, v, h, params=p)
    assert e.fit is not None and ("fitted" in e.flags) == e.fit.accepted
    assert "fitted" in e.flags or "fit_rejected" in e.flags
    # the window's own spectra, speed and eq. 9 readings went in
    assert e.surge_spectrum_m2_s2 is not None and e.sway_spectrum_m2_s2 is not None
    assert e.cross_spectrum_m2_s2 is not None
    again = fit_sea(e.frequency_hz, e.surge_spectrum_m2_s2, e.sway_spectrum_m2_s2,
                    e.cross_spectrum_m2_s2, e.spectra_dof, heading_deg=e.heading_deg,
                    u_lon_m_s=e.speed_through_water_m_s, u_lat_m_s=0.0, params=p,
                    readings=[(c.period_s, c.rel_dir_deg, c.amplitude_m,
                               c.direction_basis in ("vertical_velocity", "previous_estimate"))
                              for c in e.components])
    assert again == e.fit
    hs_true = 4.0 * float(np.std(z[-p.window_samples * 5:]))
    assert e.fit.hs_m == pytest.approx(hs_true, rel=0.4)  # the hull's RAO is no eq. 7 lag
    assert _circ(e.fit.rel_dir_deg, 160.0) < 30.0
    assert e.to_message()["fit"]["hs_m"] == pytest.approx(e.fit.hs_m)
    t, u, v, h, _ = _transit(0.5, 160.0)
    rest = estimate_gps_velocity(t, u, v, h, params=p)
    assert rest.fit is None and rest.to_message()["fit"] is None
    assert not {"fitted", "fit_rejected"} & set(rest.flags)
    t, u, v, h, _ = _transit(5.0, 160.0)
    off = estimate_gps_velocity(t, u, v, h, params=p.with_(fit_systems=0))
    assert off.fit is None


def test_the_accepted_fit_of_a_message_is_the_one_its_consumers_read() -> None:
    from gateway.estimators.gps_velocity.results import accepted_fit

    fit = {"hs_m": 2.0, "tp_s": 9.0, "accepted": True}
    assert accepted_fit({"fit": fit}) is fit
    for m in ({"fit": {**fit, "accepted": False}}, {"fit": None}, {}, {"fit": [1, 2]},
              {"fit": {**fit, "accepted": "yes"}}):  # a hostile file's junk is no fit
        assert accepted_fit(m) is None
