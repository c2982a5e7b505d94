"""Golden tests on real device captures: gpsd's test logs, read in place from the shared corpus.

Every non-comment line of each log goes through the nmea0183 driver (whole, byte by byte and in
random chunks). Checked, the gpsd way (a capture paired with its expected output):

- per-type counts, computed by hand with
  ``grep -v '^#' F | awk -F'[,*]' '{k=substr($1,4); if (substr($1,2,1)=="P") k=substr($1,2);
  n[k]++} END {for (k in n) print k, n[k]}'`` and written literally below;
- ``tests/drivers/golden/<log>.json``: the counters and per-kind outcomes (decoded / empty /
  unknown ...). They were generated once by running this module as a script
  (``python -m tests.drivers.test_gpsd_corpus``) and then checked by hand against the awk counts
  and the logs (e.g. hemi.log: 211 of 215 HDT are ``$GPHDT,,T*1B``); regenerate only for a
  deliberate change, and review the diff;
- decoded values of sample sentences of each file, worked out by hand, with the source line.

The corpus lives outside the repository (``../shared/corpus`` from the repo root); set
``GATEWAY_CORPUS`` to point elsewhere. The tests skip when it is absent.
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.base import Counters, DeviceTime, Frame, Heading, Motion, Payload, Position, Velocity
from drivers.nmea0183 import make_driver
from tests.corpus import CORPUS

GPSD = CORPUS / "gpsd"
GOLDEN = Path(__file__).resolve().parent / "golden"
LOGS = ["hemi.log", "pypilot.log", "rst39.log", "saab-r4.log"]

pytestmark = pytest.mark.skipif(
    not GPSD.is_dir(),
    reason=f"shared corpus not found at {GPSD} (set GATEWAY_CORPUS to the corpus folder)")

# Per-type counts by awk (see the module docstring); "" counts blank lines.
BY_TYPE = {
    "hemi.log": {"HDT": 215, "GGA": 215, "VTG": 215, "ZDA": 108},
    "pypilot.log": {"XDR": 15, "HDM": 7, "ROT": 7},
    "rst39.log": {"PASHR": 100, "GGA": 40, "RMC": 4, "HDT": 4, "ZDA": 4},
    "saab-r4.log": {"VDM": 2, "VDO": 12, "PFEC,AIcmd": 12, "ZDA": 12, "GLL": 12, "GGA": 12,
                    "VTG": 12, "RMC": 12, "DTM": 12, "HDT": 12, "ROT": 12, "": 1},
}


def device_bytes(name: str) -> bytes:
    """The log without gpsd's '#' comment lines: what the device sent."""
    raw = (GPSD / name).read_bytes()
    return b"".join(line for line in raw.splitlines(keepends=True) if not line.startswith(b"#"))


def run(name: str, cuts: list[int] | None = None) -> tuple[Counters, list[Frame],
                                                           list[list[Payload]]]:
    data = device_bytes(name)
    d = make_driver({})
    frames: list[Frame] = []
    if cuts is None:
        frames = d.feed(data, 0)
    else:
        bounds = [0, *sorted(set(cuts)), len(data)]
        for a, b in itertools.pairwise(bounds):
            frames += d.feed(data[a:b], a)
    payloads = [list(d.decode(f)) for f in frames]
    return d.counters, frames, payloads


def golden_record(name: str) -> dict[str, object]:
    """What the golden file holds: counters and, per kind, how its frames ended."""
    d = make_driver({})
    counters = d.counters
    outcomes: dict[str, dict[str, int]] = {}
    for f in d.feed(device_bytes(name), 0):
        before, kinds_before = counters.as_dict(), dict(counters.by_kind)
        p = d.decode(f)
        after = counters.as_dict()
        kinds = [k for k, v in counters.by_kind.items() if v != kinds_before.get(k, 0)]
        how = next((k for k in ("decoded", "unknown", "malformed", "out_of_range")
                    if after[k] != before[k]), "empty")
        assert bool(p) == (how == "decoded")
        per = outcomes.setdefault(kinds[0], {})
        per[how] = per.get(how, 0) + 1
    c = counters.as_dict()
    by_kind = c.pop("by_kind")
    return {"source": f"gpsd/{name}", "counters": c, "by_kind": by_kind,
            "outcomes": {k: outcomes[k] for k in sorted(outcomes)}}


