"""Newline-delimited JSON over TCP: one object per record, for any client that can read lines.

Each line is ``{"topic": ..., "log_time_ns": ..., "publish_time_ns": ..., "message": {...}}``
(bytes base64-encoded, as in the recordings). A client that reads too slowly loses lines, counted
per client, instead of slowing the gateway; what a client sends is read and ignored. At most
``max_clients`` clients are served at once (more are refused and counted), and a stop never waits
for a client: what cannot be delivered within :data:`CLOSE_GRACE_S` is abandoned. The server binds
to loopback unless an address is configured.

Cost: the records published during :data:`FLUSH_INTERVAL_S` are encoded once and handed to every
client's transport in one write; there is no task per client, so an idle client costs one
buffer-size check and one ``write`` per flush.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Sequence
from typing import cast

from gateway.outputs._clients import Backlog, ClientSet, accepted, wanted
from gateway.recording import encode_message
from gateway.samples import Record

log = logging.getLogger(__name__)

#: Clients served at once by one output unless configured otherwise.
MAX_CLIENTS = 64
#: Lines are collected for this long and then written to every client at once: one write per
#: client per interval instead of one per published batch (tens a second).
FLUSH_INTERVAL_S = 0.1
#: At close, how long clients get to take what is still buffered for them before their
#: connections are aborted.
CLOSE_GRACE_S = 0.25
#: The kernel send buffer of a client's socket (Linux reserves twice this).
SEND_BUFFER_BYTES = 256 * 1024


class _Client(asyncio.Protocol):
    """One connection. Lines handed to its transport and not yet taken by the kernel are the
    client's queue (its :class:`~gateway.outputs._clients.Backlog`)."""

    def __init__(self, out: TcpJsonOutput) -> None:
        self.out = out
        self.transport: asyncio.Transport | None = None
        self.peer = ""
        self.sent = 0
        self.dropped = 0
        self.ignored_bytes = 0
        self._backlog = Backlog()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # a stream transport (uvloop's do not derive from asyncio's classes)
        self.transport = cast(asyncio.Transport, transport)
        self.peer = accepted(self.transport, SEND_BUFFER_BYTES)
        self.out._clients.add(self, self.out.max_clients)

    def data_received(self, data: bytes) -> None:
        # read (so that the client's sends never fill our receive buffer) and ignored
        self.ignored_bytes += len(data)

    def eof_received(self) -> bool:
        # a client that shuts down its sending side (``nc -q``, a script's shutdown(SHUT_WR))
        # may still be reading: keep sending
        return True

    def connection_lost(self, exc: Exception | None) -> None:
        self.out._clients.lost(self)

    def waiting(self) -> int:
        """Lines written to the transport that the kernel has not taken yet."""
        assert self.transport is not None
        return self._backlog.waiting(self.transport.get_write_buffer_size())

    def abort(self) -> None:
        """End the connection at once, whatever is still buffered for it."""
        assert self.transport is not None
        self.transport.abort()

    def write(self, chunk: bytes, lines: int) -> None:
        assert self.transport is not None
        self.transport.write(chunk)
        self._backlog.wrote(len(chunk), lines)
        self.sent += lines


class TcpJsonOutput:
    """A TCP server streaming records as JSON lines.

    Parameters
    ----------
    port : int
        0 picks a free port (see :attr:`port` after :meth:`start`).
    bind : str
        Address to listen on; loopback by default.
    topics : sequence of str, optional
        Topic prefixes to send (default: everything except ``/raw/``).
    queue_size : int
        Lines buffered per client before new lines are dropped for that client.
    max_clients : int
        Clients served at once; a connection beyond them is closed at once and counted in
        ``refused``.

    Notes
    -----
    :meth:`offer` must be called on the event loop's thread (the record bus publishes there).
    """

    def __init__(self, port: int, *, bind: str = "127.0.0.1",
                 topics: Sequence[str] | None = None, queue_size: int = 2000,
                 max_clients: int = MAX_CLIENTS) -> None:
        self.port = port
        self.bind = bind
        self.topics = tuple(topics) if topics else None
        self.queue_size = max(1, queue_size)
        self.max_clients = max(1, max_clients)
        self.server: asyncio.Server | None = None
        self.sent = 0
        self.dropped = 0
        self._clients: ClientSet[_Client] = ClientSet(log, "tcp_json", "client", "lines")
        self._pending: list[bytes] = []
        self._timer: asyncio.TimerHandle | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    @property
    def clients(self) -> set[_Client]:
        """The clients connected now."""
        return self._clients.members

    @property
    def refused(self) -> int:
        """Connections refused, past :attr:`max_clients`."""
        return self._clients.refused

    # -- records ------------------------------------------------------------------------------

    def offer(self, batch: Sequence[Record]) -> bool:
        if not self.clients:
            return True
        lines = [encode_message({"topic": r.topic, "log_time_ns": r.log_time_ns,
                                 "publish_time_ns": r.publish_time_ns,
                                 "message": r.message}) + b"\n"
                 for r in batch if wanted(self.topics, r.topic)]
        if not lines:
            return True
        room = self.queue_size - len(self._pending)
        if room < len(lines):
            # more than a client may have waiting, within one interval: dropped for everyone
            lost = len(lines) - max(room, 0)
            for c in self.clients:
                c.dropped += lost
            self.dropped += lost * len(self.clients)
            lines = lines[:max(room, 0)]
        self._pending += lines
        if self._timer is None and self._loop is not None:
            self._timer = self._loop.call_later(FLUSH_INTERVAL_S, self._flush)
        return True

    def _flush(self) -> None:
        self._timer = None
        lines, self._pending = self._pending, []
        if not lines or not self.clients:
            return
        chunk = b"".join(lines)
        n = len(lines)
        for c in list(self.clients):  # a write can lose the connection (and change the set)
            assert c.transport is not None
            if c.transport.is_closing():
                continue  # gone; connection_lost() is on its way
            room = self.queue_size - c.waiting()
            if room >= n:
                c.write(chunk, n)
                self.sent += n
                continue
            if room > 0:
                c.write(b"".join(lines[:room]), room)
                self.sent += room
            lost = n - max(room, 0)
            c.dropped += lost
            self.dropped += lost

    # -- life ---------------------------------------------------------------------------------

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self.server = await self._loop.create_server(lambda: _Client(self), self.bind,
                                                     self.port)
        self.port = self.server.sockets[0].getsockname()[1]
        log.info("tcp_json: serving on %s:%d", self.bind, self.port)

    def stats(self) -> dict[str, object]:
        """Totals, and per connected client (``host:port``) lines sent and dropped."""
        return self._clients.stats(self.sent, self.dropped)

    async def close(self) -> None:
        """Stop listening, give the clients what is pending, and close every connection within
        about :data:`CLOSE_GRACE_S` whatever the clients do."""
        if self._timer is not None:
            self._timer.cancel()
        self._flush()
        if self.server is not None:
            self.server.close()
        for c in list(self.clients):
            assert c.transport is not None
            c.transport.close()  # sends what is buffered, then closes
        await self._clients.grace_then_abort(self.server, _Client.abort, CLOSE_GRACE_S)
        self._clients.clear()

