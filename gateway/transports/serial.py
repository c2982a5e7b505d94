"""Serial devices: a device path read straight from its file descriptor; other pyserial URLs
(``rfc2217://``, ``spy://``, ...) through pyserial-asyncio-fast.

pyserial configures the line (baud rate, raw mode); a device path is then read with
``loop.add_reader`` and one ``os.read`` per readiness, stamped before the read. pyserial's own
``read`` (a ``select`` loop in Python per call) cost the event loop more than framing, decoding
and recording together at the demo's load, where a byte-paced line is read 150-200 times a
second.

The path is reopened on every attempt, so a device that comes back behind the same symlink
(``/dev/serial/by-id/...``, or a simulator's stable link to a new pty) is picked up again. A
vanished device fails the read (EIO) or reports readiness with no data, which ends the session:
there is no EOF spin.
"""

from __future__ import annotations

import asyncio
import os

import serial
import serial_asyncio_fast

from gateway.transports.base import StreamProtocol, StreamTransport, wait_lost

_READ_SIZE = 65536


class SerialTransport(StreamTransport):
    """A serial device path or any pyserial URL."""

    async def _session(self, stop: asyncio.Event) -> str:
        if "://" in self.url:
            return await self._pyserial_session(stop)
        loop = asyncio.get_running_loop()
        try:
            port = serial.Serial(self.url, baudrate=self.baudrate, timeout=0)
        except (serial.SerialException, OSError, ValueError) as e:
            return str(e)
        lost: asyncio.Future[str] = loop.create_future()
        fd = port.fileno()
        on_data, mono = self.sink.on_data, self.mono_ns

        def readable() -> None:
            t = mono()  # the stamp, before the bytes are even read
            try:
                data = os.read(fd, _READ_SIZE)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                if not lost.done():
                    lost.set_result(f"{type(e).__name__}: {e}")
                return
            if not data:
                if not lost.done():
                    lost.set_result("device reports readiness to read but returned no data "
                                    "(disconnected?)")
                return
            on_data(data, t)

        try:
            os.set_blocking(fd, False)
            loop.add_reader(fd, readable)
        except (OSError, ValueError) as e:
            port.close()
            return str(e)
        target = os.path.realpath(self.url)
        self._connected(target if target != self.url else "opened")
        try:
            return await wait_lost(lost, stop)
        finally:
            loop.remove_reader(fd)
            port.close()

    async def _pyserial_session(self, stop: asyncio.Event) -> str:
        loop = asyncio.get_running_loop()
        proto: StreamProtocol | None = None

        def factory() -> StreamProtocol:
            nonlocal proto
            proto = StreamProtocol(self.sink, self.mono_ns)
            return proto

        try:
            transport, _ = await serial_asyncio_fast.create_serial_connection(
                loop, factory, self.url, baudrate=self.baudrate)
        except (serial.SerialException, OSError, ValueError) as e:
            return str(e)
        assert proto is not None
        self._connected(self.url)
        try:
            return await proto.wait_lost(stop)
        finally:
            transport.close()
