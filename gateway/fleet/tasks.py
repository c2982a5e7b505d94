"""One span replayed as one Ray task, and the resumable run of all of them.

:func:`run_span` is the task: :func:`gateway.replay.replay` on the span's files with the very
processors ``gateway replay`` uses (:func:`gateway.processing.processors_for`), its output MCAP
written to a temporary name in OUTDIR and renamed into place (so a killed task leaves nothing
that looks done), the wave estimates streamed to the span's Parquet part on the way
(:class:`~gateway.fleet.table.EstimateWriter`). The bytes are replay's: an unsplit span's MCAP
equals a serial ``gateway replay`` of the same files (the same paths, the same config); a piece
of a split span (:func:`~gateway.fleet.plan.split_spans`) is replay with its window.

:func:`reprocess` is the driver: a local Ray instance (``ray.init(num_cpus=workers)``) or a
cluster (``address``), at most ``2 * workers`` tasks in flight (a bounded queue however many
spans), each retried by Ray (``max_retries``; ``retry_exceptions`` too, so a corrupt file is
retried like a killed worker) and then reported with its files, never stopping the rest. The
manifest ``OUTDIR/manifest.json`` (written atomically after every span) records the spans done;
a rerun skips those whose outputs are still there, so an interrupted run resumes. At the end
``OUTDIR/spans.parquet`` is written from it. On a terminal, the running tasks report their
progress every :data:`REPORT_S` through a bounded Ray queue (a report that finds it full is
dropped, counted in the span's entry), so the progress line moves within a long span.

On a cluster, every node must see the recordings, the config and OUTDIR at the same paths (a
shared file system) and have the gateway installed.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from gateway.clock import iso_utc
from gateway.fleet.plan import Span, output_name, vessel_slug
from gateway.fleet.progress import Progress

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "gateway.reprocess.manifest"


def estimates_name(span: Span) -> str:
    """The span's Parquet part under OUTDIR: ``estimates/<vessel>/<span_id>.parquet``."""
    return f"estimates/{vessel_slug(span.vessel)}/{span.span_id}.parquet"


def _crash_if_asked(span: Span, crash_hook: str | None) -> None:
    """Test-only: ``crash_hook`` ``NAME`` kills this worker process (SIGKILL) when the span has
    a file of that name; ``NAME@MARKER`` only while the file MARKER does not exist (it is made
    first: the retry then runs)."""
    if not crash_hook:
        return
    name, _, marker = crash_hook.partition("@")
    if name not in {p.name for p in span.paths}:
        return
    if marker:
        if os.path.exists(marker):
            return
        Path(marker).touch()
    os.kill(os.getpid(), signal.SIGKILL)


#: Seconds of wall time between a task's progress reports.
REPORT_S = 1.0
#: Reports waiting for the driver at most (more are dropped, counted in the span's entry).
REPORT_QUEUE = 256


class _Reporter:
    """A task's progress reports to the driver's queue: one every :data:`REPORT_S` at most,
    never blocking (a full queue drops the report and counts it)."""

    def __init__(self, span: Span, queue: Any) -> None:
        self.span, self.queue = span, queue
        self.dropped = 0
        self._last = 0.0

    def __call__(self, st: Any) -> None:
        now = time.perf_counter()
        if now - self._last < REPORT_S:
            return
        self._last = now
        from ray.util.queue import Full

        try:
            self.queue.put_nowait((self.span.span_id, st.messages_in,
                                   _kept_s(self.span, st.first_ns, st.last_ns)))
        except Full:
            self.dropped += 1


