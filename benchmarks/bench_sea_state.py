"""Benchmark of the sea state under way (issue 19): each estimator and the fused sea state, per
relative direction, for a 30 m research vessel and the 175 m S-175, through the whole gateway.

Run: ``.venv/bin/python benchmarks/bench_sea_state.py [--quick] [--seeds 201-202]
[--cases rv30-0,s175-10-short,...] [--leg-s 1500] [--keep DIR]``
(the default run, 8 cases x 2 seeds, takes about half an hour on a 2-core machine; ``--quick``
one case, one seed, two legs, about two minutes).

Each case is a scenario for the simulator: the vessel, a speed (0, 10 or 20 kn), a sea (one
short-crested system, the same long-crested, or swell plus wind sea) and eight legs, one at each
relative direction of the dominant system's waves (beta 180 head, 135, 90 beam from port, 45, 0
following, -45, -90, -135), joined by turns. It is simulated offline (``gateway simulate
--offline``: the devices' sentences as the gateway would record them) and replayed (``gateway
replay``) with ``[motion_rao] underway = true``, so every figure comes from the pipeline a ship
runs: drivers, synchronisation, both estimators, the fusion.

Vessels
    ``rv30``: the example research vessel (``config/rao/research_vessel_30m.csv``, one table used
    at every speed), from ``config/sim/underway.toml``; ``s175``: the corpus S-175
    (``mss/s175.re1``, five speeds), from ``config/sim/s175_short_crested.toml``.
Truth
    Hs: ``4 sqrt(var)`` of the simulated incident elevation at the ship (``/truth/motion``) over
    each estimate's own window (the realised sea, so one window's sampling variability is common
    to truth and estimate). Tp and the direction the waves come from: the dominant system's (the
    largest ``hs^2 tp``).
Scores
    Per estimator (``motion_rao``; ``gps_velocity`` as published: its directional fit where it
    ran (under way) and was accepted, else eq. 9's Hs with its largest component's period and
    direction; ``gps_eq9``: eq. 9's reading always, the paper's method beside the fit;
    ``sea_state`` when the gateway publishes it) and relative direction: |Hs error|
    median and p90 (%), |Tp error| median (%), the share of windows with the period within 10 %,
    |direction error| p90 (deg), windows scored. Only windows inside a leg (not reaching back
    into the turn before it) that the estimator calls steady are scored. ``fused<=best+sigma``:
    the share of windows where the sea state's |Hs error| is at most the better source's plus
    its own ``sigma_hs_m``. ``Hs sigmas in the fusion``: each source's Hs error in units of the
    sigma the sea state weighs it by (RMS, and the share within one sigma).

Seeds: the scenarios' sea phases are drawn from ``--seeds`` (default 201-202), not used for any
tuning of the estimators.
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gateway.estimators.gps_velocity.results import accepted_fit  # noqa: E402
from gateway.recording import iter_messages  # noqa: E402

KN = 1852.0 / 3600.0
BETAS = (180.0, 135.0, 90.0, 45.0, 0.0, -45.0, -90.0, -135.0)
TURN_S = 150.0  # between legs: the turn and the synchronisation settling
SOURCES = ("motion_rao", "gps_velocity", "sea_state")
#: What is scored: each topic, and the GPS-velocity estimate twice: as published (its directional
#: fit where it ran) and as eq. 9 reads it (Hs and the largest component)
SCORED = ("motion_rao", "gps_velocity", "gps_eq9", "sea_state")
#: Components per wave system: each has one frequency and one direction, so a spread sea needs
#: many for several directions to share each Welch bin (with few, every bin is long-crested
#: from a random direction, and the motions say so)
WAVE_COMPONENTS = 2000


@dataclass(frozen=True)
class Case:
    name: str
    vessel: str  # rv30 | s175
    speed_kn: float
    sea: str  # short | long | swell+wind


CASES = {c.name: c for c in (
    Case("rv30-0", "rv30", 0.0, "swell+wind"),
    Case("rv30-10", "rv30", 10.0, "swell+wind"),
    Case("s175-0-short", "s175", 0.0, "short"),
    Case("s175-10-short", "s175", 10.0, "short"),
    Case("s175-10-long", "s175", 10.0, "long"),
    Case("s175-10-swell", "s175", 10.0, "swell+wind"),
    Case("s175-20-short", "s175", 20.0, "short"),
    Case("s175-20-long", "s175", 20.0, "long"),
)}

_SEA = {
    # (hs, tp, gamma, dir_to, spreading or None)
    "short": [(4.0, 11.0, 3.3, 180.0, 4.0)],
    "long": [(4.0, 11.0, 3.3, 180.0, None)],
    "swell+wind": [(2.5, 12.0, 5.0, 180.0, 15.0), (1.5, 6.5, 3.3, 250.0, 4.0)],
}


def _sea_toml(sea: str, vessel: str) -> str:
    scale = 0.5 if vessel == "rv30" else 1.0  # a sea a 30 m vessel keeps working in
    out = []
    for hs, tp, gamma, dir_to, s in _SEA[sea]:
        out += ["[[sea]]", 'kind = "jonswap"', f"hs = {hs * scale}", f"tp = {tp}",
                f"gamma = {gamma}", f"dir_to_deg = {dir_to}"]
        if s is not None:
            out.append(f"spreading_s = {s}")
        out.append("")
    return "\n".join(out)


def scenario_text(case: Case, seed: int, leg_s: float, betas: tuple[float, ...]) -> str:
    """The case's scenario: the base file with its sea, speed, duration and legs replaced."""
    base = ROOT / "config" / "sim" / ("underway.toml" if case.vessel == "rv30"
                                      else "s175_short_crested.toml")
    s = base.read_text()
    dir_to = _SEA[case.sea][0][3]
    duration = len(betas) * (leg_s + TURN_S)
    s = re.sub(r"(?m)^seed = .*$", f"seed = {seed}", s)
    s = re.sub(r"(?m)^duration = .*$", f"duration = {duration:.0f}", s)
    s = re.sub(r"(?m)^speed_m_s = .*$", f"speed_m_s = {case.speed_kn * KN:.6f}", s)
    s = re.sub(r"(?m)^rate_of_turn_deg_s = .*$", "rate_of_turn_deg_s = 2.0", s)
    s = re.sub(r"(?m)^turn_accel_deg_s2 = .*$", "turn_accel_deg_s2 = 0.5", s)
    s = re.sub(r"(?m)^current_speed_m_s = .*$", "current_speed_m_s = 0.3", s)
    s = re.sub(r"(?m)^wave_components = .*$", f"wave_components = {WAVE_COMPONENTS}", s)
    legs = []
    for i, b in enumerate(betas):
        legs += ["[[vessel.heading]]", f"t = {i * (leg_s + TURN_S):.0f}",
                 f"heading_deg = {(dir_to - b) % 360.0:.1f}", ""]
    i_sea, i_ves = s.index("[[sea]]"), s.index("[vessel]")
    s = s[:i_sea] + _sea_toml(case.sea, case.vessel) + "\n" + s[i_ves:]
    i_h, i_d = s.index("[[vessel.heading]]"), s.index("[[devices]]")
    return s[:i_h] + "\n".join(legs) + "\n" + s[i_d:]


