"""A small Python API for analysis in notebooks: recordings as numpy arrays or message iterators.

Example::

    from gateway.api import open_recording, open_fleet_table
    rec = open_recording("recordings/gateway_20261213T120000Z.mcap")
    rec.topics()                                  # {'/raw/gyro': 36000, '/gyro/heading': ...}
    h = rec.arrays("/gyro/heading")               # {'log_time_ns': int64[], 'heading_deg': ...}
    for m in rec.messages("/gps/velocity"): ...   # DecodedMessage objects
    rec.problems()                                # [] or what was skipped in damaged files
    w = rec.waves()       # the three /waves/ topics side by side, each as columns
    s = rec.sea_state()   # the fused sea state with its weights as columns (w_hs_motion_rao, ...)
    t = open_fleet_table("reprocessed/")          # gateway reprocess: a pyarrow Table

A decoded topic that is not in the files (a recording made with ``record`` of raw topics only, or
an imported log) is decoded from ``/raw/<sensor>`` on the fly with the very pipelines replay uses,
so the numbers are the same as ``gateway replay`` would write. Several files (a rotated day) are
merged in time order; memory holds only the arrays asked for.

Damaged files (truncated, corrupt chunks, undecodable messages) are read as far as they go, as by
``gateway inspect``: :meth:`Recording.status` and :meth:`Recording.problems` say what was lost.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gateway.config import GatewayConfig
from gateway.recording import FileStatus, MessageStream, iter_messages
from gateway.replay import Replayer, config_of_recording
from gateway.samples import Record


def _columns(rows: Sequence[tuple[int, int, dict[str, Any]]],
             fields: Sequence[str] | None) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {
        "log_time_ns": np.array([r[0] for r in rows], dtype=np.int64),
        "publish_time_ns": np.array([r[1] for r in rows], dtype=np.int64),
    }
    names: list[str] = list(fields) if fields is not None else []
    if fields is None:
        seen: set[str] = set()
        for _lt, _pt, m in rows:
            for k in m:
                if k not in seen:
                    seen.add(k)
                    names.append(k)
    for k in names:
        vals = [m.get(k) for _lt, _pt, m in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds and kinds <= {int, float, bool}:
            # Missing values (a field the device did not send) are NaN, never 0.
            out[k] = np.array([np.nan if v is None else float(v) for v in vals], dtype=float)
        elif kinds and all(issubclass(t, list) for t in kinds):
            out[k] = np.array(vals, dtype=object)
        else:
            out[k] = np.array(vals, dtype=object)
    return out


class Recording:
    """One or more MCAP files of one run (see :func:`open_recording`)."""

    def __init__(self, paths: Iterable[str | Path]) -> None:
        self.paths = sorted(Path(p) for p in paths)
        if not self.paths:
            raise ValueError("no files given")
        self._status: list[FileStatus] | None = None

    def topics(self) -> dict[str, int]:
        """Topic -> message count (of the messages that could be read)."""
        counts: dict[str, int] = {}
        stream = iter_messages(self.paths)
        for m in stream:
            counts[m.topic] = counts.get(m.topic, 0) + 1
        self._status = stream.files
        return counts

    def status(self) -> list[FileStatus]:
        """How reading each file went, over all its topics: truncation, the chunks skipped
        (:attr:`FileStatus.skipped_chunks`, with the messages lost), undecodable messages.

        Read once (by this or :meth:`topics`) and kept.
        """
        if self._status is None:
            self.topics()
        return self._status if self._status is not None else []

    def problems(self) -> list[str]:
        """What was lost in the files, one line each (``name: problem``); empty when sound."""
        return [f"{s.path.name}: {p}" for s in self.status() for p in s.problems()]

    @property
    def config(self) -> GatewayConfig:
        """The config stored in the recording."""
        return config_of_recording(self.paths)

    def messages(self, topics: str | Iterable[str] | None = None) -> MessageStream:
        """Decoded messages of the topics (all by default), in log-time order; the stream's
        ``files`` say what was skipped in the topics read."""
        return iter_messages(self.paths, topics)

    def arrays(self, topic: str, fields: Sequence[str] | None = None,
               cfg: GatewayConfig | None = None) -> dict[str, np.ndarray]:
        """A topic as columns: ``log_time_ns``, ``publish_time_ns`` and one array per field.

        Numbers and booleans become float arrays with NaN where a message lacks the field;
        anything else (strings, lists) an object array. A decoded topic missing from the files
        is decoded from the raw topic with the same pipeline as replay (``cfg`` overrides the
        stored config).
        """
        rows = [(m.log_time_ns, m.publish_time_ns, m.message)
                for m in iter_messages(self.paths, [topic])]
        if not rows and not topic.startswith("/raw/"):
            rows = [(r.log_time_ns, r.publish_time_ns, dict(r.message))
                    for r in self.decode(topic, cfg)]
        return _columns(rows, fields)

    def sea_state(self, cfg: GatewayConfig | None = None) -> dict[str, np.ndarray]:
        """``/waves/sea_state`` as columns (:meth:`arrays`), its weights flattened: one float
        column ``w_<figure>_<source>`` per figure (``hs``, ``wp``, ``dir``) and source
        (``motion_rao``, ``gps_velocity``), 0 where the source did not contribute, and
        ``n_sources``. A recording made before the topic existed gets it from the raw topics
        (:meth:`arrays`)."""
        cols = self.arrays("/waves/sea_state", cfg=cfg)
        weights = cols.get("weights", np.array([], dtype=object))
        for fig in ("hs", "wp", "dir"):
            for src in ("motion_rao", "gps_velocity"):
                cols[f"w_{fig}_{src}"] = np.array(
                    [float((w or {}).get(fig, {}).get(src, 0.0)) for w in weights], dtype=float)
        cols["n_sources"] = np.array([len(s or ()) for s in cols.get("sources", [])], dtype=float)
        return cols

    def waves(self, cfg: GatewayConfig | None = None) -> dict[str, dict[str, np.ndarray]]:
        """The three wave topics side by side: ``/waves/motion_rao``, ``/waves/gps_velocity``
        and ``/waves/sea_state`` (:meth:`sea_state`), each as columns on its own times."""
        return {"/waves/motion_rao": self.arrays("/waves/motion_rao", cfg=cfg),
                "/waves/gps_velocity": self.arrays("/waves/gps_velocity", cfg=cfg),
                "/waves/sea_state": self.sea_state(cfg)}

    def decode(self, topic: str, cfg: GatewayConfig | None = None) -> list[Record]:
        """Records of a decoded topic, produced from the raw topics by the replay pipeline."""
        got: list[Record] = []

        def sink(batch: Sequence[Record]) -> None:
            got.extend(r for r in batch if r.topic == topic)

        rp = Replayer(cfg or self.config, sink)
        for m in iter_messages(self.paths, [t for t in (f"/raw/{s.name}"
                                                        for s in rp.cfg.sensors)]):
            rp.feed(m)
        return got


def open_recording(*paths: str | Path) -> Recording:
    """Open one or more MCAP files (e.g. a rotated day, in any order) for analysis."""
    flat: list[str | Path] = []
    for p in paths:
        flat.extend(sorted(Path(p).glob("*.mcap")) if Path(p).is_dir() else [p])
    return Recording(flat)


def open_fleet_table(outdir: str | Path, *, vessel: str | None = None,
                     source: str | None = None) -> Any:
    """The fleet table of a ``gateway reprocess`` output directory: a row per estimate.

    Parameters
    ----------
    outdir : path
        The ``-o OUTDIR`` of ``gateway reprocess``.
    vessel : str, optional
        Only this vessel's rows.
    source : str, optional
        Only ``motion_rao``, ``gps_velocity`` or ``sea_state``.

    Returns
    -------
    pyarrow.Table
        Columns ``vessel``, ``span_id``, ``t_utc_ns``, ``source``, ``hs_m``, ``tp_s``,
        ``wp_rad_s``, ``rel_dir_deg``, ``dir_from_deg``, ``steady``, ``sigma_hs_m``,
        ``sigma_tp_s``, ``sigma_wp_rad_s``, ``sigma_dir_deg`` (null where a source has none),
        sorted by vessel and time (``.to_pydict()``, ``.column(...).to_numpy()``; no pandas).

    Raises
    ------
    ImportError
        pyarrow is not installed (the extra ``fleet``).
    """
    return _fleet_table().read_estimates(outdir, vessel=vessel, source=source)


def open_fleet_spans(outdir: str | Path) -> Any:
    """The spans of a ``gateway reprocess`` output directory (a pyarrow Table): per span its
    ``span_id``, ``vessel``, ``status`` (``done``, ``failed``), ``files``, ``start_ns``,
    ``end_ns``, ``frames``, ``records``, ``estimates``, ``gaps``, ``errors``, ``output``,
    ``wall_s``. ImportError without pyarrow."""
    return _fleet_table().read_spans(outdir)


def _fleet_table() -> Any:
    try:
        from gateway.fleet import table
    except ImportError as e:
        from gateway.fleet import MISSING_EXTRA

        raise ImportError(MISSING_EXTRA) from e
    return table
