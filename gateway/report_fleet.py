"""``gateway report --fleet OUTDIR --vessel NAME -o season.png``: one ship's season.

From the fleet table ``gateway reprocess`` writes (:func:`gateway.api.open_fleet_table`,
pyarrow): Hs of each source (the sea state with its +-1 sigma band), Tp and the direction the
waves come from against UTC time, steady estimates only unless asked; a line never crosses a span
boundary or a silence (:func:`segment_starts`); a panel of Hs percentiles per day, or per month
beyond :data:`DAILY_MAX_DAYS`. :func:`load_season` returns the numbers, :func:`draw_season` the
figure. Plotting shares :mod:`gateway.report`'s canvas (matplotlib's object API, the ``report``
extra) and output check.
"""

from __future__ import annotations

import datetime as dt
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gateway.outpath import UsageError
from gateway.report import PathLike, ReportError, _canvas, check_report_output

__all__ = ["DAILY_MAX_DAYS", "FLEET_SOURCES", "Season", "SourceSeries", "SummaryRow",
           "draw_season", "load_season", "main_report_fleet", "parse_utc_ns", "segment_starts"]

#: The sources of the fleet table, in drawing order, with their legend labels and colours.
FLEET_SOURCES = {"motion_rao": ("motion RAO", "tab:blue"),
                 "gps_velocity": ("GPS velocity", "tab:green"),
                 "sea_state": ("sea state (fused)", "tab:purple")}

#: A time range up to this many days gets daily percentiles, a longer one monthly.
DAILY_MAX_DAYS = 62.0

#: A silence between two estimates of one source longer than this many times the source's
#: median spacing breaks its line (the estimators publish every 30-60 s, so a break means data
#: missing, not the sampling).
GAP_FACTOR = 5.0

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S
PYARROW_HINT = "the fleet report needs pyarrow: pip install 'ship-sensor-gateway[fleet]'"


@dataclass
class SourceSeries:
    """One source's estimates as drawn (time order, after the filters).

    Attributes
    ----------
    source : str
        ``motion_rao``, ``gps_velocity`` or ``sea_state``.
    t_utc_ns : numpy.ndarray
        int64 UTC times (the end of each estimate's window).
    hs_m, tp_s, dir_from_deg, sigma_hs_m : numpy.ndarray
        float64; NaN where the table has null.
    span_id : numpy.ndarray
        The span each estimate belongs to (object array of str).
    starts : numpy.ndarray
        Indices where a new line segment starts (a span boundary or a silence), never 0.
    """

    source: str
    t_utc_ns: np.ndarray
    hs_m: np.ndarray
    tp_s: np.ndarray
    dir_from_deg: np.ndarray
    sigma_hs_m: np.ndarray
    span_id: np.ndarray
    starts: np.ndarray


@dataclass(frozen=True)
class SummaryRow:
    """Hs percentiles of one day or month (UTC) of the summary source."""

    label: str
    start_utc_ns: int
    end_utc_ns: int
    n: int
    p10_m: float
    p50_m: float
    p90_m: float
    max_m: float


@dataclass
class Season:
    """What :func:`draw_season` draws.

    Attributes
    ----------
    vessel : str
    start_utc_ns, end_utc_ns : int
        The time axis' range (``--from``/``--to``, else the first and last estimate).
    steady_only : bool
    series : dict
        Source name to :class:`SourceSeries`, only the sources with estimates.
    summary_source : str
        The source whose Hs the percentiles are of (the sea state when there is one).
    period : str
        ``day`` or ``month``.
    summary : list of SummaryRow
    """

    vessel: str
    start_utc_ns: int
    end_utc_ns: int
    steady_only: bool
    series: dict[str, SourceSeries] = field(default_factory=dict)
    summary_source: str = ""
    period: str = "day"
    summary: list[SummaryRow] = field(default_factory=list)

    @property
    def n_estimates(self) -> int:
        """Estimates drawn, all sources."""
        return sum(len(s.t_utc_ns) for s in self.series.values())


