"""Simulated transits with known truth for the synchroniser's tests and benchmark.

A fixture of the simulator, not of the product (it was ``gateway.sync.simulate``): it drives the
product from outside (the synchroniser's samples, the offline simulator, replay and the
processing chain), so it lives above them, where nothing of the product imports it.

The physics is :mod:`gateway.sim.vessel` (track, turns, current, first-order motions, rigid-body
kinematics of sensors at lever arms); this module only samples it the way the devices would and
adds what devices add: white noise, the latencies (the configured part, and the compass's unknown
extra delay), and a millisecond or two of receive-time jitter. No wire and no drivers: the
:class:`~gateway.samples.Sample` objects are built directly, stamped the way
:mod:`gateway.pipeline` stamps them (``t_valid = t_rx_utc - configured latency``).

Truth is returned on the GPS epochs (the reference point's u, v on the heading axes, heading, rate
of turn) and on the MRU samples (heave, roll, pitch at the reference point).

The full pipeline (:func:`run_pipeline`) is the other end: a :mod:`gateway.sim` scenario's devices
on the wire (:func:`gateway.sim.offline.write_recording`: encoders, line timing, latencies, the
compass's delay), the real drivers and stamping, then :func:`gateway.replay.replay` with the
processing chain, scored against the recording's ``/truth`` topics. :func:`shortened_demo` is the
demo scenario's ship, devices and current in a 12-minute transit with alternating turns.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gateway.config import GatewayConfig, parse_config
from gateway.samples import DeviceTime, Heading, Motion, Payload, Sample, Velocity
from gateway.sim.rao_model import research_vessel_table
from gateway.sim.sea import Sea, WaveSystem
from gateway.sim.vessel import HeadingSchedule, Vessel

if TYPE_CHECKING:
    from gateway.sim.scenario import Scenario

__all__ = ["PipelineFigures", "Transit", "TransitCase", "run_pipeline", "shortened_demo",
           "simulate_transit"]

FloatArray = NDArray[np.float64]

#: UTC of the simulation's t = 0 (2026-05-28), and the monotonic clock's reading then.
UTC0_NS = 1_780_000_000 * 1_000_000_000
MONO0_NS = 5_000 * 1_000_000_000


@dataclass(frozen=True)
class TransitCase:
    """One simulated transit: the ship, the sea, the sensors and their timing.

    Times in seconds. ``turns`` are :class:`~gateway.sim.vessel.HeadingSchedule` targets
    ``(time, heading)``, the first being the initial heading.
    """

    name: str = "transit"
    duration_s: float = 1200.0
    speed_m_s: float = 5.0
    turns: Sequence[tuple[float, float]] = ((0.0, 30.0), (200.0, 100.0), (500.0, 40.0),
                                            (800.0, 150.0))
    turn_rate_deg_s: float = 1.5
    current_speed_m_s: float = 0.5
    current_dir_to_deg: float = 120.0
    hs_m: float = 1.5
    tp_s: float = 8.5
    wave_dir_to_deg: float = 0.0
    n_components: int = 120
    seed: int = 1
    delay_s: float = 0.3
    gps_lever_arm: tuple[float, float, float] = (8.0, 2.0, -12.0)
    mru_lever_arm: tuple[float, float, float] = (2.0, 0.0, -1.0)
    gps_hz: float = 5.0
    gyro_hz: float = 20.0
    mru_hz: float = 50.0
    gps_noise_m_s: float = 0.01
    heading_noise_deg: float = 0.1
    rot_noise_deg_s: float = 0.05
    attitude_noise_deg: float = 0.01
    attitude_rate_noise_deg_s: float = 0.02
    heave_noise_m: float = 0.01
    mru_sends_rates: bool = True
    gps_latency_s: float = 0.08
    gyro_latency_s: float = 0.02
    mru_latency_s: float = 0.005
    jitter_s: float = 0.002
    gps_time_messages: bool = True


@dataclass(frozen=True, eq=False)
class Transit:
    """The sampled transit: device-side arrays, truth, and the :class:`Sample` stream."""

    case: TransitCase
    # GPS epochs
    gps_t_true_s: FloatArray
    gps_t_valid_s: FloatArray
    gps_vn_m_s: FloatArray
    gps_ve_m_s: FloatArray
    true_u_m_s: FloatArray
    true_v_m_s: FloatArray
    true_heading_deg: FloatArray
    true_rot_deg_s: FloatArray
    # compass
    gyro_t_valid_s: FloatArray
    gyro_heading_deg: FloatArray
    gyro_rot_deg_s: FloatArray
    # MRU
    mru_t_valid_s: FloatArray
    mru_roll_deg: FloatArray
    mru_pitch_deg: FloatArray
    mru_roll_rate_deg_s: FloatArray
    mru_pitch_rate_deg_s: FloatArray
    mru_heave_m: FloatArray
    true_heave_ref_m: FloatArray
    true_roll_deg: FloatArray
    true_pitch_deg: FloatArray
    samples: list[Sample] = field(repr=False)

    def config(self, gps_compass_delay: float | str = "auto") -> GatewayConfig:
        """A gateway config naming the three sensors with this transit's lever arms/latencies."""
        c = self.case
        delay = f'"{gps_compass_delay}"' if isinstance(gps_compass_delay, str) \
            else repr(float(gps_compass_delay))
        text = f"""
[[sensors]]
name = "mru"
driver = "nmea0183"
port = "socket://127.0.0.1:1"
lever_arm = {list(c.mru_lever_arm)}
latency = {c.mru_latency_s}

[[sensors]]
name = "gyro"
driver = "nmea0183"
port = "socket://127.0.0.1:2"
latency = {c.gyro_latency_s}

[[sensors]]
name = "gps"
driver = "nmea0183"
port = "socket://127.0.0.1:3"
lever_arm = {list(c.gps_lever_arm)}
latency = {c.gps_latency_s}

[sync]
heading = "gyro"
velocity = "gps"
motion = "mru"
gps_compass_delay = {delay}
"""
        return parse_config(text, "<simulated transit>")


