"""What both estimator packages share and promise: parameters that load no NumPy, the one
resampler with each estimator's options, the segment FFTs, the input gates."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from gateway.estimators._exactsum import ExactSum
from gateway.estimators._resample import Resampler
from gateway.estimators._segments import enbw_bins, hann_periodic, segment_ffts
from gateway.estimators.gps_velocity import GpsVelocityParams, SpeedLogHold
from gateway.estimators.motion_rao import HeadingTrack, MotionRaoParams, StationKeepingGate
from gateway.estimators.motion_rao.feed import StepTrack


def test_params_and_packages_load_neither_numpy_nor_scipy() -> None:
    code = ("import sys\n"
            "from gateway.estimators.motion_rao.params import MotionRaoParams\n"
            "from gateway.estimators.gps_velocity.params import GpsVelocityParams\n"
            "from gateway.estimators.motion_rao import MotionRaoParams as M\n"
            "from gateway.estimators.gps_velocity import GpsVelocityParams as G\n"
            "M(); G()\n"
            "print(sorted(m for m in ('numpy', 'scipy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == "[]"


def test_lazy_names_resolve_and_unknown_names_fail() -> None:
    import gateway.estimators.gps_velocity as gv
    import gateway.estimators.motion_rao as mr

    for mod in (mr, gv):
        for name in mod.__all__:
            assert getattr(mod, name) is not None
    with pytest.raises(AttributeError):
        _ = mr.no_such_name  # type: ignore[attr-defined]


@pytest.mark.parametrize(("cls", "field", "value"), [
    (MotionRaoParams, "fs_hz", 0.0),
    (MotionRaoParams, "method", "nonsense"),
    (MotionRaoParams, "rao_rel_floor", 2.0),
    (GpsVelocityParams, "n_fft", 8),
    (GpsVelocityParams, "water_speed", "nonsense"),
    (GpsVelocityParams, "log_sigma_m_s", 0.0),
])
def test_params_errors_name_the_field(cls: type, field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        cls(**{field: value})


def test_resampler_gps_options_exact_hits_and_a_lone_first_sample() -> None:
    dt = 1_000_000_000
    rs = Resampler(dt, 2 * dt, columns=3, heading=1, required=2, exact=True, lone_first=False,
                   heading_360=False)
    # a lone first sample on the grid waits for the next one
    ks, vals = rs.push(np.array([0]), np.array([[1.0, 350.0, 2.0]]))
    assert ks.size == 0 and vals.shape == (0, 3)
    # the optional column may be NaN; a grid point on a sample keeps it exactly
    ks, vals = rs.push(np.array([1_500_000_000, 3 * dt]),
                       np.array([[2.0, 10.0, 3.0], [4.0, 20.0, math.nan]]))
    assert ks.tolist() == [0, 1, 2, 3]
    assert vals[0].tolist() == [1.0, 350.0, 2.0]
    assert vals[3, 0] == 4.0 and math.isnan(vals[3, 2])
    assert vals[3, 1] == 380.0  # unwrapped
    assert vals[1, 1] == pytest.approx(350.0 + 20.0 / 1.5)


def test_resampler_motion_options_wrap_the_heading_and_drop_non_finite_rows() -> None:
    dt = 100_000_000
    rs = Resampler(dt, 5 * dt, columns=2, heading=1)
    ks, vals = rs.push(np.array([0, dt, 2 * dt]), np.array([[0.0, 359.0], [math.nan, 0.0],
                                                            [1.0, 1.0]]))
    assert ks.tolist() == [0, 1, 2] and rs.dropped == 1
    assert vals[:, 1].tolist() == pytest.approx([359.0, 0.0, 1.0])


@pytest.mark.parametrize("gps", [False, True])
def test_resampler_output_does_not_depend_on_how_the_samples_were_split(gps: bool) -> None:
    """Live the estimators get other batches than in replay: the grid values, the unwrapped
    heading included (a ship turning through north several times), must be the same bits."""
    rng = np.random.default_rng(7)
    n, dt = 3000, 100_000_000
    t = np.cumsum(rng.integers(80_000_000, 120_000_000, n)).astype(np.int64)
    heading = np.mod(np.cumsum(rng.normal(2.0, 3.0, n)) + 0.1234567, 360.0)
    v = np.column_stack([rng.normal(size=n), heading, rng.normal(size=n)])
    kw = dict(required=2, exact=True, lone_first=False, heading_360=False) if gps else {}

    def run(cuts: list[int]) -> tuple[list[int], list[list[float]]]:
        rs = Resampler(dt, 5 * dt, columns=3, heading=1, **kw)  # type: ignore[arg-type]
        ks: list[int] = []
        vals: list[list[float]] = []
        for a, b in zip([0, *cuts], [*cuts, n], strict=True):
            k, x = rs.push(t[a:b], v[a:b])
            ks += k.tolist()
            vals += x.tolist()
        return ks, vals

    whole = run([])
    assert len(whole[0]) > 2500
    assert np.count_nonzero(np.abs(np.diff(heading)) > 180.0) >= 10  # through north often
    for seed in range(3):
        cuts = sorted(np.random.default_rng(seed).choice(np.arange(1, n), 400, replace=False))
        assert run([int(c) for c in cuts]) == whole


def test_exact_sum_is_the_same_bits_in_any_grouping() -> None:
    x = np.random.default_rng(1).normal(20.0, 1e-3, 10_000)
    whole = ExactSum()
    whole.add(x.tolist())
    parts = ExactSum()
    for chunk in np.array_split(x, 37):
        parts.add(chunk.tolist())
    assert whole.value == parts.value == math.fsum(x.tolist())
    assert not ExactSum() and ExactSum().value == 0.0
    nan = ExactSum()
    nan.add([1.0, math.nan])
    assert math.isnan(nan.value)


def test_step_track_gives_the_reading_in_force_and_says_when_a_time_is_passed() -> None:
    tr = StepTrack(max_age_ns=10)
    assert not tr.passed(0) and math.isnan(tr.at(0))
    tr.add(100, 5.0)
    tr.add(105, math.nan)  # an invalid reading: passes its time, holds no value
    tr.add(103, 9.0)  # older than the newest: ignored
    assert tr.passed(105) and not tr.passed(106)
    assert math.isnan(tr.at(99))
    assert tr.at(100) == tr.at(107) == tr.at(110) == 5.0  # the valid one, while not too old
    assert math.isnan(tr.at(111))


def test_segment_ffts_are_per_segment_rffts_of_the_windowed_data() -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal((2, 100))
    w = hann_periodic(32)
    bins = np.arange(1, 10)
    f = segment_ffts(x, w, 16, 4, bins, first=20, detrend=True)
    assert f.shape == (2, 4, 9)
    seg = x[1, 20 + 3 * 16: 20 + 3 * 16 + 32]
    ref = np.fft.rfft((seg - seg.mean()) * w)[bins]
    np.testing.assert_allclose(f[1, 3], ref, rtol=1e-12, atol=1e-12)
    assert enbw_bins(hann_periodic(1024)) == pytest.approx(1.5)
    assert enbw_bins(np.ones(64)) == 1.0


def test_station_keeping_gate() -> None:
    g = StationKeepingGate()
    assert not g.open  # speed unknown
    g.update(0, math.nan, 0.0)
    assert not g.open
    g.update(0, 0.3, 0.0)
    assert g.open and g.speed_m_s == 0.3
    # a 5 m/s velocity 6 s later moves the mean a tenth of the way
    g.update(6_000_000_000, 5.0, 0.0)
    assert g.speed_m_s == pytest.approx(0.3 + 0.1 * 4.7)
    g.update(100_000_000_000, 5.0, 0.0)
    assert not g.open
    g.reset()
    assert not g.open and g.speed_m_s == math.inf


def test_heading_track_holds_the_ends_and_interpolates_across_north() -> None:
    h = HeadingTrack()
    assert math.isnan(h.at(0))
    h.add(0, 359.0)
    h.add(1_000, 1.0)
    h.add(500, 90.0)  # not after the newest: ignored
    assert h.at(-5) == 359.0 and h.at(2_000) == 1.0
    assert h.at(500) == pytest.approx(0.0, abs=1e-9) or h.at(500) == pytest.approx(360.0)


def test_speed_log_hold_serves_the_epochs_after_a_reading_for_its_age() -> None:
    log = SpeedLogHold(5_000)
    assert all(math.isnan(x) for x in log.at(0))
    log.update(1_000, 2.5, math.nan)
    assert log.at(1_000)[0] == 2.5 and log.at(6_000)[0] == 2.5
    assert math.isnan(log.at(999)[0]) and math.isnan(log.at(6_001)[0])
    log.reset()
    assert math.isnan(log.at(1_000)[0])
