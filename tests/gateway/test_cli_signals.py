"""A signal that lands while a module is being imported mid-run (a class body being created)
reaches the command wrapped in a RuntimeError ("Error calling __set_name__"): it still ends the
command with the signal's status and no traceback (seen on a loaded CI: an import stopped by
Ctrl-C exited 1 with a traceback)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from gateway import cli

ROOT = Path(__file__).resolve().parents[2]


class _Stops:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc

    def __set_name__(self, owner: type, name: str) -> None:
        raise self.exc


def _command(exc: BaseException) -> Any:
    def run(_args: argparse.Namespace) -> int:
        type("Late", (), {"field": _Stops(exc)})  # a class created as an import would
        return 0
    return run


class _Parser:
    def __init__(self, func: Any) -> None:
        self.func = func

    def parse_args(self, _argv: object) -> argparse.Namespace:
        return argparse.Namespace(func=self.func, log_level="warning", command="x")


@pytest.mark.skipif(sys.version_info >= (3, 12), reason="3.12 no longer wraps __set_name__")
@pytest.mark.parametrize(("exc", "rc"), [(KeyboardInterrupt(), 130), (SystemExit(143), 143)])
def test_a_signal_wrapped_by_class_creation_is_still_a_stop(
        monkeypatch: pytest.MonkeyPatch, exc: BaseException, rc: int) -> None:
    monkeypatch.setattr(cli, "build_parser", lambda: _Parser(_command(exc)))
    with pytest.raises(RuntimeError):
        type("Probe", (), {"f": _Stops(exc)})  # what the interpreter does with it
    assert cli.main([]) == rc


def test_any_other_runtime_error_is_not_swallowed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "build_parser", lambda: _Parser(_command(ValueError("bug"))))
    with pytest.raises((RuntimeError, ValueError)):  # wrapped before 3.12, bare after
        cli.main([])


_CAUGHT_IN_A_STRING_EXEC = '''
import sys


class _Stdout:
    """main() flushes stdout last: Ctrl-C lands there in a string exec (as in a dataclass being
    created mid-run) and is caught, after every other string exec of the command."""

    def __init__(self, stream):
        self._stream = stream
        self._flushed = False

    def __getattr__(self, name):
        return getattr(self._stream, name)

    def flush(self):
        if not self._flushed:  # not again at the interpreter's exit
            self._flushed = True
            try:
                exec("raise KeyboardInterrupt")
            except KeyboardInterrupt:
                pass
        self._stream.flush()


sys.stdout = _Stdout(sys.stdout)
'''


def test_python_m_exits_with_the_status_main_returned_after_a_caught_ctrl_c(
        tmp_path: Path) -> None:
    """CPython gh-128130: without the reset in ``_run_as_module`` this ends by SIGINT (-2)."""
    (tmp_path / "sitecustomize.py").write_text(_CAUGHT_IN_A_STRING_EXEC)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    proc = subprocess.run([sys.executable, "-m", "gateway.cli", "check-config", "-c",
                           "config/example.toml"], cwd=ROOT,
                          env=env, capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert b": OK" in proc.stdout  # the command ran through the wrapped stdout
