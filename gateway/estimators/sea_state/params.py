"""The settings of the sea-state fusion, :class:`SeaStateParams`.

Standard library only, as the other estimators' parameters: the ``[sea_state]`` config table
is built from these fields and their defaults (:mod:`gateway.config.keys`, a key per field but
``motion_overlap``) without loading NumPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SeaStateParams:
    """Settings of :class:`~gateway.estimators.sea_state.SeaStateFuser`.

    Parameters
    ----------
    max_age_s : float
        A source's newest estimate older than this (its ``window_end_ns`` against the newest of
        either source) drops out of the fusion.
    stall_s : float
        An estimator given no input for this long of the synchronised data stream (its sensor
        silent) no longer holds the sea state back. Otherwise the processing chain publishes
        the sea state at time T once each running estimator has been given its inputs up to T
        (then it has published all it will up to T). Longer than a motion sample waits under
        way for the other streams (10 s) and than an estimator's input interval (else that
        source misses sea states it would have joined).
    motion_overlap : float
        Segment overlap of the motion-RAO estimator's Welch segments (its ``overlap``), for the
        degrees of freedom of its spectrum. No config key: the processing sets it from
        ``motion_rao.overlap``.
    hs_sigma_floor_m : float
        Smallest Hs sigma a source is given (a sigma of zero would take all the weight).
    wp_sigma_floor_rad_s : float
        Smallest peak-frequency sigma a source is given.
    dir_sigma_floor_deg : float
        Smallest direction sigma a source is given (heading and model errors the sampling
        variance leaves out).
    dir_sigma_max_deg : float
        A direction sigma is capped here (a direction with no information); not below
        ``dir_sigma_floor_deg``.
    resolve_max_deg : float
        An ambiguous GPS direction is resolved by the motion-RAO direction only when the chosen
        reading is within this of it.
    disagree_sigmas : float
        Two sources further apart than this many combined sigmas are flagged (``hs_disagree``,
        ``wp_disagree``, ``dir_disagree``); they are still fused.
    lag_sigma_rel : float
        Relative standard deviation of the hull's lags T_lon, T_lat of Arai et al.'s eq. 7 the
        GPS-velocity estimate was made with (a user's figure for a hull's surge and sway time
        constants): its part of the GPS-velocity Hs sigma. With ``vessel.t_lon`` and
        ``t_lat = "auto"`` the processing replaces it by the lag calibration's own relative
        sigma once that is applied (``/waves/lag_calibration``).
    motion_sigma_rel : float
        Relative standard deviation of the motion-RAO Hs beyond its sampling variance: the
        vessel's RAOs (a hydrodynamic code's, at a loading condition), the linear
        superposition and, under way, the mapping to the wave frequency. Added in quadrature
        to its Welch sigma (which alone covered 61 % of the S-175's errors at 10 kn within one
        sigma, not 68 %).
    unseen_sigma_rel : float
        Relative standard deviation of the part of m0 a source did not measure, added in
        quadrature to its m0 sigma: the motion-RAO's tail above the last frequency the RAOs are
        large enough to invert, extrapolated as ``w^-n`` from the few bins below it
        (``WaveEstimate.extrapolated_fraction``: half of m0 and more for a 175 m hull at rest in
        an 11 s sea); the GPS-velocity eq. 9's waves that eq. 6 carries outside its band of
        encounter frequencies (a following sea at 20 kn, met below the splitter's cut-off).
        1: that energy is known to its own size (``benchmarks/bench_sea_state.py``, tuning
        seed 212: the S-175 at rest in a short-crested sea, the motion-RAO's Hs error / sigma
        RMS 1.00, 1.87 without this part).
    gps_sigma_rel : float
        Relative standard deviation of the GPS-velocity Hs beyond eqs. 10-13, its sampling and
        the lags: eq. 9 reads each encounter bin as one long-crested wave, which a spread sea
        or two systems met at one encounter frequency (a following wind sea and a beam swell)
        are not. Added in quadrature.
    previous_max_age_s : float
        When two sources disagree (``disagree_sigmas``) and neither is ambiguous, the one
        nearer the previous sea state is kept, if that is not older than this (a sea is taken
        as stationary that long); otherwise the motion-RAO estimate's. 0: never.
    gamma : float
        JONSWAP peak enhancement of the spectrum given when only the GPS-velocity estimate
        (which has no elevation spectrum) contributes.
    omega_min_rad_s, omega_max_rad_s : float
        The frequency band of the JONSWAP spectrum given when only the GPS-velocity estimate
        contributes.
    n_omega : int
        Points of that JONSWAP spectrum, evenly spaced over its band.
    """

    max_age_s: float = 60.0
    stall_s: float = 15.0
    motion_overlap: float = 0.75
    hs_sigma_floor_m: float = 0.01
    wp_sigma_floor_rad_s: float = 0.001
    dir_sigma_floor_deg: float = 2.0
    dir_sigma_max_deg: float = 90.0
    resolve_max_deg: float = 90.0
    disagree_sigmas: float = 3.0
    lag_sigma_rel: float = 0.3
    motion_sigma_rel: float = 0.1
    unseen_sigma_rel: float = 1.0
    gps_sigma_rel: float = 0.1
    previous_max_age_s: float = 600.0
    gamma: float = 3.3
    omega_min_rad_s: float = 0.2
    omega_max_rad_s: float = 2.5
    n_omega: int = 116

    def __post_init__(self) -> None:
        for name in ("max_age_s", "stall_s", "hs_sigma_floor_m", "wp_sigma_floor_rad_s",
                     "dir_sigma_floor_deg", "dir_sigma_max_deg", "resolve_max_deg",
                     "disagree_sigmas", "omega_min_rad_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not math.isnan(v) and v > 0):
                raise ValueError(f"{name} must be a number > 0")
        for name in ("lag_sigma_rel", "motion_sigma_rel", "unseen_sigma_rel", "gps_sigma_rel",
                     "previous_max_age_s"):
            if not (0.0 <= getattr(self, name) < math.inf):
                raise ValueError(f"{name} must be a number >= 0")
        if not 0.0 <= self.motion_overlap < 1.0:
            raise ValueError("motion_overlap must be in [0, 1)")
        if not self.dir_sigma_max_deg >= self.dir_sigma_floor_deg:
            # a cap below the floor: _clamp would give every direction the cap, silently
            raise ValueError("dir_sigma_max_deg must not be below dir_sigma_floor_deg")
        if not self.gamma >= 1.0:
            raise ValueError("gamma must be >= 1")
        if not (math.isfinite(self.omega_max_rad_s)
                and self.omega_max_rad_s > self.omega_min_rad_s):
            raise ValueError("omega_max_rad_s must be finite and > omega_min_rad_s")
        if not self.n_omega >= 2:
            raise ValueError("n_omega must be >= 2")
