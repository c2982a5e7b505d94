"""``gateway replay``: recorded raw bytes back through the same drivers, and a deterministic writer.

Replay swaps the transports for a recording reader and the live clock for the recorded receive
times; everything to the right of the transport is the same code as live, built by the same
:func:`gateway.chain.build_chain` (a :class:`~gateway.pipeline.SensorPipeline` per sensor, then the
processors that consume samples). The receive times become the monotonic stamps one to one (a
:class:`~gateway.clock.FixedOffsetClock` with offset 0), so every derived time equals what the live
run computed.

Determinism: the output is written by :class:`~gateway.recording.recordfile.RecordFile`, which
never looks at a wall clock (chunks close by size only), so the same recording, config and
version give a byte-identical file. Memory is bounded: messages stream through, nothing is
collected.

What reaches the output: the decoded per-sensor topics and events replay makes from the raw
topics, the processors' records, and every input topic the gateway neither consumes nor derives
(:func:`passes_through`: the simulator's ``/truth/...`` in a simulated recording), their messages
copied as they are with the schema stored in the input (not their channel metadata). The live
run's own derived topics are left out: replay makes them again.

Gaps (a raw topic silent for longer than ``gap_s``) are reported and written to
``/gateway/events``; they are never bridged: the driver's partial state is reset across them.

Hostile input: a raw message that cannot be a frame (``data`` not base64, a CAN ``id`` that is
not a 29-bit integer, a log time so early that removing the sensor's latency would make it
negative, or at or past 2^63 ns, which the reader leaves out already) is skipped, counted in
:attr:`ReplayStats.skipped` and written to ``/gateway/events`` as a ``skipped`` event; the rest
of the recording goes on. What the reader left out of a file (corrupt chunks, undecodable
messages: :class:`~gateway.recording.FileStatus`) is in :attr:`ReplayStats.damaged` and a
``damaged`` event once the file is read.

Pacing (``speed``): the wait before a raw message is its interval since the previous one divided
by ``speed``, an interval longer than ``gap_s`` counting as ``gap_s``: a silence or a jump in the
recorded times (a gap, reported as such) costs at most ``gap_s / speed`` of waiting, never the
jump itself.
"""

from __future__ import annotations

import gc
import sys
import time
from collections.abc import Callable, Container, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gateway import __version__
from gateway.bus import Bus
from gateway.chain import build_chain
from gateway.clock import FixedOffsetClock, iso_utc
from gateway.config import GatewayConfig, parse_config
from gateway.errors import ConfigError, RecordingError
from gateway.outpath import check_output
from gateway.pipeline import SensorPipeline
from gateway.processor import Processor
from gateway.recording import (
    DecodedMessage,
    FileStatus,
    RecordFile,
    iter_messages,
    read_file_metadata,
)
from gateway.samples import Record, Sample


@dataclass
class ReplayStats:
    messages_in: int = 0
    frames: dict[str, int] = field(default_factory=dict)
    records_out: int = 0
    gaps: list[tuple[str, int, float]] = field(default_factory=list)  # (sensor, t_ns, gap_s)
    truncated: list[str] = field(default_factory=list)
    #: raw messages left out, by (sensor, reason)
    skipped: dict[tuple[str, str], int] = field(default_factory=dict)
    #: per damaged input, what the reader left out (skipped parts, undecodable messages)
    damaged: list[str] = field(default_factory=list)
    #: how reading each input went, once replay is done
    files: list[FileStatus] = field(default_factory=list)
    first_ns: int | None = None
    last_ns: int | None = None
    wall_s: float = 0.0

    @property
    def span_s(self) -> float:
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9


