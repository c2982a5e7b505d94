"""Spectral primitives of the motion-RAO estimator: Welch cross-spectra of heave, roll and pitch
(eqs. 1-3 of Brodtkorb et al. 2018), the measured Gamma of eq. 11 with its sampling error, the
sign votes of eqs. 11, 12, 24, and the spectrum's Hs and peak (eqs. 13-14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.estimators._segments import enbw_bins, hann_periodic, segment_ffts
from gateway.estimators.motion_rao.params import MotionRaoParams

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

PAIRS: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""The six response pairs ij of eq. 7 as indices into (heave, roll, pitch)."""
PAIR_NAMES: tuple[str, ...] = ("zz", "phiphi", "thetatheta", "zphi", "ztheta", "phitheta")

PAIR_I = np.array([p[0] for p in PAIRS])
PAIR_J = np.array([p[1] for p in PAIRS])
# Frobenius norm of the Hermitian 3x3 matrix: each off-diagonal pair stands for ij and ji.
PAIR_MULT = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
# The sign pairs of eqs. 11, 12, 24: (z, phi) and (z, theta).
SIGN_PAIRS = ((0, 1), (0, 2))


class Welch:
    """Segment FFTs on the band's bins and the cross-spectral matrix, per rad/s."""

    def __init__(self, params: MotionRaoParams, omega_hi: float) -> None:
        n = params.n_fft
        self.n_fft = n
        self.hop = params.hop
        # periodic Hann, as scipy.signal.get_window("hann", n) and scipy.signal.csd's default
        self.window = hann_periodic(n)
        fs = 1e9 / params.dt_ns
        omega = 2.0 * np.pi * np.fft.rfftfreq(n, 1.0 / fs)
        k = np.arange(omega.size)
        band = (omega >= params.omega_min_rad_s) & (omega <= omega_hi) & (k > 0) & (k < n // 2)
        self.idx = np.flatnonzero(band)
        if self.idx.size < 4:
            raise ValueError("fewer than 4 Welch bins in the band: widen it or raise n_fft")
        self.omega: FloatArray = np.asarray(omega[self.idx], dtype=np.float64)
        self.d_omega = 2.0 * np.pi * fs / n
        # one-sided density, per Hz (scipy 'density'), then per rad/s
        self.scale = 2.0 / (fs * float(np.sum(self.window**2))) / (2.0 * np.pi)
        # Welch (1967): overlapping segments are correlated; K segments carry the information of
        # K / overlap_factor independent ones (1.92 for Hann at 75 %).
        w2 = float(np.sum(self.window**2))
        rho = [
            (float(np.sum(self.window[: n - s * self.hop] * self.window[s * self.hop :])) / w2)
            ** 2
            for s in range(1, -(-n // self.hop))
        ]
        self.overlap_factor = 1.0 + 2.0 * sum(rho)
        # equivalent noise bandwidth of the window in bins (1.5 for Hann): neighbouring bins
        # are correlated, which a sum over bins must count
        self.enbw = enbw_bins(self.window)

    def ffts(self, x: FloatArray) -> ComplexArray:
        """FFTs on the band bins of every full segment of ``x`` (3, m): shape (3, nseg, nb)."""
        m = x.shape[1]
        nseg = 0 if m < self.n_fft else (m - self.n_fft) // self.hop + 1
        if nseg == 0:
            return np.zeros((x.shape[0], 0, self.idx.size), dtype=np.complex128)
        return segment_ffts(x, self.window, self.hop, nseg, self.idx, detrend=True)

    def cross(self, f: ComplexArray, weights: FloatArray | None = None) -> ComplexArray:
        """Weighted sum over segments of F_i conj(F_j), scaled: shape (3, 3, nb)."""
        if weights is None:
            c = np.einsum("isw,jsw->ijw", f, np.conj(f))
        else:
            c = np.einsum("s,isw,jsw->ijw", weights, f, np.conj(f))
        return np.asarray(c * self.scale, dtype=np.complex128)


def welch_cross_spectra(
    x: ArrayLike, params: MotionRaoParams | None = None
) -> tuple[FloatArray, ComplexArray, int]:
    """The averaged cross-spectral matrix of (heave, roll, pitch), the paper's convention.

    Parameters
    ----------
    x : array_like, shape (3, n)
        Heave, roll, pitch on the uniform grid at ``params.fs_hz``.
    params : MotionRaoParams, optional

    Returns
    -------
    omega : ndarray, shape (nb,)
        The Welch bins inside the band, rad/s.
    c : ndarray of complex, shape (3, 3, nb)
        ``c[i, j] = R_ij`` of eq. 1, ``mean(F_i conj(F_j))``, one-sided, per rad/s: equal to
        ``scipy.signal.csd(x[j], x[i], fs, nperseg=n_fft, noverlap=n_fft - hop)[1] / (2 pi)``
        at these bins (scipy's default Hann window and constant detrend).
    n_segments : int
    """
    p = params or MotionRaoParams()
    arr = np.asarray(x, dtype=np.float64)
    w = Welch(p, p.omega_max_rad_s)
    f = w.ffts(arr)
    n = f.shape[1]
    if n == 0:
        raise ValueError(f"need at least n_fft = {p.n_fft} samples")
    return w.omega, w.cross(f) / n, n


@dataclass(frozen=True)
class Gamma:
    """Measured Gamma_zphi, Gamma_ztheta (eq. 11) and their standard deviations."""

    value: FloatArray  # (2,)
    sigma: FloatArray  # (2,)


def gamma_measured(c: ComplexArray, k_eff: float, welch: Welch) -> Gamma:
    """Gamma_ij = int Im R_ij dw for (z, phi) and (z, theta), with the Welch sampling error.

    Var(Im C_ij) = (C_ii C_jj - Re^2 C_ij + Im^2 C_ij) / (2 K_eff) per bin (Bendat & Piersol
    2010, ch. 9, valid at any coherence); the sum over bins counts the window's equivalent
    noise bandwidth.
    """
    vals, sig = [], []
    dw = welch.d_omega
    for i, j in SIGN_PAIRS:
        cij = c[i, j]
        var = (c[i, i].real * c[j, j].real - cij.real**2 + cij.imag**2) / (2.0 * max(k_eff, 1e-9))
        vals.append(float(np.sum(cij.imag)) * dw)  # eq. 11
        sig.append(math.sqrt(max(float(np.sum(np.maximum(var, 0.0))), 0.0) * welch.enbw) * dw)
    return Gamma(np.asarray(vals), np.asarray(sig))


def sign_votes(
    gamma: Gamma,
    pred: FloatArray,
    absint: FloatArray,
    params: MotionRaoParams,
    *,
    threshold: bool = True,
) -> FloatArray:
    """Per sign pair and candidate: +z when the predicted sign of Gamma matches the measured
    one, -z when it contradicts it (z = measured Gamma / its standard deviation), 0 when the
    prediction is not robust (a near-cancellation of the integrand, or, with ``threshold``,
    too small to be seen) or, with ``threshold``, the measurement is not significant.

    ``pred`` and ``absint`` have shape (2, n): predicted ``int Im R`` and ``int |Im R|``.
    """
    z = gamma.value / np.where(gamma.sigma > 0, gamma.sigma, np.inf)
    robust = np.abs(pred) >= params.sign_robust * absint
    if threshold:
        robust &= np.abs(pred) >= params.sign_z * gamma.sigma[:, None]
        robust &= (np.abs(z) >= params.sign_z)[:, None]
    votes = np.where(robust & (absint > 0), np.sign(pred) * z[:, None], 0.0)
    return np.asarray(votes, dtype=np.float64)


def _peak(omega: FloatArray, s: FloatArray, ip: int, method: str, d_omega: float) -> float:
    """Peak frequency: eq. 14b (``argmax``), a parabola through the three bins around it, or the
    S^4-weighted mean frequency of the peak's lobe (Young 1995, "The determination of
    confidence limits associated with estimates of the spectral peak frequency", Ocean Eng.
    22(7) 669-686, restricted to the main lobe so that a second peak does not pull it)."""
    wp = float(omega[ip])  # eq. 14b
    if method == "parabola" and 0 < ip < s.size - 1:
        y0, y1, y2 = float(s[ip - 1]), float(s[ip]), float(s[ip + 1])
        den = y0 - 2.0 * y1 + y2
        if den < 0:
            wp += d_omega * float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
    elif method == "lobe" and s[ip] > 0:
        low = s < 0.5 * s[ip]
        left = np.flatnonzero(low[:ip])
        right = np.flatnonzero(low[ip:])
        lo = int(left[-1]) + 1 if left.size else 0
        hi = ip + int(right[0]) if right.size else s.size
        w4 = s[lo:hi] ** 4
        wp = float(np.sum(omega[lo:hi] * w4) / np.sum(w4))
    return wp


def finish_spectrum(
    omega: FloatArray,
    s: FloatArray,
    valid: NDArray[np.bool_],
    d_omega: float,
    tail_exponent: float | None,
    peak: str,
) -> tuple[FloatArray, float, float, float]:
    """Fill bins that were not inverted, add the tail, return (spectrum, Hs, wp, extrapolated):
    ``extrapolated`` is the share of m0 the data did not give, the bins not inverted (filled
    between inverted ones, or the tail above the first one past the peak) and the tail beyond
    the band."""
    n = omega.size
    if not np.any(valid):
        return np.zeros(n), math.nan, math.nan, math.nan
    sv = np.where(valid, s, -np.inf)
    ip = int(np.argmax(sv))
    above = np.flatnonzero(~valid[ip:])
    ic = ip + int(above[0]) if above.size else n  # first bin above the peak not inverted
    out = np.zeros(n)
    keep = valid[:ic]
    out[:ic] = np.interp(omega[:ic], omega[:ic][keep], s[:ic][keep])
    tail_m0 = 0.0
    if tail_exponent is not None:
        p = float(tail_exponent)
        fit = np.arange(max(ip + 1, ic - 3), ic)
        if fit.size == 0:
            fit = np.arange(ic - 1, ic)
        c = float(np.mean(out[fit] * omega[fit] ** p))
        out[ic:] = c * omega[ic:] ** -p
        edge = float(omega[-1]) + 0.5 * d_omega
        tail_m0 = c * edge ** (1.0 - p) / (p - 1.0)  # int_edge^inf c w^-p dw
    out = np.maximum(out, 0.0)
    m0 = float(np.sum(out)) * d_omega + tail_m0  # eq. 14a
    seen = np.zeros(n, dtype=bool)
    seen[:ic] = valid[:ic]
    m0_x = float(np.sum(out[~seen])) * d_omega + tail_m0
    return (out, 4.0 * math.sqrt(max(m0, 0.0)), _peak(omega, out, ip, peak, d_omega),
            m0_x / m0 if m0 > 0 else math.nan)

