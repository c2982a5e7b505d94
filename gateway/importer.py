"""``gateway import``: timestamped logs of other tools -> a replayable MCAP.

Each log is assigned to a configured sensor (``SENSOR=LOG``). Its lines are turned back into what
the sensor's transport would have delivered (bytes for a serial sensor, CAN frames for a CAN
sensor), stamped with the log's own times, and pushed through the same
:class:`~gateway.pipeline.SensorPipeline` as live data, with a clock whose UTC *is* the log's time.
The file therefore holds exactly what the daemon would have recorded: the config as the
``gateway.config`` metadata, ``/raw/<sensor>`` channels with the pipeline's channel metadata,
and the decoded topics, identical to live decoding. ``gateway replay`` reads it like any
recording.

Formats, detected per file from its first lines:

``openrvdas``
    ``2026-12-13T15:48:18.123456Z $GPHDT,123.4,T*hh`` (the date and time may also be separated by
    a space; ``Z``, ``+hh:mm`` or nothing, read as UTC). The record after the time is the sentence
    as the device sent it, less the line end the logger cut: ``\\r\\n`` is put back, so the raw
    bytes are those a serial port would have delivered. For stream (serial) sensors.
``candump``
    ``candump -l`` files: ``(1702480098.123456) can0 09F80103#A0B1C2``. Extended data frames only;
    standard (11-bit), remote, error and CAN FD frames are skipped and counted. For CAN sensors.
``canboat``
    canboat's text: ``2011-11-24-22:42:04.388,2,127251,36,255,8,7d,0b,7d,02,00,ff,ff,ff``
    (priority, PGN, source, destination, length, bytes; times as written, read as UTC). In
    ``PLAIN`` files every line is one CAN frame. In ``FAST`` files (a ``# format=FAST`` header, or
    any line longer than 8 bytes) fast packets are already joined: each such message is split
    back into its frames (sequence ids counting 0..7 per source, PGN and destination, the last
    frame padded with 0xFF, every frame stamped with the line's time), so that replay reassembles
    it through the driver exactly as on a bus. Which PGNs are fast packets is
    :data:`drivers.nmea2000.pgns.FAST_PGNS`; a message of another PGN longer than 8 bytes is split
    the same way and counted as ``assumed_fast``. PGNs beyond 18 bits (canboat's own, e.g. Actisense
    gateway status 262400) are not CAN messages and are skipped. For CAN sensors.

Lines that do not parse, lines longer than :data:`MAX_LINE_BYTES` (read with that limit, so a
file without line ends costs no memory) and lines whose time lies outside 1980..2100 UTC (a clock
that was never set, a corrupt stamp; MCAP times are u64 ns) are counted per log and per reason,
the first few reported with their line numbers, and recorded as a ``gateway.import`` metadata
entry and an ``import_bad_lines`` event; they are never fatal. Several logs are merged in time
order. The output is written as ``OUT.part`` and renamed at the end; any failure or interruption
(an exception, Ctrl-C, SIGTERM) removes the ``.part``.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from types import FrameType
from typing import IO, Any

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from drivers import DRIVERS
from drivers.nmea2000.fastpacket import MAX_FAST_PACKET, split_fast_packet
from drivers.nmea2000.ids import MAX_PGN, make_id
from drivers.nmea2000.pgns import FAST_PGNS
from gateway import __version__
from gateway.bus import Bus
from gateway.clock import FixedOffsetClock, iso_utc
from gateway.config import GatewayConfig, SensorConfig, load_config
from gateway.errors import ConfigError, GatewayError
from gateway.pipeline import SensorPipeline
from gateway.recorder import encode_message
from gateway.samples import Record, Sample
from gateway.schemas import DRAFT, SCHEMAS

__all__ = [
    "FORMATS",
    "FileReport",
    "ImportResult",
    "ImportUsageError",
    "add_import_arguments",
    "detect_format",
    "format_report",
    "import_logs",
    "main_import",
]

#: Format name -> the transport of the sensors it can feed.
FORMATS: Mapping[str, str] = {"openrvdas": "stream", "candump": "can", "canboat": "can"}

#: Bad lines reported by number, per file.
MAX_EXAMPLES = 5
#: Lines looked at to tell a file's format.
_DETECT_LINES = 200
#: Longest line read (a canboat FAST line of the longest ISO transport message is ~5.5 kB).
MAX_LINE_BYTES = 65_536
#: Distinct reasons counted per file (the reasons are a fixed set; this only bounds a surprise).
_MAX_REASONS = 32

_EPOCH_ORDINAL = date(1970, 1, 1).toordinal()
_NS_PER_DAY = 86_400 * 1_000_000_000
#: Times accepted, UTC ns: [1980-01-01, 2100-01-01). Earlier is a clock that was never set (or
#: before GPS time began), later is a corrupt stamp; both fit well inside MCAP's u64 ns.
MIN_UTC_NS = (date(1980, 1, 1).toordinal() - _EPOCH_ORDINAL) * _NS_PER_DAY
MAX_UTC_NS = (date(2100, 1, 1).toordinal() - _EPOCH_ORDINAL) * _NS_PER_DAY
TIME_RANGE = "time outside 1980..2100 UTC"
LONG_LINE = f"line longer than {MAX_LINE_BYTES} bytes"


class ImportUsageError(GatewayError):
    """The assignments cannot be imported (unknown sensor, missing file, format and sensor do not
    fit): exit status 2."""


# ---------------------------------------------------------------------------------------------
# Times
# ---------------------------------------------------------------------------------------------

_ISO = (rb"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9})\d*)?"
        rb"(Z|[+-]\d{2}:?\d{2})?")
_RE_OPENRVDAS = re.compile(rb"^" + _ISO + rb"[ \t]+(\S.*?)\r?$")
_RE_CANBOAT = re.compile(
    rb"^(\d{4})-(\d{2})-(\d{2})[-T ](\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9})\d*)?(Z)?,"
    rb"(\d{1,9}),(\d{1,9}),(\d{1,9}),(\d{1,9}),(\d{1,9}),([0-9A-Fa-f,]*?)\s*$")
_RE_CANDUMP = re.compile(rb"^\((\d+)(?:\.(\d{1,9})\d*)?\)[ \t]+(\S+)[ \t]+([0-9A-Fa-f]+)#(\S*)")


def _plausible(t: int) -> bool:
    return MIN_UTC_NS <= t < MAX_UTC_NS


def _utc_ns(m: re.Match[bytes], tz: bytes | None) -> int:
    """UTC ns of the date/time groups 1..7 of ``m`` and a zone ``Z`` / ``+hh:mm`` / None (UTC)."""
    y, mo, d, hh, mi, ss = (int(m.group(i)) for i in range(1, 7))
    frac = m.group(7)
    ns = int((frac + b"000000000")[:9]) if frac else 0
    if not (1 <= mo <= 12 and 1 <= d <= 31 and hh <= 23 and mi <= 59 and ss <= 60):
        raise ValueError("bad date or time")
    days = date(y, mo, d).toordinal() - _EPOCH_ORDINAL
    t = days * _NS_PER_DAY + ((hh * 60 + mi) * 60 + ss) * 1_000_000_000 + ns
    if tz and tz != b"Z":
        sign = -1 if tz[:1] == b"-" else 1
        digits = tz[1:].replace(b":", b"")
        off_min = int(digits[:2]) * 60 + int(digits[2:4])
        t -= sign * off_min * 60 * 1_000_000_000
    return t


# ---------------------------------------------------------------------------------------------
# Per-file parsing
# ---------------------------------------------------------------------------------------------


@dataclass(slots=True)
class FileReport:
    """How one log went.

    Attributes
    ----------
    sensor, path, format : str, Path, str
        The assignment and the detected format (``canboat`` files add ``/PLAIN`` or ``/FAST``).
    lines : int
        Lines read (blank and ``#`` comment lines included).
    records : int
        Chunks or CAN frames handed to the pipeline.
    bad : int
        Lines that did not parse or carry an implausible time; ``bad_reasons`` counts them by
        reason, ``examples`` holds the first few as (line number, reason, text).
    skipped : dict
        Lines that parsed but carry nothing the sensor can use, by reason.
    first_utc_ns, last_utc_ns : int or None
        The span of the log's times.
    assumed_fast : int
        canboat FAST messages over 8 bytes of a PGN not known to be a fast packet, split anyway.
    """

    sensor: str
    path: Path
    format: str
    lines: int = 0
    records: int = 0
    bad: int = 0
    examples: list[tuple[int, str, str]] = field(default_factory=list)
    bad_reasons: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    first_utc_ns: int | None = None
    last_utc_ns: int | None = None
    assumed_fast: int = 0

    def bad_line(self, lineno: int, reason: str, line: bytes, detail: str = "") -> None:
        """Count a bad line under ``reason`` (a fixed set); ``detail`` goes into its example."""
        self.bad += 1
        if reason not in self.bad_reasons and len(self.bad_reasons) >= _MAX_REASONS:
            reason = "other"
        self.bad_reasons[reason] = self.bad_reasons.get(reason, 0) + 1
        if len(self.examples) < MAX_EXAMPLES:
            self.examples.append((lineno, f"{reason}: {detail}" if detail else reason,
                                  line[:120].decode("ascii", "replace")))

    def skip(self, reason: str) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + 1

    def stamp(self, t: int) -> None:
        if self.first_utc_ns is None or t < self.first_utc_ns:
            self.first_utc_ns = t
        if self.last_utc_ns is None or t > self.last_utc_ns:
            self.last_utc_ns = t


#: One thing to feed: (UTC ns, kind, CAN id or 0, bytes); kind "data" (on_data) or "can" (on_can).
Event = tuple[int, str, int, bytes]


def _lines(path: Path) -> Iterator[tuple[int, bytes, bool]]:
    """(line number, line without its ``\\n``, too long) of a file, each read with a limit: of a
    line longer than :data:`MAX_LINE_BYTES` only the start is kept, the rest read and dropped in
    bounded pieces."""
    with path.open("rb") as fh:
        i = 0
        while True:
            line = fh.readline(MAX_LINE_BYTES + 1)
            if not line:
                return
            i += 1
            if line.endswith(b"\n") or len(line) <= MAX_LINE_BYTES:
                yield i, line.removesuffix(b"\n"), False
                continue
            head = line[:120]
            while line and not line.endswith(b"\n"):
                line = fh.readline(MAX_LINE_BYTES)
            yield i, head, True


def _content(line: bytes) -> bool:
    s = line.strip()
    return bool(s) and not s.startswith(b"#")


def _content_lines(path: Path, rep: FileReport) -> Iterator[tuple[int, bytes]]:
    """The lines a parser looks at: every line counted, blank, comment lines passed over, lines
    too long counted bad."""
    for lineno, line, too_long in _lines(path):
        rep.lines += 1
        if too_long:
            rep.bad_line(lineno, LONG_LINE, line)
        elif _content(line):
            yield lineno, line


def detect_format(path: Path) -> str | None:
    """``"openrvdas"``, ``"candump"`` or ``"canboat"`` from the first lines; None if none fits."""
    votes = dict.fromkeys(FORMATS, 0)
    seen = 0
    for _i, line, too_long in _lines(path):
        if too_long or not _content(line):
            continue
        seen += 1
        if _RE_CANBOAT.match(line):
            votes["canboat"] += 1
        elif _RE_CANDUMP.match(line):
            votes["candump"] += 1
        elif _RE_OPENRVDAS.match(line):
            votes["openrvdas"] += 1
        if seen >= _DETECT_LINES:
            break
    best = max(votes, key=lambda k: votes[k])
    return best if votes[best] else None


def _openrvdas(path: Path, rep: FileReport) -> Iterator[Event]:
    for lineno, line in _content_lines(path, rep):
        m = _RE_OPENRVDAS.match(line)
        if m is None:
            rep.bad_line(lineno, "not 'TIME RECORD'", line)
            continue
        try:
            t = _utc_ns(m, m.group(8))
        except ValueError as e:
            rep.bad_line(lineno, "bad date or time", line, str(e))
            continue
        if not _plausible(t):
            rep.bad_line(lineno, TIME_RANGE, line)
            continue
        rep.stamp(t)
        rep.records += 1
        yield t, "data", 0, m.group(9).rstrip(b" \t") + b"\r\n"


def _candump(path: Path, rep: FileReport) -> Iterator[Event]:
    for lineno, line in _content_lines(path, rep):
        m = _RE_CANDUMP.match(line)
        if m is None:
            rep.bad_line(lineno, "not '(TIME) IFACE ID#DATA'", line)
            continue
        sec, frac = m.group(1), m.group(2)
        # 2100 UTC is 4.1e9 s: more than 11 digits is out of range (and int() of thousands of
        # digits would refuse anyway).
        t = (int(sec) * 1_000_000_000 + (int((frac + b"000000000")[:9]) if frac else 0)
             if len(sec.lstrip(b"0")) <= 11 else MAX_UTC_NS)
        if not _plausible(t):
            rep.bad_line(lineno, TIME_RANGE, line)
            continue
        ident, payload = m.group(4), m.group(5)
        if payload.startswith(b"#"):
            rep.skip("CAN FD frame")
            continue
        if payload.startswith((b"R", b"r")):
            rep.skip("remote frame")
            continue
        if len(ident) != 8:
            if len(ident) == 3:
                rep.skip("11-bit identifier (not NMEA 2000)")
            else:
                rep.bad_line(lineno, "identifier of neither 3 nor 8 hex digits", line)
            continue
        can_id = int(ident, 16)
        if can_id > 0x1FFFFFFF:
            rep.skip("error frame")
            continue
        if len(payload) % 2 or len(payload) > 16:
            rep.bad_line(lineno, "data of an odd number of hex digits or over 8 bytes", line)
            continue
        try:
            data = bytes.fromhex(payload.decode("ascii"))
        except ValueError:
            rep.bad_line(lineno, "data not hex", line)
            continue
        rep.stamp(t)
        rep.records += 1
        yield t, "can", can_id, data


def _canboat_fast(path: Path) -> bool:
    """Whether a canboat file holds joined fast packets (header, or any line over 8 bytes)."""
    for _i, line, too_long in _lines(path):
        if too_long:
            continue
        s = line.strip()
        if s.startswith(b"#"):
            low = s.lower().replace(b" ", b"")
            if b"format=fast" in low:
                return True
            if b"format=plain" in low:
                return False
            continue
        m = _RE_CANBOAT.match(s)
        if m is not None and int(m.group(13)) > 8 and \
                len([h for h in m.group(14).split(b",") if h]) == int(m.group(13)):
            return True
    return False


def _canboat(path: Path, rep: FileReport) -> Iterator[Event]:
    fast = _canboat_fast(path)
    rep.format = "canboat/FAST" if fast else "canboat/PLAIN"
    seq: dict[int, int] = {}
    for lineno, line in _content_lines(path, rep):
        m = _RE_CANBOAT.match(line)
        if m is None:
            rep.bad_line(lineno, "not 'TIME,PRIO,PGN,SRC,DST,LEN,BYTES'", line)
            continue
        try:
            t = _utc_ns(m, m.group(8))
        except ValueError as e:
            rep.bad_line(lineno, "bad date or time", line, str(e))
            continue
        if not _plausible(t):
            rep.bad_line(lineno, TIME_RANGE, line)
            continue
        prio, pgn, src, dst, n = (int(m.group(i)) for i in range(9, 14))
        hexes = [h for h in m.group(14).split(b",") if h] if m.group(14) else []
        if len(hexes) != n or any(len(h) > 2 for h in hexes):
            rep.bad_line(lineno, "length field and bytes disagree", line,
                         f"length {n} but {len(hexes)} bytes")
            continue
        if pgn > MAX_PGN:
            rep.skip("PGN beyond 18 bits (not a CAN message)")
            continue
        try:
            can_id = make_id(prio, pgn, src, dst)
        except ValueError as e:
            rep.bad_line(lineno, "priority or address out of range", line, str(e))
            continue
        data = bytes(int(h, 16) for h in hexes)
        if fast and (pgn in FAST_PGNS or n > 8):
            if not 0 < n <= MAX_FAST_PACKET:
                rep.skip("longer than a fast packet (ISO transport protocol)" if n else
                         "empty fast packet")
                continue
            if pgn not in FAST_PGNS:
                rep.assumed_fast += 1
            key = can_id & 0x3FFFFFF
            s = seq.get(key, 0)
            seq[key] = (s + 1) & 7
            rep.stamp(t)
            for frame in split_fast_packet(data, s):
                rep.records += 1
                yield t, "can", can_id, frame
            continue
        if n > 8:
            rep.bad_line(lineno, "over 8 bytes in a PLAIN file", line)
            continue
        rep.stamp(t)
        rep.records += 1
        yield t, "can", can_id, data


_PARSERS: Mapping[str, Callable[[Path, FileReport], Iterator[Event]]] = {
    "openrvdas": _openrvdas,
    "candump": _candump,
    "canboat": _canboat,
}


# ---------------------------------------------------------------------------------------------
# The MCAP side: the recorder's layout, written in one pass on this thread
# ---------------------------------------------------------------------------------------------


class _McapOut:
    def __init__(self, stream: IO[bytes]) -> None:
        self.writer: Any = Writer(stream, compression=CompressionType.ZSTD)
        self.writer.start(library=f"ship-sensor-gateway/{__version__} {LIBRARY_IDENTIFIER}")
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, list[int]] = {}
        self.messages = 0

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self.writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def declare(self, topic: str, schema: str, metadata: Mapping[str, str]) -> None:
        sid = self.schemas.get(schema)
        if sid is None:
            body = SCHEMAS.get(schema) or {"$schema": DRAFT, "title": schema}
            sid = self.writer.register_schema(
                schema, "jsonschema", json.dumps(body, separators=(",", ":")).encode())
            self.schemas[schema] = sid
        cid = self.writer.register_channel(topic, "json", sid,
                                           {str(k): str(v) for k, v in metadata.items()})
        self.channels[topic] = [cid, 0]

    def write(self, batch: Sequence[Record]) -> bool:
        add = self.writer.add_message
        for r in batch:
            ch = self.channels.get(r.topic)
            if ch is None:
                self.declare(r.topic, r.schema, {})
                ch = self.channels[r.topic]
            ch[1] = (ch[1] + 1) & 0xFFFFFFFF
            add(ch[0], r.log_time_ns, encode_message(r.message), r.publish_time_ns, ch[1])
            self.messages += 1
        return True

    def finish(self) -> None:
        self.writer.finish()


# ---------------------------------------------------------------------------------------------
# import_logs
# ---------------------------------------------------------------------------------------------


@dataclass(slots=True)
class ImportResult:
    """What :func:`import_logs` did: per file, per sensor (the drivers' counters), the output."""

    out: Path
    files: list[FileReport]
    sensors: dict[str, dict[str, object]]
    messages: int


def _check(assignments: Sequence[tuple[str, Path]], cfg: GatewayConfig
           ) -> list[tuple[SensorConfig, Path, str]]:
    names = {s.name: s for s in cfg.sensors}
    out = []
    for sensor, path in assignments:
        s = names.get(sensor)
        if s is None:
            raise ImportUsageError(f"{sensor}={path}: no sensor '{sensor}' in {cfg.path} "
                                   f"(sensors: {', '.join(names)})")
        p = Path(path)
        if not p.is_file():
            raise ImportUsageError(f"{sensor}={path}: no such file")
        try:
            fmt = detect_format(p)
        except OSError as e:
            raise ImportUsageError(f"{sensor}={path}: cannot read: {e}") from None
        if fmt is None:
            raise ImportUsageError(
                f"{sensor}={path}: not a log format this importer knows (OpenRVDAS "
                "'TIME SENTENCE' lines, candump -l, canboat PLAIN/FAST)")
        if FORMATS[fmt] != s.transport:
            kind = {"stream": "a serial (byte stream)", "can": "a CAN",
                    "mavlink": "a MAVLink"}.get(s.transport, s.transport)
            raise ImportUsageError(
                f"{sensor}={path}: a {fmt} log cannot feed sensor '{sensor}', which is "
                f"{kind} sensor (driver {s.driver})")
        out.append((s, p, fmt))
    return out


def import_logs(assignments: list[tuple[str, Path]], out: Path, cfg: GatewayConfig
                ) -> ImportResult:
    """Import logs into one replayable MCAP file.

    Parameters
    ----------
    assignments : list of (sensor name, log path)
        Each log feeds that configured sensor; a sensor may take several logs.
    out : Path
        The MCAP file to write (replaced if it exists; written as ``OUT.part`` and renamed at
        the end, so a failed import leaves no half file under the name).
    cfg : GatewayConfig
        The config: sensors, drivers and options, and the ``gateway.config`` metadata.

    Returns
    -------
    ImportResult

    Raises
    ------
    ImportUsageError
        Before anything is written, when an assignment does not fit.
    OSError
        When the output cannot be written.
    """
    checked = _check(assignments, cfg)
    reports = [FileReport(s.name, p, fmt) for s, p, fmt in checked]

    def events(i: int) -> Iterator[tuple[int, int, int, str, int, bytes]]:
        _s, p, fmt = checked[i]
        for n, (t, kind, can_id, data) in enumerate(_PARSERS[fmt](p, reports[i])):
            yield t, i, n, kind, can_id, data

    merged = heapq.merge(*(events(i) for i in range(len(checked))))
    first = next(merged, None)
    start = first[0] if first is not None else 0

    out = Path(out)
    part = out.with_name(out.name + ".part")
    clock = FixedOffsetClock(0, mono=lambda: 0)  # UTC = the log's time (mono := UTC)
    records: Bus[Record] = Bus()
    samples: Bus[Sample] = Bus()
    try:
        with part.open("wb") as fh:
            w = _McapOut(fh)
            w.metadata("gateway.recording", {"segment": "0", "previous": "",
                                             "start_utc": iso_utc(start),
                                             "start_utc_ns": str(start)})
            w.metadata("gateway.config", {"toml": cfg.text, "path": cfg.path,
                                          "version": __version__})
            records.subscribe("mcap", w.write)
            pipelines: dict[str, SensorPipeline] = {}
            for s, _p, _fmt in checked:
                if s.name not in pipelines:
                    pipelines[s.name] = SensorPipeline(s, DRIVERS[s.driver](s.options), clock,
                                                       records, samples, declare=w.declare)
            by_index = [pipelines[s.name] for s, _p, _fmt in checked]
            last = start
            if first is not None:
                item: tuple[int, int, int, str, int, bytes] | None = first
                while item is not None:
                    t, i, _n, kind, can_id, data = item
                    pipe = by_index[i]
                    if kind == "can":
                        pipe.on_can(can_id, data, t)
                    else:
                        pipe.on_data(data, t)
                    if t > last:
                        last = t
                    item = next(merged, None)
            status = {name: p.status(last) for name, p in pipelines.items()}
            records.publish([Record("/gateway/status", "gateway.Status", last, last,
                                    {"sensors": status})])
            bad_events = [Record("/gateway/events", "gateway.Event", last, last, {
                "kind": "import_bad_lines", "sensor": r.sensor, "path": str(r.path),
                "bad": r.bad, "detail": _reasons(r.bad_reasons)}) for r in reports if r.bad]
            if bad_events:
                records.publish(bad_events)
            w.metadata("gateway.import", {
                "files": json.dumps([{"sensor": r.sensor, "path": str(r.path), "format": r.format,
                                      "lines": r.lines, "records": r.records, "bad": r.bad,
                                      "bad_reasons": r.bad_reasons, "skipped": r.skipped,
                                      "assumed_fast": r.assumed_fast}
                                     for r in reports]),
                "version": __version__})
            w.finish()
            messages = w.messages
        os.replace(part, out)
    except BaseException:
        # Whatever stopped it (a write error, Ctrl-C, SIGTERM via main_import, a bug): no half
        # file under either name.
        part.unlink(missing_ok=True)
        raise
    return ImportResult(out, reports, status, messages)


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------


def _reasons(counts: Mapping[str, int]) -> str:
    return "; ".join(f"{reason}: {n}" for reason, n in sorted(counts.items()))


def format_report(res: ImportResult) -> str:
    """A few lines per file for the terminal: counts, span, skipped reasons, first bad lines."""
    lines = [f"wrote {res.out} ({res.messages} messages)"]
    for r in res.files:
        span = (f"{iso_utc(r.first_utc_ns)} .. {iso_utc(r.last_utc_ns)}"
                if r.first_utc_ns is not None and r.last_utc_ns is not None else "no data")
        lines.append(f"  {r.sensor} <- {r.path} [{r.format}]: {r.lines} lines, {r.records} "
                     f"records, {r.bad} bad; {span}")
        for reason, n in sorted(r.skipped.items()):
            lines.append(f"      skipped {n}: {reason}")
        if r.assumed_fast:
            lines.append(f"      {r.assumed_fast} messages over 8 bytes of PGNs not known to be "
                         "fast packets, split as fast packets")
        for reason, n in sorted(r.bad_reasons.items()):
            lines.append(f"      bad {n}: {reason}")
        for lineno, reason, text in r.examples:
            lines.append(f"      line {lineno}: {reason}: {text}")
        if r.bad > len(r.examples):
            lines.append(f"      ... and {r.bad - len(r.examples)} more bad lines")
    for name, st in res.sensors.items():
        keys = ("frames", "decoded", "checksum_errors", "malformed", "unknown", "out_of_range",
                "resyncs")
        lines.append(f"  sensor {name}: " + ", ".join(f"{k} {st.get(k, 0)}" for k in keys))
    return "\n".join(lines)


def add_import_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``gateway import`` (``SENSOR=LOG... -o OUT.mcap -c CONFIG``)."""
    p.add_argument("assignments", nargs="+", metavar="SENSOR=LOG",
                   help="a log and the configured sensor it feeds")
    p.add_argument("-o", "--output", required=True, metavar="OUT.mcap",
                   help="the MCAP file to write")
    p.add_argument("-c", "--config", required=True, help="the gateway config")


def _parse_assignments(items: Sequence[str]) -> list[tuple[str, Path]]:
    out = []
    for a in items:
        sensor, eq, path = a.partition("=")
        if not eq or not sensor or not path:
            raise ImportUsageError(f"{a!r}: want SENSOR=LOG")
        out.append((sensor, Path(path)))
    return out


def main_import(args: argparse.Namespace | Sequence[str]) -> int:
    """``gateway import``: returns the exit status (0 done, 2 bad usage or config, 1 failure).

    ``args`` is the namespace of a parser set up with :func:`add_import_arguments`, or the
    command-line words after ``import``.
    """
    if not isinstance(args, argparse.Namespace):
        parser = argparse.ArgumentParser(prog="gateway import")
        add_import_arguments(parser)
        args = parser.parse_args(list(args))
    # SIGTERM ends the import like Ctrl-C, through import_logs' cleanup of OUT.part, with the
    # status a process killed by it would have (128 + 15).
    on_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if on_main else None
    try:
        cfg = load_config(args.config)
        res = import_logs(_parse_assignments(args.assignments), Path(args.output), cfg)
    except ConfigError as e:
        print(f"gateway: config error: {e}", file=sys.stderr)
        return 2
    except ImportUsageError as e:
        print(f"gateway import: {e}", file=sys.stderr)
        return 2
    except (OSError, GatewayError) as e:
        print(f"gateway import: {e}", file=sys.stderr)
        return 1
    finally:
        if on_main:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
    print(format_report(res))
    for r in res.files:
        if r.bad:
            print(f"gateway import: {r.path}: {r.bad} bad lines skipped "
                  f"({_reasons(r.bad_reasons)})", file=sys.stderr)
    return 0


def _terminate(signum: int, _frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)
