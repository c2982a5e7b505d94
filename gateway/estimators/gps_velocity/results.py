"""What the GPS-velocity estimator publishes: :class:`GpsWaveEstimate` (one
``/waves/gps_velocity`` message), its :class:`WaveComponent` and :class:`Alternative`, and the
directional fit's :class:`SeaFit` of :class:`FittedSystem`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class Alternative:
    """Another reading of a component the data allow equally (the estimator's docstring).

    ``kind`` is ``"180"`` (the opposite direction) or ``"branch"`` (another root of eq. 6);
    ``branch`` one of :data:`BRANCHES`.
    """

    kind: str
    branch: str
    period_s: float
    amplitude_m: float
    rel_dir_deg: float
    dir_from_deg: float

    def to_message(self) -> dict[str, Any]:
        return {"kind": self.kind, "branch": self.branch, "period_s": _num(self.period_s),
                "amplitude_m": _num(self.amplitude_m), "rel_dir_deg": _num(self.rel_dir_deg),
                "dir_from_deg": _num(self.dir_from_deg)}


@dataclass(frozen=True)
class Remembered:
    """A component's reading the vertical velocity decided, kept to decide later windows'
    ambiguities while the sea stays as it was (``memory_max_age_s``).

    ``t_ns`` is the end of its window; ``dir_from_deg`` the true direction the waves came
    from; ``period_s`` the wave period of its eq. 6 root at the component's centre.
    """

    t_ns: int
    dir_from_deg: float
    period_s: float


#: How a component's 180-degree reading was chosen: by the vertical velocity's quadrature
#: coherence, because only one reading had a root of eq. 6, by a reading the vertical velocity
#: decided in an earlier window (``memory_max_age_s``), or by ``direction_prior`` (ambiguous)
DIRECTION_BASES = ("vertical_velocity", "single_reading", "previous_estimate", "prior")
#: How its root of eq. 6 was chosen: the only plausible one, a period an earlier window's
#: decided reading supports, or the lowest (ambiguous)
BRANCH_BASES = ("single_root", "previous_estimate", "lowest_root")


@dataclass(frozen=True)
class WaveComponent:
    """One wave component: a spectral peak of the wave velocity.

    Attributes
    ----------
    period_s : float
        Wave (intrinsic) period 2 pi / w, w from eq. 6 on ``branch``.
    amplitude_m, height_m : float
        Amplitude (eq. 9, energy sum over the component's bins) and height 2 A.
    rel_dir_deg, dir_to_deg, dir_from_deg : float
        beta (propagation relative to the heading, 180 head sea, (0, 180) from port), the true
        propagation direction beta + heading and the direction the waves come from.
    sigma_amplitude_m : float
        Accuracy of the amplitude, eqs. 10-13.
    sigma_sampling_m : float
        Sampling variability of a random sea in this window (chi^2, the estimator's docstring).
    encounter_period_s : float
        1 / the component's encounter frequency (the paper's horizontal axis).
    f_lo_hz, f_hi_hz : float
        The encounter-frequency band of its bins.
    n_bins : int
        Bins of the component.
    velocity_amplitude_m_s : float
        The lag-corrected particle-velocity amplitude.
    branch : str
        Root of eq. 6 used (:data:`BRANCHES`).
    following_sea_ambiguous : bool
        Eq. 6 has more than one plausible root here and nothing decided between them
        (``branch_basis`` ``"lowest_root"``).
    direction_ambiguous : bool
        The 180 deg ambiguity was decided by nothing but ``direction_prior``
        (``direction_basis`` ``"prior"``).
    polarisation : float
        ``sqrt((C_uu - C_vv)^2 + 4 Re(C_uv)^2) / (C_uu + C_vv)``: 1 for one long-crested wave,
        0 for velocity without a preferred direction.
    alternatives : tuple of Alternative
    direction_basis, branch_basis : str
        What chose the direction (:data:`DIRECTION_BASES`) and the root of eq. 6
        (:data:`BRANCH_BASES`).
    """

    period_s: float
    amplitude_m: float
    height_m: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    sigma_amplitude_m: float
    sigma_sampling_m: float
    encounter_period_s: float
    f_lo_hz: float
    f_hi_hz: float
    n_bins: int
    velocity_amplitude_m_s: float
    branch: str
    following_sea_ambiguous: bool
    direction_ambiguous: bool
    polarisation: float
    alternatives: tuple[Alternative, ...] = ()
    direction_basis: str = ""
    branch_basis: str = ""

    def to_message(self) -> dict[str, Any]:
        """The component's JSON-ready dict (INTERFACES fields first)."""
        return {
            "period_s": _num(self.period_s),
            "amplitude_m": _num(self.amplitude_m),
            "height_m": _num(self.height_m),
            "rel_dir_deg": _num(self.rel_dir_deg),
            "dir_from_deg": _num(self.dir_from_deg),
            "sigma_amplitude_m": _num(self.sigma_amplitude_m),
            "dir_to_deg": _num(self.dir_to_deg),
            "sigma_sampling_m": _num(self.sigma_sampling_m),
            "encounter_period_s": _num(self.encounter_period_s),
            "branch": self.branch,
            "following_sea_ambiguous": self.following_sea_ambiguous,
            "direction_ambiguous": self.direction_ambiguous,
            "direction_basis": self.direction_basis,
            "branch_basis": self.branch_basis,
            "polarisation": _num(self.polarisation),
            "alternatives": [a.to_message() for a in self.alternatives],
        }


#: How a fitted system's direction was chosen: the encounter spectrum alone decided it (its
#: mirror image fits worse by at least ``fit_ambiguity_nll``: eq. 6 maps the two directions to
#: different encounter frequencies), a component of the same period the vertical velocity decided
#: (eq. 9's reading), or nothing did (``ambiguous``: the direction is one of two, the other listed)
FIT_BASES = ("encounter_spectrum", "vertical_velocity", "ambiguous")

@dataclass(frozen=True)
class FittedSystem:
    """One wave system of a :class:`SeaFit` (the absolute frequency domain).

    ``rel_dir_deg`` is where it goes relative to the bow (180 a head sea, positive from port),
    ``spread_deg`` the standard deviation of its directions (0.5 long-crested, 30-40 a wind sea);
    ``mirror_nll`` how much worse its mirror image (the opposite direction) fits, in
    log-likelihood units; ``direction_basis`` one of :data:`FIT_BASES`.
    """

    hs_m: float
    tp_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    spread_deg: float
    sigma_hs_m: float
    sigma_tp_s: float
    sigma_dir_deg: float
    mirror_nll: float
    direction_basis: str

    def to_message(self) -> dict[str, Any]:
        return {k: (_num(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class FitAlternative:
    """Another optimum of a :class:`SeaFit`'s likelihood, within ``fit_ambiguity_nll`` of the
    best (on the Bayesian information criterion's scale, ``nll`` worse) and with a peak period
    (by more than 5 %) or a direction (by more than 15 deg, up to 180) of its own: a sea the
    window's data tell from the published one no better than the model's errors allow (a
    swell and a wind sea met at one encounter frequency, read as one system or as two).
    ``hs_m`` of all its systems; ``tp_s``, ``rel_dir_deg`` and ``dir_from_deg`` of the system
    holding its peak, its direction as fitted (its 180-degree question is not settled)."""

    hs_m: float
    tp_s: float
    rel_dir_deg: float
    dir_from_deg: float
    nll: float

    def to_message(self) -> dict[str, Any]:
        return {k: _num(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class SeaFit:
    """The fitted sea of one window (:func:`fit_sea`).

    Attributes
    ----------
    hs_m, sigma_hs_m : float
        ``4 sqrt(m0)`` of the fitted spectrum (every system, the whole frequency range) and its
        standard deviation: the likelihood's curvature, widened for the bins' correlation (the
        sampling part), and in quadrature ``d / sqrt(2)`` for the largest difference ``d`` to an
        alternative (``alternatives``: the RMS error of reporting one of two optima alike). The
        model's own error is not in it; the sea state adds ``gps_sigma_rel``.
    tp_s, sigma_tp_s, wp_rad_s : float
        The peak of the summed frequency spectrum and its system's period sigma (with the
        alternatives', as ``sigma_hs_m``).
    rel_dir_deg, dir_to_deg, dir_from_deg, sigma_dir_deg : float
        The mean direction of the system that holds the peak (its sigma with the alternatives'
        differences up to 180 deg, which ``direction_basis`` settles).
    spread_deg : float
        Its spread (standard deviation of the directions).
    direction_ambiguous : bool
        That system's direction is one of two (``direction_basis`` ``"ambiguous"``).
    systems : tuple of FittedSystem
        Largest first; two where the Bayesian information criterion prefers them to one.
    misfit : float
        Mean ``tr(S^-1 C) - log det(S^-1 C) - 2`` per bin: the deviance of the fit, 0.85 on
        average for a correct model at 6 degrees of freedom (a complex Wishart ``C`` of 3
        segments: ``-psi(3) - psi(2) + 2 log 3``), larger for a sea the model cannot describe.
    accepted : bool
        ``misfit <= fit_max_misfit``: the estimate's figures are the fit's (the sea state uses
        them); otherwise eq. 9's, and the fit is shown for what it is.
    n_evaluations : int
        Likelihood evaluations spent.
    alternatives : tuple of FitAlternative
        The other optima the data leave (at most three, the best first); empty where the
        published sea is the only one.
    """

    hs_m: float
    sigma_hs_m: float
    tp_s: float
    sigma_tp_s: float
    wp_rad_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    sigma_dir_deg: float
    spread_deg: float
    direction_ambiguous: bool
    systems: tuple[FittedSystem, ...]
    misfit: float
    accepted: bool
    n_evaluations: int
    alternatives: tuple[FitAlternative, ...] = ()

    def to_message(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: (_num(v) if isinstance(v, float) else v)
                               for k, v in self.__dict__.items()
                               if k not in ("systems", "alternatives")}
        out["systems"] = [s.to_message() for s in self.systems]
        out["alternatives"] = [a.to_message() for a in self.alternatives]
        return out


@dataclass(frozen=True, eq=False)
class GpsWaveEstimate:
    """One estimate: the fields of ``/waves/gps_velocity`` and how it was made.

    Attributes
    ----------
    t_ns : int
        Time of the newest sample used (the caller's clock).
    window_start_ns, window_end_ns : int
        Span of the FFT part's segments.
    current_speed_m_s, current_dir_to_deg : float
        Current over ground and the direction it sets towards (clockwise from north).
    sigma_current_m_s : float
        Its standard deviation (worst direction).
    current_observable : bool
        ``sigma_current_m_s <= current_sigma_max_m_s``.
    hs_m : float
        4 sqrt(sum A_k^2 / 2) over every bin of the band (the published components and the small
        ones below ``min_component_fraction``).
    components : tuple of WaveComponent
        Largest amplitude first.
    heading_deg : float
        Mean heading of the window (the reference of ``rel_dir_deg``).
    speed_through_water_m_s : float
        Mean U_TW (along the heading) of the window, as used in eq. 6.
    water_speed_source : str
        ``"log"`` (the log contributed to this window) or ``"model"``.
    water_speed_model : str
        ``"log"``, ``"constant-speed"`` or ``"drifting"`` (the estimator's docstring).
    steady : bool
        The heading stayed within ``heading_tol_deg`` over the window.
    flags : tuple of str
        Conditions worth knowing: ``turning``, ``current_unobservable``, ``log_missing``,
        ``direction_ambiguous``, ``following_sea_ambiguous``, ``vertical_used``,
        ``previous_estimate_used`` (an earlier window's decided reading chose a component's
        direction or root).
    frequency_hz, velocity_spectrum_m2_s2 : ndarray
        The band's encounter frequencies and per-bin wave-velocity energy ``C_uu + C_vv``
        (``A_k^2`` units, (m/s)^2 per bin), for plots.
    surge_spectrum_m2_s2, sway_spectrum_m2_s2 : ndarray or None
        ``C_uu`` and ``C_vv`` per bin as measured (before eq. 7's lag correction), same units;
        ``cross_spectrum_m2_s2`` is ``C_uv = X_u conj(X_v)``. Not in the message: they feed the
        lag calibration (:mod:`gateway.estimators.lag_calibration`).
    spectra_dof : float
        Degrees of freedom of each bin's spectrum (2 per segment, ``2 n_avg``).
    t_lon_s, t_lat_s : float
        The eq. 7 lags this estimate was made with (:meth:`GpsVelocityEstimator.set_lags`).
    lag_frequency : str
        Where they were evaluated, ``"wave"`` or ``"encounter"``.
    fit : SeaFit or None
        The directional fit of the window (``fit_systems``; under way at ``fit_min_speed_m_s``
        or more, on a steady heading): the sea eq. 9's reading becomes once each direction is
        carried to its own encounter frequency. None where it did not run.
    """

    t_ns: int
    window_start_ns: int
    window_end_ns: int
    current_speed_m_s: float
    current_dir_to_deg: float
    sigma_current_m_s: float
    current_observable: bool
    hs_m: float
    components: tuple[WaveComponent, ...]
    heading_deg: float
    speed_through_water_m_s: float
    water_speed_source: str
    water_speed_model: str
    steady: bool
    flags: tuple[str, ...]
    frequency_hz: FloatArray = field(repr=False)
    velocity_spectrum_m2_s2: FloatArray = field(repr=False)
    # Below: attributes only, never in the message (the default outputs stay byte-identical).
    surge_spectrum_m2_s2: FloatArray | None = field(default=None, repr=False)
    sway_spectrum_m2_s2: FloatArray | None = field(default=None, repr=False)
    cross_spectrum_m2_s2: ComplexArray | None = field(default=None, repr=False)
    spectra_dof: float = math.nan
    t_lon_s: float = math.nan
    t_lat_s: float = math.nan
    lag_frequency: str = ""
    fit: SeaFit | None = None

    def to_message(self) -> dict[str, Any]:
        """The JSON-ready ``/waves/gps_velocity`` message (non-finite numbers become null)."""
        return {
            "current_speed_m_s": _num(self.current_speed_m_s),
            "current_dir_to_deg": _num(self.current_dir_to_deg),
            "hs_m": _num(self.hs_m),
            "components": [c.to_message() for c in self.components],
            "sigma_current_m_s": _num(self.sigma_current_m_s),
            "current_observable": self.current_observable,
            "heading_deg": _num(self.heading_deg),
            "speed_through_water_m_s": _num(self.speed_through_water_m_s),
            "water_speed_source": self.water_speed_source,
            "water_speed_model": self.water_speed_model,
            "steady": self.steady,
            "flags": list(self.flags),
            "window_start_ns": int(self.window_start_ns),
            "window_end_ns": int(self.window_end_ns),
            "fit": self.fit.to_message() if self.fit is not None else None,
        }


def accepted_fit(message: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The accepted directional fit of a ``/waves/gps_velocity`` message (``fit`` with
    ``accepted`` true: the figures the sea state takes instead of eq. 9's components), else
    None (at rest, turning, rejected, or a message from before the fit)."""
    fit = message.get("fit")
    return fit if isinstance(fit, Mapping) and fit.get("accepted") is True else None
