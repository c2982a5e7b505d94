"""Reading recordings: decoded messages of one or more MCAP files, salvaging damaged ones.

Shared by ``gateway inspect``, ``gateway replay``, ``gateway report`` and :mod:`gateway.api`.
Everything here streams: a file is read record by record (one chunk, about 1 MiB, in memory at a
time) and several files are merged lazily, so memory stays bounded whatever the length of the
recording.

A recorder that was SIGKILLed or lost power leaves a file without summary, possibly ending in a
partial chunk; bit rot or a bad copy leaves corrupt chunks anywhere in it. A file is read front
to back and what is inside it never raises: a chunk that does not decode (CRC, decompression,
unknown compression, a size past :data:`MAX_CHUNK_BYTES`) is skipped and reading goes on at the
next record; where the record framing itself is broken, reading resynchronises at the next
plausible record (:mod:`gateway.recording._framing`; one file's messages are
:mod:`gateway.recording._filereader`'s); a message that does not decode (not JSON,
nested deeper than :data:`MAX_JSON_DEPTH`, an integer past the float range, a time past int64)
is counted and left out. :class:`~gateway.recording.status.FileStatus` says what was skipped,
how far the file went and why it stopped. Only a path that is not a regular file or not MCAP at
all raises :class:`~gateway.errors.RecordingError`. mcap's record classes still parse schemas,
channels, headers and metadata.
"""

from __future__ import annotations

import heapq
import os
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator
from functools import partial
from pathlib import Path
from typing import Final

from mcap.opcode import Opcode
from mcap.records import Metadata

from gateway.recording._filereader import ChannelInfo, DecodedMessage, _FileReader
from gateway.recording._framing import (
    _CORRUPT,
    _U64,
    MAX_CHUNK_BYTES,
    MAX_RECORD_BYTES,
    _Framer,
    _open_checked,
    _stream,
)
from gateway.recording.encoding import MAX_JSON_DEPTH
from gateway.recording.status import FileStatus

__all__ = [
    "MAX_CHUNK_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_RECORD_BYTES",
    "REORDER_MAX_MESSAGES",
    "ChannelInfo",
    "DecodedMessage",
    "MessageStream",
    "PathLike",
    "iter_messages",
    "read_file_metadata",
]

#: Messages a file's reorder heap holds at most, whatever the reorder window.
REORDER_MAX_MESSAGES: Final = 100_000

PathLike = str | os.PathLike[str]


def _reorder(
    messages: Iterable[DecodedMessage], window_ns: int, status: FileStatus,
    max_held: int = REORDER_MAX_MESSAGES,
) -> Generator[tuple[int, int, DecodedMessage], None, None]:
    """Put a file's messages in log-time order, holding back at most ``window_ns`` of them and
    never more than ``max_held``.

    Messages are written in submission order, which differs from log-time order by at most the
    submitters' latency: a heap of the last ``window_ns`` of messages sorts that out in bounded
    memory. A message later than the window is yielded late rather than lost; past ``max_held``
    (a burst at one time stamp, a hostile file) the oldest is let out early. Both are counted in
    ``status`` (``out_of_order``, ``reorder_forced``).
    """
    # While the messages come in time order (the common case) the held ones are in (time,
    # order) order as they came: a deque gives them out as the heap would, for less than
    # a heap's push and pop. The first message earlier than one held turns it into the heap
    # (a sorted list is one), which it stays.
    held: deque[tuple[int, int, DecodedMessage]] | list[tuple[int, int, DecodedMessage]]
    fifo: deque[tuple[int, int, DecodedMessage]] = deque()
    held = fifo
    heap: list[tuple[int, int, DecodedMessage]] | None = None
    newest: int | None = None
    last_out = -1
    pop = fifo.popleft
    push = fifo.append

    # The release (the held messages up to a limit, then the oldest while more than
    # ``max_held``) is written out in the loop and again for what is left at the end, not as a
    # generator of its own: one generator per message was a tenth of a replay's reading.
    for order, m in enumerate(messages):
        t = m.log_time_ns
        if heap is None and fifo and t < fifo[-1][0]:
            held = heap = list(fifo)
            fifo.clear()
            pop = partial(heapq.heappop, heap)
            push = partial(heapq.heappush, heap)
        push((t, order, m))
        if newest is None or t > newest:
            newest = t
        limit = newest - window_ns
        while held and (held[0][0] <= limit or len(held) > max_held):
            if held[0][0] > limit:
                status.reorder_forced += 1
            item = pop()
            if item[0] < last_out:
                status.out_of_order += 1
            else:
                last_out = item[0]
            yield item
    while held:  # all that is left (a limit past every u64 time)
        item = pop()
        if item[0] < last_out:
            status.out_of_order += 1
        else:
            last_out = item[0]
        yield item


