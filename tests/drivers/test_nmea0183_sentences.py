"""Sentence table: each row with hand-computed values, signs, exact conversions and counters.

Layouts cited per test: NMEA 0183 v4.11 as summarised in gpsd's NMEA notes
(gpsd.gitlab.io/gpsd/NMEA.html), the NovAtel OEM7 and Applanix POS MV manuals for $PASHR, the
Airmar PB200 manual for XDR attitude names, pynmea2's types/proprietary/sxn.py for $PSXN.
Expected values are worked out by hand in the comments; exact conversions are checked against
``fractions.Fraction`` (the double nearest to the exact rational).
"""

from __future__ import annotations

import functools
import operator
from fractions import Fraction

import pynmea2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers import DRIVERS
from drivers.base import Counters, DeviceTime, Frame, Heading, Motion, Payload, Position, Velocity
from drivers.nmea0183 import Nmea0183Driver, make_driver
from drivers.nmea0183.sentences import MAX_KINDS, SENTENCES, decode_sentence


def nmea(body: str) -> bytes:
    """``body`` (without $ and checksum) as a framed sentence with its checksum."""
    ck = functools.reduce(operator.xor, body.encode("ascii"), 0)
    return f"${body}*{ck:02X}\r\n".encode("ascii")


def decode(body_or_line: str | bytes) -> tuple[list[Payload], Counters]:
    """Decode one sentence through a fresh driver (framer included when given a body)."""
    d = make_driver({})
    data = body_or_line if isinstance(body_or_line, bytes) else nmea(body_or_line)
    frames = d.feed(data, 0)
    assert len(frames) == 1, d.counters
    return list(d.decode(frames[0])), d.counters


def outcome(c: Counters) -> tuple[int, int, int, int]:
    return c.decoded, c.unknown, c.malformed, c.out_of_range


def exact(decimal: str, num: int, den: int) -> float:
    return float(Fraction(decimal) * num / den)


# --- headings --------------------------------------------------------------------------------


def test_hdt_saab() -> None:
    # saab-r4.log: $HEHDT,4.0,T*2B
    p, c = decode(b"$HEHDT,4.0,T*2B\r\n")
    assert p == [Heading(heading_deg=4.0, source="HEHDT")]
    assert outcome(c) == (1, 0, 0, 0) and c.by_kind == {"HDT": 1}


def test_hdt_empty_before_fix_is_not_an_error() -> None:
    # hemi.log: $GPHDT,,T*1B (before the fix)
    p, c = decode(b"$GPHDT,,T*1B\n")
    assert p == []
    assert outcome(c) == (0, 0, 0, 0) and c.by_kind == {"HDT": 1}


@pytest.mark.parametrize("value", ["abc", "nan", "inf", "1e2", "1_0", " 1", "1.2.3", "+", "--1"])
def test_non_numeric_malformed(value: str) -> None:
    p, c = decode(f"HEHDT,{value},T")
    assert p == [] and outcome(c) == (0, 0, 1, 0) and c.by_kind == {"HDT": 1}


@pytest.mark.parametrize("value", ["360.1", "-0.5", "400"])
def test_heading_out_of_range(value: str) -> None:
    p, c = decode(f"HEHDT,{value},T")
    assert p == [] and outcome(c) == (0, 0, 0, 1)


def test_heading_360_accepted() -> None:
    assert decode("HEHDT,360.0,T")[0] == [Heading(heading_deg=360.0, source="HEHDT")]


def test_hdm_pypilot() -> None:
    # pypilot.log: $APHDM,218.634,M*39
    p, _ = decode(b"$APHDM,218.634,M*39\n")
    assert p == [Heading(heading_deg=218.634, magnetic=True, source="APHDM")]


def test_hdg_true_when_variation_given() -> None:
    # sensor 98.3, deviation 0.0 E, variation 12.6 W: true = 98.3 + 0.0 - 12.6 = 85.7
    p, _ = decode("HCHDG,98.3,0.0,E,12.6,W")
    assert p == [Heading(heading_deg=85.7, magnetic=False, source="HCHDG")]


