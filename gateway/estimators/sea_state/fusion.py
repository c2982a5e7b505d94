"""One sea state from the motion-RAO and GPS-velocity estimates: :func:`fuse_sea_state` (batch)
and :class:`SeaStateFuser` (sans-I/O, the newest estimate of each source with a maximum age).

Each figure (Hs, wp, the direction) is the inverse-variance mean of the sources that have it,
with the weights published; the direction is fused on the circle.
"""

from __future__ import annotations

import math

import numpy as np

from gateway.angles import mod360, wrap180_scalar
from gateway.estimators.gps_velocity.results import GpsWaveEstimate
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.estimators.sea_state.params import SeaStateParams
from gateway.estimators.sea_state.results import SOURCES, SeaState, SourceFigures
from gateway.estimators.sea_state.sources import (
    fit_figures,
    gps_figures,
    motion_figures,
    resolve_gps,
)
from gateway.spectra import jonswap

__all__ = ["SeaStateFuser", "fuse_sea_state", "inverse_variance"]


def inverse_variance(values: list[float], sigmas: list[float]) -> tuple[float, float,
                                                                         list[float]]:
    """Inverse-variance mean of estimates of one quantity.

    Parameters
    ----------
    values, sigmas : list of float
        The estimates and their standard deviations. An estimate whose value is not finite
        gets weight 0; one whose sigma is not finite (or not > 0) too, unless no estimate has a
        sigma, when the finite ones share the weight equally and the sigma is NaN.

    Returns
    -------
    mean, sigma : float
        ``sum w_i x_i`` and ``(sum 1 / sigma_i^2)^(-1/2)``.
    weights : list of float
        ``w_i = sigma_i^-2 / sum sigma_j^-2``, summing to 1 (all 0 when nothing is finite).

    Examples
    --------
    >>> m, s, w = inverse_variance([1.0, 2.0], [0.1, 0.2])
    >>> round(m, 6), round(s, 6), [round(x, 3) for x in w]
    (1.2, 0.089443, [0.8, 0.2])
    """
    ok = [math.isfinite(x) for x in values]
    inv = [1.0 / (s * s) if o and math.isfinite(s) and s > 0 else 0.0
           for o, s in zip(ok, sigmas, strict=True)]
    total = sum(inv)
    if total > 0:
        w = [i / total for i in inv]
        return (sum(wi * x for wi, x in zip(w, values, strict=True) if wi > 0),
                1.0 / math.sqrt(total), w)
    n = sum(ok)
    if n == 0:
        return math.nan, math.nan, [0.0] * len(values)
    w = [1.0 / n if o else 0.0 for o in ok]
    return sum(wi * x for wi, x in zip(w, values, strict=True) if wi > 0), math.nan, w


def _circular(dirs_deg: list[float], sigmas: list[float]) -> tuple[float, float, list[float]]:
    """The inverse-variance mean direction: the direction of ``sum w_i (cos, sin)``."""
    _, sigma, w = inverse_variance(dirs_deg, sigmas)
    c = sum(wi * math.cos(math.radians(d)) for wi, d in zip(w, dirs_deg, strict=True) if wi > 0)
    s = sum(wi * math.sin(math.radians(d)) for wi, d in zip(w, dirs_deg, strict=True) if wi > 0)
    if c == 0.0 and s == 0.0:
        return math.nan, math.nan, w
    return mod360(math.degrees(math.atan2(s, c))), sigma, w


def _disagree(a: float, sa: float, b: float, sb: float, k: float, circular: bool) -> bool:
    d = abs(wrap180_scalar(a - b)) if circular else abs(a - b)
    s = math.hypot(sa, sb)
    return math.isfinite(d) and math.isfinite(s) and d > k * s


def _second(figs: list[SourceFigures], ambiguous: list[bool], values: list[float],
            previous: float, circular: bool = False) -> int:
    """Of two sources that disagree, the one left out: the ambiguous one when the other is
    not; else the one further from the previous sea state's value (``previous``: a stationary
    sea changes less than one estimate strays), when there is one; else the GPS-velocity
    estimate (the motion-RAO estimate is the reference its ambiguities are decided by)."""
    if ambiguous[0] != ambiguous[1]:
        return 0 if ambiguous[0] else 1
    if math.isfinite(previous):
        d = [abs(wrap180_scalar(v - previous)) if circular else abs(v - previous)
             for v in values]
        if all(math.isfinite(x) for x in d) and d[0] != d[1]:
            return 0 if d[0] > d[1] else 1
    return next(i for i, f in enumerate(figs) if f.source == "gps_velocity")


