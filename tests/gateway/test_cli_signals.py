"""A signal that lands while a module is being imported mid-run (a class body being created)
reaches the command wrapped in a RuntimeError ("Error calling __set_name__"): it still ends the
command with the signal's status and no traceback (seen on a loaded CI: an import stopped by
Ctrl-C exited 1 with a traceback)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import pytest

from gateway import cli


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