def _grid(duration_s: float, hz: float) -> FloatArray:
    return np.arange(0.0, duration_s, 1.0 / hz)


def _jitter(rng: np.random.Generator, n: int, s: float) -> FloatArray:
    return np.abs(rng.normal(0.0, s, n)) if s > 0 else np.zeros(n)


def _ns(t_s: FloatArray) -> NDArray[np.int64]:
    return np.round(t_s * 1e9).astype(np.int64)


def simulate_transit(case: TransitCase) -> Transit:
    """Sample ``case``: see the module docstring."""
    rng = np.random.default_rng(np.random.SeedSequence([case.seed, 20260528]))
    rao = research_vessel_table()
    sched = HeadingSchedule(list(case.turns), rate_deg_s=case.turn_rate_deg_s,
                            accel_deg_s2=max(0.2, case.turn_rate_deg_s / 5.0))
    vessel = Vessel(rao, heading=sched, speed_m_s=case.speed_m_s,
                    current_speed_m_s=case.current_speed_m_s,
                    current_dir_to_deg=case.current_dir_to_deg)
    sea = Sea(WaveSystem("jonswap", hs_m=case.hs_m, tp_s=case.tp_s,
                         dir_to_deg=case.wave_dir_to_deg),
              seed=case.seed, n_components=case.n_components)

    # MRU grid; the GPS epochs are simulated on their own grid
    t_mru = _grid(case.duration_s, case.mru_hz)
    m = vessel.motion(sea, t_mru)
    t_gps = _grid(case.duration_s, case.gps_hz)
    g = vessel.motion(sea, t_gps)
    ant = g.sensor_motion(case.gps_lever_arm)
    h = np.radians(g.heading_deg)
    true_u = g.vn_m_s * np.cos(h) + g.ve_m_s * np.sin(h)
    true_v = -g.vn_m_s * np.sin(h) + g.ve_m_s * np.cos(h)
    n_g = t_gps.size
    vn = ant.vn_m_s + rng.normal(0.0, case.gps_noise_m_s, n_g)
    ve = ant.ve_m_s + rng.normal(0.0, case.gps_noise_m_s, n_g)
    gps_rx = t_gps + case.gps_latency_s + _jitter(rng, n_g, case.jitter_s)

    t_gyro = _grid(case.duration_s, case.gyro_hz)
    n_c = t_gyro.size
    hdg = np.mod(vessel.heading_deg(t_gyro) + rng.normal(0.0, case.heading_noise_deg, n_c), 360.0)
    rot = vessel.rot_deg_s(t_gyro) + rng.normal(0.0, case.rot_noise_deg_s, n_c)
    gyro_rx = t_gyro + case.gyro_latency_s + case.delay_s + _jitter(rng, n_c, case.jitter_s)

    n_m = t_mru.size
    mru_at = m.sensor_motion(case.mru_lever_arm)
    an, rn = case.attitude_noise_deg, case.attitude_rate_noise_deg_s
    roll = m.roll_deg + rng.normal(0.0, an, n_m)
    pitch = m.pitch_deg + rng.normal(0.0, an, n_m)
    droll = m.roll_rate_deg_s + rng.normal(0.0, rn, n_m)
    dpitch = m.pitch_rate_deg_s + rng.normal(0.0, rn, n_m)
    heave = mru_at.heave_m + rng.normal(0.0, case.heave_noise_m, n_m)
    mru_rx = t_mru + case.mru_latency_s + _jitter(rng, n_m, case.jitter_s)

    # receive order; within a sensor the order is the measurement order (jitter << interval)
    events: list[tuple[float, int, Sample]] = []

    def stamp(sensor: str, rx_s: float, latency_s: float, payload: Payload) -> Sample:
        rx_ns = round(rx_s * 1e9)
        utc = UTC0_NS + rx_ns
        return Sample(sensor, MONO0_NS + rx_ns, utc, utc - round(latency_s * 1e9), payload)

    for i in range(n_g):
        events.append((gps_rx[i], 0, stamp("gps", gps_rx[i], case.gps_latency_s,
                                             Velocity(sog_m_s=math.hypot(vn[i], ve[i]),
                                                      cog_deg=math.degrees(
                                                          math.atan2(ve[i], vn[i])) % 360.0,
                                                      vn_m_s=float(vn[i]),
                                                      ve_m_s=float(ve[i])))))
        if case.gps_time_messages and i % round(case.gps_hz) == 0:
            # an RMC a few ms after the velocity, carrying the epoch's GPS time
            rx = gps_rx[i] + 0.004
            events.append((rx, 1, stamp("gps", rx, case.gps_latency_s,
                                        DeviceTime(UTC0_NS + round(t_gps[i] * 1e9)))))
    for i in range(n_c):
        events.append((gyro_rx[i], 2, stamp("gyro", gyro_rx[i], case.gyro_latency_s,
                                              Heading(heading_deg=float(hdg[i]),
                                                      rot_deg_s=float(rot[i])))))
    for i in range(n_m):
        rates = case.mru_sends_rates
        events.append((mru_rx[i], 3, stamp("mru", mru_rx[i], case.mru_latency_s, Motion(
            heave_m=float(heave[i]), roll_deg=float(roll[i]), pitch_deg=float(pitch[i]),
            roll_rate_deg_s=float(droll[i]) if rates else None,
            pitch_rate_deg_s=float(dpitch[i]) if rates else None))))
    events.sort(key=lambda e: (e[0], e[1]))

    def valid(rx: FloatArray, lat: float) -> FloatArray:
        return np.asarray((_ns(rx) - round(lat * 1e9)) / 1e9, dtype=np.float64)

    return Transit(
        case=case,
        gps_t_true_s=t_gps, gps_t_valid_s=valid(gps_rx, case.gps_latency_s),
        gps_vn_m_s=vn, gps_ve_m_s=ve, true_u_m_s=true_u, true_v_m_s=true_v,
        true_heading_deg=g.heading_deg, true_rot_deg_s=g.rot_deg_s,
        gyro_t_valid_s=valid(gyro_rx, case.gyro_latency_s), gyro_heading_deg=hdg,
        gyro_rot_deg_s=rot,
        mru_t_valid_s=valid(mru_rx, case.mru_latency_s), mru_roll_deg=roll, mru_pitch_deg=pitch,
        mru_roll_rate_deg_s=droll, mru_pitch_rate_deg_s=dpitch, mru_heave_m=heave,
        true_heave_ref_m=m.heave_m, true_roll_deg=m.roll_deg, true_pitch_deg=m.pitch_deg,
        samples=[e[2] for e in events],
    )


