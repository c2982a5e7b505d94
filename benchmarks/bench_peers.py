"""CPU per sentence, end to end, of the gateway beside gpsd and the Signal K server (issue 10).

Run (all peers; about 6 minutes with the defaults)::

    .venv/bin/python benchmarks/bench_peers.py --signalk /tmp/peers/signalk
    .venv/bin/python benchmarks/bench_peers.py --only gateway --n 2000 --repeats 1 --json  # CI

Options: ``--n`` sentences measured per run (40000), ``--rate`` sentences/s (4000), ``--repeats``
(3), ``--warmup`` sentences sent before the measurement (1000), ``--only gateway,gpsd,signalk,
signalk-noclient``, ``--gpsd PATH``, ``--signalk PATH`` (the ``signalk-server`` script, or the
``npm --prefix`` directory it was installed into; else ``$SIGNALK_SERVER``, else ``PATH``),
``--gyro-talker`` (``IN``), ``--json`` (a JSON summary as the last line of output).

The peers (each a real process, run one after another, never two at a time):

``gateway``
    ``gateway run -c CONFIG``: one ``nmea0183`` sensor on ``socket://127.0.0.1:PORT``, recording
    to MCAP in a temporary directory, status every second: framing, checksums, decoding,
    stamping, recording and status as in production (no ``[sync]``, no outputs). Checked: the
    ``/raw/<sensor>`` messages in the MCAP (read with ``gateway.mcapio``) and the final
    ``/gateway/status`` frame counter, against every sentence sent.
``gpsd``
    ``gpsd -N -n -b -S PORT tcp://127.0.0.1:FEED`` (foreground, no control socket, no hotplug,
    read-only on its device, listening on loopback only), with one JSON client
    (``?WATCH={"enable":true,"json":true}``) reading everything. Checked: its TPV reports
    (one per RMC-ended cycle) and ATT reports (one per HDT), against the stream.
``signalk``
    ``signalk-server -c DIR`` (Node.js), its settings in a temporary directory: one NMEA0183
    data provider of type TCP client (``providers/simple``, as the admin UI makes it; checksums
    validated), the mDNS, NMEA 0183 TCP (10110), Signal K TCP (8375) and app store interfaces off,
    no security, plugins as installed (the run notes which were loaded: after ``npm install
    --prefix`` none are, as npm hoists the bundled ones to ``PREFIX/node_modules`` and the server
    looks in its own ``node_modules`` and the config directory's). Its HTTP/WS server is bound
    to loopback by a preloaded ``net.Server.listen`` wrapper (the server has no listen-address
    setting). One WebSocket client on ``/signalk/v1/stream`` (stdlib client, below) reads
    everything. Checked: the deltas the client received, and the provider's delta count from
    the server statistics (``serverevents=all``, asked only after the measurement).
``signalk-noclient``
    the same with no WebSocket client during the measurement.

Method, per run: the benchmark is a TCP server on loopback; the peer connects to it as a client
(gpsd and Signal K through their own TCP-client sources, the gateway through ``socket://``). Once
connected (and its client attached), the peer gets ``--warmup`` sentences, ``--settle`` seconds
of quiet, then an idle window of ``W = n / rate + tail`` seconds, then the measured feed: ``n``
sentences paced at ``rate`` (whatever is due every ``--tick-ms``, in one ``send``), the window
ending ``tail`` seconds after the last one. CPU is the peer process's utime + stime, all its
threads, from ``/proc/PID/stat`` (clock ticks / ``SC_CLK_TCK``). CPU per sentence = (busy CPU -
idle CPU rate x busy window) / n; with equal windows, simply (busy - idle) / n. The stream is the
same bytes for every peer: epochs of ``$--HDT``, ``$--ROT`` (the gyro talker), ``$GPVTG``,
``$GPRMC``, ``$GPZDA`` with valid checksums, from a vessel at ~5.5 kn in slow S-turns in the
Trondheimsfjord, one epoch per 10 ms of stream time (faster than real time; nothing here cares).
Repeats are interleaved (gateway, gpsd, signalk, signalk-noclient, gateway, ...); the summary
gives medians and the ratios gateway/gpsd and gateway/signalk.

The gyro talker is ``IN`` by default because gpsd 3.22's packet lexer does not accept the ``HE``
talker of a gyrocompass at all: ``$HEHDT``/``$HEROT`` are skipped as garbage, which would have
gpsd do less than the others (``--gyro-talker HE`` shows it). gpsd 3.22 has no ROT decoder
either: it frames and checks ``$INROT`` and drops it.

Install the peers (the benchmark never installs anything; a missing peer is skipped)::

    apt-get install -y gpsd gpsd-clients
    npm install --prefix /tmp/peers/signalk signalk-server    # needs Node.js >= 20 (node, npm)
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import datetime as dt
import json
import math
import os
import select
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gateway.mcapio import iter_messages  # noqa: E402
from gateway.sim.ports import nmea_sentence  # noqa: E402

PEERS = ("gateway", "gpsd", "signalk", "signalk-noclient")
TARGET_US = 20.0  # the aim for the gateway, us CPU per sentence
MIN_RECEIVED = 0.95
CLK_TCK = os.sysconf("SC_CLK_TCK")
SENSOR = "feed"
GPSD_INSTALL = "apt-get install -y gpsd gpsd-clients"
SIGNALK_INSTALL = ("npm install --prefix /tmp/peers/signalk signalk-server, then --signalk "
                   "/tmp/peers/signalk (or SIGNALK_SERVER=..., or signalk-server on PATH)")


# ------------------------------------------------------------------------------ the stream


@dataclass(frozen=True)
class Stream:
    """The sentences, their kinds (``"HDT"`` ...) and the bytes they make, with offsets."""

    sentences: list[bytes]
    kinds: list[str]
    data: bytes
    offsets: list[int]  # offsets[i] = start of sentence i; offsets[-1] = len(data)

    def count(self, kind: str, start: int, stop: int) -> int:
        return sum(1 for k in self.kinds[start:stop] if k == kind)


def _ddmm(deg: float, width: int) -> str:
    d = int(deg)
    m = (deg - d) * 60.0
    return f"{d:0{width}d}{m:09.6f}"


def make_stream(count: int, gyro_talker: str = "IN") -> Stream:
    """``count`` sentences: epochs of HDT, ROT, VTG, RMC, ZDA, 10 ms of stream time apart."""
    t0 = dt.datetime(2026, 12, 13, 11, 58, 0, tzinfo=dt.UTC)
    lat, lon = 63.4407, 10.3950  # Trondheimsfjord, heading out
    magvar = 3.7
    step = 0.01
    sentences: list[bytes] = []
    kinds: list[str] = []
    i = 0
    while len(sentences) < count:
        ts = i * step
        w = 2.0 * math.pi / 120.0
        heading = (54.7 + 20.0 * math.sin(w * ts)) % 360.0
        rot_deg_min = 20.0 * w * math.cos(w * ts) * 60.0
        sog = 5.5 + 0.3 * math.sin(2.0 * math.pi * ts / 37.0)
        cog = (heading + 2.1 + 0.4 * math.sin(2.0 * math.pi * ts / 9.0)) % 360.0
        nmi = sog * step / 3600.0
        lat += nmi * math.cos(math.radians(cog)) / 60.0
        lon += nmi * math.sin(math.radians(cog)) / (60.0 * math.cos(math.radians(lat)))
        t = t0 + dt.timedelta(seconds=round(ts, 2))
        hms = t.strftime("%H%M%S.") + f"{t.microsecond // 10000:02d}"
        epoch = [
            ("HDT", f"{gyro_talker}HDT,{heading:.2f},T"),
            ("ROT", f"{gyro_talker}ROT,{rot_deg_min:.1f},A"),
            ("VTG", f"GPVTG,{cog:.2f},T,{(cog - magvar) % 360.0:.2f},M,{sog:.3f},N,"
                    f"{sog * 1.852:.3f},K,D"),
            ("RMC", f"GPRMC,{hms},A,{_ddmm(lat, 2)},N,{_ddmm(lon, 3)},E,{sog:.3f},{cog:.2f},"
                    f"{t:%d%m%y},{magvar:.1f},E,D"),
            ("ZDA", f"GPZDA,{hms},{t:%d},{t:%m},{t:%Y},00,00"),
        ]
        for kind, body in epoch:
            if len(sentences) < count:
                sentences.append(nmea_sentence(body))
                kinds.append(kind)
        i += 1
    offsets = [0]
    for s in sentences:
        offsets.append(offsets[-1] + len(s))
    return Stream(sentences, kinds, b"".join(sentences), offsets)


# ------------------------------------------------------------------------------- plumbing


def cpu_seconds(pid: int) -> float:
    """utime + stime of all threads of ``pid``, seconds (``/proc/PID/stat`` fields 14, 15)."""
    with open(f"/proc/{pid}/stat", "rb") as f:
        raw = f.read()
    fields = raw[raw.rindex(b")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(cond: Callable[[], bool], timeout: float, what: str,
             proc: subprocess.Popen[bytes] | None = None) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"{what}: the process exited with status {proc.returncode}")
        if time.monotonic() > end:
            raise RuntimeError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.02)


def port_open(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
    except OSError:
        return False


class Feed:
    """The TCP server on loopback the peer connects to, and the paced sender."""

    def __init__(self, stream: Stream, tick_s: float) -> None:
        self.stream = stream
        self.tick_s = tick_s
        self.srv = socket.socket()
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(4)
        self.port = int(self.srv.getsockname()[1])
        self.conn: socket.socket | None = None

    def accept(self, timeout: float, proc: subprocess.Popen[bytes]) -> None:
        end = time.monotonic() + timeout
        while self.conn is None:
            if proc.poll() is not None:
                raise RuntimeError(f"the peer exited with status {proc.returncode} before "
                                   "connecting to the feed")
            left = end - time.monotonic()
            if left <= 0:
                raise RuntimeError(f"the peer did not connect to the feed within {timeout:.0f} s")
            r, _, _ = select.select([self.srv], [], [], min(0.2, left))
            if r:
                conn, _ = self.srv.accept()
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self.conn = conn

    def send(self, start: int, stop: int, rate: float) -> float:
        """Sentences ``start:stop`` paced at ``rate``/s; returns the seconds it took."""
        assert self.conn is not None
        data, off = self.stream.data, self.stream.offsets
        t0 = time.monotonic()
        i = start
        while i < stop:
            due = min(stop, start + int((time.monotonic() - t0) * rate) + 1)
            if due > i:
                self.conn.sendall(data[off[i]:off[due]])
                i = due
            if i < stop:
                time.sleep(self.tick_s)
        return time.monotonic() - t0

    def close(self) -> None:
        if self.conn is not None:
            with contextlib.suppress(OSError):
                self.conn.close()
        self.srv.close()


class LineClient(threading.Thread):
    """A gpsd JSON client: ``?WATCH``, then counts the reports by class."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True, name="gpsd-client")
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        self.sock.sendall(b'?WATCH={"enable":true,"json":true};\n')
        self.sock.settimeout(None)
        self.counts: Counter[str] = Counter()
        self.bytes = 0
        self.lock = threading.Lock()

    def run(self) -> None:
        buf = b""
        while True:
            try:
                data = self.sock.recv(1 << 16)
            except OSError:
                return
            if not data:
                return
            self.bytes += len(data)
            buf += data
            end = buf.rfind(b"\n")
            if end < 0:
                continue
            lines, buf = buf[:end].split(b"\n"), buf[end + 1:]
            got: Counter[str] = Counter()
            for line in lines:
                if line.startswith(b'{"class":"'):
                    got[line[10:line.find(b'"', 10)].decode("ascii", "replace")] += 1
            with self.lock:
                self.counts.update(got)

    def reports(self) -> int:
        with self.lock:
            return self.counts["TPV"] + self.counts["ATT"]

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)
        self.sock.close()


