"""What the motion-RAO estimator is fed: the station-keeping gate (only while the vessel keeps
station: the method and zero-speed RAO tables assume the encounter frequency equals the wave
frequency, which at 5 m/s is off by tens of per cent) and the heading at each motion sample.
With ``MotionRaoParams.underway`` the processing feeds at every speed instead (the gate's mean
speed over ground then serves as the last resort for the speed through the water).
Standard library only.
"""

from __future__ import annotations

import bisect
import math


class StationKeepingGate:
    """Open while the mean speed over ground is below ``max_speed_m_s``.

    The speed is that of the mean velocity over about ``tau_s`` (wave-induced surge and sway,
    tenths of m/s at wave periods, must not flip the decision): each velocity moves the mean a
    fraction ``min(1, dt / tau_s)`` of the way to itself. Closed (unknown speed) until the first
    finite velocity. A closed gate is a gap for the estimator: it restarts its window when the
    gate opens again.

    Parameters
    ----------
    max_speed_m_s : float
        Above this mean speed over ground the estimator is not fed, m/s.
    tau_s : float
        Time constant of the mean velocity, s.
    """

    MAX_SPEED_M_S = 1.0
    TAU_S = 60.0

    def __init__(self, max_speed_m_s: float = MAX_SPEED_M_S, tau_s: float = TAU_S) -> None:
        self.max_speed_m_s = max_speed_m_s
        self.tau_s = tau_s
        self.reset()

    def reset(self) -> None:
        """Forget the mean velocity: closed until the next velocity."""
        self.speed_m_s = math.inf
        self._uv: tuple[float, float, int] | None = None

    def update(self, t_ns: int, u_m_s: float, v_m_s: float) -> None:
        """Add a velocity over ground (surge, sway, m/s) valid at ``t_ns``; non-finite ones are
        ignored."""
        if not (math.isfinite(u_m_s) and math.isfinite(v_m_s)):
            return
        if self._uv is None:
            self._uv = (u_m_s, v_m_s, t_ns)
        else:
            u, v, t = self._uv
            a = min(1.0, max(0.0, (t_ns - t) / 1e9 / self.tau_s))
            self._uv = (u + a * (u_m_s - u), v + a * (v_m_s - v), t_ns)
        self.speed_m_s = math.hypot(self._uv[0], self._uv[1])

    @property
    def open(self) -> bool:
        """True while the estimator may be fed."""
        return self.speed_m_s < self.max_speed_m_s


class HeadingTrack:
    """Recent headings of the heading sensor, unwrapped, to give each motion sample its heading.

    Parameters
    ----------
    horizon_ns : int
        Headings older than this before the newest are forgotten, ns.
    """

    def __init__(self, horizon_ns: int = 30_000_000_000) -> None:
        # two lists and a start index: appends at the end, expiry by moving ``_i0``, and a
        # bisection for the (rare) query inside the history; compacted now and then
        self.t: list[int] = []
        self.h: list[float] = []
        self._i0 = 0
        self.horizon_ns = horizon_ns

    def add(self, t_ns: int, heading_deg: float) -> None:
        """Add a heading (deg, any range) valid at ``t_ns``; one not after the newest is
        ignored."""
        t, h = self.t, self.h
        if len(t) > self._i0 and t_ns <= t[-1]:
            return
        if len(h) > self._i0:
            prev = h[-1]
            # not gateway.angles.wrap180_scalar: a step of exactly -180 stays -180 here
            heading_deg = prev + ((heading_deg - prev + 180.0) % 360.0 - 180.0)
        t.append(t_ns)
        h.append(heading_deg)
        i0 = self._i0
        while t_ns - t[i0] > self.horizon_ns:
            i0 += 1
        if i0 > 4096:
            del t[:i0], h[:i0]
            i0 = 0
        self._i0 = i0

    def passed(self, t_ns: int) -> bool:
        """True once a heading at or after ``t_ns`` has been added (the heading at ``t_ns`` is
        then final)."""
        return len(self.t) > self._i0 and self.t[-1] >= t_ns

    def at(self, t_ns: int) -> float:
        """Heading (0-360) at ``t_ns``, linear between headings; before the first or after the
        last heading the nearest one is held, never extrapolated; NaN with none."""
        t, h, i0 = self.t, self.h, self._i0
        if len(t) <= i0:
            return math.nan
        if t_ns >= t[-1]:
            return h[-1] % 360.0
        if t_ns <= t[i0]:
            return h[i0] % 360.0
        j = bisect.bisect_right(t, t_ns, i0) - 1
        t0, h0 = t[j], h[j]
        return (h0 + (h[j + 1] - h0) * ((t_ns - t0) / (t[j + 1] - t0))) % 360.0


class StepTrack:
    """Recent readings of one sensor (a speed through the water, say), to give each motion
    sample the reading in force at its time, whatever order the two streams arrived in.

    A reading holds from its time until the next one, for at most ``max_age_ns``; a NaN reading
    (invalid) still counts as having passed its time. :meth:`passed` says whether the stream has
    reached a time, so that a caller can wait for it: the value at ``t`` is then final.

    Parameters
    ----------
    max_age_ns : int
        A reading older than this before a query's time is not in force, ns.
    """

    def __init__(self, max_age_ns: int) -> None:
        self.max_age_ns = max_age_ns
        self.t: list[int] = []
        self.v: list[float] = []

    def add(self, t_ns: int, value: float) -> None:
        """Add a reading (NaN: invalid) valid at ``t_ns``; one before the newest is ignored."""
        if self.t and t_ns < self.t[-1]:
            return
        self.t.append(t_ns)
        self.v.append(value)
        if len(self.t) > 4096:  # readings far older than any query still waiting
            del self.t[:2048], self.v[:2048]

    def passed(self, t_ns: int) -> bool:
        """True once a reading at or after ``t_ns`` has been added."""
        return bool(self.t) and self.t[-1] >= t_ns

    def at(self, t_ns: int, max_age_ns: int | None = None) -> float:
        """The newest finite reading at or before ``t_ns`` and at most ``max_age_ns`` (default
        the track's) older; NaN without one."""
        t, v = self.t, self.v
        age = self.max_age_ns if max_age_ns is None else max_age_ns
        j = bisect.bisect_right(t, t_ns) - 1
        while j >= 0 and t_ns - t[j] <= age:
            if math.isfinite(v[j]):
                return v[j]
            j -= 1
        return math.nan