def test_hdg_magnetic_without_variation() -> None:
    # sensor 98.3 + deviation 1.5 E = 99.8 magnetic; no variation -> magnetic=True
    p, _ = decode("HCHDG,98.3,1.5,E,,")
    assert p == [Heading(heading_deg=99.8, magnetic=True, source="HCHDG")]


def test_hdg_wraps_and_sums_exactly() -> None:
    # 359.5 + 1.0 E = 360.5 -> 0.5; 0.1 + 0.2 E = 0.3 exactly (in floats 0.30000000000000004)
    assert decode("HCHDG,359.5,,,1.0,E")[0] == [Heading(heading_deg=0.5, source="HCHDG")]
    assert decode("HCHDG,0.1,,,0.2,E")[0] == [Heading(heading_deg=0.3, source="HCHDG")]


def test_hdg_bad_hemisphere_malformed() -> None:
    assert outcome(decode("HCHDG,98.3,1.5,X,,")[1]) == (0, 0, 1, 0)


def test_ths_modes() -> None:
    # $--THS,x.x,a: A autonomous and E estimated used; V invalid, M manual, S simulator dropped
    assert decode("HETHS,123.45,A")[0] == [Heading(heading_deg=123.45, source="HETHS")]
    assert decode("HETHS,123.45,E")[0] == [Heading(heading_deg=123.45, source="HETHS")]
    for mode in "VMS":
        p, c = decode(f"HETHS,123.45,{mode}")
        assert p == [] and outcome(c) == (0, 0, 0, 0)
    assert outcome(decode("HETHS,123.45,Q")[1]) == (0, 0, 1, 0)


# --- rate of turn ----------------------------------------------------------------------------


def test_rot_deg_per_min_to_deg_per_s() -> None:
    # -12.3 deg/min (bow to port) = -12.3 / 60 = -0.205 deg/s, negative = to port in both
    p, _ = decode("HEROT,-12.3,A")
    assert p == [Heading(rot_deg_s=-0.205, source="HEROT")]
    assert p == [Heading(rot_deg_s=exact("-12.3", 1, 60), source="HEROT")]
    # pypilot.log $APROT,0.013,A*35: 0.013 / 60 = 0.000216666... deg/s
    p, _ = decode(b"$APROT,0.013,A*35\n")
    assert p == [Heading(rot_deg_s=0.00021666666666666666, source="APROT")]


def test_rot_status_v_skipped() -> None:
    p, c = decode("HEROT,30.0,V")
    assert p == [] and outcome(c) == (0, 0, 0, 0) and c.by_kind == {"ROT": 1}


# --- VTG -------------------------------------------------------------------------------------


def test_vtg_knots_exact() -> None:
    # 12.345 kn (5 significant digits) vs 22.86 km/h (4): knots used;
    # 12.345 * 1852 / 3600 = 6.35081666... m/s; the naive float product rounds to ...668
    p, _ = decode("GPVTG,054.7,T,034.4,M,12.345,N,22.86,K,A")
    assert p == [Velocity(sog_m_s=6.350816666666667, cog_deg=54.7, source="GPVTG")]
    assert p == [Velocity(sog_m_s=exact("12.345", 1852, 3600), cog_deg=54.7, source="GPVTG")]
    assert 12.345 * 1852 / 3600 == 6.350816666666668  # why the integer arithmetic matters


def test_vtg_kmh_when_more_significant_digits() -> None:
    # gpsd NMEA notes example $GPVTG,054.7,T,034.4,M,005.5,N,010.2,K: 005.5 kn has 2 significant
    # digits, 010.2 km/h has 3 -> 10.2 / 3.6 = 2.8333... m/s (5.5 kn would be 2.8294 m/s)
    p, _ = decode("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K")
    assert p == [Velocity(sog_m_s=2.8333333333333335, cog_deg=54.7, source="GPVTG")]
    assert p == [Velocity(sog_m_s=exact("10.2", 1000, 3600), cog_deg=54.7, source="GPVTG")]


