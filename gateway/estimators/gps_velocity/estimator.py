"""The online GPS-velocity estimator (:class:`GpsVelocityEstimator`) and the batch function
:func:`estimate_gps_velocity`."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from gateway.angles import circular_mean_deg
from gateway.estimators._grid import gap_free_runs, ingest_and_publish, publish_period_steps
from gateway.estimators._resample import Resampler
from gateway.estimators.gps_velocity.current import CurrentFilter
from gateway.estimators.gps_velocity.feed import SpeedLogHold
from gateway.estimators.gps_velocity.fft_part import FftPart, groups
from gateway.estimators.gps_velocity.fit import fit_sea
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.gps_velocity.results import GpsWaveEstimate, Remembered, WaveComponent
from gateway.estimators.gps_velocity.spectra import segment_spectra

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

# Grid columns: u, v, heading (unwrapped), sigma_u, sigma_v, stw, stw_transverse, w_down
_U, _V, _H, _SU, _SV, _STW, _STWT, _W = range(8)
_NCOL = 8


class GpsVelocityEstimator:
    """Current and wave components from precise VI-GPS velocities over ground, online (Arai et al.
    2011 [1]_, s. 3).

    Input: the synchronised, lever-arm corrected surge and sway over ground at the reference point
    ``U_OG = (u, v)`` (``/nav/body_velocity``), the heading, optionally their standard deviations, a
    speed log (NMEA VHW or PGN 130578: speed through the water ahead and, when sent, transverse) and
    the vertical velocity of the reference point (VI-GPS ``vd`` lever-arm corrected, or the MRU's
    heave rate; positive down). Any time base: everything is resampled to a uniform grid at ``f_s``
    (linear interpolation, gaps longer than ``max_gap_s`` end the record: never zero-filled).
    Output: :class:`GpsWaveEstimate` every ``publish_period_s`` with the fields of
    ``/waves/gps_velocity`` (``docs/interfaces.md``).

    **The algorithm (Fig. 4 of [1]_; equation numbers in comments are the paper's)**

    SUB
        ``U = U_OG - U_TW`` with ``U_TW`` the velocity through the water; converted to the earth
        frame (north, east) with the heading.
    SPLITTER
        A Butterworth low-pass (order 2, cut-off ``current_cutoff_hz``, default 1/60 Hz, [1]_ s.
        3.2) gives the current ``U_c``; ``U - LPF(U)`` (zero phase within the analysis buffer) is
        the wave part ``U_w``, rotated back to the heading axes for the FFT part.
    FFT
        ``n_avg`` windowed segments of ``n_fft`` samples (``n_avg = 1``: the paper), auto- and
        cross-spectra of the surge, sway (and vertical) wave velocity per encounter-frequency bin.
        Bins are grouped into *components* (spectral peaks: a watershed on the lightly smoothed
        velocity energy, shallow valleys merged). Per component:

        * direction (eq. 8): the principal axis of the 2x2 velocity spectral matrix after removing
          the hull's response (eq. 7). For one long-crested wave this is the paper's
          ``atan2(sign V_lat, sign V_lon)``, the relative sign being that of ``Re(X_u conj(X_v))``;
          for a spread sea the axis of maximum variance;
        * the wave frequency from the encounter frequency (eq. 6) in deep water,
          ``w_e = w - w^2 U cos(beta) / g`` with U the speed through the water (the paper writes SOG
          and COG; the dispersion relation holds in the water frame, and the simulator and Fossen
          2021 ch. 10 use the velocity through the water; ``encounter_velocity="ground"`` gives the
          paper's literal form);
        * the amplitude (eq. 9) ``A = U / (F w)`` summed in energy over the component's bins, each
        bin
          with its own w; the height is 2 A; Hs = 4 sqrt(sum_k A_k^2 / 2) over every bin of the
          band;
        * its accuracy (eqs. 10-13).

    **What the measurement cannot tell, reported rather than hidden**

    * **180 deg.** Horizontal velocity alone does not distinguish a wave travelling along ``beta``
      from one travelling along ``beta + 180`` with the opposite phase (the particle velocity is a
      line, not an arrow). With the vertical velocity the sign of the quadrature spectrum
      ``Im(W_up conj(U_along))`` (positive for the true direction whatever the sign of the encounter
      frequency, when the hull follows the surface: waves long against the ship) decides it, if its
      coherence reaches ``resolve_coherence``; otherwise a reading the vertical velocity decided
      in an earlier steady window does (below); otherwise ``direction_prior`` picks one
      (``"bow"``: waves from forward of the beam) and the component is flagged
      ``direction_ambiguous`` with the other reading in ``alternatives``. ``direction_basis``
      says which of these chose it.
    * **Following seas.** For ``U cos(beta) > 0`` eq. 6 has up to three positive roots for one
      observed ``|w_e|`` (two with ``w_e > 0`` either side of ``w = g / (2 U cos beta)``, one with
      the ship outrunning the wave, ``w_e < 0``). Roots above ``max_wave_freq_rad_s`` are
      implausible and dropped; of the rest, the one an earlier decided reading supports, else the
      lowest frequency (the branch continuous with the zero-speed solution, flagged
      ``following_sea_ambiguous``), with the others (period, amplitude) in ``alternatives``
      (``branch_basis``). Encounter frequencies up to 25 % above eq. 6's maximum ``g / (4 U
      cos beta)`` are read at it (the double root ``g / (2 U cos beta)``): a spread following
      sea's energy piles up there, and the outrun root alone would read those bins as waves
      several times shorter with next to no height. Waves whose encounter frequency falls below
      the splitter's band (a ship riding a following swell) are lost to the current filter.
    * **The memory of a stationary sea.** Each steady window's components the vertical velocity
      decided are remembered (true direction and wave period) for ``memory_max_age_s``; a later
      component's undecided reading (a following sea where the hull does not follow the
      surface, a lost vertical channel, after a turn) is the one whose direction and period
      match at least two remembered readings and more than twice as many as any other
      (``memory_dir_tol_deg``, ``memory_period_tol``), flagged ``previous_estimate_used``. Only
      decided readings are remembered, so a reading taken from memory cannot carry itself on;
      ``reset()`` forgets them. The sea state (:mod:`gateway.estimators.sea_state`) then decides
      what stays ambiguous with the motion-RAO estimate.

    **The water-speed model (when no log is configured)**

    The paper computes ``U_TW`` from engine, rudder and wind with an MMG model; a gateway rarely has
    those signals. Here the current and the speed through the water are estimated together by a
    Kalman filter on the low-passed velocity over ground,

        LPF(V_OG) = s LPF(e_psi) + c + (leeway, residual waves),     e_psi = (cos psi, sin psi),

    state ``(c_N, c_E, s)``: current over ground in the earth frame and speed through the water
    along the heading, both random walks (``current_q``, ``speed_q``). **Assumptions**: no leeway
    (sway through the water is zero; in turns its uncertainty ``drift_sigma_m * |r|`` is added
    across the heading) and a speed through the water that changes slowly compared with the time
    between course changes (constant thrust, as in the double-run current correction of speed
    trials, ITTC 7.5-04-01-01.1). On a straight leg only the cross-track current is observable; the
    along-track part is carried from the last course change (its variance grows). The reported
    ``sigma_current_m_s`` is the filter's (worst-direction) standard deviation, and
    ``current_observable`` is False while it exceeds ``current_sigma_max_m_s``. With a log, its
    speed (low-passed, ``log_sigma_m_s``) is a measurement of ``s (1 + b)``, b the log's scale error
    (wake, calibration) with a prior of ``log_scale_sigma``: the current is observable on any course
    to within ``b s``, and course changes calibrate b. ``water_speed="drifting"`` fixes s = 0 (a
    drifting or moored buoy-like platform; the wind drift then shows as current). Every estimate
    says which source and model it used.

    **The hull's response (eq. 7)**

    ``F = 1 / sqrt(1 + (T w / 2 pi)^2)`` is the magnitude of a first-order lag with time constant
    ``T / 2 pi``; its phase ``-atan(T w / 2 pi)`` is applied too (it matters for the direction when
    ``T_lon != T_lat`` and for the vertical-velocity test). ``lag_frequency`` chooses where the lag
    is evaluated: at the encounter frequency (``"encounter"``, default: eq. 7 as written, a lag
    driven at the frequency the hull meets the wave, as :mod:`gateway.sim.vessel` models a hull
    with its own surge and sway time constants, ``T = 2 pi tau``) or at the wave frequency
    (``"wave"``: the simulator's vessel without them). ``T_lon``, ``T_lat`` are the vessel's
    (``vessel.t_lon``, ``vessel.t_lat``); :meth:`set_lags` changes them from the next estimate
    (``"auto"``: from :class:`gateway.estimators.lag_calibration.LagCalibrator`).

    **Accuracy (eqs. 10-13)**

    Eq. 10, ``dA = dU / (F w) - A dw / w``, gives ``sigma_A = (1 / w) sqrt(sigma_U^2 / F^2 +
    A^2 sigma_w^2)``; the paper prints ``sigma_U^2 / F`` in eq. 11, which is not dimensionally what
    eq. 10 implies; the F^2 form is used (``amplitude_sigma(..., paper_form=True)`` gives the
    printed one). ``sigma_w = 2 pi f_s / N`` (eq. 12) is the bin width in encounter frequency,
    carried to the wave frequency through ``|dw_e / dw| = |1 - 2 w U cos(beta) / g|``. Eq. 13
    divides by the square root of the number of bins averaged within a period interval ``Delta T``:
    ``4 / (4 (T/Delta T)^2 - 1) N Delta t / Delta T`` bins lie between ``T -+ Delta T / 2`` (the
    OCR'd paper reads "INT(4(4f^2-1))"; this is the count that reading garbles); a component
    averages its own bins. These are measurement accuracies; the sampling variability of a random
    sea in one window (chi^2 with about 2 degrees of freedom per bin and segment) is much larger and
    is given separately as ``sigma_sampling_m``.

    Parameters
    ----------
    params : GpsVelocityParams, optional

    References
    ----------
    .. [1] Y. Arai, E. Pedersen, N. Kouguchi, K. Yamada, "Onboard Wave Sensing with Velocity
       Information GPS", TransNav 5(1), 2011 (eqs. 6-13, Fig. 4, Table 3).
    .. [2] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed., Wiley
       2021, ch. 10 (encounter frequency).
    .. [3] J. N. Newman, "Marine Hydrodynamics", MIT Press 1977, ch. 6 (deep-water particle
    velocity). .. [4] ITTC, "Preparation, Conduct and Analysis of Speed/Power Trials", Recommended
    Procedure
       7.5-04-01-01.1, 2017 (current from double runs at constant power).
    .. [5] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley 2010, ch. 8 (sampling variance
       of spectral estimates).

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
        self._period = publish_period_steps(p.publish_period_s, p.dt_ns)
        self._maxbuf = p.window_samples + p.margin_samples
        self.reset()

    @property
    def publish_period_ns(self) -> int:
        """Time between publish boundaries (0: never publishes). An estimate can only come out
        once a sample at or after the next boundary arrives, so a caller may hold samples back
        and hand them over together when one reaches a boundary, without changing anything."""
        return self._period * self.params.dt_ns

    def set_lags(self, t_lon_s: float, t_lat_s: float) -> None:
        """Use eq. 7's ``T_lon``, ``T_lat`` (s) from the next estimate on.

        The estimates already made keep the lags they were made with (each carries its own in
        ``t_lon_s``, ``t_lat_s``); the data and filters are kept, nothing is recomputed. This is
        how ``vessel.t_lon = "auto"`` applies the online calibration
        (:class:`gateway.estimators.lag_calibration.LagCalibrator`).

        Parameters
        ----------
        t_lon_s, t_lat_s : float
            The lags, s, finite and >= 0.

        Raises
        ------
        ValueError
            When either is negative or not finite.

        Examples
        --------
        >>> est = GpsVelocityEstimator()
        >>> est.set_lags(25.0, 19.0)
        >>> (est.params.t_lon_s, est.params.t_lat_s)
        (25.0, 19.0)
        """
        for name, val in (("t_lon_s", t_lon_s), ("t_lat_s", t_lat_s)):
            if not (math.isfinite(val) and val >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {val!r}")
        # only the FFT part reads the lags, and only when an estimate is made
        self.params = self.params.with_(t_lon_s=float(t_lon_s), t_lat_s=float(t_lat_s))

    def reset(self) -> None:
        """Forget everything: data, filters, the current."""
        p = self.params
        self._rs = Resampler(p.dt_ns, round(p.max_gap_s * 1e9), columns=_NCOL, heading=_H,
                             required=3, exact=True, lone_first=False, heading_360=False)
        self._kf = CurrentFilter(p)
        self._buf = np.zeros((0, _NCOL))
        self._buf_k0 = 0
        self._last_k: int | None = None
        self._seg_k0 = 0
        self._zi: FloatArray | None = None  # causal LPF state: (sections, 2, columns)
        self._last_h: float | None = None
        self._log = SpeedLogHold(round(p.log_max_age_s * 1e9))
        # readings the vertical velocity decided, newest last (bounded: see _remember)
        self._memory: list[Remembered] = []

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
        # Attributes are read straight and a sample without them skipped on AttributeError: this
        # runs for every velocity epoch, and a hasattr/getattr per field cost more than the rest.
        s: Any
        for s in samples:
            payload = getattr(s, "payload", None)
            if payload is not None and hasattr(payload, "stw_m_s"):
                stw = payload.stw_m_s
                tr = getattr(payload, "transverse_m_s", None)
                if stw is not None and getattr(payload, "valid", True):
                    self._log.update(int(getattr(s, "t_valid_ns", 0)), float(stw),
                                     math.nan if tr is None else float(tr))
                continue
            try:
                t = int(s.t_valid_ns)
                u, v, hdg = s.u_m_s, s.v_m_s, s.heading_deg
            except AttributeError:
                continue
            stw_v, stw_t = self._log.at(t)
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
        for kk, vv in gap_free_runs(ks, vals):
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

    # -- the memory of a stationary sea -----------------------------------------------------------

    def _recall(self, t_ns: int) -> list[Remembered]:
        """The remembered readings not older than ``memory_max_age_s`` at ``t_ns``."""
        max_age_ns = round(self.params.memory_max_age_s * 1e9)
        self._memory = [m for m in self._memory if t_ns - m.t_ns <= max_age_ns]
        return list(self._memory)

    def _remember(self, t_ns: int, comps: list[WaveComponent]) -> None:
        """Keep the published components the vertical velocity decided in a steady window.
        Only those: a reading chosen from memory is not remembered, so one wrong decision
        cannot carry itself on."""
        self._memory += [Remembered(t_ns, c.dir_from_deg, c.period_s) for c in comps
                         if math.isfinite(c.dir_from_deg) and c.period_s > 0]
        # at most max_components per estimate over the age limit
        cap = self.params.max_components * max(1, math.ceil(
            self.params.memory_max_age_s / self.params.publish_period_s)) \
            if math.isfinite(self.params.publish_period_s) else self.params.max_components
        del self._memory[:-cap]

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
        heading = circular_mean_deg(hdg_w, of_means=True)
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
        sp = segment_spectra(uw[sl], vw[sl], ww, p)
        part = FftPart(sp, p, heading, e_lon, e_lat, sig_u, sig_v)
        comps: list[WaveComponent] = []
        decided: list[WaveComponent] = []
        amp2 = np.zeros(sp.f_hz.size)
        vertical = False
        t_end_ns = int(ks[-1]) * p.dt_ns
        memory = self._recall(t_end_ns)
        for a, b in groups(part.energy, p, part.axis):
            comp, a2, dec = part.component(a, b, memory)
            amp2[a:b] = a2
            vertical |= dec
            if comp is not None:
                comps.append(comp)
                if dec:
                    decided.append(comp)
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
        if any("previous_estimate" in (cp.direction_basis, cp.branch_basis) for cp in comps):
            flags.append("previous_estimate_used")
        if span <= p.heading_tol_deg:
            self._remember(t_end_ns, [cp for cp in decided if cp in comps])
        fit = None
        if p.fit_systems > 0 and span <= p.heading_tol_deg \
                and math.hypot(e_lon, e_lat) >= p.fit_min_speed_m_s:
            fit = fit_sea(sp.f_hz, sp.uu, sp.vv, sp.uv, sp.dof, heading_deg=heading,
                          u_lon_m_s=e_lon, u_lat_m_s=e_lat, params=p,
                          readings=[(cp.period_s, cp.rel_dir_deg, cp.amplitude_m,
                                     cp.direction_basis in ("vertical_velocity",
                                                            "previous_estimate"))
                                    for cp in comps])
            if fit is not None:
                flags.append("fitted" if fit.accepted else "fit_rejected")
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
            surge_spectrum_m2_s2=sp.uu,
            sway_spectrum_m2_s2=sp.vv,
            cross_spectrum_m2_s2=sp.uv,
            spectra_dof=sp.dof,
            t_lon_s=p.t_lon_s,
            t_lat_s=p.t_lat_s,
            lag_frequency=p.lag_frequency,
            fit=fit,
        )


def _f(x: object) -> float:
    if x is None:
        return math.nan
    try:
        return float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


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

