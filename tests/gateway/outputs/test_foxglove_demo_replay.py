"""The Foxglove live view of ``gateway demo`` and of ``gateway replay --speed X --foxglove``, real
processes and a real WebSocket client; and the shipped layout (``config/foxglove/``), whose every
plotted path must name a topic and a field the gateway publishes."""

from __future__ import annotations

import asyncio
import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import websockets

from gateway.recording import SCHEMAS, iter_messages, schema_data
from gateway.sim.offline import write_recording
from gateway.sim.runner import gateway_config_text
from gateway.sim.scenario import DEFAULT_RUN_DIR, demo_scenario
from tests.gateway.outputs.foxglove_client import Viewer

pytestmark = pytest.mark.timeout(180)

ROOT = Path(__file__).resolve().parents[3]
LAYOUT = ROOT / "config" / "foxglove" / "gateway-layout.json"


def _url_from(stream: Any, pattern: str, timeout_s: float = 60) -> str:
    """Read lines of a child's pipe until one matches; its ``ws://`` address."""
    t_end = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < t_end:
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        m = re.search(pattern + r".*?(ws://[\w.:\[\]]+)", line)
        if m:
            return m.group(1)
    raise AssertionError("no address printed:\n" + "".join(seen))


async def _watch(url: str, seconds: float) -> Viewer:
    v = await Viewer.connect(url)
    try:
        await v.pump(seconds)
    except websockets.ConnectionClosed:  # the server goes away at the end
        return v
    raise AssertionError(f"still serving after {seconds} s")


def _decoded(path: Path) -> dict[tuple[str, int], list[dict[str, Any]]]:
    out: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for m in iter_messages(path):
        out.setdefault((m.topic, m.log_time_ns), []).append(m.message)
    return out


@pytest.fixture(scope="module")
def replayed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Viewer, Path]:
    """700 s of the demo simulated offline, replayed at 100x with the live view and ``-o``."""
    tmp = tmp_path_factory.mktemp("fox")
    sc = demo_scenario()
    sim = tmp / "sim.mcap"
    write_recording(sc, gateway_config_text(sc, DEFAULT_RUN_DIR, str(tmp)), sim, 700.0,
                    run_dir=DEFAULT_RUN_DIR)
    out = tmp / "replay.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "replay", str(sim), "-o",
                             str(out), "--speed", "100", "--foxglove", "127.0.0.1:0"],
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        url = _url_from(proc.stderr, "live view on")
        viewer = asyncio.run(_watch(url, 60.0))
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        assert proc.stderr is not None
        proc.stderr.close()
    return viewer, out


def test_replay_serves_the_replayed_records(replayed: tuple[Viewer, Path]) -> None:
    viewer, out = replayed
    recorded = _decoded(out)
    got = [(t, ts, m) for t, ts, m in viewer.messages if not t.startswith("/foxglove/")]
    topics = {t for t, _, _ in got}
    assert {"/nav/body_velocity", "/nav/motion_ref", "/waves/motion_rao",
            "/waves/gps_velocity", "/waves/sea_state"} <= topics, topics
    for t, ts, m in got:
        assert m in recorded[(t, ts)], (t, ts)
    chans = viewer.topics()
    for topic in topics:
        c = chans[topic]
        assert c["schema"].encode() == schema_data(c["schemaName"])
    assert any(t == "/foxglove/transform" for t, _, _ in viewer.messages)
    assert any(t == "/foxglove/location" for t, _, _ in viewer.messages)


def test_a_bad_foxglove_address_is_exit_2_naming_the_flag(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", "replay", str(tmp_path / "x.mcap"),
                        "--speed", "2", "--foxglove", "127.0.0.1:99999"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--foxglove" in r.stderr, r.stderr


def _fields(schema: dict[str, Any], path: list[str]) -> bool:
    """Whether a field path (``components[0].period_s`` split at dots) is in a JSON Schema."""
    node = schema
    for part in path:
        name = part.split("[")[0]
        props = node.get("properties", {})
        if name not in props:
            return False
        node = props[name]
        if "[" in part:
            node = node.get("items", {})
    return True


def test_every_plotted_path_is_a_published_field(replayed: tuple[Viewer, Path]) -> None:
    viewer, _ = replayed
    layout = json.loads(LAYOUT.read_text())
    chans = viewer.topics()
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert len(paths) >= 20
    for value in paths:
        topic, _, field = value.partition(".")
        assert topic in chans, value  # the demo's sensor names: gyro, gps, mru
        schema = SCHEMAS[chans[topic]["schemaName"]]
        assert _fields(schema, field.split(".")), value
    panels = {k.split("!")[0] for k in layout["configById"]}
    assert {"Plot", "map", "3D"} <= panels
    assert layout["configById"]["map!position"]["followTopic"] == "/foxglove/location"
    assert layout["configById"]["3D!hull"]["followTf"] == "hull"

    def leaves(node: Any) -> set[str]:
        return {node} if isinstance(node, str) else leaves(node["first"]) | leaves(
            node["second"])

    assert leaves(layout["layout"]) == set(layout["configById"])  # every panel placed once


def test_demo_serves_the_live_view_and_prints_its_address(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "demo", "--duration", "12",
                             "--foxglove-port", "0", "--recordings", str(tmp_path / "rec")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path)
    try:
        assert proc.stdout is not None
        url = _url_from(proc.stdout, "live view in Foxglove")
        viewer = asyncio.run(_watch(url, 60.0))
        rest = proc.stdout.read()
        assert proc.wait(timeout=60) == 0, rest
    finally:
        if proc.poll() is None:
            proc.kill()
        if proc.stdout is not None:
            proc.stdout.close()
    assert "recorded:" in rest  # the terminal view went on beside it
    chans = viewer.topics()
    assert {"/nav/body_velocity", "/truth/vessel", "/foxglove/transform"} <= set(chans), chans
    topics = {t for t, _, _ in viewer.messages}
    assert {"/nav/body_velocity", "/gyro/heading", "/foxglove/transform",
            "/foxglove/location"} <= topics, topics
    recorded = _decoded(sorted((tmp_path / "rec").glob("*.mcap"))[-1])
    body = [(ts, m) for t, ts, m in viewer.messages if t == "/nav/body_velocity"]
    assert body and all(m in recorded[("/nav/body_velocity", ts)] for ts, m in body)
