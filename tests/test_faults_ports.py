"""Faults on the ports (issue 10): `gateway run` as a real process on real virtual serial ports.

``tests/test_e2e_run.py`` already sends printable garbage between sentences, broken checksums,
over-long lines and split writes, unplugs one port once, and SIGKILLs the daemon (with `gateway
inspect` of the salvaged file). This adds, each expectation derived from what was injected:

- binary noise of every byte value, delimiter soup and long bursts; seeded random mutations of
  sentences (some keep a valid checksum: a swapped pair of bytes or fields, a lower-case
  checksum); a device at 10 times its rate; a device that stalls for seconds in the middle of a
  sentence. Every frame the framer's documented rules accept (worked out byte by byte by
  :class:`tests.faults_common.NmeaModel`) is recorded exactly once, byte for byte, in order, and
  nothing else; the counters of ``/gateway/status`` and `gateway inspect` are exactly the model's;
  the stalled sentence is stamped at its first byte; the stall is a silent/recovered pair on
  ``/gateway/events``; the other ports lose nothing meanwhile.
- five unplug/replug cycles of one port (named relative to the config, through its symlink),
  while two others run: they lose nothing, it resumes each time, each gap is on
  ``/gateway/events`` with its length, and the counters say 5.
- SIGKILL while recording, then `gateway replay` of the salvaged file: exit 0, the truncation
  reported, an output file that is complete and reproduces the live run's derived values.

Every recording here is validated against its channels' JSON schemas.
"""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path

import pytest

from gateway.sim.ports import VirtualSerialPort, nmea_sentence
from tests.faults_common import (
    NmeaModel,
    Talker,
    gateway,
    inspect_events,
    inspect_sensors,
    nmea_config,
    read_recording,
    run_cli,
    validate_schemas,
    write_all,
)

pytestmark = pytest.mark.timeout(120)

SEC = 1_000_000_000

#: the counters compared with the model, as /gateway/status names them
COUNTERS = ("frames", "bytes", "decoded", "checksum_errors", "missing_checksum", "resyncs",
            "garbage_bytes", "too_long", "malformed", "unknown", "out_of_range", "by_kind")


# ---------------------------------------------------------------------------------------------
# Streams
# ---------------------------------------------------------------------------------------------


#: every byte but the three that end or start a candidate ('$', '!', '\n')
LINE_NOISE = bytes(b for b in range(256) if b not in b"$!\n")


def noisy_stream(rng: random.Random, n: int, rate_hz: float) -> list[tuple[float, bytes]]:
    """HDT at ``rate_hz`` with bursts of noise between sentences: binary (every byte value,
    delimiters included), delimiter soup, and bursts longer than a sentence may be."""
    out = []
    for i in range(n):
        t = (i + 1) / rate_hz
        out.append((t, nmea_sentence(f"HEHDT,{i * 0.01:.2f},T")))
        r = rng.random()
        if r < 0.08:
            out.append((t, rng.randbytes(rng.randint(1, 64))))
        elif r < 0.12:
            out.append((t, bytes(rng.choice(b"$!*\r\n,.0123456789ABCDEFGP")
                                 for _ in range(rng.randint(1, 40)))))
        elif r < 0.14:
            out.append((t, rng.randbytes(rng.randint(130, 400))))
        elif r < 0.16:  # a start character, then more than max_length bytes without a delimiter
            tail = bytes(rng.choice(LINE_NOISE) for _ in range(rng.randint(130, 300)))
            out.append((t, b"$" + tail + rng.choice((b"\r\n", b""))))
    return out


def _bodies(rng: random.Random, i: int) -> str:
    kn = rng.uniform(0, 15)
    return [
        f"HEHDT,{rng.uniform(0, 359.99):.2f},T",
        f"HEROT,{rng.uniform(-300, 300):.1f},A",
        f"GPVTG,{rng.uniform(0, 359.9):.2f},T,,M,{kn:.3f},N,{kn * 1.852:.3f},K,D",
        f"GPRMC,1200{i % 60:02d}.00,A,6325.0000,N,01024.0000,E,{kn:.3f},"
        f"{rng.uniform(0, 359.9):.2f},131226,,,D",
        f"GPZDA,1200{i % 60:02d}.00,13,12,2026,00,00",
        f"PASHR,1200{i % 60:02d}.000,{rng.uniform(0, 359.99):.2f},T,{rng.uniform(-20, 20):+.2f},"
        f"{rng.uniform(-10, 10):+.2f},{rng.uniform(-3, 3):+.3f},0.010,0.010,0.050,1,1",
    ][i % 6]


