"""Shared parts of the structure-aware fuzzers (``fuzz_recordings.py``, ``fuzz_config.py``).

- :func:`run_target`: one target (a ``gateway`` command or an API call) on one mutant, in a child
  process forked from the fuzzer (the gateway imported once, so hundreds of mutants a minute) or,
  with ``--exec``, in a fresh ``gateway`` process; a timeout makes a hang, a traceback on stderr,
  a signal or an exit status outside the allowed ones make a crash; the child's peak RSS comes
  from ``wait4``. Each child runs under an address-space limit, so unbounded memory shows as a
  ``MemoryError`` crash instead of taking the machine down.
- :class:`Tally`: counts per target, the crashing inputs kept in ``--out``, the printed summary.
- :data:`HOSTILE_JSON` and :data:`HOSTILE_TOML`: values that break parsers and the code after them.
- :func:`common_args`: the options every fuzzer takes.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import os
import random
import re
import resource
import select
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: The ``gateway`` command of this tree (``python -m gateway.cli`` run from the repository).
GATEWAY = (sys.executable, "-m", "gateway.cli")
#: Exit status of a forked child whose target raised an exception outside the gateway's errors.
EXIT_UNCAUGHT = 70
_MIB = 1024 * 1024


# ---------------------------------------------------------------------------------------------
# Hostile values
# ---------------------------------------------------------------------------------------------

#: JSON texts for a value that parsers and the code after them choke on (raw JSON, not Python).
HOSTILE_JSON: tuple[str, ...] = (
    "0", "-1", "1" + "0" * 400, "-" + "9" * 400, "1e400", "-1e400", "NaN", "Infinity",
    "-Infinity", "9223372036854775807", "9223372036854775808", "18446744073709551615",
    "18446744073709551616", "-9223372036854775809", "1.5", "true", "null", '""', '"abc"',
    '"\\ud800"', '"\\udfff\\ud800"', '"\\u0000"', '"' + "x" * 100_000 + '"', "[]", "[1]",
    "{}", '{"a": 1}', "[" * 5000 + "]" * 5000, '{"a":' * 3000 + "1" + "}" * 3000,
)

#: TOML texts for a value (raw TOML).
HOSTILE_TOML: tuple[str, ...] = (
    "0", "-1", "1e300", "-1e300", "nan", "inf", "-inf", "+nan", "9223372036854775807",
    "9223372036854775808", "18446744073709551616", "-9223372036854775809", "1" + "0" * 400,
    "0.0", "-0.0", "1e-320", "true", "false", '""', '"\\u0000"', '"a\\u0000b"', '"\\ud800"',
    '"ÿñ😀\u202e"', '"' + "x" * 200_000 + '"', '"/dev/null"', '"."', '"/"', '"../../.."',
    '"loop://"', '"socket://127.0.0.1:1"', '"socket://[::1]:99999"', '"udpin:127.0.0.1:1"',
    "[]", "[1, 2]", '["a"]', "[[[]]]", "[" * 3000 + "]" * 3000, "{}", "{ a = 1 }",
    "1979-05-27T07:32:00Z", "07:32:00",
)


# ---------------------------------------------------------------------------------------------
# Running one target on one mutant
# ---------------------------------------------------------------------------------------------


@dataclass
class Outcome:
    """How one target fared on one mutant.

    Attributes
    ----------
    rc : int or None
        Exit status (None when killed by a signal).
    signal : int or None
        The signal that ended the child (SIGKILL after a timeout is a hang, not a crash).
    hang : bool
        Still running at the timeout.
    traceback : bool
        ``Traceback`` appeared on stderr.
    stderr : str
        The last lines of stderr.
    maxrss_mib : float
        The child's peak resident set size.
    elapsed_s : float
    """

    rc: int | None
    signal: int | None
    hang: bool
    traceback: bool
    stderr: str
    maxrss_mib: float
    elapsed_s: float

    def crashed(self, allowed: frozenset[int]) -> bool:
        """A traceback, a death by signal, or an exit status not in ``allowed`` (hangs apart)."""
        if self.hang:
            return False
        return self.traceback or self.rc is None or self.rc not in allowed


def _vm_size_bytes() -> int:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _tail(text: str, n: int = 12) -> str:
    return "\n".join(text.strip().splitlines()[-n:])


def _wait(pid: int, timeout_s: float) -> tuple[bool, int, resource.struct_rusage]:
    """Wait for ``pid`` up to ``timeout_s``; SIGKILL it after that. (hang, status, rusage)."""
    fd = os.pidfd_open(pid)
    try:
        ready, _, _ = select.select([fd], [], [], timeout_s)
        hang = not ready
        if hang:
            os.kill(pid, signal.SIGKILL)
        _, status, ru = os.wait4(pid, 0)
    finally:
        os.close(fd)
    return hang, status, ru


def _outcome(hang: bool, status: int, ru: resource.struct_rusage, err: str,
             t0: float) -> Outcome:
    sig = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
    rc = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
    return Outcome(rc=rc, signal=sig, hang=hang, traceback="Traceback" in err,
                   stderr=_tail(err), maxrss_mib=ru.ru_maxrss / 1024,
                   elapsed_s=time.monotonic() - t0)


def run_forked(fn: Callable[[], int], timeout_s: float, mem_limit_mib: float,
               during: Callable[[int], None] | None = None) -> Outcome:
    """Run ``fn()`` in a forked child with stdout to /dev/null and stderr captured.

    The child exits with ``fn``'s return value; an exception out of ``fn`` is printed as Python
    prints an uncaught one (so it counts as a traceback) and exits with :data:`EXIT_UNCAUGHT`.
    ``during(pid)``, when given, runs in the parent while the child runs (e.g. to signal it).
    The child's address space may grow by ``mem_limit_mib`` over the fuzzer's.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as err_f:
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            rc = EXIT_UNCAUGHT
            try:
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, 1)
                os.dup2(err_f.fileno(), 2)
                # the Python streams too (pytest, for one, replaces them with its own)
                sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115
                sys.stderr = open(2, "w", closefd=False, errors="backslashreplace")  # noqa: SIM115
                faulthandler.enable(sys.stderr)  # a segfault's Python stack, to our stderr
                limit = _vm_size_bytes() + int(mem_limit_mib * _MIB)
                resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                rc = fn()
            except SystemExit as e:
                rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
            except BaseException:
                traceback.print_exc()
            finally:
                try:
                    sys.stdout.flush()
                    sys.stderr.flush()
                finally:
                    os._exit(rc)
        if during is not None:
            during(pid)
        hang, status, ru = _wait(pid, timeout_s)
        err_f.seek(0)
        err = err_f.read().decode("utf-8", "replace")
    return _outcome(hang, status, ru, err, t0)


