"""Faults, the config part (issue 10): a config with every kind of mistake, through the real CLI.

``tests/gateway/test_config.py`` checks the parse errors in-process; here every kind of mistake
the checker knows (``gateway/config.py``, ``gateway/tomlcheck.py``) goes through
``gateway check-config`` and ``gateway run`` as real processes. Each must exit 2 with one line
that names the config file, the dotted key and the reason; ``gateway run`` must not have opened
anything by then: no recordings directory, no connection to the sensor's device (a TCP listener
of the test that the good config does reach), no ``READY=1`` on ``$NOTIFY_SOCKET``, no traceback.

A few mistakes can only be seen on the host (a bind address that is not this machine's, a port in
use, a name that does not resolve): ``check-config`` validates the file and passes them, and
``gateway run`` must still exit 2 before opening anything. Those rows say ``run_only``.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(240)

ROOT = Path(__file__).resolve().parents[1]
RAO = ROOT / "config" / "rao" / "research_vessel_30m.csv"

#: The good config every case breaks in one place. ``{dev}`` is the test's TCP "device".
BASE = """\
[vessel]
name = "Test"
rao = "rao.csv"

[[sensors]]
name = "gyro"
driver = "nmea0183"
port = "socket://127.0.0.1:{dev}"
baudrate = 38400
expected_interval = 0.1

[[sensors]]
name = "gps"
driver = "nmea0183"
port = "dev/gps"
lever_arm = [2.0, 0.0, -8.0]
latency = 0.05
checksum = "optional"

[[sensors]]
name = "mru"
driver = "nmea0183"
port = "dev/mru"
max_length = 200

[sync]
heading = "gyro"
velocity = "gps"
motion = "mru"
delay_window = 300

[record]
dir = "rec"
flush_interval = 0.2
rotate_minutes = 30

