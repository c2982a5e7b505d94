"""What the outputs that serve clients share: the per-client backlog, the capped client set.

The TCP JSON output and the Foxglove relay both count a client's queue from its transport's
buffer size (:class:`Backlog`), admit at most ``max_clients`` clients and count the others
(:class:`ClientSet`), keep the topics they carry (:func:`wanted`), and never wait longer than a
grace for a client at close (:meth:`ClientSet.grace_then_abort`).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections import deque
from collections.abc import Callable
from typing import Generic, Protocol, TypeVar


def wanted(topics: tuple[str, ...] | None, topic: str) -> bool:
    """Whether an output configured with ``topics`` carries ``topic``.

    Parameters
    ----------
    topics : tuple of str or None
        Topic prefixes; None for everything except ``/raw/``.
    topic : str
        The record's topic.

    Returns
    -------
    bool
        True if ``topic`` starts with one of ``topics`` (or, with none, not with ``/raw/``).
    """
    if topics is None:
        return not topic.startswith("/raw/")
    return topic.startswith(topics)


def accepted(transport: asyncio.Transport, send_buffer_bytes: int) -> str:
    """A new connection's ``host:port``, its socket's kernel send buffer set to
    ``send_buffer_bytes``.

    Parameters
    ----------
    transport : asyncio.Transport
        The accepted connection's transport.
    send_buffer_bytes : int
        ``SO_SNDBUF`` for its socket (Linux reserves twice this).

    Returns
    -------
    str
        The peer, ``host:port`` (or whatever the transport names it, as a string).
    """
    peer = transport.get_extra_info("peername")
    sock = transport.get_extra_info("socket")
    if sock is not None:
        # the kernel's share of a client's backlog bounded too (autotuned, it reaches MBs)
        with contextlib.suppress(OSError, AttributeError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer_bytes)
    return f"{peer[0]}:{peer[1]}" if isinstance(peer, tuple) else str(peer)


class Backlog:
    """Messages handed to a transport that the kernel has not taken yet.

    What a transport holds is the client's queue: the marks remember where each write ends, so
    that the number of messages still waiting is known from ``get_write_buffer_size()`` without a
    task or a callback per write.
    """

    def __init__(self) -> None:
        self._written_bytes = 0
        self._marks: deque[tuple[int, int]] = deque()  # (end offset in _written_bytes, messages)
        self._waiting = 0

    def wrote(self, nbytes: int, messages: int) -> None:
        """Account for ``nbytes`` handed to the transport, ending ``messages`` messages (0 for
        bytes that are no message, such as a handshake or a control frame)."""
        self._written_bytes += nbytes
        if messages:
            self._marks.append((self._written_bytes, messages))
            self._waiting += messages

    def waiting(self, buffered_bytes: int) -> int:
        """Messages written and not taken, given the transport's ``get_write_buffer_size()``."""
        taken = self._written_bytes - buffered_bytes
        marks = self._marks
        while marks and marks[0][0] <= taken:
            self._waiting -= marks.popleft()[1]
        return self._waiting


class Client(Protocol):
    """What :class:`ClientSet` reads of a client."""

    transport: asyncio.Transport | None
    peer: str
    sent: int
    dropped: int


C = TypeVar("C", bound=Client)


class ClientSet(Generic[C]):
    """The clients an output serves, at most a cap of them, with the refusals counted.

    Parameters
    ----------
    log : logging.Logger
        The output's logger: its connection lines are logged there.
    kind : str
        The output's name in those lines (``tcp_json``).
    noun : str
        What a client is called in them (``client``).
    unit : str
        What is counted as sent to it, plural (``lines``).
    """

    def __init__(self, log: logging.Logger, kind: str, noun: str, unit: str) -> None:
        self.members: set[C] = set()
        self.refused = 0
        #: set while no client is connected: what a close waits for
        self.all_gone = asyncio.Event()
        self.all_gone.set()
        self._log = log
        self._refused_fmt = f"{kind}: %d {noun}s already; refused %s (%d refused so far)"
        self._connected_fmt = f"{kind}: {noun} %s connected"
        self._left_fmt = f"{kind}: {noun} %s left (%d {unit} sent, %d dropped)"

    def add(self, c: C, cap: int) -> bool:
        """Admit ``c`` if fewer than ``cap`` clients are connected; else count the refusal, log
        the first and every thousandth, and abort its connection.

        Parameters
        ----------
        c : C
            The client, its transport connected.
        cap : int
            The clients admitted at most; 0 refuses every one.

        Returns
        -------
        bool
            True if ``c`` was admitted.
        """
        assert c.transport is not None
        if len(self.members) >= cap:
            self.refused += 1
            if self.refused == 1 or self.refused % 1000 == 0:
                self._log.warning(self._refused_fmt, len(self.members), c.peer, self.refused)
            c.transport.abort()  # the descriptor is freed at once, nothing was sent
            return False
        self.members.add(c)
        self.all_gone.clear()
        self._log.info(self._connected_fmt, c.peer)
        return True

    def lost(self, c: C) -> bool:
        """Forget ``c``, whose connection is lost, and log it; False if it was not admitted."""
        if c not in self.members:
            return False
        self.members.discard(c)
        if not self.members:
            self.all_gone.set()
        self._log.info(self._left_fmt, c.peer, c.sent, c.dropped)
        return True

    def stats(self, sent: int, dropped: int, **extra: object) -> dict[str, object]:
        """The status counters: ``clients``, ``sent``, ``dropped``, ``refused``, then ``extra``,
        then ``per_client`` (``host:port``: its ``sent`` and ``dropped``)."""
        return {"clients": len(self.members), "sent": sent, "dropped": dropped,
                "refused": self.refused, **extra,
                "per_client": {c.peer: {"sent": c.sent, "dropped": c.dropped}
                               for c in self.members}}

    async def grace_then_abort(self, server: asyncio.Server | None, abort: Callable[[C], None],
                               grace_s: float) -> None:
        """Wait up to ``grace_s`` for every client to leave, ``abort`` those still there, then
        wait up to ``grace_s`` for ``server`` to be closed.

        Parameters
        ----------
        server : asyncio.Server or None
            The output's server, already told to close.
        abort : callable
            Ends one client's connection at once.
        grace_s : float
            How long the clients get to take what is buffered for them, and the server to
            close.
        """
        if self.members:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.all_gone.wait(), grace_s)
        for c in list(self.members):
            # a client that does not read never lets its buffer drain: abandoned
            abort(c)
        if server is not None:
            with contextlib.suppress(Exception, TimeoutError):
                await asyncio.wait_for(server.wait_closed(), grace_s)

    def clear(self) -> None:
        """Forget every client (their connections ended)."""
        self.members.clear()
        self.all_gone.set()