def _gateway(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                       text=True, cwd=ROOT)
    if r.returncode != 0:
        raise RuntimeError(f"gateway {' '.join(args)}: {r.stderr.strip()[-2000:]}")


def run_case(case: Case, seed: int, leg_s: float, betas: tuple[float, ...],
             work: Path) -> dict[str, list[dict[str, Any]]]:
    """Simulate and replay one case; the scored windows of each source."""
    from gateway.recording import read_file_metadata

    sc = work / f"{case.name}-{seed}.toml"
    sc.write_text(scenario_text(case, seed, leg_s, betas))
    sim = work / f"{case.name}-{seed}.mcap"
    _gateway("simulate", "--offline", str(sim), "-c", str(sc))
    cfg = work / f"{case.name}-{seed}.gateway.toml"
    cfg.write_text(read_file_metadata(sim)["gateway.config"]["toml"]
                   + "\n[motion_rao]\nunderway = true\n")
    rep = work / f"{case.name}-{seed}.replay.mcap"
    _gateway("replay", str(sim), "--fast", "-o", str(rep), "-c", str(cfg))
    return score(sim, rep, betas, leg_s)


def _dominant(systems: list[dict[str, Any]]) -> dict[str, Any]:
    return max(systems, key=lambda s: s["hs_m"] ** 2 * s["tp_s"])


