"""The only module that converts between clocks.

Frames are stamped on the monotonic clock (``t_rx_mono_ns``, ``time.monotonic_ns``) the moment
their first byte is read: it never steps, so intervals and ordering stay right whatever NTP or an
operator does to the wall clock. UTC (``t_utc_ns``) is derived here as ``mono + offset``, where the
offset is re-measured every status tick. A change of the offset beyond ``step_threshold_ns`` is a
*clock step* (someone set the date, NTP stepped): it is adopted at once, counted, and reported so
that the recording says what happened; smaller changes are NTP slewing and are adopted silently.

The offset between host and GPS time (gpsd's TOFF) and the synchronisation delays are added here by
the synchronisation issue; this module keeps the conversions in one place.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from drivers.base import fast_init


@dataclass(frozen=True, slots=True)
class ClockStep:
    """The wall clock moved relative to the monotonic clock by ``delta_ns`` at ``t_mono_ns``."""

    t_mono_ns: int
    delta_ns: int
    offset_ns: int


def _measure_offset(
    wall: Callable[[], int], mono: Callable[[], int], tries: int = 3
) -> int:
    # Bracket the wall-clock read between two monotonic reads and keep the tightest bracket:
    # the offset is then good to a few hundred nanoseconds even on a loaded machine.
    best_width = None
    best = 0
    for _ in range(tries):
        m0 = mono()
        w = wall()
        m1 = mono()
        width = m1 - m0
        if best_width is None or width < best_width:
            best_width = width
            best = w - (m0 + m1) // 2
    return best


class Clock:
    """Monotonic stamps and their UTC equivalent for the live daemon.

    Parameters
    ----------
    step_threshold_ns : int
        An offset change larger than this is reported as a clock step (default 5 ms).
    wall, mono : callable
        Clock sources, injectable for tests (default ``time.time_ns`` and ``time.monotonic_ns``).
    """

    def __init__(
        self,
        step_threshold_ns: int = 5_000_000,
        wall: Callable[[], int] = time.time_ns,
        mono: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self._wall = wall
        self.mono_ns: Callable[[], int] = mono
        self.step_threshold_ns = step_threshold_ns
        self.offset_ns = _measure_offset(wall, mono)
        self.steps = 0

    def utc_ns(self, t_mono_ns: int) -> int:
        """UTC nanoseconds of a monotonic instant, with the current offset."""
        return t_mono_ns + self.offset_ns

    def valid_ns(self, t_rx_mono_ns: int, latency_s: float) -> int:
        """UTC time a measurement was valid: receive time less the device's latency."""
        return t_rx_mono_ns + self.offset_ns - round(latency_s * 1e9)

    def now_utc_ns(self) -> int:
        return self.mono_ns() + self.offset_ns

    def refresh(self) -> ClockStep | None:
        """Re-measure the wall/monotonic offset; return a :class:`ClockStep` if the wall stepped."""
        new = _measure_offset(self._wall, self.mono_ns)
        delta = new - self.offset_ns
        self.offset_ns = new
        if abs(delta) > self.step_threshold_ns:
            self.steps += 1
            return ClockStep(t_mono_ns=self.mono_ns(), delta_ns=delta, offset_ns=new)
        return None


class FixedOffsetClock(Clock):
    """A clock with a given offset and no wall source (replay, tests): UTC = mono + offset."""

    def __init__(self, offset_ns: int, mono: Callable[[], int] = time.monotonic_ns) -> None:
        self.mono_ns = mono
        self._wall = lambda: mono() + offset_ns
        self.step_threshold_ns = 1 << 62
        self.offset_ns = offset_ns
        self.steps = 0

    def refresh(self) -> ClockStep | None:
        return None


def iso_utc(t_utc_ns: int) -> str:
    """ISO 8601 UTC with milliseconds, e.g. ``2026-12-13T15:48:18.123Z``."""
    s, ns = divmod(t_utc_ns, 1_000_000_000)
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(s)) + f".{ns // 1_000_000:03d}Z"


# ---------------------------------------------------------------------------------------------
# Measurement times and the GPS time offset (added by the synchronisation issue)
# ---------------------------------------------------------------------------------------------

#: The legacy GPS week number's period: 1024 weeks (19.6 years), in ns. A receiver whose firmware
#: mishandles the rollover reports dates a multiple of this in the past.
GPS_WEEK_ROLLOVER_NS = 1024 * 7 * 86_400 * 1_000_000_000


