"""The NMEA 0183 sentence table: one :class:`Row` per sentence type, decoded into gateway payloads.

:data:`SENTENCES` maps a key to a :class:`Row`. Standard sentences are keyed by their 3-letter type
whatever the talker (``"HDT"`` decodes ``$HEHDT``, ``$GPHDT``, ``$INHDT`` ...); proprietary ones by
their address (``"PASHR"``), and a row with ``subtypes`` dispatches on the first field
(``$PSXN,23,...`` -> ``SENTENCES["PSXN"].subtypes["23"]``). Adding a sentence is adding a row.

Each row's decode function takes the sentence's fields (``fields[0]`` is the address, ``fields[i]``
is NMEA field *i*, padded with ``""`` to ``Row.n_fields`` so that an older, shorter layout is read
as empty trailing fields) and returns payloads already in the gateway convention of
``docs/interfaces.md``; ``Row.convention`` says what the device sent, for the channel metadata.

A few sentences only mean something together with an earlier one of the same stream: the Seatex
``$PSXN,20`` qualities belong to the attitude sentences that follow it. A driver keeps that in a
:class:`SentenceState` of its own and passes it to :func:`decode_sentence`; such rows have a
``decode_with_state`` beside their stateless ``decode``. One measurement is one payload: a
quality sentence yields none, its digits ride on the motion message they qualify.

How a decoded frame is counted (:func:`decode_sentence`), one outcome per frame:

- ``by_kind[kind]`` += 1 for every frame with a usable address. ``kind`` is the table key
  (``"HDT"``, ``"PASHR"``, ``"PSXN,23"``) or, for a type not in the table, the 3-letter type or
  the proprietary address (``"ADDR,sub"`` under a row that dispatches on subtypes, e.g.
  ``"PFEC,AIcmd"``).
- ``decoded`` += 1 when the frame produced at least one payload.
- nothing more when it is well formed but carries no data (empty fields before a fix, status V,
  a fix quality of 0): that is normal device behaviour, not an error.
- ``unknown`` += 1 for a type without a decoder (AIVDM, GLL, DTM, PFEC,AIcmd ...).
- ``malformed`` += 1 when a field the row needs does not parse (or the address is unusable).
- ``out_of_range`` += 1 when a value is physically impossible (heading outside [0, 360],
  |roll| > 180, |pitch| > 90, |heave|, |surge|, |sway| > 50 m, speed over ground outside [0, 100]
  m/s, |speed through water| > 100 m/s, |angular rate| > 360 deg/s, |heave/surge/sway rate| > 20
  m/s, latitude or longitude out of range, altitude outside [-10, 100] km); the whole sentence is
  then dropped.

Why a split-based parser and not pynmea2: pynmea2 1.19 leaves fields it cannot convert as raw
strings instead of failing (a bad number arrives as a str in a float slot), keeps the ``\\r\\n`` in
the last field when given raw bytes, knows neither PASHR-as-attitude layouts nor XDR attitude
names, and costs tens of microseconds per sentence for its regex and class machinery. The
checksum has already been verified by the framer, so ``str.split(",")`` and a few strict number
helpers are all that is left; they keep every decimal the device sent (decimal strings are
converted exactly, see :func:`_exact`) and they fail loudly, which is what the counters need.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import date

from drivers.base import (
    MAX_KINDS,
    Counters,
    DeviceTime,
    Heading,
    Motion,
    Payload,
    Position,
    Velocity,
    WaterSpeed,
    count_kind,
)

__all__ = [
    "MAX_ALTITUDE_M",
    "MAX_ANGULAR_RATE_DEG_S",
    "MAX_KINDS",
    "MAX_LINEAR_RATE_M_S",
    "MIN_ALTITUDE_M",
    "PFEC_HEAVE_SIGN",
    "PFEC_PITCH_SIGN",
    "PFEC_ROLL_SIGN",
    "SENTENCES",
    "DecodeFn",
    "Row",
    "SentenceState",
    "StatefulDecodeFn",
    "conventions",
    "decode_sentence",
]

DecodeFn = Callable[[list[str]], list[Payload]]


@dataclass(slots=True)
class SentenceState:
    """What one sensor's stream carries from a sentence to the ones after it (one per driver).

    Attributes
    ----------
    psxn_quality : tuple of (int or None) or None
        The digits of the last ``$PSXN,20`` (horizontal position/velocity, height/heave,
        heading, roll/pitch; 0 normal, 1 reduced, 2 invalid), None before the first one.
    psxn_pending : set of str
        The kinds (``"PSXN,23"``, ``"PSXN,24"``) that have not yet taken that quality: each takes
        it once, so that a quality never outlives the cycle it was sent for.
    """

    psxn_quality: tuple[int | None, int | None, int | None, int | None] | None = None
    psxn_pending: set[str] = field(default_factory=set)

    def clear(self) -> None:
        """Forget everything (the transport reconnected: the next sentences start a new cycle)."""
        self.psxn_quality = None
        self.psxn_pending.clear()


StatefulDecodeFn = Callable[[list[str], SentenceState], list[Payload]]

@dataclass(frozen=True, slots=True)
class Row:
    """One sentence of the table.

    Attributes
    ----------
    decode : callable or None
        ``fields -> payloads``; None for a row that only dispatches on ``subtypes``.
    description : str
        What the sentence is, one line.
    convention : str
        The device's convention (signs, units, reference) as sent, before conversion.
    n_fields : int
        Number of fields of the full layout, address included; shorter sentences are padded.
    subtypes : Mapping[str, Row]
        Rows selected by ``fields[1]`` (proprietary sentences such as ``$PSXN,23``).
    decode_with_state : callable or None
        ``(fields, state) -> payloads``, used instead of ``decode`` when the caller keeps a
        :class:`SentenceState` (a driver does; a bare :func:`decode_sentence` call does not).
    """

    decode: DecodeFn | None
    description: str
    convention: str
    n_fields: int = 0
    subtypes: Mapping[str, Row] = field(default_factory=dict)
    decode_with_state: StatefulDecodeFn | None = None


# ---------------------------------------------------------------------------------------------
# Outcomes other than payloads
# ---------------------------------------------------------------------------------------------


class _Malformed(Exception):
    """A field the row needs does not parse."""


class _OutOfRange(Exception):
    """A value is physically impossible."""


class _Unknown(Exception):
    """The sentence turned out to be a variant the row does not decode."""


# ---------------------------------------------------------------------------------------------
# Field helpers: strict (no float("nan"), "1e3", " 1", "1_0"), exact where a unit is converted
# ---------------------------------------------------------------------------------------------

_P10: list[int] = [10**k for k in range(24)]


def _p10(k: int) -> int:
    """10**k as an int (table lookup for the usual few decimals)."""
    return _P10[k] if k < 24 else int(10**k)
_EPOCH_ORDINAL = date(1970, 1, 1).toordinal()
_NS_PER_DAY = 86_400 * 1_000_000_000


def _num(s: str) -> float | None:
    """A decimal field as float (None when empty); float() of a decimal string is exact-rounded."""
    if not s:
        return None
    t = s[1:] if s[0] in "+-" else s
    if not t.replace(".", "", 1).isdigit():
        raise _Malformed(s)
    return float(s)


def _dec(s: str) -> tuple[int, int]:
    """A decimal string as (integer mantissa, number of decimals): ``"-12.345"`` -> (-12345, 3)."""
    neg = s[0] == "-"
    t = s[1:] if s[0] in "+-" else s
    i = t.find(".")
    if i < 0:
        digits, k = t, 0
    else:
        digits, k = t[:i] + t[i + 1 :], len(t) - i - 1
    if not digits.isdigit():
        raise _Malformed(s)
    m = int(digits)
    return (-m if neg else m), k


def _exact(s: str, num: int, den: int) -> float | None:
    """``decimal(s) * num / den`` correctly rounded to the nearest double (None when empty).

    Python's int / int true division is correctly rounded, so e.g. ``"12.345"`` knots becomes the
    double nearest to 12345 * 1852 / 3_600_000 m/s: every decimal the device sent is kept and no
    intermediate float (let alone float32) rounds it.
    """
    if not s:
        return None
    m, k = _dec(s)
    return m * num / (den * _p10(k))


def _sig_digits(s: str) -> int:
    """Significant digits of a decimal string (``"0.50"`` -> 2, ``"18.3"`` -> 3)."""
    return len(s.lstrip("+-").replace(".", "").lstrip("0"))


def _int(s: str) -> int | None:
    if not s:
        return None
    if not s.isdigit():
        raise _Malformed(s)
    return int(s)


def _angle(s: str, hemi: str, pos: str, neg: str, limit: int) -> float | None:
    """NMEA ``(d)ddmm.mmmm`` + hemisphere -> signed degrees, exactly rounded (None when empty)."""
    if not s:
        return None
    m, k = _dec(s)
    if m < 0:
        raise _Malformed(s)
    scale = _p10(k)
    deg, minutes = divmod(m, 100 * scale)
    if minutes >= 60 * scale:
        raise _Malformed(s)
    v = (deg * 60 * scale + minutes) / (60 * scale)
    if hemi == neg:
        v = -v
    elif hemi != pos:
        raise _Malformed(hemi)
    if abs(v) > limit:
        raise _OutOfRange(s)
    return v


def _time_of_day_ns(s: str) -> int:
    """``hhmmss[.s...]`` -> nanoseconds since midnight, integer arithmetic on the digits.

    Digits past the ninth decimal (below 1 ns) are dropped; ss = 60 (a leap second) is accepted.
    """
    i = s.find(".")
    whole, frac = (s, "") if i < 0 else (s[:i], s[i + 1 :])
    if len(whole) != 6 or not whole.isdigit() or (frac and not frac.isdigit()):
        raise _Malformed(s)
    hh, mmss = divmod(int(whole), 10_000)
    mm, ss = divmod(mmss, 100)
    if hh > 23 or mm > 59 or ss > 60:
        raise _Malformed(s)
    ns = int((frac + "000000000")[:9]) if frac else 0
    return ((hh * 60 + mm) * 60 + ss) * 1_000_000_000 + ns


@functools.lru_cache(maxsize=64)
def _epoch_day(year: int, month: int, day: int) -> int:
    """Days from 1970-01-01 to the date (proleptic Gregorian). Cached: the date of an RMC or ZDA
    stream changes once a day (an invalid date raises and is not cached)."""
    try:
        return date(year, month, day).toordinal() - _EPOCH_ORDINAL
    except ValueError:
        raise _Malformed(f"{year}-{month}-{day}") from None


def _heading(v: float | None) -> float | None:
    if v is not None and not 0.0 <= v <= 360.0:
        raise _OutOfRange(v)
    return v


def _roll(v: float | None) -> float | None:
    if v is not None and not -180.0 <= v <= 180.0:
        raise _OutOfRange(v)
    return v


def _pitch(v: float | None) -> float | None:
    if v is not None and not -90.0 <= v <= 90.0:
        raise _OutOfRange(v)
    return v


def _heave(v: float | None) -> float | None:
    if v is not None and not -50.0 <= v <= 50.0:
        raise _OutOfRange(v)
    return v


def _speed(v: float | None) -> float | None:
    if v is not None and not 0.0 <= v <= 100.0:
        raise _OutOfRange(v)
    return v


#: Largest accepted roll, pitch or yaw rate: a ship (or a tumbling MRU on a bench) stays far below.
MAX_ANGULAR_RATE_DEG_S = 360.0
#: Largest accepted heave, surge or sway velocity.
MAX_LINEAR_RATE_M_S = 20.0


def _ang_rate(v: float | None) -> float | None:
    if v is not None and not -MAX_ANGULAR_RATE_DEG_S <= v <= MAX_ANGULAR_RATE_DEG_S:
        raise _OutOfRange(v)
    return v


def _lin_rate(v: float | None) -> float | None:
    if v is not None and not -MAX_LINEAR_RATE_M_S <= v <= MAX_LINEAR_RATE_M_S:
        raise _OutOfRange(v)
    return v


def _water_speed(v: float | None) -> float | None:
    # Speed through the water may be negative (a Doppler log going astern).
    if v is not None and not -100.0 <= v <= 100.0:
        raise _OutOfRange(v)
    return v


#: Accepted altitudes above mean sea level, metres (a mast top to the edge of the stratosphere).
MIN_ALTITUDE_M = -10_000.0
MAX_ALTITUDE_M = 100_000.0


def _altitude(v: float | None) -> float | None:
    if v is not None and not MIN_ALTITUDE_M <= v <= MAX_ALTITUDE_M:
        raise _OutOfRange(v)
    return v


def _neg(v: float | None) -> float | None:
    """-v, exact, without producing -0.0 (None stays None)."""
    return None if v is None else 0.0 - v


#: FAA / positioning-system mode letters (NMEA 2.3+) that mean a real fix. E (dead reckoning),
#: M (manual), S (simulator) and N (no fix) make the data invalid; "" is a pre-2.3 device.
_GOOD_MODES = frozenset({"", "A", "D", "P", "R", "F"})


# ---------------------------------------------------------------------------------------------
# Decoders. Layouts: NMEA 0183 v4.11 / IEC 61162-1 as summarised in gpsd's "AIVDM/NMEA" notes
# (gpsd.gitlab.io/gpsd/NMEA.html) unless a row says otherwise.
# ---------------------------------------------------------------------------------------------


def _hdt(f: list[str]) -> list[Payload]:
    # $--HDT,x.x,T
    h = _heading(_num(f[1]))
    if h is None:
        return []
    return [Heading(heading_deg=h, source=f[0])]


def _hdm(f: list[str]) -> list[Payload]:
    # $--HDM,x.x,M
    h = _heading(_num(f[1]))
    if h is None:
        return []
    return [Heading(heading_deg=h, magnetic=True, source=f[0])]


def _signed_dec(s: str, ew: str) -> tuple[int, int] | None:
    """A deviation/variation field with its E/W letter as (mantissa, decimals); E is positive."""
    if not s:
        return None
    m, k = _dec(s)
    if ew == "W":
        m = -m
    elif ew != "E":
        raise _Malformed(ew)
    return m, k


def _hdg(f: list[str]) -> list[Payload]:
    # $--HDG,sensor,deviation,E/W,variation,E/W: magnetic = sensor + deviation (E +),
    # true = magnetic + variation (E +). Summed exactly on the decimal digits, then wrapped.
    if not f[1]:
        return []
    _heading(_num(f[1]))
    terms = [_dec(f[1])]
    dev = _signed_dec(f[2], f[3])
    if dev is not None:
        terms.append(dev)
    var = _signed_dec(f[4], f[5])
    if var is not None:
        terms.append(var)
    k = max(t[1] for t in terms)
    total = sum(m * _p10(k - kk) for m, kk in terms)
    full = 360 * _p10(k)
    h = (total % full) / _p10(k)
    return [Heading(heading_deg=h, magnetic=var is None, source=f[0])]


def _ths(f: list[str]) -> list[Payload]:
    # $--THS,x.x,a: mode A autonomous, E estimated; M manual, S simulator, V invalid -> no data.
    mode = f[2]
    h = _heading(_num(f[1]))
    if mode in ("M", "S", "V"):
        return []
    if mode not in ("A", "E", ""):
        raise _Malformed(mode)
    if h is None:
        return []
    return [Heading(heading_deg=h, source=f[0])]


def _rot(f: list[str]) -> list[Payload]:
    # $--ROT,x.x,A: deg/min, negative = bow turns to port; status V = invalid.
    status = f[2]
    rot = _ang_rate(_exact(f[1], 1, 60))
    if status == "V":
        return []
    if status not in ("A", ""):
        raise _Malformed(status)
    if rot is None:
        return []
    return [Heading(rot_deg_s=rot, source=f[0])]


def _vtg(f: list[str]) -> list[Payload]:
    # $--VTG,cog,T,cog_mag,M,sog_kn,N,sog_kmh,K,mode. The unit letters are optional in practice
    # (the Saab R4 sends "$GPVTG,3.0,T,,,0.50,N,,,D"), so fields are read by position.
    cog = _heading(_num(f[1]))
    kn, kmh = f[5], f[7]
    if kn and kmh and _sig_digits(kmh) > _sig_digits(kn):
        sog = _exact(kmh, 1000, 3600)  # the km/h field carries more digits: use it
    elif kn:
        sog = _exact(kn, 1852, 3600)
    else:
        sog = _exact(kmh, 1000, 3600)
    _speed(sog)
    if cog is None and sog is None:
        return []
    return [Velocity(sog_m_s=sog, cog_deg=cog, valid=f[9] in _GOOD_MODES, source=f[0])]


def _rmc(f: list[str]) -> list[Payload]:
    # $--RMC,hhmmss.ss,A,llll.ll,a,yyyyy.yy,a,sog_kn,cog,ddmmyy,magvar,E/W,mode[,navstatus]
    status = f[2]
    if status not in ("A", "V", ""):
        raise _Malformed(status)
    valid = status == "A" and f[12] in _GOOD_MODES
    lat = _angle(f[3], f[4], "N", "S", 90)
    lon = _angle(f[5], f[6], "E", "W", 180)
    sog = _speed(_exact(f[7], 1852, 3600))
    cog = _heading(_num(f[8]))
    t_ns: int | None = None
    if f[1] and f[9]:
        d = f[9]
        if len(d) != 6 or not d.isdigit():
            raise _Malformed(d)
        yy = int(d[4:6])
        # Two-digit year: GPS starts in 1980, so 80..99 -> 19xx and 00..79 -> 20xx.
        year = 1900 + yy if yy >= 80 else 2000 + yy
        day = _epoch_day(year, int(d[2:4]), int(d[0:2]))
        t_ns = day * _NS_PER_DAY + _time_of_day_ns(f[1])
    out: list[Payload] = []
    if valid:
        if t_ns is not None:
            out.append(DeviceTime(t_device_ns=t_ns, is_utc=True, source=f[0]))
        if lat is not None and lon is not None:
            out.append(Position(lat_deg=lat, lon_deg=lon, source=f[0]))
    if sog is not None or cog is not None:
        out.append(Velocity(sog_m_s=sog, cog_deg=cog, valid=valid, source=f[0]))
    return out


def _zda(f: list[str]) -> list[Payload]:
    # $--ZDA,hhmmss.ss,dd,mm,yyyy,zone_h,zone_min. The time is UTC; the local zone fields only
    # describe local time and are not applied (the Saab R4 sends zone 01 with a UTC time).
    if not (f[1] and f[2] and f[3] and f[4]):
        return []
    dd, mm, yyyy = f[2], f[3], f[4]
    if not (dd.isdigit() and mm.isdigit() and yyyy.isdigit() and len(yyyy) == 4):
        raise _Malformed(f"{dd}/{mm}/{yyyy}")
    t_ns = _epoch_day(int(yyyy), int(mm), int(dd)) * _NS_PER_DAY + _time_of_day_ns(f[1])
    return [DeviceTime(t_device_ns=t_ns, is_utc=True, source=f[0])]


def _gga(f: list[str]) -> list[Payload]:
    # $--GGA,hhmmss.ss,lat,N,lon,E,quality,nsat,hdop,alt,M,sep,M,age,station. The time of day has
    # no date, so no DeviceTime is made from it (a date guessed from the host clock would put a
    # second, unrelated clock into the data).
    lat = _angle(f[2], f[3], "N", "S", 90)
    lon = _angle(f[4], f[5], "E", "W", 180)
    quality = _int(f[6])
    n_sat = _int(f[7])
    hdop = _num(f[8])
    alt = _altitude(_num(f[9]))
    if lat is None or lon is None or quality == 0:
        return []
    return [Position(lat_deg=lat, lon_deg=lon, alt_m=alt, fix_quality=quality, n_sat=n_sat,
                     hdop=hdop, source=f[0])]


def _xdr(f: list[str]) -> list[Payload]:
    # $--XDR,type,value,units,name[,type,value,units,name...]. Attitude transducers (type A,
    # units D): PTCH/PITCH pitch, positive bow up; ROLL roll, positive rolling to starboard
    # (NMEA 0183 XDR transducer names, as in the Airmar PB200 manual). Both are the gateway
    # convention already. Other transducers (temperature, pressure ...) are ignored.
    vals = f[1:]
    if len(vals) % 4:
        raise _Malformed("XDR fields not in groups of four")
    roll = pitch = None
    for i in range(0, len(vals), 4):
        typ, value, units, name = vals[i : i + 4]
        if typ == "A" and units == "D":
            name = name.upper()
            if name in ("PTCH", "PITCH"):
                pitch = _pitch(_num(value))
            elif name == "ROLL":
                roll = _roll(_num(value))
    if roll is None and pitch is None:
        return []
    return [Motion(roll_deg=roll, pitch_deg=pitch, source=f[0])]


#: PASHR heave sign: the device's heave is taken as positive UP (the TSS-style convention of the
#: hydrographic outputs PASHR stands in for), so it is negated to the gateway's positive down.
#: Vendors do not document it alike (Trimble marks the field "reserved"); flip this if a device's
#: manual says positive down.
PASHR_HEAVE_SIGN = -1.0


def _pashr(f: list[str]) -> list[Payload]:
    # $PASHR,hhmmss.sss,heading,T,roll,pitch,heave,roll_sd,pitch_sd,heading_sd,aiding,imu
    # Layout: gpsd NMEA notes "PASHR - RT300 proprietary roll and pitch sentence", the NovAtel
    # OEM7 PASHR log and Applanix POS MV "$PASHR" (heading true; roll, pitch in degrees with
    # sign; heave in metres). Roll positive starboard (right side) down and pitch positive bow up
    # in all three (NovAtel/OxTS right-handed body frames, Applanix Tait-Bryan), i.e. the gateway
    # convention; heave: see PASHR_HEAVE_SIGN. The two status flags mean different things per
    # vendor (aiding vs GNSS quality, IMU ok = 0 or 1), so they do not set `valid`.
    # The time of day has no date: no DeviceTime.
    t = f[1]
    if t and not t[0].isdigit():
        raise _Unknown(t)  # an Ashtech response, $PASHR,ACK / $PASHR,POS ...
    heading = _heading(_num(f[2]))
    if f[3] != "T":
        heading = None  # not referenced to true north: no usable heading
    roll = _roll(_num(f[4]))
    pitch = _pitch(_num(f[5]))
    heave = _heave(_num(f[6]))
    if heave is not None:
        heave = 0.0 + PASHR_HEAVE_SIGN * heave  # 0.0 + keeps -0.0 out of the data
    if heading is None and roll is None and pitch is None and heave is None:
        return []
    out: list[Payload] = [Motion(heave_m=heave, roll_deg=roll, pitch_deg=pitch,
                                 heading_deg=heading, source=f[0])]
    if heading is not None:
        out.append(Heading(heading_deg=heading, source=f[0]))
    return out


_PsxnQuality = tuple[int | None, int | None, int | None, int | None]
_NO_QUALITY: _PsxnQuality = (None, None, None, None)


def _take_quality(state: SentenceState, kind: str) -> _PsxnQuality:
    """The held ``$PSXN,20`` digits for one sentence of ``kind``, once per kind and quality."""
    q = state.psxn_quality
    if q is None or kind not in state.psxn_pending:
        return _NO_QUALITY
    state.psxn_pending.discard(kind)
    return q


def _psxn23(f: list[str], q: _PsxnQuality = _NO_QUALITY) -> list[Payload]:
    # $PSXN,23,roll,pitch,heading,heave (Kongsberg Seatex Seapath/MRU; layout and signs as in
    # pynmea2's types/proprietary/sxn.py): roll positive port side up (= starboard down), pitch
    # positive bow up, heading true, heave metres positive down: the gateway convention as is.
    # q: the qualities of the PSXN,20 before it. The values stay in the motion message whatever
    # their quality (with valid false when heave or roll/pitch is invalid, as the synchroniser
    # reads it); an invalid heading is not also published as a heading.
    roll = _roll(_num(f[2]))
    pitch = _pitch(_num(f[3]))
    heading = _heading(_num(f[4]))
    heave = _heave(_num(f[5]))
    if heading is None and roll is None and pitch is None and heave is None:
        return []
    horiz, hgt, head, rp = q
    out: list[Payload] = [Motion(heave_m=heave, roll_deg=roll, pitch_deg=pitch,
                                 heading_deg=heading, valid=hgt != 2 and rp != 2,
                                 quality_horizontal=horiz, quality_height=hgt,
                                 quality_heading=head, quality_roll_pitch=rp, source="PSXN,23")]
    if heading is not None and head != 2:
        out.append(Heading(heading_deg=heading, source="PSXN,23"))
    return out


def _psxn23_state(f: list[str], state: SentenceState) -> list[Payload]:
    return _psxn23(f, _take_quality(state, "PSXN,23"))


def _psxn24(f: list[str], q: _PsxnQuality = _NO_QUALITY) -> list[Payload]:
    # $PSXN,24,roll_rate,pitch_rate,yaw_rate,vertical_velocity (same source): deg/s positive port
    # side moving up, bow moving up, bow moving to starboard; m/s positive down. q as in PSXN,23.
    roll_rate = _ang_rate(_num(f[2]))
    pitch_rate = _ang_rate(_num(f[3]))
    yaw_rate = _ang_rate(_num(f[4]))
    heave_rate = _lin_rate(_num(f[5]))
    horiz, hgt, head, rp = q
    out: list[Payload] = []
    if roll_rate is not None or pitch_rate is not None or heave_rate is not None:
        out.append(Motion(roll_rate_deg_s=roll_rate, pitch_rate_deg_s=pitch_rate,
                          heave_rate_m_s=heave_rate, valid=hgt != 2 and rp != 2,
                          quality_horizontal=horiz, quality_height=hgt, quality_heading=head,
                          quality_roll_pitch=rp, source="PSXN,24"))
    if yaw_rate is not None and head != 2:
        out.append(Heading(rot_deg_s=yaw_rate, source="PSXN,24"))
    return out


def _psxn24_state(f: list[str], state: SentenceState) -> list[Payload]:
    return _psxn24(f, _take_quality(state, "PSXN,24"))


def _quality(s: str) -> int | None:
    """A Seatex quality digit: 0 normal, 1 reduced performance, 2 invalid (None when empty)."""
    if not s:
        return None
    if s not in ("0", "1", "2"):
        raise _Malformed(s)
    return int(s)


def _psxn20_quality(f: list[str]) -> _PsxnQuality:
    # $PSXN,20,horiz-qual,hgt-qual,head-qual,rp-qual (Kongsberg Seatex Seapath/MRU "NMEA
    # proprietary" output, as in pynmea2's sxn.py and the UHDAS/CODAS "PSXN - Seapath attitude
    # data" note): the quality of the position/velocity, the height/heave, the heading and the
    # roll/pitch of the sentences that follow it; 0 normal, 1 reduced performance, 2 invalid.
    return _quality(f[2]), _quality(f[3]), _quality(f[4]), _quality(f[5])


def _psxn20(f: list[str]) -> list[Payload]:
    # A quality is no measurement: no payload of its own (gpsd and Signal K too put a fix's
    # quality on the fix). Without a state to hold it, it is only checked.
    _psxn20_quality(f)
    return []


def _psxn20_state(f: list[str], state: SentenceState) -> list[Payload]:
    # An older quality no longer holds, whatever this one says (empty, or malformed and raising).
    state.clear()
    q = _psxn20_quality(f)
    if q == _NO_QUALITY:
        return []
    state.psxn_quality = q
    state.psxn_pending = {"PSXN,23", "PSXN,24"}
    return []


def _psxn22(f: list[str]) -> list[Payload]:
    # $PSXN,22,gyro-calib,gyro-offs (same sources): gyro calibration value since start-up and
    # short-term gyro offset, degrees. Diagnostics only: checked, no payload.
    _num(f[2])
    _num(f[3])
    return []


def _phtro(f: list[str]) -> list[Payload]:
    # $PHTRO,x.xx,a,y.yy,b (iXblue PHINS/OCTANS "standard" output; PHINS interface library as
    # quoted in the SSSG PHINS note of the WHOI AT029 cruise documentation, the SBG ELLIPSE
    # NMEA manual, go-nmea's phtro.go): pitch with a = 'M' bow up, 'P' bow down; roll with
    # b = 'B' port down, 'T' port up. Gateway: pitch + bow up, roll + starboard down = port up.
    pitch = _num(f[1])
    roll = _num(f[3])
    if pitch is not None:
        if f[2] == "P":
            pitch = 0.0 - pitch
        elif f[2] != "M":
            raise _Malformed(f[2])
    if roll is not None:
        if f[4] == "B":
            roll = 0.0 - roll
        elif f[4] != "T":
            raise _Malformed(f[4])
    _pitch(pitch)
    _roll(roll)
    if pitch is None and roll is None:
        return []
    return [Motion(roll_deg=roll, pitch_deg=pitch, source="PHTRO")]


def _phlin(f: list[str]) -> list[Payload]:
    # $PHLIN,x.xxx,y.yyy,z.zzz (same sources): surge, sway, heave in metres along the iXblue
    # vessel axes X1 forward, X2 port (left), X3 up (SBG ELLIPSE manual: "surge positive forward,
    # sway positive left, heave positive up"). Gateway: surge + forward, sway + starboard, heave
    # + down, so sway and heave are negated.
    surge = _heave(_num(f[1]))
    sway = _heave(_neg(_num(f[2])))
    heave = _heave(_neg(_num(f[3])))
    if surge is None and sway is None and heave is None:
        return []
    return [Motion(heave_m=heave, surge_m=surge, sway_m=sway, source="PHLIN")]


def _phspd(f: list[str]) -> list[Payload]:
    # $PHSPD,x.xxx,y.yyy,z.zzz (same sources): surge, sway and heave speeds in m/s along the same
    # axes as PHLIN (X1 forward, X2 port, X3 up; the iXblue PHOCT layout states the speeds'
    # signs: forward, left, up). Only the heave speed has a payload field: negated to positive
    # down. Surge and sway speeds are range-checked and dropped.
    _lin_rate(_num(f[1]))
    _lin_rate(_num(f[2]))
    heave_rate = _lin_rate(_neg(_num(f[3])))
    if heave_rate is None:
        return []
    return [Motion(heave_rate_m_s=heave_rate, source="PHSPD")]


#: Furuno $PFEC,GPatt/GPhve signs. The Furuno SC-series manuals (SC-50, SC-120: "$PFEC,GPatt,
#: xxx.x,+xx.x,-xx.x" heading true, pitching, rolling; "$PFEC,GPhve,xx.xxx,A" heave m, status)
#: and the Kongsberg Simrad reference manuals that accept both give the layout but no sign
#: definition. Assumed here: pitch + bow up, roll + starboard down (the aviation/NMEA XDR sense
#: most GNSS compasses use) and heave + UP (as the TSS1/EM3000 outputs a satellite compass
#: stands in for). Flip these if a device's manual says otherwise.
PFEC_PITCH_SIGN = 1.0
PFEC_ROLL_SIGN = 1.0
PFEC_HEAVE_SIGN = -1.0


def _pfec_gpatt(f: list[str]) -> list[Payload]:
    # $PFEC,GPatt,heading,pitch,roll (Ver. 1.5 without checksum, Ver. 2.0 with: the sensor's
    # checksum = "optional"). Heading true, degrees; signs: see PFEC_PITCH_SIGN.
    heading = _heading(_num(f[2]))
    pitch = _num(f[3])
    roll = _num(f[4])
    pitch = _pitch(None if pitch is None else 0.0 + PFEC_PITCH_SIGN * pitch)
    roll = _roll(None if roll is None else 0.0 + PFEC_ROLL_SIGN * roll)
    if heading is None and pitch is None and roll is None:
        return []
    out: list[Payload] = [Motion(roll_deg=roll, pitch_deg=pitch, heading_deg=heading,
                                 source="PFEC,GPatt")]
    if heading is not None:
        out.append(Heading(heading_deg=heading, source="PFEC,GPatt"))
    return out


def _pfec_gphve(f: list[str]) -> list[Payload]:
    # $PFEC,GPhve,heave,status: heave metres (sign: PFEC_HEAVE_SIGN), status A valid, V invalid.
    heave = _num(f[2])
    heave = _heave(None if heave is None else 0.0 + PFEC_HEAVE_SIGN * heave)
    status = f[3]
    if status not in ("A", "V", ""):
        raise _Malformed(status)
    if heave is None:
        return []
    return [Motion(heave_m=heave, valid=status != "V", source="PFEC,GPhve")]


def _vhw(f: list[str]) -> list[Payload]:
    # $--VHW,heading_true,T,heading_mag,M,speed_kn,N,speed_kmh,K (NMEA 0183 "water speed and
    # heading"): speed through the water; as for VTG the speed field with more significant digits
    # is used and converted exactly. Heading (true, else magnetic) when the log sends it.
    h_true = _heading(_num(f[1]))
    h_mag = _heading(_num(f[3]))
    kn, kmh = f[5], f[7]
    if kn and kmh and _sig_digits(kmh) > _sig_digits(kn):
        stw = _exact(kmh, 1000, 3600)
    elif kn:
        stw = _exact(kn, 1852, 3600)
    else:
        stw = _exact(kmh, 1000, 3600)
    _water_speed(stw)
    out: list[Payload] = []
    if stw is not None:
        out.append(WaterSpeed(stw_m_s=stw, source=f[0]))
    if h_true is not None:
        out.append(Heading(heading_deg=h_true, source=f[0]))
    elif h_mag is not None:
        out.append(Heading(heading_deg=h_mag, magnetic=True, source=f[0]))
    return out


# ---------------------------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------------------------

SENTENCES: dict[str, Row] = {
    "HDT": Row(_hdt, "heading, true", "heading deg true, clockwise from north", 3),
    "HDM": Row(_hdm, "heading, magnetic", "heading deg magnetic, clockwise", 3),
    "HDG": Row(_hdg, "heading, deviation and variation",
               "magnetic sensor heading deg; deviation and variation deg, E positive; true when "
               "variation is sent, else magnetic", 6),
    "THS": Row(_ths, "true heading and status",
               "heading deg true; mode A/E used, M/S/V dropped", 3),
    "ROT": Row(_rot, "rate of turn",
               "deg/min, negative = bow to port; status V dropped; converted to deg/s", 3),
    "VTG": Row(_vtg, "course and speed over ground",
               "course deg true; speed knots and km/h, the field with more significant digits "
               "used, converted to m/s exactly; mode N/E/M/S -> valid=false", 10),
    "RMC": Row(_rmc, "recommended minimum: time, date, position, speed, course",
               "UTC hhmmss.ss + ddmmyy (yy < 80 -> 20yy); lat/lon ddmm.mmmm N/S E/W; speed knots; "
               "course deg true; status V or mode N/E/M/S -> no time/position, valid=false", 13),
    "ZDA": Row(_zda, "UTC time and date", "UTC hhmmss.ss, dd, mm, yyyy; local zone ignored", 7),
    "GGA": Row(_gga, "GNSS fix data",
               "lat/lon ddmm.mmmm; altitude m above MSL; quality 0 dropped; time of day unused",
               15),
    "XDR": Row(_xdr, "transducer measurements (attitude: PTCH/PITCH, ROLL)",
               "type A, units D; pitch positive bow up; roll positive starboard down", 0),
    "PASHR": Row(_pashr, "attitude: heading, roll, pitch, heave (RT300/OxTS/NovAtel/POS MV)",
                 "heading deg true (flag T); roll deg positive starboard down; pitch deg positive "
                 "bow up; heave m positive UP (assumed), negated to positive down", 12),
    "VHW": Row(_vhw, "water speed and heading",
               "speed through water knots and km/h, the field with more significant digits used, "
               "converted to m/s exactly; heading deg true (else magnetic)", 9),
    "PHTRO": Row(_phtro, "iXblue pitch and roll",
                 "pitch deg with M = bow up, P = bow down; roll deg with T = port up, B = port "
                 "down; converted to pitch + bow up, roll + starboard down", 5),
    "PHLIN": Row(_phlin, "iXblue surge, sway, heave",
                 "m; surge positive forward, sway positive LEFT (port), heave positive UP; sway "
                 "and heave negated to starboard and down", 4),
    "PHSPD": Row(_phspd, "iXblue surge, sway, heave speeds",
                 "m/s; positive forward, LEFT (port), UP; heave speed negated to positive down; "
                 "surge and sway speeds not kept", 4),
    "PSXN": Row(None, "Kongsberg Seatex proprietary, subtype in field 1", "", 0, {
        "20": Row(_psxn20, "Seatex quality of the following attitude/position sentences",
                  "digits 0 normal, 1 reduced, 2 invalid for position, height/heave, heading, "
                  "roll/pitch; no payload: attached to the next PSXN,23 and PSXN,24 motion as "
                  "quality_horizontal/height/heading/roll_pitch", 6,
                  decode_with_state=_psxn20_state),
        "22": Row(_psxn22, "Seatex gyro calibration and offset",
                  "deg; diagnostics, no payload", 4),
        "23": Row(_psxn23, "Seatex roll, pitch, heading, heave",
                  "roll deg positive port up; pitch deg positive bow up; heading deg true; heave "
                  "m positive down; the preceding PSXN,20 quality attached (height or roll/pitch "
                  "2 -> valid=false; heading 2 -> no heading message)", 6,
                  decode_with_state=_psxn23_state),
        "24": Row(_psxn24, "Seatex roll, pitch, yaw rates and vertical velocity",
                  "deg/s positive port up, bow up, bow to starboard; m/s positive down; the "
                  "preceding PSXN,20 quality attached as for PSXN,23", 6,
                  decode_with_state=_psxn24_state),
    }),
    # Furuno: subtypes other than GPatt/GPhve (AIcmd, GPint ...) are counted per subtype as
    # unknown. Version 1.5 devices send no checksum: configure the sensor checksum = "optional".
    "PFEC": Row(None, "Furuno proprietary, subtype in field 1", "", 0, {
        "GPatt": Row(_pfec_gpatt, "Furuno heading, pitch, roll",
                     "heading deg true; pitch deg positive bow up and roll deg positive "
                     "starboard down (ASSUMED, see PFEC_PITCH_SIGN)", 5),
        "GPhve": Row(_pfec_gphve, "Furuno heave",
                     "heave m positive UP (ASSUMED), negated to positive down; status V -> "
                     "valid=false", 4),
    }),
}


def conventions() -> dict[str, str]:
    """Every row's device convention by kind (``"HDT"``, ``"PSXN,23"`` ...): channel metadata."""
    out: dict[str, str] = {}
    for key, row in SENTENCES.items():
        if row.decode is not None:
            out[key] = row.convention
        for sub, srow in row.subtypes.items():
            out[f"{key},{sub}"] = srow.convention
    return out