def test_vtg_saab_without_unit_letters() -> None:
    # saab-r4.log: $GPVTG,3.0,T,,,0.50,N,,,D*16 -> 0.50 kn = 0.5 * 1852 / 3600 = 0.257222... m/s
    p, _ = decode(b"$GPVTG,3.0,T,,,0.50,N,,,D*16\n")
    assert p == [Velocity(sog_m_s=0.25722222222222224, cog_deg=3.0, source="GPVTG")]


def test_vtg_mode_n_invalid_and_empty() -> None:
    # 1.0 kn and 1.9 km/h: 2 significant digits each, a tie -> knots; 1.85 km/h has 3 -> km/h
    p, _ = decode("GPVTG,10.0,T,,M,1.0,N,1.9,K,N")
    assert p == [Velocity(sog_m_s=exact("1.0", 1852, 3600), cog_deg=10.0, valid=False,
                          source="GPVTG")]
    p, _ = decode("GPVTG,10.0,T,,M,1.0,N,1.85,K,N")
    assert p == [Velocity(sog_m_s=exact("1.85", 1000, 3600), cog_deg=10.0, valid=False,
                          source="GPVTG")]
    # hemi.log: $GPVTG,,T,,M,,N,,K,N*2C
    p, c = decode(b"$GPVTG,,T,,M,,N,,K,N*2C\n")
    assert p == [] and outcome(c) == (0, 0, 0, 0)


def test_vtg_speed_out_of_range() -> None:
    # 200 kn = 102.9 m/s > 100 m/s
    assert outcome(decode("GPVTG,10.0,T,,M,200.0,N,,K,A")[1]) == (0, 0, 0, 1)


# --- RMC -------------------------------------------------------------------------------------

RST39_RMC = b"$GPRMC,204132.00,A,4205.733476,N,08802.041110,W,9.415,21.404,190214,,,D*7C\r\n"


def test_rmc_rst39() -> None:
    # 2014-02-19 20:41:32 UTC: 1970..2013 = 44 years with 11 leap days = 16071 days, + 31 (Jan)
    # + 18 = 16120 days; 16120 * 86400 + 20*3600 + 41*60 + 32 = 1392842492 s
    # lat 42 deg 5.733476' = 42 + 5.733476/60; lon 88 deg 2.041110' W; 9.415 kn * 1852/3600
    p, c = decode(RST39_RMC)
    assert p == [
        DeviceTime(t_device_ns=1_392_842_492_000_000_000, is_utc=True, source="GPRMC"),
        Position(lat_deg=42.09555793333333, lon_deg=-88.0340185, source="GPRMC"),
        Velocity(sog_m_s=4.8434944444444445, cog_deg=21.404, source="GPRMC"),
    ]
    assert p[1] == Position(lat_deg=(42 * 60 * 10**6 + 5_733_476) / (60 * 10**6),
                            lon_deg=-(88 * 60 * 10**6 + 2_041_110) / (60 * 10**6), source="GPRMC")
    assert isinstance(p[2], Velocity) and p[2].sog_m_s == exact("9.415", 1852, 3600)
    assert outcome(c) == (1, 0, 0, 0)


def test_rmc_position_agrees_with_pynmea2() -> None:
    p, _ = decode(RST39_RMC)
    ref = pynmea2.parse(RST39_RMC.decode().strip())
    assert isinstance(p[1], Position)
    assert p[1].lat_deg == pytest.approx(ref.latitude, abs=1e-12)
    assert p[1].lon_deg == pytest.approx(ref.longitude, abs=1e-12)


