"""End to end on the simulator: its devices on real virtual serial ports, `gateway run` (a real
process) records, `gateway replay` of that recording reproduces the live run's derived topics
(the same values; the live run may have fewer at its edges), and two replays are byte-identical."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gateway.recording import iter_messages
from gateway.sim.runner import SimRunner, gateway_config_text
from gateway.sim.scenario import demo_scenario, underway_scenario
from tests.faults_common import validate_schemas
from tests.pipeline import run_gateway

pytestmark = pytest.mark.timeout(180)

DERIVED = ("/nav/", "/waves/")


def _derived(path: Path | list[Path]) -> dict[str, list[tuple[int, dict[str, object]]]]:
    out: dict[str, list[tuple[int, dict[str, object]]]] = {}
    for m in iter_messages(path):
        if m.topic.startswith(DERIVED):
            out.setdefault(m.topic, []).append((m.publish_time_ns, m.message))
    return out


def test_live_run_and_replay_agree(tmp_path: Path) -> None:
    sc = demo_scenario()
    runner = SimRunner(sc, tmp_path / "dev")
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(gateway_config_text(sc, tmp_path / "dev", str(tmp_path / "rec")))
    log = tmp_path / "gateway.log"
    files = run_gateway(runner, cfg, 12.0, tmp_path / "rec", log)
    live = _derived(files)
    assert len(live.get("/nav/body_velocity", [])) >= 30, (live.keys(), log.read_text())
    assert len(live.get("/nav/motion_ref", [])) >= 60
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    for out in (a, b):
        r = subprocess.run([sys.executable, "-m", "gateway.cli", "replay", *map(str, files),
                            "-o", str(out)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes()
    # every recorded message, live and replayed, validates against its channel's JSON schema
    assert validate_schemas([*files, a]) > 1000
    rep = _derived(a)
    for topic, msgs in live.items():
        got = dict(rep[topic])
        common = [(t, m) for t, m in msgs if t in got]
        # the live run may lose a few at its edges (stopped mid-epoch); nothing else differs
        assert len(common) >= len(msgs) - 3, topic
        for t, m in common:
            assert got[t] == m, (topic, t)


def test_under_way_live_run_and_replay_agree(tmp_path: Path) -> None:
    """Under way (issue 18) the motion-RAO estimates of the live run come back exactly in
    replay: each motion sample's heading and speed through the water come from the readings in
    force at its time, however the compass's, the log's and the MRU's frames interleaved."""
    sc = underway_scenario()
    runner = SimRunner(sc, tmp_path / "dev")
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(gateway_config_text(sc, tmp_path / "dev", str(tmp_path / "rec"))
                   + "\n[motion_rao]\nunderway = true\nn_fft = 128\nn_avg = 4\noverlap = 0.5\n"
                     "publish_period = 5\n")
    log = tmp_path / "gateway.log"
    files = run_gateway(runner, cfg, 55.0, tmp_path / "rec", log)
    live = _derived(files)["/waves/motion_rao"] if files else []
    assert len(live) >= 2, log.read_text()
    out = tmp_path / "replay.mcap"
    r = subprocess.run([sys.executable, "-m", "gateway.cli", "replay", *map(str, files),
                        "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rep = dict(_derived(out)["/waves/motion_rao"])
    for t, m in live:
        assert m["speed_source"] == "log" and abs(m["speed_m_s"] - 5.0) < 0.2, m  # type: ignore[operator]
        assert rep.get(t) == m, (t, m, rep.get(t))