def run_exec(argv: Sequence[str], timeout_s: float,
             during: Callable[[int], None] | None = None) -> Outcome:
    """Run ``gateway ARGV`` as a fresh process."""
    with tempfile.TemporaryFile() as err_f:
        t0 = time.monotonic()
        p = subprocess.Popen([*GATEWAY, *argv], cwd=ROOT, stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=err_f)
        if during is not None:
            during(p.pid)
        hang, status, ru = _wait(p.pid, timeout_s)
        p.returncode = 0  # reaped by wait4 above: keep Popen from waiting again
        err_f.seek(0)
        err = err_f.read().decode("utf-8", "replace")
    return _outcome(hang, status, ru, err, t0)


def preload_gateway() -> None:
    """Import every module of the gateway (and so scipy, numpy ...) before forking: the children
    then start in milliseconds instead of seconds of imports."""
    import importlib
    import pkgutil
    import threading

    import gateway

    for mod in pkgutil.walk_packages(gateway.__path__, "gateway."):
        if not mod.name.endswith("__main__"):
            importlib.import_module(mod.name)
    if threading.active_count() != 1:  # forking a threaded process could deadlock a child
        print(f"warning: {threading.active_count()} threads before forking", file=sys.stderr)


def gateway_main(argv: Sequence[str]) -> Callable[[], int]:
    """A child body running ``gateway ARGV`` in process (as the console script would)."""

    def body() -> int:
        from gateway.cli import main

        return main(list(argv))

    return body


