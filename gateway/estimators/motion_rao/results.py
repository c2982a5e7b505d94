"""What the motion-RAO estimator publishes: :class:`WaveEstimate`, one ``/waves/motion_rao``
message."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class WaveEstimate:
    """One sea-state estimate: the fields of ``/waves/motion_rao`` and how it was made.

    Attributes
    ----------
    hs_m : float
        Significant wave height 4 sqrt(m0) (eq. 14a).
    tp_s, wp_rad_s : float
        Peak period and frequency, Tp = 2 pi / wp (eq. 14b).
    rel_dir_deg : float
        beta: propagation direction relative to the heading, (-180, 180], 180 head sea, (0, 180)
        waves from port.
    dir_to_deg, dir_from_deg : float
        True propagation direction Theta = beta + heading, [0, 360), and Theta + 180.
    omega_rad_s, spectrum_m2_s : ndarray
        The point-wise wave spectrum S(w), m^2 s / rad, on the Welch bins of the band.
    window_start_ns, window_end_ns : int
        Span of the data the estimate rests on (gateway: including its memory, whose weights
        decay with ``memory_s``), on the caller's clock.
    steady : bool
        The current window holds at least ``n_avg`` segments of gap-free data at one heading
        (the paper's steady state after T_tr).
    heading_deg : float
        The heading the relative direction refers to.
    method : str
        ``'paper'``, ``'paper+rao-sign'`` or ``'gateway'``.
    misfit : float
        Gateway: the fraction of the cross-spectral energy the fitted model leaves unexplained
        (0 = perfect); paper: the variance of the Hs matrix column (10) over its mean squared.
    confidence : float
        1 - (criterion at the estimate) / (best criterion at least 30 deg away), in [0, 1]:
        how clearly the direction stands out.
    n_windows : int
        Welch segments the estimate rests on (gateway: their decayed weight, rounded).
    speed_m_s : float
        With ``MotionRaoParams.underway``: the window's mean speed through the water (m/s) the
        estimate was made for (NaN: unknown).
    speed_source : str
        ``'log'``, ``'gps_velocity'``, ``'ground'`` (speed over ground: no speed through the
        water known) or ``'none'``; empty without ``underway`` (then the message has none of
        the fields below).
    ambiguous : bool
        Under way: the following-sea mapping (or the direction) leaves more than one answer.
    alternatives : tuple of dict
        The other answers, each with ``kind``, ``hs_m``, ``tp_s``, ``rel_dir_deg``,
        ``dir_from_deg``.
    rao_speed_m_s : float
        The speed of the RAO table used (interpolated at ``speed_m_s`` for a multi-speed file).
    flags : tuple of str
        ``'speed_over_ground'``, ``'rao_speed_mismatch'`` (a one-speed table further than
        ``speed_tol_m_s`` from ``speed_m_s``).
    extrapolated_fraction : float
        The share of m0 the motions did not give: the spectrum's tail above the last inverted
        frequency (where the RAOs are too small), the bins filled between inverted ones, the
        tail beyond the band (NaN, null in the message: the paper's method, which has none). The
        sea state's sigma counts it (``unseen_sigma_rel``).
    """

    hs_m: float
    tp_s: float
    wp_rad_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    omega_rad_s: FloatArray
    spectrum_m2_s: FloatArray
    window_start_ns: int
    window_end_ns: int
    steady: bool
    heading_deg: float
    method: str
    misfit: float
    confidence: float
    n_windows: int
    speed_m_s: float = math.nan
    speed_source: str = ""
    ambiguous: bool = False
    alternatives: tuple[dict[str, Any], ...] = ()
    rao_speed_m_s: float = math.nan
    flags: tuple[str, ...] = ()
    extrapolated_fraction: float = math.nan

    def to_message(self) -> dict[str, Any]:
        """The JSON-ready ``/waves/motion_rao`` message (non-finite numbers become null)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        msg: dict[str, Any] = {
            "hs_m": num(self.hs_m),
            "tp_s": num(self.tp_s),
            "wp_rad_s": num(self.wp_rad_s),
            "rel_dir_deg": num(self.rel_dir_deg),
            "dir_to_deg": num(self.dir_to_deg),
            "dir_from_deg": num(self.dir_from_deg),
            "omega_rad_s": [float(w) for w in self.omega_rad_s],
            "spectrum_m2_s": [num(float(s)) for s in self.spectrum_m2_s],
            "window_start_ns": int(self.window_start_ns),
            "window_end_ns": int(self.window_end_ns),
            "steady": bool(self.steady),
            "heading_deg": num(self.heading_deg),
            "method": self.method,
            "misfit": num(self.misfit),
            "confidence": num(self.confidence),
            "n_windows": int(self.n_windows),
            "extrapolated_fraction": num(self.extrapolated_fraction),
        }
        if self.speed_source:  # only with ``underway``: today's messages stay byte-identical
            msg["speed_m_s"] = num(self.speed_m_s)
            msg["speed_source"] = self.speed_source
            msg["rao_speed_m_s"] = num(self.rao_speed_m_s)
            msg["ambiguous"] = bool(self.ambiguous)
            msg["alternatives"] = [
                {k: (num(v) if isinstance(v, float) else v) for k, v in a.items()}
                for a in self.alternatives]
            msg["flags"] = list(self.flags)
        return msg