def line_of(name: str, text: str) -> bytes:
    """The sample line, asserted to be in the capture."""
    for line in device_bytes(name).splitlines(keepends=True):
        if line.rstrip(b"\r\n") == text.encode():
            return line
    raise AssertionError(f"{text!r} is not a line of {name}")


def decode_line(name: str, text: str) -> list[Payload]:
    d = make_driver({})
    (frame,) = d.feed(line_of(name, text), 0)
    return list(d.decode(frame))


# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", LOGS)
def test_every_line_decoded_or_counted(name: str) -> None:
    c, frames, _ = run(name)
    lines = device_bytes(name).splitlines()
    sentences = [ln for ln in lines if ln.strip()]
    blank = len(lines) - len(sentences)
    assert blank == BY_TYPE[name].get("", 0)
    # framer: every sentence line is a frame or exactly one rejection; blank lines are garbage
    rejected = c.checksum_errors + c.missing_checksum + c.too_long + c.malformed
    assert c.frames + rejected == len(sentences) == len(frames)
    assert c.garbage_bytes == blank and c.resyncs == blank
    # decoder: per-type counts as counted by awk, and one outcome per frame
    assert c.by_kind == {k: v for k, v in BY_TYPE[name].items() if k}
    assert sum(c.by_kind.values()) == c.frames
    assert c.bytes == len(device_bytes(name))


@pytest.mark.parametrize("name", LOGS)
def test_golden_file(name: str) -> None:
    expected = json.loads((GOLDEN / f"{Path(name).stem}.json").read_text())
    assert golden_record(name) == expected


@pytest.mark.parametrize("name", LOGS)
def test_byte_by_byte_same_as_whole(name: str) -> None:
    data = device_bytes(name)
    c_whole, f_whole, p_whole = run(name)
    c_bytes, f_bytes, p_bytes = run(name, list(range(1, len(data))))
    assert c_bytes == c_whole and p_bytes == p_whole
    assert [f.data for f in f_bytes] == [f.data for f in f_whole]
    # chunk a starts at byte a and is stamped a: each frame carries its first byte's offset
    offsets, pos = [], 0
    for f in f_whole:
        pos = data.index(f.data, pos)
        offsets.append(pos)
        pos += len(f.data)
    assert [f.t_rx_mono_ns for f in f_bytes] == offsets


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(LOGS), st.lists(st.integers(min_value=1, max_value=19_000), max_size=80))
def test_random_chunks_same_as_whole(name: str, cuts: list[int]) -> None:
    n = len(device_bytes(name))
    c_whole, f_whole, p_whole = run(name)
    c_cut, f_cut, p_cut = run(name, [x for x in cuts if x < n])
    assert c_cut == c_whole and p_cut == p_whole
    assert [f.data for f in f_cut] == [f.data for f in f_whole]


# --- hand-checked values, sample sentences per capture -----------------------------------------