def measurement_ns(t_valid_ns: int, delay_s: float) -> int:
    """When a measurement was valid once an *estimated* delay is removed as well.

    ``t_valid_ns`` is already the receive time less the configured latency (:meth:`Clock.valid_ns`);
    ``delay_s`` is what synchronisation found on top (positive: the data are older than stamped).
    """
    return t_valid_ns - round(delay_s * 1e9)


def stamp_of_measurement_ns(t_meas_ns: int, delay_s: float) -> int:
    """The inverse of :func:`measurement_ns`: the stamp a sample valid at ``t_meas_ns`` carries."""
    return t_meas_ns + round(delay_s * 1e9)


@dataclass(frozen=True, slots=True)
class GpsOffset:
    """The state of a :class:`GpsTimeOffset` after a message.

    Attributes
    ----------
    offset_ns : int or None
        Host UTC at receipt minus the GPS time the message carries (gpsd's TOFF): the receiver's
        output latency plus the host clock's error. None until locked.
    jitter_ns : int or None
        Robust spread of the accepted offsets (1.4826 x median absolute deviation).
    status : str
        ``no_data``, ``acquiring`` (fewer than ``min_samples`` accepted), ``locked``, or
        ``relocked`` (on the message with which the offset, having moved and stayed moved, was
        re-acquired: the host clock or the receiver stepped).
    verdict : str
        What happened to this message: ``accepted``, ``duplicate`` (not after the previous GPS
        time, by less than ``jump_threshold_s``: only the first sentence of a cycle counts, as in
        gpsd), ``rollover`` (a multiple of
        1024 weeks off, or before ``min_gps_utc_ns``), ``implausible`` (more than
        ``max_offset_s`` off), ``backwards`` (GPS time went further back), ``jump`` (off the locked
        offset by more than ``jump_threshold_s``).
    raw_offset_ns : int
        This message's own offset, whatever the verdict (for diagnosis).
    n_used : int
        Offsets in the current estimate.
    rejected : int
        Messages rejected so far (rollover, implausible, backwards, jump).
    relocks : int
        How often the estimate was re-acquired after a persistent jump.
    """

    offset_ns: int | None
    jitter_ns: int | None
    status: str
    verdict: str
    raw_offset_ns: int
    n_used: int
    rejected: int
    relocks: int


# Built for every GPS time message: the faster __init__.
fast_init(GpsOffset)


