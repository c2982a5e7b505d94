"""Sea state from heave, roll and pitch and the motion RAOs, online (Brodtkorb et al. 2018 [1]_).

Input: heave (m, down), roll (deg, starboard down), pitch (deg, bow up) at the RAO reference point,
already synchronised and lever-arm corrected, and the heading (deg); any time base (it is
resampled to a uniform grid at ``F_s``). Output: :class:`WaveEstimate` every ``publish_period_s``
with the fields of ``/waves/motion_rao`` (``docs/interfaces.md``).

Two methods, selected by :attr:`MotionRaoParams.method`:

``"paper"`` -- the paper as published
    A sliding window of ``N_FFT + (N_avg - 1) N_FFT (1 - mu)`` samples (563.2 s with Table 1's
    values; eq. 23's T_tr = 409.6 s counts only ``N_avg`` hops), Welch cross-spectra of the six
    response pairs (eqs. 1-3), the iteration (5)-(6) for every pair and every direction 0, 10, ..
    180 deg with the gains of eq. 25, the Hs matrix (8)-(9), the minimum-variance direction (10),
    port/starboard and head/following (eqs. 11, 12, 24), the heave candidate as the spectrum (13)
    and Hs, Tp (14). ``sign_rule="paper"`` applies (12) and (24) literally, in the paper's own
    convention; ``sign_rule="rao"`` (the default) decides the mirror image from the RAOs instead
    (below).

``"gateway"`` -- what this module adds (the paper's "further work", section 6.1 and 7)
    * Windows restart at a heading change (or a gap) and grow while the heading is steady;
      every Welch segment is weighted ``exp(-age / memory_s)``.
    * What was learned at earlier headings is kept: the sea is described in the earth frame
      (spectrum S(w) and propagation direction Theta), so each finished window keeps
      contributing, with its own heading, through additive least-squares statistics. After a
      heading change the true direction carries over (no port/starboard jump; the relative
      direction follows the compass at once) and Hs/Tp keep the accuracy of all the data seen.
    * A change test drops what came before when the sea has changed: the last 563 s, 1126 s,
      ... (``change_scales``) against everything earlier, Hs by the sampling variance of m0
      (``reset_z``), the direction by the misfit (``reset_dir_deg``, ``reset_misfit``). A
      large change is followed within one record; a +30 % step in Hs takes about 30 min.
    * The direction minimises the misfit of the complex cross-spectra of all six pairs against
      the RAO-predicted ones, ``|| C(w) - H H^* S(w) ||``, over the full circle on a 1 deg grid
      (RAOs interpolated), S(w) solved in closed form for each direction. Where roll vanishes
      (head and following seas) the predicted roll of a wrong direction is what the criterion
      sees, where (10) sees nothing.
    * The spectrum is the heave least-squares solution over all windows (13); bins where the
      heave RAO is below ``rao_floor`` are not inverted, an ``omega^-5`` tail is fitted above
      them (and beyond the band), and the peak frequency (14b) is the S^4-weighted mean of the
      peak's lobe (``peak``), robust to the scatter of single bins on a flat-topped peak.
    * Short-crested and multi-modal seas (a swell and a wind sea from different directions):
      one long-crested direction explains only part of the data. Where the fitted direction
      leaves a frequency's cross-spectra unexplained (``local_misfit``) the heave there is
      inverted at that frequency's own best direction, and bins where the heave RAO of the
      direction used is far below that of other directions (``rao_rel_floor``: near the
      head-sea heave/pitch cancellation) are not inverted. Without this, the demo sea (swell
      near head on, wind sea on the beam) gave Hs 2x and Tp at 4.5 s: the beam wind sea's
      heave divided by the head-sea heave RAO (0.03 at 1.45 rad/s).

Port/starboard and head/following from the RAOs (both methods unless ``sign_rule="paper"``)
    The paper's rules (12) and (24) were found on R/V Gunnerus in MATLAB's cross-spectrum
    convention with that vessel's RAO phases; they flip with the vessel, the sea state (for the
    example vessel here, (12) is wrong for peak periods below about 9 s, where the wave peak lies
    above the roll resonance) and the phase convention. Instead, for each mirror image
    ``{beta, -beta, 180 - beta, beta - 180}`` of a candidate the signs of
    ``Gamma_zphi = int Im R_zphi dw`` and ``Gamma_ztheta`` (eq. 11) are *predicted* from the
    complex RAOs and the candidate spectrum, and the image whose predicted signs match the
    measured ones is kept. A predicted sign counts only when it is robust (not a cancellation
    of positive and negative parts of the integrand, ``sign_robust``). The paper method has to
    pick one image: the one with the most evidence, each sign weighted by the measured
    Gamma's z-score (Gamma over its Welch sampling error). The gateway method removes from its
    direction search every direction whose predicted sign contradicts a *significant*
    measurement (``sign_z`` standard deviations) and lets the misfit choose among the rest.

Conventions
    RAOs are the gateway's (:mod:`gateway.rao`): exp(+i w t), heave down, roll starboard down,
    pitch bow up, ``beta`` 180 head sea, (0, 180) waves from port. For x_i = Re{H_i A e^{iwt}} the
    paper's cross-spectrum ``R_ij = X_i conj(X_j) S`` (eq. 1) is ``mean(F_i conj(F_j))`` of the
    segments' FFTs: MATLAB's ``cpsd(x_i, x_j)`` and scipy's ``csd(x_j, x_i)`` (scipy averages
    ``conj(F_x) F_y``). :func:`welch_cross_spectra` returns exactly this, per rad/s.

The iteration in closed form
    Eq. 5 is linear: with ``a = |X_i conj(X_j)|``, ``q = 1 - h a``, started at zero, after n
    steps ``S_n = |R| / a (1 - q^n)`` and the residual (5b) is ``|R| q^n`` (the error dynamics,
    eq. 19). It converges to ``|R| / a`` exactly where ``0 < h a < 2`` (eq. 25) and diverges
    where ``h a > 2``. The stopping rule (6) makes it Landweber iteration with early stopping:
    where ``a`` is small the candidate stays small (the paper's implicit regularisation). The
    number of steps per pair and direction follows from (6) by bisection
    (:func:`solve_candidates`); :func:`iterate_candidates` runs the literal loop.

References
----------
.. [1] A. H. Brodtkorb, U. D. Nielsen, A. J. Sørensen, "Online wave estimation using vessel
   motion measurements", IFAC-PapersOnLine 51-29 (2018) 244-249,
   doi:10.1016/j.ifacol.2018.09.510. Equation numbers in comments refer to this paper.
.. [2] A. H. Brodtkorb, U. D. Nielsen, A. J. Sørensen, "Sea state estimation using vessel
   response in dynamic positioning", Applied Ocean Research 70 (2018) 76-86.
.. [3] U. D. Nielsen, A. H. Brodtkorb, A. J. Sørensen, "A brute-force spectral approach for wave
   estimation using measured vessel motions", Marine Structures 60 (2018) 101-121.
.. [4] P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
   IEEE Trans. Audio Electroacoust. 15 (1967) 70-73 (variance of overlapped segments).
.. [5] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley 2010, ch. 8-9 (sampling
   variance of cross-spectra and of a variance estimate).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.estimators._grid import ingest_and_publish
from gateway.rao import RaoTable

__all__ = [
    "PAIRS",
    "PAIR_NAMES",
    "MotionRaoEstimator",
    "MotionRaoParams",
    "WaveEstimate",
    "check_rao",
    "estimate_motion_rao",
    "gain_bounds",
    "iterate_candidates",
    "mirror_images",
    "solve_candidates",
    "welch_cross_spectra",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

PAIRS: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""The six response pairs ij of eq. 7 as indices into (heave, roll, pitch)."""
PAIR_NAMES: tuple[str, ...] = ("zz", "phiphi", "thetatheta", "zphi", "ztheta", "phitheta")

