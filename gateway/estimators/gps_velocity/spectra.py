"""Spectral primitives of the GPS-velocity estimator: the segment-averaged auto- and cross-spectra
of the wave velocity in wave-amplitude units, the data windows, the light smoothing before the
peak search."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from gateway.estimators._segments import enbw_bins, segment_ffts
from gateway.estimators.gps_velocity.params import GpsVelocityParams

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def data_window(name: str, n: int) -> FloatArray:
    """The periodic data window ``name`` of ``n`` points (``scipy.signal.get_window``).

    Parameters
    ----------
    name : str
        ``'hann'``, ``'boxcar'``, ``'hamming'`` or ``'blackman'``.
    n : int

    Returns
    -------
    ndarray, shape (n,)
    """
    return np.asarray(signal.get_window(name, n, fftbins=True), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Spectra:
    """Segment-averaged spectra on the band's bins, scaled so a bin's ``C_xx`` is ``A_k^2`` (for
    x = Re{A e^{i w t}} on a bin, sum over bins of C_xx = A^2; sum C_xx / 2 = variance)."""

    f_hz: FloatArray
    uu: FloatArray
    vv: FloatArray
    uv: ComplexArray  # X_u conj(X_v)
    ww: FloatArray | None
    uw: ComplexArray | None  # X_u conj(X_w)
    vw: ComplexArray | None
    dof: float  # degrees of freedom per bin (2 per segment, Welch overlap ignored)


def segment_spectra(uw: FloatArray, vw: FloatArray, ww: FloatArray | None,
                    p: GpsVelocityParams) -> Spectra:
    """Auto- and cross-spectra of the surge, sway (and vertical) wave velocity on the band's bins,
    averaged over the ``n_avg`` half-overlapping segments that end at the end of the data.

    Parameters
    ----------
    uw, vw : ndarray, shape (m,)
        Surge and sway wave velocity on the grid, m/s, ``m >= window_samples``.
    ww : ndarray, shape (m,), or None
        Vertical wave velocity (down), m/s.
    p : GpsVelocityParams

    Returns
    -------
    Spectra
        Scaled so that a bin's ``C_xx`` is ``A_k^2``.
    """
    n = p.n_fft
    win = data_window(p.window, n)
    scale = 4.0 / (n * float(np.sum(win**2)))
    f = np.asarray(np.fft.rfftfreq(n, 1.0 / p.fs_hz), dtype=np.float64)
    lo, hi = p.band_hz
    band = (f >= lo - 1e-12) & (f <= hi + 1e-12)
    hop = n // 2
    nseg = p.n_avg
    x = np.stack([uw, vw] if ww is None else [uw, vw, ww])
    ffts = segment_ffts(x, win, hop, nseg, band, first=uw.size - n - (nseg - 1) * hop)
    uu = np.zeros(int(band.sum()))
    vv = np.zeros_like(uu)
    uv = np.zeros(uu.size, dtype=np.complex128)
    www = np.zeros_like(uu) if ww is not None else None
    uwx = np.zeros_like(uv) if ww is not None else None
    vwx = np.zeros_like(uv) if ww is not None else None
    for j in range(nseg - 1, -1, -1):  # the newest segment first: the order of the sums
        xu, xv = ffts[0, j], ffts[1, j]
        uu += np.abs(xu) ** 2
        vv += np.abs(xv) ** 2
        uv += xu * np.conj(xv)
        if www is not None and uwx is not None and vwx is not None:
            xw = ffts[2, j]
            www += np.abs(xw) ** 2
            uwx += xu * np.conj(xw)
            vwx += xv * np.conj(xw)
    k = scale / p.n_avg
    return Spectra(
        f[band], uu * k, vv * k, uv * k,
        None if www is None else www * k,
        None if uwx is None else uwx * k,
        None if vwx is None else vwx * k,
        2.0 * p.n_avg,
    )


def smoothed(e: FloatArray, k: int) -> FloatArray:
    """Moving average over ``k`` bins (edges: the mean of the bins there).

    Parameters
    ----------
    e : ndarray, shape (n,)
    k : int
        Width, bins (1: a copy).

    Returns
    -------
    ndarray, shape (n,)
    """
    if k <= 1 or e.size < k:
        return e.copy()
    num = np.convolve(e, np.ones(k), mode="same")
    den = np.convolve(np.ones(e.size), np.ones(k), mode="same")
    return np.asarray(num / den)


def window_enbw_bins(window: str) -> float:
    """Equivalent noise bandwidth of the window ``window``, in bins (Hann 1.5, boxcar 1).

    Parameters
    ----------
    window : str
        A :func:`data_window` name.

    Returns
    -------
    float
    """
    return enbw_bins(data_window(window, 1024))


def window_leakage(p: GpsVelocityParams, f_k: FloatArray, f_sub: FloatArray,
                   osr: int) -> FloatArray:
    """Fraction of a sinusoid at each of ``f_sub`` that a windowed periodogram of ``p`` puts
    into each bin ``f_k`` (its columns sum to 1 for a frequency inside the band: Parseval).

    Parameters
    ----------
    p : GpsVelocityParams
        ``n_fft``, ``fs_hz`` and ``window``.
    f_k : ndarray, shape (n,)
        The bins, Hz.
    f_sub : ndarray, shape (m,)
        Frequencies on a grid ``osr`` times finer than the bins', Hz.
    osr : int
        Sub-bins per bin.

    Returns
    -------
    ndarray, shape (n, m)
    """
    n = p.n_fft
    win = data_window(p.window, n)
    pad = np.abs(np.fft.fft(win, n * osr)) ** 2 / (n * float(np.sum(win**2)))
    df = p.fs_hz / n
    off = np.rint((f_k[:, None] - f_sub[None, :]) / (df / osr)).astype(np.int64)
    return np.asarray(pad[off % (n * osr)])
