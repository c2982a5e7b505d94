"""``gateway report --fleet OUTDIR --vessel NAME``: one ship's season from the fleet table.

The table is written without Ray, by :mod:`gateway.fleet.table`'s own writer from synthetic
estimate records: Alpha has two spans (a day apart) and an hour's silence inside the first, with
unsteady estimates at each span's start; Bravo one span. The figure's lines are checked against
the table, the breaks against the spans and the silence, the percentiles against numpy's, and
every bad argument is exit 2 with one line naming its flag, before any table is read."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pa = pytest.importorskip("pyarrow")

from gateway import cli  # noqa: E402
from gateway.fleet.table import EstimateWriter, write_spans  # noqa: E402
from gateway.report_fleet import (  # noqa: E402
    NS_PER_DAY,
    draw_season,
    load_season,
    parse_utc_ns,
    segment_starts,
)
from gateway.samples import Record  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
T0 = parse_utc_ns("2026-03-02", "--from")  # a Monday, 00:00 UTC
S = 1_000_000_000
STEP_S = 60
TOPICS = {"motion_rao": "/waves/motion_rao", "gps_velocity": "/waves/gps_velocity",
          "sea_state": "/waves/sea_state"}


def _message(source: str, t_s: float, steady: bool) -> dict[str, Any]:
    hs = 2.0 + math.sin(t_s / 7200.0)
    tp = 9.0 + math.cos(t_s / 5000.0)
    # the direction the waves come from turns slowly through north (0/360)
    dir_from = (340.0 + t_s / 300.0) % 360.0
    if source == "gps_velocity":
        return {"hs_m": hs + 0.3, "steady": steady,
                "components": [{"period_s": tp + 0.5, "rel_dir_deg": 10.0,
                                "dir_from_deg": dir_from}]}
    m: dict[str, Any] = {"hs_m": hs, "tp_s": tp, "wp_rad_s": 2 * math.pi / tp,
                         "rel_dir_deg": 10.0, "dir_from_deg": dir_from, "steady": steady}
    if source == "sea_state":
        m.update(hs_m=hs + 0.1, sigma_hs_m=0.2, sigma_tp_s=0.5, sigma_wp_rad_s=0.02,
                 sigma_dir_deg=8.0)
    return m


def _span(root: Path, vessel: str, span_id: str, start_ns: int, hours: float,
          silence_h: tuple[float, float] | None = None) -> dict[str, Any]:
    """One span's Parquet part, as a reprocess task writes it; its row of the spans table."""
    w = EstimateWriter(root / "estimates" / vessel / f"{span_id}.parquet", vessel, span_id)
    n = int(hours * 3600 / STEP_S)
    for i in range(1, n + 1):
        t_s = i * STEP_S
        if silence_h and silence_h[0] * 3600 < t_s < silence_h[1] * 3600:
            continue
        t_ns = start_ns + t_s * S
        batch = [Record(topic, "x", t_ns, t_ns,
                        _message(source, (t_ns - T0) / S, steady=t_s > 600))
                 for source, topic in TOPICS.items()]
        w.offer(batch)
    w.close()
    return {"span_id": span_id, "vessel": vessel, "status": "done", "files": [],
            "start_ns": start_ns, "end_ns": start_ns + int(hours * 3600) * S, "frames": 0,
            "records": 0, "estimates": w.rows, "gaps": [], "errors": [], "output": "",
            "wall_s": 0.0}


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("reprocessed")
    rows = [_span(root, "Alpha", "a1", T0, 6.0, silence_h=(2.0, 3.0)),
            _span(root, "Alpha", "a2", T0 + 2 * NS_PER_DAY, 3.0),
            _span(root, "Bravo", "b1", T0, 2.0)]
    write_spans(root / "spans.parquet", rows)
    return root


def _table(outdir: Path, source: str, steady_only: bool = True) -> dict[str, list[Any]]:
    """The rows the figure should show, read straight from the Parquet files."""
    import pyarrow.parquet as pq

    t = pa.concat_tables([pq.read_table(p) for p in (outdir / "estimates" / "Alpha").glob(
        "*.parquet")])
    rows = [r for r in t.to_pylist() if r["source"] == source and (r["steady"] or not steady_only)]
    rows.sort(key=lambda r: r["t_utc_ns"])
    return {k: [r[k] for r in rows] for k in ("t_utc_ns", "hs_m", "tp_s", "dir_from_deg")}


def _lines(fig: Any) -> dict[str, Any]:
    return {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}


def _finite(line: Any) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    ok = np.isfinite(x) & np.isfinite(y)
    return x[ok], y[ok]


