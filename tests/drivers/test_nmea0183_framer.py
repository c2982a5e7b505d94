"""NmeaFramer: same result however chunked, first-byte times, every reject counted, bounded."""

from __future__ import annotations

import functools
import itertools
import operator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.base import Counters, Frame
from drivers.nmea0183.framer import DEFAULT_MAX_LENGTH, NmeaFramer
from drivers.nmea0183.framer import xor_checksum as _xor_checksum


def sentence(body: str, term: bytes = b"\r\n", lower: bool = False) -> bytes:
    """``$body*hh`` + terminator, the checksum computed here independently of the framer."""
    ck = functools.reduce(operator.xor, body[1:].encode("ascii"), 0)
    hexd = f"{ck:02x}" if lower else f"{ck:02X}"
    return f"{body}*{hexd}".encode("ascii") + term


# Real lines (gpsd test logs saab-r4.log, rst39.log, pypilot.log); the checksums are the devices'.
HEHDT = b"$HEHDT,4.0,T*2B\r\n"
HEROT = b"$HEROT,0.0,A*2B\r\n"
AIVDO = b"!AIVDO,1,1,,B,13`kvwO005wJnb0Lfo:@7P8F05`L,0*5B\n"
PASHR = b"$PASHR,204132.000,010.51,T,+00.39,-00.79,-00.84,0.151,0.075,0.555,1,0*03\r\n"
APXDR = b"$APXDR,A,0.135,D,PTCH*7C\n"

# A stream exercising every path, and what the framer must make of it.
MIXED = (
    b"\x00\xffnoise"  # 7 garbage bytes, 1 resync
    + HEHDT
    + b"$GPHDT,12"  # cut by the next '$': malformed, resync
    + HEROT
    + b"$HEHDT,4.0,T*2C\r\n"  # checksum error
    + b"$HEHDT,4.0,T\r\n"  # missing checksum (required)
    + AIVDO
    + b"\r\n"  # 2 garbage bytes, 1 resync
    + b"$" + b"A" * 200 + b"\r\n"  # too long, resync
    + PASHR
    + b"$HEHDT,4.\x01,T*2B\r\n"  # non-printable: malformed
    + APXDR
    + b"$HEHDT,4.0,T*2"  # incomplete at end of stream: stays buffered
)
MIXED_FRAMES = [HEHDT, HEROT, AIVDO, PASHR, APXDR]
MIXED_COUNTS = {
    "frames": 5, "bytes": len(MIXED), "checksum_errors": 1, "missing_checksum": 1, "too_long": 1,
    "garbage_bytes": 9, "resyncs": 4, "malformed": 2,
}


def counts(c: Counters) -> dict[str, object]:
    return {k: v for k, v in c.as_dict().items() if k in MIXED_COUNTS}


def feed_chunks(fr: NmeaFramer, data: bytes, cuts: list[int]) -> list[Frame]:
    """Feed ``data`` cut at ``cuts``; chunk i is received at time i."""
    out: list[Frame] = []
    bounds = [0, *sorted(set(cuts)), len(data)]
    for i, (a, b) in enumerate(itertools.pairwise(bounds)):
        out += fr.feed(data[a:b], i)
    return out


def chunk_time(cuts: list[int], offset: int) -> int:
    """Index of the chunk (as cut by feed_chunks) holding byte ``offset``."""
    return sum(1 for c in sorted(set(cuts)) if 0 < c <= offset)


# ---------------------------------------------------------------------------------------------


def test_mixed_stream_whole() -> None:
    fr = NmeaFramer()
    frames = fr.feed(MIXED, 42)
    assert [f.data for f in frames] == MIXED_FRAMES
    assert all(f.t_rx_mono_ns == 42 for f in frames)
    assert counts(fr.counters) == MIXED_COUNTS
    assert fr._buf == b"$HEHDT,4.0,T*2"


def test_mixed_stream_byte_by_byte() -> None:
    fr = NmeaFramer()
    frames = feed_chunks(fr, MIXED, list(range(1, len(MIXED))))
    assert [f.data for f in frames] == MIXED_FRAMES
    assert counts(fr.counters) == MIXED_COUNTS
    # each frame is stamped with the time of the chunk (= byte index) of its first byte
    assert [f.t_rx_mono_ns for f in frames] == [MIXED.index(f) for f in MIXED_FRAMES]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(min_value=1, max_value=len(MIXED) - 1), max_size=40))
def test_mixed_stream_random_splits(cuts: list[int]) -> None:
    fr = NmeaFramer()
    frames = feed_chunks(fr, MIXED, cuts)
    assert [f.data for f in frames] == MIXED_FRAMES
    assert counts(fr.counters) == MIXED_COUNTS
    assert [f.t_rx_mono_ns for f in frames] == [chunk_time(cuts, MIXED.index(f))
                                                for f in MIXED_FRAMES]


