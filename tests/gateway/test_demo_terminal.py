"""`gateway demo` on a terminal, as a person sees it: the live view redraws in place.

The demo runs on a pseudo-terminal of a given size (``os.openpty`` + ``TIOCSWINSZ``, nothing to
install); its output is played through :class:`Screen`, a small VT100 model of what a terminal
does with it (autowrap at the right margin included: a line wider than the terminal takes two
rows, which is how the old view left a header behind on each refresh). After a few redraws the
screen and its scrollback must hold exactly one header and no row the terminal had to wrap. The
same is checked in a real tmux window when tmux is installed.
"""

from __future__ import annotations

import fcntl
import logging
import os
import re
import select
import shlex
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

import pytest

HEADER = re.compile(r"^sensor +state +rate Hz +frames")
#: Redraws to watch before judging (the first draw alone cannot leave anything behind).
REDRAWS = 3
#: Only a guard against a hung demo; the test waits for redraws, not for a time.
GUARD_S = 120.0

_CSI = re.compile(rb"\x1b\[([0-9;?]*)([@-~])")


class Screen:
    """What a VT100-like terminal of ``cols`` x ``rows`` shows after some output.

    Handles what the demo writes: printable text with autowrap (deferred, as xterm), CR, LF,
    BS, and the CSI sequences for cursor motion (A B C D E F G H), erase (J K) and attributes
    (m, ignored), private modes (ignored). Rows scrolled off the top go to ``history``.
    """

    def __init__(self, cols: int, rows: int) -> None:
        self.cols, self.rows = cols, rows
        self.grid = [[" "] * cols for _ in range(rows)]
        self.history: list[str] = []
        self.x = self.y = 0
        self.wraps = 0  # rows the terminal had to wrap: a line wider than the screen

    def _lf(self) -> None:
        if self.y == self.rows - 1:
            self.history.append("".join(self.grid.pop(0)).rstrip())
            self.grid.append([" "] * self.cols)
        else:
            self.y += 1

    def feed(self, data: bytes) -> None:
        text = data
        i = 0
        while i < len(text):
            m = _CSI.match(text, i)
            if m is not None:
                self._csi(m.group(1).decode(), m.group(2).decode())
                i = m.end()
                continue
            b = text[i]
            if b == 0x1B:  # another escape (none expected): skip it and its final byte
                i += 2
                continue
            # decode one UTF-8 character
            n = 1 if b < 0x80 else 2 if b < 0xE0 else 3 if b < 0xF0 else 4
            ch = text[i:i + n].decode("utf-8", "replace")
            i += n
            if ch == "\r":
                self.x = 0
            elif ch == "\n":
                self._lf()
            elif ch == "\b":
                self.x = max(0, self.x - 1)
            elif ch >= " ":
                if self.x >= self.cols:  # deferred wrap: the previous char filled the row
                    self.wraps += 1
                    self.x = 0
                    self._lf()
                self.grid[self.y][self.x] = ch
                self.x += 1

    def _csi(self, params: str, final: str) -> None:
        if params.startswith("?"):
            return
        args = [int(p) if p else 0 for p in params.split(";")] if params else []
        n = max(1, args[0]) if args else 1
        if final == "A":
            self.y = max(0, self.y - n)
        elif final == "B":
            self.y = min(self.rows - 1, self.y + n)
        elif final == "C":
            self.x = min(self.cols - 1, self.x + n)
        elif final == "D":
            self.x = max(0, min(self.x, self.cols - 1) - n)
        elif final == "E":
            self.y, self.x = min(self.rows - 1, self.y + n), 0
        elif final == "F":
            self.y, self.x = max(0, self.y - n), 0
        elif final == "G":
            self.x = min(self.cols - 1, n - 1)
        elif final == "H":
            r = args[0] if args else 1
            c = args[1] if len(args) > 1 else 1
            self.y, self.x = min(self.rows, max(r, 1)) - 1, min(self.cols, max(c, 1)) - 1
        elif final == "K":
            mode = args[0] if args else 0
            x = min(self.x, self.cols)
            row = self.grid[self.y]
            lo, hi = {0: (x, self.cols), 1: (0, x + 1), 2: (0, self.cols)}.get(mode, (0, 0))
            row[lo:hi] = [" "] * (min(hi, self.cols) - lo)
        elif final == "J":
            mode = args[0] if args else 0
            if mode in (2, 3):
                self.grid = [[" "] * self.cols for _ in range(self.rows)]
            elif mode == 0:
                self._csi("0", "K")
                for r in range(self.y + 1, self.rows):
                    self.grid[r] = [" "] * self.cols

    def lines(self) -> list[str]:
        """Scrollback and screen, trailing blanks removed."""
        return [*self.history, *("".join(r).rstrip() for r in self.grid)]


