"""Golden tests on canboat's real NMEA 2000 captures, pushed through the CAN path as frames.

Both files are canboat text, one message per line (``TIME,PRIO,PGN,SRC,DST,LEN,BYTES``) with fast
packets already joined (scx20.raw has no header but lines of 29 and 216 bytes; the Furuno turn
carries ``# format=FAST``). Each message is turned back into the CAN frames a bus carries (fast
packets split with :func:`split_fast_packet`, sequence ids counting per identifier), and every
frame goes through ``Nmea2000Driver.feed_can`` and every completed message through ``decode``: the
path of a live CAN sensor. Checked:

- messages per PGN (and per source) equal the lines per PGN, counted by hand with
  ``awk -F, '!/^#/ {n[$3]++} END {for (k in n) print k, n[k]}' FILE`` and written below
  (scx20's 30 lines of PGN 262400 are Actisense's own, beyond 18 bits: not CAN messages);
- the CAN frames the joined messages make (1 + ceil((len - 6) / 7) for a fast packet);
- the driver's counters: nothing lost, nothing malformed;
- decoded values of sample lines, decoded by hand (the line is quoted next to each);
- on the Furuno "wide turn", the physics: the rate of turn integrated over the 219 s equals the
  change of the attitude's yaw and of the course over ground, a full turn to starboard (+360 deg
  and a bit), which pins the sign of 127251 to the gateway's "positive to starboard" and the yaw
  to "clockwise".

The corpus lives outside the repository (``../shared/corpus`` from the repo root); set
``GATEWAY_CORPUS`` to point elsewhere. The tests skip when it is absent.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter, defaultdict

import pytest

from drivers.base import DeviceTime, Heading, Motion, Payload, Position, Velocity, WaterSpeed
from drivers.nmea2000 import FAST_PGNS, Nmea2000Driver, make_id, split_fast_packet
from tests.corpus import CORPUS

CANBOAT = CORPUS / "canboat"

pytestmark = pytest.mark.skipif(
    not CANBOAT.is_dir(),
    reason=f"shared corpus not found at {CANBOAT} (set GATEWAY_CORPUS to the corpus folder)")

#: Lines per PGN, by awk (see the module docstring).
BY_PGN = {
    "scx20.raw": {65280: 264, 126992: 24, 127250: 246, 127251: 265, 127252: 267, 127257: 238,
                  127258: 27, 129025: 262, 129026: 106, 129029: 23, 129539: 27, 129540: 25,
                  130310: 53, 130312: 13, 130314: 13, 130316: 13, 130577: 23, 130578: 106,
                  130842: 263, 130843: 261, 130845: 166, 262400: 30},
    "furuno-130842-wide-turn.raw": {126996: 3, 127251: 6579, 127252: 2411, 127257: 4387,
                                    128259: 1098, 129025: 2852, 129026: 1665, 130842: 2195},
}
#: PGN -> payloads per message in these files (the device sends the fields they need).
DECODED_PGNS = {126992, 127250, 127251, 127252, 127257, 128259, 129025, 129026}


class Run:
    """One file through the driver: per line, the payloads of the message it completed."""

    def __init__(self, name: str) -> None:
        self.driver = Nmea2000Driver()
        self.lines: dict[int, tuple[int, int, float, list[Payload]]] = {}
        self.messages: Counter[int] = Counter()
        self.by_source: Counter[tuple[int, int]] = Counter()
        self.frames = 0
        self.expected_frames = 0
        seq: dict[int, int] = {}
        d = self.driver
        with (CANBOAT / name).open() as fh:
            for lineno, line in enumerate(fh, 1):
                if not line.strip() or line.startswith("#"):
                    continue
                f = line.strip().split(",")
                prio, pgn, src, dst, n = (int(x) for x in f[1:6])
                data = bytes(int(x, 16) for x in f[6:6 + n])
                assert len(data) == n
                if pgn > 0x3FFFF:
                    self.messages[pgn] += 1  # counted, never a CAN frame
                    continue
                cid = make_id(prio, pgn, src, dst)
                if pgn in FAST_PGNS:
                    s = seq.get(cid, 0)
                    seq[cid] = (s + 1) & 7
                    frames = split_fast_packet(data, s)
                    self.expected_frames += 1 + max(0, math.ceil((n - 6) / 7))
                else:
                    frames = [data]
                    self.expected_frames += 1
                t_ns = lineno * 1_000_000  # any increasing frame time
                for fr in frames:
                    self.frames += 1
                    for msg in d.feed_can(cid, fr, t_ns):
                        assert msg.data == data and msg.can_id == cid
                        self.messages[pgn] += 1
                        self.by_source[(pgn, src)] += 1
                        self.lines[lineno] = (pgn, src, _utc_s(f[0]), list(d.decode(msg)))


def _utc_s(stamp: str) -> float:
    # "2026-08-03T04:47:01.329Z": seconds of the day are enough for the physics check.
    hh, mm, ss = stamp[11:23].split(":")
    return int(hh) * 3600 + int(mm) * 60 + float(ss)


_RUNS: dict[str, Run] = {}


def run(name: str) -> Run:
    if name not in _RUNS:
        _RUNS[name] = Run(name)
    return _RUNS[name]


@pytest.mark.parametrize("name", sorted(BY_PGN))
def test_counts_per_pgn(name: str) -> None:
    r = run(name)
    assert dict(r.messages) == BY_PGN[name]
    assert r.frames == r.expected_frames
    c = r.driver.counters
    assert c.frames == sum(n for p, n in BY_PGN[name].items() if p <= 0x3FFFF)
    assert c.resyncs == 0 and c.malformed == 0 and c.out_of_range == 0
    assert r.driver.assembler.stats.lost == 0 and len(r.driver.assembler) == 0
    # Every message of a decoded PGN gave payloads, except 130578 in scx20 (see below).
    assert c.decoded == sum(n for p, n in BY_PGN[name].items() if p in DECODED_PGNS)
    assert c.unknown == sum(n for p, n in BY_PGN[name].items()
                            if p not in DECODED_PGNS and p != 130578 and p <= 0x3FFFF)


def test_scx20_frames_and_values() -> None:
    r = run("scx20.raw")
    # 8186 CAN frames for 2685 messages: e.g. 130845 (216 bytes) takes 1 + ceil(210/7) = 31.
    assert r.frames == 8186
    by_line = r.lines
    # line 4: 2021-01-27T23:33:53.519Z,3,127257,1,255,8,ff,4a,3b,01,00,2a,00,ff
    # yaw 0x3b4a = 15178 -> 1.5178 rad = 86.96353 deg; pitch 1 -> 1e-4 rad = 0.0057296 deg;
    # roll 0x2a = 42 -> 0.0042 rad = 0.2406423 deg.
    pgn, src, _t, (m,) = by_line[4]
    assert (pgn, src) == (127257, 1) and isinstance(m, Motion)
    assert m.heading_deg == pytest.approx(86.963534, abs=1e-6)
    assert m.pitch_deg == pytest.approx(0.0057296, abs=1e-7)
    assert m.roll_deg == pytest.approx(0.2406423, abs=1e-7)
    # line 5: 2021-01-27T23:33:53.520Z,2,127250,1,255,8,ff,4a,3b,ff,7f,7a,f8,fc -> 86.96353 true
    _pgn, _src, _t, (h,) = by_line[5]
    assert isinstance(h, Heading) and not h.magnetic
    assert h.heading_deg == pytest.approx(86.963534, abs=1e-6)
    # line 9: ...,3,127252,1,255,8,ff,fc,ff,ff,ff,ff,ff,ff: heave -4 cm up -> +0.04 m down
    assert by_line[9][3] == [Motion(heave_m=0.04, source="127252@1")]
    # line 12: ...,2,130578,1,255,12,ff,7f,ff,7f,a8,ff,bb,00,ff,7f,22,01: a fast packet of 12
    # bytes in two frames; water-referenced speeds n/a (a compass has no log): no payload.
    assert by_line[12][:2] == (130578, 1) and by_line[12][3] == []
    # line 13: ...,2,129025,1,255,8,ba,cf,74,07,21,d7,41,d6 -> 12.5095866 N, 70.0328159 W
    assert by_line[13][3] == [Position(lat_deg=12.5095866, lon_deg=-70.0328159,
                                       source="129025@1")]
    # 126992 at 2021-01-27T23:33:54.225Z: ff,f0,de,48,e8,d6,90,32 -> day 18654 (2021-01-27),
    # 848353000 x 1e-4 s = 23:33:55.3 UTC.
    times = [p for pgn, _s, _t, ps in by_line.values() if pgn == 126992 for p in ps]
    assert len(times) == 24 and all(isinstance(p, DeviceTime) and p.is_utc for p in times)
    assert times[0] == DeviceTime(t_device_ns=1611790435_300_000_000, source="126992@1")
    # COG/SOG of a ship at anchor off Aruba: SOG below 1 m/s in every message.
    vel = [p for pgn, _s, _t, ps in by_line.values() if pgn == 129026 for p in ps]
    assert len(vel) == 106 and all(isinstance(v, Velocity) and v.sog_m_s is not None
                                   and v.sog_m_s < 1.0 for v in vel)


def test_furuno_wide_turn_values_and_physics() -> None:
    r = run("furuno-130842-wide-turn.raw")
    # Several devices interleaved on one bus, fast packets of two sources among them.
    assert r.by_source[(127251, 27)] == 4384 and r.by_source[(127251, 52)] == 2195
    assert r.by_source[(130842, 52)] == 2195
    assert r.by_source[(126996, 27)] == r.by_source[(126996, 25)] == 1
    by_line = r.lines
    # line 4: 2026-08-03T04:47:01.329Z,3,127257,52,255,8,ff,47,cf,da,fe,5e,02,ff
    # yaw -12473 -> 288.53497 deg; pitch -294 -> -1.684496 deg; roll 606 -> 3.472124 deg.
    pgn, src, _t, (m,) = by_line[4]
    assert (pgn, src) == (127257, 52) and isinstance(m, Motion)
    assert m.heading_deg == pytest.approx(288.534974, abs=1e-6)
    assert m.pitch_deg == pytest.approx(-1.684496, abs=1e-6)
    assert m.roll_deg == pytest.approx(3.472124, abs=1e-6)
    # line 2: ...,3,127251,27,255,8,00,f6,c8,ff,ff,27,02,ff: 0xffffc8f6 = -14090
    # x 3.125e-8 rad/s = -4.403125e-4 rad/s = -0.0252280 deg/s.
    (h,) = by_line[2][3]
    assert isinstance(h, Heading) and h.rot_deg_s == pytest.approx(-0.0252280, abs=1e-7)
    # line 3: ...,2,128259,35,255,8,ff,d8,00,ff,ff,00,ff,ff -> 2.16 m/s through the water
    assert by_line[3][3] == [WaterSpeed(stw_m_s=2.16, source="128259@35")]
    # line 9: ...,3,127252,27,255,8,00,bc,ff,ff,ff,ff,7f,fd: -68 cm (up) -> +0.68 m down
    assert by_line[9][3] == [Motion(heave_m=0.68, source="127252@27")]
    # line 19: ...,2,129026,52,255,8,ff,fc,88,c6,14,01,ff,ff -> 291.20007 deg true, 2.76 m/s
    (v,) = by_line[19][3]
    assert isinstance(v, Velocity) and v.sog_m_s == 2.76
    assert v.cog_deg == pytest.approx(291.200070, abs=1e-6)

    # The turn: integral of the rate of turn = change of yaw = change of COG, all positive.
    series: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for pgn, src, t, ps in sorted(by_line.values(), key=lambda x: x[2]):
        for p in ps:
            if pgn == 127251 and src == 52 and isinstance(p, Heading) and p.rot_deg_s is not None:
                series["rot"].append((t, p.rot_deg_s))
            elif (pgn == 127257 and src == 52 and isinstance(p, Motion)
                  and p.heading_deg is not None):
                series["yaw"].append((t, p.heading_deg))
            elif (pgn == 129026 and src == 25 and isinstance(p, Velocity) and p.cog_deg is not None
                  and p.sog_m_s is not None and p.sog_m_s > 1.0):
                series["cog"].append((t, p.cog_deg))
    rot = series["rot"]
    turned = sum((b[0] - a[0]) * a[1] for a, b in itertools.pairwise(rot))

    def unwrapped_change(s: list[tuple[float, float]]) -> float:
        return sum((b[1] - a[1] + 180) % 360 - 180 for a, b in itertools.pairwise(s))

    yaw_change = unwrapped_change(series["yaw"])
    cog_change = unwrapped_change(series["cog"])
    assert 355 < turned < 380 and 355 < yaw_change < 385 and 355 < cog_change < 385
    assert turned == pytest.approx(yaw_change, rel=0.04)
    assert turned == pytest.approx(cog_change, rel=0.04)
