"""Short bounded runs of the structure-aware fuzzers of ``benchmarks/`` (recordings, configs, RAO
files): no traceback, no hang, whatever the mutant; and the fuzzers' own machinery (a child that
raises, hangs, dies by a signal or allocates without bound is noticed).

The fuzzers run as they do by hand (``benchmarks/fuzz_*.py``), with fixed seeds and few mutants;
their JSON summary is read back. Longer runs: see the README.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
sys.path.insert(0, str(BENCH))

from _fuzz import EXIT_UNCAUGHT, run_forked  # noqa: E402

from tests.corpus import CORPUS  # noqa: E402

CORPUS_MSS = CORPUS / "mss"


def _fuzz(script: str, *args: str, timeout_s: float = 240) -> dict[str, Any]:
    r = subprocess.run([sys.executable, str(BENCH / script), "--json", "--timeout", "60", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=timeout_s)
    lines = r.stdout.strip().splitlines()
    assert lines and lines[-1].startswith("{"), r.stdout + r.stderr
    summary: dict[str, Any] = json.loads(lines[-1])
    # the crashing mutants, what was done to them and the last line of each traceback
    summary["log"] = "\n".join(lines[:-1])
    assert (r.returncode != 0) == bool(summary["crashes"] or summary["hangs"]), r.stdout
    return summary


def _assert_clean(s: dict[str, Any]) -> None:
    assert s["crashes"] == 0 and s["hangs"] == 0, s["log"]


def test_fuzz_recordings_bounded() -> None:
    s = _fuzz("fuzz_recordings.py", "--mutants", "40", "--seed", "7", "--seed-duration", "6",
              "--chunk-size", "8192")
    assert s["mutants"] == 40
    assert {"inspect", "replay", "api"} <= set(s["targets"])
    _assert_clean(s)


def test_fuzz_configs_bounded() -> None:
    s = _fuzz("fuzz_config.py", "--only", "config", "--mutants", "40", "--seed", "7")
    assert s["mutants"] == 40
    assert s["targets"]["check-config"]["runs"] >= 40  # and some at the bounds named
    _assert_clean(s)


@pytest.mark.skipif(not (CORPUS_MSS / "s175.re1").is_file(), reason="shared corpus not here")
def test_fuzz_rao_files_bounded() -> None:
    s = _fuzz("fuzz_config.py", "--only", "rao", "--mutants", "40", "--seed", "7")
    assert s["mutants"] == 40
    assert s["targets"]["load_rao"]["runs"] == 40
    _assert_clean(s)


# ---------------------------------------------------------------------------------------------
# The machinery: what counts as a crash or a hang is seen as one
# ---------------------------------------------------------------------------------------------


def _raises() -> int:
    raise ValueError("boom")


def _hangs() -> int:
    while True:
        time.sleep(1)


def _allocates() -> int:
    b = []
    while True:
        b.append(bytearray(64 * 1024 * 1024))


def _killed() -> int:
    os.kill(os.getpid(), signal.SIGSEGV)
    return 0


def test_forked_child_outcomes() -> None:
    o = run_forked(lambda: 2, timeout_s=30, mem_limit_mib=256)
    assert o.rc == 2 and not o.traceback and not o.crashed(frozenset({0, 2}))
    o = run_forked(_raises, timeout_s=30, mem_limit_mib=256)
    assert o.rc == EXIT_UNCAUGHT and o.traceback and "ValueError: boom" in o.stderr
    assert o.crashed(frozenset({0, 1, 2}))
    o = run_forked(_hangs, timeout_s=0.5, mem_limit_mib=256)
    assert o.hang and o.signal == signal.SIGKILL
    o = run_forked(_allocates, timeout_s=30, mem_limit_mib=256)
    assert o.traceback and "MemoryError" in o.stderr
    o = run_forked(_killed, timeout_s=30, mem_limit_mib=256)
    assert o.signal == signal.SIGSEGV and o.crashed(frozenset({0, 1, 2}))
