"""The Foxglove output of a real ``gateway run`` on the simulator's ports, seen by real WebSocket
clients speaking the Foxglove protocol: the advertised channels carry the recording's schemas,
the messages decode to the recorded values, a viewer that never reads changes none of the
daemon's loss counters and does not hold up its stop, and the client cap refuses the extra ones.
"""

from __future__ import annotations

import asyncio
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import websockets
from mcap.reader import make_reader

from gateway.recording import iter_messages
from gateway.sim.runner import SimRunner, gateway_config_text
from gateway.sim.scenario import demo_scenario
from tests.gateway.outputs.foxglove_client import Viewer

pytestmark = pytest.mark.timeout(180)

CAP = 4


def _recorded_schemas(files: list[Path]) -> dict[str, tuple[str, bytes]]:
    """Topic -> (schema name, schema data) as the recorder wrote them."""
    out: dict[str, tuple[str, bytes]] = {}
    for f in files:
        with f.open("rb") as fh:
            summary = make_reader(fh).get_summary()
            assert summary is not None
            for ch in summary.channels.values():
                s = summary.schemas[ch.schema_id]
                out[ch.topic] = (s.name, s.data)
    return out


def _wait_for_url(log: Path, proc: subprocess.Popen[bytes], timeout_s: float = 60) -> str:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        m = re.search(r"foxglove: serving on (ws://\S+)", log.read_text())
        if m:
            return m.group(1)
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)
    raise AssertionError("no foxglove output started:\n" + log.read_text())


async def _view(url: str, seconds: float) -> tuple[list[Viewer], Viewer, int]:
    """Three readers and one viewer that never reads (subscribed to all, then silent), and
    how many more connections were refused."""
    readers = [await Viewer.connect(url) for _ in range(CAP - 1)]
    stalled = await Viewer.connect(url, max_queue=1, rcvbuf=4096)
    # the stalled one subscribes to what is advertised so far, then reads nothing more
    await stalled.pump(1.0)
    refused = 0
    for _ in range(2):
        try:
            extra = await Viewer.connect(url, open_timeout=10)
        except (websockets.InvalidHandshake, OSError, EOFError):
            refused += 1
        else:
            await extra.close()
    await asyncio.gather(*(v.pump(seconds) for v in readers))
    return readers, stalled, refused


def test_live_view_of_a_running_gateway(tmp_path: Path) -> None:
    sc = demo_scenario()
    runner = SimRunner(sc, tmp_path / "dev")
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(gateway_config_text(sc, tmp_path / "dev", str(tmp_path / "rec"))
                   + f'\n[[outputs]]\nkind = "foxglove"\nport = 0\nqueue_size = 20\n'
                     f"max_clients = {CAP}\n")
    log = tmp_path / "gateway.log"
    runner.start()
    try:
        with log.open("w") as logf:
            proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "run", "-c", str(cfg)],
                                    stdout=logf, stderr=subprocess.STDOUT)
        try:
            url = _wait_for_url(log, proc)
            readers, stalled, refused = asyncio.run(_view(url, 12.0))
        finally:
            t0 = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            rc = proc.wait(timeout=30)
            stop_s = time.monotonic() - t0
    finally:
        runner.stop()
    assert rc == 0, log.read_text()
    # the stalled viewer is still connected at the stop: it is aborted, not waited for (the
    # output's own close is bounded at 0.25 s; the whole stop closes the recording too)
    assert stop_s < 10.0, stop_s
    assert refused == 2
    files = sorted((tmp_path / "rec").glob("*.mcap"))
    schemas = _recorded_schemas(files)

    # the channels: every recorded topic the output serves, with the recorded schema
    chans = readers[0].topics()
    served = {t for t in schemas if not t.startswith("/raw/")} & set(chans)
    assert {"/nav/body_velocity", "/nav/motion_ref", "/gps/position", "/gateway/status"} <= served
    for topic in served:
        c = chans[topic]
        assert (c["schemaName"], c["schema"].encode()) == schemas[topic], topic
        assert (c["encoding"], c["schemaEncoding"]) == ("json", "jsonschema")
    assert not any(t.startswith("/raw/") for t in chans)
    assert chans["/foxglove/location"]["schemaName"] == "foxglove.LocationFix"
    assert chans["/foxglove/transform"]["schemaName"] == "foxglove.FrameTransform"

    # the messages: each one a reader got is the recorded one of its topic and log time
    recorded: dict[tuple[str, int], list[dict[str, object]]] = {}
    for m in iter_messages(files):
        recorded.setdefault((m.topic, m.log_time_ns), []).append(m.message)
    for v in readers:
        got = [(t, ts, msg) for t, ts, msg in v.messages if not t.startswith("/foxglove/")]
        assert len(got) > 500, len(got)
        for t, ts, msg in got:
            assert msg in recorded[(t, ts)], (t, ts)
        topics = {t for t, _, _ in v.messages}
        assert {"/nav/body_velocity", "/gps/position", "/foxglove/location",
                "/foxglove/transform"} <= topics
    # the location is the recorded position of that time
    for t, ts, fix in readers[0].messages:
        if t == "/foxglove/location":
            pos = recorded[("/gps/position", ts)][0]
            assert (fix["latitude"], fix["longitude"]) == (pos["lat_deg"], pos["lon_deg"])

    # the counters at the stop: the stalled viewer lost messages, counted for it alone; the
    # daemon lost nothing and never fell behind reading its sensors
    status = [m.message for m in iter_messages(files, ["/gateway/status"])][-1]
    out = status["outputs"]["0"]  # type: ignore[index]
    host, port = stalled.ws.local_address[:2]
    per = out["per_client"]
    assert per[f"{host}:{port}"]["dropped"] > 0, out
    readers_dropped = sum(c["dropped"] for p, c in per.items() if p != f"{host}:{port}")
    assert out["dropped"] == per[f"{host}:{port}"]["dropped"] + readers_dropped
    assert out["refused"] == 2 and out["clients"] == CAP, out
    for name, sub in status["bus"]["records"].items():  # type: ignore[index]
        assert sub["dropped"] == 0, (name, sub)
    for name, sub in status["bus"]["samples"].items():  # type: ignore[index]
        assert sub["dropped"] == 0, (name, sub)
    assert status["recorder"]["dropped"] == 0  # type: ignore[index]
    for name, s in status["sensors"].items():  # type: ignore[union-attr]
        assert s["gaps"] == 0 and not s["silent"], (name, s)
    assert json.dumps(out)  # JSON-ready as the recording has it