# ---------------------------------------------------------------------------------------------
# Counting
# ---------------------------------------------------------------------------------------------


@dataclass
class TargetTally:
    """Counts of one target."""

    runs: int = 0
    crashes: int = 0
    hangs: int = 0
    exit_codes: dict[str, int] = field(default_factory=dict)
    peak_rss_mib: float = 0.0
    slowest_s: float = 0.0
    #: What was done to the mutant of the peak RSS, and to the slowest one.
    peak_how: str = ""
    slowest_how: str = ""


@dataclass
class Tally:
    """Counts of a fuzzing run; crashing inputs written under ``out`` (when given)."""

    out: Path | None
    mutants: int = 0
    targets: dict[str, TargetTally] = field(default_factory=dict)
    findings: list[dict[str, object]] = field(default_factory=list)

    @property
    def crashes(self) -> int:
        return sum(t.crashes for t in self.targets.values())

    @property
    def hangs(self) -> int:
        return sum(t.hangs for t in self.targets.values())

    @property
    def peak_rss_mib(self) -> float:
        return max((t.peak_rss_mib for t in self.targets.values()), default=0.0)

    def add(self, target: str, o: Outcome, allowed: frozenset[int], data: bytes, name: str,
            how: str, suffix: str = "") -> bool:
        """Count ``o``; keep the input when it crashed or hung. True when it did."""
        t = self.targets.setdefault(target, TargetTally())
        t.runs += 1
        key = f"sig{o.signal}" if o.rc is None else str(o.rc)
        if o.hang:
            key = "hang"
        t.exit_codes[key] = t.exit_codes.get(key, 0) + 1
        if o.maxrss_mib > t.peak_rss_mib:
            t.peak_rss_mib, t.peak_how = o.maxrss_mib, f"{name}: {how}"
        if o.elapsed_s > t.slowest_s:
            t.slowest_s, t.slowest_how = o.elapsed_s, f"{name}: {how}"
        bad = o.hang or o.crashed(allowed)
        if o.hang:
            t.hangs += 1
        elif bad:
            t.crashes += 1
        if bad:
            saved = ""
            if self.out is not None:
                self.out.mkdir(parents=True, exist_ok=True)
                p = self.out / f"{target.replace(' ', '_')}-{name}{suffix}"
                p.write_bytes(data)
                saved = str(p)
            last = o.stderr.strip().splitlines()[-1:] if o.stderr.strip() else [""]
            self.findings.append({"target": target, "mutant": name, "how": how,
                                  "hang": o.hang, "rc": o.rc, "signal": o.signal,
                                  "last_line": last[0], "stderr": o.stderr, "saved": saved})
        return bad

    def summary(self) -> dict[str, object]:
        return {
            "mutants": self.mutants, "crashes": self.crashes, "hangs": self.hangs,
            "peak_rss_mib": round(self.peak_rss_mib, 1),
            "targets": {k: {"runs": v.runs, "crashes": v.crashes, "hangs": v.hangs,
                            "exit_codes": v.exit_codes, "peak_rss_mib": round(v.peak_rss_mib, 1),
                            "slowest_s": round(v.slowest_s, 2), "peak_how": v.peak_how[:300],
                            "slowest_how": v.slowest_how[:300]}
                        for k, v in self.targets.items()},
            "distinct_failures": sorted({f"{f['target']}: {f['last_line']}"
                                         for f in self.findings}),
        }

    def print_summary(self, as_json: bool, elapsed_s: float) -> None:
        s = self.summary()
        print(f"mutants tried {self.mutants}, crashes (tracebacks) {self.crashes}, "
              f"hangs {self.hangs}, peak RSS {self.peak_rss_mib:.0f} MiB, {elapsed_s:.0f} s")
        print(f"{'target':22s} {'runs':>6s} {'crashes':>8s} {'hangs':>6s} {'peak MiB':>9s} "
              f"{'slowest s':>9s}  exit codes")
        for k, v in self.targets.items():
            codes = ", ".join(f"{c}: {n}" for c, n in sorted(v.exit_codes.items()))
            print(f"{k:22s} {v.runs:6d} {v.crashes:8d} {v.hangs:6d} {v.peak_rss_mib:9.0f} "
                  f"{v.slowest_s:9.2f}  {codes}")
        for k, v in self.targets.items():
            print(f"  {k}: peak RSS from {v.peak_how[:160]}\n  {k}: slowest: {v.slowest_how[:160]}")
        for line in s["distinct_failures"]:  # type: ignore[attr-defined]
            print(f"  failure: {line}")
        if as_json:
            print(json.dumps(s, sort_keys=True))


