"""Simulated transits shared by the synchronisation tests (built once per session)."""

from __future__ import annotations

import pytest

from gateway.sim.transits import Transit, TransitCase, simulate_transit

#: Three turns of 1.5 deg/s at 5 m/s through a 0.5 m/s current, Hs 1.5 m, the gyro 0.3 s late,
#: the antenna 6 m forward, 1 m to starboard and 12 m up.
TURNING = TransitCase(
    "turning", duration_s=900.0,
    turns=((0.0, 30.0), (150.0, 100.0), (400.0, 20.0), (650.0, 110.0)),
    turn_rate_deg_s=1.5, delay_s=0.3, gps_lever_arm=(6.0, 1.0, -12.0),
    current_speed_m_s=0.5, current_dir_to_deg=200.0, wave_dir_to_deg=250.0, seed=11,
)


@pytest.fixture(scope="session")
def turning() -> Transit:
    return simulate_transit(TURNING)


@pytest.fixture(scope="session")
def straight() -> Transit:
    return simulate_transit(TransitCase("straight", duration_s=600.0, turns=((0.0, 75.0),),
                                        delay_s=0.3, seed=12))