# ---------------------------------------------------------------------------------------------
# One frame -> payloads, counted
# ---------------------------------------------------------------------------------------------


#: Address -> (kind, row) for addresses that need no subtype
#: dispatch: standard sentences of any talker (``"GPRMC"`` -> ``"RMC"``) and proprietary rows
#: without subtypes. Filled as addresses are seen, bounded; an entry whose key the table now maps to
#: another row (a row added or replaced later) is looked up again.
_DISPATCH: dict[str, tuple[str, Row | None]] = {}
_DISPATCH_SIZE = 1024


def decode_sentence(data: bytes, counters: Counters, state: SentenceState | None = None
                    ) -> list[Payload]:
    """Decode one framed sentence (``$...*hh\\r\\n``) and count the outcome in ``counters``.

    Parameters
    ----------
    data : bytes
        The sentence as framed: start character through terminator (checksum optional).
    counters : Counters
        Updated in place: ``by_kind`` and one of ``decoded``, ``unknown``, ``malformed``,
        ``out_of_range`` (or none of these for a well-formed sentence without data).
    state : SentenceState, optional
        The stream's state (one per sensor): with it, a sentence that qualifies later ones
        (``$PSXN,20``) is held and attached to them; without it, such a sentence is only checked.

    Returns
    -------
    list of Payload
        Empty when the sentence carries nothing decodable. Never raises.
    """
    end = len(data)
    if data.endswith(b"\r\n"):
        end -= 2
    elif data.endswith(b"\n"):
        end -= 1
    if end >= 4 and data[end - 3] == 0x2A:  # "*hh", already verified by the framer
        end -= 3
    try:
        fields = data[1:end].decode("ascii").split(",")
    except UnicodeDecodeError:
        counters.malformed += 1
        return []
    address = fields[0]
    hit = _DISPATCH.get(address)
    row: Row | None
    if hit is not None and hit[1] is SENTENCES.get(hit[0]):
        kind, row = hit
    else:
        if not address.isalnum():
            counters.malformed += 1
            return []
        if address[0] == "P":
            kind = address
            row = SENTENCES.get(address)
            if row is not None and (row.subtypes or row.decode is None):
                sub = fields[1] if len(fields) > 1 else ""
                subrow = row.subtypes.get(sub)
                if subrow is not None:
                    row, kind = subrow, f"{address},{sub}"
                elif row.decode is None:
                    row = None
                    if sub.isalnum() and len(sub) <= 8:
                        kind = f"{address},{sub}"
            elif len(_DISPATCH) < _DISPATCH_SIZE:
                _DISPATCH[address] = (address, row)
        else:
            if len(address) < 5:
                counters.malformed += 1
                return []
            kind = address[2:]
            row = SENTENCES.get(kind)
            if len(_DISPATCH) < _DISPATCH_SIZE:
                _DISPATCH[address] = (kind, row)
    by_kind = counters.by_kind
    seen = by_kind.get(kind)
    if seen is not None:
        by_kind[kind] = seen + 1
    else:
        count_kind(counters, kind)
    if row is None or row.decode is None:
        counters.unknown += 1
        return []
    if len(fields) < row.n_fields:
        fields.extend([""] * (row.n_fields - len(fields)))
    stateful = row.decode_with_state
    try:
        payloads = (row.decode(fields) if state is None or stateful is None
                    else stateful(fields, state))
    except _OutOfRange:
        counters.out_of_range += 1
        return []
    except _Unknown:
        counters.unknown += 1
        return []
    except Exception:
        # _Malformed, and also any decoder slip (an IndexError on a layout nobody foresaw): a bad
        # sentence must cost one counter, never the stream.
        counters.malformed += 1
        return []
    if payloads:
        counters.decoded += 1
    return payloads