def parse_utc_ns(text: str, flag: str, *, end: bool = False) -> int:
    """A ``--from``/``--to`` value as UTC ns.

    Parameters
    ----------
    text : str
        ``YYYY-MM-DD`` or an ISO 8601 date and time; without an offset it is UTC.
    flag : str
        The option, for the message.
    end : bool
        A date alone is the end of that day (``--to 2026-03-31`` includes the 31st).

    Returns
    -------
    int

    Raises
    ------
    UsageError
        Not a date.
    """
    try:
        when = dt.datetime.fromisoformat(text.strip())
    except ValueError:
        raise UsageError(f"{flag} {text}: not a date (YYYY-MM-DD or YYYY-MM-DDTHH:MM, UTC)"
                         ) from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=dt.UTC)
    date_only = len(text.strip()) <= 10
    if end and date_only:
        when += dt.timedelta(days=1)
    epoch = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
    delta = when - epoch
    return (delta.days * 86_400 + delta.seconds) * NS_PER_S + delta.microseconds * 1000


def segment_starts(t_utc_ns: np.ndarray, span_id: np.ndarray,
                   gap_factor: float = GAP_FACTOR) -> np.ndarray:
    """Where a line must break: the span changes, or the silence since the previous estimate
    is longer than ``gap_factor`` times the median spacing.

    Parameters
    ----------
    t_utc_ns : numpy.ndarray
        Sorted int64 times.
    span_id : numpy.ndarray
        The span of each.
    gap_factor : float

    Returns
    -------
    numpy.ndarray
        Indices ``i`` (1..n-1) where a segment starts.
    """
    if len(t_utc_ns) < 2:
        return np.zeros(0, dtype=np.intp)
    dt_ns = np.diff(t_utc_ns)
    # The median over steps inside a span: the spans' own gaps would not move it much, but a
    # source with two estimates in each of many spans would otherwise have no spacing at all.
    same = span_id[1:] == span_id[:-1]
    inner = dt_ns[same & (dt_ns > 0)]
    limit = gap_factor * float(np.median(inner)) if inner.size else math.inf
    return np.flatnonzero(~same | (dt_ns > limit)) + 1


def _col(table: Any, name: str) -> np.ndarray:
    """A float column with null as NaN."""
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=np.float64)


def _summary(t_ns: np.ndarray, hs: np.ndarray, period: str) -> list[SummaryRow]:
    unit = "M" if period == "month" else "D"
    ok = np.isfinite(hs)
    t_ns, hs = t_ns[ok], hs[ok]
    if not t_ns.size:
        return []
    bins = t_ns.astype("datetime64[ns]").astype(f"datetime64[{unit}]")
    rows = []
    for b in np.unique(bins):
        v = hs[bins == b]
        p10, p50, p90 = (float(x) for x in np.percentile(v, [10, 50, 90]))
        start = int(b.astype("datetime64[ns]").astype(np.int64))
        end = int((b + 1).astype("datetime64[ns]").astype(np.int64))
        rows.append(SummaryRow(str(b), start, end, int(v.size), p10, p50, p90, float(v.max())))
    return rows


def _vessels(outdir: PathLike) -> list[str]:
    """The vessel names of OUTDIR: the spans table's, else the estimates'."""
    from gateway.api import open_fleet_spans, open_fleet_table

    spans = open_fleet_spans(Path(outdir))
    names = spans.column("vessel").to_pylist() if spans.num_rows else []
    if not names:
        names = open_fleet_table(Path(outdir)).column("vessel").to_pylist()
    return sorted(set(names))


