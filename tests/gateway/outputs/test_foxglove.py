"""The Foxglove output in-process, with real sockets on loopback and a real WebSocket client: the
frame conversion on known attitudes, channels with the recorded schemas, the relay's per-viewer
bound (a viewer that never reads loses data messages, counted, and does not hold up the stop), the
client cap, and the SDK's subprotocol."""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import Callable, Coroutine
from typing import Any

import pytest
import websockets
from websockets.typing import Subprotocol

from gateway.outputs.foxglove_frames import (
    frame_transform,
    hull_rotation_enu_flu,
    location_fix,
    quaternion_of,
)
from gateway.outputs.foxglove_ws import FoxgloveOutput
from gateway.recording import schema_data
from gateway.samples import Record
from tests.gateway.outputs.foxglove_client import SUBPROTOCOL, Viewer

OLD = Subprotocol("foxglove.websocket.v1")

pytestmark = pytest.mark.timeout(60)

LOOPS = pytest.mark.parametrize("loop_kind", ["asyncio", "uvloop"])


def _run(loop_kind: str, main: Callable[[], Coroutine[Any, Any, None]]) -> None:
    if loop_kind == "uvloop":
        uvloop = pytest.importorskip("uvloop")
        uvloop.run(main())
    else:
        asyncio.run(main())


def _col(m: tuple[tuple[float, float, float], ...], j: int) -> tuple[float, ...]:
    return tuple(m[i][j] for i in range(3))


