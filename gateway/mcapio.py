"""Reading recordings: decoded messages of one or more MCAP files, salvaging truncated ones.

Shared by ``gateway inspect``, ``gateway replay`` and notebooks. Everything here streams: a file is
read record by record (one chunk, about 1 MiB, in memory at a time) and several files are merged
lazily, so memory stays bounded whatever the length of the recording.

Salvage
    A recorder that was SIGKILLed or lost power leaves a file without summary, possibly ending in a
    partial chunk. Such a file is read front to back, and reading stops cleanly at the first
    record that is incomplete or corrupt (CRC, decompression, framing); :class:`FileStatus` says
    how far it got (``valid_bytes``), and why it stopped (``error``), instead of raising. Only a
    file that is not MCAP at all raises :class:`~gateway.errors.RecordingError`.

    The records are framed here rather than with ``mcap.stream_reader.StreamReader`` because that
    reader does not notice a short read inside a record: a message cut by the end of the file comes
    back with truncated data instead of an error. mcap's record classes still parse each complete
    record.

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
import io
import json
import math
import os
import re
import struct
import zlib
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Final

import orjson
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import get_chunk_data_stream

from gateway.errors import RecordingError

if TYPE_CHECKING:
    from gateway.samples import Record

__all__ = [
    "MAGIC",
    "ChannelInfo",
    "DecodedMessage",
    "FileStatus",
    "McapWriter",
    "MessageStream",
    "SealedChunk",
    "encode_message",
    "iter_messages",
    "read_file_metadata",
]

#: The 8 bytes an MCAP file starts (and, when complete, ends) with.
MAGIC: Final = b"\x89MCAP0\r\n"

_HEAD = struct.Struct("<BQ")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQII")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_OP_MESSAGE: Final = int(Opcode.MESSAGE)
_OP_SCHEMA: Final = int(Opcode.SCHEMA)
_OP_CHANNEL: Final = int(Opcode.CHANNEL)
#: A ``gateway.Raw`` message as the recorder encodes it: its JSON needs no parser.
_RAW_JSON = re.compile(rb'\{"data":"([A-Za-z0-9+/=]*)"\}')
# Errors parsing or decompressing a record that passed the framing check: it is corrupt.
_CORRUPT = (
    McapError,
    struct.error,
    ValueError,  # mcap's CRCValidationError among them
    EOFError,
    IndexError,
    KeyError,
    zstandard.ZstdError,
)
_VALID_OPCODES = frozenset(int(o) for o in Opcode)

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
        UTC ns (see ``INTERFACES.md``).
    metadata : Mapping
        The channel metadata.
    message : dict
        The decoded JSON (``bytes`` fields are still base64 strings).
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
class FileStatus:
    """How reading one file went; filled in while its messages are iterated.

    Attributes
    ----------
    path : Path
    size : int
        File size when it was opened.
    valid_bytes : int
        Bytes from the start that held complete, sound records.
    complete : bool
        The footer and closing magic were reached: the file was closed cleanly.
    error : str or None
        Why reading stopped early (truncation or corruption), None when complete.
    messages : int
        Messages decoded (after the topic filter).
    skipped : int
        Messages that could not be decoded (not JSON, unknown channel) and were left out.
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
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None
    library: str = ""
    done: bool = False

    @property
    def truncated(self) -> bool:
        """True when the file did not end with a footer: salvaged up to ``valid_bytes``."""
        return not self.complete


@dataclass(slots=True)
class _Record:
    offset: int
    opcode: int
    body: bytes | None  # None when the caller asked to skip this opcode


def _open_checked(path: Path) -> tuple[IO[bytes], int]:
    """Open ``path`` and check the magic; RecordingError if it is not MCAP at all."""
    try:
        f = open(path, "rb")  # noqa: SIM115 - returned to the caller, closed there
    except OSError as e:
        raise RecordingError(f"{path}: cannot open: {e}") from e
    try:
        size = os.fstat(f.fileno()).st_size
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


