"""Reading hostile recordings: corrupt chunks skipped and reported, broken framing resynchronised,
absurd sizes refused, hostile JSON counted, the reorder heap bounded, FIFOs refused.

Each file is a real recording from the recorder, mutated with :mod:`struct` the way bit rot, a bad
copy or a malicious writer would (MCAP spec: record = opcode u8, length u64, body; a chunk body =
start u64, end u64, uncompressed size u64, CRC u32, compression (u32 length + bytes), records
(u64 length + bytes)). The ``mcap`` library reads the pristine file as the reference.
"""

from __future__ import annotations

import inspect
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
import zstandard
from mcap.reader import make_reader

from gateway.errors import RecordingError
from gateway.recording import FileStatus, McapWriter, Recorder, iter_messages, read_file_metadata
from gateway.recording.reader import MAX_CHUNK_BYTES, MAX_JSON_DEPTH, REORDER_MAX_MESSAGES
from tests.gateway.recording.test_mcap import T0, FakeClock, read_numbers, record_file, tick

N = 400  # ticks of the test file: about 20 chunks of 2000 bytes


def chunks(path: Path) -> list[tuple[int, int, int, int]]:
    """(start, length, first log time, last log time) of every chunk, from mcap's reader."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted((c.chunk_start_offset, c.chunk_length, c.message_start_time,
                   c.message_end_time) for c in summary.chunk_indexes)


def numbers_outside(path: Path, lost: list[int]) -> list[int]:
    """The tick numbers mcap reads from the pristine file outside the chunks ``lost``."""
    spans = [chunks(path)[i][2:] for i in lost]
    with path.open("rb") as f:
        return [int(m.data.split(b'"n":')[1].split(b",")[0])
                for _, _, m in make_reader(f).iter_messages()
                if not any(a <= m.log_time <= b for a, b in spans)]


def summary_start(data: bytes) -> int:
    # the footer: opcode, length, summary start, summary offset start, CRC; then the magic
    return int(struct.unpack_from("<Q", data, len(data) - 8 - 4 - 8 - 8)[0])


def without_summary(data: bytes) -> bytes:
    """What a killed recorder leaves: every chunk, no data end, summary nor footer."""
    return data[: summary_start(data) - 13]  # the data end record is 9 + 4 bytes


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = record_file(tmp_path_factory.mktemp("rec"), N)
    assert len(chunks(path)) >= 12
    return path


def write(tmp_path: Path, data: bytes | bytearray, name: str = "bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(bytes(data))
    return p


def test_bit_flip_in_the_first_chunk_skips_that_chunk_only(pristine: Path, tmp_path: Path) -> None:
    data = bytearray(pristine.read_bytes())
    start, length, _, _ = chunks(pristine)[0]
    data[start + length // 2] ^= 0x10
    got, st = read_numbers(write(tmp_path, data))
    expected = numbers_outside(pristine, [0])
    assert got == expected and 0 < len(expected) < N
    # The first chunk held the channels: the summary's copy of them is used for the rest.
    assert st.complete and st.damaged and st.undecodable == 0
    [skip] = st.skipped_chunks
    assert (skip.start, skip.end) == (start, start + length)
    assert skip.messages == N - len(expected) == st.lost_messages  # from the chunk index
    assert "CRC" in skip.reason or "zstd" in skip.reason
    assert st.skipped_chunk_count == 1 and any("skipped bytes" in p for p in st.problems())


def test_first_chunk_lost_without_summary_counts_the_rest_as_undecodable(
        pristine: Path, tmp_path: Path) -> None:
    data = bytearray(without_summary(pristine.read_bytes()))
    start, length, _, _ = chunks(pristine)[0]
    data[start + length // 2] ^= 0x10
    got, st = read_numbers(write(tmp_path, data))
    lost = N - len(numbers_outside(pristine, [0]))
    # No other copy of the channels: the later messages are counted, not guessed at.
    assert got == [] and st.truncated
    assert st.undecodable == N - lost
    assert st.skipped_chunks[0].messages == lost  # from the message indexes after the chunk


def test_corrupt_chunk_in_the_middle_of_a_killed_recording(pristine: Path, tmp_path: Path) -> None:
    data = bytearray(without_summary(pristine.read_bytes()))
    start, length, _, _ = chunks(pristine)[3]
    data[start + length - 10] ^= 0xFF
    got, st = read_numbers(write(tmp_path, data))
    assert got == numbers_outside(pristine, [3])
    [skip] = st.skipped_chunks
    assert skip.messages == N - len(got) and (skip.start, skip.end) == (start, start + length)
    assert st.truncated and st.valid_bytes == len(data) and st.error is not None


def _set(data: bytearray, at: int, fmt: str, value: int | bytes) -> None:
    struct.pack_into(fmt, data, at, value)


@pytest.mark.parametrize("mutation", ["2**63 size", "1 GiB size", "crc", "unknown compression",
                                      "lz4 garbage", "records length"])
@pytest.mark.parametrize("summary", [True, False])
def test_chunk_head_mutations_skip_the_chunk(pristine: Path, tmp_path: Path, mutation: str,
                                             summary: bool) -> None:
    raw = pristine.read_bytes()
    data = bytearray(raw if summary else without_summary(raw))
    start, length, _, _ = chunks(pristine)[2]
    body = start + 9
    if mutation == "2**63 size":
        _set(data, body + 16, "<Q", 1 << 63)
    elif mutation == "1 GiB size":
        _set(data, body + 16, "<Q", 1 << 30)
    elif mutation == "crc":
        _set(data, body + 24, "<I", struct.unpack_from("<I", data, body + 24)[0] ^ 1)
    elif mutation == "unknown compression":
        data[body + 32 : body + 36] = b"zstx"
    elif mutation == "lz4 garbage":
        # zstd data named lz4: the record is one byte shorter, the summary's offsets are off
        new = bytes(data[body : body + 28]) + struct.pack("<I", 3) + b"lz4" + bytes(
            data[body + 36 : start + length])
        data[start : start + length] = struct.pack("<BQ", 6, len(new)) + new
    else:
        # the compressed length one more: the chunk's lengths no longer add up (resynchronised)
        _set(data, body + 36, "<Q", struct.unpack_from("<Q", data, body + 36)[0] + 1)
    bad = write(tmp_path, data)
    got, st = read_numbers(bad)
    assert got == numbers_outside(pristine, [2])
    assert st.complete == summary
    [skip] = st.skipped_chunks
    assert skip.start == start and skip.messages == N - len(got)
    if "size" in mutation:
        assert str(MAX_CHUNK_BYTES) in skip.reason


def test_absurd_size_claims_are_refused_quickly_in_bounded_memory(
        pristine: Path, tmp_path: Path) -> None:
    # In a child, to see its peak RSS: decompressing into the claimed size took 1.1 GB before.
    data = bytearray(pristine.read_bytes())
    c = chunks(pristine)
    _set(data, c[1][0] + 9 + 16, "<Q", 1 << 30)
    _set(data, c[4][0] + 9 + 16, "<Q", 1 << 63)
    _set(data, c[6][0] + 9 + 16, "<Q", (1 << 64) - 1)
    bad = write(tmp_path, data)
    # VmHWM: the child's own peak (getrusage's ru_maxrss keeps the forking pytest's over exec)
    code = (
        "import sys\n"
        "from gateway.recording import iter_messages\n"
        "s = iter_messages(sys.argv[1]); n = sum(1 for _ in s)\n"
        "hwm = next(int(x.split()[1]) for x in open('/proc/self/status')\n"
        "           if x.startswith('VmHWM:'))\n"
        "print(n, s.files[0].skipped_chunk_count, hwm // 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(bad)], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).parents[3])
    n, skipped, rss_mib = map(int, out.stdout.split())
    assert n == len(numbers_outside(pristine, [1, 4, 6])) and skipped == 3
    assert rss_mib < 250


def test_broken_record_framing_resynchronises(pristine: Path, tmp_path: Path) -> None:
    raw = pristine.read_bytes()
    c = chunks(pristine)
    cases: dict[str, tuple[bytes, list[int]]] = {}
    # A chunk's length past the end of the file, without a summary: a scan for the next record
    # head (the chunk's message indexes); the same with a summary, in the next test.
    d = bytearray(without_summary(raw))
    _set(d, c[2][0] + 1, "<Q", struct.unpack_from("<Q", d, c[2][0] + 1)[0] | (1 << 50))
    cases["length past the end"] = (bytes(d), [2])
    d = bytearray(raw)  # two chunks in a row broken, with a summary: the index finds the third
    d[c[8][0] + 2 : c[9][0] + 20] = bytes(c[9][0] + 18 - c[8][0])
    cases["two chunks broken, summary"] = (bytes(d), [8, 9])
    d = bytearray(without_summary(raw))
    _set(d, c[5][0] + 1, "<Q", c[5][1] - 9 - 1)  # one byte short: the lengths disagree
    cases["length one short"] = (bytes(d), [5])
    d = bytearray(without_summary(raw))
    a = c[7][0] + 100
    d[a : a + 2 * c[7][1]] = bytes(2 * c[7][1])  # zeros over two chunks and their indexes
    lost = [i for i in range(len(c)) if c[i][0] < a + 2 * c[7][1] and c[i][0] + c[i][1] > a]
    cases["zeros in the middle"] = (bytes(d), lost)
    d = bytearray(without_summary(raw))
    d[c[4][0]] = 0x42  # an invalid opcode
    cases["opcode"] = (bytes(d), [4])
    for name, (content, lost) in cases.items():
        got, st = read_numbers(write(tmp_path, content))
        assert got == numbers_outside(pristine, lost), name
        assert st.resyncs >= 1 and st.skipped_chunks, name
        assert any("resynchronised" in s.reason for s in st.skipped_chunks), name
        assert st.error is None or "truncated" in st.error, name


def test_a_broken_chunk_head_is_mended_from_the_chunk_index(pristine: Path,
                                                            tmp_path: Path) -> None:
    data = bytearray(pristine.read_bytes())
    c = chunks(pristine)
    _set(data, c[2][0] + 1, "<Q", struct.unpack_from("<Q", data, c[2][0] + 1)[0] | (1 << 50))
    data[c[6][0]] = 0x46  # the opcode
    got, st = read_numbers(write(tmp_path, data))
    assert got == list(range(N)) and st.repaired == 2 and not st.damaged
    assert st.resyncs == 0 and "mended" in st.summary()


def test_zeros_to_the_end_still_stop_reading_there(pristine: Path, tmp_path: Path) -> None:
    raw = pristine.read_bytes()
    start = chunks(pristine)[-1][0]
    got, st = read_numbers(write(tmp_path, raw[:start] + bytes(300_000)))
    assert got == numbers_outside(pristine, [len(chunks(pristine)) - 1])
    assert st.error is not None and "opcode 0x00" in st.error and st.resyncs == 0


def _inner(data: bytes, start: int) -> bytes:
    body = start + 9
    usize = struct.unpack_from("<Q", data, body + 16)[0]
    (clen,) = struct.unpack_from("<I", data, body + 28)
    (dlen,) = struct.unpack_from("<Q", data, body + 32 + clen)
    comp = data[body + 40 + clen : body + 40 + clen + dlen]
    return zstandard.decompress(comp, usize)


def _chunk_record(inner: bytes, t0: int, t1: int) -> bytes:
    comp = zstandard.compress(inner)
    body = struct.pack("<QQQII", t0, t1, len(inner), zlib.crc32(inner), 4) + b"zstd"
    body += struct.pack("<Q", len(comp)) + comp
    return struct.pack("<BQ", 6, len(body)) + body


def test_recompressed_chunk_with_a_broken_record_keeps_what_precedes_it(
        pristine: Path, tmp_path: Path) -> None:
    raw = without_summary(pristine.read_bytes())
    start, length, t0, t1 = chunks(pristine)[3]
    inner = bytearray(_inner(raw, start))
    # Walk to the 6th message and give it a length past the chunk's end (the CRC is recomputed).
    pos, seen = 0, 0
    while True:
        op, n = struct.unpack_from("<BQ", inner, pos)
        if op == 0x05:
            seen += 1
            if seen == 6:
                break
        pos += 9 + n
    struct.pack_into("<Q", inner, pos + 1, len(inner))
    data = raw[:start] + _chunk_record(bytes(inner), t0, t1) + raw[start + length:]
    got, st = read_numbers(write(tmp_path, data))
    whole = numbers_outside(pristine, [])
    in_chunk = sorted(set(whole) - set(numbers_outside(pristine, [3])))
    assert got == [n for n in whole if n not in in_chunk[5:]]  # the first five are kept
    [skip] = st.skipped_chunks
    assert skip.messages == len(in_chunk) - 5 and "5 messages before it read" in skip.reason


def test_zeros_after_a_chunks_records_stop_that_chunk(pristine: Path, tmp_path: Path) -> None:
    # A decompression bomb within the size limit: the zeros are not read as 9-byte records.
    raw = without_summary(pristine.read_bytes())
    start, length, t0, t1 = chunks(pristine)[3]
    inner = _inner(raw, start) + bytes(8 << 20)
    data = raw[:start] + _chunk_record(inner, t0, t1) + raw[start + length:]
    got, st = read_numbers(write(tmp_path, data))
    assert got == numbers_outside(pristine, [])
    [skip] = st.skipped_chunks
    assert "invalid opcode 0x00" in skip.reason and skip.messages == 0


def test_string_and_map_lengths_past_their_record(pristine: Path, tmp_path: Path) -> None:
    raw = without_summary(pristine.read_bytes())
    start, length, t0, t1 = chunks(pristine)[0]
    inner = bytearray(_inner(raw, start))
    pos = 0
    while inner[pos] != 0x04:  # the first channel record: its topic length to 2**32 - 1
        pos += 9 + struct.unpack_from("<Q", inner, pos + 1)[0]
    struct.pack_into("<I", inner, pos + 9 + 4, 0xFFFFFFFF)
    data = bytearray(raw[:start] + _chunk_record(bytes(inner), t0, t1) + raw[start + length:])
    # and the first metadata record's map length
    md = data.index(b"gateway.recording") - 4 - 9
    assert data[md] == 0x0C
    name_length = struct.unpack_from("<I", data, md + 9)[0]
    struct.pack_into("<I", data, md + 9 + 4 + name_length, 0xFFFFFFFF)
    bad = write(tmp_path, data)
    st = iter_messages(bad)
    list(st)  # no exception, nothing allocated past the records
    assert st.files[0].skipped_chunks and st.files[0].undecodable > 0
    assert "gateway.recording" not in read_file_metadata(bad)
    assert "gateway.config" in read_file_metadata(bad)


# ------------------------------------------------------------------------------ messages

def _file_of(tmp_path: Path, payloads: list[tuple[int, bytes]]) -> Path:
    path = tmp_path / "m.mcap"
    with path.open("wb") as f:
        w = McapWriter(f)
        w.start(library="test")
        cid = w.register_channel("/x", "json", w.register_schema("gateway.Event", "jsonschema",
                                                                 b"{}"))
        for t, data in payloads:
            w.add_message(cid, t, data, t)
        w.finish()
    return path


def test_hostile_json_is_counted_and_numbers_stay_floatable(tmp_path: Path) -> None:
    def nested(depth: int) -> bytes:
        return b'{"a":' + b"[" * (depth - 1) + b"1" + b"]" * (depth - 1) + b"}"

    cases = [
        (nested(5000), False),
        (nested(MAX_JSON_DEPTH + 1), False),
        (nested(MAX_JSON_DEPTH), True),
        (b'{"v":' + b"9" * 400 + b"}", False),  # past the float range: float() would raise
        (b'{"v":-' + b"9" * 400 + b"}", False),
        (b'{"v":' + str(2**70).encode() + b"}", True),  # a float, as orjson reads it
        (b'{"v":NaN,"s":"\\ud800"}', True),  # what the writer writes for these
        (b"[1]", False),
        (b"not json", False),
        (b'{"wide":[' + b",".join([b"[1]"] * 500) + b"]}", True),
    ]
    path = _file_of(tmp_path, [(T0 + i, d) for i, (d, _) in enumerate(cases)])
    stream = iter_messages(path)
    got = list(stream)
    st = stream.files[0]
    assert [m.log_time_ns - T0 for m in got] == [i for i, (_, ok) in enumerate(cases) if ok]
    assert st.undecodable == st.skipped == sum(not ok for _, ok in cases)
    assert st.damaged and not st.skipped_chunks
    assert type(got[1].message["v"]) is float and got[2].message["s"] == "\ud800"
    for m in got:
        for v in m.message.values():
            if isinstance(v, int | float):
                float(v)


def test_times_past_int64_are_undecodable(tmp_path: Path) -> None:
    path = _file_of(tmp_path, [(T0, b'{"a":1}'), (1 << 63, b'{"a":2}'), ((1 << 64) - 1, b"{}")])
    stream = iter_messages(path)
    assert [m.message["a"] for m in stream] == [1]
    assert stream.files[0].undecodable == 2


def test_reorder_heap_is_bounded_by_count(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, utc_now_ns=FakeClock(), chunk_size=20_000)
    rec.start()
    for i in range(0, 5000, 500):
        rec.submit([tick(j, t=T0) for j in range(i, i + 500)])  # one time stamp
    # the last one late past the 10 s window, behind one already given
    rec.submit([tick(5000, t=T0 + 30 * 10**9), tick(5001, t=T0 + 45 * 10**9),
                tick(5002, t=T0 + 1)])
    rec.close()
    stream = iter_messages(rec.stats.files_written, reorder_max_messages=300)
    st = stream.files[0]
    got = []
    for m in stream:
        got.append(m.message["n"])
        assert st.messages - len(got) <= 300  # never more held back than the bound
    assert got == [*range(5000), 5000, 5002, 5001]  # equal stamps keep write order
    assert st.reorder_forced == 5000 - 300 and st.out_of_order == 1
    default = inspect.signature(iter_messages).parameters["reorder_max_messages"].default
    assert default == REORDER_MAX_MESSAGES


def test_a_fifo_a_directory_and_a_device_are_refused_before_opening(tmp_path: Path) -> None:
    fifo = tmp_path / "rec.mcap"
    os.mkfifo(fifo)
    # In a child with a deadline: opening a FIFO for reading waits for a writer forever.
    code = ("import sys\nfrom gateway.recording import iter_messages\n"
            "try:\n    iter_messages(sys.argv[1])\nexcept Exception as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True,
                         text=True, timeout=60, cwd=Path(__file__).parents[3])
    assert "not a regular file (a FIFO)" in out.stdout and str(fifo) in out.stdout
    for path, kind in ((tmp_path, "a directory"), (Path("/dev/null"), "a character device")):
        with pytest.raises(RecordingError, match=f"not a regular file \\({kind}\\)"):
            iter_messages(path)
        with pytest.raises(RecordingError, match="not a regular file"):
            read_file_metadata(path)


def test_on_truncated_reports_a_complete_but_damaged_file(pristine: Path, tmp_path: Path) -> None:
    data = bytearray(pristine.read_bytes())
    start, length, _, _ = chunks(pristine)[5]
    data[start + length // 2] ^= 0x01
    seen: list[FileStatus] = []
    stream = iter_messages(write(tmp_path, data), on_truncated=seen.append)
    list(stream)
    assert seen == stream.files and seen[0].complete and seen[0].damaged
    assert "skipped bytes" in seen[0].summary()
    seen.clear()
    list(iter_messages(pristine, on_truncated=seen.append))
    sound = iter_messages(pristine)
    list(sound)
    assert seen == [] and sound.files[0].summary() == "sound"


class _Interrupting:
    """A value whose encoding is interrupted, as Ctrl-C (or a SIGTERM handler) lands while
    orjson calls back into Python for it."""

    def __init__(self, exc: BaseException) -> None:
        self.exc: BaseException | None = exc

    def tolist(self) -> object:
        exc, self.exc = self.exc, None
        if exc is not None:  # a signal lands once: encoded again, the value is fine
            raise exc
        return 1


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), SystemExit(143)])
def test_an_interrupt_while_encoding_is_not_taken_for_a_bad_value(exc: BaseException,
                                                                   tmp_path: Path) -> None:
    # orjson turns whatever `default` raises into a TypeError, and the TypeError means "encode
    # it another way" or "count a bad record": a Ctrl-C during `gateway import` was lost so.
    from gateway.recording import McapWriter, encode_message
    from gateway.samples import Record

    with pytest.raises(type(exc)):
        encode_message({"v": _Interrupting(exc)})
    assert encode_message({"v": _Interrupting(None)}) == b'{"v":1}'  # type: ignore[arg-type]
    with (tmp_path / "x.mcap").open("wb") as f:
        w = McapWriter(f)
        w.start(library="test")
        w.register_channel("/t", "json", 0)
        with pytest.raises(type(exc)):
            w.add_records([Record("/t", "gateway.Event", 1, 1, {"v": _Interrupting(exc)})])
        assert w.messages == 0


# ------------------------------------------------------------------------------ left-out topics

def test_left_out_topics_counted_unparsed_read_as_with_every_message_parsed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The messages of a channel left out are only counted while a chunk is parsed (the fast
    path); a channel redefined in a chunk is decided again from there on; a broken record
    counts the messages before it, left out or not. Read as without the fast path."""
    from gateway.recording import _filereader
    from gateway.recording.writer import _map, _record, _str

    path = tmp_path / "left_out.mcap"
    with path.open("wb") as f:
        w = McapWriter(f, chunk_size=1500)
        w.start(library="test")
        sid = w.register_schema("gateway.Event", "jsonschema", b"{}")
        keep = w.register_channel("/keep", "json", sid)
        drop = w.register_channel("/drop", "json", sid)
        for i in range(300):
            if i == 150:  # channel "drop" redefined, in the middle of a chunk, as a kept topic
                w._buf += _record(0x04, struct.pack("<HH", drop, sid) + _str("/keep2")
                                  + _str("json") + _map({}))
            for cid in (keep, drop):
                w.add_message(cid, T0 + i * 1000 + cid, b'{"n":%d}' % i, T0 + i * 1000)
        w.finish()
    raw = without_summary(path.read_bytes())
    # the same file with a broken record in its third chunk (a length past the chunk's end)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 6
    c = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[2]
    start, length = c.chunk_start_offset, c.chunk_length
    inner = bytearray(_inner(raw, start))
    pos, seen = 0, 0
    while True:
        op, n = struct.unpack_from("<BQ", inner, pos)
        seen += op == 0x05
        if seen == 5:
            break
        pos += 9 + n
    struct.pack_into("<Q", inner, pos + 1, len(inner))
    broken = write(tmp_path, raw[:start] + _chunk_record(bytes(inner), c.message_start_time,
                                                         c.message_end_time) + raw[start + length:])

    def read(p: Path) -> tuple[list[tuple[str, int, object]], FileStatus]:
        stream = iter_messages(p, {"/keep", "/keep2"})
        return [(m.topic, m.log_time_ns, m.message["n"]) for m in stream], stream.files[0]

    fast = [read(path), read(broken)]
    original = _filereader._FileReader._inner
    monkeypatch.setattr(_filereader._FileReader, "_inner",
                        staticmethod(lambda data, drop=(): original(data)))
    slow = [read(path), read(broken)]
    assert fast == slow
    (got, _), (got_broken, st) = fast
    assert [n for t, _, n in got if t == "/keep2"] == list(range(150, 300))
    assert len(got) == 450 and 0 < len(got) - len(got_broken) < 30
    [skip] = st.skipped_chunks
    assert "4 messages before it read" in skip.reason


