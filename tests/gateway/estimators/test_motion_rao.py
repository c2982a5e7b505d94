"""The motion-RAO wave estimator: the iteration (5)-(6) and its closed form, the cross-spectrum
convention, the port/starboard and head/following decisions in all four quadrants with RAOs in
both phase conventions, short estimates on simulated data, gaps, reset, heading changes, the
message fields."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from gateway.estimators.motion_rao import (
    MotionRaoEstimator,
    MotionRaoParams,
    WaveEstimate,
    check_rao,
    estimate_motion_rao,
    gain_bounds,
    iterate_candidates,
    mirror_images,
    solve_candidates,
    welch_cross_spectra,
)
from gateway.rao import RaoTable, read_rao_csv
from gateway.sim.sea import G, Sea, WaveSystem
from gateway.sim.vessel import HeadingSchedule, Vessel

ROOT = Path(__file__).resolve().parents[3]
CSV = ROOT / "config" / "rao" / "research_vessel_30m.csv"
FS = 10.0
T0_NS = 1_765_000_000_000_000_000  # a UTC instant, a whole multiple of 10 s


@pytest.fixture(scope="module")
def rao() -> RaoTable:
    return read_rao_csv(CSV)


def wrap180(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0 if (x + 180.0) % 360.0 != 0.0 else 180.0


Data = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def select(data: Data, mask: np.ndarray) -> Data:
    t, hv, rl, pt, hd = data
    return t[mask], hv[mask], rl[mask], pt[mask], hd[mask]


def simulate(
    rao: RaoTable,
    system: WaveSystem,
    heading: HeadingSchedule | float,
    duration_s: float,
    seed: int = 1,
) -> Data:
    t = np.arange(0.0, duration_s, 1.0 / FS)
    m = Vessel(rao, heading=heading).motion(Sea(system, seed=seed), t)
    t_ns = T0_NS + (t * 1e9).round().astype(np.int64)
    return t_ns, m.heave_m, m.roll_deg, m.pitch_deg, m.heading_deg


def run_online(est: MotionRaoEstimator, data: Data, chunk: int = 100
               ) -> list[WaveEstimate]:
    t_ns, hv, rl, pt, hd = data
    out: list[WaveEstimate] = []
    for i in range(0, t_ns.size, chunk):
        sl = slice(i, i + chunk)
        out += est.update(t_ns[sl], hv[sl], rl[sl], pt[sl], hd[sl])
    return out


# ---------------------------------------------------------------------------------------------
# The iteration (5)-(6)
# ---------------------------------------------------------------------------------------------


def _random_problem(seed: int, n_beta: int = 7, n_omega: int = 25) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.02, 1.0, (6, n_beta, n_omega)) * rng.uniform(0.1, 50.0, (6, 1, 1))
    r = rng.uniform(0.1, 2.0, (6, n_omega))
    return r, a


def test_iteration_converges_to_r_over_a_where_the_gain_condition_holds() -> None:
    r, a = _random_problem(1)
    h = 0.9 * gain_bounds(a)  # eq. 25: h a < 2 everywhere (here <= 1.8)
    assert np.all(h * a.max(axis=(1, 2)) < 2.0)
    eps = 1e-10 * r.sum(axis=1)
    for solver in (iterate_candidates, solve_candidates):
        s, n, ok = solver(r, a, h, eps, 20_000)
        assert ok.all()
        np.testing.assert_allclose(s, r[:, None, :] / a, rtol=1e-6)
        assert np.all(n > 0)


def test_iteration_diverges_where_the_gain_condition_fails() -> None:
    r, a = _random_problem(2)
    h = 1.5 * gain_bounds(a)  # h * max a = 3 > 2: eq. 25 violated at the largest a
    eps = 1e-6 * r.sum(axis=1)
    target = r[:, None, :] / a
    bad = (h[:, None, None] * a) > 2.0
    e50 = np.abs(iterate_candidates(r, a, h, eps, 50)[0] - target)
    s100, _n, ok = iterate_candidates(r, a, h, eps, 100)
    e100 = np.abs(s100 - target)
    assert bad.any()
    assert np.all(e100[bad] > e50[bad])  # the error grows where h a > 2 ...
    worse = (h[:, None, None] * a) > 2.5
    assert np.all(e100[worse] > 1e3 * target[worse])
    assert not ok[bad.any(axis=2)].any()  # ... and (6) is never met there
    good = (h[:, None, None] * a < 1.9).all(axis=2)
    np.testing.assert_allclose(s100[good], target[good], rtol=1e-5)  # elsewhere it converges


@pytest.mark.parametrize("factor", [0.3, 0.9, 1.2])
@pytest.mark.parametrize("tol", [1e-1, 1e-2, 1e-4])
def test_closed_form_equals_n_iterations(factor: float, tol: float) -> None:
    r, a = _random_problem(3)
    h = factor * gain_bounds(a)
    eps = tol * r.sum(axis=1)
    s1, n1, ok1 = iterate_candidates(r, a, h, eps, 400)
    s2, n2, ok2 = solve_candidates(r, a, h, eps, 400)
    np.testing.assert_array_equal(n1, n2)
    np.testing.assert_array_equal(ok1, ok2)
    fin = np.isfinite(s1)
    np.testing.assert_allclose(s2[fin], s1[fin], rtol=1e-7, atol=1e-12)


def test_zero_rao_product_leaves_the_candidate_at_zero() -> None:
    r, a = _random_problem(4)
    a[1] = 0.0  # no roll at all (head sea)
    h = np.nan_to_num(0.5 * gain_bounds(a), posinf=0.0)
    s, _n, _ok = solve_candidates(r, a, h, 1e-3 * r.sum(axis=1), 100)
    assert np.all(s[1] == 0.0)


# ---------------------------------------------------------------------------------------------
# Cross-spectra: the paper's convention in scipy's terms
# ---------------------------------------------------------------------------------------------


def test_welch_is_scipy_csd_with_the_arguments_swapped() -> None:
    rng = np.random.default_rng(5)
    n = 4 * 2048
    t = np.arange(n) / FS
    base = np.convolve(rng.standard_normal(n + 200), np.hanning(40), "same")[:n]
    x = np.stack([base, np.roll(base, 7) + 0.1 * rng.standard_normal(n),
                  np.cos(0.6 * t) + 0.2 * rng.standard_normal(n)])
    p = MotionRaoParams()
    omega, c, nseg = welch_cross_spectra(x, p)
    assert nseg == (n - 2048) // 512 + 1
    f, _ = signal.csd(x[0], x[1], fs=FS, nperseg=2048, noverlap=1536)
    idx = np.searchsorted(2 * np.pi * f, omega)
    for i in range(3):
        for j in range(3):
            _f, pji = signal.csd(x[j], x[i], fs=FS, nperseg=2048, noverlap=1536)
            np.testing.assert_allclose(c[i, j], pji[idx] / (2 * np.pi), rtol=1e-9, atol=1e-15)
    # scipy: csd(x, y) = mean conj(X) Y, so a y leading x by 60 deg gives angle +60 deg
    y = np.cos(0.6 * t + math.radians(60))
    _f, pxy = signal.csd(np.cos(0.6 * t), y, fs=FS, nperseg=2048, noverlap=1536)
    k = int(np.argmax(np.abs(pxy)))
    assert math.degrees(float(np.angle(pxy[k]))) == pytest.approx(60.0, abs=1.0)


# ---------------------------------------------------------------------------------------------
# Port/starboard and head/following from the RAOs, both phase conventions
# ---------------------------------------------------------------------------------------------


def synthetic_table(conjugate: bool) -> RaoTable:
    """A vessel written down: heave, roll and pitch oscillators driven by the wave elevation and
    slopes (exp(+i w t), heave down, roll starboard down, pitch bow up, deg/m)::

        heave = -exp(-k T) / D(w; 1.2, 0.2)
        roll  = i k sin(beta) / D(w; 0.9, 0.1) * 180/pi
        pitch = -i k cos(beta) exp(-k T) / D(w; 1.2, 0.2) * 180/pi
        D(w; w_n, z) = 1 - (w/w_n)^2 + 2 i z w/w_n,  k = w^2/g, T = 2 m

    ``conjugate``: the complex conjugate of every RAO, a vessel whose phases are those of the
    other convention (as if an exp(-i w t) file had been taken as it is).
    """
    w = np.round(np.arange(0.1, 3.0 + 1e-9, 0.05), 6)[:, None]
    b = np.radians(np.arange(-180.0, 181.0, 10.0))[None, :]
    k = w**2 / G

    def d(wn: float, z: float) -> np.ndarray:
        return 1 - (w / wn) ** 2 + 2j * z * w / wn

    sin_b = np.where(np.abs(np.sin(b)) < 1e-12, 0.0, np.sin(b))
    cos_b = np.where(np.abs(np.cos(b)) < 1e-12, 0.0, np.cos(b))
    heave = -np.exp(-k * 2.0) / d(1.2, 0.2) * np.ones_like(b)
    roll = 1j * k * sin_b / d(0.9, 0.1) * 180 / np.pi
    pitch = -1j * k * cos_b * np.exp(-k * 2.0) / d(1.2, 0.2) * 180 / np.pi
    tabs = [heave, roll, pitch]
    if conjugate:
        tabs = [np.conj(x) for x in tabs]
    return RaoTable(w[:, 0], np.degrees(b[0]), tabs[0], tabs[1], tabs[2],
                    source=f"synthetic conj={conjugate}")


@pytest.mark.parametrize("conjugate", [False, True], ids=["exp(+iwt)", "conjugated"])
@pytest.mark.parametrize("beta", [45.0, -45.0, 135.0, -135.0])
def test_sign_decisions_in_every_quadrant(conjugate: bool, beta: float) -> None:
    table = synthetic_table(conjugate)
    sea = WaveSystem("jonswap", hs_m=2.0, tp_s=2 * math.pi / 0.6, dir_to_deg=beta)  # heading 0
    data = simulate(table, sea, 0.0, 700.0, seed=3)
    for params in (MotionRaoParams(), MotionRaoParams(method="paper", sign_rule="rao")):
        e = estimate_motion_rao(*data, table, params)
        assert math.copysign(1.0, e.rel_dir_deg) == math.copysign(1.0, beta), params.method
        assert (abs(e.rel_dir_deg) > 90) == (abs(beta) > 90), params.method
        assert abs(wrap180(e.rel_dir_deg - beta)) <= 10.0
    # The paper's fixed rules (12) and (24) hold for this vessel in one convention only.
    e = estimate_motion_rao(*data, table, MotionRaoParams(method="paper", sign_rule="paper"))
    right = math.copysign(1.0, e.rel_dir_deg) == math.copysign(1.0, beta) and (
        (abs(e.rel_dir_deg) > 90) == (abs(beta) > 90))
    assert right is (not conjugate)


def test_mirror_images() -> None:
    np.testing.assert_allclose(mirror_images(45.0), [45.0, -45.0, 135.0, -135.0])
    np.testing.assert_allclose(mirror_images(180.0), [180.0, 0.0])
    np.testing.assert_allclose(mirror_images(-90.0), [-90.0, 90.0])


# ---------------------------------------------------------------------------------------------
# Estimates on simulated data
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("beta", [180.0, 120.0, -60.0, 30.0])
def test_short_estimate_at_a_few_headings(rao: RaoTable, beta: float) -> None:
    sea = WaveSystem("jonswap", hs_m=2.0, tp_s=10.0, dir_to_deg=200.0)
    heading = (200.0 - beta) % 360.0
    data = simulate(rao, sea, heading, 1200.0, seed=7)
    e = estimate_motion_rao(*data, rao)
    assert e.steady and e.method == "gateway"
    assert e.hs_m == pytest.approx(2.0, rel=0.15)
    assert e.wp_rad_s == pytest.approx(2 * math.pi / 10.0, abs=0.06)
    assert abs(wrap180(e.rel_dir_deg - beta)) < 5.0
    assert abs(wrap180(e.dir_to_deg - 200.0)) < 5.0
    assert e.dir_from_deg == pytest.approx((e.dir_to_deg + 180.0) % 360.0)
    p = estimate_motion_rao(*data, rao, MotionRaoParams(method="paper"))
    assert p.steady and p.method == "paper+rao-sign"
    assert p.hs_m == pytest.approx(2.0, rel=0.3)
    assert abs(wrap180(p.rel_dir_deg - beta)) <= 20.0


def test_online_equals_batch_and_chunking_does_not_matter(rao: RaoTable) -> None:
    sea = WaveSystem("jonswap", hs_m=1.5, tp_s=9.0, dir_to_deg=40.0)
    data = simulate(rao, sea, 300.0, 900.0, seed=2)
    ref = run_online(MotionRaoEstimator(rao), data, chunk=100)
    rng = np.random.default_rng(0)
    est = MotionRaoEstimator(rao)
    out: list[WaveEstimate] = []
    i = 0
    t_ns, hv, rl, pt, hd = data
    while i < t_ns.size:
        n = int(rng.integers(1, 700))
        out += est.update(t_ns[i:i + n], hv[i:i + n], rl[i:i + n], pt[i:i + n], hd[i:i + n])
        i += n
    assert [e.window_end_ns for e in out] == [e.window_end_ns for e in ref]
    assert all(e.window_end_ns % 10_000_000_000 == 0 for e in out)
    for a, b in zip(out, ref, strict=True):
        assert a.hs_m == pytest.approx(b.hs_m, rel=1e-9)
        assert a.rel_dir_deg == pytest.approx(b.rel_dir_deg, abs=1e-9)
    last = estimate_motion_rao(*data, rao)
    assert last.hs_m == pytest.approx(ref[-1].hs_m, rel=1e-9)


def test_heading_change_does_not_flip_port_starboard(rao: RaoTable) -> None:
    # Tp 8 s: the wave peak lies above the roll resonance, where the paper's rule (12) flips
    sea = WaveSystem("jonswap", hs_m=1.5, tp_s=8.0, dir_to_deg=100.0)
    sched = HeadingSchedule([(0.0, 40.0), (900.0, 0.0)])  # beta 60 -> 100, port all along
    data = simulate(rao, sea, sched, 1900.0, seed=4)
    out = run_online(MotionRaoEstimator(rao), data)
    t = np.array([e.window_end_ns for e in out]) * 1e-9 - T0_NS * 1e-9
    beta_true = np.array([wrap180(100.0 - float(h)) for h in sched.heading_deg(t)])
    late = t > 300.0
    beta = np.array([e.rel_dir_deg for e in out])
    assert np.all(beta[late] > 0)  # port, through the turn and after it
    assert np.all(np.abs(((beta - beta_true + 180) % 360) - 180)[late] < 10.0)
    steady = np.array([e.steady for e in out])
    assert steady[(t > 600) & (t < 890)].all() and not steady[(t > 960) & (t < 1450)].any()
    assert steady[t > 1550].all()
    assert all(abs(wrap180(e.dir_to_deg - 100.0)) < 10.0 for e, ok in zip(out, late, strict=True)
               if ok)


def test_sea_change_drops_the_memory(rao: RaoTable) -> None:
    a = simulate(rao, WaveSystem("jonswap", 2.0, 12.0, 3.3, 180.0), 20.0, 1800.0, seed=1)
    b = simulate(rao, WaveSystem("jonswap", 3.5, 9.0, 3.3, 240.0), 20.0, 1800.0, seed=2)
    data: Data = (np.concatenate([a[0], b[0] + 1800 * 10**9]), *(
        np.concatenate([x, y]) for x, y in zip(a[1:], b[1:], strict=True)))  # type: ignore[assignment]
    est = MotionRaoEstimator(rao)
    out = run_online(est, data)
    assert est.resets >= 1
    e = out[-1]
    assert e.hs_m == pytest.approx(3.5, rel=0.15)
    assert abs(wrap180(e.dir_to_deg - 240.0)) < 5.0
    assert e.window_start_ns > T0_NS + 1800 * 10**9 - 600 * 10**9


# ---------------------------------------------------------------------------------------------
# Gaps, resampling, reset
# ---------------------------------------------------------------------------------------------


def test_gaps_restart_the_record_and_are_never_zero_filled(rao: RaoTable) -> None:
    sea = WaveSystem("jonswap", hs_m=2.0, tp_s=10.0, dir_to_deg=150.0)
    data = simulate(rao, sea, 0.0, 1700.0, seed=5)
    t_ns = data[0]
    gap = (t_ns >= T0_NS + 900 * 10**9) & (t_ns < T0_NS + 960 * 10**9)
    holed = select(data, ~gap)
    after = select(data, t_ns >= T0_NS + 960 * 10**9)
    # paper: the window after the gap is exactly the data after it
    pp = MotionRaoParams(method="paper")
    e1 = estimate_motion_rao(*holed, rao, pp)
    e2 = estimate_motion_rao(*after, rao, pp)
    assert e1.hs_m == e2.hs_m and e1.rel_dir_deg == e2.rel_dir_deg
    assert e1.window_start_ns >= T0_NS + 960 * 10**9
    # NaN is a gap too, not a zero
    t, hv, rl, pt, hd = data
    nan = (t, np.where(gap, np.nan, hv), rl, pt, hd)
    e3 = estimate_motion_rao(*nan, rao, pp)
    assert e3.hs_m == e2.hs_m
    # 340 s after the gap are too few for a window: a zero-filled record would give one
    early = t_ns < T0_NS + 1300 * 10**9
    with pytest.raises(ValueError, match="too short"):
        estimate_motion_rao(*select(data, early & ~gap), rao, pp)
    z = (t, np.where(gap, 0.0, hv), np.where(gap, 0.0, rl), np.where(gap, 0.0, pt), hd)
    zeros = select(z, early)
    assert estimate_motion_rao(*zeros, rao, pp).window_start_ns < T0_NS + 900 * 10**9
    # gateway: the window restarts at the gap (not steady for a record after it)
    out = run_online(MotionRaoEstimator(rao), holed)
    t = np.array([e.window_end_ns - T0_NS for e in out]) * 1e-9
    steady = np.array([e.steady for e in out])
    assert steady[(t > 600) & (t < 900)].all()
    assert not steady[(t > 900) & (t < 960 + 560)].any()
    assert steady[t > 960 + 570].all()
    assert not any(900 < x < 960 for x in t)  # nothing published for times without data


def test_short_gaps_are_interpolated_linearly(rao: RaoTable) -> None:
    est = MotionRaoEstimator(rao, MotionRaoParams(max_gap_s=0.5))
    rs = est._rs
    t = np.array([0, 100, 200, 600, 750, 1750, 1850], dtype=np.int64) * 1_000_000  # ms -> ns
    v = np.stack([t * 1e-9, -t * 1e-9, 2 * t * 1e-9, np.full(t.size, 359.0)], axis=1)
    v[4:, 3] = 1.0  # heading across north: interpolated the short way
    ks, vals = rs.push(t[:3], v[:3])  # in two calls: the carried sample bridges them
    ks2, vals2 = rs.push(t[3:], v[3:])
    ks, vals = np.concatenate([ks, ks2]), np.concatenate([vals, vals2])
    # the 0.4 s gap is bridged (grid 300, 400, 500 ms), the 1.0 s gap is not (800 .. 1700 ms)
    assert ks.tolist() == [0, 1, 2, 3, 4, 5, 6, 7, 18]
    np.testing.assert_allclose(vals[:, 0], ks * 0.1, atol=1e-12)
    np.testing.assert_allclose(vals[:, 1], -ks * 0.1, atol=1e-12)
    assert vals[7, 3] == pytest.approx(359.0 + 2.0 * 100 / 150 - 360.0)  # 700 ms, across north
    assert np.all((vals[:, 3] >= 359.0) | (vals[:, 3] <= 1.0))


def test_reset_forgets_everything(rao: RaoTable) -> None:
    s1 = simulate(rao, WaveSystem("jonswap", 3.0, 11.0, 3.3, 10.0), 100.0, 900.0, seed=8)
    s2 = simulate(rao, WaveSystem("jonswap", 1.0, 8.0, 3.3, 250.0), 30.0, 900.0, seed=9)
    for params in (MotionRaoParams(), MotionRaoParams(method="paper")):
        est = MotionRaoEstimator(rao, params)
        run_online(est, s1)
        est.reset()
        got = run_online(est, s2)
        ref = run_online(MotionRaoEstimator(rao, params), s2)
        assert len(got) == len(ref) > 0
        for a, b in zip(got, ref, strict=True):
            assert a.to_message() == b.to_message()


# ---------------------------------------------------------------------------------------------
# The message, the parameters, the table check
# ---------------------------------------------------------------------------------------------

INTERFACE_FIELDS = {
    "hs_m": float, "tp_s": float, "wp_rad_s": float, "rel_dir_deg": float, "dir_to_deg": float,
    "dir_from_deg": float, "omega_rad_s": list, "spectrum_m2_s": list, "window_start_ns": int,
    "window_end_ns": int, "steady": bool,
}


def test_to_message_has_the_interface_fields(rao: RaoTable) -> None:
    data = simulate(rao, WaveSystem("jonswap", 2.0, 10.0, 3.3, 90.0), 45.0, 700.0)
    for params in (MotionRaoParams(), MotionRaoParams(method="paper", sign_rule="paper")):
        e = estimate_motion_rao(*data, rao, params)
        msg = e.to_message()
        for k, typ in INTERFACE_FIELDS.items():
            assert isinstance(msg[k], typ), k
        assert {"method", "misfit", "confidence", "n_windows", "heading_deg"} <= set(msg)
        assert len(msg["omega_rad_s"]) == len(msg["spectrum_m2_s"]) > 10
        assert msg["tp_s"] == pytest.approx(2 * math.pi / msg["wp_rad_s"])
        assert msg["dir_from_deg"] == pytest.approx((msg["dir_to_deg"] + 180) % 360)
        assert wrap180(msg["dir_to_deg"] - msg["heading_deg"]) == pytest.approx(
            msg["rel_dir_deg"], abs=1e-9)
        assert -180 < msg["rel_dir_deg"] <= 180 and 0 <= msg["dir_to_deg"] < 360
        assert msg["window_end_ns"] - msg["window_start_ns"] >= 563 * 10**9
        json.dumps(msg, allow_nan=False)


def test_params_defaults_and_validation() -> None:
    p = MotionRaoParams()
    assert (p.n_fft, p.fs_hz, p.n_avg, p.overlap) == (2048, 10.0, 8, 0.75)  # Table 1
    assert p.t_tr_s == pytest.approx(409.6)  # eq. 23
    assert p.record_s == pytest.approx(563.2)
    bad: list[Callable[[], object]] = [
        lambda: MotionRaoParams(method="x"),  # type: ignore[arg-type]
        lambda: MotionRaoParams(overlap=1.0),
        lambda: MotionRaoParams(omega_min_rad_s=2.0, omega_max_rad_s=1.0),
        lambda: MotionRaoParams(dir_step_deg=7.0),
        lambda: MotionRaoParams(paper_dir_step_deg=7.0),
        lambda: MotionRaoParams(tail_exponent=1.0),
        lambda: MotionRaoParams(peak="max"),  # type: ignore[arg-type]
        lambda: MotionRaoParams(local_misfit=-0.1),
        lambda: MotionRaoParams(rao_rel_floor=1.5),
    ]
    for f in bad:
        with pytest.raises(ValueError):
            f()


def test_check_rao(rao: RaoTable) -> None:
    p = MotionRaoParams(omega_max_rad_s=2.0)
    assert check_rao(rao, p) == 2.0
    short = RaoTable(rao.omega_rad_s[:20], rao.beta_deg, rao.heave[:20], rao.roll[:20],
                     rao.pitch[:20], source="short")
    assert check_rao(short, p) == pytest.approx(float(rao.omega_rad_s[19]))  # band clipped
    flat = RaoTable(rao.omega_rad_s, rao.beta_deg, 0 * rao.heave, rao.roll, rao.pitch)
    with pytest.raises(ValueError, match="heave is zero"):
        check_rao(flat, p)
    fast = RaoTable(rao.omega_rad_s, rao.beta_deg, rao.heave, rao.roll, rao.pitch, speed_m_s=5)
    with pytest.warns(UserWarning, match="zero speed"):
        MotionRaoEstimator(fast)


def test_too_little_data(rao: RaoTable) -> None:
    data = simulate(rao, WaveSystem("jonswap", 2.0, 10.0, 3.3, 90.0), 45.0, 100.0)
    with pytest.raises(ValueError, match="too short"):
        estimate_motion_rao(*data, rao)
    with pytest.raises(ValueError, match="equal length"):
        MotionRaoEstimator(rao).update([0, 1], [0.0], [0.0], [0.0], [0.0])


# ---------------------------------------------------------------------------------------------
# A short-crested bimodal sea (swell + beam wind sea) with sensor noise
# ---------------------------------------------------------------------------------------------


def simulate_bimodal(rao: RaoTable, heading: float, seed: int, duration_s: float = 700.0
                     ) -> Data:
    """The simulator's demo sea: swell Hs 1.5 Tp 11 to 200 deg (s = 15) and a wind sea Hs 1.2
    Tp 6 to 290 deg (s = 4), total Hs 1.92 m; MRU noise 1 cm / 0.01 deg."""
    sea = Sea((WaveSystem("jonswap", hs_m=1.5, tp_s=11.0, dir_to_deg=200.0, spreading_s=15.0),
               WaveSystem("jonswap", hs_m=1.2, tp_s=6.0, dir_to_deg=290.0, spreading_s=4.0)),
              seed=seed)
    t = np.arange(0.0, duration_s, 1.0 / FS)
    m = Vessel(rao, heading=heading).motion(sea, t)
    rng = np.random.default_rng(100 + seed)
    noise = [s * rng.standard_normal(t.size) for s in (0.01, 0.01, 0.01)]
    t_ns = T0_NS + (t * 1e9).round().astype(np.int64)
    return (t_ns, m.heave_m + noise[0], m.roll_deg + noise[1], m.pitch_deg + noise[2],
            m.heading_deg)


@pytest.mark.parametrize(("heading", "seed"), [(30.0, 1), (30.0, 2), (30.0, 3), (330.0, 1)])
def test_bimodal_short_crested_sea_with_noise(rao: RaoTable, heading: float, seed: int) -> None:
    # heading 30: the swell nearly head on (beta 170), the wind sea on the beam (beta -100).
    # One long-crested direction (the swell's) cannot explain the wind sea's roll; inverting
    # its heave with the small head-sea heave RAO near the heave/pitch cancellation used to
    # give Hs 3.5-3.9 m and Tp 4.5 s.
    hs_true = math.hypot(1.5, 1.2)
    est = estimate_motion_rao(*simulate_bimodal(rao, heading, seed), rao)
    assert abs(est.hs_m / hs_true - 1.0) < 0.15
    assert abs(est.tp_s / 11.0 - 1.0) < 0.10


def test_bimodal_sea_fails_with_a_single_direction(rao: RaoTable) -> None:
    # the failure the per-frequency fallback and the relative RAO floor remove
    data = simulate_bimodal(rao, 30.0, 1)
    old = estimate_motion_rao(*data, rao, MotionRaoParams(local_misfit=None, rao_rel_floor=0.0))
    assert old.hs_m > 3.0 and old.tp_s < 6.0


def test_the_extrapolated_share_of_m0_is_the_tail_above_the_last_inverted_bin() -> None:
    from gateway.estimators.motion_rao.spectra import finish_spectrum

    dw = 0.01
    w = 0.3 + dw * np.arange(100)  # 0.30 .. 1.29 rad/s
    s = np.where(w < 0.6, 1.0, 0.6**5 * w**-5.0)  # flat, then w^-5 (continuous at 0.6)
    valid = w < 0.8  # the RAOs let the motions give the bins up to 0.8 rad/s
    out, hs, _wp, x = finish_spectrum(w, s, valid, dw, 5.0, "argmax")
    ic = int(np.flatnonzero(~valid)[0])
    # the tail continues the inverted w^-5 exactly, so the spectrum is the true one
    assert np.allclose(out[:ic], s[:ic]) and np.allclose(out[ic:], s[ic:], rtol=1e-9)
    edge = w[-1] + dw / 2
    beyond = s[ic - 1] * w[ic - 1] ** 5 * edge**-4 / 4  # int_edge^inf c w^-5 dw
    m0 = float(np.sum(out)) * dw + beyond
    assert hs == pytest.approx(4 * math.sqrt(m0))
    assert x == pytest.approx((float(np.sum(out[ic:])) * dw + beyond) / m0)
    # a gap above the peak ends the inverted part: what lies above it is the tail, even where
    # the bins beyond the gap were inverted
    gap = np.ones(w.size, bool)
    gap[60] = False
    out_g, _hs, _wp, x_g = finish_spectrum(w, s, gap, dw, 5.0, "argmax")
    beyond_g = out_g[59] * w[59] ** 5 * edge**-4 / 4
    assert x_g == pytest.approx((float(np.sum(out_g[60:])) * dw + beyond_g)
                                / (float(np.sum(out_g)) * dw + beyond_g))
    # every bin inverted and no tail: nothing extrapolated; a bin below the peak filled
    # between inverted ones counts as extrapolated
    pm = w**-5.0 * np.exp(-1.25 * (0.6 / w) ** 4)
    assert finish_spectrum(w, pm, np.ones(w.size, bool), dw, None, "argmax")[3] == 0.0
    hole = np.ones(w.size, bool)
    hole[10] = False  # 0.40 rad/s, below the peak at 0.6
    filled, _hs, _wp, x_hole = finish_spectrum(w, pm, hole, dw, None, "argmax")
    assert filled[10] == pytest.approx((pm[9] + pm[11]) / 2)
    assert x_hole == pytest.approx(filled[10] / float(np.sum(filled)))
