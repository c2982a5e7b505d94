"""The synchroniser: samples of the heading, velocity and motion sensors in, reference-point
velocity, its error budget, the GPS-compass delay, reference-point motion and the GPS time offset
out.

Streaming (:class:`Synchroniser`)
---------------------------------
Samples arrive in receive order, interleaved across sensors (GPS at 5 Hz, gyro 10-50 Hz, MRU
10-100 Hz). Each goes into a bounded history of its stream on the time axis of ``t_valid_ns``
(receive time less the configured latency, as :mod:`gateway.pipeline` stamps it). A velocity
epoch waits in a bounded queue until the compass (read ``delay`` later than the epoch, since its
data are ``delay`` older than their stamps) and the MRU have data on both sides of it, or until
``max_lag_s`` of newer data have arrived, whichever is first; then it is emitted once:

- heading (unwrapped through 360) and rate of turn interpolated to the epoch, the rate from the
  heading's local slope when the compass sends none;
- roll, pitch and their rates interpolated to the epoch, the rates by local slopes of the attitude
  when the MRU sends none (:mod:`gateway.sync.leverarm`);
- (u, v) at the reference point with the full rigid-body lever arm (eq. 3 if no attitude), and
  (sigma_u, sigma_v) from :func:`gateway.sync.budget.velocity_sigma` including the delay's
  standard error;
- the epoch is handed to the :class:`~gateway.sync.delay.DelayEstimator` (no fixed delay given:
  ``gps_compass_delay = "auto"``), which publishes ``/nav/gps_compass_delay`` every
  ``lowpass_s / 2`` (30 s).

Every MRU sample with roll and pitch gives ``/nav/motion_ref`` (heave moved to the reference point);
every GPS time message (``DeviceTime`` with ``is_utc`` from the velocity sensor) updates the
:class:`gateway.clock.GpsTimeOffset` and gives ``/nav/time_offset``.

Times: nothing here converts clocks. The synchroniser measures seconds from its first sample's
``t_valid_ns`` (same clock, another origin); measurement times with the estimated delay removed
come from :func:`gateway.clock.measurement_ns`.

What it is told
---------------
Its tuning (:class:`~gateway.sync.params.SyncParams`) and what it needs of its sensors
(:class:`~gateway.sync.params.SyncSensors`: names, lever arms, a fixed delay or none); nothing of
the config (``gateway.processing.sync_from_config`` builds both from one).

Batch (:func:`body_velocity_batch`, :func:`estimate_delay_batch`)
-----------------------------------------------------------------
The same computations on arrays, for replays and benchmarks: :mod:`gateway.sync.batch`,
re-exported here.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, TypeAlias

from drivers.base import fast_init
from gateway.clock import GpsOffset, GpsTimeOffset, measurement_ns
from gateway.samples import DeviceTime, Heading, Motion, Sample, Velocity
from gateway.sync.batch import BatchVelocity, body_velocity_batch, estimate_delay_batch
from gateway.sync.budget import velocity_sigma_scalar
from gateway.sync.delay import DelayEstimator, DelayState
from gateway.sync.interp import HeadingHistory, History
from gateway.sync.leverarm import heave_to_reference_scalar, rotation_offset_levelled_scalar
from gateway.sync.params import SyncParams, SyncSensors

__all__ = [
    "BatchVelocity",
    "BodyVelocity",
    "GpsCompassDelay",
    "MotionRef",
    "SyncOutput",
    "SyncParams",
    "SyncSensors",
    "Synchroniser",
    "TimeOffset",
    "body_velocity_batch",
    "estimate_delay_batch",
]

#: Velocity samples closer than this are one receiver epoch when the sensor has no
#: expected interval (SyncParams.epoch_merge_s).
_DEFAULT_EPOCH_MERGE_S = 0.02


def _r(x: float, nd: int = 6) -> float | None:
    return None if not math.isfinite(x) else round(x, nd)


# ---------------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class BodyVelocity:
    """Velocity over ground at the reference point on the heading axes, with its error budget."""

    topic: ClassVar[str] = "/nav/body_velocity"
    schema: ClassVar[str] = "gateway.BodyVelocity"
    t_valid_ns: int
    u_m_s: float
    v_m_s: float
    sigma_u_m_s: float
    sigma_v_m_s: float
    heading_deg: float
    rot_deg_s: float
    delay_s: float
    full_lever_arm: bool
    #: vertical velocity of the reference point, positive down (NaN: none): the GPS's own
    #: (``vd``, the rotation of the hull about the reference point removed) or else the rate
    #: of the MRU's heave at the reference point; the GPS-velocity estimator resolves the
    #: 180-degree ambiguity of a wave's direction with it
    w_down_m_s: float = math.nan
    vertical_source: str = ""  # "gps", "heave_rate" or "" (none)

    def to_message(self) -> dict[str, object]:
        return {"u_m_s": _r(self.u_m_s), "v_m_s": _r(self.v_m_s),
                "sigma_u_m_s": _r(self.sigma_u_m_s), "sigma_v_m_s": _r(self.sigma_v_m_s),
                "heading_deg": _r(self.heading_deg), "rot_deg_s": _r(self.rot_deg_s),
                "delay_s": _r(self.delay_s), "full_lever_arm": self.full_lever_arm,
                "w_down_m_s": _r(self.w_down_m_s), "vertical_source": self.vertical_source}


@dataclass(frozen=True, slots=True)
class GpsCompassDelay:
    """The GPS-compass delay: positive when the compass's data are older (the compass lags)."""

    topic: ClassVar[str] = "/nav/gps_compass_delay"
    schema: ClassVar[str] = "gateway.GpsCompassDelay"
    t_valid_ns: int
    delay_s: float
    sigma_s: float
    observable: bool
    status: str
    estimated: bool

    def to_message(self) -> dict[str, object]:
        return {"delay_s": _r(self.delay_s), "sigma_s": _r(self.sigma_s),
                "observable": self.observable, "status": self.status,
                "estimated": self.estimated}