def run_span(span: Span, outdir: str, config_path: str | None = None,
             crash_hook: str | None = None, progress_queue: Any = None) -> dict[str, Any]:
    """Replay one span into OUTDIR; the task (runs in a Ray worker, or inline).

    Parameters
    ----------
    span : Span
    outdir : str
        The run's output directory.
    config_path : str, optional
        ``-c``: this config instead of the one stored in the recordings (read here, in the
        worker; relative paths in a stored one resolve as ``replay`` resolves them).
    crash_hook : str, optional
        Test-only (:func:`_crash_if_asked`).
    progress_queue : ray.util.queue.Queue, optional
        Where to report ``(span_id, frames, recording s)`` while the span runs
        (:class:`_Reporter`).

    Returns
    -------
    dict
        The span's manifest entry (JSON): ``status`` ``done``, the outputs, frames, records,
        estimates, gaps, the problems replay reported (``errors``), the worker's peak memory.

    Raises
    ------
    Exception
        Whatever replay raises (a file that is not MCAP, a config that does not match): the
        driver reports it with the span's files.
    """
    from gateway.config import load_config
    from gateway.fleet.table import EstimateWriter
    from gateway.processing import processors_for
    from gateway.replay import replay

    _crash_if_asked(span, crash_hook)
    t0 = time.perf_counter()
    root = Path(outdir)
    out = root / output_name(span)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    cfg = load_config(config_path) if config_path else None
    est = EstimateWriter(root / estimates_name(span), span.vessel, span.span_id)
    reporter = _Reporter(span, progress_queue) if progress_queue is not None else None
    try:
        st = replay(span.paths, tmp, cfg, progress=False, processors_factory=processors_for,
                    on_records=est.offer, window=span.window, on_progress=reporter)
    except BaseException:
        est.abort()
        tmp.unlink(missing_ok=True)
        raise
    est.close()
    os.replace(tmp, out)
    gaps = [f"between files: {g:.1f} s" for g in span.gaps_s if g > 5.0]
    gaps += [f"{name} silent for {g:.1f} s before {iso_utc(t)}" for name, t, g in st.gaps]
    errors = [f"truncated: {w}" for w in st.truncated] + [f"damaged: {w}" for w in st.damaged]
    errors += [f"skipped: {name}: {n} ({reason})" for (name, reason), n in st.skipped.items()]
    return {**_entry(span), "status": "done", "output": output_name(span),
            "estimates_file": estimates_name(span), "frames": st.messages_in,
            "records": st.records_out, "estimates": est.rows, "gaps": gaps, "errors": errors,
            "recording_s": _kept_s(span, st.first_ns, st.last_ns), "replayed_s": st.span_s,
            "wall_s": time.perf_counter() - t0,
            "progress_dropped": reporter.dropped if reporter is not None else 0,
            "peak_rss_mib": _peak_rss_mib()}


def _kept_s(span: Span, first_ns: int | None, last_ns: int | None) -> float:
    """Seconds of recording the span's outputs cover: all that was replayed, but for a piece
    of a split span its own stretch (the warm-up and the margin are replayed, not kept)."""
    if first_ns is None or last_ns is None:
        return 0.0
    w = span.window
    if w is not None:
        first_ns = first_ns if w.emit_from_ns is None else max(first_ns, w.emit_from_ns)
        last_ns = last_ns if w.emit_until_ns is None else min(last_ns, w.emit_until_ns)
    return max(0.0, (last_ns - first_ns) / 1e9)


def _peak_rss_mib() -> float | None:
    """The worker process's peak resident memory so far, MiB (None where unknown)."""
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    return round(kib / (1024 * 1024 if sys.platform == "darwin" else 1024), 1)


def _entry(span: Span) -> dict[str, Any]:
    w = span.window
    return {"span_id": span.span_id, "vessel": span.vessel,
            "files": [str(p) for p in span.paths], "start_ns": span.start_ns,
            "end_ns": span.end_ns, "size": span.size,
            "warmup_from_ns": w.feed_from_ns if w is not None else None}