def test_hemi_values() -> None:
    # $GPZDA,193913.00,07,09,2018,00,00*63 -> 2018-09-07T19:39:13Z: 17781 days * 86400 + 70753 s
    assert decode_line("hemi.log", "$GPZDA,193913.00,07,09,2018,00,00*63") == [
        DeviceTime(t_device_ns=1_536_349_153_000_000_000, source="GPZDA")]
    # $GPHDT,274.07,T*03 (the first HDT after the fix)
    assert decode_line("hemi.log", "$GPHDT,274.07,T*03") == [
        Heading(heading_deg=274.07, source="GPHDT")]
    # $GPGGA,194050.00,4221.8237733,N,07101.9411707,W,1,00,3.3,10.835,M,-33.320,M,,*62
    # lat 42 + 21.8237733/60 = 42.363729555; lon -(71 + 1.9411707/60) = -71.032352845
    assert decode_line(
        "hemi.log",
        "$GPGGA,194050.00,4221.8237733,N,07101.9411707,W,1,00,3.3,10.835,M,-33.320,M,,*62",
    ) == [Position(lat_deg=42.363729555, lon_deg=-71.032352845, alt_m=10.835, fix_quality=1,
                   n_sat=0, hdop=3.3, source="GPGGA")]
    # $GPVTG,196.33,T,210.95,M,0.03,N,0.06,K,A*27: 0.03 kn and 0.06 km/h tie on digits -> knots,
    # 0.03 * 1852 / 3600 = 0.0154333... m/s
    assert decode_line("hemi.log", "$GPVTG,196.33,T,210.95,M,0.03,N,0.06,K,A*27") == [
        Velocity(sog_m_s=0.015433333333333334, cog_deg=196.33, source="GPVTG")]
    # $GPVTG,330.63,T,345.26,M,0.00,N,0.00,K,A*20: standing still, a course all the same
    assert decode_line("hemi.log", "$GPVTG,330.63,T,345.26,M,0.00,N,0.00,K,A*20") == [
        Velocity(sog_m_s=0.0, cog_deg=330.63, source="GPVTG")]
    # before the fix: well formed, nothing decoded, no error
    assert decode_line("hemi.log", "$GPGGA,,,,,,0,,,,M,,M,,*66") == []


def test_pypilot_values() -> None:
    # $APXDR,A,0.135,D,PTCH*7C and $APXDR,A,3.861,D,ROLL*65: XDR convention = gateway convention
    assert decode_line("pypilot.log", "$APXDR,A,0.135,D,PTCH*7C") == [
        Motion(pitch_deg=0.135, source="APXDR")]
    assert decode_line("pypilot.log", "$APXDR,A,3.861,D,ROLL*65") == [
        Motion(roll_deg=3.861, source="APXDR")]
    # $APHDM,218.634,M*39: magnetic
    assert decode_line("pypilot.log", "$APHDM,218.634,M*39") == [
        Heading(heading_deg=218.634, magnetic=True, source="APHDM")]
    # $APROT,-0.007,A*1D: -0.007 deg/min / 60 = -0.000116666... deg/s (to port)
    assert decode_line("pypilot.log", "$APROT,-0.007,A*1D") == [
        Heading(rot_deg_s=-0.00011666666666666667, source="APROT")]


