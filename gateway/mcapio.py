"""Reading recordings: decoded messages of one or more MCAP files, salvaging damaged ones.

Shared by ``gateway inspect``, ``gateway replay``, ``gateway report`` and :mod:`gateway.api`.
Everything here streams: a file is read record by record (one chunk, about 1 MiB, in memory at a
time) and several files are merged lazily, so memory stays bounded whatever the length of the
recording.

Salvage
    A recorder that was SIGKILLed or lost power leaves a file without summary, possibly ending in
    a partial chunk; bit rot or a bad copy leaves corrupt chunks anywhere in it. A file is read
    front to back and what is inside it never raises: a chunk that does not decode (CRC,
    decompression, unknown compression, a size past :data:`MAX_CHUNK_BYTES`) is skipped and
    reading goes on at the next record; where the record framing itself is broken, reading
    resynchronises at the next plausible record (the next chunk of the summary's chunk index when
    the footer and summary are intact, else the first record head found scanning forward); a
    message that does not decode (not JSON, nested deeper than :data:`MAX_JSON_DEPTH`, an integer
    past the float range, a time past int64) is counted and left out. :class:`FileStatus` says
    what was skipped (byte ranges, with their message counts from the message indexes when those
    survived), how far the file went and why it stopped. Only a path that is not a regular file
    or not MCAP at all raises :class:`~gateway.errors.RecordingError`.

    The records are framed here rather than with ``mcap.stream_reader.StreamReader`` because that
    reader does not notice a short read inside a record (a message cut by the end of the file
    comes back with truncated data) and stops at the first bad record. mcap's record classes
    still parse schemas, channels, headers and metadata.

Writing
    :class:`McapWriter` writes the same bytes as ``mcap.writer.Writer`` (zstd chunks with CRCs,
    message indexes, the summary with schemas, channels, statistics, chunk and metadata indexes
    and summary offsets), built with :mod:`struct` in a chunk ``bytearray``, without mcap's
    per-message record objects and field-by-field stream writes. :meth:`McapWriter.add_records`
    encodes and adds a batch of :class:`~gateway.samples.Record` in one loop: the recorder's
    writer thread and replay's deterministic writer both use it. :func:`encode_message` is the
    one JSON encoding of a message (orjson, ``bytes`` as base64, NaN and infinities as null).
"""

from __future__ import annotations

import base64
import binascii
import heapq
import importlib
import io
import json
import math
import os
import re
import stat
import struct
import zlib
from array import array
from bisect import bisect_left
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence, Set
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Final, NamedTuple

import orjson
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Message, Metadata, Schema

from gateway.errors import RecordingError

if TYPE_CHECKING:
    from gateway.samples import Record

__all__ = [
    "MAGIC",
    "MAX_CHUNK_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_RECORD_BYTES",
    "REORDER_MAX_MESSAGES",
    "ChannelInfo",
    "DecodedMessage",
    "FileStatus",
    "McapWriter",
    "MessageStream",
    "SealedChunk",
    "SkippedChunk",
    "encode_message",
    "iter_messages",
    "read_file_metadata",
]

#: The 8 bytes an MCAP file starts (and, when complete, ends) with.
MAGIC: Final = b"\x89MCAP0\r\n"

#: A chunk claiming more bytes than this, compressed or not, is skipped rather than read into
#: memory: the recorder writes chunks of about 1 MiB.
MAX_CHUNK_BYTES: Final = 64 << 20
#: Any other record (header, schema, channel, metadata, an unchunked message, a message index)
#: longer than this is skipped; it also bounds the summary read for its chunk index.
MAX_RECORD_BYTES: Final = 64 << 20
#: A message whose JSON nests deeper than this (the object itself is level 1) is undecodable.
MAX_JSON_DEPTH: Final = 64
#: Messages a file's reorder heap holds at most, whatever the reorder window.
REORDER_MAX_MESSAGES: Final = 100_000

_HEAD = struct.Struct("<BQ")
_U64 = struct.Struct("<Q")
_LEN32 = struct.Struct("<I")
_CHUNK_HEAD = struct.Struct("<QQQII")
_FOOTER = struct.Struct("<BQQQI")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_INDEX_HEAD = struct.Struct("<HI")
_OP_MESSAGE: Final = int(Opcode.MESSAGE)
_OP_SCHEMA: Final = int(Opcode.SCHEMA)
_OP_CHANNEL: Final = int(Opcode.CHANNEL)
_OP_CHUNK_R: Final = int(Opcode.CHUNK)
_OP_MESSAGE_INDEX_R: Final = int(Opcode.MESSAGE_INDEX)
_OP_FOOTER_R: Final = int(Opcode.FOOTER)
_OP_DATA_END_R: Final = int(Opcode.DATA_END)
_I64_MAX: Final = (1 << 63) - 1
#: A ``gateway.Raw`` message as the recorder encodes it: its JSON needs no parser.
_RAW_JSON = re.compile(rb'\{"data":"([A-Za-z0-9+/=]*)"\}')
# Errors parsing or decompressing a record that passed the framing check: it is corrupt.
_CORRUPT = (
    McapError,
    struct.error,
    ValueError,  # mcap's CRCValidationError and UnicodeDecodeError among them
    EOFError,
    IndexError,
    KeyError,
    zstandard.ZstdError,
)
_VALID_OPCODES = frozenset(int(o) for o in Opcode)
#: Details of the first skipped parts kept per file (the counts go on past it).
_SKIPS_KEPT: Final = 1000
_SCAN_BLOCK: Final = 1 << 20
# Where a lost framing may resume: the head of a record the data section or the end of a file
# holds (footer, chunk, message index, metadata, data end) with a length below 2**40 (its top
# three bytes zero). A lookahead, so that overlapping candidates are all tried.
_CANDIDATE = re.compile(rb"(?=[\x02\x06\x07\x0c\x0f].{5}\x00\x00\x00)", re.DOTALL)
_COMPRESSIONS = frozenset({b"", b"zstd", b"lz4"})
#: Longest compression name a chunk head may hold.
_MAX_COMPRESSION_NAME = 255

PathLike = str | os.PathLike[str]


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """A channel of one file, with its schema.

    Attributes
    ----------
    topic, message_encoding : str
        As recorded (``json`` for the gateway).
    schema_name, schema_encoding : str
        e.g. ``gateway.Raw`` and ``jsonschema``; empty when the channel has no schema.
    schema : Mapping or None
        The parsed JSON Schema as stored in the file (None when not ``jsonschema``).
    metadata : Mapping
        The channel metadata (driver, sensor config, device conventions).
    """

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: Mapping[str, Any] | None
    metadata: Mapping[str, str]


@dataclass(frozen=True, slots=True)
class DecodedMessage:
    """One message with its channel's context, the JSON already decoded.

    Attributes
    ----------
    topic : str
    schema : str
        The schema name, e.g. ``gateway.Heading``.
    log_time_ns, publish_time_ns : int
        UTC ns (see ``docs/interfaces.md``); both below 2**63.
    metadata : Mapping
        The channel metadata.
    message : dict
        The decoded JSON (``bytes`` fields are still base64 strings). Nested at most
        :data:`MAX_JSON_DEPTH` deep; every number converts to float (an integer past 64 bits is
        a float already, as orjson reads it).
    sequence : int
        The writer's per-channel counter (0 when the writer sets none).
    path : Path
        The file it came from.
    channel : ChannelInfo
        The channel, with the JSON Schema stored in the file.
    """

    topic: str
    schema: str
    log_time_ns: int
    publish_time_ns: int
    metadata: Mapping[str, str]
    message: dict[str, Any]
    sequence: int
    path: Path
    channel: ChannelInfo

    def raw_bytes(self) -> bytes:
        """The frame's exact bytes of a ``gateway.Raw``/``gateway.RawCan`` message (``data``).

        Raises
        ------
        RecordingError
            The message has no base64 ``data`` field.
        """
        data = self.message.get("data")
        if not isinstance(data, str):
            raise RecordingError(f"{self.topic}: message has no base64 'data' field")
        try:
            return base64.b64decode(data, validate=True)
        except ValueError as e:
            raise RecordingError(f"{self.topic}: 'data' is not base64: {e}") from e


@dataclass(slots=True)
class SkippedChunk:
    """A part of a file left out while reading it: a chunk that did not decode, or the bytes
    passed over to find the record framing again.

    Attributes
    ----------
    start, end : int
        Byte range in the file, end exclusive.
    messages : int or None
        Messages lost with it, from the message indexes (those after the chunk, or the ones the
        summary's chunk index points to); None when neither survived.
    reason : str
        Why, in one line.
    """

    start: int
    end: int
    messages: int | None
    reason: str

    def __str__(self) -> str:
        n = "unknown number of messages" if self.messages is None else f"{self.messages} messages"
        return f"bytes {self.start}..{self.end} ({n}): {self.reason}"


