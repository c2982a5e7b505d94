"""Current and wave components from precise VI-GPS velocities over ground (Arai et al. [1]_, s. 3).

Input: the synchronised, lever-arm corrected surge and sway over ground at the reference point
``U_OG = (u, v)`` (``/nav/body_velocity``), the heading, optionally their standard deviations, a
speed log (NMEA VHW or PGN 130578: speed through the water ahead and, when sent, transverse) and
the vertical velocity of the reference point (VI-GPS ``vd`` lever-arm corrected, or the MRU's
heave rate; positive down). Any time base: everything is resampled to a uniform grid at ``f_s``
(linear interpolation, gaps longer than ``max_gap_s`` end the record: never zero-filled).
Output: :class:`GpsWaveEstimate` every ``publish_period_s`` with the fields of
``/waves/gps_velocity`` (``docs/interfaces.md``).

The algorithm (Fig. 4 of [1]_; equation numbers in comments are the paper's)
---------------------------------------------------------------------------
SUB
    ``U = U_OG - U_TW`` with ``U_TW`` the velocity through the water; converted to the earth
    frame (north, east) with the heading.
SPLITTER
    A Butterworth low-pass (order 2, cut-off ``current_cutoff_hz``, default 1/60 Hz, [1]_ s. 3.2)
    gives the current ``U_c``; ``U - LPF(U)`` (zero phase within the analysis buffer) is the wave
    part ``U_w``, rotated back to the heading axes for the FFT part.
FFT
    ``n_avg`` windowed segments of ``n_fft`` samples (``n_avg = 1``: the paper), auto- and cross-
    spectra of the surge, sway (and vertical) wave velocity per encounter-frequency bin. Bins are
    grouped into *components* (spectral peaks: a watershed on the lightly smoothed velocity
    energy, shallow valleys merged). Per component:

    * direction (eq. 8): the principal axis of the 2x2 velocity spectral matrix after removing
      the hull's response (eq. 7). For one long-crested wave this is the paper's
      ``atan2(sign V_lat, sign V_lon)``, the relative sign being that of ``Re(X_u conj(X_v))``;
      for a spread sea the axis of maximum variance;
    * the wave frequency from the encounter frequency (eq. 6) in deep water,
      ``w_e = w - w^2 U cos(beta) / g`` with U the speed through the water (the paper writes SOG
      and COG; the dispersion relation holds in the water frame, and the simulator and Fossen 2021
      ch. 10 use the velocity through the water; ``encounter_velocity="ground"`` gives the paper's
      literal form);
    * the amplitude (eq. 9) ``A = U / (F w)`` summed in energy over the component's bins, each bin
      with its own w; the height is 2 A; Hs = 4 sqrt(sum_k A_k^2 / 2) over every bin of the band;
    * its accuracy (eqs. 10-13).

What the measurement cannot tell, reported rather than hidden
--------------------------------------------------------------
* **180 deg.** Horizontal velocity alone does not distinguish a wave travelling along ``beta``
  from one travelling along ``beta + 180`` with the opposite phase (the particle velocity is a
  line, not an arrow). With the vertical velocity the sign of the quadrature spectrum
  ``Im(W_up conj(U_along))`` (positive for the true direction whatever the sign of the encounter
  frequency, when the hull follows the surface: waves long against the ship) decides it, if its
  coherence reaches ``resolve_coherence``; otherwise ``direction_prior`` picks one
  (``"bow"``: waves from forward of the beam) and the component is flagged
  ``direction_ambiguous`` with the other reading in ``alternatives``.
* **Following seas.** For ``U cos(beta) > 0`` eq. 6 has up to three positive roots for one
  observed ``|w_e|`` (two with ``w_e > 0`` either side of ``w = g / (2 U cos beta)``, one with the
  ship outrunning the wave, ``w_e < 0``). Roots above ``max_wave_freq_rad_s`` are implausible and
  dropped; of the rest the lowest frequency is kept (the branch continuous with the zero-speed
  solution) and the component is flagged ``following_sea_ambiguous`` with the others (period,
  amplitude) in ``alternatives``. Waves whose encounter frequency falls below the splitter's
  band (a ship riding a following swell) are lost to the current filter.

The water-speed model (when no log is configured)
-------------------------------------------------
The paper computes ``U_TW`` from engine, rudder and wind with an MMG model; a gateway rarely has
those signals. Here the current and the speed through the water are estimated together by a
Kalman filter on the low-passed velocity over ground,

    LPF(V_OG) = s LPF(e_psi) + c + (leeway, residual waves),     e_psi = (cos psi, sin psi),

state ``(c_N, c_E, s)``: current over ground in the earth frame and speed through the water along
the heading, both random walks (``current_q``, ``speed_q``). **Assumptions**: no leeway (sway
through the water is zero; in turns its uncertainty ``drift_sigma_m * |r|`` is added across the
heading) and a speed through the water that changes slowly compared with the time between course
changes (constant thrust, as in the double-run current correction of speed trials, ITTC 7.5-04-
01-01.1). On a straight leg only the cross-track current is observable; the along-track part is
carried from the last course change (its variance grows). The reported ``sigma_current_m_s``
is the filter's (worst-direction) standard deviation, and ``current_observable`` is False while
it exceeds ``current_sigma_max_m_s``. With a log, its speed (low-passed, ``log_sigma_m_s``) is a
measurement of ``s (1 + b)``, b the log's scale error (wake, calibration) with a prior of
``log_scale_sigma``: the current is observable on any course to within ``b s``, and course
changes calibrate b. ``water_speed="drifting"`` fixes s = 0 (a
drifting or moored buoy-like platform; the wind drift then shows as current). Every estimate
says which source and model it used.

The hull's response (eq. 7)
---------------------------
``F = 1 / sqrt(1 + (T w / 2 pi)^2)`` is the magnitude of a first-order lag with time constant
``T / 2 pi``; its phase ``-atan(T w / 2 pi)`` is applied too (it matters for the direction when
``T_lon != T_lat`` and for the vertical-velocity test). ``lag_frequency`` chooses where the lag is
evaluated: at the wave frequency (``"wave"``, default, as :mod:`gateway.sim.vessel` models the
wave-induced surge and sway, with ``T = 2 pi tau``) or at the encounter frequency
(``"encounter"``: a lag driven at the frequency the hull meets the wave).

Accuracy (eqs. 10-13)
---------------------
Eq. 10, ``dA = dU / (F w) - A dw / w``, gives ``sigma_A = (1 / w) sqrt(sigma_U^2 / F^2 +
A^2 sigma_w^2)``; the paper prints ``sigma_U^2 / F`` in eq. 11, which is not dimensionally what
eq. 10 implies; the F^2 form is used (``amplitude_sigma(..., paper_form=True)`` gives the printed
one). ``sigma_w = 2 pi f_s / N`` (eq. 12) is the bin width in encounter frequency, carried to the
wave frequency through ``|dw_e / dw| = |1 - 2 w U cos(beta) / g|``. Eq. 13 divides by the square
root of the number of bins averaged within a period interval ``Delta T``: ``4 / (4 (T/Delta T)^2 -
1) N Delta t / Delta T`` bins lie between ``T -+ Delta T / 2`` (the OCR'd paper reads
"INT(4(4f^2-1))"; this is the count that reading garbles); a component averages its own bins.
These are measurement accuracies; the sampling variability of a random sea in one window (chi^2
with about 2 degrees of freedom per bin and segment) is much larger and is given separately as
``sigma_sampling_m``.

References
----------
.. [1] Y. Arai, E. Pedersen, N. Kouguchi, K. Yamada, "Onboard Wave Sensing with Velocity
   Information GPS", TransNav 5(1), 2011 (eqs. 6-13, Fig. 4, Table 3).
.. [2] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed., Wiley
   2021, ch. 10 (encounter frequency).
.. [3] J. N. Newman, "Marine Hydrodynamics", MIT Press 1977, ch. 6 (deep-water particle velocity).
.. [4] ITTC, "Preparation, Conduct and Analysis of Speed/Power Trials", Recommended Procedure
   7.5-04-01-01.1, 2017 (current from double runs at constant power).
.. [5] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley 2010, ch. 8 (sampling variance
   of spectral estimates).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from gateway.estimators._grid import ingest_and_publish

__all__ = [
    "BRANCHES",
    "PRESETS",
    "Alternative",
    "G",
    "GpsVelocityEstimator",
    "GpsVelocityParams",
    "GpsWaveEstimate",
    "WaveComponent",
    "amplitude_sigma",
    "averaged_sigma",
    "bins_in_period_band",
    "encounter_frequency",
    "estimate_gps_velocity",
    "frequency_sigma",
    "response_complex",
    "response_magnitude",
    "velocity_direction",
    "wave_amplitude",
    "wave_frequency_roots",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

G = 9.81
"""Acceleration of gravity, m/s^2 (as :mod:`gateway.sim.sea`)."""

BRANCHES: tuple[str, ...] = ("low", "high", "outrun")
"""Roots of eq. 6 for one observed |w_e|: ``low`` (w_e > 0, the branch continuous with zero
speed), ``high`` (w_e > 0 beyond w = g / (2 U cos beta), following seas), ``outrun`` (w_e < 0:
the ship outruns the wave)."""

PRESETS: dict[str, dict[str, float | int]] = {
    "paper-1hz": {"fs_hz": 1.0, "n_fft": 256},  # Table 3, experiment
    "paper-5hz": {"fs_hz": 5.0, "n_fft": 1024},  # Table 3, ideal
}
"""Table 3 of [1]_: sampling frequency and FFT points."""

WaterSpeedMode = Literal["auto", "log", "constant-speed", "drifting"]


# ---------------------------------------------------------------------------------------------
# The equations
# ---------------------------------------------------------------------------------------------


def response_magnitude(omega_rad_s: ArrayLike, t_const_s: float) -> FloatArray:
    """Eq. 7: ``F(w) = 1 / sqrt(1 + (T w / 2 pi)^2)``, the hull's first-order response.

    Parameters
    ----------
    omega_rad_s : array_like
        Angular frequency, rad/s.
    t_const_s : float
        The paper's T_lon or T_lat, s (a lag with time constant ``T / 2 pi``).

    Examples
    --------
    >>> float(response_magnitude(2 * math.pi / 6.0, 6.0)[()])  # T w / 2 pi = 1
    0.7071067811865475
    """
    w = np.asarray(omega_rad_s, dtype=np.float64)
    return np.asarray(1.0 / np.sqrt(1.0 + (t_const_s * w / (2.0 * math.pi)) ** 2))  # eq. 7


def response_complex(omega_rad_s: ArrayLike, t_const_s: float) -> ComplexArray:
    """The first-order lag whose magnitude is eq. 7: ``1 / (1 + i T w / 2 pi)``.

    Phase ``-atan(T w / 2 pi)`` (exp(+i w t) convention); ``omega`` may be negative (a wave the
    ship outruns), which conjugates it.
    """
    w = np.asarray(omega_rad_s, dtype=np.float64)
    return np.asarray(1.0 / (1.0 + 1j * t_const_s * w / (2.0 * math.pi)), dtype=np.complex128)


def encounter_frequency(omega_rad_s: ArrayLike, speed_m_s: ArrayLike,
                        rel_dir_deg: ArrayLike) -> FloatArray:
    """Eq. 6 (deep water): ``w_e = w - w^2 U cos(beta) / g``.

    Parameters
    ----------
    omega_rad_s : array_like
        Wave (intrinsic) frequency, rad/s.
    speed_m_s : array_like
        Ship speed through the water, m/s.
    rel_dir_deg : array_like
        beta, the propagation direction relative to the heading: 180 head sea, 0 following.

    Returns
    -------
    ndarray
        Signed encounter frequency (negative: the ship outruns the wave).
    """
    w = np.asarray(omega_rad_s, dtype=np.float64)
    u = np.asarray(speed_m_s, dtype=np.float64)
    b = np.radians(np.asarray(rel_dir_deg, dtype=np.float64))
    return np.asarray(w - w**2 * u * np.cos(b) / G)  # eq. 6, k = w^2 / g


def wave_frequency_roots(omega_e_abs: ArrayLike, speed_along_m_s: ArrayLike,
                         max_wave_freq_rad_s: float = math.inf) -> FloatArray:
    """Invert eq. 6: the wave frequencies that are met at ``|w_e|``.

    Parameters
    ----------
    omega_e_abs : array_like
        Observed encounter frequency (an FFT bin: its sign is not observable), rad/s, >= 0.
    speed_along_m_s : array_like
        ``U cos(beta)``: the ship's velocity through the water along the waves' propagation
        direction (> 0 following, < 0 head seas).
    max_wave_freq_rad_s : float
        Roots above this are dropped (NaN) as implausible.

    Returns
    -------
    ndarray, shape (..., 3)
        The roots on the branches :data:`BRANCHES` (``low``, ``high``, ``outrun``), NaN where a
        branch has none. With ``a = U cos(beta) / g``: ``w_e = w - a w^2``;

        * low: ``2 |w_e| / (1 + sqrt(1 - 4 a |w_e|))`` (head seas: the only root);
        * high (a > 0): ``(1 + sqrt(1 - 4 a |w_e|)) / (2 a)``; low and high exist while
          ``4 a |w_e| <= 1`` and meet at ``w = 1 / (2 a)``;
        * outrun (a > 0, ``w_e = -|w_e|``): ``(1 + sqrt(1 + 4 a |w_e|)) / (2 a)``.
    """
    we = np.asarray(omega_e_abs, dtype=np.float64)
    ua = np.asarray(speed_along_m_s, dtype=np.float64)
    we, ua = np.broadcast_arrays(we, ua)
    a = ua / G
    out = np.full((*we.shape, 3), np.nan)
    disc = 1.0 - 4.0 * a * we
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    out[..., 0] = np.where(ok, 2.0 * we / (1.0 + sq), np.nan)  # eq. 6 inverted, rationalised
    fol = a > 0.0
    # a tiny positive a (a few 1e-300) overflows 1 / (2 a): that root is beyond any wave anyway
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out[..., 1] = np.where(fol & ok, (1.0 + sq) / (2.0 * np.where(fol, a, 1.0)), np.nan)
        out[..., 2] = np.where(
            fol, (1.0 + np.sqrt(1.0 + 4.0 * a * we)) / (2.0 * np.where(fol, a, 1.0)), np.nan
        )
    out[..., 1] = np.where(we > 0, out[..., 1], np.nan)  # |w_e| = 0: no high/outrun wave
    out[..., 2] = np.where(we > 0, out[..., 2], np.nan)
    out[out > max_wave_freq_rad_s] = np.nan
    return out


def velocity_direction(v_lon: ArrayLike, v_lat: ArrayLike,
                       same_sign: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Eq. 8: speed and direction of the water particles from the two spectral amplitudes.

    Parameters
    ----------
    v_lon, v_lat : array_like
        Amplitudes ``|V_lon|``, ``|V_lat|`` (lag-corrected) of the surge and sway wave velocity.
    same_sign : array_like of bool
        Whether surge and sway oscillate in phase (``Re(X_u conj(X_v)) >= 0``): the relative sign
        the paper's ``sign_lon``, ``sign_lat`` stand for.

    Returns
    -------
    V, B : ndarray
        ``V = sqrt(V_lon^2 + V_lat^2)`` and ``B = atan2(sign_lat V_lat, sign_lon V_lon)`` in deg,
        with ``sign_lon = +1``: one of the two opposite directions, in (-90, 90] (the 180 deg
        ambiguity of horizontal velocity, module docstring).
    """
    vl = np.abs(np.asarray(v_lon, dtype=np.float64))
    vt = np.abs(np.asarray(v_lat, dtype=np.float64))
    s = np.where(np.asarray(same_sign, dtype=bool), 1.0, -1.0)
    speed = np.sqrt(vl**2 + vt**2)  # eq. 8
    b = np.degrees(np.arctan2(s * vt, vl))  # eq. 8
    b = np.where(b <= -90.0, b + 180.0, b)
    return np.asarray(speed), np.asarray(b)


