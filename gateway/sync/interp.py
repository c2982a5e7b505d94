"""Heading unwrapping, interpolation to epochs, local slopes, and bounded history buffers.

Everything here works on float seconds on one time axis (the synchroniser measures them from its
first sample; nothing here converts between clocks, see :mod:`gateway.clock`). The angle
wrapping is :mod:`gateway.angles`' (``wrap180`` and ``wrap360`` are re-exported here); the
streaming unwrap steps by its :func:`~gateway.angles.wrap180_fmod_scalar`, which replays depend on
to the last bit.

Interpolation is linear between the two samples that bracket the query time. At the rates
involved (gyro 10-50 Hz, MRU 10-100 Hz, velocity epochs at 5 Hz) its error is far below the
sensor noise: for a heading with angular acceleration 0.4 deg/s^2 sampled at 10 Hz the worst case
is ``psi'' h^2 / 8 = 5e-4 deg``; for an 8.5 s roll of 5 deg amplitude sampled at 10 Hz the roll-rate
error is 2.5e-3 deg/s (0.5 mm/s at 12 m lever arm). Headings are unwrapped first, so an
interpolation between 359.9 and 0.1 deg goes through 0, never through 180.

:func:`local_slope` is the derivative used where a device sends no rate (rate of turn from
heading, roll and pitch rates from attitude): the least-squares straight line through the samples
within ``+-half_window_s`` of the query, its slope. The window is symmetric about the query, so the
estimate has no phase lag (a lag in a roll rate would be a velocity error at the antenna); for a
sinusoid of angular frequency ``w`` and densely sampled window ``+-W`` the gain is
``3 (sin x - x cos x) / x^3`` with ``x = w W`` (0.9966 for an 8.5 s roll and W = 0.25 s), and white
noise ``sigma`` on n samples spread over the window becomes ``sigma / sqrt(sum (t_i - t_mean)^2)``.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.angles import mod360, wrap180, wrap180_fmod_scalar, wrap360

__all__ = [
    "HeadingHistory",
    "History",
    "interp_heading",
    "interp_linear",
    "local_slope",
    "unwrap_deg",
    "wrap180",
    "wrap360",
]

FloatArray = NDArray[np.float64]


def unwrap_deg(heading_deg: ArrayLike) -> FloatArray:
    """A continuous heading: each step is taken the short way round (|step| <= 180 deg).

    >>> unwrap_deg([358.0, 359.5, 0.5, 2.0]).tolist()
    [358.0, 359.5, 360.5, 362.0]
    """
    h = np.asarray(heading_deg, dtype=np.float64)
    if h.size == 0:
        return h.copy()
    steps = wrap180(np.diff(h))
    return np.asarray(np.concatenate([h[:1], h[0] + np.cumsum(steps)]), dtype=np.float64)


def interp_linear(t_query: ArrayLike, t: ArrayLike, x: ArrayLike,
                  max_gap_s: float = math.inf) -> FloatArray:
    """Linear interpolation; NaN outside ``[t[0], t[-1]]`` and across gaps wider than ``max_gap_s``.

    Parameters
    ----------
    t_query : array_like
        Query times, s.
    t : array_like, 1-D, increasing
        Sample times, s.
    x : array_like, 1-D
        Sample values.
    max_gap_s : float
        A query between two samples further apart than this gets NaN (no interpolation across a
        dropout).
    """
    tq = np.asarray(t_query, dtype=np.float64)
    tt = np.asarray(t, dtype=np.float64)
    xx = np.asarray(x, dtype=np.float64)
    if tt.size == 0:
        return np.full(tq.shape, np.nan)
    out = np.interp(tq, tt, xx)
    bad = (tq < tt[0]) | (tq > tt[-1])
    if math.isfinite(max_gap_s) and tt.size > 1:
        j = np.clip(np.searchsorted(tt, tq, side="right"), 1, tt.size - 1)
        bad |= (tt[j] - tt[j - 1]) > max_gap_s
    return np.asarray(np.where(bad, np.nan, out), dtype=np.float64)


def interp_heading(t_query: ArrayLike, t: ArrayLike, heading_deg: ArrayLike,
                   max_gap_s: float = math.inf) -> FloatArray:
    """Heading at the query times, interpolated through 359/0 deg, in [0, 360) (NaN outside)."""
    return wrap360(interp_linear(t_query, t, unwrap_deg(heading_deg), max_gap_s))


def local_slope(t_query: ArrayLike, t: ArrayLike, x: ArrayLike, half_window_s: float,
                min_points: int = 3) -> FloatArray:
    """Least-squares slope of ``x(t)`` over the samples within ``+-half_window_s`` of each query.

    NaN where the window holds fewer than ``min_points`` samples or its samples do not reach at
    least ``half_window_s / 2`` to either side of the query (a one-sided slope would lag or
    lead). See the module docstring for its gain and noise.

    Parameters
    ----------
    t_query : array_like
        Query times, s.
    t : array_like, 1-D, increasing
        Sample times, s.
    x : array_like, 1-D
        Sample values (unwrap headings first).
    half_window_s : float
        Half width of the window, s (> 0).
    min_points : int
        Fewest samples for a slope (>= 2).
    """
    if not half_window_s > 0:
        raise ValueError("half_window_s must be > 0")
    tq = np.atleast_1d(np.asarray(t_query, dtype=np.float64))
    tt = np.asarray(t, dtype=np.float64)
    xx = np.asarray(x, dtype=np.float64)
    out = np.full(tq.shape, np.nan)
    if tt.size < max(2, min_points):
        return out.reshape(np.shape(t_query))
    # prefix sums of t, x, t^2, t x about an origin inside the data (no cancellation at the
    # window scale: the data span is at most a few thousand seconds)
    t0 = tt[0]
    dt = tt - t0
    z = np.zeros(1)
    st = np.concatenate([z, np.cumsum(dt)])
    sx = np.concatenate([z, np.cumsum(xx)])
    stt = np.concatenate([z, np.cumsum(dt * dt)])
    stx = np.concatenate([z, np.cumsum(dt * xx)])
    lo = np.searchsorted(tt, tq - half_window_s, side="left")
    hi = np.searchsorted(tt, tq + half_window_s, side="right")
    n = (hi - lo).astype(np.float64)
    ok = (n >= max(2, min_points)) & (lo < tt.size) & (hi > 0)
    lo_c, hi_c = np.clip(lo, 0, tt.size - 1), np.clip(hi - 1, 0, tt.size - 1)
    reach = 0.5 * half_window_s
    ok &= (tt[lo_c] <= tq - reach) & (tt[hi_c] >= tq + reach)
    a, b = lo[ok], hi[ok]
    nn = n[ok]
    s_t = st[b] - st[a]
    s_x = sx[b] - sx[a]
    s_tt = stt[b] - stt[a]
    s_tx = stx[b] - stx[a]
    den = s_tt - s_t * s_t / nn
    num = s_tx - s_t * s_x / nn
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(den > 0, num / den, np.nan)
    out[ok] = slope
    return out.reshape(np.shape(t_query))


class History:
    """A bounded, time-ordered buffer of samples with a few float channels.

    Samples older than ``horizon_s`` before the newest are dropped, and never more than
    ``capacity`` are kept (the oldest go first). The synchroniser appends and queries one sample
    at a time, hundreds of thousands of times an hour of data, so the storage is plain Python
    lists (a scalar append or bisection on them costs a fraction of a NumPy call) with a start
    index that moves on expiry; the lists are compacted when the dead head is longer than the
    live part (and 1024 samples): amortised O(1) a sample, and the memory held stays within twice
    what is live rather than up to ``capacity`` more (13 minutes of a 10 Hz gyro that a horizon
    of minutes no longer needs). :attr:`t` and :meth:`x` give NumPy copies for the vectorised
    users.

    Parameters
    ----------
    channels : int
        Number of values per sample.
    horizon_s : float
        How much time to keep, s.
    capacity : int
        Hard bound on the number of samples.
    """

    def __init__(self, channels: int, horizon_s: float, capacity: int = 65536) -> None:
        if channels < 1 or capacity < 4 or not horizon_s > 0:
            raise ValueError("need channels >= 1, capacity >= 4, horizon_s > 0")
        self.channels = channels
        self.horizon_s = float(horizon_s)
        self.capacity = int(capacity)
        self._t: list[float] = []
        self._x: list[list[float]] = [[] for _ in range(channels)]
        self._a = 0
        self.last_t = -math.inf  # the newest time (-inf when empty)
        self.rejected = 0

    def __len__(self) -> int:
        return len(self._t) - self._a

    def clear(self) -> None:
        self._t = []
        self._x = [[] for _ in range(self.channels)]
        self._a = 0
        self.last_t = -math.inf

    @property
    def t(self) -> FloatArray:
        """Sample times (a copy)."""
        return np.array(self._t[self._a:], dtype=np.float64)

    def x(self, channel: int = 0) -> FloatArray:
        """One channel's values (a copy)."""
        return np.array(self._x[channel][self._a:], dtype=np.float64)

    @property
    def first_t(self) -> float:
        return self._t[self._a] if len(self._t) > self._a else math.nan

    def last(self, channel: int = 0) -> float:
        return self._x[channel][-1] if len(self._t) > self._a else math.nan

    def append(self, t: float, values: Sequence[float]) -> bool:
        """Add a sample; a time not after the newest is rejected (counted) and False returned."""
        tt = self._t
        if not t > self.last_t:
            self.rejected += 1
            return False
        tt.append(t)
        for xs, v in zip(self._x, values, strict=True):
            xs.append(float(v))
        self.last_t = t
        a = self._a
        if len(tt) - a > self.capacity:
            a = len(tt) - self.capacity
        cut = t - self.horizon_s
        if tt[a] < cut:
            a = bisect.bisect_left(tt, cut, a)
        if a > 1024 and 2 * a > len(tt):
            del tt[:a]
            for xs in self._x:
                del xs[:a]
            a = 0
        self._a = a
        return True

    def covers(self, t: float) -> bool:
        """True if samples exist at or after ``t`` and at or before it."""
        tt = self._t
        return len(tt) > self._a and tt[self._a] <= t <= tt[-1]

    def interp(self, t: float, channel: int = 0, max_gap_s: float = math.inf) -> float:
        """Linear interpolation at ``t``; NaN outside the data or across a wider gap."""
        tt, a = self._t, self._a
        if len(tt) <= a or t < tt[a] or t > tt[-1]:
            return math.nan
        j = bisect.bisect_right(tt, t, a)
        xs = self._x[channel]
        if j >= len(tt):
            return xs[-1]
        t0, t1 = tt[j - 1], tt[j]
        if t1 - t0 > max_gap_s:
            return math.nan
        x0 = xs[j - 1]
        return x0 + (xs[j] - x0) * (t - t0) / (t1 - t0)

    def slope(self, t: float, half_window_s: float, channel: int = 0,
              min_points: int = 3) -> float:
        """:func:`local_slope` of one channel at one time."""
        tt, a = self._t, self._a
        lo = bisect.bisect_left(tt, t - half_window_s, a)
        hi = bisect.bisect_right(tt, t + half_window_s, a)
        if hi - lo < max(2, min_points):
            return math.nan
        reach = 0.5 * half_window_s
        if tt[lo] > t - reach or tt[hi - 1] < t + reach:
            return math.nan
        # a handful of points: plain floats beat NumPy's per-call cost
        ts = tt[lo:hi]
        xs = self._x[channel][lo:hi]
        n = hi - lo
        tmean = math.fsum(ts) / n
        xmean = math.fsum(xs) / n
        num = den = 0.0
        for ti, xi in zip(ts, xs, strict=True):
            dt = ti - tmean
            den += dt * dt
            num += dt * (xi - xmean)
        return num / den if den > 0 else math.nan


class HeadingHistory(History):
    """A :class:`History` of one heading channel, stored unwrapped (continuous through 360)."""

    def __init__(self, horizon_s: float, capacity: int = 65536) -> None:
        super().__init__(1, horizon_s, capacity)
        self._last_wrapped = math.nan

    def clear(self) -> None:
        super().clear()
        self._last_wrapped = math.nan

    def append_heading(self, t: float, heading_deg: float) -> bool:
        """Add a heading in degrees (any range); it is unwrapped against the previous sample."""
        # (last_t is -inf exactly when empty: no __len__ and last() calls, one per heading)
        if self.last_t == -math.inf or math.isnan(self._last_wrapped):
            unwrapped = mod360(heading_deg)
        else:
            unwrapped = self._x[0][-1] + wrap180_fmod_scalar(heading_deg - self._last_wrapped)
        ok = self.append(t, (unwrapped,))
        if ok:
            self._last_wrapped = heading_deg
        return ok

    def heading(self, t: float, max_gap_s: float = math.inf) -> float:
        """Interpolated heading in [0, 360), NaN where there are no data."""
        h = self.interp(t, 0, max_gap_s)
        return mod360(h) if math.isfinite(h) else math.nan
