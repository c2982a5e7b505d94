"""A random sea: wave systems and their random-phase superposition, reproducible from a seed.

A :class:`WaveSystem` is one JONSWAP or Pierson-Moskowitz spectrum with a propagation direction and
optionally cos-2s directional spreading. A :class:`Sea` superposes ``n_components`` regular waves
per system,

.. math::

    \\zeta(t, x_N, y_E) = \\sum_i a_i \\cos\\big(\\omega_i t - k_i (x_N \\cos\\Theta_i
                          + y_E \\sin\\Theta_i) + \\varphi_i\\big),
    \\qquad k_i = \\omega_i^2 / g,

(deep water; ``Theta`` the propagation direction clockwise from north, so the complex amplitude at
the origin is ``a_i exp(i phi_i)`` in the exp(+i w t) convention of ``docs/interfaces.md``).

Frequencies. The band [0.5, 4] w_p of each system is cut into ``n_components`` bins of equal width
and each component's frequency is drawn uniformly inside its own bin; its amplitude carries the
exact spectral energy of that bin, ``a_i = sqrt(2 int_bin S dw)``. Why so:

* random frequencies are incommensurate, so the record has no repetition period (equally spaced
  frequencies repeat after 2 pi / dw, 1000 s for 300 components over a typical band);
* equal-width bins keep the nearest neighbours of every component about dw apart. Pairs closer
  than 2 pi / T_record do not average out in a record's variance; equal-*energy* bins crowd the
  peak and doubled the scatter of a 1 h record's Hs in a trial (1.8 % against 0.8 % one sigma,
  300 components, 20 seeds), and leave the tail, where small-vessel roll and pitch respond, with
  few components;
* the energy outside the band (< 0.5 % of m0 for gamma >= 1, almost all above 4 w_p) is put back
  proportionally, so that 4 sqrt(sum a_i^2 / 2) = Hs exactly for every seed.

Directions. Without spreading every component travels towards ``dir_to_deg``; with cos-2s spreading
the directions are drawn from D(theta) = G(s) cos^(2s)((theta - theta_0) / 2) (Longuet-Higgins et
al. 1963; Mitsuyasu et al. 1975) by inverse transform, stratified (one draw per equal-probability
stratum, strata shuffled across the frequency bins) so 300 components represent the distribution
well. One direction per frequency (single summation) keeps the field ergodic; a double summation
with shared frequencies would phase-lock directions (Jefferys 1987). The price: within one
spectral-analysis bin the sea is only as short-crested as the components that share it. With a
few hundred components a 2048-point Welch bin holds about one, so the motions' cross-spectra are
those of a long-crested wave from that component's direction, and a directional estimator rightly
finds that, not the nominal spreading (issue 18: a dead head sea with s = 4 and 300 components
read as a long-crested sea from 50 deg off the bow). Use the 2000 the scenario allows where an
estimator is judged on a spread sea.

The sea is defined in the frame moving with the current: its frequencies are the intrinsic ones (a
buoy drifting with the water sees them). :mod:`gateway.sim.vessel` evaluates the phases at the
ship's position relative to the water, which gives the encounter frequency w - k U cos(beta) with U
the speed through the water.

References
----------
.. [1] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the Joint
   North Sea Wave Project (JONSWAP)", Dt. Hydrogr. Z. A8(12), 1973.
.. [2] DNV-RP-C205, "Environmental conditions and environmental loads", 2021, section 3.5.5
   (JONSWAP with sigma_a = 0.07, sigma_b = 0.09; Pierson-Moskowitz in Hs, Tp form).
.. [3] M. S. Longuet-Higgins, D. E. Cartwright, N. D. Smith, "Observations of the directional
   spectrum of sea waves using the motions of a floating buoy", in Ocean Wave Spectra,
   Prentice-Hall 1963 (the cos-2s spreading function).
.. [4] E. R. Jefferys, "Directional seas should be ergodic", Applied Ocean Research 9(4), 1987.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate, special

from gateway.constants import G_M_S2

# The spectra live in the product (the report draws them too); re-exported here.
from gateway.spectra import jonswap, pierson_moskowitz

__all__ = [
    "G",
    "Sea",
    "WaveComponents",
    "WaveSystem",
    "cos2s_spreading",
    "jonswap",
    "pierson_moskowitz",
]

G = G_M_S2
"""Acceleration of gravity, m/s^2 (the value ShipX, WAMIT and Jensen et al. 2004 use): the
dispersion relation's :data:`gateway.constants.G_M_S2`, under the name the tests import."""

FloatArray = NDArray[np.float64]

# Band of each system's components, in units of its peak frequency (see the module docstring).
_BAND = (0.5, 4.0)
# Elements per block when evaluating a (time x component) phase array: bounds memory at ~32 MB.
_BLOCK_ELEMENTS = 4_000_000