@dataclass(frozen=True, slots=True)
class ReplayWindow:
    """A piece of a longer replay (``gateway reprocess --split``): the input read from
    ``feed_from_ns`` to ``feed_until_ns``, the output kept from ``emit_from_ns`` to
    ``emit_until_ns`` (log times, UTC ns; half-open; None: unbounded on that side).

    The stretch before ``emit_from_ns`` is the warm-up: the drivers, the synchronisation and the
    estimators run through it and what they make is dropped. The stretch after ``emit_until_ns``
    is a margin for records stamped before the end but made from later data (a sample
    interpolated between two GPS fixes, an estimate due at the end).
    """

    feed_from_ns: int | None = None
    emit_from_ns: int | None = None
    emit_until_ns: int | None = None
    feed_until_ns: int | None = None

    def __post_init__(self) -> None:
        bounds = [self.feed_from_ns, self.emit_from_ns, self.emit_until_ns, self.feed_until_ns]
        given = [b for b in bounds if b is not None]
        if given != sorted(given) or (self.feed_from_ns is not None and self.emit_from_ns is None) \
                or (self.feed_until_ns is not None and self.emit_until_ns is None):
            raise ValueError(f"window bounds out of order or missing: {bounds}")

    def feeds(self, t_ns: int) -> bool:
        """Whether an input message logged at ``t_ns`` is read."""
        return ((self.feed_from_ns is None or t_ns >= self.feed_from_ns)
                and (self.feed_until_ns is None or t_ns < self.feed_until_ns))

    def emits(self, t_ns: int) -> bool:
        """Whether an output record logged at ``t_ns`` is kept."""
        return ((self.emit_from_ns is None or t_ns >= self.emit_from_ns)
                and (self.emit_until_ns is None or t_ns < self.emit_until_ns))

    def metadata(self) -> dict[str, str]:
        """The bounds as the output's ``gateway.replay`` metadata ('' for None)."""
        names = ("feed_from_ns", "emit_from_ns", "emit_until_ns", "feed_until_ns")
        return {n: "" if (v := getattr(self, n)) is None else str(v) for n in names}


def config_of_recording(paths: Sequence[Path]) -> GatewayConfig:
    """The config stored in the first file that has one (``gateway.config`` metadata)."""
    for p in paths:
        meta = read_file_metadata(p).get("gateway.config")
        if meta and "toml" in meta:
            # Relative paths in a stored config (the RAO file) were relative to the config file:
            # resolve them there when it still exists (replay on the same machine), else against
            # the recording's directory (the recording was copied ashore with its files).
            orig = Path(meta.get("path", ""))
            base = orig.parent if orig.name and orig.parent.is_dir() else p.parent
            # devices=False: replay opens none of the recording ship's ports and outputs
            return parse_config(meta["toml"], f"{p} (stored config)", base=base, devices=False)
    raise RecordingError(f"{paths[0]}: no stored config (gateway.config metadata); pass -c CONFIG")


def recorded_sensors(paths: Sequence[Path]) -> set[str]:
    names: set[str] = set()
    for m in iter_messages(paths):
        if m.topic.startswith("/raw/"):
            names.add(m.topic[5:])
    return names