def test_frame_split_keeps_first_chunk_time() -> None:
    fr = NmeaFramer()
    assert fr.feed(b"garbage$HEH", 100) == []
    assert fr.feed(b"DT,4.0", 200) == []
    assert fr.feed(b",T*2B\r", 300) == []
    frames = fr.feed(b"\n" + HEROT[:3], 400)
    assert frames == [Frame(HEHDT, 100)]
    assert fr.feed(HEROT[3:], 500) == [Frame(HEROT, 400)]


def test_terminators_kept_as_sent() -> None:
    lf = sentence("$GPHDT,25.50,T", b"\n")
    crlf = sentence("$GPHDT,25.50,T", b"\r\n")
    fr = NmeaFramer()
    assert [f.data for f in fr.feed(lf + crlf, 0)] == [lf, crlf]
    assert lf == b"$GPHDT,25.50,T*37\n"  # rst39.log has the same sentence with \r\n


def test_garbage_counted_exactly() -> None:
    fr = NmeaFramer()
    frames = fr.feed(b"abc" + HEHDT + b"\r\n\r\n" + HEROT + b"xy", 0)
    assert len(frames) == 2
    c = fr.counters
    assert (c.garbage_bytes, c.resyncs, c.frames, c.malformed) == (3 + 4 + 2, 3, 2, 0)


def test_garbage_run_over_chunks_is_one_resync() -> None:
    fr = NmeaFramer()
    for _ in range(10):
        fr.feed(b"\x00" * 7, 0)
    fr.feed(HEHDT, 1)
    assert (fr.counters.garbage_bytes, fr.counters.resyncs, fr.counters.frames) == (70, 1, 1)


def test_broken_checksums_counted_exactly() -> None:
    good = [sentence(f"$HEHDT,{h}.0,T") for h in range(5)]
    bad = [g.replace(b"*", b"0*") for g in good[:3]]  # one more byte: checksum no longer matches
    fr = NmeaFramer()
    frames = fr.feed(b"".join(x for pair in zip(good, [*bad, b"", b""], strict=True)
                              for x in pair), 0)
    assert [f.data for f in frames] == good
    c = fr.counters
    assert (c.checksum_errors, c.frames, c.resyncs, c.malformed, c.garbage_bytes) == (3, 5, 0, 0, 0)


def test_lower_and_mixed_case_hex_accepted() -> None:
    lower = sentence("$GPGGA,130711,5012.790800,N,00806.879600,W,2,,,,,,,", lower=True)
    assert lower.endswith(b"*6a\r\n")  # saab-r4.log sends *6A
    mixed = b"$HEHDT,4.0,T*2b\r\n"
    fr = NmeaFramer()
    assert [f.data for f in fr.feed(lower + mixed, 0)] == [lower, mixed]


@pytest.mark.parametrize("bad", [b"*2G", b"*+B", b"* B", b"*_B"])
def test_bad_hex_digits_malformed(bad: bytes) -> None:
    fr = NmeaFramer()
    assert fr.feed(b"$HEHDT,4.0,T" + bad + b"\r\n", 0) == []
    assert fr.counters.malformed == 1 and fr.counters.checksum_errors == 0


def test_missing_checksum_required_vs_optional() -> None:
    line = b"$HEHDT,4.0,T\r\n"
    req = NmeaFramer(checksum="required")
    assert req.feed(line, 0) == []
    assert (req.counters.missing_checksum, req.counters.frames) == (1, 0)
    opt = NmeaFramer(checksum="optional")
    assert opt.feed(line, 0) == [Frame(line, 0)]
    assert opt.counters.missing_checksum == 0
    # optional still verifies a checksum that is there
    assert opt.feed(b"$HEHDT,4.0,T*2C\r\n", 0) == []
    assert opt.counters.checksum_errors == 1


@pytest.mark.parametrize("line", [b"$HEHDT,4*0,T*2B\r\n", b"$HEHDT,4.0,T*2\r\n", b"$*00\r\n",
                                  b"$\r\n", b"$HEHDT,4.0,T*\r\n"])
def test_misplaced_star_or_empty_body_malformed(line: bytes) -> None:
    fr = NmeaFramer(checksum="optional")
    assert fr.feed(line, 0) == []
    assert fr.counters.malformed == 1