def _first_time(path: Path) -> int | None:
    """The log time the file's data starts at: its first chunk's start, or its first message's.

    Only record heads are read, so probing many files is cheap. RecordingError if not MCAP.
    """
    f, size = _open_checked(path)
    status = FileStatus(path)
    try:
        skip = frozenset(range(0x100)) - {Opcode.MESSAGE}
        for rec in _Framer(f, size, status, skip).records():
            if rec.opcode == Opcode.DATA_END:
                return None
            if rec.chunk is not None:
                return rec.chunk.start_ns
            if rec.opcode == Opcode.MESSAGE and rec.body is not None and len(rec.body) >= 22:
                return int(_U64.unpack_from(rec.body, 6)[0])
        return None
    finally:
        f.close()


class MessageStream(Iterator[DecodedMessage]):
    """The iterator :func:`iter_messages` returns; :attr:`files` reports on each file.

    Attributes
    ----------
    files : list of FileStatus
        One per path, in the order given; final once ``done`` (all are, when iteration ends).
    """

    def __init__(
        self,
        paths: list[Path],
        topics: Callable[[str], bool] | None,
        reorder_window_ns: int,
        on_truncated: Callable[[FileStatus], None] | None = None,
        reorder_max_messages: int = REORDER_MAX_MESSAGES,
    ) -> None:
        self.files = [FileStatus(p) for p in paths]
        self._topics = topics
        self._on_truncated = on_truncated
        self._window = reorder_window_ns
        self._max_held = reorder_max_messages
        # Probe all files now: a file that is not MCAP fails the call, not the middle of a replay.
        self._starts = [_first_time(p) for p in paths]
        self._gen = self._merge()

    def _file(self, i: int) -> Generator[tuple[int, int, DecodedMessage], None, None]:
        st = self.files[i]
        return _reorder(_FileReader(st, self._topics, self._on_truncated), self._window, st,
                        self._max_held)

    def _merge(self) -> Generator[DecodedMessage, None, None]:
        # One heap holds files not opened yet (keyed by their start time, order -1) and the next
        # message of each open file. A file is opened only when the merge reaches its start time,
        # so a long run of rotated files keeps one or two open at a time.
        heap: list[tuple[int, int, int, DecodedMessage | None]] = []
        its: dict[int, Generator[tuple[int, int, DecodedMessage], None, None]] = {}
        for i, start in enumerate(self._starts):
            if start is None:
                # Nothing to merge, but read it through for its status (truncated? how far?).
                for _ in _FileReader(self.files[i], self._topics, self._on_truncated):
                    pass
                continue
            heap.append((start, i, -1, None))
        heapq.heapify(heap)
        try:
            if len(heap) == 1:
                # One file with data: its reordered messages are the merge (no heap needed).
                i = heap.pop()[1]
                it = its[i] = self._file(i)
                for _t, _order, m1 in it:
                    yield m1
                its.pop(i, None)
            while heap:
                _t, i, _order, m = heapq.heappop(heap)
                if m is None:
                    it = its[i] = self._file(i)
                else:
                    yield m
                    it = its[i]
                nxt = next(it, None)
                if nxt is None:
                    its.pop(i, None)
                else:
                    heapq.heappush(heap, (nxt[0], i, nxt[1], nxt[2]))
        finally:
            # Closing early (or an error): close the files still open.
            for it in its.values():
                it.close()

    def __next__(self) -> DecodedMessage:
        return next(self._gen)

    def __iter__(self) -> MessageStream:
        return self

    def close(self) -> None:
        """Stop early and close the open files."""
        self._gen.close()

    def __enter__(self) -> MessageStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def truncated(self) -> bool:
        """True when any file read so far was salvaged rather than complete."""
        return any(s.done and s.truncated for s in self.files)

    @property
    def damaged(self) -> bool:
        """True when anything was lost in a file read so far (see :attr:`FileStatus.damaged`)."""
        return any(s.done and s.damaged for s in self.files)