def fuse_sea_state(motion: WaveEstimate | None, gps: GpsWaveEstimate | None,
                   params: SeaStateParams | None = None,
                   previous: SeaState | None = None) -> SeaState | None:
    """One sea state from a motion-RAO and a GPS-velocity estimate (either may be None).

    Parameters
    ----------
    motion : WaveEstimate or None
    gps : GpsWaveEstimate or None
    params : SeaStateParams, optional
    previous : SeaState, optional
        The sea state before (:class:`SeaStateFuser` gives its last one, not older than
        ``previous_max_age_s``): of two sources that disagree, neither ambiguous, the one
        nearer it is kept.

    Returns
    -------
    SeaState or None
        None when neither gives a finite Hs.

    Notes
    -----
    Per figure x (Hs, wp, the true direction), with the sources' sigmas of
    :mod:`~gateway.estimators.sea_state.sources`: ``w_i = sigma_i^-2 / sum sigma_j^-2``, ``x =
    sum w_i x_i``, ``sigma = (sum sigma_i^-2)^(-1/2)``; the direction is the direction of ``sum
    w_i (cos theta_i, sin theta_i)`` (the same weights, on the circle, and the same sigma for
    directions within a few sigmas of each other). ``Tp = 2 pi / wp``, ``sigma_Tp = 2 pi
    sigma_wp / wp^2``. Two values of a figure further apart than ``disagree_sigmas`` combined
    sigmas are two wave systems, or one estimate astray that its sigma does not cover: one is
    taken alone (weight 1), flagged ``hs_disagree``/``wp_disagree``/``dir_disagree``: the
    unambiguous one when the other is ambiguous, else the one nearer ``previous`` (a
    stationary sea), else the motion-RAO estimate (the reference the GPS ambiguities are
    decided by). A source whose direction stays ambiguous is left out
    of the direction when the other's is not. The GPS estimate counts with its directional fit
    where it has one (:func:`~gateway.estimators.sea_state.sources.fit_figures`), else with eq.
    9's components; its ambiguities are first decided by the motion-RAO estimate
    (:func:`~gateway.estimators.sea_state.sources.resolve_gps`). The
    spectrum is the motion-RAO's scaled by ``(Hs / Hs_motion)^2`` (its shape; its grid), or with
    the GPS alone a JONSWAP spectrum of its Hs and Tp.

    Examples
    --------
    >>> fuse_sea_state(None, None) is None
    True
    """
    p = params or SeaStateParams()
    figs: dict[str, SourceFigures] = {}
    flags: list[str] = []
    resolved: tuple[str, ...] = ()
    alternatives: tuple[dict[str, object], ...] = ()
    component = -1
    if motion is not None and math.isfinite(motion.hs_m):
        figs["motion_rao"] = motion_figures(motion, p)
        if motion.ambiguous:
            flags.append("motion_rao_ambiguous")
    fitted = fit_figures(gps, figs.get("motion_rao"), p) if gps is not None else None
    if fitted is not None:
        figs["gps_velocity"], resolved, alternatives = fitted
        if figs["gps_velocity"].dir_ambiguous:
            flags.append("direction_ambiguous")
    elif gps is not None and math.isfinite(gps.hs_m):
        reading = resolve_gps(gps, figs.get("motion_rao"), p)
        figs["gps_velocity"] = gps_figures(gps, reading, p)
        if reading is not None:
            resolved, alternatives = reading.resolved, reading.alternatives
            component = reading.component
            flags += [f for f, on in (("direction_ambiguous", reading.direction_ambiguous),
                                      ("following_sea_ambiguous",
                                       reading.following_sea_ambiguous)) if on]
    if not figs:
        return None
    names = [s for s in SOURCES if s in figs]
    fs = [figs[s] for s in names]
    amb = [f.dir_ambiguous or (f.source == "gps_velocity" and "following_sea_ambiguous" in flags)
           or (f.source == "motion_rao" and "motion_rao_ambiguous" in flags) for f in fs]
    def one_of_two(values: list[float], sigmas: list[float], flag: str, before: float,
                   circular: bool = False) -> list[float]:
        """``values`` with the one left out (NaN) when two disagree, and ``flag`` raised."""
        if len(fs) == 2 and _disagree(values[0], sigmas[0], values[1], sigmas[1],
                                      p.disagree_sigmas, circular):
            flags.append(flag)
            values = list(values)
            values[_second(fs, amb, values, before, circular)] = math.nan
        return values

    nan = math.nan
    s_hss = [f.sigma_hs_m for f in fs]
    # a sigma too small for what one estimate got wrong: not a blend weighted by it
    hss = one_of_two([f.hs_m for f in fs], s_hss, "hs_disagree",
                     previous.hs_m if previous else nan)
    hs, s_hs, w_hs = inverse_variance(hss, s_hss)
    # two different peaks (wave systems, or one misread): one of them, not a period between
    s_wps = [f.sigma_wp_rad_s for f in fs]
    wps = one_of_two([f.wp_rad_s for f in fs], s_wps, "wp_disagree",
                     previous.wp_rad_s if previous else nan)
    wp, s_wp, w_wp = inverse_variance(wps, s_wps)
    clear = [not f.dir_ambiguous for f in fs]
    use = clear if any(clear) else [True] * len(fs)
    dirs = [f.dir_to_deg if u else math.nan for f, u in zip(fs, use, strict=True)]
    if not any(clear) and len(fs) > 1:
        # every direction ambiguous: the one with the smaller sigma, flagged (never a blend of
        # two readings that may be opposite)
        best = min(range(len(fs)), key=lambda i: fs[i].sigma_dir_deg
                   if math.isfinite(fs[i].dir_to_deg) else math.inf)
        dirs = [d if i == best else math.nan for i, d in enumerate(dirs)]
    s_dirs = [f.sigma_dir_deg for f in fs]
    # as wp: no direction between two
    dirs = one_of_two(dirs, s_dirs, "dir_disagree", previous.dir_to_deg if previous else nan,
                      circular=True)
    dir_to, s_dir, w_dir = _circular(dirs, s_dirs)
    weights = {"hs": dict(zip(names, w_hs, strict=True)),
               "wp": dict(zip(names, w_wp, strict=True)),
               "dir": dict(zip(names, w_dir, strict=True))}
    contributing = [n for i, n in enumerate(names)
                    if w_hs[i] > 0 or w_wp[i] > 0 or w_dir[i] > 0]
    newest = max((figs[n] for n in contributing), key=lambda f: f.window_end_ns)
    heading = newest.heading_deg
    if not math.isfinite(heading):
        heading = next((figs[n].heading_deg for n in contributing
                        if math.isfinite(figs[n].heading_deg)), math.nan)
    tp = 2.0 * math.pi / wp if wp > 0 else math.nan
    s_tp = 2.0 * math.pi * s_wp / (wp * wp) if wp > 0 else math.nan
    if motion is not None and "motion_rao" in contributing and motion.hs_m > 0:
        omega = np.asarray(motion.omega_rad_s, dtype=np.float64)
        spec = np.asarray(motion.spectrum_m2_s, dtype=np.float64) * (hs / motion.hs_m) ** 2
        spec_src = "motion_rao"
    elif math.isfinite(hs) and hs >= 0 and tp > 0:
        omega = np.linspace(p.omega_min_rad_s, p.omega_max_rad_s, p.n_omega)
        spec = jonswap(omega, hs, tp, p.gamma)
        spec_src = "jonswap"
    else:
        omega = spec = np.zeros(0)
        spec_src = ""
    rel = wrap180_scalar(dir_to - heading) if math.isfinite(dir_to) and math.isfinite(
        heading) else math.nan
    return SeaState(
        hs_m=hs, sigma_hs_m=s_hs, tp_s=tp, sigma_tp_s=s_tp, wp_rad_s=wp, sigma_wp_rad_s=s_wp,
        rel_dir_deg=rel, dir_to_deg=dir_to,
        dir_from_deg=mod360(dir_to + 180.0) if math.isfinite(dir_to) else math.nan,
        sigma_dir_deg=s_dir, heading_deg=heading, omega_rad_s=omega, spectrum_m2_s=spec,
        spectrum_source=spec_src, sources=tuple(contributing), weights=weights,
        inputs={n: figs[n] for n in names},
        steady=all(figs[n].steady for n in contributing), flags=tuple(flags),
        resolved=resolved, alternatives=alternatives, gps_component=component,
        window_start_ns=min(figs[n].window_start_ns for n in contributing),
        window_end_ns=max(figs[n].window_end_ns for n in contributing))