@dataclass(slots=True)
class FileStatus:
    """How reading one file went; filled in while its messages are iterated.

    Attributes
    ----------
    path : Path
    size : int
        File size when it was opened.
    valid_bytes : int
        Where the last sound record read ends (the file size for a file read to its footer).
    complete : bool
        The footer and closing magic were reached (parts may still have been skipped).
    error : str or None
        Why reading stopped before the footer (truncation or corruption), None when complete.
    messages : int
        Messages decoded (after the topic filter).
    skipped : int
        Messages left out: the ``undecodable`` ones and those of channels that are not JSON.
    undecodable : int
        Messages of the topics read that were damaged: an unknown channel; not JSON or not an
        object; nested deeper than :data:`MAX_JSON_DEPTH`; an integer past the float range; a log
        or publish time past 2**63 - 1 ns.
    skipped_chunks : list of SkippedChunk
        Parts of the file left out, in file order (the first 1000).
    skipped_chunk_count : int
        All the parts left out.
    lost_messages : int
        Messages known (from the message indexes) to be in the parts left out.
    resyncs : int
        Times the record framing was lost and found again further on.
    repaired : int
        Chunk records whose broken head (length, opcode) the summary's chunk index mended:
        nothing of them was lost.
    reorder_forced : int
        Messages let out of the reorder heap before their time because it held
        :data:`REORDER_MAX_MESSAGES` (the order among those is best effort).
    out_of_order : int
        Messages given after a later one of the same file (beyond the reorder window, or let out
        early).
    first_log_time_ns, last_log_time_ns : int or None
        The smallest and largest log time of the decoded messages.
    library : str
        The writer named in the MCAP header.
    done : bool
        The whole file has been read (the counts are final).
    """

    path: Path
    size: int = 0
    valid_bytes: int = 0
    complete: bool = False
    error: str | None = None
    messages: int = 0
    skipped: int = 0
    undecodable: int = 0
    skipped_chunks: list[SkippedChunk] = field(default_factory=list)
    skipped_chunk_count: int = 0
    lost_messages: int = 0
    resyncs: int = 0
    repaired: int = 0
    reorder_forced: int = 0
    out_of_order: int = 0
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None
    library: str = ""
    done: bool = False

    @property
    def truncated(self) -> bool:
        """True when the file did not end with a footer: salvaged up to ``valid_bytes``."""
        return not self.complete

    @property
    def damaged(self) -> bool:
        """True when something was lost: truncated, a part skipped or a message undecodable."""
        return not self.complete or self.skipped_chunk_count > 0 or self.undecodable > 0

    def problems(self, limit: int = 10) -> list[str]:
        """What went wrong, one line each (empty for a sound file).

        Parameters
        ----------
        limit : int
            Skipped parts listed one by one; the others are summed up in one line.

        Returns
        -------
        list of str
        """
        out: list[str] = []
        if not self.complete:
            out.append(f"{self.error or 'truncated: no footer'} "
                       f"(read up to byte {self.valid_bytes} of {self.size})")
        shown = self.skipped_chunks[:max(0, limit)]
        out.extend(f"skipped {s}" for s in shown)
        if self.skipped_chunk_count > len(shown):
            out.append(f"... {self.skipped_chunk_count - len(shown)} more parts skipped "
                       f"({self.skipped_chunk_count} in all, {self.lost_messages} messages known "
                       "lost in them)")
        if self.undecodable:
            out.append(f"{self.undecodable} undecodable messages left out")
        if self.repaired:
            out.append(f"{self.repaired} chunk record heads mended from the chunk index "
                       "(nothing lost)")
        if self.out_of_order:
            forced = (f", {self.reorder_forced} let out early by the full reorder heap"
                      if self.reorder_forced else "")
            out.append(f"{self.out_of_order} messages out of log-time order{forced}")
        return out

    def summary(self) -> str:
        """:meth:`problems` on one line (at most three skipped parts listed), or ``sound``."""
        return "; ".join(self.problems(limit=3)) or "sound"


class _ChunkHead(NamedTuple):
    start_ns: int
    end_ns: int
    usize: int
    crc: int
    compression: str
    dlen: int


@dataclass(slots=True)
class _Record:
    offset: int
    opcode: int
    #: The body; of a chunk, its compressed records. None when the caller asked to skip this
    #: opcode, or the record was too large to read (then already reported as skipped).
    body: bytes | None
    end: int
    chunk: _ChunkHead | None = None


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"  # pragma: no cover - every kind is listed


def _open_checked(path: Path) -> tuple[IO[bytes], int]:
    """Open ``path`` and check the magic; RecordingError if it is not a regular file (a FIFO
    would block the open, a device never end) or not MCAP at all."""
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise RecordingError(f"{path}: not a regular file ({_file_kind(st.st_mode)})")
        # Non-blocking, in case the path became a FIFO since the stat; checked again on the fd.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as e:
        raise RecordingError(f"{path}: cannot open: {e}") from e
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise RecordingError(f"{path}: not a regular file ({_file_kind(st.st_mode)})")
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    size = st.st_size
    try:
        head = f.read(len(MAGIC))
    except OSError as e:
        f.close()
        raise RecordingError(f"{path}: cannot read: {e}") from e
    # A file cut inside the magic (a crash right after creating it) is an empty recording, not
    # something else.
    if head != MAGIC and not (len(head) < len(MAGIC) and MAGIC.startswith(head)):
        f.close()
        raise RecordingError(f"{path}: not an MCAP file (bad magic {head[:8]!r})")
    return f, size


class _Summary:
    """What the summary of a file with an intact footer (and summary CRC) says: where each chunk
    and its message indexes are, sorted by offset; and the schema and channel records (a lost
    first chunk takes the file's only other copy of them)."""

    __slots__ = ("_counts", "channels", "index_lengths", "lengths", "schemas", "starts",
                 "summary_start")

    def __init__(self, entries: list[tuple[int, int, int]], summary_start: int,
                 schemas: list[Schema], channels: list[Channel]) -> None:
        entries.sort()
        self.starts = array("Q", (e[0] for e in entries))
        self.lengths = array("Q", (e[1] for e in entries))
        self.index_lengths = array("Q", (e[2] for e in entries))
        self.summary_start = summary_start
        self.schemas = schemas
        self.channels = channels
        self._counts: dict[int, int | None] = {}

    @classmethod
    def load(cls, f: IO[bytes], size: int) -> _Summary | None:
        """The summary, or None without a footer or a sound summary (its CRC)."""
        tail_size = _FOOTER.size + len(MAGIC)
        if size < len(MAGIC) + _HEAD.size + tail_size:
            return None
        footer_at = size - tail_size
        f.seek(footer_at)
        tail = f.read(tail_size)
        if len(tail) != tail_size or tail[_FOOTER.size:] != MAGIC:
            return None
        op, length, summary_start, offsets_start, crc = _FOOTER.unpack_from(tail)
        if op != _OP_FOOTER_R or length != 20 or not len(MAGIC) < summary_start < footer_at:
            return None
        if footer_at - summary_start > MAX_RECORD_BYTES:
            return None
        f.seek(summary_start)
        summary = f.read(footer_at - summary_start)
        if len(summary) != footer_at - summary_start:
            return None
        if crc != 0 and zlib.crc32(tail[: _FOOTER.size - 4], zlib.crc32(summary)) != crc:
            return None
        end = offsets_start - summary_start if summary_start <= offsets_start <= footer_at else (
            len(summary))
        entries: list[tuple[int, int, int]] = []
        schemas: list[Schema] = []
        channels: list[Channel] = []
        p = 0
        while p + _HEAD.size <= end:
            op, length = _HEAD.unpack_from(summary, p)
            q = p + _HEAD.size
            e = q + length
            if e > end:
                break
            if op == Opcode.CHUNK_INDEX and length >= 36:
                _t0, _t1, start, chunk_length, map_length = struct.unpack_from(
                    "<QQQQI", summary, q)
                r = q + 36 + map_length
                if r + 8 <= e:
                    (index_length,) = _U64.unpack_from(summary, r)
                    if len(MAGIC) <= start and start + chunk_length + index_length <= summary_start:
                        entries.append((start, chunk_length, index_length))
            elif op in (_OP_SCHEMA, _OP_CHANNEL):
                try:
                    if op == _OP_SCHEMA:
                        schemas.append(Schema.read(_stream(summary[q:e])))
                    else:
                        channels.append(Channel.read(_stream(summary[q:e])))
                except _CORRUPT:
                    pass
            p = e
        return cls(entries, summary_start, schemas, channels)

    def after(self, pos: int, n: int) -> list[int]:
        """Offsets of the first ``n`` chunks that start at or after ``pos``."""
        i = bisect_left(self.starts, pos)
        return list(self.starts[i : i + n])

    def messages_between(self, f: IO[bytes], start: int, end: int) -> int | None:
        """Messages in the chunks that start in [start, end) from their message indexes; None
        when one of those cannot be read, or the summary has no chunk index."""
        if not self.starts:
            return None
        total = 0
        for i in range(bisect_left(self.starts, start), bisect_left(self.starts, end)):
            n = self._counts.get(i, -1)
            if n == -1:
                n = self._counts[i] = self._count(f, i)
            if n is None:
                return None
            total += n
        return total

    def _count(self, f: IO[bytes], i: int) -> int | None:
        length = self.index_lengths[i]
        if length > MAX_RECORD_BYTES:
            return None
        f.seek(self.starts[i] + self.lengths[i])
        data = f.read(length)
        if len(data) != length:
            return None
        return _index_messages(data)