# ---------------------------------------------------------------------------------------------
# The full pipeline
# ---------------------------------------------------------------------------------------------

#: The transit of :func:`shortened_demo`: (time s, heading deg), turns to port and to starboard.
SHORT_DEMO_TURNS: tuple[tuple[float, float], ...] = ((0.0, 30.0), (120.0, 120.0), (330.0, 30.0),
                                                    (540.0, 120.0))


def shortened_demo(duration_s: float = 720.0, hs_scale: float = 0.25,
                   turns: Sequence[tuple[float, float]] = SHORT_DEMO_TURNS) -> Scenario:
    """The demo scenario (:func:`gateway.sim.scenario.demo_scenario`) cut to a short transit.

    Everything the timing depends on is the demo's: devices, formats, rates, baud rates, lever
    arms, latencies, the gyro's delay, noise, the current, rate of turn, seed. Changed: under way
    at the demo's 5 m/s from t = 0 (no station keeping), the heading schedule ``turns``, the
    duration, and every wave system's Hs times ``hs_scale``. The sea is scaled down because the
    delay estimator's spread on the demo's full sea is wave-limited (low-frequency sway from the
    wind sea's short waves at near-zero encounter frequency: +-0.04 s over three turns, the
    ``sigma_s`` it publishes) and a regression test of the timing conventions must not depend on
    one sea realisation; at a quarter of the Hs the roll at the mast and the wave sway are still
    there.
    """
    from gateway.sim.scenario import HeadingPoint, demo_scenario

    base = demo_scenario()
    speed = base.vessel.speed_m_s
    cruise = speed if isinstance(speed, float) else max(v for _t, v in speed)
    vessel = dataclasses.replace(base.vessel, speed_m_s=float(cruise),
                                 heading=tuple(HeadingPoint(float(t), float(h)) for t, h in turns))
    sea = tuple(dataclasses.replace(w, hs_m=w.hs_m * hs_scale) for w in base.sea)
    return dataclasses.replace(base, vessel=vessel, sea=sea, duration_s=float(duration_s))


