"""Validation of the GPS-velocity estimator (seed 2, section 3) on simulated transits with truth.

Each transit: the example ~30 m vessel (``gateway.sim``) at 0, 5 or 10 kn through the water with
course changes, a current of 0.2-1 m/s, a swell (Hs 1.2-2 m, Tp 11-14 s, cos-2s s = 15) plus a
wind sea (Hs 0.8-1.2 m, Tp 5-6.5 s, s = 4) from random directions. The VI-GPS antenna sits off
the reference point (6 m forward, 1.5 m to starboard, 10 m up), samples at 5 Hz with white noise
of 1 cm/s (and, for comparison, 5 cm/s) per horizontal axis, twice that vertically; the
gyrocompass (10 Hz, 0.05 deg noise) lags by 0.4 s; the MRU gives attitude and rates at 10 Hz.

The synchronisation is :mod:`gateway.sync` (``body_velocity_batch`` with the full rigid-body
lever arm and the delay its online estimator finds, ``estimate_delay_batch``), so the estimator
sees what the gateway would publish on ``/nav/body_velocity``; the vertical velocity is moved to
the reference point with the same rigid-body kinematics (``rotation_offset_levelled``).
"Corrections off" is the same with the lever arm set to zero and no delay removed: the antenna's
velocity resolved on the compass heading as stamped (seed 2, eq. 3 without lever arm and without
delay); the vertical velocity is then the antenna's.

Truth
    Current: the simulator's. Waves: each system's peak (Tp and mean direction, the encounter
    frequency from eq. 6 at the speed through the water), and the *realised* amplitude: the FFT
    of the simulated wave elevation at the ship over the same window and bins as the estimate
    (``A_true = sqrt(sum_k A_k^2)`` over the component's bins), so the sampling variability of a
    random sea in one window is common to both and the comparison is of the method.

Seeds: the parameters were set on seeds 1-3 (``--seeds 1 2 3``); the default reports seeds
101-104 (``--quick``: 101), which were not looked at while tuning.

Run: ``python benchmarks/bench_gps_velocity.py [--quick] [--seeds ...] [--preset ...]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.estimators.gps_velocity import (
    GpsVelocityEstimator,
    GpsVelocityParams,
    GpsWaveEstimate,
    encounter_frequency,
)
from gateway.sim.rao_model import research_vessel_table
from gateway.sim.sea import Sea, WaveSystem
from gateway.sim.vessel import HeadingSchedule, Vessel

FloatArray = NDArray[np.float64]

KN = 1852.0 / 3600.0
LEVER = (6.0, 1.5, -10.0)
DELAY_S = 0.4
GPS_HZ = 5.0
GYRO_HZ = 10.0
MRU_HZ = 10.0
LEG_S = 480.0


def w180(x: float) -> float:
    w = (x + 180.0) % 360.0 - 180.0
    return 180.0 if w == -180.0 else w


# ---------------------------------------------------------------------------------------------
# Cases and simulation
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    seed: int
    speed_kn: float
    current_m_s: float
    current_dir_deg: float
    headings: tuple[float, ...]
    swell: WaveSystem
    wind: WaveSystem

    @property
    def name(self) -> str:
        return f"s{self.seed}-{self.speed_kn:g}kn"


def make_case(seed: int, speed_kn: float) -> Case:
    rng = np.random.default_rng([seed, round(speed_kn * 10), 7])
    h0 = float(rng.uniform(0, 360))
    turns = rng.choice([-1.0, 1.0], 3) * rng.uniform(70, 130, 3)
    heads = (h0, *(float((h0 + np.sum(turns[: i + 1])) % 360) for i in range(3)))
    sw = WaveSystem("jonswap", hs_m=float(rng.uniform(1.2, 2.0)), tp_s=float(rng.uniform(11, 14)),
                    gamma=3.3, dir_to_deg=float(rng.uniform(0, 360)), spreading_s=15.0)
    wd = WaveSystem("jonswap", hs_m=float(rng.uniform(0.8, 1.2)),
                    tp_s=float(rng.uniform(5.0, 6.5)), gamma=3.3,
                    dir_to_deg=float(rng.uniform(0, 360)), spreading_s=4.0)
    return Case(seed, speed_kn, float(rng.uniform(0.2, 1.0)), float(rng.uniform(0, 360)),
                heads, sw, wd)


@dataclass(frozen=True, eq=False)
class Sim:
    case: Case
    vessel: Vessel
    t_gps: FloatArray
    vn: FloatArray  # antenna, noise-free
    ve: FloatArray
    vd: FloatArray
    elevation: FloatArray  # at the ship, on t_gps
    true_u: FloatArray  # reference point, heading axes
    true_v: FloatArray
    rot: FloatArray  # true rate of turn on t_gps
    t_gyro: FloatArray
    heading_gyro: FloatArray  # true heading at t_gyro - delay (noise-free)
    rot_gyro: FloatArray
    t_mru: FloatArray
    roll: FloatArray
    pitch: FloatArray
    droll: FloatArray
    dpitch: FloatArray


def simulate(case: Case, duration_s: float) -> Sim:
    rao = research_vessel_table()
    targets = [(0.0, case.headings[0])] + [(LEG_S * (i + 1), h)
                                           for i, h in enumerate(case.headings[1:])]
    sched = HeadingSchedule(targets, rate_deg_s=1.0, accel_deg_s2=0.2)
    vessel = Vessel(rao, heading=sched, speed_m_s=case.speed_kn * KN,
                    current_speed_m_s=case.current_m_s, current_dir_to_deg=case.current_dir_deg)
    sea = Sea((case.swell, case.wind), seed=case.seed, n_components=200)
    t_gps = np.arange(0.0, duration_s, 1.0 / GPS_HZ)
    m = vessel.motion(sea, t_gps)
    ant = m.sensor_motion(LEVER)
    t_gyro = np.arange(0.0, duration_s, 1.0 / GYRO_HZ)
    t_mru = np.arange(0.0, duration_s, 1.0 / MRU_HZ)
    mm = vessel.motion(sea, t_mru)
    hr = np.radians(m.heading_deg)
    tu = m.vn_m_s * np.cos(hr) + m.ve_m_s * np.sin(hr)
    tv = -m.vn_m_s * np.sin(hr) + m.ve_m_s * np.cos(hr)
    return Sim(case, vessel, t_gps, ant.vn_m_s, ant.ve_m_s, ant.vd_m_s, m.elevation_m, tu, tv,
               m.rot_deg_s, t_gyro,
               vessel.heading_deg(t_gyro - DELAY_S), vessel.rot_deg_s(t_gyro - DELAY_S), t_mru,
               mm.roll_deg, mm.pitch_deg, mm.roll_rate_deg_s, mm.pitch_rate_deg_s)


@dataclass(frozen=True, eq=False)
class Inputs:
    u: FloatArray
    v: FloatArray
    heading: FloatArray
    sigma_u: FloatArray
    sigma_v: FloatArray
    w_down: FloatArray
    delay_s: float


def inputs(sim: Sim, noise: float, lever: bool, delay: bool, seed: int) -> Inputs:
    """What ``/nav/body_velocity`` (plus the vertical) would carry, via :mod:`gateway.sync`."""
    from gateway.sync import SensorSigmas, body_velocity_batch, estimate_delay_batch
    from gateway.sync.leverarm import rotation_offset_levelled

    rng = np.random.default_rng([seed, round(noise * 1000), 11])
    n = sim.t_gps.size
    vn = sim.vn + rng.normal(0.0, noise, n)
    ve = sim.ve + rng.normal(0.0, noise, n)
    vd = sim.vd + rng.normal(0.0, 2.0 * noise, n)
    hdg = np.mod(sim.heading_gyro + rng.normal(0.0, 0.05, sim.t_gyro.size), 360.0)
    rot = sim.rot_gyro + rng.normal(0.0, 0.05, sim.t_gyro.size)
    nm = sim.t_mru.size
    roll = sim.roll + rng.normal(0.0, 0.01, nm)
    pitch = sim.pitch + rng.normal(0.0, 0.01, nm)
    droll = sim.droll + rng.normal(0.0, 0.02, nm)
    dpitch = sim.dpitch + rng.normal(0.0, 0.02, nm)
    lev = LEVER if lever else (0.0, 0.0, 0.0)
    sig = SensorSigmas(velocity_m_s=noise, heading_deg=0.05)
    d = 0.0
    if delay:
        states = estimate_delay_batch(sim.t_gps, vn, ve, sim.t_gyro, hdg, lev, t_rot_s=sim.t_gyro,
                                      rot_deg_s=rot, t_motion_s=sim.t_mru, roll_deg=roll,
                                      pitch_deg=pitch, roll_rate_deg_s=droll,
                                      pitch_rate_deg_s=dpitch)
        est = [s for s in states if s.estimated]
        d = est[-1].delay_s if est else 0.0
    bv = body_velocity_batch(sim.t_gps, vn, ve, sim.t_gyro, hdg, lev, t_rot_s=sim.t_gyro,
                             rot_deg_s=rot, delay_s=d, t_motion_s=sim.t_mru, roll_deg=roll,
                             pitch_deg=pitch, roll_rate_deg_s=droll, pitch_rate_deg_s=dpitch,
                             mode="full", sigmas=sig)
    if lever:
        r = np.interp(sim.t_gps, sim.t_mru, roll)
        p = np.interp(sim.t_gps, sim.t_mru, pitch)
        dr = np.interp(sim.t_gps, sim.t_mru, droll)
        dp = np.interp(sim.t_gps, sim.t_mru, dpitch)
        _, _, lz = rotation_offset_levelled(lev, r, p, dr, dp, bv.rot_deg_s)
        w = vd - lz
    else:
        w = vd
    return Inputs(bv.u_m_s, bv.v_m_s, bv.heading_deg, bv.sigma_u_m_s, bv.sigma_v_m_s, w, d)


# ---------------------------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------------------------


@dataclass
class Row:
    """One (window, wave system) comparison; ``system`` "" for windows with current only."""

    case: str
    preset: str
    noise: float
    mode: str
    t_s: float
    cur_err: float
    cur_dir_err: float
    cur_ok: bool  # past the first course change
    system: str = ""
    separable: bool = False  # the systems' encounter frequencies >= 4 bins apart
    found: bool = False  # a component with its own peak nearer this system than the other
    bin_err: float = math.nan  # |f_e est - f_e of the nominal Tp|, bins
    bin_err_real: float = math.nan  # |f_e est - realised elevation peak in its band|, bins
    bin_sea: float = math.nan  # |realised elevation peak - f_e of the nominal Tp|, bins: the
    # sea's own scatter in one window, what no estimator from that window can beat
    t_err: float = math.nan  # intrinsic period error, s
    t_est: float = math.nan
    a_est: float = math.nan
    a_true: float = math.nan  # realised: elevation FFT, same window and bins
    dir_err: float = math.nan  # relative direction error, deg
    dir_err_axis: float = math.nan  # modulo 180
    sigma_a: float = math.nan
    hs_est: float = math.nan
    hs_true: float = math.nan  # realised, same window and band
    amb180: bool = False
    amb_branch: bool = False
    cur_observable: bool = False


def _smoothed(e: FloatArray, k: int) -> FloatArray:
    """The estimator's moving average (edges: the mean of the bins there)."""
    if k <= 1 or e.size < k:
        return e.copy()
    num = np.convolve(e, np.ones(k), mode="same")
    return np.asarray(num / np.convolve(np.ones(e.size), np.ones(k), mode="same"))