def _op_name(opcode: int) -> str:
    return Opcode(opcode).name if opcode in _VALID_OPCODES else f"0x{opcode:02x}"


def _index_messages(data: bytes) -> int | None:
    """Messages listed by the MessageIndex records that ``data`` holds; None if it holds
    anything else."""
    n = 0
    p = 0
    while p < len(data):
        if p + _HEAD.size + _INDEX_HEAD.size > len(data):
            return None
        op, length = _HEAD.unpack_from(data, p)
        _cid, entries = _INDEX_HEAD.unpack_from(data, p + _HEAD.size)
        if op != _OP_MESSAGE_INDEX_R or length != 6 + entries or entries % 16:
            return None
        n += entries // 16
        p += _HEAD.size + length
    return n


class _Framer:
    """The records of one open file after the magic, in file order, with salvage.

    A record whose framing is impossible (an invalid opcode, a length past the end of the file,
    a chunk whose lengths disagree, a first record that is not a header) makes the reading
    resynchronise at the next plausible record; a record too large to read is skipped whole.
    Each part left out is reported in the :class:`FileStatus` (:meth:`skip_part`, which callers
    use too for a record that turns out corrupt). Updates ``valid_bytes``, ``complete``,
    ``error`` and ``resyncs`` of the status.
    """

    def __init__(self, f: IO[bytes], size: int, status: FileStatus, skip: Set[int]) -> None:
        self.f = f
        self.size = size
        self.status = status
        self.skip = skip
        self._index: _Summary | None = None
        self._index_loaded = False
        # A lost chunk whose message indexes, if they follow it, say how many messages it held;
        # and how many of those were read before its records broke.
        self._pending: SkippedChunk | None = None
        self._pending_read = 0
        # The last block scanned for a record head: resynchronising again inside it (a run of
        # garbage with plausible heads in it) searches it again rather than reading it again.
        self._block_start = -1
        self._block = b""

    def index(self) -> _Summary | None:
        """The file's summary, read the first time something goes wrong."""
        if not self._index_loaded:
            self._index_loaded = True
            try:
                self._index = _Summary.load(self.f, self.size)
            except (OSError, *_CORRUPT):
                self._index = None
        return self._index

    def skip_part(self, start: int, end: int, reason: str, *, chunk: bool = False,
                  read: int = 0) -> None:
        """Report [start, end) as left out; ``chunk``: it held a chunk (or its start), whose
        message indexes may follow; ``read``: messages of it that were read all the same."""
        messages = None
        index = self.index()
        if index is not None:
            messages = index.messages_between(self.f, start, end)
            if messages is not None:
                messages = max(0, messages - read)
        entry = SkippedChunk(start, end, messages, reason)
        st = self.status
        st.skipped_chunk_count += 1
        if len(st.skipped_chunks) < _SKIPS_KEPT:
            st.skipped_chunks.append(entry)
        if messages is not None:
            st.lost_messages += messages
        self._pending = entry if messages is None and chunk else None
        self._pending_read = read

    def _count_pending(self, record: bytes) -> None:
        entry = self._pending
        n = _index_messages(record)
        if entry is None or n is None:
            self._pending = None
            return
        already = min(n, self._pending_read)
        self._pending_read -= already
        n -= already
        entry.messages = (entry.messages or 0) + n
        self.status.lost_messages += n

    def records(self) -> Iterator[_Record]:
        f, size, status = self.f, self.size, self.status
        pos = f.tell()
        if pos < len(MAGIC):
            status.error = f"truncated inside the file magic ({size} bytes)"
            return
        status.valid_bytes = pos
        first = True
        while True:
            f.seek(pos)  # cheap within the read buffer; callers may have moved the file
            head = f.read(_HEAD.size)
            if len(head) < _HEAD.size:
                status.error = (
                    f"truncated: no footer, file ends at byte {pos + len(head)}"
                    if head
                    else f"truncated: no footer after byte {pos}"
                )
                return
            opcode, length = _HEAD.unpack(head)
            end = pos + _HEAD.size + length
            chunk = None
            problem: tuple[str, str] | None = None
            if opcode not in _VALID_OPCODES and opcode < 0x80:
                # 0x80+ are reserved for user records; anything else here is garbage (e.g. the
                # zeros a file system leaves after a power cut).
                problem = ("corrupt", f"invalid opcode 0x{opcode:02x} at byte {pos}")
            elif end > size:
                problem = ("truncated", f"{_op_name(opcode)} record at byte {pos} needs "
                           f"{length} bytes, file ends at {size}")
            elif first and opcode != Opcode.HEADER:
                problem = ("corrupt", f"first record is not a header (opcode 0x{opcode:02x})")
            elif opcode == _OP_CHUNK_R:
                chunk = self._chunk_head(length)
                if chunk is None:
                    problem = ("corrupt", f"CHUNK record at byte {pos}: its lengths disagree")
            if problem is not None and not first:
                repaired = self._repair(pos)
                if repaired is not None:
                    chunk, length = repaired
                    opcode, end, problem = _OP_CHUNK_R, pos + _HEAD.size + length, None
                    status.repaired += 1
            if problem is not None:
                found = self._resync(pos + 1)
                if found is None:
                    status.error = f"{problem[0]}: {problem[1]}"
                    return
                status.resyncs += 1
                self.skip_part(pos, found, f"{problem[1]}; resynchronised at byte {found}",
                               chunk=opcode == _OP_CHUNK_R)
                first = False
                pos = found
                continue
            first = False
            if opcode == _OP_MESSAGE_INDEX_R and self._pending is not None:
                self._count_pending(head + f.read(length) if length <= MAX_RECORD_BYTES else b"")
                if opcode in self.skip:
                    pos = status.valid_bytes = end
                    continue
                f.seek(pos + _HEAD.size)
            elif opcode != _OP_MESSAGE_INDEX_R:
                self._pending = None
            body: bytes | None = None
            if chunk is not None:
                if chunk.usize > MAX_CHUNK_BYTES or chunk.dlen > MAX_CHUNK_BYTES:
                    self.skip_part(pos, end, f"chunk claims {chunk.usize} bytes uncompressed, "
                                   f"{chunk.dlen} compressed (limit {MAX_CHUNK_BYTES})",
                                   chunk=True)
                elif opcode not in self.skip:
                    body = f.read(chunk.dlen)
                    if len(body) < chunk.dlen:
                        status.error = f"truncated: record at byte {pos} cut short (file shrank?)"
                        return
            elif opcode in self.skip:
                pass
            elif length > MAX_RECORD_BYTES:
                self.skip_part(pos, end, f"{_op_name(opcode)} record of {length} bytes "
                               f"(limit {MAX_RECORD_BYTES})")
            else:
                body = f.read(length)
                if len(body) < length:
                    status.error = f"truncated: record at byte {pos} cut short (file shrank?)"
                    return
            yield _Record(pos, opcode, body, end, chunk)
            pos = end
            status.valid_bytes = pos
            if opcode == _OP_FOOTER_R:
                f.seek(end)
                if f.read(len(MAGIC)) == MAGIC:
                    status.valid_bytes = pos + len(MAGIC)
                    status.complete = True
                else:
                    status.error = "truncated: footer without closing magic"
                return

    def _repair(self, pos: int) -> tuple[_ChunkHead, int] | None:
        """The head and length of the chunk the summary's chunk index says starts at ``pos``,
        when the record there has a broken head (a flipped bit in its length or opcode) but the
        chunk's own lengths agree with the index."""
        index = self.index()
        if index is None:
            return None
        i = bisect_left(index.starts, pos)
        if i == len(index.starts) or index.starts[i] != pos:
            return None
        length = index.lengths[i] - _HEAD.size
        self.f.seek(pos + _HEAD.size)
        chunk = self._chunk_head(length)
        return None if chunk is None else (chunk, length)

    def _chunk_head(self, length: int) -> _ChunkHead | None:
        """The head of the chunk record whose 9-byte head was just read; None when its lengths
        do not add up to ``length`` (the framing is broken). Leaves the file at the data."""
        b = self.f.read(_CHUNK_HEAD.size)
        if len(b) < _CHUNK_HEAD.size or length < _CHUNK_HEAD.size + 8:
            return None
        start, end, usize, crc, clen = _CHUNK_HEAD.unpack(b)
        if clen > _MAX_COMPRESSION_NAME or _CHUNK_HEAD.size + clen + 8 > length:
            return None
        rest = self.f.read(clen + 8)
        if len(rest) < clen + 8:
            return None
        (dlen,) = _U64.unpack_from(rest, clen)
        if _CHUNK_HEAD.size + clen + 8 + dlen != length:
            return None
        return _ChunkHead(start, end, usize, crc, rest[:clen].decode("utf-8", "replace"), dlen)

    def _resync(self, start: int) -> int | None:
        """Offset of the next plausible record at or after ``start``, None if there is none."""
        index = self.index()
        if index is not None:
            # A few tries only: when the index points at nothing plausible, it is no help.
            for p in index.after(start, 3):
                if self._plausible(p):
                    return p
            s = index.summary_start
            for p in (s - _HEAD.size - 4, s):  # the data end record, or the summary itself
                if p >= start and self._plausible(p):
                    return p
        return self._scan(start)

    def _scan(self, start: int) -> int | None:
        """Scan forward, one block in memory at a time, for a plausible record head."""
        q = start
        while q + _HEAD.size <= self.size:
            b0 = self._block_start
            if not (self._block and b0 <= q < b0 + _SCAN_BLOCK):
                self.f.seek(q)
                self._block = self.f.read(_SCAN_BLOCK + _HEAD.size - 1)
                self._block_start = b0 = q
            for m in _CANDIDATE.finditer(self._block, q - b0):
                if m.start() >= _SCAN_BLOCK:
                    break
                if self._plausible(b0 + m.start()):
                    return b0 + m.start()
            q = b0 + _SCAN_BLOCK
        return None

    def _plausible(self, p: int) -> bool:
        """Whether a record that the writer puts there starts at ``p``, checked as far as its
        lengths allow (a chunk's add up, a footer ends the file ...)."""
        f = self.f
        f.seek(p)
        b = f.read(_HEAD.size + _CHUNK_HEAD.size + 16 + 8)
        if len(b) < _HEAD.size:
            return False
        op, length = _HEAD.unpack_from(b)
        end = p + _HEAD.size + length
        if end > self.size:
            return False
        if op == _OP_CHUNK_R:
            if len(b) < _HEAD.size + _CHUNK_HEAD.size:
                return False
            t0, t1, _usize, _crc, clen = _CHUNK_HEAD.unpack_from(b, _HEAD.size)
            name_at = _HEAD.size + _CHUNK_HEAD.size
            if clen > 16 or len(b) < name_at + clen + 8:
                return False
            (dlen,) = _U64.unpack_from(b, name_at + clen)
            return bool(b[name_at : name_at + clen] in _COMPRESSIONS and t0 <= t1
                        and _CHUNK_HEAD.size + clen + 8 + dlen == length)
        if op == _OP_MESSAGE_INDEX_R:
            if len(b) < _HEAD.size + _INDEX_HEAD.size:
                return False
            _cid, entries = _INDEX_HEAD.unpack_from(b, _HEAD.size)
            return bool(length == 6 + entries and entries % 16 == 0)
        if op == Opcode.METADATA:
            if length < 8 or len(b) < _HEAD.size + 4:
                return False
            (name_length,) = _LEN32.unpack_from(b, _HEAD.size)
            if 8 + name_length > length:
                return False
            f.seek(p + _HEAD.size + 4 + name_length)
            m = f.read(4)
            return len(m) == 4 and 8 + name_length + int(_LEN32.unpack(m)[0]) == length
        if op == _OP_DATA_END_R:
            return bool(length == 4)
        if op == _OP_FOOTER_R:
            f.seek(end)
            return length == 20 and end + len(MAGIC) == self.size and f.read(8) == MAGIC
        return False