def mutate(rng: random.Random, s: bytes) -> bytes:
    """One seeded mutation of a sentence (or of an already mutated one). Some keep the checksum
    valid (swapping two body bytes or two fields keeps the XOR; the checksum's hex digits may be
    lower case), most do not."""
    b = bytearray(s)
    star = s.rfind(b"*")
    whole = star >= 3 and s.endswith(b"\r\n") and len(s) == star + 5 and \
        all(c in b"0123456789ABCDEFabcdef" for c in s[star + 1:star + 3])
    ops = list(range(10)) if whole else [0, 1, 3, 4, 6, 9]
    op = rng.choice(ops)
    i = rng.randrange(1, len(b)) if len(b) > 1 else 0
    if op == 0:
        b[i] ^= 1 << rng.randrange(8)  # a bit flipped on the line
    elif op == 1:
        b[i] = rng.randrange(256)
    elif op == 2:  # two neighbouring body bytes swapped: same XOR
        j = rng.randrange(1, star - 1)
        b[j], b[j + 1] = b[j + 1], b[j]
    elif op == 3:
        del b[i]
    elif op == 4:
        b.insert(i, rng.randrange(256))
    elif op == 5:  # lower-case checksum digits: still valid
        b[star + 1:star + 3] = b[star + 1:star + 3].lower()
    elif op == 6:  # cut short (the next sentence's '$' ends it)
        del b[max(1, i):]
    elif op == 7:  # two fields swapped: same bytes, same XOR
        fields = bytes(b[1:star]).split(b",")
        j, k = rng.sample(range(len(fields)), 2)
        fields[j], fields[k] = fields[k], fields[j]
        b[1:star] = b",".join(fields)
    elif op == 8:  # a wrong checksum
        b[star + 1:star + 3] = f"{(int(b[star + 1:star + 3], 16) + 1) % 256:02X}".encode()
    else:  # sent twice
        b += s
    return bytes(b)


def mutant_stream(rng: random.Random, n: int, rate_hz: float
                  ) -> tuple[list[tuple[float, bytes]], set[bytes]]:
    """Sentences at ``rate_hz``, 35 % of them mutated one to three times; also the originals."""
    out = []
    originals = set()
    for i in range(n):
        s = nmea_sentence(_bodies(rng, i))
        originals.add(s)
        if rng.random() < 0.35:
            for _ in range(rng.choice((1, 1, 1, 2, 3))):
                s = mutate(rng, s)
        out.append(((i + 1) / rate_hz, s))
    return out, originals


def fast_stream(n: int, rate_hz: float, burst: int) -> list[tuple[float, bytes]]:
    """PASHR at ``rate_hz`` (10 times a 100 Hz MRU), ``burst`` sentences per write."""
    out = []
    for k in range(0, n, burst):
        chunk = b"".join(
            nmea_sentence(f"PASHR,{120000 + i // 1000:06d}.{i % 1000:03d},{i % 36000 / 100:.2f},T,"
                          f"{(i % 400 - 200) / 10:+.2f},{(i % 200 - 100) / 10:+.2f},"
                          f"{(i % 600 - 300) / 100:+.3f},0.010,0.010,0.050,1,1")
            for i in range(k, min(n, k + burst)))
        out.append(((k + burst) / rate_hz, chunk))
    return out


