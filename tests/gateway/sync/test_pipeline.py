"""The synchronisation end to end: a shortened demo scenario written offline (devices on the wire,
encoders, line timing, latencies, the gyro's delay), replayed through the real drivers, stamping
and processing chain, and scored against the recording's truth topics.

This is what the sampled transits of :mod:`gateway.sim.transits` cannot check: which sentence of
an epoch the latency refers to, the stamps of the epoch's later sentences (VTG after RMC), the
gyro's delay sign, the truth's definition of the delay.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gateway.sim.transits import PipelineFigures, run_pipeline, shortened_demo


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> PipelineFigures:
    work: Path = tmp_path_factory.mktemp("pipeline")
    return run_pipeline(shortened_demo(), workdir=work)


def test_delay_within_2_cs_of_the_truth(figures: PipelineFigures) -> None:
    assert figures.truth_delay_s == pytest.approx(0.3)  # the demo's gyro
    assert figures.status == "estimated"
    assert abs(figures.delay_error_s) < 0.02, figures


def test_body_velocity_within_3_cm_s_rms(figures: PipelineFigures) -> None:
    # one message per GPS epoch (5 Hz), not one per sentence carrying a velocity (RMC and VTG)
    assert figures.epochs == pytest.approx(figures.duration_s * 5, abs=10)
    assert figures.u_rms_m_s < 0.03, figures
    assert figures.v_rms_m_s < 0.03, figures
