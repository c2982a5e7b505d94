"""Spans as tasks on a real local Ray instance (2 CPUs): outputs byte-identical to a serial
``gateway replay``, a corrupt file and a killed worker retried then reported without stopping
the rest, a rerun that runs only what is missing, the fleet table."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from gateway.fleet.plan import Span, find_recordings, plan_spans, probe_file, vessel_gaps_s
from gateway.fleet.table import ESTIMATE_SCHEMA, SOURCES, read_estimates, read_spans
from gateway.fleet.tasks import MANIFEST, load_manifest, reprocess
from gateway.recording import iter_messages
from tests.gateway.fleet.conftest import Fleet

GATEWAY = str(Path(sys.executable).with_name("gateway"))


def _plan(paths: list[Path]) -> list[Span]:
    infos = [probe_file(p) for p in find_recordings(paths)]
    return plan_spans(infos, vessel_gaps_s(infos))


@pytest.fixture(scope="module")
def junk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("junk") / "junk.mcap"
    p.write_bytes(b"\x89MCAP0\r\n" + os.urandom(5000))
    return p


@pytest.fixture(scope="module")
def first(fleet: Fleet, junk: Path, ray_local: Any,
          tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Span], Any, str]:
    """One run over the fleet and a garbage file, the worker of a3's span killed every time."""
    outdir = tmp_path_factory.mktemp("out")
    spans = _plan([fleet.root, junk])
    log = io.StringIO()
    res = reprocess(spans, outdir, retries=1, stream=log, crash_hook="a3.mcap")
    return outdir, spans, res, log.getvalue()


def _by_files(spans: list[Span]) -> dict[tuple[str, ...], Span]:
    return {tuple(p.name for p in s.paths): s for s in spans}


def test_failures_are_reported_with_their_file_and_the_rest_is_done(
        first: tuple[Path, list[Span], Any, str]) -> None:
    outdir, spans, res, log = first
    by = _by_files(spans)
    assert set(by) == {("a1.mcap", "a2.mcap"), ("a3.mcap",), ("b1.mcap",), ("junk.mcap",)}
    assert {e["span_id"] for e in res.done} == {by["a1.mcap", "a2.mcap"].span_id,
                                                by["b1.mcap",].span_id}
    failed = {Path(e["files"][0]).name: e["errors"][0] for e in res.failed}
    assert set(failed) == {"a3.mcap", "junk.mcap"}
    assert "RecordingError" in failed["junk.mcap"]
    assert "died" in failed["a3.mcap"].lower() or "crash" in failed["a3.mcap"].lower()
    # the summary names the failed files
    assert "failed: junk.mcap" in log and "failed: a3.mcap (Alpha)" in log
    manifest = load_manifest(outdir)
    assert {e["status"] for e in manifest.values()} == {"done", "failed"}
    assert len(manifest) == 4
    # nothing half-written is left behind by the killed or the failed tasks
    assert not [p for p in outdir.rglob(".*") if p.name != MANIFEST]
    table = read_spans(outdir)
    assert sorted(table["status"].to_pylist()) == ["done", "done", "failed", "failed"]


def test_unsplit_spans_equal_a_serial_replay_byte_for_byte(
        first: tuple[Path, list[Span], Any, str], tmp_path: Path) -> None:
    outdir, spans, res, _log = first
    entry = {e["span_id"]: e for e in res.done}
    span = _by_files(spans)["a1.mcap", "a2.mcap"]
    serial = tmp_path / "serial.mcap"
    subprocess.run([GATEWAY, "replay", *map(str, span.paths), "-o", str(serial)], check=True,
                   capture_output=True, timeout=300)
    ours = outdir / entry[span.span_id]["output"]
    assert ours.read_bytes() == serial.read_bytes()


def test_the_fleet_table_holds_every_estimate(first: tuple[Path, list[Span], Any, str]) -> None:
    outdir, _spans, res, _log = first
    table = read_estimates(outdir)
    assert table.schema == ESTIMATE_SCHEMA
    assert set(table["vessel"].to_pylist()) == {"Alpha", "Bravo"}
    assert set(table["source"].to_pylist()) == set(SOURCES.values())
    for e in res.done:
        want = [(m.log_time_ns, SOURCES[m.topic], m.message.get("hs_m"))
                for m in iter_messages([outdir / e["output"]], list(SOURCES))]
        assert want and len(want) == e["estimates"]
        got = read_estimates(outdir, vessel=e["vessel"])
        got = got.filter(got["span_id"].to_numpy(zero_copy_only=False) == e["span_id"])
        rows = sorted(zip(got["t_utc_ns"].to_pylist(), got["source"].to_pylist(),
                          got["hs_m"].to_pylist(), strict=True))
        assert rows == sorted(want)
    sea = read_estimates(outdir, source="sea_state")
    assert sea.num_rows > 0 and None not in sea["sigma_hs_m"].to_pylist()
    motion = read_estimates(outdir, source="motion_rao")
    assert set(motion["sigma_hs_m"].to_pylist()) == {None}
    gps = read_estimates(outdir, source="gps_velocity")
    assert gps.num_rows > 0 and None not in gps["tp_s"].to_pylist()


