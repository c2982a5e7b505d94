"""Seed 2 eqs. 3-5 against hand-computed cases; the rigid-body lever arm against the simulator's
kinematics; heave transfer; rates by differencing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gateway.sim.vessel import sensor_motion
from gateway.sync.budget import SensorSigmas, eq4_deviation, eq5_sigma, velocity_sigma
from gateway.sync.leverarm import (
    attitude_rates,
    eq3_velocity,
    heave_to_reference,
    levelled_velocity,
    rigid_body_velocity,
    rigid_body_velocity_scalar,
)

RAD = math.degrees(0.1)  # 0.1 rad/s in deg/s


# -- eq. 3 --------------------------------------------------------------------------------------


def test_eq3_hand_computed() -> None:
    # heading north at 5 m/s, turning to starboard at 0.1 rad/s, antenna 10 m fwd, 2 m stbd:
    # u = 5 + r Y = 5.2, v = 0 - r X = -1.0
    u, v = eq3_velocity(5.0, 0.0, 0.0, RAD, [10.0, 2.0, -12.0])
    assert float(u) == pytest.approx(5.2, abs=1e-12)
    assert float(v) == pytest.approx(-1.0, abs=1e-12)


def test_eq3_is_sog_cos_cog_minus_heading() -> None:
    sog, cog, hdg = 4.0, 75.0, 60.0
    vn, ve = sog * math.cos(math.radians(cog)), sog * math.sin(math.radians(cog))
    u, v = eq3_velocity(vn, ve, hdg, 0.0, [0.0, 0.0, 0.0])
    assert float(u) == pytest.approx(sog * math.cos(math.radians(cog - hdg)), abs=1e-12)
    assert float(v) == pytest.approx(sog * math.sin(math.radians(cog - hdg)), abs=1e-12)
    # heading 90, moving east: all surge
    u, v = levelled_velocity(0.0, 3.0, 90.0)
    assert (float(u), float(v)) == pytest.approx((3.0, 0.0), abs=1e-12)


def test_eq3_removes_the_yaw_velocity_of_the_antenna() -> None:
    # the simulator moves a reference point north at 5 m/s turning at 0.1 rad/s; an antenna
    # 10 m forward and 2 m to starboard; eq. 3 recovers the reference point's (5, 0)
    m = sensor_motion([10.0, 2.0, 0.0], heave_m=0.0, roll_deg=0.0, pitch_deg=0.0,
                      heading_deg=0.0, rot_deg_s=RAD, v_ref_ned_m_s=[5.0, 0.0, 0.0])
    u, v = eq3_velocity(m.vn_m_s, m.ve_m_s, 0.0, RAD, [10.0, 2.0, 0.0])
    assert (float(u), float(v)) == pytest.approx((5.0, 0.0), abs=1e-12)


# -- full lever arm ------------------------------------------------------------------------------


def test_pure_roll_rate_antenna_12m_up_moves_1p2_m_s_to_starboard() -> None:
    lever = [0.0, 0.0, -12.0]  # 12 m above the reference point (z down)
    m = sensor_motion(lever, heave_m=0.0, roll_deg=0.0, pitch_deg=0.0, heading_deg=0.0,
                      roll_rate_deg_s=RAD)
    # roll positive starboard down: the masthead swings to starboard (east, heading north)
    assert float(m.ve_m_s) == pytest.approx(1.2, abs=1e-12)
    _, v_a = levelled_velocity(m.vn_m_s, m.ve_m_s, 0.0)
    assert float(v_a) == pytest.approx(1.2, abs=1e-12)
    # eq. 3 has no roll term: it leaves the false 1.2 m/s in; the full lever arm removes it
    _, v3 = eq3_velocity(m.vn_m_s, m.ve_m_s, 0.0, 0.0, lever)
    assert float(v3) == pytest.approx(1.2, abs=1e-12)
    u, v = rigid_body_velocity(m.vn_m_s, m.ve_m_s, 0.0, 0.0, 0.0, 0.0, RAD, 0.0, lever)
    assert (float(u), float(v)) == pytest.approx((0.0, 0.0), abs=1e-12)
    # heading east, the same roll moves it south: sign independent of heading on body axes
    m = sensor_motion(lever, heave_m=0.0, roll_deg=0.0, pitch_deg=0.0, heading_deg=90.0,
                      roll_rate_deg_s=RAD)
    assert float(m.vn_m_s) == pytest.approx(-1.2, abs=1e-12)
    u, v = rigid_body_velocity(m.vn_m_s, m.ve_m_s, 90.0, 0.0, 0.0, 0.0, RAD, 0.0, lever)
    assert (float(u), float(v)) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_pure_pitch_rate_moves_a_high_antenna_aft() -> None:
    lever = [0.0, 0.0, -12.0]
    m = sensor_motion(lever, heave_m=0.0, roll_deg=0.0, pitch_deg=0.0, heading_deg=0.0,
                      pitch_rate_deg_s=RAD)
    assert float(m.vn_m_s) == pytest.approx(-1.2, abs=1e-12)  # bow up: masthead goes aft
    u, v = rigid_body_velocity(m.vn_m_s, m.ve_m_s, 0.0, 0.0, 0.0, 0.0, 0.0, RAD, lever)
    assert (float(u), float(v)) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_rigid_body_matches_simulator_kinematics_at_random_attitudes() -> None:
    rng = np.random.default_rng(5)
    n = 200
    lever = [7.0, -2.5, -11.0]
    hdg = rng.uniform(0, 360, n)
    roll, pitch = rng.uniform(-15, 15, n), rng.uniform(-8, 8, n)
    droll, dpitch, rot = rng.normal(0, 5, n), rng.normal(0, 2, n), rng.normal(0, 2, n)
    v_ref = np.stack([rng.normal(0, 5, n), rng.normal(0, 5, n), rng.normal(0, 1, n)], axis=-1)
    m = sensor_motion(lever, heave_m=0.0, roll_deg=roll, pitch_deg=pitch, heading_deg=hdg,
                      roll_rate_deg_s=droll, pitch_rate_deg_s=dpitch, rot_deg_s=rot,
                      v_ref_ned_m_s=v_ref)
    u, v = rigid_body_velocity(m.vn_m_s, m.ve_m_s, hdg, rot, roll, pitch, droll, dpitch, lever)
    u_true, v_true = levelled_velocity(v_ref[:, 0], v_ref[:, 1], hdg)
    np.testing.assert_allclose(u, u_true, atol=1e-10)
    np.testing.assert_allclose(v, v_true, atol=1e-10)
    for i in range(0, n, 37):  # the scalar (streaming) form is the same
        us, vs = rigid_body_velocity_scalar(float(m.vn_m_s[i]), float(m.ve_m_s[i]), hdg[i],
                                            rot[i], roll[i], pitch[i], droll[i], dpitch[i],
                                            (7.0, -2.5, -11.0))
        assert (us, vs) == pytest.approx((u[i], v[i]), abs=1e-10)


def test_full_lever_arm_reduces_to_eq3_without_roll_and_pitch() -> None:
    args = (3.0, 1.0, 40.0, 1.7)
    lever = [9.0, 1.5, -12.0]
    u3, v3 = eq3_velocity(*args, lever)
    uf, vf = rigid_body_velocity(*args, 0.0, 0.0, 0.0, 0.0, lever)
    assert (float(uf), float(vf)) == pytest.approx((float(u3), float(v3)), abs=1e-12)


# -- heave ----------------------------------------------------------------------------------------


def test_heave_transfer_hand_computed_and_against_simulator() -> None:
    # MRU 10 m forward, bow 1 deg up: the MRU sits 10 sin(1 deg) higher, so its heave (down)
    # reads 0.1745 m less than the reference point's
    h = heave_to_reference(-0.1745240644, 0.0, 1.0, [10.0, 0.0, 0.0])
    assert float(h) == pytest.approx(0.0, abs=1e-9)
    # roll 2 deg stbd down, MRU 3 m to starboard and 1 m below: (R r)_z - r_z
    rz = math.cos(0) * math.sin(math.radians(2)) * 3 + math.cos(math.radians(2)) * 1.0 - 1.0
    assert float(heave_to_reference(0.5 + rz, 2.0, 0.0, [0.0, 3.0, 1.0])) == \
        pytest.approx(0.5, abs=1e-12)
    rng = np.random.default_rng(2)
    heave, roll, pitch = rng.normal(0, 1, 50), rng.normal(0, 5, 50), rng.normal(0, 3, 50)
    lever = [-6.0, 2.0, -3.0]
    m = sensor_motion(lever, heave_m=heave, roll_deg=roll, pitch_deg=pitch, heading_deg=33.0)
    np.testing.assert_allclose(heave_to_reference(m.heave_m, roll, pitch, lever), heave,
                               atol=1e-12)


def test_attitude_rates_by_local_slope_have_no_lag() -> None:
    t = np.arange(0, 60, 0.02)  # 50 Hz
    w = 2 * math.pi / 8.5
    roll = 5.0 * np.sin(w * t)
    pitch = 2.0 * np.cos(w * t)
    tq = np.arange(5, 55, 0.2)
    dr, dp = attitude_rates(tq, t, roll, pitch, half_window_s=0.25)
    x = w * 0.25
    gain = 3 * (math.sin(x) - x * math.cos(x)) / x**3  # the documented gain
    np.testing.assert_allclose(dr, gain * 5 * w * np.cos(w * tq), atol=2e-3)
    np.testing.assert_allclose(dp, -gain * 2 * w * np.sin(w * tq), atol=2e-3)
    assert gain > 0.996


# -- eqs. 4 and 5 ----------------------------------------------------------------------------------


def test_eq5_hand_computed() -> None:
    # sigma_GPS 1 cm/s, heading 0.1 deg, ROT 0.05 deg/s, u 5 m/s, v 0.5 m/s, X 10 m, Y 2 m:
    # su^2 = 1e-4 + 0.25 * 3.0462e-6 + 4 * 7.6154e-7 = 1.03807e-4 -> 0.0101886
    # sv^2 = 1e-4 + 25 * 3.0462e-6 + 100 * 7.6154e-7 = 2.52308e-4 -> 0.0158842
    su, sv = eq5_sigma(5.0, 0.5, 10.0, 2.0, 0.01, math.radians(0.1), math.radians(0.05))
    assert float(su) == pytest.approx(0.0101886, abs=2e-7)
    assert float(sv) == pytest.approx(0.0158842, abs=2e-7)
    # the published budget is eq. 5 when there is no delay uncertainty and no roll/pitch
    s = SensorSigmas(0.01, 0.1, 0.05, 0.02)
    bu, bv = velocity_sigma(5.0, 0.5, [10.0, 2.0, -12.0], s, full_lever_arm=False)
    assert (float(bu), float(bv)) == pytest.approx((float(su), float(sv)), abs=1e-12)


def test_budget_with_delay_uncertainty_and_attitude_rates_hand_computed() -> None:
    s = SensorSigmas(0.01, 0.1, 0.05, 0.02)
    d = math.pi / 180
    # r = 2 deg/s, r' = 0.4 deg/s^2, sigma_delay 0.05 s, antenna (10, 2, -12)
    sth2 = (0.1 * d) ** 2 + (2 * d * 0.05) ** 2
    sr2 = (0.05 * d) ** 2 + (0.4 * d * 0.05) ** 2
    sa2 = (0.02 * d) ** 2
    su = math.sqrt(1e-4 + 0.25 * sth2 + 4 * sr2 + 144 * sa2)
    sv = math.sqrt(1e-4 + 25 * sth2 + 100 * sr2 + 144 * sa2)
    bu, bv = velocity_sigma(5.0, 0.5, [10.0, 2.0, -12.0], s, rot_deg_s=2.0,
                            rot_accel_deg_s2=0.4, sigma_delay_s=0.05)
    assert (float(bu), float(bv)) == pytest.approx((su, sv), rel=1e-12)
    # by hand: sth2 = 3.046e-6 + 3.046e-6, sr2 = 7.615e-7 + 1.218e-7, sa2 = 1.218e-7
    # sv^2 = 1e-4 + 1.523e-4 + 8.833e-5 + 1.754e-5 = 3.582e-4 -> 1.893 cm/s
    assert float(bv) == pytest.approx(0.018926, abs=1e-5)


def test_eq4_hand_computed_and_against_eq3() -> None:
    # u 5, v 0.5, X 10, Y 2, r 0.02 rad/s; heading error 1 mrad, ROT error 0.5 mrad/s,
    # compass 0.3 s late uncorrected (dt = -0.3), r' = 0.001 rad/s^2, GPS errors (0.01, -0.02):
    # dth = 0.001 - 0.006 = -0.005; dr = 0.0005 - 0.0003 = 0.0002
    # du = 0.01 + 0.5 (-0.005) + 2 (0.0002) = 0.0079
    # dv = -0.02 - 5 (-0.005) - 10 (0.0002) = 0.003
    du, dv = eq4_deviation(0.01, -0.02, 5.0, 0.5, 10.0, 2.0, 0.02, 0.001, 0.0005, -0.3, 0.001)
    assert (float(du), float(dv)) == pytest.approx((0.0079, 0.003), abs=1e-12)
    # eq. 4 is the linearisation of eq. 3: perturb eq. 3's inputs and compare. Its u, v are
    # SOG cos/sin(COG - theta), the antenna's levelled velocity (the reference point's
    # differs by r Y, r X)
    hdg, r = 30.0, 0.02
    lever = [10.0, 2.0, 0.0]
    # antenna velocity whose eq. 3 output is (5, 0.5)
    ua, va = 5.0 - r * 2.0, 0.5 + r * 10.0
    h = math.radians(hdg)
    vn, ve = ua * math.cos(h) - va * math.sin(h), ua * math.sin(h) + va * math.cos(h)
    dth, dr = 1e-5, 2e-6
    u0, v0 = eq3_velocity(vn, ve, hdg, math.degrees(r), lever)
    u1, v1 = eq3_velocity(vn, ve, hdg + math.degrees(dth), math.degrees(r + dr), lever)
    du, dv = eq4_deviation(0.0, 0.0, ua, va, 10.0, 2.0, r, dth, dr)
    assert float(u1 - u0) == pytest.approx(float(du), rel=1e-3)
    assert float(v1 - v0) == pytest.approx(float(dv), rel=1e-3)


def test_vertical_offset_of_a_rolling_antenna() -> None:
    # 5 m to starboard, rolling starboard-down at 10 deg/s: it moves down at 5 * 0.1745 m/s
    from gateway.sync.leverarm import rotation_offset_levelled, rotation_offset_levelled_scalar

    w = rotation_offset_levelled_scalar(0.0, 0.0, 10.0, 0.0, 0.0, (0.0, 5.0, 0.0))[2]
    assert w == pytest.approx(5.0 * math.radians(10.0))
    # bow up at 2 deg/s, 20 m forward: the bow rises (negative down)
    assert rotation_offset_levelled_scalar(0.0, 0.0, 0.0, 2.0, 0.0, (20.0, 0.0, 0.0))[2] == \
        pytest.approx(-20.0 * math.radians(2.0))
    # the scalar form agrees with the array form at an arbitrary attitude
    args = (3.0, -2.0, 1.5, -0.7, 2.5)
    lx, ly, lz = rotation_offset_levelled((6.0, 1.5, -10.0), *args)
    got = rotation_offset_levelled_scalar(*args, (6.0, 1.5, -10.0))
    assert got == pytest.approx((float(lx), float(ly), float(lz)), abs=1e-12)
