"""Online calibration of the GPS-velocity estimator's hull lags (Arai et al. 2011, eq. 7's
``T_lon``, ``T_lat``) against the motion-RAO estimator's wave spectrum: the same waves seen
through two transfer functions.

:class:`LagCalibrator` (sans-I/O: ``update``, ``reset``, explicit state) pairs each
:class:`~gateway.estimators.gps_velocity.GpsWaveEstimate` with the newest
:class:`~gateway.estimators.motion_rao.WaveEstimate`, predicts the surge and sway velocity
spectra the GPS should have seen without lag, and accumulates the evidence on ``(T_lon, T_lat)``
with a forgetting time (the complex 2x2 spectral likelihood of surge and sway, the spreading and
the reference's direction profiled); :class:`LagCalibration` is the result (with sigmas, the
common T of the direction-free total, and whether the split between the two is resolved);
:func:`calibrate_lags` is the batch form. It sits above both estimator packages, which never
import it (``.importlinter``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gateway.angles import wrap180_scalar
from gateway.encounter import encounter_frequency
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.gps_velocity.results import GpsWaveEstimate
from gateway.estimators.gps_velocity.spectra import window_leakage
from gateway.estimators.motion_rao.results import WaveEstimate

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_OSR = 8  # sub-bins per GPS bin for the encounter mapping and the window's leakage
_N_DIR = 72  # directions of the spreading quadrature (5 deg)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class LagCalibrationParams:
    """Settings of :class:`LagCalibrator`.

    Parameters
    ----------
    forget_s : float
        e-folding time of the accumulated evidence, s (the lags are the hull's, but they change
        with speed and loading).
    t_min_s, t_max_s : float
        Range of the search for ``T_lon``, ``T_lat``, s (a log-spaced grid; an optimum on its
        edge is flagged ``at_bound`` and not valid).
    n_grid : int
        Grid points per axis.
    spreading_s : float
        The cos-2s spreading ``D ~ cos^2s(delta / 2)`` (Longuet-Higgins et al. 1963, the
        simulator's) assumed about the motion-RAO's mean direction (its estimate carries none):
        it shares the energy between surge and sway, ``E[cos 2 delta] = s (s - 1) / ((s + 1)
        (s + 2))`` (0.4 for s = 4; ``s / (s + 1)`` is the first moment ``E[cos delta]``).
    spreading_sigma : float
        Standard deviation of that ``E[cos 2 delta]``.
    direction_sigma_deg : float
        Standard deviation of the motion-RAO's mean direction, deg. With ``spreading_sigma`` it
        makes the prior of each window's surge share ``c = E[cos^2 beta]``, which every window
        also fits (both 0: fixed).
    min_energy_fraction : float
        Bins where the predicted (lag-free) velocity energy over ``w_e^2`` (nearly the elevation
        spectrum) is below this fraction of its maximum are not fitted (the tails carry the GPS
        noise, the reference's least reliable part and its band edges).
    reference_scale_sigma : float
        Relative standard deviation of the motion-RAO spectrum's energy scale (a bias the windows
        do not average out), carried into the sigmas.
    max_split_sigma : float
        ``T_lon`` and ``T_lat`` are reported separately only while ``sigma(ln(T_lon / T_lat))``
        stays below this; otherwise one common T (flag ``common_t``).
    use_cross : bool
        Fit the surge-sway cross-spectrum too (the complex 2x2 likelihood: the GPS's own
        evidence on the direction and spreading); False: the two auto-spectra only.
    mature_segments : int
        A motion-RAO estimate resting on fewer Welch segments (``n_windows``) counts in
        proportion (an immature reference spectrum).
    min_weight : float
        Independent FFT segments of new data (``n_fft`` samples each) needed before a result is
        ``valid``: a GPS window of ``n_avg`` half-overlapping segments spans ``(n_avg + 1) / 2``
        of them.
    max_offset_s : float
        The two estimates' windows must end within this of each other.
    max_speed_change_m_s : float
        A reference at a speed further than this from the evidence's (weighted mean) starts the
        evidence afresh: a hull's lags may change with its speed.
    max_edge_fraction : float
        A reference spectrum still above this fraction of its peak at an edge of its band is
        truncated: such a window is skipped.
    """

    forget_s: float = 3600.0
    t_min_s: float = 0.5
    t_max_s: float = 120.0
    n_grid: int = 97
    spreading_s: float = 4.0
    spreading_sigma: float = 0.3
    direction_sigma_deg: float = 10.0
    mature_segments: int = 8
    use_cross: bool = True
    min_energy_fraction: float = 0.3
    reference_scale_sigma: float = 0.2
    max_split_sigma: float = 0.2
    min_weight: float = 2.0
    max_offset_s: float = 120.0
    max_speed_change_m_s: float = 2.0
    max_edge_fraction: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.forget_s) and self.forget_s > 0):
            raise ValueError("forget_s must be finite and > 0")
        if not 0 < self.t_min_s < self.t_max_s < math.inf:
            raise ValueError("need 0 < t_min_s < t_max_s < inf")
        if self.n_grid < 9:
            raise ValueError("n_grid must be >= 9")
        if not (math.isfinite(self.spreading_s) and self.spreading_s >= 0):
            raise ValueError("spreading_s must be finite and >= 0")
        for name in ("spreading_sigma", "direction_sigma_deg", "reference_scale_sigma",
                     "min_weight", "max_offset_s", "max_speed_change_m_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")
        for name in ("min_energy_fraction", "max_edge_fraction"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"{name} must be in [0, 1)")
        if self.mature_segments < 1:
            raise ValueError("mature_segments must be >= 1")
        if not self.max_split_sigma > 0:
            raise ValueError("max_split_sigma must be > 0")


@dataclass(frozen=True)
class LagCalibration:
    """The calibrated lags of eq. 7 (one result of :class:`LagCalibrator`).

    Attributes
    ----------
    t_ns : int
        End of the newest GPS window used.
    t_lon_s, t_lat_s : float
        The lags to use, s: the separate fit when ``split``, else both the common T.
    sigma_t_lon_s, sigma_t_lat_s : float
        Their standard deviations, s (fit curvature, inflated by the residual scatter, and the
        reference's scale uncertainty).
    t_common_s, sigma_t_common_s : float
        The fit with ``T_lon = T_lat``, s.
    split : bool
        The data resolve ``T_lon`` and ``T_lat`` separately (``sigma(ln(T_lon / T_lat)) <=
        max_split_sigma``); False: both are the common T.
    valid : bool
        Enough independent segments of data (``min_weight``) and an optimum inside the search
        range.
    n_windows : int
        Windows that contributed since the last reset.
    weight : float
        Their weight now: independent windows (new data per window over the window's length),
        decayed with ``forget_s``.
    dispersion : float
        Observed over expected scatter of the spectra about the fitted model (1: sampling noise
        only).
    flags : tuple of str
        ``common_t``, ``at_bound``, ``few_windows``.
    """

    t_ns: int
    t_lon_s: float
    t_lat_s: float
    sigma_t_lon_s: float
    sigma_t_lat_s: float
    t_common_s: float
    sigma_t_common_s: float
    split: bool
    valid: bool
    n_windows: int
    weight: float
    dispersion: float
    flags: tuple[str, ...] = ()

    def to_message(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers become null)."""
        return {
            "t_lon_s": _num(self.t_lon_s), "t_lat_s": _num(self.t_lat_s),
            "sigma_t_lon_s": _num(self.sigma_t_lon_s),
            "sigma_t_lat_s": _num(self.sigma_t_lat_s),
            "t_common_s": _num(self.t_common_s),
            "sigma_t_common_s": _num(self.sigma_t_common_s),
            "split": self.split, "valid": self.valid, "n_windows": int(self.n_windows),
            "weight": _num(self.weight), "dispersion": _num(self.dispersion),
            "flags": list(self.flags),
        }


def lag_power(omega_e_rad_s: FloatArray, t_const_s: FloatArray) -> FloatArray:
    """``|F|^2`` of eq. 7 on a grid: rows the lags, columns the encounter frequencies.

    Parameters
    ----------
    omega_e_rad_s : ndarray, shape (n,)
        Encounter frequencies, rad/s.
    t_const_s : ndarray, shape (m,)
        T_lon or T_lat, s.

    Returns
    -------
    ndarray, shape (m, n)
        ``1 / (1 + (T w / 2 pi)^2)`` (the square of eq. 7).

    Examples
    --------
    >>> float(lag_power(np.array([2 * math.pi / 6.0]), np.array([6.0]))[0, 0])
    0.5
    """
    x = np.outer(t_const_s, omega_e_rad_s) / (2.0 * math.pi)
    return np.asarray(1.0 / (1.0 + x**2))  # eq. 7, squared


def predicted_velocity_spectra(gps: GpsWaveEstimate, motion: WaveEstimate,
                               gps_params: GpsVelocityParams, spreading_s: float
                               ) -> tuple[FloatArray, FloatArray, float]:
    """The surge and sway velocity spectra the GPS estimator should have measured without the
    hull's lag, from the motion-RAO wave spectrum, in the GPS estimate's units and bins.

    Parameters
    ----------
    gps : GpsWaveEstimate
        Its bins (``frequency_hz``), heading and speed through the water.
    motion : WaveEstimate
        ``omega_rad_s``, ``spectrum_m2_s`` (absolute domain) and ``dir_to_deg``.
    gps_params : GpsVelocityParams
        The GPS estimator's settings (window, segment, splitter).
    spreading_s : float
        cos-2s spreading about the mean direction.

    Returns
    -------
    m_uu, m_vv : ndarray
        Per GPS bin, ``A_k^2`` units ((m/s)^2 per bin, as ``C_uu``, ``C_vv``).
    cos2 : float
        ``cos 2 beta`` of the mean relative direction.

    Notes
    -----
    Each wave (frequency w, relative direction beta) has the surface particle velocity ``w zeta``
    along its propagation (Newman 1977, eq. 6.23), ``cos beta`` of it in surge and ``sin beta`` in
    sway, met at the encounter frequency of eq. 6, ``w_e = w - w^2 U cos(beta) / g``. Energy is
    kept between the domains, so on each root ``w_j`` of eq. 6

        S_uu(w_e) = sum_j w_j^2 E[cos^2 beta] S(w_j) / |dw_e/dw|(w_j)

    (``S_vv`` with ``sin^2``). The sum over roots with the Jacobian is done as a push-forward:
    the spectrum on a fine grid of w and of directions (a cos-2s spreading about the motion-RAO's
    direction) is binned at ``|w_e|``, which has no singularity where ``dw_e/dw = 0`` in
    following seas. The GPS estimator's own processing is applied to the prediction: its
    splitter (``1 - |H_LP|^2`` of the zero-phase Butterworth) and its data window's leakage
    across bins. At zero speed, and for any direction, ``S_uu + S_vv = w^2 S(w)``.

    References
    ----------
    .. [1] Y. Arai et al., "Onboard Wave Sensing with Velocity Information GPS", TransNav 5(1),
       2011 (eqs. 6, 7).
    .. [2] U. D. Nielsen, "Transformation of a wave energy spectrum from encounter to absolute
       domain when observing from an advancing ship", Appl. Ocean Res. 69, 2017.
    """
    f_k = np.asarray(gps.frequency_hz, dtype=np.float64)
    df = gps_params.fs_hz / gps_params.n_fft
    om = np.asarray(motion.omega_rad_s, dtype=np.float64)
    s_m = np.nan_to_num(np.asarray(motion.spectrum_m2_s, dtype=np.float64), nan=0.0)
    s_m = np.maximum(s_m, 0.0)
    beta0 = math.radians(wrap180_scalar(motion.dir_to_deg - gps.heading_deg))
    speed = _reference_speed(motion)
    # fine wave-frequency grid over the reference's band, the spectrum linear between bins
    dw_ref = float(np.median(np.diff(om))) if om.size > 1 else 0.01
    w_f = np.linspace(om[0] - dw_ref / 2, om[-1] + dw_ref / 2, max(400, 8 * om.size))
    w_f = w_f[w_f > 0]
    e_f = np.interp(w_f, om, s_m, left=0.0, right=0.0) * (w_f[1] - w_f[0])  # variance per cell
    delta = np.linspace(-math.pi, math.pi, _N_DIR, endpoint=False)
    d_w = np.cos(delta / 2.0) ** (2.0 * spreading_s)  # cos-2s (Longuet-Higgins et al. 1963)
    d_w = d_w / np.sum(d_w)
    beta = beta0 + delta
    w_e = np.abs(encounter_frequency(w_f[None, :], speed, np.degrees(beta)[:, None]))  # eq. 6
    vel = (w_f**2 * e_f)[None, :] * d_w[:, None]  # particle-velocity variance per cell
    vu = vel * np.cos(beta)[:, None] ** 2
    vv = vel * np.sin(beta)[:, None] ** 2
    # sub-bins of the GPS bins, the edges a half GPS bin beyond the band on each side
    f_lo = f_k[0] - 4.0 * df
    n_sub = (f_k.size + 8) * _OSR
    idx = np.floor((w_e / (2.0 * math.pi) - f_lo) / (df / _OSR)).astype(np.int64)
    ok = (idx >= 0) & (idx < n_sub)
    sub_u = np.bincount(idx[ok], weights=vu[ok], minlength=n_sub)
    sub_v = np.bincount(idx[ok], weights=vv[ok], minlength=n_sub)
    f_sub = f_lo + (np.arange(n_sub) + 0.5) * df / _OSR
    # the splitter: x - filtfilt(LP) x, a zero-phase 1 - |H_LP|^2
    fc = gps_params.current_cutoff_hz
    hp = 1.0 - 1.0 / (1.0 + (f_sub / fc) ** (2 * gps_params.lowpass_order))
    sub_u *= hp**2
    sub_v *= hp**2
    kern = window_leakage(gps_params, f_k, f_sub, _OSR)
    # 2 x variance: the GPS spectra's A_k^2 units (sum C / 2 = variance)
    return 2.0 * kern @ sub_u, 2.0 * kern @ sub_v, math.cos(2.0 * beta0)


def _reference_speed(motion: WaveEstimate) -> float:
    """The speed through the water the reference spectrum was solved at, m/s: zero in the
    motion-RAO's station-keeping mode (whatever the GPS estimator's water-speed model believes
    while the current is not yet observable)."""
    return motion.speed_m_s if math.isfinite(motion.speed_m_s) else 0.0


class LagCalibrator:
    """Eq. 7's ``T_lon``, ``T_lat`` from the GPS-velocity spectra against the motion-RAO
    spectrum, online (sans-I/O).

    Feed it both estimators' results as they come (:meth:`update`); each GPS estimate with a
    motion-RAO estimate of the same time adds one window of evidence and returns the new
    :class:`LagCalibration`.

    Parameters
    ----------
    gps_params : GpsVelocityParams
        The GPS-velocity estimator's settings (its bins, window and splitter).
    params : LagCalibrationParams, optional

    Notes
    -----
    Per GPS bin k (encounter frequency ``w_k``) the measured surge spectrum ``C_uu`` (before any
    lag correction) is modelled as ``E_uu = |F_lon(w_k)|^2 (c / c_0) M_uu``, with ``|F|^2 = 1 /
    (1 + (T w / 2 pi)^2)`` (eq. 7 at the encounter frequency) and ``M_uu`` the lag-free
    prediction of :func:`predicted_velocity_spectra`, whose surge share is ``c_0 = sum M_uu /
    sum (M_uu + M_vv)``; sway alike, ``E_vv = |F_lat|^2 ((1 - c) / (1 - c_0)) M_vv``. The
    window's own share ``c = E[cos^2 beta] = (1 + rho cos 2 beta) / 2`` is not known (the
    reference gives a mean direction, no spreading): with the cross-spectrum (``use_cross``, the
    default) each window's likelihood is the complex 2x2 one (:meth:`_cross_cost`), in which the
    spreading ``rho`` and the direction's offset from the reference's are profiled on a grid
    with Gaussian priors (``spreading_sigma`` about the assumed ``rho_0``,
    ``direction_sigma_deg``); without it, c alone is profiled with the prior spread
    ``sqrt((cos 2 beta / 2)^2 sigma_rho^2 + (rho_0 sin 2 beta)^2 sigma_beta^2)``:

        L(T_lon, T_lat) = min_c  nu / 2 sum_k [C_k / E_k + ln E_k]  +  (c - c_0)^2 / (2 s_c^2)

    (Whittle 1953: the spectra are chi^2 with ``nu = spectra_dof`` degrees of freedom per bin).
    ``C_uu / |F_lon|^2 + C_vv / |F_lat|^2`` is the direction-free ``w^2 S`` whatever c: with
    ``T_lon = T_lat`` the total alone, ``C_uu + C_vv = |F|^2 (M_uu + M_vv)``, gives the common
    T, robust to the direction and the spreading; the split between surge and sway is the handle
    on ``T_lon`` vs ``T_lat``, as good as c is known (a long-crested sea, or headings on both
    sides of the bow, tell it; a spread sea on one heading does not).

    Each window's surfaces are added to the accumulated ones with the weight of the window's
    new data (consecutive GPS windows overlap; times the reference's maturity) after decaying
    them by ``exp(-dt / forget_s)``. The estimate is the minimum refined by a quadratic in
    ``ln T``; its inverse Hessian is the covariance, inflated by the residual dispersion and
    combined with the reference's scale uncertainty, ``d ln T = sigma_scale / |d ln|F|^2 / d ln
    T|`` with ``|d ln|F|^2 / d ln T| = 2 (1 - |F|^2)`` (common to both lags: it cancels in the
    split's ``sigma(ln(T_lon / T_lat))``, which decides ``split``).

    References
    ----------
    .. [1] Y. Arai et al., "Onboard Wave Sensing with Velocity Information GPS", TransNav 5(1),
       2011 (eq. 7).
    .. [2] P. Whittle, "Estimation and information in stationary time series", Ark. Mat. 2,
       1953 (the spectral likelihood).
    .. [3] A. H. Brodtkorb, D. Nguyen, A. J. Sorensen, "Sea state estimation using vessel
       response in dynamic positioning", Appl. Ocean Res. 70, 2018 (the motion-RAO spectrum).

    Examples
    --------
    >>> cal = LagCalibrator(GpsVelocityParams())
    >>> cal.update(motion=None, gps=None) is None
    True

    Wired beside the two estimators (``vessel.t_lon = "auto"``: the calibrated lags used from
    the GPS estimator's next estimate on):

    >>> for m in motion_rao.update(...):  # doctest: +SKIP
    ...     cal.update(motion=m)
    >>> for g in gps_velocity.update_samples(samples):  # doctest: +SKIP
    ...     r = cal.update(gps=g)
    ...     if r is not None and r.valid:
    ...         gps_velocity.set_lags(r.t_lon_s, r.t_lat_s)
    """

    def __init__(self, gps_params: GpsVelocityParams,
                 params: LagCalibrationParams | None = None) -> None:
        self.gps_params = gps_params
        self.params = p = params or LagCalibrationParams()
        self.t_grid_s = np.geomspace(p.t_min_s, p.t_max_s, p.n_grid)
        s = p.spreading_s
        self._rho0 = s * (s - 1.0) / ((s + 1.0) * (s + 2.0))  # E[cos 2 delta] of cos^2s(delta/2)
        self._fixed_share = p.spreading_sigma == 0 and p.direction_sigma_deg == 0
        # the surge share c of a window, out to all surge or all sway (a long-crested head or
        # beam sea), finer towards those ends
        half = 0.5 * np.geomspace(1e-3, 1.0, 40)
        self._share = np.union1d(half, 1.0 - half)
        # the window's spreading E[cos 2 delta], the assumed one among them
        self._rho_grid = np.union1d(np.concatenate([np.linspace(0.0, 0.95, 20),
                                                    1.0 - np.geomspace(1e-3, 0.05, 5)]),
                                    [self._rho0])
        self.reset()

    def reset(self) -> None:
        """Forget all evidence and the stored motion-RAO estimates."""
        n = self.params.n_grid
        self._cost = np.zeros((n, n))
        self._cost_common = np.zeros(n)  # the total's cost, T_lon = T_lat
        self._weight = 0.0
        self._segments = 0.0  # the weight in FFT segments of new data (min_weight)
        self._sens_w = 0.0  # weighted |d ln|F|^2 / d ln T| at the bins (the scale term)
        self._disp = 0.0  # weighted residual dispersion
        self._n = 0
        self._t_ns: int | None = None
        self._speed_w = 0.0  # weighted sum of the evidence's speeds
        self._motions: list[WaveEstimate] = []  # the recent references, by window end
        self._last: LagCalibration | None = None

    @property
    def result(self) -> LagCalibration | None:
        """The newest calibration (None before the first window)."""
        return self._last

    def update(self, *, gps: GpsWaveEstimate | None = None,
               motion: WaveEstimate | None = None) -> LagCalibration | None:
        """Add a motion-RAO estimate (kept for the GPS estimates) and/or a GPS estimate (one
        window of evidence, with the newest motion-RAO estimate ending at or before it).

        Parameters
        ----------
        gps : GpsWaveEstimate, optional
            Needs the measured spectra (``surge_spectrum_m2_s2``, ``sway_spectrum_m2_s2``).
        motion : WaveEstimate, optional

        Returns
        -------
        LagCalibration or None
            The updated calibration when the GPS estimate was used; None when none was given or
            it was skipped: no motion-RAO estimate within ``max_offset_s``, a GPS window in a
            turn (not ``steady``), an ambiguous (following-sea) reference, a truncated reference
            band, or too few bins. A reference more than ``max_speed_change_m_s`` from the
            evidence's speed starts the evidence afresh (``n_windows`` back to 1).
        """
        p = self.params
        if motion is not None:
            self._add_reference(motion)
        if gps is None:
            return None
        # the newest reference ending at or before the GPS window's end: the pairing does not
        # depend on whether a later reference happened to be given first
        ref = [m for m in self._motions if m.window_end_ns <= gps.window_end_ns]
        if not ref:
            return None
        reference = ref[-1]
        window = self._window(gps, reference)
        if window is None:
            return None
        cost, common, sens, disp = window
        speed = _reference_speed(reference)
        if self._weight > 0 and abs(speed - self._speed_w / self._weight) > p.max_speed_change_m_s:
            kept = self._motions
            self.reset()  # another speed: the evidence so far may be another hull's response
            self._motions = kept
        span_s = max((gps.window_end_ns - gps.window_start_ns) * 1e-9, 1e-9)
        # consecutive GPS windows overlap: each counts for its new data only (the first as much
        # as any other), and in proportion to the maturity of its reference spectrum
        if self._t_ns is None:
            dt_s = min(self.gps_params.publish_period_s, span_s)
            decay = 1.0
        else:
            dt_s = (gps.window_end_ns - self._t_ns) * 1e-9
            if dt_s <= 0:
                return None
            decay = math.exp(-dt_s / p.forget_s)
        new = min(1.0, dt_s / span_s) * min(1.0, reference.n_windows / p.mature_segments)
        self._t_ns = gps.window_end_ns
        self._cost = self._cost * decay + new * cost
        self._cost_common = self._cost_common * decay + new * common
        self._weight = self._weight * decay + new
        # spectra_dof is 2 n_avg: the window spans (n_avg + 1) / 2 segments
        n_avg = gps.spectra_dof / 2.0 if math.isfinite(gps.spectra_dof) else 1.0
        self._segments = self._segments * decay + new * max(1.0, (n_avg + 1.0) / 2.0)
        self._sens_w = self._sens_w * decay + new * sens
        self._disp = self._disp * decay + new * disp
        self._speed_w = self._speed_w * decay + new * speed
        self._n += 1
        self._last = self._solve(gps.window_end_ns)
        return self._last

    def _add_reference(self, motion: WaveEstimate) -> None:
        """Keep ``motion`` among the references in window-end order, the older ones only as
        far as ``max_offset_s`` before the newest."""
        refs = [m for m in self._motions if m.window_end_ns != motion.window_end_ns] + [motion]
        refs.sort(key=lambda m: m.window_end_ns)
        keep_ns = refs[-1].window_end_ns - round(self.params.max_offset_s * 1e9)
        self._motions = [m for m in refs if m.window_end_ns >= keep_ns]

    # -- one window -----------------------------------------------------------------------------

    def _window(self, gps: GpsWaveEstimate,
                motion: WaveEstimate) -> tuple[FloatArray, FloatArray, float, float] | None:
        """The window's cost surface, its cost of a common T (the total alone), the lag
        sensitivity and the dispersion (None: skipped)."""
        p = self.params
        c_uu, c_vv = gps.surge_spectrum_m2_s2, gps.sway_spectrum_m2_s2
        if c_uu is None or c_vv is None:
            raise ValueError("the GPS estimate carries no surge and sway spectra")
        if abs(gps.window_end_ns - motion.window_end_ns) > p.max_offset_s * 1e9:
            return None
        if not gps.steady or motion.ambiguous:
            return None
        if not (math.isfinite(motion.dir_to_deg) and motion.omega_rad_s.size >= 3):
            return None
        s_m = np.nan_to_num(np.asarray(motion.spectrum_m2_s, dtype=np.float64), nan=0.0)
        peak = float(np.max(s_m))
        if not peak > 0 or max(s_m[0], s_m[-1]) > p.max_edge_fraction * peak:
            return None
        m_uu, m_vv, cos2 = predicted_velocity_spectra(gps, motion, self.gps_params,
                                                      p.spreading_s)
        sin2 = math.sqrt(max(0.0, 1.0 - cos2**2))
        # bins chosen on the elevation-equivalent energy (w^2 S / w_e^2), not on the velocity
        # energy: w^2 lifts the reference's high-frequency tail, where a motion-RAO spectrum is
        # least reliable (small RAOs there amplify its noise)
        w_all = 2.0 * math.pi * np.asarray(gps.frequency_hz, dtype=np.float64)
        tot = (m_uu + m_vv) / w_all**2
        use = tot >= p.min_energy_fraction * float(np.max(tot))
        if int(np.sum(use)) < 4:
            return None
        w_k = 2.0 * math.pi * np.asarray(gps.frequency_hz)[use]
        cu, cv = np.asarray(c_uu)[use], np.asarray(c_vv)[use]
        mu, mv = np.maximum(m_uu[use], 1e-300), np.maximum(m_vv[use], 1e-300)
        f2 = lag_power(w_k, self.t_grid_s)  # (n_T, bins)
        nu = gps.spectra_dof if math.isfinite(gps.spectra_dof) else 2.0
        n_b = w_k.size
        cuv = gps.cross_spectrum_m2_s2
        if p.use_cross and cuv is not None and not self._fixed_share:
            beta0 = math.radians(wrap180_scalar(motion.dir_to_deg - gps.heading_deg))
            cost, g_ur, g_vr = self._cross_cost(w_k, cu, cv, np.asarray(cuv)[use], mu, mv, f2,
                                                nu, beta0)
            i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
        else:
            # Whittle terms with the unit scale: sum C / (F^2 M) and sum ln (F^2 M), per T
            a_u, b_u = (cu / mu / f2).sum(axis=1), np.log(f2 * mu).sum(axis=1)
            a_v, b_v = (cv / mv / f2).sum(axis=1), np.log(f2 * mv).sum(axis=1)
            # the surge share c = E[cos^2 beta] = (1 + rho cos 2 beta) / 2 of the prediction,
            # and its prior spread from those of rho and of the reference's direction
            c0 = float(np.sum(mu) / np.sum(mu + mv))
            sig_c = math.hypot(0.5 * cos2 * p.spreading_sigma,
                               self._rho0 * sin2 * math.radians(p.direction_sigma_deg))
            share = np.array([c0]) if self._fixed_share else self._share
            g_u = share / c0
            g_v = (1.0 - share) / (1.0 - c0)
            lu = 0.5 * nu * (a_u[:, None] / g_u[None, :] + b_u[:, None]
                             + n_b * np.log(g_u)[None, :])
            lv = 0.5 * nu * (a_v[:, None] / g_v[None, :] + b_v[:, None]
                             + n_b * np.log(g_v)[None, :])
            prior = np.zeros(share.size) if self._fixed_share \
                else (share - c0) ** 2 / (2.0 * max(sig_c, 0.01) ** 2)
            full = lu[:, None, :] + lv[None, :, :] + prior[None, None, :]  # (T_lon, T_lat, c)
            cost = full.min(axis=2)
            i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
            r = int(np.argmin(full[i, j]))
            g_ur, g_vr = float(g_u[r]), float(g_v[r])
        # the window's own optimum: its residual scatter and the lag sensitivity there
        eu = f2[i] * mu * g_ur
        ev = f2[j] * mv * g_vr
        pearson = np.concatenate([cu / eu - 1.0, cv / ev - 1.0])
        disp = float(np.mean(pearson**2)) / (2.0 / nu)
        wu, wv = cu.sum(), cv.sum()
        sens = float((wu * np.sum(2.0 * (1.0 - f2[i])) / n_b + wv * np.sum(2.0 * (1.0 - f2[j]))
                      / n_b) / max(wu + wv, 1e-300))  # |d ln|F|^2 / d ln T| = 2 (1 - |F|^2)
        # the common T from the total alone: C_uu + C_vv = |F|^2 (M_uu + M_vv) whatever the
        # direction and spreading (the sum of two chi^2 is treated as one with nu: conservative)
        a_t = ((cu + cv) / (mu + mv) / f2).sum(axis=1)
        common = 0.5 * nu * (a_t + np.log(f2 * (mu + mv)).sum(axis=1))
        return cost - float(cost.min()), common - float(common.min()), sens, disp

    def _cross_cost(self, w_k: FloatArray, cu: FloatArray, cv: FloatArray, cuv: ComplexArray,
                    mu: FloatArray, mv: FloatArray, f2: FloatArray, nu: float,
                    beta0: float) -> tuple[FloatArray, float, float]:
        """The window's cost with the cross-spectrum: the complex 2x2 Whittle likelihood.

        ``Sigma_k = P_k D_k B D_k^H``, ``D = diag(H_lon, H_lat)`` the complex lags (eq. 7 with its
        phase), ``P = M_uu + M_vv`` and ``B = [[c, x], [x, 1 - c]]``, ``c = (1 + rho cos 2 beta)
        / 2``, ``x = rho sin 2 beta / 2`` (surge and sway of a wave are in phase, with the signs
        of ``cos beta``, ``sin beta``). Then ``sum_k tr(Sigma_k^-1 C_k) = tr(B^-1 S)`` with
        ``S = sum_k D_k^-1 C_k D_k^-H / P_k``, whose cross term is bilinear in the time constants,
        ``Re(C_uv (1 + i tau_lon w)(1 - i tau_lat w))``: three sums per window, so the whole grid
        is cheap. ``rho`` and the direction offset are profiled on a grid with their priors.
        Returns the cost surface and the surge and sway gains ``c / c_0``, ``(1 - c) / (1 - c_0)``
        at its minimum."""
        p = self.params
        pk = mu + mv
        tau = self.t_grid_s / (2.0 * math.pi)
        s_uu = (cu / pk / f2).sum(axis=1)
        s_vv = (cv / pk / f2).sum(axis=1)
        r0 = float(np.sum(cuv.real / pk))
        r2 = float(np.sum(w_k**2 * cuv.real / pk))
        i1 = float(np.sum(w_k * cuv.imag / pk))
        s_uv = r0 + np.outer(tau, tau) * r2 - (tau[:, None] - tau[None, :]) * i1
        log_f = np.log(f2).sum(axis=1)
        n_b = w_k.size
        c0 = float(np.sum(mu) / np.sum(pk))
        best = np.full(s_uv.shape, np.inf)
        arg_c = np.zeros(s_uv.shape)
        sig_b = math.radians(p.direction_sigma_deg)
        for db in (np.radians(np.arange(-30.0, 30.1, 5.0)) if sig_b > 0 else np.zeros(1)):
            b2 = 2.0 * (beta0 + db)
            for rho in (self._rho_grid if p.spreading_sigma > 0 else np.array([self._rho0])):
                c = 0.5 * (1.0 + rho * math.cos(b2))
                x = 0.5 * rho * math.sin(b2)
                det = c * (1.0 - c) - x * x
                tr = ((1.0 - c) * s_uu[:, None] + c * s_vv[None, :] - 2.0 * x * s_uv) / det
                prior = 0.0 if sig_b == 0 else db**2 / (2.0 * sig_b**2)
                if p.spreading_sigma > 0:
                    prior += (rho - self._rho0) ** 2 / (2.0 * p.spreading_sigma**2)
                cost = 0.5 * nu * (tr + log_f[:, None] + log_f[None, :] + n_b * math.log(det))
                cost = cost + prior
                better = cost < best
                best = np.where(better, cost, best)
                arg_c = np.where(better, c, arg_c)
        i, j = np.unravel_index(int(np.argmin(best)), best.shape)
        c_best = float(arg_c[i, j])
        return best, c_best / c0, (1.0 - c_best) / (1.0 - c0)

    # -- the accumulated surface ----------------------------------------------------------------

    def _solve(self, t_ns: int) -> LagCalibration:
        p = self.params
        lt = np.log(self.t_grid_s)
        h = float(lt[1] - lt[0])
        c = self._cost
        n = c.shape[0]
        disp = max(1.0, self._disp / self._weight) if self._weight > 0 else 1.0
        sens = self._sens_w / self._weight if self._weight > 0 else 0.0
        scale_var = (p.reference_scale_sigma / max(sens, 1e-3)) ** 2
        flags: list[str] = []
        # the separate fit: a quadratic in ln T about the grid minimum
        i, j = np.unravel_index(int(np.argmin(c)), c.shape)
        at_bound = i in (0, n - 1) or j in (0, n - 1)
        ii, jj = min(max(int(i), 1), n - 2), min(max(int(j), 1), n - 2)
        blk = c[ii - 1:ii + 2, jj - 1:jj + 2]
        hxx = (blk[2, 1] - 2 * blk[1, 1] + blk[0, 1]) / h**2
        hyy = (blk[1, 2] - 2 * blk[1, 1] + blk[1, 0]) / h**2
        hxy = (blk[2, 2] - blk[2, 0] - blk[0, 2] + blk[0, 0]) / (4 * h**2)
        gx = (blk[2, 1] - blk[0, 1]) / (2 * h)
        gy = (blk[1, 2] - blk[1, 0]) / (2 * h)
        hess = np.array([[hxx, hxy], [hxy, hyy]])
        x0 = np.array([lt[ii], lt[jj]])
        try:
            cov = np.linalg.inv(hess) if np.all(np.linalg.eigvalsh(hess) > 0) else None
        except np.linalg.LinAlgError:
            cov = None
        if cov is not None:
            step = -cov @ np.array([gx, gy])
            x = x0 + np.clip(step, -h, h)
            cov = cov * disp
            var_l, var_t = float(cov[0, 0]) + scale_var, float(cov[1, 1]) + scale_var
            # the scale term moves both together: it cancels in the ratio
            split_sig = math.sqrt(max(float(cov[0, 0] + cov[1, 1] - 2 * cov[0, 1]), 0.0))
        else:
            x = x0
            var_l = var_t = math.inf
            split_sig = math.inf
        # the common fit: the total alone (robust to the direction and the spreading)
        d = self._cost_common
        k = int(np.argmin(d))
        at_bound_c = k in (0, n - 1)
        kk = min(max(k, 1), n - 2)
        dxx = (d[kk + 1] - 2 * d[kk] + d[kk - 1]) / h**2
        if dxx > 0:
            xc = lt[kk] + float(np.clip(-(d[kk + 1] - d[kk - 1]) / (2 * h) / dxx, -h, h))
            var_c = disp / dxx + scale_var
        else:
            xc, var_c = float(lt[kk]), math.inf
        t_c = math.exp(xc)
        sig_c = t_c * math.sqrt(var_c)
        split = split_sig <= p.max_split_sigma and not at_bound
        if split:
            t_lon, t_lat = math.exp(float(x[0])), math.exp(float(x[1]))
            s_lon, s_lat = t_lon * math.sqrt(var_l), t_lat * math.sqrt(var_t)
        else:
            flags.append("common_t")
            t_lon = t_lat = t_c
            s_lon = s_lat = sig_c
        bound = at_bound_c if not split else at_bound
        if bound:
            flags.append("at_bound")
        if self._segments < p.min_weight:
            flags.append("few_windows")
        valid = not bound and self._segments >= p.min_weight and math.isfinite(s_lon)
        return LagCalibration(t_ns=int(t_ns), t_lon_s=t_lon, t_lat_s=t_lat, sigma_t_lon_s=s_lon,
                              sigma_t_lat_s=s_lat, t_common_s=t_c, sigma_t_common_s=sig_c,
                              split=split, valid=valid, n_windows=self._n, weight=self._weight,
                              dispersion=disp, flags=tuple(flags))


def calibrate_lags(pairs: Iterable[tuple[GpsWaveEstimate, WaveEstimate]],
                   gps_params: GpsVelocityParams,
                   params: LagCalibrationParams | None = None) -> LagCalibration | None:
    """The calibration of a record: :class:`LagCalibrator` over ``(gps, motion)`` pairs in time
    order.

    Parameters
    ----------
    pairs : iterable of (GpsWaveEstimate, WaveEstimate)
        Each GPS estimate with the motion-RAO estimate nearest before it.
    gps_params : GpsVelocityParams
    params : LagCalibrationParams, optional

    Returns
    -------
    LagCalibration or None
        The result after the last pair (None: no pair was usable).
    """
    cal = LagCalibrator(gps_params, params)
    for gps, motion in pairs:
        cal.update(motion=motion, gps=gps)
    return cal.result