def _chunk_data(head: _ChunkHead, data: bytes) -> bytes:
    """The records of a chunk, decompressed into at most its declared size (itself within
    :data:`MAX_CHUNK_BYTES`) and CRC checked; ValueError or ZstdError when corrupt."""
    usize = head.usize
    if head.compression == "zstd":
        # A frame that declares its size is decompressed into that much: it must be the chunk's.
        declared = zstandard.frame_content_size(data)
        if declared not in (-1, usize):
            raise ValueError(f"zstd frame holds {declared} bytes, the chunk says {usize}")
        out: bytes = zstandard.decompress(data, max_output_size=usize)
    elif head.compression == "":
        out = data
    elif head.compression == "lz4":
        out = _lz4(data, usize)
    else:
        raise ValueError(f"unknown compression {head.compression!r}")
    if len(out) != usize:
        raise ValueError(f"decompressed to {len(out)} bytes, the chunk says {usize}")
    if head.crc != 0 and zlib.crc32(out) != head.crc:
        raise ValueError(f"CRC mismatch: expected {head.crc}, got {zlib.crc32(out)}")
    return out


def _lz4(data: bytes, usize: int) -> bytes:
    try:
        frame: Any = importlib.import_module("lz4.frame")
    except ImportError as e:
        raise ValueError("lz4-compressed, and the lz4 package is not installed") from e
    d = frame.LZ4FrameDecompressor()
    try:
        out: bytes = d.decompress(data, max_length=usize)
    except RuntimeError as e:  # what lz4 raises for bad data
        raise ValueError(f"lz4: {e}") from e
    if not d.eof:
        raise ValueError(f"lz4 frame holds more than the chunk's {usize} bytes, or is cut")
    return out


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _parse_schema(s: Schema) -> tuple[str, str, Mapping[str, Any] | None]:
    parsed: Mapping[str, Any] | None = None
    if s.encoding == "jsonschema":
        try:
            value = _loads(s.data)
            parsed = value if isinstance(value, dict) else None
        except ValueError:
            parsed = None
    return s.name, s.encoding, parsed


def _parse_int(s: str) -> int | float:
    """An integer literal for the standard library's JSON reader, as orjson reads it: past 64
    bits a float; past the float range, undecodable (``float()`` of it would raise downstream)."""
    v = int(s)
    if -(1 << 63) <= v < (1 << 64):
        return v
    f = float(s)
    if math.isinf(f):
        raise ValueError(f"integer of {len(s)} digits is beyond the float range")
    return f


def _too_deep(value: object) -> bool:
    """Whether ``value`` nests lists and objects deeper than :data:`MAX_JSON_DEPTH`."""
    stack: list[tuple[object, int]] = [(value, 1)]
    while stack:
        v, depth = stack.pop()
        if depth > MAX_JSON_DEPTH:
            return True
        items = v.values() if type(v) is dict else v if type(v) is list else ()
        for x in items:  # type: ignore[union-attr]
            if type(x) is dict or type(x) is list:
                stack.append((x, depth + 1))
    return False


def _loads(data: bytes) -> Any:
    """A message's JSON: orjson (the common case, several times faster), the standard library
    for what orjson refuses and JSON readers commonly accept (NaN, lone surrogates); ValueError
    for what is not JSON, nests past :data:`MAX_JSON_DEPTH` or holds an integer past the float
    range."""
    try:
        value = orjson.loads(data)
    except ValueError:
        try:
            value = json.loads(data, parse_int=_parse_int)
        except RecursionError:
            raise ValueError("JSON nested too deep") from None
    # Counting brackets is cheap and bounds the depth: only a message with many is walked.
    if data.count(b"[") + data.count(b"{") > MAX_JSON_DEPTH and _too_deep(value):
        raise ValueError(f"JSON nested deeper than {MAX_JSON_DEPTH}")
    return value


# What a channel's messages get (from its topic, encoding and schema).
_LEAVE_OUT, _SKIP, _JSON, _RAW = 0, 1, 2, 3

_Inner = tuple[int, int, int, int, bytes] | Schema | Channel
#: What is not decoded while reading messages: everything after the data section is index and
#: summary (a chunk's message indexes are read only when the chunk was lost, to count them).
_SKIP_WHEN_READING: Final = frozenset(
    {
        Opcode.MESSAGE_INDEX,
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT,
        Opcode.ATTACHMENT_INDEX,
        Opcode.METADATA_INDEX,
        Opcode.STATISTICS,
        Opcode.SUMMARY_OFFSET,
        Opcode.METADATA,
        *range(0x80, 0x100),  # user records
    }
)