@dataclass(frozen=True, slots=True)
class MotionRef:
    """Heave, roll and pitch at the reference point (the motion-RAO estimator's input)."""

    topic: ClassVar[str] = "/nav/motion_ref"
    schema: ClassVar[str] = "gateway.MotionRef"
    t_valid_ns: int
    heave_m: float | None
    roll_deg: float
    pitch_deg: float

    def to_message(self) -> dict[str, object]:
        msg: dict[str, object] = {"roll_deg": _r(self.roll_deg), "pitch_deg": _r(self.pitch_deg)}
        if self.heave_m is not None:
            msg["heave_m"] = _r(self.heave_m)
        return msg


@dataclass(frozen=True, slots=True)
class TimeOffset:
    """Host UTC minus GPS time (gpsd's TOFF), robustly tracked; ``verdict`` on the last message."""

    topic: ClassVar[str] = "/nav/time_offset"
    schema: ClassVar[str] = "gateway.TimeOffset"
    t_valid_ns: int
    offset_s: float | None
    jitter_s: float | None
    status: str
    verdict: str
    raw_offset_s: float
    n_used: int
    rejected: int

    @classmethod
    def from_state(cls, t_ns: int, st: GpsOffset) -> TimeOffset:
        return cls(t_ns, None if st.offset_ns is None else st.offset_ns / 1e9,
                   None if st.jitter_ns is None else st.jitter_ns / 1e9, st.status, st.verdict,
                   st.raw_offset_ns / 1e9, st.n_used, st.rejected)

    def to_message(self) -> dict[str, object]:
        msg: dict[str, object] = {"status": self.status, "verdict": self.verdict,
                                  "raw_offset_s": round(self.raw_offset_s, 9),
                                  "n_used": self.n_used, "rejected": self.rejected}
        if self.offset_s is not None:
            msg["offset_s"] = round(self.offset_s, 9)
        if self.jitter_s is not None:
            msg["jitter_s"] = round(self.jitter_s, 9)
        return msg


SyncOutput: TypeAlias = BodyVelocity | GpsCompassDelay | MotionRef | TimeOffset

# Built for every motion sample and velocity epoch: the faster __init__.
for _cls in (BodyVelocity, GpsCompassDelay, MotionRef, TimeOffset):
    fast_init(_cls)


# ---------------------------------------------------------------------------------------------
# Streaming
# ---------------------------------------------------------------------------------------------


@dataclass(slots=True)
class _Epoch:
    t_s: float
    t_ns: int
    vn: float
    ve: float
    vd: float  # NaN when the GPS sends no vertical velocity