def load_season(outdir: PathLike, vessel: str, *, start_utc_ns: int | None = None,
                end_utc_ns: int | None = None, steady_only: bool = True,
                gap_factor: float = GAP_FACTOR) -> Season:
    """One vessel's estimates from the fleet table, as :func:`draw_season` draws them.

    Parameters
    ----------
    outdir : path
        A ``gateway reprocess`` output directory.
    vessel : str
        The ``vessel`` of its rows.
    start_utc_ns, end_utc_ns : int, optional
        Only estimates with ``start <= t < end``.
    steady_only : bool
        Only rows whose ``steady`` is true (null counts as not steady).
    gap_factor : float
        See :func:`segment_starts`.

    Returns
    -------
    Season

    Raises
    ------
    UsageError
        The vessel has no rows (the message lists the vessels there are), or none in the range
        (the message gives the vessel's range).
    ReportError
        Rows, but none steady.
    ImportError
        pyarrow is missing.
    """
    import pyarrow.compute as pc

    from gateway.api import open_fleet_table

    table = open_fleet_table(Path(outdir), vessel=vessel)
    if table.num_rows == 0:
        names = _vessels(outdir)
        raise UsageError(f"--vessel {vessel}: no such vessel in {os.fspath(outdir)} ("
                         + (f"it has: {', '.join(names)})" if names else "it has none yet)"))
    t_all = table.column("t_utc_ns").to_numpy()
    first, last = int(t_all.min()), int(t_all.max())
    if start_utc_ns is not None:
        table = table.filter(pc.greater_equal(table["t_utc_ns"], start_utc_ns))
    if end_utc_ns is not None:
        table = table.filter(pc.less(table["t_utc_ns"], end_utc_ns))
    if table.num_rows == 0:
        from gateway.clock import iso_utc

        raise UsageError(f"--from/--to: no estimates of {vessel} in that range (they run from "
                         f"{iso_utc(first)} to {iso_utc(last)})")
    if steady_only:
        table = table.filter(pc.fill_null(table["steady"], False))
        if table.num_rows == 0:
            raise ReportError(f"no steady estimates of {vessel} in that range; --all draws "
                              "the others too")
    t_in = table.column("t_utc_ns").to_numpy()
    season = Season(vessel, start_utc_ns if start_utc_ns is not None else int(t_in.min()),
                    end_utc_ns if end_utc_ns is not None else int(t_in.max()), steady_only)
    for source in FLEET_SOURCES:
        part = table.filter(pc.equal(table["source"], source))
        if part.num_rows == 0:
            continue
        part = part.sort_by([("t_utc_ns", "ascending")])
        t = np.asarray(part.column("t_utc_ns").to_numpy(), dtype=np.int64)
        spans = np.asarray(part.column("span_id").to_pylist(), dtype=object)
        season.series[source] = SourceSeries(
            source, t, _col(part, "hs_m"), _col(part, "tp_s"), _col(part, "dir_from_deg"),
            _col(part, "sigma_hs_m"), spans, segment_starts(t, spans, gap_factor))
    season.summary_source = "sea_state" if "sea_state" in season.series else next(
        iter(season.series))
    days = (season.end_utc_ns - season.start_utc_ns) / NS_PER_DAY
    season.period = "day" if days <= DAILY_MAX_DAYS else "month"
    s = season.series[season.summary_source]
    season.summary = _summary(s.t_utc_ns, s.hs_m, season.period)
    return season


