"""MAVLink links: pymavlink-style connection strings, and UDP datagrams into a stream sink.

:func:`parse_mavlink_url` reads the connection strings pymavlink users know (``mavutil`` itself is
never imported: its ``mavlink_connection`` blocks and reads clocks):

==========================  ==========================================================
``udpin:HOST:PORT``         bind HOST:PORT and read what arrives (``udp:`` is the same)
``udpout:HOST:PORT``        send to / read from a peer listening at HOST:PORT
``tcp:HOST:PORT``           connect (through the TCP stream transport)
``/dev/ttyACM0[,BAUD]``     a serial device (through the serial stream transport)
==========================  ==========================================================

:class:`UdpTransport` hands every datagram to the sink's ``on_data`` with the monotonic time it
was received, stamped before anything looks at it. MAVLink sends whole packets per datagram; the
driver frames them like any byte stream. The gateway only listens: it never sends MAVLink (a
heartbeat that looks like a ground station's, and then stops, would trip an autopilot's GCS
failsafe). For ``udpout:`` it sends a single empty datagram when it opens the socket, so that a
UDP server that learns its clients from what they send (mavlink-router, a companion's
``udpin``) starts sending to it.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gateway.transports.base import Backoff, StreamSink, StreamTransport, wait_lost

log = logging.getLogger(__name__)

__all__ = ["MavlinkEndpoint", "UdpTransport", "parse_mavlink_url"]

#: Baud rate of a serial MAVLink link when neither the URL nor the config gives one (mavutil's).
DEFAULT_SERIAL_BAUD = 115200


@dataclass(frozen=True, slots=True)
class MavlinkEndpoint:
    """A parsed connection string.

    Attributes
    ----------
    kind : {"udpin", "udpout", "tcp", "serial"}
    host, port : str, int
        For the network kinds.
    device : str
        For ``serial``: the device path or pyserial URL.
    baudrate : int
        For ``serial``: from ``DEVICE,BAUD``, else 0 (the caller's default applies).
    """

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baudrate: int = 0


def _host_port(rest: str, url: str, any_port: bool = False) -> tuple[str, int]:
    host, sep, port_s = rest.rpartition(":")
    lowest = 0 if any_port else 1
    if not sep or not port_s.isdigit() or not lowest <= int(port_s) < 65536:
        raise ValueError(f"bad MAVLink URL {url!r}: want KIND:HOST:PORT with a port "
                         f"{lowest}..65535")
    host = host.strip("[]") or "0.0.0.0"
    return host, int(port_s)


def parse_mavlink_url(url: str) -> MavlinkEndpoint:
    """Read a pymavlink-style connection string (see the module); ValueError when it is not one.

    Examples
    --------
    >>> parse_mavlink_url("udpin:0.0.0.0:14550")
    MavlinkEndpoint(kind='udpin', host='0.0.0.0', port=14550, device='', baudrate=0)
    >>> parse_mavlink_url("/dev/ttyACM0,57600").baudrate
    57600
    """
    u = url.strip()
    if not u:
        raise ValueError("empty MAVLink URL")
    scheme, sep, rest = u.partition(":")
    scheme = scheme.lower()
    if sep and scheme in ("udpin", "udp"):
        # Port 0: the OS picks one (tests; UdpTransport.local_address tells which).
        return MavlinkEndpoint("udpin", *_host_port(rest, url, any_port=True))
    if sep and scheme == "udpout":
        host, port = _host_port(rest, url)
        if host == "0.0.0.0":
            raise ValueError(f"bad MAVLink URL {url!r}: udpout needs the peer's address")
        return MavlinkEndpoint("udpout", host, port)
    if sep and scheme == "tcp":
        return MavlinkEndpoint("tcp", *_host_port(rest, url))
    if sep and scheme in ("tcpin", "udpbcast", "mcast", "wsserver", "ws", "wss"):
        raise ValueError(f"MAVLink URL {url!r}: '{scheme}:' is not supported; use udpin:, "
                         "udpout:, tcp: or a serial device")
    device, comma, baud_s = u.rpartition(",")
    if comma and baud_s.isdigit():
        return MavlinkEndpoint("serial", device=device, baudrate=int(baud_s))
    return MavlinkEndpoint("serial", device=u)


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, sink: StreamSink, mono_ns: Callable[[], int]) -> None:
        self.lost: asyncio.Future[str] = asyncio.get_running_loop().create_future()
        self._on_data = sink.on_data
        self._mono = mono_ns
        self.datagrams = 0
        self.errors = 0
        self.last_peer: Any = None

    def datagram_received(self, data: bytes, addr: Any) -> None:
        # The stamp is taken here, before anything looks at the bytes.
        t = self._mono()
        self.datagrams += 1
        self.last_peer = addr
        self._on_data(data, t)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable for udpout while the peer is down: not a reason to close.
        self.errors += 1

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.lost.done():
            self.lost.set_result(f"{type(exc).__name__}: {exc}" if exc else "closed")


class UdpTransport(StreamTransport):
    """``udpin:`` / ``udpout:`` datagrams into a :class:`StreamSink`; reopened when it fails.

    ``url`` is the connection string; ``baudrate`` is unused (kept for the transport signature).
    """

    def __init__(self, url: str, baudrate: int, sink: StreamSink, *, name: str = "",
                 backoff: Backoff | None = None,
                 mono_ns: Callable[[], int] = time.monotonic_ns) -> None:
        super().__init__(url, baudrate, sink, name=name, backoff=backoff, mono_ns=mono_ns)
        self.endpoint = parse_mavlink_url(url)
        if self.endpoint.kind not in ("udpin", "udpout"):
            raise ValueError(f"{url!r} is not a UDP MAVLink URL")
        self.datagrams = 0
        #: the bound local address, once open (the port the OS chose for port 0 ...)
        self.local_address: tuple[str, int] | None = None

    async def _session(self, stop: asyncio.Event) -> str:
        ep = self.endpoint
        loop = asyncio.get_running_loop()
        proto: _Datagrams | None = None

        def factory() -> _Datagrams:
            nonlocal proto
            proto = _Datagrams(self.sink, self.mono_ns)
            return proto

        try:
            if ep.kind == "udpin":
                transport, _ = await loop.create_datagram_endpoint(
                    factory, local_addr=(ep.host, ep.port))
            else:
                # Our own connected socket: asyncio's sendto drops empty datagrams.
                infos = await loop.getaddrinfo(ep.host, ep.port, type=socket.SOCK_DGRAM)
                family, _type, proto_no, _name, addr = infos[0]
                sock = socket.socket(family, socket.SOCK_DGRAM, proto_no)
                try:
                    sock.setblocking(False)
                    sock.connect(addr)
                    sock.send(b"")
                except OSError:
                    sock.close()
                    raise
                transport, _ = await loop.create_datagram_endpoint(factory, sock=sock)
        except OSError as e:
            return str(e) or type(e).__name__
        assert proto is not None
        sockname = transport.get_extra_info("sockname")
        self.local_address = (str(sockname[0]), int(sockname[1])) if sockname else None
        if ep.kind == "udpout":
            self._connected(f"to {ep.host}:{ep.port}")
        else:
            where = f"{self.local_address[0]}:{self.local_address[1]}" if self.local_address \
                else f"{ep.host}:{ep.port}"
            self._connected(f"listening on {where}")
        try:
            return await wait_lost(proto.lost, stop)
        finally:
            self.datagrams += proto.datagrams
            transport.close()