def stalling_stream(rate_hz: float, n: int, stall_at: int, stall_s: float
                    ) -> tuple[list[tuple[float, bytes]], bytes]:
    """HDT at ``rate_hz``; sentence ``stall_at`` is sent as its first half, then nothing for
    ``stall_s``, then its second half, and the stream goes on."""
    out = []
    t = 0.0
    stalled = b""
    for i in range(n):
        t += 1 / rate_hz
        s = nmea_sentence(f"HEHDT,{i:.2f},T")
        if i == stall_at:
            half = len(s) // 2
            out += [(t, s[:half]), (t + stall_s, s[half:])]
            t += stall_s
            stalled = s
        else:
            out.append((t, s))
    return out, stalled


# ---------------------------------------------------------------------------------------------


def test_noise_mutations_flood_and_stall_on_four_ports(tmp_path: Path) -> None:
    rng = random.Random(20261210)
    rate, dur = 40.0, 5.0
    stall_rate, stall_at, stall_s = 10.0, 10, 3.0
    mutants, originals = mutant_stream(rng, int(rate * dur), rate)
    streams = {
        "noisy": noisy_stream(rng, int(rate * dur), rate),
        "mutant": mutants,
        "fast": fast_stream(int(1000 * dur), 1000.0, 10),
    }
    streams["staller"], stalled = stalling_stream(stall_rate, 20, stall_at, stall_s)
    models = {}
    for name, chunks in streams.items():
        m = models[name] = NmeaModel()
        for _t, data in chunks:
            m.feed(data)
    # the injection does what it is for, else the test would prove little
    n = {k: m.counters() for k, m in models.items()}
    assert n["noisy"]["garbage_bytes"] and n["noisy"]["too_long"] and n["noisy"]["malformed"]
    assert sum(s not in originals for _t, s in mutants) > 40
    assert n["mutant"]["checksum_errors"] > 10 and n["mutant"]["malformed"]
    still_valid = [f for f in models["mutant"].frames if f not in originals]
    assert len(still_valid) >= 3  # mutated, checksum still right: must be recorded
    assert n["fast"]["frames"] == 5000 and n["staller"]["frames"] == 20

    ports = {k: VirtualSerialPort(tmp_path / f"dev-{k}", 115200) for k in streams}
    for p in ports.values():
        p.plug()
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(nmea_config(
        {"noisy": (ports["noisy"], "baudrate = 38400\n"),
         "mutant": (ports["mutant"], "baudrate = 38400\n"),
         "fast": (ports["fast"], "baudrate = 115200\nexpected_interval = 0.01\n"),
         "staller": (ports["staller"], "baudrate = 9600\nexpected_interval = 0.1\n")},
        '[record]\ndir = "rec"\nflush_interval = 0.2\n[status]\ninterval = 0.25\n'))
    try:
        with gateway(cfg) as gw:
            gw.wait_connected(4)
            t0 = time.monotonic() + 0.3
            talkers = {k: Talker(ports[k], streams[k], t0) for k in streams}
            for th in talkers.values():
                th.start()
            for th in talkers.values():
                th.join(timeout=60)
                assert not th.is_alive() and th.error is None, th.error
            time.sleep(0.8)
            gw.stop()
            log = gw.text()
    finally:
        for p in ports.values():
            p.unplug()
    assert "Traceback" not in log, log

    files = sorted((tmp_path / "rec").glob("*.mcap"))
    rec = read_recording(files)
    assert not rec.truncated
    final = rec.statuses[-1]
    for name, m in models.items():
        # every accepted frame exactly once, byte for byte, in order; nothing else
        assert rec.raw.get(name, []) == m.frames, name
        st = final["sensors"][name]  # type: ignore[index]
        want = m.counters()
        assert {k: st[k] for k in COUNTERS} == {k: want[k] for k in COUNTERS}, name
        assert st["reconnects"] == 0 and st["gaps"] == 0 and st["connected"], name
        decoded = sum(len(v) for t, v in rec.topics.items() if t.startswith(f"/{name}/"))
        assert decoded == m.payloads(), name
    recorder = final["recorder"]
    assert recorder["dropped"] == 0 and recorder["write_errors"] == 0  # type: ignore[index]
    for sub, s in final["bus"]["records"].items():  # type: ignore[index]
        assert s["dropped"] == 0, sub

    # `gateway inspect` shows the same counters
    _out, table = inspect_sensors(files)
    for name, m in models.items():
        want = m.counters()
        for k in ("frames", "bytes", "checksum_errors", "resyncs", "garbage_bytes", "too_long",
                  "malformed", "unknown", "decoded"):
            assert table[name][k] == str(want[k]), (name, k, table[name])

    # the stalled sentence: recorded once, stamped at its first byte (3 s before its end)
    sent_ns = talkers["staller"].sent_wall_ns
    times = rec.raw_times["staller"]
    k = rec.raw["staller"].index(stalled)
    first_half_ns = sent_ns[stall_at]
    assert abs(times[k] - first_half_ns) < 0.25 * SEC, (times[k] - first_half_ns) / SEC
    assert times[k + 1] - times[k] > (stall_s - 0.2) * SEC
    assert times[k] - times[k - 1] < 0.5 * SEC
    # the stall is one silent/recovered pair; nobody else went silent while data flowed (all
    # do after the end, before the SIGTERM)
    for name in models:
        first, last = rec.raw_times[name][0], rec.raw_times[name][-1]
        kinds = [(t, e["kind"]) for t, e in rec.events if e.get("sensor") == name and
                 e["kind"] in ("silent", "recovered") and first < t < last]
        if name != "staller":
            assert kinds == [], (name, kinds)
            continue
        assert [kd for _t, kd in kinds] == ["silent", "recovered"], kinds
        timeout_ns = 0.5 * SEC  # max(silence_factor 3 x 0.1 s, 0.5 s)
        assert times[k - 1] + timeout_ns < kinds[0][0] < times[k - 1] + timeout_ns + 1.0 * SEC
        assert kinds[1][0] > first_half_ns + (stall_s - 0.2) * SEC

    assert validate_schemas(files) > 10_000