def _records(
    f: IO[bytes], size: int, status: FileStatus, skip: frozenset[int]
) -> Iterator[_Record]:
    """Frame the records after the magic, stopping at the first incomplete or impossible one.

    Updates ``status.valid_bytes``, ``status.complete`` and ``status.error``.
    """
    pos = f.tell()
    if pos < len(MAGIC):
        status.error = f"truncated inside the file magic ({size} bytes)"
        return
    status.valid_bytes = pos
    first = True
    while True:
        head = f.read(_HEAD.size)
        if len(head) < _HEAD.size:
            status.error = (
                f"truncated: no footer, file ends at byte {pos + len(head)}"
                if head
                else f"truncated: no footer after byte {pos}"
            )
            return
        opcode, length = _HEAD.unpack(head)
        if opcode not in _VALID_OPCODES and opcode < 0x80:
            # 0x80+ are reserved for user records; anything else here is garbage (e.g. the zeros a
            # file system leaves after a power cut).
            status.error = f"corrupt: invalid opcode 0x{opcode:02x} at byte {pos}"
            return
        if first and opcode != Opcode.HEADER:
            status.error = f"corrupt: first record is not a header (opcode 0x{opcode:02x})"
            return
        first = False
        end = pos + _HEAD.size + length
        if end > size:
            name = Opcode(opcode).name if opcode in _VALID_OPCODES else hex(opcode)
            status.error = (
                f"truncated: {name} record at byte {pos} needs {length} bytes, file ends at {size}"
            )
            return
        if opcode in skip:
            f.seek(length, io.SEEK_CUR)
            body: bytes | None = None
        else:
            body = f.read(length)
            if len(body) < length:
                status.error = f"truncated: record at byte {pos} cut short (file shrank?)"
                return
        yield _Record(pos, opcode, body)
        pos = end
        status.valid_bytes = pos
        if opcode == Opcode.FOOTER:
            if f.read(len(MAGIC)) == MAGIC:
                status.valid_bytes = pos + len(MAGIC)
                status.complete = True
            else:
                status.error = "truncated: footer without closing magic"
            return


def _chunk_data(body: bytes) -> bytes:
    """The records of a Chunk record's body, decompressed and CRC checked (as mcap's
    ``Chunk.read`` + ``breakup_chunk(validate_crc=True)``, without the per-field stream reads)."""
    if len(body) < _CHUNK_HEAD.size:
        raise ValueError("chunk record too short")
    _start, _end, usize, crc, clen = _CHUNK_HEAD.unpack_from(body, 0)
    off = _CHUNK_HEAD.size
    compression = str(body[off : off + clen], "utf-8")
    off += clen
    if len(body) < off + 8:
        raise ValueError("chunk record too short")
    (dlen,) = _U64.unpack_from(body, off)
    off += 8
    data = body[off : off + dlen]
    if len(data) < dlen:
        raise ValueError("chunk data cut short")
    if compression == "zstd":
        out: bytes = zstandard.decompress(data, usize)
    elif compression == "":
        out = data
    else:
        chunk = Chunk.read(_stream(body))
        stream, n = get_chunk_data_stream(chunk, validate_crc=True)
        return stream.read(n)
    if crc != 0 and zlib.crc32(out) != crc:
        raise ValueError(f"chunk CRC mismatch: expected {crc}, got {zlib.crc32(out)}")
    return out


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _parse_schema(s: Schema) -> tuple[str, str, Mapping[str, Any] | None]:
    parsed: Mapping[str, Any] | None = None
    if s.encoding == "jsonschema":
        try:
            value = json.loads(s.data)
            parsed = value if isinstance(value, dict) else None
        except ValueError:
            parsed = None
    return s.name, s.encoding, parsed


def _loads(data: bytes) -> Any:
    """A message's JSON: orjson (the common case, several times faster), the standard library
    for what orjson refuses and JSON readers commonly accept (integers past 64 bits, NaN)."""
    try:
        return orjson.loads(data)
    except ValueError:
        return json.loads(data)


# What a channel's messages get (from its topic, encoding and schema).
_LEAVE_OUT, _SKIP, _JSON, _RAW = 0, 1, 2, 3