def write_findings(findings: Sequence[dict[str, object]], path: Path, title: str) -> None:
    """Append one section per distinct failure (target + last stderr line) to ``path``."""
    seen: set[str] = set()
    lines: list[str] = []
    for f in findings:
        key = f"{f['target']}: {f['last_line']}"
        if key in seen:
            continue
        seen.add(key)
        what = "hang" if f["hang"] else f"crash (rc {f['rc']}, signal {f['signal']})"
        lines += [f"### {title}: {f['target']}: {what}", "",
                  f"- mutation: {f['how']}", f"- input kept: {f['saved'] or '(no --out)'}",
                  "", "```", str(f["stderr"]), "```", ""]
    if lines:
        with path.open("a", encoding="utf-8") as fh:
            fh.write("\n".join(lines) + "\n")


def common_args(ap: argparse.ArgumentParser, mutants: int) -> None:
    """Add the options every fuzzer takes."""
    ap.add_argument("--mutants", type=int, default=mutants, help="mutants to try")
    ap.add_argument("--seed", type=int, default=1, help="random seed (runs are reproducible)")
    ap.add_argument("--timeout", type=float, default=20.0,
                    help="seconds per target and mutant before it counts as a hang")
    ap.add_argument("--out", type=Path, default=None,
                    help="directory for the crashing and hanging inputs")
    ap.add_argument("--exec", action="store_true",
                    help="run each gateway command as a fresh process (slower; default: forked "
                         "from the fuzzer, the gateway imported once)")
    ap.add_argument("--mem-limit-mib", type=float, default=1024.0,
                    help="address space a target may add before its allocations fail")
    ap.add_argument("--findings", type=Path, default=None,
                    help="append each distinct failure to this Markdown file")
    ap.add_argument("--json", action="store_true", help="also print the summary as JSON")


def flip_bits(rng: random.Random, b: bytearray, n: int) -> None:
    """Flip ``n`` random bits of ``b`` in place."""
    for _ in range(n):
        if b:
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)


# ---------------------------------------------------------------------------------------------
# TOML mutations (configs, and the config stored in a recording)
# ---------------------------------------------------------------------------------------------

_NUMERIC = re.compile(r"^\[?\s*[-+]?[0-9]")
#: Numbers a checker may well accept, at the edges of what makes sense.
EXTREME_INTS = ("0", "1", "2", "300", "65535", "4000000", "2147483647")
EXTREME_FLOATS = ("0.0", "1e-9", "5e-324", "1e9", "1e15", "-1e6", "1.7976931348623157e308",
                  "86400.0", "0.0001", "-0.0", "3600.5")
_KEY_LINE = re.compile(r"^(\s*)([A-Za-z0-9_.\"-]+)(\s*=\s*)(.*)$")


def _value_lines(lines: list[str]) -> list[int]:
    return [i for i, s in enumerate(lines) if _KEY_LINE.match(s) and not s.lstrip().startswith("#")]


def _sensor_blocks(lines: list[str]) -> list[tuple[int, int]]:
    """(first, end) line ranges of the ``[[sensors]]`` tables."""
    heads = [i for i, s in enumerate(lines) if s.strip().startswith("[")]
    out = []
    for k, i in enumerate(heads):
        if lines[i].strip() == "[[sensors]]":
            out.append((i, heads[k + 1] if k + 1 < len(heads) else len(lines)))
    return out


