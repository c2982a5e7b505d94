"""One file's decoded messages, in file order: :class:`_FileReader` on the record framing of
:mod:`gateway.recording._framing`, and what it yields (:class:`DecodedMessage`, with its
:class:`ChannelInfo`). The merging of files in time is :mod:`gateway.recording.reader`'s.
"""

from __future__ import annotations

import base64
import binascii
import re
from collections.abc import Callable, Collection, Generator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from mcap.opcode import Opcode
from mcap.records import Channel, Header, Message, Schema

from drivers.base import fast_init
from gateway.errors import RecordingError
from gateway.recording._framing import (
    _CORRUPT,
    _HEAD,
    _MESSAGE_HEAD,
    _OP_CHANNEL,
    _OP_MESSAGE,
    _OP_SCHEMA,
    _VALID_OPCODES,
    _chunk_data,
    _Framer,
    _op_name,
    _open_checked,
    _stream,
)
from gateway.recording.encoding import _loads
from gateway.recording.status import FileStatus

__all__ = ["ChannelInfo", "DecodedMessage"]

_I64_MAX: Final = (1 << 63) - 1
#: A ``gateway.Raw`` message as the recorder encodes it: its JSON needs no parser.
_RAW_JSON = re.compile(rb'\{"data":"([A-Za-z0-9+/=]*)"\}')
_a2b_base64: Final = binascii.a2b_base64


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
            # base64.b64decode(data, validate=True) without its two Python calls (one a raw
            # frame); on an error, that call again, for its message
            return _a2b_base64(data, strict_mode=True)
        except ValueError:
            pass
        try:
            return base64.b64decode(data, validate=True)
        except ValueError as e:
            raise RecordingError(f"{self.topic}: 'data' is not base64: {e}") from e


# Built for every message read (a replay reads hundreds of thousands): the faster __init__.
fast_init(DecodedMessage)


def _parse_schema(s: Schema) -> tuple[str, str, Mapping[str, Any] | None]:
    parsed: Mapping[str, Any] | None = None
    if s.encoding == "jsonschema":
        try:
            value = _loads(s.data)
            parsed = value if isinstance(value, dict) else None
        except ValueError:
            parsed = None
    return s.name, s.encoding, parsed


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
        self._left_out: set[int] = set()  # the channels of _kinds whose kind is _LEAVE_OUT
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
        if kind == _LEAVE_OUT:
            self._left_out.add(c.id)
        else:
            self._left_out.discard(c.id)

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
    def _inner(data: bytes, drop: Collection[int] = ()) -> tuple[list[_Inner], str | None, int]:
        """The records of a decompressed chunk; messages as (channel, sequence, log time,
        publish time, data). Stops at a record that does not fit or parse, and says why.

        The messages of the channels in ``drop`` (left out: known before the chunk, and not
        redefined in it before the message) are only counted, the third item."""
        out: list[_Inner] = []
        n = len(data)
        pos = 0
        dropped = 0
        head = _HEAD.unpack_from
        mhead = _MESSAGE_HEAD.unpack_from
        try:
            while pos < n:
                op, length = head(data, pos)
                start = pos + 9
                end = start + length
                if end > n:
                    return (out, f"record at chunk byte {pos} needs {length} bytes, chunk ends",
                            dropped)
                if op == _OP_MESSAGE:
                    if length < 22:
                        return (out, f"message at chunk byte {pos} too short ({length} bytes)",
                                dropped)
                    cid, seq, t, pub = mhead(data, start)
                    if cid in drop:
                        dropped += 1
                    else:
                        out.append((cid, seq, t, pub, data[start + 22 : end]))
                elif op == _OP_CHANNEL:
                    c = Channel.read(_stream(data[start:end]))
                    if c.id in drop:
                        drop = set(drop) - {c.id}  # redefined: its kind is decided again
                    out.append(c)
                elif op == _OP_SCHEMA:
                    out.append(Schema.read(_stream(data[start:end])))
                elif op not in _VALID_OPCODES and op < 0x80:
                    # e.g. zeros: 9 bytes a record, millions of them in a chunk
                    return out, f"invalid opcode 0x{op:02x} at chunk byte {pos}", dropped
                pos = end
        except _CORRUPT as e:
            return out, f"record at chunk byte {pos}: {e or type(e).__name__}", dropped
        return out, None, dropped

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
                n_read = 0
                try:
                    if rec.chunk is not None:
                        # CRC checked: a chunk torn by a crash or bit rot is not half-decoded.
                        # The messages of topics left out (most, in a replay) are only counted.
                        inner, why, n_read = self._inner(_chunk_data(rec.chunk, body),
                                                         self._left_out)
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
                kinds = self._kinds
                for r in inner:
                    if type(r) is tuple:
                        n_read += 1
                        # a topic left out needs no call (one defined in this chunk, say):
                        # _message would return None at once
                        known = kinds.get(r[0])
                        if known is not None and known[1] == _LEAVE_OUT:
                            continue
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