class Replayer:
    """Feeds recorded raw messages through per-sensor pipelines and the processors.

    Parameters
    ----------
    cfg : GatewayConfig
    sink : callable
        Receives every batch of derived records (decoded topics, events, processor output).
    processors : sequence of Processor
        Fed with every batch of samples; their records go to ``sink`` too.
    declare : callable, optional
        Channel declarations (topic, schema, metadata), as the live recorder gets them.
    gap_s : float
        A raw topic silent for longer than this is a gap (reported, never bridged).
    """

    def __init__(self, cfg: GatewayConfig, sink: Callable[[Sequence[Record]], None], *,
                 processors: Sequence[Processor] = (),
                 declare: Callable[[str, str, dict[str, str]], None] | None = None,
                 gap_s: float = 5.0) -> None:
        self.cfg = cfg
        self.clock = FixedOffsetClock(0)
        # The raw records would be left out of OUT (see to_sink): not made at all.
        chain = build_chain(cfg, self.clock, declare=declare, processors=processors,
                            record_raw=False)
        self.records: Bus[Record] = chain.records
        self.samples: Bus[Sample] = chain.samples
        self.pipelines: dict[str, SensorPipeline] = chain.pipelines
        self.processors = chain.processors
        self.stats = ReplayStats()
        self.gap_ns = int(gap_s * 1e9)
        self._sink = sink

        def to_sink(batch: Sequence[Record]) -> bool:
            # The raw topics are the input: OUT holds what replay derived from them.
            out = [r for r in batch if not r.topic.startswith("/raw/")]
            if out:
                self.stats.records_out += len(out)
                sink(out)
            return True

        def to_processors(batch: Sequence[Sample]) -> bool:
            for p in self.processors:
                recs = p.process(batch)
                if recs:
                    self.stats.records_out += len(recs)
                    sink(recs)
            return True

        self.records.subscribe("out", to_sink)
        self.samples.subscribe("processors", to_processors)
        self._last: dict[str, int] = {}
        self._routes: dict[str, SensorPipeline | bool] = {}  # topic -> what feed does with it
        self._damaged: list[tuple[FileStatus, list[str]]] = []

    def finish(self) -> None:
        """End of input: the processors emit what they still hold (``finish()``); then an event
        per damaged file, at the last raw time replayed (the reader reports a file once it has
        read it, before its last messages are out of the reordering)."""
        for p in self.processors:
            recs = p.finish()
            if recs:
                self.stats.records_out += len(recs)
                self._sink(recs)
        for fs, lost in self._damaged:
            t = self.stats.last_ns
            if t is None:
                t = min(fs.last_log_time_ns or 0, _TIME_LIMIT_NS - 1)
            self._sink([Record("/gateway/events", "gateway.Event", t, t, {
                "kind": "damaged", "detail": f"{fs.path.name}: {'; '.join(lost)}",
                "skipped_parts": fs.skipped_chunk_count, "lost_messages": fs.lost_messages,
                "skipped_messages": fs.skipped})])
        self._damaged.clear()

    def feed(self, m: DecodedMessage) -> None:
        """One recorded message; ``/raw/<sensor>`` of configured sensors go through the drivers,
        a topic the gateway neither consumes nor derives (:func:`passes_through`) is copied, the
        rest (the live run's derived topics) is left out."""
        route = self._routes.get(m.topic)
        if route is None:
            route = self._routes[m.topic] = self._route(m.topic)
        if isinstance(route, bool):
            if route:
                self._sink([Record(m.topic, m.schema, m.log_time_ns, m.publish_time_ns,
                                   m.message)])
            return
        p = route
        name = p.name
        st = self.stats
        t = m.log_time_ns
        # Everything downstream holds times in int64 ns and subtracts the latency from them.
        if t >= _TIME_LIMIT_NS or t < p.latency_ns:
            self._skip(name, t, "log time out of range" if t >= _TIME_LIMIT_NS
                       else "log time earlier than the sensor's latency")
            return
        try:
            data = m.raw_bytes()
        except RecordingError:
            self._skip(name, t, "'data' is not base64")
            return
        can_id: int | None = None
        if "id" in m.message:
            can_id = _can_id(m.message["id"])
            if can_id is None:
                self._skip(name, t, "'id' is not a 29-bit CAN identifier")
                return
        st.messages_in += 1
        if st.first_ns is None:
            st.first_ns = t
        st.last_ns = t
        last = self._last.get(name)
        if last is not None and t - last > self.gap_ns:
            gap = (t - last) / 1e9
            st.gaps.append((name, t, gap))
            p.driver.reset()
            self._sink([Record("/gateway/events", "gateway.Event", t, t, {
                "kind": "gap", "sensor": name, "detail": "no data in the recording",
                "gap_s": round(gap, 3)})])
        self._last[name] = t
        st.frames[name] = st.frames.get(name, 0) + 1
        if can_id is not None:
            p.on_can(can_id, data, t)
            return
        p.on_data(data, t)

    def _route(self, topic: str) -> SensorPipeline | bool:
        """What :meth:`feed` does with a topic's messages, decided once per topic: the
        pipeline of a configured sensor's raw topic, True to copy it (:func:`passes_through`),
        False to leave it out."""
        if not topic.startswith("/raw/"):
            return passes_through(topic, self.pipelines)
        return self.pipelines.get(topic[5:]) or False

    def damaged_file(self, fs: FileStatus) -> None:
        """A file read as far as it goes with parts left out (the reader's report, once it is
        read): in the summary, and a ``damaged`` event written by :meth:`finish`."""
        st = self.stats
        if fs.truncated:
            st.truncated.append(f"{fs.path.name}: {fs.error or 'no footer'} "
                                f"(read {fs.valid_bytes} of {fs.size} bytes)")
        lost = _damage(fs)
        if lost:
            st.damaged.append(f"{fs.path.name}: {'; '.join(lost)}")
            self._damaged.append((fs, lost))

    def _skip(self, name: str, t: int, reason: str) -> None:
        """A raw message that cannot be a frame: counted, and an event at its time (the last
        representable one when its own is past it; the recording is in time order, so that is
        where it sorts)."""
        key = (name, reason)
        self.stats.skipped[key] = self.stats.skipped.get(key, 0) + 1
        t_event = min(t, _TIME_LIMIT_NS - 1)
        self._sink([Record("/gateway/events", "gateway.Event", t_event, t_event, {
            "kind": "skipped", "sensor": name, "detail": f"raw message skipped: {reason}"})])