_PI = np.array([p[0] for p in PAIRS])
_PJ = np.array([p[1] for p in PAIRS])
# Frobenius norm of the Hermitian 3x3 matrix: each off-diagonal pair stands for ij and ji.
_MULT = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
# The sign pairs of eqs. 11, 12, 24: (z, phi) and (z, theta).
_SIGN_PAIRS = ((0, 1), (0, 2))


# ---------------------------------------------------------------------------------------------
# Parameters and the estimate
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MotionRaoParams:
    """Settings of :class:`MotionRaoEstimator` (defaults: Table 1 of [1]_ and this module's).

    Parameters
    ----------
    method : {'gateway', 'paper'}
        The estimator (module docstring).
    fs_hz : float
        Sampling frequency F_s of the internal grid, Hz (Table 1: 10). The grid step is rounded
        to whole nanoseconds.
    n_fft : int
        Samples per Welch segment N_FFT (Table 1: 2048).
    n_avg : int
        Segments averaged by the paper's sliding window, N_avg (Table 1: 8); for ``gateway`` the
        number of segments after which a window counts as steady.
    overlap : float
        Segment overlap mu as a fraction (Table 1: 0.75).
    omega_min_rad_s, omega_max_rad_s : float
        The frequency band of the estimate (Welch bins inside it; clipped to the RAO table).
    publish_period_s : float
        An estimate every this many seconds of data, at whole multiples of it (``math.inf``:
        only on request, :meth:`MotionRaoEstimator.estimate`).
    max_gap_s : float
        Input gaps up to this long are bridged by linear interpolation; longer gaps end the
        record (a restart, never zeros).
    heading_tol_deg : float
        A heading further than this from the start of the window is a heading change (gateway:
        a new window; paper: the window is not steady).
    sign_rule : {'rao', 'paper'}
        Port/starboard and head/following by the RAO-predicted signs (module docstring) or by
        the paper's fixed rules (12) and (24). ``gateway`` always uses ``'rao'``.
    sign_z : float
        A measured Gamma (eq. 11) counts when it exceeds this many standard deviations.
    sign_robust : float
        A predicted Gamma counts when ``|int Im R| >= sign_robust * int |Im R|``.
    paper_dir_step_deg : float
        Direction grid of the paper method, 0..180 (paper: 10 deg, N_beta = 19).
    gain_fraction : float
        Paper gains ``h_ij = gain_fraction * 2 / max_{w,k} |X_i conj(X_j)|`` (eq. 25 and the
        conservative choice below it); < 1 satisfies (25) everywhere.
    tolerance : float
        Relative stopping tolerance of eq. 6: ``eps_ij = tolerance * sum_w |R_ij(w)|``.
    max_iter : int
        Upper bound on the iterations of eq. 5.
    dir_step_deg : float
        Direction grid of the gateway method over the full circle.
    memory_s : float
        e-folding time of the weight of old data (gateway); ``math.inf`` keeps everything.
    rao_floor : float
        Heave RAO magnitude (m/m) below which the heave spectrum is not inverted (gateway).
    tail_exponent : float or None
        Exponent n of the ``omega^-n`` tail fitted above the last inverted bin and beyond the
        band (gateway); None for no tail.
    peak : {'lobe', 'parabola', 'argmax'}
        Peak frequency of the gateway method: ``'argmax'`` is eq. 14b (the paper method always
        uses it); ``'parabola'`` refines it by a parabola through three bins; ``'lobe'``
        (default) is the S^4-weighted mean frequency of the peak's lobe (the contiguous bins
        around the maximum above half of it; after Young 1995), much less sensitive to the
        sampling scatter of single bins on a flat-topped peak, at a bias of about +1 % of wp
        for gamma 3.3 and +4 % for Pierson-Moskowitz.
    reset_z : float
        Drop the memory when the current window's Hs differs from the memory's by more than
        this many standard deviations of ln m0.
    reset_dir_deg, reset_misfit : float
        ... or when the directions differ by more than ``reset_dir_deg`` and the memory's
        direction leaves more than ``reset_misfit`` (fraction) of the current window's
        cross-spectral energy unexplained beyond the current window's own best.
    local_misfit : float or None
        Gateway: at a frequency where the fitted direction leaves more than this fraction of
        the frequency's cross-spectral energy unexplained beyond the frequency's own best
        direction (a short-crested or multi-modal sea), the heave spectrum there is inverted
        at that best direction instead; None keeps the single direction throughout.
    rao_rel_floor : float
        Gateway: the heave spectrum is not inverted where the heave RAO of the direction used
        is below this fraction of its largest value over all directions at that frequency
        (0 to invert wherever ``rao_floor`` allows).
    change_scales : int
        The change test compares the last ``n_avg * 2**j`` segments, j = 0 .. change_scales - 1
        (563 s to 1 h with Table 1's values), with everything before them: a large change is
        seen after one record, a small one after a longer one.
    """

    method: Literal["gateway", "paper"] = "gateway"
    fs_hz: float = 10.0
    n_fft: int = 2048
    n_avg: int = 8
    overlap: float = 0.75
    omega_min_rad_s: float = 0.2
    omega_max_rad_s: float = 2.0
    publish_period_s: float = 10.0
    max_gap_s: float = 0.5
    heading_tol_deg: float = 5.0
    sign_rule: Literal["rao", "paper"] = "rao"
    sign_z: float = 3.0
    sign_robust: float = 0.2
    paper_dir_step_deg: float = 10.0
    gain_fraction: float = 0.5
    tolerance: float = 1e-2
    max_iter: int = 10_000
    dir_step_deg: float = 1.0
    memory_s: float = 7200.0
    rao_floor: float = 0.1
    tail_exponent: float | None = 5.0
    peak: Literal["lobe", "parabola", "argmax"] = "lobe"
    reset_z: float = 4.0
    reset_dir_deg: float = 30.0
    reset_misfit: float = 0.1
    change_scales: int = 4
    local_misfit: float | None = 0.2
    rao_rel_floor: float = 0.4

    def __post_init__(self) -> None:
        if self.method not in ("gateway", "paper"):
            raise ValueError(f"method must be 'gateway' or 'paper', got {self.method!r}")
        if self.sign_rule not in ("rao", "paper"):
            raise ValueError(f"sign_rule must be 'rao' or 'paper', got {self.sign_rule!r}")
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ValueError("fs_hz must be > 0")
        if self.n_fft < 16 or self.n_avg < 1:
            raise ValueError("need n_fft >= 16 and n_avg >= 1")
        if not 0.0 <= self.overlap < 1.0:
            raise ValueError("overlap must be in [0, 1)")
        if self.hop < 1:
            raise ValueError("overlap leaves no hop between segments")
        if not 0 < self.omega_min_rad_s < self.omega_max_rad_s:
            raise ValueError("need 0 < omega_min_rad_s < omega_max_rad_s")
        if self.omega_max_rad_s > math.pi * self.fs_hz:
            raise ValueError("omega_max_rad_s is above the Nyquist frequency")
        if not self.publish_period_s > 0:
            raise ValueError("publish_period_s must be > 0 (math.inf: on request only)")
        if not self.max_gap_s >= 0 or not self.heading_tol_deg > 0:
            raise ValueError("need max_gap_s >= 0 and heading_tol_deg > 0")
        if not self.gain_fraction > 0 or not self.tolerance > 0 or self.max_iter < 1:
            raise ValueError("need gain_fraction > 0, tolerance > 0, max_iter >= 1")
        for name in ("paper_dir_step_deg", "dir_step_deg"):
            step = getattr(self, name)
            if not (0 < step <= 90):
                raise ValueError(f"{name} must be in (0, 90]")
        if abs(180.0 / self.paper_dir_step_deg - round(180.0 / self.paper_dir_step_deg)) > 1e-9:
            raise ValueError("paper_dir_step_deg must divide 180")
        if abs(360.0 / self.dir_step_deg - round(360.0 / self.dir_step_deg)) > 1e-9:
            raise ValueError("dir_step_deg must divide 360")
        if self.change_scales < 1:
            raise ValueError("change_scales must be >= 1")
        if not 0 <= self.rao_rel_floor <= 1:
            raise ValueError("rao_rel_floor must be in [0, 1]")
        if self.local_misfit is not None and not self.local_misfit >= 0:
            raise ValueError("local_misfit must be >= 0 (or None)")
        if not self.memory_s > 0 or not self.rao_floor >= 0:
            raise ValueError("need memory_s > 0 and rao_floor >= 0")
        if self.tail_exponent is not None and not self.tail_exponent > 1:
            raise ValueError("tail_exponent must be > 1 (or None)")
        if self.peak not in ("lobe", "parabola", "argmax"):
            raise ValueError(f"peak must be 'lobe', 'parabola' or 'argmax', got {self.peak!r}")
        if not (self.sign_z >= 0 and 0 <= self.sign_robust <= 1 and self.reset_z > 0):
            raise ValueError("need sign_z >= 0, 0 <= sign_robust <= 1, reset_z > 0")

    @property
    def hop(self) -> int:
        """Samples between the starts of consecutive Welch segments."""
        return round(self.n_fft * (1.0 - self.overlap))

    @property
    def dt_ns(self) -> int:
        """Grid step, ns."""
        return round(1e9 / self.fs_hz)

    @property
    def record_samples(self) -> int:
        """Samples spanned by ``n_avg`` overlapping segments: N_FFT + (N_avg - 1) hop."""
        return self.n_fft + (self.n_avg - 1) * self.hop

    @property
    def record_s(self) -> float:
        """The span of ``n_avg`` segments, s (563.2 s for Table 1): the steady-window length."""
        return self.record_samples * self.dt_ns * 1e-9

    @property
    def t_tr_s(self) -> float:
        """The paper's transient time T_tr (eq. 23), s (409.6 s for Table 1)."""
        return self.n_fft / self.fs_hz * (1.0 - self.overlap) * self.n_avg  # eq. 23