class WsClient(threading.Thread):
    """A minimal RFC 6455 client (stdlib only): no extensions, answers pings, reads everything.

    ``on_message`` gets every complete text/binary message; the count of those holding
    ``"updates"`` (Signal K deltas) is kept in ``deltas``.
    """

    def __init__(self, port: int, path: str,
                 on_message: Callable[[bytes], None] | None = None) -> None:
        super().__init__(daemon=True, name="ws-client")
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        key = base64.b64encode(os.urandom(16)).decode("ascii")
        self.sock.sendall(
            f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
            "\r\n".encode("ascii"))
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the WebSocket handshake")
            head += chunk
        head, _, self.pending = head.partition(b"\r\n\r\n")
        status = head.split(b"\r\n", 1)[0]
        if b" 101 " not in status + b" ":
            raise ConnectionError(f"WebSocket handshake refused: {status.decode(errors='replace')}")
        self.sock.settimeout(None)
        self.on_message = on_message
        self.messages = 0
        self.deltas = 0
        self.closed = threading.Event()
        self.send_lock = threading.Lock()

    def _send(self, opcode: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        hdr = bytes([0x80 | opcode]) + (bytes([0x80 | n]) if n < 126 else
                                          bytes([0x80 | 126]) + struct.pack("!H", n))
        body = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        with self.send_lock, contextlib.suppress(OSError):
            self.sock.sendall(hdr + mask + body)

    def run(self) -> None:
        buf = bytearray(self.pending)
        pos = 0
        parts: list[bytes] = []
        try:
            while True:
                # as many complete frames as the buffer holds
                while True:
                    if len(buf) - pos < 2:
                        break
                    b0, b1 = buf[pos], buf[pos + 1]
                    n = b1 & 0x7F
                    h = 2
                    if n == 126:
                        if len(buf) - pos < 4:
                            break
                        n = struct.unpack_from("!H", buf, pos + 2)[0]
                        h = 4
                    elif n == 127:
                        if len(buf) - pos < 10:
                            break
                        n = struct.unpack_from("!Q", buf, pos + 2)[0]
                        h = 10
                    if b1 & 0x80:
                        h += 4  # a masking server: not expected; payload unmasked below
                    if len(buf) - pos < h + n:
                        break
                    payload = bytes(buf[pos + h:pos + h + n])
                    if b1 & 0x80:
                        m = buf[pos + h - 4:pos + h]
                        payload = bytes(c ^ m[i % 4] for i, c in enumerate(payload))
                    pos += h + n
                    op = b0 & 0x0F
                    if op == 0x9:
                        self._send(0xA, payload)
                    elif op == 0x8:
                        return
                    elif op in (0x0, 0x1, 0x2):
                        parts.append(payload)
                        if b0 & 0x80:
                            msg = parts[0] if len(parts) == 1 else b"".join(parts)
                            parts = []
                            self.messages += 1
                            if b'"updates"' in msg:
                                self.deltas += 1
                            if self.on_message is not None:
                                self.on_message(msg)
                if pos:
                    del buf[:pos]
                    pos = 0
                data = self.sock.recv(1 << 16)
                if not data:
                    return
                buf += data
        except OSError:
            return
        finally:
            self.closed.set()

    def close(self) -> None:
        self._send(0x8, struct.pack("!H", 1000))
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)
        self.sock.close()


