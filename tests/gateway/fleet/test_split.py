"""``gateway reprocess --split``: pieces of a long span at whole multiples of the piece length,
each replayed after a warm-up and kept to its own stretch; together they cover the span once,
the sensors' and the synchronisation's records equal a serial replay's, the first piece equals
it entirely; a real run on Ray and its rerun (bad values: ``test_cli``)."""

from __future__ import annotations

import collections
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gateway.fleet.plan import (
    SPLIT_MARGIN_S,
    FileInfo,
    Span,
    plan_run,
    plan_spans,
    probe_file,
    split_spans,
)
from gateway.fleet.table import read_estimates
from gateway.fleet.tasks import MANIFEST
from gateway.processing import processors_for
from gateway.recording import iter_messages
from gateway.replay import ReplayWindow, replay
from gateway.samples import Record
from tests.gateway.fleet.conftest import Fleet

H = 3600.0
S0 = 1_767_225_600  # a UTC midnight, s


def _hourly(n: int, vessel: str = "A", first_s: float = S0 + 1234.0) -> list[FileInfo]:
    return [FileInfo(Path(f"/x/{vessel}{i:03d}.mcap"), vessel, int((first_s + i * H) * 1e9),
                     int((first_s + (i + 1) * H - 0.1) * 1e9), 10, 0) for i in range(n)]


def test_pieces_cover_the_span_once_cut_at_utc_multiples_with_their_warm_up_files() -> None:
    files = _hourly(30)
    (span,) = plan_spans(files, 60.0)
    assert span.start_ns is not None and span.end_ns is not None
    pieces = split_spans([span], 10 * H, 3 * H)
    step = int(10 * H * 1e9)
    assert [p.start_ns for p in pieces][1:] == [p.end_ns for p in pieces][:-1]
    assert pieces[0].start_ns == span.start_ns and pieces[-1].end_ns == span.end_ns
    assert all((p.start_ns or 1) % step == 0 for p in pieces[1:])
    first, *middle, last = pieces
    assert first.window is not None and first.window.feed_from_ns is None
    assert last.window is not None and last.window.feed_until_ns is None
    for p in pieces:
        w = p.window
        assert w is not None and (w.emit_from_ns, w.emit_until_ns) == (
            None if p is first else p.start_ns, None if p is last else p.end_ns)
        lo = span.start_ns if w.feed_from_ns is None else w.feed_from_ns
        hi = span.end_ns + 1 if w.feed_until_ns is None else w.feed_until_ns
        assert lo is not None and hi is not None
        assert lo <= (p.start_ns or 0) and hi >= (p.end_ns or 0)
        want = [f for f in files if f.end_ns is not None and f.start_ns is not None
                and f.end_ns >= lo and f.start_ns < hi]
        assert list(p.files) == want
    for p in middle:
        assert p.window is not None
        assert p.window.feed_from_ns == (p.start_ns or 0) - int(3 * H * 1e9)
        assert p.window.feed_until_ns == (p.end_ns or 0) + int(SPLIT_MARGIN_S * 1e9)
    assert len({p.span_id for p in pieces}) == len(pieces)
    assert span.span_id not in {p.span_id for p in pieces}


def test_a_short_end_joins_the_next_piece_and_a_short_span_is_left_whole() -> None:
    (kept,) = plan_spans(_hourly(27, first_s=S0 + 100.0), 60.0)  # 6 h pieces: midnight + 6 k h
    (joined,) = plan_spans(_hourly(26, first_s=S0 + 100.0), 60.0)
    assert [(p.start_ns or 0) // 10**9 - S0 for p in split_spans([kept], 6 * H, H)][1:] == [
        int(6 * H), int(12 * H), int(18 * H), int(24 * H)]  # the last 3 h: half a piece, kept
    assert len(split_spans([joined], 6 * H, H)) == 4  # the last 2 h join the piece before
    (late,) = plan_spans(_hourly(20, first_s=S0 + 4 * H), 60.0)  # 2 h before the first cut
    assert (split_spans([late], 6 * H, H)[1].start_ns or 0) // 10**9 - S0 == int(12 * H)
    (short,) = plan_spans(_hourly(8), 60.0)
    assert split_spans([short], 6 * H, H) == [short]
    with pytest.raises(ValueError):
        split_spans([short], 0.0, H)


def test_piece_ids_are_stable_and_a_span_that_grows_changes_only_its_last_pieces() -> None:
    (span,) = plan_spans(_hourly(40), 60.0)
    (longer,) = plan_spans(_hourly(41), 60.0)
    a = [p.span_id for p in split_spans([span], 10 * H, 2 * H)]
    assert a == [p.span_id for p in split_spans([span], 10 * H, 2 * H)]
    b = [p.span_id for p in split_spans([longer], 10 * H, 2 * H)]
    assert a[:-1] == b[:-1] and a[-1] != b[-1]
    assert a != [p.span_id for p in split_spans([span], 10 * H, 1 * H)]


def test_window_bounds_must_be_in_order() -> None:
    with pytest.raises(ValueError):
        ReplayWindow(feed_from_ns=10, emit_from_ns=5)
    with pytest.raises(ValueError):
        ReplayWindow(feed_from_ns=10)  # a warm-up with nothing kept after it


def _records(paths: list[Path], window: ReplayWindow | None = None) -> list[Record]:
    out: list[Record] = []
    replay(paths, None, None, progress=False, processors_factory=processors_for,
           on_records=out.extend, window=window)
    return out


