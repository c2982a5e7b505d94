"""Each source's figures and their sigmas from its own uncertainty, and the GPS-velocity
ambiguities the motion-RAO estimate decides.

:func:`motion_figures` (the Welch sampling variance of the motion-RAO spectrum),
:func:`gps_figures` (Arai et al. eqs. 10-13 and the chi-square sampling sigma of the
GPS-velocity components, after :func:`resolve_gps`), :func:`fit_figures` (the GPS estimate's
directional fit, where it ran: used instead of the components).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gateway.angles import mod360, wrap180_scalar
from gateway.encounter import encounter_frequency, encounter_jacobian
from gateway.estimators.gps_velocity.results import GpsWaveEstimate, WaveComponent
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.estimators.sea_state.params import SeaStateParams
from gateway.estimators.sea_state.results import SourceFigures
from gateway.spectra import jonswap

#: sum_j rho_j^2 of the periodic Hann window's neighbouring-bin correlations (its DFT has the
#: three taps [-1/4, 1/2, -1/4], so rho_1 = -2/3, rho_2 = 1/6): 1 + 2 (4/9 + 1/36) = 35/18
_HANN_BIN_CORRELATION = 35.0 / 18.0


@functools.lru_cache(maxsize=64)
def _hann_lag_correlation(shift: float) -> float:
    """rho(s) = sum w_t w_{t+s} / sum w_t^2 of a periodic Hann window shifted by a fraction
    ``shift`` of its length (1024 points: the shape, not the length, sets it)."""
    n = 1024
    d = round(shift * n)
    if d >= n:
        return 0.0
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    return float(np.dot(w[: n - d], w[d:]) / np.dot(w, w))


def welch_dof(n_segments: float, overlap: float) -> float:
    """Equivalent degrees of freedom of a Welch spectrum of Hann segments.

    Parameters
    ----------
    n_segments : float
        Segments averaged, K (>= 1).
    overlap : float
        Their overlap, a fraction in [0, 1).

    Returns
    -------
    float
        ``nu = 2 K / (1 + 2 sum_{m=1}^{K-1} (1 - m / K) rho^2(m (1 - overlap)))``.

    Notes
    -----
    Welch (1967): the variance of the average of K overlapping segment periodograms is
    ``S^2 / K (1 + 2 sum (1 - m/K) rho^2(m D))`` with ``rho`` the window's correlation at the
    segment shift ``D`` (Percival & Walden 1993, eq. 292b; Bendat & Piersol 2010, ch. 11,
    ``epsilon_r^2 = 1 / n_d`` for independent segments); ``nu = 2 S^2 / var``.

    References
    ----------
    .. [1] P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
       IEEE Trans. Audio Electroacoust. 15(2), 1967.
    .. [2] J. S. Bendat, A. G. Piersol, *Random Data*, 4th ed., Wiley, 2010.

    Examples
    --------
    >>> round(welch_dof(1, 0.75), 3)
    2.0
    >>> round(welch_dof(50, 0.5) / 50, 2)  # Percival & Walden: 36 K / (19 K - 1) per K
    1.9
    """
    k = max(float(n_segments), 1.0)
    kk = max(math.floor(k), 1)
    hop = 1.0 - overlap
    s = 0.0
    for m in range(1, kk):
        r = _hann_lag_correlation(m * hop)
        if r == 0.0:
            break
        s += (1.0 - m / k) * r * r
    return 2.0 * k / (1.0 + 2.0 * s)


def _clamp(x: float, lo: float, hi: float = math.inf) -> float:
    return x if not math.isfinite(x) else min(max(x, lo), hi)


def motion_figures(e: WaveEstimate, params: SeaStateParams) -> SourceFigures:
    """The motion-RAO estimate's figures with sigmas from the Welch sampling variance.

    Parameters
    ----------
    e : WaveEstimate
    params : SeaStateParams

    Returns
    -------
    SourceFigures

    Notes
    -----
    Each Welch bin of the spectrum is chi-square with ``nu`` degrees of freedom
    (:func:`welch_dof` of ``n_windows`` segments), ``var S_k = 2 S_k^2 / nu``, the wave
    spectrum inheriting the relative variance of the response spectra it is a linear map of.
    Neighbouring Hann bins are correlated (``sum rho_j^2 = 35/18``), so

    ``var m0 = (2 / nu) (35/18) sum_k S_k^2 dw^2``, ``sigma_Hs = Hs sigma_m0 / (2 m0)``

    (``Hs = 4 sqrt(m0)``, Brodtkorb et al. eq. 14a; Bendat & Piersol ch. 8: the random error of
    a spectral moment, ``1 / (B_s T_r)`` with the statistical bandwidth ``B_s``), plus
    ``(unseen_sigma_rel x m0)^2`` for the share ``x`` of m0 that was extrapolated, not
    inverted (``extrapolated_fraction``: the tail where the RAOs are too small), and in
    quadrature ``motion_sigma_rel Hs`` for what the sampling leaves out (the RAOs, the model).
    The peak frequency is known to one bin, ``sigma_wp = dw`` (the resolution, as Arai et
    al.'s eq. 12 for the GPS), ``sigma_Tp = 2 pi sigma_wp / wp^2``. The direction comes from
    the phases of the cross-spectra; Bendat & Piersol's random error of a phase,
    ``sigma_phi = sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d))``, with the misfit (the fraction of
    the cross-spectral energy the model leaves unexplained) for ``1 - gamma^2``.
    """
    p = params
    w = np.asarray(e.omega_rad_s, dtype=np.float64)
    s = np.asarray(e.spectrum_m2_s, dtype=np.float64)
    k = max(float(e.n_windows), 1.0)
    nu = welch_dof(k, p.motion_overlap)
    dw = float(np.median(np.diff(w))) if w.size >= 2 else math.nan
    ok = np.isfinite(s)
    m0 = (e.hs_m / 4.0) ** 2 if math.isfinite(e.hs_m) else math.nan
    if w.size >= 2 and np.any(ok) and m0 > 0:
        var_m0 = 2.0 / nu * _HANN_BIN_CORRELATION * float(np.sum(s[ok] ** 2)) * dw * dw
        if math.isfinite(e.extrapolated_fraction):
            var_m0 += (p.unseen_sigma_rel * e.extrapolated_fraction * m0) ** 2
        sigma_hs = math.hypot(e.hs_m * math.sqrt(var_m0) / (2.0 * m0),
                              p.motion_sigma_rel * e.hs_m)
    else:
        sigma_hs = math.nan
    misfit = e.misfit if math.isfinite(e.misfit) else math.nan
    gamma2 = 1.0 - min(max(misfit, 0.0), 0.999)
    sigma_dir = math.degrees(math.sqrt((1.0 - gamma2) / (2.0 * k * gamma2)))
    return SourceFigures(
        source="motion_rao",
        hs_m=float(e.hs_m),
        sigma_hs_m=_clamp(sigma_hs, p.hs_sigma_floor_m),
        wp_rad_s=float(e.wp_rad_s),
        sigma_wp_rad_s=_clamp(dw, p.wp_sigma_floor_rad_s),
        dir_to_deg=float(e.dir_to_deg),
        sigma_dir_deg=_clamp(sigma_dir, p.dir_sigma_floor_deg, p.dir_sigma_max_deg),
        dir_ambiguous=bool(e.ambiguous),
        heading_deg=float(e.heading_deg),
        steady=bool(e.steady),
        window_start_ns=int(e.window_start_ns),
        window_end_ns=int(e.window_end_ns),
    )


@dataclass(frozen=True)
class GpsReading:
    """The GPS-velocity estimate's main component as read after :func:`resolve_gps`."""

    hs_m: float
    period_s: float
    amplitude_m: float
    rel_dir_deg: float
    dir_from_deg: float
    scale: float  # the reading's amplitude over the published one (its sigmas scale with it)
    direction_ambiguous: bool
    following_sea_ambiguous: bool
    resolved: tuple[str, ...]
    alternatives: tuple[dict[str, Any], ...]
    component: int  # the index of the component read (0: the largest)


