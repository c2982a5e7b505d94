"""Property (issue 16): any config ``gateway check-config`` accepts starts ``gateway run`` cleanly.

Configs are drawn over the real key table: every number of :data:`gateway.config.NUMBERS` inside,
on and just outside its bound, and far outside (1e300, 1e-300, 2**63); strings with odd characters;
ports that are ptys of the test, ``socket://`` to a listener of the test on 127.0.0.1, and URLs
the gateway cannot read (``loop://``, ``rfc2217://``, a scheme typo, a port out of range). Each
config goes through :func:`~gateway.config.parse_config` (what ``check-config`` runs); each one it
accepts is built as the daemon builds it (:class:`~gateway.daemon.Gateway`), started until it is
ready and stopped, in-process, with no exception and nothing logged with a traceback. A few go
through ``gateway run -c`` as a real process, SIGTERM once it says READY=1: exit status 0 (or 2,
a config error only the host can see), never a traceback. Loopback addresses only.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from drivers import DRIVERS
from gateway.config import BAUDRATES, NUMBERS, describe, parse_config
from gateway.daemon import Gateway
from gateway.errors import ConfigError
from gateway.tomlcheck import Bound

ROOT = Path(__file__).resolve().parents[2]
RAO = ROOT / "config" / "rao" / "research_vessel_30m.csv"

pytestmark = pytest.mark.timeout(300)


@dataclass(frozen=True)
class Env:
    """What the drawn configs may point at: ptys, a TCP listener, a UDP socket, a directory."""

    ptys: tuple[str, ...]
    masters: tuple[int, ...]  # the test's ends of the ptys: what it writes, the gateway reads
    tcp_port: int
    udp_port: int
    base: Path


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Env]:
    fds: list[int] = []
    names, masters = [], []
    for _ in range(3):
        master, slave = os.openpty()
        os.set_blocking(master, False)
        fds += [master, slave]
        masters.append(master)
        names.append(os.ttyname(slave))
    tcp = socket.socket()
    tcp.bind(("127.0.0.1", 0))
    tcp.listen(128)
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    try:
        yield Env(tuple(names), tuple(masters), tcp.getsockname()[1], udp.getsockname()[1],
                  tmp_path_factory.mktemp("cfgprop"))
    finally:
        tcp.close()
        udp.close()
        for fd in fds:
            os.close(fd)


# -- values --------------------------------------------------------------------------------------

_FAR = (1e300, -1e300, 1e-300, -1e-300, 0, -1, 2**63, 1e10)


def _is_int(b: Bound) -> bool:
    return isinstance(b.lo, int) and isinstance(b.hi, int)


def number(key: str, valid: bool = False) -> st.SearchStrategy[Any]:
    """A value for the numeric key ``key``: inside or on its bound, and unless ``valid`` also
    just outside or far outside it."""
    b = NUMBERS[key]
    if _is_int(b):
        lo, hi = int(b.lo), int(b.hi)
        inside = st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi]))
        return inside if valid else st.one_of(inside, st.sampled_from([lo - 1, hi + 1]),
                                               st.sampled_from([int(x) for x in _FAR]))
    eps = max(abs(b.hi), 1.0) * 1e-9
    inside_f = st.one_of(st.floats(b.lo, b.hi, allow_nan=False, allow_infinity=False,
                                   exclude_min=b.lo_open),
                         st.sampled_from([b.hi] if b.lo_open else [b.lo, b.hi]))
    return inside_f if valid else st.one_of(
        inside_f, st.sampled_from([b.lo - eps, b.hi + eps, math.nextafter(b.hi, math.inf)]),
        st.sampled_from(_FAR))


def outside(key: str) -> st.SearchStrategy[Any]:
    """A value for ``key`` just or far outside its bound."""
    b = NUMBERS[key]
    if _is_int(b):
        return st.sampled_from([int(b.lo) - 1, int(b.hi) + 1, *(int(x) for x in _FAR
                                                                 if int(x) not in b)])
    below = b.lo if b.lo_open else math.nextafter(b.lo, -math.inf)
    return st.sampled_from([below, math.nextafter(b.hi, math.inf),
                            *(x for x in _FAR if x not in b)])


def maybe(strategy: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """Absent (None: the key is left out) half of the time."""
    return st.one_of(st.none(), strategy)


ODD_TEXT = st.one_of(
    st.sampled_from(["", " ", "a*b", "a\\b", "x,y", "\u00e9", "\x00", "\x07", "\x1b[2J", "\x7f",
                     "\u202e", "GW0001", "a" * 300]),
    st.text(max_size=12))


def stream_port(e: Env, i: int, valid: bool) -> st.SearchStrategy[str]:
    pty = st.sampled_from(e.ptys)
    if valid:  # one sensor, one port
        return st.just(e.ptys[i]) if i else st.one_of(
            st.just(e.ptys[i]), st.just(f"socket://127.0.0.1:{e.tcp_port}"))
    return st.one_of(
        pty, pty.map(lambda p: f"spy://{p}?file=/dev/null"),
        pty.map(lambda p: f"alt://{p}?class=PosixPollSerial"),
        st.just(f"socket://127.0.0.1:{e.tcp_port}"),
        st.sampled_from(["loop://", "rfc2217://127.0.0.1:1", "sockt://127.0.0.1:1",
                         "socket://127.0.0.1:99999", "socket://127.0.0.1:0", "socket://999.1.1.1:1",
                         "socket://[::1]:1", "socket://localhost:1", "cp2110://x",
                         "hwgrep://no-such-device-anywhere", "/nonexistent/ttyX", "dev\x07",
                         "spy://loop://", "SOCKET://127.0.0.1:1"]),
        ODD_TEXT)


def mavlink_url(e: Env, i: int, valid: bool) -> st.SearchStrategy[str]:
    pty = st.sampled_from(e.ptys)
    if valid:
        return st.one_of(st.sampled_from(["udpin:127.0.0.1:0", f"udpout:127.0.0.1:{e.udp_port}",
                                          f"tcp:127.0.0.1:{e.tcp_port}"]))
    return st.one_of(
        st.sampled_from(["udpin:127.0.0.1:0", f"udpout:127.0.0.1:{e.udp_port}",
                         f"tcp:127.0.0.1:{e.tcp_port}", "udpin:999.1.1.1:1", "udpin:[::1]:0",
                         "tcp:[::1]:1", "udpout:0.0.0.0:1", "tcpin:0.0.0.0:1", "udpin:x:70000",
                         "loop://"]),
        pty, pty.map(lambda p: f"{p},57600"), pty.map(lambda p: f"{p},12"), ODD_TEXT)


@st.composite
def sensor(draw: st.DrawFn, e: Env, i: int, valid: bool) -> dict[str, Any]:
    # mostly NMEA 0183, what the test's ptys send
    driver = draw(st.one_of(st.just("nmea0183"), st.sampled_from(sorted(DRIVERS))))

    def num(key: str) -> Any:
        return draw(maybe(number(key, valid)))

    odd = st.just(f"prop{i}") if valid else st.one_of(st.just(f"prop{i}"), ODD_TEXT)
    arm = st.lists(number("sensors[].lever_arm", valid), min_size=3, max_size=3)
    s: dict[str, Any] = {
        "name": draw(st.just(f"s{i}") if valid else
                     st.one_of(st.just(f"s{i}"), st.sampled_from(["GPS 1", "", "\u00e9"]))),
        "driver": driver,
        "lever_arm": draw(maybe(arm if valid else st.one_of(
            arm, st.lists(number("sensors[].lever_arm"), max_size=4)))),
        "latency": num("sensors[].latency"),
        "expected_interval": num("sensors[].expected_interval"),
    }
    bauds = st.sampled_from(sorted(BAUDRATES))
    baud = draw(maybe(bauds if valid else st.one_of(bauds, st.sampled_from([0, -1, 12]))))
    if driver == "nmea2000":
        s |= {"interface": draw(st.just("virtual") if valid else
                                st.sampled_from(["virtual", "virtual", "socketcann", ""])),
              "channel": draw(odd),
              "bitrate": num("sensors[].bitrate"),
              "source": draw(maybe(st.one_of(number("sensors[].source", valid),
                                             st.lists(number("sensors[].source", valid),
                                                      max_size=3))))}
    elif driver == "mavlink":
        s |= {"url": draw(mavlink_url(e, i, valid)), "baudrate": baud,
              "system_id": num("sensors[].system_id")}
    else:
        s |= {"port": draw(stream_port(e, i, valid)), "baudrate": baud,
              "checksum": draw(maybe(st.sampled_from(["required", "optional"] if valid else
                                                     ["required", "optional", "maybe"]))),
              "max_length": num("sensors[].max_length")}
    return s


@st.composite
def config(draw: st.DrawFn, e: Env, valid: bool) -> dict[str, Any]:
    """A config; with ``valid`` one that should pass (numbers in bounds, ports of the test)."""
    def num(key: str) -> Any:
        return draw(maybe(number(key, valid)))

    odd = st.just("x") if valid else ODD_TEXT
    n = draw(st.integers(1, 3))
    sensors = [draw(sensor(e, i, valid)) for i in range(n)]
    names = [s["name"] for s in sensors] + ([] if valid else ["nobody"])
    ref = maybe(st.sampled_from(names))
    # often the first sensor for heading and velocity: the synchroniser is then built and fed
    both = draw(st.booleans())
    sync = {"heading": names[0] if both else draw(ref),
            "velocity": names[0] if both else draw(ref), "motion": draw(ref),
            "gps_compass_delay": draw(maybe(st.one_of(
                st.just("auto"), number("sync.gps_compass_delay", valid))))}
    sync |= {k.removeprefix("sync."): num(k) for k in NUMBERS
             if k.startswith("sync.") and k != "sync.gps_compass_delay"}
    if valid:  # the low-pass fits in the window
        window = sync["delay_window"] or 300.0
        if (sync["delay_lowpass"] or 60.0) > window:
            sync["delay_lowpass"] = window
    record: dict[str, Any] = {"dir": draw(st.one_of(st.just("rec"), odd)),
                              "prefix": draw(maybe(odd))}
    record |= {k.removeprefix("record."): draw(maybe(
        st.one_of(number(k, valid), st.just(False)) if k.startswith("record.rotate_") or not valid
        else number(k, valid))) for k in NUMBERS if k.startswith("record.")}
    status = {k.removeprefix("status."): num(k) for k in NUMBERS if k.startswith("status.")}
    outputs = []
    for _ in range(draw(st.integers(0, 2))):
        if draw(st.booleans()):
            outputs.append({
                "kind": "udp_nmea",
                "address": draw(st.sampled_from(
                    ["127.0.0.1", "localhost", "127.255.255.255"] if valid else
                    ["127.0.0.1", "localhost", "::1", "999.1.1.1", "bad_host!", ""])),
                "port": draw(st.one_of(st.just(e.udp_port),
                                       number("outputs[udp_nmea].port", valid))),
                "iec61162_450": draw(maybe(st.booleans())),
                "source": draw(maybe(st.just("GW0001") if valid else ODD_TEXT)),
                "ttl": num("outputs[udp_nmea].ttl"),
                "interface": draw(maybe(st.sampled_from(["127.0.0.1"] if valid else
                                                        ["127.0.0.1", "lo"])))})
        else:
            outputs.append({
                "kind": "tcp_json",
                "port": draw(st.just(0) if valid else
                             st.one_of(st.just(0), number("outputs[tcp_json].port"))),
                "bind": draw(maybe(st.sampled_from(["127.0.0.1", "localhost"] if valid else
                                                   ["127.0.0.1", "999.1.1.1", "", "-bad-"]))),
                "queue_size": num("outputs[tcp_json].queue_size"),
                "topics": draw(maybe(st.sampled_from([["/waves/"], []] if valid else
                                                     [["/waves/"], ["waves"], []])))})
    vessel: dict[str, Any] = {"name": draw(st.one_of(st.just("Test"), odd))}
    if draw(st.integers(0, 3)) == 0:  # the RAO file, and with sync.motion the estimator on it
        vessel["rao"] = str(RAO)
        if not valid:  # an error for a CSV file
            vessel["rao_ulen"] = draw(st.one_of(st.none(), number("vessel.rao_ulen")))
    return {"vessel": vessel, "sensors": sensors, "sync": sync, "record": record,
            "status": status, "outputs": outputs}


_SENSOR_NUMBERS = {"stream": {"max_length"}, "nmea2000": {"bitrate", "source"},
                   "mavlink": {"system_id"}}


@st.composite
def one_off(draw: st.DrawFn, e: Env) -> dict[str, Any]:
    """A valid config with one value made hostile: the shape that finds what the checks let
    through (a config wrong in many places is rejected for the first of them)."""
    c = draw(config(e, valid=True))
    tables: list[tuple[str, dict[str, Any]]] = [
        (name, c[name]) for name in ("vessel", "sync", "record", "status")]
    tables += [("sensors[]", s) for s in c["sensors"]]
    tables += [(f"outputs[{o['kind']}]", o) for o in c["outputs"]]
    prefix, table = draw(st.sampled_from(tables))
    numeric = [k.split(".", 1)[1] for k in NUMBERS if k.startswith(prefix + ".")]
    if prefix == "sensors[]":
        kind = table["driver"] if table["driver"] in _SENSOR_NUMBERS else "stream"
        numeric = [k for k in numeric if k in {"latency", "expected_interval", "lever_arm"}
                   | _SENSOR_NUMBERS[kind]]
    textual = [k for k, v in table.items() if isinstance(v, str) and k not in ("kind", "driver")]
    key = draw(st.sampled_from(sorted({*numeric, *textual, *(
        ["baudrate"] if "baudrate" in table else [])})))
    if key == "lever_arm":
        table[key] = [draw(outside("sensors[].lever_arm")), 0.0, 0.0]
    elif key in numeric:
        table[key] = draw(outside(f"{prefix}.{key}"))
    elif key == "baudrate":
        table[key] = draw(st.sampled_from([0, -1, 12, 2**63, 4_000_001]))
    elif key == "port":
        table[key] = draw(stream_port(e, 0, valid=False))
    elif key == "url":
        table[key] = draw(mavlink_url(e, 0, valid=False))
    elif key in ("address", "bind"):
        table[key] = draw(st.sampled_from(["::1", "999.1.1.1", "bad_host!", "", "-x-",
                                           "a" * 300, "1.2.3", "localhost."]))
    else:
        table[key] = draw(ODD_TEXT)
    return c


def any_config(e: Env) -> st.SearchStrategy[dict[str, Any]]:
    """Valid, one value off, or wrong anywhere."""
    return st.one_of(config(e, valid=True), one_off(e), one_off(e), config(e, valid=False))


# -- TOML ------------------------------------------------------------------------------------------


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                             "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        # JSON's escapes are TOML's; a DEL or a lone surrogate makes invalid TOML, which the
        # parser must reject as such
        return json.dumps(v, ensure_ascii=False)
    return "[" + ", ".join(_value(x) for x in v) + "]"


def _table(d: dict[str, Any]) -> str:
    return "".join(f"{k} = {_value(v)}\n" for k, v in d.items() if v is not None)


def to_toml(c: dict[str, Any]) -> str:
    out = "[vessel]\n" + _table(c["vessel"])
    for s in c["sensors"]:
        out += "\n[[sensors]]\n" + _table(s)
    for name in ("sync", "record", "status"):
        out += f"\n[{name}]\n" + _table(c[name])
    for o in c["outputs"]:
        out += "\n[[outputs]]\n" + _table(o)
    return out


# -- running what was accepted ---------------------------------------------------------------------

_counter = itertools.count()


class _Tracebacks(logging.Handler):
    """Collects log records that carry an exception (asyncio's "Exception in callback",
    a processor's ``log.exception``)."""

    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.seen: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info or "Traceback" in record.getMessage():
            self.seen.append(self.format(record))


#: What the test's devices send: heading, rate of turn, a GPS fix and velocity (NMEA 0183;
#: the other drivers count it as garbage, which is as good a test of them)
FEED = (b"$HEHDT,123.4,T*2B\r\n$HEROT,1.5,A*2F\r\n"
        b"$GPRMC,120000.00,A,6000.0000,N,00500.0000,E,5.0,90.0,010124,,,A*64\r\n"
        b"$GPVTG,90.0,T,,M,5.0,N,9.3,K,A*3B\r\n")


def _on_pty(e: Env, gw: Gateway) -> list[int]:
    """Indices of the pipelines whose device is one of the test's ptys (as path or in a URL)."""
    out = []
    for i, (s, tr) in enumerate(zip(gw.cfg.sensors, gw.transports, strict=True)):
        where = s.port or str(s.options.get("url", ""))
        if any(p in where for p in e.ptys) and tr.connected:
            out.append(i)
    return out


async def _start_feed_and_stop(e: Env, cfg: Any) -> Gateway:
    """Run the gateway until every transport has made its first attempt and every sensor on a
    pty of the test has read bytes (the test writes them until it has), publish a status, stop.
    """
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    errors: list[dict[str, Any]] = []
    loop.set_exception_handler(lambda _loop, ctx: errors.append(ctx))
    gw = Gateway(cfg)
    ready = asyncio.Event()

    async def drive() -> None:
        await ready.wait()
        while True:
            tried = all(tr.connected or tr.open_failures > 0 for tr in gw.transports)
            fed = all(gw.pipelines[i].driver.counters.bytes > 0 for i in _on_pty(e, gw))
            if tried and fed:
                break
            for m in e.masters:
                with contextlib.suppress(BlockingIOError):  # nobody reads that pty
                    os.write(m, FEED)
            await asyncio.sleep(0.02)
        for _ in range(5):  # callbacks the last reads scheduled (pyserial-asyncio's reader ...)
            await asyncio.sleep(0)
        gw.publish_status()
        stop.set()

    driver = asyncio.create_task(drive())
    # a guard against a hang (a transport that never tries), not a timed assertion
    await asyncio.wait_for(gw.run(stop, on_ready=ready.set), timeout=60)
    await driver
    assert not errors, errors
    return gw


def _accepted(e: Env, c: dict[str, Any]) -> tuple[Any, Path] | None:
    """The parsed config (and its file), or None when parse_config rejected it as it should:
    with a ConfigError naming the file, on one line."""
    d = e.base / f"c{next(_counter)}"
    d.mkdir()
    path = d / "gateway.toml"
    text = to_toml(c)
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        cfg = parse_config(text, str(path))
    except ConfigError as err:
        assert str(err).startswith(f"{path}: ") and "\n" not in str(err), str(err)
        return None
    describe(cfg)  # what check-config prints
    return cfg, path


@settings(max_examples=50, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_every_accepted_config_starts_and_stops_in_process(env: Env, data: st.DataObject) -> None:
    c = data.draw(any_config(env))
    got = _accepted(env, c)
    event("accepted" if got is not None else "rejected")
    if got is None:
        return
    cfg, path = got
    handler = _Tracebacks()
    root = logging.getLogger()
    root.addHandler(handler)
    gw: Gateway | None = None
    try:
        gw = asyncio.run(_start_feed_and_stop(env, cfg))
    except ConfigError as err:
        # only the host can tell (a bind address not this host's, a name that does not
        # resolve): `gateway run` says so with exit 2 before opening anything
        assert err.key.startswith("outputs["), (str(err), path.read_text())
    finally:
        root.removeHandler(handler)
    assert not handler.seen, (handler.seen, path.read_text())
    if gw is not None and gw.recorder is not None:  # what was read went to disk, none of it refused
        assert gw.recorder.stats.write_errors == 0, (gw.recorder.stats, path.read_text())


def _gateway_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("gateway")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "gateway.cli"]


@settings(max_examples=6, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_accepted_configs_run_as_a_process_without_a_traceback(env: Env,
                                                               data: st.DataObject) -> None:
    got = _accepted(env, data.draw(config(env, valid=True)))
    event("accepted" if got is not None else "rejected")
    assume(got is not None)  # the rejected ones are the in-process test's business
    assert got is not None
    _cfg, path = got
    notify = path.parent / "notify"
    note = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    note.bind(str(notify))
    note.settimeout(0.1)
    err = path.parent / "stderr"
    with err.open("wb") as errf:
        proc = subprocess.Popen([*_gateway_cmd(), "run", "-c", str(path)], cwd=path.parent,
                                stdout=subprocess.DEVNULL, stderr=errf,
                                env={**os.environ, "NOTIFY_SOCKET": str(notify)})
    try:
        t_end = time.monotonic() + 60  # a guard against a hang, not a timed assertion
        ready = False
        while not ready and proc.poll() is None and time.monotonic() < t_end:
            with contextlib.suppress(TimeoutError):
                ready = note.recv(4096).startswith(b"READY=1")
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        note.close()
    text = err.read_text(errors="replace")
    assert "Traceback" not in text, (text, path.read_text())
    assert rc in (0, 2), (rc, text, path.read_text())
    if rc == 2:  # a config error only the host can see, as one line naming the output
        assert "config error" in text and "outputs[" in text, (text, path.read_text())


def _run_accepted(e: Env, c: dict[str, Any]) -> bool:
    """Parse ``c``; if accepted, run it with data (as the in-process property test does) and
    check that nothing raised or logged a traceback. True when it was accepted."""
    got = _accepted(e, c)
    if got is None:
        return False
    cfg, path = got
    handler = _Tracebacks()
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        gw = asyncio.run(_start_feed_and_stop(e, cfg))
    finally:
        root.removeHandler(handler)
    assert not handler.seen, (handler.seen, path.read_text())
    assert gw.recorder is None or gw.recorder.stats.write_errors == 0, path.read_text()
    return True


def _base(e: Env) -> dict[str, Any]:
    """A good config: an NMEA sensor on the test's first pty giving heading and velocity."""
    return {"vessel": {"name": "Test"},
            "sensors": [{"name": "g", "driver": "nmea0183", "port": e.ptys[0]}],
            "sync": {"heading": "g", "velocity": "g"}, "record": {"dir": "rec"}, "status": {},
            "outputs": []}


#: What issue 16 found `check-config` passing and `gateway run` choking on (a traceback from
#: the estimator set-up or the clock, asyncio's "Exception in callback", a processor failing).
ISSUE_CONFIGS = {
    "delay-lowpass-over-window": ("sync", {"delay_window": 60, "delay_lowpass": 100}),
    "latency-1e300": ("sensors", {"latency": 1e300}),
    "lever-arm-1e300": ("sensors", {"lever_arm": [1e300, 0.0, 0.0]}),
    "sigma-heading-1e300": ("sync", {"sigma_heading": 1e300}),
    "loop-url": ("sensors", {"port": "loop://"}),
    "mavlink-system-id-300": ("sensors", {"driver": "mavlink", "port": None,
                                          "url": "udpin:127.0.0.1:0", "system_id": 300}),
}


@pytest.mark.parametrize("case", sorted(ISSUE_CONFIGS))
def test_the_issues_configs_are_rejected_or_run_cleanly(env: Env, case: str) -> None:
    c = _base(env)
    where, change = ISSUE_CONFIGS[case]
    table = c["sensors"][0] if where == "sensors" else c[where]
    table.update(change)
    _run_accepted(env, c)


@pytest.mark.parametrize("end", ["low", "high"])
def test_every_bound_itself_is_accepted_and_runs(env: Env, end: str) -> None:
    """Every number of the key table at its lowest (or highest) allowed value at once, with
    data flowing: the bounds themselves are safe. (``vessel.rao_ulen`` and
    ``rao_speed_index`` apply to WAMIT and ShipX files only, not to this CSV.)"""
    def at(key: str) -> Any:
        b = NUMBERS[key]
        if end == "high":
            return b.hi
        return math.nextafter(b.lo, math.inf) if b.lo_open else b.lo

    def section(name: str) -> dict[str, Any]:
        return {k.removeprefix(f"{name}."): at(k) for k in NUMBERS if k.startswith(f"{name}.")}

    c = _base(env)
    c["vessel"]["rao"] = str(RAO)
    s = c["sensors"][0]
    s |= {"latency": at("sensors[].latency"), "expected_interval": at(
        "sensors[].expected_interval"), "max_length": at("sensors[].max_length"),
        "lever_arm": [at("sensors[].lever_arm")] * 3,
        "baudrate": (min if end == "low" else max)(BAUDRATES)}
    c["sensors"] += [
        {"name": "n2k", "driver": "nmea2000", "interface": "virtual", "channel": f"bound{end}",
         "bitrate": at("sensors[].bitrate"), "source": at("sensors[].source")},
        {"name": "mav", "driver": "mavlink", "url": "udpin:127.0.0.1:0",
         "system_id": at("sensors[].system_id")}]
    c["sync"] |= {"motion": "g"} | section("sync")
    c["record"] |= section("record")
    c["status"] = section("status")
    c["outputs"] = [{"kind": "udp_nmea", "address": "127.0.0.1", "iec61162_450": True}
                    | section("outputs[udp_nmea]"),
                    {"kind": "tcp_json"} | section("outputs[tcp_json]") | {"port": 0}]
    assert _run_accepted(env, c), to_toml(c)
