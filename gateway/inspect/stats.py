"""The statistics of ``gateway inspect``: one streaming pass over MCAP files into an
:class:`InspectReport` (:func:`inspect_files`).

Per file its size, messages, span and damage; per topic its count, rate, median interval and gaps
(``max(GAP_MIN_S, GAP_FACTOR x median interval)``); the sensors' counters of the last
``/gateway/status``; the ``/gateway/events`` counted by kind; a summary of the derived topics. The
text tables are :mod:`gateway.inspect.text`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gateway.recording import PathLike, SkippedChunk, iter_messages, read_file_metadata

__all__ = [
    "DERIVED_FIELDS",
    "EVENTS_TOPIC",
    "GAP_FACTOR",
    "GAP_MIN_S",
    "RATE_MIN_MESSAGES",
    "RATE_MIN_SPAN_S",
    "STATUS_TOPIC",
    "DerivedSummary",
    "FileReport",
    "InspectReport",
    "TopicReport",
    "inspect_files",
]

STATUS_TOPIC = "/gateway/status"
EVENTS_TOPIC = "/gateway/events"
#: An interval is a gap when longer than max(GAP_MIN_S, GAP_FACTOR x median interval).
GAP_MIN_S = 1.0
GAP_FACTOR = 5.0
#: A mean rate is given only over at least this span and this many messages: 4 events within a
#: millisecond are not "2500 Hz".
RATE_MIN_SPAN_S = 1.0
RATE_MIN_MESSAGES = 3

# Intervals are binned logarithmically (1 % wide) to get the median in bounded memory: the gap
# threshold only needs it to a few percent.
_BIN_RATIO = 1.01
_LOG_BIN = math.log(_BIN_RATIO)
_GAP_MIN_NS = int(GAP_MIN_S * 1e9)



@dataclass(frozen=True, slots=True)
class TopicReport:
    """Statistics of one topic (all files together).

    Attributes
    ----------
    topic, schema : str
    count : int
    first_ns, last_ns : int
        Log times of the first and last message, UTC ns.
    rate_hz : float or None
        Mean rate, (count - 1) / span; None for fewer than ``RATE_MIN_MESSAGES`` messages or a
        span shorter than ``RATE_MIN_SPAN_S`` (not meaningful).
    median_interval_s : float or None
        Median inter-message interval (to about 1 %).
    gaps : int
        Intervals longer than ``gap_threshold_s``.
    gap_threshold_s : float or None
        ``max(1 s, 5 x median interval)``.
    largest_gap_s : float or None
        The longest gap, None when there is none.
    largest_gap_at_ns : int or None
        Log time of the message that ended the longest gap.
    max_interval_s : float or None
        The longest interval, gap or not.
    """

    topic: str
    schema: str
    count: int
    first_ns: int
    last_ns: int
    rate_hz: float | None
    median_interval_s: float | None
    gaps: int
    gap_threshold_s: float | None
    largest_gap_s: float | None
    largest_gap_at_ns: int | None
    max_interval_s: float | None

    @property
    def span_s(self) -> float:
        """Seconds between the first and the last message."""
        return (self.last_ns - self.first_ns) / 1e9


@dataclass(frozen=True, slots=True)
class FileReport:
    """One file: how much of it could be read.

    Attributes
    ----------
    path : Path
    size : int
    messages : int
    first_ns, last_ns : int or None
        Log-time span of its messages.
    complete : bool
        Closed cleanly (footer present); otherwise salvaged up to ``valid_bytes``.
    valid_bytes : int
    error : str or None
        Why reading stopped, for a truncated or corrupt file.
    metadata : tuple of str
        Names of its Metadata records (``gateway.config`` ...).
    skipped_chunks : tuple of SkippedChunk
        Parts of the file left out (chunks that did not decode, bytes passed over to find the
        record framing again), as :class:`gateway.recording.FileStatus` lists them.
    skipped_chunk_count, lost_messages, undecodable : int
        How many parts were left out, messages known to be lost in them, and messages that did
        not decode (also left out).
    problems : tuple of str
        All of it in words, one line each (:meth:`gateway.recording.FileStatus.problems`).
    """

    path: Path
    size: int
    messages: int
    first_ns: int | None
    last_ns: int | None
    complete: bool
    valid_bytes: int
    error: str | None
    metadata: tuple[str, ...]
    skipped_chunks: tuple[SkippedChunk, ...] = ()
    skipped_chunk_count: int = 0
    lost_messages: int = 0
    undecodable: int = 0
    problems: tuple[str, ...] = ()

    @property
    def truncated(self) -> bool:
        """True when the file had no footer: it was salvaged."""
        return not self.complete

    @property
    def damaged(self) -> bool:
        """True when something of it was lost: truncated, parts skipped, messages undecodable."""
        return self.truncated or self.skipped_chunk_count > 0 or self.undecodable > 0


@dataclass(frozen=True, slots=True)
class InspectReport:
    """Everything :func:`format_report` prints.

    Attributes
    ----------
    files : list of FileReport
    topics : list of TopicReport
        Sorted by topic.
    first_ns, last_ns : int or None
        Log-time span of all messages.
    messages : int
    status_time_ns : int or None
        Log time of the last ``/gateway/status`` message.
    sensors : dict
        ``{sensor: {counter: value}}`` from that message.
    events : dict
        ``{kind: count}`` over all ``/gateway/events`` messages.
    """

    files: list[FileReport]
    topics: list[TopicReport]
    first_ns: int | None
    last_ns: int | None
    messages: int
    status_time_ns: int | None = None
    sensors: dict[str, dict[str, object]] = field(default_factory=dict)
    events: dict[str, int] = field(default_factory=dict)
    derived: dict[str, DerivedSummary] = field(default_factory=dict)

    @property
    def truncated(self) -> bool:
        """True when any file was salvaged."""
        return any(f.truncated for f in self.files)

    @property
    def damaged(self) -> bool:
        """True when anything was lost in any file (see :attr:`FileReport.damaged`)."""
        return any(f.damaged for f in self.files)


#: Derived topics summarised by ``inspect``: topic -> the numeric fields worth a line each.
DERIVED_FIELDS: Mapping[str, tuple[str, ...]] = {
    "/waves/motion_rao": ("hs_m", "tp_s", "rel_dir_deg", "dir_from_deg"),
    "/waves/gps_velocity": ("hs_m", "current_speed_m_s", "current_dir_to_deg"),
    # the fused sea state beside the two: its sigmas and the motion-RAO's weight in its Hs
    # (a dotted name is a field inside a field)
    "/waves/sea_state": ("hs_m", "sigma_hs_m", "tp_s", "dir_from_deg", "sigma_dir_deg",
                         "weights.hs.motion_rao"),
    "/nav/gps_compass_delay": ("delay_s", "sigma_s"),
    "/nav/body_velocity": ("u_m_s", "v_m_s", "sigma_u_m_s", "sigma_v_m_s"),
}


@dataclass
class DerivedSummary:
    """Per field of a derived topic: count, last, median, min, max; for waves: steady count.

    A dotted field name (``weights.hs.motion_rao``) is looked up inside nested objects; the
    last message holds it under that name too."""

    count: int = 0
    steady: int = 0
    last_message: dict[str, object] = field(default_factory=dict)
    values: dict[str, list[float]] = field(default_factory=dict)

    def add(self, fields: Sequence[str], m: Mapping[str, object]) -> None:
        self.count += 1
        if m.get("steady") is True:
            self.steady += 1
        self.last_message = dict(m)
        for k in fields:
            v = _dotted(m, k) if "." in k else m.get(k)
            if "." in k:
                self.last_message[k] = v
            if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
                self.values.setdefault(k, []).append(float(v))


def _dotted(m: Mapping[str, object], name: str) -> object:
    v: object = m
    for part in name.split("."):
        if not isinstance(v, Mapping):
            return None
        v = v.get(part)
    return v


class _TopicAcc:
    """Running statistics of one topic, bounded in memory (a histogram, plus intervals > 1 s)."""

    __slots__ = ("count", "first", "hist", "last", "long", "max_dt", "schema", "zeros")

    def __init__(self, schema: str, t: int) -> None:
        self.schema = schema
        self.count = 1
        self.first = t
        self.last = t
        self.max_dt = -1
        self.zeros = 0
        #: log bin -> [count, sum of intervals]
        self.hist: dict[int, list[int]] = {}
        # Only an interval above GAP_MIN_S can be a gap, whatever the median: keep just those.
        self.long: list[tuple[int, int]] = []

    def add(self, t: int) -> None:
        dt = t - self.last
        self.count += 1
        if dt <= 0:
            # Equal stamps, or a message beyond the reader's reorder window: zero interval.
            self.zeros += 1
            if t < self.first:
                self.first = t
            return
        self.last = t
        if dt > self.max_dt:
            self.max_dt = dt
        k = int(math.log(dt) / _LOG_BIN)
        b = self.hist.get(k)
        if b is None:
            self.hist[k] = [1, dt]
        else:
            b[0] += 1
            b[1] += dt
        if dt > _GAP_MIN_NS:
            self.long.append((dt, t))

    def median_ns(self) -> float | None:
        n = self.zeros + sum(b[0] for b in self.hist.values())
        if n == 0:
            return None
        half = (n + 1) / 2
        seen = self.zeros
        if seen >= half:
            return 0.0
        for k in sorted(self.hist):
            count, total = self.hist[k]
            seen += count
            if seen >= half:
                # The mean of the median's bin: exact for a regular topic, within 1 % otherwise.
                return total / count
        return None  # pragma: no cover - unreachable

    def report(self, topic: str) -> TopicReport:
        median = self.median_ns()
        span = self.last - self.first
        rate = ((self.count - 1) / (span / 1e9)
                if self.count >= RATE_MIN_MESSAGES and span >= RATE_MIN_SPAN_S * 1e9 else None)
        threshold = None if median is None else max(_GAP_MIN_NS, GAP_FACTOR * median)
        gaps = [g for g in self.long if threshold is not None and g[0] > threshold]
        largest = max(gaps) if gaps else None
        return TopicReport(
            topic=topic,
            schema=self.schema,
            count=self.count,
            first_ns=self.first,
            last_ns=self.last,
            rate_hz=rate,
            median_interval_s=None if median is None else median / 1e9,
            gaps=len(gaps),
            gap_threshold_s=None if threshold is None else threshold / 1e9,
            largest_gap_s=None if largest is None else largest[0] / 1e9,
            largest_gap_at_ns=None if largest is None else largest[1],
            max_interval_s=None if self.max_dt < 0 else self.max_dt / 1e9,
        )


def _status_order(msg: Mapping[str, object], log_time_ns: int,
                  boots: dict[str, int]) -> tuple[int, int]:
    """Write order of a status message: (boot, monotonic stamp) when it carries them, so that
    after the wall clock stepped back the last status *written* still wins; boots are ordered
    by the log time at which each was first seen. Older recordings: the log time."""
    clock = msg.get("clock")
    if isinstance(clock, Mapping):
        mono, boot = clock.get("mono_ns"), clock.get("boot_id")
        if isinstance(mono, int) and isinstance(boot, str) and boot:
            rank = boots.setdefault(boot, log_time_ns)
            return (rank, mono)
    return (log_time_ns, 0)


def inspect_files(paths: PathLike | Iterable[PathLike]) -> InspectReport:
    """Read recordings once and summarise them; truncated files are salvaged, not refused.

    Parameters
    ----------
    paths : path or iterable of paths
        MCAP files (e.g. the rotated files of one run).

    Returns
    -------
    InspectReport

    Raises
    ------
    RecordingError
        A file cannot be opened or is not MCAP at all.
    """
    stream = iter_messages(paths)
    topics: dict[str, _TopicAcc] = {}
    status: Mapping[str, object] | None = None
    status_t: int | None = None
    status_key: tuple[int, int] | None = None
    boots: dict[str, int] = {}
    events: dict[str, int] = {}
    derived: dict[str, DerivedSummary] = {}
    first: int | None = None
    last: int | None = None
    n = 0
    with stream:
        for m in stream:
            t = m.log_time_ns
            n += 1
            if first is None or t < first:
                first = t
            if last is None or t > last:
                last = t
            acc = topics.get(m.topic)
            if acc is None:
                topics[m.topic] = _TopicAcc(m.schema, t)
            else:
                acc.add(t)
            if m.topic == STATUS_TOPIC:
                key = _status_order(m.message, t, boots)
                if status_key is None or key >= status_key:
                    status, status_t, status_key = m.message, t, key
            elif m.topic == EVENTS_TOPIC:
                kind = str(m.message.get("kind", "?"))
                events[kind] = events.get(kind, 0) + 1
            elif m.topic in DERIVED_FIELDS:
                derived.setdefault(m.topic, DerivedSummary()).add(DERIVED_FIELDS[m.topic],
                                                                  m.message)
    files = [
        FileReport(
            path=s.path,
            size=s.size,
            messages=s.messages,
            first_ns=s.first_log_time_ns,
            last_ns=s.last_log_time_ns,
            complete=s.complete,
            valid_bytes=s.valid_bytes,
            error=s.error,
            metadata=tuple(read_file_metadata(s.path)),
            skipped_chunks=tuple(s.skipped_chunks),
            skipped_chunk_count=s.skipped_chunk_count,
            lost_messages=s.lost_messages,
            undecodable=s.undecodable,
            problems=tuple(s.problems()),
        )
        for s in stream.files
    ]
    sensors: dict[str, dict[str, object]] = {}
    raw = status.get("sensors") if status is not None else None
    if isinstance(raw, Mapping):
        for name, counters in raw.items():
            if isinstance(counters, Mapping):
                sensors[str(name)] = dict(counters)
    return InspectReport(
        files=files,
        topics=[topics[k].report(k) for k in sorted(topics)],
        first_ns=first,
        last_ns=last,
        messages=n,
        status_time_ns=status_t,
        sensors=sensors,
        events=dict(sorted(events.items())),
        derived=dict(sorted(derived.items())),
    )

