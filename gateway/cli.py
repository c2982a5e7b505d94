"""The ``gateway`` command: run, demo, simulate, inspect, check-config.

Exit status (``docs/interfaces.md``): 0 on success, 2 on bad usage or a bad config (the message
names the file, key and reason), 1 on any other failure.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import math
import os
import sys
from collections.abc import Coroutine, Sequence
from typing import Any, TypeVar

from gateway import __version__
from gateway.errors import ConfigError, GatewayError
from gateway.outpath import UsageError

_T = TypeVar("_T")

DEFAULT_CONFIG = "/etc/gateway/gateway.toml"
log = logging.getLogger("gateway")


_SYSLOG_PRIORITY = {logging.DEBUG: 7, logging.INFO: 6, logging.WARNING: 4, logging.ERROR: 3,
                    logging.CRITICAL: 2}


class _JournalFormatter(logging.Formatter):
    """``<N>name: message``: journald takes ``<N>`` as the priority and adds its own timestamp."""

    def format(self, record: logging.LogRecord) -> str:
        prio = _SYSLOG_PRIORITY.get(record.levelno, 6)
        return f"<{prio}>{record.name}: {record.getMessage()}"


def setup_logging(level: str = "INFO") -> None:
    """Log to stderr; under systemd (``JOURNAL_STREAM`` set) without duplicate timestamps."""
    handler = logging.StreamHandler(sys.stderr)
    if os.environ.get("JOURNAL_STREAM"):
        handler.setFormatter(_JournalFormatter())
    else:
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(getattr(logging, level.upper(), logging.INFO))


def _cmd_check_config(args: argparse.Namespace) -> int:
    from gateway.config import describe, load_config

    cfg = load_config(args.config)
    print(describe(cfg))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from gateway.config import load_config
    from gateway.daemon import run_gateway

    cfg = load_config(args.config)  # exits 2 before any device is opened
    _run_loop(run_gateway(cfg))
    return 0


def _run_loop(main: Coroutine[Any, Any, _T]) -> _T:
    """Run the daemon's event loop: uvloop's (libuv) when it is installed, as it is on Linux and
    macOS, else asyncio's own; ``GATEWAY_EVENT_LOOP=asyncio`` in the environment picks asyncio's.

    At the demo's load the gateway is woken some 180 times a second by byte-paced serial reads,
    and the loop's own Python code per wake-up was the largest part of its CPU; uvloop takes
    about 14 % of the process's CPU off (measured side by side, ``benchmarks/bench_load.py``).
    """
    if os.environ.get("GATEWAY_EVENT_LOOP", "").strip().lower() != "asyncio":
        try:
            import uvloop
        except ImportError:
            pass
        else:
            return uvloop.run(main)
    return asyncio.run(main)


def _cmd_inspect(args: argparse.Namespace) -> int:
    from gateway.inspect import format_report, inspect_files

    print(format_report(inspect_files(args.files)))
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from gateway.clock import iso_utc
    from gateway.config import load_config
    from gateway.outpath import check_output
    from gateway.processing import processors_for
    from gateway.replay import replay

    speed = None if args.fast or args.speed is None else args.speed
    if speed is not None and not (math.isfinite(speed) and speed > 0):
        raise ConfigError("<command line>", "--speed", "must be a finite number greater than 0")
    # Before anything is opened: the output must not be an input (nor the config).
    out = None
    if args.output is not None:
        out = check_output(args.output, [*args.files, *([args.config] if args.config else [])])
    cfg = load_config(args.config) if args.config else None
    view = _foxglove_view(args.foxglove) if args.foxglove is not None else None
    try:
        st = replay([Path(f) for f in args.files], out, cfg, speed=speed,
                    processors_factory=processors_for,
                    on_records=view.offer if view is not None else None,
                    on_schema=view.adopt_schema if view is not None else None)
    except OSError as e:  # the output cannot be written (permissions, disk full)
        print(f"gateway replay: {e}", file=sys.stderr)
        return 1
    finally:
        if view is not None:
            view.close()
    for name, t, gap in st.gaps:
        print(f"gap: {name} silent for {gap:.1f} s before {iso_utc(t)}", file=sys.stderr)
    for what in st.truncated:
        print(f"truncated: {what}; replayed as far as it goes", file=sys.stderr)
    for (name, reason), n in st.skipped.items():
        print(f"skipped: {name}: {n} raw message{'s' if n != 1 else ''} ({reason})",
              file=sys.stderr)
    for what in st.damaged:
        print(f"damaged: {what}; the rest replayed", file=sys.stderr)
    return 0


def _cmd_reprocess(args: argparse.Namespace) -> int:
    """``gateway reprocess``: the arguments checked before anything is opened (exit 2), Ray and
    pyarrow present (else one line naming the extra, exit 2), then plan and run
    (:mod:`gateway.fleet`); exit 1 when a span failed (each reported, the rest done)."""
    from pathlib import Path

    from gateway.fleet import MISSING_EXTRA

    if args.workers is not None and args.workers < 1:
        raise ConfigError("<command line>", "--workers", f"must be 1 or more (got {args.workers})")
    if args.span_gap is not None and not (math.isfinite(args.span_gap) and args.span_gap > 0):
        raise ConfigError("<command line>", "--span-gap", "must be a finite number of seconds "
                          f"greater than 0 (got {args.span_gap})")
    if args.split is not None and not (math.isfinite(args.split) and 0 < args.split <= 8760):
        raise ConfigError("<command line>", "--split", "must be a number of hours greater than "
                          f"0, at most 8760 (got {args.split})")
    if args.warmup is not None:
        if args.split is None:
            raise UsageError("--warmup: only with --split HOURS")
        if not (math.isfinite(args.warmup) and args.warmup >= 0):
            raise ConfigError("<command line>", "--warmup", "must be a finite number of seconds, "
                              f"0 or more (got {args.warmup})")
    if not 0 <= args.retries <= 100:
        raise ConfigError("<command line>", "--retries", f"must be 0..100 (got {args.retries})")
    if args.vessel is not None and not args.vessel.strip():
        raise ConfigError("<command line>", "--vessel", "must not be empty")
    if args.ray is not None and not args.ray.strip():
        raise ConfigError("<command line>", "--ray", "must be a cluster address (host:port, "
                          "ray://host:port or auto)")
    outdir = Path(args.output)
    if outdir.exists() and not outdir.is_dir():
        raise UsageError(f"-o {args.output}: not a directory")
    for f in args.recordings:
        if not Path(f).exists():
            raise UsageError(f"{f}: no such file or directory")
        if outdir.exists() and os.path.samefile(f, outdir):
            raise UsageError(f"-o {args.output}: is one of the recordings' directories")
    try:
        import pyarrow  # noqa: F401
        import ray  # noqa: F401
    except ImportError:
        print(MISSING_EXTRA, file=sys.stderr)
        return 2
    from gateway.fleet.plan import plan_run
    from gateway.fleet.tasks import reprocess

    spans = plan_run(args.recordings, outdir, config=args.config, vessel=args.vessel,
                     span_gap_s=args.span_gap, split_s=None if args.split is None
                     else args.split * 3600.0, warmup_s=args.warmup)
    res = reprocess(spans, outdir, config_path=args.config, workers=args.workers,
                    address=args.ray, retries=args.retries)
    return 1 if res.failed else 0


def _foxglove_view(spec: str) -> Any:
    """``--foxglove [BIND:]PORT``: a started Foxglove live view on a thread of its own (exit 2
    for a bad value or a port that cannot be had, before anything is read)."""
    from gateway.config import host_problem
    from gateway.outputs.foxglove_ws import ThreadedFoxglove

    bind, _, port_text = spec.rpartition(":")
    bind = bind.strip("[]") or "127.0.0.1"
    why = host_problem(bind)
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535 or why:
        raise ConfigError("<command line>", "--foxglove",
                          why or f"must be PORT or BIND:PORT with a port 0..65535 (got {spec!r})")
    view = ThreadedFoxglove(bind=bind, port=int(port_text))
    try:
        view.start()
    except OSError as e:
        raise ConfigError("<command line>", "--foxglove", f"cannot serve on {spec}: {e}"
                          ) from None
    print(f"gateway replay: live view on {view.out.url} (Foxglove or Lichtblick: Open "
          "connection > Foxglove WebSocket; layout config/foxglove/gateway-layout.json)",
          file=sys.stderr, flush=True)
    return view


def _cmd_import(args: argparse.Namespace) -> int:
    from gateway.importer import main_import
    from gateway.outpath import check_output

    # SENSOR=LOG: a malformed assignment is the importer's to report; the logs and the config
    # must survive a wrong -o either way.
    logs = [a.partition("=")[2] for a in args.assignments if a.partition("=")[2]]
    check_output(args.output, [*logs, args.config])
    return main_import(args)


def _cmd_report(args: argparse.Namespace) -> int:
    if args.fleet is not None:
        from gateway.report_fleet import main_report_fleet

        if args.files:
            raise UsageError(f"--fleet: draws a fleet table, not recordings ({args.files[0]})")
        return main_report_fleet(args.fleet, args.vessel, args.output or "season.png",
                                 date_from=args.date_from, date_to=args.date_to,
                                 all_estimates=args.all_estimates)
    for flag, given in (("--vessel", args.vessel), ("--from", args.date_from),
                        ("--to", args.date_to), ("--all", args.all_estimates or None)):
        if given is not None:
            raise UsageError(f"{flag}: only with --fleet OUTDIR")
    if not args.files:
        raise UsageError("FILE.mcap: give one or more recordings, or --fleet OUTDIR")
    from gateway.report import main_report

    return main_report(args.files, args.output or "report.png")


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from gateway.demo import run_demo, run_fast

    if args.fast:
        rec = Path(args.recordings).resolve()
        rec.mkdir(parents=True, exist_ok=True)
        return run_fast(args.sim_duration, rec, underway=args.underway)
    if not -1 <= args.foxglove_port <= 65535:
        raise ConfigError("<command line>", "--foxglove-port", "must be -1 (none) or 0..65535 "
                          f"(got {args.foxglove_port})")
    return _run_loop(run_demo(duration_s=args.duration, recordings=args.recordings,
                              underway=args.underway,
                              foxglove_port=None if args.foxglove_port < 0
                              else args.foxglove_port))


def _cmd_simulate(args: argparse.Namespace) -> int:
    from gateway.sim.runner import simulate

    return simulate(config=args.config, run_dir=args.dir, duration_s=args.duration,
                    truth=args.truth, offline=args.offline, gateway_config=args.gateway_config)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="gateway",
        description="Onboard sensor gateway: read, timestamp and record ship sensors.")
    p.add_argument("--version", action="version", version=f"gateway {__version__}")
    p.add_argument("--log-level", default=os.environ.get("GATEWAY_LOG_LEVEL", "INFO"),
                   choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="the daemon: read every configured sensor and record")
    r.add_argument("-c", "--config", default=DEFAULT_CONFIG,
                   help=f"config file (default {DEFAULT_CONFIG})")
    r.set_defaults(func=_cmd_run)

    c = sub.add_parser("check-config", help="validate a config and print what would run")
    c.add_argument("-c", "--config", default=DEFAULT_CONFIG)
    c.set_defaults(func=_cmd_check_config)

    i = sub.add_parser("inspect", help="topics, counts, rates, gaps and errors of recordings")
    i.add_argument("files", nargs="+", metavar="FILE.mcap")
    i.set_defaults(func=_cmd_inspect)

    rp = sub.add_parser("replay", help="recorded raw bytes back through the drivers and "
                                       "estimators; derived topics to OUT")
    rp.add_argument("files", nargs="+", metavar="FILE.mcap")
    rp.add_argument("-c", "--config", default=None,
                    help="config to use instead of the one stored in the recording")
    rp.add_argument("-o", "--output", default=None, metavar="OUT.mcap",
                    help="the file to write (replaced if it exists; never one of the inputs, "
                         "the config or a directory)")
    pace = rp.add_mutually_exclusive_group()
    pace.add_argument("--fast", action="store_true", help="as fast as possible (default)")
    pace.add_argument("--speed", type=float, default=None, metavar="X",
                      help="paced at X times real time; a silence or jump in the recording "
                           "longer than the gap threshold (5 s) is a gap, waited for 5/X s only")
    rp.add_argument("--foxglove", default=None, metavar="[BIND:]PORT",
                    help="also serve the replayed records as a Foxglove live view (the "
                         "foxglove output: ws://127.0.0.1:PORT by default); with --speed X "
                         "the recording is watched at that pace")
    rp.set_defaults(func=_cmd_replay)

    rq = sub.add_parser("reprocess", help="ashore: many ships' recordings replayed on Ray, one "
                                          "task per continuous span; derived MCAPs, a manifest "
                                          "and a Parquet fleet table in OUTDIR (extra: fleet)")
    rq.add_argument("recordings", nargs="+", metavar="RECORDINGS",
                    help="MCAP files, or directories searched for *.mcap (several ships mixed)")
    rq.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                    help="the output directory (made if missing); a rerun skips the spans its "
                         "manifest records as done")
    rq.add_argument("-c", "--config", default=None,
                    help="one config for every recording instead of each one's stored config")
    rq.add_argument("--workers", type=int, default=None, metavar="N",
                    help="local Ray instance with N CPUs (default: this machine's); with --ray, "
                         "at most N tasks at once")
    rq.add_argument("--ray", default=None, metavar="ADDRESS",
                    help="a Ray cluster to run on instead (shared file system for the paths)")
    rq.add_argument("--vessel", default=None, metavar="NAME",
                    help="every recording is this vessel's (default: the stored vessel.name)")
    rq.add_argument("--span-gap", type=float, default=None, metavar="S",
                    help="a gap longer than S seconds ends a span (default: the estimators' "
                         "memory from the config, 6 h with the defaults)")
    rq.add_argument("--split", type=float, default=None, metavar="HOURS",
                    help="cut spans longer than this into pieces (at whole multiples of it in "
                         "UTC) that run in parallel, each after a warm-up; estimates then equal "
                         "a serial replay's only as far as the estimators forget in the warm-up; "
                         "each piece replays warm-up / HOURS more (default: no cut, the serial "
                         "result exactly)")
    rq.add_argument("--warmup", type=float, default=None, metavar="S",
                    help="with --split: seconds replayed before a piece and dropped (default: "
                         "the estimators' memory, as --span-gap)")
    rq.add_argument("--retries", type=int, default=2, metavar="N",
                    help="retries of a failed task before it is reported (default 2)")
    rq.set_defaults(func=_cmd_reprocess)

    im = sub.add_parser("import", help="timestamped logs of other tools (OpenRVDAS lines, "
                                       "candump -l, canboat PLAIN/FAST) into a replayable MCAP")
    from gateway.importargs import add_import_arguments  # not the importer: see there

    add_import_arguments(im)
    im.set_defaults(func=_cmd_import)

    rr = sub.add_parser("report", help="the paper's Fig. 3 for a recording: Hs, Tp, direction "
                                       "against the truth, spectra (needs matplotlib); with "
                                       "--fleet, one ship's season from a reprocess table")
    rr.add_argument("files", nargs="*", metavar="FILE.mcap")
    rr.add_argument("-o", "--output", default=None, metavar="REPORT.png",
                    help="the image to write (default report.png, with --fleet season.png); its "
                         "suffix picks the format (.png, .pdf, .svg, ... as matplotlib writes "
                         "them); a file, not a directory")
    rr.add_argument("--fleet", default=None, metavar="OUTDIR",
                    help="instead of recordings: the fleet table of a gateway reprocess OUTDIR "
                         "(needs pyarrow too); with --vessel")
    rr.add_argument("--vessel", default=None, metavar="NAME",
                    help="with --fleet: the ship whose season to draw")
    rr.add_argument("--from", dest="date_from", default=None, metavar="DATE",
                    help="with --fleet: from this UTC date or date and time (default: the "
                         "first estimate)")
    rr.add_argument("--to", dest="date_to", default=None, metavar="DATE",
                    help="with --fleet: up to this UTC date (inclusive) or date and time "
                         "(default: the last estimate)")
    rr.add_argument("--all", dest="all_estimates", action="store_true",
                    help="with --fleet: the estimates that are not steady too")
    rr.set_defaults(func=_cmd_report)

    d = sub.add_parser("demo", help="simulated devices on virtual serial ports, the daemon on "
                                    "them, a live view; a recording under recordings/")
    d.add_argument("--duration", type=float, default=None,
                   help="stop after this many seconds (default: run until Ctrl-C)")
    d.add_argument("--recordings", default="recordings",
                   help="where the recording goes (default ./recordings)")
    d.add_argument("--fast", action="store_true",
                   help="simulate offline and replay at full speed: converged estimates within "
                        "a minute")
    d.add_argument("--sim-duration", type=float, default=2700.0, metavar="S",
                   help="with --fast: seconds to simulate (default 2700: DP, then a transit)")
    d.add_argument("--foxglove-port", type=int, default=8765, metavar="PORT",
                   help="live: the Foxglove live view's port on 127.0.0.1 (default 8765; 0 "
                        "picks a free one; -1 none)")
    d.add_argument("--underway", action="store_true",
                   help="a leg under way instead (config/sim/underway.toml: 5 m/s in head, beam "
                        "and following swell), the motion-RAO estimator fed at every speed")
    d.set_defaults(func=_cmd_demo)

    s = sub.add_parser("simulate", help="only the simulated devices, on virtual serial ports: "
                                        "prints their paths, runs until stopped")
    s.add_argument("-c", "--config", default=None, metavar="SCENARIO",
                   help="scenario file (default: the embedded demo scenario)")
    s.add_argument("--dir", default=None,
                   help="where the device links go (default /tmp/gateway-sim)")
    s.add_argument("--duration", type=float, default=None,
                   help="stop after this many seconds (default: run until Ctrl-C; with "
                        "--offline: the scenario's duration, else 1800)")
    s.add_argument("--truth", default=None, metavar="FILE.mcap",
                   help="record the truth topics (/truth/...) to this file")
    s.add_argument("--offline", default=None, metavar="OUT.mcap",
                   help="fast path: no ports, no real time; write the recording the gateway "
                        "would have made of the whole scenario, then exit")
    s.add_argument("-g", "--gateway-config", default=None, metavar="CONFIG",
                   help="with --offline: the gateway config recorded in the file (default: "
                        "one sensor per device on its link)")
    s.set_defaults(func=_cmd_simulate)
    return p


def _safe_streams() -> None:
    """Text a recording or a log carries (a lone surrogate, a character the terminal's encoding
    lacks) is printed escaped, never a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if callable(reconfigure):
            reconfigure(errors="backslashreplace")