def _broken(x: np.ndarray, y: np.ndarray, cuts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``y`` with a NaN before each index of ``cuts``: matplotlib breaks the line."""
    return np.insert(x, cuts, np.nan), np.insert(y, cuts, np.nan)


def _date_num(t_ns: np.ndarray) -> np.ndarray:
    """UTC ns as matplotlib's date numbers: days since its epoch (1970 unless set otherwise)."""
    from matplotlib import dates as mdates

    epoch = str(mdates.get_epoch())  # type: ignore[no-untyped-call]
    epoch_ns = int(np.datetime64(epoch, "ns").astype(np.int64))
    return (np.asarray(t_ns, dtype=np.int64) - epoch_ns) / NS_PER_DAY


def draw_season(season: Season) -> Any:
    """The season's figure (a matplotlib Figure on an Agg canvas; not written).

    Each line has a ``gid`` of ``QUANTITY:SOURCE`` (``hs``, ``tp``, ``dir``), and the summary's
    markers ``summary:p50`` and ``summary:max``, so that tests and notebooks find them.

    Parameters
    ----------
    season : Season

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ReportError
        matplotlib is missing.
    """
    from gateway.clock import iso_utc

    canvas = _canvas()
    from matplotlib import dates as mdates
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 12), layout="constrained")
    canvas(fig)
    axes = fig.subplots(4, 1, height_ratios=[1.2, 1, 1, 1])
    ax_hs, ax_tp, ax_dir, ax_sum = axes
    # The summary has a bar per day or month of its own axis: on the time axis a day's bar
    # would fall outside a range that ends in the morning.
    ax_tp.sharex(ax_hs)
    ax_dir.sharex(ax_hs)
    for source, s in season.series.items():
        label, color = FLEET_SOURCES[source]
        x = _date_num(s.t_utc_ns)
        for ax, key, values in ((ax_hs, "hs", s.hs_m), (ax_tp, "tp", s.tp_s),
                                (ax_dir, "dir", s.dir_from_deg)):
            cuts = s.starts
            if key == "dir":  # no line across the 0/360 seam either
                seam = np.flatnonzero(np.abs(np.diff(values)) > 180.0) + 1
                cuts = np.union1d(cuts, seam).astype(np.intp)
            xx, yy = _broken(x, values, cuts)
            (line,) = ax.plot(xx, yy, color=color, lw=1.0, label=label)
            line.set_gid(f"{key}:{source}")
        if source == "sea_state" and np.isfinite(s.sigma_hs_m).any():
            xx, lo = _broken(x, s.hs_m - s.sigma_hs_m, s.starts)
            _, hi = _broken(x, s.hs_m + s.sigma_hs_m, s.starts)
            ax_hs.fill_between(xx, lo, hi, color=color, alpha=0.15, lw=0,
                               label="sea state +-1 sigma")
    ax_hs.set_ylabel("Hs [m]")
    ax_tp.set_ylabel("Tp [s]")
    ax_dir.set_ylabel("waves from [deg]")
    ax_dir.set_ylim(-5, 365)
    ax_dir.set_yticks([0, 90, 180, 270, 360], ["N 0", "E 90", "S 180", "W 270", "N 360"])
    ax_hs.legend(loc="upper left", fontsize=8, ncols=4)

    rows = season.summary
    if rows:
        mid = np.arange(len(rows), dtype=np.float64)
        ax_sum.vlines(mid, [r.p10_m for r in rows], [r.p90_m for r in rows], color="0.4",
                      lw=4, alpha=0.5, label="P10-P90")
        (p50,) = ax_sum.plot(mid, [r.p50_m for r in rows], "o", color="k", ms=4, label="P50")
        (pmax,) = ax_sum.plot(mid, [r.max_m for r in rows], "x", color="tab:red", ms=5,
                              label="max")
        p50.set_gid("summary:p50")
        pmax.set_gid("summary:max")
        ax_sum.legend(loc="upper left", fontsize=8, ncols=3)
        every = max(1, len(rows) // 31)  # at most some 31 labels, whatever the range
        ax_sum.set_xticks(mid[::every], [f"{r.label}\nn={r.n}" for r in rows[::every]],
                          fontsize=8)
        ax_sum.set_xlim(-0.7, len(rows) - 0.3)
    label = FLEET_SOURCES[season.summary_source][0] if season.summary_source else ""
    ax_sum.set_ylabel(f"Hs per {season.period} [m]")
    ax_sum.set_title(f"{'daily' if season.period == 'day' else 'monthly'} Hs percentiles "
                     f"({label})", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    pad = max((season.end_utc_ns - season.start_utc_ns) // 100, NS_PER_S)
    lim = _date_num(np.array([season.start_utc_ns - pad, season.end_utc_ns + pad]))
    ax_dir.set_xlim(float(lim[0]), float(lim[1]))
    locator = mdates.AutoDateLocator()  # type: ignore[no-untyped-call]
    ax_dir.xaxis.set_major_locator(locator)
    ax_dir.xaxis.set_major_formatter(
        mdates.ConciseDateFormatter(locator))  # type: ignore[no-untyped-call]
    ax_dir.set_xlabel("UTC")
    for ax in (ax_hs, ax_tp):
        ax.tick_params(labelbottom=False)
    ax_sum.set_xlabel(f"UTC {season.period}")
    counts = ", ".join(f"{FLEET_SOURCES[k][0]} {len(s.t_utc_ns)}"
                       for k, s in season.series.items())
    fig.suptitle(f"{season.vessel}: {iso_utc(season.start_utc_ns)[:16]} to "
                 f"{iso_utc(season.end_utc_ns)[:16]} UTC, {season.n_estimates} "
                 f"{'steady ' if season.steady_only else ''}estimates ({counts})")
    return fig


def _check_outdir(outdir: PathLike) -> Path:
    """OUTDIR exists and is a ``gateway reprocess`` output (UsageError otherwise)."""
    p = Path(outdir)
    shown = f"--fleet {os.fspath(outdir)}"
    if not p.exists():
        raise UsageError(f"{shown}: no such directory")
    if not p.is_dir():
        raise UsageError(f"{shown}: not a directory")
    if not (p / "estimates").is_dir() and not (p / "spans.parquet").is_file():
        raise UsageError(f"{shown}: not a gateway reprocess output (no estimates/ in it)")
    return p


def main_report_fleet(outdir: PathLike, vessel: str | None, out: PathLike, *,
                      date_from: str | None = None, date_to: str | None = None,
                      all_estimates: bool = False) -> int:
    """The ``gateway report --fleet`` command: arguments checked, the season drawn.

    Parameters
    ----------
    outdir : path
        ``--fleet OUTDIR``.
    vessel : str or None
        ``--vessel NAME`` (required).
    out : path
        ``-o``: the image.
    date_from, date_to : str, optional
        ``--from``, ``--to`` (see :func:`parse_utc_ns`).
    all_estimates : bool
        ``--all``: the estimates that are not steady too.

    Returns
    -------
    int
        0 when written; 2 for a bad argument (one line naming the flag; the flags and OUTDIR are
        checked before any table is read, the vessel against the table before drawing); 1
        otherwise.
    """
    try:
        if vessel is None or not vessel.strip():
            raise UsageError("--vessel: needed with --fleet (the ship whose season to draw)")
        start = parse_utc_ns(date_from, "--from") if date_from is not None else None
        end = parse_utc_ns(date_to, "--to", end=True) if date_to is not None else None
        if start is not None and end is not None and end <= start:
            raise UsageError(f"--to {date_to}: must be after --from {date_from}")
        path = check_report_output(out, [outdir])
        root = _check_outdir(outdir)
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            print(f"gateway report: {PYARROW_HINT}", file=sys.stderr)
            return 2
        season = load_season(root, vessel, start_utc_ns=start, end_utc_ns=end,
                             steady_only=not all_estimates)
        fig = draw_season(season)
        try:
            fig.savefig(path, dpi=100)
        except OSError:
            raise
        except Exception as e:  # a writer's own failure (pgf without LaTeX)
            raise ReportError(f"cannot write {path} as .{path.suffix[1:].lower()}: {e}") from e
    except UsageError as e:
        print(f"gateway report: {e}", file=sys.stderr)
        return 2
    except ReportError as e:
        print(f"gateway report: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"gateway report: cannot write {out}: {e}", file=sys.stderr)
        return 1
    src = FLEET_SOURCES[season.summary_source][0]
    print(f"Hs per {season.period} ({src}, m): n, P10, P50, P90, max")
    for r in season.summary:
        print(f"  {r.label}  {r.n:6d}  {r.p10_m:5.2f}  {r.p50_m:5.2f}  {r.p90_m:5.2f}  "
              f"{r.max_m:5.2f}")
    print(f"wrote {path}")
    return 0
