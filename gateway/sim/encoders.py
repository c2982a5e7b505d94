"""Wire encoders of every device format: a value in the gateway convention -> exact bytes.

Every function here is pure: numbers in the gateway's one convention (``docs/interfaces.md``: heave
positive down, roll positive starboard down, pitch positive bow up, headings clockwise from true
north, rate of turn positive to starboard in deg/s, speeds in m/s, times in UTC nanoseconds) in,
the bytes a real device of that kind would put on the wire out, in *the device's own convention
and resolution*. They are the one source of encoders of the project: the simulator's devices
(:mod:`gateway.sim.devices`) and the driver tests (``tests/drivers/encoders.py`` re-exports this
module) use the same functions, and the tests decode every one of them back through the real
driver.

What is here:

* NMEA 0183 sentences, ``$`` through ``\\r\\n`` (:func:`nmea`, the driver's ``format_sentence``):
  HDT, THS, HDG, ROT, VTG, RMC, ZDA, GGA, VHW and the attitude sentences PASHR, PSXN,20/23/24,
  PHTRO, PHLIN, PHSPD, PFEC,GPatt/GPhve, XDR;
* TSS1 (27 ASCII bytes) and Kongsberg EM3000 (10 binary bytes);
* UBX frames (NAV-PVT, NAV-VELNED, any class/id), to interleave with NMEA on one port, with the
  driver's :func:`~drivers.ubx.ubx_checksum`;
* NMEA 2000: PGN payloads (126992, 127250, 127251, 127252, 127257, 129025, 129026, 130578), the
  29-bit identifier of priority/PGN/source (:func:`n2k_id`, the driver's ``make_id``) and the
  fast-packet split (:func:`fast_packet`, the driver's ``split_fast_packet``), :func:`n2k_frames`
  for both, and :func:`can_frame_bits` (a frame's length on the bus);
* MAVLink v2 packets (ATTITUDE, HIGHRES_IMU, GPS_RAW_INT, GLOBAL_POSITION_INT, SYSTEM_TIME),
  packed by pymavlink's generated dialect (``MAVLink(None)``: no file, no ``mavutil``, no clock)
  with the sequence number, system and component id given.

Resolution and rounding. The simulator's NMEA sentences round with ``round`` on the float
(ties to even, a rounded zero never "-0.00", directions wrapped to [0, 360) *after* rounding):

========================  ==================================================================
heading, course           0.01 deg, wrapped to [0, 360)
rate of turn ($--ROT)     0.01 deg/min
speed ($--VTG, $--RMC)    0.001 kn and 0.001 km/h (VTG: the decoder uses the km/h field when
                          it carries more significant digits)
position                  1e-6 arc minute (1.9 mm), integer arithmetic so 59.9999999' carries
time of day               0.01 s ($PASHR 0.001 s), rounded half up on the nanoseconds
roll, pitch               0.01 deg; heave 0.001 m
========================  ==================================================================

The binary formats and the remaining attitude sentences round the exact value of the float
(``fractions.Fraction``) to the nearest step of the field, ties to even (:func:`steps`,
:func:`fixed`). A value a format cannot represent raises ValueError, never a wrong frame.

Device conventions (each converted exactly as its decoder converts back): TSS1, EM3000, PASHR,
PHLIN and PFEC,GPhve heave positive UP; PSXN,23 heave positive down; PHLIN sway positive LEFT;
PHTRO pitch/roll as unsigned values with M/P, T/B letters; NMEA 2000 127252 heave positive up (the
decoder's assumption); angles of NMEA 2000 in 1e-4 rad, MAVLink in rad (FRD/NED, the gateway's
frame), ATTITUDE and HIGHRES_IMU rates as body rates (p, q, r) made from the Euler rates.

:data:`FORMATS` is the registry the scenario names formats from: ``name -> Encoder``, an encoder
taking one :class:`Measurement` (every quantity a device may report, None when it has none) and
returning one frame's bytes (serial formats: the bytes on the line; ``N2K-*``: the PGN's whole
message, which :func:`n2k_frames` cuts into CAN frames; ``MAVLINK-*``: one packet, one UDP
datagram). :data:`FORMAT_INFO` says for each how it travels (:class:`FormatInfo`: the link kind
``serial``/``can``/``udp``, the gateway driver that reads it, the PGN and priority, a typical
rate).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, date, datetime
from fractions import Fraction
from types import MappingProxyType

from pymavlink.dialects.v20 import common as _mavlink

# The wire primitives are the drivers' own (one copy each): what the simulator frames is framed
# exactly as the gateway unframes it. Re-exported under the names the simulator has used.
from drivers.nmea0183.framer import format_sentence as nmea
from drivers.nmea0183.sentences import PASHR_HEAVE_SIGN
from drivers.nmea2000.fastpacket import split_fast_packet as fast_packet
from drivers.nmea2000.ids import make_id as n2k_id
from drivers.ubx import ubx_checksum

__all__ = [
    "BUS_TRANSPORTS",
    "CAN_FORMATS",
    "FORMATS",
    "FORMAT_INFO",
    "FURUNO_HEAVE_UP",
    "GPS_LEAP_SECONDS",
    "KNOT_M_S",
    "N2K_FAST_PGNS",
    "NMEA_FORMATS",
    "SERIAL_FORMATS",
    "UDP_FORMATS",
    "Encoder",
    "FormatInfo",
    "Measurement",
    "body_rates",
    "can_frame_bits",
    "em3000",
    "fast_packet",
    "fixed",
    "gga",
    "gps_itow_ms",
    "hdg",
    "hdt",
    "mavlink_attitude",
    "mavlink_global_position_int",
    "mavlink_gps_raw_int",
    "mavlink_highres_imu",
    "mavlink_system_time",
    "n2k_frames",
    "n2k_id",
    "nav_pvt",
    "nav_velned",
    "nmea",
    "pashr",
    "pfec_gpatt",
    "pfec_gphve",
    "pgn126992",
    "pgn127250",
    "pgn127251",
    "pgn127252",
    "pgn127257",
    "pgn129025",
    "pgn129026",
    "pgn130578",
    "phlin",
    "phspd",
    "phtro",
    "psxn20",
    "psxn23",
    "psxn24",
    "rmc",
    "rot",
    "serial_driver",
    "steps",
    "ths",
    "tss1",
    "ubx",
    "ubx_checksum",
    "vhw",
    "vtg",
    "xdr",
    "zda",
]

#: One knot in m/s (1852 m per hour), as the decoders convert.
KNOT_M_S = 1852.0 / 3600.0

_EPOCH_ORDINAL = date(1970, 1, 1).toordinal()
_NS_PER_S = 1_000_000_000
_NS_PER_DAY = 86_400 * _NS_PER_S


# ---------------------------------------------------------------------------------------------
# Number formatting
# ---------------------------------------------------------------------------------------------


def steps(x: float | Fraction, per_unit: int | Fraction) -> int:
    """``x * per_unit`` rounded to the nearest integer (ties to even), exactly."""
    if isinstance(x, float) and not math.isfinite(x):
        raise ValueError(f"cannot encode {x!r}")
    return round(Fraction(x) * per_unit)


def fixed(x: float | Fraction, decimals: int, plus: bool = False) -> str:
    """``x`` as a decimal string with ``decimals`` digits, rounded exactly; never ``-0.00``."""
    m = steps(x, 10**decimals)
    sign = "-" if m < 0 else "+" if plus else ""
    whole, frac = divmod(abs(m), 10**decimals)
    return f"{sign}{whole}.{frac:0{decimals}d}" if decimals else f"{sign}{whole}"


def _check(name: str, v: int, lo: int, hi: int) -> int:
    if not lo <= v <= hi:
        raise ValueError(f"{name} {v} outside {lo}..{hi} in this format")
    return v


def _fix(x: float, decimals: int, plus: bool = False) -> str:
    """``x`` with ``decimals`` decimals; never "-0.00" (a rounded zero has no sign)."""
    if not math.isfinite(x):
        raise ValueError(f"cannot encode {x!r}")
    s = f"{x:+.{decimals}f}" if plus else f"{x:.{decimals}f}"
    if s.lstrip("+-").strip("0.") == "":
        s = ("+" if plus else "") + f"{0.0:.{decimals}f}"
    return s


def _angle360(deg: float, decimals: int = 2) -> str:
    """A direction rounded to ``decimals`` and wrapped to [0, 360) after rounding."""
    if not math.isfinite(deg):
        raise ValueError(f"cannot encode {deg!r}")
    scale = 10**decimals
    q = round(deg * scale) % (360 * scale)
    whole, frac = divmod(q, scale)
    return f"{whole}.{frac:0{decimals}d}" if decimals else f"{whole}"


def _latlon(value_deg: float, deg_digits: int, pos: str, neg: str) -> tuple[str, str]:
    """Degrees -> (``d..dmm.mmmmmm``, hemisphere), integer micro-minutes so rounding carries."""
    if not math.isfinite(value_deg):
        raise ValueError(f"cannot encode {value_deg!r}")
    um = round(abs(value_deg) * 60_000_000)
    deg, rem = divmod(um, 60_000_000)
    minutes, frac = divmod(rem, 1_000_000)
    hemi = neg if value_deg < 0 and um else pos
    return f"{deg:0{deg_digits}d}{minutes:02d}.{frac:06d}", hemi


def _utc_parts(t_utc_ns: int, decimals: int) -> tuple[str, date]:
    """(``hhmmss.ss..``, date) of a UTC instant rounded half up to ``decimals`` of a second."""
    unit = 10 ** (9 - decimals)
    q = (int(t_utc_ns) + unit // 2) // unit
    secs, frac = divmod(q, 10**decimals)
    day, sod = divmod(secs, 86_400)
    hh, rem = divmod(sod, 3600)
    mm, ss = divmod(rem, 60)
    hms = f"{hh:02d}{mm:02d}{ss:02d}" + (f".{frac:0{decimals}d}" if decimals else "")
    return hms, date.fromordinal(_EPOCH_ORDINAL + day)


def _knots(speed_m_s: float) -> str:
    return _fix(speed_m_s / KNOT_M_S, 3)


def _kmh(speed_m_s: float) -> str:
    return _fix(speed_m_s * 3.6, 3)


def _talker(t: str) -> str:
    if len(t) != 2 or not t.isalnum() or not t.isupper():
        raise ValueError(f"talker must be two upper-case letters or digits, not {t!r}")
    return t


def _wrap180(deg: float) -> float:
    """A direction in (-180, 180]."""
    w = math.fmod(deg, 360.0)
    if w > 180.0:
        w -= 360.0
    elif w <= -180.0:
        w += 360.0
    return w


# ---------------------------------------------------------------------------------------------
# NMEA 0183: standard sentences (any talker)
# ---------------------------------------------------------------------------------------------


def hdt(heading_deg: float, talker: str = "HE") -> bytes:
    """``$--HDT,x.xx,T``: true heading."""
    return nmea(f"{_talker(talker)}HDT,{_angle360(heading_deg)},T")


def ths(heading_deg: float, talker: str = "HE", mode: str = "A") -> bytes:
    """``$--THS,x.xx,A``: true heading and status (A autonomous)."""
    return nmea(f"{_talker(talker)}THS,{_angle360(heading_deg)},{mode}")


def hdg(heading_deg: float, talker: str = "HE") -> bytes:
    """``$--HDG,x.xx,0.00,E,0.00,E``: a sensor heading with zero deviation and variation, which the
    decoder sums to the true heading."""
    return nmea(f"{_talker(talker)}HDG,{_angle360(heading_deg)},0.00,E,0.00,E")


def rot(rot_deg_s: float, talker: str = "HE") -> bytes:
    """``$--ROT,x.xx,A``: rate of turn in deg/min, negative bow to port (= the gateway's sign)."""
    return nmea(f"{_talker(talker)}ROT,{_fix(rot_deg_s * 60.0, 2)},A")


def vtg(sog_m_s: float, cog_deg: float, talker: str = "GP", mode: str = "D") -> bytes:
    """``$--VTG,cog,T,,M,kn,N,kmh,K,mode``: course and speed over ground."""
    return nmea(f"{_talker(talker)}VTG,{_angle360(cog_deg)},T,,M,{_knots(sog_m_s)},N,"
                f"{_kmh(sog_m_s)},K,{mode}")


def rmc(t_utc_ns: int, lat_deg: float, lon_deg: float, sog_m_s: float, cog_deg: float,
        talker: str = "GP", mode: str = "D") -> bytes:
    """``$--RMC,hhmmss.ss,A,lat,N,lon,E,kn,cog,ddmmyy,,,mode``."""
    hms, d = _utc_parts(t_utc_ns, 2)
    la, ns = _latlon(lat_deg, 2, "N", "S")
    lo, ew = _latlon(lon_deg, 3, "E", "W")
    return nmea(f"{_talker(talker)}RMC,{hms},A,{la},{ns},{lo},{ew},{_knots(sog_m_s)},"
                f"{_angle360(cog_deg)},{d.day:02d}{d.month:02d}{d.year % 100:02d},,,{mode}")


def zda(t_utc_ns: int, talker: str = "GP") -> bytes:
    """``$--ZDA,hhmmss.ss,dd,mm,yyyy,00,00``: UTC time and date."""
    hms, d = _utc_parts(t_utc_ns, 2)
    return nmea(f"{_talker(talker)}ZDA,{hms},{d.day:02d},{d.month:02d},{d.year:04d},00,00")


def gga(t_utc_ns: int, lat_deg: float, lon_deg: float, alt_m: float, quality: int = 2,
        n_sat: int = 12, hdop: float = 0.7, geoid_sep_m: float = 41.0,
        talker: str = "GP") -> bytes:
    """``$--GGA,hhmmss.ss,lat,N,lon,E,q,nn,hdop,alt,M,sep,M,,``: fix data (quality 2 = DGPS)."""
    hms, _d = _utc_parts(t_utc_ns, 2)
    la, ns = _latlon(lat_deg, 2, "N", "S")
    lo, ew = _latlon(lon_deg, 3, "E", "W")
    return nmea(f"{_talker(talker)}GGA,{hms},{la},{ns},{lo},{ew},{quality},{n_sat:02d},"
                f"{_fix(hdop, 1)},{_fix(alt_m, 3)},M,{_fix(geoid_sep_m, 1)},M,,")


def vhw(stw_m_s: float, heading_deg: float | None = None, talker: str = "VW") -> bytes:
    """``$--VHW,hdg,T,,M,kn,N,kmh,K``: speed through the water (and true heading when given)."""
    h = "" if heading_deg is None else _angle360(heading_deg)
    return nmea(f"{_talker(talker)}VHW,{h},T,,M,{_fix(stw_m_s / KNOT_M_S, 3)},N,"
                f"{_fix(stw_m_s * 3.6, 3)},K")


def xdr(roll_deg: float, pitch_deg: float, talker: str = "II", decimals: int = 1) -> bytes:
    """``$--XDR,A,pitch,D,PTCH,A,roll,D,ROLL``: attitude transducers (pitch + bow up, roll +
    starboard down: the gateway's signs), ``decimals`` digits (Airmar sends one)."""
    return nmea(f"{_talker(talker)}XDR,A,{fixed(pitch_deg, decimals)},D,PTCH,"
                f"A,{fixed(roll_deg, decimals)},D,ROLL")


# ---------------------------------------------------------------------------------------------
# NMEA 0183: proprietary attitude sentences (fixed address)
# ---------------------------------------------------------------------------------------------


def pashr(t_utc_ns: int, heading_deg: float, roll_deg: float, pitch_deg: float, heave_m: float,
          roll_sd_deg: float = 0.01, pitch_sd_deg: float = 0.01,
          heading_sd_deg: float = 0.05) -> bytes:
    """``$PASHR,hhmmss.sss,hdg,T,roll,pitch,heave,roll_sd,pitch_sd,hdg_sd,1,1``.

    Roll (starboard down) and pitch (bow up) are the gateway's signs; the heave is sent in the
    device convention the decoder assumes, ``heave_device = PASHR_HEAVE_SIGN * heave_m`` (up).
    """
    hms, _d = _utc_parts(t_utc_ns, 3)
    return nmea(f"PASHR,{hms},{_angle360(heading_deg)},T,{_fix(roll_deg, 2, True)},"
                f"{_fix(pitch_deg, 2, True)},{_fix(PASHR_HEAVE_SIGN * heave_m, 3, True)},"
                f"{_fix(roll_sd_deg, 3)},{_fix(pitch_sd_deg, 3)},{_fix(heading_sd_deg, 3)},1,1")


def psxn23(roll_deg: float, pitch_deg: float, heading_deg: float, heave_m: float) -> bytes:
    """``$PSXN,23,roll,pitch,heading,heave`` (Seatex): roll positive port up (= starboard down),
    pitch bow up, heave positive down: the gateway convention as it is."""
    return nmea(f"PSXN,23,{_fix(roll_deg, 2)},{_fix(pitch_deg, 2)},{_angle360(heading_deg)},"
                f"{_fix(heave_m, 3)}")


def psxn24(roll_rate_deg_s: float, pitch_rate_deg_s: float, yaw_rate_deg_s: float,
           heave_rate_m_s: float) -> bytes:
    """Seatex ``$PSXN,24``: rates positive port up, bow up, bow to starboard; vertical + down."""
    return nmea(f"PSXN,24,{fixed(roll_rate_deg_s, 2)},{fixed(pitch_rate_deg_s, 2)},"
                f"{fixed(yaw_rate_deg_s, 2)},{fixed(heave_rate_m_s, 2)}")


def psxn20(horiz: int = 0, height: int = 0, heading: int = 0, roll_pitch: int = 0) -> bytes:
    """Seatex ``$PSXN,20`` quality digits: 0 normal, 1 reduced performance, 2 invalid."""
    return nmea(f"PSXN,20,{horiz},{height},{heading},{roll_pitch}")


def phtro(pitch_deg: float, roll_deg: float) -> bytes:
    """iXblue ``$PHTRO``: unsigned pitch with M (bow up) / P (bow down), roll with T (port up) /
    B (port down)."""
    p = fixed(abs(pitch_deg), 2)
    r = fixed(abs(roll_deg), 2)
    return nmea(f"PHTRO,{p},{'P' if pitch_deg < 0 else 'M'},{r},{'B' if roll_deg < 0 else 'T'}")


def phlin(surge_m: float, sway_m: float, heave_m: float) -> bytes:
    """iXblue ``$PHLIN``: surge + forward, sway + LEFT (port), heave + UP, metres, 3 decimals."""
    return nmea(f"PHLIN,{fixed(surge_m, 3)},{fixed(-sway_m, 3)},{fixed(-heave_m, 3)}")


def phspd(surge_m_s: float, sway_m_s: float, heave_m_s: float) -> bytes:
    """iXblue ``$PHSPD``: speeds + forward, + LEFT, + UP, m/s, 3 decimals."""
    return nmea(f"PHSPD,{fixed(surge_m_s, 3)},{fixed(-sway_m_s, 3)},{fixed(-heave_m_s, 3)}")


#: The Furuno signs the driver assumes (``drivers.nmea0183.sentences.PFEC_*``): pitch + bow up,
#: roll + starboard down, heave + up. Kept here on their own so that the encoder does not read
#: the decoder's constants (the round-trip tests would not catch a sign flipped on both sides).
FURUNO_HEAVE_UP = True


def pfec_gpatt(heading_deg: float, pitch_deg: float, roll_deg: float,
               checksum: bool = True) -> bytes:
    """Furuno ``$PFEC,GPatt`` (version 2.0 with checksum; 1.5 without), one decimal, signed."""
    return nmea(f"PFEC,GPatt,{fixed(heading_deg, 1)},{fixed(pitch_deg, 1, plus=True)},"
                f"{fixed(roll_deg, 1, plus=True)}", checksum)


def pfec_gphve(heave_m: float, valid: bool = True, checksum: bool = True) -> bytes:
    """Furuno ``$PFEC,GPhve``: heave m (+ up, assumed), three decimals, status A/V."""
    h = -heave_m if FURUNO_HEAVE_UP else heave_m
    return nmea(f"PFEC,GPhve,{fixed(h, 3)},{'A' if valid else 'V'}", checksum)


# ---------------------------------------------------------------------------------------------
# TSS1 and EM3000
# ---------------------------------------------------------------------------------------------


def tss1(heave_m: float, roll_deg: float, pitch_deg: float, status: str = "F",
         horizontal_acc_m_s2: float = 0.0, vertical_acc_m_s2: float = 0.0) -> bytes:
    """A 27-byte TSS1 frame.

    The device sends heave positive UP in cm, roll positive port up (= starboard down) and pitch
    positive bow up in 0.01 deg, horizontal acceleration in 3.83 cm/s2 steps (unsigned), vertical
    acceleration in 0.0625 cm/s2 steps (two's complement, positive up; the argument is positive
    down like heave).
    """
    if status not in "UuGgHhFf" or len(status) != 1:
        raise ValueError(f"bad TSS1 status {status!r}")
    heave_up = _check("heave", -steps(heave_m, 100), -9999, 9999)
    roll = _check("roll", steps(roll_deg, 100), -9999, 9999)
    pitch = _check("pitch", steps(pitch_deg, 100), -9999, 9999)
    xx = _check("horizontal acceleration", steps(horizontal_acc_m_s2, Fraction(100_00, 383)),
                0, 255)
    aaaa = _check("vertical acceleration", -steps(vertical_acc_m_s2, 1600), -32768, 32767)

    def signed(v: int) -> str:
        return f"{'-' if v < 0 else ' '}{abs(v):04d}"

    return (f":{xx:02X}{aaaa & 0xFFFF:04X} {signed(heave_up)}{status}{signed(roll)} "
            f"{signed(pitch)}\r\n").encode("ascii")


def em3000(roll_deg: float, pitch_deg: float, heave_m: float, heading_deg: float,
           status: int = 0x90) -> bytes:
    """A 10-byte Kongsberg EM Attitude 3000 frame: status, 90h, roll, pitch, heave, heading LE.

    Device: roll positive port up, pitch positive bow up (0.01 deg, int16), heave positive UP
    (cm, int16), heading 0.01 deg (uint16, wrapped to 0..359.99).
    """
    if status not in (0x00, *range(0x90, 0xB0)):
        raise ValueError(f"bad EM3000 status {status:#x}")
    roll = _check("roll", steps(roll_deg, 100), -32768, 32767)
    pitch = _check("pitch", steps(pitch_deg, 100), -32768, 32767)
    heave_up = _check("heave", -steps(heave_m, 100), -32768, 32767)
    heading = _check("heading", steps(heading_deg, 100) % 36000, 0, 65535)
    return struct.pack("<BBhhhH", status, 0x90, roll, pitch, heave_up, heading)


# ---------------------------------------------------------------------------------------------
# UBX
# ---------------------------------------------------------------------------------------------

#: GPS - UTC in seconds since 2017-01-01 (IERS Bulletin C: no leap second announced since).
GPS_LEAP_SECONDS = 18
_GPS_EPOCH_NS = int(datetime(1980, 1, 6, tzinfo=UTC).timestamp()) * _NS_PER_S
_WEEK_MS = 7 * 86_400_000


def gps_itow_ms(t_utc_ns: int) -> int:
    """The GPS time of week in ms of a UTC instant (UBX ``iTOW``), rounded to the millisecond."""
    gps_ms = (int(t_utc_ns) - _GPS_EPOCH_NS + GPS_LEAP_SECONDS * _NS_PER_S + 500_000) // 1_000_000
    return gps_ms % _WEEK_MS


def _norm(*v: int) -> int:
    """Euclidean norm of integer steps, rounded to a step."""
    return round(math.hypot(*v))


def ubx(cls: int, mid: int, payload: bytes) -> bytes:
    """A UBX frame: B5h 62h, class, id, length LE, payload, CK_A, CK_B."""
    body = struct.pack("<BBH", cls, mid, len(payload)) + payload
    return b"\xb5\x62" + body + ubx_checksum(body)


def nav_pvt(
    *,
    t_utc_ns: int | None = None,
    lat_deg: float = 0.0,
    lon_deg: float = 0.0,
    alt_m: float = 0.0,
    vn_m_s: float = 0.0,
    ve_m_s: float = 0.0,
    vd_m_s: float = 0.0,
    sog_m_s: float | None = None,
    cog_deg: float = 0.0,
    speed_acc_m_s: float = 0.1,
    fix_type: int = 3,
    gnss_fix_ok: bool = True,
    diff_soln: bool = False,
    carr_soln: int = 0,
    num_sv: int = 12,
    itow_ms: int = 0,
    length: int = 92,
) -> bytes:
    """A UBX NAV-PVT frame (01h 07h): velocities in mm/s NED, lat/lon 1e-7 deg, hMSL mm.

    ``t_utc_ns`` None sends an invalid date and time (valid flags 0). ``sog_m_s`` defaults to the
    horizontal norm of (vn, ve) at the format's resolution.
    """
    valid = 0
    y = mo = d = h = mi = s = nano = 0
    if t_utc_ns is not None:
        sec, nano = divmod(t_utc_ns, 1_000_000_000)
        dt = datetime.fromtimestamp(sec, UTC)
        y, mo, d, h, mi, s = dt.year, dt.month, dt.day, dt.hour, dt.minute, dt.second
        valid = 0x07  # validDate | validTime | fullyResolved
    vel_n = steps(vn_m_s, 1000)
    vel_e = steps(ve_m_s, 1000)
    vel_d = steps(vd_m_s, 1000)
    g = _norm(vel_n, vel_e) if sog_m_s is None else steps(sog_m_s, 1000)
    flags = (0x01 if gnss_fix_ok else 0) | (0x02 if diff_soln else 0) | (carr_soln & 3) << 6
    body = struct.pack(
        "<IHBBBBBBIiBBBBiiiiIIiiiiiIIH",
        itow_ms, y, mo, d, h, mi, s, valid, 50, nano, fix_type, flags, 0, num_sv,
        steps(lon_deg, 10_000_000), steps(lat_deg, 10_000_000), steps(alt_m, 1000) + 40_000,
        steps(alt_m, 1000), 1500, 2500, vel_n, vel_e, vel_d, g, steps(cog_deg, 100_000),
        steps(speed_acc_m_s, 1000), 50_000, 150,
    )
    if length == 92:
        body += bytes(6) + struct.pack("<ihH", 0, 0, 0)
    elif length == 84:
        body += bytes(6)
    else:
        raise ValueError("NAV-PVT is 84 or 92 bytes")
    assert len(body) == length
    return ubx(0x01, 0x07, body)


def nav_velned(*, vn_m_s: float = 0.0, ve_m_s: float = 0.0, vd_m_s: float = 0.0,
               sog_m_s: float | None = None, cog_deg: float = 0.0, speed_acc_m_s: float = 0.1,
               itow_ms: int = 0) -> bytes:
    """A UBX NAV-VELNED frame (01h 12h): velocities in cm/s NED, heading of motion 1e-5 deg."""
    vel_n, vel_e, vel_d = steps(vn_m_s, 100), steps(ve_m_s, 100), steps(vd_m_s, 100)
    g = _norm(vel_n, vel_e) if sog_m_s is None else steps(sog_m_s, 100)
    speed = _norm(vel_n, vel_e, vel_d)
    body = struct.pack("<IiiiIIiII", itow_ms, vel_n, vel_e, vel_d, speed, g,
                       steps(cog_deg, 100_000), steps(speed_acc_m_s, 100), 100_000)
    return ubx(0x01, 0x12, body)


# ---------------------------------------------------------------------------------------------
# NMEA 2000: identifiers, fast packets, PGN payloads
# ---------------------------------------------------------------------------------------------

#: The PGNs encoded here that travel as fast packets (the standard's whole list is
#: ``drivers.nmea2000.FAST_PGNS``).
N2K_FAST_PGNS: frozenset[int] = frozenset({130578})

_I16_NA = 0x7FFF
_U16_NA = 0xFFFF
_I32_NA = 0x7FFFFFFF


def n2k_frames(pgn: int, message: bytes, source: int, priority: int = 2,
               sequence: int = 0) -> list[tuple[int, bytes]]:
    """``(29-bit id, data)`` of each CAN frame carrying ``message``: one frame of up to 8 bytes,
    or the fast-packet frames (:data:`N2K_FAST_PGNS`) with sequence id ``sequence``."""
    can_id = n2k_id(priority, pgn, source)
    if pgn in N2K_FAST_PGNS:
        return [(can_id, f) for f in fast_packet(message, sequence)]
    _check("single-frame length", len(message), 0, 8)
    return [(can_id, bytes(message))]


def can_frame_bits(n_data: int) -> int:
    """Bits an extended (29-bit) CAN data frame of ``n_data`` bytes occupies on the bus, the
    3-bit interframe space included and stuff bits left out (they add up to 24 % more):
    SOF 1, identifier 11 + 18, SRR, IDE, RTR, r1, r0, DLC 4, data, CRC 15 + delimiter, ACK 2,
    EOF 7, IFS 3 = 67 + 8 n (131 bits, 524 us at 250 kbit/s, for 8 bytes)."""
    return 67 + 8 * _check("CAN data length", n_data, 0, 8)


def _angle4(deg: float) -> int:
    """An angle in 1e-4 rad."""
    return steps(math.radians(deg), 10_000)


def _dir4(deg: float) -> int:
    """A direction in 1e-4 rad, [0, 2 pi]."""
    if not math.isfinite(deg):
        raise ValueError(f"cannot encode {deg!r}")
    return _check("direction", _angle4(deg % 360.0), 0, 62832)


def _i16(name: str, v: int | None) -> int:
    return _I16_NA if v is None else _check(name, v, -0x8000, 0x7FFC)


def _sid(sid: int) -> int:
    return _check("SID", sid, 0, 255)


def pgn126992(t_utc_ns: int, sid: int = 0xFF, time_source: int = 0) -> bytes:
    """126992 System Time: SID, time source (4 bits: 0 GPS) | reserved, date (days since
    1970-01-01, uint16), time of day (1e-4 s, uint32), rounded half up."""
    q = (int(t_utc_ns) + 50_000) // 100_000
    days, tod = divmod(q, 864_000_000)
    return struct.pack("<BBHI", _sid(sid), 0xF0 | _check("time source", time_source, 0, 15),
                       _check("date", days, 0, 0xFFFC), tod)


def pgn127250(heading_deg: float, sid: int = 0xFF, deviation_deg: float | None = None,
              variation_deg: float | None = None, magnetic: bool = False) -> bytes:
    """127250 Vessel Heading: SID, heading (1e-4 rad, uint16), deviation and variation (1e-4 rad,
    int16, E positive; not available when None), reference (0 true, 1 magnetic) | reserved."""
    dev = None if deviation_deg is None else _angle4(deviation_deg)
    var = None if variation_deg is None else _angle4(variation_deg)
    return struct.pack("<BHhhB", _sid(sid), _dir4(heading_deg), _i16("deviation", dev),
                       _i16("variation", var), 0xFC | (1 if magnetic else 0))


def pgn127251(rot_deg_s: float, sid: int = 0xFF) -> bytes:
    """127251 Rate of Turn: SID, rate (int32, 1e-6/32 rad/s, positive to starboard), 3 reserved."""
    rate = _check("rate of turn", steps(math.radians(rot_deg_s), 32_000_000),
                  -0x80000000, 0x7FFFFFFC)
    return struct.pack("<Bi", _sid(sid), rate) + b"\xff\xff\xff"


def pgn127252(heave_m: float, sid: int = 0xFF) -> bytes:
    """127252 Heave: SID, heave (int16, 0.01 m, sent positive UP: the decoder's assumption),
    delay not available, reserved."""
    return struct.pack("<Bh", _sid(sid), _i16("heave", -steps(heave_m, 100))) + b"\xff" * 5


def pgn127257(heading_deg: float | None, pitch_deg: float | None, roll_deg: float | None,
              sid: int = 0xFF) -> bytes:
    """127257 Attitude: SID, yaw, pitch, roll (int16, 1e-4 rad; yaw as a heading in
    (-180, 180], pitch + bow up, roll + starboard down; not available when None), reserved."""
    yaw = None if heading_deg is None else _angle4(_wrap180(heading_deg))
    pitch = None if pitch_deg is None else _angle4(pitch_deg)
    roll = None if roll_deg is None else _angle4(roll_deg)
    return struct.pack("<Bhhh", _sid(sid), _i16("yaw", yaw), _i16("pitch", pitch),
                       _i16("roll", roll)) + b"\xff"


def pgn129025(lat_deg: float, lon_deg: float) -> bytes:
    """129025 Position, Rapid Update: latitude, longitude (int32, 1e-7 deg)."""
    lat = _check("latitude", steps(lat_deg, 10_000_000), -900_000_000, 900_000_000)
    lon = _check("longitude", steps(lon_deg, 10_000_000), -1_800_000_000, 1_800_000_000)
    return struct.pack("<ii", lat, lon)


def pgn129026(sog_m_s: float, cog_deg: float, sid: int = 0xFF, magnetic: bool = False) -> bytes:
    """129026 COG & SOG, Rapid Update: SID, reference (0 true) | reserved, COG (uint16, 1e-4
    rad), SOG (uint16, 0.01 m/s), 2 reserved."""
    sog = _check("speed over ground", steps(sog_m_s, 100), 0, 0xFFFC)
    return struct.pack("<BBHH", _sid(sid), 0xFC | (1 if magnetic else 0), _dir4(cog_deg),
                       sog) + b"\xff\xff"


def pgn130578(stw_m_s: float | None, transverse_water_m_s: float | None = None,
              longitudinal_ground_m_s: float | None = None,
              transverse_ground_m_s: float | None = None,
              stern_water_m_s: float | None = None,
              stern_ground_m_s: float | None = None) -> bytes:
    """130578 Vessel Speed Components (12 bytes, a fast packet): longitudinal and transverse
    water-referenced, longitudinal and transverse ground-referenced, stern water- and
    ground-referenced transverse speeds, int16 0.001 m/s, longitudinal + ahead, transverse +
    starboard; not available when None."""
    vals = (stw_m_s, transverse_water_m_s, longitudinal_ground_m_s, transverse_ground_m_s,
            stern_water_m_s, stern_ground_m_s)
    raw = [_i16("speed component", None if v is None else steps(v, 1000)) for v in vals]
    return struct.pack("<hhhhhh", *raw)


# ---------------------------------------------------------------------------------------------
# MAVLink (pymavlink's common dialect, v2 framing)
# ---------------------------------------------------------------------------------------------

#: Standard gravity, m/s2 (HIGHRES_IMU's specific force at rest).
_G = 9.80665


def body_rates(roll_deg: float, pitch_deg: float, roll_rate_deg_s: float,
               pitch_rate_deg_s: float, rot_deg_s: float) -> tuple[float, float, float]:
    """Body rates (p, q, r) in deg/s from z-y-x Euler angles and their rates (Fossen 2021,
    eq. 2.41): the inverse of the MAVLink decoder's Euler rates."""
    ph, th = math.radians(roll_deg), math.radians(pitch_deg)
    p = roll_rate_deg_s - rot_deg_s * math.sin(th)
    q = pitch_rate_deg_s * math.cos(ph) + rot_deg_s * math.sin(ph) * math.cos(th)
    r = -pitch_rate_deg_s * math.sin(ph) + rot_deg_s * math.cos(ph) * math.cos(th)
    return p, q, r


def _mav(seq: int, system_id: int, component_id: int) -> _mavlink.MAVLink:
    """A fresh packer (no file: nothing is written anywhere) with the given sequence number."""
    m = _mavlink.MAVLink(None, srcSystem=_check("system id", system_id, 0, 255),
                         srcComponent=_check("component id", component_id, 0, 255))
    m.seq = seq % 256
    return m


def _rad(deg: float) -> float:
    if not math.isfinite(deg):
        raise ValueError(f"cannot encode {deg!r}")
    return math.radians(deg)


def _cdeg(deg: float) -> int:
    """A direction in centidegrees, 0..35999."""
    if not math.isfinite(deg):
        raise ValueError(f"cannot encode {deg!r}")
    return steps(deg, 100) % 36000


def mavlink_attitude(time_boot_ms: int, roll_deg: float, pitch_deg: float, heading_deg: float,
                     roll_rate_deg_s: float = 0.0, pitch_rate_deg_s: float = 0.0,
                     rot_deg_s: float = 0.0, *, seq: int = 0, system_id: int = 1,
                     component_id: int = 1) -> bytes:
    """ATTITUDE (30): roll (right wing down), pitch (nose up), yaw (heading in (-180, 180]), rad;
    rollspeed/pitchspeed/yawspeed the body rates (p, q, r) of the given Euler rates, rad/s."""
    p, q, r = body_rates(roll_deg, pitch_deg, roll_rate_deg_s, pitch_rate_deg_s, rot_deg_s)
    e = _mav(seq, system_id, component_id)
    msg = e.attitude_encode(time_boot_ms % 2**32, _rad(roll_deg), _rad(pitch_deg),
                            _rad(_wrap180(heading_deg)), _rad(p), _rad(q), _rad(r))
    return bytes(msg.pack(e))


def mavlink_highres_imu(time_usec: int, roll_deg: float, pitch_deg: float,
                        roll_rate_deg_s: float = 0.0, pitch_rate_deg_s: float = 0.0,
                        rot_deg_s: float = 0.0, *, seq: int = 0, system_id: int = 1,
                        component_id: int = 1) -> bytes:
    """HIGHRES_IMU (105): body rates x/y/zgyro (rad/s) of the given Euler rates; the specific
    force of gravity alone in x/y/zacc (m/s2, FRD); 1013.25 hPa, 20 degC; fields_updated
    acceleration, gyro, pressure and temperature (no magnetometer)."""
    p, q, r = body_rates(roll_deg, pitch_deg, roll_rate_deg_s, pitch_rate_deg_s, rot_deg_s)
    ph, th = _rad(roll_deg), _rad(pitch_deg)
    ax, ay, az = _G * math.sin(th), -_G * math.cos(th) * math.sin(ph), \
        -_G * math.cos(th) * math.cos(ph)
    e = _mav(seq, system_id, component_id)
    msg = e.highres_imu_encode(time_usec, ax, ay, az, _rad(p), _rad(q), _rad(r), 0.0, 0.0, 0.0,
                               1013.25, 0.0, 0.0, 20.0, 0x123F)
    return bytes(msg.pack(e))


def mavlink_gps_raw_int(time_usec: int, lat_deg: float, lon_deg: float, alt_m: float,
                        sog_m_s: float, cog_deg: float, *, fix_type: int = 3, hdop: float = 0.7,
                        vdop: float = 1.2, satellites_visible: int = 12,
                        vel_acc_m_s: float | None = None, seq: int = 0, system_id: int = 1,
                        component_id: int = 1) -> bytes:
    """GPS_RAW_INT (24): lat/lon degE7, alt mm above MSL, eph/epv DOP x 100, vel cm/s, cog cdeg
    (0..35999), vel_acc mm/s (0 = not sent), no GPS yaw."""
    vel = _check("ground speed", steps(sog_m_s, 100), 0, 65534)
    acc = 0 if vel_acc_m_s is None else _check("vel_acc", steps(vel_acc_m_s, 1000), 1,
                                               2**32 - 1)
    e = _mav(seq, system_id, component_id)
    msg = e.gps_raw_int_encode(
        time_usec, _check("fix type", fix_type, 0, 8),
        _check("latitude", steps(lat_deg, 10_000_000), -900_000_000, 900_000_000),
        _check("longitude", steps(lon_deg, 10_000_000), -1_800_000_000, 1_800_000_000),
        steps(alt_m, 1000), steps(hdop, 100), steps(vdop, 100), vel, _cdeg(cog_deg),
        satellites_visible, vel_acc=acc)
    return bytes(msg.pack(e))


def mavlink_global_position_int(time_boot_ms: int, lat_deg: float, lon_deg: float,
                                alt_m: float, vn_m_s: float, ve_m_s: float, vd_m_s: float,
                                heading_deg: float | None = None, relative_alt_m: float = 0.0,
                                *, seq: int = 0, system_id: int = 1,
                                component_id: int = 1) -> bytes:
    """GLOBAL_POSITION_INT (33): lat/lon degE7, alt mm MSL, relative_alt mm, vx/vy/vz cm/s NED
    (int16), hdg cdeg (65535 when None)."""

    def cm_s(name: str, v: float) -> int:
        return _check(name, steps(v, 100), -32768, 32767)

    e = _mav(seq, system_id, component_id)
    msg = e.global_position_int_encode(
        time_boot_ms % 2**32,
        _check("latitude", steps(lat_deg, 10_000_000), -900_000_000, 900_000_000),
        _check("longitude", steps(lon_deg, 10_000_000), -1_800_000_000, 1_800_000_000),
        steps(alt_m, 1000), steps(relative_alt_m, 1000), cm_s("vx", vn_m_s), cm_s("vy", ve_m_s),
        cm_s("vz", vd_m_s), 65535 if heading_deg is None else _cdeg(heading_deg))
    return bytes(msg.pack(e))


def mavlink_system_time(t_utc_ns: int, time_boot_ms: int, *, seq: int = 0, system_id: int = 1,
                        component_id: int = 1) -> bytes:
    """SYSTEM_TIME (2): time_unix_usec (UTC, rounded half up), time_boot_ms."""
    e = _mav(seq, system_id, component_id)
    msg = e.system_time_encode((int(t_utc_ns) + 500) // 1000, time_boot_ms % 2**32)
    return bytes(msg.pack(e))


# ---------------------------------------------------------------------------------------------
# The registry
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Measurement:
    """What one device measured at one epoch, gateway convention; None = not measured.

    ``t_utc_ns`` is the device's own time tag of the data (a GNSS receiver's epoch); ``talker``
    overrides the standard sentences' default talker (HE gyro, GP GNSS, VW log). A few fields
    are not measurements but what some formats carry beside them: ``t_boot_ns`` (the device's
    time since power-on: MAVLink ``time_boot_ms``/``time_usec``), ``seq`` (the device's message
    counter: the MAVLink packet sequence number, mod 256, and the NMEA 2000 SID that ties the
    PGNs of one epoch together, mod 253), ``system_id`` and ``component_id`` (MAVLink).
    """

    t_utc_ns: int = 0
    heading_deg: float | None = None
    rot_deg_s: float | None = None
    heave_m: float | None = None
    roll_deg: float | None = None
    pitch_deg: float | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_m: float | None = None
    sog_m_s: float | None = None
    cog_deg: float | None = None
    stw_m_s: float | None = None
    roll_sd_deg: float = 0.01
    pitch_sd_deg: float = 0.01
    heading_sd_deg: float = 0.05
    talker: str | None = None
    vn_m_s: float | None = None
    ve_m_s: float | None = None
    vd_m_s: float | None = None
    roll_rate_deg_s: float | None = None
    pitch_rate_deg_s: float | None = None
    surge_m: float | None = None
    sway_m: float | None = None
    speed_acc_m_s: float = 0.1
    t_boot_ns: int = 0
    seq: int = 0
    system_id: int = 1
    component_id: int = 1


Encoder = Callable[[Measurement], bytes]

#: How a format's bytes travel: a serial line, an NMEA 2000 (CAN) bus, MAVLink over UDP.
BUS_TRANSPORTS = ("can", "udp")


@dataclass(frozen=True, slots=True)
class FormatInfo:
    """How one format of :data:`FORMATS` travels and who reads it.

    Attributes
    ----------
    transport : {"serial", "can", "udp"}
        The link a device sending it has (:mod:`gateway.sim.scenario`: ``transport``).
    driver : str
        The gateway driver that reads it (``drivers.DRIVERS``).
    kind : str
        The key the driver counts it under in ``by_kind`` (``"PSXN,23"``, ``"NAV-PVT"``,
        ``"127250"``, ``"ATTITUDE"`` ...).
    checksum : bool
        It carries a checksum the scenario's ``checksum`` fault can spoil (NMEA ``*hh``, UBX).
    pgn, priority : int
        NMEA 2000: the PGN and the priority of its identifier.
    typical_hz : float, optional
        The rate such a device commonly sends it at (documentation, and the example scenarios).
    """

    transport: str
    driver: str
    kind: str
    checksum: bool = False
    pgn: int | None = None
    priority: int = 2
    typical_hz: float | None = None


def _need(m: Measurement, *names: str) -> tuple[float, ...]:
    out: list[float] = []
    for n in names:
        v = getattr(m, n)
        if v is None:
            raise ValueError(f"the format needs {n}, which this measurement does not have")
        out.append(float(v))
    return tuple(out)


def _ned(m: Measurement) -> tuple[float, float, float]:
    """(vn, ve, vd): the measured components, else made from speed and course (vd 0)."""
    if m.vn_m_s is not None and m.ve_m_s is not None:
        return float(m.vn_m_s), float(m.ve_m_s), float(m.vd_m_s or 0.0)
    sog, cog = _need(m, "sog_m_s", "cog_deg")
    c = math.radians(cog)
    return sog * math.cos(c), sog * math.sin(c), float(m.vd_m_s or 0.0)


def _sog_cog(m: Measurement) -> tuple[float, float]:
    """(sog, cog): the measured values, else made from vn and ve."""
    if m.sog_m_s is not None and m.cog_deg is not None:
        return float(m.sog_m_s), float(m.cog_deg)
    vn, ve = _need(m, "vn_m_s", "ve_m_s")
    return math.hypot(vn, ve), math.degrees(math.atan2(ve, vn)) % 360.0


def _rates(m: Measurement) -> tuple[float, float, float]:
    p, q, r = _need(m, "roll_rate_deg_s", "pitch_rate_deg_s", "rot_deg_s")
    return p, q, r


def _hdt(m: Measurement) -> bytes:
    (h,) = _need(m, "heading_deg")
    return hdt(h, m.talker or "HE")


def _ths(m: Measurement) -> bytes:
    (h,) = _need(m, "heading_deg")
    return ths(h, m.talker or "HE")


def _hdg(m: Measurement) -> bytes:
    (h,) = _need(m, "heading_deg")
    return hdg(h, m.talker or "HE")


def _rot(m: Measurement) -> bytes:
    (r,) = _need(m, "rot_deg_s")
    return rot(r, m.talker or "HE")


def _vtg(m: Measurement) -> bytes:
    sog, cog = _sog_cog(m)
    return vtg(sog, cog, m.talker or "GP")


def _rmc(m: Measurement) -> bytes:
    lat, lon = _need(m, "lat_deg", "lon_deg")
    sog, cog = _sog_cog(m)
    return rmc(m.t_utc_ns, lat, lon, sog, cog, m.talker or "GP")


def _zda(m: Measurement) -> bytes:
    return zda(m.t_utc_ns, m.talker or "GP")


def _gga(m: Measurement) -> bytes:
    lat, lon, alt = _need(m, "lat_deg", "lon_deg", "alt_m")
    return gga(m.t_utc_ns, lat, lon, alt, talker=m.talker or "GP")


def _vhw(m: Measurement) -> bytes:
    (stw,) = _need(m, "stw_m_s")
    return vhw(stw, m.heading_deg, m.talker or "VW")


def _xdr(m: Measurement) -> bytes:
    r, p = _need(m, "roll_deg", "pitch_deg")
    return xdr(r, p, m.talker or "II")


def _pashr(m: Measurement) -> bytes:
    h, r, p, z = _need(m, "heading_deg", "roll_deg", "pitch_deg", "heave_m")
    return pashr(m.t_utc_ns, h, r, p, z, m.roll_sd_deg, m.pitch_sd_deg, m.heading_sd_deg)


def _psxn23(m: Measurement) -> bytes:
    r, p, h, z = _need(m, "roll_deg", "pitch_deg", "heading_deg", "heave_m")
    return psxn23(r, p, h, z)


def _phtro(m: Measurement) -> bytes:
    p, r = _need(m, "pitch_deg", "roll_deg")
    return phtro(p, r)


def _phlin(m: Measurement) -> bytes:
    (z,) = _need(m, "heave_m")
    return phlin(m.surge_m or 0.0, m.sway_m or 0.0, z)


def _pfec_gpatt(m: Measurement) -> bytes:
    h, p, r = _need(m, "heading_deg", "pitch_deg", "roll_deg")
    return pfec_gpatt(h % 360.0, p, r)


def _pfec_gphve(m: Measurement) -> bytes:
    (z,) = _need(m, "heave_m")
    return pfec_gphve(z)


def _tss1(m: Measurement) -> bytes:
    z, r, p = _need(m, "heave_m", "roll_deg", "pitch_deg")
    return tss1(z, r, p)


def _em3000(m: Measurement) -> bytes:
    r, p, z, h = _need(m, "roll_deg", "pitch_deg", "heave_m", "heading_deg")
    return em3000(r, p, z, h)


def _nav_pvt(m: Measurement) -> bytes:
    lat, lon, alt = _need(m, "lat_deg", "lon_deg", "alt_m")
    vn, ve, vd = _ned(m)
    _sog, cog = _sog_cog(m)
    return nav_pvt(t_utc_ns=m.t_utc_ns, lat_deg=lat, lon_deg=lon, alt_m=alt, vn_m_s=vn,
                   ve_m_s=ve, vd_m_s=vd, cog_deg=cog, speed_acc_m_s=m.speed_acc_m_s,
                   itow_ms=gps_itow_ms(m.t_utc_ns))


def _nav_velned(m: Measurement) -> bytes:
    vn, ve, vd = _ned(m)
    _sog, cog = _sog_cog(m)
    return nav_velned(vn_m_s=vn, ve_m_s=ve, vd_m_s=vd, cog_deg=cog,
                      speed_acc_m_s=m.speed_acc_m_s, itow_ms=gps_itow_ms(m.t_utc_ns))


def _sid_of(m: Measurement) -> int:
    return m.seq % 253


def _n2k_126992(m: Measurement) -> bytes:
    return pgn126992(m.t_utc_ns, _sid_of(m))


def _n2k_127250(m: Measurement) -> bytes:
    (h,) = _need(m, "heading_deg")
    return pgn127250(h, _sid_of(m))


def _n2k_127251(m: Measurement) -> bytes:
    (r,) = _need(m, "rot_deg_s")
    return pgn127251(r, _sid_of(m))


def _n2k_127252(m: Measurement) -> bytes:
    (z,) = _need(m, "heave_m")
    return pgn127252(z, _sid_of(m))


def _n2k_127257(m: Measurement) -> bytes:
    h, p, r = _need(m, "heading_deg", "pitch_deg", "roll_deg")
    return pgn127257(h, p, r, _sid_of(m))


def _n2k_129025(m: Measurement) -> bytes:
    lat, lon = _need(m, "lat_deg", "lon_deg")
    return pgn129025(lat, lon)


def _n2k_129026(m: Measurement) -> bytes:
    sog, cog = _sog_cog(m)
    return pgn129026(sog, cog, _sid_of(m))


def _n2k_130578(m: Measurement) -> bytes:
    # A log measures through the water along the keel; the sim's hull has no leeway, so the
    # transverse water speed is 0. The ground-referenced pair is the velocity over ground on
    # the body axes when heading and course are known.
    (stw,) = _need(m, "stw_m_s")
    u = v = None
    if m.heading_deg is not None and (m.sog_m_s is not None or m.vn_m_s is not None):
        sog, cog = _sog_cog(m)
        a = math.radians(cog - m.heading_deg)
        u, v = sog * math.cos(a), sog * math.sin(a)
    return pgn130578(stw, 0.0, u, v)


def _boot_ms(m: Measurement) -> int:
    return int(m.t_boot_ns) // 1_000_000


def _mav_ids(m: Measurement) -> dict[str, int]:
    return {"seq": m.seq, "system_id": m.system_id, "component_id": m.component_id}


def _mav_attitude(m: Measurement) -> bytes:
    r, p, h = _need(m, "roll_deg", "pitch_deg", "heading_deg")
    return mavlink_attitude(_boot_ms(m), r, p, h, *_rates(m), **_mav_ids(m))


def _mav_highres_imu(m: Measurement) -> bytes:
    r, p = _need(m, "roll_deg", "pitch_deg")
    return mavlink_highres_imu(int(m.t_boot_ns) // 1000, r, p, *_rates(m), **_mav_ids(m))


def _mav_gps_raw_int(m: Measurement) -> bytes:
    lat, lon, alt = _need(m, "lat_deg", "lon_deg", "alt_m")
    sog, cog = _sog_cog(m)
    return mavlink_gps_raw_int((int(m.t_utc_ns) + 500) // 1000, lat, lon, alt, sog, cog,
                               vel_acc_m_s=m.speed_acc_m_s, **_mav_ids(m))


def _mav_global_position_int(m: Measurement) -> bytes:
    lat, lon, alt = _need(m, "lat_deg", "lon_deg", "alt_m")
    vn, ve, vd = _ned(m)
    return mavlink_global_position_int(_boot_ms(m), lat, lon, alt, vn, ve, vd, m.heading_deg,
                                       **_mav_ids(m))


def _mav_system_time(m: Measurement) -> bytes:
    return mavlink_system_time(m.t_utc_ns, _boot_ms(m), **_mav_ids(m))


def _nmea_info(kind: str) -> FormatInfo:
    return FormatInfo("serial", "nmea0183", kind, checksum=True)


def _n2k_info(pgn: int, priority: int, hz: float) -> FormatInfo:
    return FormatInfo("can", "nmea2000", str(pgn), pgn=pgn, priority=priority, typical_hz=hz)


def _mav_info(name: str, hz: float) -> FormatInfo:
    return FormatInfo("udp", "mavlink", name, typical_hz=hz)


#: Format name (as a scenario's ``formats`` names it) -> encoder. One row adds a format (and one
#: row of :data:`FORMAT_INFO`).
FORMATS: dict[str, Encoder] = {
    "HDT": _hdt,
    "THS": _ths,
    "HDG": _hdg,
    "ROT": _rot,
    "VTG": _vtg,
    "RMC": _rmc,
    "ZDA": _zda,
    "GGA": _gga,
    "VHW": _vhw,
    "XDR": _xdr,
    "PASHR": _pashr,
    "PSXN23": _psxn23,
    "PHTRO": _phtro,
    "PHLIN": _phlin,
    "PFEC-GPatt": _pfec_gpatt,
    "PFEC-GPhve": _pfec_gphve,
    "TSS1": _tss1,
    "EM3000": _em3000,
    "UBX-NAV-PVT": _nav_pvt,
    "UBX-NAV-VELNED": _nav_velned,
    "N2K-126992": _n2k_126992,
    "N2K-127250": _n2k_127250,
    "N2K-127251": _n2k_127251,
    "N2K-127252": _n2k_127252,
    "N2K-127257": _n2k_127257,
    "N2K-129025": _n2k_129025,
    "N2K-129026": _n2k_129026,
    "N2K-130578": _n2k_130578,
    "MAVLINK-ATTITUDE": _mav_attitude,
    "MAVLINK-HIGHRES_IMU": _mav_highres_imu,
    "MAVLINK-GPS_RAW_INT": _mav_gps_raw_int,
    "MAVLINK-GLOBAL_POSITION_INT": _mav_global_position_int,
    "MAVLINK-SYSTEM_TIME": _mav_system_time,
}

#: Format name -> how it travels. NMEA 2000 rates: the standard's default transmission intervals
#: where we know one (127250, 127251, 129025: 100 ms; 129026: 250 ms; 126992: 1 s) and what
#: motion sensors commonly send (127252, 127257 at 10 Hz; the standard's default for 127257 is
#: slower); 130578 as a Doppler log at 2 Hz. MAVLink: ArduPilot/PX4 stream rates as commonly set
#: for a companion computer.
FORMAT_INFO: Mapping[str, FormatInfo] = MappingProxyType({
    **{n: _nmea_info(n) for n in ("HDT", "THS", "HDG", "ROT", "VTG", "RMC", "ZDA", "GGA", "XDR",
                                  "PASHR", "PHTRO", "PHLIN")},
    "VHW": _nmea_info("VHW"),
    "PSXN23": _nmea_info("PSXN,23"),
    "PFEC-GPatt": _nmea_info("PFEC,GPatt"),
    "PFEC-GPhve": _nmea_info("PFEC,GPhve"),
    "TSS1": FormatInfo("serial", "tss1", "TSS1"),
    "EM3000": FormatInfo("serial", "em3000", "EM3000"),
    "UBX-NAV-PVT": FormatInfo("serial", "ubx", "NAV-PVT", checksum=True),
    "UBX-NAV-VELNED": FormatInfo("serial", "ubx", "NAV-VELNED", checksum=True),
    "N2K-126992": _n2k_info(126992, 3, 1.0),
    "N2K-127250": _n2k_info(127250, 2, 10.0),
    "N2K-127251": _n2k_info(127251, 2, 10.0),
    "N2K-127252": _n2k_info(127252, 3, 10.0),
    "N2K-127257": _n2k_info(127257, 3, 10.0),
    "N2K-129025": _n2k_info(129025, 2, 10.0),
    "N2K-129026": _n2k_info(129026, 2, 4.0),
    "N2K-130578": _n2k_info(130578, 2, 2.0),
    "MAVLINK-ATTITUDE": _mav_info("ATTITUDE", 25.0),
    "MAVLINK-HIGHRES_IMU": _mav_info("HIGHRES_IMU", 50.0),
    "MAVLINK-GPS_RAW_INT": _mav_info("GPS_RAW_INT", 5.0),
    "MAVLINK-GLOBAL_POSITION_INT": _mav_info("GLOBAL_POSITION_INT", 10.0),
    "MAVLINK-SYSTEM_TIME": _mav_info("SYSTEM_TIME", 1.0),
})

#: Formats framed as NMEA 0183 (``$...*hh``).
NMEA_FORMATS: frozenset[str] = frozenset(n for n, i in FORMAT_INFO.items()
                                         if i.driver == "nmea0183")
#: Formats of a serial line, of an NMEA 2000 bus, of a MAVLink UDP link.
SERIAL_FORMATS: frozenset[str] = frozenset(n for n, i in FORMAT_INFO.items()
                                           if i.transport == "serial")
CAN_FORMATS: frozenset[str] = frozenset(n for n, i in FORMAT_INFO.items() if i.transport == "can")
UDP_FORMATS: frozenset[str] = frozenset(n for n, i in FORMAT_INFO.items() if i.transport == "udp")


def serial_driver(formats: Iterable[str]) -> str:
    """The one gateway driver that reads all of ``formats`` on one line: ``nmea0183`` for NMEA
    sentences, ``ubx`` for UBX frames with or without NMEA, ``tss1``/``em3000`` alone (and
    ``nmea2000``/``mavlink`` for the bus formats).

    Raises
    ------
    ValueError
        When no one driver reads them all (TSS1 beside NMEA, say), or for an unknown format.
    """
    fmts = list(formats)
    unknown = [f for f in fmts if f not in FORMAT_INFO]
    if unknown:
        raise ValueError(f"unknown format {unknown[0]!r}")
    drivers = {FORMAT_INFO[f].driver for f in fmts}
    if drivers <= {"nmea0183"}:
        return "nmea0183"
    if drivers <= {"ubx", "nmea0183"}:
        return "ubx"
    if len(drivers) == 1:
        return drivers.pop()
    raise ValueError(f"no one driver reads {' + '.join(fmts)} on one line (drivers "
                     f"{', '.join(sorted(drivers))}); give each its own device")