def _damage(fs: FileStatus, limit: int = 3) -> list[str]:
    """What the reader left out of a file besides a truncated end (reported on its own), one
    item each: the skipped parts (the first ``limit``), the undecodable messages, the messages
    of channels that are not JSON."""
    out = [f"skipped {c}" for c in fs.skipped_chunks[:limit]]
    if fs.skipped_chunk_count > limit:
        out.append(f"{fs.skipped_chunk_count - limit} more parts skipped "
                   f"({fs.lost_messages} messages known lost in all)")
    if fs.undecodable:
        out.append(f"{fs.undecodable} undecodable message{'s' if fs.undecodable != 1 else ''}")
    other = fs.skipped - fs.undecodable
    if other > 0:
        out.append(f"{other} message{'s' if other != 1 else ''} of channels that are not JSON")
    return out


#: The gateway's own topic namespaces (docs/interfaces.md, "Topics"): the raw input, its health and
#: events, the synchronisation's and the estimators' topics. Replay consumes or derives these.
GATEWAY_NAMESPACES = frozenset({"raw", "gateway", "nav", "waves"})


def passes_through(topic: str, sensors: Container[str]) -> bool:
    """Whether replay copies an input topic to its output as it is.

    Replay consumes ``/raw/<sensor>`` and makes again the decoded per-sensor topics
    (``/<sensor>/...``), the gateway's status and events and the processors' topics; any other
    topic (the simulator's ``/truth/...``, a topic written by another tool) is not the gateway's
    to recompute and is copied, so that a replayed file can be compared with it.

    Parameters
    ----------
    topic : str
        An input topic.
    sensors : container of str
        The configured sensor names.

    Returns
    -------
    bool
    """
    head = topic[1:].split("/", 1)[0] if topic.startswith("/") else ""
    return head != "" and head not in GATEWAY_NAMESPACES and head not in sensors


def _replay_topics(cfg: GatewayConfig) -> Callable[[str], bool]:
    """Whether replay reads a topic: ``/raw/<sensor>`` of the configured sensors, and those that
    :func:`passes_through` (a predicate: the copied topics are not known before reading)."""
    raw = frozenset(f"/raw/{s.name}" for s in cfg.sensors)
    sensors = frozenset(s.name for s in cfg.sensors)
    return lambda topic: topic in raw or passes_through(topic, sensors)


#: Times at or past this (2^63 ns, the year 2262) do not fit the int64 ns used everywhere.
_TIME_LIMIT_NS = 1 << 63
_CAN_ID_LIMIT = 1 << 29
#: Records handed to the output's writer at a time (see replay's sink)
_WRITE_BATCH = 64


def _can_id(v: object) -> int | None:
    """The 29-bit identifier of a recorded CAN frame, or None when ``v`` is not one (a string,
    a list, null, a non-integral or out-of-range number; JSON may give an integral float)."""
    if isinstance(v, bool):
        return None
    if isinstance(v, float):
        if not v.is_integer():  # NaN and the infinities included
            return None
        v = int(v)
    if isinstance(v, int) and 0 <= v < _CAN_ID_LIMIT:
        return v
    return None


