"""The ``gateway`` command's own output: escaped where the terminal cannot show a character, and
quiet when its reader goes away (``gateway inspect ... | head``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from gateway.samples import Record
from tests.gateway.test_inspect_hostile import T0, record

ROOT = Path(__file__).parents[2]
S = 1_000_000_000


def gateway(*args: str, **kw: object) -> subprocess.CompletedProcess[bytes]:
    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "gateway.cli", *args], cwd=ROOT,
                          stderr=subprocess.PIPE, timeout=120, **kw)  # type: ignore[call-overload]


def test_inspect_to_an_ascii_pipe_escapes_what_it_cannot_encode(tmp_path: Path) -> None:
    path = record(tmp_path, [
        Record("/gateway/events", "gateway.Event", T0, T0, {"kind": "\ud800 lone"}),
        Record("/bølge", "gateway.Event", T0 + S, T0 + S, {"kind": "é"}),
    ])
    out = gateway("inspect", str(path), env={**os.environ, "PYTHONIOENCODING": "ascii"})
    assert out.returncode == 0, out.stderr
    assert b"Traceback" not in out.stderr
    assert b"/b\\xf8lge" in out.stdout and b"\\ud800 lone" in out.stdout


def test_inspect_into_a_closed_pipe_ends_without_a_traceback(tmp_path: Path) -> None:
    path = record(tmp_path, [Record(f"/t{i}", "gateway.Event", T0 + i * S, T0 + i * S,
                                    {"kind": "x"}) for i in range(50)])
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first byte: every write is EPIPE
    try:
        out = gateway("inspect", str(path), stdout=w)
    finally:
        os.close(w)
    assert b"Traceback" not in out.stderr and b"BrokenPipe" not in out.stderr, out.stderr
    assert out.returncode == 1
