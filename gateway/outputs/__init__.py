"""Live outputs to other shipboard systems, each off unless configured (``[[outputs]]``).

An output is a subscriber of the record bus: it gets every record batch the pipelines, the
synchronisation and the estimators publish, keeps the topics it carries, and sends them on without
ever blocking the event loop (each client has a bounded queue; what does not fit is dropped and
counted, per client, in ``/gateway/status``), nor the stop (``close()`` is bounded in time whatever
the peers do). One row of :data:`OUTPUTS` adds a kind; each says how many clients it accepts
(``max_clients``, 0 for one that only sends), so the daemon sizes its open-file limit.

- ``udp_nmea``: NMEA 0183-style sentences in UDP datagrams, unicast, broadcast or multicast, with
  the IEC 61162-450 ``UdPbC`` header and tag block when ``iec61162_450 = true``.
- ``tcp_json``: newline-delimited JSON over TCP, one object per record, to at most
  ``max_clients`` clients at once.
- ``foxglove``: a Foxglove WebSocket server (``foxglove-sdk``) of the recorded topics with their
  recorded JSON schemas, the GPS position (``foxglove.LocationFix``) and the hull's attitude
  (``foxglove.FrameTransform``), behind a relay that bounds and counts per viewer.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from gateway.outputs.foxglove_ws import FoxgloveOutput
from gateway.outputs.tcp_json import TcpJsonOutput
from gateway.outputs.udp_nmea import UdpNmeaOutput

OUTPUTS: Mapping[str, Callable[..., Any]] = {
    "udp_nmea": UdpNmeaOutput,
    "tcp_json": TcpJsonOutput,
    "foxglove": FoxgloveOutput,
}

__all__ = ["OUTPUTS", "FoxgloveOutput", "TcpJsonOutput", "UdpNmeaOutput"]
