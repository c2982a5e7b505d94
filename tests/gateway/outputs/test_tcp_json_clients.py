"""The TCP JSON output against hostile and numerous clients, with real sockets on loopback: a
client that never reads, one that sends, more clients than the cap, and a slow one among fast
ones; on asyncio's loop and on uvloop's (the daemon's)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections.abc import Awaitable, Callable, Iterator

import pytest

from gateway.outputs.tcp_json import TcpJsonOutput
from gateway.samples import Record

pytestmark = pytest.mark.timeout(60)

BIG = Record("/nav/body_velocity", "gateway.BodyVelocity", 5, 5, {"pad": "x" * 10_000})


def _run(loop_kind: str, main: Callable[[], Awaitable[None]]) -> None:
    if loop_kind == "uvloop":
        uvloop = pytest.importorskip("uvloop")
        uvloop.run(main())
    else:
        asyncio.run(main())


LOOPS = pytest.mark.parametrize("loop_kind", ["asyncio", "uvloop"])


async def _until(cond: Callable[[], bool], what: str, timeout_s: float = 10.0,
                 step: Callable[[], None] | None = None) -> None:
    """Wait for ``cond`` (calling ``step`` each turn); a failure after ``timeout_s``."""
    loop = asyncio.get_running_loop()
    t_end = loop.time() + timeout_s
    while not cond():
        if loop.time() > t_end:
            raise AssertionError(f"timed out waiting for {what}")
        if step is not None:
            step()
        await asyncio.sleep(0.02)


def _buffered(client: object) -> int:
    """Bytes the server holds for a client in user space (its transport's write buffer)."""
    tr = getattr(client, "transport", None) or client.writer.transport  # type: ignore[attr-defined]
    return int(tr.get_write_buffer_size())


@contextlib.contextmanager
def _sockets(n: int, port: int, *, rcvbuf: int | None = None) -> Iterator[list[socket.socket]]:
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            if rcvbuf is not None:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
            s.setblocking(False)
            with contextlib.suppress(BlockingIOError):
                s.connect(("127.0.0.1", port))
            socks.append(s)
        yield socks
    finally:
        for s in socks:
            s.close()


def _other_tasks() -> list[asyncio.Task[object]]:
    return [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]


@LOOPS
def test_close_does_not_wait_for_a_client_that_never_reads(loop_kind: str) -> None:
    async def main() -> None:
        out = TcpJsonOutput(0, queue_size=100_000)
        await out.start()
        with _sockets(1, out.port, rcvbuf=4096):
            await _until(lambda: len(out.clients) == 1, "the client")
            (c,) = out.clients
            # fill the kernel's buffers, until the server holds bytes for it itself
            await _until(lambda: _buffered(c) > 0, "a backlog", step=lambda: out.offer([BIG] * 20))
            await asyncio.wait_for(out.close(), 30)
            # nothing of the output is left running (before: the client's task waited in
            # drain() for ever, and so did the daemon's exit)
            await _until(lambda: not _other_tasks() and not out.clients, "every client closed")

    _run(loop_kind, main)


@LOOPS
def test_a_client_that_sends_bytes_is_drained_and_kept(loop_kind: str) -> None:
    async def main() -> None:
        out = TcpJsonOutput(0)
        await out.start()
        reader, writer = await asyncio.open_connection("127.0.0.1", out.port)
        await _until(lambda: len(out.clients) == 1, "the client")
        (c,) = out.clients
        for _ in range(3):
            writer.write(b"hello gateway\r\n" * 10_000)  # 150 kB the gateway has no use for
            await writer.drain()
            out.offer([BIG])
            line = await asyncio.wait_for(reader.readline(), 10)
            assert line.startswith(b'{"topic":"/nav/body_velocity"'), line[:40]
        await _until(lambda: c.ignored_bytes == 450_000, "the bytes read")
        assert out.clients == {c}
        writer.close()
        await out.close()

    _run(loop_kind, main)


@LOOPS
def test_clients_beyond_the_cap_are_refused_and_counted(loop_kind: str) -> None:
    async def main() -> None:
        out = TcpJsonOutput(0, max_clients=3)
        await out.start()
        with _sockets(5, out.port) as socks:
            await _until(lambda: out.refused == 2 and len(out.clients) == 3, "2 refusals")

            def closed(s: socket.socket) -> bool:
                try:
                    return s.recv(1) == b""
                except BlockingIOError:
                    return False
                except ConnectionError:
                    return True

            await _until(lambda: sum(map(closed, socks)) == 2, "2 connections closed")
            st = out.stats()
            assert (st["clients"], st["refused"]) == (3, 2)
            out.offer([BIG])
            await _until(lambda: out.sent == 3, "a line to each of the 3 clients")
        await out.close()

    _run(loop_kind, main)


@LOOPS
def test_idle_clients_have_no_task_and_shutdown_logs_no_error(
        loop_kind: str, caplog: pytest.LogCaptureFixture) -> None:
    async def main() -> None:
        out = TcpJsonOutput(0, max_clients=1000)
        await out.start()
        with contextlib.ExitStack() as stack:
            for n in range(50, 301, 50):  # within the listen backlog at a time
                stack.enter_context(_sockets(50, out.port, rcvbuf=4096))
                await _until(lambda n=n: len(out.clients) == n, f"{n} clients", timeout_s=30)
            # the per-batch cost is one write per client: no task per client to wake. The
            # loop's own accept tasks (asyncio's _accept_connection2) end an iteration or so
            # after the protocol is connected: waited for, so that a task the output kept per
            # client would time this out
            await _until(lambda: not _other_tasks(), "the accept tasks done", timeout_s=30)
            assert not _other_tasks()
            for _ in range(3):
                out.offer([BIG] * 50)  # more than the kernel takes for some of them
                await asyncio.sleep(0.1)
            await out.close()
            await _until(lambda: not _other_tasks() and not out.clients, "every client closed")

    with caplog.at_level(logging.DEBUG):
        _run(loop_kind, main)
    bad = [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]
    assert not bad, [r.getMessage() for r in bad[:3]]


def test_a_slow_client_loses_lines_counted_for_it_alone() -> None:
    async def main() -> None:
        out = TcpJsonOutput(0, queue_size=10)
        await out.start()
        fast_lines = 0
        reader, writer = await asyncio.open_connection("127.0.0.1", out.port)

        async def read_all() -> None:
            nonlocal fast_lines
            while await reader.readline():
                fast_lines += 1

        reading = asyncio.create_task(read_all())
        with _sockets(1, out.port, rcvbuf=4096):
            await _until(lambda: len(out.clients) == 2, "both clients")
            offered = 0

            def more() -> None:
                nonlocal offered
                out.offer([BIG] * 10)
                offered += 10

            def slow_drops() -> bool:
                per = out.stats()["per_client"]
                assert isinstance(per, dict)
                return any(v["dropped"] > 0 for v in per.values())

            await _until(slow_drops, "the slow client's drops", step=more)
            await asyncio.sleep(0.2)  # the last flush
            per = out.stats()["per_client"]
            assert isinstance(per, dict) and len(per) == 2
            for v in per.values():  # every line offered is either sent or dropped, per client
                assert v["sent"] + v["dropped"] == offered
            fast = next(k for k, v in per.items() if v["sent"] == max(
                x["sent"] for x in per.values()))
            await _until(lambda: fast_lines == per[fast]["sent"], "the fast client's lines")
            await out.close()
        await reading
        writer.close()

    asyncio.run(main())
