"""The fleet table in Parquet: a row per estimate of every span, and a table of the spans.

Layout under OUTDIR: ``estimates/<vessel>/<span_id>.parquet``, one file per span written by its
task (streamed in row groups of :data:`ROW_GROUP`: memory bounded however long the span), read
together as one table by :func:`read_estimates`; ``spans.parquet`` one row per span, written by
the driver from the manifest (:func:`write_spans`).

Columns of the estimates (:data:`ESTIMATE_SCHEMA`): ``vessel``, ``span_id``, ``t_utc_ns`` (the
record's time: the end of the estimate's window), ``source`` (``motion_rao``, ``gps_velocity``,
``sea_state``), ``hs_m``, ``tp_s``, ``wp_rad_s``, ``rel_dir_deg``, ``dir_from_deg``, ``steady``,
``sigma_hs_m``, ``sigma_tp_s``, ``sigma_wp_rad_s``, ``sigma_dir_deg``; null where a source has
none (the motion-RAO message carries no sigmas; a GPS-velocity record counts with its
directional fit where the fit was accepted, sigmas included, as the fusion does, else with
eq. 9's Hs and its first component's period and direction, without sigmas).

pyarrow is imported here at module level: the package's other modules import this one lazily.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from gateway.estimators.gps_velocity.results import accepted_fit
from gateway.samples import Record

#: Rows buffered before a row group is written.
ROW_GROUP = 8192

#: The wave topics a row is made of, and the source each is.
SOURCES = {"/waves/motion_rao": "motion_rao", "/waves/gps_velocity": "gps_velocity",
           "/waves/sea_state": "sea_state"}

_FLOATS = ("hs_m", "tp_s", "wp_rad_s", "rel_dir_deg", "dir_from_deg", "sigma_hs_m", "sigma_tp_s",
           "sigma_wp_rad_s", "sigma_dir_deg")

ESTIMATE_SCHEMA = pa.schema(
    [pa.field("vessel", pa.string(), nullable=False),
     pa.field("span_id", pa.string(), nullable=False),
     pa.field("t_utc_ns", pa.int64(), nullable=False),
     pa.field("source", pa.string(), nullable=False)]
    + [pa.field(k, pa.float64()) for k in _FLOATS[:5]]
    + [pa.field("steady", pa.bool_())]
    + [pa.field(k, pa.float64()) for k in _FLOATS[5:]])

SPAN_SCHEMA = pa.schema([
    pa.field("span_id", pa.string(), nullable=False),
    pa.field("vessel", pa.string(), nullable=False),
    pa.field("status", pa.string(), nullable=False),  # done, failed
    pa.field("files", pa.list_(pa.string())),
    pa.field("start_ns", pa.int64()),
    pa.field("end_ns", pa.int64()),
    pa.field("warmup_from_ns", pa.int64()),  # a piece of a split span: read from here
    pa.field("frames", pa.int64()),
    pa.field("records", pa.int64()),
    pa.field("estimates", pa.int64()),
    pa.field("gaps", pa.list_(pa.string())),
    pa.field("errors", pa.list_(pa.string())),
    pa.field("output", pa.string()),
    pa.field("wall_s", pa.float64()),
])


def _num(v: object) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def estimate_row(vessel: str, span_id: str, rec: Record) -> dict[str, Any] | None:
    """One row of the estimates table from a ``/waves/...`` record, None for another topic.

    Parameters
    ----------
    vessel, span_id : str
    rec : Record
        A record replay wrote.

    Returns
    -------
    dict or None
        The columns of :data:`ESTIMATE_SCHEMA`.
    """
    source = SOURCES.get(rec.topic)
    if source is None:
        return None
    m: Mapping[str, Any] = rec.message
    row: dict[str, Any] = {"vessel": vessel, "span_id": span_id, "t_utc_ns": int(rec.log_time_ns),
                           "source": source}
    for k in _FLOATS:
        row[k] = _num(m.get(k))
    steady = m.get("steady")
    row["steady"] = steady if isinstance(steady, bool) else None
    fit = accepted_fit(m) if source == "gps_velocity" else None
    if fit is not None:
        # the figures the sea state used: the directional fit's, with its sigmas
        for k in _FLOATS:
            row[k] = _num(fit.get(k))
    elif source == "gps_velocity":
        comps = m.get("components")
        first = comps[0] if isinstance(comps, list) and comps and isinstance(comps[0], dict) \
            else {}
        period = _num(first.get("period_s"))
        row["tp_s"] = period
        row["wp_rad_s"] = 2.0 * math.pi / period if period else None
        row["rel_dir_deg"] = _num(first.get("rel_dir_deg"))
        row["dir_from_deg"] = _num(first.get("dir_from_deg"))
    return row


class EstimateWriter:
    """One span's rows to ``path`` in row groups (at most :data:`ROW_GROUP` rows held), written
    to a temporary file and renamed into place on :meth:`close` (a killed task leaves none).

    Parameters
    ----------
    path : Path
    vessel, span_id : str
    """

    def __init__(self, path: Path, vessel: str, span_id: str) -> None:
        self.path = path
        self.vessel = vessel
        self.span_id = span_id
        self.rows = 0
        self._tmp = path.with_name(f".{path.name}.partial")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = pq.ParquetWriter(self._tmp, ESTIMATE_SCHEMA)
        self._buf: list[dict[str, Any]] = []

    def offer(self, batch: Sequence[Record]) -> None:
        """Replay's ``on_records``: keeps the wave estimates of a batch."""
        for r in batch:
            if r.topic in SOURCES:
                row = estimate_row(self.vessel, self.span_id, r)
                if row is not None:
                    self._buf.append(row)
        if len(self._buf) >= ROW_GROUP:
            self._flush()

    def _flush(self) -> None:
        if self._buf:
            self._writer.write_table(pa.Table.from_pylist(self._buf, schema=ESTIMATE_SCHEMA))
            self.rows += len(self._buf)
            self._buf = []

    def close(self) -> None:
        """Write what is left and move the file into place."""
        self._flush()
        self._writer.close()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Drop the partial file (the span failed)."""
        try:
            self._writer.close()
        finally:
            self._tmp.unlink(missing_ok=True)


def write_spans(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """The spans table (:data:`SPAN_SCHEMA`), written atomically (a temporary file renamed)."""
    cols = {f.name: [r.get(f.name) for r in rows] for f in SPAN_SCHEMA}
    table = pa.Table.from_pydict(cols, schema=SPAN_SCHEMA)
    tmp = path.with_name(f".{path.name}.partial")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def read_estimates(outdir: str | os.PathLike[str], *, vessel: str | None = None,
                   source: str | None = None) -> pa.Table:
    """The estimates of every span under OUTDIR as one table, sorted by vessel and time.

    Parameters
    ----------
    outdir : path
        A ``gateway reprocess`` output directory.
    vessel, source : str, optional
        Only this vessel's rows, this source's.

    Returns
    -------
    pyarrow.Table
        :data:`ESTIMATE_SCHEMA`; empty when nothing was done yet.
    """
    files = sorted(p for p in (Path(outdir) / "estimates").rglob("*.parquet")
                   if not p.name.startswith("."))
    if not files:
        return ESTIMATE_SCHEMA.empty_table()
    import pyarrow.compute as pc

    parts = []
    for f in files:
        t = pq.read_table(f, schema=ESTIMATE_SCHEMA)
        if vessel is not None:
            t = t.filter(pc.equal(t["vessel"], vessel))
        if source is not None:
            t = t.filter(pc.equal(t["source"], source))
        parts.append(t)
    table = pa.concat_tables(parts)
    return table.sort_by([("vessel", "ascending"), ("t_utc_ns", "ascending"),
                          ("source", "ascending")])


def read_spans(outdir: str | os.PathLike[str]) -> pa.Table:
    """The spans table of OUTDIR (:data:`SPAN_SCHEMA`; empty when there is none)."""
    p = Path(outdir) / "spans.parquet"
    if not p.is_file():
        return SPAN_SCHEMA.empty_table()
    return pq.read_table(p, schema=SPAN_SCHEMA)