class Synchroniser:
    """Synchronous: ``update(samples) -> outputs``; bounded state; see the module docstring.

    Parameters
    ----------
    params : SyncParams
        Its tuning.
    sensors : SyncSensors
        The heading, velocity and motion sensors' names, the GPS antenna's and the MRU's lever
        arms, the fixed GPS-compass delay (None: estimated online), the velocity sensor's
        expected interval.
    """

    def __init__(self, params: SyncParams, sensors: SyncSensors) -> None:
        self.params = params
        self.sensors = sensors
        self.heading_sensor = sensors.heading
        self.velocity_sensor = sensors.velocity
        self.motion_sensor = sensors.motion
        self.gps_lever = sensors.gps_lever_arm_m
        self.mru_lever = sensors.mru_lever_arm_m
        self.fixed_delay_s: float | None = sensors.gps_compass_delay_s
        merge = params.epoch_merge_s
        if merge is None:
            expected = sensors.velocity_expected_interval_s
            merge = _DEFAULT_EPOCH_MERGE_S if expected is None else 0.5 * expected
        self.epoch_merge_s = float(merge)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a replay restarts, a sensor was reconfigured)."""
        p = self.params
        dp = p.delay
        horizon = dp.lowpass_s + dp.max_delay_s + p.max_lag_s + 10.0
        self._t0_ns: int | None = None
        self._hdg = HeadingHistory(horizon, capacity=int(horizon * 110))
        self._rot = History(1, horizon, capacity=int(horizon * 110))
        short = max(10.0, 4.0 * p.max_lag_s)
        self._att = History(2, short, capacity=int(short * 220))
        self._rates = History(2, short, capacity=int(short * 220))
        self._heave = History(1, short, capacity=int(short * 220))
        self._pending: deque[_Epoch] = deque()
        self._last_epoch_s = -math.inf
        self._latest_s = -math.inf
        self._estimator = DelayEstimator(self.gps_lever, dp)
        self._next_fixed_report_s: float | None = None
        self._offset = self.params.time_offset or GpsTimeOffset()
        self._offset.reset()
        self.stats: dict[str, int] = {
            "epochs": 0, "dropped_no_heading": 0, "dropped_pending_full": 0,
            "yaw_only": 0, "out_of_order": 0, "invalid_velocity": 0, "same_epoch": 0,
        }

    # -- helpers ------------------------------------------------------------------------------

    def _s(self, t_ns: int) -> float:
        if self._t0_ns is None:
            self._t0_ns = t_ns
        return (t_ns - self._t0_ns) * 1e-9

    @property
    def delay_s(self) -> float:
        """The GPS-compass delay applied now."""
        return self.fixed_delay_s if self.fixed_delay_s is not None else self._estimator.delay_s

    @property
    def delay_sigma_s(self) -> float:
        return 0.0 if self.fixed_delay_s is not None else self._estimator.sigma_s

    @property
    def estimator(self) -> DelayEstimator:
        return self._estimator

    def _live(self, h: History) -> bool:
        # not len(h) > 0 (a Python __len__): a History's last_t is -inf exactly when it is empty
        return h.last_t > -math.inf and self._latest_s - h.last_t <= self.params.stale_s

    # -- the entry point ----------------------------------------------------------------------

    def update(self, samples: Sequence[Sample]) -> list[SyncOutput]:
        """Take samples (receive order, any mix of sensors) and return what became ready."""
        out: list[SyncOutput] = []
        for s in samples:
            self._ingest(s, out)
            if self._pending:
                self._drain(out, force=False)
        return out

    def update_one(self, s: Sample) -> list[SyncOutput]:
        """:meth:`update` of one sample (``update((s,))``, without the tuple and the loop: the
        processing takes the samples one at a time)."""
        out: list[SyncOutput] = []
        self._ingest(s, out)
        if self._pending:
            self._drain(out, force=False)
        return out

    def flush(self) -> list[SyncOutput]:
        """Emit every pending epoch with the data there are (end of a replay)."""
        out: list[SyncOutput] = []
        self._drain(out, force=True)
        return out

    def _ingest(self, s: Sample, out: list[SyncOutput]) -> None:
        t = self._s(s.t_valid_ns)
        if t > self._latest_s:
            self._latest_s = t
        p = s.payload
        name = s.sensor
        if name == self.heading_sensor:
            hdg: float | None = None
            rot: float | None = None
            if isinstance(p, Heading) and not p.magnetic:
                hdg, rot = p.heading_deg, p.rot_deg_s
            elif isinstance(p, Motion) and p.valid:
                hdg = p.heading_deg
            if hdg is not None and math.isfinite(hdg) and not self._hdg.append_heading(t, hdg):
                self.stats["out_of_order"] += 1
            if rot is not None and math.isfinite(rot) and not self._rot.append(t, (rot,)):
                self.stats["out_of_order"] += 1
        if name == self.motion_sensor and isinstance(p, Motion) and p.valid:
            self._motion(s, t, p, out)
        if name == self.velocity_sensor:
            if isinstance(p, Velocity):
                self._velocity(s, t, p)
            elif isinstance(p, DeviceTime) and p.is_utc:
                st = self._offset.update(s.t_rx_utc_ns, p.t_device_ns)
                out.append(TimeOffset.from_state(s.t_rx_utc_ns, st))

    def _motion(self, s: Sample, t: float, p: Motion, out: list[SyncOutput]) -> None:
        if p.roll_deg is None or p.pitch_deg is None:
            return
        if not self._att.append(t, (p.roll_deg, p.pitch_deg)):
            self.stats["out_of_order"] += 1
            return
        if p.roll_rate_deg_s is not None and p.pitch_rate_deg_s is not None:
            self._rates.append(t, (p.roll_rate_deg_s, p.pitch_rate_deg_s))
        heave = None
        if p.heave_m is not None:
            heave = heave_to_reference_scalar(p.heave_m, p.roll_deg, p.pitch_deg, self.mru_lever)
            self._heave.append(t, (heave,))
        # the MRU is also the compass: its data share the compass's delay
        shift = self.delay_s if self.motion_sensor == self.heading_sensor else 0.0
        out.append(MotionRef(measurement_ns(s.t_valid_ns, shift), heave, p.roll_deg, p.pitch_deg))

    def _velocity(self, s: Sample, t: float, p: Velocity) -> None:
        vn, ve = p.vn_m_s, p.ve_m_s
        if (vn is None or ve is None) and p.sog_m_s is not None and p.cog_deg is not None:
            c = math.radians(p.cog_deg)
            vn, ve = p.sog_m_s * math.cos(c), p.sog_m_s * math.sin(c)
        if not p.valid or vn is None or ve is None or not (math.isfinite(vn)
                                                            and math.isfinite(ve)):
            self.stats["invalid_velocity"] += 1
            return
        if t <= self._last_epoch_s:
            self.stats["out_of_order"] += 1
            return
        if t - self._last_epoch_s < self.epoch_merge_s:
            # the epoch's next sentence (VTG after RMC): same data, a later stamp
            self.stats["same_epoch"] += 1
            return
        self._last_epoch_s = t
        vd = p.vd_m_s if p.vd_m_s is not None and math.isfinite(p.vd_m_s) else math.nan
        self._pending.append(_Epoch(t, s.t_valid_ns, vn, ve, vd))
        if len(self._pending) > self.params.max_pending:
            self._pending.popleft()
            self.stats["dropped_pending_full"] += 1

    # -- emission -----------------------------------------------------------------------------

    def _ready(self, e: _Epoch, d: float) -> bool:
        p = self.params
        tq = e.t_s + d
        rot_live = self._live(self._rot)
        need = tq if rot_live else tq + p.rot_half_window_s
        if self._hdg.last_t < need or (rot_live and self._rot.last_t < tq):
            return False
        if self.motion_sensor is not None and self._live(self._att):
            shift = d if self.motion_sensor == self.heading_sensor else 0.0
            ta = e.t_s + shift
            rates_live = self._live(self._rates)
            if self._att.last_t < (ta if rates_live else ta + p.rate_half_window_s):
                return False
            if rates_live and self._rates.last_t < ta:
                return False
        return True

    def _drain(self, out: list[SyncOutput], force: bool) -> None:
        pend = self._pending
        while pend:
            e = pend[0]
            d = self.delay_s
            if not (force or self._ready(e, d) or self._latest_s - e.t_s > self.params.max_lag_s):
                return
            pend.popleft()
            self._emit(e, d, out)

    def _emit(self, e: _Epoch, d: float, out: list[SyncOutput]) -> None:
        p = self.params
        tq = e.t_s + d
        psi = self._hdg.heading(tq, p.max_gap_s)
        if not math.isfinite(psi):
            self.stats["dropped_no_heading"] += 1
            return
        rot_live = self._live(self._rot)
        rot = self._rot.interp(tq, 0, p.max_gap_s) if rot_live else math.nan
        rot_prev = (self._rot.interp(tq - p.rot_accel_span_s, 0, p.max_gap_s) if rot_live
                    else math.nan)
        if not math.isfinite(rot):
            rot = self._hdg.slope(tq, p.rot_half_window_s)
            rot_prev = self._hdg.slope(tq - p.rot_accel_span_s, p.rot_half_window_s)
        if not math.isfinite(rot):
            self.stats["dropped_no_heading"] += 1
            return
        rot_accel = (rot - rot_prev) / p.rot_accel_span_s if math.isfinite(rot_prev) else 0.0

        roll = pitch = droll = dpitch = math.nan
        # the epoch on the MRU's time line (an MRU that is also the compass shares its delay)
        ta = e.t_s + (d if self.motion_sensor == self.heading_sensor else 0.0)
        if self.motion_sensor is not None:
            roll = self._att.interp(ta, 0, p.max_gap_s)
            pitch = self._att.interp(ta, 1, p.max_gap_s)
            if self._live(self._rates):
                droll = self._rates.interp(ta, 0, p.max_gap_s)
                dpitch = self._rates.interp(ta, 1, p.max_gap_s)
            if not (math.isfinite(droll) and math.isfinite(dpitch)):
                droll = self._att.slope(ta, p.rate_half_window_s, 0)
                dpitch = self._att.slope(ta, p.rate_half_window_s, 1)
        full = all(math.isfinite(a) for a in (roll, pitch, droll, dpitch))
        if not full:
            self.stats["yaw_only"] += 1
        # what the hull's rotation adds at the antenna (yaw only without attitude and rates)
        lx, ly, lz = rotation_offset_levelled_scalar(
            roll if full else 0.0, pitch if full else 0.0, droll if full else 0.0,
            dpitch if full else 0.0, rot, self.gps_lever)
        h = math.radians(psi)
        ch, sh = math.cos(h), math.sin(h)
        ua = e.vn * ch + e.ve * sh  # eq. 4's u, v: the antenna's, levelled
        va = -e.vn * sh + e.ve * ch
        u, v = ua - lx, va - ly
        su, sv = velocity_sigma_scalar(ua, va, self.gps_lever, p.sigmas, rot, rot_accel,
                                       self.delay_sigma_s, full)
        self.stats["epochs"] += 1
        w, wsrc = math.nan, ""
        if math.isfinite(e.vd):
            w, wsrc = e.vd - lz, "gps"
        elif self.motion_sensor is not None and self._live(self._heave):
            # a slope centred on the epoch (no phase lag). The epoch does not wait for it: with
            # an MRU that sends no rates it already waits for the attitude after the epoch (and
            # heave comes with it); with one that sends rates, the slope may lack its later
            # half and is then NaN (waiting would make the output depend on delivery timing)
            w = self._heave.slope(ta, p.rate_half_window_s)
            wsrc = "heave_rate" if math.isfinite(w) else ""
        out.append(BodyVelocity(e.t_ns, u, v, su, sv, psi, rot, d, full, w, wsrc))

        if self.fixed_delay_s is None:
            est = self._estimator
            est.add_epoch(e.t_s, e.vn, e.ve, roll, pitch, droll, dpitch)
            if est.due():
                live_rot = self._rot if self._live(self._rot) and len(self._rot) >= 3 else None
                st = est.evaluate(self._hdg, live_rot)
                out.append(self._delay_output(e.t_ns, st))
        else:
            nxt = self._next_fixed_report_s
            if nxt is None or e.t_s >= nxt:
                self._next_fixed_report_s = e.t_s + p.delay.step_s
                out.append(GpsCompassDelay(e.t_ns, self.fixed_delay_s, 0.0, False, "fixed", False))

    @staticmethod
    def _delay_output(t_ns: int, st: DelayState) -> GpsCompassDelay:
        return GpsCompassDelay(t_ns, st.delay_s, st.sigma_s, st.observable, st.status,
                               st.estimated)
