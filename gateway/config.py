"""TOML configuration -> frozen dataclasses, validated before any device is opened.

Every problem is a :class:`~gateway.errors.ConfigError` naming the file, the dotted key and the
reason; the CLI turns it into exit status 2. Unknown keys are errors (a typo must not silently
disable a sensor). Paths are relative to the config file. The keys are those of ``INTERFACES.md``;
the README lists the keys this module adds (``[record]`` rotation, ``[status]``).
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from drivers import DRIVERS
from gateway.errors import ConfigError
from gateway.tomlcheck import REQUIRED, Checker, join
from gateway.tomlcheck import non_negative as _non_negative
from gateway.tomlcheck import positive as _positive

if TYPE_CHECKING:
    from gateway.rao import RaoTable

_NAME_RE = re.compile(r"^[a-z0-9_]+$")

#: How each driver reaches its device: the keys it needs follow from this.
#: A driver not listed reads a byte stream (serial device or ``socket://`` URL).
TRANSPORT_OF_DRIVER: Mapping[str, str] = {
    "nmea2000": "can",
    "mavlink": "mavlink",
}


@dataclass(frozen=True, slots=True)
class SensorConfig:
    """One ``[[sensors]]`` table.

    ``options`` holds the driver-specific keys (``checksum``, ``max_length``, CAN ``interface`` ...)
    exactly as written, so that the driver factory and the channel metadata see the same thing.
    """

    name: str
    driver: str
    transport: str
    port: str | None
    baudrate: int
    lever_arm: tuple[float, float, float]
    latency_s: float
    expected_interval_s: float | None
    options: Mapping[str, object]
    table: Mapping[str, object]


@dataclass(frozen=True, slots=True)
class VesselConfig:
    """``[vessel]``. ``rao_ulen_m`` is WAMIT's length scale ULEN for a ``.4`` file,
    ``rao_speed_index`` which speed of a ShipX ``.re1`` file; ``rao_table`` is the table as read
    (and checked) while parsing, so that the estimator does not read the file a second time."""

    name: str = "vessel"
    rao: Path | None = None
    rao_ulen_m: float = 1.0
    rao_speed_index: int = 0
    rao_table: RaoTable | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class SyncConfig:
    heading: str | None = None
    velocity: str | None = None
    motion: str | None = None
    gps_compass_delay: float | str = "auto"
    water_speed: str | None = None
    sigma_velocity_m_s: float = 0.01
    sigma_heading_deg: float = 0.1
    sigma_rot_deg_s: float = 0.05
    sigma_attitude_rate_deg_s: float = 0.02
    delay_window_s: float = 300.0
    delay_lowpass_s: float = 60.0
    delay_min_speed_m_s: float = 1.5


@dataclass(frozen=True, slots=True)
class RecordConfig:
    dir: Path
    enabled: bool = True
    prefix: str = "gateway"
    rotate_size_mb: float | None = 256.0
    rotate_minutes: float | None = 60.0
    flush_interval_s: float = 0.5
    queue_size: int = 20000
    max_total_gb: float | None = None
    min_free_gb: float | None = 1.0


@dataclass(frozen=True, slots=True)
class StatusConfig:
    interval_s: float = 1.0
    log_interval_s: float = 60.0
    silence_factor: float = 3.0
    silence_default_s: float = 5.0


@dataclass(frozen=True, slots=True)
class OutputConfig:
    """One ``[[outputs]]`` table: ``kind`` plus the keyword arguments of its class."""

    kind: str
    options: Mapping[str, object]


@dataclass(frozen=True, slots=True)
class GatewayConfig:
    path: str
    text: str
    vessel: VesselConfig
    sensors: tuple[SensorConfig, ...]
    sync: SyncConfig
    record: RecordConfig
    status: StatusConfig = field(default_factory=StatusConfig)
    outputs: tuple[OutputConfig, ...] = ()

    def sensor(self, name: str) -> SensorConfig:
        for s in self.sensors:
            if s.name == name:
                return s
        raise KeyError(name)


# ---------------------------------------------------------------------------------------------

_COMMON_SENSOR_KEYS = {"name", "driver", "lever_arm", "latency", "expected_interval"}
_STREAM_KEYS = {"port", "baudrate", "checksum", "max_length"}
_CAN_KEYS = {"interface", "channel", "bitrate", "source"}
_MAVLINK_KEYS = {"url", "baudrate", "system_id"}
_BAUDRATES = {300, 600, 1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800,
              500000, 921600, 1000000}


def _sensor(c: Checker, raw_any: object, i: int, base: Path) -> SensorConfig:
    where = f"sensors[{i}]"
    raw = c.table(raw_any, where)
    name = c.get(raw, where, "name", str,
                 check=lambda v: None if _NAME_RE.match(v) else
                 "must match [a-z0-9_]+ (it is used in topic names)")
    where = f"sensors[{i}] ({name})"
    driver = c.get(raw, where, "driver", str,
                   check=lambda v: None if v in DRIVERS else
                   f"unknown driver '{v}'; known: {', '.join(sorted(DRIVERS))}")
    transport = TRANSPORT_OF_DRIVER.get(driver, "stream")
    allowed = _COMMON_SENSOR_KEYS | {
        "stream": _STREAM_KEYS, "can": _CAN_KEYS, "mavlink": _MAVLINK_KEYS}[transport]
    c.unknown(raw, where, allowed)

    lever = c.get(raw, where, "lever_arm", list, [0.0, 0.0, 0.0])
    if len(lever) != 3 or not all(isinstance(x, int | float) and not isinstance(x, bool)
                                  and math.isfinite(x) for x in lever):
        raise c.fail(join(where, "lever_arm"), "must be three numbers [x, y, z] in metres")
    latency = c.get(raw, where, "latency", float, 0.0, _non_negative)
    expected = c.get(raw, where, "expected_interval", float, None, _positive)

    port: str | None = None
    baud = 0
    options: dict[str, object] = {}
    if transport == "stream":
        port = c.get(raw, where, "port", str,
                     check=lambda v: None if v.strip() else "must not be empty")
        baud = c.get(raw, where, "baudrate", int, 9600,
                     lambda v: None if v in _BAUDRATES else
                     f"not a serial baud rate; use one of {sorted(_BAUDRATES)}")
        options["checksum"] = c.get(
            raw, where, "checksum", str, "required",
            lambda v: None if v in ("required", "optional") else
            "must be \"required\" or \"optional\"")
        if "max_length" in raw:
            options["max_length"] = c.get(raw, where, "max_length", int, None,
                                          lambda v: None if 11 <= v <= 4096 else
                                          "must be between 11 and 4096 bytes")
        assert port is not None
        if "://" not in port and not os.path.isabs(port):
            # normpath, not resolve(): a port is usually a stable symlink (/dev/serial/by-id/...,
            # a udev name); resolving it here would pin the gateway to the tty it pointed at
            # when the config was read, and a replugged device (a new ttyUSBn behind the same
            # link) would never be found again.
            port = os.path.normpath(base / port)
    elif transport == "can":
        for k in ("interface", "channel"):
            options[k] = c.get(raw, where, k, str)
        _check_can_interface(c, join(where, "interface"), str(options["interface"]))
        options["bitrate"] = c.get(raw, where, "bitrate", int, 250000, _positive)
        if "source" in raw:
            src = raw["source"]
            srcs = src if isinstance(src, list) else [src]
            if not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= 253
                       for s in srcs):
                raise c.fail(join(where, "source"),
                             "must be an NMEA 2000 source address 0..253 or a list of them")
            options["source"] = list(srcs)
    else:
        options["url"] = c.get(raw, where, "url", str)
        # Checked here, not only when the daemon builds the transport: `gateway check-config`
        # must reject what `gateway run` would reject.
        from gateway.transports.udp import parse_mavlink_url

        try:
            parse_mavlink_url(str(options["url"]))
        except ValueError as e:  # keyed as the daemon has always keyed it
            raise c.fail(f"sensors ({name}).url", str(e)) from None
        if "baudrate" in raw:
            baud = c.get(raw, where, "baudrate", int, 57600)
        options["system_id"] = c.get(raw, where, "system_id", int, None)

    return SensorConfig(
        name=name, driver=driver, transport=transport, port=port, baudrate=baud,
        lever_arm=(float(lever[0]), float(lever[1]), float(lever[2])), latency_s=latency,
        expected_interval_s=expected, options=options, table=dict(raw),
    )


def _check_can_interface(c: Checker, key: str, interface: str) -> None:
    """A python-can interface name that python-can does not know is a typo: without this check
    the daemon would retry opening it for ever instead of exiting 2."""
    try:
        from can.interfaces import VALID_INTERFACES
    except ImportError:  # python-can missing: the transport says so when it starts
        return
    if interface not in VALID_INTERFACES:
        raise c.fail(key, f"unknown python-can interface '{interface}'; known: "
                          f"{', '.join(sorted(VALID_INTERFACES))}")


def _check_rao(c: Checker, v: VesselConfig, for_estimator: bool) -> RaoTable:
    """Read the RAO file now, and with ``for_estimator`` (``sync.motion`` set) build the
    motion-RAO estimator on it: a bad file, or a table that parses but cannot serve the estimator
    (frequencies that do not reach into its band), must fail `gateway check-config` too, and
    `gateway run` with exit 2 naming the key, not with a traceback from the estimator."""
    from gateway.rao import load_rao  # numpy/scipy: only when a config names an RAO file

    assert v.rao is not None
    try:
        table = load_rao(v.rao, ulen_m=v.rao_ulen_m, speed_index=v.rao_speed_index)
    except ConfigError as e:
        key = "vessel.rao_speed_index" if e.key == "speed_index" else "vessel.rao"
        raise c.fail(key, f"bad RAO file: {e}") from None
    if for_estimator:
        from gateway.estimators.motion_rao import MotionRaoEstimator

        try:
            MotionRaoEstimator(table)  # a few ms
        except ValueError as e:
            raise c.fail("vessel.rao", f"{v.rao}: cannot serve the motion-RAO estimator: {e}"
                         ) from None
    return table


def _readable_file(c: Checker, key: str, p: Path) -> Path:
    if not p.exists():
        raise c.fail(key, f"file not found: {p}")
    if not p.is_file():
        raise c.fail(key, f"not a regular file: {p}")
    try:
        with p.open("rb") as fh:
            fh.read(1)
    except OSError as e:
        raise c.fail(key, f"cannot read {p}: {e.strerror}") from None
    return p


def parse_config(text: str, path: str = "<string>", base: Path | None = None) -> GatewayConfig:
    """Parse and validate a config given as TOML text.

    Parameters
    ----------
    text : str
        The TOML document.
    path : str
        Shown in error messages, and used (when ``base`` is None) to resolve relative paths.
    base : Path, optional
        The directory relative paths are resolved against; default: the directory of ``path``.

    Raises
    ------
    ConfigError
        For the first problem found, naming file, key and reason.
    """
    c = Checker(path)
    base = base if base is not None else Path(path).resolve().parent
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise c.fail("", f"not valid TOML: {e}") from None
    c.unknown(raw, "", {"vessel", "sensors", "sync", "record", "status", "outputs"})

    v = c.table(raw.get("vessel", {}), "vessel")
    c.unknown(v, "vessel", {"name", "rao", "rao_ulen", "rao_speed_index"})
    rao_s = c.get(v, "vessel", "rao", str, None)
    rao = _readable_file(c, "vessel.rao", (base / rao_s)) if rao_s else None
    # Format-specific reading options: an error where they do not apply (a ULEN given for a
    # CSV file would otherwise be silently ignored, and the rotations wrong by that factor).
    fmt = rao.suffix.lower() if rao is not None else ""
    for key, suffix, what in (("rao_ulen", ".4", "WAMIT .4"),
                              ("rao_speed_index", ".re1", "ShipX .re1")):
        if key in v and fmt != suffix:
            raise c.fail(f"vessel.{key}", f"applies to {what} RAO files only"
                         + (f", not {rao.name}" if rao is not None else " (no vessel.rao)"))
    vessel = VesselConfig(
        name=c.get(v, "vessel", "name", str, "vessel"), rao=rao,
        rao_ulen_m=c.get(v, "vessel", "rao_ulen", float, 1.0, _positive),
        rao_speed_index=c.get(v, "vessel", "rao_speed_index", int, 0, _non_negative))

    sensors_raw = raw.get("sensors", [])
    if not isinstance(sensors_raw, list):
        raise c.fail("sensors", "must be an array of tables ([[sensors]])")
    if not sensors_raw:
        raise c.fail("sensors", "no sensors configured; add at least one [[sensors]] table")
    sensors = tuple(_sensor(c, s, i, base) for i, s in enumerate(sensors_raw))
    seen: dict[str, int] = {}
    for i, s in enumerate(sensors):
        if s.name in seen:
            raise c.fail(f"sensors[{i}].name",
                         f"duplicate sensor name '{s.name}' (also sensors[{seen[s.name]}])")
        seen[s.name] = i
    ports: dict[str, str] = {}
    for s in sensors:
        if s.port is not None:
            if s.port in ports:
                raise c.fail(f"sensors ({s.name}).port",
                             f"port {s.port} is also used by sensor '{ports[s.port]}'")
            ports[s.port] = s.name

    sy = c.table(raw.get("sync", {}), "sync")
    c.unknown(sy, "sync", {"heading", "velocity", "motion", "gps_compass_delay", "water_speed",
                           "sigma_velocity", "sigma_heading", "sigma_rot", "sigma_attitude_rate",
                           "delay_window", "delay_lowpass", "delay_min_speed"})

    def sensor_ref(v: str) -> str | None:
        return None if v in seen else f"names no configured sensor; sensors: {', '.join(seen)}"

    delay = c.get(sy, "sync", "gps_compass_delay", (str, float), "auto",
                  lambda v: None if (v == "auto" or isinstance(v, float)) else
                  "must be \"auto\" or a number of seconds")
    sync = SyncConfig(
        heading=c.get(sy, "sync", "heading", str, None, sensor_ref),
        velocity=c.get(sy, "sync", "velocity", str, None, sensor_ref),
        motion=c.get(sy, "sync", "motion", str, None, sensor_ref),
        gps_compass_delay=delay,
        water_speed=c.get(sy, "sync", "water_speed", str, None, sensor_ref),
        sigma_velocity_m_s=c.get(sy, "sync", "sigma_velocity", float, 0.01, _non_negative),
        sigma_heading_deg=c.get(sy, "sync", "sigma_heading", float, 0.1, _non_negative),
        sigma_rot_deg_s=c.get(sy, "sync", "sigma_rot", float, 0.05, _non_negative),
        sigma_attitude_rate_deg_s=c.get(sy, "sync", "sigma_attitude_rate", float, 0.02,
                                        _non_negative),
        delay_window_s=c.get(sy, "sync", "delay_window", float, 300.0,
                             lambda v: None if v >= 60 else "must be at least 60 s"),
        delay_lowpass_s=c.get(sy, "sync", "delay_lowpass", float, 60.0, _positive),
        delay_min_speed_m_s=c.get(sy, "sync", "delay_min_speed", float, 1.5, _non_negative),
    )

    if rao is not None:
        vessel = replace(vessel, rao_table=_check_rao(c, vessel, sync.motion is not None))

    r = c.table(raw.get("record", {}), "record")
    c.unknown(r, "record", {"dir", "enabled", "prefix", "rotate_size_mb", "rotate_minutes",
                            "flush_interval", "queue_size", "max_total_gb", "min_free_gb"})
    rdir = base / c.get(r, "record", "dir", str, "recordings")
    if rdir.exists() and not rdir.is_dir():
        raise c.fail("record.dir", f"not a directory: {rdir}")

    def opt_positive(key: str, default: float) -> float | None:
        val = r.get(key, default)
        if val is False or val == 0:
            return None  # rotation by this criterion switched off
        return float(c.get(r, "record", key, float, default, _positive))

    record = RecordConfig(
        dir=rdir,
        enabled=c.get(r, "record", "enabled", bool, True),
        prefix=c.get(r, "record", "prefix", str, "gateway",
                     lambda v: None if re.match(r"^[A-Za-z0-9_.-]+$", v) else
                     "may hold only letters, digits, '_', '-' and '.'"),
        rotate_size_mb=opt_positive("rotate_size_mb", 256.0),
        rotate_minutes=opt_positive("rotate_minutes", 60.0),
        flush_interval_s=c.get(r, "record", "flush_interval", float, 0.5,
                               lambda v: None if 0.01 <= v <= 1.0 else
                               "must be between 0.01 and 1.0 s (at most 1 s of data at risk)"),
        queue_size=c.get(r, "record", "queue_size", int, 20000,
                         lambda v: None if v >= 100 else "must be at least 100"),
        max_total_gb=c.get(r, "record", "max_total_gb", float, None, _positive),
        min_free_gb=c.get(r, "record", "min_free_gb", float, 1.0, _non_negative) or None,
    )

    st = c.table(raw.get("status", {}), "status")
    c.unknown(st, "status", {"interval", "log_interval", "silence_factor", "silence_default"})
    status = StatusConfig(
        interval_s=c.get(st, "status", "interval", float, 1.0, _positive),
        log_interval_s=c.get(st, "status", "log_interval", float, 60.0, _positive),
        silence_factor=c.get(st, "status", "silence_factor", float, 3.0,
                             lambda v: None if v >= 1.0 else "must be 1 or more"),
        silence_default_s=c.get(st, "status", "silence_default", float, 5.0, _positive),
    )
    outs_raw = raw.get("outputs", [])
    if not isinstance(outs_raw, list):
        raise c.fail("outputs", "must be an array of tables ([[outputs]])")
    outputs = tuple(_output(c, o, i) for i, o in enumerate(outs_raw))
    return GatewayConfig(path=path, text=text, vessel=vessel, sensors=sensors, sync=sync,
                         record=record, status=status, outputs=outputs)


_OUTPUT_KEYS: Mapping[str, dict[str, tuple[type | tuple[type, ...], object]]] = {
    "udp_nmea": {"address": (str, REQUIRED), "port": (int, REQUIRED),
                 "iec61162_450": (bool, False), "source": (str, "GW0001"), "ttl": (int, 1),
                 "interface": (str, None)},
    "tcp_json": {"port": (int, REQUIRED), "bind": (str, "127.0.0.1"), "topics": (list, None),
                 "queue_size": (int, 2000)},
}


def _output(c: Checker, raw_any: object, i: int) -> OutputConfig:
    where = f"outputs[{i}]"
    raw = c.table(raw_any, where)
    kind = c.get(raw, where, "kind", str,
                 check=lambda v: None if v in _OUTPUT_KEYS else
                 f"unknown output kind '{v}'; known: {', '.join(sorted(_OUTPUT_KEYS))}")
    keys = _OUTPUT_KEYS[kind]
    c.unknown(raw, where, {"kind", *keys})
    opts: dict[str, object] = {}
    for k, (kinds, default) in keys.items():
        v = c.get(raw, where, k, kinds, default)
        if v is not None:
            opts[k] = v
    port = opts["port"]
    assert isinstance(port, int)
    if not 0 <= port <= 65535:
        raise c.fail(f"{where}.port", "must be a port number 0..65535")
    # Values the socket calls would refuse only once the daemon sets the output up: checked here
    # so that `gateway check-config` rejects them too.
    ttl = opts.get("ttl")
    if isinstance(ttl, int) and not 0 <= ttl <= 255:
        raise c.fail(f"{where}.ttl", "must be a multicast TTL 0..255")
    iface = opts.get("interface")
    if isinstance(iface, str):
        try:
            ipaddress.IPv4Address(iface)
        except ValueError:
            raise c.fail(f"{where}.interface",
                         "must be the IPv4 address of the sending interface, e.g. "
                         "\"192.168.1.10\"") from None
    topics = opts.get("topics")
    if topics is not None and not all(isinstance(t, str) and t.startswith("/") for t in
                                      topics):  # type: ignore[attr-defined]
        raise c.fail(f"{where}.topics", "must be a list of topic prefixes such as \"/waves/\"")
    return OutputConfig(kind=kind, options=opts)


def load_config(path: str | os.PathLike[str]) -> GatewayConfig:
    """Read and validate a config file; see :func:`parse_config`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(p), "", "config file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(str(p), "", f"cannot read: {e}") from None
    return parse_config(text, str(p))