def _motion_usable(m: SourceFigures | None) -> bool:
    return (m is not None and not m.dir_ambiguous
            and math.isfinite(m.dir_to_deg) and math.isfinite(m.wp_rad_s) and m.wp_rad_s > 0)


def resolve_gps(g: GpsWaveEstimate, motion: SourceFigures | None,
                params: SeaStateParams) -> GpsReading | None:
    """The GPS estimate's main component, its ambiguities decided by the motion-RAO estimate
    where that one is valid and unambiguous; None when the estimate has no component.

    Parameters
    ----------
    g : GpsWaveEstimate
    motion : SourceFigures or None
        The motion-RAO figures in force.
    params : SeaStateParams

    Returns
    -------
    GpsReading or None

    Notes
    -----
    The component read is the largest, or, with a usable motion-RAO estimate, the one whose
    frequency is nearest the motion-RAO's peak when that one is within ``disagree_sigmas``
    sqrt(2) of the motion-RAO's sigma and the largest is not: with a swell and a wind sea of
    similar energy the two estimators may call different systems the dominant one, and a fusion
    of one figure of each would describe neither. ``direction_ambiguous`` (the 180-degree
    ambiguity the vertical velocity did not decide): of the published reading and its ``"180"``
    alternatives, the one whose ``dir_from_deg`` is nearest the motion-RAO's, if within
    ``resolve_max_deg``. ``following_sea_ambiguous`` (several roots of Arai et al.'s eq. 6): of
    the reading and its ``"branch"`` alternatives, the one whose period is nearest (in ratio)
    the motion-RAO's Tp; after a flip to a bow-side direction (|beta| >= 90, one root of eq. 6)
    it is no longer ambiguous. Hs then counts the chosen amplitude instead of the published one
    (``m0 - A^2 / 2 + A'^2 / 2``). What the motion-RAO estimate cannot decide stays flagged,
    with the alternatives left.
    """
    if not g.components:
        return None
    usable = _motion_usable(motion)
    i_c = 0
    if usable and motion is not None and len(g.components) > 1:
        wm, tol = motion.wp_rad_s, params.disagree_sigmas * math.sqrt(2.0) * \
            motion.sigma_wp_rad_s

        def off(k: int) -> float:
            t = g.components[k].period_s
            return abs(2.0 * math.pi / t - wm) if t > 0 else math.inf

        j = min(range(len(g.components)), key=off)
        if off(0) > tol >= off(j):
            i_c = j
    c: WaveComponent = g.components[i_c]
    alts = list(c.alternatives)
    period, amp, rel, dfrom = c.period_s, c.amplitude_m, c.rel_dir_deg, c.dir_from_deg
    dir_amb, foll_amb = c.direction_ambiguous, c.following_sea_ambiguous
    resolved: list[str] = []
    m_from = mod360(motion.dir_to_deg + 180.0) if usable and motion is not None else math.nan
    if dir_amb and usable:
        opts = [(period, amp, rel, dfrom, None)] + [
            (a.period_s, a.amplitude_m, a.rel_dir_deg, a.dir_from_deg, a) for a in alts
            if a.kind == "180"]
        best = min(opts, key=lambda o: abs(wrap180_scalar(o[3] - m_from)))
        if abs(wrap180_scalar(best[3] - m_from)) <= params.resolve_max_deg:
            period, amp, rel, dfrom, chosen = best
            dir_amb = False
            resolved.append("direction_ambiguous")
            alts = [a for a in alts if a.kind != "180"]
            if chosen is not None:
                # the branch alternatives belong to the direction not taken
                alts = [a for a in alts if a.kind != "branch"]
                foll_amb = foll_amb and abs(rel) < 90.0
    if foll_amb and usable and motion is not None and not dir_amb:
        tp_m = 2.0 * math.pi / motion.wp_rad_s
        opts2 = [(period, amp, rel, dfrom)] + [
            (a.period_s, a.amplitude_m, a.rel_dir_deg, a.dir_from_deg) for a in alts
            if a.kind == "branch" and a.period_s > 0]
        if len(opts2) > 1 and period > 0:
            period, amp, rel, dfrom = min(opts2, key=lambda o: abs(math.log(o[0] / tp_m)))
            foll_amb = False
            resolved.append("following_sea_ambiguous")
            alts = [a for a in alts if a.kind != "branch"]
    m0 = (g.hs_m / 4.0) ** 2 if math.isfinite(g.hs_m) else math.nan
    m0 += (amp * amp - c.amplitude_m * c.amplitude_m) / 2.0
    return GpsReading(
        hs_m=4.0 * math.sqrt(max(m0, 0.0)) if math.isfinite(m0) else math.nan,
        period_s=float(period), amplitude_m=float(amp), rel_dir_deg=float(rel),
        dir_from_deg=float(dfrom),
        scale=amp / c.amplitude_m if c.amplitude_m > 0 else 1.0,
        direction_ambiguous=dir_amb, following_sea_ambiguous=foll_amb,
        resolved=tuple(resolved),
        alternatives=tuple(a.to_message() for a in (alts if (dir_amb or foll_amb) else [])),
        component=i_c)