def test_cli_writes_the_png(outdir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
                            ) -> None:
    png = tmp_path / "season.png"
    rc = cli.main(["report", "--fleet", str(outdir), "--vessel", "Alpha", "-o", str(png)])
    out = capsys.readouterr().out
    assert rc == 0
    assert png.read_bytes()[:8] == PNG
    assert f"wrote {png}" in out
    assert "2026-03-02" in out and "2026-03-04" in out  # the daily percentile rows


@pytest.mark.parametrize("source", ["motion_rao", "gps_velocity", "sea_state"])
def test_lines_are_the_tables_steady_estimates(outdir: Path, source: str) -> None:
    fig = draw_season(load_season(outdir, "Alpha"))
    lines = _lines(fig)
    want = _table(outdir, source)
    assert len(want["t_utc_ns"]) > 100
    for key, col in (("hs", "hs_m"), ("tp", "tp_s"), ("dir", "dir_from_deg")):
        x, y = _finite(lines[f"{key}:{source}"])
        np.testing.assert_allclose(x * NS_PER_DAY / S, np.array(want["t_utc_ns"]) / S,
                                   rtol=0, atol=1e-3)
        np.testing.assert_array_equal(y, want[col])


def test_all_includes_the_unsteady(outdir: Path) -> None:
    steady = load_season(outdir, "Alpha").series["motion_rao"]
    every = load_season(outdir, "Alpha", steady_only=False).series["motion_rao"]
    assert len(every.t_utc_ns) == len(_table(outdir, "motion_rao", steady_only=False)["hs_m"])
    assert len(every.t_utc_ns) == len(steady.t_utc_ns) + 2 * 10  # 10 unsteady per span


def test_a_line_breaks_at_a_span_boundary_and_a_silence(outdir: Path) -> None:
    season = load_season(outdir, "Alpha")
    line = _lines(draw_season(season))["hs:motion_rao"]
    x = np.asarray(line.get_xdata(), float) * NS_PER_DAY / S  # UTC s
    nan = np.flatnonzero(np.isnan(np.asarray(line.get_ydata(), float)))
    # exactly two breaks: the hour's silence in a1 (2 h to 3 h), the day between a1 and a2
    assert len(nan) == 2
    before, after = x[nan - 1] - T0 / S, x[nan + 1] - T0 / S
    np.testing.assert_allclose(before, [2 * 3600, 6 * 3600], atol=1e-3)
    np.testing.assert_allclose(after, [3 * 3600, 2 * 86400 + 660], atol=1e-3)
    # inside a segment the estimates are contiguous: no line bridges anything
    for seg in np.split(x, nan):
        seg = seg[np.isfinite(seg)]
        assert np.all(np.diff(seg) <= STEP_S + 1e-3)
    # the band of the sea state breaks too (a NaN where its line does)
    assert len(season.series["sea_state"].starts) == 2


def test_segment_starts_on_its_own() -> None:
    t = np.array([0, 60, 120, 1000, 1060, 1120], dtype=np.int64) * S
    same = np.array(["a"] * 6, dtype=object)
    assert segment_starts(t, same).tolist() == [3]
    spans = np.array(["a", "a", "b", "b", "b", "b"], dtype=object)
    assert segment_starts(t, spans).tolist() == [2, 3]
    assert segment_starts(t[:1], same[:1]).tolist() == []


def test_direction_never_crosses_north(outdir: Path) -> None:
    line = _lines(draw_season(load_season(outdir, "Alpha")))["dir:sea_state"]
    y = np.asarray(line.get_ydata(), float)
    assert np.nanmin(y) < 30 and np.nanmax(y) > 330  # the data do cross north
    jumps = np.abs(np.diff(y))
    assert not np.any(jumps[np.isfinite(jumps)] > 180)


def test_daily_percentiles_and_title(outdir: Path) -> None:
    season = load_season(outdir, "Alpha")
    assert season.period == "day" and season.summary_source == "sea_state"
    want = _table(outdir, "sea_state")
    t, hs = np.array(want["t_utc_ns"]), np.array(want["hs_m"])
    days = t.astype("datetime64[ns]").astype("datetime64[D]")
    labels = [str(d) for d in np.unique(days)]
    assert [r.label for r in season.summary] == labels == ["2026-03-02", "2026-03-04"]
    for r, d in zip(season.summary, np.unique(days), strict=True):
        v = hs[days == d]
        assert r.n == v.size
        np.testing.assert_allclose([r.p10_m, r.p50_m, r.p90_m, r.max_m],
                                   [*np.percentile(v, [10, 50, 90]), v.max()])
    fig = draw_season(season)
    y = np.asarray(_lines(fig)["summary:p50"].get_ydata(), float)
    np.testing.assert_allclose(y, [r.p50_m for r in season.summary])
    title = fig.get_suptitle()
    assert "Alpha" in title and "2026-03-02" in title
    assert f"{season.n_estimates} steady estimates" in title