def _rotate(q: tuple[float, float, float, float], v: tuple[float, float, float]
            ) -> tuple[float, float, float]:
    """``q v q*`` for a unit quaternion ``(x, y, z, w)``."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v; v' = v + w t + q_vec x t
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def _close(a: tuple[float, ...], b: tuple[float, ...], tol: float = 1e-9) -> bool:
    return all(abs(p - q) < tol for p, q in zip(a, b, strict=True))


def test_level_hull_heading_north_points_forward_north_left_west() -> None:
    r = hull_rotation_enu_flu(0.0, 0.0, 0.0)
    assert _close(_col(r, 0), (0.0, 1.0, 0.0))  # forward: north
    assert _close(_col(r, 1), (-1.0, 0.0, 0.0))  # left (port): west
    assert _close(_col(r, 2), (0.0, 0.0, 1.0))  # up


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 200.0, 359.0])
def test_heading_is_clockwise_from_north(heading_deg: float) -> None:
    fwd = _col(hull_rotation_enu_flu(0.0, 0.0, heading_deg), 0)
    h = math.radians(heading_deg)
    assert _close(fwd, (math.sin(h), math.cos(h), 0.0))  # east = sin, north = cos


def test_bow_up_pitch_and_starboard_down_roll_in_z_up() -> None:
    # pitch 10 deg bow up: the forward axis rises
    fwd = _col(hull_rotation_enu_flu(0.0, 10.0, 90.0), 0)
    assert _close(fwd, (math.cos(math.radians(10)), 0.0, math.sin(math.radians(10))))
    # roll 15 deg starboard down: the left (port) axis rises, heading east -> left is north
    left = _col(hull_rotation_enu_flu(15.0, 0.0, 90.0), 1)
    assert _close(left, (0.0, math.cos(math.radians(15)), math.sin(math.radians(15))))


def test_transform_quaternion_rotates_like_the_matrix() -> None:
    roll, pitch, heading = 4.0, -3.0, 123.0
    r = hull_rotation_enu_flu(roll, pitch, heading)
    msg = frame_transform(1_700_000_000_123_456_789, roll, pitch, heading, 0.4)
    q = tuple(msg["rotation"][k] for k in ("x", "y", "z", "w"))
    assert abs(sum(c * c for c in q) - 1.0) < 1e-12 and q[3] >= 0
    for j, axis in enumerate(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))):
        assert _close(_rotate(q, axis), _col(r, j), 1e-12)  # type: ignore[arg-type]
    assert msg["translation"] == {"x": 0.0, "y": 0.0, "z": -0.4}  # heave down -> z up
    assert msg["timestamp"] == {"sec": 1_700_000_000, "nsec": 123_456_789}
    assert (msg["parent_frame_id"], msg["child_frame_id"]) == ("world", "hull")


def test_quaternion_of_a_half_turn() -> None:
    # heading 270 (west) level: forward is -x; near 180 deg about z the trace is negative
    q = quaternion_of(hull_rotation_enu_flu(0.0, 0.0, 270.0))
    assert _close(_rotate(q, (1.0, 0.0, 0.0)), (-1.0, 0.0, 0.0))


def test_location_fix_from_a_position() -> None:
    fix = location_fix(5_000_000_001, {"lat_deg": 63.4, "lon_deg": 10.4, "alt_m": 12.5}, "gps")
    assert fix is not None
    assert (fix["latitude"], fix["longitude"], fix["altitude"]) == (63.4, 10.4, 12.5)
    assert fix["timestamp"] == {"sec": 5, "nsec": 1} and fix["frame_id"] == "gps"
    assert location_fix(1, {"lat_deg": float("nan"), "lon_deg": 1.0}, "gps") is None


POS = Record("/gps/position", "gateway.Position", 10, 10, {"lat_deg": 63.0, "lon_deg": 10.0})
BV = Record("/nav/body_velocity", "gateway.BodyVelocity", 11, 11,
            {"u_m_s": 1.5, "heading_deg": 90.0})
REF = Record("/nav/motion_ref", "gateway.MotionRef", 12, 12,
             {"heave_m": 0.25, "roll_deg": 2.0, "pitch_deg": -1.0})
RAW = Record("/raw/gps", "gateway.Raw", 13, 13, {"data": b"$GPGGA"})


async def _until(cond: object, what: str, timeout_s: float = 10.0) -> None:
    loop = asyncio.get_running_loop()
    t_end = loop.time() + timeout_s
    while not cond():  # type: ignore[operator]
        if loop.time() > t_end:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


@LOOPS
def test_channels_carry_the_recorded_schemas_and_messages(loop_kind: str) -> None:
    async def main() -> None:
        out = FoxgloveOutput(0)
        await out.start()
        try:
            out.offer([POS, BV, REF, RAW])  # advertises the channels; nobody subscribed yet
            v = await Viewer.connect(out.url)
            await v.pump(0.5)
            chans = v.topics()
            assert set(chans) == {"/gps/position", "/nav/body_velocity", "/nav/motion_ref",
                                  "/foxglove/location", "/foxglove/transform"}  # no /raw/
            for topic, rec in (("/gps/position", POS), ("/nav/body_velocity", BV)):
                c = chans[topic]
                assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == \
                    ("json", rec.schema, "jsonschema")
                assert c["schema"].encode() == schema_data(rec.schema)  # the recording's bytes
            assert chans["/foxglove/location"]["schemaName"] == "foxglove.LocationFix"
            assert chans["/foxglove/transform"]["schemaName"] == "foxglove.FrameTransform"
            out.offer([POS, BV, REF])
            await v.pump(0.5)
            got = {t: (ts, m) for t, ts, m in v.messages}
            assert got["/gps/position"] == (10, POS.message)
            assert got["/nav/body_velocity"] == (11, BV.message)
            assert got["/foxglove/location"][1]["latitude"] == 63.0
            tf = got["/foxglove/transform"][1]
            assert tf == json.loads(json.dumps(frame_transform(12, 2.0, -1.0, 90.0, 0.25)))
            st = out.stats()
            assert st["sent"] == 5 and st["dropped"] == 0 and st["clients"] == 1
            # a message past 64 KiB (the frame's 8-byte length) arrives whole, in order
            big = Record("/nav/body_velocity", "gateway.BodyVelocity", 20, 20,
                         {"pad": "y" * 100_000})
            out.offer([BV, big, BV])
            await v.pump(0.5)
            assert [ts for t, ts, _ in v.messages[-3:]] == [11, 20, 11]
            assert v.messages[-2][2] == big.message
            await v.close()
        finally:
            await out.close()

    _run(loop_kind, main)


@LOOPS
def test_a_viewer_that_never_reads_loses_counted_messages_and_never_delays_close(
        loop_kind: str) -> None:
    big = Record("/nav/body_velocity", "gateway.BodyVelocity", 5, 5, {"pad": "x" * 4000})

    async def main() -> None:
        out = FoxgloveOutput(0, queue_size=20)
        await out.start()
        try:
            out.offer([big])
            # max_queue=1: the client library stops reading its socket after one message
            stalled = await Viewer.connect(out.url, max_queue=1)
            await stalled.pump(0.3)
            assert "/nav/body_velocity" in stalled.topics()
            reader = await Viewer.connect(out.url)
            await reader.pump(0.3)
            t0 = time.perf_counter()
            for _ in range(40):
                for _ in range(50):
                    out.offer([big])
                await reader.pump(0.05)
            offer_s = time.perf_counter() - t0
            await reader.pump(1.0)
            per = out.stats()["per_client"]
            assert isinstance(per, dict)
            host, port = stalled.ws.local_address[:2]
            stalled_peer = f"{host}:{port}"
            assert per[stalled_peer]["sent"] < 2000 and per[stalled_peer]["dropped"] > 1000
            # the reader lost nothing it was sent... and got most of the 2000
            others = [c for p, c in per.items() if p != stalled_peer]
            assert len(others) == 1 and len(reader.messages) == others[0]["sent"]
            assert others[0]["sent"] + others[0]["dropped"] == 2000
            assert len(reader.messages) > 1000
            assert out.stats()["dropped"] == sum(c["dropped"] for c in per.values())
            assert offer_s < 20  # generous: 2000 offers of 4 kB, tens of ms
        finally:
            t0 = time.perf_counter()
            await out.close()
            assert time.perf_counter() - t0 < 1.0
        assert out.stats()["clients"] == 0

    _run(loop_kind, main)


def test_the_client_cap_refuses_and_counts_and_frees_a_place() -> None:
    async def main() -> None:
        out = FoxgloveOutput(0, max_clients=3)
        await out.start()
        try:
            viewers = [await Viewer.connect(out.url) for _ in range(3)]
            for _ in range(2):
                with pytest.raises((websockets.InvalidHandshake, OSError, EOFError)):
                    await Viewer.connect(out.url, open_timeout=5)
            assert out.stats()["refused"] == 2 and out.stats()["clients"] == 3
            await viewers[0].close()
            await _until(lambda: out.stats()["clients"] == 2, "a place freed")
            viewers[0] = await Viewer.connect(out.url)
            out.offer([BV])
            out.offer([BV])
            for v in viewers:
                await v.pump(0.5)
            out.offer([BV])
            for v in viewers:
                await v.pump(0.5)
            assert all(any(t == "/nav/body_velocity" for t, _, _ in v.messages) for v in viewers)
        finally:
            await out.close()

    asyncio.run(main())


def test_topics_pick_the_channels_and_the_view_topics_stay() -> None:
    async def main() -> None:
        out = FoxgloveOutput(0, topics=["/raw/"])
        await out.start()
        try:
            out.offer([POS, BV, REF, RAW])
            v = await Viewer.connect(out.url)
            await v.pump(0.5)
            assert set(v.topics()) == {"/raw/gps", "/foxglove/location", "/foxglove/transform"}
            out.offer([RAW])
            await v.pump(0.5)
            assert [m for t, _, m in v.messages] == [{"data": "JEdQR0dB"}]  # base64, as recorded
            await v.close()
        finally:
            await out.close()

    asyncio.run(main())


def test_the_old_subprotocol_alone_is_refused_by_the_sdk() -> None:
    """What the SDK speaks (docs/interfaces.md): ``foxglove.sdk.v1``, not
    ``foxglove.websocket.v1``; a client offering both gets the new one."""
    async def main() -> None:
        out = FoxgloveOutput(0)
        await out.start()
        try:
            with pytest.raises(websockets.InvalidStatus) as ei:
                await websockets.connect(out.url, subprotocols=[OLD])
            assert ei.value.response.status_code == 400
            ws = await websockets.connect(out.url, subprotocols=[OLD, Subprotocol(SUBPROTOCOL)])
            assert ws.subprotocol == "foxglove.sdk.v1"
            await ws.close()
        finally:
            await out.close()

    asyncio.run(main())


def test_a_port_in_use_is_an_oserror_at_start() -> None:
    async def main() -> None:
        a = FoxgloveOutput(0)
        await a.start()
        try:
            b = FoxgloveOutput(a.port)
            with pytest.raises(OSError):
                await b.start()
            await b.close()
            # the demo's way: a free port instead, served and reported by ``url``
            c = FoxgloveOutput(a.port)
            c.any_port_if_busy = True
            await c.start()
            try:
                assert c.port not in (0, a.port) and c.url.endswith(f":{c.port}")
                (await Viewer.connect(c.url)).ws.transport.abort()
            finally:
                await c.close()
        finally:
            await a.close()

    asyncio.run(main())


@LOOPS
def test_a_viewer_that_reads_nothing_is_cut_off_past_the_hard_limit(loop_kind: str) -> None:
    """With a queue too long to drop anything, the bytes a viewer does not read pile up in the
    relay: past HARD_LIMIT_BYTES its connection is aborted and counted
    (``disconnected_slow``), and a viewer that reads keeps its connection and everything."""
    from gateway.outputs.foxglove_ws import HARD_LIMIT_BYTES

    big = Record("/nav/body_velocity", "gateway.BodyVelocity", 5, 5, {"pad": "x" * 100_000})
    n = 2 * HARD_LIMIT_BYTES // 100_000  # twice the limit in data messages

    async def main() -> None:
        out = FoxgloveOutput(0, queue_size=1_000_000)
        await out.start()
        try:
            out.offer([big])
            stalled = await Viewer.connect(out.url, max_queue=1, rcvbuf=4096)
            await stalled.pump(0.3)
            reader = await Viewer.connect(out.url)
            await reader.pump(0.3)
            assert out.stats()["clients"] == 2
            for _ in range(n):
                out.offer([big])
                await reader.pump(0.01)
            await reader.pump(1.0)
            st = out.stats()
            assert st["disconnected_slow"] == 1, st
            assert st["clients"] == 1 and st["dropped"] == 0, st
            per = st["per_client"]
            assert isinstance(per, dict) and len(per) == 1
            (only,) = per.values()
            # every message offered after it subscribed (the first one only advertised)
            assert only["sent"] == len(reader.messages) == n
        finally:
            await out.close()

    _run(loop_kind, main)
