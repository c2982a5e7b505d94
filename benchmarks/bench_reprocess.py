"""Benchmark of ``gateway reprocess``: a synthetic fleet on a local Ray instance, 1 and 2 workers.

Run: ``.venv/bin/python benchmarks/bench_reprocess.py [--ships 4] [--files 2] [--file-s 900]
[--dir DIR] [--split HOURS --warmup S]`` (about 2 minutes with the defaults on this 2-core
machine; ``--dir`` keeps the simulated fleet for the next run). With ``--split`` each ship's span
is cut into pieces (``gateway reprocess --split``): one ship on many workers; the rate then
counts the recording kept, the warm-up being the cost of the cut.

The fleet: ``--ships`` vessels, each ``--files`` consecutive recordings of ``--file-s`` seconds
from the offline simulator (:func:`gateway.sim.offline.write_recording`, the demo scenario, a
seed and a ``vessel.name`` per ship): one continuous span, one task, per ship. Each run plans it
(:mod:`gateway.fleet.plan`) and reprocesses it into a fresh directory
(:func:`gateway.fleet.tasks.reprocess`) on a Ray instance started beforehand with that many CPUs
(its start timed apart). Printed per run: the wall time, recording hours per wall hour, frames
per second, the sum of the tasks' own replay time, the overhead per task (``(wall * workers -
sum of task time) / tasks``: scheduling, a worker's first imports, results, manifest), each
worker's peak RSS; then the scaling ratio and the projected CPU hours of a fleet-year (20 ships
x 8,760 h) at the 1-worker rate.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gateway.fleet.plan import (  # noqa: E402
    find_recordings,
    plan_spans,
    probe_file,
    split_spans,
    vessel_gaps_s,
)
from gateway.fleet.tasks import reprocess  # noqa: E402
from gateway.sim.config_text import gateway_config_text  # noqa: E402
from gateway.sim.offline import DEFAULT_START_UTC_NS, write_recording  # noqa: E402
from gateway.sim.scenario import (  # noqa: E402
    DEFAULT_RUN_DIR,
    DEMO_SCENARIO,
    DEMO_SCENARIO_PATH,
    parse_scenario,
)


def make_fleet(root: Path, ships: int, files: int, file_s: float) -> list[Path]:
    """The synthetic fleet under ``root`` (files already there are kept)."""
    out: list[Path] = []
    for k in range(ships):
        vessel = f"Ship {k + 1}"
        for j in range(files):
            p = root / f"ship{k + 1}" / f"part{j + 1}_{int(file_s)}s.mcap"
            out.append(p)
            if p.is_file():
                continue
            p.parent.mkdir(parents=True, exist_ok=True)
            sc = parse_scenario(DEMO_SCENARIO.replace("seed = 20260101",
                                                      f"seed = {1000 + 10 * k + j}"),
                                "<demo scenario>", base=DEMO_SCENARIO_PATH.parent)
            text = gateway_config_text(sc, DEFAULT_RUN_DIR).replace(
                f'name = "{sc.vessel.name}"', f'name = "{vessel}"', 1)
            write_recording(sc, text, p, file_s, run_dir=DEFAULT_RUN_DIR,
                            start_utc_ns=DEFAULT_START_UTC_NS + int(j * file_s * 1e9))
    return out


def run(workers: int, root: Path, scratch: Path, split_h: float | None = None,
        warmup_s: float = 0.0) -> dict[str, float]:
    import ray

    infos = [probe_file(p) for p in find_recordings([root])]
    spans = plan_spans(infos, vessel_gaps_s(infos))
    if split_h is not None:
        spans = split_spans(spans, split_h * 3600.0, warmup_s)
    t0 = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
             configure_logging=False)
    init_s = time.perf_counter() - t0
    try:
        outdir = Path(tempfile.mkdtemp(prefix=f"w{workers}_", dir=scratch))
        with open(os.devnull, "w") as quiet:
            t1 = time.perf_counter()
            res = reprocess(spans, outdir, workers=workers, retries=0, stream=quiet,
                            show_progress=False)
            wall = time.perf_counter() - t1
    finally:
        ray.shutdown()
    assert not res.failed, res.failed
    rec_s = sum(e["recording_s"] for e in res.done)  # kept, not the warm-up
    fed_s = sum(e["replayed_s"] for e in res.done)
    frames = sum(e["frames"] for e in res.done)
    task_s = sum(e["wall_s"] for e in res.done)
    rss = [e["peak_rss_mib"] for e in res.done if e.get("peak_rss_mib") is not None]
    print(f"  {workers} worker{'s' if workers > 1 else ' '}: {len(res.done)} tasks, "
          f"Ray start {init_s:5.1f} s, wall {wall:6.1f} s, {rec_s / wall:6.0f}x real time, "
          f"{frames / wall:8.0f} frames/s; tasks' own time {task_s:6.1f} s, overhead per task "
          f"{(wall * workers - task_s) / len(res.done):5.2f} s; peak RSS per worker "
          f"{max(rss, default=float('nan')):.0f} MiB; replayed {fed_s / rec_s:.2f}x the "
          "recording kept")
    return {"wall": wall, "rate": rec_s / wall, "task_s": task_s}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ships", type=int, default=4)
    ap.add_argument("--files", type=int, default=2, help="consecutive files per ship")
    ap.add_argument("--file-s", type=float, default=900.0, help="seconds per file")
    ap.add_argument("--dir", default=None, help="keep the simulated fleet here")
    ap.add_argument("--split", type=float, default=None, metavar="HOURS",
                    help="cut each ship's span into pieces of this many hours")
    ap.add_argument("--warmup", type=float, default=0.0, metavar="S",
                    help="with --split: seconds replayed before each piece")
    args = ap.parse_args()
    os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.dir) if args.dir else Path(tmp) / "fleet"
        t = time.perf_counter()
        paths = make_fleet(root, args.ships, args.files, args.file_s)
        hours = args.ships * args.files * args.file_s / 3600
        print(f"fleet: {args.ships} ships x {args.files} x {args.file_s:g} s = {hours:.1f} h of "
              f"recording, {sum(p.stat().st_size for p in paths) / 1e6:.0f} MB "
              f"(made or found in {time.perf_counter() - t:.0f} s); {os.cpu_count()} CPUs, load "
              f"average {os.getloadavg()[0]:.1f} (other work on the machine skews the scaling)")
        one = run(1, root, Path(tmp), args.split, args.warmup)
        two = run(2, root, Path(tmp), args.split, args.warmup)
    print(f"scaling 1 -> 2 workers: {one['wall'] / two['wall']:.2f}x (load average now "
          f"{os.getloadavg()[0]:.1f})")
    fleet_year_h = 20 * 8760
    print(f"a fleet-year (20 ships x 8,760 h) at the 1-worker rate: "
          f"{fleet_year_h / one['rate']:.0f} CPU hours")
    return 0


if __name__ == "__main__":
    sys.exit(main())
