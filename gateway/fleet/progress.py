"""The progress line of ``gateway reprocess`` on a terminal, and its summary at the end.

One line rewritten in place (``\\r``) at most every :data:`INTERVAL_S`: spans done of all (and
failed), frames replayed per second of wall time, recording hours per wall hour, and an ETA from
the input bytes still to go at the rate so far (spans differ in length, bytes do not lie about
it). Nothing of it when the stream is not a terminal; the summary is always written.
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

    def span_finished(self, *, ok: bool, frames: int, size: int, recording_s: float) -> None:
        """One span's result is in."""
        if ok:
            self.done += 1
        else:
            self.failed += 1
        self.frames += frames
        self.bytes_done += size
        self.recording_s += recording_s
        self.draw()

    def line(self) -> str:
        """The progress line (without ``\\r``)."""
        wall = max(time.perf_counter() - self._t0, 1e-9)
        fps = self.frames / wall
        eta = "-"
        if 0 < self.bytes_done < self.total_bytes:
            eta = _hms(wall * (self.total_bytes - self.bytes_done) / self.bytes_done)
        elif self.bytes_done >= self.total_bytes:
            eta = _hms(0)
        failed = f", {self.failed} failed" if self.failed else ""
        return (f"spans {self.done + self.failed}/{self.total_spans}{failed}  "
                f"{fps:9.0f} frames/s  {self.recording_s / wall:7.0f}x real time  ETA {eta}")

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