def _elev_energy(z: FloatArray, p: GpsVelocityParams) -> tuple[FloatArray, FloatArray]:
    """Per-bin A_k^2 of the elevation over the estimator's segments (same scaling)."""
    n = p.n_fft
    from scipy import signal

    win = np.asarray(signal.get_window(p.window, n, fftbins=True))
    scale = 4.0 / (n * float(np.sum(win**2)))
    f = np.asarray(np.fft.rfftfreq(n, 1.0 / p.fs_hz), dtype=np.float64)
    e = np.zeros(f.size)
    for j in range(p.n_avg):
        s = z.size - n - j * (n // 2)
        zz = z[s:s + n] - np.mean(z[s:s + n])
        e += np.abs(np.fft.rfft(win * zz)) ** 2
    return f, e * scale / p.n_avg


def evaluate(sim: Sim, est: list[GpsWaveEstimate], p: GpsVelocityParams, preset: str,
             noise: float, mode: str) -> list[Row]:
    c = sim.case
    cn = c.current_m_s * math.cos(math.radians(c.current_dir_deg))
    ce = c.current_m_s * math.sin(math.radians(c.current_dir_deg))
    u = c.speed_kn * KN
    step = round(GPS_HZ / p.fs_hz)
    rows: list[Row] = []
    lo, hi = p.band_hz
    df = p.fs_hz / p.n_fft
    for e in est:
        t_end = e.window_end_ns / 1e9
        t_start = e.window_start_ns / 1e9
        past_turn = t_end > LEG_S + 150.0
        en = e.current_speed_m_s * math.cos(math.radians(e.current_dir_to_deg))
        ee = e.current_speed_m_s * math.sin(math.radians(e.current_dir_to_deg))
        cur_err = math.hypot(en - cn, ee - ce)
        cur_dir = abs(w180(e.current_dir_to_deg - c.current_dir_deg))
        base: dict[str, Any] = dict(case=c.name, preset=preset, noise=noise, mode=mode, t_s=t_end,
                    cur_err=cur_err, cur_dir_err=cur_dir, cur_ok=past_turn,
                    cur_observable=e.current_observable)
        # waves: steady windows only, whole window inside one leg
        leg0 = math.floor(t_start / LEG_S)
        steady = e.steady and math.floor(t_end / LEG_S) == leg0 and t_start - leg0 * LEG_S > 120
        if not steady:
            rows.append(Row(**base, system="", separable=False, found=False, hs_est=e.hs_m))
            continue
        k1 = round(t_end * GPS_HZ) + 1
        z = sim.elevation[:k1][::-1][::step][::-1]
        z = z[-p.window_samples:]
        f, ez = _elev_energy(z, p)
        band = (f >= lo - 1e-12) & (f <= hi + 1e-12)
        hs_true = 4.0 * math.sqrt(float(np.sum(ez[band])) / 2.0)
        heading = e.heading_deg
        fe = {}
        for name, s in (("swell", c.swell), ("wind", c.wind)):
            b = w180(s.dir_to_deg - heading)
            fe[name] = (abs(float(encounter_frequency(2 * math.pi / s.tp_s, u, b))) / (2 * math.pi),
                        b, s.tp_s)
        sep = abs(fe["swell"][0] - fe["wind"][0]) >= 4 * df
        for name, (f_true, b_true, tp) in fe.items():
            f_other = fe["wind" if name == "swell" else "swell"][0]
            cands = [cp for cp in e.components
                     if cp.f_lo_hz - df / 2 <= f_true <= cp.f_hi_hz + df / 2]
            cp = max(cands, key=lambda x: x.amplitude_m) if cands else None
            # its own component: the peak nearer this system's encounter frequency than the other's
            own = cp is not None and lo <= f_true <= hi and (
                abs(1.0 / cp.encounter_period_s - f_true)
                <= abs(1.0 / cp.encounter_period_s - f_other))
            if cp is None or not own:
                rows.append(Row(**base, system=name, separable=sep, found=False, hs_est=e.hs_m,
                                hs_true=hs_true))
                continue
            sel = (f >= cp.f_lo_hz - 1e-9) & (f <= cp.f_hi_hz + 1e-9)
            a_true = math.sqrt(float(np.sum(ez[sel])))
            ezs = _smoothed(ez, p.smooth_bins)
            lobe = sel & (ezs >= 0.5 * ezs[sel].max())
            f_real = float(np.sum(f[lobe] * ez[lobe]) / np.sum(ez[lobe]))
            f_est = 1.0 / cp.encounter_period_s
            derr = abs(w180(cp.rel_dir_deg - b_true))
            rows.append(Row(**base, system=name, separable=sep, found=True,
                            bin_err=abs(f_est - f_true) / df, bin_err_real=abs(f_est - f_real) / df,
                            bin_sea=abs(f_real - f_true) / df,
                            t_err=cp.period_s - tp, t_est=cp.period_s, a_est=cp.amplitude_m,
                            a_true=a_true, dir_err=derr, dir_err_axis=min(derr, 180 - derr),
                            sigma_a=cp.sigma_amplitude_m, hs_est=e.hs_m, hs_true=hs_true,
                            amb180=cp.direction_ambiguous,
                            amb_branch=cp.following_sea_ambiguous))
    return rows


def run_estimator(inp: Inputs, sim: Sim, p: GpsVelocityParams, *, vertical: bool = True,
                  log: bool = False, seed: int = 0) -> list[GpsWaveEstimate]:
    """The online estimator over the transit; ``log``: a speed log with a 2 % scale error and
    0.05 m/s noise at the GPS epochs (VHW-like, ahead only)."""
    est = GpsVelocityEstimator(p)
    t_ns = np.round(sim.t_gps * 1e9).astype(np.int64)
    ok = np.isfinite(inp.u) & np.isfinite(inp.v) & np.isfinite(inp.heading)
    stw = None
    if log:
        rng = np.random.default_rng([seed, 5])
        stw = (1.02 * sim.vessel.speed(sim.t_gps) + rng.normal(0.0, 0.05, sim.t_gps.size))[ok]
    return est.update(t_ns[ok], inp.u[ok], inp.v[ok], inp.heading[ok],
                      sigma_u_m_s=inp.sigma_u[ok], sigma_v_m_s=inp.sigma_v[ok],
                      w_down_m_s=inp.w_down[ok] if vertical else None, stw_m_s=stw)


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------


def _q(x: Sequence[float], q: float) -> float:
    a = np.asarray([v for v in x if math.isfinite(v)])
    return float(np.quantile(a, q)) if a.size else math.nan


def summarise(rows: list[Row], label: str) -> dict[str, float]:
    cur = [r for r in rows if r.cur_ok and r.system in ("", "swell")]
    cur_e = [r.cur_err for r in cur]
    cur_d = [r.cur_dir_err for r in cur]
    wav = [r for r in rows if r.system and r.separable]
    found = [r for r in wav if r.found]
    bins = [r.bin_err for r in found]
    bins_r = [r.bin_err_real for r in found]
    amp = [abs(r.a_est - r.a_true) for r in found if r.t_est < 15]
    rel = [abs(r.a_est - r.a_true) / r.a_true for r in found if r.a_true > 0]
    dirs = [r.dir_err for r in found]
    axis = [r.dir_err_axis for r in found]
    hs = {(r.case, r.t_s): (r.hs_est, r.hs_true) for r in rows if r.system}
    hs_e = [abs(a - b) / b for a, b in hs.values() if math.isfinite(b)]

    def frac(x: list[float], lim: float) -> float:
        return float(np.mean([v <= lim for v in x])) if x else math.nan

    out = {
        "n_cur": len(cur_e), "cur_med": _q(cur_e, 0.5), "cur_p90": _q(cur_e, 0.9),
        "cur_ok": frac(cur_e, 0.05), "dir_med": _q(cur_d, 0.5), "dir_p90": _q(cur_d, 0.9),
        "dir_ok": frac(cur_d, 10.0),
        "n_wave": len(wav), "found": len(found) / len(wav) if wav else math.nan,
        "bin1": frac(bins, 1.0), "bin1_real": frac(bins_r, 1.0),
        "bin1_sea": frac([r.bin_sea for r in found], 1.0),
        "amp_med": _q(amp, 0.5), "amp_p90": _q(amp, 0.9), "amp_10cm": frac(amp, 0.10),
        "amp_rel_med": _q(rel, 0.5),
        "wdir_med": _q(dirs, 0.5), "wdir_axis_med": _q(axis, 0.5), "wdir_30": frac(dirs, 30.0),
        "hs_rel_med": _q(hs_e, 0.5),
        "sig_med": _q([r.sigma_a for r in found], 0.5),
        "amb180": frac([float(r.amb180) for r in found], 0.5),
    }
    print(f"{label:28s} {out['cur_med']:.3f} {out['cur_p90']:.3f} {out['cur_ok']:4.0%} "
          f"{out['dir_med']:4.1f} {out['dir_ok']:4.0%} | {out['found']:4.0%} {out['bin1']:4.0%} "
          f"{out['bin1_real']:4.0%} {out['bin1_sea']:4.0%} | {out['amp_med']:.3f} "
          f"{out['amp_p90']:.3f} "
          f"{out['amp_10cm']:4.0%} {out['amp_rel_med']:4.0%} | {out['wdir_med']:4.0f} "
          f"{out['wdir_axis_med']:4.0f} {out['wdir_30']:4.0%} {1 - out['amb180']:4.0%} | "
          f"{out['hs_rel_med']:4.0%} | {out['sig_med']:.3f}")
    return out


def example(sim: Sim, est: list[GpsWaveEstimate]) -> None:
    c = sim.case
    steady = [e for e in est if e.steady and e.window_start_ns / 1e9 > LEG_S + 120]
    if not steady:
        return
    e = steady[0]
    print(f"\nexample window ({c.name}, t = {e.window_end_ns / 1e9:.0f} s, heading "
          f"{e.heading_deg:.0f} deg, STW {e.speed_through_water_m_s:.2f} m/s, "
          f"model {e.water_speed_model}):")
    print(f"  current {e.current_speed_m_s:.3f} m/s to {e.current_dir_to_deg:.0f} deg "
          f"(+-{e.sigma_current_m_s:.3f}; truth {c.current_m_s:.3f} to {c.current_dir_deg:.0f}); "
          f"Hs {e.hs_m:.2f} m; flags {list(e.flags)}")
    for name, s in (("swell", c.swell), ("wind sea", c.wind)):
        print(f"  truth {name}: Hs {s.hs_m:.2f} Tp {s.tp_s:.1f} s rel "
              f"{w180(s.dir_to_deg - e.heading_deg):.0f} deg from {(s.dir_to_deg + 180) % 360:.0f}")
    for cp in e.components[:5]:
        amb = ("180? " if cp.direction_ambiguous else "") + \
            ("branch? " if cp.following_sea_ambiguous else "")
        print(f"  T {cp.period_s:5.1f} s (Te {cp.encounter_period_s:5.1f}) A {cp.amplitude_m:.2f} "
              f"+-{cp.sigma_amplitude_m:.3f} (sampling {cp.sigma_sampling_m:.2f}) m, rel "
              f"{cp.rel_dir_deg:6.0f}, from {cp.dir_from_deg:3.0f} {amb}")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one seed, one preset (< 1 min)")
    ap.add_argument("--seeds", type=int, nargs="*", default=None)
    ap.add_argument("--preset", choices=["paper-1hz", "paper-5hz", "both"], default="both")
    args = ap.parse_args(argv)
    t0 = time.time()
    seeds = args.seeds if args.seeds else ([101] if args.quick else [101, 102, 103, 104])
    presets = ["paper-5hz"] if args.quick and args.preset == "both" else (
        ["paper-1hz", "paper-5hz"] if args.preset == "both" else [args.preset])
    speeds = [0.0, 5.0, 10.0]
    noises = [0.01, 0.05]
    modes = {"on": (True, True), "no-lever": (False, True), "no-delay": (True, False),
             "off": (False, False)}
    if args.quick:
        modes = {"on": (True, True), "off": (False, False)}
    # variants of "on": without the vertical velocity (the 180 deg prior decides), with a log
    variants = {"on": {}, "on-no-vertical": {"vertical": False}, "on-log": {"log": True}}
    labels = [*variants, *(m for m in modes if m != "on")]
    duration = 4 * LEG_S
    print(f"GPS-velocity estimator benchmark: seeds {seeds}, speeds {speeds} kn, presets "
          f"{presets}, noise {noises} m/s, lever arm {LEVER} m, compass delay {DELAY_S} s")
    rows: dict[tuple[str, float, str], list[Row]] = {}
    delays: list[float] = []
    turn_err: dict[str, list[float]] = {}
    first = True
    for seed in seeds:
        for kn in speeds:
            case = make_case(seed, kn)
            sim = simulate(case, duration)
            for noise in noises:
                for mode, (lev, dly) in modes.items():
                    inp = inputs(sim, noise, lev, dly, seed)
                    if mode == "on":
                        delays.append(inp.delay_s)
                    if noise == noises[0] and kn > 0:
                        turning = np.abs(sim.rot) > 0.5
                        de = np.hypot(inp.u - sim.true_u, inp.v - sim.true_v)[turning]
                        turn_err.setdefault(mode, []).extend(de[np.isfinite(de)].tolist())
                    for preset in presets:
                        p = GpsVelocityParams.preset(preset, publish_period_s=60.0)
                        runs = variants if mode == "on" else {mode: {}}
                        for label, kw in runs.items():
                            est = run_estimator(inp, sim, p, seed=seed, **kw)
                            rows.setdefault((preset, noise, label), []).extend(
                                evaluate(sim, est, p, preset, noise, label))
                            if first and label == "on" and preset == presets[-1] and kn > 0:
                                example(sim, est)
                                first = False
    print(f"\ncompass delay found by gateway.sync (truth {DELAY_S} s): median "
          f"{np.median(delays):.3f} s (0 where not yet observable at 0 kn)")
    print("input (u, v) error at the reference point while turning (> 0.5 deg/s, 5 and 10 kn, "
          f"{noises[0] * 100:.0f} cm/s), rms: " + ", ".join(
              f"{m} {math.sqrt(float(np.mean(np.square(v)))):.3f} m/s"
              for m, v in turn_err.items()))
    print("""
columns: current |error| median, p90 (m/s), share <= 0.05 m/s, direction error median (deg),
share <= 10 deg (windows after the first course change) | wave systems whose encounter peaks are
>= 4 bins apart (steady windows): share found as their own component, share of peaks within one
bin of the nominal Tp's encounter frequency, and of the realised elevation peak (same lobe
centroid on the simulated elevation), and the share of those realised peaks within one bin of
the nominal Tp (the sea's own scatter in one window: the bound for "1bin") | |A - A_true|
median, p90 (m), share <= 0.10 m (T < 15 s), relative error median | relative direction error
median, modulo 180, share <= 30 deg, share flagged direction_ambiguous | |Hs - Hs_true| / Hs_true
median (realised, same band) | median sigma_amplitude_m (eqs. 10-13)""")
    print(f"{'':28s} {'cur':>5s} {'p90':>5s} {'ok':>4s} {'dir':>4s} {'ok':>4s} | "
          f"{'fnd':>4s} {'1bin':>4s} {'real':>4s} {'sea':>4s} | {'dA':>5s} {'p90':>5s} "
          f"{'10cm':>4s} "
          f"{'rel':>4s} | {'dir':>4s} {'axis':>4s} {'30d':>4s} {'180?':>4s} | {'Hs':>4s} | "
          f"{'sigA':>5s}")
    for preset in presets:
        for noise in noises:
            for label in labels:
                summarise(rows[(preset, noise, label)], f"{preset} {noise * 100:.0f} cm/s {label}")
    print("\nfirst leg, before any course change (current from turns not yet observable):")
    for preset in presets:
        for label in ("on", "on-log"):
            r0 = [r for r in rows[(preset, noises[0], label)]
                  if r.system in ("", "swell") and 300 < r.t_s <= LEG_S]
            err = [r.cur_err for r in r0]
            flagged = np.mean([not r.cur_observable for r in r0]) if r0 else math.nan
            print(f"  {preset} {label:7s}: current |error| median {_q(err, 0.5):.3f} m/s, p90 "
                  f"{_q(err, 0.9):.3f}; flagged current_unobservable {flagged:4.0%}")
    print(f"\ndone in {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