def load_manifest(outdir: Path) -> dict[str, dict[str, Any]]:
    """The spans recorded in OUTDIR's manifest by id ({} when there is none or it is not one)."""
    try:
        doc = json.loads((outdir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(doc, dict) or doc.get("format") != MANIFEST_FORMAT:
        return {}
    spans = doc.get("spans")
    return {k: v for k, v in spans.items() if isinstance(v, dict)} \
        if isinstance(spans, dict) else {}


def save_manifest(outdir: Path, spans: dict[str, dict[str, Any]]) -> None:
    """Write the manifest atomically: a temporary file, flushed to disk, renamed over it."""
    tmp = outdir / f".{MANIFEST}.partial"
    with tmp.open("w", encoding="utf-8") as f:
        json.dump({"format": MANIFEST_FORMAT, "version": 1, "spans": spans}, f, indent=1,
                  sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, outdir / MANIFEST)


def is_done(outdir: Path, entry: dict[str, Any] | None) -> bool:
    """Whether a manifest entry is a span done whose outputs are still there."""
    if not entry or entry.get("status") != "done":
        return False
    return all(isinstance(entry.get(k), str) and (outdir / entry[k]).is_file()
               for k in ("output", "estimates_file"))


@dataclass
class FleetResult:
    """What :func:`reprocess` did.

    Attributes
    ----------
    done, failed : list of dict
        Manifest entries of the spans run now (``failed`` ones carry ``errors``).
    skipped : list of str
        Ids of the spans already done by an earlier run.
    """

    done: list[dict[str, Any]] = field(default_factory=list)
    failed: list[dict[str, Any]] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def _failure_text(e: BaseException) -> str:
    """One line for a task that failed for good: the task's own exception when Ray has it."""
    cause = getattr(e, "cause", None)
    err = cause if isinstance(cause, BaseException) else e
    text = str(err).strip().splitlines()
    first = text[0] if text else ""
    return f"{type(err).__name__}: {first}" if first else type(err).__name__


def reprocess(spans: Sequence[Span], outdir: Path, *, config_path: str | None = None,
              workers: int | None = None, address: str | None = None, retries: int = 2,
              stream: TextIO | None = None, show_progress: bool | None = None,
              crash_hook: str | None = None,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> FleetResult:
    """Run every span not yet done on Ray; see the module docstring.

    Parameters
    ----------
    spans : sequence of Span
        From :func:`gateway.fleet.plan.plan_spans`.
    outdir : Path
        Made if missing.
    config_path : str, optional
        ``-c`` (see :func:`run_span`).
    workers : int, optional
        Local: the CPUs of the Ray instance started here (default: this machine's). With
        ``address``: at most this many tasks at once (default: the cluster's CPUs). A Ray
        already initialised in this process is used as it is.
    address : str, optional
        A Ray cluster (``ray://host:10001`` or ``host:6379``).
    retries : int
        Ray's ``max_retries`` per task.
    stream : text stream, optional
        Progress and summary (default stderr).
    show_progress : bool, optional
        Default: when ``stream`` is a terminal.
    crash_hook : str, optional
        Test-only (:func:`_crash_if_asked`).
    on_result : callable, optional
        Called with each span's manifest entry as it comes in.

    Returns
    -------
    FleetResult
    """
    import ray

    out = stream if stream is not None else sys.stderr
    outdir.mkdir(parents=True, exist_ok=True)
    manifest = load_manifest(outdir)
    result = FleetResult()
    todo: list[Span] = []
    for s in spans:
        if is_done(outdir, manifest.get(s.span_id)):
            result.skipped.append(s.span_id)
        else:
            todo.append(s)
    progress = Progress(out, len(todo), sum(s.size for s in todo), skipped=len(result.skipped),
                        show=show_progress)
    reports: Any = None  # the progress reports' queue, while a terminal shows them
    started = False
    if todo and not ray.is_initialized():
        os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                  "configure_logging": False}
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=workers or os.cpu_count() or 1, **kwargs)
        started = True
    try:
        if todo:
            slots = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            task = ray.remote(run_span).options(num_cpus=1, max_retries=retries,
                                                retry_exceptions=True)
            pending: dict[Any, Span] = {}
            queue = list(reversed(todo))
            reports = _report_queue() if progress.show else None
            running: dict[str, Span] = {}
            while queue or pending:
                while queue and len(pending) < 2 * slots:
                    s = queue.pop()
                    pending[task.remote(s, str(outdir), config_path, crash_hook,
                                        reports)] = s
                    running[s.span_id] = s
                ready, _ = ray.wait(list(pending), num_returns=1,
                                    timeout=None if reports is None else REPORT_S)
                if reports is not None:
                    _take_reports(reports, running, progress)
                for ref in ready:
                    s = pending.pop(ref)
                    running.pop(s.span_id, None)
                    try:
                        entry = ray.get(ref)
                    except Exception as e:  # any task failure is reported
                        entry = {**_entry(s), "status": "failed",
                                 "errors": [_failure_text(e)], "frames": 0, "records": 0,
                                 "estimates": 0, "gaps": [], "recording_s": 0.0,
                                 "replayed_s": 0.0}
                        result.failed.append(entry)
                    else:
                        result.done.append(entry)
                    manifest[s.span_id] = entry
                    save_manifest(outdir, manifest)
                    if on_result is not None:
                        on_result(entry)
                    progress.span_finished(ok=entry["status"] == "done",
                                           frames=int(entry.get("frames", 0)), size=s.size,
                                           recording_s=float(entry.get("recording_s", 0.0)),
                                           span_id=s.span_id)
    finally:
        if reports is not None:
            with contextlib.suppress(Exception):  # the actor already gone with a dying Ray
                reports.shutdown()
        if started:
            ray.shutdown()
        _write_spans_table(outdir, manifest)
    progress.finish([f"{', '.join(Path(p).name for p in e['files'])} ({e['vessel']}): "
                     f"{'; '.join(e['errors'])}" for e in result.failed])
    return result


def _report_queue() -> Any:
    """The queue the tasks report their progress to: a Ray actor taking no CPU."""
    from ray.util.queue import Queue

    return Queue(maxsize=REPORT_QUEUE, actor_options={"num_cpus": 0})


def _take_reports(reports: Any, running: dict[str, Span], progress: Progress) -> None:
    """Everything reported so far, into the progress line; reports of spans no longer running
    (queued before their result came) are left out."""
    from ray.util.queue import Empty

    for _ in range(REPORT_QUEUE):
        try:
            span_id, frames, kept_s = reports.get_nowait()
        except Empty:
            return
        s = running.get(span_id)
        if s is None:
            continue
        length_s = ((s.end_ns - s.start_ns) / 1e9
                    if s.start_ns is not None and s.end_ns is not None else 0.0)
        progress.span_progress(span_id, frames=int(frames), size=s.size, recording_s=kept_s,
                               fraction=kept_s / length_s if length_s > 0 else 0.0)


def _write_spans_table(outdir: Path, manifest: dict[str, dict[str, Any]]) -> None:
    from gateway.fleet.table import write_spans

    rows = sorted(manifest.values(), key=lambda e: (str(e.get("vessel")), e.get("start_ns") or 0))
    write_spans(outdir / "spans.parquet", rows)