def _paths(paths: PathLike | Iterable[PathLike]) -> list[Path]:
    if isinstance(paths, str | os.PathLike):
        return [Path(paths)]
    return [Path(p) for p in paths]


def iter_messages(
    paths: PathLike | Iterable[PathLike],
    topics: Iterable[str] | Callable[[str], bool] | None = None,
    *,
    reorder_window_s: float = 10.0,
    reorder_max_messages: int = REORDER_MAX_MESSAGES,
    on_truncated: Callable[[FileStatus], None] | None = None,
) -> MessageStream:
    """Decoded messages of one or more MCAP files, merged in log-time order, streaming.

    Parameters
    ----------
    paths : path or iterable of paths
        The files (e.g. the rotated files of one run, in any order).
    topics : iterable of str, or callable, optional
        Only these topics (all by default); or a predicate of the topic, asked once per channel
        (replay copies topics it cannot list before reading).
    reorder_window_s : float
        How far back a file's messages may be out of log-time order and still be sorted (the
        recorder writes in submission order). Memory grows with this window times the message
        rate, up to ``reorder_max_messages``.
    reorder_max_messages : int
        The most messages of one file held back for sorting; past it the oldest goes out early
        (counted in :attr:`FileStatus.reorder_forced`).
    on_truncated : callable, optional
        Called with the :class:`FileStatus` of each damaged file (truncated, a part skipped or a
        message undecodable: :attr:`FileStatus.damaged`), once that file has been read as far
        as it goes; :meth:`FileStatus.summary` says what happened in one line.

    Returns
    -------
    MessageStream
        An iterator of :class:`DecodedMessage`; its ``files`` say, per file, whether it was
        truncated, what was skipped and how far it was read. Ties in log time keep file order,
        then write order.

    Raises
    ------
    RecordingError
        At once, when a path is not a regular file, cannot be opened or is not MCAP at all. A
        truncated or partly corrupt file never raises: it is read as far as it goes.
    """
    wanted: Callable[[str], bool] | None
    if topics is None or callable(topics):
        wanted = topics
    else:
        wanted = frozenset([topics] if isinstance(topics, str) else topics).__contains__
    return MessageStream(_paths(paths), wanted, int(reorder_window_s * 1e9), on_truncated,
                         max(1, int(reorder_max_messages)))


def read_file_metadata(path: PathLike) -> dict[str, dict[str, str]]:
    """The file's Metadata records by name (the first of each name); works on damaged files.

    Parameters
    ----------
    path : path
        An MCAP file, complete or not.

    Returns
    -------
    dict
        e.g. ``{"gateway.config": {"toml": ..., "path": ..., "version": ...}, ...}``; a corrupt
        record is left out.

    Raises
    ------
    RecordingError
        When the path is not a regular file or not MCAP at all.
    """
    p = Path(path)
    f, size = _open_checked(p)
    status = FileStatus(p)
    out: dict[str, dict[str, str]] = {}
    try:
        skip = frozenset(range(0x100)) - {Opcode.METADATA, Opcode.DATA_END}
        for rec in _Framer(f, size, status, skip).records():
            if rec.opcode == Opcode.DATA_END:
                break  # the summary holds only an index of the same records
            if rec.body is None:
                continue
            try:
                md = Metadata.read(_stream(rec.body))
            except _CORRUPT:
                continue
            out.setdefault(md.name, dict(md.metadata))
    finally:
        f.close()
    return out

