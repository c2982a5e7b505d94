"""The processing chain's output does not depend on how samples are batched: the live loop hands
over whatever arrived together, replay one frame at a time, and both must give the same records."""

from __future__ import annotations

import random
from collections.abc import Sequence
from pathlib import Path

from gateway.config import parse_config
from gateway.mcapio import iter_messages, read_file_metadata
from gateway.processing import SyncProcessor
from gateway.replay import Replayer
from gateway.samples import Record, Sample
from gateway.sim.offline import write_recording
from gateway.sim.runner import gateway_config_text
from gateway.sim.scenario import DEFAULT_RUN_DIR, demo_scenario


class Collect:
    def __init__(self) -> None:
        self.samples: list[Sample] = []

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        self.samples += samples
        return []


def test_batching_does_not_change_the_estimates(tmp_path: Path) -> None:
    sc = demo_scenario()
    sim = tmp_path / "sim.mcap"
    write_recording(sc, gateway_config_text(sc, DEFAULT_RUN_DIR, str(tmp_path)), sim, 700.0,
                    run_dir=DEFAULT_RUN_DIR)
    cfg = parse_config(read_file_metadata(sim)["gateway.config"]["toml"], str(tmp_path / "g"))
    col = Collect()
    rp = Replayer(cfg, lambda b: None, processors=[col])
    for m in iter_messages(sim, [f"/raw/{s.name}" for s in cfg.sensors]):
        rp.feed(m)
    samples = col.samples
    assert len(samples) > 20000

    def run(batches: list[list[Sample]]) -> list[tuple[str, int, dict[str, object]]]:
        p = SyncProcessor(cfg)
        out: list[Record] = []
        for b in batches:
            out += p.process(b)
        out += p.finish()
        return [(r.topic, r.log_time_ns, dict(r.message)) for r in out]

    one = run([[s] for s in samples])
    rng = random.Random(7)
    batches, i = [], 0
    while i < len(samples):
        n = rng.randint(1, 300)
        batches.append(samples[i:i + n])
        i += n
    assert run(batches) == one
    topics = {t for t, _lt, _m in one}
    assert {"/waves/motion_rao", "/waves/gps_velocity", "/nav/body_velocity"} <= topics


def test_vertical_velocity_from_the_mru_heave_rate(tmp_path: Path) -> None:
    # the demo's GPS sends no vertical velocity (NMEA): /nav/body_velocity carries the MRU's
    # heave rate at the reference point instead, which must follow the simulator's truth
    import numpy as np

    sc = demo_scenario()
    sim = tmp_path / "sim.mcap"
    write_recording(sc, gateway_config_text(sc, DEFAULT_RUN_DIR, str(tmp_path)), sim, 300.0,
                    run_dir=DEFAULT_RUN_DIR)
    cfg = parse_config(read_file_metadata(sim)["gateway.config"]["toml"], str(tmp_path / "g"))
    recs: list[Record] = []
    rp = Replayer(cfg, recs.extend, processors=[SyncProcessor(cfg)])
    for m in iter_messages(sim, [f"/raw/{s.name}" for s in cfg.sensors]):
        rp.feed(m)
    bv = [r for r in recs if r.topic == "/nav/body_velocity"]
    assert len(bv) > 1000
    assert {r.message["vertical_source"] for r in bv} == {"heave_rate"}
    t = np.array([r.log_time_ns for r in bv], dtype=np.float64)
    w = np.array([r.message["w_down_m_s"] for r in bv], dtype=np.float64)
    truth = [(m.log_time_ns, m.message["heave_rate_m_s"])
             for m in iter_messages(sim, ["/truth/motion"])]
    tt = np.array([a for a, _ in truth], dtype=np.float64)
    wt = np.interp(t, tt, np.array([b for _, b in truth], dtype=np.float64))
    rms_signal = float(np.sqrt(np.mean(wt**2)))
    rms_err = float(np.sqrt(np.mean((w - wt) ** 2)))
    assert rms_signal > 0.2  # there is a sea to see
    assert rms_err < 0.15 * rms_signal, (rms_err, rms_signal)
