"""The UDP NMEA output given a host name: resolved once, off the event loop, never per datagram.

The resolver calls are observed with an audit hook (``socket.getaddrinfo``,
``socket.gethostbyname`` and ``socket.sendto`` are audit events): the real resolver and real
sockets on loopback run, nothing is replaced.
"""

from __future__ import annotations

import asyncio
import socket
import sys
import threading

import pytest

from gateway.outputs.udp_nmea import UdpNmeaOutput
from gateway.samples import Record

WAVES = Record("/waves/gps_velocity", "gateway.GpsWaves", 2, 2, {
    "hs_m": 1.234, "tp_s": 9.87, "dir_from_deg": 270.0, "rel_dir_deg": -45.5, "steady": True})

#: (event, thread id, args) while a test listens; None otherwise (an audit hook stays for the
#: life of the process: it must cost nothing after the test)
_events: list[tuple[str, int, tuple[object, ...]]] | None = None
_WATCHED = {"socket.getaddrinfo", "socket.gethostbyname", "socket.gethostbyname_ex",
            "socket.sendto"}


def _hook(event: str, args: tuple[object, ...]) -> None:
    if _events is not None and event in _WATCHED:
        _events.append((event, threading.get_ident(), args))


_hook_installed = False


def _listen() -> list[tuple[str, int, tuple[object, ...]]]:
    global _events, _hook_installed
    if not _hook_installed:
        sys.addaudithook(_hook)
        _hook_installed = True
    _events = []
    return _events


def _stop_listening() -> None:
    global _events
    _events = None


def test_a_host_name_is_resolved_off_the_loop_and_never_per_datagram() -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5)
    port = rx.getsockname()[1]

    async def main() -> int:
        loop_thread = threading.get_ident()
        events = _listen()
        out = UdpNmeaOutput("localhost", port)  # built on the loop, as the daemon does
        await out.start()
        for _ in range(50):
            out.offer([WAVES])
        await out.close()
        _stop_listening()
        on_loop = [e for e in events if e[1] == loop_thread and e[0] != "socket.sendto"]
        assert not on_loop, on_loop  # before: gethostbyname in __init__, getaddrinfo per send
        sends = [e[2] for e in events if e[0] == "socket.sendto"]
        assert len(sends) == 50
        assert all(a[1] == ("127.0.0.1", port) for a in sends), sends[:2]
        assert out.stats()["address"] == "127.0.0.1"
        return out.sent

    try:
        assert asyncio.run(main()) == 50
        got = [rx.recv(2000) for _ in range(50)]
    finally:
        _stop_listening()
        rx.close()
    assert all(d.startswith(b"$PGWWV,G,1.23,9.9,270.0,-45.5,A*") for d in got)


def test_a_name_that_does_not_exist_is_an_error_at_start() -> None:
    async def main() -> None:
        out = UdpNmeaOutput("no-such-host.invalid", 60001)
        try:
            with pytest.raises(socket.gaierror):
                await out.start()
        finally:
            await out.close()

    try:
        socket.getaddrinfo("no-such-host.invalid", 1)
    except socket.gaierror as e:
        if e.errno != socket.EAI_NONAME:
            pytest.skip(f"this host's resolver does not answer for .invalid ({e})")
    asyncio.run(main())


def test_datagrams_before_a_name_resolves_are_dropped_and_counted() -> None:
    # offer() before start(): what a slow resolver leaves the output in for a while
    out = UdpNmeaOutput("localhost", 60001)
    out.offer([WAVES, WAVES])
    st = out.stats()
    assert (st["sent"], st["dropped"], st["unresolved"], st["address"]) == (0, 2, 2, "")
    out.sock.close()
