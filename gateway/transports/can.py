"""CAN buses through python-can (SocketCAN on board, python-can's ``virtual`` bus in tests).

The bus is opened from the sensor's options the way python-can names them (``interface``,
``channel``, ``bitrate``) and read without ever blocking the event loop:

- a bus with a file descriptor (SocketCAN) is watched with ``loop.add_reader``; each readiness
  drains what the socket holds with ``recv(0)``;
- any other bus (``virtual``, vendor USB interfaces) is read by one thread blocking in
  ``recv(timeout)``, which hands the frames to the loop in batches (``call_soon_threadsafe``).

Each frame is stamped with ``time.monotonic_ns()`` the moment ``recv`` returns it, before anything
looks at it. python-can's ``msg.timestamp`` is on another clock (the kernel's or the adapter's) and
is never used as the receive time; the last one seen is kept in :attr:`CanTransport.last_device_ts`
for diagnostics only. Only extended (29-bit) data frames reach the sink's ``on_can``: standard,
remote and error frames are counted in :attr:`CanTransport.skipped`. The optional ``source`` option
becomes python-can filters on the identifier's low byte (in the kernel for SocketCAN), so a sensor
on a shared bus sees and records only its own device.

When the bus goes away (the adapter is unplugged: ENODEV / ENETDOWN from the socket, or any error
from ``recv``) the sink is told and the bus is reopened with the same capped backoff as the stream
transports.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import can

from gateway.transports.base import Backoff, StreamSink, StreamTransport, wait_lost

log = logging.getLogger(__name__)

__all__ = ["CanSink", "CanTransport", "source_filters"]

#: Frames handed from the reader thread to the loop per wake-up, at most.
_BATCH = 512
#: Seconds the reader thread blocks in recv before it looks at its stop flag.
_THREAD_POLL_S = 0.1


class CanSink(StreamSink, Protocol):
    """What a CAN transport feeds (a :class:`~gateway.pipeline.SensorPipeline`)."""

    def on_can(self, can_id: int, data: bytes, t_rx_mono_ns: int) -> None: ...


def source_filters(sources: object) -> list[dict[str, Any]] | None:
    """python-can filters passing only extended frames from these NMEA 2000 source addresses."""
    if sources is None:
        return None
    srcs = sources if isinstance(sources, list | tuple) else [sources]
    if not srcs:
        return None
    return [{"can_id": s, "can_mask": 0xFF, "extended": True} for s in srcs
            if isinstance(s, int)]


class CanTransport(StreamTransport):
    """Reads one CAN bus into a :class:`CanSink`; reopens it when it goes away.

    Parameters
    ----------
    options : Mapping
        The sensor's options: ``interface`` and ``channel`` (required), ``bitrate`` (default
        250000, NMEA 2000's), ``source`` (an address or a list of them, optional).
    sink : CanSink
        Receives the frames and the connect/disconnect events.
    bus_factory : callable, optional
        Builds the bus (``can.Bus`` by default; tests inject failures).
    """

    def __init__(self, options: Mapping[str, object], sink: CanSink, *, name: str = "",
                 backoff: Backoff | None = None,
                 mono_ns: Callable[[], int] = time.monotonic_ns,
                 bus_factory: Callable[..., Any] | None = None) -> None:
        self.interface = str(options["interface"])
        self.channel = str(options["channel"])
        bitrate = options.get("bitrate", 250000)
        self.bitrate = int(bitrate) if isinstance(bitrate, int | float | str) else 250000
        self.filters = source_filters(options.get("source"))
        super().__init__(f"{self.interface}:{self.channel}", self.bitrate, sink, name=name,
                         backoff=backoff, mono_ns=mono_ns)
        self.can_sink = sink
        self.bus_factory: Callable[..., Any] = bus_factory or can.Bus
        #: extended data frames delivered to the sink
        self.frames = 0
        #: standard, remote and error frames not delivered
        self.skipped = 0
        #: python-can's timestamp of the last frame (the adapter's or kernel's clock; diagnostics)
        self.last_device_ts: float | None = None
        self._queue: deque[tuple[Any, int]] = deque()
        self._scheduled = False

    def _open(self) -> Any:
        return self.bus_factory(interface=self.interface, channel=self.channel,
                                bitrate=self.bitrate, can_filters=self.filters)

    def _deliver(self, msg: Any, t: int) -> None:
        if msg.is_error_frame or msg.is_remote_frame or not msg.is_extended_id:
            self.skipped += 1
            return
        self.frames += 1
        self.last_device_ts = msg.timestamp
        self.can_sink.on_can(msg.arbitration_id, bytes(msg.data), t)

    def _drain(self) -> None:
        # Cleared before popping: a frame the thread appends from here on schedules a new drain.
        self._scheduled = False
        q = self._queue
        deliver = self._deliver
        while q:
            msg, t = q.popleft()
            deliver(msg, t)

    async def _session(self, stop: asyncio.Event) -> str:
        loop = asyncio.get_running_loop()
        try:
            # Opening can block (USB adapters, a slow driver): never on the loop.
            bus = await loop.run_in_executor(None, self._open)
        except Exception as e:  # CanInitializationError, OSError, ValueError, ImportError ...
            return f"{type(e).__name__}: {e}"
        lost: asyncio.Future[str] = loop.create_future()

        def gone(reason: str) -> None:
            if not lost.done():
                lost.set_result(reason)

        fd = -1
        with contextlib.suppress(NotImplementedError, AttributeError, OSError):
            fd = int(bus.fileno())
        quit_thread = threading.Event()
        thread: threading.Thread | None = None
        self._connected(f"{self.interface} {self.channel}"
                        + (f" @ {self.bitrate} bit/s" if self.interface != "socketcan" else ""))
        try:
            if fd >= 0:
                mono = self.mono_ns
                deliver = self._deliver

                def readable() -> None:
                    try:
                        for _ in range(_BATCH):
                            msg = bus.recv(0)
                            if msg is None:
                                return
                            deliver(msg, mono())
                    except Exception as e:  # the socket went (ENODEV, ENETDOWN ...)
                        with contextlib.suppress(Exception):
                            loop.remove_reader(fd)
                        gone(f"{type(e).__name__}: {e}")

                loop.add_reader(fd, readable)
            else:
                thread = threading.Thread(target=self._rx_thread,
                                          args=(bus, loop, quit_thread, gone),
                                          name=f"can-{self.name}", daemon=True)
                thread.start()
            return await wait_lost(lost, stop)
        finally:
            if fd >= 0:
                with contextlib.suppress(Exception):
                    loop.remove_reader(fd)
            if thread is not None:
                quit_thread.set()
                await loop.run_in_executor(None, thread.join, 2.0)
            self._drain()  # what the thread queued before it stopped
            with contextlib.suppress(Exception):
                bus.shutdown()

    def _rx_thread(self, bus: Any, loop: asyncio.AbstractEventLoop, quit_thread: threading.Event,
                   gone: Callable[[str], None]) -> None:
        mono = self.mono_ns
        q = self._queue
        while not quit_thread.is_set():
            try:
                msg = bus.recv(_THREAD_POLL_S)
            except Exception as e:
                with contextlib.suppress(RuntimeError):  # the loop is closed
                    loop.call_soon_threadsafe(gone, f"{type(e).__name__}: {e}")
                return
            if msg is None:
                continue
            q.append((msg, mono()))  # stamped the moment recv returned it
            if not self._scheduled:
                self._scheduled = True
                try:
                    loop.call_soon_threadsafe(self._drain)
                except RuntimeError:  # the loop is closed: nobody left to deliver to
                    return
