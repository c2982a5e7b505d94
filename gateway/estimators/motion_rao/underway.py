"""Sea state from heave, roll and pitch under way (issue 18): the encounter-domain cross-spectra
mapped onto an absolute-domain directional spectrum.

:func:`estimate_underway` is the batch function (one window of averaged cross-spectra, the RAO
table at the speed through the water); :class:`UnderwayParams` its settings,
:class:`UnderwayEstimate` and :class:`Alternative` what it returns; :class:`EncounterModel`
(:mod:`.underway_model`) the linear map from the absolute-domain spectrum to the
encounter-domain cross-spectra, with the normal equations of each candidate kept, so that an
update takes a few ms. The theory (the formulation chosen, its equations, the coarse-to-fine
search) is in the docstring of :func:`estimate_underway`; the online windows are in
:mod:`.underway_window`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.angles import mod360, wrap180_scalar
from gateway.constants import G_M_S2
from gateway.estimators.motion_rao.underway_model import (
    EncounterModel,
    UnderwayParams,
    spreading_weights,
)
from gateway.rao import RaoTable

__all__ = ["Alternative", "EncounterModel", "UnderwayEstimate", "UnderwayParams",
           "estimate_underway", "spreading_weights"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Alternative:
    """Another answer that explains the cross-spectra about as well as the published one.

    ``kind``: ``'direction'`` (the best fit at least ``alt_dir_deg`` away from the published
    direction), ``'low-branch'`` / ``'high-branch'`` (following seas: all energy below / above
    the frequency ``g / (2 U cos beta)`` where two wave frequencies meet one encounter
    frequency).
    """

    kind: str
    rel_dir_deg: float
    hs_m: float
    tp_s: float
    wp_rad_s: float
    misfit: float


@dataclass(frozen=True, eq=False)
class UnderwayEstimate:
    """One sea-state estimate under way, in the absolute (wave) frequency domain.

    Attributes
    ----------
    hs_m, tp_s, wp_rad_s : float
        4 sqrt(m0) of the spectrum (linear between nodes), peak period and frequency.
    rel_dir_deg : float
        Mean propagation direction relative to the heading, (-180, 180], 180 head sea.
    dir_to_deg, dir_from_deg : float
        ``rel_dir_deg + heading_deg`` in [0, 360), and that + 180.
    omega_rad_s, spectrum_m2_s : ndarray
        The point spectrum S(w), m^2 s / rad, on the RAO table's nodes inside the band.
    speed_m_s, heading_deg : float
        The speed through the water and heading the estimate was made for.
    spreading_s : float
        The fitted cos-2s exponent (``inf``: long-crested).
    following : bool
        The fitted direction has the ship moving with the waves (``|rel_dir_deg| < 90`` and
        speed > 0): the encounter frequency is not one-to-one there (reported separately).
    misfit : float
        Fraction of the weighted cross-spectral energy the fit leaves unexplained.
    confidence : float
        1 - misfit / (best misfit at least ``alt_dir_deg`` away), in [0, 1].
    ambiguous : bool
        ``alternatives`` is not empty: the data do not decide between the answers.
    alternatives : tuple of Alternative
    extrapolated_fraction : float
        The share of m0 in the tail above the last observed node and beyond the grid.
    """

    hs_m: float
    tp_s: float
    wp_rad_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    omega_rad_s: FloatArray
    spectrum_m2_s: FloatArray
    speed_m_s: float
    heading_deg: float
    spreading_s: float
    following: bool
    misfit: float
    confidence: float
    ambiguous: bool
    alternatives: tuple[Alternative, ...]
    extrapolated_fraction: float = math.nan

    def to_message(self) -> dict[str, Any]:
        """The fields of ``/waves/motion_rao`` this estimate has (the online estimator adds the
        window times and ``steady``), plus ``speed_m_s``, ``ambiguous`` and ``alternatives``;
        non-finite numbers become null."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "hs_m": num(self.hs_m), "tp_s": num(self.tp_s), "wp_rad_s": num(self.wp_rad_s),
            "rel_dir_deg": num(self.rel_dir_deg), "dir_to_deg": num(self.dir_to_deg),
            "dir_from_deg": num(self.dir_from_deg),
            "omega_rad_s": [float(w) for w in self.omega_rad_s],
            "spectrum_m2_s": [num(float(v)) for v in self.spectrum_m2_s],
            "heading_deg": num(self.heading_deg), "method": "underway",
            "misfit": num(self.misfit), "confidence": num(self.confidence),
            "speed_m_s": num(self.speed_m_s), "following": self.following,
            "ambiguous": self.ambiguous,
            "alternatives": [
                {"kind": a.kind, "rel_dir_deg": num(a.rel_dir_deg), "hs_m": num(a.hs_m),
                 "tp_s": num(a.tp_s), "wp_rad_s": num(a.wp_rad_s), "misfit": num(a.misfit)}
                for a in self.alternatives],
        }


