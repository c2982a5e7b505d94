"""Planning (no Ray): vessels from the stored configs, spans cut at gaps longer than the
estimators' memory, stable span ids, bad files as spans of their own."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from gateway.config import parse_config
from gateway.errors import GatewayError
from gateway.fleet.plan import (
    FileInfo,
    estimator_memory_s,
    find_recordings,
    output_name,
    plan_spans,
    probe_file,
    vessel_gaps_s,
)
from tests.gateway.fleet.conftest import DAY_NS, FILE_S, Fleet


def _info(name: str, vessel: str, start_s: float, end_s: float) -> FileInfo:
    return FileInfo(Path(f"/x/{name}"), vessel, int(start_s * 1e9), int(end_s * 1e9), 10, 0)


def test_spans_cut_only_at_gaps_longer_than_the_threshold() -> None:
    files = [_info("c", "A", 1300, 2000), _info("a", "A", 0, 600), _info("b", "A", 601, 1200),
             _info("z", "B", 0, 50), _info("d", "A", 2000 + 101, 2200)]
    spans = plan_spans(files, 100.0)
    assert [[f.path.name for f in s.files] for s in spans] == [["a", "b", "c"], ["d"], ["z"]]
    assert spans[0].gaps_s == pytest.approx((1.0, 100.0))
    assert spans[0].start_ns == 0 and spans[0].end_ns == int(2000e9)
    # a gap exactly at the threshold does not cut; per-vessel thresholds apply
    spans = plan_spans(files, {"A": 101.0, "B": 1.0})
    assert [[f.path.name for f in s.files] for s in spans] == [["a", "b", "c", "d"], ["z"]]
    # an infinite memory never cuts
    assert len(plan_spans(files, math.inf)) == 2


def test_span_ids_are_stable_and_follow_the_inputs() -> None:
    files = [_info("a", "A", 0, 600), _info("b", "A", 601, 1200)]
    one = plan_spans(files, 100.0)[0]
    assert one.span_id == plan_spans(list(reversed(files)), 100.0)[0].span_id
    assert one.span_id != plan_spans(files, 100.0, config_key="cfg.toml")[0].span_id
    bigger = [files[0], FileInfo(files[1].path, "A", files[1].start_ns, files[1].end_ns, 11, 0)]
    assert one.span_id != plan_spans(bigger, 100.0)[0].span_id
    assert output_name(one) == f"A/19700101T000000Z_{one.span_id}.mcap"


def test_memory_from_the_config() -> None:
    default = estimator_memory_s(None)
    # the defaults: three e-folding times of the motion-RAO memory (7200 s) plus 30 s
    assert default == pytest.approx(3 * 7200.0 + 30.0)
    short = parse_config('[motion_rao]\nmemory = 100.0\n[gps_velocity]\nmemory_max_age = 60.0\n'
                         '[[sensors]]\nname = "gyro"\ndriver = "nmea0183"\n'
                         'port = "/dev/null"\n', "<t>", devices=False)
    got = estimator_memory_s(short)
    m, g = short.motion_rao, short.gps_velocity
    assert m.memory_s == 100.0 and g.memory_max_age_s == 60.0
    assert got == pytest.approx(max(m.record_s * 2 ** (m.change_scales - 1), 300.0,
                                    (g.window_samples + g.margin_samples) / g.fs_hz, 60.0,
                                    600.0, 75.0) + 30.0)
    assert got < default


def test_probe_and_plan_the_simulated_fleet(fleet: Fleet, tmp_path: Path) -> None:
    paths = find_recordings([fleet.root])
    assert set(paths) == {*fleet.alpha, fleet.bravo}
    infos = [probe_file(p) for p in paths]
    assert {i.path.name: i.vessel for i in infos} == {
        "a1.mcap": "Alpha", "a2.mcap": "Alpha", "a3.mcap": "Alpha", "b1.mcap": "Bravo"}
    for i in infos:
        assert i.error == "" and i.start_ns is not None and i.end_ns is not None
        assert (i.end_ns - i.start_ns) / 1e9 == pytest.approx(FILE_S, abs=1.0)
    gaps = vessel_gaps_s(infos)
    assert gaps == {"Alpha": pytest.approx(estimator_memory_s(None)),
                    "Bravo": pytest.approx(estimator_memory_s(None))}
    spans = plan_spans(infos, gaps)
    assert [(s.vessel, [p.name for p in s.paths]) for s in spans] == [
        ("Alpha", ["a1.mcap", "a2.mcap"]), ("Alpha", ["a3.mcap"]), ("Bravo", ["b1.mcap"])]
    assert spans[1].start_ns is not None and spans[0].start_ns is not None
    assert spans[1].start_ns - spans[0].start_ns == pytest.approx(DAY_NS, abs=2e9)
    # the override: everything one vessel, spans by time only
    spans = plan_spans([probe_file(p, "Other") for p in paths], 1e6)
    assert [len(s.files) for s in spans] == [4]
    # a truncated copy (no summary) is probed by reading it as far as it goes
    data = fleet.bravo.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    ci = probe_file(cut)
    assert ci.vessel == "Bravo" and ci.error == ""
    assert ci.start_ns is not None and ci.end_ns is not None
    assert 0 < (ci.end_ns - ci.start_ns) / 1e9 < FILE_S - 60


def test_bad_files_are_spans_of_their_own(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(4096))
    info = probe_file(junk)
    assert info.error and info.start_ns is None
    spans = plan_spans([info, _info("a", "A", 0, 10)], 100.0)
    assert [s.files[0].path.name for s in spans] == ["a", "junk.mcap"]
    with pytest.raises(GatewayError, match="no such file"):
        find_recordings([tmp_path / "missing"])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(GatewayError, match="no recordings"):
        find_recordings([empty])