def gps_figures(g: GpsWaveEstimate, reading: GpsReading | None,
                params: SeaStateParams) -> SourceFigures:
    """The GPS-velocity estimate's figures with sigmas from Arai et al. eqs. 10-13 and the
    components' sampling sigma.

    Parameters
    ----------
    g : GpsWaveEstimate
    reading : GpsReading or None
        :func:`resolve_gps` of ``g`` (None: no component; Hs alone).
    params : SeaStateParams

    Returns
    -------
    SourceFigures

    Notes
    -----
    Each component's amplitude has the measurement sigma of eqs. 10-13 (``sigma_amplitude_m``)
    and the sampling sigma of a random sea (``sigma_sampling_m``, chi-square with ``nu`` degrees
    of freedom: ``A / sqrt(2 nu)``), independent: ``sigma_A^2 = sigma_meas^2 + sigma_samp^2``.
    ``m0 = sum A^2 / 2`` (the estimator's Hs), so ``var m0 = sum (A sigma_A)^2`` over the
    components and ``sigma_Hs = Hs sigma_m0 / (2 m0)``. The hull's lags of eq. 7 are known to
    ``lag_sigma_rel``: with ``A = U / (F w)`` (eq. 9) and ``F = (1 + x^2)^(-1/2)``,
    ``x = T w / 2 pi`` (w where the estimate evaluated the lag), ``dA / A = x^2 / (1 + x^2)
    dT / T``, one error for every component (T_lon along, T_lat across the direction of each:
    ``k^2 = cos^2 beta k_lon^2 + sin^2 beta k_lat^2``), so ``sigma_m0`` adds
    ``lag_sigma_rel sum A^2 k`` in quadrature, and ``sigma_Hs`` adds ``gps_sigma_rel Hs`` (eq. 9's
    one wave per bin). The peak frequency's sigma is eq. 12,
    ``sigma_w = 2 pi delta f`` (the encounter bin), carried to the wave frequency through
    ``|d w_e / d w| = |1 - 2 w U cos beta / g|`` (eq. 6; at least 0.1, as the estimator). The
    direction is the principal axis of the wave-velocity covariance; the sampling variance of
    a principal-axis angle (Anderson 1963) is ``l1 l2 / (n (l1 - l2)^2)`` for ``n`` complex
    samples ``n = nu / 2``; with the polarisation ``P = (l1 - l2) / (l1 + l2)``,
    ``sigma_dir = sqrt((1 - P^2) / (2 P^2 nu))``. ``var m0`` adds ``(unseen_sigma_rel u m0)^2``
    for the share ``u`` of a JONSWAP sea of the reading's period and direction that eq. 6 carries
    outside the band (below it the splitter took it). An ambiguity the motion-RAO estimate left open
    (the reading's alternatives: another root of eq. 6, the other direction) adds ``d / sqrt 2``
    in quadrature to sigma_Hs and sigma_wp, ``d`` the largest difference to an alternative's.

    References
    ----------
    .. [1] Y. Arai, E. Pedersen, N. Kouguchi, K. Yamada, "Onboard Wave Sensing with Velocity
       Information of GPS".
    .. [2] T. W. Anderson, "Asymptotic theory for principal component analysis", Ann. Math.
       Statist. 34(1), 1963.
    """
    p = params
    var_m0 = 0.0
    for c in g.components:
        s2 = _finite0(c.sigma_amplitude_m) ** 2 + _finite0(c.sigma_sampling_m) ** 2
        var_m0 += c.amplitude_m * c.amplitude_m * s2
    if reading is not None and g.components:
        c0 = g.components[reading.component]
        s2 = _finite0(c0.sigma_amplitude_m) ** 2 + _finite0(c0.sigma_sampling_m) ** 2
        var_m0 += (reading.amplitude_m ** 2 * reading.scale ** 2 - c0.amplitude_m ** 2) * s2
    lag = _lag_m0_sigma(g, p.lag_sigma_rel)
    var_m0 += lag * lag
    hs = reading.hs_m if reading is not None else float(g.hs_m)
    m0 = (hs / 4.0) ** 2
    if reading is not None and reading.period_s > 0 and m0 > 0:
        unseen = _unseen_share(g, reading.period_s, reading.rel_dir_deg)
        var_m0 += (p.unseen_sigma_rel * unseen * m0) ** 2
    sigma_hs = math.hypot(hs * math.sqrt(max(var_m0, 0.0)) / (2.0 * m0), p.gps_sigma_rel * hs) \
        if g.components and m0 > 0 else math.nan
    wp = sigma_wp = dir_to = sigma_dir = math.nan
    dir_amb = False
    if reading is not None and reading.period_s > 0:
        c0 = g.components[reading.component]
        wp = 2.0 * math.pi / reading.period_s
        f = np.asarray(g.frequency_hz, dtype=np.float64)
        df = float(np.median(np.diff(f))) if f.size >= 2 else math.nan
        if not math.isfinite(df) and c0.n_bins > 1:
            df = (c0.f_hi_hz - c0.f_lo_hz) / (c0.n_bins - 1)
        u = g.speed_through_water_m_s if math.isfinite(g.speed_through_water_m_s) else 0.0
        jac = float(encounter_jacobian(wp, u, reading.rel_dir_deg))
        sigma_wp = 2.0 * math.pi * df / max(jac, 0.1)  # eq. 12, to the wave frequency
        dir_to = mod360(reading.dir_from_deg + 180.0)
        nu = (c0.amplitude_m / c0.sigma_sampling_m) ** 2 / 2.0 \
            if c0.sigma_sampling_m > 0 else math.nan
        pol = min(max(c0.polarisation, 1e-6), 1.0) if math.isfinite(c0.polarisation) \
            else math.nan
        sigma_dir = math.degrees(math.sqrt((1.0 - pol * pol) / (2.0 * pol * pol * nu))) \
            if math.isfinite(nu) and nu > 0 and math.isfinite(pol) else p.dir_sigma_max_deg
        dir_amb = reading.direction_ambiguous
    if reading is not None and reading.alternatives and m0 > 0:
        d_hs, d_wp = _open_ambiguity(reading, m0, hs, wp)
        sigma_hs = math.hypot(sigma_hs, d_hs / math.sqrt(2.0))
        sigma_wp = math.hypot(sigma_wp, d_wp / math.sqrt(2.0))
    return SourceFigures(
        source="gps_velocity",
        hs_m=hs,
        sigma_hs_m=_clamp(sigma_hs, p.hs_sigma_floor_m),
        wp_rad_s=wp,
        sigma_wp_rad_s=_clamp(sigma_wp, p.wp_sigma_floor_rad_s),
        dir_to_deg=dir_to,
        sigma_dir_deg=_clamp(sigma_dir, p.dir_sigma_floor_deg, p.dir_sigma_max_deg),
        dir_ambiguous=dir_amb,
        heading_deg=float(g.heading_deg),
        steady=bool(g.steady),
        window_start_ns=int(g.window_start_ns),
        window_end_ns=int(g.window_end_ns),
    )


