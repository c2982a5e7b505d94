"""The progress line of ``gateway reprocess`` on a terminal, and its summary at the end.

One line rewritten in place (``\\r``) at most every :data:`INTERVAL_S`: spans done of all (and
failed), frames replayed per second of wall time, recording hours per wall hour, and an ETA from
the input bytes still to go at the rate so far (spans differ in length, bytes do not lie about
it). The spans still running count with what their workers last reported
(:meth:`Progress.span_progress`), so the line moves within a long span too. Nothing of it when
the stream is not a terminal; the summary is always written.
"""

from __future__ import annotations

import time
from typing import TextIO

#: Seconds between two redraws of the line.
INTERVAL_S = 0.5


def _hms(s: float) -> str:
    s = max(0, round(s))
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """Counts of a run and their display.

    Parameters
    ----------
    stream : text stream
        Where the line and the summary go (stderr).
    total_spans : int
        Spans to run in this invocation (those skipped as done excluded).
    total_bytes : int
        Their input bytes.
    skipped : int
        Spans skipped as done by an earlier run.
    show : bool or None
        Draw the line; None: when ``stream`` is a terminal.
    """

    def __init__(self, stream: TextIO, total_spans: int, total_bytes: int, *, skipped: int = 0,
                 show: bool | None = None) -> None:
        self.stream = stream
        self.total_spans = total_spans
        self.total_bytes = total_bytes
        self.skipped = skipped
        self.show = stream.isatty() if show is None else show
        self.done = 0
        self.failed = 0
        self.frames = 0
        self.bytes_done = 0
        self.recording_s = 0.0
        self._t0 = time.perf_counter()
        self._shown = 0.0
        #: spans running: (frames, bytes, recording s) so far, as their workers last reported
        self._partial: dict[str, tuple[int, float, float]] = {}

    def span_progress(self, span_id: str, *, frames: int, fraction: float, size: int,
                      recording_s: float) -> None:
        """A running span's report: ``fraction`` (0..1) of its ``size`` bytes done."""
        self._partial[span_id] = (frames, size * min(max(fraction, 0.0), 1.0), recording_s)
        self.draw()

    def span_finished(self, *, ok: bool, frames: int, size: int, recording_s: float,
                      span_id: str | None = None) -> None:
        """One span's result is in (what it reported while running is replaced by it)."""
        if span_id is not None:
            self._partial.pop(span_id, None)
        if ok:
            self.done += 1
        else:
            self.failed += 1
        self.frames += frames
        self.bytes_done += size
        self.recording_s += recording_s
        self.draw(force=True)  # a span's end shows at once, whatever the reports drew before

    def line(self) -> str:
        """The progress line (without ``\\r``)."""
        wall = max(time.perf_counter() - self._t0, 1e-9)
        frames = self.frames + sum(p[0] for p in self._partial.values())
        done = self.bytes_done + sum(p[1] for p in self._partial.values())
        rec_s = self.recording_s + sum(p[2] for p in self._partial.values())
        eta = "-"
        if 0 < done < self.total_bytes:
            eta = _hms(wall * (self.total_bytes - done) / done)
        elif done >= self.total_bytes:
            eta = _hms(0)
        failed = f", {self.failed} failed" if self.failed else ""
        return (f"spans {self.done + self.failed}/{self.total_spans}{failed}  "
                f"{frames / wall:9.0f} frames/s  {rec_s / wall:7.0f}x real time  ETA {eta}")

    def draw(self, force: bool = False) -> None:
        """Redraw the line (terminal only), at most every :data:`INTERVAL_S` unless ``force``."""
        if not self.show:
            return
        now = time.perf_counter()
        if force or now - self._shown >= INTERVAL_S:
            self._shown = now
            self.stream.write("\r" + self.line())
            self.stream.flush()

    def summary(self, failures: list[str]) -> str:
        """The summary of the run, several lines; ``failures`` one line each."""
        wall = time.perf_counter() - self._t0
        lines = [f"reprocessed {self.done} span{'s' if self.done != 1 else ''}"
                 f" ({self.skipped} already done), {self.failed} failed; {self.frames} frames, "
                 f"{self.recording_s / 3600:.2f} h of recording in {_hms(wall)} "
                 f"({self.recording_s / max(wall, 1e-9):.0f}x real time)"]
        lines += [f"failed: {f}" for f in failures]
        return "\n".join(lines)

    def finish(self, failures: list[str]) -> None:
        """End the line and write the summary."""
        if self.show:
            self.draw(force=True)
            self.stream.write("\n")
        self.stream.write(self.summary(failures) + "\n")
        self.stream.flush()
