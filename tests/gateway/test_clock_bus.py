"""The clock's UTC conversion and step detection; the bus's bounded fan-out."""

from __future__ import annotations

import asyncio

from gateway.bus import AsyncQueue, Bus
from gateway.clock import Clock, iso_utc


class FakeClocks:
    def __init__(self) -> None:
        self.mono = 1_000_000_000
        self.wall_offset = 1_700_000_000_000_000_000

    def m(self) -> int:
        self.mono += 10  # every read advances a little, as a real clock does
        return self.mono

    def w(self) -> int:
        return self.mono + self.wall_offset


def test_utc_conversion_and_latency() -> None:
    f = FakeClocks()
    c = Clock(wall=f.w, mono=f.m)
    assert abs(c.offset_ns - f.wall_offset) <= 10
    t = 5_000_000_000
    assert c.utc_ns(t) == t + c.offset_ns
    assert c.valid_ns(t, 0.25) == c.utc_ns(t) - 250_000_000


def test_clock_step_detected_and_adopted() -> None:
    f = FakeClocks()
    c = Clock(wall=f.w, mono=f.m)
    assert c.refresh() is None  # no change
    f.wall_offset += 1_000_000  # 1 ms: NTP slew, adopted silently
    assert c.refresh() is None
    f.wall_offset -= 3_600_000_000_000  # an hour back
    step = c.refresh()
    assert step is not None and abs(step.delta_ns + 3_600_000_000_000) < 100
    assert c.steps == 1
    assert abs(c.offset_ns - f.wall_offset) <= 10


def test_iso_utc() -> None:
    assert iso_utc(1_700_000_000_123_456_789) == "2023-11-14T22:13:20.123Z"


def test_bus_fans_out_and_counts_drops() -> None:
    async def main() -> None:
        bus: Bus[int] = Bus()
        q_small: AsyncQueue[int] = AsyncQueue(5)
        q_big: AsyncQueue[int] = AsyncQueue(100)
        bus.subscribe("small", q_small.offer)
        bus.subscribe("big", q_big.offer)
        for i in range(4):
            bus.publish([i * 2, i * 2 + 1])
        st = bus.stats()
        assert st["big"] == {"delivered": 8, "dropped": 0}
        # 2 + 2 fit, the third batch would make 6 > 5: dropped whole, counted in items
        assert st["small"] == {"delivered": 4, "dropped": 4}
        assert q_small.take_all() == [0, 1, 2, 3]
        assert q_big.take_all() == list(range(8))
        assert len(q_big) == 0

    asyncio.run(main())