def wave_amplitude(velocity_amplitude_m_s: ArrayLike, omega_rad_s: ArrayLike,
                   response: ArrayLike) -> FloatArray:
    """Eq. 9: ``A = U / (F w)``: wave amplitude from the amplitude of the hull's wave velocity.

    ``w`` is the wave (intrinsic) frequency: the surface particle velocity of a deep-water wave
    of amplitude A is ``w A`` (Newman 1977, eq. 6.23).
    """
    u = np.asarray(velocity_amplitude_m_s, dtype=np.float64)
    w = np.asarray(omega_rad_s, dtype=np.float64)
    f = np.asarray(response, dtype=np.float64)
    return np.asarray(u / (f * w))  # eq. 9


def frequency_sigma(fs_hz: float, n_fft: int) -> float:
    """Eq. 12: ``sigma_w = 2 pi f_s / N``, the FFT bin width in rad/s."""
    return 2.0 * math.pi * fs_hz / n_fft  # eq. 12


def amplitude_sigma(amplitude_m: ArrayLike, omega_rad_s: ArrayLike, response: ArrayLike,
                    sigma_u_m_s: ArrayLike, sigma_omega_rad_s: ArrayLike, *,
                    paper_form: bool = False) -> FloatArray:
    """Eqs. 10-11: the standard deviation of a wave amplitude.

    ``sigma_A = (1 / w) sqrt(sigma_U^2 / F^2 + A^2 sigma_w^2)``, from eq. 10
    ``dA = dU / (F w) - A dw / w`` with independent dU, dw. ``paper_form=True`` gives eq. 11 as
    printed, ``sigma_U^2 / F`` (module docstring).
    """
    a = np.asarray(amplitude_m, dtype=np.float64)
    w = np.asarray(omega_rad_s, dtype=np.float64)
    f = np.asarray(response, dtype=np.float64)
    su = np.asarray(sigma_u_m_s, dtype=np.float64)
    sw = np.asarray(sigma_omega_rad_s, dtype=np.float64)
    ff = f if paper_form else f**2
    return np.asarray(np.sqrt(su**2 / ff + a**2 * sw**2) / w)  # eqs. 10-11


