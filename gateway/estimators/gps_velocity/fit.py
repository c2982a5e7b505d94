"""The directional fit of the GPS-velocity estimator: one or two wave systems (JONSWAP, cos-2s
spreading) fitted to a window's surge and sway cross-spectra by the Whittle likelihood,
through eq. 6's encounter mapping and eq. 7's lags (:func:`fit_sea`; the forward model
:class:`VelocityModel`; the result, :class:`~gateway.estimators.gps_velocity.results.SeaFit`, is
in :mod:`.results`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gateway.angles import wrap180_scalar
from gateway.constants import G_M_S2
from gateway.estimators.gps_velocity.equations import response_complex
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.gps_velocity.results import FitAlternative, FittedSystem, SeaFit
from gateway.estimators.gps_velocity.spectra import window_enbw_bins, window_leakage

__all__ = ["VelocityModel", "fit_sea"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_OSR = 8  # sub-bins per FFT bin for the encounter mapping and the window's leakage
_FLOOR = 1e-4  # of each channel's largest bin, added to the model's: a noise the model lacks
_GAMMA = 3.3  # JONSWAP peak enhancement of the model (Hasselmann et al. 1973's mean)
_S_MAX = 40.0  # cos-2s exponent: a spread of 13 deg, the grid's resolution
_LOG_BOUNDS = ((math.log(0.01), math.log(30.0)), (math.log(2.5), math.log(30.0)), (None, None),
               (math.log(0.5), math.log(_S_MAX)))
_GRID_DIR_DEG = np.arange(-180.0, 180.0, 30.0)
_GRID_TP_S = (5.0, 7.0, 9.5, 12.5, 16.0)
_GRID_SPREAD_DEG = (10.0, 30.0)
_LOG_S0 = math.log(4.0)  # a wind sea's cos-2s exponent, where a start has none
_SECOND_DIR_DEG = np.arange(-180.0, 180.0, 45.0)
_SECOND_TP_S = (5.0, 8.0, 13.0)
# another optimum is an alternative where its peak period or its direction (up to 180 deg)
# differs by more than these; the figures' sigmas take in the largest differences
_ALT_TP_REL = math.log(1.05)
_ALT_DIR_DEG = 15.0
_N_ALT = 3  # alternatives published, best first


def _jonswap(w: FloatArray, wp: float) -> FloatArray:
    sig = np.where(w <= wp, 0.07, 0.09)
    r = np.exp(-((w - wp) ** 2) / (2.0 * sig**2 * wp**2))
    return np.asarray(w**-5.0 * np.exp(-1.25 * (wp / w) ** 4) * _GAMMA**r)


class VelocityModel:
    """The surge and sway cross-spectra a directional sea gives one window of the estimator.

    Parameters
    ----------
    f_hz : ndarray, shape (n,)
        The band's FFT bins (encounter frequency).
    u_lon_m_s, u_lat_m_s : float
        The ship's velocity through the water along and across the heading (eq. 6's ``U``).
    params : GpsVelocityParams
        The estimator's settings: the window, the splitter, the lags of eq. 7 and where they are
        evaluated, the largest plausible wave frequency.
    n_omega, n_dir : int
        Cells of the wave-frequency and direction grid.

    Notes
    -----
    A system is ``S(w) D(beta)``: a JONSWAP spectrum of ``Hs``, ``Tp`` (gamma 3.3) and a cos-2s
    spreading ``cos^{2s}((beta - beta_0) / 2)`` (Longuet-Higgins et al. 1963), its spread given
    as the standard deviation ``sigma = sqrt(2 / (s + 1))``. A cell (wave frequency ``w``,
    direction ``beta`` relative to the bow, variance ``E``) has the surface particle velocity
    ``w zeta`` along its direction (Newman 1977, eq. 6.23), met at the encounter frequency of
    eq. 6, ``w_e = w - w^2 (U_lon cos beta + U_lat sin beta) / g``, and seen through the hull's
    lags of eq. 7: its contribution to the measured ``C_uu``, ``C_vv``, ``C_uv`` at ``|w_e|`` is
    ``2 E w^2`` times ``|H_lon|^2 cos^2 beta``, ``|H_lat|^2 sin^2 beta``, ``H_lon conj(H_lat)
    cos beta sin beta`` (A_k^2 units: twice the variance). The cells are binned at ``|w_e|`` (a
    push-forward: no singularity where ``dw_e / dw = 0``, every root of eq. 6 at once, outrun
    waves folded), passed through the splitter's ``1 - |H_LP|^2`` and the data window's leakage.

    References
    ----------
    .. [1] Y. Arai et al., "Onboard Wave Sensing with Velocity Information GPS", TransNav 5(1),
       2011 (eqs. 6, 7).
    .. [2] U. D. Nielsen, "Transformation of a wave energy spectrum from encounter to absolute
       domain when observing from an advancing ship", Appl. Ocean Res. 69, 2017.
    .. [3] M. S. Longuet-Higgins, D. E. Cartwright, N. D. Smith, "Observations of the
       directional spectrum of sea waves using the motions of a floating buoy", 1963.

    Examples
    --------
    At rest the sum of the two spectra is ``w^2 S(w)`` whatever the direction:

    >>> p = GpsVelocityParams(t_lon_s=0.0, t_lat_s=0.0)
    >>> f = np.arange(8, 116) * p.fs_hz / p.n_fft
    >>> uu, vv, uv = VelocityModel(f, 0.0, 0.0, p).spectra([(2.0, 9.0, 0.7, 0.3)])
    >>> w = 2 * np.pi * f
    >>> m0 = float(np.sum((uu + vv) / w**2) / 2)  # eq. 9 over the band
    >>> round(4 * m0**0.5, 2)
    2.0
    """

    def __init__(self, f_hz: FloatArray, u_lon_m_s: float, u_lat_m_s: float,
                 params: GpsVelocityParams, n_omega: int = 96, n_dir: int = 36) -> None:
        p = params
        f_k = np.asarray(f_hz, dtype=np.float64)
        self.f_hz = f_k
        df = p.fs_hz / p.n_fft
        self.omega = np.linspace(0.15, p.max_wave_freq_rad_s, n_omega)
        self.beta = np.linspace(-math.pi, math.pi, n_dir, endpoint=False)
        w, b = np.meshgrid(self.omega, self.beta, indexing="ij")
        w_e = w - w**2 * (u_lon_m_s * np.cos(b) + u_lat_m_s * np.sin(b)) / G_M_S2  # eq. 6
        f_lo = f_k[0] - 4.0 * df
        n_sub = (f_k.size + 8) * _OSR
        idx = np.floor((np.abs(w_e) / (2.0 * math.pi) - f_lo) / (df / _OSR)).astype(np.int64)
        self._idx = np.where((idx >= 0) & (idx < n_sub), idx, n_sub).ravel()  # n_sub: outside
        self._n = n_sub + 1
        f_sub = f_lo + (np.arange(n_sub) + 0.5) * df / _OSR
        hp = 1.0 - 1.0 / (1.0 + (np.abs(f_sub) / p.current_cutoff_hz) ** (2 * p.lowpass_order))
        kern = window_leakage(p, f_k, f_sub, _OSR) * (hp**2)[None, :]
        self._kern = np.hstack([kern, np.zeros((f_k.size, 1))])
        # the hull meets each cell at its encounter frequency (the FFT of a lagged signal holds
        # F(|w_e|), outrun or not), or, with lag_frequency = "wave", at its (signed) wave one
        w_lag = np.abs(w_e) if p.lag_frequency == "encounter" else np.where(w_e < 0, -w, w)
        hl, ht = response_complex(w_lag, p.t_lon_s), response_complex(w_lag, p.t_lat_s)  # eq. 7
        w2 = w**2
        self._wts = np.stack([(w2 * np.abs(hl) ** 2 * np.cos(b) ** 2).ravel(),
                              (w2 * np.abs(ht) ** 2 * np.sin(b) ** 2).ravel(),
                              *(lambda c: (c.real.ravel(), c.imag.ravel()))(
                                  w2 * hl * np.conj(ht) * np.cos(b) * np.sin(b))])

    def _freq(self, hs: float, tp: float) -> FloatArray:
        sh = _jonswap(self.omega, 2.0 * math.pi / tp)
        return np.asarray(sh / np.sum(sh) * hs * hs / 16.0)

    def _dirs(self, b0: float, s: float) -> FloatArray:
        d = (np.cos((self.beta - b0) / 2.0) ** 2) ** s  # cos-2s
        return np.asarray(d / np.sum(d))

    def _bins(self, e: FloatArray) -> tuple[FloatArray, FloatArray, ComplexArray]:
        x = e.ravel()
        sub = np.stack([np.bincount(self._idx, weights=x * c, minlength=self._n)
                        for c in self._wts], axis=1)
        out = np.asarray(2.0 * (self._kern @ sub), dtype=np.float64)
        return out[:, 0], out[:, 1], np.asarray(out[:, 2] + 1j * out[:, 3], dtype=np.complex128)

    def spectra(self, systems: Sequence[tuple[float, float, float, float]]
                ) -> tuple[FloatArray, FloatArray, ComplexArray]:
        """``C_uu``, ``C_vv``, ``C_uv`` per bin (A_k^2 units) of systems ``(hs_m, tp_s,
        rel_dir_rad, spread_rad)``."""
        e = sum((np.outer(self._freq(hs, tp), self._dirs(b0, _exponent(sg)))
                 for hs, tp, b0, sg in systems), np.zeros((self.omega.size, self.beta.size)))
        return self._bins(e)


def _exponent(spread_rad: float) -> float:
    """The cos-2s exponent of a spread (standard deviation, rad): ``s = 2 / sigma^2 - 1``."""
    return max(2.0 / (spread_rad * spread_rad) - 1.0, 0.1)


class _Likelihood:
    """The Whittle negative log-likelihood of one window's cross-spectra and its gradient in
    ``x = (log hs, log tp, beta, log s)`` per system (s: the cos-2s exponent)."""

    def __init__(self, model: VelocityModel, c_uu: FloatArray, c_vv: FloatArray,
                 c_uv: ComplexArray, n_seg: float, noise_uu: float, noise_vv: float) -> None:
        self.m = model
        self.c11, self.c22, self.c12 = c_uu, c_vv, c_uv
        self.n_seg = n_seg
        self.n11, self.n22 = noise_uu, noise_vv
        self.n_eval = 0

    def _cells(self, x: FloatArray) -> tuple[FloatArray, list[tuple[FloatArray, FloatArray]]]:
        m = self.m
        parts = []
        e = np.zeros((m.omega.size, m.beta.size))
        for i in range(x.size // 4):
            lh, lt, b0, ls = x[4 * i:4 * i + 4]
            a, d = m._freq(math.exp(lh), math.exp(lt)), m._dirs(b0, math.exp(ls))
            parts.append((a, d))
            e += np.outer(a, d)
        return e, parts

    def _terms(self, e: FloatArray) -> tuple[FloatArray, ...]:
        m_uu, m_vv, m_uv = self.m._bins(e)
        s11, s22 = m_uu + self.n11, m_vv + self.n22
        xr, yi = m_uv.real, m_uv.imag
        det = np.maximum(s11 * s22 - xr**2 - yi**2, 1e-300)
        tr = (s22 * self.c11 + s11 * self.c22
              - 2.0 * (xr * self.c12.real + yi * self.c12.imag)) / det
        return s11, s22, xr, yi, det, tr

    def value(self, x: FloatArray) -> float:
        """``L`` at ``x``, without the gradient."""
        self.n_eval += 1
        det, tr = self._terms(self._cells(x)[0])[4:]
        return float(self.n_seg * np.sum(np.log(det) + tr))  # Whittle

    def __call__(self, x: FloatArray) -> tuple[float, FloatArray]:
        self.n_eval += 1
        m = self.m
        e, parts = self._cells(x)
        s11, s22, xr, yi, det, tr = self._terms(e)
        n = self.n_seg
        f = float(n * np.sum(np.log(det) + tr))  # Whittle: log det S + tr(S^-1 C) per bin
        g = np.stack([n * (s22 + self.c22 - tr * s22) / det,
                      n * (s11 + self.c11 - tr * s11) / det,
                      n * (2.0 * xr * (tr - 1.0) - 2.0 * self.c12.real) / det,
                      n * (2.0 * yi * (tr - 1.0) - 2.0 * self.c12.imag) / det], axis=1)
        r = 2.0 * (m._kern.T @ g)[m._idx]  # dL / d(sub-bin), per channel, at each cell
        ge = np.einsum("ij,ji->i", r, m._wts).reshape(m.omega.size, m.beta.size)
        grad = np.zeros(x.size)
        h = 1e-5
        for i, (a, d) in enumerate(parts):
            lh, lt, b0, ls = x[4 * i:4 * i + 4]
            ga, gd = ge @ d, ge.T @ a
            grad[4 * i] = 2.0 * float(ga @ a)
            hs, s = math.exp(lh), math.exp(ls)
            grad[4 * i + 1] = float(ga @ (m._freq(hs, math.exp(lt + h))
                                          - m._freq(hs, math.exp(lt - h)))) / (2.0 * h)
            grad[4 * i + 2] = float(gd @ (m._dirs(b0 + h, s) - m._dirs(b0 - h, s))) / (2.0 * h)
            grad[4 * i + 3] = float(gd @ (m._dirs(b0, math.exp(ls + h))
                                          - m._dirs(b0, math.exp(ls - h)))) / (2.0 * h)
        return f, grad

    def misfit(self, x: FloatArray) -> float:
        """Mean ``tr(S^-1 C) - log det(S^-1 C) - 2`` per bin at ``x``."""
        det, tr = self._terms(self._cells(x)[0])[4:]
        det_c = np.maximum(self.c11 * self.c22 - np.abs(self.c12) ** 2, 1e-300)
        return float(np.mean(tr - np.log(det_c / det) - 2.0))


def _minimise(lik: _Likelihood, x0: FloatArray,
              hold: int | None = None) -> tuple[float, FloatArray]:
    """L-BFGS-B from ``x0``; ``hold``: system ``hold``'s direction kept within 90 deg of its
    start (the best fit on that side)."""
    from scipy.optimize import minimize

    bounds = list(_LOG_BOUNDS * (x0.size // 4))
    if hold is not None:
        b = float(x0[4 * hold + 2])
        bounds[4 * hold + 2] = (b - 0.5 * math.pi, b + 0.5 * math.pi)
    # ftol: L changes by less than ~1e-3 of a log-likelihood unit (|L| ~ 1e3-1e4)
    r = minimize(lik, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                 options={"maxiter": 200, "ftol": 1e-7})
    x = np.asarray(r.x, dtype=np.float64)
    for i in range(x.size // 4):
        x[4 * i + 2] = math.remainder(x[4 * i + 2], 2.0 * math.pi)
    return float(r.fun), x


def _mirror(x: FloatArray, i: int) -> FloatArray:
    y = x.copy()
    y[4 * i + 2] = math.remainder(y[4 * i + 2] + math.pi, 2.0 * math.pi)
    return y


def _distinct(a: float, b: float, deg: float) -> bool:
    return abs(math.remainder(a - b, 2.0 * math.pi)) > math.radians(deg)


def fit_sea(f_hz: FloatArray, c_uu: FloatArray, c_vv: FloatArray, c_uv: ComplexArray,
            dof: float, *, heading_deg: float, u_lon_m_s: float, u_lat_m_s: float,
            params: GpsVelocityParams,
            readings: Sequence[tuple[float, float, float, bool]] = ()) -> SeaFit | None:
    """The sea of one window: one or two wave systems fitted to its surge and sway spectra.

    Parameters
    ----------
    f_hz : ndarray, shape (n,)
        The band's encounter frequencies.
    c_uu, c_vv : ndarray, shape (n,)
        Measured surge and sway wave-velocity spectra, before eq. 7's lag correction (A_k^2
        units, :class:`~gateway.estimators.gps_velocity.spectra.Spectra`).
    c_uv : ndarray, shape (n,)
        Their cross-spectrum ``X_u conj(X_v)``.
    dof : float
        Degrees of freedom of each bin (2 per segment).
    heading_deg : float
        The window's mean heading (turns ``rel_dir_deg`` into ``dir_to_deg``).
    u_lon_m_s, u_lat_m_s : float
        Velocity through the water along and across the heading (eq. 6).
    params : GpsVelocityParams
        ``fit_systems`` (1 or 2), ``fit_ambiguity_nll``, the window, lags and band.
    readings : sequence of (period_s, rel_dir_deg, amplitude_m, decided)
        Eq. 9's wave components of the window, largest first: starts of the fit, and, where
        ``decided`` (the vertical velocity chose the direction), the direction a system whose two
        directions fit alike takes (the decided reading nearest its period, within a factor of
        1.5).

    Returns
    -------
    SeaFit or None
        None when the band holds no energy.

    See Also
    --------
    VelocityModel : the forward model.

    Notes
    -----
    The model sea is a sum of systems, each ``S(w) D(beta)``: a JONSWAP spectrum of ``Hs``,
    ``Tp`` (gamma 3.3) and a cos-2s spreading about ``beta_0`` (exponent 0.5-40: a spread of 13
    to 66 deg), the parametric family of the ship-as-a-wave-buoy literature (Tannuri et al.
    2003). :class:`VelocityModel` predicts the 2x2 cross-spectral matrix ``S_k``
    of each bin; with the measured ``C_k`` (a complex Wishart matrix of ``n = dof / 2``
    segments about ``S_k``) the negative log-likelihood is Whittle's

        L = n sum_k [log det S_k + tr(S_k^-1 C_k)],

    minimised by L-BFGS-B with its analytic gradient: one system from the best of a coarse grid,
    the best one 60 deg away from it and eq. 9's largest reading; a second system from the two
    best of a grid about the first (60 deg apart) and eq. 9's two largest readings, kept where
    the Bayesian information criterion ``2 L + 4 m log n_bins`` (``m`` systems) prefers it; then
    each system's mirror image, refitted on its own side. Eq. 9 reads each bin as one wave of
    one direction; under way the encounter spectrum mixes directions whose Doppler shifts differ
    (a short-crested sea, a swell and a wind sea met at one encounter frequency) and the fit
    places each direction where eq. 6 takes it. The same shift makes a direction and its
    opposite fit differently: where they fit alike (at rest, or beam seas) the vertical
    velocity's reading decides (``readings``), or the system is flagged ambiguous. Sigmas: the
    inverse Hessian of ``L`` (by differences of the gradient), times the window's equivalent
    noise bandwidth in bins (the bins' correlation), by the delta method for ``Hs``. The
    other starts' optima within ``fit_ambiguity_nll`` of the best (on the BIC's scale) whose
    peak period (by 5 %) or direction (by 15 deg, up to 180) differs are the window's
    alternatives: where a swell and a wind sea meet at one encounter frequency, one system
    between them fits within a few units of the two, whichever is the truth. Each figure's
    sigma then adds ``d / sqrt 2`` in quadrature, ``d`` its largest difference to one (the RMS
    error of reporting one of two readings alike). A noise
    floor of ``4 sigma_U^2 / N`` (the velocity's white noise) and 1e-4 of each channel's largest
    bin keeps ``S_k`` invertible.

    References
    ----------
    .. [1] P. Whittle, "The analysis of multiple stationary time series", J. R. Stat. Soc. B 15,
       1953.
    .. [2] E. A. Tannuri, J. V. Sparano, A. N. Simos, J. J. Da Cruz, "Estimating directional wave
       spectrum based on stationary ship motion measurements", Appl. Ocean Res. 25, 2003.

    Examples
    --------
    A head sea of Hs 2 m, Tp 9 s, spread 17 deg, met at 5 m/s, its spectra made by the model:

    >>> p = GpsVelocityParams(t_lon_s=10.0, t_lat_s=10.0)
    >>> f = np.arange(8, 116) * p.fs_hz / p.n_fft
    >>> uu, vv, uv = VelocityModel(f, 5.0, 0.0, p).spectra([(2.0, 9.0, math.pi, 0.3)])
    >>> noise = 4 * p.sigma_velocity_m_s**2 / p.n_fft  # the GPS's white noise
    >>> r = fit_sea(f, uu + noise, vv + noise, uv, 200.0, heading_deg=0.0, u_lon_m_s=5.0,
    ...             u_lat_m_s=0.0, params=p)
    >>> round(r.hs_m, 2), round(r.tp_s, 1), round(r.dir_from_deg) % 360
    (1.99, 9.0, 0)
    """
    p = params
    f_k = np.asarray(f_hz, dtype=np.float64)
    c11 = np.asarray(c_uu, dtype=np.float64)
    c22 = np.asarray(c_vv, dtype=np.float64)
    c12 = np.asarray(c_uv, dtype=np.complex128)
    if f_k.size < 4 or not (np.sum(c11 + c22) > 0) or not math.isfinite(u_lon_m_s):
        return None
    u_lat = u_lat_m_s if math.isfinite(u_lat_m_s) else 0.0
    model = VelocityModel(f_k, u_lon_m_s, u_lat, p)
    noise = 4.0 * p.sigma_velocity_m_s**2 / p.n_fft
    lik = _Likelihood(model, c11, c22, c12, max(dof / 2.0, 1.0),
                      noise + _FLOOR * float(c11.max()), noise + _FLOOR * float(c22.max()))
    # a first Hs: eq. 9 over the band, each bin at its own encounter frequency
    w_k = 2.0 * math.pi * f_k
    hl, ht = response_complex(w_k, p.t_lon_s), response_complex(w_k, p.t_lat_s)
    m0 = float(np.sum((c11 / np.abs(hl) ** 2 + c22 / np.abs(ht) ** 2) / w_k**2)) / 2.0
    lh0 = math.log(min(max(4.0 * math.sqrt(m0), 0.02), 25.0))
    grid = sorted(((lik.value(x), x) for b in np.radians(_GRID_DIR_DEG) for tp in _GRID_TP_S
                   for sp in _GRID_SPREAD_DEG
                   for x in (np.array([lh0, math.log(tp), b,
                                       math.log(_exponent(math.radians(sp)))]),)),
                  key=lambda t: t[0])
    x_best = grid[0][1]
    starts = [x_best]
    other = next((x for _, x in grid[1:] if _distinct(x[2], x_best[2], 60.0)), None)
    if other is not None:
        starts.append(other)
    comps = [np.array([math.log(min(max(2.0 * math.sqrt(2.0) * a, 0.02), 25.0)),
                       math.log(min(max(t, 3.0), 25.0)), math.radians(b), _LOG_S0])
             for t, b, a, _ in readings[:2] if t > 0 and a > 0 and math.isfinite(b)]
    starts += comps[:1]
    n_bins = f_k.size
    # every start's optimum: the runners-up are the alternatives the data leave
    optima = [_minimise(lik, x0) for x0 in starts]
    l1, x1 = min(optima, key=lambda t: t[0])
    best_l, best_x = l1, x1
    if p.fit_systems >= 2:
        cands = sorted(((lik.value(x), x) for b in np.radians(_SECOND_DIR_DEG)
                        for tp in _SECOND_TP_S
                        for x in (np.concatenate([x1 - np.array([0.1, 0, 0, 0]),
                                                  [x1[0] - 0.7, math.log(tp), b,
                                                   _LOG_S0]]),)),
                       key=lambda t: t[0])
        # the two best second systems that differ in direction by more than 60 deg
        starts2 = [cands[0][1]]
        alt2 = next((x for _, x in cands[1:] if _distinct(x[6], cands[0][1][6], 60.0)), None)
        if alt2 is not None:
            starts2.append(alt2)
        if len(comps) == 2:
            starts2.append(np.concatenate(comps))
        two = [_minimise(lik, x0) for x0 in starts2]
        optima += two
        l2, x2 = min(two, key=lambda t: t[0])
        if 2.0 * l2 + 4.0 * math.log(n_bins) < 2.0 * l1:  # BIC: 4 more parameters
            best_l, best_x = l2, x2
    # each system's mirror image: the one that fits better, and by how much
    n_sys = best_x.size // 4
    gaps = []
    for i in range(n_sys):
        lm, xm = _minimise(lik, _mirror(best_x, i), hold=i)
        if lm < best_l:
            best_l, best_x, lm = lm, xm, best_l
        gaps.append(lm - best_l)
    bases = []
    for i in range(n_sys):
        tp = math.exp(best_x[4 * i + 1])
        near = [h for h in readings
                if h[3] and h[0] > 0 and abs(math.log(h[0] / tp)) <= math.log(1.5)]
        if gaps[i] >= p.fit_ambiguity_nll or not near:
            bases.append("encounter_spectrum" if gaps[i] >= p.fit_ambiguity_nll
                         else "ambiguous")
            continue
        # the vertical velocity knows up from down; the two directions' fits differ by model
        # errors (the hull's lags, the spreading's shape) as much as by the Doppler shift,
        # most where the shift is small (beam seas)
        h = min(near, key=lambda h: abs(math.log(h[0] / tp)))
        if _distinct(best_x[4 * i + 2], math.radians(h[1]), 90.0):
            best_x = _mirror(best_x, i)
        bases.append("vertical_velocity")
    # the others on the BIC's scale (half of it: L + 2 m log n_bins, m systems)
    pen = 2.0 * math.log(n_bins)
    worse = [(lo + pen * (x.size // 4 - n_sys) - best_l, x) for lo, x in optima]
    alts = [(w, x) for w, x in worse if w <= p.fit_ambiguity_nll]
    return _result(lik, best_x, gaps, bases, heading_deg, p, alts)


def _peak_system(m: VelocityModel, x: FloatArray) -> int:
    """The system of ``x`` that holds the peak of the summed frequency spectrum."""
    spec = [m._freq(math.exp(x[4 * i]), math.exp(x[4 * i + 1])) for i in range(x.size // 4)]
    k_pk = int(np.argmax(np.sum(spec, axis=0)))
    return int(np.argmax([s[k_pk] for s in spec]))


def _alternative(m: VelocityModel, x: FloatArray, gap: float, heading_deg: float
                 ) -> FitAlternative:
    i = _peak_system(m, x)
    rel = wrap180_scalar(math.degrees(x[4 * i + 2]))
    hs = math.sqrt(float(np.sum(np.exp(2.0 * x[0::4]))))
    return FitAlternative(hs_m=hs, tp_s=math.exp(x[4 * i + 1]), rel_dir_deg=rel,
                          dir_from_deg=(rel + heading_deg + 180.0) % 360.0, nll=gap)


def _axial_deg(a: float, b: float) -> float:
    """The angle between two directions up to their 180-degree question (0-90 deg), which the
    mirror fits and the vertical velocity settle."""
    d = abs(wrap180_scalar(a - b))
    return min(d, 180.0 - d)


def _distinct_sea(a: FitAlternative, tp_s: float, rel_dir_deg: float) -> bool:
    return (abs(math.log(a.tp_s / tp_s)) > _ALT_TP_REL
            or _axial_deg(a.rel_dir_deg, rel_dir_deg) > _ALT_DIR_DEG)


def _result(lik: _Likelihood, x: FloatArray, gaps: list[float], bases: list[str],
            heading_deg: float, p: GpsVelocityParams,
            optima: Sequence[tuple[float, FloatArray]] = ()) -> SeaFit:
    n_sys = x.size // 4
    cov = _covariance(lik, x) * window_enbw_bins(p.window)
    systems = []
    for i in range(n_sys):
        lh, lt, b0, ls = x[4 * i:4 * i + 4]
        hs, tp = math.exp(lh), math.exp(lt)
        rel = wrap180_scalar(math.degrees(b0))
        dir_to = (rel + heading_deg) % 360.0
        v = np.diag(cov)[4 * i:4 * i + 4]
        systems.append(FittedSystem(
            hs_m=hs, tp_s=tp, rel_dir_deg=rel, dir_to_deg=dir_to,
            dir_from_deg=(dir_to + 180.0) % 360.0,
            spread_deg=math.degrees(math.sqrt(2.0 / (math.exp(ls) + 1.0))),
            sigma_hs_m=hs * math.sqrt(max(v[0], 0.0)), sigma_tp_s=tp * math.sqrt(max(v[1], 0.0)),
            sigma_dir_deg=math.degrees(math.sqrt(max(v[2], 0.0))), mirror_nll=gaps[i],
            direction_basis=bases[i]))
    main = _peak_system(lik.m, x)
    hs = math.sqrt(sum(s.hs_m**2 for s in systems))
    # delta method: d Hs = sum_i (Hs_i^2 / Hs) d log Hs_i
    jac = np.zeros(x.size)
    for i, s in enumerate(systems):
        jac[4 * i] = s.hs_m**2 / hs
    sigma_hs = math.sqrt(max(float(jac @ cov @ jac), 0.0))
    top = systems[main]
    # another optimum within fit_ambiguity_nll fits as well as the model's errors allow: the
    # figure is one of the two, and reporting one of two alike has the RMS error |d| / sqrt 2
    alts: list[FitAlternative] = []
    for a in sorted((_alternative(lik.m, y, g, heading_deg) for g, y in optima),
                    key=lambda a: a.nll):
        if all(_distinct_sea(a, b.tp_s, b.rel_dir_deg) for b in alts) \
                and _distinct_sea(a, top.tp_s, top.rel_dir_deg):
            alts.append(a)
    d_hs = max((abs(a.hs_m - hs) for a in alts), default=0.0)
    d_tp = max((abs(a.tp_s - top.tp_s) for a in alts), default=0.0)
    d_dir = max((_axial_deg(a.rel_dir_deg, top.rel_dir_deg) for a in alts), default=0.0)
    misfit = lik.misfit(x)
    order = sorted(range(n_sys), key=lambda i: -systems[i].hs_m)
    return SeaFit(
        hs_m=hs, sigma_hs_m=math.hypot(sigma_hs, d_hs / math.sqrt(2.0)), tp_s=top.tp_s,
        sigma_tp_s=math.hypot(top.sigma_tp_s, d_tp / math.sqrt(2.0)),
        wp_rad_s=2.0 * math.pi / top.tp_s, rel_dir_deg=top.rel_dir_deg, dir_to_deg=top.dir_to_deg,
        dir_from_deg=top.dir_from_deg,
        sigma_dir_deg=math.hypot(top.sigma_dir_deg, d_dir / math.sqrt(2.0)),
        spread_deg=top.spread_deg, direction_ambiguous=top.direction_basis == "ambiguous",
        systems=tuple(systems[i] for i in order), misfit=misfit,
        accepted=misfit <= p.fit_max_misfit, n_evaluations=lik.n_eval,
        alternatives=tuple(alts[:_N_ALT]))


def _covariance(lik: _Likelihood, x: FloatArray) -> FloatArray:
    """The inverse of the likelihood's Hessian at ``x`` (central differences of the gradient);
    NaN where it is singular."""
    n = x.size
    h = 1e-4
    hess = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        hess[:, j] = (lik(x + e)[1] - lik(x - e)[1]) / (2.0 * h)
    hess = 0.5 * (hess + hess.T)
    try:
        cov = np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        return np.full((n, n), math.nan)
    return np.asarray(np.where(np.diag(cov)[:, None] >= 0, cov, math.nan))