@dataclass(frozen=True, eq=False)
class WaveEstimate:
    """One sea-state estimate: the fields of ``/waves/motion_rao`` and how it was made.

    Attributes
    ----------
    hs_m : float
        Significant wave height 4 sqrt(m0) (eq. 14a).
    tp_s, wp_rad_s : float
        Peak period and frequency, Tp = 2 pi / wp (eq. 14b).
    rel_dir_deg : float
        beta: propagation direction relative to the heading, (-180, 180], 180 head sea, (0, 180)
        waves from port.
    dir_to_deg, dir_from_deg : float
        True propagation direction Theta = beta + heading, [0, 360), and Theta + 180.
    omega_rad_s, spectrum_m2_s : ndarray
        The point-wise wave spectrum S(w), m^2 s / rad, on the Welch bins of the band.
    window_start_ns, window_end_ns : int
        Span of the data the estimate rests on (gateway: including its memory, whose weights
        decay with ``memory_s``), on the caller's clock.
    steady : bool
        The current window holds at least ``n_avg`` segments of gap-free data at one heading
        (the paper's steady state after T_tr).
    heading_deg : float
        The heading the relative direction refers to.
    method : str
        ``'paper'``, ``'paper+rao-sign'`` or ``'gateway'``.
    misfit : float
        Gateway: the fraction of the cross-spectral energy the fitted model leaves unexplained
        (0 = perfect); paper: the variance of the Hs matrix column (10) over its mean squared.
    confidence : float
        1 - (criterion at the estimate) / (best criterion at least 30 deg away), in [0, 1]:
        how clearly the direction stands out.
    n_windows : int
        Welch segments the estimate rests on (gateway: their decayed weight, rounded).
    """

    hs_m: float
    tp_s: float
    wp_rad_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    omega_rad_s: FloatArray
    spectrum_m2_s: FloatArray
    window_start_ns: int
    window_end_ns: int
    steady: bool
    heading_deg: float
    method: str
    misfit: float
    confidence: float
    n_windows: int

    def to_message(self) -> dict[str, Any]:
        """The JSON-ready ``/waves/motion_rao`` message (non-finite numbers become null)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "hs_m": num(self.hs_m),
            "tp_s": num(self.tp_s),
            "wp_rad_s": num(self.wp_rad_s),
            "rel_dir_deg": num(self.rel_dir_deg),
            "dir_to_deg": num(self.dir_to_deg),
            "dir_from_deg": num(self.dir_from_deg),
            "omega_rad_s": [float(w) for w in self.omega_rad_s],
            "spectrum_m2_s": [num(float(s)) for s in self.spectrum_m2_s],
            "window_start_ns": int(self.window_start_ns),
            "window_end_ns": int(self.window_end_ns),
            "steady": bool(self.steady),
            "heading_deg": num(self.heading_deg),
            "method": self.method,
            "misfit": num(self.misfit),
            "confidence": num(self.confidence),
            "n_windows": int(self.n_windows),
        }


# ---------------------------------------------------------------------------------------------
# Small helpers
# ---------------------------------------------------------------------------------------------


def _wrap180(deg: ArrayLike) -> FloatArray:
    """Wrap to (-180, 180]."""
    w = np.mod(np.asarray(deg, dtype=np.float64) + 180.0, 360.0) - 180.0
    return np.asarray(np.where(w == -180.0, 180.0, w), dtype=np.float64)


def _w180(deg: float) -> float:
    return float(_wrap180(deg))


def _circmean_deg(deg: FloatArray) -> float:
    r = np.radians(deg)
    return float(np.degrees(math.atan2(float(np.sin(r).sum()), float(np.cos(r).sum()))) % 360.0)


def mirror_images(beta_deg: float) -> FloatArray:
    """The mirror images of a relative direction: beta, -beta, 180 - beta, beta - 180.

    Port/starboard (``-beta``) and head/following (``180 - beta``) mirrors and their
    combination, wrapped to (-180, 180], duplicates removed, ``beta`` first.
    """
    b = _w180(beta_deg)
    out: list[float] = []
    for x in (b, -b, 180.0 - b, b - 180.0):
        v = _w180(x)
        if all(abs(_w180(v - o)) > 1e-9 for o in out):
            out.append(v)
    return np.asarray(out, dtype=np.float64)


def check_rao(rao: RaoTable, params: MotionRaoParams) -> float:
    """Check that a table can serve the estimator; return the usable upper band limit.

    The readers of :mod:`gateway.rao` check the file; this checks the fit to the estimator:
    the table's frequencies must reach into the band (above its last frequency the table
    extrapolates to zero, which cannot be inverted: the band is clipped there), heave must
    respond somewhere in the band, and a table computed for forward speed is accepted with a
    warning (the method assumes encounter = wave frequency, DP, [1]_ section 2).

    Raises
    ------
    ValueError
        No table frequency inside the band, or heave zero throughout it.
    """
    w = rao.omega_rad_s
    hi = min(params.omega_max_rad_s, float(w[-1]))
    if hi <= params.omega_min_rad_s:
        raise ValueError(
            f"RAO table {rao.source!r} ends at {w[-1]:g} rad/s, below the band "
            f"{params.omega_min_rad_s:g}..{params.omega_max_rad_s:g} rad/s"
        )
    band = np.linspace(params.omega_min_rad_s, hi, 32)
    if not np.any(np.abs(rao.interp("heave", band[:, None], rao.beta_deg[None, :])) > 0):
        raise ValueError(f"RAO table {rao.source!r}: heave is zero throughout the band")
    if rao.speed_m_s != 0.0:
        warnings.warn(
            f"RAO table {rao.source!r} is for {rao.speed_m_s:g} m/s: the motion-RAO estimator "
            "assumes zero speed (encounter frequency = wave frequency)",
            stacklevel=3,
        )
    return hi


# ---------------------------------------------------------------------------------------------
# Welch cross-spectra (eqs. 1-3)
# ---------------------------------------------------------------------------------------------


class _Welch:
    """Segment FFTs on the band's bins and the cross-spectral matrix, per rad/s."""

    def __init__(self, params: MotionRaoParams, omega_hi: float) -> None:
        n = params.n_fft
        self.n_fft = n
        self.hop = params.hop
        # periodic Hann, as scipy.signal.get_window("hann", n) and scipy.signal.csd's default
        self.window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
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
        self.enbw = n * w2 / float(np.sum(self.window)) ** 2

    def ffts(self, x: FloatArray) -> ComplexArray:
        """FFTs on the band bins of every full segment of ``x`` (3, m): shape (3, nseg, nb)."""
        m = x.shape[1]
        nseg = 0 if m < self.n_fft else (m - self.n_fft) // self.hop + 1
        if nseg == 0:
            return np.zeros((x.shape[0], 0, self.idx.size), dtype=np.complex128)
        frames = np.lib.stride_tricks.sliding_window_view(x, self.n_fft, axis=1)[
            :, : (nseg - 1) * self.hop + 1 : self.hop
        ]
        frames = frames - frames.mean(axis=2, keepdims=True)  # detrend 'constant' per segment
        spec = np.fft.rfft(frames * self.window, axis=2)
        return np.asarray(spec[:, :, self.idx], dtype=np.complex128)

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
    w = _Welch(p, p.omega_max_rad_s)
    f = w.ffts(arr)
    n = f.shape[1]
    if n == 0:
        raise ValueError(f"need at least n_fft = {p.n_fft} samples")
    return w.omega, w.cross(f) / n, n