def test_rmc_fractional_seconds_exact_ns() -> None:
    # 1999-12-31 23:59:59.123456789: 1970..1998 = 29 years with 7 leap days = 10592 days, + 364
    # = 10956 days; one nanosecond-exact second before 2000-01-01 (946684800 s)
    p, _ = decode("GPRMC,235959.123456789,A,0000.0000,N,00000.0000,E,0.0,0.0,311299,,,A")
    assert p[0] == DeviceTime(t_device_ns=(10_956 * 86_400 + 86_399) * 10**9 + 123_456_789,
                              source="GPRMC")
    assert p[0] == DeviceTime(t_device_ns=946_684_799_123_456_789, source="GPRMC")
    # 1980-01-01 00:00:00.5 (yy = 80 -> 1980): 3652 days * 86400 = 315532800 s
    p, _ = decode("GPRMC,000000.5,A,0000.0000,N,00000.0000,E,,,010180,,,A")
    assert p == [DeviceTime(t_device_ns=315_532_800_500_000_000, source="GPRMC"),
                 Position(lat_deg=0.0, lon_deg=0.0, source="GPRMC")]


def test_rmc_status_v_gives_no_time_or_position() -> None:
    p, c = decode("GPRMC,204132.00,V,4205.733476,N,08802.041110,W,9.415,21.404,190214,,,N")
    assert p == [Velocity(sog_m_s=exact("9.415", 1852, 3600), cog_deg=21.404, valid=False,
                          source="GPRMC")]
    p, c = decode("GPRMC,,V,,,,,,,,,,N")
    assert p == [] and outcome(c) == (0, 0, 0, 0)


@pytest.mark.parametrize(("body", "counter"), [
    ("GPRMC,204132.00,A,9100.0000,N,08802.041110,W,9.4,21.4,190214,,,D", "out_of_range"),
    ("GPRMC,204132.00,A,4205.7,N,18100.0000,W,9.4,21.4,190214,,,D", "out_of_range"),
    ("GPRMC,204132.00,A,4205.7,N,08802.0,W,200.0,21.4,190214,,,D", "out_of_range"),
    ("GPRMC,204132.00,A,4260.0,N,08802.0,W,9.4,21.4,190214,,,D", "malformed"),  # 60 minutes
    ("GPRMC,204132.00,A,42x5.7,N,08802.0,W,9.4,21.4,190214,,,D", "malformed"),
    ("GPRMC,204132.00,A,4205.7,Q,08802.0,W,9.4,21.4,190214,,,D", "malformed"),
    ("GPRMC,204132.00,A,4205.7,N,08802.0,W,9.4,21.4,310214,,,D", "malformed"),  # 31 Feb
    ("GPRMC,254132.00,A,4205.7,N,08802.0,W,9.4,21.4,190214,,,D", "malformed"),  # 25 h
    ("GPRMC,204132.00,X,4205.7,N,08802.0,W,9.4,21.4,190214,,,D", "malformed"),
])
def test_rmc_rejects(body: str, counter: str) -> None:
    p, c = decode(body)
    assert p == [] and getattr(c, counter) == 1 and c.decoded == 0


# --- ZDA / GGA -------------------------------------------------------------------------------


def test_zda_hemi() -> None:
    # hemi.log $GPZDA,193913.00,07,09,2018,00,00*63: 2018-09-07 = 17532 + 243 + 6 = 17781 days;
    # 17781 * 86400 + 19*3600 + 39*60 + 13 = 1536349153 s
    p, _ = decode(b"$GPZDA,193913.00,07,09,2018,00,00*63\n")
    assert p == [DeviceTime(t_device_ns=1_536_349_153_000_000_000, source="GPZDA")]


def test_zda_local_zone_not_applied() -> None:
    # saab-r4.log $GPZDA,130711,01,06,2011,01,00*49 (zone +01) agrees with its RMC 130711.00 UTC
    p, _ = decode(b"$GPZDA,130711,01,06,2011,01,00*49\n")
    assert p == [DeviceTime(t_device_ns=1_306_933_631_000_000_000, source="GPZDA")]