#: Seconds of wall time between two progress reports (the terminal line, ``on_progress``).
PROGRESS_S = 0.2


def _progress(stats: ReplayStats, t0: float, final: bool = False) -> None:
    wall = time.perf_counter() - t0
    speed = stats.span_s / wall if wall > 0 else 0.0
    now = iso_utc(stats.last_ns) if stats.last_ns is not None else "-"
    sys.stderr.write(f"\r{now}  {stats.messages_in:>10} frames  {stats.span_s:9.1f} s of "
                     f"recording  {speed:8.0f}x real time" + ("\n" if final else ""))
    sys.stderr.flush()


def replay(paths: Sequence[Path], out: Path | None, cfg: GatewayConfig | None = None, *,
           speed: float | None = None, progress: bool | None = None,
           processors_factory: Callable[[GatewayConfig], Sequence[Processor]] | None = None,
           on_records: Callable[[Sequence[Record]], object] | None = None,
           on_schema: Callable[[str, Mapping[str, Any] | None], object] | None = None,
           window: ReplayWindow | None = None,
           on_progress: Callable[[ReplayStats], object] | None = None) -> ReplayStats:
    """Run a replay; see the module docstring. ``speed`` None is as fast as possible.

    ``window``: only a piece of the input is read and of the output kept (:class:`ReplayWindow`);
    the output's metadata says so. None (the default) is the whole, byte for byte as before.
    ``on_progress`` gets the stats so far about every :data:`PROGRESS_S` of wall time (what the
    terminal line shows; ``gateway reprocess`` sends it from its workers).

    ``on_records`` gets every batch written to OUT; ``on_schema`` the name and stored body of
    each copied message's schema, before the message (a live view, ``--foxglove``, advertises
    a topic copied through with the schema its input stored, as OUT does).

    Raises
    ------
    UsageError
        ``out`` is one of ``paths`` (or the config file), or a directory: checked before
        anything is read or written.
    ConfigError
        ``cfg`` names sensors the recording does not have, or misses some it has.
    RecordingError
        A file is not MCAP, or there is no stored config and none was given.
    """
    from threadpoolctl import threadpool_limits

    # One BLAS thread, as in the daemon (gateway.daemon): the estimators' products are small,
    # and a pool of spinning threads costs more than it brings (a step of the GPS-velocity
    # estimator's L-BFGS fit took 0.6 ms beside one, 4 us without).
    with threadpool_limits(limits=1, user_api="blas"):
        return _replay(paths, out, cfg, speed=speed, progress=progress,
                       processors_factory=processors_factory, on_records=on_records,
                       on_schema=on_schema, window=window, on_progress=on_progress)


