"""The FFT part of the GPS-velocity estimator (Arai et al. 2011, Fig. 4): bins grouped into
wave components, and per component the direction (eq. 8), the wave frequency (eq. 6), the
amplitude (eq. 9), its accuracy (eqs. 10-13) and the 180 deg decision by the vertical velocity."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gateway.angles import axial_diff_deg, wrap180_scalar
from gateway.estimators.gps_velocity.equations import (
    BRANCHES,
    G,
    amplitude_sigma,
    averaged_sigma,
    frequency_sigma,
    response_complex,
    response_magnitude,
    wave_frequency_roots,
)
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.gps_velocity.results import Alternative, Remembered, WaveComponent
from gateway.estimators.gps_velocity.spectra import Spectra, smoothed, window_enbw_bins

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def groups(e: FloatArray, p: GpsVelocityParams,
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
    es = smoothed(e, p.smooth_bins)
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
                join = (pa >= 0.5 and pb >= 0.5 and axial_diff_deg(xa, xb) <= p.merge_dir_deg
                        and valley >= p.merge_valley_dir * small)
            if join:
                ranges[j] = (a[0], b[1])
                del ranges[j + 1]
                if axis is not None:
                    info[ranges[j]] = axis(*ranges[j])
                merged = True
                break
    return ranges


#: Encounter frequencies up to this fraction above eq. 6's maximum ``g / (4 U cos beta)`` are
#: read at the maximum (the double root ``g / (2 U cos beta)``), where a following sea's
#: energy piles up (``d w_e / d w = 0``): a component's direction is the mean of waves spread
#: by tens of degrees, whose own ``U cos beta`` is smaller, and one bin's frequency is known to
#: a bin width; without this, those bins had only the outrun root, a wave several times
#: shorter, and next to no amplitude (eq. 9)
_CAUSTIC_MARGIN = 0.25


def _at_caustic(w_e: float | FloatArray, ua: float, roots: FloatArray) -> FloatArray:
    """``roots`` (of :func:`wave_frequency_roots`) with the low and high roots of encounter
    frequencies just above eq. 6's maximum set to the double root there."""
    if not ua > 0:
        return roots
    w_max = G / (4.0 * ua)
    near = ~np.isfinite(roots[..., 0]) & (np.asarray(w_e) > w_max) \
        & (np.asarray(w_e) <= (1.0 + _CAUSTIC_MARGIN) * w_max)
    if not np.any(near):
        return roots
    out = roots.copy()
    if out.ndim == 1:
        out[0] = out[1] = 2.0 * w_max  # w = g / (2 U cos beta)
    else:
        out[near, 0] = out[near, 1] = 2.0 * w_max
    return out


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


