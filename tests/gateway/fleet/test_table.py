"""One fleet-table row per estimate (gateway.fleet.table.estimate_row): a GPS-velocity record
counts with its accepted directional fit, as the sea state does, else with eq. 9's reading."""

from __future__ import annotations

import math
from typing import Any

import pytest

from gateway.fleet.table import estimate_row
from gateway.samples import Record

COMPONENT = {"period_s": 9.0, "rel_dir_deg": 150.0, "dir_from_deg": 20.0, "amplitude_m": 1.0}
FIT = {"hs_m": 2.4, "sigma_hs_m": 0.2, "tp_s": 10.5, "sigma_tp_s": 0.4, "wp_rad_s": 0.598,
       "rel_dir_deg": 160.0, "dir_from_deg": 30.0, "sigma_dir_deg": 6.0, "accepted": True}


def _gps(fit: dict[str, Any] | None) -> Record:
    return Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", 7, 7,
                  {"hs_m": 2.0, "components": [COMPONENT], "steady": True, "fit": fit})


def test_an_accepted_fit_gives_the_figures_and_sigmas() -> None:
    row = estimate_row("v", "s", _gps(FIT))
    assert row is not None and row["source"] == "gps_velocity"
    assert (row["hs_m"], row["tp_s"], row["rel_dir_deg"], row["dir_from_deg"]) == \
        (2.4, 10.5, 160.0, 30.0)
    assert (row["sigma_hs_m"], row["sigma_tp_s"], row["sigma_dir_deg"]) == (0.2, 0.4, 6.0)
    assert row["steady"] is True


@pytest.mark.parametrize("fit", [None, {**FIT, "accepted": False}])
def test_without_an_accepted_fit_eq9s_reading(fit: dict[str, Any] | None) -> None:
    row = estimate_row("v", "s", _gps(fit))
    assert row is not None
    assert (row["hs_m"], row["tp_s"], row["rel_dir_deg"], row["dir_from_deg"]) == \
        (2.0, 9.0, 150.0, 20.0)
    assert row["wp_rad_s"] == pytest.approx(2 * math.pi / 9.0)
    assert row["sigma_hs_m"] is None
