"""The live daemon: transports -> pipelines -> bus -> recorder and outputs, plus the status side.

:class:`Gateway` builds the chain (:func:`gateway.chain.build_chain`: the buses, one
:class:`~gateway.pipeline.SensorPipeline` per configured sensor, the processors), gives each
pipeline its transport and subscribes the recorder and the configured outputs to the record bus.
Once a status interval it re-measures the clock, checks every sensor for silence, publishes
``/gateway/status``, tells systemd (``STATUS=``) and (less often) logs a summary; a separate task
sends ``WATCHDOG=1`` from the event loop, so a stalled loop gets the service restarted; every few
seconds the disk limits of the recordings directory are enforced off the loop. ``READY=1`` goes out
once the recorder is open and every transport is running; ``run`` returns when ``stop`` is set,
after ``STOPPING=1``, the processors' last epochs (as a replay's end publishes them), a bounded
close of the outputs and a clean close of the recording (summary and index).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import functools
import logging
import os
import resource
import signal
import socket
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path

from gateway import __version__
from gateway.bus import AsyncQueue, Bus
from gateway.chain import build_chain
from gateway.clock import Clock
from gateway.config import GatewayConfig, SensorConfig
from gateway.errors import ConfigError, GatewayError
from gateway.health import HealthMonitor
from gateway.notify import Notifier
from gateway.outputs import OUTPUTS
from gateway.pipeline import SensorPipeline
from gateway.processor import HeavyJob, Processor
from gateway.recording import Recorder
from gateway.retention import enforce
from gateway.samples import Record, Sample
from gateway.transports import open_stream
from gateway.transports.base import StreamTransport
from gateway.transports.udp import DEFAULT_SERIAL_BAUD, UdpTransport, parse_mavlink_url


def _boot_id() -> str:
    """The kernel's boot id (``/proc/sys/kernel/random/boot_id``), else ``$GATEWAY_BOOT_ID``.

    The service unit hides ``/proc/sys`` (``ProcSubset=pid``) and passes the boot id as
    ``Environment=GATEWAY_BOOT_ID=%b`` instead (systemd's 32 hex digits); both spellings give the
    same dashed form, so statuses of one boot compare equal whichever source they had.
    """
    try:
        text = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        text = os.environ.get("GATEWAY_BOOT_ID", "").strip()
    try:
        return str(uuid.UUID(text)) if text else ""
    except ValueError:
        log.warning("ignoring a boot id that is not one: %r", text[:64])
        return ""


log = logging.getLogger("gateway")

#: This boot's id: monotonic stamps compare only within one boot.
BOOT_ID = _boot_id()


def _mavlink_transport(cfg: GatewayConfig, s: SensorConfig, sink: SensorPipeline
                       ) -> StreamTransport:
    """The transport of a ``mavlink`` sensor's ``url`` (pymavlink connection string)."""
    url = str(s.options.get("url", ""))
    try:
        ep = parse_mavlink_url(url)
    except ValueError as e:
        raise ConfigError(cfg.path, f"sensors ({s.name}).url", str(e)) from None
    if ep.kind in ("udpin", "udpout"):
        return UdpTransport(url, 0, sink, name=s.name)
    if ep.kind == "tcp":
        return open_stream(f"socket://{ep.host}:{ep.port}", 0, sink, name=s.name)
    return open_stream(ep.device, ep.baudrate or s.baudrate or DEFAULT_SERIAL_BAUD, sink,
                       name=s.name)


def _transport(cfg: GatewayConfig, sink: SensorPipeline) -> StreamTransport:
    """The transport that feeds ``sink`` from its sensor's device (port, CAN bus, MAVLink URL)."""
    s = sink.cfg
    if s.transport == "stream":
        assert s.port is not None
        return open_stream(s.port, s.baudrate, sink, name=s.name)
    if s.transport == "can":
        from gateway.transports.can import CanTransport  # python-can: only when used

        return CanTransport(s.options, sink, name=s.name)
    if s.transport == "mavlink":
        return _mavlink_transport(cfg, s, sink)
    raise GatewayError(f"sensor {s.name}: the {s.transport} transport is not available in this "
                       "version")


#: Descriptors the daemon needs besides its outputs' clients: sensors, the recording, the
#: notify and log sockets, the event loop's own, connections being refused.
FD_HEADROOM = 256


def _raise_fd_limit(need: int) -> None:
    """Raise the soft limit on open files to ``need`` (at most the hard limit; no privilege
    needed), so that the outputs' client caps can be reached without ``EMFILE``."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or soft >= need:
        return
    new = need if hard == resource.RLIM_INFINITY else min(need, hard)
    if new > soft:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (new, hard))
        except (OSError, ValueError) as e:
            log.warning("cannot raise the open-file limit to %d: %s", new, e)
            return
    if new < need:
        log.warning("open-file limit %d is below the %d the outputs' client caps need "
                    "(LimitNOFILE= in the unit)", new, need)


class Gateway:
    """The running gateway for one config.

    Parameters
    ----------
    cfg : GatewayConfig
        A validated config.
    clock : Clock, optional
        Default: the live host clock.
    on_status : callable, optional
        Called with every status message (the demo's live view, tests).
    notifier : Notifier, optional
        Default: ``$NOTIFY_SOCKET`` (a no-op when not under systemd).
    """

    #: seconds between enforcements of the recordings directory's disk limits
    RETENTION_EVERY_S = 10.0

    def __init__(self, cfg: GatewayConfig, *, clock: Clock | None = None,
                 on_status: Callable[[dict[str, object]], None] | None = None,
                 notifier: Notifier | None = None) -> None:
        self.cfg = cfg
        self.clock = clock or Clock()
        self.notifier = notifier or Notifier()
        self.health = HealthMonitor({s.name: s.expected_interval_s for s in cfg.sensors},
                                    factor=cfg.status.silence_factor,
                                    default_timeout_s=cfg.status.silence_default_s)
        self._was_recording = True
        self.on_status = on_status
        self.recorder: Recorder | None = None
        if cfg.record.enabled:
            rc = cfg.record
            self.recorder = Recorder(
                Path(rc.dir), prefix=rc.prefix,
                rotate_bytes=None if rc.rotate_size_mb is None
                else int(rc.rotate_size_mb * 1024 * 1024),
                rotate_s=None if rc.rotate_minutes is None else rc.rotate_minutes * 60.0,
                flush_s=rc.flush_interval_s, queue_size=rc.queue_size,
                file_metadata={"gateway.config": {"toml": cfg.text, "path": cfg.path,
                                                  "version": __version__}},
                utc_now_ns=self.clock.now_utc_ns,
            )
        # Every pipeline declares its raw topic as it is built: the recorder exists by now.
        chain = build_chain(cfg, self.clock,
                            declare=self.recorder.declare if self.recorder else None)
        self.records: Bus[Record] = chain.records
        self.samples: Bus[Sample] = chain.samples
        if self.recorder is not None:
            rec = self.recorder

            def to_recorder(batch: Sequence[Record]) -> bool:
                rec.submit(batch)
                return True

            self.records.subscribe("recorder", to_recorder)
        self.pipelines: list[SensorPipeline] = list(chain.pipelines.values())
        # The one step only the daemon takes: a device per pipeline.
        self.transports: list[StreamTransport] = [_transport(cfg, p) for p in self.pipelines]
        self.processors: list[Processor] = chain.processors
        for proc in self.processors:
            # estimator updates go to the worker thread (see _processing_loop)
            proc.defer_heavy = True
        self._proc_queue: AsyncQueue[Sample] | None = None
        if self.processors:
            # Bounded: if the processors fall behind, samples are dropped (counted in the bus
            # stats of /gateway/status) rather than memory growing.
            self._proc_queue = AsyncQueue(50_000)
            # One BLAS thread: the estimators' products are small, and a pool of spinning BLAS
            # threads on a ship's few cores takes them from the event loop (an under-way update
            # took 6-16 ms with the pool, 4 ms without, on 2 cores).
            from threadpoolctl import threadpool_limits

            self._blas_limits = threadpool_limits(limits=1, user_api="blas")
            self.samples.subscribe("processors", self._proc_queue.offer)
        self.outputs = []
        for i, o in enumerate(cfg.outputs):
            try:
                out = OUTPUTS[o.kind](**o.options)
            except OSError as e:
                raise ConfigError(cfg.path, f"outputs[{i}]", f"cannot set up {o.kind}: {e}"
                                  ) from None
            self.outputs.append(out)
            self.records.subscribe(f"output-{i}-{o.kind}", out.offer)
        self.status_count = 0
        self.stopped = asyncio.Event()

    # -- status ------------------------------------------------------------------------------

    def status(self) -> dict[str, object]:
        now = self.clock.mono_ns()
        sensors = {}
        for p in self.pipelines:
            ps = p.status(now)
            ps["silent"] = self.health.silent[p.name]
            sensors[p.name] = ps
        msg: dict[str, object] = {
            "sensors": sensors,
            "bus": {"records": self.records.stats(), "samples": self.samples.stats()},
            # mono_ns and boot_id give the statuses their write order whatever the wall clock
            # did (gateway inspect shows the last one written, not the last in UTC)
            "clock": {"offset_ns": self.clock.offset_ns, "steps": self.clock.steps,
                      "mono_ns": now, "boot_id": BOOT_ID},
        }
        if self.recorder is not None:
            st = self.recorder.stats
            msg["recorder"] = {
                "recording": st.recording, "file": str(st.current_path or ""),
                "messages_written": st.messages_written, "bytes_written": st.bytes_written,
                "dropped": st.dropped, "queue_depth": st.queue_depth,
                "write_errors": st.write_errors, "files": st.files_opened,
                "last_error": st.last_error or "",
            }
        if self.outputs:
            msg["outputs"] = {f"{i}": o.stats() for i, o in enumerate(self.outputs)}
        return msg

    def _check_health(self) -> None:
        now = self.clock.mono_ns()
        changes = self.health.check(now, [(p.name, p.link.last_frame_mono_ns)
                                          for p in self.pipelines])
        t = self.clock.utc_ns(now)
        for ch in changes:
            if ch.silent:
                log.warning("%s: silent (no frame for more than %.1f s)", ch.sensor, ch.timeout_s)
            else:
                log.info("%s: data again", ch.sensor)
            ev: dict[str, object] = {"kind": "silent" if ch.silent else "recovered",
                                     "sensor": ch.sensor, "timeout_s": ch.timeout_s}
            if ch.age_s is not None:
                ev["age_s"] = ch.age_s
            self.records.publish([Record("/gateway/events", "gateway.Event", t, t, ev)])
        if self.recorder is not None:
            recording = self.recorder.stats.recording
            if recording != self._was_recording:
                self._was_recording = recording
                if recording:
                    log.warning("recording again: %s", self.recorder.stats.current_path)
                else:
                    log.error("NOT RECORDING (%s); sensors are still read and published",
                              self.recorder.stats.last_error)

    def status_line(self, msg: dict[str, object]) -> str:
        """The one-line summary systemd shows (``STATUS=``)."""
        sensors = msg["sensors"]
        assert isinstance(sensors, dict)
        parts = []
        for name, s in sensors.items():
            state = ("SILENT" if s["silent"] else "ok") if s["connected"] else "DOWN"
            parts.append(f"{name} {state} {s['frames']}")
        rec = msg.get("recorder")
        if isinstance(rec, dict):
            parts.append("recording" if rec["recording"] else "NOT RECORDING")
        return "; ".join(parts)

    def publish_status(self) -> dict[str, object]:
        step = self.clock.refresh()
        if step is not None:
            t = self.clock.utc_ns(step.t_mono_ns)
            log.warning("system clock stepped by %+.3f s", step.delta_ns / 1e9)
            self.records.publish([Record("/gateway/events", "gateway.Event", t, t, {
                "kind": "clock_step", "detail": "wall clock moved against the monotonic clock",
                "delta_s": step.delta_ns / 1e9})])
        self._check_health()
        msg = self.status()
        t = self.clock.now_utc_ns()
        self.records.publish([Record("/gateway/status", "gateway.Status", t, t, msg)])
        self.notifier.status(self.status_line(msg))
        self.status_count += 1
        if self.on_status is not None:
            self.on_status(msg)
        return msg

    def log_status(self, msg: dict[str, object]) -> None:
        sensors = msg["sensors"]
        assert isinstance(sensors, dict)
        for name, s in sensors.items():
            log.info("%s: %s frames, %s checksum errors, %s resyncs, %s reconnects, %s",
                     name, s["frames"], s["checksum_errors"], s["resyncs"], s["reconnects"],
                     "connected" if s["connected"] else "NOT CONNECTED")

    async def _status_loop(self, stop: asyncio.Event) -> None:
        interval = self.cfg.status.interval_s
        every = max(1, round(self.cfg.status.log_interval_s / interval))
        loop = asyncio.get_running_loop()
        next_t = loop.time() + interval
        while not stop.is_set():
            await asyncio.sleep(max(0.0, next_t - loop.time()))  # run() cancels it at stop
            if stop.is_set():
                break
            next_t += interval
            msg = self.publish_status()
            if self.status_count % every == 0:
                self.log_status(msg)

    def _process(self, batch: list[Sample]) -> tuple[list[Record], list[HeavyJob]]:
        """The processors' light part (synchronisation), on the event loop: its records, and the
        estimator updates that came due, for the worker thread."""
        out: list[Record] = []
        jobs: list[HeavyJob] = []
        for p in self.processors:
            try:
                out += p.process(batch)
                job = p.take_heavy()
                if job is not None:
                    jobs.append(job)
            except Exception:  # a processor bug must not take the daemon (or the recording) down
                log.exception("processor %s failed on a batch of %d samples; batch skipped",
                              type(p).__name__, len(batch))
        return out, jobs

    @staticmethod
    def _run_heavy(jobs: list[HeavyJob]) -> list[Record]:
        out: list[Record] = []
        for job in jobs:
            try:
                out += job()
            except Exception:
                log.exception("estimator update failed; its estimate is skipped")
        return out

    #: How often queued samples go to the processors. Handing each read's samples over at once
    #: (some 50 a second at the demo's load) cost the event loop more than the processing
    #: itself; the processors' output does not depend on how the samples are batched, and 0.1 s
    #: is far below any estimator's update interval.
    PROCESS_INTERVAL_S = 0.1

    async def _processing_loop(self, stop: asyncio.Event) -> None:
        # Synchronisation (tens of microseconds a tick) runs here on the event loop; estimator
        # updates (up to hundreds of milliseconds, every few seconds) on one worker thread, which
        # the loop awaits before the next tick, so that everything stays in order. A hop to the
        # worker on every tick cost more (two thread wake-ups) than the synchronisation itself.
        # The ticks are plain sleeps: ``wait_for(stop.wait(), timeout)`` made and cancelled a task
        # per tick, some 8 % of the daemon's CPU at the demo's load. run() does not cancel this
        # loop: once ``stop`` is set it ends within a tick, after a last pass over what arrived.
        assert self._proc_queue is not None
        q = self._proc_queue
        loop = asyncio.get_running_loop()

        async def tick() -> None:
            batch = q.take_all()
            if batch:
                recs, jobs = self._process(batch)
                if recs:
                    self.records.publish(recs)
                if jobs:
                    recs = await loop.run_in_executor(ex, self._run_heavy, jobs)
                    if recs:
                        self.records.publish(recs)

        with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="processors") as ex:
            while not stop.is_set():
                await asyncio.sleep(self.PROCESS_INTERVAL_S)
                await tick()
            await tick()  # what arrived during the last pass
            # End of input, as at the end of a replay: the epochs the synchroniser still holds
            # (waiting for later samples that will not come) and the estimators' held inputs
            # are published, so that live and replay end alike.
            recs = await loop.run_in_executor(ex, self._finish_processors)
            if recs:
                self.records.publish(recs)

    def _finish_processors(self) -> list[Record]:
        out: list[Record] = []
        for p in self.processors:
            p.defer_heavy = False  # we are on the worker thread: updates run here, as in replay
            try:
                out += p.finish()
            except Exception:
                log.exception("processor %s failed at stop; what it held is lost",
                              type(p).__name__)
        return out

    async def _watchdog_loop(self, stop: asyncio.Event, interval_s: float) -> None:
        # From the event loop itself: if the loop stalls, the pings stop and systemd restarts us.
        while not stop.is_set():
            self.notifier.watchdog()
            await asyncio.sleep(interval_s)  # run() cancels it at stop

    async def _retention_loop(self, stop: asyncio.Event) -> None:
        rc = self.cfg.record
        if self.recorder is None or (rc.max_total_gb is None and rc.min_free_gb is None):
            return
        rec = self.recorder
        loop = asyncio.get_running_loop()
        max_total = None if rc.max_total_gb is None else int(rc.max_total_gb * 1e9)
        min_free = None if rc.min_free_gb is None else int(rc.min_free_gb * 1e9)
        while not stop.is_set():
            current = rec.stats.current_path
            job = functools.partial(enforce, Path(rc.dir), rc.prefix, max_total_bytes=max_total,
                                    min_free_bytes=min_free,
                                    protect={current} if current else set())
            try:
                await loop.run_in_executor(None, job)
            except OSError as e:
                log.warning("disk limits: %s", e)
            await asyncio.sleep(self.RETENTION_EVERY_S)  # run() cancels it at stop

    # -- run ---------------------------------------------------------------------------------

    async def run(self, stop: asyncio.Event, on_ready: Callable[[], None] | None = None) -> None:
        """Read, record and publish until ``stop`` is set; then close the recording cleanly."""
        # The outputs first: one that cannot start (a bind address that is not this host's, a
        # port in use) is a config error (exit 2) naming its table, like one that cannot be set
        # up in __init__, and nothing else has been opened yet (no recording file, no device).
        # Before, the OSError escaped after the recorder had opened its file: a traceback and
        # exit 1.
        # an output's descriptors: one a client, unless it says otherwise (foxglove: three)
        _raise_fd_limit(sum(int(getattr(o, "descriptors", o.max_clients)) for o in self.outputs)
                        + FD_HEADROOM)
        try:
            for i, out in enumerate(self.outputs):
                try:
                    await out.start()
                except OSError as e:
                    # a name the resolver says does not exist is a bad value, like one that
                    # __init__ refuses; an address or port the host refuses cannot be started
                    verb = "set up" if isinstance(e, socket.gaierror) else "start"
                    raise ConfigError(self.cfg.path, f"outputs[{i}]",
                                      f"cannot {verb} {self.cfg.outputs[i].kind}: {e}"
                                      ) from None
            if self.recorder is not None:
                self.recorder.start()  # raises RecorderError before any device is opened
        except BaseException:
            for out in self.outputs:  # close() is safe on an output that never started
                await out.close()
            raise
        if self.recorder is not None:
            t = self.clock.now_utc_ns()
            self.records.publish([Record("/gateway/events", "gateway.Event", t, t, {
                "kind": "started", "detail": f"gateway {__version__}, config {self.cfg.path}"})])
        tasks = [asyncio.create_task(tr.run(stop), name=f"transport-{tr.name}")
                 for tr in self.transports]
        tasks.append(asyncio.create_task(self._status_loop(stop), name="status"))
        tasks.append(asyncio.create_task(self._retention_loop(stop), name="retention"))
        processing: asyncio.Task[None] | None = None
        if self._proc_queue is not None:
            processing = asyncio.create_task(self._processing_loop(stop), name="processors")
            tasks.append(processing)
        wd = self.notifier.watchdog_interval_s()
        if wd is not None:
            tasks.append(asyncio.create_task(self._watchdog_loop(stop, wd), name="watchdog"))
        await asyncio.sleep(0)  # let every transport make its first open attempt
        self.notifier.ready(f"reading {len(self.transports)} sensors")
        if on_ready is not None:
            on_ready()
        try:
            await stop.wait()
        finally:
            self.notifier.stopping("closing the recording")
            for task in tasks:
                # The processing loop ends by itself within a tick once ``stop`` is set, having
                # processed the samples that arrived last (an estimator update under way cannot
                # be cancelled anyway); cancelled only when run() itself was (stop not set).
                if not task.done() and (task is not processing or not stop.is_set()):
                    task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            self.publish_status()  # the final counters land in the file
            self.log_status(self.status())
            for out in self.outputs:
                await out.close()
            if self.recorder is not None:
                await asyncio.get_running_loop().run_in_executor(None, self.recorder.close)
                st = self.recorder.stats
                log.info("recording closed: %d files, the last %s", st.files_opened,
                         st.files_written[-1] if st.files_written else "(none)")
            self.stopped.set()


def install_signal_handlers(stop: asyncio.Event, gw: Gateway | None = None) -> None:
    """SIGTERM and SIGINT set ``stop`` (the recording is then closed with its index); SIGHUP
    (``systemctl reload``) starts a new recording file without dropping data."""
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    if gw is not None and gw.recorder is not None:
        rec = gw.recorder

        def rotate() -> None:
            log.info("SIGHUP: starting a new recording file")
            rec.rotate()

        loop.add_signal_handler(signal.SIGHUP, rotate)


async def run_gateway(cfg: GatewayConfig, on_ready: Callable[[], None] | None = None) -> None:
    """``gateway run``: the daemon in the foreground until SIGTERM/SIGINT."""
    stop = asyncio.Event()
    gw = Gateway(cfg)
    install_signal_handlers(stop, gw)
    await gw.run(stop, on_ready=on_ready)