# ---------------------------------------------------------------------------------- peers


@dataclass
class Check:
    """What a peer was seen to process, in its own unit."""

    what: str
    received: int
    expected: int

    @property
    def fraction(self) -> float:
        return self.received / self.expected if self.expected else 0.0

    def __str__(self) -> str:
        return f"{self.what} {self.received}/{self.expected} ({100 * self.fraction:.1f} %)"


@dataclass
class RunResult:
    peer: str
    n: int
    sent: int
    idle_cpu_s: float
    idle_s: float
    busy_cpu_s: float
    busy_s: float
    feed_s: float
    load: float = 0.0  # 1-minute load average at the end of the measured window
    checks: list[Check] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def us_per_sentence(self) -> float:
        idle = self.idle_cpu_s / self.idle_s * self.busy_s if self.idle_s > 0 else 0.0
        return (self.busy_cpu_s - idle) / self.n * 1e6

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(c.fraction >= MIN_RECEIVED for c in self.checks)


class Peer:
    """One program under test: how to start it, attach its client, and check what it did."""

    name = "?"

    def __init__(self, args: argparse.Namespace, stream: Stream) -> None:
        self.args = args
        self.stream = stream

    def command(self, feed_port: int, work: Path) -> tuple[list[str], dict[str, str]]:
        raise NotImplementedError

    def attach(self, proc: subprocess.Popen[bytes], work: Path) -> None:
        """Connect the client(s) once the peer is connected to the feed."""

    def mark(self) -> None:
        """Called just before the measured feed (client counts at that moment)."""

    def progress(self) -> int:
        """A count that grows while the peer is still delivering (to wait for it to settle)."""
        return 0

    def finish(self, proc: subprocess.Popen[bytes], work: Path, res: RunResult) -> None:
        """Stop the peer and fill in ``res.checks``."""
        stop(proc)


