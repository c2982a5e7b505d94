"""Fixtures of the fleet tests: a small synthetic fleet from the offline simulator (session
scope), and a real local Ray instance with 2 CPUs (one per test module)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from gateway.sim.config_text import gateway_config_text
from gateway.sim.offline import DEFAULT_START_UTC_NS, write_recording
from gateway.sim.scenario import DEFAULT_RUN_DIR, DEMO_SCENARIO, DEMO_SCENARIO_PATH, parse_scenario

#: Seconds per simulated file (the brief: ``--duration 600``).
FILE_S = 600.0
DAY_NS = 86_400 * 10**9


def make_recording(out: Path, vessel: str, start_ns: int, seed: int,
                   duration_s: float = FILE_S) -> Path:
    """One offline-simulated recording of the demo scenario, its stored config naming
    ``vessel``, starting at ``start_ns``."""
    sc = parse_scenario(DEMO_SCENARIO.replace("seed = 20260101", f"seed = {seed}"),
                        "<demo scenario>", base=DEMO_SCENARIO_PATH.parent)
    text = gateway_config_text(sc, DEFAULT_RUN_DIR)
    old = f'name = "{sc.vessel.name}"'
    assert old in text
    text = text.replace(old, f'name = "{vessel}"', 1)
    write_recording(sc, text, out, duration_s, run_dir=DEFAULT_RUN_DIR, start_utc_ns=start_ns)
    return out


@dataclass(frozen=True)
class Fleet:
    """Alpha: two consecutive files (one span) and one a day later (a second span); Bravo: one
    file, in a directory of its own."""

    root: Path
    alpha: tuple[Path, Path, Path]
    bravo: Path


@pytest.fixture(scope="session")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Fleet:
    root = tmp_path_factory.mktemp("fleet")
    (root / "alpha").mkdir()
    (root / "bravo").mkdir()
    t0 = DEFAULT_START_UTC_NS
    step = int(FILE_S * 1e9)
    a1 = make_recording(root / "alpha" / "a1.mcap", "Alpha", t0, 1)
    a2 = make_recording(root / "alpha" / "a2.mcap", "Alpha", t0 + step, 2)
    a3 = make_recording(root / "alpha" / "a3.mcap", "Alpha", t0 + DAY_NS, 3)
    b1 = make_recording(root / "bravo" / "b1.mcap", "Bravo", t0, 4)
    return Fleet(root, (a1, a2, a3), b1)


@pytest.fixture(scope="module")
def ray_local() -> Iterator[object]:
    """A real local Ray instance with 2 CPUs for the module's tests; shut down after."""
    import ray
    os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False)
    try:
        yield ray
    finally:
        ray.shutdown()