def test_rst39_values() -> None:
    # $PASHR,204133.160,028.29,T,-00.12,-00.77,-00.93,... : roll -0.12, pitch -0.77 as sent,
    # heave -0.93 m (positive up assumed) -> +0.93 m positive down
    assert decode_line(
        "rst39.log",
        "$PASHR,204133.160,028.29,T,-00.12,-00.77,-00.93,0.152,0.080,0.598,1,0*0E",
    ) == [Motion(heave_m=0.93, roll_deg=-0.12, pitch_deg=-0.77, heading_deg=28.29, source="PASHR"),
          Heading(heading_deg=28.29, source="PASHR")]
    # $GPRMC,204133.00,A,4205.735585,N,08802.039368,W,8.904,41.865,190214,,,D*75
    # 2014-02-19T20:41:33Z = 1392842493 s; lat 42 + 5.735585/60; lon -(88 + 2.039368/60);
    # 8.904 kn * 1852/3600 = 4.580613333... m/s
    assert decode_line(
        "rst39.log",
        "$GPRMC,204133.00,A,4205.735585,N,08802.039368,W,8.904,41.865,190214,,,D*75",
    ) == [DeviceTime(t_device_ns=1_392_842_493_000_000_000, source="GPRMC"),
          Position(lat_deg=42.095593083333334, lon_deg=-88.03398946666667, source="GPRMC"),
          Velocity(sog_m_s=4.580613333333333, cog_deg=41.865, source="GPRMC")]
    # $GPZDA,204133.000,19,02,2014,,*5C: the same second as that RMC
    assert decode_line("rst39.log", "$GPZDA,204133.000,19,02,2014,,*5C") == [
        DeviceTime(t_device_ns=1_392_842_493_000_000_000, source="GPZDA")]
    # $GPGGA,204133.10,4205.735766,N,08802.039145,W,2,09,0.9,221.871,M,,,4,0138*14
    assert decode_line(
        "rst39.log",
        "$GPGGA,204133.10,4205.735766,N,08802.039145,W,2,09,0.9,221.871,M,,,4,0138*14",
    ) == [Position(lat_deg=42.0955961, lon_deg=-88.03398575, alt_m=221.871, fix_quality=2,
                   n_sat=9, hdop=0.9, source="GPGGA")]
    # $GPHDT,25.50,T*37 agrees with the PASHR of the same epoch (025.50)
    assert decode_line("rst39.log", "$GPHDT,25.50,T*37") == [
        Heading(heading_deg=25.5, source="GPHDT")]


def test_saab_values() -> None:
    # $GPRMC,130711.00,A,5012.790800,N,00806.879600,W,0.5,3.0,010611,,A*6A
    # 2011-06-01T13:07:11Z = 1306933631 s; 50 + 12.7908/60 = 50.21318; -(8 + 6.8796/60) = -8.11466
    assert decode_line(
        "saab-r4.log",
        "$GPRMC,130711.00,A,5012.790800,N,00806.879600,W,0.5,3.0,010611,,A*6A",
    ) == [DeviceTime(t_device_ns=1_306_933_631_000_000_000, source="GPRMC"),
          Position(lat_deg=50.21318, lon_deg=-8.11466, source="GPRMC"),
          Velocity(sog_m_s=0.25722222222222224, cog_deg=3.0, source="GPRMC")]
    # $GPZDA,130711,01,06,2011,01,00*49: the same UTC second (the zone +01 is not applied)
    assert decode_line("saab-r4.log", "$GPZDA,130711,01,06,2011,01,00*49") == [
        DeviceTime(t_device_ns=1_306_933_631_000_000_000, source="GPZDA")]
    # $GPVTG,2.9,T,,,0.50,N,,,D*1E
    assert decode_line("saab-r4.log", "$GPVTG,2.9,T,,,0.50,N,,,D*1E") == [
        Velocity(sog_m_s=0.25722222222222224, cog_deg=2.9, source="GPVTG")]
    # $HEHDT,4.1,T*2A and $HEROT,0.0,A*2B
    assert decode_line("saab-r4.log", "$HEHDT,4.1,T*2A") == [
        Heading(heading_deg=4.1, source="HEHDT")]
    assert decode_line("saab-r4.log", "$HEROT,0.0,A*2B") == [
        Heading(rot_deg_s=0.0, source="HEROT")]
    # $GPGGA,130722,5012.792600,N,00806.879600,W,2,,,,,,,*66: 50 + 12.7926/60 = 50.21321
    assert decode_line("saab-r4.log", "$GPGGA,130722,5012.792600,N,00806.879600,W,2,,,,,,,*66") == [
        Position(lat_deg=50.21321, lon_deg=-8.11466, fix_quality=2, source="GPGGA")]


if __name__ == "__main__":
    # One-off (re)generation of the golden files; review the diff by hand before committing.
    GOLDEN.mkdir(exist_ok=True)
    for log in LOGS:
        out = GOLDEN / f"{Path(log).stem}.json"
        out.write_text(json.dumps(golden_record(log), indent=2, sort_keys=True) + "\n")
        print(f"wrote {out}", file=sys.stderr)