def test_a_long_range_is_monthly_and_from_to_filter(outdir: Path) -> None:
    long = load_season(outdir, "Alpha", start_utc_ns=parse_utc_ns("2026-01-01", "--from"),
                       end_utc_ns=parse_utc_ns("2026-06-30", "--to", end=True))
    assert long.period == "month"
    assert [r.label for r in long.summary] == ["2026-03"]
    one = load_season(outdir, "Alpha", start_utc_ns=T0 + 2 * NS_PER_DAY)
    assert list(one.series) == ["motion_rao", "gps_velocity", "sea_state"]
    assert all(s.t_utc_ns.min() >= T0 + 2 * NS_PER_DAY for s in one.series.values())
    assert len(one.series["motion_rao"].t_utc_ns) == 3 * 60 - 10


def test_parse_utc_ns() -> None:
    assert parse_utc_ns("1970-01-02", "--from") == NS_PER_DAY
    assert parse_utc_ns("1970-01-01", "--to", end=True) == NS_PER_DAY
    assert parse_utc_ns("1970-01-01T01:00", "--to", end=True) == 3600 * S
    assert parse_utc_ns("1970-01-01T02:00+01:00", "--from") == 3600 * S


@pytest.fixture
def no_table(monkeypatch: pytest.MonkeyPatch) -> None:
    """Reading a table is an error: the arguments are checked before."""
    import gateway.api

    def boom(*a: object, **k: object) -> None:
        raise AssertionError("a table was read")

    monkeypatch.setattr(gateway.api, "open_fleet_table", boom)
    monkeypatch.setattr(gateway.api, "open_fleet_spans", boom)


@pytest.mark.parametrize(("args", "flag"), [
    (["--fleet", "{missing}", "--vessel", "Alpha"], "--fleet"),
    (["--fleet", "{file}", "--vessel", "Alpha"], "--fleet"),
    (["--fleet", "{empty}", "--vessel", "Alpha"], "--fleet"),
    (["--fleet", "{out}"], "--vessel"),
    (["--fleet", "{out}", "--vessel", " "], "--vessel"),
    (["--fleet", "{out}", "--vessel", "Alpha", "--from", "March"], "--from"),
    (["--fleet", "{out}", "--vessel", "Alpha", "--to", "2026-02-30"], "--to"),
    (["--fleet", "{out}", "--vessel", "Alpha", "--from", "2026-03-05", "--to", "2026-03-01"],
     "--to"),
    (["--fleet", "{out}", "--vessel", "Alpha", "-o", "{tmp}/season.xyz"], "-o"),
    (["--fleet", "{out}", "--vessel", "Alpha", "-o", "{tmp}"], "-o"),
    (["--fleet", "{out}", "--vessel", "Alpha", "{file}"], "--fleet"),
    (["--vessel", "Alpha", "{file}"], "--vessel"),
    (["--from", "2026-03-01", "{file}"], "--from"),
    (["--all", "{file}"], "--all"),
    ([], "FILE.mcap"),
])
def test_bad_arguments_exit_2_before_reading(
        outdir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_table: None,
        args: list[str], flag: str) -> None:
    (tmp_path / "rec.mcap").write_bytes(b"not read")
    (tmp_path / "empty").mkdir()
    subst = {"missing": str(tmp_path / "nope"), "file": str(tmp_path / "rec.mcap"),
             "empty": str(tmp_path / "empty"), "out": str(outdir), "tmp": str(tmp_path)}
    argv = [a.format(**subst) for a in args]
    if "-o" not in argv:
        argv += ["-o", str(tmp_path / "season.png")]
    rc = cli.main(["report", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith(f"gateway report: {flag}"), err
    assert not (tmp_path / "season.png").exists()


def test_no_such_vessel_names_those_there_are(outdir: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "season.png"
    rc = cli.main(["report", "--fleet", str(outdir), "--vessel", "Charlie", "-o", str(png)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err == [f"gateway report: --vessel Charlie: no such vessel in {outdir} (it has: "
                   "Alpha, Bravo)"]
    assert not png.exists()


def test_a_range_without_estimates_is_exit_2(outdir: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "season.png"
    rc = cli.main(["report", "--fleet", str(outdir), "--vessel", "Bravo", "--from",
                   "2027-01-01", "-o", str(png)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("gateway report: --from/--to: no estimates of "
                                               "Bravo"), err
    assert "2026-03-02T00:01" in err[0]
    assert not png.exists()
