"""The processor base (:class:`gateway.processor.Processor`): its defaults, and the daemon and
replay driving any subclass through its methods alone (no capability looked up by name), with
the same records whether the heavy updates run inline (replay) or as deferred jobs (the daemon).
"""

from __future__ import annotations

import ast
import re
from collections.abc import Sequence
from pathlib import Path

import pytest

from drivers.base import Heading
from gateway.config import GatewayConfig, parse_config
from gateway.daemon import Gateway
from gateway.processing import SyncProcessor, processors_for
from gateway.processor import HeavyJob, Processor
from gateway.replay import Replayer
from gateway.samples import Record, Sample

ROOT = Path(__file__).resolve().parents[2]


class Minimal(Processor):
    """Only the one required method: finish and the heavy-job interface are the defaults."""

    def __init__(self) -> None:
        self.seen = 0

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        self.seen += len(samples)
        return []


class _SumEstimator:
    """A batch-invariant "estimator": a sum over each group of ``every`` headings, whatever
    batches they come in (as the real estimators give the same estimates for any batching)."""

    def __init__(self, every: int) -> None:
        self.every = every
        self.rows: list[tuple[int, float]] = []

    def update(self, rows: list[tuple[int, float]], flush: bool = False) -> list[Record]:
        self.rows += rows
        out: list[Record] = []
        while len(self.rows) >= self.every or (flush and self.rows):
            group, self.rows = self.rows[:self.every], self.rows[self.every:]
            t = group[-1][0]
            out.append(Record("/test/sum", "gateway.Event", t, t,
                              {"n": len(group), "sum_deg": sum(h for _, h in group)}))
        return out


class Summing(Processor):
    """Holds headings for its estimator until a group is complete (its "heavy" update), then
    runs the update inline or, with ``defer_heavy``, leaves it for :meth:`take_heavy`."""

    def __init__(self, every: int = 3) -> None:
        self.est = _SumEstimator(every)
        self.held: list[tuple[int, float]] = []
        self.count = 0
        self.due = False

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        out: list[Record] = []
        for s in samples:
            assert isinstance(s.payload, Heading) and s.payload.heading_deg is not None
            self.held.append((s.t_valid_ns, s.payload.heading_deg))
            self.count += 1
            if self.count % self.est.every == 0:
                if self.defer_heavy:
                    self.due = True
                else:
                    out += self.est.update(self._take())
        return out

    def _take(self) -> list[tuple[int, float]]:
        rows, self.held = self.held, []
        return rows

    def take_heavy(self) -> HeavyJob | None:
        if not self.due:
            return None
        self.due = False
        rows = self._take()
        return lambda: self.est.update(rows)

    def finish(self) -> list[Record]:
        return self.est.update(self._take(), flush=True)


def _samples(n: int) -> list[Sample]:
    return [Sample("gyro", i * 100_000_000, i * 100_000_000, i * 100_000_000,
                   Heading(heading_deg=float(i), source="HE")) for i in range(n)]


def _config(tmp_path: Path, sync: str = "") -> GatewayConfig:
    # ports that are never opened: the tests construct, they do not run
    text = ('[[sensors]]\nname = "gyro"\ndriver = "nmea0183"\nport = "/dev/null"\n'
            '[[sensors]]\nname = "gps"\ndriver = "nmea0183"\nport = "/dev/zero"\n'
            f'{sync}[record]\ndir = "{tmp_path / "rec"}"\n')
    return parse_config(text, str(tmp_path / "g.toml"))


def test_the_base_is_abstract_and_has_defaults() -> None:
    with pytest.raises(TypeError):
        Processor()  # type: ignore[abstract]
    p = Minimal()
    assert p.defer_heavy is False
    assert p.process(_samples(2)) == [] and p.seen == 2
    assert p.finish() == []
    assert p.take_heavy() is None
    p.defer_heavy = True  # what the daemon sets: no heavy work, so nothing changes
    assert p.process(_samples(1)) == [] and p.take_heavy() is None


def test_every_processor_of_the_chain_derives_from_the_base(tmp_path: Path) -> None:
    assert issubclass(SyncProcessor, Processor)
    cfg = _config(tmp_path, '[sync]\nheading = "gyro"\nvelocity = "gps"\n')
    procs = processors_for(cfg)
    assert procs and all(isinstance(p, Processor) for p in procs)
    assert all(p.defer_heavy is False for p in procs)  # replay's mode unless the daemon says


def test_replay_finishes_a_processor_with_the_default_finish(tmp_path: Path) -> None:
    out: list[Record] = []
    m, s = Minimal(), Summing(every=4)
    rp = Replayer(_config(tmp_path), out.extend, processors=[m, s])
    rp.samples.publish(_samples(6))
    assert [r.message["n"] for r in out] == [4]
    rp.finish()  # Minimal's default finish adds nothing; Summing's emits the 2 it holds
    assert [r.message["n"] for r in out] == [4, 2]
    assert rp.stats.records_out == 2


def test_the_daemon_defers_heavy_jobs_and_gives_replays_records(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    samples = _samples(20)
    inline = Summing()
    want = inline.process(samples) + inline.finish()

    import gateway.processing

    monkeypatch.setattr(gateway.processing, "processors_for",
                        lambda cfg: [Minimal(), Summing()])
    gw = Gateway(_config(tmp_path))
    assert all(p.defer_heavy for p in gw.processors)  # set on every processor, no hasattr
    got: list[Record] = []
    for i in range(0, len(samples), 7):  # batches as the live loop makes them
        recs, jobs = gw._process(samples[i:i + 7])
        got += recs + gw._run_heavy(jobs)
    got += gw._finish_processors()
    assert got == want
    assert all(p.defer_heavy is False for p in gw.processors)  # finish runs updates inline


def test_no_processor_capability_is_looked_up_by_name() -> None:
    # The contract is typed: the daemon, replay and the processing chain call the methods.
    names = "process|finish|take_heavy|defer_heavy|on_can"
    pat = re.compile(rf"""(getattr|hasattr)\([^)]*["']({names})["']""")
    for rel in ("gateway/daemon.py", "gateway/replay.py", "gateway/processing.py",
                "gateway/processor.py"):
        text = (ROOT / rel).read_text()
        assert not pat.search(text), f"{rel}: {pat.search(text)}"


def test_the_base_sits_below_replay_and_the_daemon() -> None:
    def imports(rel: str) -> set[str]:
        tree = ast.parse((ROOT / rel).read_text())
        return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}

    assert imports("gateway/processor.py") <= {"__future__", "abc", "collections.abc",
                                                "gateway.samples"}
    assert "gateway.replay" not in imports("gateway/processing.py")
    assert "gateway.daemon" not in imports("gateway/processing.py")
