"""The floor under the gateway's CPU at low rates: what one event-loop wake-up costs here.

Run: ``.venv/bin/python benchmarks/bench_wake_floor.py [--rates 50,160,320] [--seconds 10]``

A bare asyncio loop that does nothing but ``os.read`` a pty when it is readable, the pty fed by a
thread in two writes per sentence (as the simulator's byte pacing delivers a line); the main
thread's CPU (``time.thread_time``) per second and per read. At the demo's load the gateway is
woken 150-200 times a second (3.6 reads per frame on byte-paced ptys): this floor, not the
framing, decoding or recording (17 us per sentence, ``bench_spine.py``), is most of its CPU.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import pty
import statistics
import threading
import time
import tty

MSG = b"$HEHDT,123.4,T*00\r\n"


def measure(reads_per_s: float, seconds: float) -> tuple[float, float]:
    m, s = pty.openpty()
    tty.setraw(s)
    stop = threading.Event()
    half = 1.0 / reads_per_s

    def writer() -> None:
        nxt = time.monotonic()
        k = 0
        while not stop.is_set():
            os.write(m, MSG[:7] if k % 2 == 0 else MSG[7:])
            k += 1
            nxt += half
            time.sleep(max(0.0, nxt - time.monotonic()))

    threading.Thread(target=writer, daemon=True).start()
    n = 0

    async def main() -> tuple[float, float]:
        nonlocal n
        loop = asyncio.get_running_loop()
        os.set_blocking(s, False)

        def readable() -> None:
            nonlocal n
            os.read(s, 65536)
            n += 1

        loop.add_reader(s, readable)
        await asyncio.sleep(1.0)
        th0, n0 = time.thread_time(), n
        await asyncio.sleep(seconds)
        cpu, reads = time.thread_time() - th0, n - n0
        loop.remove_reader(s)
        return 100.0 * cpu / seconds, 1e6 * cpu / max(reads, 1)

    try:
        return asyncio.run(main())
    finally:
        stop.set()
        time.sleep(0.05)
        os.close(m)
        os.close(s)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="50,160,320", help="reads per second")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    for r in (float(x) for x in args.rates.split(",")):
        runs = [measure(r, args.seconds) for _ in range(args.repeats)]
        pct = statistics.median(a for a, _ in runs)
        us = statistics.median(b for _, b in runs)
        print(f"{r:6.0f} reads/s: main thread {pct:.2f} % of one core, {us:.0f} us per wake-up "
              f"(median of {len(runs)})")


if __name__ == "__main__":
    main()
