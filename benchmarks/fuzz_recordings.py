"""Structure-aware fuzz of the recording readers: mutated real MCAP files through ``gateway
inspect``, ``gateway replay --fast -o OUT`` and ``gateway.api.open_recording``.

Run: ``.venv/bin/python benchmarks/fuzz_recordings.py [--mutants 1000] [--seed 1] [--timeout 20]
[--out DIR] [--exec] [--json]``

The seeds are made at run time (never committed): ``gateway simulate --offline`` writes a short
recording of the demo scenario (raw topics, decoded topics, status, events, the stored config),
which is rewritten with small chunks (zstd, and a second copy uncompressed) so that a mutant has
a dozen chunks to break; a third seed holds the estimates (``/waves``, ``/nav``) that replay
derives from a few minutes of the scenario, a fourth NMEA 2000 frames of a real compass
(``gateway import`` of the shared corpus's ``canboat/scx20.raw``, read in place). A mutant is one
to three of:

- file level: truncation, bit flips, byte runs overwritten, a record's length set to an absurd
  value (0, huge, 2^63, 2^64-1), chunk header fields (uncompressed size, CRC, compression
  ``lz4``/``foo``/empty, compressed length), splices of two files, duplicated or dropped records;
- chunk contents, decompressed, mutated and re-compressed with a correct uncompressed size and
  CRC (so that they pass the framing checks): bit flips, truncation, duplicated inner records,
  chunks that decompress to 16-256 MiB (zeros after the records, or one huge message),
  message log/publish times near 2^63 and 2^64-1, unknown channel ids, hostile JSON in a message
  (deep nesting, 400-digit integers, lone surrogates, NaN, non-base64 ``data``, CAN ``id`` of
  ``"abc"``, ``[1]``, null, 1e400), channel metadata and topics, schema names and JSON mutated;
- the stored config (``gateway.config`` metadata) mutated as ``fuzz_config.py`` mutates configs;
  the other metadata values set to nonsense.

A fifth of the mutants are read together with a sound seed (several files are merged in time
order). Each target runs in a child process (see ``_fuzz.py``): exit status 0, 1 (a gateway
error) or 2 (bad usage/config) is fine; a traceback, a signal or the timeout is a failure.
Printed: mutants tried, crashes, hangs, peak RSS, per-target counts; exit status 1 when anything
failed.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # children are forked: no BLAS thread pool

import argparse
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import zstandard
from _fuzz import (
    GATEWAY,
    HOSTILE_JSON,
    ROOT,
    Outcome,
    Tally,
    common_args,
    flip_bits,
    gateway_main,
    mutate_toml,
    preload_gateway,
    run_exec,
    run_forked,
    write_findings,
)

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
ABSURD = (0, 1, 2**31, 2**32 - 1, 2**32, 2**62, 2**63 - 1, 2**63, 2**64 - 1)
TIMES_NS = (0, 1, 2**53, 2**62, 2**63 - 2, 2**63 - 1, 2**63, 2**64 - 2, 2**64 - 1)
#: Exit statuses that are fine (docs/interfaces.md): success, a gateway error, bad usage or config.
ALLOWED = frozenset({0, 1, 2})
# shared/corpus beside the checkout, as the tests find it (tests/corpus.py)
CORPUS = Path(os.environ.get("GATEWAY_CORPUS") or ROOT.parent / "shared" / "corpus")


# ---------------------------------------------------------------------------------------------
# MCAP records (the framing of the MCAP spec, enough to mutate a file field by field)
# ---------------------------------------------------------------------------------------------


@dataclass
class Rec:
    """One record: opcode and body (the 9-byte head is rebuilt from them)."""

    op: int
    body: bytes


def split_records(data: bytes, start: int = 0) -> list[Rec]:
    """The records of ``data`` from ``start`` (after the magic of a file), up to what fits."""
    out: list[Rec] = []
    pos = start
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        out.append(Rec(op, data[pos + 9 : pos + 9 + length]))
        pos += 9 + length
        if op == OP_FOOTER:
            break
    return out


def join_records(recs: list[Rec]) -> bytes:
    return b"".join(struct.pack("<BQ", r.op, len(r.body)) + r.body for r in recs)


def file_of(recs: list[Rec]) -> bytes:
    return MAGIC + join_records(recs) + MAGIC


@dataclass
class ChunkBody:
    """The fields of a Chunk record."""

    start_ns: int
    end_ns: int
    usize: int
    crc: int
    compression: bytes
    data: bytes

    @classmethod
    def parse(cls, body: bytes) -> ChunkBody:
        start, end, usize, crc, clen = struct.unpack_from("<QQQII", body, 0)
        off = 32 + clen
        compression = body[32:off]
        (dlen,) = struct.unpack_from("<Q", body, off)
        return cls(start, end, usize, crc, compression, body[off + 8 : off + 8 + dlen])

    def pack(self, dlen: int | None = None) -> bytes:
        return (struct.pack("<QQQII", self.start_ns, self.end_ns, self.usize, self.crc,
                            len(self.compression)) + self.compression
                + struct.pack("<Q", len(self.data) if dlen is None else dlen) + self.data)

    def inner(self) -> bytes:
        if self.compression == b"zstd":
            return zstandard.ZstdDecompressor().decompress(self.data, max_output_size=self.usize)
        return self.data

    @classmethod
    def of_inner(cls, start_ns: int, end_ns: int, inner: bytes, compression: bytes) -> ChunkBody:
        """A sound chunk of ``inner`` records: correct uncompressed size and CRC."""
        data = zstandard.ZstdCompressor().compress(inner) if compression == b"zstd" else inner
        return cls(start_ns, end_ns, len(inner), zlib.crc32(inner), compression, data)


def pack_str(s: bytes) -> bytes:
    return struct.pack("<I", len(s)) + s


def pack_map(m: dict[bytes, bytes]) -> bytes:
    body = b"".join(pack_str(k) + pack_str(v) for k, v in m.items())
    return struct.pack("<I", len(body)) + body


def read_str(b: bytes, off: int) -> tuple[bytes, int]:
    (n,) = struct.unpack_from("<I", b, off)
    return b[off + 4 : off + 4 + n], off + 4 + n


def read_map(b: bytes, off: int) -> tuple[dict[bytes, bytes], int]:
    (n,) = struct.unpack_from("<I", b, off)
    end = off + 4 + n
    off += 4
    m: dict[bytes, bytes] = {}
    while off < end:
        k, off = read_str(b, off)
        v, off = read_str(b, off)
        m[k] = v
    return m, end


# ---------------------------------------------------------------------------------------------
# Seeds
# ---------------------------------------------------------------------------------------------


CAN_CONFIG = """[vessel]
name = "fuzz"