[status]
interval = 0.5
"""

MAV = '\n[[sensors]]\nname = "mav"\ndriver = "mavlink"\nurl = "udpin:127.0.0.1:0"\n'
CAN = '\n[[sensors]]\nname = "n2k"\ndriver = "nmea2000"\ninterface = "virtual"\nchannel = "x"\n'
UDP = '\n[[outputs]]\nkind = "udp_nmea"\naddress = "127.0.0.1"\nport = 60001\n'
TCP = '\n[[outputs]]\nkind = "tcp_json"\nport = 0\n'


@dataclass(frozen=True)
class Case:
    """One mistake: how to make it from BASE, and what the message must say."""

    id: str
    old: str  # replaced once in BASE (must occur); "" appends ``new``
    new: str
    key: str  # the dotted key; "" for a mistake of the whole file
    reason: str
    setup: Callable[[Path], None] | None = None  # extra files (an RAO, a directory ...)
    run_only: bool = False  # only the host can tell: check-config passes it
    config_name: str = "gateway.toml"  # the -c argument, relative to the case's directory
    make: Callable[[str], str] | None = None  # BASE -> the config, instead of old/new


def _small_rao(every: int = 6, first: int | None = None) -> list[str]:
    """The vessel's real RAO table on every ``every``-th frequency (or its ``first`` lowest),
    every direction: a valid file that parses in milliseconds, where the whole one takes ~50 ms
    per command."""
    lines = RAO.read_text().splitlines()
    omegas = sorted({float(ln.split(",")[0]) for ln in lines[1:]})
    keep = set(omegas[:first] if first is not None else omegas[::every])
    return [lines[0], *(ln for ln in lines[1:] if float(ln.split(",")[0]) in keep)]


def _rao_with(line: int, text: str) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        lines = _small_rao()
        lines[line - 1] = text
        (d / "bad_rao.csv").write_text("\n".join(lines) + "\n")
    return setup


def _mkdir(name: str) -> Callable[[Path], None]:
    return lambda d: (d / name).mkdir()


def _write(name: str, data: bytes) -> Callable[[Path], None]:
    return lambda d: (d / name).write_bytes(data)


def _no_sensors(top: str) -> Callable[[str], str]:
    """BASE without its sensors (and the [sync] that names them), ``top`` first."""
    def make(base: str) -> str:
        vessel, rest = base.split("[[sensors]]", 1)
        return top + vessel + "[record]" + rest.split("[record]", 1)[1]
    return make


G = "sensors[0] (gyro)"
S = "sensors[1] (gps)"

CASES = [
    # -- the file itself
    Case("missing-file", "", "", "", "config file not found", config_name="nope.toml"),
    Case("config-is-a-directory", "", "", "", "cannot read", setup=_mkdir("cfgdir"),
         config_name="cfgdir"),
    Case("not-utf8", "", "", "", "cannot read", setup=_write("latin1.toml", b"# \xe9t\xe9\n"),
         config_name="latin1.toml"),
    Case("not-toml", "[vessel]", "[vessel", "", "not valid TOML"),
    # -- unknown keys (with and without a suggestion), tables
    Case("unknown-top-level-typo", "[sync]", "[synch]", "synch", "did you mean 'sync'?"),
    Case("unknown-key-cut-short", "baudrate = 38400", "baud = 38400", f"{G}.baud",
         "did you mean 'baudrate'?"),
    Case("unknown-key-no-suggestion", '[vessel]\nname = "Test"',
         '[vessel]\nname = "Test"\ncolour = "red"', "vessel.colour",
         "unknown key; allowed here: name, rao"),
    Case("unknown-status-key", "interval = 0.5", "intervall = 0.5", "status.intervall",
         "did you mean 'interval'?"),
    Case("stream-key-on-can-sensor", "", CAN + "baudrate = 9600\n", "sensors[3] (n2k).baudrate",
         "unknown key"),
    Case("table-expected", '[vessel]\nname = "Test"\nrao = "rao.csv"\n', "vessel = 3\n",
         "vessel", "must be a table, got an integer"),
    Case("sensors-not-an-array", "", "", "sensors", "must be an array of tables",
         make=_no_sensors('sensors = "gyro"\n')),
    Case("no-sensors", "", "", "sensors", "no sensors configured", make=_no_sensors("")),
    Case("sensor-not-a-table", "", "", "sensors[0]", "must be a table, got an integer",
         make=_no_sensors("sensors = [1]\n")),
    # -- wrong types
    Case("string-for-integer", "baudrate = 38400", 'baudrate = "fast"', f"{G}.baudrate",
         "must be an integer, got a string 'fast'"),
    Case("boolean-for-integer", "baudrate = 38400", "baudrate = true", f"{G}.baudrate",
         "got a boolean"),
    Case("string-for-boolean", 'dir = "rec"', 'dir = "rec"\nenabled = "yes"', "record.enabled",
         "must be a boolean"),
    Case("not-finite", "latency = 0.05", "latency = nan", f"{S}.latency",
         "must be a finite number"),
    Case("array-for-string", 'heading = "gyro"', 'heading = ["gyro"]', "sync.heading",
         "must be a string, got an array"),
    # -- out of range
    Case("baud-rate", "baudrate = 38400", "baudrate = 38401", f"{G}.baudrate",
         "not a serial baud rate"),
    Case("negative-latency", "latency = 0.05", "latency = -1", f"{S}.latency",
         "must be between 0 and 10 s (got -1)"),
    Case("zero-interval", "expected_interval = 0.1", "expected_interval = 0",
         f"{G}.expected_interval", "must be between 0.001 and 3600 s (got 0)"),
    Case("max-length", "max_length = 200", "max_length = 5", "sensors[2] (mru).max_length",
         "between 11 and 4096"),
    Case("flush-interval", "flush_interval = 0.2", "flush_interval = 5.0",
         "record.flush_interval", "between 0.01 and 1 s (got 5)"),
    Case("rotation", "rotate_minutes = 30", "rotate_minutes = -5", "record.rotate_minutes",
         "must be between 0.01 and 10080 min (got -5)"),
    Case("queue-size", 'dir = "rec"', 'dir = "rec"\nqueue_size = 10', "record.queue_size",
         "must be between 100 and 10000000 records (got 10)"),
    Case("max-total", 'dir = "rec"', 'dir = "rec"\nmax_total_gb = -1', "record.max_total_gb",
         "must be between 0.001 and 1000000 GB (got -1)"),
    Case("silence-factor", "interval = 0.5", "interval = 0.5\nsilence_factor = 0.5",
         "status.silence_factor", "must be between 1 and 1000 (got 0.5)"),
    Case("delay-window", "delay_window = 300", "delay_window = 10", "sync.delay_window",
         "must be between 60 and 3600 s (got 10)"),
    Case("sigma", "delay_window = 300", "delay_window = 300\nsigma_heading = -0.1",
         "sync.sigma_heading", "must be between 0 and 30 deg (got -0.1)"),
    # -- missing required
    Case("missing-port", 'port = "dev/gps"\n', "", f"{S}.port", "missing (required)"),
    Case("missing-name", 'name = "gyro"\n', "", "sensors[0].name", "missing (required)"),
    Case("missing-driver", 'name = "gyro"\ndriver = "nmea0183"\n', 'name = "gyro"\n',
         f"{G}.driver", "missing (required)"),
    # -- bad values of their own kind
    Case("bad-sensor-name", 'name = "gps"', 'name = "GPS 1"', "sensors[1].name", "[a-z0-9_]+"),
    Case("unknown-driver", 'name = "gyro"\ndriver = "nmea0183"',
         'name = "gyro"\ndriver = "nmea9999"', f"{G}.driver", "unknown driver 'nmea9999'"),
    Case("lever-arm", "lever_arm = [2.0, 0.0, -8.0]", "lever_arm = [2.0, 0.0]",
         f"{S}.lever_arm", "three numbers"),
    Case("checksum-mode", 'checksum = "optional"', 'checksum = "maybe"', f"{S}.checksum",
         '"required" or "optional"'),
    Case("empty-port", 'port = "dev/gps"', 'port = "  "', f"{S}.port", "must not be empty"),
    Case("gps-compass-delay", "delay_window = 300", 'delay_window = 300\ngps_compass_delay = "x"',
         "sync.gps_compass_delay", '"auto" or a number'),
    Case("record-prefix", 'dir = "rec"', 'dir = "rec"\nprefix = "a/b"', "record.prefix",
         "may hold only"),
    Case("record-dir-is-a-file", 'dir = "rec"', 'dir = "notadir"', "record.dir",
         "not a directory", setup=_write("notadir", b"x")),
    # -- names that must be unique
    Case("duplicate-sensor-name", 'name = "gps"', 'name = "gyro"', "sensors[1].name",
         "duplicate sensor name 'gyro' (also sensors[0])"),
    Case("same-port-twice", 'port = "dev/mru"', 'port = "./dev/../dev/gps"',
         "sensors (mru).port", "is also used by sensor 'gps'"),
    Case("same-socket-twice", 'port = "dev/mru"', 'port = "socket://127.0.0.1:{dev}"',
         "sensors (mru).port", "is also used by sensor 'gyro'"),
    # -- references to sensors
    Case("sync-heading-unknown", 'heading = "gyro"', 'heading = "compass"', "sync.heading",
         "names no configured sensor; sensors: gyro, gps, mru"),
    Case("sync-motion-unknown", 'motion = "mru"', 'motion = "mrus"', "sync.motion",
         "names no configured sensor"),
    Case("sync-water-speed-unknown", 'motion = "mru"', 'motion = "mru"\nwater_speed = "log"',
         "sync.water_speed", "names no configured sensor"),
    # -- the RAO file
    Case("rao-missing", 'rao = "rao.csv"', 'rao = "nope.csv"', "vessel.rao", "file not found"),
    Case("rao-is-a-directory", 'rao = "rao.csv"', 'rao = "raodir"', "vessel.rao",
         "not a regular file", setup=_mkdir("raodir")),
    Case("rao-bad-header", 'rao = "rao.csv"', 'rao = "bad_rao.csv"', "vessel.rao",
         "bad_rao.csv: line 1: expected the header", setup=_rao_with(1, "omega,beta,dof")),
    Case("rao-bad-number", 'rao = "rao.csv"', 'rao = "bad_rao.csv"', "vessel.rao",
         "bad_rao.csv: line 3: omega, beta, amplitude and phase must be numbers",
         setup=_rao_with(3, "0.100000,-180.0000,roll,abc,0.0000")),
    Case("rao-nan", 'rao = "rao.csv"', 'rao = "bad_rao.csv"', "vessel.rao",
         "bad_rao.csv: line 4: NaN or infinite value",
         setup=_rao_with(4, "0.100000,-180.0000,pitch,nan,89.9991")),
    Case("rao-narrow-band", 'rao = "rao.csv"', 'rao = "low_rao.csv"', "vessel.rao",
         "low_rao.csv: cannot serve the motion-RAO estimator",
         setup=lambda d: (d / "low_rao.csv").write_text("\n".join(_small_rao(first=4)) + "\n")),
    Case("rao-format", 'rao = "rao.csv"', 'rao = "rao.txt"', "vessel.rao",
         "unknown RAO format", setup=_write("rao.txt", b"1 2 3\n")),
    # -- outputs
    Case("outputs-not-an-array", "", "", "outputs", "must be an array of tables",
         make=lambda base: "outputs = 1\n" + base),
    Case("output-kind", "", '\n[[outputs]]\nkind = "nmea_udp"\n', "outputs[0].kind",
         "unknown output kind 'nmea_udp'"),
    Case("output-key-typo", "", UDP.replace("address", "adress"), "outputs[0].adress",
         "did you mean 'address'?"),
    Case("output-missing-port", "", UDP.replace("port = 60001\n", ""), "outputs[0].port",
         "missing (required)"),
    Case("output-port-range", "", UDP.replace("60001", "70000"), "outputs[0].port",
         "must be between 1 and 65535 (got 70000)"),
    Case("output-topics", "", TCP + 'topics = ["waves"]\n', "outputs[0].topics",
         "topic prefixes"),
    Case("output-ttl", "", UDP + "ttl = 1000\n", "outputs[0].ttl",
         "must be between 0 and 255 (got 1000)"),
    Case("output-interface", "", UDP + 'interface = "eth0"\n', "outputs[0].interface",
         "IPv4 address"),
    Case("output-address-unresolvable", "", UDP.replace("127.0.0.1", "no-such-host.invalid"),
         "outputs[0]", "cannot set up udp_nmea", run_only=True),
    Case("output-bind-not-an-address", "", TCP + 'bind = "999.1.1.1"\n', "outputs[0].bind",
         "'999.1.1.1' is not an IPv4 address"),
    Case("output-port-in-use", "", TCP.replace("port = 0", "port = {dev}"), "outputs[0]",
         "cannot start tcp_json", run_only=True),
    # -- the other transports' keys
    Case("mavlink-missing-url", "", MAV.replace('url = "udpin:127.0.0.1:0"\n', ""),
         "sensors[3] (mav).url", "missing (required)"),
    Case("mavlink-bad-url", "", MAV.replace("udpin:127.0.0.1:0", "tcpin:0.0.0.0:5760"),
         "sensors (mav).url", "'tcpin:' is not supported"),
    Case("mavlink-udpout-without-peer", "", MAV.replace("udpin:127.0.0.1:0", "udpout:0.0.0.0:1"),
         "sensors (mav).url", "udpout needs the peer's address"),
    Case("can-missing-channel", "", CAN.replace('channel = "x"\n', ""),
         "sensors[3] (n2k).channel", "missing (required)"),
    Case("can-unknown-interface", "", CAN.replace('"virtual"', '"socketcann"'),
         "sensors[3] (n2k).interface", "unknown python-can interface 'socketcann'"),
    Case("can-source", "", CAN + "source = [3, 300]\n", "sensors[3] (n2k).source",
         "must be an NMEA 2000 source address between 0 and 253, or a list of them (got 300)"),
    Case("output-bind-not-this-hosts", "", TCP + 'bind = "192.0.2.1"\n', "outputs[0]",
         "cannot start tcp_json", run_only=True),
    # -- issue 16: what check-config passed and `gateway run` then choked on (a traceback, a
    # device retried for ever, a core spinning, a memory bound gone, every record dropped)
    Case("delay-lowpass-over-window", "delay_window = 300", "delay_window = 60\n"
         "delay_lowpass = 100", "sync.delay_lowpass",
         "delay_lowpass (100 s) must not be longer than delay_window (60 s)"),
    Case("delay-lowpass-over-default-window", "delay_window = 300", "delay_lowpass = 400",
         "sync.delay_lowpass", "must not be longer than delay_window (300 s)"),
    Case("latency-1e300", "latency = 0.05", "latency = 1e300", f"{S}.latency",
         "must be between 0 and 10 s (got 1e+300)"),
    Case("latency-1e10", "latency = 0.05", "latency = 1e10", f"{S}.latency",
         "must be between 0 and 10 s (got 1e+10)"),
    Case("latency-integer-past-float", "latency = 0.05", "latency = 1" + "0" * 400,
         f"{S}.latency", "is out of range"),
    Case("integer-too-long-for-python", "latency = 0.05", "latency = 1" + "0" * 5000, "",
         "not valid TOML"),
    Case("lever-arm-1e300", "lever_arm = [2.0, 0.0, -8.0]", "lever_arm = [1e300, 0.0, -8.0]",
         f"{S}.lever_arm", "x must be between -500 and 500 m (got 1e+300)"),
    Case("record-dir-nul", 'dir = "rec"', 'dir = "rec\\u0000x"', "record.dir",
         "must not contain control characters"),
    Case("record-dir-name-too-long", 'dir = "rec"', 'dir = "' + "a" * 5000 + '"', "record.dir",
         "File name too long"),
    Case("rao-name-too-long", 'rao = "rao.csv"', 'rao = "' + "r" * 5000 + '.csv"', "vessel.rao",
         "File name too long"),
    Case("port-control-character", 'port = "dev/gps"', 'port = "dev/gps\\u0007"', f"{S}.port",
         "must not contain control characters (found '\\x07')"),
    Case("status-interval-1e-300", "interval = 0.5", "interval = 1e-300", "status.interval",
         "must be between 0.01 and 3600 s (got 1e-300)"),
    Case("socket-port-out-of-range", "socket://127.0.0.1:{dev}", "socket://127.0.0.1:99999",
         f"{G}.port", "want socket://HOST:PORT with a port 1..65535"),
    Case("socket-port-zero", "socket://127.0.0.1:{dev}", "socket://127.0.0.1:0",
         f"{G}.port", "with a port 1..65535"),
    Case("socket-bad-host", "socket://127.0.0.1:{dev}", "socket://999.1.1.1:{dev}",
         f"{G}.port", "'999.1.1.1' is not an IPv4 address"),
    Case("url-scheme-typo", "socket://127.0.0.1:{dev}", "sockt://127.0.0.1:{dev}",
         f"{G}.port", "unknown URL scheme 'sockt://'; a device path or one of"),
    Case("rfc2217-no-file-descriptor", "socket://127.0.0.1:{dev}", "rfc2217://127.0.0.1:{dev}",
         f"{G}.port", "pyserial's rfc2217:// ports have no file descriptor"),
    Case("loop-url", "socket://127.0.0.1:{dev}", "loop://", f"{G}.port",
         "pyserial's loop:// ports have no file descriptor"),
    Case("alt-url-bad-class", "socket://127.0.0.1:{dev}", "alt:///dev/null?class=Nope",
         f"{G}.port", "unknown class: 'Nope'"),
    Case("udp-address-ipv6", "", UDP.replace("127.0.0.1", "::1"), "outputs[0].address",
         "'::1' is an IPv6 address; udp_nmea sends over IPv4 only"),
    Case("udp-address-bad-name", "", UDP.replace("127.0.0.1", "bad_host!.example"),
         "outputs[0].address", "is not an IP address nor a host name"),
    Case("udp-address-not-ipv4", "", UDP.replace("127.0.0.1", "999.1.1.1"),
         "outputs[0].address", "is not an IPv4 address"),
    Case("udp-port-zero", "", UDP.replace("60001", "0"), "outputs[0].port",
         "must be between 1 and 65535 (got 0)"),
    Case("record-queue-negative", 'dir = "rec"', 'dir = "rec"\nqueue_size = -5',
         "record.queue_size", "must be between 100 and 10000000 records (got -5)"),
    Case("record-queue-2-63", 'dir = "rec"', f'dir = "rec"\nqueue_size = {2**63}',
         "record.queue_size", f"(got {2**63})"),
    Case("tcp-queue-negative", "", TCP + "queue_size = -5\n", "outputs[0].queue_size",
         "must be between 1 and 1000000 lines per client (got -5)"),
    Case("tcp-queue-2-63", "", TCP + f"queue_size = {2**63}\n", "outputs[0].queue_size",
         "lines per client"),
    Case("udp-source-star", "", UDP + 'iec61162_450 = true\nsource = "GW*1"\n',
         "outputs[0].source", "a tag block source such as \"GW0001\""),
    Case("udp-source-backslash", "", UDP + 'iec61162_450 = true\nsource = "GW\\\\1"\n',
         "outputs[0].source", "reserved characters"),
    Case("udp-source-too-long", "", UDP + 'source = "GW00000000000001"\n',
         "outputs[0].source", "1 to 15 printable ASCII"),
    Case("nested-arrays", "", "", "", "not valid TOML: arrays or tables nested too deeply",
         make=lambda base: base.replace('name = "Test"',
                                        'name = "Test"\nx = ' + "[" * 500 + "]" * 500, 1)),
    Case("mavlink-baudrate", "", MAV + "baudrate = -1\n", "sensors[3] (mav).baudrate",
         "-1 is not a serial baud rate"),
    Case("mavlink-system-id", "", MAV + "system_id = 300\n", "sensors[3] (mav).system_id",
         "must be between 0 and 255 (got 300)"),
    Case("mavlink-bad-host", "", MAV.replace("udpin:127.0.0.1:0", "udpin:999.1.1.1:14550"),
         "sensors (mav).url", "'999.1.1.1' is not an IPv4 address"),
    Case("mavlink-serial-url-scheme", "", MAV.replace("udpin:127.0.0.1:0", "sockt://x:1"),
         "sensors (mav).url", "unknown URL scheme 'sockt://'"),
    Case("can-bitrate", "", CAN + "bitrate = 1000000000\n", "sensors[3] (n2k).bitrate",
         "must be between 10000 and 1000000 bit/s"),
    Case("vessel-name-escape", 'name = "Test"', 'name = "Test\\u001b[2J"', "vessel.name",
         "must not contain control characters"),
]


def _config_text(case: Case, dev: int) -> str:
    if case.make is not None:
        text = case.make(BASE)
    elif not case.old:
        text = BASE + case.new
    else:
        assert case.old in BASE, case.id
        text = BASE.replace(case.old, case.new, 1)
    return text.replace("{dev}", str(dev))


@dataclass
class Outcome:
    check: Result
    run: Result
    connections: int  # accepted by the test's "device" while `gateway run` ran
    notified: list[bytes]  # what reached $NOTIFY_SOCKET
    opened: list[str]  # what the commands left behind in the case's directory


@dataclass(frozen=True)
class Result:
    returncode: int
    stdout: str
    stderr: str


# One real `gateway` process per command would cost ~0.7 s of CPU each, nearly all imports
# (numpy, scipy), times 2 commands times ~70 cases. So the table goes through a zygote: one
# process imports the CLI once, then forks a fresh child per command, which runs the console
# script's own entry point (`sys.exit(gateway.cli.main(argv))`) with its cwd, environment and
# stdout/stderr files, and exits with its status. The children are real processes doing the real
# thing (files, sockets, signals, exit status); the control test and EXEC_IDS below also run the
# installed `gateway` command itself.
ZYGOTE = r"""
import json, os, sys, traceback
os.environ["OPENBLAS_NUM_THREADS"] = "1"  # no BLAS threads in a process that forks
import gateway.cli, gateway.config, gateway.daemon, gateway.processing  # noqa: E401
gateway.cli.build_parser()
jobs = [json.loads(line) for line in sys.stdin]
running = {}
def child(job):
    os.chdir(job["cwd"])
    os.environ.update(job["env"])
    for fd, name in ((1, "out"), (2, "err")):
        f = os.open(job[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(f, fd)
        os.close(f)
    try:
        rc = gateway.cli.main(job["args"])
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except BaseException:
        traceback.print_exc()
        rc = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
for i, job in enumerate(jobs):
    while len(running) >= 3:
        pid, st = os.wait()
        print(json.dumps([running.pop(pid), os.waitstatus_to_exitcode(st)]), flush=True)
    pid = os.fork()
    if pid == 0:
        child(job)
    running[pid] = i
while running:
    pid, st = os.wait()
    print(json.dumps([running.pop(pid), os.waitstatus_to_exitcode(st)]), flush=True)
"""


def _forked(jobs: list[dict[str, object]]) -> list[Result]:
    """Run CLI commands (``{"args", "cwd", "env", "out", "err"}``) in children of the zygote."""
    r = subprocess.run([sys.executable, "-c", ZYGOTE], input="".join(
        json.dumps(j) + "\n" for j in jobs), capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    rcs = dict(json.loads(line) for line in r.stdout.splitlines())
    assert len(rcs) == len(jobs), r.stdout
    return [Result(rcs[i], Path(str(j["out"])).read_text(), Path(str(j["err"])).read_text())
            for i, j in enumerate(jobs)]


def _listener() -> socket.socket:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    s.setblocking(False)
    return s


def _drain_accept(s: socket.socket) -> int:
    n = 0
    while True:
        try:
            c, _ = s.accept()
        except BlockingIOError:
            return n
        c.close()
        n += 1


def _drain_dgram(s: socket.socket) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(4096))
        except BlockingIOError:
            return out


def _gateway_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("gateway")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "gateway.cli"]


def _exec(args: list[str], cwd: Path, env: dict[str, str]) -> Result:
    r = subprocess.run([*_gateway_cmd(), *args], cwd=cwd, capture_output=True, text=True,
                       timeout=60, env={**os.environ, **env})
    return Result(r.returncode, r.stdout, r.stderr)


def _prepare(d: Path, case: Case, dev: int) -> Path:
    d.mkdir()
    (d / "rao.csv").write_text("\n".join(_small_rao()) + "\n")
    if case.setup is not None:
        case.setup(d)
    cfg = d / case.config_name
    if case.config_name == "gateway.toml":
        cfg.write_text(_config_text(case, dev))
    return cfg


#: cases also run through the installed `gateway` command itself, not only the zygote's children
EXEC_IDS = ("unknown-key-cut-short", "output-port-in-use")


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    """Every case through both commands."""
    base = tmp_path_factory.mktemp("cfgfaults")
    devs, notes, before = {}, {}, {}
    jobs: list[dict[str, object]] = []
    try:
        for c in CASES:
            d = base / c.id
            devs[c.id] = _listener()
            note = notes[c.id] = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            note.bind(str(base / f"{c.id}.notify"))
            note.setblocking(False)
            cfg = _prepare(d, c, devs[c.id].getsockname()[1])
            before[c.id] = set(os.listdir(d))
            env = {"NOTIFY_SOCKET": str(base / f"{c.id}.notify")}
            for cmd in ("check-config", "run"):
                jobs.append({"args": [cmd, "-c", str(cfg)], "cwd": str(d), "env": env,
                             "out": str(base / f"{c.id}.{cmd}.out"),
                             "err": str(base / f"{c.id}.{cmd}.err")})
        results = _forked(jobs)
        out = {}
        for i, c in enumerate(CASES):
            d = base / c.id
            check, run = results[2 * i], results[2 * i + 1]
            if c.id in EXEC_IDS:
                env = {"NOTIFY_SOCKET": str(base / f"{c.id}.notify")}
                cfg = d / c.config_name
                exec_check = _exec(["check-config", "-c", str(cfg)], d, env)
                exec_run = _exec(["run", "-c", str(cfg)], d, env)
                # the installed command and the forked entry point say the same
                assert exec_check == check and exec_run == run, (c.id, exec_run, run)
            out[c.id] = Outcome(check, run, _drain_accept(devs[c.id]),
                                _drain_dgram(notes[c.id]),
                                sorted(set(os.listdir(d)) - before[c.id]))
        return out
    finally:
        for s in [*devs.values(), *notes.values()]:
            s.close()


@contextlib.contextmanager
def _running(cfg: Path, env: dict[str, str]) -> Iterator[tuple[subprocess.Popen[bytes], Path]]:
    log = cfg.parent / "gateway.log"
    with log.open("w") as logf:
        proc = subprocess.Popen([*_gateway_cmd(), "run", "-c", str(cfg)], cwd=cfg.parent,
                                stdout=logf, stderr=subprocess.STDOUT, env={**os.environ, **env})
    try:
        yield proc, log
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)


def test_the_base_config_is_good_and_the_probes_see_a_run(tmp_path: Path) -> None:
    """The control: BASE passes check-config, and `gateway run` of it does connect to the test's
    device, say READY=1 and create the recordings directory, so the checks of the cases below
    can see what a bad config must not do."""
    dev = _listener()
    note = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    note.bind(str(tmp_path / "notify"))
    note.settimeout(0.05)
    try:
        d = tmp_path / "good"
        cfg = _prepare(d, Case("good", "", "", "", ""), dev.getsockname()[1])
        env = {"NOTIFY_SOCKET": str(tmp_path / "notify")}
        r = _exec(["check-config", "-c", str(cfg)], d, env)
        assert r.returncode == 0, r.stderr
        assert "OK" in r.stdout and "sensor mru" in r.stdout and "RAO" in r.stdout
        with _running(cfg, env) as (proc, log):
            connections = 0
            notified: list[bytes] = []
            t_end = time.monotonic() + 30
            while time.monotonic() < t_end and not (
                    connections and any(m.startswith(b"READY=1") for m in notified)):
                connections += _drain_accept(dev)
                with contextlib.suppress(TimeoutError):
                    notified.append(note.recv(4096))
            assert connections >= 1, log.read_text()
            assert any(m.startswith(b"READY=1") for m in notified), (notified, log.read_text())
            assert (d / "rec").is_dir() and list((d / "rec").glob("*.mcap"))
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(timeout=30) == 0, log.read_text()
    finally:
        dev.close()
        note.close()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_each_mistake_exits_2_naming_file_key_and_reason(case: Case,
                                                         outcomes: dict[str, Outcome]) -> None:
    o = outcomes[case.id]
    cfg_name = case.config_name
    for cmd, r in (("check-config", o.check), ("run", o.run)):
        if cmd == "check-config" and case.run_only:
            assert r.returncode == 0, (case.id, r.stderr)
            continue
        assert r.returncode == 2, (case.id, cmd, r.returncode, r.stderr)
        err = r.stderr.strip()
        assert "Traceback" not in err, (case.id, cmd, err)
        line = err.splitlines()[-1]
        assert line.startswith("gateway: config error: "), (case.id, cmd, err)
        where = f"{cfg_name}: {case.key}: " if case.key else f"{cfg_name}: "
        assert where in line, (case.id, cmd, where, line)
        assert case.reason in line, (case.id, cmd, case.reason, line)
        if cmd == "run":
            assert r.stdout == "", (case.id, r.stdout)
            # a one-line message, and the log says nothing started
            assert "connected" not in err and "recording" not in err, (case.id, err)
    # nothing was opened: no device, no READY, no recording directory or file
    assert o.connections == 0, case.id
    assert o.notified == [], (case.id, o.notified)
    assert o.opened == [], (case.id, o.opened)
