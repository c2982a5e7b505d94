"""The GPS-compass delay estimator: recovers a known delay on turns, says "not observable" when
straight or slow, holds the last good value, and needs the lever arm corrected first."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gateway.sim.transits import Transit, TransitCase, simulate_transit
from gateway.sync.delay import DelayParams, DelayState, WindowFit, fit_delay_window
from gateway.sync.interp import interp_linear, unwrap_deg
from gateway.sync.synchroniser import estimate_delay_batch


def _online(tr: Transit, lever: tuple[float, float, float] | None = None,
            params: DelayParams | None = None) -> list[DelayState]:
    return estimate_delay_batch(
        tr.gps_t_valid_s, tr.gps_vn_m_s, tr.gps_ve_m_s, tr.gyro_t_valid_s, tr.gyro_heading_deg,
        lever or tr.case.gps_lever_arm, t_rot_s=tr.gyro_t_valid_s, rot_deg_s=tr.gyro_rot_deg_s,
        t_motion_s=tr.mru_t_valid_s, roll_deg=tr.mru_roll_deg, pitch_deg=tr.mru_pitch_deg,
        roll_rate_deg_s=tr.mru_roll_rate_deg_s, pitch_rate_deg_s=tr.mru_pitch_rate_deg_s,
        params=params)


def _window(tr: Transit, lever: tuple[float, float, float] | None = None) -> WindowFit:
    t = tr.gps_t_valid_s
    att = [interp_linear(t, tr.mru_t_valid_s, a) for a in
           (tr.mru_roll_deg, tr.mru_pitch_deg, tr.mru_roll_rate_deg_s, tr.mru_pitch_rate_deg_s)]
    return fit_delay_window(
        t, tr.gps_vn_m_s, tr.gps_ve_m_s, tr.gyro_t_valid_s, unwrap_deg(tr.gyro_heading_deg),
        lever or tr.case.gps_lever_arm, t_rot_s=tr.gyro_t_valid_s, rot_deg_s=tr.gyro_rot_deg_s,
        roll_deg=att[0], pitch_deg=att[1], roll_rate_deg_s=att[2], pitch_rate_deg_s=att[3])


def test_online_estimator_recovers_the_delay_on_turns(turning: Transit) -> None:
    states = _online(turning)
    last = states[-1]
    assert last.estimated and last.observable and last.status == "estimated"
    assert abs(last.delay_s - 0.3) < 0.02
    assert last.sigma_s < 0.06
    # before the first turn it said so, and kept the prior
    first_turn = next(i for i, s in enumerate(states) if s.observable)
    assert all(s.status in ("no_data", "straight") and not s.estimated and s.delay_s == 0.0
               for s in states[:first_turn])
    assert states[first_turn].t_s > 150.0
    # the current came out as the nuisance it is (0.5 m/s towards 200 deg)
    assert last.current_n_m_s == pytest.approx(0.5 * math.cos(math.radians(200)), abs=0.05)
    assert last.current_e_m_s == pytest.approx(0.5 * math.sin(math.radians(200)), abs=0.05)


def test_window_fit_recovers_the_delay(turning: Transit) -> None:
    fit = _window(turning)
    assert fit.observable and fit.status == "estimated"
    assert abs(fit.delay_s - 0.3) < 0.02
    assert fit.sigma_s < 0.05


@pytest.mark.parametrize("delay", [0.1, 0.5])
def test_other_delays_and_rates(delay: float) -> None:
    case = TransitCase("t", duration_s=800.0, turns=((0.0, 200.0), (150.0, 140.0),
                                                     (400.0, 220.0), (600.0, 160.0)),
                       turn_rate_deg_s=2.0 if delay > 0.2 else 1.0, delay_s=delay,
                       gps_lever_arm=(12.0, -2.0, -12.0), current_speed_m_s=0.8,
                       current_dir_to_deg=60.0, wave_dir_to_deg=20.0, seed=13)
    last = _online(simulate_transit(case))[-1]
    assert last.estimated
    assert abs(last.delay_s - delay) < 0.02


def test_not_observable_on_a_straight_course(straight: Transit) -> None:
    states = _online(straight)
    assert states
    assert all(not s.observable and not s.estimated for s in states)
    assert {s.status for s in states} <= {"no_data", "straight"}
    assert states[-1].status == "straight"
    assert all(s.delay_s == 0.0 and s.sigma_s >= 0.5 for s in states)  # the prior, untouched
    fit = _window(straight)
    assert not fit.observable and fit.status == "straight"


def test_not_observable_when_too_slow() -> None:
    case = TransitCase("slow", duration_s=500.0, speed_m_s=0.6,
                       turns=((0.0, 0.0), (100.0, 90.0), (300.0, 0.0)), seed=14, hs_m=0.5)
    tr = simulate_transit(case)
    states = _online(tr)
    assert states[-1].status == "too_slow" and not states[-1].observable
    assert not any(s.estimated for s in states)
    assert _window(tr).status == "too_slow"


def test_last_good_value_held_on_a_long_straight_leg() -> None:
    case = TransitCase("hold", duration_s=1300.0,
                       turns=((0.0, 30.0), (150.0, 100.0), (400.0, 20.0)), delay_s=0.25,
                       gps_lever_arm=(6.0, 1.0, -12.0), wave_dir_to_deg=250.0, seed=15)
    states = _online(simulate_transit(case))
    straight = [s for s in states if s.t_s > 400.0 + 60.0 + 300.0]  # the turn left the window
    assert straight and all(s.status == "straight" and not s.observable for s in straight)
    assert all(s.estimated for s in straight)
    assert len({s.delay_s for s in straight}) == 1  # held exactly
    assert abs(straight[-1].delay_s - 0.25) < 0.02


def test_an_uncorrected_lever_arm_masquerades_as_a_delay_of_x_over_u(turning: Transit) -> None:
    x = turning.case.gps_lever_arm[0]  # 6 m forward at 5 m/s: 1.2 s
    fit = _window(turning, lever=(0.0, 1.0, -12.0))
    assert fit.delay_s == pytest.approx(0.3 + x / 5.0, abs=0.1)
    # and with it corrected the delay is right (test_window_fit_recovers_the_delay)


def test_params_are_validated() -> None:
    with pytest.raises(ValueError):
        DelayParams(lowpass_s=0.0)
    with pytest.raises(ValueError):
        DelayParams(min_delay_s=1.0, max_delay_s=0.5)
    assert DelayParams().step_s == 30.0
    assert np.isfinite(DelayParams().prior_sigma_s)


def _noise_free(current_dir_to_deg: float) -> TransitCase:
    """A calm, noise-free transit with a strong current along (or against) the first leg."""
    return TransitCase("clean", duration_s=700.0,
                       turns=((0.0, 30.0), (200.0, 120.0), (450.0, 30.0)), turn_rate_deg_s=1.0,
                       delay_s=0.4, gps_lever_arm=(-4.5, 1.2, -12.0), current_speed_m_s=1.0,
                       current_dir_to_deg=current_dir_to_deg, hs_m=0.01, gps_noise_m_s=0.0,
                       heading_noise_deg=0.0, rot_noise_deg_s=0.0, attitude_noise_deg=0.0,
                       attitude_rate_noise_deg_s=0.0, heave_noise_m=0.0, jitter_s=0.0, seed=3)


def test_the_current_along_the_heading_does_not_bias_the_online_delay() -> None:
    # The current's regressors are read at the trial heading: the signature is the speed through
    # the water turning, not the speed over ground. With -u r (over ground) a filter meeting its
    # first turn at the prior delay kept ~c_u / u of the prior's error: -0.025 s with 1 m/s
    # along the first leg, +0.013 s against it, on noise-free data.
    errs = [_online(simulate_transit(_noise_free(d)))[-1].delay_s - 0.4 for d in (30.0, 210.0)]
    assert all(abs(e) < 0.008 for e in errs), errs
    assert abs(errs[0] - errs[1]) < 0.002, errs
