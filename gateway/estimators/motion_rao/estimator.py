"""The online motion-RAO estimator (:class:`MotionRaoEstimator`) and the RAO table's check
(:func:`check_rao`); the batch function is in :mod:`.batch`."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.angles import circular_mean_deg, wrap180, wrap180_scalar
from gateway.estimators._exactsum import ExactSum
from gateway.estimators._grid import gap_free_runs, ingest_and_publish, publish_period_steps
from gateway.estimators._resample import Resampler
from gateway.estimators.motion_rao.gateway_method import GatewaySolver, Model, Stats
from gateway.estimators.motion_rao.paper import PaperSolver
from gateway.estimators.motion_rao.params import MotionRaoParams
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.estimators.motion_rao.spectra import Gamma, Welch, gamma_measured
from gateway.estimators.motion_rao.underway_window import UnderwayWindows
from gateway.rao import RaoSpeeds, RaoTable

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]


def check_rao(rao: RaoTable, params: MotionRaoParams) -> float:
    """Check that a table can serve the estimator; return the usable upper band limit.

    The readers of :mod:`gateway.rao` check the file; this checks the fit to the estimator:
    the table's frequencies must reach into the band (above its last frequency the table
    extrapolates to zero, which cannot be inverted: the band is clipped there), heave must
    respond somewhere in the band, and a table computed for forward speed is accepted with a
    warning (the method assumes encounter = wave frequency, DP, Brodtkorb et al.
    2018, section 2).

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