def test_dollar_inside_sentence_restarts() -> None:
    fr = NmeaFramer()
    frames = fr.feed(b"$GPHDT,12" + HEHDT, 7)
    assert frames == [Frame(HEHDT, 7)]
    assert (fr.counters.malformed, fr.counters.resyncs, fr.counters.garbage_bytes) == (1, 1, 0)
    # '!' is a start character too: the partial before it is dropped the same way
    fr2 = NmeaFramer()
    assert [f.data for f in fr2.feed(b"$GPGGA,1" + AIVDO, 0)] == [AIVDO]
    assert fr2.counters.malformed == 1


def test_non_printable_rejected() -> None:
    fr = NmeaFramer()
    assert fr.feed(b"$HEHDT,4.0,\xc3T*2B\r\n" + b"$HEHDT,4.0,\tT*2B\r\n", 0) == []
    assert fr.counters.malformed == 2


def test_max_length_boundary() -> None:
    body = "$PXXXX," + "1" * (DEFAULT_MAX_LENGTH - 12)
    exact = sentence(body)  # = DEFAULT_MAX_LENGTH bytes with \r\n
    assert len(exact) == DEFAULT_MAX_LENGTH
    over = sentence(body + "1")
    fr = NmeaFramer()
    assert [f.data for f in fr.feed(exact + over + HEHDT, 0)] == [exact, HEHDT]
    assert (fr.counters.too_long, fr.counters.resyncs) == (1, 1)


def test_long_line_bounded_and_recovered() -> None:
    fr = NmeaFramer(max_length=82)
    for _ in range(1000):
        assert fr.feed(b"$GPXXX" + b"9" * 994, 0) == []  # no '\n' for a megabyte
        assert len(fr._buf) < 82
    frames = fr.feed(b"tail of the long line\r\n" + HEHDT, 1)
    assert frames == [Frame(HEHDT, 1)]
    c = fr.counters
    # every '$' restarts: 1000 too-long candidates, none merely malformed; the tail is not garbage
    assert (c.too_long, c.malformed, c.garbage_bytes, c.frames) == (1000, 0, 0, 1)


def test_long_line_without_start_characters() -> None:
    fr = NmeaFramer()
    fr.feed(b"$GPGGA," + b"1" * 5000, 0)
    fr.feed(b"2" * 5000, 0)
    assert len(fr._buf) == 0
    assert fr.feed(b"3\n" + HEROT, 5) == [Frame(HEROT, 5)]
    assert (fr.counters.too_long, fr.counters.garbage_bytes, fr.counters.resyncs) == (1, 0, 1)


def test_reset_drops_partial() -> None:
    fr = NmeaFramer()
    fr.feed(HEHDT[:8], 0)
    fr.reset()
    assert fr.feed(HEHDT[8:] + HEROT, 1) == [Frame(HEROT, 1)]
    assert fr.counters.garbage_bytes == len(HEHDT) - 8


def test_bad_options_raise() -> None:
    with pytest.raises(ValueError):
        NmeaFramer(checksum="sometimes")
    with pytest.raises(ValueError):
        NmeaFramer(max_length=5)
    with pytest.raises(ValueError):
        NmeaFramer(max_length=True)


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=1, max_size=400))
def test_xor_checksum_matches_reference(body: bytes) -> None:
    assert _xor_checksum(body) == functools.reduce(operator.xor, body, 0)


# Binary noise, with NMEA-ish bytes mixed in so that every path is reached.
NOISE = st.lists(
    st.one_of(st.binary(max_size=64), st.sampled_from([HEHDT, HEROT, AIVDO, PASHR, b"$", b"!",
                                                       b"\r\n", b"\n", b"*", b"*2B", b","])),
    max_size=40,
).map(b"".join)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(NOISE, st.lists(st.integers(min_value=1, max_value=4000), max_size=30),
       st.sampled_from([11, 40, 82, 120]), st.sampled_from(["required", "optional"]))
def test_noise_never_raises_and_stays_bounded(data: bytes, cuts: list[int], max_length: int,
                                              checksum: str) -> None:
    cuts = [c for c in cuts if c < len(data)]
    fr = NmeaFramer(checksum=checksum, max_length=max_length)
    out: list[Frame] = []
    bounds = [0, *sorted(set(cuts)), len(data)]
    for a, b in itertools.pairwise(bounds):
        out += fr.feed(data[a:b], 0)
        assert len(fr._buf) < max_length
    c = fr.counters
    assert c.bytes == len(data)
    assert c.frames == len(out)
    assert c.garbage_bytes + sum(len(f.data) for f in out) <= len(data)
    for f in out:
        assert f.data[:1] in (b"$", b"!") and f.data.endswith(b"\n")
        assert len(f.data) <= max_length
    # chunking changes nothing
    whole = NmeaFramer(checksum=checksum, max_length=max_length)
    assert [f.data for f in whole.feed(data, 0)] == [f.data for f in out]
    assert whole.counters == c