def cos2s_spreading(theta_rad: ArrayLike, s: float) -> FloatArray:
    """The cos-2s directional spreading function D(theta), normalised over (-pi, pi].

    Parameters
    ----------
    theta_rad : array_like
        Direction relative to the mean direction, rad.
    s : float
        Spreading exponent (> 0); larger is narrower. The circular spread
        sqrt(2 (1 - s / (s + 1))) is 20 deg at s = 15 (swell-like), 36 deg at s = 4 and 57 deg
        at s = 1 (wind seas).

    Returns
    -------
    ndarray
        ``G(s) cos^(2s)(theta / 2)`` with ``G(s) = Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2))``
        (Longuet-Higgins et al. 1963).
    """
    th = np.asarray(theta_rad, dtype=np.float64)
    log_ratio = special.gammaln(s + 1.0) - special.gammaln(s + 0.5)
    norm = math.exp(log_ratio) / (2.0 * math.sqrt(math.pi))
    return np.asarray(norm * np.abs(np.cos(th / 2.0)) ** (2.0 * s), dtype=np.float64)


@dataclass(frozen=True)
class WaveSystem:
    """One wave system: a spectrum, its peak, its direction and (optionally) its spreading.

    Parameters
    ----------
    kind : {'jonswap', 'pm'}
        JONSWAP or Pierson-Moskowitz (``gamma`` is ignored for 'pm').
    hs_m : float
        Significant wave height 4 sqrt(m0), m.
    tp_s : float
        Peak period, s.
    gamma : float
        JONSWAP peak enhancement, >= 1.
    dir_to_deg : float
        Mean propagation direction ("going to"), clockwise from north.
    spreading_s : float or None
        cos-2s spreading exponent; None for long-crested waves.
    """

    kind: str = "jonswap"
    hs_m: float = 2.0
    tp_s: float = 8.0
    gamma: float = 3.3
    dir_to_deg: float = 0.0
    spreading_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("jonswap", "pm"):
            raise ValueError(f"kind must be 'jonswap' or 'pm', got {self.kind!r}")
        if not (self.hs_m > 0 and self.tp_s > 0):
            raise ValueError("hs_m and tp_s must be > 0")
        if not self.gamma >= 1:
            raise ValueError("gamma must be >= 1")
        if self.spreading_s is not None and not self.spreading_s > 0:
            raise ValueError("spreading_s must be > 0 or None")
        if not math.isfinite(self.dir_to_deg):
            raise ValueError("dir_to_deg must be finite")

    @property
    def wp_rad_s(self) -> float:
        """Peak frequency 2 pi / Tp."""
        return 2.0 * math.pi / self.tp_s

    def spectrum(self, omega: ArrayLike) -> FloatArray:
        """The system's frequency spectrum S(omega), m^2 s / rad."""
        gamma = 1.0 if self.kind == "pm" else self.gamma
        return jonswap(omega, self.hs_m, self.tp_s, gamma)


@dataclass(frozen=True, eq=False)
class WaveComponents:
    """The regular waves a :class:`Sea` superposes, one entry per component (all shape (n,)).

    Attributes
    ----------
    omega_rad_s : ndarray
        Intrinsic frequency.
    k_rad_m : ndarray
        Wave number omega^2 / g (deep water).
    amplitude_m : ndarray
        Amplitude a_i (the component's variance is a_i^2 / 2).
    phase_rad : ndarray
        Phase at t = 0 at the origin.
    dir_to_deg : ndarray
        Propagation direction, clockwise from north.
    system : ndarray of int
        Index of the wave system the component belongs to.
    """

    omega_rad_s: FloatArray
    k_rad_m: FloatArray
    amplitude_m: FloatArray
    phase_rad: FloatArray
    dir_to_deg: FloatArray
    system: NDArray[np.intp]

    def __len__(self) -> int:
        return int(self.omega_rad_s.size)

    @property
    def k_north(self) -> FloatArray:
        """North component of the wave-number vector, rad/m."""
        return np.asarray(self.k_rad_m * np.cos(np.radians(self.dir_to_deg)), dtype=np.float64)

    @property
    def k_east(self) -> FloatArray:
        """East component of the wave-number vector, rad/m."""
        return np.asarray(self.k_rad_m * np.sin(np.radians(self.dir_to_deg)), dtype=np.float64)


def _directions(rng: np.random.Generator, n: int, system: WaveSystem) -> FloatArray:
    """Component directions: all the mean direction, or stratified draws from cos-2s."""
    if system.spreading_s is None:
        return np.full(n, system.dir_to_deg % 360.0)
    th = np.linspace(-math.pi, math.pi, 8001)
    pdf = cos2s_spreading(th, system.spreading_s)
    cdf = integrate.cumulative_trapezoid(pdf, th, initial=0.0)
    cdf /= cdf[-1]
    # One draw per equal-probability stratum; the strata are shuffled over the frequency bins so
    # that direction is independent of frequency.
    u = (rng.permutation(n) + rng.random(n)) / n
    rel = np.interp(u, cdf, th)
    return np.asarray(np.mod(system.dir_to_deg + np.degrees(rel), 360.0), dtype=np.float64)