class _FileReader:
    """Decoded messages of one file in file order; fills its :class:`FileStatus`."""

    def __init__(
        self,
        status: FileStatus,
        topics: Callable[[str], bool] | None,
        on_truncated: Callable[[FileStatus], None] | None = None,
    ) -> None:
        self.path = status.path
        self.status = status
        self.topics = topics
        self.on_truncated = on_truncated
        self.schemas: dict[int, tuple[str, str, Mapping[str, Any] | None]] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self._kinds: dict[int, tuple[ChannelInfo, int]] = {}
        self._framer: _Framer | None = None
        self._summary_read = False

    def _from_summary(self, channel_id: int) -> tuple[ChannelInfo, int] | None:
        """A channel not met in the data section (the chunk with it was lost), from the
        summary's copy of the schemas and channels when there is a sound one."""
        if not self._summary_read and self._framer is not None:
            self._summary_read = True
            summary = self._framer.index()
            if summary is not None:
                for s in summary.schemas:
                    self.schemas.setdefault(s.id, _parse_schema(s))
                for c in summary.channels:
                    if c.id not in self._kinds:
                        self._channel(c)
        return self._kinds.get(channel_id)

    def _channel(self, c: Channel) -> None:
        name, enc, parsed = self.schemas.get(c.schema_id, ("", "", None))
        ch = self.channels[c.id] = ChannelInfo(
            topic=c.topic,
            message_encoding=c.message_encoding,
            schema_name=name,
            schema_encoding=enc,
            schema=parsed,
            metadata=dict(c.metadata),
        )
        if self.topics is not None and not self.topics(ch.topic):
            kind = _LEAVE_OUT
        elif ch.message_encoding != "json":
            kind = _SKIP
        else:
            kind = _RAW if name == "gateway.Raw" else _JSON
        self._kinds[c.id] = (ch, kind)

    def _message(
        self, channel_id: int, sequence: int, t: int, publish_time: int, data: bytes
    ) -> DecodedMessage | None:
        status = self.status
        known = self._kinds.get(channel_id)
        if known is None:
            known = self._from_summary(channel_id)
        if known is None:
            status.skipped += 1
            status.undecodable += 1
            return None
        ch, kind = known
        if kind == _LEAVE_OUT:
            return None
        if kind == _SKIP:
            status.skipped += 1
            return None
        value: Any
        raw = _RAW_JSON.fullmatch(data) if kind == _RAW else None
        if raw is not None:
            # What json.loads returns for it, without parsing (base64 needs no unescaping).
            value = {"data": raw.group(1).decode("ascii")}
        else:
            try:
                value = _loads(data)
            except ValueError:
                value = None
        # Times are int64 ns everywhere downstream (numpy arrays among them).
        if type(value) is not dict or t > _I64_MAX or publish_time > _I64_MAX:
            status.skipped += 1
            status.undecodable += 1
            return None
        status.messages += 1
        first = status.first_log_time_ns
        if first is None or t < first:
            status.first_log_time_ns = t
        last = status.last_log_time_ns
        if last is None or t > last:
            status.last_log_time_ns = t
        return DecodedMessage(
            ch.topic, ch.schema_name, t, publish_time, ch.metadata, value, sequence, self.path,
            ch,
        )

    @staticmethod
    def _inner(data: bytes) -> tuple[list[_Inner], str | None]:
        """The records of a decompressed chunk; messages as (channel, sequence, log time,
        publish time, data). Stops at a record that does not fit or parse, and says why."""
        out: list[_Inner] = []
        n = len(data)
        pos = 0
        head = _HEAD.unpack_from
        mhead = _MESSAGE_HEAD.unpack_from
        try:
            while pos < n:
                op, length = head(data, pos)
                start = pos + 9
                end = start + length
                if end > n:
                    return out, f"record at chunk byte {pos} needs {length} bytes, chunk ends"
                if op == _OP_MESSAGE:
                    if length < 22:
                        return out, f"message at chunk byte {pos} too short ({length} bytes)"
                    cid, seq, t, pub = mhead(data, start)
                    out.append((cid, seq, t, pub, data[start + 22 : end]))
                elif op == _OP_CHANNEL:
                    out.append(Channel.read(_stream(data[start:end])))
                elif op == _OP_SCHEMA:
                    out.append(Schema.read(_stream(data[start:end])))
                elif op not in _VALID_OPCODES and op < 0x80:
                    # e.g. zeros: 9 bytes a record, millions of them in a chunk
                    return out, f"invalid opcode 0x{op:02x} at chunk byte {pos}"
                pos = end
        except _CORRUPT as e:
            return out, f"record at chunk byte {pos}: {e or type(e).__name__}"
        return out, None

    def __iter__(self) -> Generator[DecodedMessage, None, None]:
        yield from self._read()
        # Read to its end (not closed early): report a damaged file once.
        if self.on_truncated is not None and self.status.damaged:
            self.on_truncated(self.status)

    def _read(self) -> Generator[DecodedMessage, None, None]:
        status = self.status
        f, status.size = _open_checked(self.path)
        framer = self._framer = _Framer(f, status.size, status, _SKIP_WHEN_READING)
        try:
            for rec in framer.records():
                body = rec.body
                if body is None:
                    continue
                op = rec.opcode
                inner: list[_Inner]
                why: str | None = None
                try:
                    if rec.chunk is not None:
                        # CRC checked: a chunk torn by a crash or bit rot is not half-decoded.
                        inner, why = self._inner(_chunk_data(rec.chunk, body))
                    elif op == Opcode.MESSAGE:
                        m = Message.read(_stream(body), len(body))
                        inner = [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)]
                    elif op == Opcode.SCHEMA:
                        inner = [Schema.read(_stream(body))]
                    elif op == Opcode.CHANNEL:
                        inner = [Channel.read(_stream(body))]
                    elif op == Opcode.HEADER:
                        status.library = Header.read(_stream(body)).library
                        continue
                    else:
                        continue
                except _CORRUPT as e:
                    what = "chunk" if rec.chunk is not None else f"{_op_name(op)} record"
                    framer.skip_part(rec.offset, rec.end, f"{what}: {e or type(e).__name__}",
                                     chunk=rec.chunk is not None)
                    continue
                n_read = 0
                for r in inner:
                    if type(r) is tuple:
                        n_read += 1
                        out = self._message(*r)
                        if out is not None:
                            yield out
                    elif isinstance(r, Schema):
                        self.schemas[r.id] = _parse_schema(r)
                    elif isinstance(r, Channel):
                        self._channel(r)
                if why is not None:
                    framer.skip_part(rec.offset, rec.end, f"chunk records broken: {why} "
                                     f"({n_read} messages before it read)", chunk=True,
                                     read=n_read)
        finally:
            f.close()
            status.done = True


def _reorder(
    messages: Iterable[DecodedMessage], window_ns: int, status: FileStatus,
    max_held: int = REORDER_MAX_MESSAGES,
) -> Generator[tuple[int, int, DecodedMessage], None, None]:
    """Put a file's messages in log-time order, holding back at most ``window_ns`` of them and
    never more than ``max_held``.

    Messages are written in submission order, which differs from log-time order by at most the
    submitters' latency: a heap of the last ``window_ns`` of messages sorts that out in bounded
    memory. A message later than the window is yielded late rather than lost; past ``max_held``
    (a burst at one time stamp, a hostile file) the oldest is let out early. Both are counted in
    ``status`` (``out_of_order``, ``reorder_forced``).
    """
    heap: list[tuple[int, int, DecodedMessage]] = []
    newest: int | None = None
    last_out = -1
    pop = heapq.heappop

    def release(limit: int) -> Generator[tuple[int, int, DecodedMessage], None, None]:
        """The held messages up to ``limit``, then the oldest while more than ``max_held``."""
        nonlocal last_out
        while heap and (heap[0][0] <= limit or len(heap) > max_held):
            if heap[0][0] > limit:
                status.reorder_forced += 1
            item = pop(heap)
            if item[0] < last_out:
                status.out_of_order += 1
            else:
                last_out = item[0]
            yield item

    for order, m in enumerate(messages):
        t = m.log_time_ns
        heapq.heappush(heap, (t, order, m))
        if newest is None or t > newest:
            newest = t
        yield from release(newest - window_ns)
    yield from release(1 << 64)  # past every u64 time: all that is left


def _first_time(path: Path) -> int | None:
    """The log time the file's data starts at: its first chunk's start, or its first message's.

    Only record heads are read, so probing many files is cheap. RecordingError if not MCAP.
    """
    f, size = _open_checked(path)
    status = FileStatus(path)
    try:
        skip = frozenset(range(0x100)) - {Opcode.MESSAGE}
        for rec in _Framer(f, size, status, skip).records():
            if rec.opcode == Opcode.DATA_END:
                return None
            if rec.chunk is not None:
                return rec.chunk.start_ns
            if rec.opcode == Opcode.MESSAGE and rec.body is not None and len(rec.body) >= 22:
                return int(_U64.unpack_from(rec.body, 6)[0])
        return None
    finally:
        f.close()