def bins_in_period_band(period_s: ArrayLike, interval_s: float, n_fft: int,
                        fs_hz: float) -> IntArray:
    """Eq. 13's count: FFT bins whose periods lie within ``T -+ Delta T / 2``.

    ``INT(4 / (4 (T / Delta T)^2 - 1) N Delta t / Delta T)`` with ``Delta t = 1 / f_s``: the
    frequency band ``1 / (T - Delta T / 2) - 1 / (T + Delta T / 2) = 4 Delta T / (4 T^2 -
    Delta T^2)`` over the bin width ``1 / (N Delta t)``; at least 1.
    """
    t = np.asarray(period_s, dtype=np.float64)
    x = t / interval_s
    dt = 1.0 / fs_hz
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.floor(4.0 / (4.0 * x**2 - 1.0) * n_fft * dt / interval_s)  # eq. 13
    n = np.where(np.isfinite(n) & (x > 0.5), n, 1.0)
    return np.asarray(np.maximum(n, 1.0), dtype=np.int64)


def averaged_sigma(sigma_m: ArrayLike, n_bins: ArrayLike) -> FloatArray:
    """Eq. 13: ``sigma'_A = sigma_A / sqrt(n)`` for an average over n bins."""
    s = np.asarray(sigma_m, dtype=np.float64)
    n = np.maximum(np.asarray(n_bins, dtype=np.float64), 1.0)
    return np.asarray(s / np.sqrt(n))  # eq. 13