def test_gga_rst39() -> None:
    # rst39.log: quality 2 (DGPS), 8 satellites, HDOP 1.0, altitude 221.921 m; no DeviceTime
    # (time of day only)
    line = b"$GPGGA,204132.10,4205.733715,N,08802.040978,W,2,08,1.0,221.921,M,,,3,0138*15\r\n"
    p, _ = decode(line)
    assert p == [Position(lat_deg=42.09556191666667, lon_deg=-88.0340163, alt_m=221.921,
                          fix_quality=2, n_sat=8, hdop=1.0, source="GPGGA")]


def test_gga_short_saab_layout() -> None:
    # saab-r4.log: 13 fields instead of 14, no satellites/HDOP/altitude
    p, _ = decode(b"$GPGGA,130711,5012.790800,N,00806.879600,W,2,,,,,,,*6A\n")
    assert p == [Position(lat_deg=50.21318, lon_deg=-8.11466, fix_quality=2, source="GPGGA")]


def test_gga_no_fix() -> None:
    # hemi.log $GPGGA,,,,,,0,,,,M,,M,,*66, and a quality-0 fix with a stale position
    for line in (b"$GPGGA,,,,,,0,,,,M,,M,,*66\n",
                 nmea("GPGGA,1,4205.7,N,08802.0,W,0,04,9.9,1.0,M,,,,")):
        p, c = decode(line)
        assert p == [] and outcome(c) == (0, 0, 0, 0)


# --- attitude: XDR, PASHR, PSXN --------------------------------------------------------------


def test_xdr_pypilot() -> None:
    # pypilot.log: $APXDR,A,0.135,D,PTCH*7C and $APXDR,A,3.861,D,ROLL*65
    assert decode(b"$APXDR,A,0.135,D,PTCH*7C\n")[0] == [Motion(pitch_deg=0.135, source="APXDR")]
    assert decode(b"$APXDR,A,3.861,D,ROLL*65\n")[0] == [Motion(roll_deg=3.861, source="APXDR")]


def test_xdr_signs_and_groups() -> None:
    # XDR: pitch positive bow up, roll positive to starboard = the gateway convention, no change
    p, _ = decode("IIXDR,C,20.5,C,AIRT,A,-1.5,D,PITCH,A,-2.0,D,ROLL")
    assert p == [Motion(roll_deg=-2.0, pitch_deg=-1.5, source="IIXDR")]
    p, c = decode("IIXDR,C,20.5,C,AIRT")  # no attitude transducer: nothing, no error
    assert p == [] and outcome(c) == (0, 0, 0, 0)
    assert outcome(decode("IIXDR,A,1.0,D")[1]) == (0, 0, 1, 0)  # not groups of four
    assert outcome(decode("IIXDR,A,91.0,D,PTCH")[1]) == (0, 0, 0, 1)  # |pitch| > 90
    assert outcome(decode("IIXDR,A,-180.5,D,ROLL")[1]) == (0, 0, 0, 1)  # |roll| > 180


def test_pashr_rst39() -> None:
    # rst39.log (OxTS): heading 10.51 T, roll +0.39, pitch -0.79, heave -0.84 m. Roll and pitch
    # are the gateway convention already; heave is taken as positive up -> +0.84 m positive down.
    line = b"$PASHR,204132.000,010.51,T,+00.39,-00.79,-00.84,0.151,0.075,0.555,1,0*03\r\n"
    p, c = decode(line)
    assert p == [Motion(heave_m=0.84, roll_deg=0.39, pitch_deg=-0.79, heading_deg=10.51,
                        source="PASHR"),
                 Heading(heading_deg=10.51, source="PASHR")]
    assert c.by_kind == {"PASHR": 1}