def mutate_toml(rng: random.Random, text: str) -> tuple[str, str]:
    """One structure-aware mutation of a TOML config: (new text, what was done).

    The text may come back with ``\\udcXX`` surrogates standing for invalid UTF-8 bytes: encode it
    with ``surrogateescape``.
    """
    lines = text.splitlines()
    vals = _value_lines(lines)
    op = rng.choices(range(12), [10, 3, 2, 2, 2, 2, 2, 1, 2, 2, 1, 8])[0]
    numeric = [i for i in vals if _NUMERIC.match(_KEY_LINE.match(lines[i]).group(4))]  # type: ignore[union-attr]
    if op == 11 and numeric:  # a number replaced by an extreme one of the same kind
        i = rng.choice(numeric)
        m = _KEY_LINE.match(lines[i])
        assert m is not None
        value = m.group(4).split("#")[0].strip()
        is_int = value.lstrip("-+").isdigit()
        h = token = rng.choice(EXTREME_INTS if is_int else EXTREME_FLOATS)
        if value.startswith("["):
            items = value.strip("[]").split(",")
            items[rng.randrange(len(items))] = h
            h = "[" + ",".join(items) + "]"
        lines[i] = f"{m.group(1)}{m.group(2)}{m.group(3)}{h}"
        return "\n".join(lines) + "\n", f"{m.group(2)} = {h} (extreme {token})"
    if op == 0 and vals:  # a value replaced by a hostile one
        i = rng.choice(vals)
        m = _KEY_LINE.match(lines[i])
        assert m is not None
        h = rng.choice(HOSTILE_TOML)
        value = m.group(4)
        if value.startswith("[") and "," in value and rng.random() < 0.5:
            items = value.split("#")[0].strip().strip("[]").split(",")
            items[rng.randrange(len(items))] = h
            h = "[" + ",".join(items) + "]"
        lines[i] = f"{m.group(1)}{m.group(2)}{m.group(3)}{h}"
        how = f"{m.group(2)} = {h[:40]}"
    elif op == 1 and vals:  # a key removed
        i = rng.choice(vals)
        how = f"line removed: {lines[i][:40]}"
        del lines[i]
    elif op == 2 and vals:  # a key given twice
        i = rng.choice(vals)
        lines.insert(i + 1, lines[i])
        how = f"line duplicated: {lines[i][:40]}"
    elif op == 3:  # a table header given twice
        heads = [i for i, s in enumerate(lines) if s.strip().startswith("[")]
        i = rng.choice(heads) if heads else 0
        lines.append(lines[i] if heads else "[vessel]")
        lines.append('name = "again"')
        how = f"table {lines[-2].strip()} again"
    elif op == 4:  # an unknown key or table
        i = rng.choice(vals) if vals else 0
        new = rng.choice(['nosuch = 1', 'Name = "x"', '[nosuch]', 'sensors = 5', '"" = 1',
                          '\u00e9 = 1', 'a.b.c = 1'])
        lines.insert(i + 1, new)
        how = f"inserted {new!r}"
    elif op == 5 and _sensor_blocks(lines):  # a sensor repeated (same name), or many sensors
        first, end = rng.choice(_sensor_blocks(lines))
        n = rng.choice([1, 1, 300])
        block = lines[first:end]
        extra: list[str] = []
        for k in range(n):
            extra += [s.replace('name = "', f'name = "x{k}' if n > 1 else 'name = "', 1)
                      for s in block]
        lines += extra
        how = f"sensor block repeated {n} times"
    elif op == 6 and _sensor_blocks(lines):  # a sensor's table removed
        first, end = rng.choice(_sensor_blocks(lines))
        how = f"sensor block removed: {lines[first + 1][:30] if first + 1 < end else ''}"
        del lines[first:end]
    elif op == 7:  # deep nesting (tomllib recurses)
        depth = rng.choice([100, 1000, 5000])
        key = rng.choice(["lever_arm", "nosuch", "name"])
        i = rng.choice(vals) if vals else 0
        lines.insert(i + 1, f"{key} = " + "[" * depth + "]" * depth)
        how = f"{key} nested {depth} deep"
    elif op == 8:  # bytes
        raw = bytearray(text.encode("utf-8", "surrogateescape"))
        k = rng.randrange(3)
        if k == 0:
            flip_bits(rng, raw, rng.choice([1, 3, 10]))
            how = "bit flips"
        elif k == 1:
            raw.insert(rng.randrange(len(raw) + 1), rng.choice([0x00, 0xFF, 0xC3, 0x7F, 0x0D]))
            how = "a control or invalid UTF-8 byte inserted"
        else:
            del raw[rng.randrange(len(raw) + 1) :]
            how = "truncated"
        return raw.decode("utf-8", "surrogateescape"), how
    elif op == 9:  # the whole file
        k = rng.randrange(4)
        if k == 0:
            return "\ufeff" + text, "byte order mark"
        if k == 1:
            return text.replace("\n", "\r\n"), "CRLF line ends"
        if k == 2:
            return rng.choice(["", "\n", "#", "[", "=", "\x00"]), "nearly empty"
        return text.replace("\n", "\r"), "CR line ends"
    else:  # sections swapped around
        rng.shuffle(lines)
        how = "lines shuffled"
    return "\n".join(lines) + "\n", how


