"""The processors that turn samples into derived records: synchronisation, then the estimators.

:func:`processors_for` builds the chain for a config, of :class:`~gateway.processor.Processor`
subclasses. The daemon runs the synchronisation on the event loop every 0.1 s and the
estimators' updates, when one is due, on a worker thread (:attr:`SyncProcessor.defer_heavy`);
replay runs it all inline. Both feed it the same samples in the same order, so their output
agrees. Data flows one way: samples -> synchronisation -> estimators -> records on the bus.

Times of derived records: ``publish_time`` is the measurement time the value refers to
(``t_valid_ns``); ``log_time`` is the same instant (derived values were never received, and a
sample-driven time keeps live and replay identical).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from gateway.config import GatewayConfig
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.motion_rao.feed import HeadingTrack, StationKeepingGate, StepTrack
from gateway.processor import HeavyJob, Processor
from gateway.samples import Heading, Record, Sample, WaterSpeed
from gateway.sync import DelayParams, SensorSigmas, SyncParams, SyncSensors
from gateway.sync.synchroniser import BodyVelocity, MotionRef, Synchroniser, SyncOutput

log = logging.getLogger(__name__)

#: ``gps_velocity.water_speed`` when the config leaves it out
_DEFAULT_WATER_SPEED = GpsVelocityParams().water_speed

#: A speed-log reading older than this is not the speed through the water of a motion sample;
#: a motion sample waits at most this long (in motion-sample time) for the heading, the log and
#: the velocity to reach its time
_LOG_MAX_AGE_NS = 10_000_000_000

#: Older than any recording: the gate's last decision holds through a GPS outage
_FOREVER_NS = 2**62

#: Motion samples waiting for the other streams at most (then the oldest goes on without them)
_MAX_PENDING = 8192


def _record(o: SyncOutput) -> Record:
    return Record(o.topic, o.schema, o.t_valid_ns, o.t_valid_ns, o.to_message())


class _HeldFeed:
    """Inputs for one estimator, held back until one of them reaches the estimator's next
    publish boundary (or there are many): handing them over together gives the estimator the
    same samples in the same order, hence the same estimates at the same point of the stream,
    at a fraction of the cost of an array call per sample (estimators are batch-invariant)."""

    MAX_HELD = 4096

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.items: list[Any] = []
        self._next_ns: int | None = None  # the first boundary after what was handed over

    def add(self, t_ns: int, item: Any, *, drives: bool = True) -> bool:
        """Hold ``item`` (valid at ``t_ns``); True when the held items are due now. An item
        that does not ``drive`` the estimator's grid (a speed-log reading beside the
        velocities) never makes them due: the estimate at a boundary comes with the first
        driving item at or after it, and would otherwise wait a whole period more."""
        self.items.append(item)
        p = self.period_ns
        if len(self.items) >= self.MAX_HELD:
            due = True
        elif not drives:
            return False
        elif p <= 0:
            due = False  # never publishes: nothing waits for these
        else:
            due = self._next_ns is None or t_ns >= self._next_ns
        if due and p > 0:
            self._next_ns = (t_ns // p + 1) * p
        return due

    def take(self) -> list[Any]:
        out, self.items = self.items, []
        return out


class SyncProcessor(Processor):
    """Synchronisation, then the estimators: samples -> ``/nav/...`` and ``/waves/...``.

    The motion-RAO estimator (Brodtkorb et al. 2018, ``cfg.motion_rao``) runs when the config
    names a motion sensor and the vessel's RAO file; it is fed the reference-point motions
    (``/nav/motion_ref``) with the heading sensor's heading at their times
    (:class:`~gateway.estimators.motion_rao.HeadingTrack`), while the vessel keeps station
    (:class:`~gateway.estimators.motion_rao.StationKeepingGate`); with ``motion_rao.underway``
    at every speed, with the speed through the water of each sample: the speed log's
    (``sync.water_speed``, its reading in force at the sample's time if at most 10 s old), else
    the GPS-velocity estimator's latest ``speed_through_water_m_s``, else the gate's mean speed
    over ground at the sample's time (source ``ground``), and the vessel's tables at every speed
    (``vessel.rao_speeds``). A motion sample waits until the heading, the log and the velocity
    streams have reached its time (at most 10 s of motion samples), so that its heading, its
    speed and the gate's decision are those at its time and do not depend on how the streams'
    frames happened to interleave, live or in replay. The GPS-velocity estimator's speed
    reaches the motion samples after its update ran: live, on the worker thread, that can be a
    publish period later than in replay. The GPS-velocity estimator (``cfg.gps_velocity``) runs
    when the config names a velocity and a heading sensor; it is fed the body velocities and the
    speed log's samples.

    Whenever either estimator runs, ``/waves/sea_state`` fuses their estimates
    (:class:`~gateway.estimators.sea_state.SeaStateFuser`), one sea state at each estimate's
    ``window_end_ns``. An estimate is held until every running estimator has been given its
    inputs up to its time (or none for ``stall_s``) and its due updates have run; the held
    estimates are then fused in the order of their times. That is decided at events met in
    the same order live and in replay (an update due, an input in a new cell of a grid the
    estimates' times lie on) and run in that order, inline or, live, in the next job: the sea
    state at T rests on the newest estimate of each up to T, and comes among the other records
    where replay puts it, however live batched the updates.
    """

    def __init__(self, cfg: GatewayConfig) -> None:
        self.cfg = cfg
        self.sync = sync_from_config(cfg)
        self.headings = HeadingTrack()
        self._logs: list[Sample] = []
        self.motion_rao = None
        if cfg.sync.motion and cfg.vessel.rao is not None:
            from gateway.estimators.motion_rao import MotionRaoEstimator
            from gateway.rao import load_rao

            v = cfg.vessel  # the table parse_config read, else (a config built by hand) read now
            table = v.rao_table if v.rao_table is not None else load_rao(
                cfg.vessel.rao, ulen_m=v.rao_ulen_m, speed_index=v.rao_speed_index)
            self.motion_rao = MotionRaoEstimator(
                table, cfg.motion_rao,
                rao_speeds=v.rao_speeds if cfg.motion_rao.underway else None)
            self._motion_feed = _HeldFeed(self.motion_rao.publish_period_ns)
        self._motion_gate = StationKeepingGate()
        self._underway = cfg.motion_rao.underway
        # under way: motion samples waiting for the other streams, and those streams' readings
        self._pending: deque[tuple[int, float, float, float]] = deque()
        self._newest_motion_ns: int | None = None
        self._log_track = StepTrack(_LOG_MAX_AGE_NS)
        # the station-keeping gate's mean speed over ground at each velocity: the last resort
        # for the speed through the water (at most 10 s old) and, held however old, the gate's
        # decision at a motion sample's time (a GPS outage keeps it, as the gate itself does)
        self._ground_track = StepTrack(_LOG_MAX_AGE_NS)
        self._gps_stw_m_s = math.nan  # the GPS-velocity estimator's latest speed through water
        self.gps_velocity = None
        if cfg.sync.velocity and cfg.sync.heading:
            from gateway.estimators.gps_velocity import GpsVelocityEstimator

            gp = cfg.gps_velocity
            if gp.water_speed == _DEFAULT_WATER_SPEED and cfg.sync.water_speed:
                # left at its default: with a log named in [sync], say that a log is expected
                gp = replace(gp, water_speed="log")
            self.gps_velocity = GpsVelocityEstimator(gp)
            self._gps_feed = _HeldFeed(self.gps_velocity.publish_period_ns)
        # defer_heavy (Processor): the estimators' updates are the heavy part; the live daemon
        # runs synchronisation on the event loop and only those updates on its worker thread.
        self._motion_due = False
        self._gps_due = False
        # /waves/sea_state: the estimates held until both sources are known up to their time
        self.sea_state = None
        self._sea_held: list[tuple[int, int, Any]] = []  # (window_end_ns, source, estimate)
        # (source, its update is due, the time both estimators are known to) per event, queued
        # for the next job with defer_heavy
        self._sea_events: list[tuple[int, bool, float]] = []
        self._sea_known = -math.inf
        self._stream_ns: int | None = None  # the newest synchronised output's time
        self._seen_ns: list[int | None] = [None, None]  # the newest driving input per source
        periods = [e.publish_period_ns for e in (self.motion_rao, self.gps_velocity)
                   if e is not None and e.publish_period_ns > 0]
        if periods and cfg.sea_state is not None:  # None: [sea_state] enabled = false
            from gateway.estimators.sea_state import SeaStateFuser

            # motion_overlap is no [sea_state] key: the motion-RAO estimator's own overlap
            self.sea_state = SeaStateFuser(
                replace(cfg.sea_state, motion_overlap=cfg.motion_rao.overlap))
            self._sea_stall_ns = round(self.sea_state.params.stall_s * 1e9)
            # an event when an estimator's input enters a new cell of this grid: the estimates'
            # times (publish boundaries) lie on it
            self._sea_grid_ns = max(math.gcd(*periods), 1_000_000_000)
        # The hull's lags (eq. 7) calibrated against the motion-RAO spectrum, fed the estimates
        # in the fuser's order (the same live and in replay); applied where the vessel says
        # "auto", published always (/waves/lag_calibration)
        self.lag_cal = None
        if self.motion_rao is not None and self.gps_velocity is not None and \
                self.sea_state is not None:
            from gateway.estimators.lag_calibration import LagCalibrator

            self.lag_cal = LagCalibrator(self.gps_velocity.params)

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        # One sample at a time: what the estimators see after each sample depends only on the
        # samples before it, never on how the live loop happened to batch them, so live and
        # replay agree exactly (with a whole batch at once, a motion sample would get a heading
        # interpolated from gyro samples later in the same batch).
        hs = self.cfg.sync.heading
        ws = self.cfg.sync.water_speed
        update = self.sync.update_one
        recs: list[Record] = []
        for s in samples:
            p = s.payload
            heading = False
            if s.sensor == hs and isinstance(p, Heading) and p.heading_deg is not None and \
                    not p.magnetic:
                self.headings.add(s.t_valid_ns, p.heading_deg)
                heading = True
            elif ws is not None and s.sensor == ws and isinstance(p, WaterSpeed):
                self._logs.append(s)
                stw = p.stw_m_s
                ok = stw is not None and p.valid and math.isfinite(stw)
                self._log_track.add(s.t_valid_ns, float(stw) if stw is not None and ok
                                    else math.nan)
            outs = update(s)
            # Without outputs or log samples, _derive would only retry _release, which stopped
            # at a motion sample still waiting for a stream: only a new heading can let it go
            # (the log's readings come with _logs, the velocity's with outputs; the pending
            # samples and their newest change only in _derive). Skipping the others (most
            # samples) changes nothing.
            if outs or self._logs or (heading and self._pending):
                recs += self._derive(outs)
        return recs

    def finish(self) -> list[Record]:
        recs = self._derive(self.sync.flush())
        self._release(force=True)
        recs += self._feed_motion()
        recs += self._feed_gps()
        self._sea_events = []  # every update ran: what they would release is released now
        recs += self._emit_sea_states(math.inf)
        return recs

    def _derive(self, outs: list[SyncOutput]) -> list[Record]:
        if not outs and not self._logs and not self._pending:
            return []  # nothing to record or to feed the estimators (most frames)
        recs = [_record(o) for o in outs] if outs else []
        for o in outs:
            if self._stream_ns is None or o.t_valid_ns > self._stream_ns:
                self._stream_ns = o.t_valid_ns
        if self.motion_rao is not None:
            due = crossed = False
            for o in outs:
                if isinstance(o, BodyVelocity):
                    self._motion_gate.update(o.t_valid_ns, o.u_m_s, o.v_m_s)
                    sog = self._motion_gate.speed_m_s
                    sog = sog if math.isfinite(sog) else math.nan
                    self._ground_track.add(o.t_valid_ns, sog)
                elif isinstance(o, MotionRef) and o.heave_m is not None:
                    # held until the heading, log and velocity reach its time (_release)
                    self._pending.append((o.t_valid_ns, o.heave_m, o.roll_deg, o.pitch_deg))
                    if self._newest_motion_ns is None or o.t_valid_ns > self._newest_motion_ns:
                        self._newest_motion_ns = o.t_valid_ns
            if self._pending:
                d, c = self._release()
                due, crossed = due or d, crossed or c
            if due:
                if self.defer_heavy:
                    self._motion_due = True
                else:
                    recs += self._feed_motion()
            if due or crossed:
                recs += self._sea_event(0, due)
        if self.gps_velocity is None:
            self._logs = []  # only the GPS-velocity estimator is fed the log's samples
        else:
            vel = [o for o in outs if isinstance(o, BodyVelocity)] if outs else []
            if vel or self._logs:  # (with neither, nothing to feed: no event either)
                feed: list[object] = [*self._logs, *vel]
                feed.sort(key=lambda x: getattr(x, "t_valid_ns", 0))
                self._logs = []
                due = crossed = False
                for x in feed:
                    t_x = int(getattr(x, "t_valid_ns", 0))
                    drives = isinstance(x, BodyVelocity)
                    due |= self._gps_feed.add(t_x, x, drives=drives)
                    if drives:
                        crossed |= self._seen(1, t_x)
                if due:
                    if self.defer_heavy:
                        self._gps_due = True
                    else:
                        recs += self._feed_gps()
                if due or crossed:
                    recs += self._sea_event(1, due)
        return recs

    def _release(self, force: bool = False) -> tuple[bool, bool]:
        """Hand the waiting motion samples whose time every other stream has reached (all of
        them with ``force``) to the estimator's feed, with their heading and speed; whether
        the feed is due, and whether a sample entered a new cell of the sea-state grid."""
        sy, pending = self.cfg.sync, self._pending
        newest = self._newest_motion_ns
        due = crossed = False
        while pending:
            t = pending[0][0]
            if not (force or len(pending) > _MAX_PENDING
                    or (newest is not None and newest - t > _LOG_MAX_AGE_NS)):
                if sy.heading is not None and not self.headings.passed(t):
                    break
                if sy.water_speed is not None and not self._log_track.passed(t):
                    break
                if sy.velocity is not None and not self._ground_track.passed(t):
                    break
            _, heave_m, roll_deg, pitch_deg = pending.popleft()
            if self._underway:
                speed, source = self._water_speed(t)
                due |= self._motion_feed.add(t, (t, heave_m, roll_deg, pitch_deg,
                                                 self.headings.at(t), speed, source))
            elif self._ground_track.at(t, _FOREVER_NS) < self._motion_gate.max_speed_m_s:
                # (NaN before the first velocity: closed)
                due |= self._motion_feed.add(t, (t, heave_m, roll_deg, pitch_deg,
                                                 self.headings.at(t)))
            crossed |= self._seen(0, t)  # fed or gated out: it publishes nothing later
        return due, crossed

    def _water_speed(self, t_ns: int) -> tuple[float, str]:
        """The speed through the water at ``t_ns`` (m/s, NaN unknown) and where it came from."""
        stw = self._log_track.at(t_ns)
        if math.isfinite(stw):
            return stw, "log"
        if math.isfinite(self._gps_stw_m_s):
            return self._gps_stw_m_s, "gps_velocity"
        sog = self._ground_track.at(t_ns)
        if math.isfinite(sog):
            return sog, "ground"
        return math.nan, "none"

    def take_heavy(self) -> HeavyJob | None:
        """The estimator updates that came due in :meth:`process` calls since the last call
        (with :attr:`defer_heavy`), as one job for a worker thread; None when there are none.

        The estimators get the same inputs in the same order as when fed inside
        :meth:`process` (their held inputs, and any held after the due one, which changes
        nothing: they are batch-invariant), so they give the same estimates.
        """
        motion, gps = self._motion_due, self._gps_due
        events, self._sea_events = self._sea_events, []
        if not (motion or gps or events):
            return None
        self._motion_due = self._gps_due = False
        # The held inputs are taken now, on the caller's thread: the next process() call then
        # holds into a fresh list while the job runs.
        rows = self._motion_feed.take() if motion else []
        samples = self._gps_feed.take() if gps else []

        def job() -> list[Record]:
            # the events in the order process() met them, as replay runs them inline: an
            # estimator's update at its first due event, then the sea states it allows
            out: list[Record] = []
            todo = {0: motion, 1: gps}
            for source, due, known in events:
                if due and todo[source]:
                    out += self._update_motion(rows) if source == 0 else self._update_gps(samples)
                    todo[source] = False
                out += self._emit_sea_states(known)
            if todo[0]:
                out += self._update_motion(rows)
            if todo[1]:
                out += self._update_gps(samples)
            return out

        return job

    def _feed_motion(self) -> list[Record]:
        if self.motion_rao is None or not self._motion_feed.items:
            return []
        return self._update_motion(self._motion_feed.take())

    def _update_motion(self, rows: list[Any]) -> list[Record]:
        if self.motion_rao is None or not rows:
            return []
        # times straight from the ints (a float array would round ns times of today's dates)
        t = np.fromiter((r[0] for r in rows), np.int64, len(rows))
        if self._underway:
            v = np.array([r[1:6] for r in rows], dtype=np.float64)
            ests = self.motion_rao.update(t, v[:, 0], v[:, 1], v[:, 2], v[:, 3], v[:, 4],
                                          speed_source=[str(r[6]) for r in rows])
        else:
            v = np.array([r[1:] for r in rows], dtype=np.float64)
            ests = self.motion_rao.update(t, v[:, 0], v[:, 1], v[:, 2], v[:, 3])
        self._hold_for_sea_state(0, ests)
        return [Record("/waves/motion_rao", "gateway.WavesMotionRao", e.window_end_ns,
                       e.window_end_ns, e.to_message()) for e in ests]

    def _feed_gps(self) -> list[Record]:
        if self.gps_velocity is None or not self._gps_feed.items:
            return []
        return self._update_gps(self._gps_feed.take())

    def _update_gps(self, samples: list[Any]) -> list[Record]:
        if self.gps_velocity is None or not samples:
            return []
        ests = self.gps_velocity.update_samples(samples)
        for g in ests:
            if math.isfinite(g.speed_through_water_m_s):
                self._gps_stw_m_s = g.speed_through_water_m_s
        self._hold_for_sea_state(1, ests)
        return [Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", g.window_end_ns,
                       g.window_end_ns, g.to_message()) for g in ests]

    def _hold_for_sea_state(self, source: int, ests: Sequence[Any]) -> None:
        """Hold the estimates of ``source`` (0 motion-RAO, 1 GPS-velocity) for the fuser."""
        if self.sea_state is not None:
            self._sea_held += [(int(e.window_end_ns), source, e) for e in ests]

    def _seen(self, source: int, t_ns: int) -> bool:
        """Note a driving input of ``source`` handed to its feed (or, motion, gated out) at
        ``t_ns``; True when it enters a new cell of the sea-state grid."""
        if self.sea_state is None:
            return False
        last = self._seen_ns[source]
        if last is not None and t_ns <= last:
            return False
        self._seen_ns[source] = t_ns
        g = self._sea_grid_ns
        return last is None or t_ns // g > last // g

    def _sea_event(self, source: int, due: bool) -> list[Record]:
        """An event of ``source`` (its update due, or an input in a new grid cell): the time
        up to which both estimators have now published all they will, and the sea states up
        to it (inline; queued for the next job with :attr:`defer_heavy`).

        An estimate comes out with the first input that reaches its publish boundary, and
        inputs held short of a boundary publish nothing; so once an estimator's due updates
        have run (they run before the release, in the order the events came), it has published
        everything up to its newest input. Under way, a motion sample still waiting for the
        other streams is not handed over yet. An estimator given nothing for ``stall_s`` of the
        synchronised stream (its sensor silent) holds nothing back."""
        if self.sea_state is None:
            return []
        stream = -math.inf if self._stream_ns is None else self._stream_ns - self._sea_stall_ns
        known = math.inf
        for i, est in enumerate((self.motion_rao, self.gps_velocity)):
            if est is None or est.publish_period_ns <= 0:
                continue
            seen = self._seen_ns[i]
            w = -math.inf if seen is None else float(seen)
            if not (i == 0 and self._pending):
                w = max(w, stream)
            known = min(known, w)
        self._sea_known = known = max(self._sea_known, known)
        if self.defer_heavy:
            self._sea_events.append((source, due, known))
            return []
        return self._emit_sea_states(known)

    def _emit_sea_states(self, known_ns: float) -> list[Record]:
        """``/waves/sea_state`` for the held estimates ending at or before ``known_ns``, in the
        order of their times (the estimates of both ending together in one update): each sea
        state rests on every estimate up to its time, however live or replay batched the
        estimators' updates."""
        if self.sea_state is None or not self._sea_held:
            return []
        ready = sorted((h for h in self._sea_held if h[0] <= known_ns), key=lambda h: h[:2])
        if not ready:
            return []
        self._sea_held = [h for h in self._sea_held if h[0] > known_ns]
        recs: list[Record] = []
        i = 0
        while i < len(ready):
            t = ready[i][0]
            group: dict[int, Any] = {}
            while i < len(ready) and ready[i][0] == t:
                group[ready[i][1]] = ready[i][2]
                i += 1
            st = self.sea_state.update(motion=group.get(0), gps=group.get(1))
            if st is not None:
                recs.append(Record("/waves/sea_state", "gateway.WavesSeaState", t, t,
                                   st.to_message()))
            if self.lag_cal is not None:
                recs += self._calibrate(t, group.get(0), group.get(1))
        return recs

    def _calibrate(self, t_ns: int, motion: Any, gps: Any) -> list[Record]:
        """Feed the lag calibrator the estimates ending at ``t_ns``; with a new calibration,
        apply it where ``vessel.t_lon``/``t_lat`` say "auto" (from the GPS estimator's next
        estimate on) and publish it."""
        cal, est = self.lag_cal, self.gps_velocity
        assert cal is not None and est is not None
        if motion is not None:
            cal.update(motion=motion)
        r = cal.update(gps=gps) if gps is not None else None
        if r is None:
            return []
        v = self.cfg.vessel
        applied = r.valid and (v.t_lon_auto or v.t_lat_auto)
        if applied:
            p = est.params
            est.set_lags(r.t_lon_s if v.t_lon_auto else p.t_lon_s,
                         r.t_lat_s if v.t_lat_auto else p.t_lat_s)
            if self.sea_state is not None and v.t_lon_auto and v.t_lat_auto:
                # the lags' uncertainty in the GPS estimate's Hs sigma is now the
                # calibration's own, not the prior [sea_state] lag_sigma_rel
                rel = max(r.sigma_t_lon_s / r.t_lon_s, r.sigma_t_lat_s / r.t_lat_s)
                if math.isfinite(rel):
                    self.sea_state.params = replace(self.sea_state.params, lag_sigma_rel=rel)
        msg = r.to_message()
        msg.update(applied=applied, t_lon_auto=v.t_lon_auto, t_lat_auto=v.t_lat_auto,
                   t_lon_used_s=est.params.t_lon_s, t_lat_used_s=est.params.t_lat_s,
                   window_end_ns=int(gps.window_end_ns))
        return [Record("/waves/lag_calibration", "gateway.LagCalibration", t_ns, t_ns, msg)]


def processors_for(cfg: GatewayConfig) -> Sequence[Processor]:
    """The processing chain of ``cfg``: synchronisation when ``[sync]`` names a velocity or a
    motion sensor (empty otherwise)."""
    out: list[Processor] = []
    if cfg.sync.velocity or cfg.sync.motion:
        out.append(SyncProcessor(cfg))
    return out


def sync_from_config(cfg: GatewayConfig) -> Synchroniser:
    """The synchroniser of a config: the one adapter from the config to the synchronisation.

    ``[sync]`` gives the budget's sensor errors (``sigma_*``) and the delay estimator's
    ``delay_*`` keys (the other parameters keep their defaults), names the heading, velocity and
    motion sensors, and sets ``gps_compass_delay`` ("auto": estimated online). The velocity and
    motion sensors' ``lever_arm`` place the GPS antenna and the MRU (zero for a sensor the config
    does not list); the velocity sensor's ``expected_interval`` sets how close two of its
    sentences are one epoch.

    Parameters
    ----------
    cfg : GatewayConfig

    Returns
    -------
    Synchroniser
    """
    sy = cfg.sync

    def lever_arm_m(name: str | None) -> tuple[float, float, float]:
        if name is None:
            return (0.0, 0.0, 0.0)
        try:
            la = cfg.sensor(name).lever_arm
        except KeyError:
            return (0.0, 0.0, 0.0)
        return (float(la[0]), float(la[1]), float(la[2]))

    expected_s: float | None = None
    if sy.velocity is not None:
        try:
            expected_s = cfg.sensor(sy.velocity).expected_interval_s
        except KeyError:
            expected_s = None
    params = SyncParams(
        sigmas=SensorSigmas(velocity_m_s=sy.sigma_velocity_m_s, heading_deg=sy.sigma_heading_deg,
                            rot_deg_s=sy.sigma_rot_deg_s,
                            attitude_rate_deg_s=sy.sigma_attitude_rate_deg_s),
        delay=DelayParams(window_s=sy.delay_window_s, lowpass_s=sy.delay_lowpass_s,
                          min_speed_m_s=sy.delay_min_speed_m_s))
    sensors = SyncSensors(
        heading=sy.heading, velocity=sy.velocity, motion=sy.motion,
        gps_lever_arm_m=lever_arm_m(sy.velocity), mru_lever_arm_m=lever_arm_m(sy.motion),
        gps_compass_delay_s=(None if sy.gps_compass_delay == "auto"
                             else float(sy.gps_compass_delay)),
        velocity_expected_interval_s=expected_s)
    return Synchroniser(params, sensors)