def stop(proc: subprocess.Popen[bytes], timeout: float = 30.0) -> int | None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class GatewayPeer(Peer):
    name = "gateway"

    def command(self, feed_port: int, work: Path) -> tuple[list[str], dict[str, str]]:
        cfg = work / "gateway.toml"
        cfg.write_text(
            f'[vessel]\nname = "bench"\n\n[[sensors]]\nname = "{SENSOR}"\ndriver = "nmea0183"\n'
            f'port = "socket://127.0.0.1:{feed_port}"\nexpected_interval = 0.01\n\n'
            '[record]\ndir = "rec"\n\n[status]\ninterval = 1.0\n')
        exe = Path(sys.executable).with_name("gateway")
        env = dict(os.environ)
        if exe.exists():
            cmd = [str(exe)]
        else:
            cmd = [sys.executable, "-m", "gateway.cli"]
            env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        return [*cmd, "run", "-c", str(cfg)], env

    def finish(self, proc: subprocess.Popen[bytes], work: Path, res: RunResult) -> None:
        rc = stop(proc)
        if rc != 0:
            res.notes.append(f"gateway exited with status {rc}")
        files = sorted((work / "rec").glob("*.mcap"))
        topics: Counter[str] = Counter()
        frames = -1
        truncated: list[object] = []
        if files:
            for m in iter_messages(files, on_truncated=truncated.append):
                topics[m.topic] += 1
                if m.topic == "/gateway/status":
                    sensors = m.message.get("sensors", {})
                    if isinstance(sensors, dict) and isinstance(sensors.get(SENSOR), dict):
                        frames = int(sensors[SENSOR].get("frames", -1))
        if truncated:
            res.notes.append("the MCAP was left truncated")
        raw = topics.pop(f"/raw/{SENSOR}", 0)
        topics.pop("/gateway/status", None)
        res.checks.append(Check("raw records in the MCAP", raw, res.sent))
        res.checks.append(Check("frames in the last status", max(frames, 0), res.sent))
        res.notes.append("other topics: "
                         + ", ".join(f"{t} {c}" for t, c in sorted(topics.items())))


