"""Live outputs with real sockets on loopback: UDP NMEA (plain and IEC 61162-450), TCP JSON."""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
from pathlib import Path

from gateway.outputs.tcp_json import TcpJsonOutput
from gateway.outputs.udp_nmea import UdpNmeaOutput, _cks, sentences_for
from gateway.samples import Record

STATUS = Record("/gateway/status", "gateway.Status", 1, 1, {"sensors": {
    "gyro": {"connected": True, "frames": 120, "checksum_errors": 2, "last_frame_age_s": 0.1},
    "gps": {"connected": False, "frames": 0, "last_frame_age_s": None}}})
WAVES = Record("/waves/gps_velocity", "gateway.GpsWaves", 2, 2, {
    "hs_m": 1.234, "tp_s": 9.87, "dir_from_deg": 270.0, "rel_dir_deg": -45.5, "steady": True,
    "current_speed_m_s": 0.512, "current_dir_to_deg": 33.3})


def test_sentences_for_records() -> None:
    assert sentences_for(STATUS) == ["PGWST,gyro,A,120,2,0.1", "PGWST,gps,V,0,0,"]
    assert sentences_for(WAVES) == ["PGWWV,G,1.23,9.9,270.0,-45.5,A", "PGWCU,0.512,33.3"]
    assert sentences_for(Record("/raw/gyro", "gateway.Raw", 1, 1, {"data": b"x"})) == []


def _receiver() -> tuple[socket.socket, int]:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2)
    return rx, rx.getsockname()[1]


def test_udp_nmea_unicast_and_iec_framing() -> None:
    rx, port = _receiver()
    out = UdpNmeaOutput("127.0.0.1", port)
    out.offer([STATUS, WAVES])
    got = [rx.recv(2000) for _ in range(4)]
    body = "PGWST,gyro,A,120,2,0.1"
    assert got[0] == f"${body}*{_cks(body)}\r\n".encode()
    assert got[3].startswith(b"$PGWCU,0.512,33.3*")
    iec = UdpNmeaOutput("127.0.0.1", port, iec61162_450=True, source="GW0007")
    iec.offer([WAVES])
    d = rx.recv(2000)
    assert d.startswith(b"UdPbC\0\\s:GW0007,n:1*")
    tag = d[7:d.index(b"*")].decode()
    assert d[d.index(b"*") + 1:d.index(b"*") + 3].decode() == _cks(tag)
    assert b"\\$PGWWV,G,1.23" in d
    st = out.stats()
    assert (st["sent"], st["dropped"], st["unresolved"]) == (4, 0, 0)
    rx.close()


def test_tcp_json_clients_get_lines_and_slow_ones_drop() -> None:
    async def main() -> None:
        out = TcpJsonOutput(0, queue_size=5)
        await out.start()
        assert out.bind == "127.0.0.1"
        reader, writer = await asyncio.open_connection("127.0.0.1", out.port)
        for _ in range(50):
            if out.clients:
                break
            await asyncio.sleep(0.01)
        out.offer([STATUS, Record("/raw/gyro", "gateway.Raw", 3, 3, {"data": b"\x01"}), WAVES])
        lines = [json.loads(await asyncio.wait_for(reader.readline(), 2)) for _ in range(2)]
        assert [ln["topic"] for ln in lines] == ["/gateway/status", "/waves/gps_velocity"]
        assert lines[1]["message"]["hs_m"] == 1.234
        # a client that is not reading: at most queue_size lines wait for it, the rest drop
        out.offer([WAVES] * 20)
        assert out.dropped == 15
        writer.close()
        await out.close()

    asyncio.run(main())


def test_clients_receive_what_the_estimators_produced(tmp_path: Path) -> None:
    """The simulator's demo (offline, 700 s on DP) replayed through the synchronisation and both
    estimators into the real outputs: a UDP listener and a TCP client on loopback get the
    estimates as $PGWWV sentences and JSON lines."""
    from gateway.processing import processors_for
    from gateway.replay import replay
    from gateway.sim.offline import write_recording
    from gateway.sim.runner import gateway_config_text
    from gateway.sim.scenario import DEFAULT_RUN_DIR, demo_scenario

    sc = demo_scenario()
    sim = tmp_path / "sim.mcap"
    write_recording(sc, gateway_config_text(sc, DEFAULT_RUN_DIR, str(tmp_path)), sim, 700.0,
                    run_dir=DEFAULT_RUN_DIR)
    rx, port = _receiver()
    rx.settimeout(0.5)

    async def main() -> list[dict[str, object]]:
        udp = UdpNmeaOutput("127.0.0.1", port)
        tcp = TcpJsonOutput(0, topics=["/waves/"], queue_size=100_000)
        await tcp.start()
        reader, writer = await asyncio.open_connection("127.0.0.1", tcp.port)
        for _ in range(100):
            if tcp.clients:
                break
            await asyncio.sleep(0.01)

        loop = asyncio.get_running_loop()

        def both(batch):  # type: ignore[no-untyped-def]
            udp.offer(batch)
            loop.call_soon_threadsafe(tcp.offer, batch)  # the TCP output lives on its loop

        await asyncio.get_running_loop().run_in_executor(None, lambda: replay(
            [sim], None, processors_factory=processors_for, progress=False, on_records=both))
        lines = []
        while True:
            try:
                line = await asyncio.wait_for(reader.readline(), 2)
            except TimeoutError:
                break
            if not line:
                break
            lines.append(json.loads(line))
        writer.close()
        await tcp.close()
        await udp.close()
        return lines

    lines = asyncio.run(main())
    topics = {ln["topic"] for ln in lines}
    assert topics == {"/waves/motion_rao", "/waves/gps_velocity", "/waves/sea_state",
                      "/waves/lag_calibration"}, topics
    steady = [ln["message"] for ln in lines
              if ln["topic"] == "/waves/motion_rao" and ln["message"]["steady"]]
    # delivery, not accuracy (that is the estimators' tests): steady estimates with their values
    assert steady and isinstance(steady[-1]["hs_m"], float) and steady[-1]["hs_m"] > 0
    hs = steady[-1]["hs_m"]
    got = []
    with contextlib.suppress(TimeoutError):
        while True:
            got.append(rx.recv(2000))
    rx.close()
    assert any(d.startswith(f"$PGWWV,M,{hs:.2f},".encode()) for d in got)
    assert any(d.startswith(b"$PGWWV,G,") for d in got)
    assert any(d.startswith(b"$PGWWV,F,") for d in got)
    assert any(d.startswith(b"$PGWWS,") for d in got)
    assert any(d.startswith(b"$PGWCU,") for d in got)
