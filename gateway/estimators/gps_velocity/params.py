"""The settings of the GPS-velocity estimator, :class:`GpsVelocityParams`, and Table 3's presets.

Standard library only: the config parser builds the ``[gps_velocity]`` table from these fields
and their defaults without loading NumPy or SciPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

PRESETS: dict[str, dict[str, float | int]] = {
    "paper-1hz": {"fs_hz": 1.0, "n_fft": 256, "n_avg": 1},  # Table 3, experiment
    "paper-5hz": {"fs_hz": 5.0, "n_fft": 1024, "n_avg": 1},  # Table 3, ideal
}
"""Table 3 of Arai et al. 2011: sampling frequency and FFT points, one segment (the paper's
single FFT)."""

WaterSpeedMode = Literal["auto", "log", "constant-speed", "drifting"]


@dataclass(frozen=True)
class GpsVelocityParams:
    """Settings of :class:`GpsVelocityEstimator` (defaults: Table 3's "experiment" column,
    averaged over three segments; ``preset("paper-1hz")`` is the paper's single FFT).

    Parameters
    ----------
    fs_hz : float
        Sampling frequency of the internal grid, Hz (Table 3: 1 or 5).
    n_fft : int
        FFT points N per segment (Table 3: 256 or 1024).
    window : {'hann', 'boxcar', 'hamming', 'blackman'}
        Data window of each segment (the paper names none; Hann by default: the rectangular
        window leaks the strong swell across the band).
    n_avg : int
        Segments (50 % overlap) averaged per estimate. 1 is the paper (the presets); the default
        3 (512 s at 1 Hz) gives each bin 6 degrees of freedom instead of 2: on the S-175 at 10
        kn in a short-crested sea (``benchmarks/bench_sea_state.py``) the period within 10 % in
        92 % of windows instead of 81 %, the direction's p90 error 16 deg instead of 33.
    t_lon_s, t_lat_s : float
        T_lon, T_lat of eq. 7, s: 2 pi times the time constants of the surge and sway response
        (a config sets them as ``vessel.t_lon``, ``vessel.t_lat``: this table's keys hold the same
        values, for configs written before those, and a config may set each in one place only).
        Set them per vessel (the paper's Fig. 5: larger for larger ships); the default 2 pi s
        is a lag of time constant 1 s, a small craft's (the simulator's demo vessel).
    lag_frequency : {'encounter', 'wave'}
        Where eq. 7 is evaluated: at each bin's encounter frequency (default: eq. 7 as written,
        the hull meets the wave at w_e) or at the wave frequency of its root of eq. 6 (``"wave"``:
        a hull modelled as lagging there, the simulator's vessel without its own surge and sway
        time constants). The two agree at zero speed (the estimator's docstring).
    current_cutoff_hz : float
        Cut-off of the splitter's low-pass, Hz (paper: 1/30 or 1/60).
    lowpass_order : int
        Butterworth order of the splitter.
    min_encounter_hz, max_encounter_hz : float or None
        The FFT part's band; default ``2 * current_cutoff_hz`` (above the splitter's transition)
        to ``0.9 * f_s / 2``.
    max_wave_freq_rad_s : float
        Roots of eq. 6 above this are implausible and dropped (default 2 pi / 1.5 s: Fig. 3's
        shortest wave).
    water_speed : {'auto', 'log', 'constant-speed', 'drifting'}
        Source of ``U_TW``: ``auto`` uses the log where it has data and the constant-speed model
        otherwise; ``log`` the same but flags missing log data; ``constant-speed`` ignores a log;
        ``drifting`` sets it to zero (the estimator's docstring).
    encounter_velocity : {'water', 'ground'}
        Velocity in eq. 6: through the water (default) or over ground (the paper's SOG, COG).
    direction_prior : {'bow', 'stern'}
        Which of two opposite directions to publish when nothing decides (the estimator's
        docstring).
    resolve_coherence : float
        Quadrature coherence of vertical and along-wave velocity needed to decide the 180 deg
        ambiguity.
    memory_max_age_s : float
        How long a component reading the vertical velocity decided serves to decide later
        windows' ambiguities (the sea taken as stationary that long; 0: never).
    memory_dir_tol_deg, memory_period_tol : float
        A remembered reading supports a reading whose direction is within this many degrees of
        it and whose wave period is within this fraction of its own.
    publish_period_s : float
        An estimate every this many seconds of data, at whole multiples of it (``math.inf``: on
        request only, :meth:`GpsVelocityEstimator.estimate`).
    max_gap_s : float
        Input gaps up to this are bridged by linear interpolation; longer ones end the record.
    margin_s : float or None
        History kept before the analysed segments so the zero-phase splitter has settled
        (default ``2 / current_cutoff_hz``).
    heading_tol_deg : float
        A heading span larger than this within the window flags it ``turning``.
    max_components : int
        Components published (largest amplitude first); Hs uses every bin.
    min_component_fraction : float
        Components holding less than this fraction of the band's wave energy are not published.
    smooth_bins : int
        Width of the moving average applied before the peak search (odd; 1: none).
    merge_valley : float
        Adjacent peaks are one component when the valley between them is above this fraction of
        the smaller peak.
    merge_dir_deg, merge_valley_dir : float
        ... or when their directions (axes) differ by at most ``merge_dir_deg`` and the valley
        is above ``merge_valley_dir`` of the smaller peak (one wave system, a spiky periodogram).
    sigma_velocity_m_s : float
        sigma_U of eq. 11 when the input carries no sigma (VI-GPS: 0.01).
    current_q_m_s : float
        Random-walk intensity of the current, m/s per sqrt(s).
    speed_q_m_s : float
        Random-walk intensity of the speed through the water, m/s per sqrt(s).
    current_meas_sigma_m_s : float
        Standard deviation of one low-passed velocity measurement of the filter (residual
        waves, unmodelled leeway), per axis.
    drift_sigma_m : float
        Leeway in turns: sway-through-water uncertainty ``drift_sigma_m * |r|`` (r in rad/s).
    log_sigma_m_s : float
        Standard deviation of the low-passed log speed.
    log_scale_sigma, log_scale_q : float
        Prior standard deviation of the log's scale error b (it reads ``s (1 + b)``; 0.02: a
        calibrated log) and its random-walk intensity per sqrt(s). Course changes make b
        observable; on a straight leg it stays at its prior and its uncertainty shows in
        ``sigma_current_m_s``.
    current_update_s : float or None
        Interval of the filter's updates (default ``0.5 / current_cutoff_hz``: nearly
        independent low-passed measurements).
    current_sigma_max_m_s : float
        The current counts as observed while its filter sigma is below this.
    log_max_age_s : float
        :meth:`GpsVelocityEstimator.update_samples`: a log sample serves velocity epochs up to
        this long after it.
    fit_systems : int
        Wave systems of the directional fit (:func:`~gateway.estimators.gps_velocity.fit.fit_sea`,
        the estimate's ``fit``): 2 (default) keeps a second one where the Bayesian information
        criterion prefers it (a swell and a wind sea), 1 fits one, 0 turns the fit off.
    fit_min_speed_m_s : float
        The fit runs on windows whose speed through the water is at least this: under way eq. 9
        misreads the encounter spectrum that the Doppler shift has mixed; at rest it reads it
        better than the fit.
    fit_ambiguity_nll : float
        A fitted system whose mirror image (the opposite direction) fits worse by less than
        this many log-likelihood units takes the direction the vertical velocity gave eq. 9's
        reading of its period, or is ambiguous without one; beyond it the encounter spectrum
        decides (default 30: model errors alone make a few tens in beam seas). Another optimum
        within this of the best, with a peak period or a direction of its own, is published as
        an alternative and widens the fit's sigmas.
    fit_max_misfit : float
        The fit counts (its figures replace eq. 9's in the sea state) while its deviance per bin
        is at most this (0.85 is a correct model's mean at 6 degrees of freedom; a long-crested
        sea, narrower than the model's cos-2s can be, gives 1.5-2: eq. 9 reads it well).
    """

    fs_hz: float = 1.0
    n_fft: int = 256
    window: Literal["hann", "boxcar", "hamming", "blackman"] = "hann"
    n_avg: int = 3
    t_lon_s: float = 2.0 * math.pi
    t_lat_s: float = 2.0 * math.pi
    lag_frequency: Literal["encounter", "wave"] = "encounter"
    current_cutoff_hz: float = 1.0 / 60.0
    lowpass_order: int = 2
    min_encounter_hz: float | None = None
    max_encounter_hz: float | None = None
    max_wave_freq_rad_s: float = 2.0 * math.pi / 1.5
    water_speed: WaterSpeedMode = "auto"
    encounter_velocity: Literal["water", "ground"] = "water"
    direction_prior: Literal["bow", "stern"] = "bow"
    resolve_coherence: float = 0.3
    memory_max_age_s: float = 1800.0
    memory_dir_tol_deg: float = 60.0
    memory_period_tol: float = 0.35
    publish_period_s: float = 30.0
    max_gap_s: float = 2.0
    margin_s: float | None = None
    heading_tol_deg: float = 10.0
    max_components: int = 8
    min_component_fraction: float = 0.02
    smooth_bins: int = 3
    merge_valley: float = 0.5
    merge_dir_deg: float = 20.0
    merge_valley_dir: float = 0.05
    sigma_velocity_m_s: float = 0.01
    current_q_m_s: float = 1e-3
    speed_q_m_s: float = 2e-3
    current_meas_sigma_m_s: float = 0.03
    drift_sigma_m: float = 15.0
    log_sigma_m_s: float = 0.05
    log_scale_sigma: float = 0.02
    log_scale_q: float = 1e-5
    current_update_s: float | None = None
    current_sigma_max_m_s: float = 0.1
    log_max_age_s: float = 5.0
    fit_systems: int = 2
    fit_min_speed_m_s: float = 1.5
    fit_ambiguity_nll: float = 30.0
    fit_max_misfit: float = 1.3

    def __post_init__(self) -> None:
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ValueError("fs_hz must be > 0")
        if self.n_fft < 16:
            raise ValueError("n_fft must be >= 16")
        if self.window not in ("hann", "boxcar", "hamming", "blackman"):
            raise ValueError(f"window must be 'hann', 'boxcar', 'hamming' or 'blackman', got "
                             f"{self.window!r}")
        if self.n_avg < 1:
            raise ValueError("n_avg must be >= 1")
        for name in ("t_lon_s", "t_lat_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")
        if self.lag_frequency not in ("encounter", "wave"):
            raise ValueError("lag_frequency must be 'encounter' or 'wave'")
        if not 0 < self.current_cutoff_hz < self.fs_hz / 2:
            raise ValueError("need 0 < current_cutoff_hz < fs_hz / 2")
        if self.lowpass_order < 1:
            raise ValueError("lowpass_order must be >= 1")
        lo, hi = self.band_hz
        if not 0 < lo < hi <= self.fs_hz / 2:
            raise ValueError("need 0 < min_encounter_hz < max_encounter_hz <= fs_hz / 2")
        if self.water_speed not in ("auto", "log", "constant-speed", "drifting"):
            raise ValueError("water_speed must be 'auto', 'log', 'constant-speed' or 'drifting', "
                             f"got {self.water_speed!r}")
        if self.encounter_velocity not in ("water", "ground"):
            raise ValueError("encounter_velocity must be 'water' or 'ground'")
        if self.direction_prior not in ("bow", "stern"):
            raise ValueError("direction_prior must be 'bow' or 'stern'")
        if not self.memory_max_age_s >= 0:
            raise ValueError("memory_max_age_s must be >= 0")
        if not 0 < self.memory_dir_tol_deg <= 180:
            raise ValueError("memory_dir_tol_deg must be in (0, 180]")
        if not self.memory_period_tol > 0:
            raise ValueError("memory_period_tol must be > 0")
        if not self.publish_period_s > 0:
            raise ValueError("publish_period_s must be > 0 (math.inf: on request only)")
        if not self.max_gap_s >= 0:
            raise ValueError("max_gap_s must be >= 0")
        if not self.heading_tol_deg > 0:
            raise ValueError("heading_tol_deg must be > 0")
        if not self.max_wave_freq_rad_s > 0:
            raise ValueError("max_wave_freq_rad_s must be > 0")
        if self.margin_s is not None and not self.margin_s >= 0:
            raise ValueError("margin_s must be >= 0")
        if self.max_components < 1:
            raise ValueError("max_components must be >= 1")
        if self.smooth_bins < 1 or self.smooth_bins % 2 == 0:
            raise ValueError("need an odd smooth_bins >= 1")
        if not 0 <= self.min_component_fraction < 1:
            raise ValueError("min_component_fraction must be in [0, 1)")
        if not 0 < self.merge_valley <= 1:
            raise ValueError("merge_valley must be in (0, 1]")
        if not 0 <= self.merge_valley_dir <= 1:
            raise ValueError("merge_valley_dir must be in [0, 1]")
        if not 0 <= self.merge_dir_deg <= 90:
            raise ValueError("merge_dir_deg must be in [0, 90]")
        for name in ("sigma_velocity_m_s", "current_q_m_s", "speed_q_m_s", "drift_sigma_m",
                     "log_scale_sigma", "log_scale_q"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")
        for name in ("current_meas_sigma_m_s", "log_sigma_m_s", "current_sigma_max_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")
        if self.current_update_s is not None and not self.current_update_s > 0:
            raise ValueError("current_update_s must be > 0")
        if self.fit_systems not in (0, 1, 2):
            raise ValueError("fit_systems must be 0, 1 or 2")
        if not (self.fit_min_speed_m_s >= 0 and math.isfinite(self.fit_min_speed_m_s)):
            raise ValueError("fit_min_speed_m_s must be finite and >= 0")
        if not (self.fit_ambiguity_nll >= 0 and math.isfinite(self.fit_ambiguity_nll)):
            raise ValueError("fit_ambiguity_nll must be finite and >= 0")
        if not self.fit_max_misfit > 0:
            raise ValueError("fit_max_misfit must be > 0")

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> GpsVelocityParams:
        """Table 3 of Arai et al. 2011: ``"paper-1hz"`` (1 Hz, N = 256) or ``"paper-5hz"``
        (5 Hz, 1024)."""
        if name not in PRESETS:
            raise ValueError(f"unknown preset {name!r}; one of {sorted(PRESETS)}")
        return cls(**{**PRESETS[name], **overrides})

    def with_(self, **changes: Any) -> GpsVelocityParams:
        """A copy with some fields changed."""
        return replace(self, **changes)

    @property
    def dt_ns(self) -> int:
        """Grid step, ns."""
        return round(1e9 / self.fs_hz)

    @property
    def band_hz(self) -> tuple[float, float]:
        """The FFT part's encounter-frequency band, Hz."""
        lo = self.min_encounter_hz if self.min_encounter_hz is not None \
            else 2.0 * self.current_cutoff_hz
        hi = self.max_encounter_hz if self.max_encounter_hz is not None else 0.45 * self.fs_hz
        return lo, hi

    @property
    def segment_s(self) -> float:
        """Duration of one FFT segment, N / f_s (Table 3: 256 s, 204.8 s)."""
        return self.n_fft / self.fs_hz

    @property
    def window_samples(self) -> int:
        """Samples the ``n_avg`` half-overlapping segments span."""
        return self.n_fft + (self.n_avg - 1) * (self.n_fft // 2)

    @property
    def margin_samples(self) -> int:
        m = self.margin_s if self.margin_s is not None else 2.0 / self.current_cutoff_hz
        return math.ceil(m * self.fs_hz)

    @property
    def update_samples(self) -> int:
        """Grid samples between two updates of the current filter."""
        s = self.current_update_s if self.current_update_s is not None \
            else 0.5 / self.current_cutoff_hz
        return max(1, round(s * self.fs_hz))