# ---------------------------------------------------------------------------------------------
# Parameters and the estimate
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GpsVelocityParams:
    """Settings of :class:`GpsVelocityEstimator` (defaults: Table 3's "experiment" column).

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
        Segments (50 % overlap) averaged per estimate; 1 is the paper.
    t_lon_s, t_lat_s : float
        T_lon, T_lat of eq. 7, s: 2 pi times the time constants of the surge and sway response.
        Set them per vessel (the paper's Fig. 5: larger for larger ships); the default 2 pi s
        is the simulator's tau = 1 s.
    lag_frequency : {'wave', 'encounter'}
        Where eq. 7 is evaluated (module docstring).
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
        ``drifting`` sets it to zero (module docstring).
    encounter_velocity : {'water', 'ground'}
        Velocity in eq. 6: through the water (default) or over ground (the paper's SOG, COG).
    direction_prior : {'bow', 'stern'}
        Which of two opposite directions to publish when nothing decides (module docstring).
    resolve_coherence : float
        Quadrature coherence of vertical and along-wave velocity needed to decide the 180 deg
        ambiguity.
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
    """

    fs_hz: float = 1.0
    n_fft: int = 256
    window: Literal["hann", "boxcar", "hamming", "blackman"] = "hann"
    n_avg: int = 1
    t_lon_s: float = 2.0 * math.pi
    t_lat_s: float = 2.0 * math.pi
    lag_frequency: Literal["wave", "encounter"] = "wave"
    current_cutoff_hz: float = 1.0 / 60.0
    lowpass_order: int = 2
    min_encounter_hz: float | None = None
    max_encounter_hz: float | None = None
    max_wave_freq_rad_s: float = 2.0 * math.pi / 1.5
    water_speed: WaterSpeedMode = "auto"
    encounter_velocity: Literal["water", "ground"] = "water"
    direction_prior: Literal["bow", "stern"] = "bow"
    resolve_coherence: float = 0.3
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

    def __post_init__(self) -> None:
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ValueError("fs_hz must be > 0")
        if self.n_fft < 16:
            raise ValueError("n_fft must be >= 16")
        if self.window not in ("hann", "boxcar", "hamming", "blackman"):
            raise ValueError(f"unknown window {self.window!r}")
        if self.n_avg < 1:
            raise ValueError("n_avg must be >= 1")
        if not (self.t_lon_s >= 0 and self.t_lat_s >= 0):
            raise ValueError("t_lon_s and t_lat_s must be >= 0")
        if self.lag_frequency not in ("wave", "encounter"):
            raise ValueError("lag_frequency must be 'wave' or 'encounter'")
        if not 0 < self.current_cutoff_hz < self.fs_hz / 2:
            raise ValueError("need 0 < current_cutoff_hz < fs_hz / 2")
        if self.lowpass_order < 1:
            raise ValueError("lowpass_order must be >= 1")
        lo, hi = self.band_hz
        if not 0 < lo < hi <= self.fs_hz / 2:
            raise ValueError("need 0 < min_encounter_hz < max_encounter_hz <= fs_hz / 2")
        if self.water_speed not in ("auto", "log", "constant-speed", "drifting"):
            raise ValueError(f"unknown water_speed {self.water_speed!r}")
        if self.encounter_velocity not in ("water", "ground"):
            raise ValueError("encounter_velocity must be 'water' or 'ground'")
        if self.direction_prior not in ("bow", "stern"):
            raise ValueError("direction_prior must be 'bow' or 'stern'")
        if not self.publish_period_s > 0:
            raise ValueError("publish_period_s must be > 0 (math.inf: on request only)")
        if not (self.max_gap_s >= 0 and self.heading_tol_deg > 0 and self.max_wave_freq_rad_s > 0):
            raise ValueError("need max_gap_s >= 0, heading_tol_deg > 0, max_wave_freq_rad_s > 0")
        if self.margin_s is not None and not self.margin_s >= 0:
            raise ValueError("margin_s must be >= 0")
        if self.max_components < 1 or self.smooth_bins < 1 or self.smooth_bins % 2 == 0:
            raise ValueError("need max_components >= 1 and an odd smooth_bins >= 1")
        if not (0 <= self.min_component_fraction < 1 and 0 < self.merge_valley <= 1
                and 0 <= self.merge_valley_dir <= 1 and 0 <= self.merge_dir_deg <= 90):
            raise ValueError("need 0 <= min_component_fraction < 1, 0 < merge_valley <= 1, "
                             "0 <= merge_valley_dir <= 1, 0 <= merge_dir_deg <= 90")
        for name in ("sigma_velocity_m_s", "current_q_m_s", "speed_q_m_s", "drift_sigma_m",
                     "log_scale_sigma", "log_scale_q"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")
        for name in ("current_meas_sigma_m_s", "log_sigma_m_s", "current_sigma_max_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")
        if self.current_update_s is not None and not self.current_update_s > 0:
            raise ValueError("current_update_s must be > 0")

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> GpsVelocityParams:
        """Table 3 of [1]_: ``"paper-1hz"`` (1 Hz, N = 256) or ``"paper-5hz"`` (5 Hz, 1024)."""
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


@dataclass(frozen=True)
class Alternative:
    """Another reading of a component the data allow equally (module docstring).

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
        Sampling variability of a random sea in this window (chi^2, module docstring).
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
        Eq. 6 has more than one plausible root here.
    direction_ambiguous : bool
        The 180 deg ambiguity was not decided by the vertical velocity.
    polarisation : float
        ``sqrt((C_uu - C_vv)^2 + 4 Re(C_uv)^2) / (C_uu + C_vv)``: 1 for one long-crested wave,
        0 for velocity without a preferred direction.
    alternatives : tuple of Alternative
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
            "polarisation": _num(self.polarisation),
            "alternatives": [a.to_message() for a in self.alternatives],
        }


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
        ``"log"``, ``"constant-speed"`` or ``"drifting"`` (module docstring).
    steady : bool
        The heading stayed within ``heading_tol_deg`` over the window.
    flags : tuple of str
        Conditions worth knowing: ``turning``, ``current_unobservable``, ``log_missing``,
        ``direction_ambiguous``, ``following_sea_ambiguous``, ``vertical_used``.
    frequency_hz, velocity_spectrum_m2_s2 : ndarray
        The band's encounter frequencies and per-bin wave-velocity energy ``C_uu + C_vv``
        (``A_k^2`` units, (m/s)^2 per bin), for plots.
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
        }


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _w180(deg: float) -> float:
    w = (deg + 180.0) % 360.0 - 180.0
    return 180.0 if w == -180.0 else w


def _wrap180(deg: FloatArray) -> FloatArray:
    w = np.mod(deg + 180.0, 360.0) - 180.0
    return np.asarray(np.where(w == -180.0, 180.0, w), dtype=np.float64)


def _window(name: str, n: int) -> FloatArray:
    return np.asarray(signal.get_window(name, n, fftbins=True), dtype=np.float64)


def _circmean_deg(deg: FloatArray) -> float:
    r = np.radians(deg)
    return math.degrees(math.atan2(float(np.mean(np.sin(r))), float(np.mean(np.cos(r))))) % 360.0


# ---------------------------------------------------------------------------------------------
# The FFT part
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Spectra:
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


def _spectra(uw: FloatArray, vw: FloatArray, ww: FloatArray | None,
             p: GpsVelocityParams) -> _Spectra:
    n = p.n_fft
    win = _window(p.window, n)
    scale = 4.0 / (n * float(np.sum(win**2)))
    f = np.asarray(np.fft.rfftfreq(n, 1.0 / p.fs_hz), dtype=np.float64)
    lo, hi = p.band_hz
    band = (f >= lo - 1e-12) & (f <= hi + 1e-12)
    hop = n // 2
    starts = [uw.size - n - j * hop for j in range(p.n_avg)]
    uu = np.zeros(int(band.sum()))
    vv = np.zeros_like(uu)
    uv = np.zeros(uu.size, dtype=np.complex128)
    www = np.zeros_like(uu) if ww is not None else None
    uwx = np.zeros_like(uv) if ww is not None else None
    vwx = np.zeros_like(uv) if ww is not None else None
    for s in starts:
        xu = np.fft.rfft(win * uw[s:s + n])[band]
        xv = np.fft.rfft(win * vw[s:s + n])[band]
        uu += np.abs(xu) ** 2
        vv += np.abs(xv) ** 2
        uv += xu * np.conj(xv)
        if ww is not None and www is not None and uwx is not None and vwx is not None:
            xw = np.fft.rfft(win * ww[s:s + n])[band]
            www += np.abs(xw) ** 2
            uwx += xu * np.conj(xw)
            vwx += xv * np.conj(xw)
    k = scale / p.n_avg
    return _Spectra(
        f[band], uu * k, vv * k, uv * k,
        None if www is None else www * k,
        None if uwx is None else uwx * k,
        None if vwx is None else vwx * k,
        2.0 * p.n_avg,
    )


def _smoothed(e: FloatArray, k: int) -> FloatArray:
    """Moving average over k bins (edges: the mean of the bins there)."""
    if k <= 1 or e.size < k:
        return e.copy()
    num = np.convolve(e, np.ones(k), mode="same")
    den = np.convolve(np.ones(e.size), np.ones(k), mode="same")
    return np.asarray(num / den)


def _axial_diff(a: float, b: float) -> float:
    """Difference of two axes (directions modulo 180 deg), in [0, 90]."""
    d = abs((a - b) % 180.0)
    return min(d, 180.0 - d)


def _groups(e: FloatArray, p: GpsVelocityParams,
            axis: Callable[[int, int], tuple[float, float]] | None = None) -> list[tuple[int, int]]:
    """Bins -> components: contiguous [start, end) ranges covering every bin.

    A watershed on the smoothed energy (valleys = local minima); adjacent ranges are merged when
    the valley between them is shallow (above ``merge_valley`` of the smaller peak) or, when
    ``axis`` gives each range's direction axis and polarisation, when both are well polarised
    (>= 0.5) along axes within ``merge_dir_deg`` and the valley is above ``merge_valley_dir`` of
    the smaller peak: the spikes of one window's periodogram then do not split one wave system.
    """
    n = e.size
    if n == 0:
        return []
    es = _smoothed(e, p.smooth_bins)
    cuts = [0]
    for i in range(1, n - 1):
        if es[i] < es[i - 1] and es[i] <= es[i + 1]:
            cuts.append(i)
    cuts.append(n)
    ranges = [(cuts[j], cuts[j + 1]) for j in range(len(cuts) - 1) if cuts[j + 1] > cuts[j]]
    info = {r: axis(*r) for r in ranges} if axis is not None else {}
    merged = True
    while merged and len(ranges) > 1:
        merged = False
        for j in range(len(ranges) - 1):
            a, b = ranges[j], ranges[j + 1]
            small = min(float(es[a[0]:a[1]].max()), float(es[b[0]:b[1]].max()))
            valley = float(es[b[0]])
            join = valley >= p.merge_valley * small
            if not join and axis is not None:
                (xa, pa), (xb, pb) = info[a], info[b]
                join = (pa >= 0.5 and pb >= 0.5 and _axial_diff(xa, xb) <= p.merge_dir_deg
                        and valley >= p.merge_valley_dir * small)
            if join:
                ranges[j] = (a[0], b[1])
                del ranges[j + 1]
                if axis is not None:
                    info[ranges[j]] = axis(*ranges[j])
                merged = True
                break
    return ranges


@dataclass(frozen=True)
class _Hyp:
    """One reading (direction, branch) of a component."""

    beta: float
    branch: int
    omega_c: float  # wave frequency at the component's encounter frequency
    amp: float
    vel_amp: float
    omega_k: FloatArray  # per bin (NaN: no root)
    amp2_k: FloatArray  # per-bin A_k^2
    n_roots: int
    roots_c: FloatArray  # (3,) roots at the centre


class _FftPart:
    """Eqs. 6-13 on one window's spectra."""

    def __init__(self, sp: _Spectra, p: GpsVelocityParams, heading: float,
                 u_enc_lon: float, u_enc_lat: float, sigma_u: float, sigma_v: float) -> None:
        self.sp, self.p = sp, p
        self.heading = heading
        self.u_lon, self.u_lat = u_enc_lon, u_enc_lat
        self.sigma_u, self.sigma_v = sigma_u, sigma_v
        self.w_obs = 2.0 * math.pi * sp.f_hz
        self.energy = sp.uu + sp.vv
        self.smooth = _smoothed(self.energy, p.smooth_bins)

    # -- the hull's response -------------------------------------------------------------------

    def _lags(self, omega: FloatArray) -> tuple[ComplexArray, ComplexArray]:
        p = self.p
        w = self.w_obs if p.lag_frequency == "encounter" else omega
        return response_complex(w, p.t_lon_s), response_complex(w, p.t_lat_s)  # eq. 7

    def _corrected(self, sl: slice, omega: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                 ComplexArray]:
        hl, ht = self._lags(omega)
        hl = np.where(np.isfinite(hl), hl, 1.0)
        ht = np.where(np.isfinite(ht), ht, 1.0)
        sp = self.sp
        uu = sp.uu[sl] / np.abs(hl) ** 2
        vv = sp.vv[sl] / np.abs(ht) ** 2
        uv = sp.uv[sl] / (hl * np.conj(ht))
        return np.asarray(uu), np.asarray(vv), np.asarray(uv)

    def axis(self, a: int, b: int) -> tuple[float, float]:
        """Direction axis (eq. 8, deg in (-90, 90]) and polarisation of bins [a, b), with the
        lag at the encounter frequency (a first guess, for grouping)."""
        sl = slice(a, b)
        uu, vv, uv = self._corrected(sl, self.w_obs[sl])
        cuu, cvv, cuv = float(np.sum(uu)), float(np.sum(vv)), complex(np.sum(uv))
        tot = cuu + cvv
        if not tot > 0:
            return 0.0, 0.0
        ax = 0.5 * math.degrees(math.atan2(2.0 * cuv.real, cuu - cvv))  # eq. 8
        return ax, math.sqrt((cuu - cvv) ** 2 + 4.0 * cuv.real**2) / tot

    # -- one reading ---------------------------------------------------------------------------

    def _speed_along(self, beta: float) -> float:
        b = math.radians(beta)
        return self.u_lon * math.cos(b) + self.u_lat * math.sin(b)

    def _hyp(self, sl: slice, beta: float, branch: int | None) -> _Hyp | None:
        """Direction beta (refined once after the lag correction) on ``branch`` (None: the
        lowest root at the component's centre)."""
        w_obs = self.w_obs[sl]
        e = self.energy[sl]
        wc = float(np.sum(w_obs * e) / np.sum(e)) if np.sum(e) > 0 else float(np.mean(w_obs))
        for _ in range(2):
            ua = self._speed_along(beta)
            roots_c = wave_frequency_roots(wc, ua, self.p.max_wave_freq_rad_s)
            valid = np.flatnonzero(np.isfinite(roots_c))
            if valid.size == 0:
                return None
            if branch is None:
                br = int(valid[np.argmin(roots_c[valid])])
            elif np.isfinite(roots_c[branch]):
                br = branch
            else:
                return None
            roots_k = wave_frequency_roots(w_obs, ua, self.p.max_wave_freq_rad_s)
            om = roots_k[:, br].copy()
            # bins without a root on this branch: the lowest root they have (else dropped)
            missing = ~np.isfinite(om)
            if np.any(missing):
                om[missing] = np.nanmin(np.where(np.isfinite(roots_k[missing]),
                                                 roots_k[missing], np.inf), axis=1)
                om[~np.isfinite(om)] = np.nan
            # outrun bins see the conjugate lag
            sign = -1.0 if br == 2 else 1.0
            uu, vv, uv = self._corrected(sl, np.where(np.isfinite(om), sign * om, wc))
            cuu, cvv, cuv = float(np.sum(uu)), float(np.sum(vv)), complex(np.sum(uv))
            axis = 0.5 * math.degrees(math.atan2(2.0 * cuv.real, cuu - cvv))  # eq. 8
            new = axis if abs(_w180(axis - beta)) <= 90.0 else _w180(axis + 180.0)
            if abs(_w180(new - beta)) < 0.05:
                beta = new
                break
            beta = new
        ok = np.isfinite(om)
        amp2 = np.where(ok, (uu + vv) / np.where(ok, om, 1.0) ** 2, 0.0)  # eq. 9, in energy
        amp = math.sqrt(float(np.sum(amp2)))
        return _Hyp(beta, br, float(roots_c[br]), amp, math.sqrt(float(np.sum(uu + vv))),
                    np.where(ok, om, np.nan), amp2, int(valid.size), roots_c)

    # -- the 180 deg decision ------------------------------------------------------------------

    def _vertical_vote(self, sl: slice, h: _Hyp) -> float:
        """Quadrature coherence of the vertical (up) and along-wave velocity: > 0 supports the
        reading, < 0 its opposite (module docstring); NaN without vertical data."""
        sp = self.sp
        if sp.ww is None or sp.uw is None or sp.vw is None:
            return math.nan
        b = math.radians(h.beta)
        sign = -1.0 if h.branch == 2 else 1.0
        om = np.where(np.isfinite(h.omega_k), sign * h.omega_k, self.w_obs[sl])
        hl, ht = self._lags(om)
        # X_up conj(X_along) = -conj(X_u conj(X_down)) / conj(H_lon) cos b - (same for v)
        q = -(np.conj(sp.uw[sl]) / np.conj(hl) * math.cos(b)
              + np.conj(sp.vw[sl]) / np.conj(ht) * math.sin(b))
        uu, vv, uv = self._corrected(sl, om)
        along = uu * math.cos(b) ** 2 + vv * math.sin(b) ** 2 \
            + 2.0 * uv.real * math.sin(b) * math.cos(b)
        den = math.sqrt(float(np.sum(sp.ww[sl])) * float(np.sum(along)))
        return float(np.sum(q).imag) / den if den > 0 else math.nan

    # -- a component ---------------------------------------------------------------------------

    def component(self, a: int, b: int) -> tuple[WaveComponent | None, FloatArray, bool]:
        """The component of bins [a, b): its published reading, per-bin A_k^2 (for Hs), and
        whether the vertical velocity decided its direction."""
        sl = slice(a, b)
        p = self.p
        uu, vv, uv = self._corrected(sl, self.w_obs[sl])
        cuu, cvv, cuv = float(np.sum(uu)), float(np.sum(vv)), complex(np.sum(uv))
        tot = cuu + cvv
        if not tot > 0:
            return None, np.zeros(b - a), False
        axis = 0.5 * math.degrees(math.atan2(2.0 * cuv.real, cuu - cvv))  # eq. 8 (in (-90, 90])
        pol = math.sqrt((cuu - cvv) ** 2 + 4.0 * cuv.real**2) / tot
        h_fwd = self._hyp(sl, axis, None)
        h_bwd = self._hyp(sl, _w180(axis + 180.0), None)
        cands = [h for h in (h_fwd, h_bwd) if h is not None]
        if not cands:
            return None, np.zeros(b - a), False
        decided = False
        best = cands[0]
        if len(cands) == 2:
            # each reading with its own lag correction: the true one has a positive quadrature
            # coherence, the other one a smaller (negative) one
            votes = [self._vertical_vote(sl, h) for h in cands]
            if all(math.isfinite(x) for x in votes):
                i_best = int(np.argmax(votes))
                decided = (votes[i_best] >= p.resolve_coherence
                           and votes[i_best] - votes[1 - i_best] >= p.resolve_coherence)
                best = cands[i_best]
        if not decided and len(cands) == 2:
            bow = [h for h in cands if abs(h.beta) >= 90.0]
            stern = [h for h in cands if abs(h.beta) < 90.0]
            pick = bow if p.direction_prior == "bow" else stern
            best = pick[0] if pick else cands[0]
        other = [h for h in cands if h is not best]
        alts: list[Alternative] = []
        for h in other:
            alts.append(self._alt("180", h))
        for br in range(3):
            if br != best.branch and np.isfinite(best.roots_c[br]):
                h2 = self._hyp(sl, best.beta, br)
                if h2 is not None:
                    alts.append(self._alt("branch", h2))
        f_k = self.sp.f_hz[sl]
        e_k = self.energy[sl]
        # the period: the peak of the *elevation* spectrum (A_k^2; the velocity spectrum
        # w^2 F^2 S peaks higher): energy-weighted mean encounter frequency of its lobe (the
        # smoothed A_k^2 above half its maximum), less sensitive than the arg max to the
        # scatter of single bins
        a2s = _smoothed(best.amp2_k, p.smooth_bins) if b - a >= p.smooth_bins else best.amp2_k
        if not np.any(a2s > 0):
            a2s = e_k
        lobe = a2s >= 0.5 * a2s.max()
        wts = best.amp2_k[lobe] if np.sum(best.amp2_k[lobe]) > 0 else a2s[lobe]
        f_peak = float(np.sum(f_k[lobe] * wts) / np.sum(wts))
        ua = self._speed_along(best.beta)
        roots_pk = wave_frequency_roots(2 * math.pi * f_peak, ua, p.max_wave_freq_rad_s)
        w_pk = float(roots_pk[best.branch]) if np.isfinite(roots_pk[best.branch]) \
            else best.omega_c
        # eqs. 10-13
        bb = math.radians(best.beta)
        fl = float(response_magnitude(w_pk if p.lag_frequency == "wave" else 2 * math.pi * f_peak,
                                      p.t_lon_s))
        ft = float(response_magnitude(w_pk if p.lag_frequency == "wave" else 2 * math.pi * f_peak,
                                      p.t_lat_s))
        f_eff = math.sqrt(fl**2 * math.cos(bb) ** 2 + ft**2 * math.sin(bb) ** 2)
        s_u = math.sqrt(self.sigma_u**2 * math.cos(bb) ** 2 + self.sigma_v**2 * math.sin(bb) ** 2)
        dwe_dw = abs(1.0 - 2.0 * w_pk * ua / G)
        s_w = frequency_sigma(p.fs_hz, p.n_fft) / max(dwe_dw, 0.1)  # eq. 12, to wave frequency
        sig = float(amplitude_sigma(best.amp, w_pk, f_eff, s_u, s_w))  # eqs. 10-11
        sig = float(averaged_sigma(sig, b - a))  # eq. 13: the component's own bins
        dof = self.sp.dof * (b - a) / _enbw_bins(p.window)
        sig_samp = best.amp / math.sqrt(2.0 * max(dof, 1.0))
        dir_to = (best.beta + self.heading) % 360.0
        comp = WaveComponent(
            period_s=2.0 * math.pi / w_pk,
            amplitude_m=best.amp,
            height_m=2.0 * best.amp,
            rel_dir_deg=_w180(best.beta),
            dir_to_deg=dir_to,
            dir_from_deg=(dir_to + 180.0) % 360.0,
            sigma_amplitude_m=sig,
            sigma_sampling_m=sig_samp,
            encounter_period_s=1.0 / f_peak,
            f_lo_hz=float(f_k[0]),
            f_hi_hz=float(f_k[-1]),
            n_bins=b - a,
            velocity_amplitude_m_s=best.vel_amp,
            branch=BRANCHES[best.branch],
            following_sea_ambiguous=best.n_roots > 1,
            direction_ambiguous=not decided and len(cands) == 2,
            polarisation=pol,
            alternatives=tuple(alts),
        )
        return comp, best.amp2_k, decided

    def _alt(self, kind: str, h: _Hyp) -> Alternative:
        dir_to = (h.beta + self.heading) % 360.0
        return Alternative(kind, BRANCHES[h.branch], 2.0 * math.pi / h.omega_c, h.amp,
                           _w180(h.beta), (dir_to + 180.0) % 360.0)


def _enbw_bins(window: str) -> float:
    """Equivalent noise bandwidth of the window, in bins (Hann 1.5, boxcar 1)."""
    w = _window(window, 1024)
    return float(w.size * np.sum(w**2) / np.sum(w) ** 2)


# ---------------------------------------------------------------------------------------------
# The current filter (the water-speed model)
# ---------------------------------------------------------------------------------------------


class _CurrentFilter:
    """Kalman filter on (c_N, c_E, s, b): module docstring, "The water-speed model".

    ``b`` is the log's scale error (the log reads ``s (1 + b)``): observable from course
    changes, it stays at its prior without a log or on a straight leg.
    """

    def __init__(self, p: GpsVelocityParams) -> None:
        self.p = p
        self.x: FloatArray | None = None
        self.P = self._prior()
        self.k_last: int | None = None
        # (k, s) after each update: the speed through the water the SUB uses
        self.history: deque[tuple[int, float]] = deque(maxlen=4096)

    def _prior(self) -> FloatArray:
        return np.diag([1.0, 1.0, 9.0, self.p.log_scale_sigma**2])

    def step(self, k: int, zv: FloatArray, he: FloatArray, rot_rad_s: float,
             z_log: float, drifting: bool) -> None:
        p = self.p
        if self.x is None:
            s0 = 0.0 if drifting else (z_log if math.isfinite(z_log) else
                                       float(np.hypot(zv[0], zv[1])))
            self.x = np.array([0.0, 0.0, s0, 0.0])
            self.P = self._prior()
        else:
            dt = (k - (self.k_last if self.k_last is not None else k)) / p.fs_hz
            self.P = self.P + np.diag([p.current_q_m_s**2, p.current_q_m_s**2,
                                       p.speed_q_m_s**2, p.log_scale_q**2]) * dt
        self.k_last = k
        x = self.x
        # LPF(V') = c + s LPF(e_psi): linear
        rows = [np.array([[1.0, 0.0, he[0], 0.0], [0.0, 1.0, he[1], 0.0]])]
        pred = [rows[0] @ x]
        zs = [zv]
        perp = np.array([-he[1], he[0]])
        rs = [np.eye(2) * p.current_meas_sigma_m_s**2
              + np.outer(perp, perp) * (p.drift_sigma_m * rot_rad_s) ** 2]
        if drifting:
            rows.append(np.array([[0.0, 0.0, 1.0, 0.0]]))
            pred.append(np.array([x[2]]))
            zs.append(np.array([0.0]))
            rs.append(np.array([[1e-6]]))
        elif math.isfinite(z_log):
            # the log reads s (1 + b): linearised at the prediction (extended Kalman filter)
            rows.append(np.array([[0.0, 0.0, 1.0 + x[3], x[2]]]))
            pred.append(np.array([x[2] * (1.0 + x[3])]))
            zs.append(np.array([z_log]))
            rs.append(np.array([[p.log_sigma_m_s**2]]))
        h = np.vstack(rows)
        y = np.concatenate(zs) - np.concatenate(pred)
        rr = np.zeros((y.size, y.size))
        rr[:2, :2] = rs[0]
        if len(rs) > 1:
            rr[2:, 2:] = rs[1]
        sm = h @ self.P @ h.T + rr
        kg = np.linalg.solve(sm, h @ self.P).T
        self.x = x + kg @ y
        ikh = np.eye(4) - kg @ h
        self.P = ikh @ self.P @ ikh.T + kg @ rr @ kg.T  # Joseph form
        self.history.append((k, float(self.x[2])))

    def speed_at(self, ks: IntArray, fallback: float) -> FloatArray:
        if not self.history:
            return np.full(ks.size, fallback)
        hk = np.array([h[0] for h in self.history], dtype=np.float64)
        hs = np.array([h[1] for h in self.history])
        return np.asarray(np.interp(ks.astype(np.float64), hk, hs))

    def current(self) -> tuple[float, float, float]:
        """(c_N, c_E, worst-direction sigma)."""
        if self.x is None:
            return math.nan, math.nan, math.inf
        ev = np.linalg.eigvalsh(self.P[:2, :2])
        return float(self.x[0]), float(self.x[1]), math.sqrt(max(float(ev[-1]), 0.0))


# ---------------------------------------------------------------------------------------------
# Resampling
# ---------------------------------------------------------------------------------------------

# Grid columns: u, v, heading (unwrapped), sigma_u, sigma_v, stw, stw_transverse, w_down
_U, _V, _H, _SU, _SV, _STW, _STWT, _W = range(8)
_NCOL = 8


class _Resampler:
    """Linear interpolation onto ``k * dt_ns``; u, v, heading must be finite (else the sample is
    dropped), the optional columns may be NaN (missing). Intervals longer than ``max_gap_ns``
    produce no grid points (the consumer sees the jump in k). The heading is unwrapped."""

    def __init__(self, dt_ns: int, max_gap_ns: int) -> None:
        self.dt = dt_ns
        self.max_gap = max_gap_ns
        self.dropped = 0
        self._t: int | None = None
        self._v: FloatArray | None = None
        self._next_k: int | None = None

    def push(self, t_ns: IntArray, v: FloatArray) -> tuple[IntArray, FloatArray]:
        empty = (np.zeros(0, dtype=np.int64), np.zeros((0, _NCOL)))
        good = np.all(np.isfinite(v[:, :3]), axis=1)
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
            return empty
        if self._t is not None and self._v is not None:
            t = np.concatenate([[self._t], t])
            v = np.concatenate([self._v[None, :], v])
        v[1:, _H] = v[0, _H] + np.cumsum(_wrap180(np.diff(v[:, _H])))
        self._t, self._v = int(t[-1]), v[-1].copy()
        if t.size < 2:
            return empty
        dt = self.dt
        k0 = self._next_k if self._next_k is not None else -(-int(t[0]) // dt)
        k1 = int(t[-1]) // dt
        if k1 < k0:
            return empty
        ks = np.arange(k0, k1 + 1, dtype=np.int64)
        self._next_k = k1 + 1
        g = ks * dt
        j = np.clip(np.searchsorted(t, g, side="right") - 1, 0, t.size - 2)
        span = t[j + 1] - t[j]
        ok = (span <= self.max_gap) | (g == t[j]) | (g == t[j + 1])
        f = ((g - t[j]) / span)[:, None]
        vals = v[j] + f * (v[j + 1] - v[j])
        exact_hi = g == t[j + 1]
        vals[exact_hi] = v[j + 1][exact_hi]  # NaN neighbours do not spoil an exact hit
        exact_lo = g == t[j]
        vals[exact_lo] = v[j][exact_lo]
        return ks[ok], np.asarray(vals[ok], dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# The online estimator
# ---------------------------------------------------------------------------------------------


class GpsVelocityEstimator:
    """Online current and wave components from VI-GPS velocities (module docstring).

    Parameters
    ----------
    params : GpsVelocityParams, optional

    Examples
    --------
    >>> est = GpsVelocityEstimator(GpsVelocityParams.preset("paper-5hz"))
    >>> for e in est.update(t_ns, u, v, heading):  # doctest: +SKIP
    ...     publish("/waves/gps_velocity", e.to_message())
    """

    def __init__(self, params: GpsVelocityParams | None = None) -> None:
        self.params = p = params or GpsVelocityParams()
        self._sos = signal.butter(p.lowpass_order, p.current_cutoff_hz, fs=p.fs_hz,
                                  output="sos")
        self._zi0 = signal.sosfilt_zi(self._sos)
        self._period = (
            max(1, round(p.publish_period_s * 1e9 / p.dt_ns))
            if math.isfinite(p.publish_period_s) else 0
        )
        self._maxbuf = p.window_samples + p.margin_samples
        self.reset()

    @property
    def publish_period_ns(self) -> int:
        """Time between publish boundaries (0: never publishes). An estimate can only come out
        once a sample at or after the next boundary arrives, so a caller may hold samples back
        and hand them over together when one reaches a boundary, without changing anything."""
        return self._period * self.params.dt_ns

    def reset(self) -> None:
        """Forget everything: data, filters, the current."""
        p = self.params
        self._rs = _Resampler(p.dt_ns, round(p.max_gap_s * 1e9))
        self._kf = _CurrentFilter(p)
        self._buf = np.zeros((0, _NCOL))
        self._buf_k0 = 0
        self._last_k: int | None = None
        self._seg_k0 = 0
        self._zi: FloatArray | None = None  # causal LPF state: (sections, 2, columns)
        self._last_h: float | None = None
        self._last_log: tuple[int, float, float] | None = None

    # -- input ----------------------------------------------------------------------------------

    def update(
        self,
        t_ns: ArrayLike,
        u_m_s: ArrayLike,
        v_m_s: ArrayLike,
        heading_deg: ArrayLike,
        *,
        sigma_u_m_s: ArrayLike | None = None,
        sigma_v_m_s: ArrayLike | None = None,
        stw_m_s: ArrayLike | None = None,
        stw_transverse_m_s: ArrayLike | None = None,
        w_down_m_s: ArrayLike | None = None,
    ) -> list[GpsWaveEstimate]:
        """Add samples; return the estimates whose publish times they reached.

        Parameters
        ----------
        t_ns : array_like of int, shape (n,)
            Sample times (``t_valid_ns``), increasing; earlier samples are dropped.
        u_m_s, v_m_s : array_like, shape (n,)
            Surge and sway over ground at the reference point, heading axes.
        heading_deg : array_like, shape (n,)
        sigma_u_m_s, sigma_v_m_s : array_like, optional
            Their standard deviations (``/nav/body_velocity``); else ``sigma_velocity_m_s``.
        stw_m_s, stw_transverse_m_s : array_like, optional
            Speed log at the same times (NaN where none): ahead, and to starboard.
        w_down_m_s : array_like, optional
            Vertical velocity of the reference point over ground, positive down.

        Returns
        -------
        list of GpsWaveEstimate
            One per publish time (multiples of ``publish_period_s``) reached with a full window
            of gap-free data before it.
        """
        t = np.atleast_1d(np.asarray(t_ns)).astype(np.int64)
        n = t.size

        def col(x: ArrayLike | None, default: float) -> FloatArray:
            if x is None:
                return np.full(n, default)
            a = np.atleast_1d(np.asarray(x, dtype=np.float64))
            if a.shape != t.shape:
                raise ValueError("all inputs must be 1-D arrays of the length of t_ns")
            return a

        cols = [col(u_m_s, math.nan), col(v_m_s, math.nan), col(heading_deg, math.nan),
                col(sigma_u_m_s, math.nan), col(sigma_v_m_s, math.nan), col(stw_m_s, math.nan),
                col(stw_transverse_m_s, math.nan), col(w_down_m_s, math.nan)]
        if t.ndim != 1:
            raise ValueError("t_ns must be 1-D")
        ks, vals = self._rs.push(t, np.stack(cols, axis=1))
        return ingest_and_publish(ks, vals, self._period, self._ingest, self.estimate)

    def update_samples(self, samples: Iterable[object]) -> list[GpsWaveEstimate]:
        """Add sample objects in time order: ``/nav/body_velocity`` records (anything with
        ``t_valid_ns``, ``u_m_s``, ``v_m_s``, ``heading_deg`` and optionally ``sigma_u_m_s``,
        ``sigma_v_m_s``, ``vd_m_s``/``w_down_m_s``) and :class:`~gateway.samples.Sample` objects
        whose payload is a :class:`drivers.base.WaterSpeed` (a log: it serves the velocity
        epochs up to ``log_max_age_s`` after it)."""
        rows: list[tuple[int, float, float, float, float, float, float, float, float]] = []
        max_age = round(self.params.log_max_age_s * 1e9)
        # Attributes are read straight and a sample without them skipped on AttributeError: this
        # runs for every velocity epoch, and a hasattr/getattr per field cost more than the rest.
        s: Any
        for s in samples:
            payload = getattr(s, "payload", None)
            if payload is not None and hasattr(payload, "stw_m_s"):
                stw = payload.stw_m_s
                tr = getattr(payload, "transverse_m_s", None)
                if stw is not None and getattr(payload, "valid", True):
                    self._last_log = (int(getattr(s, "t_valid_ns", 0)), float(stw),
                                      math.nan if tr is None else float(tr))
                continue
            try:
                t = int(s.t_valid_ns)
                u, v, hdg = s.u_m_s, s.v_m_s, s.heading_deg
            except AttributeError:
                continue
            stw_v, stw_t = math.nan, math.nan
            if self._last_log is not None and 0 <= t - self._last_log[0] <= max_age:
                stw_v, stw_t = self._last_log[1], self._last_log[2]
            w = getattr(s, "w_down_m_s", getattr(s, "vd_m_s", None))
            rows.append((t, _f(u), _f(v), _f(hdg), _f(getattr(s, "sigma_u_m_s", None)),
                         _f(getattr(s, "sigma_v_m_s", None)), stw_v, stw_t, _f(w)))
        if not rows:
            return []
        a = np.array([r[1:] for r in rows], dtype=np.float64)
        return self.update(np.array([r[0] for r in rows], dtype=np.int64), a[:, 0], a[:, 1],
                           a[:, 2], sigma_u_m_s=a[:, 3], sigma_v_m_s=a[:, 4], stw_m_s=a[:, 5],
                           stw_transverse_m_s=a[:, 6], w_down_m_s=a[:, 7])

    # -- the grid -------------------------------------------------------------------------------

    def _log_mode(self) -> bool:
        return self.params.water_speed in ("auto", "log")

    def _ingest(self, ks: IntArray, vals: FloatArray) -> None:
        if ks.size == 0:
            return
        cuts = np.flatnonzero(np.diff(ks) != 1) + 1
        for kk, vv in zip(np.split(ks, cuts), np.split(vals, cuts), strict=True):
            if self._last_k is None or int(kk[0]) != self._last_k + 1:
                self._buf = np.zeros((0, _NCOL))
                self._buf_k0 = int(kk[0])
                self._seg_k0 = int(kk[0])
                self._zi = None
            self._last_k = int(kk[-1])
            self._buf = np.concatenate([self._buf, vv])
            if self._buf.shape[0] > self._maxbuf:
                drop = self._buf.shape[0] - self._maxbuf
                self._buf = self._buf[drop:]
                self._buf_k0 += drop
            self._current_filter(kk, vv)

    def _current_filter(self, ks: IntArray, vals: FloatArray) -> None:
        """Causal low-pass of the filter's inputs and its updates every ``update_samples``."""
        p = self.params
        psi = np.radians(vals[:, _H])
        c, s = np.cos(psi), np.sin(psi)
        u, v = vals[:, _U], vals[:, _V]
        vt = np.nan_to_num(vals[:, _STWT], nan=0.0)
        vt = vt if self._log_mode() else np.zeros_like(vt)
        # V' = V_OG - v_tw e_perp, earth frame
        vn = u * c - v * s + vt * s
        ve = u * s + v * c - vt * c
        stw = vals[:, _STW] if self._log_mode() else np.full(ks.size, np.nan)
        has_log = np.isfinite(stw)
        hk = vals[:, _H]
        prev = self._last_h if self._last_h is not None and self._zi is not None else hk[0]
        rot = np.radians(np.diff(np.concatenate([[prev], hk]))) * p.fs_hz
        self._last_h = float(hk[-1])
        x = np.stack([vn, ve, c, s, np.nan_to_num(stw, nan=0.0), has_log.astype(np.float64),
                      np.abs(rot)], axis=1)
        if self._zi is None:
            self._zi = self._zi0[:, :, None] * x[0][None, None, :]
        y, self._zi = signal.sosfilt(self._sos, x, axis=0, zi=self._zi)
        m = p.update_samples
        settle = round(1.0 / p.current_cutoff_hz * p.fs_hz)
        drifting = p.water_speed == "drifting"
        for i in np.flatnonzero(ks % m == 0):
            k = int(ks[i])
            if k - self._seg_k0 < settle:
                continue
            zl = math.nan
            if y[i, 5] > 0.99:  # the log covered the whole low-pass memory
                zl = float(y[i, 4] / y[i, 5])
            he = np.array([y[i, 2], y[i, 3]])
            self._kf.step(k, y[i, :2], he, float(y[i, 6]), zl, drifting)

    # -- the estimate ---------------------------------------------------------------------------

    def estimate(self) -> GpsWaveEstimate | None:
        """The estimate from the newest ``window_samples`` grid samples (None until a full
        window of gap-free data is there)."""
        p = self.params
        buf = self._buf
        nwin = p.window_samples
        if buf.shape[0] < nwin:
            return None
        ks = self._buf_k0 + np.arange(buf.shape[0], dtype=np.int64)
        psi = np.radians(buf[:, _H])
        c, s = np.cos(psi), np.sin(psi)
        u, v = buf[:, _U], buf[:, _V]
        log_mode = self._log_mode()
        has_log = np.isfinite(buf[:, _STW]) if log_mode else np.zeros(buf.shape[0], dtype=bool)
        vt = np.nan_to_num(buf[:, _STWT], nan=0.0) if log_mode else np.zeros(buf.shape[0])
        if np.any(vt != 0.0):
            vt = signal.sosfiltfilt(self._sos, vt, padlen=min(vt.size - 1, 3 * nwin))
        fallback = 0.0 if p.water_speed == "drifting" else float(np.hypot(np.mean(u),
                                                                          np.mean(v)))
        s_tw = np.zeros(ks.size) if p.water_speed == "drifting" \
            else self._kf.speed_at(ks, fallback)
        # SUB: U = U_OG - U_TW, to the earth frame
        du, dv = u - s_tw, v - vt
        dn = du * c - dv * s
        de = du * s + dv * c
        # SPLITTER: zero-phase low-pass within the buffer; the rest is the wave part
        pad = min(buf.shape[0] - 1, p.margin_samples)
        dn_w = dn - signal.sosfiltfilt(self._sos, dn, padlen=pad)
        de_w = de - signal.sosfiltfilt(self._sos, de, padlen=pad)
        uw = dn_w * c + de_w * s  # back to the heading axes for the FFT part
        vw = -dn_w * s + de_w * c
        wd = buf[-nwin:, _W]
        ww: FloatArray | None = None
        if np.all(np.isfinite(wd)):
            wall = buf[:, _W]
            ok = np.isfinite(wall)
            wfull = np.where(ok, wall, float(np.mean(wd)))
            ww = (wfull - signal.sosfiltfilt(self._sos, wfull, padlen=pad))[-nwin:]
        sl = slice(buf.shape[0] - nwin, buf.shape[0])
        hdg_w = np.degrees(psi[sl])
        heading = _circmean_deg(hdg_w)
        span = float(np.max(buf[sl, _H]) - np.min(buf[sl, _H]))
        s_mean = float(np.mean(s_tw[sl]))
        vt_mean = float(np.mean(vt[sl]))
        if p.encounter_velocity == "ground":
            e_lon, e_lat = float(np.mean(u[sl])), float(np.mean(v[sl]))
        else:
            e_lon, e_lat = s_mean, vt_mean
        su = buf[sl, _SU]
        sv = buf[sl, _SV]
        sig_u = float(np.sqrt(np.nanmean(su**2))) if np.any(np.isfinite(su)) \
            else p.sigma_velocity_m_s
        sig_v = float(np.sqrt(np.nanmean(sv**2))) if np.any(np.isfinite(sv)) \
            else p.sigma_velocity_m_s
        sp = _spectra(uw[sl], vw[sl], ww, p)
        part = _FftPart(sp, p, heading, e_lon, e_lat, sig_u, sig_v)
        comps: list[WaveComponent] = []
        amp2 = np.zeros(sp.f_hz.size)
        vertical = False
        for a, b in _groups(part.energy, p, part.axis):
            comp, a2, dec = part.component(a, b)
            amp2[a:b] = a2
            vertical |= dec
            if comp is not None:
                comps.append(comp)
        hs = 4.0 * math.sqrt(float(np.sum(amp2)) / 2.0)
        total = float(np.sum(amp2))
        comps = [cp for cp in comps if cp.amplitude_m**2 >= p.min_component_fraction * total]
        comps.sort(key=lambda cp: -cp.amplitude_m)
        comps = comps[: p.max_components]
        cn, ce, csig = self._kf.current()
        observable = csig <= p.current_sigma_max_m_s
        if p.water_speed == "drifting":
            model = "drifting"
        elif log_mode and np.any(has_log[sl]):
            model = "log"
        else:
            model = "constant-speed"
        flags: list[str] = []
        if span > p.heading_tol_deg:
            flags.append("turning")
        if not observable:
            flags.append("current_unobservable")
        if p.water_speed == "log" and not np.all(has_log[sl]):
            flags.append("log_missing")
        if any(cp.direction_ambiguous for cp in comps):
            flags.append("direction_ambiguous")
        if any(cp.following_sea_ambiguous for cp in comps):
            flags.append("following_sea_ambiguous")
        if vertical:
            flags.append("vertical_used")
        dt = p.dt_ns
        return GpsWaveEstimate(
            t_ns=int(ks[-1]) * dt,
            window_start_ns=int(ks[sl.start]) * dt,
            window_end_ns=int(ks[-1]) * dt,
            current_speed_m_s=math.hypot(cn, ce),
            current_dir_to_deg=math.degrees(math.atan2(ce, cn)) % 360.0 if math.isfinite(cn)
            else math.nan,
            sigma_current_m_s=csig,
            current_observable=observable,
            hs_m=hs,
            components=tuple(comps),
            heading_deg=heading,
            speed_through_water_m_s=s_mean,
            water_speed_source="log" if model == "log" else "model",
            water_speed_model=model,
            steady=span <= p.heading_tol_deg,
            flags=tuple(flags),
            frequency_hz=sp.f_hz,
            velocity_spectrum_m2_s2=part.energy,
        )


def _f(x: object) -> float:
    if x is None:
        return math.nan
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


# ---------------------------------------------------------------------------------------------
# Batch
# ---------------------------------------------------------------------------------------------


def estimate_gps_velocity(
    t_ns: ArrayLike,
    u_m_s: ArrayLike,
    v_m_s: ArrayLike,
    heading_deg: ArrayLike,
    stw: ArrayLike | None = None,
    params: GpsVelocityParams | None = None,
    *,
    stw_transverse_m_s: ArrayLike | None = None,
    sigma_u_m_s: ArrayLike | None = None,
    sigma_v_m_s: ArrayLike | None = None,
    w_down_m_s: ArrayLike | None = None,
) -> GpsWaveEstimate:
    """Current and wave components of a record: the estimate at its end.

    The same computation as :class:`GpsVelocityEstimator` (the current filter runs over the
    whole record; the FFT part uses its newest ``window_samples``).

    Parameters
    ----------
    t_ns, u_m_s, v_m_s, heading_deg : array_like, shape (n,)
        As :meth:`GpsVelocityEstimator.update`.
    stw : array_like, optional
        Speed through the water ahead (a log), NaN where none.
    params : GpsVelocityParams, optional
    stw_transverse_m_s, sigma_u_m_s, sigma_v_m_s, w_down_m_s : array_like, optional

    Raises
    ------
    ValueError
        When the record's newest gap-free stretch is shorter than one window.
    """
    p = (params or GpsVelocityParams()).with_(publish_period_s=math.inf)
    est = GpsVelocityEstimator(p)
    est.update(t_ns, u_m_s, v_m_s, heading_deg, sigma_u_m_s=sigma_u_m_s,
               sigma_v_m_s=sigma_v_m_s, stw_m_s=stw, stw_transverse_m_s=stw_transverse_m_s,
               w_down_m_s=w_down_m_s)
    out = est.estimate()
    if out is None:
        raise ValueError(f"need {p.window_samples} gap-free samples at {p.fs_hz} Hz "
                         f"({p.window_samples / p.fs_hz:.0f} s) at the end of the record")
    return out