def test_five_unplug_replug_cycles_while_others_run(tmp_path: Path) -> None:
    """The GPS's port goes away 5 times for 0.4 s (a new pty behind the same link each time,
    named relative to the config file); the gyro and the MRU lose nothing; the GPS is read again
    within a second each time and loses nothing once it is; each gap is on /gateway/events."""
    (tmp_path / "dev").mkdir()
    gyro = VirtualSerialPort(tmp_path / "dev" / "gyro", 38400)
    mru = VirtualSerialPort(tmp_path / "dev" / "mru", 115200)
    gps = VirtualSerialPort(tmp_path / "dev" / "gps", 115200)
    for p in (gyro, mru, gps):
        p.plug()
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(nmea_config(
        {"gyro": (gyro, ""), "mru": (mru, ""), "gps": ("dev/gps", "baudrate = 115200\n")},
        '[record]\ndir = "rec"\nflush_interval = 0.2\n[status]\ninterval = 0.25\n'))
    up_s, down_s, cycles = 1.2, 0.4, 5
    sent: dict[str, list[tuple[int, bytes, bool]]] = {"gyro": [], "mru": [], "gps": []}
    plugs: list[tuple[int, int]] = []  # (unplug, replug) wall ns
    ttys = [gps.slave_name]
    squatters: list[tuple[int, int]] = []
    try:
        with gateway(cfg) as gw:
            gw.wait_connected(3)
            t0 = time.monotonic()
            i = 0
            for c in range(cycles + 1):
                t_unplug = t0 + up_s + c * (up_s + down_s)
                while time.monotonic() < (t_unplug if c < cycles else t0 + cycles *
                                          (up_s + down_s) + up_s):
                    now = time.time_ns()
                    for name, port, body in (("gyro", gyro, f"HEHDT,{i * 0.01:.2f},T"),
                                             ("mru", mru, f"PASHR,120000.{i:03d},{i * 0.01:.2f},"
                                              "T,+0.50,-0.20,+0.100,0.010,0.010,0.050,1,1"),
                                             ("gps", gps, f"GPHDT,{i * 0.01:.2f},T")):
                        s = nmea_sentence(body)
                        if name == "gps":
                            sent[name].append((now, s, port.write(s) == len(s)))
                        else:
                            write_all(port, s)
                            sent[name].append((now, s, True))
                    i += 1
                    time.sleep(0.025)
                if c == cycles:
                    break
                u = time.time_ns()
                old = gps.slave_name
                gps.unplug()
                # Take the freed /dev/pts/N (once the gateway has closed it too) and keep it, as
                # a USB adapter often comes back as another ttyUSBn: each replug is a new tty
                # behind the same link.
                t_plug = time.monotonic() + down_s
                tried: list[tuple[int, int]] = []
                while time.monotonic() < t_plug:
                    if not any(os.ttyname(sl) == old for _m, sl in squatters):
                        tried.append(os.openpty())
                        if os.ttyname(tried[-1][1]) == old:
                            squatters.append(tried.pop())
                    time.sleep(0.02)
                for fds in tried:
                    for fd in fds:
                        os.close(fd)
                gps.plug()
                plugs.append((u, time.time_ns()))
                ttys.append(gps.slave_name)
            time.sleep(0.5)
            gw.stop()
    finally:
        for p in (gyro, mru, gps):
            p.unplug()
        for fds in squatters:
            for fd in fds:
                os.close(fd)
    assert len(set(ttys)) == cycles + 1, ttys

    files = sorted((tmp_path / "rec").glob("*.mcap"))
    rec = read_recording(files)
    for name in ("gyro", "mru"):
        assert rec.raw[name] == [s for _t, s, _ok in sent[name]], name  # lost nothing
    got = rec.raw["gps"]
    assert len(set(got)) == len(got)  # no duplicates
    sent_gps = [(t, s) for t, s, ok in sent["gps"] if ok]
    assert got == [s for _t, s in sent_gps if s in set(got)]  # in order, nothing invented
    assert not {s for _t, s, ok in sent["gps"] if not ok} & set(got)
    gotset = set(got)
    bounds = [(0, plugs[0][0])] + [(plugs[c][1], plugs[c + 1][0] if c + 1 < cycles else
                                    time.time_ns()) for c in range(cycles)]
    for c, (a, b) in enumerate(bounds):
        period = [(t, s) for t, s in sent_gps if a <= t < b - 0.1 * SEC]
        first = next((t for t, s in period if s in gotset), None)
        assert first is not None, f"period {c}: nothing read"
        if c > 0:
            assert first - a < 1.0 * SEC, f"period {c}: read again only after {(first - a) / SEC}"
        lost = [s for t, s in period if t >= first and s not in gotset]
        assert not lost, f"period {c}: {len(lost)} lost once reading"
    ev = [(t, e) for t, e in rec.events if e.get("sensor") == "gps" and
          e["kind"] in ("disconnected", "reconnected")]
    assert [e["kind"] for _t, e in ev] == ["disconnected", "reconnected"] * cycles, ev
    for c, (u, r) in enumerate(plugs):
        t_dis, _d = ev[2 * c]
        t_re, e_re = ev[2 * c + 1]
        assert u - 0.05 * SEC < t_dis < u + 0.5 * SEC, c
        assert r - 0.05 * SEC < t_re < r + 1.0 * SEC, c
        assert down_s - 0.1 < float(e_re["gap_s"]) < down_s + 1.0, (c, e_re)  # type: ignore[arg-type]
        assert abs(float(e_re["gap_s"]) - (t_re - t_dis) / SEC) < 0.01  # type: ignore[arg-type]
    assert not [e for _t, e in rec.events if e.get("sensor") in ("gyro", "mru") and
                e["kind"] in ("disconnected", "reconnected")]
    final = rec.statuses[-1]["sensors"]
    assert final["gps"]["reconnects"] == cycles and final["gps"]["gaps"] == cycles  # type: ignore[index]
    assert final["gps"]["frames"] == len(got) and final["gps"]["connected"]  # type: ignore[index]
    for name in ("gyro", "mru"):
        assert final[name]["reconnects"] == 0 and final[name]["gaps"] == 0  # type: ignore[index]
    out, table = inspect_sensors(files)
    assert table["gps"]["reconnects"] == str(cycles) and table["gps"]["gaps"] == str(cycles)
    events = inspect_events(out)
    assert events["disconnected"] == cycles and events["reconnected"] == cycles, out
    assert validate_schemas(files) > 1000