def _circ(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _estimate_fields(topic: str, m: dict[str, Any],
                     eq9: bool = False) -> tuple[float, float, float, float]:
    """(Hs, Tp, dir_from, sigma_hs) of a message; NaN where it has none. A GPS-velocity message
    counts with its fit where it has one, unless ``eq9``."""
    nan = math.nan

    def f(x: Any) -> float:
        return float(x) if isinstance(x, int | float) else nan

    if topic == "/waves/gps_velocity":
        fit = accepted_fit(m)
        if fit is not None and not eq9:
            return (f(fit.get("hs_m")), f(fit.get("tp_s")), f(fit.get("dir_from_deg")),
                    f(fit.get("sigma_hs_m")))
        comps = m.get("components") or []
        c = max(comps, key=lambda c: f(c.get("amplitude_m"))) if comps else {}
        return f(m.get("hs_m")), f(c.get("period_s")), f(c.get("dir_from_deg")), nan
    return (f(m.get("hs_m")), f(m.get("tp_s")), f(m.get("dir_from_deg")),
            f(m.get("sigma_hs_m")))


def score(sim: Path, rep: Path, betas: tuple[float, ...],
          leg_s: float) -> dict[str, list[dict[str, Any]]]:
    t_ns: list[int] = []
    elev: list[float] = []
    sea: dict[str, Any] | None = None
    for m in iter_messages(sim, ["/truth/motion", "/truth/sea"]):
        if m.topic == "/truth/motion":
            t_ns.append(m.log_time_ns)
            elev.append(float(m.message["elevation_m"]))
        elif sea is None:
            sea = m.message
    assert sea is not None, "no /truth/sea"
    dom = _dominant(sea["systems"])
    t = np.asarray(t_ns, dtype=np.int64)
    e = np.asarray(elev)
    t0 = int(t[0]) - int(t[0]) % 1_000_000_000
    out: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for m in iter_messages(rep, [f"/waves/{s}" for s in SOURCES]):
        msg = m.message
        a, b = int(msg["window_start_ns"]), int(msg["window_end_ns"])
        leg = int(((b - t0) * 1e-9) // (leg_s + TURN_S))
        leg_start_ns = t0 + round(leg * (leg_s + TURN_S) * 1e9)
        if leg >= len(betas) or (b - t0) * 1e-9 - leg * (leg_s + TURN_S) > leg_s:
            continue  # in a turn
        if a < leg_start_ns or msg.get("steady") is False:
            continue  # the window reaches back into the turn, or the estimator says not steady
        i, j = np.searchsorted(t, [a, b])
        if j - i < 100:
            continue
        hs_true = 4.0 * float(np.std(e[i:j]))
        name = m.topic.rsplit("/", 1)[1]
        if name == "sea_state":
            _add_inputs(out, msg, hs_true)
        for label, eq9 in ((name, False),) + ((("gps_eq9", True),) if name == "gps_velocity"
                                              else ()):
            hs, tp, dfrom, sig = _estimate_fields(m.topic, msg, eq9)
            out[label].append({
                "beta": betas[leg], "t_end_ns": b, "hs_err": (hs - hs_true) / hs_true,
                "tp_err": (tp - dom["tp_s"]) / dom["tp_s"],
                "dir_err": _circ(dfrom, dom["dir_from_deg"]), "sigma_hs_rel": sig / hs_true})
    return out


def _add_inputs(out: dict[str, list[dict[str, Any]]], msg: dict[str, Any],
                hs_true: float) -> None:
    """Each source's Hs and sigma as the sea state took them in (``inputs``): the sigmas the
    fusion weighs them by, scored against the fused window's truth."""
    inputs = msg.get("inputs")
    for src, x in (inputs.items() if isinstance(inputs, dict) else ()):
        if not isinstance(x, dict):
            continue
        hs, sig = x.get("hs_m"), x.get("sigma_hs_m")
        if isinstance(hs, float) and isinstance(sig, float) and sig > 0 and math.isfinite(hs):
            out[f"input_{src}"].append({"z": (hs - hs_true) / sig})


def _calibration(res: dict[str, list[dict[str, Any]]]) -> str:
    """How well each source's Hs sigma, as the fusion weighs it, describes its error: the RMS of
    ``(Hs - truth) / sigma`` (1 for a sigma that is right on average; below 1 the source is
    better than it says) and the share within one sigma (68 % for a Gaussian error)."""
    parts = []
    for src in ("motion_rao", "gps_velocity"):
        z = np.array([r["z"] for r in res.get(f"input_{src}", [])])
        if z.size:
            parts.append(f"{src} ({z.size}) z RMS {float(np.sqrt(np.mean(z * z))):.2f}, within "
                         f"1 sigma {100 * float(np.mean(np.abs(z) <= 1.0)):.0f} %")
    return "Hs sigmas in the fusion: " + ("; ".join(parts) or "none")


def _pct(x: list[float], q: float) -> float:
    y = [abs(v) for v in x if math.isfinite(v)]
    return float(np.percentile(y, q)) if y else math.nan


def _row(label: str, rows: list[dict[str, Any]]) -> str:
    if not rows:
        return f"{label:<30} {0:>4}"
    hs = [r["hs_err"] for r in rows]
    tp = [r["tp_err"] for r in rows]
    d = [r["dir_err"] for r in rows]
    tp10 = sum(1 for v in tp if math.isfinite(v) and abs(v) <= 0.10) / len(rows)
    return (f"{label:<30} {len(rows):>4} {100 * _pct(hs, 50):>6.1f} {100 * _pct(hs, 90):>6.1f} "
            f"{100 * _pct(tp, 50):>6.1f} {100 * tp10:>5.0f}% {_pct(d, 90):>6.1f}")


def _fused_check(res: dict[str, list[dict[str, Any]]]) -> str:
    """The fused sea state against its sources where both are scored: within the better one's
    |Hs error| plus its own sigma, strictly better than both, and the three median errors on
    the windows where both count."""
    by_t = {src: {r["t_end_ns"]: r for r in res.get(src, [])} for src in SOURCES}
    n = ok = both = n_both = 0
    med: dict[str, list[float]] = {"sea_state": [], "motion_rao": [], "gps_velocity": []}
    for t_end, f in by_t["sea_state"].items():
        others = [abs(by_t[s][t_end]["hs_err"]) for s in ("motion_rao", "gps_velocity")
                  if t_end in by_t[s] and math.isfinite(by_t[s][t_end]["hs_err"])]
        if not others or not math.isfinite(f["hs_err"]):
            continue
        n += 1
        sig = f["sigma_hs_rel"] if math.isfinite(f["sigma_hs_rel"]) else 0.0
        ok += abs(f["hs_err"]) <= min(others) + sig
        if len(others) == 2:
            n_both += 1
            both += abs(f["hs_err"]) < min(others)
            med["sea_state"].append(abs(f["hs_err"]))
            for s in ("motion_rao", "gps_velocity"):
                med[s].append(abs(by_t[s][t_end]["hs_err"]))
    if not n:
        return "fused<=best+sigma: no sea state"
    # the same windows: is the fused Hs better than each source's, in the median?
    mds = " / ".join(f"{100 * float(np.median(med[s])):.1f}" if med[s] else "-" for s in med)
    return (f"fused<=best+sigma {ok}/{n}; fused better than both {both}/{n_both}; "
            f"|Hs error| median where both count, fused / motion / gps: {mds} %")


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def _iter_cases(names: str) -> Iterator[Case]:
    for n in names.split(","):
        if n not in CASES:
            raise SystemExit(f"bench_sea_state: unknown case {n!r} (have {', '.join(CASES)})")
        yield CASES[n]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", default="201-202")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--leg-s", type=float, default=1500.0)
    ap.add_argument("--keep", type=Path, help="keep the recordings in this directory")
    a = ap.parse_args(argv)
    seeds, cases, betas, leg_s = _seeds(a.seeds), list(_iter_cases(a.cases)), BETAS, a.leg_s
    if a.quick:
        seeds, cases, betas, leg_s = seeds[:1], [CASES["s175-10-short"]], (180.0, 90.0), 1200.0
    work = a.keep or Path(tempfile.mkdtemp(prefix="bench_sea_state_"))
    work.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    print(f"seeds {seeds}, legs of {leg_s:.0f} s at beta {', '.join(f'{b:g}' for b in betas)}")
    head = (f"{'':<30} {'n':>4} {'Hs%md':>6} {'Hs%90':>6} {'Tp%md':>6} {'Tp10':>6} "
            f"{'dir90':>6}")
    try:
        for case in cases:
            res: dict[str, list[dict[str, Any]]] = defaultdict(list)
            t_case = time.perf_counter()
            for seed in seeds:
                for src, rows in run_case(case, seed, leg_s, betas, work).items():
                    res[src] += rows
            print(f"\n{case.name} ({case.vessel}, {case.speed_kn:g} kn, {case.sea}; "
                  f"{time.perf_counter() - t_case:.0f} s)\n{head}")
            for src in SCORED:
                for b in betas:
                    rows = [r for r in res.get(src, []) if r["beta"] == b]
                    if rows:
                        print(_row(f"{src} beta {b:g}", rows))
            for src in SCORED:
                rows = res.get(src, [])
                print(_row(f"{src} all", rows) + (" (none)" if not rows else ""))
                print(_row(f"{src} following", [r for r in rows if abs(r["beta"]) < 90.0]))
            print(_fused_check(res))
            print(_calibration(res))
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
