"""Resampling of both estimators' inputs onto their uniform grid ``k * dt_ns``.

One :class:`Resampler`; its options give each estimator its own rules (which columns must be
finite, whether a grid point on a sample takes the sample's values exactly, when a lone first
sample comes out, the heading's range).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gateway.angles import wrap180

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class Resampler:
    """Linear interpolation of sample rows onto the grid ``k * dt_ns``, carried across calls.

    Grid points inside an interval between input samples longer than ``max_gap_ns`` are not
    produced (the consumer sees the jump in k), except one lying exactly on a sample: a gap never
    produces grid points, so a year-long gap costs nothing. The heading column is interpolated
    unwrapped. Samples with a non-finite value in one of the first ``required`` columns are
    dropped (a NaN run is a gap); samples not later than the previous one are dropped; both
    are counted in ``dropped``.

    Parameters
    ----------
    dt_ns : int
        Grid step, ns.
    max_gap_ns : int
        Longest interval bridged by interpolation, ns.
    columns : int
        Values per sample row.
    heading : int
        Index of the heading column (deg), unwrapped along the samples.
    required : int or None
        The leading columns that must be finite (None: all); the others may be NaN (missing).
    exact : bool
        A grid point on a sample takes the sample's values exactly (NaN neighbours do not spoil
        it); else it is interpolated like any other point (``v0 + 1 * (v1 - v0)``).
    lone_first : bool
        A first sample lying on the grid comes out at once; else with the next sample.
    heading_360 : bool
        Return the heading in [0, 360); else unwrapped.
    """

    def __init__(self, dt_ns: int, max_gap_ns: int, *, columns: int, heading: int,
                 required: int | None = None, exact: bool = False, lone_first: bool = True,
                 heading_360: bool = True) -> None:
        self.dt = dt_ns
        self.max_gap = max_gap_ns
        self.columns = columns
        self.heading = heading
        self.required = columns if required is None else required
        self.exact = exact
        self.lone_first = lone_first
        self.heading_360 = heading_360
        self.dropped = 0
        self._t: int | None = None
        self._v: FloatArray | None = None  # the carried sample, its heading as it came
        self._turns = 0.0  # the carried sample's whole turns of unwrapping
        self._fresh = True  # no grid point can have come out yet

    def _empty(self) -> tuple[IntArray, FloatArray]:
        return np.zeros(0, dtype=np.int64), np.zeros((0, self.columns))

    def push(self, t_ns: IntArray, v: NDArray[Any]) -> tuple[IntArray, FloatArray]:
        """Add samples ``t_ns`` (n,) with rows ``v`` (n, columns); return the grid indices
        reached and their interpolated rows."""
        good = np.all(np.isfinite(v[:, :self.required]), axis=1)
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
            return self._empty()
        if self._t is not None and self._v is not None:
            t = np.concatenate([[self._t], t])
            v = np.concatenate([self._v[None, :], v])
        h = self.heading
        # Heading unwrapped along the samples as the sample's own value plus whole turns: the
        # turns are integers, summed exactly, so a sample's unwrapped heading is the same bits
        # however the samples were split into calls (a running float sum of the steps is not).
        raw = v[:, h].copy()
        step = np.diff(raw)
        turns = np.rint((step - wrap180(step)) / 360.0)
        turns[~np.isfinite(turns)] = 0.0  # a missing heading takes no turn with it
        m = self._turns - np.concatenate([[0.0], np.cumsum(turns)])
        v[:, h] = raw + 360.0 * m
        first = self._fresh
        self._t, self._v = int(t[-1]), v[-1].copy()
        self._v[h] = raw[-1]
        self._turns = float(m[-1])
        if t.size < 2 and not self.lone_first:
            return self._empty()
        self._fresh = False
        dt = self.dt
        fl = t // dt
        # grid points in each interval (t_j, t_j+1]: all of them where the interval is short
        # enough to bridge, only an end point lying exactly on the grid where it is not
        span = np.diff(t)
        small = span <= self.max_gap
        cnt = np.where(small, fl[1:] - fl[:-1], (t[1:] % dt == 0).astype(np.int64))
        start = np.where(small, fl[:-1] + 1, fl[1:])
        j = np.repeat(np.arange(t.size - 1), cnt)
        off = np.arange(j.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        ks = (start[j] + off).astype(np.int64)
        if first and t[0] % dt == 0:  # the very first sample, on the grid
            ks = np.concatenate([[t[0] // dt], ks]).astype(np.int64)
            j = np.concatenate([[0], j]) if t.size > 1 else np.zeros(1, dtype=np.int64)
        if ks.size == 0:
            return self._empty()
        if t.size == 1:  # only the first sample, on the grid
            vals = v[:1].copy()
        else:
            g = ks * dt
            f = np.clip((g - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)[:, None]
            vals = v[j] + f * (v[j + 1] - v[j])
            if self.exact:
                on_hi = g == t[j + 1]
                vals[on_hi] = v[j + 1][on_hi]
                on_lo = g == t[j]
                vals[on_lo] = v[j][on_lo]
        if self.heading_360:
            vals[:, h] = np.mod(vals[:, h], 360.0)
        return ks, np.asarray(vals, dtype=np.float64)