def test_pashr_signs() -> None:
    # NovAtel OEM7 example $PASHR,163029.000,158.09,T,-0.30,+0.31,+0.01,0.029,0.029,0.059,1,1*3B:
    # starboard up 0.30 deg -> roll -0.30; bow up 0.31 -> pitch +0.31; heave 0.01 m up -> -0.01
    p, _ = decode(b"$PASHR,163029.000,158.09,T,-0.30,+0.31,+0.01,0.029,0.029,0.059,1,1*3B\r\n")
    assert p[0] == Motion(heave_m=-0.01, roll_deg=-0.30, pitch_deg=0.31, heading_deg=158.09,
                          source="PASHR")
    p, _ = decode("PASHR,000000.000,,T,+5.00,-3.00,+0.00,,,,0,0")
    assert p == [Motion(heave_m=0.0, roll_deg=5.0, pitch_deg=-3.0, source="PASHR")]
    assert isinstance(p[0], Motion) and str(p[0].heave_m) == "0.0"  # not -0.0


def test_pashr_heading_without_true_flag_dropped() -> None:
    p, _ = decode("PASHR,000000.000,123.4,,+1.00,+2.00,,,,,0,0")
    assert p == [Motion(roll_deg=1.0, pitch_deg=2.0, source="PASHR")]


def test_pashr_ranges_and_ashtech_responses() -> None:
    assert outcome(decode("PASHR,000000.000,1.0,T,+181.00,0,0,,,,0,0")[1]) == (0, 0, 0, 1)
    assert outcome(decode("PASHR,000000.000,1.0,T,0,0,+51.00,,,,0,0")[1]) == (0, 0, 0, 1)
    p, c = decode("PASHR,ACK")  # Ashtech command acknowledgement: not attitude
    assert p == [] and outcome(c) == (0, 1, 0, 0) and c.by_kind == {"PASHR": 1}


def test_psxn23_pynmea2_sample() -> None:
    # pynmea2 sxn.py sample $PSXN,23,0.30,-0.97,298.57,0.13*1B: roll +0.30 port up (= starboard
    # down), pitch -0.97 (bow down), heading 298.57, heave 0.13 m positive down: no conversion
    p, c = decode(b"$PSXN,23,0.30,-0.97,298.57,0.13*1B\r\n")
    assert p == [Motion(heave_m=0.13, roll_deg=0.30, pitch_deg=-0.97, heading_deg=298.57,
                        source="PSXN,23"),
                 Heading(heading_deg=298.57, source="PSXN,23")]
    assert c.by_kind == {"PSXN,23": 1}


def test_psxn24_rates() -> None:
    p, _ = decode("PSXN,24,0.10,-0.20,1.50,0.05")
    assert p == [Motion(roll_rate_deg_s=0.1, pitch_rate_deg_s=-0.2, heave_rate_m_s=0.05,
                        source="PSXN,24"),
                 Heading(rot_deg_s=1.5, source="PSXN,24")]


# --- unknown, malformed, counters ------------------------------------------------------------


@pytest.mark.parametrize(("line", "kind"), [
    (b"!AIVDM,1,1,,B,13aGhtw0R<OJf=6LgQ?Ad1FF05`L,0*24\n", "VDM"),  # saab-r4.log
    (b"$PFEC,AIcmd,0,35,A,01062011,130711*05\n", "PFEC,AIcmd"),
    (b"$GPGLL,5012.790800,N,00806.879600,W,130711,A,D*5B\n", "GLL"),
    (b"$GPDTM,W84,C*52\n", "DTM"),
    (nmea("PGRMZ,246,f,3"), "PGRMZ"),
])
def test_unknown_counted_not_errors(line: bytes, kind: str) -> None:
    p, c = decode(line)
    assert p == [] and outcome(c) == (0, 1, 0, 0) and c.by_kind == {kind: 1}


@pytest.mark.parametrize("line", [b"$,1,2\r\n", b"$GP,1\r\n", b"$GP-HDT,1\r\n", b"$\xff\r\n"])
def test_bad_address_malformed(line: bytes) -> None:
    c = Counters()
    assert decode_sentence(line, c) == []
    assert c.malformed == 1 and c.by_kind == {}


def test_by_kind_bounded() -> None:
    c = Counters()
    for i in range(MAX_KINDS + 50):
        decode_sentence(nmea(f"PZ{i:04d}"), c)
    assert len(c.by_kind) == MAX_KINDS + 1 and c.by_kind["OTHER"] == 50


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([*sorted(SENTENCES), "PSXN,23", "PSXN,24", "PASHR,POS", "GLL"]),
       st.lists(st.text(alphabet="0123456789.+-ANSEWTVKDMPx", max_size=12), max_size=16))
