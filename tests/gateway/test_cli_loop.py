"""Which event loop `gateway run` and `gateway demo` get (gateway.cli._run_loop)."""

from __future__ import annotations

import asyncio

import pytest

from gateway.cli import _run_loop


async def _loop_module() -> str:
    return type(asyncio.get_running_loop()).__module__


def test_uvloop_where_installed_and_asyncio_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("uvloop")  # a dependency on Linux and macOS
    monkeypatch.delenv("GATEWAY_EVENT_LOOP", raising=False)
    assert _run_loop(_loop_module()).startswith("uvloop")
    monkeypatch.setenv("GATEWAY_EVENT_LOOP", "asyncio")
    assert _run_loop(_loop_module()).startswith("asyncio")
