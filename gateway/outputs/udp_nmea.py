"""Estimates and status as NMEA 0183-style sentences over UDP (IEC 61162-450 framing optional).

There are no standard sentences for a sea state or for a gateway's health, so they go as
proprietary sentences with the manufacturer code ``GW`` (documented in the README):

- ``$PGWWV,<src>,<hs_m>,<tp_s>,<dir_from_deg>,<rel_dir_deg>,<A|V>`` a wave estimate, ``src`` = ``M``
  (motion RAO), ``G`` (GPS velocity) or ``F`` (the fused sea state, ``/waves/sea_state``); ``A`` =
  steady, ``V`` = not yet;
- ``$PGWWS,<sigma_hs_m>,<sigma_tp_s>,<sigma_dir_deg>,<w_motion>,<w_gps>,<A|V>`` after each ``F``
  sentence: its sigmas, the weights of the motion-RAO and GPS-velocity estimates in its Hs, and
  ``V`` while something stays ambiguous (``flags``), ``A`` otherwise;
- ``$PGWCU,<speed_m_s>,<dir_to_deg>`` the current over ground (GPS-velocity estimator);
- ``$PGWST,<sensor>,<A|V>,<frames>,<errors>,<age_s>`` one per sensor from ``/gateway/status``
  (``A`` connected and not silent).

With ``iec61162_450``, each datagram is ``UdPbC\\0`` + a tag block ``\\s:<source>,n:<count>*hh\\``
+ the sentence, as on an IEC 61162-450 network (multicast groups 239.192.0.1-64, port 60001..).
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import logging
import socket
from collections.abc import Mapping, Sequence

from drivers.nmea0183.framer import xor_checksum
from gateway.estimators.gps_velocity.results import accepted_fit
from gateway.samples import Record

log = logging.getLogger(__name__)


def _cks(body: str) -> str:
    """The ``hh`` of a sentence or tag block: the driver's checksum of what is sent (a character
    outside ASCII goes as ``?``, so it is checksummed as ``?``)."""
    return f"{xor_checksum(body.encode('ascii', 'replace')):02X}"


def _f(v: object, fmt: str) -> str:
    return format(v, fmt) if isinstance(v, int | float) and not isinstance(v, bool) else ""


#: The wave topics sent as ``PGWWV`` and their source letter
_WAVE_SOURCES = {"/waves/motion_rao": "M", "/waves/gps_velocity": "G", "/waves/sea_state": "F"}


def sentences_for(r: Record) -> list[str]:
    """The sentence bodies (between ``$`` and ``*``) a record is sent as; [] if none."""
    m = r.message
    if r.topic in _WAVE_SOURCES:
        src = _WAVE_SOURCES[r.topic]
        fit = accepted_fit(m) if src == "G" else None
        if fit is not None:
            # the GPS-velocity estimate's accepted directional fit: the figures the sea state
            # takes from it (else its Hs alone: eq. 9's components carry the rest)
            m = {**fit, "steady": m.get("steady", True), "current_speed_m_s":
                 m.get("current_speed_m_s"), "current_dir_to_deg": m.get("current_dir_to_deg")}
        out = [f"PGWWV,{src},{_f(m.get('hs_m'), '.2f')},{_f(m.get('tp_s'), '.1f')},"
               f"{_f(m.get('dir_from_deg'), '.1f')},{_f(m.get('rel_dir_deg'), '.1f')},"
               f"{'A' if m.get('steady', True) else 'V'}"]
        if src == "G" and "current_speed_m_s" in m:
            out.append(f"PGWCU,{_f(m.get('current_speed_m_s'), '.3f')},"
                       f"{_f(m.get('current_dir_to_deg'), '.1f')}")
        if src == "F":
            w = m.get("weights")
            hs_w = w.get("hs") if isinstance(w, Mapping) else None
            hs_w = hs_w if isinstance(hs_w, Mapping) else {}
            out.append(f"PGWWS,{_f(m.get('sigma_hs_m'), '.2f')},{_f(m.get('sigma_tp_s'), '.1f')},"
                       f"{_f(m.get('sigma_dir_deg'), '.1f')},"
                       f"{_f(hs_w.get('motion_rao', 0.0), '.2f')},"
                       f"{_f(hs_w.get('gps_velocity', 0.0), '.2f')},"
                       f"{'V' if m.get('ambiguous') else 'A'}")
        return out
    if r.topic == "/gateway/status":
        sensors = m.get("sensors")
        out = []
        if isinstance(sensors, Mapping):
            for name, s in sensors.items():
                if not isinstance(s, Mapping):
                    continue
                ok = s.get("connected") and not s.get("silent", False)
                errors = sum(int(s.get(k, 0) or 0) for k in
                             ("checksum_errors", "malformed", "too_long", "out_of_range"))
                out.append(f"PGWST,{name},{'A' if ok else 'V'},{s.get('frames', 0)},{errors},"
                           f"{_f(s.get('last_frame_age_s'), '.1f')}")
        return out
    return []


#: A host name is resolved again this often (s), in the background: a changed address is used
#: from then on, a failure keeps the last good one.
RESOLVE_EVERY_S = 300.0
#: Retry interval (s) while a host name has never resolved.
RESOLVE_RETRY_S = 5.0
#: How long :meth:`UdpNmeaOutput.start` waits for the first resolution (s) before the gateway
#: goes on without it (datagrams are then dropped and counted until the name resolves).
RESOLVE_WAIT_S = 2.0


class UdpNmeaOutput:
    """Sends the sentences of the records it is offered to ``address:port``.

    Parameters
    ----------
    address : str
        Destination: unicast, a broadcast address or a multicast group; an IPv4 address or a
        host name. A host name is resolved at :meth:`start` and every :data:`RESOLVE_EVERY_S`
        after, off the event loop; datagrams go to the resolved address, so a slow resolver
        never delays the loop. A name the resolver says does not exist at start is an error; a
        resolver that does not answer is not (the name is retried in the background).
    port : int
    iec61162_450 : bool
        Add the ``UdPbC`` header and a tag block with ``source`` and a line counter.
    source : str
        The tag block's source (``s:``), e.g. ``GW0001``.
    ttl : int
        Multicast TTL (1 keeps it on the local network).
    interface : str, optional
        Local address to send multicast from.
    """

    #: Connections it accepts: none (it only sends), so it needs no descriptors for clients.
    max_clients = 0

    def __init__(self, address: str, port: int, *, iec61162_450: bool = False,
                 source: str = "GW0001", ttl: int = 1, interface: str | None = None) -> None:
        self.address = address
        self.port = port
        self.iec = iec61162_450
        self.source = source
        self.ttl = ttl
        self.interface = interface
        self.sent = 0
        self.dropped = 0
        #: datagrams dropped because the host name had not resolved (yet)
        self.unresolved = 0
        self._n = 0
        #: where datagrams go: an (IPv4 address, port) pair, never a name
        self.dest: tuple[str, int] | None = None
        self._resolver: asyncio.Task[None] | None = None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        try:
            ip = ipaddress.IPv4Address(address)
        except ValueError:
            return  # a host name: resolved in start()
        self._use(ip)

    def _use(self, ip: ipaddress.IPv4Address) -> None:
        if ip.is_multicast:
            self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, self.ttl)
            self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            if self.interface:
                self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF,
                                     socket.inet_aton(self.interface))
        elif str(ip).endswith(".255"):
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        self.dest = (str(ip), self.port)

    async def _resolve(self) -> None:
        """Resolve :attr:`address` on the loop's resolver threads; raises OSError."""
        loop = asyncio.get_running_loop()
        infos = await loop.getaddrinfo(self.address, self.port, family=socket.AF_INET,
                                       type=socket.SOCK_DGRAM)
        ip = ipaddress.IPv4Address(infos[0][4][0])
        if self.dest is None or self.dest[0] != str(ip):
            log.info("udp_nmea: %s is %s", self.address, ip)
            self._use(ip)

    async def _resolve_loop(self, first: asyncio.Future[None]) -> None:
        failing = False
        while True:
            try:
                await self._resolve()
                failing = False
                delay = RESOLVE_EVERY_S
                if not first.done():
                    first.set_result(None)
            except OSError as e:
                if not first.done() and isinstance(e, socket.gaierror) and \
                        e.errno == socket.EAI_NONAME:
                    first.set_exception(e)  # no such name: start() reports it
                    return
                if not failing:
                    log.warning("udp_nmea: cannot resolve %s (%s); %s", self.address, e,
                                "keeping " + self.dest[0] if self.dest else
                                "its datagrams are dropped until it resolves")
                failing = True
                delay = RESOLVE_EVERY_S if self.dest else RESOLVE_RETRY_S
            await asyncio.sleep(delay)

    def datagram(self, body: str) -> bytes:
        line = f"${body}*{_cks(body)}\r\n"
        if not self.iec:
            return line.encode("ascii", "replace")
        self._n = self._n % 999 + 1
        tag = f"s:{self.source},n:{self._n}"
        return b"UdPbC\0" + f"\\{tag}*{_cks(tag)}\\{line}".encode("ascii", "replace")

    def offer(self, batch: Sequence[Record]) -> bool:
        dest = self.dest
        for r in batch:
            for body in sentences_for(r):
                if dest is None:
                    self.unresolved += 1
                    self.dropped += 1
                    continue
                try:
                    self.sock.sendto(self.datagram(body), dest)
                    self.sent += 1
                except OSError:
                    # a full socket buffer or an unreachable network must not stop the gateway
                    self.dropped += 1
        return True

    def stats(self) -> dict[str, object]:
        return {"sent": self.sent, "dropped": self.dropped, "unresolved": self.unresolved,
                "address": self.dest[0] if self.dest else ""}

    async def start(self) -> None:
        """Resolve a host name (waiting at most :data:`RESOLVE_WAIT_S`) and keep it resolved.

        Raises
        ------
        socket.gaierror
            The resolver says the name does not exist.
        """
        if self.dest is not None and self.address == self.dest[0]:
            return  # an address: nothing to resolve
        first: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._resolver = asyncio.create_task(self._resolve_loop(first),
                                             name=f"resolve-{self.address}")
        done, _ = await asyncio.wait({first}, timeout=RESOLVE_WAIT_S)
        if done:
            exc = first.exception()
            if exc is not None:
                raise exc
        else:
            first.cancel()  # from now on, a failure is retried like any later one
            log.warning("udp_nmea: %s has not resolved within %.0f s; going on without it "
                        "for now", self.address, RESOLVE_WAIT_S)

    async def close(self) -> None:
        if self._resolver is not None:
            self._resolver.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._resolver
        self.sock.close()