class MotionRaoEstimator:
    """Sea state from heave, roll and pitch and the motion RAOs, online (Brodtkorb et al.
    2018 [1]_).

    Input: heave (m, down), roll (deg, starboard down), pitch (deg, bow up) at the RAO reference
    point, already synchronised and lever-arm corrected, and the heading (deg); any time base (it is
    resampled to a uniform grid at ``F_s``). Output: :class:`WaveEstimate` every
    ``publish_period_s`` with the fields of ``/waves/motion_rao`` (``docs/interfaces.md``).

    Two methods, selected by :attr:`MotionRaoParams.method`:

    ``"paper"`` -- the paper as published
        A sliding window of ``N_FFT + (N_avg - 1) N_FFT (1 - mu)`` samples (563.2 s with Table 1's
        values; eq. 23's T_tr = 409.6 s counts only ``N_avg`` hops), Welch cross-spectra of the six
        response pairs (eqs. 1-3), the iteration (5)-(6) for every pair and every direction 0, 10,
        .. 180 deg with the gains of eq. 25, the Hs matrix (8)-(9), the minimum-variance direction
        (10), port/starboard and head/following (eqs. 11, 12, 24), the heave candidate as the
        spectrum (13) and Hs, Tp (14). ``sign_rule="paper"`` applies (12) and (24) literally, in the
        paper's own convention; ``sign_rule="rao"`` (the default) decides the mirror image from the
        RAOs instead (below).

    ``"gateway"`` -- what the gateway adds (the paper's "further work", section 6.1 and 7)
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
        example vessel here, (12) is wrong for peak periods below about 9 s, where the wave peak
        lies above the roll resonance) and the phase convention. Instead, for each mirror image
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
        pitch bow up, ``beta`` 180 head sea, (0, 180) waves from port. For x_i = Re{H_i A e^{iwt}}
        the paper's cross-spectrum ``R_ij = X_i conj(X_j) S`` (eq. 1) is ``mean(F_i conj(F_j))`` of
        the segments' FFTs: MATLAB's ``cpsd(x_i, x_j)`` and scipy's ``csd(x_j, x_i)`` (scipy
        averages ``conj(F_x) F_y``). :func:`welch_cross_spectra` returns exactly this, per rad/s.

    The iteration in closed form
        Eq. 5 is linear: with ``a = |X_i conj(X_j)|``, ``q = 1 - h a``, started at zero, after n
        steps ``S_n = |R| / a (1 - q^n)`` and the residual (5b) is ``|R| q^n`` (the error dynamics,
        eq. 19). It converges to ``|R| / a`` exactly where ``0 < h a < 2`` (eq. 25) and diverges
        where ``h a > 2``. The stopping rule (6) makes it Landweber iteration with early stopping:
        where ``a`` is small the candidate stays small (the paper's implicit regularisation). The
        number of steps per pair and direction follows from (6) by bisection
        (:func:`solve_candidates`); :func:`iterate_candidates` runs the literal loop.

    Under way (``underway``, issue 18)
        Fed at every speed with the speed through the water of each sample. A speed change of
        more than ``speed_tol_m_s`` is a new window (gateway; paper: not steady), as a heading
        change is. A window whose mean speed is at least ``min_speed_m_s`` is solved by
        :func:`~gateway.estimators.motion_rao.underway.estimate_underway` from the window's own
        Welch cross-spectra (the same as the zero-speed path's, at the encounter frequency) and
        the RAOs at the window's mean speed (``rao_speeds.at``, else the one table, flagged when
        its speed differs by more than ``speed_tol_m_s``); such a window does not enter the
        zero-speed memory. Slower windows use the zero-speed method.

    Parameters
    ----------
    rao : RaoTable
        The vessel's motion transfer functions at the reference point (gateway convention).
    params : MotionRaoParams, optional
    rao_speeds : RaoSpeeds, optional
        Under way: the tables at every speed of the file (else ``rao`` serves every speed).

    Attributes
    ----------
    resets : int
        How often the change test dropped the memory (gateway).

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

    Examples
    --------
    >>> from gateway.rao import read_rao_csv
    >>> est = MotionRaoEstimator(read_rao_csv("config/rao/research_vessel_30m.csv"))
    >>> for e in est.update(t_ns, heave_m, roll_deg, pitch_deg, heading_deg):  # doctest: +SKIP
    ...     publish("/waves/motion_rao", e.to_message())
    """

    def __init__(self, rao: RaoTable, params: MotionRaoParams | None = None, *,
                 rao_speeds: RaoSpeeds | None = None) -> None:
        self.rao = rao
        self.rao_speeds = rao_speeds
        self.params = p = params or MotionRaoParams()
        # heave, roll, pitch, heading (and under way the speed through the water)
        self._ncol = 5 if p.underway else 4
        # under way: (time, source) wherever the speed's source changed, oldest first
        self._sources: list[tuple[int, str]] = []
        self._welch = Welch(p, check_rao(rao, p))
        self._underway = UnderwayWindows(self._welch.omega, rao, rao_speeds, p.speed_tol_m_s)
        self._paper = PaperSolver(rao, self._welch, p) if p.method == "paper" else None
        self._gw = GatewaySolver(rao, self._welch, p) if p.method == "gateway" else None
        self._period = publish_period_steps(p.publish_period_s, p.dt_ns)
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
        self._rs = Resampler(p.dt_ns, round(p.max_gap_s * 1e9), columns=self._ncol, heading=3)
        self._last_k: int | None = None
        self._last_heading = math.nan
        # paper: the last record_samples gap-free grid samples (heave, roll, pitch, heading)
        self._pbuf = np.zeros((0, self._ncol))
        self._pbuf_k0 = 0
        # gateway: the current window at one heading
        self._seg_ref: float | None = None
        self._seg_start_k = 0
        # exact sums: the window means must not depend on how the samples were batched
        self._seg_sin = ExactSum()
        self._seg_cos = ExactSum()
        self._seg_speed_ref = math.nan  # under way: the speed at the start of the window
        self._seg_speed_sum = ExactSum()
        self._seg_n = 0
        self._buf = np.zeros((0, 3))
        self._buf_k0 = 0
        self._cur_sum = np.zeros((3, 3, self._welch.omega.size), dtype=np.complex128)
        self._cur_k = 0.0
        self._cur_t_k = 0
        # the last n_avg segments' periodogram matrices of the current window (end index, P)
        self._recent: list[tuple[int, ComplexArray]] = []
        self._tested_k = -1
        self._mem: Stats | None = None
        self.resets = 0  # how often the change test dropped what came before (diagnostics)

    # -- input ----------------------------------------------------------------------------------

    def update(
        self,
        t_ns: ArrayLike,
        heave_m: ArrayLike,
        roll_deg: ArrayLike,
        pitch_deg: ArrayLike,
        heading_deg: ArrayLike,
        speed_m_s: ArrayLike | None = None,
        *,
        speed_source: str | Sequence[str] = "",
    ) -> list[WaveEstimate]:
        """Add samples; return the estimates whose publish times they reached.

        Parameters
        ----------
        t_ns : array_like of int, shape (n,)
            Sample times, ns (any clock, increasing; earlier samples are dropped).
        heave_m, roll_deg, pitch_deg, heading_deg : array_like, shape (n,)
            At the reference point, gateway convention. A non-finite value drops the sample.
        speed_m_s : array_like, shape (n,), optional
            With ``underway``: the speed through the water at each sample, m/s (missing: 0,
            station keeping; a non-finite value drops the sample); ignored otherwise.
        speed_source : str or sequence of str, shape (n,)
            With ``underway``: where ``speed_m_s`` came from (``'log'``, ``'gps_velocity'``,
            ``'ground'``, ``'none'``), for all samples or for each; an estimate publishes the
            source of the last sample at or before its end (however the samples were batched).

        Returns
        -------
        list of WaveEstimate
            One per publish time (multiples of ``publish_period_s``) reached, made from the data
            up to it; may be empty.
        """
        t = np.atleast_1d(np.asarray(t_ns)).astype(np.int64)
        cols = [np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in
                (heave_m, roll_deg, pitch_deg, heading_deg)]
        if self.params.underway:
            cols.append(np.zeros(t.shape) if speed_m_s is None else
                        np.atleast_1d(np.asarray(speed_m_s, dtype=np.float64)))
            self._add_sources(t, speed_source)
        if any(c.shape != t.shape for c in cols) or t.ndim != 1:
            raise ValueError("t_ns, heave_m, roll_deg, pitch_deg, heading_deg must be 1-D, "
                             "of equal length")
        ks, vals = self._rs.push(t, np.stack(cols, axis=1))
        return ingest_and_publish(ks, vals, self._period, self._ingest, self.estimate)

    def _add_sources(self, t: IntArray, source: str | Sequence[str]) -> None:
        src = [source] * t.size if isinstance(source, str) else list(source)
        if len(src) != t.size:
            raise ValueError("speed_source must be one string or one per sample")
        srcs = self._sources
        for ti, si in zip(t.tolist(), src, strict=True):
            si = si or "none"
            if not srcs or (si != srcs[-1][1] and ti > srcs[-1][0]):
                srcs.append((ti, si))
        del srcs[:-64]  # sources change rarely; an estimate asks about its window's end

    def _source_at(self, t_ns: int) -> str:
        """The speed's source of the last sample at or before ``t_ns``."""
        out = self._sources[0][1] if self._sources else "none"
        for ti, si in self._sources:
            if ti > t_ns:
                break
            out = si
        return out

    def _ingest(self, ks: IntArray, vals: FloatArray) -> None:
        if ks.size == 0:
            return
        for kk, vv in gap_free_runs(ks, vals):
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
        self._pbuf = np.zeros((0, self._ncol))
        self._pbuf_k0 = k
        if self._gw is not None:
            self._end_window()
            self._seg_ref = None

    def _ingest_gateway(self, ks: IntArray, v: FloatArray) -> None:
        tol = self.params.heading_tol_deg
        i = 0
        while i < ks.size:
            if self._seg_ref is None:
                self._start_window(int(ks[i]), float(v[i, 3]),
                                   float(v[i, 4]) if self.params.underway else math.nan)
            ref = self._seg_ref
            assert ref is not None
            off = np.abs(wrap180(v[i:, 3] - ref)) > tol
            if self.params.underway:  # a speed change is a new window, as a heading change
                off |= np.abs(v[i:, 4] - self._seg_speed_ref) > self.params.speed_tol_m_s
            over = np.flatnonzero(off)
            j = i + int(over[0]) if over.size else ks.size
            if j > i:
                self._append(ks[i:j], v[i:j])
            if j < ks.size:  # a heading change: a new window from sample j
                self._end_window()
                self._start_window(int(ks[j]), float(v[j, 3]),
                                   float(v[j, 4]) if self.params.underway else math.nan)
            i = j

    def _start_window(self, k: int, heading: float, speed_m_s: float = math.nan) -> None:
        self._seg_ref = heading
        self._seg_speed_ref = speed_m_s
        self._seg_speed_sum = ExactSum()
        self._seg_n = 0
        self._seg_start_k = k
        self._seg_sin, self._seg_cos = ExactSum(), ExactSum()
        self._buf = np.zeros((0, 3))
        self._buf_k0 = k
        self._cur_sum = np.zeros_like(self._cur_sum)
        self._cur_k = 0.0
        self._cur_t_k = k
        self._recent = []

    def _append(self, ks: IntArray, v: FloatArray) -> None:
        r = np.radians(v[:, 3])
        self._seg_sin.add(np.sin(r).tolist())
        self._seg_cos.add(np.cos(r).tolist())
        if self.params.underway:
            self._seg_speed_sum.add(v[:, 4].tolist())
            self._seg_n += v.shape[0]
        if self._buf.shape[0] == 0:
            self._buf_k0 = int(ks[0])
        self._buf = np.concatenate([self._buf, v[:, :3]])
        w, p = self._welch, self.params
        f = w.ffts(self._buf.T)
        nseg = f.shape[1]
        if nseg == 0:
            return
        ends = self._buf_k0 + np.arange(nseg) * w.hop + w.n_fft - 1  # grid index of each end
        dt_s = p.dt_ns * 1e-9
        per_seg = np.einsum("isw,jsw->sijw", f, np.conj(f)) * w.scale  # (nseg, 3, 3, nb)
        # one segment at a time, each decaying the sum to its end: the same bits however many
        # segments this call completed (live batches differ from replay's)
        for i, e in enumerate(ends.tolist()):
            old = (math.exp(-(e - self._cur_t_k) * dt_s / p.memory_s)
                   if math.isfinite(p.memory_s) else 1.0)
            self._cur_sum = self._cur_sum * old + per_seg[i]
            self._cur_k = self._cur_k * old + 1.0
            self._cur_t_k = e
        self._recent.extend((int(e), per_seg[i]) for i, e in enumerate(ends))
        del self._recent[: -p.n_avg * 2 ** (p.change_scales - 1)]
        self._buf = self._buf[nseg * w.hop:]
        self._buf_k0 += nseg * w.hop

    def _seg_heading(self) -> float:
        s, c = self._seg_sin.value, self._seg_cos.value
        if s == 0.0 and c == 0.0:
            return self._last_heading
        return math.degrees(math.atan2(s, c)) % 360.0

    def _seg_speed(self) -> float:
        """The current window's mean speed through the water (NaN without ``underway``)."""
        if self._seg_n == 0:
            return self._seg_speed_ref
        return self._seg_speed_sum.value / self._seg_n

    def _seg_underway(self) -> bool:
        """The current window is under way: solved by :func:`estimate_underway`."""
        return self.params.underway and self._seg_speed() >= self.params.min_speed_m_s

    def _cur_stats(self) -> Stats | None:
        gw = self._gw
        if gw is None or self._cur_k <= 0:
            return None
        dt = self.params.dt_ns
        m = gw.model(self._seg_heading())
        return gw.stats(self._cur_sum / self._cur_k, self._cur_k, m, self._cur_t_k * dt,
                        self._seg_start_k * dt)

    def _end_window(self) -> None:
        """Move the current window into the memory (decayed sums of the earlier windows)."""
        # a window under way is no zero-speed data: it does not enter the memory
        st = None if self._seg_underway() else self._cur_stats()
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
        heading = circular_mean_deg(x[:, 3])
        steady = bool(np.max(np.abs(wrap180(x[:, 3] - heading))) <= p.heading_tol_deg)
        k1 = self._last_k
        assert k1 is not None
        if p.underway:
            speed = float(np.mean(x[:, 4]))
            steady = steady and float(np.ptp(x[:, 4])) <= p.speed_tol_m_s
            if speed >= p.min_speed_m_s:
                return self._underway.solve(c, speed, heading,
                                            (k1 - p.record_samples + 1) * p.dt_ns,
                                            k1 * p.dt_ns, steady, f.shape[1],
                                            self._source_at(k1 * p.dt_ns))
        res = ps.solve(c, f.shape[1] / self._welch.overlap_factor)
        return self._make(res.beta, heading, res.spectrum, res.hs, res.wp,
                          (k1 - p.record_samples + 1) * p.dt_ns, k1 * p.dt_ns, steady,
                          res.misfit, res.confidence, f.shape[1])

    def _estimate_gateway(self) -> WaveEstimate | None:
        p, gw = self.params, self._gw
        assert gw is not None and self._last_k is not None
        t_now = self._last_k * p.dt_ns
        if self._seg_underway():
            if self._cur_k <= 0:
                return None  # no segment at this speed yet; the memory is of zero speed
            steady = self._last_k - self._seg_start_k + 1 >= p.record_samples
            return self._underway.solve(self._cur_sum / self._cur_k, self._seg_speed(),
                                        self._seg_heading(), self._seg_start_k * p.dt_ns,
                                        t_now, steady, round(self._cur_k), self._source_at(t_now))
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
            gamma = gamma_measured(c_avg, self._cur_k / self._welch.overlap_factor, self._welch)
            gate = (gamma, gw.model(self._seg_heading()), cur)
        total = cur if mem is None else (mem if cur is None else mem.plus(cur))
        if total is None or total.k <= 0:
            return None
        fit = gw.fit(total, gate)
        heading = self._seg_heading() if cur is not None else self._last_heading
        beta = wrap180_scalar(fit.theta - heading)
        return self._make(beta, heading, fit.spectrum, fit.hs, fit.wp, total.start_ns, t_now,
                          steady, fit.misfit, fit.confidence, round(total.k), fit.extrapolated)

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
            gamma = gamma_measured(rec_sum / rec_k, rec_k / w.overlap_factor, w)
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

    def _changed(self, cur: Stats, mem: Stats,
                 gate: tuple[Gamma, Model, Stats] | None) -> bool:
        """Has the sea changed? Hs by its sampling variance, direction by the misfit."""
        gw, p = self._gw, self.params
        assert gw is not None
        fc, fm = gw.fit(cur, gate), gw.fit(mem, None)
        var = gw.m0_log_var(fc, cur.k) + gw.m0_log_var(fm, mem.k)
        if fc.m0 > 0 and fm.m0 > 0 and abs(math.log(fc.m0 / fm.m0)) > p.reset_z * math.sqrt(var):
            return True
        if abs(wrap180_scalar(fc.theta - fm.theta)) > p.reset_dir_deg:
            e = float(np.sum(cur.e))
            k = round(fm.theta / p.dir_step_deg) % gw.theta.size
            if e > 0 and (float(cur.j[k]) / e - fc.misfit) > p.reset_misfit:
                return True
        return False

    def _make(self, beta: float, heading: float, spec: FloatArray, hs: float, wp: float,
              start_ns: int, end_ns: int, steady: bool, misfit: float, confidence: float,
              n_windows: int, extrapolated: float = math.nan) -> WaveEstimate:
        dir_to = (beta + heading) % 360.0
        p = self.params
        speed, source = math.nan, ""
        if p.underway:  # the zero-speed method below min_speed_m_s: the speed it assumed
            source = self._source_at(end_ns)
            speed = (float(np.mean(self._pbuf[-p.record_samples:, 4])) if self._paper
                     is not None else self._seg_speed())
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
            speed_m_s=speed,
            speed_source=source,
            rao_speed_m_s=float(self.rao.speed_m_s),
            extrapolated_fraction=extrapolated,
        )
