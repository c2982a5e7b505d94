"""Proprietary and attitude sentences: PSXN,20/22/23/24, PHTRO, PHLIN, PHSPD, PFEC,GPatt/GPhve,
VHW, XDR and PASHR: hand-computed decodes with their sources, signs, ranges, round trips.

Sources (signs and layouts):

- Seatex $PSXN: pynmea2 ``types/proprietary/sxn.py`` and the UHDAS/CODAS note "PSXN - Seapath
  attitude data" (sample ``$PSXN,20,0,0,0,0*3B`` / ``$PSXN,23,0.05,0.05,89.40,0.00*0D``; quality
  0 normal, 1 reduced performance, 2 invalid; roll positive port side up, pitch positive bow up,
  heave positive down).
- iXblue $PHTRO/$PHLIN/$PHSPD: the SSSG PHINS note in the WHOI AT029 cruise documentation (real
  lines ``$PHTRO,1.72,M,0.34,T*4B``, ``$PHLIN,0.335,0.407,0.542*54``, ``$PHSPD,0.016,0.309,
  0.001*51``; M bow up, P bow down, B port down, T port up), SBG ELLIPSE NMEA manual (PHLIN
  surge positive forward, sway positive left, heave positive up; ``$PHTRO,0.03,P,0.22,T*56``),
  go-nmea ``phtro.go`` (``$PHTRO,10.37,P,177.62,T*65``).
- Furuno $PFEC,GPatt / GPhve: Furuno SC-120 manual ("$PFEC,GPatt,xxx.x,+xx.x,-xx.x<CR><LF>
  (Ver. 1.5)" without checksum, "... *hh (Ver. 2.0)"), Simrad SU90/ES80 manuals ("$PFEC,GPhve,
  xx.xxx,A*hh"). Signs are not documented there: see PFEC_* in the sentence table.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.base import Counters, Heading, Motion, Payload, WaterSpeed
from drivers.nmea0183 import make_driver
from drivers.nmea0183.sentences import (
    MAX_ANGULAR_RATE_DEG_S,
    PFEC_HEAVE_SIGN,
    PFEC_PITCH_SIGN,
    PFEC_ROLL_SIGN,
    decode_sentence,
)
from tests.drivers import encoders as enc


def decode(line: bytes, checksum: str = "required") -> tuple[list[Payload], Counters]:
    d = make_driver({"checksum": checksum})
    frames = d.feed(line, 0)
    assert len(frames) == 1, d.counters
    return list(d.decode(frames[0])), d.counters


def outcome(c: Counters) -> tuple[int, int, int, int]:
    return c.decoded, c.unknown, c.malformed, c.out_of_range


# --- Seatex PSXN -----------------------------------------------------------------------------


def decode_stream(*lines: bytes) -> tuple[list[Payload], Counters]:
    """Every payload of a stream of sentences through one driver (state kept between them)."""
    d = make_driver({})
    frames = d.feed(b"".join(lines), 0)
    assert len(frames) == len(lines), d.counters
    return [p for f in frames for p in d.decode(f)], d.counters


def test_psxn20_quality_alone_is_no_message() -> None:
    # $PSXN,20,horiz,height,heading,roll/pitch carries no measurement: no payload of its own
    p, c = decode(b"$PSXN,20,0,0,0,0*3B\r\n")
    assert p == []
    assert c.by_kind == {"PSXN,20": 1} and outcome(c) == (0, 0, 0, 0)
    # without a driver's state it is only checked
    assert decode_sentence(enc.psxn20(roll_pitch=2), Counters()) == []


def test_psxn20_23_pairs_one_motion_per_attitude_sentence() -> None:
    # The Seapath's cycle (UHDAS sample lines): quality, gyro calibration, attitude.
    cycle = (b"$PSXN,20,0,0,0,0*3B\r\n", enc.nmea("PSXN,22,0.12,-0.03"),
             b"$PSXN,23,0.05,0.05,89.40,0.00*0D\r\n")
    p, c = decode_stream(*(cycle * 25))
    motions = [x for x in p if isinstance(x, Motion)]
    headings = [x for x in p if isinstance(x, Heading)]
    assert len(motions) == 25 and len(headings) == 25
    assert all(m == Motion(heave_m=0.0, roll_deg=0.05, pitch_deg=0.05, heading_deg=89.4,
                           quality_horizontal=0, quality_height=0, quality_heading=0,
                           quality_roll_pitch=0, source="PSXN,23") for m in motions)
    assert c.by_kind == {"PSXN,20": 25, "PSXN,22": 25, "PSXN,23": 25}
    assert outcome(c) == (25, 0, 0, 0)


def test_psxn20_quality_lands_on_the_motion_it_qualifies() -> None:
    att = enc.nmea("PSXN,23,1.00,-2.00,45.00,0.30")
    rates = enc.nmea("PSXN,24,0.10,0.20,0.30,0.05")

    def motion_of(q: bytes, line: bytes = att) -> tuple[Motion, list[Payload]]:
        p, _ = decode_stream(q, line)
        return next(x for x in p if isinstance(x, Motion)), p

    m, p = motion_of(enc.psxn20(horiz=1, height=0, heading=0, roll_pitch=1))
    # reduced performance (1) is still valid data
    assert (m.quality_horizontal, m.quality_height, m.quality_heading,
            m.quality_roll_pitch, m.valid) == (1, 0, 0, 1, True)
    assert Heading(heading_deg=45.0, source="PSXN,23") in p
    # invalid (2) roll/pitch or height: the values are kept, the message is not valid
    assert not motion_of(enc.psxn20(roll_pitch=2))[0].valid
    m, _ = motion_of(enc.psxn20(height=2))
    assert not m.valid and m.quality_height == 2 and m.heave_m == 0.3
    # position quality alone does not touch motion validity
    assert motion_of(enc.psxn20(horiz=2))[0].valid
    # an invalid heading stays in the motion message but is not published as a heading
    m, p = motion_of(enc.psxn20(heading=2))
    assert m.valid and m.heading_deg == 45.0 and m.quality_heading == 2
    assert not any(isinstance(x, Heading) for x in p)
    # the rates sentence of the same cycle takes it too
    m, p = motion_of(enc.psxn20(heading=2, roll_pitch=2), rates)
    assert not m.valid and m.quality_roll_pitch == 2 and m.roll_rate_deg_s == 0.1
    assert not any(isinstance(x, Heading) for x in p)


def test_psxn20_quality_is_used_once_per_sentence_kind() -> None:
    q = enc.psxn20(roll_pitch=2)
    att = enc.nmea("PSXN,23,1.00,-2.00,45.00,0.30")
    rates = enc.nmea("PSXN,24,0.10,0.20,0.30,0.05")
    p, _ = decode_stream(q, rates, att, att)
    m = [x for x in p if isinstance(x, Motion)]
    assert [x.quality_roll_pitch for x in m] == [2, 2, None]  # the second PSXN,23: no quality
    assert [x.valid for x in m] == [False, False, True]


def test_psxn20_quality_forgotten_on_reset_and_after_a_bad_or_empty_one() -> None:
    att = enc.nmea("PSXN,23,1.00,-2.00,45.00,0.30")
    d = make_driver({})
    for f in d.feed(enc.psxn20(roll_pitch=2), 0):
        d.decode(f)
    d.reset()  # the transport reconnected
    (m, _h) = d.decode(d.feed(att, 1)[0])
    assert isinstance(m, Motion) and m.valid and m.quality_roll_pitch is None
    for bad in (enc.nmea("PSXN,20,0,0,0,3"), enc.nmea("PSXN,20,,,,")):
        p, c = decode_stream(enc.psxn20(roll_pitch=2), bad, att)
        m = next(x for x in p if isinstance(x, Motion))
        assert m.valid and m.quality_roll_pitch is None
    assert c.malformed == 0  # the empty one is no error


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from([
    "PSXN,20,0,0,0,0", "PSXN,20,1,2,0,1", "PSXN,20,2,0,2,2", "PSXN,20,,,,", "PSXN,20,0,9,0,0",
    "PSXN,22,0.12,-0.03", "PSXN,23,0.05,0.05,89.40,0.00", "PSXN,23,,,,", "PSXN,23,x,0,0,0",
    "PSXN,24,0.10,0.20,0.30,0.05", "HEHDT,10.0,T"]), max_size=30), st.booleans())
def test_psxn_streams_one_motion_per_decoded_attitude_sentence(lines: list[str],
                                                               reset: bool) -> None:
    d = make_driver({})
    frames = d.feed(b"".join(enc.nmea(x) for x in lines), 0)
    motions: list[Motion] = []
    for i, f in enumerate(frames):
        if reset and i == len(frames) // 2:
            d.reset()
        motions += [p for p in d.decode(f) if isinstance(p, Motion)]
    # one per well-formed PSXN,23/24 with values; none for a quality or calibration sentence
    assert len(motions) == sum(1 for x in lines if x.startswith(("PSXN,23,0", "PSXN,24")))
    assert d.counters.malformed == sum(1 for x in lines if x in ("PSXN,20,0,9,0,0",
                                                                 "PSXN,23,x,0,0,0"))
    for m in motions:
        q = (m.quality_horizontal, m.quality_height, m.quality_heading, m.quality_roll_pitch)
        assert all(x in (None, 0, 1, 2) for x in q)
        assert m.valid == (m.quality_height != 2 and m.quality_roll_pitch != 2)


@pytest.mark.parametrize("body", ["PSXN,20,0,0,0,3", "PSXN,20,0,x,0,0", "PSXN,20,00,0,0,0"])
def test_psxn20_bad_digits_malformed(body: str) -> None:
    assert outcome(decode(enc.nmea(body))[1]) == (0, 0, 1, 0)


def test_psxn20_empty_fields_no_data() -> None:
    p, c = decode(enc.nmea("PSXN,20,,,,"))
    assert p == [] and outcome(c) == (0, 0, 0, 0)


def test_psxn22_gyro_calibration_checked_no_payload() -> None:
    p, c = decode(enc.nmea("PSXN,22,0.12,-0.03"))
    assert p == [] and outcome(c) == (0, 0, 0, 0) and c.by_kind == {"PSXN,22": 1}
    assert outcome(decode(enc.nmea("PSXN,22,abc,0"))[1]) == (0, 0, 1, 0)


def test_psxn23_uhdas_sample() -> None:
    # roll 0.05 port up (= starboard down), pitch 0.05 bow up, heading 89.40, heave 0.00 (down)
    p, _ = decode(b"$PSXN,23,0.05,0.05,89.40,0.00*0D\r\n")
    assert p[0] == Motion(heave_m=0.0, roll_deg=0.05, pitch_deg=0.05, heading_deg=89.4,
                          source="PSXN,23")


def test_psxn24_rates_range_checked() -> None:
    assert outcome(decode(enc.nmea("PSXN,24,400.0,0,0,0"))[1]) == (0, 0, 0, 1)
    assert outcome(decode(enc.nmea("PSXN,24,0,0,0,25.0"))[1]) == (0, 0, 0, 1)
    assert MAX_ANGULAR_RATE_DEG_S == 360.0


# --- iXblue ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("line", "pitch", "roll"), [
    (b"$PHTRO,1.72,M,0.34,T*4B\r\n", 1.72, 0.34),  # WHOI PHINS: bow up, port up
    (b"$PHTRO,0.03,P,0.22,T*56\r\n", -0.03, 0.22),  # SBG: bow down
    (b"$PHTRO,10.37,P,177.62,T*65\r\n", -10.37, 177.62),  # go-nmea
    (b"$PHTRO,7.44,P,14.22,B*71\r\n", -7.44, -14.22),  # port down = starboard up
    (b"$PHTRO,0.09,M,0.12,B*54\r\n", 0.09, -0.12),
])
def test_phtro_signs(line: bytes, pitch: float, roll: float) -> None:
    # gateway: pitch + bow up (M), roll + starboard down = port up (T)
    p, c = decode(line)
    assert p == [Motion(roll_deg=roll, pitch_deg=pitch, source="PHTRO")]
    assert c.by_kind == {"PHTRO": 1}


@pytest.mark.parametrize(("body", "counter"), [
    ("PHTRO,1.0,X,2.0,T", "malformed"),
    ("PHTRO,1.0,M,2.0,", "malformed"),
    ("PHTRO,91.0,M,2.0,T", "out_of_range"),
    ("PHTRO,1.0,M,180.5,B", "out_of_range"),
])
def test_phtro_rejects(body: str, counter: str) -> None:
    p, c = decode(enc.nmea(body))
    assert p == [] and getattr(c, counter) == 1


def test_phlin_sway_left_and_heave_up_negated() -> None:
    # WHOI PHINS: surge 0.335 m forward; sway 0.407 m to PORT -> -0.407 (gateway + starboard);
    # heave 0.542 m UP -> -0.542 (gateway + down)
    p, _ = decode(b"$PHLIN,0.335,0.407,0.542*54\r\n")
    assert p == [Motion(heave_m=-0.542, surge_m=0.335, sway_m=-0.407, source="PHLIN")]
    # SBG example values (its printed checksum is wrong, so the sentence is rebuilt here)
    p, _ = decode(enc.nmea("PHLIN,0.03,0.22,-0.15"))
    assert p == [Motion(heave_m=0.15, surge_m=0.03, sway_m=-0.22, source="PHLIN")]
    p, _ = decode(enc.nmea("PHLIN,0.000,0.000,0.000"))
    assert isinstance(p[0], Motion) and str(p[0].sway_m) == "0.0" and str(p[0].heave_m) == "0.0"
    assert outcome(decode(enc.nmea("PHLIN,0,51.0,0"))[1]) == (0, 0, 0, 1)


def test_phspd_heave_speed_negated() -> None:
    # WHOI PHINS: heave speed 0.001 m/s UP -> -0.001 positive down; surge/sway speeds not kept
    p, _ = decode(b"$PHSPD,0.016,0.309,0.001*51\r\n")
    assert p == [Motion(heave_rate_m_s=-0.001, source="PHSPD")]
    assert outcome(decode(enc.nmea("PHSPD,25.0,0,0"))[1]) == (0, 0, 0, 1)
    p, c = decode(enc.nmea("PHSPD,0.1,0.2,"))
    assert p == [] and outcome(c) == (0, 0, 0, 0)


# --- Furuno PFEC -----------------------------------------------------------------------------

GPATT_V15 = b"$PFEC,GPatt,123.4,+1.5,-2.0\r\n"  # SC-120 layout, version 1.5: no checksum


def test_pfec_gpatt_version_1_5_needs_checksum_optional() -> None:
    d = make_driver({})  # checksum required (default): rejected, counted
    assert d.feed(GPATT_V15, 0) == [] and d.counters.missing_checksum == 1
    p, c = decode(GPATT_V15, checksum="optional")
    pitch, roll = PFEC_PITCH_SIGN * 1.5, PFEC_ROLL_SIGN * -2.0
    assert p == [Motion(roll_deg=roll, pitch_deg=pitch, heading_deg=123.4, source="PFEC,GPatt"),
                 Heading(heading_deg=123.4, source="PFEC,GPatt")]
    assert c.by_kind == {"PFEC,GPatt": 1}
    # as assumed: pitch + bow up, roll + starboard down (the gateway's own signs)
    assert (pitch, roll) == (1.5, -2.0)


def test_pfec_gpatt_version_2_0_checksum_verified() -> None:
    line = enc.pfec_gpatt(123.4, 1.5, -2.0)
    assert line == b"$PFEC,GPatt,123.4,+1.5,-2.0*" + line[-4:-2] + b"\r\n"
    assert decode(line)[0] == decode(GPATT_V15, "optional")[0]
    bad = line[:-4] + (b"00" if line[-4:-2] != b"00" else b"01") + b"\r\n"
    d = make_driver({"checksum": "optional"})  # optional still verifies a checksum that is sent
    assert d.feed(bad, 0) == [] and d.counters.checksum_errors == 1


def test_pfec_gphve() -> None:
    p, _ = decode(b"$PFEC,GPhve,0.123,A\r\n", "optional")
    assert p == [Motion(heave_m=PFEC_HEAVE_SIGN * 0.123, source="PFEC,GPhve")]
    assert PFEC_HEAVE_SIGN == -1.0  # heave assumed positive up on the wire
    p, _ = decode(enc.pfec_gphve(0.5, valid=False))
    assert p == [Motion(heave_m=0.5, valid=False, source="PFEC,GPhve")]
    assert outcome(decode(enc.nmea("PFEC,GPhve,0.1,X"))[1]) == (0, 0, 1, 0)
    assert outcome(decode(enc.nmea("PFEC,GPhve,60.0,A"))[1]) == (0, 0, 0, 1)


def test_other_pfec_subtypes_still_unknown() -> None:
    p, c = decode(b"$PFEC,AIcmd,0,35,A,01062011,130711*05\n")
    assert p == [] and outcome(c) == (0, 1, 0, 0) and c.by_kind == {"PFEC,AIcmd": 1}


# --- VHW -------------------------------------------------------------------------------------


def test_vhw_water_speed() -> None:
    # a chart-plotter simulator line: heading true 0.0, magnetic 352.9, 0.0 kn
    p, c = decode(b"$VWVHW,0.0,T,352.9,M,0.0,N,0.0,K*59\r\n")
    assert p == [WaterSpeed(stw_m_s=0.0, source="VWVHW"), Heading(heading_deg=0.0,
                                                                 source="VWVHW")]
    assert c.by_kind == {"VHW": 1}
    # 5.25 kn (3 significant digits) vs 9.7 km/h (2): knots, 5.25 * 1852 / 3600 exactly
    p, _ = decode(enc.nmea("VWVHW,,T,,M,5.25,N,9.7,K"))
    assert p == [WaterSpeed(stw_m_s=5.25 * 1852 / 3600, source="VWVHW")]
    assert p == [WaterSpeed(stw_m_s=(525 * 1852) / (3600 * 100), source="VWVHW")]
    # magnetic heading when no true heading; sternway allowed, beyond 100 m/s rejected
    p, _ = decode(enc.nmea("VWVHW,,T,352.9,M,-1.0,N,,K"))
    assert p == [WaterSpeed(stw_m_s=-1852 / 3600, source="VWVHW"),
                 Heading(heading_deg=352.9, magnetic=True, source="VWVHW")]
    assert outcome(decode(enc.nmea("VWVHW,,T,,M,200.0,N,,K"))[1]) == (0, 0, 0, 1)


# --- round trips: encoder (gateway convention -> device bytes) -> decoder --------------------

ROLL = st.floats(-179.99, 179.99)
PITCH = st.floats(-89.99, 89.99)
HEADING = st.floats(0.0, 359.99)
HEAVE = st.floats(-49.99, 49.99)


def near(a: float | None, b: float, res: float) -> bool:
    return a is not None and abs(a - b) <= res / 2 + 1e-9


def one_motion(line: bytes, checksum: str = "required") -> Motion:
    p, c = decode(line, checksum)
    assert c.decoded == 1, c
    m = p[0]
    assert isinstance(m, Motion)
    return m


@settings(max_examples=200, deadline=None)
@given(ROLL, PITCH, HEADING, HEAVE)
def test_psxn23_round_trip(roll: float, pitch: float, heading: float, heave: float) -> None:
    m = one_motion(enc.psxn23(roll, pitch, heading, heave))
    assert near(m.roll_deg, roll, 0.01) and near(m.pitch_deg, pitch, 0.01)
    assert near(m.heading_deg, heading, 0.01) and near(m.heave_m, heave, 0.01)


@settings(max_examples=200, deadline=None)
@given(st.floats(-300, 300), st.floats(-300, 300), st.floats(-300, 300), st.floats(-19.9, 19.9))
def test_psxn24_round_trip(r: float, p: float, y: float, w: float) -> None:
    out, _ = decode(enc.psxn24(r, p, y, w))
    m, h = out
    assert isinstance(m, Motion) and isinstance(h, Heading)
    assert near(m.roll_rate_deg_s, r, 0.01) and near(m.pitch_rate_deg_s, p, 0.01)
    assert near(h.rot_deg_s, y, 0.01) and near(m.heave_rate_m_s, w, 0.01)


@settings(max_examples=200, deadline=None)
@given(PITCH, ROLL)
def test_phtro_round_trip(pitch: float, roll: float) -> None:
    m = one_motion(enc.phtro(pitch, roll))
    assert near(m.pitch_deg, pitch, 0.01) and near(m.roll_deg, roll, 0.01)


@settings(max_examples=200, deadline=None)
@given(HEAVE, HEAVE, HEAVE)
def test_phlin_round_trip(surge: float, sway: float, heave: float) -> None:
    m = one_motion(enc.phlin(surge, sway, heave))
    assert near(m.surge_m, surge, 0.001) and near(m.sway_m, sway, 0.001)
    assert near(m.heave_m, heave, 0.001)


@settings(max_examples=200, deadline=None)
@given(st.floats(-19.9, 19.9), st.floats(-19.9, 19.9), st.floats(-19.9, 19.9))
def test_phspd_round_trip(u: float, v: float, w: float) -> None:
    m = one_motion(enc.phspd(u, v, w))
    assert near(m.heave_rate_m_s, w, 0.001)


@settings(max_examples=200, deadline=None)
@given(HEADING, PITCH, ROLL, st.booleans())
def test_pfec_gpatt_round_trip(heading: float, pitch: float, roll: float, v20: bool) -> None:
    m = one_motion(enc.pfec_gpatt(heading, pitch, roll, checksum=v20), "optional")
    assert near(m.heading_deg, heading, 0.1)  # 359.96 is sent as 360.0, which is accepted
    assert near(m.pitch_deg, pitch, 0.1) and near(m.roll_deg, roll, 0.1)


@settings(max_examples=200, deadline=None)
@given(HEAVE, st.booleans())
def test_pfec_gphve_round_trip(heave: float, valid: bool) -> None:
    m = one_motion(enc.pfec_gphve(heave, valid))
    assert near(m.heave_m, heave, 0.001) and m.valid is valid


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0), st.one_of(st.none(), HEADING))
def test_vhw_round_trip(stw: float, heading: float | None) -> None:
    p, _ = decode(enc.vhw(stw, heading))
    w = p[0]
    assert isinstance(w, WaterSpeed)
    # 0.01 kn = 0.00514 m/s steps (or km/h with one digit fewer, when the knots are coarser)
    assert w.stw_m_s is not None and abs(w.stw_m_s - stw) <= 0.01 * 1852 / 3600 / 2 + 1e-9
    if heading is not None:
        assert isinstance(p[1], Heading) and near(p[1].heading_deg, heading, 0.1)


@settings(max_examples=200, deadline=None)
@given(ROLL, PITCH)
def test_xdr_round_trip(roll: float, pitch: float) -> None:
    m = one_motion(enc.xdr(roll, pitch))
    assert near(m.roll_deg, roll, 0.1) and near(m.pitch_deg, pitch, 0.1)


@settings(max_examples=200, deadline=None)
@given(HEADING, ROLL, PITCH, HEAVE)
def test_pashr_round_trip(heading: float, roll: float, pitch: float, heave: float) -> None:
    m = one_motion(enc.pashr(heading, roll, pitch, heave))
    assert near(m.roll_deg, roll, 0.01) and near(m.pitch_deg, pitch, 0.01)
    assert near(m.heave_m, heave, 0.01) and near(m.heading_deg, heading, 0.01)


# --- table-wide ------------------------------------------------------------------------------


def test_conventions_name_every_new_row() -> None:
    conv = make_driver({}).conventions
    assert {"PSXN,20", "PSXN,22", "PHTRO", "PHLIN", "PHSPD", "PFEC,GPatt", "PFEC,GPhve",
            "VHW"} <= set(conv)
    assert "LEFT" in conv["PHLIN"] and "ASSUMED" in conv["PFEC,GPatt"]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["PSXN,20", "PSXN,22", "PHTRO", "PHLIN", "PHSPD", "PFEC,GPatt",
                        "PFEC,GPhve", "VWVHW"]),
       st.lists(st.text(alphabet="0123456789.+-AMPTBVNKx", max_size=10), max_size=8))
def test_any_fields_never_raise(address: str, fields: list[str]) -> None:
    c = Counters()
    payloads = decode_sentence(enc.nmea(",".join([address, *fields])), c)
    assert c.decoded + c.unknown + c.malformed + c.out_of_range <= 1
    assert (c.decoded == 1) == bool(payloads)
    for x in payloads:
        if isinstance(x, Motion):
            assert x.pitch_deg is None or abs(x.pitch_deg) <= 90
            assert x.heave_m is None or abs(x.heave_m) <= 50