def _unseen_share(g: GpsWaveEstimate, period_s: float, rel_dir_deg: float) -> float:
    """The share of m0 eq. 9 cannot have counted: of a JONSWAP sea (gamma 3.3) of the reading's
    peak period, travelling in its direction, the energy eq. 6 carries outside the estimate's
    band of encounter frequencies (below it the splitter gave it to the current)."""
    f = np.asarray(g.frequency_hz, dtype=np.float64)
    u = g.speed_through_water_m_s if math.isfinite(g.speed_through_water_m_s) else 0.0
    if f.size < 2 or not (period_s > 0 and math.isfinite(rel_dir_deg)):
        return 0.0
    half = 0.5 * float(np.median(np.diff(f)))
    lo, hi = 2.0 * math.pi * (float(f[0]) - half), 2.0 * math.pi * (float(f[-1]) + half)
    wp = 2.0 * math.pi / period_s
    w = np.linspace(0.3 * wp, 6.0 * wp, 600)
    s = jonswap(w, 1.0, period_s)
    w_e = np.abs(encounter_frequency(w, u, rel_dir_deg))  # eq. 6
    total = float(np.sum(s))
    return float(np.sum(s[(w_e < lo) | (w_e > hi)])) / total if total > 0 else 0.0


def _open_ambiguity(reading: GpsReading, m0: float, hs: float, wp: float
                    ) -> tuple[float, float]:
    """The largest differences in Hs and in wp between the reading and each alternative it was
    left with (an ambiguity the motion-RAO estimate did not decide): reporting one of two
    readings has the RMS error ``d / sqrt 2``, the rule of the fit's alternatives."""
    d_hs = d_wp = 0.0
    for a in reading.alternatives:
        amp, t = a.get("amplitude_m"), a.get("period_s")
        if isinstance(amp, float) and math.isfinite(amp):
            m0_a = m0 + (amp * amp - reading.amplitude_m * reading.amplitude_m) / 2.0
            d_hs = max(d_hs, abs(4.0 * math.sqrt(max(m0_a, 0.0)) - hs))
        if isinstance(t, float) and t > 0 and math.isfinite(wp):
            d_wp = max(d_wp, abs(2.0 * math.pi / t - wp))
    return d_hs, d_wp