class GpsdPeer(Peer):
    name = "gpsd"

    def __init__(self, args: argparse.Namespace, stream: Stream, exe: str) -> None:
        super().__init__(args, stream)
        self.exe = exe
        self.port = 0
        self.client: LineClient | None = None
        self.at_mark = 0

    def command(self, feed_port: int, work: Path) -> tuple[list[str], dict[str, str]]:
        self.port = free_port()
        return [self.exe, "-N", "-n", "-b", "-S", str(self.port),
                f"tcp://127.0.0.1:{feed_port}"], dict(os.environ)

    def attach(self, proc: subprocess.Popen[bytes], work: Path) -> None:
        wait_for(lambda: port_open(self.port), 20, "gpsd to listen", proc)
        self.client = LineClient(self.port)
        self.client.start()
        wait_for(lambda: self.client is not None and self.client.counts["WATCH"] > 0, 10,
                 "gpsd to answer ?WATCH", proc)

    def mark(self) -> None:
        assert self.client is not None
        self.at_mark = self.client.reports()

    def progress(self) -> int:
        return self.client.bytes if self.client is not None else 0

    def finish(self, proc: subprocess.Popen[bytes], work: Path, res: RunResult) -> None:
        assert self.client is not None
        got = self.client.reports() - self.at_mark
        counts = dict(self.client.counts)
        self.client.close()
        stop(proc)
        w, s = self.args.warmup, self.stream
        expected = s.count("RMC", w, w + res.n) + s.count("HDT", w, w + res.n)
        res.checks.append(Check("TPV+ATT reports", got, expected))
        res.notes.append("reports by class over the whole run: "
                         + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))


_LOOPBACK_JS = """\
// Preloaded into the Signal K server by bench_peers.py: every listen() without an address
// binds to loopback (the server itself has no listen-address setting).
const net = require('net');
const listen = net.Server.prototype.listen;
net.Server.prototype.listen = function (...args) {
  if (typeof args[0] === 'number' || (typeof args[0] === 'string' && /^[0-9]+$/.test(args[0]))) {
    if (typeof args[1] !== 'string') args.splice(1, 0, '127.0.0.1');
  } else if (args[0] && typeof args[0] === 'object' && args[0].path === undefined &&
             args[0].host === undefined) {
    args[0] = Object.assign({}, args[0], { host: '127.0.0.1' });
  }
  return listen.apply(this, args);
};
"""


def find_signalk(arg: str | None) -> Path | None:
    """The ``signalk-server`` start script: from ``--signalk``, ``$SIGNALK_SERVER`` or ``PATH``."""
    cand = arg or os.environ.get("SIGNALK_SERVER") or shutil.which("signalk-server")
    if not cand:
        return None
    p = Path(cand)
    if p.is_dir():
        for sub in ("node_modules/.bin/signalk-server", "bin/signalk-server",
                    "node_modules/signalk-server/bin/signalk-server"):
            if (p / sub).is_file():
                return (p / sub).resolve()
        return None
    return p.resolve() if p.is_file() else None