# ---------------------------------------------------------------------------------------------
# The iteration (5)-(6): literal and closed form
# ---------------------------------------------------------------------------------------------


def gain_bounds(a: ArrayLike) -> FloatArray:
    """The conservative gain bound of eq. 25, ``2 / max_{w,k} a_ij`` for each pair.

    Parameters
    ----------
    a : array_like, shape (6, n_beta, n_omega)
        ``|X_i(w, k) conj(X_j(w, k))|``.

    Returns
    -------
    ndarray, shape (6,)
        inf where a pair's RAO product is zero everywhere.
    """
    arr = np.asarray(a, dtype=np.float64)
    mx = arr.reshape(arr.shape[0], -1).max(axis=1)
    with np.errstate(divide="ignore"):
        return np.asarray(np.where(mx > 0, 2.0 / mx, np.inf), dtype=np.float64)


def _prep(
    r_abs: ArrayLike, a: ArrayLike, h: ArrayLike, eps: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    aa = np.asarray(a, dtype=np.float64)
    rr = np.broadcast_to(np.asarray(r_abs, dtype=np.float64)[:, None, :], aa.shape)
    hh = np.broadcast_to(np.asarray(h, dtype=np.float64).reshape(-1, 1, 1), aa.shape)
    ee = np.broadcast_to(np.asarray(eps, dtype=np.float64).reshape(aa.shape[0], -1), aa.shape[:2])
    return rr, aa, hh, ee


def iterate_candidates(
    r_abs: ArrayLike, a: ArrayLike, h: ArrayLike, eps: ArrayLike, max_iter: int
) -> tuple[FloatArray, IntArray, NDArray[np.bool_]]:
    """The paper's iteration (5) with the stopping rule (6), literally, all pairs at once.

    Parameters
    ----------
    r_abs : array_like, shape (6, n_omega)
        Measured ``|R_ij(w)|`` (eqs. 2-3).
    a : array_like, shape (6, n_beta, n_omega)
        ``|X_i(w, k) conj(X_j(w, k))|``.
    h : array_like, shape (6,)
        Gains h_ij.
    eps : array_like, shape (6,) or (6, n_beta)
        Tolerances epsilon_ij.
    max_iter : int

    Returns
    -------
    s : ndarray, shape (6, n_beta, n_omega)
        The candidates S_ij(w, k) (eq. 7) when each (ij, k) stopped.
    n : ndarray of int, shape (6, n_beta)
        Updates (5c) applied before (6) held (``max_iter`` if it never did).
    converged : ndarray of bool, shape (6, n_beta)
    """
    rr, aa, hh, ee = _prep(r_abs, a, h, eps)
    s = np.zeros(aa.shape)
    n = np.zeros(aa.shape[:2], dtype=np.int64)
    done = np.zeros(aa.shape[:2], dtype=bool)
    for _ in range(max_iter + 1):
        r_hat = aa * s  # eq. 5a
        r_tilde = rr - r_hat  # eq. 5b
        stop = np.abs(r_tilde).sum(axis=2) <= ee  # eq. 6
        done |= stop
        if done.all():
            break
        active = ~done
        if not np.any(n[active] < max_iter):
            break
        upd = active & (n < max_iter)
        s = np.where(upd[:, :, None], s + hh * r_tilde, s)  # eq. 5c (with the error R~)
        n = n + upd
    return s, n, done


def solve_candidates(
    r_abs: ArrayLike, a: ArrayLike, h: ArrayLike, eps: ArrayLike, max_iter: int
) -> tuple[FloatArray, IntArray, NDArray[np.bool_]]:
    """The same result as :func:`iterate_candidates`, in closed form.

    After n updates ``S_n = |R| (1 - q^n) / a`` and the residual (5b) is ``|R| q^n`` with
    ``q = 1 - h a`` (eq. 19). The residual sum ``f(n) = sum_w |R| |q|^n`` of (6) is convex in
    n, so the first n with ``f(n) <= eps`` is found by two bisections (where f stops
    decreasing, then where it crosses eps): about 2 log2(max_iter) evaluations instead of up
    to ``max_iter`` steps. Where ``0 < h a < 2`` everywhere (eq. 25) f decreases to 0 and the
    candidates tend to ``|R| / a``; where ``h a > 2`` f grows and the iteration diverges.
    """
    rr, aa, hh, ee = _prep(r_abs, a, h, eps)
    q = 1.0 - hh * aa
    aq = np.abs(q)
    zero_q = aq == 0.0
    with np.errstate(divide="ignore"):
        log_q = np.log(np.where(zero_q, 1.0, aq))

    def resid(n: IntArray) -> FloatArray:
        nn = n[:, :, None].astype(np.float64)
        with np.errstate(over="ignore"):
            pw = np.where(zero_q, (nn == 0).astype(np.float64), np.exp(nn * log_q))
        return np.asarray(np.sum(rr * pw, axis=2), dtype=np.float64)

    def bisect(pred: Any, lo: IntArray, hi: IntArray) -> IntArray:
        # first n in [lo, hi] with pred(n) true, pred monotone false -> true; hi if none
        lo, hi = lo.copy(), hi.copy()
        while np.any(lo < hi):
            mid = (lo + hi) // 2
            ok = pred(mid)
            hi = np.where(ok, mid, hi)
            lo = np.where(ok, lo, mid + 1)
        return lo

    zero = np.zeros(aa.shape[:2], dtype=np.int64)
    top = np.full(aa.shape[:2], int(max_iter), dtype=np.int64)
    # where f stops decreasing (f convex: f(n + 1) >= f(n) is monotone in n); f never grows
    # where |q| <= 1 at every frequency (eq. 25 holds)
    grows = np.any(aq > 1.0, axis=2)
    n_min = top
    if np.any(grows):
        n_min = np.where(
            grows, bisect(lambda n: resid(np.minimum(n + 1, top)) >= resid(n), zero, top), top
        )
    ok = resid(n_min) <= ee
    n_first = bisect(lambda n: resid(n) <= ee, zero, n_min)
    n = np.where(ok, n_first, top)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        qn = q ** n[:, :, None]
        small = aa <= 1e-300
        s = np.where(small, rr * hh * n[:, :, None], rr * (1.0 - qn) / np.where(small, 1.0, aa))
    return np.asarray(s, dtype=np.float64), n, ok


# ---------------------------------------------------------------------------------------------
# Gamma (eq. 11): measured, with its sampling error, and predicted from the RAOs
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Gamma:
    """Measured Gamma_zphi, Gamma_ztheta (eq. 11) and their standard deviations."""

    value: FloatArray  # (2,)
    sigma: FloatArray  # (2,)


def _gamma_measured(c: ComplexArray, k_eff: float, welch: _Welch) -> _Gamma:
    """Gamma_ij = int Im R_ij dw for (z, phi) and (z, theta), with the Welch sampling error.

    Var(Im C_ij) = (C_ii C_jj - Re^2 C_ij + Im^2 C_ij) / (2 K_eff) per bin (Bendat & Piersol
    2010, ch. 9, valid at any coherence); the sum over bins counts the window's equivalent
    noise bandwidth.
    """
    vals, sig = [], []
    dw = welch.d_omega
    for i, j in _SIGN_PAIRS:
        cij = c[i, j]
        var = (c[i, i].real * c[j, j].real - cij.real**2 + cij.imag**2) / (2.0 * max(k_eff, 1e-9))
        vals.append(float(np.sum(cij.imag)) * dw)  # eq. 11
        sig.append(math.sqrt(max(float(np.sum(np.maximum(var, 0.0))), 0.0) * welch.enbw) * dw)
    return _Gamma(np.asarray(vals), np.asarray(sig))


def _sign_votes(
    gamma: _Gamma,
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


# ---------------------------------------------------------------------------------------------
# Spectrum post-processing (eqs. 13-14)
# ---------------------------------------------------------------------------------------------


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


def _finish_spectrum(
    omega: FloatArray,
    s: FloatArray,
    valid: NDArray[np.bool_],
    d_omega: float,
    tail_exponent: float | None,
    peak: str,
) -> tuple[FloatArray, float, float]:
    """Fill bins that were not inverted, add the tail, return (spectrum, Hs, wp)."""
    n = omega.size
    if not np.any(valid):
        return np.zeros(n), math.nan, math.nan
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
    return out, 4.0 * math.sqrt(max(m0, 0.0)), _peak(omega, out, ip, peak, d_omega)


# ---------------------------------------------------------------------------------------------
# The paper's method (sections 3 and 5)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _PaperResult:
    beta: float
    spectrum: FloatArray
    hs: float
    wp: float
    misfit: float
    confidence: float


class _PaperSolver:
    """Candidates on the 0..180 grid, min-variance direction, sign rules, Hs and Tp."""

    def __init__(self, rao: RaoTable, welch: _Welch, params: MotionRaoParams) -> None:
        self.p = params
        self.rao = rao
        self.welch = welch
        n_beta = round(180.0 / params.paper_dir_step_deg) + 1
        self.beta = np.linspace(0.0, 180.0, n_beta)
        w = welch.omega
        # RAOs on the full circle at the same step (the mirror images of a grid direction are
        # grid directions); the candidates use the half 0..180, as the paper
        self.beta_full = np.linspace(-180.0, 180.0, 2 * n_beta - 1)
        self.h_full = np.stack([rao.interp(d, w[None, :], self.beta_full[:, None])
                                for d in ("heave", "roll", "pitch")])
        h = self.h_full[:, n_beta - 1:]  # 0..180, (3, n_beta, n_omega)
        g = h[_PI] * np.conj(h[_PJ])  # X_i conj(X_j), (6, n_beta, n_omega)
        self.a = np.abs(g)  # eq. 2 without S
        self.gain = params.gain_fraction * gain_bounds(self.a)  # eq. 25
        self.gain = np.where(np.isfinite(self.gain), self.gain, 0.0)

    def solve(self, c: ComplexArray, k_eff: float) -> _PaperResult:
        p, dw = self.p, self.welch.d_omega
        r_abs = np.abs(c[_PI, _PJ])  # eqs. 2-3, (6, n_omega)
        eps = p.tolerance * r_abs.sum(axis=1)  # eq. 6 (relative)
        s, _n, _ok = solve_candidates(r_abs, self.a, self.gain, eps, p.max_iter)  # eqs. 5-7
        hmat = 4.0 * np.sqrt(np.maximum(s.sum(axis=2) * dw, 0.0))  # eqs. 8-9, (6, n_beta)
        var = hmat.var(axis=0)
        k = int(np.argmin(var))  # eq. 10
        alpha = float(self.beta[k])
        far = np.abs(self.beta - alpha) >= 30.0
        confidence = 0.0
        if np.any(far):
            vmin = float(var[far].min())
            confidence = float(np.clip(1.0 - var[k] / vmin, 0.0, 1.0)) if vmin > 0 else 0.0
        mean2 = float(hmat[:, k].mean()) ** 2
        misfit = float(var[k]) / mean2 if mean2 > 0 else math.nan
        gamma = _gamma_measured(c, k_eff, self.welch)
        if p.sign_rule == "paper":
            beta = self._paper_signs(alpha, gamma)
        else:
            beta = self._rao_signs(alpha, s, gamma)
        kk = int(np.argmin(np.abs(self.beta - abs(beta))))
        spec = np.maximum(s[0, kk], 0.0)  # eq. 13: the heave candidate
        ip = int(np.argmax(spec))
        hs = 4.0 * math.sqrt(float(spec.sum()) * dw)  # eq. 14a
        wp = float(self.welch.omega[ip])  # eq. 14b
        return _PaperResult(beta, spec, hs, wp, misfit, confidence)

    @staticmethod
    def _paper_signs(alpha: float, gamma: _Gamma) -> float:
        """Eqs. 24 then 12, literally, in the paper's convention (R_ij = X_i conj X_j)."""
        g_zphi, g_ztheta = float(gamma.value[0]), float(gamma.value[1])
        if (g_ztheta > 0 and alpha < 90.0) or (g_ztheta < 0 and alpha > 90.0):
            alpha = 180.0 - alpha  # eq. 24: head [90, 180] if Gamma_ztheta > 0, else following
        return alpha if g_zphi >= 0 else -alpha  # eq. 12: port if Gamma_zphi >= 0

    def _rao_signs(self, alpha: float, s: FloatArray, gamma: _Gamma) -> float:
        """The mirror image of alpha whose RAO-predicted Gamma signs match the measured."""
        images = mirror_images(alpha)
        pred = np.zeros((2, images.size))
        absint = np.zeros((2, images.size))
        for m, b in enumerate(images):
            k = int(np.argmin(np.abs(self.beta - abs(b))))
            cand = np.maximum(s[0, k], 0.0)  # the candidate spectrum at that image
            h = self.h_full[:, int(np.argmin(np.abs(self.beta_full - b)))]
            for q, (i, j) in enumerate(_SIGN_PAIRS):
                im = np.imag(h[i] * np.conj(h[j])) * cand  # predicted Im R_ij (eq. 1)
                pred[q, m] = float(im.sum()) * self.welch.d_omega  # eq. 11
                absint[q, m] = float(np.abs(im).sum()) * self.welch.d_omega
        # a decision has to be made: all the evidence counts, significant or not
        score = _sign_votes(gamma, pred, absint, self.p, threshold=False).sum(axis=0)
        return float(images[int(np.argmax(score))])


# ---------------------------------------------------------------------------------------------
# The gateway method: least squares over the full circle, across windows
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Model:
    """The RAOs at one heading on the Theta grid: H (3, n_theta, n_omega) and derived."""

    heading: float
    h: ComplexArray
    g: ComplexArray  # (6, n_theta, n_omega): H_i conj(H_j)
    a_unit: FloatArray  # sum_p w_p |G_p|^2
    hz2: FloatArray  # |H_z|^2


@dataclass(frozen=True, eq=False)
class _Stats:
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

    def decayed(self, t_ns: int, memory_s: float) -> _Stats:
        f = math.exp(-max(t_ns - self.t_ns, 0) * 1e-9 / memory_s) if math.isfinite(
            memory_s) else 1.0
        return _Stats(self.k * f, self.a * f, self.b * f, self.e * f, self.ha * f, self.hb * f,
                      self.j * f, t_ns, self.start_ns)

    def plus(self, o: _Stats) -> _Stats:
        return _Stats(self.k + o.k, self.a + o.a, self.b + o.b, self.e + o.e, self.ha + o.ha,
                      self.hb + o.hb, self.j + o.j, max(self.t_ns, o.t_ns),
                      min(self.start_ns, o.start_ns))


@dataclass(frozen=True)
class _Fit:
    theta: float
    misfit: float
    confidence: float
    spectrum: FloatArray
    hs: float
    wp: float
    m0: float


class _GatewaySolver:
    def __init__(self, rao: RaoTable, welch: _Welch, params: MotionRaoParams) -> None:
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
        self.weights = _MULT / (scale[_PI] * scale[_PJ]) ** 2
        self._cache: _Model | None = None

    def model(self, heading: float) -> _Model:
        c = self._cache
        if c is not None and abs(_w180(c.heading - heading)) < 0.25:
            return c
        beta = _wrap180(self.theta - heading)
        w = self.welch.omega
        h = np.stack([self.rao.interp(d, w[None, :], beta[:, None]) for d in ("heave", "roll",
                                                                               "pitch")])
        g = h[_PI] * np.conj(h[_PJ])
        a_unit = np.einsum("p,ptw->tw", self.weights, np.abs(g) ** 2)
        m = _Model(heading, h, g, a_unit, np.abs(h[0]) ** 2)
        self._cache = m
        return m

    def stats(self, c: ComplexArray, k: float, m: _Model, t_ns: int, start_ns: int) -> _Stats:
        cp = c[_PI, _PJ]  # (6, n_omega)
        b = np.einsum("p,ptw->tw", self.weights, (np.conj(m.g) * cp[:, None, :]).real)
        e = np.einsum("p,pw->w", self.weights, np.abs(cp) ** 2)
        czz = c[0, 0].real
        a, b, e = k * m.a_unit, k * b, k * e
        j, _s = self.criterion(a, b, e)
        return _Stats(k, a, b, e, k * m.hz2**2, k * m.hz2 * czz[None, :], j, t_ns, start_ns)

    @staticmethod
    def criterion(a: FloatArray, b: FloatArray, e: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Misfit J(Theta) of all six pairs, ``min_S sum_w ||C - G S||^2`` with S >= 0, and the
        least-squares spectrum S(Theta, w) of each direction (closed form per frequency)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(a > 0, np.maximum(b / np.where(a > 0, a, 1.0), 0.0), 0.0)
        j = np.sum(e[None, :] - 2.0 * s * b + s * s * a, axis=1)
        return np.asarray(j, dtype=np.float64), np.asarray(s, dtype=np.float64)

    def fit(self, st: _Stats, gate: tuple[_Gamma, _Model, _Stats] | None) -> _Fit:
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
            votes = _sign_votes(gamma, pred, absint, p)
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
        dist = np.abs(_wrap180(self.theta - theta))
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
        spec, hs, wp = _finish_spectrum(welch.omega, np.maximum(s, 0.0), valid, dw,
                                        p.tail_exponent, p.peak)
        return _Fit(theta, misfit, confidence, spec, hs, wp, (hs / 4.0) ** 2)

    def _local_direction(self, st: _Stats, k: int, ha: FloatArray, hb: FloatArray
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
        paper's per-frequency view, [1]_ eq. 7: each frequency has its own direction).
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

    def m0_log_var(self, fit: _Fit, k: float) -> float:
        """Sampling variance of ln m0 from a record of k segments: (2 pi / T) int S^2 / m0^2
        (the variance of a variance estimate, Bendat & Piersol 2010, ch. 8), T = k hop / F_s."""
        if not (fit.m0 > 0 and k > 0):
            return math.inf
        t = k * self.welch.hop * self.p.dt_ns * 1e-9
        return 2.0 * math.pi / t * float(np.sum(fit.spectrum**2)) * self.welch.d_omega / fit.m0**2


# ---------------------------------------------------------------------------------------------
# Resampling to the uniform grid, gaps
# ---------------------------------------------------------------------------------------------


class _Resampler:
    """Linear interpolation of (heave, roll, pitch, heading) onto ``k * dt_ns``.

    Grid points inside an interval between input samples longer than ``max_gap_ns`` are not
    produced (the consumer sees the jump in k). The heading is interpolated unwrapped.
    Non-finite samples are dropped, so a NaN run is a gap; samples not later than the previous
    one are dropped (counted in ``dropped``).
    """

    def __init__(self, dt_ns: int, max_gap_ns: int) -> None:
        self.dt = dt_ns
        self.max_gap = max_gap_ns
        self.dropped = 0
        self._t: int | None = None
        self._v: FloatArray | None = None

    def push(self, t_ns: IntArray, v: FloatArray) -> tuple[IntArray, FloatArray]:
        good = np.all(np.isfinite(v), axis=1)
        self.dropped += int(np.count_nonzero(~good))
        t, v = t_ns[good], v[good]
        if t.size:
            prev = np.maximum.accumulate(t)
            inc = np.ones(t.size, dtype=bool)
            inc[1:] = t[1:] > prev[:-1]
            if self._t is not None:
                inc &= t > self._t
            self.dropped += int(np.count_nonzero(~inc))
            t, v = t[inc], v[inc].copy()
        if t.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 4))
        if self._t is not None and self._v is not None:
            t = np.concatenate([[self._t], t])
            v = np.concatenate([self._v[None, :], v])
        # heading unwrapped along the samples (the carried sample is already unwrapped)
        v[1:, 3] = v[0, 3] + np.cumsum(_wrap180(np.diff(v[:, 3])))
        first = self._t is None
        self._t, self._v = int(t[-1]), v[-1].copy()
        dt = self.dt
        fl = t // dt
        # grid points in each interval (t_j, t_j+1]: all of them where the interval is short
        # enough to bridge, only an end point lying exactly on the grid where it is not (a gap
        # never produces grid points: a year-long gap costs nothing)
        span = np.diff(t)
        small = span <= self.max_gap
        cnt = np.where(small, fl[1:] - fl[:-1], (t[1:] % dt == 0).astype(np.int64))
        start = np.where(small, fl[:-1] + 1, fl[1:])
        j = np.repeat(np.arange(t.size - 1), cnt)
        off = np.arange(j.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        ks = (start[j] + off).astype(np.int64)
        if first and t[0] % dt == 0:  # the very first sample, on the grid
            ks = np.concatenate([[t[0] // dt], ks]).astype(np.int64)
            j = np.concatenate([[0], j]) if t.size > 1 else np.zeros(1, dtype=np.int64)
        if ks.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 4))
        if t.size == 1:  # only the first sample, on the grid
            vals = v[:1].copy()
        else:
            g = ks * dt
            f = np.clip((g - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)[:, None]
            vals = v[j] + f * (v[j + 1] - v[j])
        vals[:, 3] = np.mod(vals[:, 3], 360.0)
        return ks, np.asarray(vals, dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# The online estimator
# ---------------------------------------------------------------------------------------------


class MotionRaoEstimator:
    """Online sea-state estimator from heave, roll and pitch (module docstring).

    Parameters
    ----------
    rao : RaoTable
        The vessel's motion transfer functions at the reference point (gateway convention).
    params : MotionRaoParams, optional

    Attributes
    ----------
    resets : int
        How often the change test dropped the memory (gateway).

    Examples
    --------
    >>> from gateway.rao import read_rao_csv
    >>> est = MotionRaoEstimator(read_rao_csv("config/rao/research_vessel_30m.csv"))
    >>> for e in est.update(t_ns, heave_m, roll_deg, pitch_deg, heading_deg):  # doctest: +SKIP
    ...     publish("/waves/motion_rao", e.to_message())
    """

    def __init__(self, rao: RaoTable, params: MotionRaoParams | None = None) -> None:
        self.rao = rao
        self.params = p = params or MotionRaoParams()
        self._welch = _Welch(p, check_rao(rao, p))
        self._paper = _PaperSolver(rao, self._welch, p) if p.method == "paper" else None
        self._gw = _GatewaySolver(rao, self._welch, p) if p.method == "gateway" else None
        self._period = (
            max(1, round(p.publish_period_s * 1e9 / p.dt_ns))
            if math.isfinite(p.publish_period_s)
            else 0
        )
        self.reset()

    @property
    def omega_rad_s(self) -> FloatArray:
        """The frequencies of the published spectra."""
        return self._welch.omega

    @property
    def dropped_samples(self) -> int:
        """Input samples dropped: non-finite values, times not after the previous sample."""
        return self._rs.dropped

    @property
    def method_name(self) -> str:
        """``'paper'``, ``'paper+rao-sign'`` or ``'gateway'`` (``WaveEstimate.method``)."""
        p = self.params
        if p.method == "paper":
            return "paper" if p.sign_rule == "paper" else "paper+rao-sign"
        return "gateway"

    @property
    def publish_period_ns(self) -> int:
        """Time between publish boundaries (0: never publishes). An estimate can only come out
        once a sample at or after the next boundary arrives, so a caller may hold samples back
        and hand them over together when one reaches a boundary, without changing anything."""
        return self._period * self.params.dt_ns

    def reset(self) -> None:
        """Forget everything: data, windows, memory."""
        p = self.params
        self._rs = _Resampler(p.dt_ns, round(p.max_gap_s * 1e9))
        self._last_k: int | None = None
        self._last_heading = math.nan
        # paper: the last record_samples gap-free grid samples (heave, roll, pitch, heading)
        self._pbuf = np.zeros((0, 4))
        self._pbuf_k0 = 0
        # gateway: the current window at one heading
        self._seg_ref: float | None = None
        self._seg_start_k = 0
        self._seg_sin = 0.0
        self._seg_cos = 0.0
        self._buf = np.zeros((0, 3))
        self._buf_k0 = 0
        self._cur_sum = np.zeros((3, 3, self._welch.omega.size), dtype=np.complex128)
        self._cur_k = 0.0
        self._cur_t_k = 0
        # the last n_avg segments' periodogram matrices of the current window (end index, P)
        self._recent: list[tuple[int, ComplexArray]] = []
        self._tested_k = -1
        self._mem: _Stats | None = None
        self.resets = 0  # how often the change test dropped what came before (diagnostics)

    # -- input ----------------------------------------------------------------------------------

    def update(
        self,
        t_ns: ArrayLike,
        heave_m: ArrayLike,
        roll_deg: ArrayLike,
        pitch_deg: ArrayLike,
        heading_deg: ArrayLike,
    ) -> list[WaveEstimate]:
        """Add samples; return the estimates whose publish times they reached.

        Parameters
        ----------
        t_ns : array_like of int, shape (n,)
            Sample times, ns (any clock, increasing; earlier samples are dropped).
        heave_m, roll_deg, pitch_deg, heading_deg : array_like, shape (n,)
            At the reference point, gateway convention. A non-finite value drops the sample.

        Returns
        -------
        list of WaveEstimate
            One per publish time (multiples of ``publish_period_s``) reached, made from the data
            up to it; may be empty.
        """
        t = np.atleast_1d(np.asarray(t_ns)).astype(np.int64)
        cols = [np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in
                (heave_m, roll_deg, pitch_deg, heading_deg)]
        if any(c.shape != t.shape for c in cols) or t.ndim != 1:
            raise ValueError("t_ns, heave_m, roll_deg, pitch_deg, heading_deg must be 1-D, "
                             "of equal length")
        ks, vals = self._rs.push(t, np.stack(cols, axis=1))
        return ingest_and_publish(ks, vals, self._period, self._ingest, self.estimate)

    def _ingest(self, ks: IntArray, vals: FloatArray) -> None:
        if ks.size == 0:
            return
        cuts = np.flatnonzero(np.diff(ks) != 1) + 1
        for kk, vv in zip(np.split(ks, cuts), np.split(vals, cuts), strict=True):
            if self._last_k is None or int(kk[0]) != self._last_k + 1:
                self._break(int(kk[0]))
            if self._paper is not None:
                self._pbuf = np.concatenate([self._pbuf, vv])[-self.params.record_samples:]
                self._pbuf_k0 = int(kk[-1]) - self._pbuf.shape[0] + 1
            else:
                self._ingest_gateway(kk, vv)
            self._last_k = int(kk[-1])
            self._last_heading = float(vv[-1, 3])

    def _break(self, k: int) -> None:
        """A gap (or the start): the record restarts at grid index k."""
        self._pbuf = np.zeros((0, 4))
        self._pbuf_k0 = k
        if self._gw is not None:
            self._end_window()
            self._seg_ref = None

    def _ingest_gateway(self, ks: IntArray, v: FloatArray) -> None:
        tol = self.params.heading_tol_deg
        i = 0
        while i < ks.size:
            if self._seg_ref is None:
                self._start_window(int(ks[i]), float(v[i, 3]))
            ref = self._seg_ref
            assert ref is not None
            over = np.flatnonzero(np.abs(_wrap180(v[i:, 3] - ref)) > tol)
            j = i + int(over[0]) if over.size else ks.size
            if j > i:
                self._append(ks[i:j], v[i:j])
            if j < ks.size:  # a heading change: a new window from sample j
                self._end_window()
                self._start_window(int(ks[j]), float(v[j, 3]))
            i = j

    def _start_window(self, k: int, heading: float) -> None:
        self._seg_ref = heading
        self._seg_start_k = k
        self._seg_sin = self._seg_cos = 0.0
        self._buf = np.zeros((0, 3))
        self._buf_k0 = k
        self._cur_sum = np.zeros_like(self._cur_sum)
        self._cur_k = 0.0
        self._cur_t_k = k
        self._recent = []

    def _append(self, ks: IntArray, v: FloatArray) -> None:
        r = np.radians(v[:, 3])
        self._seg_sin += float(np.sin(r).sum())
        self._seg_cos += float(np.cos(r).sum())
        if self._buf.shape[0] == 0:
            self._buf_k0 = int(ks[0])
        self._buf = np.concatenate([self._buf, v[:, :3]])
        w, p = self._welch, self.params
        f = w.ffts(self._buf.T)
        nseg = f.shape[1]
        if nseg == 0:
            return
        ends = self._buf_k0 + np.arange(nseg) * w.hop + w.n_fft - 1  # grid index of each end
        k_new = int(ends[-1])
        dt_s = p.dt_ns * 1e-9
        if math.isfinite(p.memory_s):
            wts = np.exp(-(k_new - ends) * dt_s / p.memory_s)
            old = math.exp(-(k_new - self._cur_t_k) * dt_s / p.memory_s)
        else:
            wts, old = np.ones(nseg), 1.0
        per_seg = np.einsum("isw,jsw->sijw", f, np.conj(f)) * w.scale  # (nseg, 3, 3, nb)
        self._cur_sum = self._cur_sum * old + np.einsum("s,sijw->ijw", wts, per_seg)
        self._cur_k = self._cur_k * old + float(wts.sum())
        self._cur_t_k = k_new
        self._recent.extend((int(e), per_seg[i]) for i, e in enumerate(ends))
        del self._recent[: -p.n_avg * 2 ** (p.change_scales - 1)]
        self._buf = self._buf[nseg * w.hop:]
        self._buf_k0 += nseg * w.hop

    def _seg_heading(self) -> float:
        if self._seg_sin == 0.0 and self._seg_cos == 0.0:
            return self._last_heading
        return math.degrees(math.atan2(self._seg_sin, self._seg_cos)) % 360.0

    def _cur_stats(self) -> _Stats | None:
        gw = self._gw
        if gw is None or self._cur_k <= 0:
            return None
        dt = self.params.dt_ns
        m = gw.model(self._seg_heading())
        return gw.stats(self._cur_sum / self._cur_k, self._cur_k, m, self._cur_t_k * dt,
                        self._seg_start_k * dt)

    def _end_window(self) -> None:
        """Move the current window into the memory (decayed sums of the earlier windows)."""
        st = self._cur_stats()
        if st is not None:
            mem = self._mem
            self._mem = st if mem is None else mem.decayed(st.t_ns, self.params.memory_s).plus(st)
        self._cur_k = 0.0
        self._cur_sum = np.zeros_like(self._cur_sum)

    # -- output ---------------------------------------------------------------------------------

    def estimate(self) -> WaveEstimate | None:
        """The estimate from the data up to the latest sample (None if there is too little)."""
        if self._last_k is None:
            return None
        return self._estimate_paper() if self._paper is not None else self._estimate_gateway()

    def _estimate_paper(self) -> WaveEstimate | None:
        p, ps = self.params, self._paper
        assert ps is not None
        if self._pbuf.shape[0] < p.record_samples:
            return None
        x = self._pbuf[-p.record_samples:]
        f = self._welch.ffts(np.ascontiguousarray(x[:, :3].T))
        c = self._welch.cross(f) / f.shape[1]  # eq. 1 by Welch, averaged
        res = ps.solve(c, f.shape[1] / self._welch.overlap_factor)
        heading = _circmean_deg(x[:, 3])
        steady = bool(np.max(np.abs(_wrap180(x[:, 3] - heading))) <= p.heading_tol_deg)
        k1 = self._last_k
        assert k1 is not None
        return self._make(res.beta, heading, res.spectrum, res.hs, res.wp,
                          (k1 - p.record_samples + 1) * p.dt_ns, k1 * p.dt_ns, steady,
                          res.misfit, res.confidence, f.shape[1])

    def _estimate_gateway(self) -> WaveEstimate | None:
        p, gw = self.params, self._gw
        assert gw is not None and self._last_k is not None
        t_now = self._last_k * p.dt_ns
        cur = self._cur_stats()
        mem = self._mem.decayed(t_now, p.memory_s) if self._mem is not None else None
        if self._check_change():
            cur = self._cur_stats()
            mem = None
        if cur is not None:
            cur = cur.decayed(t_now, p.memory_s)
        steady = (
            cur is not None
            and self._seg_ref is not None
            and self._last_k - self._seg_start_k + 1 >= p.record_samples
        )
        gate = None
        if cur is not None:
            c_avg = self._cur_sum / self._cur_k
            gamma = _gamma_measured(c_avg, self._cur_k / self._welch.overlap_factor, self._welch)
            gate = (gamma, gw.model(self._seg_heading()), cur)
        total = cur if mem is None else (mem if cur is None else mem.plus(cur))
        if total is None or total.k <= 0:
            return None
        fit = gw.fit(total, gate)
        heading = self._seg_heading() if cur is not None else self._last_heading
        beta = _w180(fit.theta - heading)
        return self._make(beta, heading, fit.spectrum, fit.hs, fit.wp, total.start_ns, t_now,
                          steady, fit.misfit, fit.confidence, round(total.k))

    def _check_change(self) -> bool:
        """Test the most recent records (the last ``n_avg * 2**j`` segments) against all the
        data before them (the older part of the current window and the memory); if the sea has
        changed, keep only the last record of ``n_avg`` segments. Runs once per new segment.
        True on a reset."""
        p, gw, w = self.params, self._gw, self._welch
        assert gw is not None
        if len(self._recent) < p.n_avg or self._cur_k <= 0:
            return False
        newest = self._recent[-1][0]
        if newest == self._tested_k:
            return False
        self._tested_k = newest
        dt_s = p.dt_ns * 1e-9
        ends = np.array([k for k, _ in self._recent])
        lam = (np.exp(-(self._cur_t_k - ends) * dt_s / p.memory_s) if math.isfinite(p.memory_s)
               else np.ones(ends.size))
        per = np.stack([m for _, m in self._recent]) * lam[:, None, None, None]
        m = gw.model(self._seg_heading())
        t_ns = self._cur_t_k * p.dt_ns
        mem = self._mem.decayed(t_ns, p.memory_s) if self._mem is not None else None
        for j in range(p.change_scales):
            n = p.n_avg * 2**j
            if n > len(self._recent):
                break
            rec_sum = per[-n:].sum(axis=0)
            rec_k = float(lam[-n:].sum())
            old_k = self._cur_k - rec_k
            before = mem
            if old_k > 0.5:
                older = gw.stats((self._cur_sum - rec_sum) / old_k, old_k, m, t_ns,
                                 self._seg_start_k * p.dt_ns)
                before = older if before is None else before.plus(older)
            if before is None:
                break
            start_k = int(ends[-n]) - w.n_fft + 1
            recent = gw.stats(rec_sum / rec_k, rec_k, m, t_ns, start_k * p.dt_ns)
            gamma = _gamma_measured(rec_sum / rec_k, rec_k / w.overlap_factor, w)
            if self._changed(recent, before, (gamma, m, recent)):
                keep = p.n_avg
                self._mem = None
                self._cur_sum = per[-keep:].sum(axis=0)
                self._cur_k = float(lam[-keep:].sum())
                self._seg_start_k = int(ends[-keep]) - w.n_fft + 1
                self._recent = self._recent[-keep:]
                self.resets += 1
                return True
        return False

    def _changed(self, cur: _Stats, mem: _Stats,
                 gate: tuple[_Gamma, _Model, _Stats] | None) -> bool:
        """Has the sea changed? Hs by its sampling variance, direction by the misfit."""
        gw, p = self._gw, self.params
        assert gw is not None
        fc, fm = gw.fit(cur, gate), gw.fit(mem, None)
        var = gw.m0_log_var(fc, cur.k) + gw.m0_log_var(fm, mem.k)
        if fc.m0 > 0 and fm.m0 > 0 and abs(math.log(fc.m0 / fm.m0)) > p.reset_z * math.sqrt(var):
            return True
        if abs(_w180(fc.theta - fm.theta)) > p.reset_dir_deg:
            e = float(np.sum(cur.e))
            k = round(fm.theta / p.dir_step_deg) % gw.theta.size
            if e > 0 and (float(cur.j[k]) / e - fc.misfit) > p.reset_misfit:
                return True
        return False

    def _make(self, beta: float, heading: float, spec: FloatArray, hs: float, wp: float,
              start_ns: int, end_ns: int, steady: bool, misfit: float, confidence: float,
              n_windows: int) -> WaveEstimate:
        dir_to = (beta + heading) % 360.0
        return WaveEstimate(
            hs_m=hs,
            tp_s=2.0 * math.pi / wp if wp > 0 else math.nan,
            wp_rad_s=wp,
            rel_dir_deg=beta,
            dir_to_deg=dir_to,
            dir_from_deg=(dir_to + 180.0) % 360.0,
            omega_rad_s=self._welch.omega.copy(),
            spectrum_m2_s=np.asarray(spec, dtype=np.float64),
            window_start_ns=int(start_ns),
            window_end_ns=int(end_ns),
            steady=steady,
            heading_deg=heading,
            method=self.method_name,
            misfit=misfit,
            confidence=confidence,
            n_windows=int(n_windows),
        )


def estimate_motion_rao(
    t_ns: ArrayLike,
    heave_m: ArrayLike,
    roll_deg: ArrayLike,
    pitch_deg: ArrayLike,
    heading_deg: ArrayLike,
    rao: RaoTable,
    params: MotionRaoParams | None = None,
) -> WaveEstimate:
    """Batch use: the estimate at the end of a record.

    Parameters
    ----------
    t_ns, heave_m, roll_deg, pitch_deg, heading_deg : array_like
        As for :meth:`MotionRaoEstimator.update`.
    rao : RaoTable
    params : MotionRaoParams, optional
        ``publish_period_s`` is ignored (one estimate, at the last sample).

    Returns
    -------
    WaveEstimate

    Raises
    ------
    ValueError
        Too little data for an estimate (paper: ``record_samples`` gap-free samples at the end;
        gateway: one Welch segment).
    """
    p = params or MotionRaoParams()
    est = MotionRaoEstimator(rao, replace(p, publish_period_s=math.inf))
    est.update(t_ns, heave_m, roll_deg, pitch_deg, heading_deg)
    out = est.estimate()
    if out is None:
        need = p.record_s if p.method == "paper" else p.n_fft / p.fs_hz
        raise ValueError(f"record too short for an estimate: need {need:g} s of gap-free data")
    return out