def test_sigkill_then_replay_the_salvaged_file(tmp_path: Path) -> None:
    """SIGKILL while recording with synchronisation on: the file holds everything sent up to a
    second before the kill; `gateway replay` of it exits 0, says it was truncated, and writes a
    complete file whose derived values are the live run's."""
    gyro = VirtualSerialPort(tmp_path / "gyro", 38400)
    gps = VirtualSerialPort(tmp_path / "gps", 115200)
    gyro.plug()
    gps.plug()
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(nmea_config(
        {"gyro": (gyro, "latency = 0.01\n"), "gps": (gps, "lever_arm = [2.0, 0.5, -8.0]\n")},
        '[sync]\nheading = "gyro"\nvelocity = "gps"\n'
        '[record]\ndir = "rec"\nflush_interval = 0.2\n[status]\ninterval = 0.5\n'))
    sent: dict[str, list[tuple[float, bytes]]] = {"gyro": [], "gps": []}
    try:
        with gateway(cfg) as gw:
            gw.wait_connected(2)
            t_end = time.monotonic() + 4.0
            i = 0
            while time.monotonic() < t_end:
                hdg = (40.0 + i * 0.5) % 360  # a steady turn
                for s in (nmea_sentence(f"HEHDT,{hdg:.2f},T"),
                          nmea_sentence(f"HEROT,{0.5 * 20 * 60:.1f},A")):
                    write_all(gyro, s)
                    sent["gyro"].append((time.monotonic(), s))
                if i % 4 == 0:  # a GPS epoch every 0.2 s
                    cog = (hdg + 3.0) % 360
                    t_gps = i // 4 * 0.2
                    hhmmss = f"12{int(t_gps // 60):02d}{t_gps % 60:05.2f}"
                    for s in (nmea_sentence(f"GPVTG,{cog:.2f},T,,M,8.000,N,14.816,K,D"),
                              nmea_sentence(f"GPRMC,{hhmmss},A,6325.0000,N,01024.0000,E,8.000,"
                                            f"{cog:.2f},131226,,,D")):
                        write_all(gps, s)
                        sent["gps"].append((time.monotonic(), s))
                i += 1
                time.sleep(0.05)
            t_kill = time.monotonic()
            gw.proc.send_signal(signal.SIGKILL)
            assert gw.proc.wait(timeout=10) == -signal.SIGKILL
    finally:
        gyro.unplug()
        gps.unplug()

    files = sorted((tmp_path / "rec").glob("*.mcap"))
    assert len(files) == 1
    live = read_recording(files)
    assert live.truncated  # no summary: salvaged
    for name, msgs in sent.items():
        got = live.raw[name]
        assert got == [s for _t, s in msgs][: len(got)], name  # a prefix: nothing else, in order
        must = [s for t, s in msgs if t < t_kill - 1.0]
        assert len(got) >= len(must), (name, len(got), len(must))
    live_derived = {t: v for t, v in live.topics.items() if t.startswith("/nav/")}
    assert len(live_derived.get("/nav/body_velocity", [])) >= 10, live_derived.keys()

    out = tmp_path / "replayed.mcap"
    r = run_cli("replay", str(files[0]), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "truncated:" in r.stderr and files[0].name in r.stderr, r.stderr
    rep = read_recording([out])
    assert not rep.truncated  # the replay's own output is a complete file
    assert rep.topics.get("/nav/body_velocity"), rep.topics.keys()
    for topic, msgs in live_derived.items():
        got = {m.publish_time_ns: m.message for m in rep.topics.get(topic, [])}
        # every live value that made it into the file is reproduced exactly
        missing = [m.publish_time_ns for m in msgs if got.get(m.publish_time_ns) != m.message]
        assert not missing, (topic, len(missing), len(msgs))
    assert validate_schemas(files) > 200
    assert validate_schemas([out]) >= len(rep.topics["/nav/body_velocity"])
