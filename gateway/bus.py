"""Fan-out of batches to bounded per-subscriber queues; every drop is counted.

The bus never blocks the publisher (the event loop that stamps frames): a subscriber whose queue is
full loses the new batch, and its ``dropped`` counter (in items, not batches) reaches
``/gateway/status``. Subscribers are either a plain callable that takes a batch and returns whether
it kept it (the recorder's own bounded queue) or an :class:`AsyncQueue` that a coroutine of the
event loop empties now and then (:meth:`AsyncQueue.take_all`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(slots=True)
class SubscriberStats:
    delivered: int = 0
    dropped: int = 0


class AsyncQueue(Generic[T]):
    """A bounded FIFO of items for one consumer on the event loop (publisher and consumer share
    the loop's thread: no locking); ``offer`` drops (and counts) when full."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self._items: deque[T] = deque()
        self.dropped = 0

    def offer(self, batch: Sequence[T]) -> bool:
        if len(self._items) + len(batch) > self.maxsize:
            self.dropped += len(batch)
            return False
        self._items.extend(batch)
        return True

    def take_all(self) -> list[T]:
        """Everything queued now (possibly nothing), without waiting."""
        out = list(self._items)
        self._items.clear()
        return out

    def __len__(self) -> int:
        return len(self._items)


class Bus(Generic[T]):
    """Publish batches of ``T`` to every subscriber."""

    def __init__(self) -> None:
        self._subs: list[tuple[str, Callable[[Sequence[T]], bool], SubscriberStats]] = []

    def subscribe(self, name: str, offer: Callable[[Sequence[T]], bool]) -> SubscriberStats:
        stats = SubscriberStats()
        self._subs.append((name, offer, stats))
        return stats

    def publish(self, batch: Sequence[T]) -> None:
        if not batch:
            return
        n = len(batch)
        for _name, offer, stats in self._subs:
            if offer(batch):
                stats.delivered += n
            else:
                stats.dropped += n

    def stats(self) -> dict[str, dict[str, int]]:
        return {name: {"delivered": s.delivered, "dropped": s.dropped}
                for name, _o, s in self._subs}