class MessageStream(Iterator[DecodedMessage]):
    """The iterator :func:`iter_messages` returns; :attr:`files` reports on each file.

    Attributes
    ----------
    files : list of FileStatus
        One per path, in the order given; final once ``done`` (all are, when iteration ends).
    """

    def __init__(
        self,
        paths: list[Path],
        topics: Callable[[str], bool] | None,
        reorder_window_ns: int,
        on_truncated: Callable[[FileStatus], None] | None = None,
        reorder_max_messages: int = REORDER_MAX_MESSAGES,
    ) -> None:
        self.files = [FileStatus(p) for p in paths]
        self._topics = topics
        self._on_truncated = on_truncated
        self._window = reorder_window_ns
        self._max_held = reorder_max_messages
        # Probe all files now: a file that is not MCAP fails the call, not the middle of a replay.
        self._starts = [_first_time(p) for p in paths]
        self._gen = self._merge()

    def _file(self, i: int) -> Generator[tuple[int, int, DecodedMessage], None, None]:
        st = self.files[i]
        return _reorder(_FileReader(st, self._topics, self._on_truncated), self._window, st,
                        self._max_held)

    def _merge(self) -> Generator[DecodedMessage, None, None]:
        # One heap holds files not opened yet (keyed by their start time, order -1) and the next
        # message of each open file. A file is opened only when the merge reaches its start time,
        # so a long run of rotated files keeps one or two open at a time.
        heap: list[tuple[int, int, int, DecodedMessage | None]] = []
        its: dict[int, Generator[tuple[int, int, DecodedMessage], None, None]] = {}
        for i, start in enumerate(self._starts):
            if start is None:
                # Nothing to merge, but read it through for its status (truncated? how far?).
                for _ in _FileReader(self.files[i], self._topics, self._on_truncated):
                    pass
                continue
            heap.append((start, i, -1, None))
        heapq.heapify(heap)
        try:
            if len(heap) == 1:
                # One file with data: its reordered messages are the merge (no heap needed).
                i = heap.pop()[1]
                it = its[i] = self._file(i)
                for _t, _order, m1 in it:
                    yield m1
                its.pop(i, None)
            while heap:
                _t, i, _order, m = heapq.heappop(heap)
                if m is None:
                    it = its[i] = self._file(i)
                else:
                    yield m
                    it = its[i]
                nxt = next(it, None)
                if nxt is None:
                    its.pop(i, None)
                else:
                    heapq.heappush(heap, (nxt[0], i, nxt[1], nxt[2]))
        finally:
            # Closing early (or an error): close the files still open.
            for it in its.values():
                it.close()

    def __next__(self) -> DecodedMessage:
        return next(self._gen)

    def __iter__(self) -> MessageStream:
        return self

    def close(self) -> None:
        """Stop early and close the open files."""
        self._gen.close()

    def __enter__(self) -> MessageStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def truncated(self) -> bool:
        """True when any file read so far was salvaged rather than complete."""
        return any(s.done and s.truncated for s in self.files)

    @property
    def damaged(self) -> bool:
        """True when anything was lost in a file read so far (see :attr:`FileStatus.damaged`)."""
        return any(s.done and s.damaged for s in self.files)


def _paths(paths: PathLike | Iterable[PathLike]) -> list[Path]:
    if isinstance(paths, str | os.PathLike):
        return [Path(paths)]
    return [Path(p) for p in paths]


def iter_messages(
    paths: PathLike | Iterable[PathLike],
    topics: Iterable[str] | Callable[[str], bool] | None = None,
    *,
    reorder_window_s: float = 10.0,
    reorder_max_messages: int = REORDER_MAX_MESSAGES,
    on_truncated: Callable[[FileStatus], None] | None = None,
) -> MessageStream:
    """Decoded messages of one or more MCAP files, merged in log-time order, streaming.

    Parameters
    ----------
    paths : path or iterable of paths
        The files (e.g. the rotated files of one run, in any order).
    topics : iterable of str, or callable, optional
        Only these topics (all by default); or a predicate of the topic, asked once per channel
        (replay copies topics it cannot list before reading).
    reorder_window_s : float
        How far back a file's messages may be out of log-time order and still be sorted (the
        recorder writes in submission order). Memory grows with this window times the message
        rate, up to ``reorder_max_messages``.
    reorder_max_messages : int
        The most messages of one file held back for sorting; past it the oldest goes out early
        (counted in :attr:`FileStatus.reorder_forced`).
    on_truncated : callable, optional
        Called with the :class:`FileStatus` of each damaged file (truncated, a part skipped or a
        message undecodable: :attr:`FileStatus.damaged`), once that file has been read as far
        as it goes; :meth:`FileStatus.summary` says what happened in one line.

    Returns
    -------
    MessageStream
        An iterator of :class:`DecodedMessage`; its ``files`` say, per file, whether it was
        truncated, what was skipped and how far it was read. Ties in log time keep file order,
        then write order.

    Raises
    ------
    RecordingError
        At once, when a path is not a regular file, cannot be opened or is not MCAP at all. A
        truncated or partly corrupt file never raises: it is read as far as it goes.
    """
    wanted: Callable[[str], bool] | None
    if topics is None or callable(topics):
        wanted = topics
    else:
        wanted = frozenset([topics] if isinstance(topics, str) else topics).__contains__
    return MessageStream(_paths(paths), wanted, int(reorder_window_s * 1e9), on_truncated,
                         max(1, int(reorder_max_messages)))


def read_file_metadata(path: PathLike) -> dict[str, dict[str, str]]:
    """The file's Metadata records by name (the first of each name); works on damaged files.

    Parameters
    ----------
    path : path
        An MCAP file, complete or not.

    Returns
    -------
    dict
        e.g. ``{"gateway.config": {"toml": ..., "path": ..., "version": ...}, ...}``; a corrupt
        record is left out.

    Raises
    ------
    RecordingError
        When the path is not a regular file or not MCAP at all.
    """
    p = Path(path)
    f, size = _open_checked(p)
    status = FileStatus(p)
    out: dict[str, dict[str, str]] = {}
    try:
        skip = frozenset(range(0x100)) - {Opcode.METADATA, Opcode.DATA_END}
        for rec in _Framer(f, size, status, skip).records():
            if rec.opcode == Opcode.DATA_END:
                break  # the summary holds only an index of the same records
            if rec.body is None:
                continue
            try:
                md = Metadata.read(_stream(rec.body))
            except _CORRUPT:
                continue
            out.setdefault(md.name, dict(md.metadata))
    finally:
        f.close()
    return out


# ---------------------------------------------------------------------------------------------
# Writing: message encoding and an MCAP writer built on struct
# ---------------------------------------------------------------------------------------------