def fit_figures(g: GpsWaveEstimate, motion: SourceFigures | None,
                params: SeaStateParams) -> tuple[SourceFigures, tuple[str, ...],
                                                  tuple[dict[str, Any], ...]] | None:
    """The GPS-velocity estimate's figures from its directional fit (``g.fit``), with the
    direction the motion-RAO estimate decides where the fit leaves it ambiguous.

    Parameters
    ----------
    g : GpsWaveEstimate
    motion : SourceFigures or None
        The motion-RAO figures in force.
    params : SeaStateParams

    Returns
    -------
    (SourceFigures, resolved, alternatives) or None
        None without an accepted fit (:func:`resolve_gps` and :func:`gps_figures` then read
        eq. 9's components). ``resolved`` is ``("direction_ambiguous",)`` where the motion-RAO
        direction chose; ``alternatives`` holds the opposite direction while it stays ambiguous.

    Notes
    -----
    ``sigma_Hs`` is the fit's own (the likelihood's curvature) with the lags' part of
    :func:`gps_figures` (the fit reads the same waves through the same eq. 7) and
    ``gps_sigma_rel Hs`` in quadrature; ``sigma_wp = wp sigma_Tp / Tp``; the direction's sigma is
    the fit's. An ambiguous direction (the fit's ``direction_ambiguous``: its mirror image fits
    alike and no decided eq. 9 reading is near its period) takes the one of the two nearest the
    motion-RAO's when that estimate is valid, unambiguous and within ``resolve_max_deg``.
    """
    f = g.fit
    if f is None or not f.accepted or not (math.isfinite(f.hs_m) and f.tp_s > 0):
        return None
    p = params
    lag = _lag_m0_sigma(g, p.lag_sigma_rel)
    m0 = (f.hs_m / 4.0) ** 2
    sigma_lag = f.hs_m * lag / (2.0 * m0) if m0 > 0 else 0.0
    sigma_hs = math.sqrt(_finite0(f.sigma_hs_m) ** 2 + sigma_lag**2
                         + (p.gps_sigma_rel * f.hs_m) ** 2)
    dir_to, amb = f.dir_to_deg, f.direction_ambiguous
    resolved: tuple[str, ...] = ()
    if amb and _motion_usable(motion) and motion is not None:
        opts = (dir_to, mod360(dir_to + 180.0))
        best = min(opts, key=lambda d: abs(wrap180_scalar(d - motion.dir_to_deg)))
        if abs(wrap180_scalar(best - motion.dir_to_deg)) <= p.resolve_max_deg:
            dir_to, amb, resolved = best, False, ("direction_ambiguous",)
    alts: tuple[dict[str, Any], ...] = ()
    if amb:
        rel = wrap180_scalar(f.rel_dir_deg + 180.0)
        # amplitude: of the sine of the fit's variance, A^2 / 2 = m0 (the components' units)
        alts = ({"kind": "180", "branch": "", "period_s": f.tp_s,
                 "amplitude_m": f.hs_m / (2.0 * math.sqrt(2.0)), "rel_dir_deg": rel,
                 "dir_from_deg": mod360(dir_to)},)
    wp = 2.0 * math.pi / f.tp_s
    sigma_wp = wp * f.sigma_tp_s / f.tp_s if math.isfinite(f.sigma_tp_s) else math.nan
    figs = SourceFigures(
        source="gps_velocity",
        hs_m=f.hs_m,
        sigma_hs_m=_clamp(sigma_hs, p.hs_sigma_floor_m),
        wp_rad_s=wp,
        sigma_wp_rad_s=_clamp(sigma_wp, p.wp_sigma_floor_rad_s),
        dir_to_deg=dir_to,
        sigma_dir_deg=_clamp(f.sigma_dir_deg, p.dir_sigma_floor_deg, p.dir_sigma_max_deg),
        dir_ambiguous=amb,
        heading_deg=float(g.heading_deg),
        steady=bool(g.steady),
        window_start_ns=int(g.window_start_ns),
        window_end_ns=int(g.window_end_ns),
    )
    return figs, resolved, alts