# ---------------------------------------------------------------------------------------------
# A loopback NMEA source for `gateway run` on fuzzed configs
# ---------------------------------------------------------------------------------------------


def nmea_burst() -> bytes:
    """One burst of what the example configs' sensors send (heading, motion, GPS), checksummed."""
    from gateway.sim import encoders as enc

    noon_ns = 1_767_268_800 * 10**9
    return b"".join([
        enc.nmea("HEHDT,123.40,T"), enc.nmea("HEROT,1.5,A"),
        enc.pashr(noon_ns, 123.4, 2.5, -1.0, 0.3),
        b"$GPRMC,204132.00,A,4205.733476,N,08802.041110,W,9.415,21.404,190214,,,D*7C\r\n",
        b"$GPGGA,204132.10,4205.733715,N,08802.040978,W,2,08,1.0,221.921,M,,,3,0138*15\r\n",
        enc.nmea("GPVTG,21.4,T,,M,9.42,N,17.44,K,A"),
        b"$GPZDA,193913.00,07,09,2018,00,00*63\n",
    ])


def serve_nmea(n_ports: int, interval_s: float = 0.02) -> None:
    """Listen on ``n_ports`` ephemeral ports of 127.0.0.1 (printed, one line), and send every
    client :func:`nmea_burst` every ``interval_s`` until it goes away. Runs until killed."""
    import selectors
    import socket

    burst = nmea_burst()
    sel = selectors.DefaultSelector()
    listeners = []
    for _ in range(n_ports):
        s = socket.create_server(("127.0.0.1", 0))
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        listeners.append(s)
    print(" ".join(str(s.getsockname()[1]) for s in listeners), flush=True)
    clients: list[socket.socket] = []
    while True:
        for key, _ in sel.select(timeout=interval_s):
            conn, _addr = key.fileobj.accept()  # type: ignore[union-attr]
            conn.setblocking(False)
            clients.append(conn)
        for c in list(clients):
            try:
                c.send(burst)
            except BlockingIOError:
                pass  # a slow reader: drop this burst
            except OSError:
                c.close()
                clients.remove(c)


def start_nmea_server(n_ports: int) -> tuple[subprocess.Popen[str], list[int]]:
    """:func:`serve_nmea` in its own process (the fuzzer forks: it must stay single-threaded)."""
    p = subprocess.Popen([sys.executable, "-c", f"import _fuzz; _fuzz.serve_nmea({n_ports})"],
                         cwd=Path(__file__).resolve().parent, stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    ports = [int(x) for x in p.stdout.readline().split()]
    if len(ports) != n_ports:
        p.kill()
        raise RuntimeError("the loopback NMEA server did not start")
    return p, ports