class _FileReader:
    """Decoded messages of one file in file order; fills its :class:`FileStatus`."""

    def __init__(
        self,
        status: FileStatus,
        topics: frozenset[str] | None,
        on_truncated: Callable[[FileStatus], None] | None = None,
    ) -> None:
        self.path = status.path
        self.status = status
        self.topics = topics
        self.on_truncated = on_truncated
        self.schemas: dict[int, tuple[str, str, Mapping[str, Any] | None]] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self._kinds: dict[int, tuple[ChannelInfo, int]] = {}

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
        if self.topics is not None and ch.topic not in self.topics:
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
            status.skipped += 1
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
                status.skipped += 1
                return None
            if not isinstance(value, dict):
                status.skipped += 1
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
    def _inner(data: bytes) -> list[tuple[int, int, int, int, bytes] | Schema | Channel]:
        """The records of a decompressed chunk; messages as (channel, sequence, log time,
        publish time, data). Raises on a record that does not fit (the chunk is corrupt)."""
        out: list[tuple[int, int, int, int, bytes] | Schema | Channel] = []
        n = len(data)
        pos = 0
        head = _HEAD.unpack_from
        mhead = _MESSAGE_HEAD.unpack_from
        while pos < n:
            op, length = head(data, pos)
            start = pos + 9
            end = start + length
            if end > n:
                raise ValueError(f"record in chunk at {pos} needs {length} bytes, chunk ends")
            if op == _OP_MESSAGE:
                if length < 22:
                    raise ValueError(f"message in chunk at {pos} too short ({length} bytes)")
                cid, seq, t, pub = mhead(data, start)
                out.append((cid, seq, t, pub, data[start + 22 : end]))
            elif op == _OP_CHANNEL:
                out.append(Channel.read(_stream(data[start:end])))
            elif op == _OP_SCHEMA:
                out.append(Schema.read(_stream(data[start:end])))
            pos = end
        return out

    def __iter__(self) -> Generator[DecodedMessage, None, None]:
        yield from self._read()
        # Read to its end (not closed early): report a salvaged file once.
        if self.on_truncated is not None and self.status.truncated:
            self.on_truncated(self.status)

    def _read(self) -> Generator[DecodedMessage, None, None]:
        status = self.status
        f, status.size = _open_checked(self.path)
        # Everything after the data section is index and summary: nothing to decode.
        skip = frozenset(
            {
                Opcode.MESSAGE_INDEX,
                Opcode.CHUNK_INDEX,
                Opcode.ATTACHMENT,
                Opcode.ATTACHMENT_INDEX,
                Opcode.METADATA_INDEX,
                Opcode.STATISTICS,
                Opcode.SUMMARY_OFFSET,
                Opcode.METADATA,
            }
        )
        try:
            for rec in _records(f, status.size, status, skip):
                body = rec.body
                if body is None:
                    continue
                op = rec.opcode
                try:
                    inner: list[tuple[int, int, int, int, bytes] | Schema | Channel]
                    if op == Opcode.CHUNK:
                        # CRC checked: a chunk torn by a crash or bit rot is not half-decoded.
                        inner = self._inner(_chunk_data(body))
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
                    status.valid_bytes = rec.offset
                    status.complete = False
                    status.error = f"corrupt: record at byte {rec.offset}: {e}"
                    return
                for r in inner:
                    if type(r) is tuple:
                        out = self._message(*r)
                        if out is not None:
                            yield out
                    elif isinstance(r, Schema):
                        self.schemas[r.id] = _parse_schema(r)
                    elif isinstance(r, Channel):
                        self._channel(r)
        finally:
            f.close()
            status.done = True


def _reorder(
    messages: Iterable[DecodedMessage], window_ns: int
) -> Generator[tuple[int, int, DecodedMessage], None, None]:
    """Put a file's messages in log-time order, holding back at most ``window_ns`` of them.

    Messages are written in submission order, which differs from log-time order by at most the
    submitters' latency: a heap of the last ``window_ns`` of messages sorts that out in bounded
    memory. A message later than the window is yielded late rather than lost.
    """
    heap: list[tuple[int, int, DecodedMessage]] = []
    newest: int | None = None
    for order, m in enumerate(messages):
        t = m.log_time_ns
        heapq.heappush(heap, (t, order, m))
        if newest is None or t > newest:
            newest = t
        limit = newest - window_ns
        while heap and heap[0][0] <= limit:
            yield heapq.heappop(heap)
    while heap:
        yield heapq.heappop(heap)