def _replay(paths: Sequence[Path], out: Path | None, cfg: GatewayConfig | None, *,
            speed: float | None, progress: bool | None,
            processors_factory: Callable[[GatewayConfig], Sequence[Processor]] | None,
            on_records: Callable[[Sequence[Record]], object] | None,
            on_schema: Callable[[str, Mapping[str, Any] | None], object] | None,
            window: ReplayWindow | None,
            on_progress: Callable[[ReplayStats], object] | None) -> ReplayStats:
    paths = [Path(p) for p in paths]
    if out is not None:
        check_output(out, [*paths, *([cfg.path] if cfg is not None and cfg.path else [])])
    stored = config_of_recording(paths) if cfg is None else None
    if cfg is None:
        assert stored is not None
        cfg = stored
    else:
        have = recorded_sensors(paths)
        want = {s.name for s in cfg.sensors}
        if have and have != want:
            missing = sorted(want - have)
            extra = sorted(have - want)
            parts = []
            if missing:
                parts.append(f"configured but not in the recording: {', '.join(missing)}")
            if extra:
                parts.append(f"recorded but not configured: {', '.join(extra)}")
            raise ConfigError(cfg.path, "sensors", "sensor names do not match the recording ("
                              + "; ".join(parts) + ")")
    # Only what replay uses is decoded: the raw topics of the configured sensors and the topics
    # copied through.
    # Opened (every file probed) before the output is: an input that is not MCAP leaves no
    # output behind. The reader reports damaged files once ``rp`` exists.
    stream = iter_messages(paths, _replay_topics(cfg), on_truncated=lambda fs: rp.damaged_file(fs))
    writer = None
    if out is not None:
        try:
            writer = RecordFile(out, {"gateway.config": {
                "toml": cfg.text, "path": cfg.path, "version": __version__},
                "gateway.replay": {"inputs": ",".join(p.name for p in paths),
                                   "version": __version__,
                                   **(window.metadata() if window is not None else {})}})
        except BaseException:
            stream.close()
            raise
    # OUT's records, handed to the writer in batches of about _WRITE_BATCH: most batches are
    # a frame's one or two records, and the writer's cost per call is larger than per record
    # (a small batch: records held longer reach the garbage collector's older generations).
    # The writer gets the same records in the same order, so the file is the same; what was
    # produced before an error is written (see the finally below), as when written at once.
    pending: list[Record] = []
    kept = 0  # records written when there is a window (records_out counts what was made)

    def write_pending() -> None:
        nonlocal pending
        out, pending = pending, []  # taken first: a record that raises drops those after it
        if out and writer is not None:
            writer.write(out)

    def sink(batch: Sequence[Record]) -> None:
        nonlocal kept
        if window is not None:
            batch = [r for r in batch if window.emits(r.log_time_ns)]
            kept += len(batch)
            if not batch:
                return
        if writer is not None:
            pending.extend(batch)
            if len(pending) >= _WRITE_BATCH:
                write_pending()
        if on_records is not None:
            on_records(batch)

    procs = processors_factory(cfg) if processors_factory else ()
    rp = Replayer(cfg, sink, processors=procs, declare=writer.declare if writer else None)
    show = sys.stderr.isatty() if progress is None else progress
    t0 = time.perf_counter()
    last_shown = 0.0
    prev_t: int | None = None
    paced_ns = 0  # recorded time so far, each interval capped at the gap threshold
    # What exists now (the modules, the estimators' tables: tens of thousands of objects) is
    # left out of the garbage collector's full passes while the records stream through: every
    # few seconds of a replay such a pass walked them all and found nothing to free. Undone at
    # the end (they are collectable again); left alone when the caller froze objects itself.
    freeze = gc.get_freeze_count() == 0
    if freeze:
        gc.freeze()
    try:
        for m in stream:
            if window is not None and not window.feeds(m.log_time_ns):
                if window.feed_until_ns is not None and m.log_time_ns >= window.feed_until_ns:
                    break  # merged in log-time order: nothing later is fed
                continue
            if speed is not None and m.topic.startswith("/raw/"):
                t = m.log_time_ns
                if prev_t is not None and t > prev_t:
                    paced_ns += min(t - prev_t, rp.gap_ns)
                if prev_t is None or t > prev_t:
                    prev_t = t
                due = t0 + paced_ns / 1e9 / speed
                # In steps of at most a second: Ctrl-C stays prompt, and time.sleep never gets
                # a duration it cannot take.
                while (delay := due - time.perf_counter()) > 0:
                    time.sleep(min(delay, 1.0))
            if not m.topic.startswith("/raw/"):
                if writer is not None:
                    writer.adopt_schema(m.schema, m.channel.schema)
                if on_schema is not None:
                    on_schema(m.schema, m.channel.schema)
            rp.feed(m)
            if show or on_progress is not None:
                now = time.perf_counter()
                if now - last_shown > PROGRESS_S:
                    last_shown = now
                    if show:
                        _progress(rp.stats, t0)
                    if on_progress is not None:
                        on_progress(rp.stats)
        rp.finish()
    finally:
        if freeze:
            gc.unfreeze()
        stream.close()
        rp.stats.files = list(stream.files)
        if writer is not None:
            try:
                write_pending()
            finally:
                writer.close()
    rp.stats.wall_s = time.perf_counter() - t0
    if window is not None:
        rp.stats.records_out = kept
    if show:
        _progress(rp.stats, t0, final=True)
    return rp.stats