class SignalKPeer(Peer):
    name = "signalk"

    def __init__(self, args: argparse.Namespace, stream: Stream, script: Path, node: str,
                 with_client: bool) -> None:
        super().__init__(args, stream)
        self.script = script
        self.node = node
        self.with_client = with_client
        self.name = "signalk" if with_client else "signalk-noclient"
        self.port = 0
        self.client: WsClient | None = None
        self.at_mark = 0

    def command(self, feed_port: int, work: Path) -> tuple[list[str], dict[str, str]]:
        self.port = free_port()
        cfg = work / "signalk"
        cfg.mkdir()
        settings = {
            "interfaces": {"appstore": False, "nmea-tcp": False, "tcp": False},
            "mdns": False,
            "ssl": False,
            "pipedProviders": [{
                "id": "feed",
                "enabled": True,
                "pipeElements": [{
                    "type": "providers/simple",
                    "options": {
                        "logging": False,
                        "type": "NMEA0183",
                        "subOptions": {"type": "tcp", "host": "127.0.0.1", "port": feed_port,
                                       "validateChecksum": True},
                    },
                }],
            }],
        }
        (cfg / "settings.json").write_text(json.dumps(settings, indent=2))
        preload = work / "loopback.js"
        preload.write_text(_LOOPBACK_JS)
        env = dict(os.environ)
        env.update({"PORT": str(self.port), "HOME": str(work),
                    "SIGNALK_DISABLE_SERVER_UPDATES": "1",
                    "NODE_OPTIONS": f"--require={preload}"})
        return [self.node, str(self.script), "-c", str(cfg)], env

    def attach(self, proc: subprocess.Popen[bytes], work: Path) -> None:
        wait_for(lambda: port_open(self.port), 60, "the Signal K server to listen", proc)
        if not self.with_client:
            return
        self.client = WsClient(self.port, "/signalk/v1/stream?subscribe=self")
        self.client.start()
        wait_for(lambda: self.client is not None and self.client.messages > 0, 10,
                 "the Signal K hello", proc)

    def mark(self) -> None:
        self.at_mark = self.client.deltas if self.client is not None else 0

    def progress(self) -> int:
        return self.client.deltas if self.client is not None else 0

    def provider_deltas(self) -> int | None:
        """The provider's delta count from a fresh SERVERSTATISTICS event (every 5 s)."""
        stats: list[tuple[float, dict[str, Any]]] = []

        def on_message(msg: bytes) -> None:
            if b"SERVERSTATISTICS" in msg:
                with contextlib.suppress(ValueError):
                    stats.append((time.monotonic(), json.loads(msg)))

        c = WsClient(self.port, "/signalk/v1/stream?subscribe=none&serverevents=all"
                                "&sendCachedValues=false", on_message)
        t = time.monotonic()
        c.start()
        try:
            # the cached event comes at once; wait for one computed after we connected
            end = t + 12.0
            while time.monotonic() < end and not any(ts > t + 0.5 for ts, _ in stats):
                time.sleep(0.05)
        finally:
            c.close()
        if not stats:
            return None
        data = stats[-1][1].get("data", {})
        ps = data.get("providerStatistics", {}).get("feed", {})
        n = ps.get("deltaCount")
        return int(n) if isinstance(n, int | float) else None

    def plugins(self) -> str:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/skServer/plugins",
                                        timeout=5) as r:
                plugins = json.loads(r.read())
        except (OSError, ValueError) as e:
            return f"plugins: unknown ({e})"
        on = [str(p.get("id")) for p in plugins if (p.get("data") or {}).get("enabled")]
        return (f"plugins: {len(plugins)} loaded, enabled: {', '.join(on) or 'none'}"
                if plugins else "plugins: none loaded")

    def finish(self, proc: subprocess.Popen[bytes], work: Path, res: RunResult) -> None:
        res.notes.append(self.plugins())
        if self.client is not None:
            got = self.client.deltas - self.at_mark
            res.checks.append(Check("WebSocket deltas", got, res.n))
        deltas = self.provider_deltas()
        if self.client is not None:
            self.client.close()
        stop(proc)
        if deltas is None:
            res.notes.append("no server statistics received")
            res.checks.append(Check("provider deltas (server statistics)", 0, res.sent))
        else:
            res.checks.append(Check("provider deltas (server statistics)", deltas, res.sent))


# ------------------------------------------------------------------------------------ runs


def run_once(peer: Peer, stream: Stream, args: argparse.Namespace) -> RunResult:
    n, warm, rate = args.n, args.warmup, args.rate
    with tempfile.TemporaryDirectory(prefix=f"bench-peers-{peer.name}-") as d:
        work = Path(d)
        feed = Feed(stream, args.tick_ms / 1000.0)
        cmd, env = peer.command(feed.port, work)
        with (work / "peer.log").open("wb") as logf:
            proc = subprocess.Popen(cmd, stdout=logf, stderr=subprocess.STDOUT, env=env,
                                    cwd=work, start_new_session=True)
        try:
            try:
                feed.accept(args.start_timeout, proc)
                peer.attach(proc, work)
                if warm:
                    feed.send(0, warm, rate)
                time.sleep(args.settle)
                window = n / rate + args.tail
                c0, t0 = cpu_seconds(proc.pid), time.monotonic()
                time.sleep(window)
                c1, t1 = cpu_seconds(proc.pid), time.monotonic()
                peer.mark()
                feed_s = feed.send(warm, warm + n, rate)
                time.sleep(max(0.0, t1 + max(window, feed_s + args.tail) - time.monotonic()))
                c2, t2 = cpu_seconds(proc.pid), time.monotonic()
            except Exception:
                log = (work / "peer.log").read_text(errors="replace")
                print(f"--- {peer.name} log (last 40 lines) ---\n"
                      + "\n".join(log.splitlines()[-40:]), file=sys.stderr)
                raise
            res = RunResult(peer.name, n, warm + n, c1 - c0, t1 - t0, c2 - c1, t2 - t1, feed_s,
                            os.getloadavg()[0])
            # let whatever is still in flight arrive (client counts stop moving)
            last, still = peer.progress(), time.monotonic()
            end = time.monotonic() + 5.0
            while time.monotonic() < end and time.monotonic() - still < 0.5:
                time.sleep(0.1)
                now = peer.progress()
                if now != last:
                    last, still = now, time.monotonic()
            peer.finish(proc, work, res)
            if proc.returncode not in (0, -signal.SIGTERM, None) and peer.name != "gateway":
                res.notes.append(f"exited with status {proc.returncode}")
            return res
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            feed.close()


