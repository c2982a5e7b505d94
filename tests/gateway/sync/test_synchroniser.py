"""The streaming Synchroniser on interleaved Sample streams built from the simulator's physics."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pytest

from gateway.config import parse_config
from gateway.processing import sync_from_config
from gateway.samples import Heading, Motion, Sample, Velocity
from gateway.sim.transits import UTC0_NS, Transit
from gateway.sync import (
    BodyVelocity,
    GpsCompassDelay,
    MotionRef,
    Synchroniser,
    SyncOutput,
    SyncParams,
    SyncSensors,
    TimeOffset,
    body_velocity_batch,
)


def _run(sync: Synchroniser, samples: Sequence[Sample], chunk: int = 37) -> list[SyncOutput]:
    out: list[SyncOutput] = []
    for i in range(0, len(samples), chunk):
        out += sync.update(samples[i : i + chunk])
    return out


def _errors(tr: Transit, bv: list[BodyVelocity]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t_ns = np.round(tr.gps_t_valid_s * 1e9).astype(np.int64) + UTC0_NS
    idx = np.searchsorted(t_ns, [o.t_valid_ns for o in bv])
    assert np.all(t_ns[idx] == [o.t_valid_ns for o in bv])  # every output is an epoch
    eu = np.array([o.u_m_s for o in bv]) - tr.true_u_m_s[idx]
    ev = np.array([o.v_m_s for o in bv]) - tr.true_v_m_s[idx]
    return eu, ev, idx


@pytest.fixture(scope="module")
def online(turning: Transit) -> tuple[Synchroniser, list[SyncOutput], list[float]]:
    sync = sync_from_config(turning.config())
    outs: list[SyncOutput] = []
    lags: list[float] = []
    latest = -math.inf
    for s in turning.samples:  # one at a time, to measure the emission lag
        latest = max(latest, s.t_valid_ns / 1e9)
        new = sync.update([s])
        lags += [latest - o.t_valid_ns / 1e9 for o in new if isinstance(o, BodyVelocity)]
        outs += new
    return sync, outs, lags


def test_u_v_within_2_cm_s_and_delay_estimated(
        turning: Transit, online: tuple[Synchroniser, list[SyncOutput], list[float]]) -> None:
    sync, outs, _ = online
    bv = [o for o in outs if isinstance(o, BodyVelocity)]
    assert len(bv) >= turning.gps_t_valid_s.size - 12  # all but the last lag's worth
    assert all(o.full_lever_arm for o in bv)
    eu, ev, _ = _errors(turning, bv)
    assert np.sqrt(np.mean(eu**2)) < 0.02
    assert np.sqrt(np.mean(ev**2)) < 0.02
    dl = [o for o in outs if isinstance(o, GpsCompassDelay)]
    assert dl[-1].estimated and abs(dl[-1].delay_s - 0.3) < 0.02
    assert abs(sync.delay_s - 0.3) < 0.02
    # once estimated, the epochs carry the estimate and a budget of the right size
    late = [o for o in bv if o.t_valid_ns > dl[-1].t_valid_ns - 200 * 10**9]
    assert all(abs(o.delay_s - 0.3) < 0.03 for o in late)
    su = np.mean([o.sigma_u_m_s for o in bv])
    sv = np.mean([o.sigma_v_m_s for o in bv])
    assert 0.009 < su < 0.02 and 0.009 < sv < 0.025
    # (the raw eq. 3 on the same data is off by tens of cm/s: the roll at 12 m)
    b = body_velocity_batch(turning.gps_t_valid_s, turning.gps_vn_m_s, turning.gps_ve_m_s,
                            turning.gyro_t_valid_s, turning.gyro_heading_deg,
                            turning.case.gps_lever_arm, mode="eq3")
    assert np.sqrt(np.nanmean((b.v_m_s - turning.true_v_m_s) ** 2)) > 0.2


def test_emission_lag_is_small_and_state_bounded(
        online: tuple[Synchroniser, list[SyncOutput], list[float]]) -> None:
    sync, _, lags = online
    assert max(lags) < 0.3 + 0.5  # the compass delay plus a sample or two
    assert len(sync._pending) < 10
    assert len(sync._hdg) <= sync._hdg.capacity and sync._hdg.t[-1] - sync._hdg.t[0] < 80
    assert len(sync._att) <= sync._att.capacity
    assert sync.stats["out_of_order"] == 0 and sync.stats["dropped_pending_full"] == 0


def test_outputs_and_messages(
        online: tuple[Synchroniser, list[SyncOutput], list[float]], turning: Transit) -> None:
    _, outs, _ = online
    topics = {o.topic for o in outs}
    assert topics == {"/nav/body_velocity", "/nav/gps_compass_delay", "/nav/motion_ref",
                      "/nav/time_offset"}
    bv = next(o for o in outs if isinstance(o, BodyVelocity))
    msg = bv.to_message()
    assert {"u_m_s", "v_m_s", "sigma_u_m_s", "sigma_v_m_s", "heading_deg", "rot_deg_s",
            "delay_s"} <= set(msg)
    assert 0 <= msg["heading_deg"] < 360  # type: ignore[operator]
    dl = next(o for o in outs if isinstance(o, GpsCompassDelay))
    assert {"delay_s", "sigma_s", "observable", "status"} <= set(dl.to_message())
    with pytest.raises(AttributeError):
        bv.u_m_s = 0.0  # type: ignore[misc]
    # the GPS time offset: receive latency 0.08 s + 4 ms after the velocity, locked
    to = [o for o in outs if isinstance(o, TimeOffset)]
    assert to[-1].status == "locked" and to[-1].offset_s is not None
    assert to[-1].offset_s == pytest.approx(0.084 + 0.0016, abs=0.003)
    assert "offset_s" in to[-1].to_message()
    # motion at the reference point: heave moved from the MRU (2 m fwd, 1 m up) within noise
    mr = [o for o in outs if isinstance(o, MotionRef)]
    assert len(mr) == turning.mru_t_valid_s.size
    heave = np.array([o.heave_m for o in mr], dtype=float)
    roll = np.array([o.roll_deg for o in mr])
    assert np.sqrt(np.mean((heave - turning.true_heave_ref_m) ** 2)) < 0.015
    assert np.sqrt(np.mean((roll - turning.true_roll_deg) ** 2)) < 0.02
    assert mr[0].t_valid_ns == round(turning.mru_t_valid_s[0] * 1e9) + UTC0_NS


def test_bursty_compass_delivery_gives_the_same_velocities(
        turning: Transit, online: tuple[Synchroniser, list[SyncOutput], list[float]]) -> None:
    # the gyro's samples held back and delivered ten at a time (a buffering USB adapter)
    samples = turning.samples[: len(turning.samples) // 3]
    out: list[Sample] = []
    held: list[Sample] = []
    for s in samples:
        if s.sensor == "gyro":
            held.append(s)
            if len(held) == 10:
                out += held
                held = []
        else:
            out.append(s)
    bursty = _run(sync_from_config(turning.config()), out)
    ref = [o for o in online[1] if isinstance(o, BodyVelocity)]
    got = [o for o in bursty if isinstance(o, BodyVelocity)]
    by_t = {o.t_valid_ns: o for o in ref}
    assert len(got) > 1000
    for o in got:
        assert o.u_m_s == pytest.approx(by_t[o.t_valid_ns].u_m_s, abs=1e-9)
        assert o.v_m_s == pytest.approx(by_t[o.t_valid_ns].v_m_s, abs=1e-9)


def test_later_sentences_of_an_epoch_are_the_same_epoch(
        turning: Transit, online: tuple[Synchroniser, list[SyncOutput], list[float]]) -> None:
    # a receiver sends RMC then VTG with the same velocity, the VTG 6.6 ms later on the line
    # (115200 baud): the epoch keeps its first sentence's stamp, the VTG is not a second epoch
    samples = turning.samples[: len(turning.samples) // 3]
    lag_ns = 6_597_222
    out: list[Sample] = []
    n_vel = 0
    for s in samples:
        out.append(s)
        if s.sensor == "gps" and isinstance(s.payload, Velocity):
            n_vel += 1
            out.append(replace(s, t_rx_mono_ns=s.t_rx_mono_ns + lag_ns,
                               t_rx_utc_ns=s.t_rx_utc_ns + lag_ns,
                               t_valid_ns=s.t_valid_ns + lag_ns))
    out.sort(key=lambda s: s.t_rx_utc_ns)
    sync = sync_from_config(turning.config())
    got = [o for o in _run(sync, out) if isinstance(o, BodyVelocity)]
    assert sync.stats["same_epoch"] == n_vel
    by_t = {o.t_valid_ns: o for o in online[1] if isinstance(o, BodyVelocity)}
    assert len(got) > 1000
    for o in got:
        assert o.u_m_s == pytest.approx(by_t[o.t_valid_ns].u_m_s, abs=1e-9)
    # an explicit merge window, and one from the sensor's expected interval
    sensors = sync_from_config(turning.config()).sensors
    assert Synchroniser(SyncParams(epoch_merge_s=0.001), sensors).epoch_merge_s == 0.001
    text = turning.config().text.replace("latency = 0.08",
                                         "latency = 0.08\nexpected_interval = 0.2")
    assert sync_from_config(parse_config(text, "<t>")).epoch_merge_s == pytest.approx(0.1)


def test_fixed_delay_from_config(turning: Transit) -> None:
    sync = sync_from_config(turning.config(gps_compass_delay=0.3))
    outs = _run(sync, turning.samples[: len(turning.samples) // 3])
    dl = [o for o in outs if isinstance(o, GpsCompassDelay)]
    assert dl and all(o.status == "fixed" and o.delay_s == 0.3 for o in dl)
    bv = [o for o in outs if isinstance(o, BodyVelocity)]
    assert all(o.delay_s == 0.3 for o in bv)
    _, ev, _ = _errors(turning, bv)
    assert np.sqrt(np.mean(ev**2)) < 0.02


def test_no_rate_sentences_and_a_silent_mru(turning: Transit) -> None:
    # the compass sends heading only (HDT) and the MRU stops after 100 s: the rate of turn comes
    # from the heading, and epochs are still emitted (eq. 3, flagged) after the bounded wait
    t_stop = UTC0_NS + 100 * 10**9
    samples: list[Sample] = []
    for s in turning.samples[: len(turning.samples) // 4]:
        if s.sensor == "gyro" and isinstance(s.payload, Heading):
            s = replace(s, payload=Heading(heading_deg=s.payload.heading_deg))
        if s.sensor == "mru" and s.t_valid_ns > t_stop:
            continue
        samples.append(s)
    sync = sync_from_config(turning.config(gps_compass_delay=0.3))
    bv = [o for o in _run(sync, samples) if isinstance(o, BodyVelocity)]
    early = [o for o in bv if o.t_valid_ns < t_stop - 10**9]
    late = [o for o in bv if o.t_valid_ns > t_stop + 3 * 10**9]
    assert early and all(o.full_lever_arm for o in early)
    assert late and not any(o.full_lever_arm for o in late)
    _, ev, _ = _errors(turning, early)
    assert np.sqrt(np.mean(ev**2)) < 0.025
    assert sync.stats["yaw_only"] >= len(late)


def test_mru_without_rates_uses_differenced_attitude(turning: Transit) -> None:
    samples = []
    for s in turning.samples[: len(turning.samples) // 4]:
        if s.sensor == "mru" and isinstance(s.payload, Motion):
            s = replace(s, payload=replace(s.payload, roll_rate_deg_s=None,
                                           pitch_rate_deg_s=None))
        samples.append(s)
    sync = sync_from_config(turning.config(gps_compass_delay=0.3))
    bv = [o for o in _run(sync, samples) if isinstance(o, BodyVelocity)]
    assert all(o.full_lever_arm for o in bv)
    eu, ev, _ = _errors(turning, bv)
    assert np.sqrt(np.mean(eu**2)) < 0.02 and np.sqrt(np.mean(ev**2)) < 0.025


def test_reset_forgets_everything(turning: Transit) -> None:
    sync = sync_from_config(turning.config())
    first = _run(sync, turning.samples[:3000])
    sync.reset()
    assert sync.stats["epochs"] == 0 and not sync._pending and len(sync._hdg) == 0
    again = _run(sync, turning.samples[:3000])
    assert [o.to_message() for o in again] == [o.to_message() for o in first]


def test_gps_vertical_velocity_is_moved_to_the_reference_point(turning: Transit) -> None:
    # the receiver also sends vd (a steady 0.3 m/s sink, as if the antenna's vertical were
    # nothing but that): the gateway removes what the hull's rotation adds at the antenna, 12 m
    # up and 6 m forward, so the reference point's vertical scatters about 0.3 m/s by the
    # rolling and pitching of the antenna, and averages to it
    samples = [replace(s, payload=replace(s.payload, vd_m_s=0.3))
               if isinstance(s.payload, Velocity) else s
               for s in turning.samples[: len(turning.samples) // 3]]
    bv = [o for o in _run(sync_from_config(turning.config()), samples)
          if isinstance(o, BodyVelocity)]
    assert len(bv) > 1000
    assert {o.vertical_source for o in bv} == {"gps"}
    w = np.array([o.w_down_m_s for o in bv])
    assert abs(float(np.mean(w)) - 0.3) < 0.01
    assert float(np.std(w)) > 0.01  # the rotation was removed, not ignored
    msg = bv[0].to_message()
    assert msg["vertical_source"] == "gps" and isinstance(msg["w_down_m_s"], float)


def test_built_from_its_own_parameters_as_from_the_config(turning: Transit) -> None:
    # the synchroniser takes its parameters and sensors, not the config: the adapter passes the
    # config's names, lever arms and fixed delay, and a hand-built SyncSensors gives the same
    cfg = turning.config(gps_compass_delay=0.3)
    sensors = SyncSensors(heading="gyro", velocity="gps", motion="mru",
                          gps_lever_arm_m=turning.case.gps_lever_arm,
                          mru_lever_arm_m=turning.case.mru_lever_arm, gps_compass_delay_s=0.3)
    assert sync_from_config(cfg).sensors == sensors
    assert sync_from_config(turning.config()).sensors == replace(sensors,
                                                                 gps_compass_delay_s=None)
    samples = turning.samples[:3000]
    by_hand = _run(Synchroniser(SyncParams(), sensors), samples)
    assert by_hand
    assert [o.to_message() for o in by_hand] == \
        [o.to_message() for o in _run(sync_from_config(cfg), samples)]
    # sensors without lever arms or an expected interval: zero arms, the default merge window
    lone = Synchroniser(SyncParams(), SyncSensors(heading="gyro", velocity="gps"))
    assert lone.gps_lever == (0.0, 0.0, 0.0) and lone.epoch_merge_s == 0.02


def test_update_one_is_update_of_one_sample(
        turning: Transit, online: tuple[Synchroniser, list[SyncOutput], list[float]]) -> None:
    """update_one (the processing's, one sample at a time) gives what update([s]) gives."""
    _, outs, _ = online
    sync = sync_from_config(turning.config())
    got: list[SyncOutput] = []
    for s in turning.samples:
        got += sync.update_one(s)
    assert got == outs and len(got) > 100