def test_reorder_fifo_while_in_order_then_heap_as_the_heap_alone(tmp_path: Path) -> None:
    """_reorder keeps in-order messages in a FIFO, and turns it into its heap at the first
    message out of order: the messages, their order and the counts are the heap's alone."""
    import heapq
    import random
    from types import SimpleNamespace

    from gateway.recording.reader import _reorder

    def heap_only(ts: list[int], window: int, max_held: int, st: FileStatus) -> list[int]:
        heap: list[tuple[int, int]] = []
        out: list[int] = []
        newest, last = None, -1
        for order, t in enumerate(ts):
            heapq.heappush(heap, (t, order))
            newest = t if newest is None else max(newest, t)
            while heap and (heap[0][0] <= newest - window or len(heap) > max_held):
                st.reorder_forced += heap[0][0] > newest - window
                item = heapq.heappop(heap)
                st.out_of_order += item[0] < last
                last = max(last, item[0])
                out.append(item[1])
        for t, order in sorted(heap):
            st.out_of_order += t < last
            last = max(last, t)
            out.append(order)
        return out

    rng = random.Random(3)
    for case in range(60):
        n = rng.randrange(1, 300)
        ts = sorted(rng.randrange(0, 1000) for _ in range(n))
        if case % 3:  # out of order from some point on (or from the start)
            k = rng.randrange(n)
            ts[k:] = [t + rng.randrange(-50, 50) for t in ts[k:]]
        ts = [max(t, 0) for t in ts]
        window, max_held = rng.choice([0, 10, 100]), rng.choice([1, 5, 1000])
        msgs = [SimpleNamespace(log_time_ns=t) for t in ts]
        st, ref = FileStatus(tmp_path), FileStatus(tmp_path)
        got = [order for _, order, _ in _reorder(msgs, window, st, max_held)]  # type: ignore[arg-type]
        assert got == heap_only(ts, window, max_held, ref)
        assert (st.out_of_order, st.reorder_forced) == (ref.out_of_order, ref.reorder_forced)
