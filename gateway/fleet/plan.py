"""Planning a reprocessing run, pure (no Ray): recordings -> vessels -> continuous spans -> tasks.

:func:`find_recordings` expands the command line (files, directories searched for ``*.mcap``);
:func:`probe_file` reads what planning needs of one file without reading its messages (the
stored config's ``vessel.name``, the time range from the file's summary; a file without one, a
truncated file, is read once for its raw topics' times); :func:`plan_spans` groups the files by
vessel, orders them in time and cuts them into spans where the recording stops for longer than
``gap_s`` (by default :func:`estimator_memory_s` of the vessel's config: past it, an estimate
after the gap owes next to nothing to the data before it, so the two sides replay apart). A file
that cannot be probed (not MCAP) is a span of its own, which fails when run and is reported with
its file, never stopping the rest.

A span's :attr:`Span.span_id` is a digest of its vessel, its files (resolved path, size, mtime)
and the config given: a rerun recognises the spans it has done, and a changed input is a new
span.

:func:`split_spans` (``--split HOURS``) cuts a long span into pieces at whole multiples of the
piece length in UTC, so that one ship's year runs on many workers: each piece replays a warm-up
before its start (by default :func:`estimator_memory_s`) and a margin after its end, and keeps
only its own stretch (:class:`~gateway.replay.ReplayWindow`). The pieces' outputs, end to end,
cover the span once; an estimate of a piece equals the serial one as far as the estimators
forget in the warm-up (see the docstring there).
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import math
import os
import re
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from gateway.config import GatewayConfig
from gateway.errors import GatewayError
from gateway.recording import iter_messages, read_file_metadata
from gateway.replay import ReplayWindow

log = logging.getLogger(__name__)

#: The vessel of a file without a stored config, nor ``--vessel``.
UNKNOWN_VESSEL = "unknown"


@dataclass(frozen=True, slots=True)
class FileInfo:
    """What planning knows of one recording.

    Attributes
    ----------
    path : Path
        Resolved (absolute) path.
    vessel : str
        The stored config's ``vessel.name`` (or the override; :data:`UNKNOWN_VESSEL`).
    start_ns, end_ns : int or None
        UTC log times of its first and last message (None: none could be read).
    size : int
        Bytes.
    mtime_ns : int
        Modification time (part of the span's identity: a file rewritten is a new span).
    error : str
        Why the file could not be probed ('' when it could).
    """

    path: Path
    vessel: str
    start_ns: int | None
    end_ns: int | None
    size: int
    mtime_ns: int
    error: str = ""


@dataclass(frozen=True, slots=True)
class Span:
    """A continuous stretch of one vessel's recordings: one task.

    Attributes
    ----------
    span_id : str
        16 hex digits, stable across runs for the same inputs (see the module docstring).
    vessel : str
    files : tuple of FileInfo
        In time order.
    start_ns, end_ns : int or None
        The first file's start and the last file's end.
    gaps_s : tuple of float
        The silences between consecutive files (each at most the gap threshold).
    window : ReplayWindow or None
        A piece of a split span (:func:`split_spans`): what of ``files`` is read and what of the
        output kept; ``start_ns``, ``end_ns`` are then the piece's own stretch. None: all.
    """

    span_id: str
    vessel: str
    files: tuple[FileInfo, ...]
    start_ns: int | None
    end_ns: int | None
    gaps_s: tuple[float, ...] = ()
    window: ReplayWindow | None = None

    @property
    def paths(self) -> list[Path]:
        """The files' paths, in time order."""
        return [f.path for f in self.files]

    @property
    def size(self) -> int:
        """Bytes of input (what the ETA counts by)."""
        return sum(f.size for f in self.files)


def find_recordings(args: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """The recordings named on the command line: files as given, directories searched
    recursively for ``*.mcap``; resolved, without duplicates, in a stable order.

    Raises
    ------
    GatewayError
        An argument that is neither a file nor a directory, or no recording at all.
    """
    out: dict[Path, None] = {}
    for a in args:
        p = Path(a)
        if p.is_dir():
            for q in sorted(p.rglob("*.mcap")):
                if q.is_file() and not q.name.startswith("."):
                    out.setdefault(q.resolve(), None)
        elif p.is_file():
            out.setdefault(p.resolve(), None)
        else:
            raise GatewayError(f"{a}: no such file or directory")
    if not out:
        raise GatewayError("no recordings (*.mcap) found in the arguments")
    return list(out)


def _vessel_of(meta: dict[str, dict[str, str]]) -> str | None:
    """``vessel.name`` of a stored config (its TOML only: no RAO file is read), else None."""
    toml = meta.get("gateway.config", {}).get("toml")
    if toml is None:
        return None
    try:
        doc = tomllib.loads(toml)
    except tomllib.TOMLDecodeError:
        return None
    vessel = doc.get("vessel")
    name = vessel.get("name", "vessel") if isinstance(vessel, dict) else "vessel"
    return name if isinstance(name, str) and name else "vessel"


def _time_range(path: Path) -> tuple[int | None, int | None]:
    """First and last log time: the summary's statistics when the file has them, else one
    streaming pass over its raw topics (a truncated file: as far as it goes)."""
    try:
        from mcap.reader import make_reader

        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        st = summary.statistics if summary is not None else None
        if st is not None and st.message_count > 0:
            return int(st.message_start_time), int(st.message_end_time)
    except Exception:  # any damage: fall back to the salvaging reader
        pass
    stream = iter_messages([path], lambda topic: topic.startswith("/raw/"))
    try:
        for _m in stream:
            pass
    finally:
        stream.close()
    fs = stream.files[0]
    return fs.first_log_time_ns, fs.last_log_time_ns


def probe_file(path: Path, vessel: str | None = None) -> FileInfo:
    """What :func:`plan_spans` needs of one file; never raises for a bad file (``error``).

    Parameters
    ----------
    path : Path
        A recording (resolved).
    vessel : str, optional
        The override (``--vessel``): the file's own vessel is not read.
    """
    st = path.stat()
    try:
        meta = read_file_metadata(path)
        start, end = _time_range(path)
    except (GatewayError, OSError) as e:
        return FileInfo(path, vessel or UNKNOWN_VESSEL, None, None, st.st_size, st.st_mtime_ns,
                        str(e) or type(e).__name__)
    name = vessel or _vessel_of(meta) or UNKNOWN_VESSEL
    return FileInfo(path, name, start, end, st.st_size, st.st_mtime_ns)


def estimator_memory_s(cfg: GatewayConfig | None) -> float:
    """How long the estimators remember: a recording gap longer than this ends a span.

    The longest of: the motion-RAO estimator's longest change-test record (``record_s`` times
    ``2**(change_scales - 1)``) and three e-folding times of its memory (``3 * memory_s``: data
    older than that weighs less than e^-3, 5 %); the GPS-velocity estimator's window with its
    splitter margin, and the age up to which its remembered readings decide ambiguities
    (``memory_max_age_s``); the fusion's ``previous_max_age_s`` and ``max_age_s + stall_s``.
    Plus the longest publish period as a margin (an estimate due at the gap's edge). An infinite
    ``memory_s`` gives ``math.inf``: spans are never cut by a gap.

    Parameters
    ----------
    cfg : GatewayConfig or None
        None: the estimators' defaults (a recording whose stored config cannot be parsed).

    Returns
    -------
    float
        Seconds (``math.inf`` possible); 21,630 s (6 h) with the defaults.
    """
    from gateway.estimators.gps_velocity.params import GpsVelocityParams
    from gateway.estimators.motion_rao.params import MotionRaoParams
    from gateway.estimators.sea_state.params import SeaStateParams

    m = cfg.motion_rao if cfg is not None else MotionRaoParams()
    g = cfg.gps_velocity if cfg is not None else GpsVelocityParams()
    fused = cfg.sea_state if cfg is not None else SeaStateParams()
    parts = [m.record_s * 2 ** max(0, m.change_scales - 1), 3.0 * m.memory_s,
             (g.window_samples + g.margin_samples) / g.fs_hz, g.memory_max_age_s]
    if fused is not None:
        parts += [fused.previous_max_age_s, fused.max_age_s + fused.stall_s]
    periods = [p for p in (m.publish_period_s, g.publish_period_s) if math.isfinite(p)]
    return max(parts) + max(periods, default=0.0)


def _span_id(vessel: str, files: Sequence[FileInfo], config_key: str) -> str:
    h = hashlib.sha256()
    h.update(f"{vessel}\0{config_key}\0".encode("utf-8", "surrogatepass"))
    for f in files:
        h.update(f"{f.path}\0{f.size}\0{f.mtime_ns}\0".encode("utf-8", "surrogatepass"))
    return h.hexdigest()[:16]


def plan_spans(files: Iterable[FileInfo], gap_s: float | dict[str, float], *,
               config_key: str = "") -> list[Span]:
    """Group files by vessel and cut each vessel's files into continuous spans.

    Parameters
    ----------
    files : iterable of FileInfo
    gap_s : float or dict
        The gap threshold, s, or one per vessel (a vessel missing from the dict: no cut). A
        silence between one file's end and the next one's start longer than this starts a new
        span; overlapping files stay together.
    config_key : str
        The config given for the run ('' for the stored ones): part of each span's identity.

    Returns
    -------
    list of Span
        By vessel, then time; files that could not be probed (``error``) one span each, last.
    """
    by_vessel: dict[str, list[FileInfo]] = {}
    bad: list[FileInfo] = []
    for f in files:
        if f.error or f.start_ns is None or f.end_ns is None:
            bad.append(f)
        else:
            by_vessel.setdefault(f.vessel, []).append(f)
    spans: list[Span] = []
    for vessel in sorted(by_vessel):
        threshold = gap_s.get(vessel, math.inf) if isinstance(gap_s, dict) else gap_s
        limit_ns = math.inf if math.isinf(threshold) else int(threshold * 1e9)
        ordered = sorted(by_vessel[vessel], key=lambda f: (f.start_ns or 0, str(f.path)))
        cur: list[FileInfo] = []
        end_ns = 0
        for f in ordered:
            assert f.start_ns is not None and f.end_ns is not None
            if cur and f.start_ns - end_ns > limit_ns:
                spans.append(_span(vessel, cur, config_key))
                cur = []
            cur.append(f)
            end_ns = max(end_ns, f.end_ns) if len(cur) > 1 else f.end_ns
        if cur:
            spans.append(_span(vessel, cur, config_key))
    for f in sorted(bad, key=lambda f: str(f.path)):
        spans.append(Span(_span_id(f.vessel, [f], config_key), f.vessel, (f,), f.start_ns,
                          f.end_ns))
    return spans


def _gaps_s(files: Sequence[FileInfo]) -> tuple[float, ...]:
    """The silences between consecutive files (in time order), s: from the latest end so far
    to the next start, 0 where they overlap."""
    out: list[float] = []
    end: int | None = None
    for f in files:
        if f.start_ns is None or f.end_ns is None:
            continue
        if end is not None:
            out.append(max(0.0, (f.start_ns - end) / 1e9))
        end = f.end_ns if end is None else max(end, f.end_ns)
    return tuple(out)


def _span(vessel: str, files: list[FileInfo], config_key: str) -> Span:
    start = files[0].start_ns
    end = max(f.end_ns for f in files if f.end_ns is not None)
    return Span(_span_id(vessel, files, config_key), vessel, tuple(files), start, end,
                _gaps_s(files))


#: Seconds read past a piece's end, for records stamped before it but made from later data.
SPLIT_MARGIN_S = 120.0


def split_spans(spans: Iterable[Span], piece_s: float, warmup_s: float | dict[str, float], *,
                margin_s: float = SPLIT_MARGIN_S, config_key: str = "") -> list[Span]:
    """Cut spans longer than ``piece_s`` into pieces that can run in parallel.

    Parameters
    ----------
    spans : iterable of Span
        From :func:`plan_spans` (unsplit).
    piece_s : float
        Piece length, s. The cuts fall on whole multiples of it in UTC (``86400``: midnights),
        so the pieces of a span that grows keep their identities; a last piece shorter than
        half of it joins the one before.
    warmup_s : float or dict
        Seconds replayed before a piece's start and dropped (one per vessel: a vessel missing
        from the dict gets 0). Its files are part of the piece.
    margin_s : float
        Seconds replayed after a piece's end (:data:`SPLIT_MARGIN_S`).
    config_key : str
        As for :func:`plan_spans`.

    Returns
    -------
    list of Span
        In order; a span that needs no cut (or could not be probed) as it was. The first piece
        of a span reads from the span's start, the last to its end.

    Notes
    -----
    A piece's estimates equal the serial replay's only as far as the estimators forget in the
    warm-up: the motion-RAO memory decays as ``exp(-age / memory_s)``, and what is learned once
    and then held (the GPS-compass delay after the last turn, the current while it stays
    observable, the hull lags' calibration) is learned again only if the warm-up has it.
    ``gateway reprocess`` without ``--split`` gives the serial result exactly.
    """
    if not (math.isfinite(piece_s) and piece_s > 0):
        raise ValueError(f"piece_s must be a finite number > 0 (got {piece_s})")
    step = int(piece_s * 1e9)
    margin = int(margin_s * 1e9)
    out: list[Span] = []
    for span in spans:
        if span.start_ns is None or span.end_ns is None or span.window is not None \
                or span.end_ns - span.start_ns <= step + step // 2:
            out.append(span)
            continue
        w = warmup_s.get(span.vessel, 0.0) if isinstance(warmup_s, dict) else warmup_s
        warm = int(w * 1e9) if math.isfinite(w) else span.end_ns - span.start_ns
        cuts = list(range((span.start_ns // step + 1) * step, span.end_ns, step))
        if cuts and span.end_ns - cuts[-1] < step // 2:
            cuts.pop()
        if cuts and cuts[0] - span.start_ns < step // 2:
            cuts.pop(0)
        if not cuts:
            out.append(span)
            continue
        bounds: list[int | None] = [None, *cuts, None]
        for a, b in itertools.pairwise(bounds):
            win = ReplayWindow(feed_from_ns=None if a is None else a - warm, emit_from_ns=a,
                               emit_until_ns=b, feed_until_ns=None if b is None else b + margin)
            lo = span.start_ns if win.feed_from_ns is None else win.feed_from_ns
            hi = span.end_ns + 1 if win.feed_until_ns is None else win.feed_until_ns
            files = [f for f in span.files if f.end_ns is not None and f.start_ns is not None
                     and f.end_ns >= lo and f.start_ns < hi]
            key = f"{config_key}\0{win.metadata()}"
            start = span.start_ns if a is None else a
            end = span.end_ns if b is None else b
            out.append(Span(_span_id(span.vessel, files, key), span.vessel, tuple(files),
                            start, end, _gaps_s(files), win))
    return out


def vessel_gaps_s(files: Sequence[FileInfo], cfg: GatewayConfig | None = None,
                  override_s: float | None = None) -> dict[str, float]:
    """The gap threshold of each vessel: ``override_s`` (``--span-gap``), else
    :func:`estimator_memory_s` of ``cfg`` (``-c``), else of the stored config of the vessel's
    first file (the defaults when it cannot be parsed: its RAO file gone, say)."""
    from gateway.replay import config_of_recording

    out: dict[str, float] = {}
    for f in files:
        if f.vessel in out or f.error:
            continue
        if override_s is not None:
            out[f.vessel] = override_s
            continue
        if cfg is not None:
            out[f.vessel] = estimator_memory_s(cfg)
            continue
        try:
            out[f.vessel] = estimator_memory_s(config_of_recording([f.path]))
        except GatewayError:
            out[f.vessel] = estimator_memory_s(None)
    return out


def vessel_slug(vessel: str) -> str:
    """A vessel name as a directory name: letters, digits, ``.-_`` kept, the rest ``_``."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", vessel).strip("._") or "vessel"
    return slug[:80]


def output_name(span: Span) -> str:
    """The span's derived MCAP under OUTDIR: ``<vessel>/<first start UTC>_<span_id>.mcap``."""
    import time

    stamp = "unknown"
    if span.start_ns is not None:
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(span.start_ns // 1_000_000_000))
    return f"{vessel_slug(span.vessel)}/{stamp}_{span.span_id}.mcap"


def plan_run(recordings: Iterable[str | os.PathLike[str]], outdir: str | os.PathLike[str], *,
             config: str | os.PathLike[str] | None = None, vessel: str | None = None,
             span_gap_s: float | None = None, split_s: float | None = None,
             warmup_s: float | None = None) -> list[Span]:
    """The spans of a ``gateway reprocess`` run, from its command line's values.

    Parameters
    ----------
    recordings : iterable of path
        Files and directories (:func:`find_recordings`); what lies under ``outdir`` is left out
        (an OUTDIR inside the recordings' tree holds outputs, not inputs).
    outdir : path
    config : path, optional
        ``-c``: its path and bytes are part of every span's identity, with the gateway version,
        so that a rerun with another config (or gateway) runs again instead of skipping.
    vessel : str, optional
        ``--vessel``.
    span_gap_s : float, optional
        ``--span-gap`` (default :func:`estimator_memory_s`).
    split_s, warmup_s : float, optional
        ``--split`` (in seconds here) and ``--warmup`` (default: the estimators' memory);
        see :func:`split_spans`.

    Returns
    -------
    list of Span

    Raises
    ------
    GatewayError
        No recordings, or an argument that is neither a file nor a directory.
    ConfigError
        ``config`` cannot be read or is not valid.
    """
    from gateway import __version__
    from gateway.config import load_config

    cfg = load_config(config) if config else None
    out_resolved = Path(outdir).resolve()
    paths = [p for p in find_recordings(recordings) if not p.is_relative_to(out_resolved)]
    infos = [probe_file(p, vessel) for p in paths]
    key = __version__
    if config:
        conf = Path(config).resolve()
        key += f"\0{conf}\0{hashlib.sha256(conf.read_bytes()).hexdigest()}"
    gaps = vessel_gaps_s(infos, cfg, span_gap_s)
    spans = plan_spans(infos, gaps, config_key=key)
    if split_s is not None:
        # both defaults are the estimators' memory: each vessel's stored config (and its RAO
        # file) read once
        warmup = gaps if warmup_s is None and span_gap_s is None else \
            vessel_gaps_s(infos, cfg, warmup_s)
        longest = max(warmup.values(), default=0.0)
        if longest > split_s / 2:
            log.warning("--split %g h with a warm-up of %.1f h: a piece replays up to %.1f times "
                        "its own stretch; pieces several times the warm-up cost less",
                        split_s / 3600, longest / 3600, 1 + longest / split_s)
        spans = split_spans(spans, split_s, warmup, config_key=key)
    return spans