[[sensors]]
name = "compass"
driver = "nmea2000"
interface = "socketcan"
channel = "can0"

[sync]
heading = "compass"
velocity = "compass"
motion = "compass"
"""


def _rechunk(src: Path, out: Path, chunk_size: int, zstd: bool,
             keep: Callable[[str], bool] | None = None, per_topic: int = 0) -> bytes:
    """``src`` rewritten with the mcap library's writer, in chunks of ``chunk_size``; only the
    topics ``keep`` says, at most ``per_topic`` messages of each (when given)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with src.open("rb") as f, out.open("wb") as o:
        reader = make_reader(f)
        w = Writer(o, chunk_size=chunk_size,
                   compression=CompressionType.ZSTD if zstd else CompressionType.NONE)
        w.start(library=reader.get_header().library)
        for md in reader.iter_metadata():
            w.add_metadata(md.name, md.metadata)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        counts: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if keep is not None and not keep(channel.topic):
                continue
            counts[channel.topic] = n = counts.get(channel.topic, 0) + 1
            if per_topic and n > per_topic:
                continue
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0),
                    dict(channel.metadata))
            w.add_message(channels[channel.id], message.log_time, message.data,
                          message.publish_time, message.sequence)
        w.finish()  # type: ignore[no-untyped-call]
    return out.read_bytes()