@dataclass(frozen=True)
class PipelineFigures:
    """What the full pipeline published for a scenario, against its truth.

    ``delay_s``, ``sigma_s``, ``status``: the last ``/nav/gps_compass_delay``; ``truth_delay_s``
    the ``/truth/delay`` ``gps_compass_delay_s``; ``u_rms_m_s``, ``v_rms_m_s``: RMS of
    ``/nav/body_velocity`` u, v minus ``/truth/vessel`` u, v at the same times (publish time =
    measurement time, truth interpolated); ``epochs`` the number of body-velocity messages.
    """

    scenario: str
    duration_s: float
    delay_s: float
    sigma_s: float
    status: str
    truth_delay_s: float
    u_rms_m_s: float
    v_rms_m_s: float
    epochs: int
    run_s: float

    @property
    def delay_error_s(self) -> float:
        return self.delay_s - self.truth_delay_s


def run_pipeline(scenario: Scenario, duration_s: float | None = None,
                 workdir: str | Path | None = None) -> PipelineFigures:
    """Write ``scenario`` offline, replay it through the drivers and the processing chain, and
    score the published delay and body velocity against the truth topics."""
    import time

    from gateway.api import open_recording
    from gateway.processing import processors_for
    from gateway.replay import replay
    from gateway.sim.offline import write_recording
    from gateway.sim.runner import gateway_config_text
    from gateway.sim.scenario import DEFAULT_RUN_DIR

    t0 = time.perf_counter()
    dur = float(duration_s if duration_s is not None else scenario.duration_s or 1800.0)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        rec, out = Path(tmp) / "sim.mcap", Path(tmp) / "replay.mcap"
        cfg = gateway_config_text(scenario, DEFAULT_RUN_DIR, tmp)
        write_recording(scenario, cfg, rec, dur, run_dir=DEFAULT_RUN_DIR, decoded=False,
                        status_interval_s=0.0)
        replay([rec], out, processors_factory=processors_for, progress=False)
        r = open_recording(out)
        dl = r.arrays("/nav/gps_compass_delay")
        truth = r.arrays("/truth/delay")
        bv = r.arrays("/nav/body_velocity")
        tv = r.arrays("/truth/vessel")
    tt = np.asarray(tv["log_time_ns"], dtype=np.float64)
    tb = np.asarray(bv["publish_time_ns"], dtype=np.float64)
    eu = np.asarray(bv["u_m_s"], dtype=np.float64) - np.interp(tb, tt, tv["u_m_s"])
    ev = np.asarray(bv["v_m_s"], dtype=np.float64) - np.interp(tb, tt, tv["v_m_s"])

    def rms(x: FloatArray) -> float:
        x = x[np.isfinite(x)]
        return float(np.sqrt(np.mean(x * x))) if x.size else math.nan

    last = len(dl["delay_s"]) - 1
    return PipelineFigures(
        scenario=scenario.name, duration_s=dur,
        delay_s=float(dl["delay_s"][last]) if last >= 0 else math.nan,
        sigma_s=float(dl["sigma_s"][last]) if last >= 0 else math.nan,
        status=str(dl["status"][last]) if last >= 0 else "none",
        truth_delay_s=float(truth["gps_compass_delay_s"][0]),
        u_rms_m_s=rms(eu), v_rms_m_s=rms(ev), epochs=int(tb.size),
        run_s=time.perf_counter() - t0)
