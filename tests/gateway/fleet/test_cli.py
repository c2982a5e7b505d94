"""``gateway reprocess`` as a command: bad arguments (exit 2, nothing made), Ray missing (one
line naming the extra, exit 2), a real run and its rerun, the notebook API on its table; the
progress line and summary."""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gateway.api import open_fleet_spans, open_fleet_table
from gateway.fleet import MISSING_EXTRA
from gateway.fleet.progress import Progress
from tests.gateway.fleet.conftest import Fleet

CLI = [sys.executable, "-m", "gateway.cli", "reprocess"]


def _run(*args: str, env: dict[str, str] | None = None,
         timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0", **(env or {})})


@pytest.mark.parametrize(("args", "flag"), [
    (["--workers", "0"], "--workers"),
    (["--span-gap", "nan"], "--span-gap"),
    (["--span-gap", "-5"], "--span-gap"),
    (["--retries", "-1"], "--retries"),
    (["--vessel", " "], "--vessel"),
    (["--ray", ""], "--ray"),
    (["--split", "0"], "--split"),
    (["--split", "nan"], "--split"),
    (["--split", "1e6"], "--split"),
    (["--split", "1", "--warmup", "-1"], "--warmup"),
    (["--split", "1", "--warmup", "inf"], "--warmup"),
    (["--warmup", "60"], "--warmup"),
])
def test_bad_arguments_exit_2_naming_the_flag_before_anything_is_made(
        fleet: Fleet, tmp_path: Path, args: list[str], flag: str) -> None:
    out = tmp_path / "out"
    r = _run(str(fleet.bravo), "-o", str(out), *args)
    assert r.returncode == 2, r.stderr
    assert flag in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_an_output_that_is_a_file_exits_2(fleet: Fleet, tmp_path: Path) -> None:
    out = tmp_path / "file"
    out.write_text("x")
    r = _run(str(fleet.bravo), "-o", str(out))
    assert r.returncode == 2 and "not a directory" in r.stderr
    assert out.read_text() == "x"
    missing = tmp_path / "missing.mcap"
    r = _run(str(fleet.bravo), str(missing), "-o", str(tmp_path / "out"))
    assert r.returncode == 2 and f"{missing}: no such file" in r.stderr
    assert not (tmp_path / "out").exists()


def test_missing_ray_is_one_line_naming_the_extra(fleet: Fleet, tmp_path: Path) -> None:
    hide = tmp_path / "hide"
    hide.mkdir()
    (hide / "sitecustomize.py").write_text(
        "import sys\n"
        "class _Hide:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'ray' or name.startswith('ray.'):\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}')\n"
        "        return None\n"
        "sys.meta_path.insert(0, _Hide())\n")
    env = {"PYTHONPATH": os.pathsep.join([str(hide), os.environ.get("PYTHONPATH", "")])}
    probe = subprocess.run([sys.executable, "-c", "import ray"], capture_output=True, text=True,
                           env={**os.environ, **env}, timeout=60)
    assert probe.returncode != 0  # the hiding works
    out = tmp_path / "out"
    r = _run(str(fleet.bravo), "-o", str(out), env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == MISSING_EXTRA
    assert "pip install 'ship-sensor-gateway[fleet]'" in r.stderr
    assert not out.exists()


def test_a_run_and_its_rerun(fleet: Fleet, tmp_path: Path) -> None:
    recs = tmp_path / "recs"
    recs.mkdir()
    (recs / "b1.mcap").write_bytes(fleet.bravo.read_bytes())
    out = recs / "out"  # inside the directory searched: its own files are not taken as inputs
    r = _run(str(recs), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    # not a terminal: no progress line, only the summary
    assert "\r" not in r.stderr
    assert "reprocessed 1 span (0 already done), 0 failed" in r.stderr
    assert len(list((out / "Bravo").glob("*.mcap"))) == 1
    table = open_fleet_table(out)
    assert table.num_rows > 0 and set(table.column("vessel").to_pylist()) == {"Bravo"}
    spans = open_fleet_spans(out).to_pylist()
    assert [(s["vessel"], s["status"], [Path(f).name for f in s["files"]]) for s in spans] == [
        ("Bravo", "done", ["b1.mcap"])]
    assert spans[0]["frames"] > 0 and spans[0]["estimates"] == table.num_rows
    again = _run(str(recs), "-o", str(out))
    assert again.returncode == 0, again.stderr
    assert "reprocessed 0 spans (1 already done)" in again.stderr
    assert len(list((out / "Bravo").glob("*.mcap"))) == 1
    same = _run(str(out), "-o", str(out))
    assert same.returncode == 2 and "-o" in same.stderr


def test_progress_line_and_summary() -> None:
    buf = io.StringIO()
    p = Progress(buf, 2, 1000, show=True)
    p.span_finished(ok=True, frames=5000, size=250, recording_s=600.0)
    assert p.line().startswith("spans 1/2  ")
    assert "frames/s" in p.line() and "ETA 0:" in p.line()
    p.span_finished(ok=False, frames=0, size=750, recording_s=0.0)
    assert "spans 2/2, 1 failed" in p.line() and p.line().endswith("ETA 0:00:00")
    p.finish(["x.mcap (A): boom"])
    text = buf.getvalue()
    assert text.startswith("\r") and "\nreprocessed 1 span (0 already done), 1 failed" in text
    assert text.rstrip().endswith("failed: x.mcap (A): boom")
    quiet = io.StringIO()  # not a terminal
    q = Progress(quiet, 1, 10)
    q.span_finished(ok=True, frames=1, size=10, recording_s=1.0)
    q.finish([])
    assert "\r" not in quiet.getvalue() and quiet.getvalue().startswith("reprocessed 1 span")
    assert not math.isnan(p.frames)


def test_running_spans_move_the_line_and_their_result_replaces_their_reports() -> None:
    p = Progress(io.StringIO(), 2, 1000, show=True)
    assert "ETA -" in p.line() and "        0 frames/s" in p.line()
    p.span_progress("a", frames=4000, fraction=0.5, size=500, recording_s=300.0)
    assert p.line().startswith("spans 0/2  ") and "ETA -" not in p.line()
    assert "        0 frames/s" not in p.line() and "      0x real time" not in p.line()
    p.span_finished(ok=True, frames=8000, size=500, recording_s=600.0, span_id="a")
    p.span_progress("b", frames=0, fraction=0.0, size=500, recording_s=0.0)
    assert p.frames == 8000 and p.line().startswith("spans 1/2  ")
    p.span_finished(ok=True, frames=1, size=500, recording_s=1.0, span_id="b")
    p.finish([])
    assert "8001 frames" in p.stream.getvalue()  # type: ignore[attr-defined]


def test_interrupted_on_a_terminal_then_resumed(fleet: Fleet, tmp_path: Path) -> None:
    """Ctrl-C (SIGINT) once the first span is in the manifest: the manifest stays valid, the
    rerun runs exactly the spans it does not hold; on a terminal the progress line is drawn."""
    import json
    import pty
    import signal
    import time

    out = tmp_path / "out"
    master, slave = pty.openpty()
    proc = subprocess.Popen([*CLI, str(fleet.root), "-o", str(out), "--workers", "1",
                             "--retries", "0"], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=slave,
                            env={**os.environ, "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0"})
    os.close(slave)
    manifest = out / "manifest.json"
    done_at_kill: set[str] = set()
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if manifest.is_file():
                spans = json.loads(manifest.read_text())["spans"]
                done_at_kill = {k for k, v in spans.items() if v["status"] == "done"}
                if done_at_kill:
                    break
            time.sleep(0.05)
        assert done_at_kill, "no span finished"
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    shown = b"".join(chunks).decode(errors="replace")
    assert "\rspans 1/3" in shown and "frames/s" in shown and "ETA" in shown
    spans = json.loads(manifest.read_text())["spans"]  # still whole JSON after the stop
    done_after_stop = {k for k, v in spans.items() if v["status"] == "done"}
    assert done_at_kill <= done_after_stop
    assert rc == 130 and len(done_after_stop) < 3  # stopped midway
    again = _run(str(fleet.root), "-o", str(out), "--workers", "2")
    assert again.returncode == 0, again.stderr
    n_before = len(done_after_stop)
    assert f"({n_before} already done)" in again.stderr
    assert f"reprocessed {3 - n_before} span" in again.stderr
    final = json.loads(manifest.read_text())["spans"]
    assert len(final) == 3 and all(v["status"] == "done" for v in final.values())
    assert len(list(out.rglob("*.mcap"))) == 3
    assert not list(out.rglob("*.partial"))  # the interrupted span's were replaced, renamed