def _by_topic(recs: list[Record]) -> dict[str, list[tuple[int, object]]]:
    d: dict[str, list[tuple[int, object]]] = collections.defaultdict(list)
    for r in recs:
        d[r.topic].append((r.log_time_ns, r.message))
    return d


#: Need more warm-up than these pieces have (the GPS-velocity window is 512 s).
_LONG_WINDOW = {"/waves/gps_velocity", "/waves/lag_calibration"}


def test_pieces_replayed_together_equal_the_serial_replay_as_far_as_the_warm_up_reaches(
        fleet: Fleet) -> None:
    paths = list(fleet.alpha[:2])
    (span,) = plan_spans([probe_file(p) for p in paths], 60.0)
    pieces = split_spans([span], 300.0, 240.0)
    assert len(pieces) == 4
    serial = _by_topic(_records(paths))
    got: list[Record] = []
    for p in pieces:
        assert p.window is not None
        mine = _records(p.paths, p.window)
        assert all(p.window.emits(r.log_time_ns) for r in mine)  # its own stretch only
        got += mine
    split = _by_topic(got)
    assert set(split) == set(serial) - _LONG_WINDOW
    for topic, recs in serial.items():
        if topic in _LONG_WINDOW:
            continue
        # every record once, at the serial times (none lost or doubled at a cut)
        assert [t for t, _m in split[topic]] == [t for t, _m in recs], topic
        if not topic.startswith(("/waves/", "/nav/gps_compass_delay", "/nav/body_velocity")):
            assert split[topic] == recs, topic  # the sensors and the sync converge at once
    cut = pieces[1].start_ns
    assert cut is not None
    for topic, recs in serial.items():  # the first piece starts where serial starts
        assert [r for r in split.get(topic, []) if r[0] < cut] == [r for r in recs if r[0] < cut]


CLI = [sys.executable, "-m", "gateway.cli", "reprocess"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0"})


def test_a_split_run_on_ray_covers_each_estimate_once_and_resumes(fleet: Fleet,
                                                                 tmp_path: Path) -> None:
    outdir = tmp_path / "out"
    args = [str(fleet.alpha[0]), str(fleet.alpha[1]), "-o", str(outdir), "--workers", "2",
            "--split", str(300 / 3600), "--warmup", "240"]
    r = _run(*args)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((outdir / MANIFEST).read_text())["spans"]
    entries = sorted(manifest.values(), key=lambda e: e["start_ns"])
    assert len(entries) == 4 and {e["status"] for e in entries} == {"done"}
    assert entries[0]["warmup_from_ns"] is None
    assert all(e["warmup_from_ns"] == e["start_ns"] - 240 * 10**9 for e in entries[1:])
    # what the outputs cover adds up to the span once; the warm-ups are replayed on top
    span_s = (entries[-1]["end_ns"] - entries[0]["start_ns"]) / 1e9
    assert abs(sum(e["recording_s"] for e in entries) - span_s) < 1.0
    assert all(e["replayed_s"] > e["recording_s"] + 200 for e in entries[1:])
    table = read_estimates(outdir)
    keys = list(zip(table["t_utc_ns"].to_pylist(), table["source"].to_pylist(), strict=True))
    assert keys and len(keys) == len(set(keys))
    for e in entries:  # each piece's MCAP holds its stretch only, and says so
        times = [m.log_time_ns for m in iter_messages([outdir / e["output"]], ["/mru/motion"])]
        assert times and e["start_ns"] <= min(times) and max(times) < e["end_ns"] + 1
    r2 = _run(*args)
    assert r2.returncode == 0 and "4 already done" in r2.stderr, r2.stderr


def test_spans_without_times_are_left_as_they_are() -> None:
    bad = Span("0" * 16, "A", (FileInfo(Path("/x/bad.mcap"), "A", None, None, 1, 0, "bad"),),
               None, None)
    assert split_spans([bad], 60.0, 10.0) == [bad]


def test_plan_run_warns_when_pieces_are_short_beside_their_warm_up(
        fleet: Fleet, tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    paths = [str(p) for p in fleet.alpha[:2]]
    with caplog.at_level(logging.WARNING, logger="gateway.fleet.plan"):
        pieces = plan_run(paths, tmp_path / "out", split_s=300.0, warmup_s=240.0)
    assert len(pieces) == 4 and "replays up to 1.8 times" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="gateway.fleet.plan"):
        plan_run(paths, tmp_path / "out", split_s=600.0, warmup_s=240.0)
    assert caplog.text == ""


def test_gaps_count_from_the_latest_end_so_far_in_spans_and_pieces() -> None:
    def info(name: str, a: float, b: float) -> FileInfo:
        return FileInfo(Path(f"/x/{name}"), "A", int(a * 1e9), int(b * 1e9), 10, 0)

    files = [info("a", 0, 100), info("b", 50, 80), info("c", 120, 200)]
    (span,) = plan_spans(files, 1000.0)
    assert span.gaps_s == (0.0, 20.0)  # b lies inside a: c starts 20 s after a's end
    long = [info(f"f{i}", S0 + i * H, S0 + (i + 1) * H - 30) for i in range(12)]
    long.insert(3, info("inside", S0 + 3 * H - 900, S0 + 3 * H - 600))  # inside f2
    pieces = split_spans(plan_spans(long, 60.0), 4 * H, H)
    assert all(g in (0.0, 30.0) for p in pieces for g in p.gaps_s), [p.gaps_s for p in pieces]
