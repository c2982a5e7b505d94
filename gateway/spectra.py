"""Wave spectra in Hs, Tp form: JONSWAP and Pierson-Moskowitz, normalised so that 4 sqrt(m0) = Hs.

Shared by the report (the truth spectrum drawn beside the estimates) and the simulator
(:mod:`gateway.sim.sea` draws its wave components from them): product code, so that the report
does not import the simulator.

References
----------
.. [1] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the Joint
   North Sea Wave Project (JONSWAP)", Dt. Hydrogr. Z. A8(12), 1973.
.. [2] DNV-RP-C205, "Environmental conditions and environmental loads", 2021, section 3.5.5
   (JONSWAP with sigma_a = 0.07, sigma_b = 0.09; Pierson-Moskowitz in Hs, Tp form).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

__all__ = ["jonswap", "pierson_moskowitz"]

FloatArray = NDArray[np.float64]


def _shape(x: FloatArray, gamma: float) -> FloatArray:
    """Unnormalised JONSWAP shape in x = w / w_p: x^-5 exp(-5/4 x^-4) gamma^r (DNV-RP-C205)."""
    out = np.zeros_like(x)
    pos = x > 0.05  # below, exp(-5/4 x^-4) < 1e-200: zero, and no overflow in x^-5
    xp = x[pos]
    sigma = np.where(xp <= 1.0, 0.07, 0.09)
    r = np.exp(-((xp - 1.0) ** 2) / (2.0 * sigma**2))
    out[pos] = xp**-5 * np.exp(-1.25 * xp**-4) * gamma**r
    return out


@lru_cache(maxsize=64)
def _shape_integral(gamma: float) -> float:
    """int_0^inf of the shape in x; 1/5 exactly for gamma = 1 (Pierson-Moskowitz)."""
    if gamma == 1.0:
        return 0.2

    def f(x: float) -> float:
        return float(_shape(np.array([x]), gamma)[0])

    lo, _ = integrate.quad(f, 0.05, 1.0, limit=200, points=[0.8])
    hi, _ = integrate.quad(f, 1.0, 1.5, limit=200)
    tail, _ = integrate.quad(f, 1.5, np.inf, limit=200)
    return float(lo + hi + tail)


def jonswap(omega: ArrayLike, hs: float, tp: float, gamma: float = 3.3) -> FloatArray:
    """JONSWAP spectrum normalised so that 4 sqrt(m0) = Hs.

    Parameters
    ----------
    omega : array_like
        Frequencies, rad/s.
    hs : float
        Significant wave height, m.
    tp : float
        Peak period, s.
    gamma : float
        Peak enhancement factor (>= 1; 1 gives Pierson-Moskowitz).

    Returns
    -------
    ndarray
        S(omega) in m^2 s / rad.

    Notes
    -----
    ``S = Hs^2 / (16 w_p I(gamma)) x^-5 exp(-5/4 x^-4) gamma^exp(-(x - 1)^2 / (2 sigma^2))`` with
    ``x = w / w_p``, sigma 0.07 below and 0.09 above the peak (Hasselmann et al. 1973; DNV-RP-C205
    eq. 3.5.5.2), and ``I(gamma)`` the integral of the shape, computed numerically, so the
    normalisation holds for any gamma rather than through an approximate ``A_gamma`` formula.
    """
    if not (hs >= 0 and tp > 0 and gamma >= 1):
        raise ValueError("need hs >= 0, tp > 0, gamma >= 1")
    wp = 2.0 * math.pi / tp
    x = np.asarray(omega, dtype=np.float64) / wp
    return hs**2 / (16.0 * wp * _shape_integral(float(gamma))) * _shape(np.atleast_1d(x), gamma)


def pierson_moskowitz(omega: ArrayLike, hs: float, tp: float) -> FloatArray:
    """Pierson-Moskowitz spectrum in Hs, Tp form: (5/16) Hs^2 w_p^4 w^-5 exp(-5/4 (w_p/w)^4).

    Parameters
    ----------
    omega : array_like
        Frequencies, rad/s.
    hs : float
        Significant wave height, m.
    tp : float
        Peak period, s.

    Returns
    -------
    ndarray
        S(omega) in m^2 s / rad; its m0 is Hs^2 / 16 exactly (DNV-RP-C205 eq. 3.5.5.1).
    """
    return jonswap(omega, hs, tp, 1.0)
