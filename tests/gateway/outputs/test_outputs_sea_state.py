"""``/waves/sea_state`` on the live outputs (issue 19), real sockets on loopback: the UDP NMEA
``$PGWWV,F`` and ``$PGWWS`` sentences, and the TCP JSON output's default and prefix filters."""

from __future__ import annotations

import asyncio
import json
import socket

from gateway.estimators.sea_state import fuse_sea_state
from gateway.outputs.tcp_json import TcpJsonOutput
from gateway.outputs.udp_nmea import UdpNmeaOutput, _cks, sentences_for
from gateway.samples import Record
from tests.gateway.estimators.test_sea_state import _component, _gps, _motion


def _state() -> Record:
    st = fuse_sea_state(_motion(hs_m=2.0, tp_s=10.0, dir_from_deg=30.0, n_windows=4),
                        _gps((_component(period_s=10.5, amplitude_m=0.8, dir_from_deg=40.0),)))
    assert st is not None
    return Record("/waves/sea_state", "gateway.WavesSeaState", st.window_end_ns,
                  st.window_end_ns, st.to_message())


def test_the_sea_state_goes_as_pgwwv_f_and_its_sigmas_and_weights_as_pgwws() -> None:
    r = _state()
    m = r.message
    w = m["weights"]["hs"]
    assert sentences_for(r) == [
        f"PGWWV,F,{m['hs_m']:.2f},{m['tp_s']:.1f},{m['dir_from_deg']:.1f},"
        f"{m['rel_dir_deg']:.1f},A",
        f"PGWWS,{m['sigma_hs_m']:.2f},{m['sigma_tp_s']:.1f},{m['sigma_dir_deg']:.1f},"
        f"{w['motion_rao']:.2f},{w['gps_velocity']:.2f},A"]
    # a GPS-only sea state that stays ambiguous: weight 0 for the motion-RAO, V
    amb = dict(m, weights={"hs": {"gps_velocity": 1.0}}, ambiguous=True, steady=False)
    got = sentences_for(Record(r.topic, r.schema, 1, 1, amb))
    assert got[0].endswith(",V") and got[1].endswith(",0.00,1.00,V")
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2)
    out = UdpNmeaOutput("127.0.0.1", rx.getsockname()[1])
    out.offer([r])
    for body in sentences_for(r):
        assert rx.recv(2000) == f"${body}*{_cks(body)}\r\n".encode()
    rx.close()


def test_tcp_json_passes_the_sea_state_with_the_waves_prefix_and_by_default() -> None:
    r = _state()

    async def main() -> None:
        for topics in (None, ["/waves/"], ["/waves/sea_state"], ["/nav/"]):
            out = TcpJsonOutput(0, topics=topics)
            await out.start()
            reader, writer = await asyncio.open_connection("127.0.0.1", out.port)
            for _ in range(100):
                if out.clients:
                    break
                await asyncio.sleep(0.01)
            # a record every filter passes, after the sea state: the first line says whether
            # the sea state went out
            marker = Record("/nav/body_velocity" if topics == ["/nav/"] else "/waves/sea_state",
                            "gateway.BodyVelocity", 9, 9, {"u_m_s": 1.0})
            out.offer([r, marker])
            line = json.loads(await asyncio.wait_for(reader.readline(), 2))
            if topics == ["/nav/"]:
                assert line["topic"] == "/nav/body_velocity"
            else:
                assert line["topic"] == "/waves/sea_state"
                assert line["message"]["weights"] == r.message["weights"]
                assert line["log_time_ns"] == r.log_time_ns
            writer.close()
            await out.close()

    asyncio.run(main())


def test_the_gps_sentence_carries_its_accepted_fit() -> None:
    fit = {"hs_m": 2.4, "tp_s": 10.5, "dir_from_deg": 30.0, "rel_dir_deg": 160.0,
           "accepted": True}
    base = {"hs_m": 2.0, "components": [], "steady": True, "current_speed_m_s": 0.3,
            "current_dir_to_deg": 90.0}
    rec = Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", 1, 1, {**base, "fit": fit})
    assert sentences_for(rec)[:2] == ["PGWWV,G,2.40,10.5,30.0,160.0,A", "PGWCU,0.300,90.0"]
    for other in (None, {**fit, "accepted": False}):
        rec = Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", 1, 1,
                     {**base, "fit": other})
        assert sentences_for(rec)[0] == "PGWWV,G,2.00,,,,A"