def _system_components(
    rng: np.random.Generator, n: int, system: WaveSystem
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    wp = system.wp_rad_s
    edges = np.linspace(_BAND[0] * wp, _BAND[1] * wp, n + 1)
    width = edges[1] - edges[0]
    omega = edges[:-1] + width * rng.random(n)
    # Exact energy per bin: trapezoid on 32 sub-intervals per bin (the spectrum is smooth on the
    # bin scale; the error is < 1e-5 of m0).
    sub = np.linspace(edges[0], edges[-1], 32 * n + 1)
    cum = integrate.cumulative_trapezoid(system.spectrum(sub), sub, initial=0.0)
    energy = np.diff(cum[::32])
    energy *= (system.hs_m**2 / 16.0) / energy.sum()  # put the out-of-band tail back
    amplitude = np.sqrt(2.0 * energy)
    phase = rng.uniform(0.0, 2.0 * math.pi, n)
    return omega, amplitude, phase, _directions(rng, n, system)


@dataclass(frozen=True, eq=False)
class Sea:
    """A random sea: the superposition of the wave systems' components.

    Parameters
    ----------
    systems : WaveSystem or sequence of WaveSystem
        One or more wave systems (e.g. a wind sea and a swell).
    seed : int
        Seed of the random frequencies, phases and directions: the same seed gives the same sea.
        Each system draws from its own child of ``numpy.random.SeedSequence(seed)``, so adding a
        system does not change the others.
    n_components : int
        Components per system (300 by default).

    Attributes
    ----------
    components : WaveComponents
        The regular waves, concatenated over the systems.

    Examples
    --------
    >>> sea = Sea(WaveSystem("jonswap", hs_m=2.0, tp_s=9.0, dir_to_deg=45.0), seed=1)
    >>> z = sea.elevation(np.arange(0.0, 600.0, 0.5))
    """

    systems: tuple[WaveSystem, ...] | WaveSystem
    seed: int = 0
    n_components: int = 300
    components: WaveComponents = field(init=False, repr=False)

    def __post_init__(self) -> None:
        systems = (self.systems,) if isinstance(self.systems, WaveSystem) else tuple(self.systems)
        if not systems:
            raise ValueError("a sea needs at least one wave system")
        if self.n_components < 2:
            raise ValueError("n_components must be >= 2")
        object.__setattr__(self, "systems", systems)
        children = np.random.SeedSequence(self.seed).spawn(len(systems))
        parts = [
            _system_components(np.random.default_rng(c), self.n_components, s)
            for c, s in zip(children, systems, strict=True)
        ]
        omega = np.concatenate([p[0] for p in parts])
        comps = WaveComponents(
            omega_rad_s=omega,
            k_rad_m=omega**2 / G_M_S2,
            amplitude_m=np.concatenate([p[1] for p in parts]),
            phase_rad=np.concatenate([p[2] for p in parts]),
            dir_to_deg=np.concatenate([p[3] for p in parts]),
            system=np.repeat(np.arange(len(systems)), self.n_components),
        )
        for name in ("omega_rad_s", "k_rad_m", "amplitude_m", "phase_rad", "dir_to_deg", "system"):
            getattr(comps, name).flags.writeable = False
        object.__setattr__(self, "components", comps)

    @property
    def wave_systems(self) -> tuple[WaveSystem, ...]:
        """The systems as a tuple (``systems`` normalised)."""
        s = self.systems
        return s if isinstance(s, tuple) else (s,)

    @property
    def hs_m(self) -> float:
        """Significant wave height of the components, 4 sqrt(sum a^2 / 2)."""
        return 4.0 * math.sqrt(float(np.sum(self.components.amplitude_m**2)) / 2.0)

    def spectrum(self, omega: ArrayLike) -> FloatArray:
        """The input frequency spectrum, the sum over the systems, m^2 s / rad."""
        w = np.asarray(omega, dtype=np.float64)
        return np.asarray(sum(s.spectrum(w) for s in self.wave_systems), dtype=np.float64)

    def elevation(
        self, t: ArrayLike, x_north: ArrayLike = 0.0, y_east: ArrayLike = 0.0
    ) -> FloatArray:
        """Wave elevation (positive up) at times and positions.

        Parameters
        ----------
        t : array_like
            Times, s.
        x_north, y_east : array_like
            Positions in the frame moving with the current, m; broadcast against ``t`` (a fixed
            point, or a track given per time).

        Returns
        -------
        ndarray
            zeta in m, in the broadcast shape of the inputs.
        """
        tt, xn, ye = np.broadcast_arrays(
            np.asarray(t, dtype=np.float64),
            np.asarray(x_north, dtype=np.float64),
            np.asarray(y_east, dtype=np.float64),
        )
        shape = tt.shape
        tt, xn, ye = tt.ravel(), xn.ravel(), ye.ravel()
        c = self.components
        kn, ke = c.k_north, c.k_east
        out = np.empty(tt.size)
        step = max(1, _BLOCK_ELEMENTS // len(c))
        for s in range(0, tt.size, step):
            sl = slice(s, s + step)
            ph = (
                np.outer(tt[sl], c.omega_rad_s)
                - np.outer(xn[sl], kn)
                - np.outer(ye[sl], ke)
                + c.phase_rad
            )
            out[sl] = np.cos(ph) @ c.amplitude_m
        return out.reshape(shape)