class SeaStateFuser:
    """The sea state from the newest estimate of each source, sans I/O.

    Parameters
    ----------
    params : SeaStateParams, optional

    Notes
    -----
    :meth:`update` keeps the newest estimate of each source given so far and fuses those not
    older than ``max_age_s`` against the newest of them (``window_end_ns``), so a source that
    stopped publishing (the motion-RAO estimator's gate closed, a GPS outage) drops out and the
    other is used alone, with weight 1. The caller gives the estimates in the order of their
    ``window_end_ns`` (both at once when they end together) for a result that depends only on
    the estimates; :class:`~gateway.processing.SyncProcessor` does.

    Examples
    --------
    >>> SeaStateFuser().update() is None
    True
    """

    def __init__(self, params: SeaStateParams | None = None) -> None:
        self.params = params or SeaStateParams()
        self.reset()

    def reset(self) -> None:
        """Forget both sources' estimates and the last sea state."""
        self.motion: WaveEstimate | None = None
        self.gps: GpsWaveEstimate | None = None
        self.last: SeaState | None = None

    def update(self, *, motion: WaveEstimate | None = None,
               gps: GpsWaveEstimate | None = None) -> SeaState | None:
        """Take the newest estimate of either source (or both); return the sea state now.

        Parameters
        ----------
        motion : WaveEstimate, optional
        gps : GpsWaveEstimate, optional

        Returns
        -------
        SeaState or None
            None when nothing was given or nothing fresh enough gives a finite Hs.
        """
        if motion is None and gps is None:
            return None
        if motion is not None:
            self.motion = motion
        if gps is not None:
            self.gps = gps
        t = max(e.window_end_ns for e in (self.motion, self.gps) if e is not None)
        max_age = round(self.params.max_age_s * 1e9)
        m = self.motion if self.motion is not None and \
            t - self.motion.window_end_ns <= max_age else None
        g = self.gps if self.gps is not None and t - self.gps.window_end_ns <= max_age else None
        prev = self.last if self.last is not None and \
            t - self.last.window_end_ns <= round(self.params.previous_max_age_s * 1e9) else None
        out = fuse_sea_state(m, g, self.params, prev)
        if out is not None:
            self.last = out
        return out
