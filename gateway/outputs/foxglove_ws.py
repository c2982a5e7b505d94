"""The Foxglove live view: the ``foxglove-sdk`` WebSocket server behind a bounded relay.

Served topics are channels with the recordings' ``json`` encoding and ``jsonschema`` schemas, plus
``/foxglove/location`` and ``/foxglove/transform`` (:mod:`gateway.outputs.foxglove_frames`). The
SDK never blocks a log call but counts no loss, caps no clients and cannot disconnect one, so it
listens on an ephemeral loopback port and viewers connect to a relay on the event loop, one SDK
connection each: the relay drops whole data messages (binary frames) for a viewer with
``queue_size`` waiting, counted for it; text and control frames always go; it refuses viewers past
``max_clients``. The SDK speaks ``foxglove.sdk.v1`` (and ``.v1.1``), not ``foxglove.websocket.v1``.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import logging
import threading
from collections.abc import Mapping, Sequence
from typing import Any, cast

import foxglove

from gateway.outputs._clients import Backlog, ClientSet, accepted, wanted
from gateway.outputs.foxglove_frames import (
    FOXGLOVE_SCHEMAS,
    LOCATION_TOPIC,
    TRANSFORM_TOPIC,
    frame_transform,
    location_fix,
)
from gateway.recording import encode_message, schema_data
from gateway.samples import Record

log = logging.getLogger(__name__)

#: Viewers served at once unless configured otherwise.
MAX_CLIENTS = 16
#: A viewer's connection is aborted when its user-space buffer passes this even without data
#: messages (a viewer that reads nothing still gets every advertisement).
HARD_LIMIT_BYTES = 8 * 1024 * 1024
#: At close, how long viewers get to take what is buffered before their connections are aborted.
CLOSE_GRACE_S = 0.25
#: The kernel send buffer of a viewer's socket (Linux reserves twice this): small, because a
#: live view is about now; at the demo's ~30 kB/s a viewer's kernel share holds a few seconds.
SEND_BUFFER_BYTES = 64 * 1024
#: A handshake (request or response) longer than this is not a WebSocket client's.
MAX_HANDSHAKE_BYTES = 64 * 1024
#: What the server calls itself in its ``serverInfo``.
SERVER_NAME = "ship-sensor-gateway"

_OP_CONT, _OP_BINARY = 0x0, 0x2


def _strip_extensions(head: bytes) -> bytes:
    """The handshake request without ``Sec-WebSocket-Extensions``: no compressed frames, so that
    dropping one data message cannot corrupt a compression context."""
    lines = head.split(b"\r\n")
    return b"\r\n".join(ln for ln in lines
                        if not ln.lower().startswith(b"sec-websocket-extensions:"))


class _Upstream(asyncio.Protocol):
    """The relay's connection to the SDK's server for one viewer."""

    def __init__(self, viewer: _Viewer) -> None:
        self.viewer = viewer
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)

    def data_received(self, data: bytes) -> None:
        self.viewer.from_server(data)

    def pause_writing(self) -> None:
        # the SDK takes the viewer's requests slower than they come: read no more of them
        vt = self.viewer.transport
        if vt is not None and not vt.is_closing():
            vt.pause_reading()

    def resume_writing(self) -> None:
        vt = self.viewer.transport
        if vt is not None and not vt.is_closing():
            vt.resume_reading()

    def connection_lost(self, exc: Exception | None) -> None:
        self.viewer.upstream_lost()


class _Viewer(asyncio.Protocol):
    """One viewer's connection, relayed to its own connection to the SDK."""

    def __init__(self, out: FoxgloveOutput) -> None:
        self.out = out
        self.transport: asyncio.Transport | None = None
        self.upstream: _Upstream | None = None
        self.peer = ""
        self.sent = 0
        self.dropped = 0
        self._to_server = bytearray()  # before the upstream is connected, or the request head
        self._request_done = False
        self._from_server = bytearray()
        self._response_done = False
        self._dropping = False  # the current fragmented data message is being dropped
        self._in_data = False  # inside a fragmented data message
        self._backlog = Backlog()  # counts data messages only

    # -- the viewer's side -----------------------------------------------------------------

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)
        self.peer = accepted(self.transport, SEND_BUFFER_BYTES)
        # none while the SDK's server is stopped (the output closing): nothing to relay it to
        cap = self.out.max_clients if self.out._sdk is not None else 0
        if not self.out._viewers.add(self, cap):
            return
        loop = asyncio.get_running_loop()
        self.out._tasks.add(task := loop.create_task(self._connect_upstream()))
        task.add_done_callback(self.out._tasks.discard)

    async def _connect_upstream(self) -> None:
        try:
            _, up = await self.out._open_upstream(self)
        except OSError as e:
            log.warning("foxglove: cannot reach the SDK server for %s: %s", self.peer, e)
            self.abort()
            return
        self.upstream = up
        if self.transport is None or self.transport.is_closing():
            self.upstream_abort()
            return
        self._flush_to_server()

    def data_received(self, data: bytes) -> None:
        self._to_server += data
        if not self._request_done:
            end = self._to_server.find(b"\r\n\r\n")
            if end < 0:
                if len(self._to_server) > MAX_HANDSHAKE_BYTES:
                    self.abort()
                return
            head = _strip_extensions(bytes(self._to_server[:end]))
            self._to_server[:end] = head
            self._request_done = True
        self._flush_to_server()

    def _flush_to_server(self) -> None:
        up = self.upstream
        if up is None or up.transport is None or not self._request_done or not self._to_server:
            return
        up.transport.write(bytes(self._to_server))
        self._to_server.clear()

    def connection_lost(self, exc: Exception | None) -> None:
        self.upstream_abort()
        self.out._viewers.lost(self)

    def abort(self) -> None:
        """Drop the viewer and its upstream at once."""
        if self.transport is not None:
            self.transport.abort()
        self.upstream_abort()

    def upstream_abort(self) -> None:
        up = self.upstream
        if up is not None and up.transport is not None:
            up.transport.abort()

    # -- the server's side -----------------------------------------------------------------

    def upstream_lost(self) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.close()  # the SDK closed the WebSocket: what is buffered still goes

    def waiting(self) -> int:
        """Data messages written to the transport that the kernel has not taken yet."""
        assert self.transport is not None
        return self._backlog.waiting(self.transport.get_write_buffer_size())

    def _write(self, chunk: bytes, data_messages: int) -> None:
        # bytes, never a view of the receive buffer: uvloop keeps what it could not send at once
        # by reference, and the buffer is resized after each read
        assert self.transport is not None
        self.transport.write(chunk)
        self._backlog.wrote(len(chunk), data_messages)
        if data_messages:
            self.sent += data_messages
            self.out.sent += data_messages

    def from_server(self, data: bytes) -> None:
        tr = self.transport
        if tr is None or tr.is_closing():
            return
        buf = self._from_server
        buf += data
        if not self._response_done:
            end = buf.find(b"\r\n\r\n")
            if end < 0:
                if len(buf) > MAX_HANDSHAKE_BYTES:
                    self.abort()
                return
            self._write(bytes(buf[:end + 4]), 0)
            del buf[:end + 4]
            self._response_done = True
        view = memoryview(buf)
        pos, run_start, run_data = 0, 0, 0
        room = self.out.queue_size - self.waiting()
        n = len(buf)
        while n - pos >= 2:
            b0, b1 = view[pos], view[pos + 1]
            length, head = b1 & 0x7F, 2
            if length == 126:
                if n - pos < 4:
                    break
                length, head = int.from_bytes(view[pos + 2:pos + 4], "big"), 4
            elif length == 127:
                if n - pos < 10:
                    break
                length, head = int.from_bytes(view[pos + 2:pos + 10], "big"), 10
            if b1 & 0x80:
                head += 4  # a mask key (a server sends none; skipped over if it did)
            end = pos + head + length
            if end > n:
                break
            op, fin = b0 & 0x0F, bool(b0 & 0x80)
            data_frame = op == _OP_BINARY or (op == _OP_CONT and self._in_data)
            if data_frame:
                if op == _OP_BINARY:
                    self._dropping = room - run_data <= 0
                    self._in_data = not fin
                else:
                    self._in_data = not fin
                if self._dropping:
                    if pos > run_start:  # what came before goes out first, in order
                        self._write(bytes(view[run_start:pos]), run_data)
                        room -= run_data
                        run_data = 0
                    run_start = end
                    if op == _OP_BINARY:
                        self.dropped += 1
                        self.out.dropped += 1
                elif fin:
                    run_data += 1
            pos = end
        if pos > run_start:
            self._write(bytes(view[run_start:pos]), run_data)
        view.release()
        del buf[:pos]
        if tr.get_write_buffer_size() > HARD_LIMIT_BYTES:
            self.out.disconnected_slow += 1
            log.warning("foxglove: viewer %s disconnected: %d bytes it does not read",
                        self.peer, tr.get_write_buffer_size())
            self.abort()