@dataclass(frozen=True)
class _Fit:
    k: int
    s: float
    solution: FloatArray
    observed: NDArray[np.bool_]
    misfit: float


def _finish(omega: FloatArray, sol: FloatArray, obs: NDArray[np.bool_], trap_w: FloatArray,
            tail_exponent: float | None) -> tuple[FloatArray, float, float, float]:
    """The spectrum with its tail above the last observed node, Hs, wp and the share of m0 in
    the tail (above the last observed node and beyond the grid)."""
    s = np.where(obs, sol, 0.0)
    seen = np.flatnonzero(obs)
    tail_m0 = 0.0
    last = int(seen[-1]) if seen.size else s.size - 1
    if tail_exponent is not None and seen.size and s[seen].max() > 0:
        ip = int(np.argmax(s))
        # the mean of S w^n over the observed nodes above the peak: one node's scatter (NNLS
        # puts the energy of neighbouring nodes on one) would otherwise set the whole tail
        fit = seen[seen > ip] if np.any(seen > ip) else np.array([last])
        cst = float(np.mean(s[fit] * omega[fit] ** tail_exponent))
        s[last + 1:] = cst * omega[last + 1:] ** -tail_exponent
        # int_{w_N}^inf c w^-n dw beyond the last node
        tail_m0 = cst * float(omega[-1]) ** (1.0 - tail_exponent) / (tail_exponent - 1.0)
    m0 = float(np.sum(s * trap_w)) + tail_m0
    if not m0 > 0:
        return s, math.nan, math.nan, math.nan
    extra = (float(np.sum(s[last + 1:] * trap_w[last + 1:])) + tail_m0) / m0
    ip = int(np.argmax(s))
    wp = float(omega[ip])
    if 0 < ip < s.size - 1:  # the vertex of the parabola through the three nodes
        x, y = omega[ip - 1: ip + 2], s[ip - 1: ip + 2]
        a2, a1, _a0 = np.polyfit(x, y, 2)
        if a2 < 0:
            wp = float(np.clip(-a1 / (2.0 * a2), x[0], x[2]))
    return s, 4.0 * math.sqrt(m0), wp, extra


