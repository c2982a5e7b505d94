"""What every stream transport shares: the sink it feeds, the reconnect backoff, the run loop."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

log = logging.getLogger(__name__)


class StreamSink(Protocol):
    """Receives what a transport reads. Called on the event loop; must not block."""

    def on_data(self, data: bytes, t_rx_mono_ns: int) -> None: ...

    def on_connect(self, t_mono_ns: int, detail: str) -> None: ...

    def on_disconnect(self, t_mono_ns: int, reason: str) -> None: ...


@dataclass(slots=True)
class Backoff:
    """Capped exponential backoff between reopen attempts.

    The cap is well under the two seconds a replugged device must take to come back; a failed
    ``open`` of a missing path costs microseconds, so a 0.5 s cap never spins the CPU.
    """

    initial_s: float = 0.05
    factor: float = 2.0
    cap_s: float = 0.5
    _next: float = 0.0

    def reset(self) -> None:
        self._next = self.initial_s

    def next(self) -> float:
        d = self._next or self.initial_s
        self._next = min(d * self.factor, self.cap_s)
        return d


class StreamTransport:
    """Base of the stream transports: ``run`` opens, reads until the device goes, and reopens.

    Subclasses implement :meth:`_session`, which opens the device, calls ``sink.on_connect`` and
    then feeds data until the device goes away (return or raise ``OSError``).
    """

    def __init__(self, url: str, baudrate: int, sink: StreamSink, *, name: str = "",
                 backoff: Backoff | None = None,
                 mono_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.url = url
        self.baudrate = baudrate
        self.sink = sink
        self.name = name or url
        self.backoff = backoff or Backoff()
        self.mono_ns = mono_ns
        self.connected = False
        self.open_failures = 0
        self._last_error = ""

    async def _session(self, stop: asyncio.Event) -> str:
        raise NotImplementedError

    async def run(self, stop: asyncio.Event) -> None:
        """Keep the device open until ``stop`` is set."""
        self.backoff.reset()
        while not stop.is_set():
            try:
                reason = await self._session(stop)
            except asyncio.CancelledError:
                raise
            except Exception as e:
                reason = f"{type(e).__name__}: {e}"
            if self.connected:
                self.connected = False
                self.sink.on_disconnect(self.mono_ns(), reason)
                self.backoff.reset()
                log.warning("%s: %s lost: %s", self.name, self.url, reason)
            else:
                self.open_failures += 1
                if reason != self._last_error:
                    log.warning("%s: cannot open %s: %s (retrying)", self.name, self.url, reason)
            self._last_error = reason
            if stop.is_set():
                break
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), timeout=self.backoff.next())

    def _connected(self, detail: str) -> None:
        self.connected = True
        self._last_error = ""
        self.sink.on_connect(self.mono_ns(), detail)
        log.info("%s: connected to %s (%s)", self.name, self.url, detail)


class StreamProtocol(asyncio.Protocol):
    """Feeds a sink from an asyncio transport; ``data_received`` is the stamping point."""

    def __init__(self, sink: StreamSink, mono_ns: Callable[[], int]) -> None:
        self.lost: asyncio.Future[str] = asyncio.get_running_loop().create_future()
        # Bound once: data_received is the hot path.
        self._on_data = sink.on_data
        self._mono = mono_ns

    def data_received(self, data: bytes) -> None:
        # The stamp is taken here, before anything looks at the bytes.
        self._on_data(data, self._mono())

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.lost.done():
            self.lost.set_result(f"{type(exc).__name__}: {exc}" if exc else "closed")

    def eof_received(self) -> bool | None:
        if not self.lost.done():
            self.lost.set_result("end of stream")
        return None

    async def wait_lost(self, stop: asyncio.Event) -> str:
        """Wait until the connection is lost (its reason) or ``stop`` is set ("stopped")."""
        return await wait_lost(self.lost, stop)


async def wait_lost(lost: asyncio.Future[str], stop: asyncio.Event) -> str:
    """Wait until ``lost`` has a reason (returned) or ``stop`` is set ("stopped")."""
    stopper = asyncio.ensure_future(stop.wait())
    waiting: set[asyncio.Future[Any]] = {lost, stopper}
    try:
        await asyncio.wait(waiting, return_when=asyncio.FIRST_COMPLETED)
    finally:
        stopper.cancel()
    return lost.result() if lost.done() else "stopped"
