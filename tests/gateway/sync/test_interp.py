"""Heading unwrap and interpolation through 359/0 deg, local slopes, bounded histories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateway.sync.interp import (
    HeadingHistory,
    History,
    interp_heading,
    interp_linear,
    local_slope,
    unwrap_deg,
    wrap180,
    wrap360,
)


def test_interpolation_through_359_and_0() -> None:
    # turning to starboard through north: 359 -> 1 deg in one second
    t, h = [0.0, 1.0], [359.0, 1.0]
    assert float(interp_heading(0.5, t, h)) == pytest.approx(0.0, abs=1e-12)
    assert float(interp_heading(0.25, t, h)) == pytest.approx(359.5, abs=1e-12)
    assert float(interp_heading(0.75, t, h)) == pytest.approx(0.5, abs=1e-12)
    # to port through north: 1 -> 359
    assert float(interp_heading(0.25, t, [1.0, 359.0])) == pytest.approx(0.5, abs=1e-12)
    assert float(interp_heading(0.75, t, [1.0, 359.0])) == pytest.approx(359.5, abs=1e-12)
    # never through 180, and results in [0, 360)
    q = interp_heading(np.linspace(0, 1, 101), t, h)
    assert np.all((q >= 0) & (q < 360))
    assert np.all(np.minimum(q, 360 - q) <= 1.0 + 1e-9)


def test_unwrap_and_wraps() -> None:
    assert unwrap_deg([350, 355, 0, 5, 10, 5, 0, 355]).tolist() == \
        [350, 355, 360, 365, 370, 365, 360, 355]
    # several full turns
    h = np.mod(np.arange(0, 1000, 7.0), 360.0)
    np.testing.assert_allclose(unwrap_deg(h), np.arange(0, 1000, 7.0))
    assert wrap360([-1.0, 360.0, 725.0]).tolist() == [359.0, 0.0, 5.0]
    assert wrap180([180.0, -180.0, 190.0, -190.0]).tolist() == [180.0, 180.0, -170.0, 170.0]


def test_rate_of_turn_from_heading_through_north() -> None:
    t = np.arange(0, 20, 0.1)
    h = np.mod(355.0 + 1.5 * t, 360.0)  # 1.5 deg/s through 0
    r = local_slope([5.0, 10.0], t, unwrap_deg(h), 0.5)
    np.testing.assert_allclose(r, 1.5, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(start=st.floats(0, 360, exclude_max=True), rate=st.floats(-3, 3),
       q=st.floats(0.0, 9.9))
def test_streaming_heading_history_matches_truth(start: float, rate: float, q: float) -> None:
    hh = HeadingHistory(horizon_s=100.0, capacity=256)
    for k in range(100):
        t = 0.1 * k
        hh.append_heading(t, (start + rate * t) % 360.0)
    want = (start + rate * q) % 360.0
    got = hh.heading(q)
    diff = (got - want + 180.0) % 360.0 - 180.0
    assert abs(diff) < 1e-9
    assert 0.0 <= got < 360.0


def test_interp_linear_nan_outside_and_across_gaps() -> None:
    t = [0.0, 1.0, 5.0, 6.0]
    x = [0.0, 1.0, 5.0, 6.0]
    out = interp_linear([-0.1, 0.5, 3.0, 5.5, 6.1], t, x, max_gap_s=1.5)
    assert math.isnan(out[0]) and math.isnan(out[2]) and math.isnan(out[4])
    assert out[1] == pytest.approx(0.5) and out[3] == pytest.approx(5.5)
    h = History(1, 100.0)
    for ti, xi in zip(t, x, strict=True):
        h.append(ti, (xi,))
    assert math.isnan(h.interp(3.0, max_gap_s=1.5))
    assert h.interp(0.25) == pytest.approx(0.25)
    assert math.isnan(h.interp(7.0))


def test_local_slope_exact_on_lines_and_nan_when_one_sided() -> None:
    t = np.arange(0, 10, 0.02)
    x = 3.0 - 0.7 * t
    s = local_slope([1.0, 5.0, 9.99, 0.0], t, x, 0.25)
    assert s[0] == pytest.approx(-0.7) and s[1] == pytest.approx(-0.7)
    assert math.isnan(s[3])  # nothing before t = 0: a one-sided slope would lead
    h = History(1, 100.0)
    for ti, xi in zip(t, x, strict=True):
        h.append(float(ti), (float(xi),))
    assert h.slope(5.0, 0.25) == pytest.approx(-0.7)
    assert math.isnan(h.slope(t[-1] + 0.1, 0.25))


def test_history_is_bounded_and_rejects_out_of_order() -> None:
    h = History(2, horizon_s=10.0, capacity=300)
    for k in range(100_000):
        h.append(0.01 * k, (k, -k))
    assert len(h) <= 300
    assert h.last_t == pytest.approx(999.99)
    assert h.t[0] >= h.last_t - 10.0
    assert h.interp(h.last_t - 1.0, 1) == pytest.approx(-(99_999 - 100))
    assert not h.append(5.0, (0, 0))  # older than the newest
    assert h.rejected == 1
    g = History(1, horizon_s=2.0, capacity=10_000)
    for k in range(1000):
        g.append(0.1 * k, (k,))
    assert len(g) <= 21  # the horizon bounds it before the capacity does
    assert len(h._t) <= 2 * 300 + 1  # storage never grows
    # and the storage follows the horizon, not the capacity: a 60 s history of a 10 Hz gyro
    # (600 live samples) with room for 6600 keeps at most max(1024, live) dead ones
    gyro = History(1, horizon_s=60.0, capacity=6600)
    most = 0
    for k in range(50_000):
        gyro.append(0.1 * k, (k,))
        most = max(most, len(gyro._t))
    assert len(gyro) <= 601
    assert most <= 1025 + 601
