"""Smoke test of ``benchmarks/bench_peers.py`` without the peers: its gateway part alone, a real
``gateway run`` fed over TCP, every sentence found in the MCAP and a CPU figure in the JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
N = 2000


def test_bench_peers_gateway_alone() -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_peers.py"), "--only", "gateway",
         "--n", str(N), "--repeats", "1", "--json"],
        cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    gw = summary["peers"]["gateway"]
    assert gw["ok"], r.stdout
    assert gw["sent"] == N + summary["warmup"]
    assert gw["received"]["raw records in the MCAP"] == gw["sent"], r.stdout
    assert gw["received"]["frames in the last status"] == gw["sent"], r.stdout
    assert gw["us_per_sentence"] > 0, r.stdout
    assert all(b > 0 for b in gw["busy_cpu_s"]), r.stdout