def test_screen_model_wraps_and_redraws() -> None:
    s = Screen(10, 3)
    s.feed(b"0123456789")
    assert s.wraps == 0 and s.x == 10  # the last column filled: the wrap waits for a char
    s.feed(b"ab\r\nc\x1b[1Ad\x1b[2Kx\r\n\r\n")
    assert s.wraps == 1
    assert s.lines() == ["0123456789", "  x", "c", ""]


def _spawn_on_pty(cols: int, rows: int, rec: Path) -> tuple[subprocess.Popen[bytes], int]:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    env["TERM"] = "xterm-256color"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gateway.cli", "demo", "--duration", "600", "--recordings",
         str(rec)], stdin=slave, stdout=slave, stderr=slave, cwd=rec.parent, env=env,
        start_new_session=True)
    os.close(slave)
    return proc, master


def test_live_view_fits_the_terminal_and_redraws_in_place(tmp_path: Path) -> None:
    """120x40 and 80x24 side by side (one startup's wait for both)."""
    sizes = [(120, 40), (80, 24)]
    runs = []
    for cols, rows in sizes:
        rec = tmp_path / f"{cols}x{rows}" / "rec"
        rec.parent.mkdir()
        proc, master = _spawn_on_pty(cols, rows, rec)
        runs.append((cols, rows, proc, master, bytearray()))
    stopped: set[int] = set()
    open_fds = {r[3] for r in runs}
    guard = time.monotonic() + GUARD_S
    try:
        while open_fds:
            assert time.monotonic() < guard, "the demo neither redrew nor ended"
            ready, _, _ = select.select(list(open_fds), [], [], 1.0)
            for _cols, _rows, proc, master, out in runs:
                if master not in ready:
                    continue
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # EIO: the demo exited and closed the terminal
                    chunk = b""
                if not chunk:
                    open_fds.discard(master)
                    continue
                out += chunk
                if master not in stopped and out.count(b"rate Hz") >= REDRAWS:
                    proc.send_signal(signal.SIGINT)  # as Ctrl-C would
                    stopped.add(master)
    finally:
        for _c, _r, proc, master, _o in runs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            os.close(master)
    for cols, rows, proc, _m, out in runs:
        assert proc.returncode == 0, out.decode(errors="replace")[-2000:]
        screen = Screen(cols, rows)
        screen.feed(bytes(out))
        lines = screen.lines()
        text = "\n".join(lines)
        assert screen.wraps == 0, f"{cols}x{rows}: a line wider than the terminal\n{text}"
        assert sum(1 for ln in lines if HEADER.match(ln)) == 1, f"{cols}x{rows}:\n{text}"
        assert any(ln.startswith("gyro ") for ln in lines)
        assert "recorded:" in text, text


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_live_view_in_a_tmux_window(tmp_path: Path) -> None:
    """The same in a real terminal: a detached 120x40 tmux window, read with capture-pane."""
    tmux = shutil.which("tmux")
    assert tmux is not None
    # A private server (no other session is touched), its socket on a short path (the limit of
    # a socket's path is about 100 bytes; tmp_path can be longer).
    sock_dir = tempfile.TemporaryDirectory(prefix="gw-tmux-", dir="/tmp")
    sock = os.path.join(sock_dir.name, "s")
    rec = tmp_path / "rec"
    cmd = (f"TERM=xterm-256color {shlex.quote(sys.executable)} -m gateway.cli demo --duration "
           f"600 --recordings {shlex.quote(str(rec))}; sleep 600")

    def run(*args: str) -> str:
        return subprocess.run([tmux, "-S", sock, *args], check=True, capture_output=True,
                              text=True, timeout=30).stdout

    run("new-session", "-d", "-s", "demo", "-x", "120", "-y", "40", "-c", str(tmp_path), cmd)
    try:
        guard = time.monotonic() + GUARD_S
        frames: set[str] = set()
        while True:
            # -J joins rows the terminal wrapped: such a line comes back longer than 120
            screen = run("capture-pane", "-p", "-J", "-t", "demo").splitlines()
            gyro = [ln.split()[3] for ln in screen if ln.startswith("gyro ")
                    and len(ln.split()) > 3]
            frames.update(gyro)
            if len(frames) >= REDRAWS:
                break
            assert time.monotonic() < guard, "\n".join(screen)
            time.sleep(0.2)  # polling interval only; nothing is asserted on time
        text = "\n".join(screen)
        assert sum(1 for ln in screen if HEADER.match(ln)) == 1, text
        assert max(len(ln) for ln in screen) <= 120, text
    finally:
        subprocess.run([tmux, "-S", sock, "send-keys", "-t", "demo", "C-c"], capture_output=True,
                       timeout=30)
        subprocess.run([tmux, "-S", sock, "kill-server"], capture_output=True, timeout=30)
        sock_dir.cleanup()