class FftPart:
    """Eqs. 6-13 on one window's spectra."""

    def __init__(self, sp: Spectra, p: GpsVelocityParams, heading: float,
                 u_enc_lon: float, u_enc_lat: float, sigma_u: float, sigma_v: float) -> None:
        self.sp, self.p = sp, p
        self.heading = heading
        self.u_lon, self.u_lat = u_enc_lon, u_enc_lat
        self.sigma_u, self.sigma_v = sigma_u, sigma_v
        self.w_obs = 2.0 * math.pi * sp.f_hz
        self.energy = sp.uu + sp.vv
        self.smooth = smoothed(self.energy, p.smooth_bins)

    # -- the hull's response -------------------------------------------------------------------

    def _lags(self, sl: slice, omega: FloatArray) -> tuple[ComplexArray, ComplexArray]:
        """The lags of bins ``sl`` (eq. 7): at the bins' own (positive) encounter frequencies,
        or with ``lag_frequency = "wave"`` at ``omega`` (wave frequencies, negative for bins
        outrun by the ship)."""
        p = self.p
        # The hull filters the signal it meets, in time: the FFT of its lagged velocity at the
        # bin's +|w_e| holds F(|w_e|), outrun or not (its conjugate turned the phase by
        # 2 atan(T |w_e| / 2 pi), and with it the vertical velocity's vote).
        w = self.w_obs[sl] if p.lag_frequency == "encounter" else omega
        return response_complex(w, p.t_lon_s), response_complex(w, p.t_lat_s)  # eq. 7

    def _corrected(self, sl: slice, omega: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                 ComplexArray]:
        hl, ht = self._lags(sl, omega)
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
            roots_c = _at_caustic(wc, ua, wave_frequency_roots(wc, ua, self.p.max_wave_freq_rad_s))
            valid = np.flatnonzero(np.isfinite(roots_c))
            if valid.size == 0:
                return None
            if branch is None:
                br = int(valid[np.argmin(roots_c[valid])])
            elif np.isfinite(roots_c[branch]):
                br = branch
            else:
                return None
            roots_k = _at_caustic(w_obs, ua,
                                  wave_frequency_roots(w_obs, ua, self.p.max_wave_freq_rad_s))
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
            new = axis if abs(wrap180_scalar(axis - beta)) <= 90.0 else wrap180_scalar(axis + 180.0)
            if abs(wrap180_scalar(new - beta)) < 0.05:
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
        reading, < 0 its opposite (the estimator's docstring); NaN without vertical data."""
        sp = self.sp
        if sp.ww is None or sp.uw is None or sp.vw is None:
            return math.nan
        b = math.radians(h.beta)
        sign = -1.0 if h.branch == 2 else 1.0
        om = np.where(np.isfinite(h.omega_k), sign * h.omega_k, self.w_obs[sl])
        hl, ht = self._lags(sl, om)
        # X_up conj(X_along) = -conj(X_u conj(X_down)) / conj(H_lon) cos b - (same for v)
        q = -(np.conj(sp.uw[sl]) / np.conj(hl) * math.cos(b)
              + np.conj(sp.vw[sl]) / np.conj(ht) * math.sin(b))
        uu, vv, uv = self._corrected(sl, om)
        along = uu * math.cos(b) ** 2 + vv * math.sin(b) ** 2 \
            + 2.0 * uv.real * math.sin(b) * math.cos(b)
        den = math.sqrt(float(np.sum(sp.ww[sl])) * float(np.sum(along)))
        return float(np.sum(q).imag) / den if den > 0 else math.nan

    # -- a component ---------------------------------------------------------------------------

    def _peak(self, sl: slice, h: _Hyp) -> tuple[float, float]:
        """The peak of reading ``h``'s *elevation* spectrum over the wave frequency: the
        encounter frequency (Hz) and wave frequency (rad/s, on its branch of eq. 6).

        The density ``S(w)`` of a bin is ``A_k^2 |d w_e / d w|`` (its energy over the
        wave-frequency width of one encounter bin; the velocity spectrum w^2 F^2 S peaks
        higher): without the Jacobian a following sea's peak is pulled towards eq. 6's
        maximum, where many wave frequencies share a bin. The peak is the A_k^2-weighted mean
        encounter frequency of the density's lobe (its smoothed values above half their
        maximum): less sensitive than the arg max to the scatter of single bins, and for one
        sinusoid its own bin."""
        p = self.p
        f_k = self.sp.f_hz[sl]
        ua = self._speed_along(h.beta)
        dens = h.amp2_k * np.nan_to_num(np.abs(1.0 - 2.0 * h.omega_k * ua / G))
        a2s = smoothed(dens, p.smooth_bins) if f_k.size >= p.smooth_bins else dens
        if not np.any(a2s > 0):
            a2s = self.energy[sl]
        lobe = a2s >= 0.5 * a2s.max()
        wts = h.amp2_k[lobe] if np.sum(h.amp2_k[lobe]) > 0 else a2s[lobe]
        f_peak = float(np.sum(f_k[lobe] * wts) / np.sum(wts))
        roots_pk = _at_caustic(2 * math.pi * f_peak, ua, wave_frequency_roots(
            2 * math.pi * f_peak, ua, p.max_wave_freq_rad_s))
        w_pk = float(roots_pk[h.branch]) if np.isfinite(roots_pk[h.branch]) else h.omega_c
        return f_peak, w_pk

    def _support(self, sl: slice, h: _Hyp, memory: Sequence[Remembered]) -> int:
        """How many remembered readings of the same sea (:class:`Remembered`) match reading
        ``h``: the direction within ``memory_dir_tol_deg`` and the wave period (of its peak)
        within ``memory_period_tol`` as a ratio."""
        p = self.p
        w_pk = self._peak(sl, h)[1]
        if not w_pk > 0:
            return 0
        dir_from = (h.beta + self.heading + 180.0) % 360.0
        log_t = math.log(2.0 * math.pi / w_pk)
        tol = math.log1p(p.memory_period_tol)
        return sum(1 for m in memory
                   if abs(wrap180_scalar(dir_from - m.dir_from_deg)) <= p.memory_dir_tol_deg
                   and abs(log_t - math.log(m.period_s)) <= tol)

    def _by_memory(self, sl: slice, cands: list[_Hyp],
                   memory: Sequence[Remembered]) -> _Hyp | None:
        """The reading of ``cands`` the remembered ones support: more than twice as many of
        them as any other reading (a wrong decision or two among them do not carry), and at
        least two; None otherwise."""
        if len(memory) < 2:
            return None
        sup = [self._support(sl, h, memory) for h in cands]
        i = int(np.argmax(sup))
        rest = max((x for j, x in enumerate(sup) if j != i), default=0)
        return cands[i] if sup[i] >= 2 and sup[i] > 2 * rest else None

    def component(self, a: int, b: int, memory: Sequence[Remembered] = ()
                  ) -> tuple[WaveComponent | None, FloatArray, bool]:
        """The component of bins [a, b): its published reading, per-bin A_k^2 (for Hs), and
        whether the vertical velocity decided its direction.

        ``memory``: readings of the same (stationary) sea the vertical velocity decided in
        earlier windows, which decide the 180-degree and the eq. 6 root ambiguities the data of
        this window leave open (the estimator's docstring)."""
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
        h_bwd = self._hyp(sl, wrap180_scalar(axis + 180.0), None)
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
        dir_basis = "vertical_velocity" if decided else "single_reading"
        if not decided and len(cands) == 2:
            remembered = self._by_memory(sl, cands, memory)
            if remembered is not None:
                best, dir_basis = remembered, "previous_estimate"
            else:
                bow = [h for h in cands if abs(h.beta) >= 90.0]
                stern = [h for h in cands if abs(h.beta) < 90.0]
                pick = bow if p.direction_prior == "bow" else stern
                best = pick[0] if pick else cands[0]
                dir_basis = "prior"
        other = [h for h in cands if h is not best]
        # the other roots of eq. 6 in the direction taken
        roots = [best] + [h2 for br in range(3)
                          if br != best.branch and np.isfinite(best.roots_c[br])
                          for h2 in (self._hyp(sl, best.beta, br),) if h2 is not None]
        branch_basis = "single_root" if best.n_roots <= 1 else "lowest_root"
        if best.n_roots > 1:
            remembered = self._by_memory(sl, roots, memory)
            if remembered is not None:
                best, branch_basis = remembered, "previous_estimate"
        alts: list[Alternative] = []
        for h in other:
            alts.append(self._alt("180", h))
        for h2 in roots:
            if h2 is not best:
                alts.append(self._alt("branch", h2))
        f_k = self.sp.f_hz[sl]
        f_peak, w_pk = self._peak(sl, best)
        ua = self._speed_along(best.beta)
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
        dof = self.sp.dof * (b - a) / window_enbw_bins(p.window)
        sig_samp = best.amp / math.sqrt(2.0 * max(dof, 1.0))
        dir_to = (best.beta + self.heading) % 360.0
        comp = WaveComponent(
            period_s=2.0 * math.pi / w_pk,
            amplitude_m=best.amp,
            height_m=2.0 * best.amp,
            rel_dir_deg=wrap180_scalar(best.beta),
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
            following_sea_ambiguous=branch_basis == "lowest_root",
            direction_ambiguous=dir_basis == "prior",
            polarisation=pol,
            alternatives=tuple(alts),
            direction_basis=dir_basis,
            branch_basis=branch_basis,
        )
        return comp, best.amp2_k, decided

    def _alt(self, kind: str, h: _Hyp) -> Alternative:
        dir_to = (h.beta + self.heading) % 360.0
        return Alternative(kind, BRANCHES[h.branch], 2.0 * math.pi / h.omega_c, h.amp,
                           wrap180_scalar(h.beta), (dir_to + 180.0) % 360.0)
