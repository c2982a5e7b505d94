"""The ``tss1`` driver: Teledyne TSS1 heave, roll and pitch, 27 bytes of ASCII without a checksum.

Layout (Teledyne TSS1 as documented by NovAtel's OEM7 "TSS1" log, Norwegian Subsea's "TSS1" API
page and the TSS DMS text quoted in UHDAS/CODAS "MAHRS diagnostics")::

    :XXAAAA MHHHHQMRRRR MPPPP<CR><LF>
    0         1         2
    012345678901234567890123456

- ``:`` start character (byte 0).
- ``XX`` horizontal acceleration, unsigned hex, 3.83 cm/s2 per bit (0 .. 9.81 m/s2).
- ``AAAA`` vertical acceleration, two's-complement hex, 0.0625 cm/s2 per bit (+-20.48 m/s2).
- a space; ``M`` heave sign (space if positive, ``-`` if negative; ``+`` is accepted too);
  ``HHHH`` heave in centimetres.
- ``Q`` status flag (see :data:`STATUS`).
- ``M`` roll sign, ``RRRR`` roll in hundredths of a degree; a space; ``M`` pitch sign, ``PPPP``
  pitch in hundredths of a degree; ``<CR><LF>``.

Signs, from the same sources: heave positive UP ("above datum", "when elevated"); roll positive PORT
UP, starboard down; pitch positive BOW UP, stern down. The gateway (``docs/interfaces.md``): heave
positive down, roll positive starboard down, pitch positive bow up. So heave is negated and roll and
pitch are taken as they are.

TSS1 has no checksum. The framer therefore accepts only bytes that match the layout exactly, and
resynchronises on ``:`` (which cannot occur inside a frame); the decoder rejects values outside
the gateway's physical range (pitch beyond +-90 deg, heave beyond +-50 m) instead of decoding
noise. Accelerations are validated but not kept (no payload field).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType

from drivers.base import Counters, Frame, FramedDriver, Motion, Payload

__all__ = ["FRAME_LEN", "STATUS", "Tss1Driver", "Tss1Framer", "decode_tss1", "make_driver"]

#: Bytes in one frame, ``:`` through ``\\n``.
FRAME_LEN = 27

#: Status flag -> meaning (Teledyne TSS DMS/HDMS text quoted in UHDAS "MAHRS diagnostics"; the
#: NovAtel SPAN output sends only F = INS active and H = INS not aligned). Upper case is settled
#: ("stable") data; lower case means the sensor is still settling (the ~3 minutes after power-on
#: or a change of mode or heave bandwidth), decoded with ``Motion.valid = False``.
STATUS: Mapping[str, str] = MappingProxyType({
    "U": "unaided mode, settled",
    "u": "unaided mode, settling",
    "G": "GPS (velocity) aided mode, settled",
    "g": "GPS (velocity) aided mode, settling",
    "H": "heading aided mode, settled",
    "h": "heading aided mode, settling",
    "F": "fully aided mode (velocity and heading), settled",
    "f": "fully aided mode (velocity and heading), settling",
})

_FRAME_RE = re.compile(
    rb":([0-9A-Fa-f]{2})([0-9A-Fa-f]{4}) ([ +-])([0-9]{4})([UuGgHhFf])([ +-])([0-9]{4})"
    rb" ([ +-])([0-9]{4})\r\n"
)

# Allowed bytes at each position, to reject a partial candidate as soon as it cannot match.
_HEXD = frozenset(b"0123456789ABCDEFabcdef")
_DIG = frozenset(b"0123456789")
_SIGN = frozenset(b" +-")
_STAT = frozenset(b"UuGgHhFf")
_ALLOWED: tuple[frozenset[int], ...] = (
    frozenset(b":"), _HEXD, _HEXD, _HEXD, _HEXD, _HEXD, _HEXD, frozenset(b" "),
    _SIGN, _DIG, _DIG, _DIG, _DIG, _STAT, _SIGN, _DIG, _DIG, _DIG, _DIG, frozenset(b" "),
    _SIGN, _DIG, _DIG, _DIG, _DIG, frozenset(b"\r"), frozenset(b"\n"),
)

_COLON = b":"

CONVENTION = ("heave cm positive UP, negated to positive down; roll 0.01 deg positive port up "
              "(= starboard down); pitch 0.01 deg positive bow up; status letter lower case = "
              "settling -> valid=false; accelerations not kept")


def _prefix_ok(buf: bytes) -> bool:
    """Whether ``buf`` (shorter than a frame, starting with ``:``) can still become a frame."""
    allowed = _ALLOWED
    return all(b in allowed[i] for i, b in enumerate(buf))


class Tss1Framer:
    """Split a TSS1 byte stream into 27-byte frames; count what it cannot use.

    Parameters
    ----------
    counters : Counters, optional
        Counters to update (the driver shares one instance between framer and decoder).

    Notes
    -----
    A *candidate* starts at ``:``. It is accepted (``frames += 1``) when its 27 bytes match the
    layout exactly, and rejected (``malformed += 1``) as soon as a byte cannot belong to the
    layout; the framer then looks for the next ``:`` after the rejected one, so a frame that
    starts inside a corrupted one is still found. Every byte outside candidates counts in
    ``garbage_bytes``. ``resyncs`` counts the times the framer lost its place: +1 when, after the
    start of the stream or an accepted frame, a garbage byte or a rejected candidate is met; it
    is not counted again until the next accepted frame. ``bytes`` counts every byte fed.

    The result does not depend on how the stream is split into chunks. A frame's
    ``t_rx_mono_ns`` is the receive time of the chunk holding its ``:``. Memory is bounded by one
    frame whatever the input, and :meth:`feed` never raises.
    """

    __slots__ = ("_buf", "_lost", "_t0", "counters")

    def __init__(self, counters: Counters | None = None) -> None:
        self.counters = counters if counters is not None else Counters()
        self._buf = b""  # a partial candidate: starts with ':', a valid prefix, no other ':'
        self._t0 = 0
        self._lost = False  # out of sync since the last accepted frame (resync already counted)

    def reset(self) -> None:
        """Forget any partial frame (the transport reconnected)."""
        self._buf = b""
        self._t0 = 0
        self._lost = False

    def _lose(self) -> None:
        if not self._lost:
            self._lost = True
            self.counters.resyncs += 1

    def feed(self, data: bytes, t_rx_mono_ns: int) -> list[Frame]:
        """Consume ``data`` received at ``t_rx_mono_ns``; return the frames it completed."""
        c = self.counters
        c.bytes += len(data)
        out: list[Frame] = []
        if not data:
            return out
        st = -1
        t_first = t_rx_mono_ns
        if self._buf:
            # The held partial candidate has no second ':', so any later start character is in
            # the new chunk and gets its receive time.
            data = self._buf + data
            st = 0
            t_first = self._t0
            self._buf = b""
        n = len(data)
        pos = 0
        match = _FRAME_RE.match
        find = data.find
        while True:
            if st < 0:
                s = find(_COLON, pos)
                end = s if s >= 0 else n
                if end > pos:
                    c.garbage_bytes += end - pos
                    self._lose()
                if s < 0:
                    return out
                st = s
                t_first = t_rx_mono_ns
            if n - st >= FRAME_LEN:
                if match(data, st) is not None:
                    c.frames += 1
                    out.append(Frame(data[st : st + FRAME_LEN], t_first))
                    self._lost = False
                    pos = st + FRAME_LEN
                else:
                    c.malformed += 1
                    self._lose()
                    pos = st + 1
                st = -1
                continue
            rest = data[st:]
            if _prefix_ok(rest):
                self._buf = rest
                self._t0 = t_first
                return out
            c.malformed += 1
            self._lose()
            pos = st + 1
            st = -1


def decode_tss1(data: bytes, counters: Counters) -> list[Payload]:
    """Decode one TSS1 frame into a :class:`~drivers.base.Motion`, counting the outcome.

    ``by_kind["TSS1"]`` += 1 for every frame, then one of ``decoded`` (a payload),
    ``malformed`` (not the layout: only for bytes that did not come from the framer) or
    ``out_of_range`` (|pitch| > 90 deg or |heave| > 50 m). Never raises.
    """
    kinds = counters.by_kind
    kinds["TSS1"] = kinds.get("TSS1", 0) + 1
    m = _FRAME_RE.fullmatch(data)
    if m is None:
        counters.malformed += 1
        return []
    g = m.groups()
    heave_cm = int(g[3]) if g[2] != b"-" else -int(g[3])
    roll = int(g[6]) if g[5] != b"-" else -int(g[6])
    pitch = int(g[8]) if g[7] != b"-" else -int(g[8])
    if not (-9000 <= pitch <= 9000 and -5000 <= heave_cm <= 5000):
        counters.out_of_range += 1
        return []
    counters.decoded += 1
    # int / int is correctly rounded: 0.01 deg and 1 cm steps land on the nearest double.
    return [Motion(heave_m=-heave_cm / 100, roll_deg=roll / 100, pitch_deg=pitch / 100,
                   valid=g[4].isupper(), source="TSS1")]


_CONVENTIONS: Mapping[str, str] = MappingProxyType({"TSS1": CONVENTION})


class Tss1Driver(FramedDriver):
    """TSS1 over a byte stream: :class:`Tss1Framer` + :func:`decode_tss1`, one Counters.

    Attributes
    ----------
    name : str
        ``"tss1"``.
    counters : Counters
        Shared by framer and decoder.
    conventions : Mapping[str, str]
        ``{"TSS1": ...}``: the device's sign conventions, for the channel metadata.
    """

    name = "tss1"
    conventions: Mapping[str, str] = _CONVENTIONS

    def __init__(self) -> None:
        super().__init__(Tss1Framer(Counters()), decode_tss1)


def make_driver(options: Mapping[str, object]) -> Tss1Driver:
    """Build a driver from a sensor's options.

    TSS1 has no options: the stream keys ``checksum`` and ``max_length`` that the config layer
    passes to every byte-stream driver do not apply to a fixed-length frame without a checksum
    and are ignored, as are the keys of other layers.
    """
    del options
    return Tss1Driver()
