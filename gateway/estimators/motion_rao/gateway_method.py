"""The gateway's method: least squares of all six cross-spectra over the full circle, across
windows at different headings (additive statistics in the earth frame), the heave spectrum (eq.
13) with a fitted tail, per-frequency directions where one direction leaves the data unexplained.
The estimator's docstring (:class:`~gateway.estimators.motion_rao.MotionRaoEstimator`) says why."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gateway.angles import wrap180, wrap180_scalar
from gateway.estimators.motion_rao.params import MotionRaoParams
from gateway.estimators.motion_rao.spectra import (
    PAIR_I,
    PAIR_J,
    PAIR_MULT,
    Gamma,
    Welch,
    finish_spectrum,
    sign_votes,
)
from gateway.rao import RaoTable

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True, eq=False)
class Model:
    """The RAOs at one heading on the Theta grid: H (3, n_theta, n_omega) and derived."""

    heading: float
    h: ComplexArray
    g: ComplexArray  # (6, n_theta, n_omega): H_i conj(H_j)
    a_unit: FloatArray  # sum_p w_p |G_p|^2
    hz2: FloatArray  # |H_z|^2


@dataclass(frozen=True, eq=False)
class Stats:
    """Additive least-squares statistics of windows on the Theta grid (weights included).

    For window s with averaged cross-spectra C_s, weight K_s and RAO products G_s(Theta):
    ``a = sum K w |G|^2``, ``b = sum K w Re(conj(G) C)``, ``e = sum K w |C|^2`` (over pairs),
    for the heave-only spectrum ``ha = sum K |H_z|^4``, ``hb = sum K |H_z|^2 C_zz``, and
    ``j(Theta) = sum K min_S ||C_s - G_s S||^2``: the direction criterion, in which every window
    has its own realisation of the spectrum (the sampling scatter between windows is not a
    misfit of the direction), while Hs comes from one spectrum fitted to all windows.
    """

    k: float
    a: FloatArray
    b: FloatArray
    e: FloatArray
    ha: FloatArray
    hb: FloatArray
    j: FloatArray
    t_ns: int
    start_ns: int

    def decayed(self, t_ns: int, memory_s: float) -> Stats:
        f = math.exp(-max(t_ns - self.t_ns, 0) * 1e-9 / memory_s) if math.isfinite(
            memory_s) else 1.0
        return Stats(self.k * f, self.a * f, self.b * f, self.e * f, self.ha * f, self.hb * f,
                      self.j * f, t_ns, self.start_ns)

    def plus(self, o: Stats) -> Stats:
        return Stats(self.k + o.k, self.a + o.a, self.b + o.b, self.e + o.e, self.ha + o.ha,
                      self.hb + o.hb, self.j + o.j, max(self.t_ns, o.t_ns),
                      min(self.start_ns, o.start_ns))


@dataclass(frozen=True)
class Fit:
    theta: float
    misfit: float
    confidence: float
    spectrum: FloatArray
    hs: float
    wp: float
    m0: float
    extrapolated: float  # the share of m0 not inverted from data (finish_spectrum)


class GatewaySolver:
    def __init__(self, rao: RaoTable, welch: Welch, params: MotionRaoParams) -> None:
        self.rao = rao
        self.p = params
        self.welch = welch
        n = round(360.0 / params.dir_step_deg)
        self.theta = np.arange(n) * params.dir_step_deg
        w = welch.omega
        # Pair weights: each dof scaled by its largest RAO magnitude in the band, so that every
        # pair is compared in wave-elevation units (m^2 s): heave does not drown roll and pitch.
        full = np.arange(-180.0, 180.0, 5.0)
        scale = np.array([
            float(np.abs(rao.interp(d, w[:, None], full[None, :])).max())
            for d in ("heave", "roll", "pitch")
        ])
        scale = np.where(scale > 0, scale, 1.0)
        self.weights = PAIR_MULT / (scale[PAIR_I] * scale[PAIR_J]) ** 2
        self._cache: Model | None = None

    def model(self, heading: float) -> Model:
        c = self._cache
        if c is not None and abs(wrap180_scalar(c.heading - heading)) < 0.25:
            return c
        beta = wrap180(self.theta - heading)
        w = self.welch.omega
        h = np.stack([self.rao.interp(d, w[None, :], beta[:, None]) for d in ("heave", "roll",
                                                                               "pitch")])
        g = h[PAIR_I] * np.conj(h[PAIR_J])
        a_unit = np.einsum("p,ptw->tw", self.weights, np.abs(g) ** 2)
        m = Model(heading, h, g, a_unit, np.abs(h[0]) ** 2)
        self._cache = m
        return m

    def stats(self, c: ComplexArray, k: float, m: Model, t_ns: int, start_ns: int) -> Stats:
        cp = c[PAIR_I, PAIR_J]  # (6, n_omega)
        b = np.einsum("p,ptw->tw", self.weights, (np.conj(m.g) * cp[:, None, :]).real)
        e = np.einsum("p,pw->w", self.weights, np.abs(cp) ** 2)
        czz = c[0, 0].real
        a, b, e = k * m.a_unit, k * b, k * e
        j, _s = self.criterion(a, b, e)
        return Stats(k, a, b, e, k * m.hz2**2, k * m.hz2 * czz[None, :], j, t_ns, start_ns)

    @staticmethod
    def criterion(a: FloatArray, b: FloatArray, e: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Misfit J(Theta) of all six pairs, ``min_S sum_w ||C - G S||^2`` with S >= 0, and the
        least-squares spectrum S(Theta, w) of each direction (closed form per frequency)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(a > 0, np.maximum(b / np.where(a > 0, a, 1.0), 0.0), 0.0)
        j = np.sum(e[None, :] - 2.0 * s * b + s * s * a, axis=1)
        return np.asarray(j, dtype=np.float64), np.asarray(s, dtype=np.float64)

    def fit(self, st: Stats, gate: tuple[Gamma, Model, Stats] | None) -> Fit:
        """Direction (misfit over the admissible circle), heave spectrum, Hs, wp.

        ``gate``: the current window's measured Gamma, its RAO model and statistics; the
        directions whose predicted signs contradict a significant measurement are excluded.
        """
        p, welch = self.p, self.welch
        dw = welch.d_omega
        j = st.j
        admissible = np.ones(self.theta.size, dtype=bool)
        if gate is not None:
            gamma, m, cst = gate
            _j, s_all = self.criterion(cst.a, cst.b, cst.e)  # each direction's candidate S
            pred = np.zeros((2, self.theta.size))
            absint = np.zeros_like(pred)
            for q, pair in enumerate((3, 4)):  # PAIRS[3] = (z, phi), PAIRS[4] = (z, theta)
                im = np.imag(m.g[pair]) * s_all  # predicted Im R_ij(w) of each direction
                pred[q] = im.sum(axis=1) * dw  # eq. 11
                absint[q] = np.abs(im).sum(axis=1) * dw
            votes = sign_votes(gamma, pred, absint, p)
            admissible = ~np.any(votes < 0, axis=0)  # no significant contradiction
            if not np.any(admissible):
                admissible[:] = True
        jm = np.where(admissible, j, np.inf)
        k = int(np.argmin(jm))
        # sub-grid refinement: a parabola through the neighbours
        n = self.theta.size
        jl, jc, jr = j[(k - 1) % n], j[k], j[(k + 1) % n]
        den = jl - 2.0 * jc + jr
        off = float(np.clip(0.5 * (jl - jr) / den, -0.5, 0.5)) if den > 0 else 0.0
        theta = float((self.theta[k] + off * p.dir_step_deg) % 360.0)
        e_tot = float(np.sum(st.e))
        misfit = float(jc) / e_tot if e_tot > 0 else math.nan
        dist = np.abs(wrap180(self.theta - theta))
        far = dist >= 30.0
        jfar = float(j[far].min()) if np.any(far) else math.inf
        confidence = float(np.clip(1.0 - jc / jfar, 0.0, 1.0)) if jfar > 0 else 0.0
        # heave spectrum at theta (linear in theta between grid nodes), eq. 13
        k2 = (k + (1 if off >= 0 else -1)) % n
        f = abs(off)
        ha = (1.0 - f) * st.ha[k] + f * st.ha[k2]
        hb = (1.0 - f) * st.hb[k] + f * st.hb[k2]
        ha, hb = self._local_direction(st, k, ha, hb)
        valid = (ha > st.k * p.rao_floor**4) & (ha > 0)
        # not where the direction's heave is near a cancellation that other directions do not
        # share: there heave from any other direction of a short-crested sea is amplified
        valid &= ha >= p.rao_rel_floor**4 * st.ha.max(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(valid, hb / np.where(ha > 0, ha, 1.0), 0.0)
        spec, hs, wp, extra = finish_spectrum(welch.omega, np.maximum(s, 0.0), valid, dw,
                                               p.tail_exponent, p.peak)
        return Fit(theta, misfit, confidence, spec, hs, wp, (hs / 4.0) ** 2, extra)

    def _local_direction(self, st: Stats, k: int, ha: FloatArray, hb: FloatArray
                         ) -> tuple[FloatArray, FloatArray]:
        """Heave statistics (13) per frequency: at the fitted direction where it explains the
        cross-spectra at that frequency, else at the frequency's own best direction.

        A short-crested or multi-modal sea (swell plus wind sea) is not one long-crested
        system: the overall best direction (the swell's, say, near head sea) leaves the
        wind sea's frequencies unexplained, and dividing their heave by the small heave RAO of
        that direction (near the head-sea heave/pitch cancellation, 1 / 0.03^2) turns them
        into a spurious high-frequency peak. Where the fitted direction's misfit at a frequency
        exceeds that frequency's best by more than ``local_misfit`` of its cross-spectral
        energy, the heave spectrum there is inverted at the frequency's best direction (the
        paper's per-frequency view, eq. 7: each frequency has its own direction).
        """
        thr = self.p.local_misfit
        if thr is None or not math.isfinite(thr):
            return ha, hb
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(st.a > 0, np.maximum(st.b / np.where(st.a > 0, st.a, 1.0), 0.0), 0.0)
        jw = st.e[None, :] - 2.0 * s * st.b + s * s * st.a  # (n_theta, n_omega)
        kb = np.argmin(jw, axis=0)
        cols = np.arange(jw.shape[1])
        switch = (jw[k] - jw[kb, cols]) > thr * np.maximum(st.e, 0.0)
        if not np.any(switch):
            return ha, hb
        ha = np.where(switch, st.ha[kb, cols], ha)
        hb = np.where(switch, st.hb[kb, cols], hb)
        return np.asarray(ha, dtype=np.float64), np.asarray(hb, dtype=np.float64)

    def m0_log_var(self, fit: Fit, k: float) -> float:
        """Sampling variance of ln m0 from a record of k segments: (2 pi / T) int S^2 / m0^2
        (the variance of a variance estimate, Bendat & Piersol 2010, ch. 8), T = k hop / F_s."""
        if not (fit.m0 > 0 and k > 0):
            return math.inf
        t = k * self.welch.hop * self.p.dt_ns * 1e-9
        return 2.0 * math.pi / t * float(np.sum(fit.spectrum**2)) * self.welch.d_omega / fit.m0**2