def describe_run(r: RunResult) -> str:
    achieved = r.n / r.feed_s if r.feed_s > 0 else float("nan")
    return (f"idle {r.idle_cpu_s:.3f} s CPU in {r.idle_s:.2f} s, busy {r.busy_cpu_s:.3f} s CPU in "
            f"{r.busy_s:.2f} s ({r.n} sentences at {achieved:.0f}/s) -> "
            f"{r.us_per_sentence:.1f} us/sentence (load {r.load:.1f}); "
            + "; ".join(str(c) for c in r.checks))


def build_peers(args: argparse.Namespace, stream: Stream) -> tuple[list[Peer], dict[str, str]]:
    wanted = [p.strip() for p in args.only.split(",") if p.strip()]
    bad = [p for p in wanted if p not in PEERS]
    if bad:
        raise SystemExit(f"--only: unknown peer(s) {', '.join(bad)}; known: {', '.join(PEERS)}")
    peers: list[Peer] = []
    skipped: dict[str, str] = {}
    for name in wanted:
        if name == "gateway":
            peers.append(GatewayPeer(args, stream))
        elif name == "gpsd":
            exe = args.gpsd or shutil.which("gpsd") or next(
                (p for p in ("/usr/sbin/gpsd", "/usr/local/sbin/gpsd") if os.access(p, os.X_OK)),
                None)
            if exe:
                peers.append(GpsdPeer(args, stream, exe))
            else:
                skipped[name] = f"gpsd not found (--gpsd PATH); install: {GPSD_INSTALL}"
        else:
            node = shutil.which("node")
            script = find_signalk(args.signalk)
            if node is None:
                skipped[name] = "node (Node.js >= 20) not found; install Node.js and npm"
            elif script is None:
                skipped[name] = f"signalk-server not found; install: {SIGNALK_INSTALL}"
            else:
                peers.append(SignalKPeer(args, stream, script, node, name == "signalk"))
    return peers, skipped