class GpsTimeOffset:
    """Tracks the offset between the host's UTC and GPS time (gpsd's TOFF), robustly.

    Fed the receive time (host UTC, :meth:`Clock.utc_ns`) and the GPS time of RMC / ZDA / UBX
    messages (:class:`drivers.base.DeviceTime` with ``is_utc``). The estimate is the median of the
    last ``window`` accepted offsets; nonsense is rejected (see :class:`GpsOffset` ``verdict``):
    a week-rollover date decades off, an implausible offset, time going backwards, and a jump
    away from the locked offset. A jump that persists for ``reacquire_count`` consecutive,
    mutually consistent messages is a real step (host clock set, receiver restarted) and is
    re-acquired.

    Parameters
    ----------
    window : int
        Accepted offsets kept for the median (default 32).
    min_samples : int
        Accepted offsets before the estimate is reported (default 4).
    jump_threshold_s : float
        Largest believable change from the locked offset (default 0.5 s; receiver output latency
        jitters by milliseconds to tens of milliseconds).
    reacquire_count : int
        Consecutive consistent jumped messages that re-lock (default 8).
    max_offset_s : float
        Largest believable |offset| (default one day).
    rollover_tolerance_s : float
        How close to a multiple of 1024 weeks counts as a rollover (default two days).
    min_gps_utc_ns : int, optional
        GPS times before this are rollover dates whatever the host says (e.g. the software's
        release date, as gpsd does); default None (only the comparison with the host is used, so
        old recordings replay).
    """

    def __init__(
        self,
        window: int = 32,
        min_samples: int = 4,
        jump_threshold_s: float = 0.5,
        reacquire_count: int = 8,
        max_offset_s: float = 86_400.0,
        rollover_tolerance_s: float = 2 * 86_400.0,
        min_gps_utc_ns: int | None = None,
    ) -> None:
        if window < 1 or min_samples < 1 or reacquire_count < 2:
            raise ValueError("window, min_samples >= 1 and reacquire_count >= 2 required")
        if not (jump_threshold_s > 0 and max_offset_s > 0 and rollover_tolerance_s > 0):
            raise ValueError("thresholds must be > 0")
        self.window = window
        self.min_samples = min_samples
        self.jump_threshold_ns = round(jump_threshold_s * 1e9)
        self.reacquire_count = reacquire_count
        self.max_offset_ns = round(max_offset_s * 1e9)
        self.rollover_tolerance_ns = round(rollover_tolerance_s * 1e9)
        self.min_gps_utc_ns = min_gps_utc_ns
        self.reset()

    def reset(self) -> None:
        self._accepted: list[int] = []
        self._candidates: list[int] = []
        self._last_gps_ns: int | None = None
        self._relocked = False
        self.rejected = 0
        self.relocks = 0
        self.state = GpsOffset(None, None, "no_data", "none", 0, 0, 0, 0)
        # the median and jitter of _accepted, with the _accepted they are of (a copy): most
        # messages (a cycle's later sentences) leave it as it was, and need no new sorts
        self._med_of: list[int] | None = None
        self._med = self._jit = 0

    @property
    def offset_ns(self) -> int | None:
        return self.state.offset_ns

    def gps_to_host_ns(self, t_gps_ns: int) -> int | None:
        """Host UTC at which a message stamped ``t_gps_ns`` by the GPS arrives (None if unknown)."""
        off = self.state.offset_ns
        return None if off is None else t_gps_ns + off

    def _is_rollover(self, raw: int, t_gps_ns: int) -> bool:
        if self.min_gps_utc_ns is not None and t_gps_ns < self.min_gps_utc_ns:
            return True
        k = round(raw / GPS_WEEK_ROLLOVER_NS)
        return k != 0 and abs(raw - k * GPS_WEEK_ROLLOVER_NS) <= self.rollover_tolerance_ns

    def update(self, t_rx_utc_ns: int, t_gps_ns: int) -> GpsOffset:
        """One message: host UTC at its first byte, and the GPS time it carries."""
        raw = t_rx_utc_ns - t_gps_ns
        verdict = self._judge(raw, t_gps_ns)
        if verdict in ("rollover", "implausible", "backwards", "jump"):
            self.rejected += 1
        acc = self._accepted
        n = len(acc)
        if n == 0:
            status = "no_data"
        elif n < self.min_samples:
            status = "acquiring"
        else:
            status = "relocked" if self._relocked else "locked"
        off = jit = None
        if n >= self.min_samples:
            off, jit = self._median_jitter()
        self.state = GpsOffset(off, jit, status, verdict, raw, n, self.rejected, self.relocks)
        return self.state

    def _judge(self, raw: int, t_gps_ns: int) -> str:
        self._relocked = False
        if self._is_rollover(raw, t_gps_ns):
            return "rollover"
        if abs(raw) > self.max_offset_ns:
            return "implausible"
        last = self._last_gps_ns
        if last is not None and last - self.jump_threshold_ns < t_gps_ns <= last:
            return "duplicate"  # a later sentence of the same cycle (or a coarser time in it)
        backwards = last is not None and t_gps_ns < last
        acc = self._accepted
        jumped = len(acc) >= self.min_samples and \
            abs(raw - self._median_jitter()[0]) > self.jump_threshold_ns
        if backwards or jumped:
            cands = self._candidates
            if cands and abs(raw - _median(cands)) > self.jump_threshold_ns:
                cands.clear()
            cands.append(raw)
            if len(cands) < self.reacquire_count:
                return "backwards" if backwards else "jump"
            acc[:] = cands[-self.window:]
            cands.clear()
            self.relocks += 1
            self._relocked = True
            self._last_gps_ns = t_gps_ns
            return "accepted"
        self._candidates.clear()
        acc.append(raw)
        if len(acc) > self.window:
            del acc[0]
        self._last_gps_ns = t_gps_ns
        return "accepted"

    def _median_jitter(self) -> tuple[int, int]:
        """The median of the accepted offsets and their jitter (1.4826 x the median absolute
        deviation), computed again only when they changed."""
        acc = self._accepted
        if self._med_of != acc:
            med = _median(acc)
            self._med = med
            self._jit = round(1.4826 * _median([abs(a - med) for a in acc]))
            self._med_of = acc.copy()
        return self._med, self._jit


def _median(xs: list[int]) -> int:
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) // 2