def _json_default(o: object) -> object:
    # Called by the encoders only for what JSON does not know: keep the common cases cheap.
    if isinstance(o, bytes | bytearray | memoryview):
        return base64.b64encode(o).decode("ascii")
    if isinstance(o, Mapping):
        return dict(o)
    tolist = getattr(o, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return tolist()
    if isinstance(o, set | frozenset):
        return sorted(o, key=repr)
    if isinstance(o, float):  # a float subclass orjson leaves to us
        return float(o)
    raise TypeError(f"cannot JSON-encode {type(o).__name__}")


_STDLIB_ENCODER: Final = json.JSONEncoder(
    separators=(",", ":"), default=_json_default, allow_nan=False, check_circular=False
)

#: Dataclasses and datetimes are not silently turned into objects and strings: they go to
#: _json_default, which refuses them (as the standard library encoder does).
_ORJSON_OPTIONS: Final = orjson.OPT_PASSTHROUGH_DATACLASS | orjson.OPT_PASSTHROUGH_DATETIME
_dumps: Final = orjson.dumps
_b64: Final = binascii.b2a_base64


def _finite(o: object) -> object:
    """The value with NaN and infinities replaced by null (they are not JSON)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, Mapping):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    tolist = getattr(o, "tolist", None)
    if callable(tolist):
        return _finite(tolist())
    return o


def _encode_stdlib(message: object) -> bytes:
    """What orjson refuses but JSON can say (integers past 64 bits, non-string keys, lone
    surrogates), with the standard library; raises TypeError or ValueError otherwise."""
    try:
        return _STDLIB_ENCODER.encode(message).encode()
    except ValueError:
        # allow_nan=False raised: a non-finite float. Rare, so only then walk the message.
        return _STDLIB_ENCODER.encode(_finite(message)).encode()


def encode_message(message: Mapping[str, object]) -> bytes:
    """A message as compact JSON bytes (UTF-8); ``bytes`` as base64, NaN/inf as null.

    The encoding of every recorded message: orjson, with :func:`_json_default` for what it does
    not know (bytes, other mappings, numpy values, sets), and the standard library for the rare
    value orjson refuses (an integer past 64 bits, a non-string key). Keys keep their order.

    Raises
    ------
    TypeError
        For a value JSON cannot represent.
    """
    try:
        return _dumps(message, default=_json_default, option=_ORJSON_OPTIONS)
    except TypeError as e:
        _reraise_interrupt(e)
        return _encode_stdlib(message)


def _reraise_interrupt(e: TypeError) -> None:
    """orjson turns anything raised in ``default`` into a TypeError, a Ctrl-C (KeyboardInterrupt)
    or a SIGTERM handler's SystemExit included: raise those again, or they would be taken for an
    unencodable value (and the stop lost, the record counted bad or encoded another way)."""
    cause = e.__cause__
    if isinstance(cause, BaseException) and not isinstance(cause, Exception):
        raise cause


_OP_HEADER: Final = 0x01
_OP_FOOTER: Final = 0x02
_OP_CHUNK: Final = 0x06
_OP_MESSAGE_INDEX: Final = 0x07
_OP_CHUNK_INDEX: Final = 0x08
_OP_ATTACHMENT_INDEX: Final = 0x0A
_OP_STATISTICS: Final = 0x0B
_OP_METADATA: Final = 0x0C
_OP_METADATA_INDEX: Final = 0x0D
_OP_SUMMARY_OFFSET: Final = 0x0E
_OP_DATA_END: Final = 0x0F

#: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_RECORD = struct.Struct("<BQHIQQ")
_U32 = struct.Struct("<I")


def _str(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _map(m: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in m.items())
    return _U32.pack(len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _HEAD.pack(opcode, len(body)) + body


def _closed_compress(data: object) -> bytes:
    raise ValueError("McapWriter is closed")


class _Channel:
    """A registered channel: its id, sequence counter and the open chunk's message index (log
    time and offset in the chunk, alternating)."""

    __slots__ = ("id", "index", "record", "seq", "topic")

    def __init__(self, cid: int, topic: str, record: bytes) -> None:
        self.id = cid
        self.topic = topic
        self.record = record  # the Channel record, repeated in the summary
        self.seq = 0
        self.index: list[int] = []


@dataclass(frozen=True, slots=True)
class SealedChunk:
    """A chunk taken out of a :class:`McapWriter` (:meth:`McapWriter.seal_chunk`), not yet
    compressed nor written: its records' bytes, time range and per-channel message indexes."""

    body: bytes
    start: int
    end: int
    channel_ids: list[int]
    indexes: list[bytes]


