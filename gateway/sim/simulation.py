"""A scenario's run computed ahead, chunk by chunk: every device's transmissions and the truth.

:class:`Simulation` is vectorised physics with no I/O and no clocks; the real-time runner
(:mod:`gateway.sim.runner`) puts its chunks on the wire at their time, the offline writer
(:mod:`gateway.sim.offline`) straight into a recording. Both import it from here, so neither
imports the other for it.
"""

from __future__ import annotations

from dataclasses import dataclass

from gateway.samples import Record
from gateway.sim.devices import DeviceSim, PortEvent, SimModel, Transmission
from gateway.sim.scenario import Scenario
from gateway.sim.truth import TruthSource

__all__ = ["Chunk", "Simulation"]


@dataclass(frozen=True, slots=True)
class Chunk:
    """Everything scheduled in ``[t0, t1)``: transmissions per device (some may start at or
    after ``t1`` when a line was busy) and the truth records."""

    t0: float
    t1: float
    transmissions: dict[str, list[Transmission]]
    truth: list[Record]


class Simulation:
    """A scenario's devices and truth, advanced chunk by chunk.

    Parameters
    ----------
    scenario : Scenario
    start_utc_ns : int
        UTC of t = 0 (the devices' time tags and the truth's times).
    duration_s : float, optional
        End of the run; None runs on.
    """

    def __init__(self, scenario: Scenario, start_utc_ns: int,
                 duration_s: float | None = None) -> None:
        self.scenario = scenario
        self.start_utc_ns = int(start_utc_ns)
        self.duration_s = duration_s
        self.model = SimModel(scenario)
        self.devices = [DeviceSim(d, i, self.model, scenario.faults, start_utc_ns)
                        for i, d in enumerate(scenario.devices)]
        self.truth = TruthSource(self.model, start_utc_ns)
        self.t = 0.0

    @property
    def port_events(self) -> list[PortEvent]:
        """Every unplug/plug of the run, in time order."""
        return sorted((e for d in self.devices for e in d.port_events), key=lambda e: e.t_s)

    @property
    def done(self) -> bool:
        return self.duration_s is not None and self.t >= self.duration_s

    def next_chunk(self, length_s: float) -> Chunk:
        """Advance by ``length_s`` (less at the end of the run)."""
        t0 = self.t
        t1 = t0 + length_s
        if self.duration_s is not None:
            t1 = min(t1, self.duration_s)
        tx = {d.name: d.advance(t1) for d in self.devices}
        truth = self.truth.records(t1)
        self.t = t1
        return Chunk(t0, t1, tx, truth)