def test_any_fields_never_raise_one_outcome(key: str, fields: list[str]) -> None:
    address = key if key[0] == "P" else "GP" + key
    c = Counters()
    payloads = decode_sentence(nmea(",".join([address, *fields])), c)
    assert sum(c.by_kind.values()) == 1
    assert c.decoded + c.unknown + c.malformed + c.out_of_range <= 1
    assert (c.decoded == 1) == bool(payloads)


# --- the driver ------------------------------------------------------------------------------


def test_driver_table_and_options() -> None:
    assert DRIVERS["nmea0183"] is make_driver
    d = DRIVERS["nmea0183"]({"checksum": "optional", "max_length": 200})
    assert isinstance(d, Nmea0183Driver) and d.name == "nmea0183"
    frames = d.feed(b"$HEHDT,4.0,T\r\n", 5)
    assert frames == [Frame(b"$HEHDT,4.0,T\r\n", 5)]
    assert d.decode(frames[0]) == [Heading(heading_deg=4.0, source="HEHDT")]
    # one Counters object for framer and decoder
    assert (d.counters.frames, d.counters.decoded, d.counters.by_kind) == (1, 1, {"HDT": 1})
    for bad in ({"checksum": "maybe"}, {"max_length": "120"}, {"max_length": 3},
                {"checksum": 1}):
        with pytest.raises(ValueError):
            make_driver(bad)


def test_driver_reset_and_conventions() -> None:
    d = make_driver({})
    d.feed(b"$HEHDT,4", 0)
    d.reset()
    assert d.feed(b".0,T*2B\r\n", 1) == []
    assert "positive UP" in d.conventions["PASHR"]
    assert "heave m positive down" in d.conventions["PSXN,23"]
    assert set(d.conventions) >= {"HDT", "HDM", "HDG", "THS", "ROT", "VTG", "RMC", "ZDA", "GGA",
                                  "XDR", "PASHR", "PSXN,23", "PSXN,24"}


def test_the_address_cache_follows_the_table(monkeypatch: pytest.MonkeyPatch) -> None:
    """Decoding remembers which row an address uses; a row added or replaced later is used."""
    from drivers.base import Heading as H
    from drivers.nmea0183.sentences import Row

    line = nmea("GPXYZ,1.5")
    c = Counters()
    assert decode_sentence(line, c) == [] and c.unknown == 1 and c.by_kind == {"XYZ": 1}
    monkeypatch.setitem(SENTENCES, "XYZ", Row(lambda f: [H(heading_deg=float(f[1]))], "", "", 2))
    assert decode_sentence(line, c) == [H(heading_deg=1.5)]
    assert c.decoded == 1 and c.by_kind == {"XYZ": 2}
    monkeypatch.setitem(SENTENCES, "XYZ", Row(lambda f: [H(rot_deg_s=float(f[1]))], "", "", 2))
    assert decode_sentence(line, c) == [H(rot_deg_s=1.5)]
    monkeypatch.delitem(SENTENCES, "XYZ")
    assert decode_sentence(line, c) == [] and c.unknown == 2
    # the same for a proprietary address without subtypes, and subtypes still dispatch per field
    assert decode_sentence(nmea("PXYZ,1"), c) == [] and c.by_kind["PXYZ"] == 1
    hdt = decode_sentence(nmea("HEHDT,10.0,T"), c)
    sxn = decode_sentence(nmea("PSXN,23,1.0,2.0,3.0,0.5"), c)
    assert hdt == decode_sentence(nmea("HEHDT,10.0,T"), c)
    assert sxn and decode_sentence(nmea("PSXN,22,0.1,0.2"), c) == []
    assert c.by_kind["PSXN,23"] == 1 and c.by_kind["PSXN,22"] == 1