class McapWriter:
    """An MCAP writer: the bytes of ``mcap.writer.Writer(stream, chunk_size, ZSTD)``, faster.

    The file is what mcap's writer with its defaults writes (and tests compare them byte for
    byte): the header; metadata records; chunks (zstd, uncompressed CRC, each followed by its
    message indexes) holding the schemas, the channels and the messages; on :meth:`finish`, the
    data end, the summary (schemas, channels, statistics, chunk, attachment and metadata indexes,
    summary offsets), the footer with the summary CRC, and the closing magic. What differs is the
    work per message: one ``struct.pack`` into the open chunk's ``bytearray`` and two appends to
    its channel's index, and the statistics settled once per chunk.

    Parameters
    ----------
    stream : binary stream
        Written with ``write`` and ``tell`` (``flush`` by :meth:`flush`); not closed.
    chunk_size : int
        Uncompressed bytes of the open chunk past which it is finalised.
    auto_chunk : bool
        True: finalise the open chunk as soon as it passes ``chunk_size`` (after a message, a
        schema or a channel: mcap's rule). False: :meth:`add_records` stops and returns instead,
        and the owner decides (the recorder flushes then, which also hands the chunk to the OS).
    compression : {"zstd", ""}
        Of the chunks.
    on_new_topic : callable, optional
        ``(topic, schema name)``: called by :meth:`add_records` for a record whose topic has no
        channel yet; it must register one (:meth:`register_channel`). Without it, such a record
        raises KeyError.
    on_bad_record : callable, optional
        ``(record, error)``: called for a record that cannot be written (a message JSON cannot
        represent, a time that is not an integer in 0..2**64-1); the record is left out. Raise
        from it to stop instead. Without it, such records are left out silently (and counted).

    Attributes
    ----------
    messages : int
        Messages added so far.
    bad_records : int
        Records left out by :meth:`add_records`.
    position : int
        Where the last :meth:`add_records` call stopped in its batch (also after an exception: the
        records before it were consumed, the one at it was not).
    """

    def __init__(
        self,
        stream: IO[bytes],
        *,
        chunk_size: int = 1024 * 1024,
        auto_chunk: bool = True,
        compression: str = "zstd",
        on_new_topic: Callable[[str, str], object] | None = None,
        on_bad_record: Callable[[Record, Exception], None] | None = None,
    ) -> None:
        if compression not in ("zstd", ""):
            raise ValueError(f"unsupported compression {compression!r} (zstd or none)")
        self.stream = stream
        self.chunk_size = chunk_size
        self.auto_chunk = auto_chunk
        self.compression = compression
        self._compress = zstandard.ZstdCompressor(level=3).compress if compression else None
        self.on_new_topic = on_new_topic
        self.on_bad_record = on_bad_record
        self.messages = 0
        self.bad_records = 0
        self.position = 0
        self._buf = bytearray()  # the open chunk's records
        self._order: list[_Channel] = []  # channels with messages in the open chunk, first first
        self._chunk_messages = 0
        self._by_topic: dict[str, _Channel] = {}
        self._channels: list[_Channel] = []
        self._schemas: list[bytes] = []  # Schema records, for the summary
        self._chunk_indexes: list[bytes] = []
        self._sealed = 0  # chunks sealed so far (written, or about to be)
        self._metadata_indexes: list[bytes] = []
        self._metadata_count = 0
        self._counts: dict[int, int] = {}  # channel id -> messages, in order of first message
        self._start_time = 0
        self._end_time = 0
        self._finished = False

    # ------------------------------------------------------------------ structure

    def start(self, library: str, profile: str = "") -> None:
        """The magic and the header record."""
        self.stream.write(MAGIC + _record(_OP_HEADER, _str(profile) + _str(library)))

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A Metadata record, written at once (outside any chunk) and indexed in the summary."""
        offset = self.stream.tell()
        rec = _record(_OP_METADATA, _str(name) + _map(data))
        self.stream.write(rec)
        self._metadata_count += 1
        self._metadata_indexes.append(_record(
            _OP_METADATA_INDEX, struct.pack("<QQ", offset, len(rec)) + _str(name)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A Schema record in the open chunk (and the summary); returns its id (1, 2, ...)."""
        sid = len(self._schemas) + 1
        rec = _record(_OP_SCHEMA, struct.pack("<H", sid) + _str(name) + _str(encoding)
                      + _U32.pack(len(data)) + bytes(data))
        self._schemas.append(rec)
        self._buf += rec
        self._maybe_finalize()
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Mapping[str, str] | None = None) -> int:
        """A Channel record in the open chunk (and the summary); returns its id (1, 2, ...).

        Later messages of ``topic`` go to this channel (a topic registered again gets a new one).
        """
        cid = len(self._channels) + 1
        rec = _record(_OP_CHANNEL, struct.pack("<HH", cid, schema_id) + _str(topic)
                      + _str(message_encoding) + _map(metadata or {}))
        ch = _Channel(cid, topic, rec)
        self._channels.append(ch)
        self._by_topic[topic] = ch
        self._buf += rec
        self._maybe_finalize()
        return cid

    def has_topic(self, topic: str) -> bool:
        """True once a channel is registered for ``topic``."""
        return topic in self._by_topic

    @property
    def buffered(self) -> int:
        """Uncompressed bytes in the open chunk (schemas, channels, messages)."""
        return len(self._buf)

    # ------------------------------------------------------------------ messages

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """One message, as ``mcap.writer.Writer.add_message`` (raises struct.error for a time
        or id out of range, leaving the chunk as it was)."""
        ch = self._channels[channel_id - 1]
        head = _MESSAGE_RECORD.pack(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                                    publish_time)
        buf = self._buf
        ix = ch.index
        if not ix:
            self._order.append(ch)
        ix.append(log_time)
        ix.append(len(buf))
        buf += head
        buf += data
        self._chunk_messages += 1
        self.messages += 1
        self._maybe_finalize()

    def add_records(self, records: Sequence[Record], start: int = 0) -> int:
        """Encode and add ``records[start:]`` in order; returns the index after the last one
        consumed (``len(records)`` unless the chunk filled up with ``auto_chunk`` off).

        Each record goes to the channel of its topic with the next sequence number (wrapping at
        2**32); its message is :func:`encode_message`'s JSON. A record that cannot be written is
        counted in :attr:`bad_records`, given to ``on_bad_record`` and left out: nothing of it
        reaches the chunk. Other exceptions (from ``on_new_topic``, say) propagate with the
        chunk intact and :attr:`position` at the record that raised.
        """
        by_topic = self._by_topic
        buf = self._buf
        order = self._order
        pack = _MESSAGE_RECORD.pack
        dumps = _dumps
        limit = self.chunk_size
        n = len(records)
        i = start
        added = 0
        try:
            while i < n:
                r = records[i]
                ch = by_topic.get(r.topic)
                if ch is None:
                    if self.on_new_topic is not None:
                        self.on_new_topic(r.topic, r.schema)
                    ch = by_topic[r.topic]
                m = r.message
                try:
                    # encode_message, with the fast path of a gateway.Raw message
                    if type(m) is dict and len(m) == 1 and type(raw := m.get("data")) is bytes:
                        data = b'{"data":"' + _b64(raw, newline=False) + b'"}'
                    else:
                        try:
                            data = dumps(m, default=_json_default, option=_ORJSON_OPTIONS)
                        except TypeError as e:
                            _reraise_interrupt(e)
                            data = _encode_stdlib(m)
                    t = r.log_time_ns
                    seq = (ch.seq + 1) & 0xFFFFFFFF
                    # Packed before anything is added: a bad time (a float, negative, past 64
                    # bits) raises here and leaves the chunk as it was.
                    head = pack(_OP_MESSAGE, 22 + len(data), ch.id, seq, t, r.publish_time_ns)
                except (TypeError, ValueError, struct.error) as e:
                    i += 1
                    self._bad(r, e)
                    continue
                ch.seq = seq
                ix = ch.index
                if not ix:
                    order.append(ch)
                ix.append(t)
                ix.append(len(buf))
                buf += head
                buf += data
                added += 1
                i += 1
                if len(buf) > limit:
                    if not self.auto_chunk:
                        break
                    self._chunk_messages += added
                    self.messages += added
                    added = 0
                    self._finalize_chunk()
        finally:
            self._chunk_messages += added
            self.messages += added
            self.position = i
        return i

    def _bad(self, r: Record, e: Exception) -> None:
        self.bad_records += 1
        if isinstance(e, struct.error):
            e = ValueError(f"time out of range or not an integer: {r.log_time_ns!r}, "
                           f"{r.publish_time_ns!r} ({e})")
        if self.on_bad_record is not None:
            self.on_bad_record(r, e)

    # ------------------------------------------------------------------ chunks

    def _maybe_finalize(self) -> None:
        if self.auto_chunk and len(self._buf) > self.chunk_size:
            self._finalize_chunk()

    def _finalize_chunk(self) -> None:
        """Write the open chunk and its message indexes (nothing without messages)."""
        sealed = self.seal_chunk()
        if sealed is not None:
            self.write_sealed(sealed)

    def seal_chunk(self) -> SealedChunk | None:
        """Take the open chunk out of the writer, in memory only, and start an empty one.

        Returns None when the chunk holds no messages. The result must be handed to
        :meth:`write_sealed` before the next one is sealed: chunks reach the stream in the order
        they were sealed. Splitting the two lets a writer that is shared between threads seal
        under a lock (cheap: the bytes and the index arrays are packed, nothing is compressed)
        and compress and write outside it.
        """
        if self._chunk_messages == 0:
            return None
        buf = self._buf
        lows: list[int] = []
        highs: list[int] = []
        counts = self._counts
        ids: list[int] = []
        indexes: list[bytes] = []
        for ch in self._order:
            ix = ch.index
            times = ix[0::2]
            lows.append(min(times))
            highs.append(max(times))
            counts[ch.id] = counts.get(ch.id, 0) + len(times)
            arr = struct.pack(f"<{len(ix)}Q", *ix)
            ids.append(ch.id)
            indexes.append(_record(_OP_MESSAGE_INDEX,
                                   struct.pack("<HI", ch.id, len(arr)) + arr))
            ix.clear()
        start = min(lows)
        end = max(highs)
        if self._sealed == 0:  # the file's first chunk
            self._start_time = start
        else:
            self._start_time = min(self._start_time, start)
        self._end_time = max(self._end_time, end)
        self._sealed += 1
        sealed = SealedChunk(bytes(buf), start, end, ids, indexes)
        buf.clear()
        self._order.clear()
        self._chunk_messages = 0
        return sealed

    def write_sealed(self, sealed: SealedChunk) -> None:
        """Compress a chunk from :meth:`seal_chunk` and write it and its message indexes."""
        body = sealed.body
        usize = len(body)
        crc = zlib.crc32(body)
        data = self._compress(body) if self._compress is not None else body
        start, end = sealed.start, sealed.end
        comp = self.compression.encode()
        head = _HEAD.pack(_OP_CHUNK, 8 + 8 + 8 + 4 + 4 + len(comp) + 8 + len(data)) + struct.pack(
            "<QQQII", start, end, usize, crc, len(comp)) + comp + _U64.pack(len(data))
        stream = self.stream
        chunk_offset = stream.tell()
        stream.write(head)
        stream.write(data)
        chunk_length = len(head) + len(data)
        index_start = chunk_offset + chunk_length
        offsets = []
        pos = index_start
        for cid, rec in zip(sealed.channel_ids, sealed.indexes, strict=True):
            offsets.append(struct.pack("<HQ", cid, pos))
            pos += len(rec)
        stream.write(b"".join(sealed.indexes))
        self._chunk_indexes.append(_record(
            _OP_CHUNK_INDEX,
            struct.pack("<QQQQI", start, end, chunk_offset, chunk_length, 10 * len(offsets))
            + b"".join(offsets) + _U64.pack(pos - index_start) + _str(self.compression)
            + struct.pack("<QQ", len(data), usize)))

    def flush(self) -> None:
        """Finalise the open chunk (if it has messages) and flush the stream (no fsync)."""
        self._finalize_chunk()
        self.stream.flush()

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer; the stream stays open."""
        if self._finished:
            return
        self._finalize_chunk()
        stream = self.stream
        stream.write(_record(_OP_DATA_END, _U32.pack(0)))
        summary_start = stream.tell()
        groups: list[bytes] = []
        size = 0
        crc = 0

        # Written record by record, the CRC kept as it goes: an hour's summary is thousands of
        # chunk indexes (MiBs), not worth a copy joined in memory at every rotation.
        def group(opcode: int, records: Iterable[bytes]) -> None:
            nonlocal size, crc
            begin = size
            for rec in records:
                stream.write(rec)
                crc = zlib.crc32(rec, crc)
                size += len(rec)
            groups.append(_record(_OP_SUMMARY_OFFSET, struct.pack(
                "<BQQ", opcode, summary_start + begin, size - begin)))

        counts = b"".join(struct.pack("<HQ", cid, n) for cid, n in self._counts.items())
        statistics = _record(_OP_STATISTICS, struct.pack(
            "<QHIIIIQQ", self.messages, len(self._schemas), len(self._channels), 0,
            self._metadata_count, len(self._chunk_indexes), self._start_time, self._end_time,
        ) + _U32.pack(len(counts)) + counts)
        group(_OP_SCHEMA, self._schemas)
        group(_OP_CHANNEL, (ch.record for ch in self._channels))
        group(_OP_STATISTICS, [statistics])
        group(_OP_CHUNK_INDEX, self._chunk_indexes)
        group(_OP_ATTACHMENT_INDEX, [])
        group(_OP_METADATA_INDEX, self._metadata_indexes)
        offsets_start = summary_start + size
        offsets = b"".join(groups)
        crc = zlib.crc32(offsets, crc)
        # the summary is never empty (the offsets at least): its start is always given
        footer_head = struct.pack("<BQQQ", _OP_FOOTER, 20, summary_start, offsets_start)
        crc = zlib.crc32(footer_head, crc)
        stream.write(offsets + footer_head + _U32.pack(crc) + MAGIC)
        self._finished = True

    def close(self) -> None:
        """Release what the writer holds for its file, at once: the chunk, metadata and message
        indexes, the schemas and channels, the open chunk, the callbacks and the zstd context
        (about 0.5 MiB of native memory at the recorder's chunk sizes). Nothing is written and
        the stream is not closed: call :meth:`finish` first for a complete file. The writer
        cannot be used after (``messages`` and ``bad_records`` stay readable). Idempotent.

        A long-lived owner that opens a writer per file (the recorder's hourly rotation) calls
        it so that the old file's state does not wait for its last reference to go, which, in a
        reference cycle, is a full collection of the cyclic garbage collector: in a daemon that
        allocates few container objects, hours or never.
        """
        self._finished = True
        self._compress = _closed_compress if self.compression else None
        self.on_new_topic = None
        self.on_bad_record = None
        self._buf = bytearray()
        self._order = []
        self._chunk_messages = 0
        self._by_topic = {}
        self._channels = []
        self._schemas = []
        self._chunk_indexes = []
        self._metadata_indexes = []
        self._counts = {}
