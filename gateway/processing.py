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

import bisect
import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gateway.config import GatewayConfig
from gateway.processor import HeavyJob, Processor
from gateway.samples import Heading, Record, Sample, WaterSpeed
from gateway.sync.synchroniser import BodyVelocity, MotionRef, Synchroniser, SyncOutput

log = logging.getLogger(__name__)


def _record(o: SyncOutput) -> Record:
    return Record(o.topic, o.schema, o.t_valid_ns, o.t_valid_ns, o.to_message())


class _HeadingTrack:
    """Recent headings of the heading sensor, unwrapped, to give each motion sample its heading."""

    def __init__(self, horizon_ns: int = 30_000_000_000) -> None:
        # two lists and a start index: appends at the end, expiry by moving ``_i0``, and a
        # bisection for the (rare) query inside the history; compacted now and then
        self.t: list[int] = []
        self.h: list[float] = []
        self._i0 = 0
        self.horizon_ns = horizon_ns

    def add(self, t_ns: int, heading_deg: float) -> None:
        t, h = self.t, self.h
        if len(t) > self._i0 and t_ns <= t[-1]:
            return
        if len(h) > self._i0:
            prev = h[-1]
            heading_deg = prev + ((heading_deg - prev + 180.0) % 360.0 - 180.0)
        t.append(t_ns)
        h.append(heading_deg)
        i0 = self._i0
        while t_ns - t[i0] > self.horizon_ns:
            i0 += 1
        if i0 > 4096:
            del t[:i0], h[:i0]
            i0 = 0
        self._i0 = i0

    def at(self, t_ns: int) -> float:
        """Heading (0-360) at ``t_ns``, linear between headings; before the first or after the
        last heading the nearest one is held, never extrapolated; NaN with none."""
        t, h, i0 = self.t, self.h, self._i0
        if len(t) <= i0:
            return math.nan
        if t_ns >= t[-1]:
            return h[-1] % 360.0
        if t_ns <= t[i0]:
            return h[i0] % 360.0
        j = bisect.bisect_right(t, t_ns, i0) - 1
        t0, h0 = t[j], h[j]
        return (h0 + (h[j + 1] - h0) * ((t_ns - t0) / (t[j + 1] - t0))) % 360.0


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

    def add(self, t_ns: int, item: Any) -> bool:
        """Hold ``item`` (valid at ``t_ns``); True when the held items are due now."""
        self.items.append(item)
        p = self.period_ns
        if len(self.items) >= self.MAX_HELD:
            due = True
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

    The motion-RAO estimator (Brodtkorb et al. 2018) runs when the config names a motion sensor
    and the vessel's RAO file; it is fed the reference-point motions (``/nav/motion_ref``) with
    the heading sensor's heading at their times, while the vessel keeps station: the method (and
    zero-speed RAO tables) assume the encounter frequency equals the wave frequency, which at
    5 m/s is off by tens of per cent, so above :attr:`MOTION_RAO_MAX_SPEED_M_S` over ground the
    estimator is not fed (a gap for it: it restarts its window when the ship slows again). The
    speed is the mean velocity over about a minute (:attr:`SPEED_TAU_S`).
    """

    MOTION_RAO_MAX_SPEED_M_S = 1.0

    def __init__(self, cfg: GatewayConfig) -> None:
        self.cfg = cfg
        self.sync = Synchroniser(cfg)
        self.headings = _HeadingTrack()
        self._logs: list[Sample] = []
        self.motion_rao = None
        if cfg.sync.motion and cfg.vessel.rao is not None:
            from gateway.estimators.motion_rao import MotionRaoEstimator
            from gateway.rao import load_rao

            v = cfg.vessel  # the table parse_config read, else (a config built by hand) read now
            table = v.rao_table if v.rao_table is not None else load_rao(
                cfg.vessel.rao, ulen_m=v.rao_ulen_m, speed_index=v.rao_speed_index)
            self.motion_rao = MotionRaoEstimator(table)
            self._motion_feed = _HeldFeed(self.motion_rao.publish_period_ns)
        self._speed = math.inf  # unknown until the first velocity epoch: not fed
        self.gps_velocity = None
        if cfg.sync.velocity and cfg.sync.heading:
            from gateway.estimators.gps_velocity import GpsVelocityEstimator, GpsVelocityParams

            self.gps_velocity = GpsVelocityEstimator(GpsVelocityParams(
                water_speed="log" if cfg.sync.water_speed else "auto"))
            self._gps_feed = _HeldFeed(self.gps_velocity.publish_period_ns)
        self._uv: tuple[float, float, int] | None = None
        # defer_heavy (Processor): the estimators' updates are the heavy part; the live daemon
        # runs synchronisation on the event loop and only those updates on its worker thread.
        self._motion_due = False
        self._gps_due = False

    #: time constant (s) of the mean velocity that decides "keeping station": wave-induced
    #: surge and sway (tenths of m/s at wave periods) must not flip the decision
    SPEED_TAU_S = 60.0

    def _mean_speed(self, o: BodyVelocity) -> None:
        if not (math.isfinite(o.u_m_s) and math.isfinite(o.v_m_s)):
            return
        if self._uv is None:
            self._uv = (o.u_m_s, o.v_m_s, o.t_valid_ns)
        else:
            u, v, t = self._uv
            a = min(1.0, max(0.0, (o.t_valid_ns - t) / 1e9 / self.SPEED_TAU_S))
            self._uv = (u + a * (o.u_m_s - u), v + a * (o.v_m_s - v), o.t_valid_ns)
        self._speed = math.hypot(self._uv[0], self._uv[1])

    def process(self, samples: Sequence[Sample]) -> list[Record]:
        # One sample at a time: what the estimators see after each sample depends only on the
        # samples before it, never on how the live loop happened to batch them, so live and
        # replay agree exactly (with a whole batch at once, a motion sample would get a heading
        # interpolated from gyro samples later in the same batch).
        hs = self.cfg.sync.heading
        ws = self.cfg.sync.water_speed
        update = self.sync.update
        recs: list[Record] = []
        for s in samples:
            p = s.payload
            if s.sensor == hs and isinstance(p, Heading) and p.heading_deg is not None and \
                    not p.magnetic:
                self.headings.add(s.t_valid_ns, p.heading_deg)
            elif ws is not None and s.sensor == ws and isinstance(p, WaterSpeed):
                self._logs.append(s)
            outs = update((s,))
            if outs or self._logs:
                recs += self._derive(outs)
        return recs

    def finish(self) -> list[Record]:
        recs = self._derive(self.sync.flush())
        recs += self._feed_motion()
        recs += self._feed_gps()
        return recs

    def _derive(self, outs: list[SyncOutput]) -> list[Record]:
        if not outs and not self._logs:
            return []  # nothing to record or to feed the estimators (most frames)
        recs = [_record(o) for o in outs]
        if self.motion_rao is not None:
            due = False
            for o in outs:
                if isinstance(o, BodyVelocity):
                    self._mean_speed(o)
                elif isinstance(o, MotionRef) and o.heave_m is not None and \
                        self._speed < self.MOTION_RAO_MAX_SPEED_M_S:
                    # the heading known now, not after later gyro samples arrived
                    t = o.t_valid_ns
                    due |= self._motion_feed.add(t, (t, o.heave_m, o.roll_deg, o.pitch_deg,
                                                     self.headings.at(t)))
            if due:
                if self.defer_heavy:
                    self._motion_due = True
                else:
                    recs += self._feed_motion()
        if self.gps_velocity is not None:
            vel = [o for o in outs if isinstance(o, BodyVelocity)]
            feed: list[object] = [*self._logs, *vel]
            feed.sort(key=lambda x: getattr(x, "t_valid_ns", 0))
            self._logs = []
            due = False
            for x in feed:
                due |= self._gps_feed.add(int(getattr(x, "t_valid_ns", 0)), x)
            if due:
                if self.defer_heavy:
                    self._gps_due = True
                else:
                    recs += self._feed_gps()
        return recs

    def take_heavy(self) -> HeavyJob | None:
        """The estimator updates that came due in :meth:`process` calls since the last call
        (with :attr:`defer_heavy`), as one job for a worker thread; None when there are none.

        The estimators get the same inputs in the same order as when fed inside
        :meth:`process` (their held inputs, and any held after the due one, which changes
        nothing: they are batch-invariant), so they give the same estimates.
        """
        motion, gps = self._motion_due, self._gps_due
        if not (motion or gps):
            return None
        self._motion_due = self._gps_due = False
        # The held inputs are taken now, on the caller's thread: the next process() call then
        # holds into a fresh list while the job runs.
        rows = self._motion_feed.take() if motion else []
        samples = self._gps_feed.take() if gps else []

        def job() -> list[Record]:
            return self._update_motion(rows) + self._update_gps(samples)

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
        v = np.array([r[1:] for r in rows], dtype=np.float64)
        ests = self.motion_rao.update(t, v[:, 0], v[:, 1], v[:, 2], v[:, 3])
        return [Record("/waves/motion_rao", "gateway.WavesMotionRao", e.window_end_ns,
                       e.window_end_ns, e.to_message()) for e in ests]

    def _feed_gps(self) -> list[Record]:
        if self.gps_velocity is None or not self._gps_feed.items:
            return []
        return self._update_gps(self._gps_feed.take())

    def _update_gps(self, samples: list[Any]) -> list[Record]:
        if self.gps_velocity is None or not samples:
            return []
        return [Record("/waves/gps_velocity", "gateway.WavesGpsVelocity", g.window_end_ns,
                       g.window_end_ns, g.to_message())
                for g in self.gps_velocity.update_samples(samples)]


def processors_for(cfg: GatewayConfig) -> Sequence[Processor]:
    """The processing chain of ``cfg``: synchronisation when ``[sync]`` names a velocity or a
    motion sensor (empty otherwise)."""
    out: list[Processor] = []
    if cfg.sync.velocity or cfg.sync.motion:
        out.append(SyncProcessor(cfg))
    return out