class FoxgloveOutput:
    """A Foxglove WebSocket server of the recorded topics, the location and the hull's attitude.

    Parameters
    ----------
    port : int
        Where viewers connect (``ws://BIND:PORT``); 0 picks a free port (see :attr:`port` after
        :meth:`start`).
    bind : str
        Address to listen on; loopback by default.
    topics : sequence of str, optional
        Topic prefixes to serve (default: everything except ``/raw/``); the location and the
        transform are served whatever they say.
    queue_size : int
        Data messages waiting per viewer before new ones are dropped for that viewer.
    max_clients : int
        Viewers at once; a connection beyond them is closed at once and counted in ``refused``.

    Notes
    -----
    :meth:`offer` must be called on the event loop's thread (the record bus publishes there).
    A channel is advertised at its topic's first record, and a message is encoded only when a
    viewer subscribed to it. The relay removes ``Sec-WebSocket-Extensions`` from a viewer's
    handshake, so no frame is compressed and dropping one corrupts no compression context; it
    always reads the SDK at once, so the SDK's own queues never fill; a viewer whose buffer
    passes :data:`HARD_LIMIT_BYTES` of text frames is disconnected (``disconnected_slow``).
    :meth:`close` stops the SDK first (its Close frames go through the relay), then aborts
    whatever viewer is still there after :data:`CLOSE_GRACE_S`.
    """

    def __init__(self, port: int = 8765, *, bind: str = "127.0.0.1",
                 topics: Sequence[str] | None = None, queue_size: int = 1000,
                 max_clients: int = MAX_CLIENTS) -> None:
        self.port = port
        self.bind = bind
        self.topics = tuple(topics) if topics else None
        self.queue_size = max(1, queue_size)
        self.max_clients = max(1, max_clients)
        #: descriptors per viewer: its socket, the relay's to the SDK and the SDK's end of it
        self.descriptors = 3 * self.max_clients
        self.sent = 0
        self.dropped = 0
        self.disconnected_slow = 0
        self.logged = 0
        #: a port in use is no error: a free one is taken instead (``gateway demo``)
        self.any_port_if_busy = False
        self.server: asyncio.Server | None = None
        self._sdk: Any = None
        self._context: foxglove.Context | None = None
        self._channels: dict[str, foxglove.Channel] = {}
        self._bodies: dict[str, Mapping[str, Any]] = {}
        self._heading_deg: float | None = None
        self._heading_from_nav = False
        self._tasks: set[asyncio.Task[None]] = set()
        self._viewers: ClientSet[_Viewer] = ClientSet(log, "foxglove", "viewer", "messages")

    @property
    def clients(self) -> set[_Viewer]:
        """The viewers connected now."""
        return self._viewers.members

    @property
    def refused(self) -> int:
        """Connections refused, past :attr:`max_clients` or while the SDK is not serving."""
        return self._viewers.refused

    @property
    def url(self) -> str:
        """The address to open in Foxglove."""
        host = "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind
        host = f"[{host}]" if ":" in host else host
        return f"ws://{host}:{self.port}"

    # -- viewers ---------------------------------------------------------------------------

    async def _open_upstream(self, v: _Viewer) -> tuple[asyncio.BaseTransport, _Upstream]:
        loop = asyncio.get_running_loop()
        sdk_port = int(self._sdk.port)
        return await asyncio.wait_for(
            loop.create_connection(lambda: _Upstream(v), "127.0.0.1", sdk_port), 2.0)

    # -- records ---------------------------------------------------------------------------

    def _channel(self, topic: str, schema: str, body: bytes) -> foxglove.Channel:
        ch = self._channels.get(topic)
        if ch is None:
            ch = foxglove.Channel(topic, message_encoding="json", context=self._context,
                                  schema=foxglove.Schema(name=schema, encoding="jsonschema",
                                                         data=body))
            self._channels[topic] = ch
        return ch

    def _send(self, ch: foxglove.Channel, message: Any, t_ns: int) -> None:
        if ch.has_sinks():  # a viewer subscribed: only then is the message encoded
            ch.log(encode_message(message), log_time=t_ns)
            self.logged += 1

    def offer(self, batch: Sequence[Record]) -> bool:
        if self._context is None:
            return True
        for r in batch:
            topic = r.topic
            if r.schema == "gateway.Position":
                ch = self._channels.get(LOCATION_TOPIC) or self._channel(
                    LOCATION_TOPIC, "foxglove.LocationFix",
                    encode_message(FOXGLOVE_SCHEMAS["foxglove.LocationFix"]))
                if ch.has_sinks():
                    fix = location_fix(r.log_time_ns, r.message, topic.split("/")[1])
                    if fix is not None:
                        self._send(ch, fix, r.log_time_ns)
            elif topic == "/nav/body_velocity":
                h = r.message.get("heading_deg")
                if isinstance(h, int | float):
                    self._heading_deg, self._heading_from_nav = float(h), True
            elif r.schema == "gateway.Heading" and not self._heading_from_nav:
                h = r.message.get("heading_deg")
                if isinstance(h, int | float) and not r.message.get("magnetic"):
                    self._heading_deg = float(h)
            elif topic == "/nav/motion_ref" and self._heading_deg is not None:
                ch = self._channels.get(TRANSFORM_TOPIC) or self._channel(
                    TRANSFORM_TOPIC, "foxglove.FrameTransform",
                    encode_message(FOXGLOVE_SCHEMAS["foxglove.FrameTransform"]))
                m = r.message
                roll, pitch, heave = m.get("roll_deg"), m.get("pitch_deg"), m.get("heave_m")
                if ch.has_sinks() and all(isinstance(v, int | float)
                                          for v in (roll, pitch, heave)):
                    self._send(ch, frame_transform(r.log_time_ns, roll, pitch,  # type: ignore[arg-type]
                                                   self._heading_deg, heave),  # type: ignore[arg-type]
                               r.log_time_ns)
            if not wanted(self.topics, topic):
                continue
            ch = self._channels.get(topic) or self._channel(
                topic, r.schema, schema_data(r.schema, self._bodies))
            self._send(ch, r.message, r.log_time_ns)
        return True

    def adopt_schema(self, name: str, body: Mapping[str, Any] | None) -> None:
        """Advertise schema ``name`` with ``body`` (the first given is kept; None ignored)
        rather than this process's own: replay's topics copied through, as their input has
        them (:meth:`gateway.recording.RecordFile.adopt_schema`)."""
        if body is not None:
            self._bodies.setdefault(name, body)

    # -- life ------------------------------------------------------------------------------

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        sdk_log = logging.getLogger("foxglove")
        if sdk_log.level == logging.NOTSET:
            # the SDK's own info lines name its internal port, not the one to open: warnings only
            sdk_log.setLevel(logging.WARNING)
        self._context = foxglove.Context()
        # the SDK on an ephemeral loopback port: only the relay connects to it
        self._sdk = foxglove.start_server(name=SERVER_NAME, host="127.0.0.1", port=0,
                                          context=self._context,
                                          message_backlog_size=max(1024, self.queue_size))
        try:
            try:
                self.server = await loop.create_server(lambda: _Viewer(self), self.bind,
                                                       self.port)
            except OSError as e:
                if not (self.any_port_if_busy and e.errno == errno.EADDRINUSE and self.port):
                    raise
                log.warning("foxglove: port %d in use; serving on a free one", self.port)
                self.server = await loop.create_server(lambda: _Viewer(self), self.bind, 0)
        except BaseException:
            self._sdk.stop()
            self._sdk = None
            raise
        self.port = self.server.sockets[0].getsockname()[1]
        log.info("foxglove: serving on %s (open it in Foxglove: Open connection, Foxglove "
                 "WebSocket)", self.url)

    def stats(self) -> dict[str, object]:
        """Totals, and per connected viewer (``host:port``) data messages sent and dropped."""
        return self._viewers.stats(self.sent, self.dropped,
                                   disconnected_slow=self.disconnected_slow,
                                   channels=len(self._channels))

    async def close(self) -> None:
        """Stop listening, give the viewers what is pending, close every connection within about
        :data:`CLOSE_GRACE_S` whatever the viewers do, and stop the SDK's server."""
        if self.server is not None:
            self.server.close()
        for t in list(self._tasks):
            t.cancel()
        if self._sdk is not None:
            # first: its Close frames reach the viewers through the relay, and each upstream it
            # closes closes its viewer once what is buffered is sent (no reset, no SDK error)
            self._sdk.stop()  # returns within milliseconds, whatever its clients do
            self._sdk = None
        await self._viewers.grace_then_abort(self.server, _Viewer.abort, CLOSE_GRACE_S)
        self._context = None
        self._channels.clear()
        self._viewers.clear()