def _lag_m0_sigma(g: GpsWaveEstimate, sigma_rel: float) -> float:
    """The part of m0's sigma from the eq. 7 lags' relative uncertainty ``sigma_rel`` (0 when
    the estimate does not say which lags it used)."""
    t_lon, t_lat = getattr(g, "t_lon_s", math.nan), getattr(g, "t_lat_s", math.nan)
    if not (math.isfinite(t_lon) and math.isfinite(t_lat)) or sigma_rel == 0.0:
        return 0.0
    encounter = getattr(g, "lag_frequency", "") == "encounter"
    total = 0.0
    for c in g.components:
        t = c.encounter_period_s if encounter else c.period_s
        if not (math.isfinite(t) and t > 0):
            continue
        w = 2.0 * math.pi / t

        def k(t_const: float, w: float = w) -> float:
            x2 = (t_const * w / (2.0 * math.pi)) ** 2
            return x2 / (1.0 + x2)

        b = math.radians(c.rel_dir_deg) if math.isfinite(c.rel_dir_deg) else 0.0
        kk = math.sqrt((math.cos(b) * k(t_lon)) ** 2 + (math.sin(b) * k(t_lat)) ** 2)
        total += c.amplitude_m * c.amplitude_m * kk
    return sigma_rel * total


def _finite0(x: float) -> float:
    return x if math.isfinite(x) else 0.0