def _status(frames: int) -> dict[str, object]:
    s = {"frames": frames, "checksum_errors": 0, "resyncs": 0, "garbage_bytes": 0,
         "reconnects": 0, "connected": True}
    return {"sensors": {"gyro": s, "gps": dict(s)},
            "recorder": {"file": "rec/demo.mcap", "messages_written": frames,
                         "bytes_written": 2048, "dropped": 0}}


def test_a_warning_prints_above_the_view_without_tearing_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A log record during the live view lands above it; the view stays one piece."""
    from gateway.demo import Latest, LiveView

    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 25, 80, 0, 0))
    tty = os.fdopen(slave, "w", encoding="utf-8")
    monkeypatch.setattr(sys, "stderr", tty)  # the demo's stderr is the same terminal
    monkeypatch.setenv("COLUMNS", "80")
    monkeypatch.setenv("LINES", "25")
    handler = logging.StreamHandler(sys.stderr)
    root = logging.getLogger()
    root.addHandler(handler)
    out = bytearray()
    try:
        view = LiveView(Latest(), tty)
        assert view.tty
        view.start()
        view(_status(10))
        logging.getLogger("gateway.test").warning("gps: checksum errors rising")
        view(_status(30))
        view.stop()
        assert handler.stream is tty  # given back
        tty.flush()
        while select.select([master], [], [], 0)[0]:
            out += os.read(master, 65536)
    finally:
        root.removeHandler(handler)
        tty.close()
        os.close(master)
    screen = Screen(80, 25)
    screen.feed(bytes(out))
    lines = screen.lines()
    text = "\n".join(lines)
    assert sum(1 for ln in lines if HEADER.match(ln)) == 1, text
    warn = [i for i, ln in enumerate(lines) if "checksum errors rising" in ln]
    head = next(i for i, ln in enumerate(lines) if HEADER.match(ln))
    assert len(warn) == 1 and warn[0] < head, text
    assert any(ln.startswith("gyro ") and " 30 " in ln for ln in lines), text