def _stdout_gone() -> int:
    """``gateway inspect ... | head``: the reader left. Point stdout at /dev/null so that the
    interpreter's last flush does not raise again, and end quietly."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 1


def main(argv: Sequence[str] | None = None) -> int:
    _safe_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(args.log_level)
    try:
        rc: int = args.func(args)
        sys.stdout.flush()  # here, where a closed pipe is caught, not at the interpreter's exit
        return rc
    except BrokenPipeError:
        return _stdout_gone()
    except UsageError as e:
        print(f"gateway {args.command}: {e}", file=sys.stderr)
        return 2
    except ConfigError as e:
        print(f"gateway: config error: {e}", file=sys.stderr)
        return 2
    except GatewayError as e:
        print(f"gateway: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except RuntimeError as e:
        # Ctrl-C (or SIGTERM's SystemExit) landing while a class is being created, in a module
        # imported mid-run, comes wrapped ("Error calling __set_name__"): still a stop, not a bug
        stop = _signal_cause(e)
        if stop is None:
            raise
        return 130 if isinstance(stop, KeyboardInterrupt) else int(stop.code or 0)


def _signal_cause(e: BaseException) -> KeyboardInterrupt | SystemExit | None:
    """The KeyboardInterrupt or SystemExit that ``e`` was raised from, if any."""
    seen: set[int] = set()
    cur: BaseException | None = e
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt | SystemExit):
            return cur
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return None


def _run_as_module() -> int:
    """``python -m gateway.cli``: :func:`main`, then clear CPython's "unhandled Ctrl-C" mark.

    A Ctrl-C that lands inside a string ``exec`` (a dataclass or namedtuple being created by a
    module imported mid-run) sets that mark even when :func:`main` catches the interrupt, and
    ``-m`` then ends by re-raising SIGINT instead of exiting with the status returned (CPython
    gh-128130). A string ``exec`` that completes clears it; the console script is not affected.
    """
    rc = main()
    exec("None")  # a constant: only the interpreter's side effect is wanted
    return rc


if __name__ == "__main__":
    sys.exit(_run_as_module())