def test_a_rerun_runs_only_what_is_missing(first: tuple[Path, list[Span], Any, str],
                                           ray_local: Any, tmp_path: Path) -> None:
    outdir, spans, res, _log = first
    by = _by_files(spans)
    b1 = next(e for e in res.done if e["span_id"] == by["b1.mcap",].span_id)
    (outdir / b1["output"]).unlink()
    before = (outdir / next(e for e in res.done if e is not b1)["output"]).stat().st_mtime_ns
    marker = tmp_path / "killed-once"
    again = reprocess(spans, outdir, retries=1, stream=io.StringIO(),
                      crash_hook=f"a3.mcap@{marker}")
    assert marker.exists()  # the first attempt was killed, the retry did it
    assert again.skipped == [by["a1.mcap", "a2.mcap"].span_id]
    assert {e["span_id"] for e in again.done} == {by["a3.mcap",].span_id, by["b1.mcap",].span_id}
    assert [Path(e["files"][0]).name for e in again.failed] == ["junk.mcap"]
    assert (outdir / b1["output"]).is_file()
    assert (outdir / next(e for e in res.done if e is not b1)["output"]).stat().st_mtime_ns \
        == before
    doc = json.loads((outdir / MANIFEST).read_text())
    assert sum(e["status"] == "done" for e in doc["spans"].values()) == 3
    third = reprocess(spans, outdir, retries=0, stream=io.StringIO())
    assert len(third.skipped) == 3 and not third.done and len(third.failed) == 1


def test_a_running_span_reports_its_progress_to_the_line(fleet: Fleet, ray_local: Any,
                                                         tmp_path: Path) -> None:
    """On a terminal the line moves before the span ends: the task's reports through the queue
    (a 1200 s span, several seconds of replay against a report a second)."""
    (span,) = _plan(list(fleet.alpha[:2]))
    log = io.StringIO()
    res = reprocess([span], tmp_path / "out", stream=log, show_progress=True)
    assert [e["progress_dropped"] for e in res.done] == [0]
    lines = [ln for ln in log.getvalue().split("\r") if ln.startswith("spans 0/1  ")]
    assert lines, log.getvalue()
    assert any(" 0 frames/s" not in ln and "ETA -" not in ln for ln in lines), lines


def test_one_config_for_all_equals_replay_with_that_config(fleet: Fleet, ray_local: Any,
                                                          tmp_path: Path) -> None:
    from gateway.recording import read_file_metadata

    conf = tmp_path / "ship.toml"
    conf.write_text(read_file_metadata(fleet.bravo)["gateway.config"]["toml"]
                    .replace('name = "Bravo"', 'name = "Bravo as configured"', 1))
    spans = _plan([fleet.bravo])
    outdir = tmp_path / "out"
    res = reprocess(spans, outdir, config_path=str(conf), retries=0, stream=io.StringIO())
    assert len(res.done) == 1, res.failed
    serial = tmp_path / "serial.mcap"
    subprocess.run([GATEWAY, "replay", str(fleet.bravo), "-c", str(conf), "-o", str(serial)],
                   check=True, capture_output=True, timeout=300)
    ours = outdir / res.done[0]["output"]
    assert ours.read_bytes() == serial.read_bytes()
    stored = read_file_metadata(ours)["gateway.config"]
    assert "Bravo as configured" in stored["toml"] and stored["path"] == str(conf)


def test_a_truncated_file_is_replayed_as_far_as_it_goes_and_reported(
        fleet: Fleet, ray_local: Any, tmp_path: Path) -> None:
    recs = tmp_path / "recs"
    recs.mkdir()
    data = fleet.bravo.read_bytes()
    (recs / "cut.mcap").write_bytes(data[: len(data) * 2 // 3])
    outdir = tmp_path / "out"
    res = reprocess(_plan([recs]), outdir, retries=0, stream=io.StringIO())
    assert len(res.done) == 1 and not res.failed
    entry = res.done[0]
    assert entry["frames"] > 0 and entry["estimates"] > 0
    assert any(e.startswith("truncated: cut.mcap") for e in entry["errors"])
    spans = read_spans(outdir).to_pylist()
    assert spans[0]["status"] == "done" and spans[0]["errors"] == entry["errors"]