def _first_time(path: Path) -> int | None:
    """The log time the file's data starts at: its first chunk's start, or its first message's.

    Only record headers are read, so probing many files is cheap. RecordingError if not MCAP.
    """
    f, size = _open_checked(path)
    status = FileStatus(path)
    try:
        every = frozenset(int(o) for o in Opcode) - {Opcode.CHUNK, Opcode.MESSAGE}
        for rec in _records(f, size, status, every | frozenset(range(0x80, 0x100))):
            if rec.body is None:
                if rec.opcode == Opcode.DATA_END:
                    return None
                continue
            if rec.opcode == Opcode.CHUNK and len(rec.body) >= 8:
                return int(_U64.unpack_from(rec.body, 0)[0])
            if rec.opcode == Opcode.MESSAGE and len(rec.body) >= 22:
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
        topics: frozenset[str] | None,
        reorder_window_ns: int,
        on_truncated: Callable[[FileStatus], None] | None = None,
    ) -> None:
        self.files = [FileStatus(p) for p in paths]
        self._topics = topics
        self._on_truncated = on_truncated
        self._window = reorder_window_ns
        # Probe all files now: a file that is not MCAP fails the call, not the middle of a replay.
        self._starts = [_first_time(p) for p in paths]
        self._gen = self._merge()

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
                it = its[i] = _reorder(
                    _FileReader(self.files[i], self._topics, self._on_truncated), self._window
                )
                for _t, _order, m1 in it:
                    yield m1
                its.pop(i, None)
            while heap:
                _t, i, _order, m = heapq.heappop(heap)
                if m is None:
                    it = _reorder(
                        _FileReader(self.files[i], self._topics, self._on_truncated), self._window
                    )
                    its[i] = it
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


def _paths(paths: PathLike | Iterable[PathLike]) -> list[Path]:
    if isinstance(paths, str | os.PathLike):
        return [Path(paths)]
    return [Path(p) for p in paths]


def iter_messages(
    paths: PathLike | Iterable[PathLike],
    topics: Iterable[str] | None = None,
    *,
    reorder_window_s: float = 10.0,
    on_truncated: Callable[[FileStatus], None] | None = None,
) -> MessageStream:
    """Decoded messages of one or more MCAP files, merged in log-time order, streaming.

    Parameters
    ----------
    paths : path or iterable of paths
        The files (e.g. the rotated files of one run, in any order).
    topics : iterable of str, optional
        Only these topics (all by default).
    reorder_window_s : float
        How far back a file's messages may be out of log-time order and still be sorted (the
        recorder writes in submission order). Memory grows with this window times the message rate.
    on_truncated : callable, optional
        Called with the :class:`FileStatus` of each file found truncated (or corrupt), once that
        file has been read as far as it goes.

    Returns
    -------
    MessageStream
        An iterator of :class:`DecodedMessage`; its ``files`` say, per file, whether it was
        truncated and how far it was read. Ties in log time keep file order, then write order.

    Raises
    ------
    RecordingError
        At once, when a file cannot be opened or is not MCAP at all. A truncated or partly corrupt
        file never raises: it is read as far as it goes.
    """
    wanted = None if topics is None else frozenset([topics] if isinstance(topics, str) else topics)
    return MessageStream(_paths(paths), wanted, int(reorder_window_s * 1e9), on_truncated)


def read_file_metadata(path: PathLike) -> dict[str, dict[str, str]]:
    """The file's Metadata records by name (the first of each name); works on truncated files.

    Parameters
    ----------
    path : path
        An MCAP file, complete or not.

    Returns
    -------
    dict
        e.g. ``{"gateway.config": {"toml": ..., "path": ..., "version": ...}, ...}``.

    Raises
    ------
    RecordingError
        When the file is not MCAP at all.
    """
    p = Path(path)
    f, size = _open_checked(p)
    status = FileStatus(p)
    out: dict[str, dict[str, str]] = {}
    try:
        skip = frozenset(range(0x100)) - {Opcode.METADATA, Opcode.DATA_END}
        for rec in _records(f, size, status, skip):
            if rec.opcode == Opcode.DATA_END:
                break  # the summary holds only an index of the same records
            if rec.body is None:
                continue
            try:
                md = Metadata.read(_stream(rec.body))
            except _CORRUPT:
                break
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
    except TypeError:
        return _encode_stdlib(message)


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
                        except TypeError:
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
