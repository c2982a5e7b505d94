"""``gateway report``: a small synthetic recording (estimates from the simulator and truth
topics, written by the recorder) becomes a PNG; clear errors without estimates or matplotlib."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from gateway.estimators.motion_rao import MotionRaoEstimator
from gateway.rao import read_rao_csv
from gateway.recording import Recorder
from gateway.report import ReportError, main_report, make_report
from gateway.samples import Record
from gateway.sim.sea import Sea, WaveSystem
from gateway.sim.vessel import HeadingSchedule, Vessel

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_765_000_000_000_000_000
PNG = b"\x89PNG\r\n\x1a\n"


def _recording(tmp_path: Path, with_estimates: bool = True) -> Path:
    rao = read_rao_csv(ROOT / "config" / "rao" / "research_vessel_30m.csv")
    system = WaveSystem("jonswap", hs_m=2.0, tp_s=11.0, dir_to_deg=180.0)
    sched = HeadingSchedule([(0.0, 20.0), (700.0, 340.0)])
    t = np.arange(0.0, 1400.0, 0.1)
    m = Vessel(rao, heading=sched).motion(Sea(system, seed=1), t)
    t_ns = T0 + (t * 1e9).round().astype(np.int64)
    est = MotionRaoEstimator(rao)
    records: list[Record] = []
    if with_estimates:
        for e in est.update(t_ns, m.heave_m, m.roll_deg, m.pitch_deg, m.heading_deg):
            records.append(Record("/waves/motion_rao", "gateway.WavesMotionRao", e.window_end_ns,
                                  e.window_end_ns, e.to_message()))
    sys_msg = {"kind": "jonswap", "hs_m": 2.0, "tp_s": 11.0, "gamma": 3.3, "dir_to_deg": 180.0,
               "dir_from_deg": 0.0, "spreading_s": None}
    for s in range(0, 1400, 10):
        ns = T0 + s * 10**9
        records.append(Record("/truth/sea", "gateway.TruthSea", ns, ns,
                              {"hs_m": 2.0, "systems": [sys_msg]}))
        h = float(sched.heading_deg(float(s)))
        records.append(Record("/truth/vessel", "gateway.TruthVessel", ns, ns,
                              {"heading_deg": h, "rel_dir_deg": [((180.0 - h + 180) % 360) - 180]}))
    records.sort(key=lambda r: r.log_time_ns)
    rec = Recorder(tmp_path / "rec", utc_now_ns=lambda: T0)
    rec.start()
    rec.submit(records)
    rec.close()
    return rec.stats.files_written[0]


def test_report_png_from_a_small_recording(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    path = _recording(tmp_path)
    out = make_report([path], tmp_path / "report.png")
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000
    assert main_report([path], tmp_path / "again.png") == 0
    assert (tmp_path / "again.png").read_bytes().startswith(PNG)


def test_report_without_estimates_is_a_clear_error(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    path = _recording(tmp_path, with_estimates=False)
    with pytest.raises(ReportError, match="no /waves/motion_rao"):
        make_report(path, tmp_path / "x.png")
    assert main_report([path], tmp_path / "x.png") == 1
    assert "no /waves/motion_rao" in capsys.readouterr().err


def test_report_without_matplotlib_says_how_to_install(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ReportError, match=r"ship-sensor-gateway\[report\]"):
        make_report(tmp_path / "missing.mcap", tmp_path / "x.png")


def test_the_gps_series_is_the_accepted_fit_where_there_is_one(tmp_path: Path) -> None:
    from gateway.report import _read, _Values

    comps = [{"period_s": 8.0, "amplitude_m": 0.9, "rel_dir_deg": 30.0}]
    fit = {"hs_m": 3.1, "tp_s": 11.5, "rel_dir_deg": -90.0, "accepted": True}
    msgs = [{"hs_m": 2.5, "components": comps, "fit": fit},
            {"hs_m": 2.5, "components": comps, "fit": {**fit, "accepted": False}},
            {"hs_m": 2.5, "components": comps, "fit": None}]
    rec = Recorder(tmp_path / "rec", utc_now_ns=lambda: T0)
    rec.start()
    rec.submit([Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", T0 + i * 10**9,
                       T0 + i * 10**9, m) for i, m in enumerate(msgs)])
    rec.close()
    _, gps, _, _, _ = _read(rec.stats.files_written, _Values(), [])
    assert gps.hs == [3.1, 2.5, 2.5]
    assert gps.tp == [11.5, 8.0, 8.0]
    assert gps.rel == [-90.0, 30.0, 30.0]