def _rao_source(v: VesselConfig) -> str:
    """What the reader took from the RAO file (speed, ULEN, mirroring), as it says it."""
    src = v.rao_table.source if v.rao_table is not None else ""
    src = src.removeprefix(str(v.rao)).strip()  # the path is printed already
    return f" {src}" if src else ""


def describe(cfg: GatewayConfig) -> str:
    """What ``gateway check-config`` prints: the sensors, their topics and the recorder."""
    lines = [f"config {cfg.path}: OK", f"vessel: {cfg.vessel.name}"
             + (f" (RAO {cfg.vessel.rao}{_rao_source(cfg.vessel)})" if cfg.vessel.rao
                else " (no RAO file)")]
    for s in cfg.sensors:
        where = s.port if s.port else ", ".join(f"{k}={v}" for k, v in s.options.items())
        extra = f" @ {s.baudrate} Bd" if s.transport == "stream" and "://" not in (s.port or "") \
            else ""
        lines.append(f"  sensor {s.name:<10} {s.driver:<9} {where}{extra}"
                     f"  lever arm {list(s.lever_arm)} m, latency {s.latency_s} s"
                     f"  -> /raw/{s.name}, /{s.name}/...")
    sy = cfg.sync
    lines.append(f"sync: heading={sy.heading} velocity={sy.velocity} motion={sy.motion} "
                 f"gps_compass_delay={sy.gps_compass_delay}")
    rc = cfg.record
    lines.append(f"record: {'to ' + str(rc.dir) if rc.enabled else 'off'}"
                 f" (rotate at {rc.rotate_size_mb} MB / {rc.rotate_minutes} min,"
                 f" flush every {rc.flush_interval_s} s)")
    return "\n".join(lines)