def versions(peers: Sequence[Peer]) -> dict[str, str]:
    """What is being compared, for the record."""
    out = {"python": sys.version.split()[0]}
    for p in peers:
        try:
            if isinstance(p, GpsdPeer):
                r = subprocess.run([p.exe, "-V"], capture_output=True, text=True, timeout=10)
                out["gpsd"] = (r.stdout or r.stderr).strip()
            elif isinstance(p, SignalKPeer):
                r = subprocess.run([p.node, "--version"], capture_output=True, text=True,
                                   timeout=10)
                out["node"] = r.stdout.strip()
                pkg = p.script.parent.parent / "package.json"
                out["signalk-server"] = str(json.loads(pkg.read_text()).get("version", "?"))
        except (OSError, ValueError, subprocess.SubprocessError) as e:
            out[p.name] = f"unknown ({e})"
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--n", type=int, default=40_000, help="sentences measured per run")
    ap.add_argument("--rate", type=float, default=4000.0, help="sentences/s")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1000, help="sentences before the measurement")
    ap.add_argument("--settle", type=float, default=2.0, help="s of quiet before the idle window")
    ap.add_argument("--tail", type=float, default=1.0, help="s the window runs past the feed")
    ap.add_argument("--tick-ms", type=float, default=5.0, help="pacing tick (one send per tick)")
    ap.add_argument("--start-timeout", type=float, default=60.0)
    ap.add_argument("--only", default=",".join(PEERS), help=f"comma-separated: {','.join(PEERS)}")
    ap.add_argument("--gpsd", default=None, help="the gpsd executable")
    ap.add_argument("--signalk", default=None,
                    help="the signalk-server script or its npm --prefix directory")
    ap.add_argument("--gyro-talker", default="IN", help="talker of HDT and ROT (gpsd drops HE)")
    ap.add_argument("--json", action="store_true", help="a JSON summary as the last line")
    args = ap.parse_args(argv)
    if args.n <= 0 or args.rate <= 0 or args.repeats <= 0 or args.warmup < 0:
        ap.error("--n, --rate and --repeats must be positive, --warmup not negative")

    stream = make_stream(args.warmup + args.n, args.gyro_talker)
    peers, skipped = build_peers(args, stream)
    for name, why in skipped.items():
        print(f"SKIPPED {name}: {why}")
    ncpu = os.cpu_count() or 1
    print(f"stream: {args.warmup} + {args.n} sentences ({len(stream.data)} bytes; "
          f"HDT/ROT talker {args.gyro_talker}), {args.rate:.0f} sentences/s, "
          f"{args.repeats} repeats; CPU from /proc/PID/stat at {CLK_TCK} ticks/s "
          f"(one tick = {1e6 / CLK_TCK / args.n:.2f} us/sentence); {ncpu} CPUs, load "
          f"{os.getloadavg()[0]:.1f}")
    vers = versions(peers)
    print("versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()))
    results: dict[str, list[RunResult]] = {p.name: [] for p in peers}
    failures: dict[str, list[str]] = {p.name: [] for p in peers}
    for rep in range(args.repeats):
        for peer in peers:
            tag = f"[{rep + 1}/{args.repeats}] {peer.name:<16}"
            try:
                r = run_once(peer, stream, args)
            except Exception as e:  # one peer failing must not lose the others' figures
                failures[peer.name].append(str(e))
                print(f"{tag} FAILED: {e}", flush=True)
                continue
            results[peer.name].append(r)
            print(f"{tag} {describe_run(r)}", flush=True)
            for note in r.notes:
                print(f"{'':<24}{note}")
            if r.load > ncpu:
                print(f"{'':<24}(the machine is busy: load {r.load:.1f} on {ncpu} CPUs; CPU "
                      "time is less affected than wall time, but caches and batching are)")
            if not r.ok:
                print(f"{'':<24}*** WARNING: {peer.name} processed less than "
                      f"{100 * MIN_RECEIVED:.0f} % of what it was sent: "
                      + "; ".join(str(c) for c in r.checks) + " ***", flush=True)

    print()
    print(f"median CPU per sentence over {args.repeats} runs ({args.n} sentences at "
          f"{args.rate:.0f}/s):")
    med: dict[str, float] = {}
    summary: dict[str, Any] = {"n": args.n, "rate": args.rate, "repeats": args.repeats,
                               "warmup": args.warmup, "gyro_talker": args.gyro_talker,
                               "clk_tck": CLK_TCK, "versions": vers, "peers": {},
                               "skipped": skipped}
    for name, runs in results.items():
        if not runs:
            print(f"  {name:<17} no successful run: {'; '.join(failures[name])}")
            summary["peers"][name] = {"error": failures[name]}
            continue
        us = [r.us_per_sentence for r in runs]
        med[name] = statistics.median(us)
        last = runs[-1]
        ok = all(r.ok for r in runs)
        print(f"  {name:<17} {med[name]:6.1f} us  (runs: {', '.join(f'{u:.1f}' for u in us)}; "
              f"idle {statistics.median(r.idle_cpu_s for r in runs):.3f} s, busy "
              f"{statistics.median(r.busy_cpu_s for r in runs):.3f} s CPU per window)"
              f"{'' if ok else '  *** INCOMPLETE ***'}")
        print(f"  {'':<17} received (last run): " + "; ".join(str(c) for c in last.checks))
        summary["peers"][name] = {
            "us_per_sentence": med[name],
            "runs_us": us,
            "idle_cpu_s": [r.idle_cpu_s for r in runs],
            "busy_cpu_s": [r.busy_cpu_s for r in runs],
            "window_s": [r.busy_s for r in runs],
            "load": [r.load for r in runs],
            "sent": last.sent,
            "received": {c.what: c.received for c in last.checks},
            "expected": {c.what: c.expected for c in last.checks},
            "ok": ok,
            "failures": failures[name],
        }
    ratios: dict[str, float] = {}
    if "gateway" in med:
        for other in ("gpsd", "signalk", "signalk-noclient"):
            if other in med and med[other] > 0:
                ratios[f"gateway/{other}"] = med["gateway"] / med[other]
                print(f"  gateway/{other:<17} {ratios[f'gateway/{other}']:.2f}")
        verdict = "met" if med["gateway"] <= TARGET_US else "NOT met"
        print(f"  aim gateway <= {TARGET_US:.0f} us/sentence: {verdict} ({med['gateway']:.1f} us)")
    summary["ratios"] = ratios
    if args.json:
        print(json.dumps(summary, separators=(",", ":")))
    return 0 if all(results[p.name] for p in peers) else 1


if __name__ == "__main__":
    sys.exit(main())