def _gateway(*argv: str) -> None:
    r = subprocess.run([*GATEWAY, *argv], cwd=ROOT, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise SystemExit(f"gateway {argv[0]} failed: {r.stderr.strip()}")


def make_seeds(work: Path, duration_s: float, chunk_size: int) -> list[bytes]:
    """Small real recordings: the demo scenario (serial sensors) with zstd chunks and with
    uncompressed chunks, the estimate topics replay derives from a longer one, and, when the
    shared corpus is there, NMEA 2000 frames of a real compass (``gateway import`` of the first
    600 lines of ``canboat/scx20.raw``)."""
    sim = work / "simulated.mcap"
    _gateway("simulate", "--offline", str(sim), "--duration", str(duration_s))
    seeds = [_rechunk(sim, work / "seed-zstd.mcap", chunk_size, True),
             _rechunk(sim, work / "seed-none.mcap", chunk_size, False)]
    # the estimates (/waves, /nav: spectra, components, delays) as replay writes them; the
    # motion-RAO estimator needs a few minutes of motion before its first estimate
    _gateway("simulate", "--offline", str(sim), "--duration", str(max(duration_s, 250.0)))
    derived = work / "derived.mcap"
    _gateway("replay", "--fast", "-o", str(derived), str(sim))
    seeds.append(_rechunk(derived, work / "seed-estimates.mcap", chunk_size, True,
                          lambda t: t.startswith(("/waves/", "/nav/", "/gateway/")), 200))
    for p in (sim, derived):
        p.unlink()
    log = CORPUS / "canboat" / "scx20.raw"
    if log.is_file():
        part = work / "scx20-part.raw"
        with log.open("rb") as f:
            part.write_bytes(b"".join(f.readline() for _ in range(600)))
        cfg = work / "can.toml"
        cfg.write_text(CAN_CONFIG, encoding="utf-8")
        imported = work / "imported.mcap"
        _gateway("import", f"compass={part}", "-o", str(imported), "-c", str(cfg))
        seeds.append(_rechunk(imported, work / "seed-can.mcap", chunk_size, True))
        for p in (part, imported):
            p.unlink()
    return seeds


# ---------------------------------------------------------------------------------------------
# Mutators
# ---------------------------------------------------------------------------------------------


def m_truncate(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    k = rng.choice([rng.randrange(len(data)), rng.randrange(0, 64),
                    len(data) - rng.randrange(1, 40)])
    return data[: max(k, 0)], f"truncated at {k}"


def m_flip(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    b = bytearray(data)
    n = rng.choice([1, 1, 2, 8, 64])
    flip_bits(rng, b, n)
    return bytes(b), f"{n} bit flips"


def m_overwrite(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    b = bytearray(data)
    i = rng.randrange(len(b))
    n = rng.choice([1, 4, 8, 9, 64, 4096])
    fill = rng.choice([b"\x00", b"\xff", None])
    run = rng.randbytes(n) if fill is None else fill * n
    b[i : i + n] = run
    return bytes(b), f"{n} bytes overwritten at {i} ({'random' if fill is None else fill!r})"


def m_length(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    recs = split_records(data, 8)
    i = rng.randrange(len(recs))
    length = rng.choice([*ABSURD, len(recs[i].body) + 1, max(len(recs[i].body) - 1, 0)])
    pos = 8 + sum(9 + len(r.body) for r in recs[:i])
    b = bytearray(data)
    struct.pack_into("<Q", b, pos + 1, length)
    return bytes(b), f"record {i} (op 0x{recs[i].op:02x}) length set to {length}"


def _chunks(recs: list[Rec]) -> list[int]:
    return [i for i, r in enumerate(recs) if r.op == OP_CHUNK]


def m_chunk_header(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    recs = split_records(data, 8)
    i = rng.choice(_chunks(recs))
    c = ChunkBody.parse(recs[i].body)
    what = rng.randrange(6)
    dlen: int | None = None
    if what == 0:
        c.usize = rng.choice([*ABSURD, c.usize - 1, c.usize + 1])
        how = f"uncompressed_size {c.usize}"
    elif what == 1:
        c.crc = rng.choice([0, 1, 2**32 - 1, c.crc ^ 1])
        how = f"crc {c.crc}"
    elif what == 2:
        c.compression = rng.choice([b"lz4", b"foo", b"", b"ZSTD", b"zstd\x00", b"\xff\xfe"])
        how = f"compression {c.compression!r}"
    elif what == 3:
        dlen = rng.choice([*ABSURD, len(c.data) + 1, len(c.data) - 1])
        how = f"records length {dlen}"
    elif what == 4:
        c.start_ns, c.end_ns = rng.choice(TIMES_NS), rng.choice(TIMES_NS)
        how = f"message times {c.start_ns}..{c.end_ns}"
    else:
        c.data = c.data[: rng.randrange(len(c.data))]
        dlen = len(c.data)
        how = "compressed data truncated (lengths consistent)"
    recs[i] = Rec(OP_CHUNK, c.pack(dlen))
    return file_of(recs), f"chunk {i}: {how}"


def m_splice(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    src = rng.choice([data, other])
    i, j = rng.randrange(len(data)), rng.randrange(len(src))
    return data[:i] + src[j:], f"splice: first {i} bytes + other[{j}:]"


def m_records(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    recs = split_records(data, 8)
    orecs = split_records(other, 8)
    what = rng.randrange(4)
    i = rng.randrange(1, len(recs))
    if what == 0:
        j = rng.randrange(1, len(recs))
        recs.insert(j, recs[i])
        how = f"record {i} (op 0x{recs[i].op:02x}) duplicated at {j}"
    elif what == 1:
        how = f"record {i} (op 0x{recs[i].op:02x}) dropped"
        del recs[i]
    elif what == 2:
        j = rng.randrange(1, len(recs))
        recs[i], recs[j] = recs[j], recs[i]
        how = f"records {i} and {j} swapped"
    else:
        r = rng.choice(orecs[1:])
        recs.insert(i, r)
        how = f"a record (op 0x{r.op:02x}) of the other seed inserted at {i}"
    return file_of(recs), how


def _inner_records(inner: bytes) -> list[Rec]:
    return split_records(inner, 0)


def _hostile_message(rng: random.Random, old: bytes) -> tuple[bytes, str]:
    """A message's JSON: a hostile value put in the real message, or hostile JSON outright."""
    h = rng.choice(HOSTILE_JSON)
    kind = rng.randrange(6)
    text = old.decode("utf-8", "replace")
    if kind == 0:
        return h.encode(), f"message JSON replaced by {h[:40]!r}"
    if kind == 1 and text.startswith("{") and '":' in text:
        # a value of a real key replaced, the rest of the message kept
        import json

        obj = json.loads(text)
        if isinstance(obj, dict) and obj:
            key = rng.choice(sorted(obj))
            obj[key] = "\x00HOSTILE\x00"
            out = json.dumps(obj).replace('"\\u0000HOSTILE\\u0000"', h)
            return out.encode(), f"message field {key!r} set to {h[:40]!r}"
    if kind == 2:
        data = rng.choice(['"!!!!"', '"AAA"', '"AA=A"', '"\\u00e9"', "5", "null", "[]",
                           '"' + "A" * 4_000_000 + '"'])
        return f'{{"data":{data}}}'.encode(), f"raw data {data[:20]!r}"
    if kind == 3:
        cid = rng.choice(['"abc"', "[1]", "null", "1e400", "-1", "18446744073709551616",
                          "536870912", "1.5", "true"])
        return f'{{"id":{cid},"data":"AAAA"}}'.encode(), f"CAN id {cid}"
    if kind == 4:
        sensors = rng.choice(['"x"', "[]", '{"gps": 5}', '{"gps": {"frames": "x"}}',
                              '{"gps": {"frames": 1e400, "connected": "yes"}}',
                              '{"gps": {"last_frame_age_s": NaN, "frames": -1}}',
                              '{"' + "g" * 10000 + '": {}}', '{"gps": {"frames": ' + h + "}}"])
        return f'{{"sensors":{sensors}}}'.encode(), f"status sensors {sensors[:40]!r}"
    kind_v = rng.choice(['"connected"', "5", "null", '"\\ud800"', "[]", h])
    return f'{{"kind":{kind_v},"sensor":{h}}}'.encode(), f"event kind {kind_v[:20]!r}"


def _mutate_inner(rng: random.Random, recs: list[Rec]) -> str:
    msgs = [i for i, r in enumerate(recs) if r.op == OP_MESSAGE]
    chans = [i for i, r in enumerate(recs) if r.op == OP_CHANNEL]
    schemas = [i for i, r in enumerate(recs) if r.op == OP_SCHEMA]
    what = rng.randrange(9)
    if (what in (6, 7) and not chans) or (what == 8 and not schemas):
        what = 0
    if what == 8:  # a schema's name, encoding or JSON
        i = rng.choice(schemas)
        sb = recs[i].body
        (sid,) = struct.unpack_from("<H", sb, 0)
        name, off = read_str(sb, 2)
        enc, off = read_str(sb, off)
        k = rng.randrange(3)
        sdata = sb[off + 4 :]
        if k == 0:
            sdata = rng.choice(HOSTILE_JSON).encode()
        elif k == 1:
            name = rng.choice([b"", b"gateway.Raw", b"gateway.RawCan", b"\xff", b"x" * 70000])
        else:
            enc = rng.choice([b"", b"protobuf", b"jsonschema\x00"])
        recs[i] = Rec(OP_SCHEMA, struct.pack("<H", sid) + pack_str(name) + pack_str(enc)
                      + struct.pack("<I", len(sdata)) + sdata)
        return f"schema {sid}: name {name[:20]!r}, encoding {enc!r}, data {sdata[:20]!r}"
    if what <= 1 and msgs:  # hostile JSON, in up to a few messages
        hows = []
        for i in rng.sample(msgs, min(len(msgs), rng.choice([1, 1, 3]))):
            body = recs[i].body
            data, how = _hostile_message(rng, body[22:])
            recs[i] = Rec(OP_MESSAGE, body[:22] + data)
            hows.append(how)
        return "; ".join(hows)
    if what == 2 and msgs:  # absurd times
        i = rng.choice(msgs)
        b = bytearray(recs[i].body)
        lt, pt = rng.choice(TIMES_NS), rng.choice(TIMES_NS)
        struct.pack_into("<QQ", b, 6, lt, pt)
        recs[i] = Rec(OP_MESSAGE, bytes(b))
        return f"message log_time {lt}, publish_time {pt}"
    if what == 3 and msgs:  # unknown channel, odd sequence
        i = rng.choice(msgs)
        b = bytearray(recs[i].body)
        struct.pack_into("<HI", b, 0, rng.choice([0, 999, 65535]), rng.choice([0, 2**32 - 1]))
        recs[i] = Rec(OP_MESSAGE, bytes(b))
        return "message channel id / sequence changed"
    if what == 4:  # duplicated inner records
        i = rng.randrange(len(recs))
        for _ in range(rng.choice([1, 2, 100])):
            recs.insert(i, recs[i])
        return f"inner record {i} duplicated"
    if what == 5:  # an inner record's length absurd (the chunk's CRC stays correct)
        i = rng.randrange(len(recs))
        recs[i] = Rec(recs[i].op, recs[i].body[: rng.randrange(len(recs[i].body) + 1)])
        return f"inner record {i} (op 0x{recs[i].op:02x}) cut short"
    i = rng.choice(chans)
    cb = recs[i].body
    cid, sid = struct.unpack_from("<HH", cb, 0)
    topic, off = read_str(cb, 4)
    enc, off = read_str(cb, off)
    meta, _ = read_map(cb, off)
    if what == 6:
        topic = rng.choice([b"", b"/raw/", b"/raw/" + b"x" * 5000, b"/raw/gps/../x", b"\xff\xfe",
                            b"/raw/\xc3", b"/gyro/heading", b"/raw/nosuch", b"/raw/g\x00ps"])
        enc = rng.choice([enc, enc, b"protobuf", b""])
        how = f"channel {cid} topic {topic[:30]!r} encoding {enc!r}"
    else:
        key = rng.choice([*sorted(meta), b"driver", b"config"])
        meta[key] = rng.choice([b"", b"nosuch", b"{", b"[]", b"null", b"\xff",
                                rng.choice(HOSTILE_JSON).encode()[:100_000]])
        how = f"channel {cid} metadata {key!r} set to {meta[key][:30]!r}"
    recs[i] = Rec(OP_CHANNEL, struct.pack("<HH", cid, sid) + pack_str(topic) + pack_str(enc)
                  + pack_map(meta))
    return how


def m_inner(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    """Mutate a chunk's decompressed records and re-compress them soundly."""
    recs = split_records(data, 8)
    i = rng.choice(_chunks(recs))
    c = ChunkBody.parse(recs[i].body)
    inner_b = c.inner()
    if rng.random() < 0.25:  # raw bytes of the inner records
        b = bytearray(inner_b)
        if rng.random() < 0.5:
            flip_bits(rng, b, rng.choice([1, 4, 32]))
            how = "bit flips"
        else:
            del b[rng.randrange(len(b)) :]
            how = "truncated"
        new_inner = bytes(b)
    else:
        inner = _inner_records(inner_b)
        how = _mutate_inner(rng, inner)
        new_inner = join_records(inner)
    recs[i] = Rec(OP_CHUNK, ChunkBody.of_inner(c.start_ns, c.end_ns, new_inner,
                                               c.compression).pack())
    return file_of(recs), f"chunk {i} contents ({c.compression.decode()}, re-compressed): {how}"


def m_config(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    """Mutate the stored config (``gateway.config`` metadata), which replay parses."""
    recs = split_records(data, 8)
    for i, r in enumerate(recs):
        if r.op != OP_METADATA:
            continue
        name, off = read_str(r.body, 0)
        meta, _ = read_map(r.body, off)
        if name != b"gateway.config":
            if rng.random() < 0.3:  # another metadata record: a value set to nonsense
                key = rng.choice(sorted(meta) or [b"x"])
                meta[key] = rng.choice([b"", b"abc", b"-1", b"1" + b"0" * 400, b"\xff",
                                        b"9223372036854775808", b"nan", b"x" * 100_000])
                recs[i] = Rec(OP_METADATA, pack_str(name) + pack_map(meta))
                return file_of(recs), f"metadata {name!r} {key!r} set to {meta[key][:20]!r}"
            continue
        if rng.random() < 0.2:
            key = rng.choice([b"toml", b"path"])
            meta[key] = rng.choice([b"", b"\xff\xfe", b"[", b"/nonexistent/x.toml", b"\x00"])
            how = f"stored config {key!r} set to {meta[key]!r}"
        else:
            text, how = mutate_toml(rng, meta[b"toml"].decode("utf-8"))
            meta[b"toml"] = text.encode("utf-8", "surrogateescape")
            how = f"stored config: {how}"
        recs[i] = Rec(OP_METADATA, pack_str(name) + pack_map(meta))
        return file_of(recs), how
    return data, "no stored config"


def m_bomb(rng: random.Random, data: bytes, other: bytes) -> tuple[bytes, str]:
    """A sound chunk (correct size and CRC) that decompresses to far more than the recorder's
    1 MiB: zero bytes after the records, or one huge message."""
    recs = split_records(data, 8)
    i = rng.choice(_chunks(recs))
    c = ChunkBody.parse(recs[i].body)
    if c.compression != b"zstd":
        return m_inner(rng, data, other)  # a bomb needs compression
    inner = c.inner()
    n = rng.choice([16, 60, 64, 256]) * 1024 * 1024  # the reader refuses more than 64 MiB
    zeros = bytes(1024 * 1024)
    if rng.random() < 0.5:
        head = inner
        how = f"{n >> 20} MiB of zeros after the records"
    else:
        cid = next((struct.unpack_from("<H", r.body, 0)[0] for r in _inner_records(inner)
                    if r.op == OP_MESSAGE), 1)
        head = inner + struct.pack("<BQHIQQ", OP_MESSAGE, 22 + n, cid, 0, 1, 1)
        how = f"a message of {n >> 20} MiB of zeros"
    # compressed and checked piecewise: the fuzzer itself stays small
    crc = zlib.crc32(head)
    comp = zstandard.ZstdCompressor().compressobj()
    parts = [comp.compress(head)]
    for _ in range(n // len(zeros)):
        crc = zlib.crc32(zeros, crc)
        parts.append(comp.compress(zeros))
    parts.append(comp.flush())
    data_c = b"".join(parts)
    recs[i] = Rec(OP_CHUNK, ChunkBody(c.start_ns, c.end_ns, len(head) + n, crc, b"zstd",
                                      data_c).pack())
    return file_of(recs), f"chunk {i}: {how}"


MUTATORS: list[tuple[Callable[[random.Random, bytes, bytes], tuple[bytes, str]], int]] = [
    (m_truncate, 2), (m_flip, 2), (m_overwrite, 1), (m_length, 2), (m_chunk_header, 3),
    (m_splice, 1), (m_records, 2), (m_inner, 8), (m_config, 2), (m_bomb, 1),
]


def mutant(rng: random.Random, seeds: list[bytes]) -> tuple[bytes, str]:
    """One to three mutations of a seed."""
    si = rng.randrange(len(seeds))
    data, other = seeds[si], seeds[rng.randrange(len(seeds))]
    funcs = [f for f, _ in MUTATORS]
    weights = [w for _, w in MUTATORS]
    hows = [f"seed {si}"]
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        f = rng.choices(funcs, weights)[0]
        try:
            data, how = f(rng, data, other)
        except (struct.error, ValueError, IndexError, KeyError, zstandard.ZstdError) as e:
            # an earlier mutation broke the structure this one needs: a plain bit flip instead
            data, how = m_flip(rng, data, other)
            how += f" (after {f.__name__}: {type(e).__name__})"
        hows.append(f"{f.__name__}: {how}")
        if not data:
            break
    return data, "; ".join(hows)


# ---------------------------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------------------------


def api_body(paths: list[Path]) -> Callable[[], int]:
    """Every public reading call of :mod:`gateway.api`; only GatewayError may come out."""

    def body() -> int:
        from gateway.api import open_recording
        from gateway.errors import GatewayError

        try:
            rec = open_recording(*paths)
            topics = rec.topics()
            sum(1 for _ in rec.messages())
            for t in sorted(topics):
                rec.arrays(t)
            # a decoded topic that is not in the file: decoded from the raw topics on the fly
            rec.arrays("/gyro/motion")
            rec.arrays("/mru/motion", fields=["heave_m", "nosuch"])
        except GatewayError as e:
            print(f"gateway error: {e}", file=sys.stderr)
            return 1
        return 0

    return body


def run_targets(paths: list[Path], work: Path, a: argparse.Namespace) -> dict[str, Outcome]:
    out = work / "replayed.mcap"
    files = [str(p) for p in paths]
    argvs = {"inspect": ["inspect", *files], "replay": ["replay", "--fast", "-o", str(out), *files]}
    got: dict[str, Outcome] = {}
    for name, argv in argvs.items():
        if a.exec:
            got[name] = run_exec(argv, a.timeout)
        else:
            got[name] = run_forked(gateway_main(argv), a.timeout, a.mem_limit_mib)
        out.unlink(missing_ok=True)
    got["api"] = run_forked(api_body(paths), a.timeout, a.mem_limit_mib)
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    common_args(ap, mutants=200)
    ap.add_argument("--seed-duration", type=float, default=20.0,
                    help="seconds of the simulated seed recording")
    ap.add_argument("--chunk-size", type=int, default=16 * 1024,
                    help="chunk size of the seeds, bytes")
    a = ap.parse_args(argv)
    preload_gateway()
    t0 = time.monotonic()
    tally = Tally(a.out)
    with tempfile.TemporaryDirectory(prefix="fuzz-rec-") as tmp:
        work = Path(tmp)
        seeds = make_seeds(work, a.seed_duration, a.chunk_size)
        n_chunks = [len(_chunks(split_records(s, 8))) for s in seeds]
        sizes = ", ".join(f"{len(s):,} bytes/{n} chunks"
                          for s, n in zip(seeds, n_chunks, strict=True))
        print(f"fuzz_recordings: {a.mutants} mutants, seed {a.seed}, seeds of {sizes}"
              f", {'fresh processes' if a.exec else 'forked children'}, timeout {a.timeout:g} s")
        # the stored config names the RAO file relative to the recording when its own path
        # is gone: give the mutants the repository's
        shutil.copytree(ROOT / "config" / "rao", work / "rao")
        rng = random.Random(a.seed)
        for k in range(a.mutants):
            data, how = mutant(rng, seeds)
            path = work / f"m{k:05d}.mcap"
            path.write_bytes(data)
            tally.mutants += 1
            paths = [path]
            if rng.random() < 0.2:  # read with a sound file of the same run: the merge
                paths.append(work / "seed-zstd.mcap")
                how += "; read together with the zstd seed"
            for target, o in run_targets(paths, work, a).items():
                if tally.add(target, o, ALLOWED, data, f"{a.seed}-{k:05d}", how, ".mcap"):
                    last = o.stderr.strip().splitlines()[-1:] or ["(no stderr)"]
                    kind = "HANG" if o.hang else "CRASH"
                    print(f"  {kind} {target} mutant {k}: {how}\n    {last[0]}", flush=True)
            path.unlink()
            if (k + 1) % 100 == 0:
                print(f"  {k + 1} mutants, crashes {tally.crashes}, hangs {tally.hangs}, "
                      f"{time.monotonic() - t0:.0f} s", flush=True)
    tally.print_summary(a.json, time.monotonic() - t0)
    if a.findings is not None:
        write_findings(tally.findings, a.findings, "fuzz_recordings")
    return 1 if tally.crashes or tally.hangs else 0


if __name__ == "__main__":
    raise SystemExit(main())