class ThreadedFoxglove:
    """A :class:`FoxgloveOutput` on an event loop of its own thread, for a caller without a loop
    (``gateway replay --speed X --foxglove PORT``): :meth:`offer` from any thread hands the
    batch over and returns at once.

    Parameters
    ----------
    max_pending : int
        Batches handed over and not yet taken by the output's loop; past it a batch is dropped
        and counted in :attr:`dropped_batches` (a replay at full speed outruns any viewer).
    **kw
        The :class:`FoxgloveOutput` keyword arguments (``port``, ``bind``, ...).
    """

    def __init__(self, *, max_pending: int = 1000, **kw: Any) -> None:
        self.out = FoxgloveOutput(**kw)
        self.max_pending = max_pending
        self.dropped_batches = 0
        self._pending = 0
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="foxglove",
                                        daemon=True)

    def start(self) -> None:
        """Start the loop and the server; an ``OSError`` if the port cannot be had."""
        self._thread.start()
        try:
            asyncio.run_coroutine_threadsafe(self.out.start(), self._loop).result(timeout=10)
        except BaseException:
            self.close()
            raise

    def _take(self, batch: Sequence[Record]) -> None:
        self._pending -= 1
        self.out.offer(batch)

    def offer(self, batch: Sequence[Record]) -> bool:
        """Hand ``batch`` to the output's loop (dropped, counted, when it is behind)."""
        if self._pending >= self.max_pending:
            self.dropped_batches += 1
            return False
        self._pending += 1  # a benign race with _take: the bound is approximate
        self._loop.call_soon_threadsafe(self._take, list(batch))
        return True

    def adopt_schema(self, name: str, body: Mapping[str, Any] | None) -> None:
        """See :meth:`FoxgloveOutput.adopt_schema` (a dict write: safe from any thread)."""
        self.out.adopt_schema(name, body)

    def close(self) -> None:
        """Close the output (bounded, see :meth:`FoxgloveOutput.close`) and end the thread."""
        if self._thread.is_alive():
            with contextlib.suppress(Exception):
                asyncio.run_coroutine_threadsafe(self.out.close(), self._loop).result(timeout=5)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=5)
        if not self._thread.is_alive():
            self._loop.close()