def estimate_underway(
    omega_e_rad_s: ArrayLike,
    cross_spectra: ArrayLike,
    speed_m_s: float,
    rao_at_speed: RaoTable,
    params: UnderwayParams | None = None,
    *,
    heading_deg: float = 0.0,
    model: EncounterModel | None = None,
) -> UnderwayEstimate:
    """The directional wave spectrum in the absolute domain from encounter-domain cross-spectra.

    Parameters
    ----------
    omega_e_rad_s : array_like, shape (nb,)
        The encounter frequencies of the cross-spectra (uniform Welch bins, > 0), rad/s.
    cross_spectra : array_like of complex, shape (3, 3, nb)
        ``c[i, j] = R_ij`` of heave, roll, pitch as
        :func:`~gateway.estimators.motion_rao.spectra.welch_cross_spectra` gives them: one-sided,
        per rad/s of encounter frequency, ``mean(F_i conj(F_j))``.
    speed_m_s : float
        Speed through the water U, m/s, >= 0.
    rao_at_speed : RaoTable
        The transfer functions at that speed (``RaoSpeeds.at(speed_m_s)``), as functions of the
        wave frequency w.
    params : UnderwayParams, optional
    heading_deg : float
        Heading, for ``dir_to_deg``/``dir_from_deg``.
    model : EncounterModel, optional
        A model already built for these bins, speed, table and params (it is most of the cost).

    Returns
    -------
    UnderwayEstimate

    Notes
    -----
    **Formulation chosen.** The measured cross-spectra are modelled directly in the absolute
    domain, as Iseki & Ohtsu (2000, "Bayesian estimation of directional wave spectra based on
    ship motions", Control Eng. Practice 8, 215-219) do: each cross-spectrum at an observed
    encounter frequency is the sum of the contributions of all the wave frequencies met there
    (up to three in following seas), so the unknown is S(w, beta) itself and no spectrum is ever
    transformed from the encounter domain. With the Doppler shift in deep water
    (:func:`gateway.encounter.encounter_frequency`, Arai et al. 2011, eq. 6)

    .. math:: w_e = w - w^2 U \\cos\\beta / g                                      (I0)

    and ``S(w, beta) = S(w) D(beta - beta0)``, the model of the measured one-sided
    cross-spectrum of responses i, j at ``|w_e|`` is

    .. math:: R_{ij}(|w_e|) = \\sum_k \\int G^{(k)}_{ij}(w_k, \\beta) S(w_k) D(\\beta - \\beta_0)
              / |1 - 2 w_k U \\cos\\beta / g| \\, d\\beta                           (I1)

    over the roots ``w_k`` of (I0) (``wave_frequency_roots``: one in head and beam seas, up
    to three in following seas), with ``G = H_i conj(H_j)`` (Brodtkorb et al. 2018, eq. 1)
    where ``w_e > 0`` and ``G = conj(H_i conj(H_j))`` where ``w_e < 0`` (waves overtaking the
    ship are seen at ``|w_e|`` with the phase running backwards: the folded branch)   (I2).
    (I1) is evaluated energy-conserving: S is linear between the RAO nodes, each quadrature
    point's energy ``S dw`` goes to the two encounter bins around its ``|w_e|``, which is the
    Jacobian of (I1) integrated over a bin, finite at ``dw_e/dw = 0``. R is then linear in the
    node values of S for each (beta0, s), and is solved for S >= 0 by nonnegative least squares
    over the six pairs (Re of all, Im of the three off-diagonal), each dof scaled to
    wave-elevation units as the zero-speed gateway method, with a small second-difference
    penalty (Iseki & Ohtsu's smoothness prior), for every candidate mean direction beta0 on the
    full circle and spreading exponent s; the least misfit wins (the brute-force search over
    directions of Nielsen, Brodtkorb & Sorensen 2018, Marine Structures 60, here on the six
    complex cross-spectra, which also decide port/starboard and head/following without the
    sign rules of Brodtkorb et al.). The spreading is parameterised because the measurements
    support no more: three responses give nine real numbers per encounter bin, against one
    unknown per wave frequency and direction. One wave system is fitted; a two-system sea is
    fitted as one (its misfit says so).

    **Search.** The normal equations of each candidate (beta0, s) do not depend on the data:
    the model keeps them (``G = M^T M + lam D^T D`` on the observed nodes, its Cholesky factor
    ``L``), and an estimate needs only ``b = M^T y`` (one pass over the model for all
    directions, then one small product per candidate) and the NNLS of ``L^T S = L^-1 b``,
    which has the minimiser of the design's NNLS with a twentieth of its rows. Candidates are
    tried coarse to fine: every other exponent (and the long-crested one) every 30 deg; the
    deepest valley of that misfit is scanned at ``dir_step_deg`` between its coarse neighbours
    (with the neighbouring exponents and the long-crested one, whose misfit is rough at the fine
    step), then the ``n_valleys`` deepest are descended at ``dir_step_deg`` with the
    neighbouring exponents, and all exponents tried at each valley's bottom: about 95 of the
    432 candidates
    (``coarse_dir_step_deg = dir_step_deg, coarse_spreading_every = 1`` is the exhaustive
    search; on 128 windows of simulated motions at 10 and 15 kn, seeds 11-14, the fast search
    gave its answer in 127, and in the other one a valley 0.9 % deeper in misfit). Keeping the
    three deepest valleys keeps the alternatives: the other direction of a following sea is
    one of them.

    **Why this one.** Nielsen et al. 2018 transform an encounter-domain estimate to the absolute
    domain afterwards (Nielsen 2017, Applied Ocean Research 69: ``S(w) = S_e(w_e) |dw_e/dw|``,
    :func:`gateway.encounter.encounter_jacobian`), which in following seas has no unique
    solution and needs, per Nielsen 2018 (Ocean Engineering 165), a parameterised spectrum
    fitted to the encounter spectral moments. Solving in the absolute domain uses what the
    measurements hold beyond the encounter-domain energy: the three wave frequencies of one
    encounter frequency have different RAOs and, for the folded branch, conjugated phases, so
    the six complex cross-spectra often separate them; and where they do not, the
    alternatives can be computed and reported instead of being guessed.

    **Following seas.** Where ``U cos(beta0) > 0`` the low and high roots of (I0) meet at
    ``w = g / (2 U cos beta0)``. The fit restricted to the nodes below (``'low-branch'``), and
    to those above (``'high-branch'``), is computed; each that explains the data within
    ``ambiguity_tol`` of the best and differs from it (Hs, wp) is an :class:`Alternative`, as is
    the best fit at least ``alt_dir_deg`` away. Any alternative sets ``ambiguous``. Hs is
    ``4 sqrt(m0)`` (Brodtkorb et al. 2018, eq. 14a), wp the vertex of the parabola through the
    highest node and its neighbours.
    """
    p = params or UnderwayParams()
    if not (math.isfinite(speed_m_s) and speed_m_s >= 0):
        raise ValueError("speed_m_s must be finite and >= 0")
    we = np.asarray(omega_e_rad_s, dtype=np.float64)
    c = np.asarray(cross_spectra, dtype=np.complex128)
    if c.shape != (3, 3, we.size):
        raise ValueError(f"cross_spectra has shape {c.shape}, expected {(3, 3, we.size)}")
    mdl = model if model is not None else EncounterModel(we, speed_m_s, rao_at_speed, p)
    y = mdl.data(c)
    y2 = float(y @ y)
    if not (math.isfinite(y2) and y2 > 0):
        raise ValueError("the cross-spectra hold no (finite) motion")
    proj = mdl.projection(y)
    lam = mdl.smoothing_weight(p.smoothing, p.spreading_s[0]) if p.smoothing > 0 else 0.0
    nq = mdl.beta.size
    n_s = len(p.spreading_s)
    tried: dict[tuple[int, int], _Fit | None] = {}

    def misfit_at(k: int, i: int) -> float:
        key = (k % nq, i)
        if key not in tried:
            cand = mdl.candidate(key[0], p.spreading_s[i], lam)
            f = None
            if cand is not None:
                sol, mis = cand.solve(proj, y2)
                f = _Fit(key[0], p.spreading_s[i], sol, cand.observed, mis)
            tried[key] = f
        f = tried[key]
        return f.misfit if f is not None and math.isfinite(f.misfit) else math.inf

    def best_of(k: int, idx: Iterable[int]) -> float:
        return min(misfit_at(k, i) for i in idx)

    # coarse: every exponent on a coarse circle of directions; then each of the deepest few
    # valleys is descended at the full resolution (the exhaustive search's answer wherever its
    # misfit has no valley narrower than the coarse step)
    stride = max(1, min(nq, round(p.coarse_dir_step_deg / p.dir_step_deg)))
    coarse = list(range(0, nq, stride))
    all_s = range(n_s)
    # every other exponent and the last (long-crested): a valley is found at the coarse step
    # with a neighbour of its own exponent, which the descent then tries
    few_s = sorted({*range(0, n_s, p.coarse_spreading_every), n_s - 1})
    prof = [best_of(k, few_s) for k in coarse]
    nc = len(coarse)
    valleys = [j for j in range(nc) if math.isfinite(prof[j])
               and (nc < 3 or (prof[j] <= prof[j - 1] and prof[j] <= prof[(j + 1) % nc]))]
    valleys.sort(key=lambda j: prof[j])
    steps = []
    h = stride // 2
    while h >= 1:
        steps.append(h)
        h //= 2
    for rank, j in enumerate(valleys[:p.n_valleys]):
        k = coarse[j]
        i_b = min(few_s, key=lambda i: misfit_at(k, i))
        if rank < p.n_scanned:
            # every direction between the coarse neighbours, with the neighbouring exponents
            # and the narrowest (long-crested): its misfit is rough at the fine step, with pits
            # a descent does not reach
            scan = sorted({*range(max(0, i_b - 1), min(n_s, i_b + 2)), n_s - 1})
            k = min(range(k - stride + 1, k + stride), key=lambda kk: best_of(kk, scan)) % nq
            i_b = min(all_s, key=lambda i: misfit_at(k, i))
        for _round in range(n_s + 1):
            near = range(max(0, i_b - 1), min(n_s, i_b + 2))
            for h in steps:
                for _step in range(nq):
                    k_new = min((k - h, k, k + h), key=lambda kk: best_of(kk, near))
                    if k_new == k:
                        break
                    k = k_new % nq
            i_new = min(all_s, key=lambda i: misfit_at(k, i))
            if i_new in near:
                break
            i_b = i_new
    fits = [f for f in tried.values() if f is not None]
    if not fits:
        raise ValueError("the encounter bins see too few of the RAO frequencies")
    mis_all = np.array([f.misfit for f in fits])
    best = fits[int(np.argmin(mis_all))]
    # direction: a parabola through the neighbours at the best exponent
    by_k = {f.k: f.misfit for f in fits if f.s == best.s}
    jc = best.misfit
    jl, jr = by_k.get((best.k - 1) % nq, math.inf), by_k.get((best.k + 1) % nq, math.inf)
    den = jl - 2.0 * jc + jr
    off = 0.0
    if math.isfinite(den) and den > 0:
        off = float(np.clip(0.5 * (jl - jr) / den, -0.5, 0.5))
    rel = wrap180_scalar(float(mdl.beta[best.k]) + off * p.dir_step_deg)
    spec, hs, wp, extra = _finish(mdl.omega, best.solution, best.observed, mdl.trap_w,
                           p.tail_exponent)
    # alternatives
    alts: list[Alternative] = []
    dist = np.array([abs(wrap180_scalar(float(mdl.beta[f.k]) - rel)) for f in fits])
    far = dist >= p.alt_dir_deg
    j_far = float(np.min(mis_all[far])) if np.any(far) else math.inf
    confidence = float(np.clip(1.0 - jc / j_far, 0.0, 1.0)) if j_far > 0 else 0.0
    if j_far <= jc + p.ambiguity_tol:
        fa = fits[int(np.flatnonzero(far)[np.argmin(mis_all[far])])]
        _s, hs_a, wp_a, _x = _finish(mdl.omega, fa.solution, fa.observed, mdl.trap_w,
                                 p.tail_exponent)
        alts.append(Alternative("direction", float(mdl.beta[fa.k]), hs_a, 2.0 * math.pi / wp_a,
                                wp_a, fa.misfit))
    beta0 = float(mdl.beta[best.k])
    along = speed_m_s * math.cos(math.radians(beta0))
    following = speed_m_s > 0 and abs(beta0) < 90.0  # cos(90 deg) is 6e-17, not 0
    if following:
        w_meet = G_M_S2 / (2.0 * along)  # where the low and high roots of (I0) meet
        below = mdl.omega < w_meet
        cand_best = mdl.candidate(best.k, best.s, lam)
        assert cand_best is not None
        for kind, part in (("low-branch", below), ("high-branch", ~below)):
            cols = part & best.observed
            if cols.sum() < 2 or np.array_equal(cols, best.observed):
                continue
            sol, mis = cand_best.solve(proj, y2, np.flatnonzero(cols))
            tail = None if kind == "low-branch" else p.tail_exponent
            _s, hs_b, wp_b, _x = _finish(mdl.omega, sol, cols, mdl.trap_w, tail)
            if not (math.isfinite(hs_b) and mis <= jc + p.ambiguity_tol):
                continue
            if abs(hs_b - hs) > p.alt_hs_rel * hs or abs(wp_b - wp) > p.alt_wp_rad_s:
                alts.append(Alternative(kind, beta0, hs_b, 2.0 * math.pi / wp_b, wp_b, mis))
    dir_to = mod360(rel + heading_deg)
    return UnderwayEstimate(
        hs_m=hs, tp_s=2.0 * math.pi / wp if wp > 0 else math.nan, wp_rad_s=wp,
        rel_dir_deg=rel, dir_to_deg=dir_to, dir_from_deg=mod360(dir_to + 180.0),
        omega_rad_s=mdl.omega, spectrum_m2_s=spec, speed_m_s=float(speed_m_s),
        heading_deg=float(heading_deg), spreading_s=best.s, following=following,
        misfit=jc, confidence=confidence, ambiguous=bool(alts), alternatives=tuple(alts),
        extrapolated_fraction=extra)
