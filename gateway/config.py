"""TOML configuration -> frozen dataclasses, validated before any device is opened.

Every problem is a :class:`~gateway.errors.ConfigError` naming the file, the dotted key and the
reason; the CLI turns it into exit status 2. Unknown keys are errors (a typo must not silently
disable a sensor). Paths are relative to the config file. The keys are those of
``docs/interfaces.md``; the README lists the keys this module adds (``[record]`` rotation,
``[status]``).

`gateway check-config` must reject what `gateway run` would: every number is held to the physical
range of :data:`NUMBERS`, ports and URLs to what the transports can read (:func:`port_problem`:
pyserial's own handler list, HOST:PORT syntax), addresses to IP literals or host names
(:func:`host_problem`; nothing is resolved or opened while parsing).
"""

from __future__ import annotations

import functools
import importlib
import io
import ipaddress
import math
import os
import pkgutil
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

import serial

from drivers import DRIVER_TABLE
from gateway.errors import ConfigError
from gateway.tomlcheck import REQUIRED, Bound, Checker, join, loads, number, short

if TYPE_CHECKING:
    from gateway.rao import RaoTable

#: A sensor name: in every topic of the sensor (``/raw/<name>``), so short and plain.
_NAME_RE = re.compile(r"^[a-z0-9_]{1,64}$")

#: How each driver reaches its device (the ``transport`` of its row in the driver table): the keys
#: it needs follow from this. A driver not listed reads a byte stream (serial device or
#: ``socket://`` URL).
TRANSPORT_OF_DRIVER: Mapping[str, str] = {
    name: row.transport for name, row in DRIVER_TABLE.items() if row.transport != "stream"}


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

#: The baud rates pyserial knows (its SerialBase.BAUDRATES, 50 .. 4000000).
BAUDRATES: frozenset[int] = frozenset(serial.SerialBase.BAUDRATES)

#: Every number a config can hold, with its physical range and unit. Generous for any ship, tight
#: enough that what passes here runs: a latency of 1e10 s would drop every decoded record, a status
#: interval of 1e-300 s spin a core, a queue size of 2**63 be no memory bound at all. Keys as in
#: the README's table, ``[]`` for any index; the baud rates are :data:`BAUDRATES`.
NUMBERS: Mapping[str, Bound] = {
    "vessel.rao_ulen": Bound(0.001, 10_000.0, "m"),
    "vessel.rao_speed_index": Bound(0, 1000),
    "sensors[].lever_arm": Bound(-500.0, 500.0, "m"),
    "sensors[].latency": Bound(0.0, 10.0, "s"),
    "sensors[].expected_interval": Bound(0.001, 3600.0, "s"),
    "sensors[].max_length": Bound(11, 4096, "bytes"),
    "sensors[].bitrate": Bound(10_000, 1_000_000, "bit/s"),
    "sensors[].source": Bound(0, 253),
    "sensors[].system_id": Bound(0, 255),
    "sync.gps_compass_delay": Bound(-10.0, 10.0, "s"),
    "sync.sigma_velocity": Bound(0.0, 10.0, "m/s"),
    "sync.sigma_heading": Bound(0.0, 30.0, "deg"),
    "sync.sigma_rot": Bound(0.0, 30.0, "deg/s"),
    "sync.sigma_attitude_rate": Bound(0.0, 30.0, "deg/s"),
    "sync.delay_window": Bound(60.0, 3600.0, "s"),
    "sync.delay_lowpass": Bound(2.0, 600.0, "s"),
    "sync.delay_min_speed": Bound(0.0, 20.0, "m/s"),
    "record.rotate_size_mb": Bound(0.1, 1_000_000.0, "MB"),  # 0 or false: off
    "record.rotate_minutes": Bound(0.01, 10_080.0, "min"),  # 0 or false: off
    "record.flush_interval": Bound(0.01, 1.0, "s"),
    "record.queue_size": Bound(100, 10_000_000, "records"),
    "record.max_total_gb": Bound(0.001, 1_000_000.0, "GB"),
    "record.min_free_gb": Bound(0.0, 1_000_000.0, "GB"),  # 0: off
    "status.interval": Bound(0.01, 3600.0, "s"),
    "status.log_interval": Bound(0.01, 86_400.0, "s"),
    "status.silence_factor": Bound(1.0, 1000.0),
    "status.silence_default": Bound(0.01, 3600.0, "s"),
    "outputs[udp_nmea].port": Bound(1, 65535),  # a destination: port 0 cannot be sent to
    "outputs[udp_nmea].ttl": Bound(0, 255),
    "outputs[tcp_json].port": Bound(0, 65535),  # 0: the OS picks one
    "outputs[tcp_json].queue_size": Bound(1, 1_000_000, "lines per client"),
    # systemd/gateway.service's LimitNOFILE=4096 leaves room for one output at the top of this
    "outputs[tcp_json].max_clients": Bound(1, 4096, "clients"),
}

# -- addresses, hosts and URLs (syntax only: nothing is resolved or opened while parsing) -------

_LABEL_RE = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")


def host_problem(host: str, *, ipv6: bool = True) -> str | None:
    """Why ``host`` is neither an IP literal nor a valid host name (RFC 1123), or None.

    A name is only checked for its syntax: resolving it would need the network (``gateway run``
    says so, exit 2, when it does not resolve). A last label of digits only (``999.1.1.1``) is
    not a name but a broken IPv4 address.
    """
    if not host:
        return "empty host"
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        pass
    else:
        return None if ipv6 or ip.version == 4 else \
            f"{host!r} is an IPv6 address; this one must be IPv4"
    labels = host.removesuffix(".").split(".")
    if ":" in host:
        return f"{host!r} is not an IP address"
    if labels[-1].isdigit():
        return f"{host!r} is not an IPv4 address (four numbers 0..255) nor a host name"
    if len(host) > 253 or not all(_LABEL_RE.match(lb) for lb in labels):
        return (f"{host!r} is not an IP address nor a host name (letters, digits and '-' "
                "between dots)")
    return None


@functools.cache
def _pyserial_schemes() -> tuple[str, ...]:
    """The URL schemes pyserial has handlers for: the ``protocol_*`` modules of its
    ``protocol_handler_packages``, as ``serial_for_url`` looks them up."""
    found: set[str] = set()
    for pkg_name in serial.protocol_handler_packages:
        try:
            pkg = importlib.import_module(pkg_name)
        except ImportError:
            continue
        for m in pkgutil.iter_modules(getattr(pkg, "__path__", [])):
            if m.name.startswith("protocol_"):
                found.add(m.name.removeprefix("protocol_"))
    return tuple(sorted(found))


def _pyserial_handler_problem(url: str, scheme: str) -> str | None:
    """Why the serial transport cannot read ``url`` through pyserial's handler for ``scheme``,
    or None.

    The handler is loaded as ``serial_for_url`` loads it (cp2110:// needs ``hid``); a URL it
    cannot load, or a handler without a file descriptor (loop://, rfc2217://, cp2110://:
    pyserial-asyncio-fast reads through ``fileno()``, and on such a port it logs a traceback
    and reads nothing), would be retried or sit "connected" for ever in `gateway run`.
    """
    last: ImportError | None = None
    for pkg_name in serial.protocol_handler_packages:
        try:
            importlib.import_module(pkg_name)
            module = importlib.import_module(f".protocol_{scheme}", pkg_name)
        except ImportError as e:
            last = e
            continue
        try:
            if hasattr(module, "serial_class_for_url"):  # alt:// (parses only, opens nothing)
                _, klass = module.serial_class_for_url(url)
            else:
                klass = module.Serial
        except (serial.SerialException, ValueError) as e:
            return str(e)
        if getattr(klass, "fileno", io.IOBase.fileno) is io.IOBase.fileno:  # io's stub
            return (f"pyserial's {scheme}:// ports have no file descriptor, which the "
                    "gateway's serial transport reads through; use a device path or "
                    "socket://HOST:PORT")
        return None
    return f"pyserial cannot load its {scheme}:// handler: {last}"


def _host_port_url_problem(url: str, scheme: str) -> str | None:
    """Why ``url`` is not ``scheme://HOST:PORT`` (IPv6 as ``[::1]``, a port 1..65535), or None."""
    want = f"want {scheme}://HOST:PORT"
    u = urlsplit(url)
    if u.path not in ("", "/") or u.fragment or "@" in u.netloc:
        return want
    try:
        port = u.port
    except ValueError:
        port = -1
    if port is None or not 1 <= port <= 65535:
        return f"{want} with a port 1..65535"
    why = host_problem(u.hostname or "")
    if why:
        return f"{want}: {why}"
    if u.query:
        return f"{want}: the gateway's TCP transport reads no options after '?'"
    return None


def port_problem(port: str) -> str | None:
    """Why a sensor's ``port`` cannot be read as written, or None: a device path,
    ``socket://HOST:PORT``, or a URL of a pyserial handler the serial transport can read
    (``spy://``, ``alt://``, ``hwgrep://``)."""
    if not port.strip():
        return "must not be empty"
    if "://" not in port:
        return None
    scheme = port.split("://", 1)[0].lower()  # pyserial lowercases it too
    if scheme not in _pyserial_schemes():
        usable = ["socket"] + [k for k in _pyserial_schemes() if k != "socket"
                               and _pyserial_handler_problem(f"{k}://", k) is None]
        return (f"unknown URL scheme '{scheme}://'; a device path or one of "
                f"{', '.join(k + '://' for k in usable)}")
    if scheme == "socket":  # the gateway's own TCP transport
        return _host_port_url_problem(port, scheme)
    return _pyserial_handler_problem(port, scheme)


def _baud_check(v: int) -> str | None:
    return None if v in BAUDRATES else \
        f"{v} is not a serial baud rate; use one of {', '.join(map(str, sorted(BAUDRATES)))}"


def _mavlink_url_problem(url: str) -> str | None:
    from gateway.transports.udp import parse_mavlink_url

    try:
        ep = parse_mavlink_url(url)
    except ValueError as e:
        return str(e)
    if ep.kind in ("udpin", "udpout", "tcp"):
        # tcp: goes through socket://HOST:PORT, which has no room for a bare IPv6 literal
        why = host_problem(ep.host, ipv6=ep.kind != "tcp")
        return f"bad MAVLink URL {url!r}: {why}" if why else None
    if ep.baudrate and ep.baudrate not in BAUDRATES:
        return f"bad MAVLink URL {url!r}: {_baud_check(ep.baudrate)}"
    why = port_problem(ep.device)
    return f"bad MAVLink URL {url!r}: {why}" if why else None


def _sensor(c: Checker, raw_any: object, i: int, base: Path, devices: bool) -> SensorConfig:
    where = f"sensors[{i}]"
    raw = c.table(raw_any, where)
    name = c.get(raw, where, "name", str,
                 check=lambda v: None if _NAME_RE.match(v) else
                 "must match [a-z0-9_]+, at most 64 characters (it is used in topic names)")
    where = f"sensors[{i}] ({name})"
    driver = c.get(raw, where, "driver", str,
                   check=lambda v: None if v in DRIVER_TABLE else
                   f"unknown driver '{v}'; known: {', '.join(sorted(DRIVER_TABLE))}")
    transport = TRANSPORT_OF_DRIVER.get(driver, "stream")
    allowed = _COMMON_SENSOR_KEYS | {
        "stream": _STREAM_KEYS, "can": _CAN_KEYS, "mavlink": _MAVLINK_KEYS}[transport]
    c.unknown(raw, where, allowed)

    lever = c.get(raw, where, "lever_arm", list, [0.0, 0.0, 0.0])
    if len(lever) != 3 or not all(isinstance(x, int | float) and not isinstance(x, bool)
                                  and math.isfinite(x) for x in lever):
        raise c.fail(join(where, "lever_arm"), "must be three numbers [x, y, z] in metres")
    arm = NUMBERS["sensors[].lever_arm"]
    for axis, x in zip("xyz", lever, strict=True):
        if x not in arm:
            raise c.fail(join(where, "lever_arm"),
                         f"{axis} must be {arm.describe()} (got {number(x)})")
    latency = c.get(raw, where, "latency", float, 0.0, NUMBERS["sensors[].latency"])
    expected = c.get(raw, where, "expected_interval", float, None,
                     NUMBERS["sensors[].expected_interval"])

    port: str | None = None
    baud = 0
    options: dict[str, object] = {}
    if transport == "stream":
        port = c.get(raw, where, "port", str, check=port_problem if devices else None)
        baud = c.get(raw, where, "baudrate", int, 9600, _baud_check)
        options["checksum"] = c.get(
            raw, where, "checksum", str, "required",
            lambda v: None if v in ("required", "optional") else
            "must be \"required\" or \"optional\"")
        if "max_length" in raw:
            options["max_length"] = c.get(raw, where, "max_length", int, None,
                                          NUMBERS["sensors[].max_length"])
        assert port is not None
        if "://" not in port and not os.path.isabs(port):
            # normpath, not resolve(): a port is usually a stable symlink (/dev/serial/by-id/...,
            # a udev name); resolving it here would pin the gateway to the tty it pointed at
            # when the config was read, and a replugged device (a new ttyUSBn behind the same
            # link) would never be found again.
            port = os.path.normpath(base / port)
    elif transport == "can":
        for k in ("interface", "channel"):
            options[k] = c.get(raw, where, k, str,
                               check=lambda v: None if v.strip() else "must not be empty")
        _check_can_interface(c, join(where, "interface"), str(options["interface"]))
        options["bitrate"] = c.get(raw, where, "bitrate", int, 250000,
                                   NUMBERS["sensors[].bitrate"])
        if "source" in raw:
            src = raw["source"]
            srcs = src if isinstance(src, list) else [src]
            sb = NUMBERS["sensors[].source"]
            for x in srcs:
                if isinstance(x, bool) or not isinstance(x, int) or x not in sb:
                    got = number(x) if isinstance(x, int) and not isinstance(x, bool) \
                        else short(x)
                    raise c.fail(join(where, "source"), "must be an NMEA 2000 source address "
                                 f"{sb.describe()}, or a list of them (got {got})")
            options["source"] = list(srcs)
    else:
        # Checked here, not only when the daemon builds the transport: `gateway check-config`
        # must reject what `gateway run` would reject.
        options["url"] = c.get(raw, where, "url", str)
        why = _mavlink_url_problem(str(options["url"])) if devices else None
        if why:  # keyed as the daemon has always keyed it
            raise c.fail(f"sensors ({name}).url", why)
        if "baudrate" in raw:
            baud = c.get(raw, where, "baudrate", int, 57600, _baud_check)
        options["system_id"] = c.get(raw, where, "system_id", int, None,
                                     NUMBERS["sensors[].system_id"])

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
    try:
        if not p.exists():
            raise c.fail(key, f"file not found: {p}")
        if not p.is_file():
            raise c.fail(key, f"not a regular file: {p}")
        with p.open("rb") as fh:
            fh.read(1)
    except OSError as e:  # unreadable, or a name too long to look up
        raise c.fail(key, f"cannot read {short(str(p))}: {e.strerror}") from None
    return p


def parse_config(text: str, path: str = "<string>", base: Path | None = None, *,
                 devices: bool = True) -> GatewayConfig:
    """Parse and validate a config given as TOML text.

    Parameters
    ----------
    text : str
        The TOML document.
    path : str
        Shown in error messages, and used (when ``base`` is None) to resolve relative paths.
    base : Path, optional
        The directory relative paths are resolved against; default: the directory of ``path``.
    devices : bool
        False for a config stored in a recording, read by replay, which opens no port and no
        output: port URLs, network addresses and the tag-block source are then not held to what
        this version's transports and outputs take, so that a recording an older version made
        still replays.

    Raises
    ------
    ConfigError
        For the first problem found, naming file, key and reason.
    """
    c = Checker(path, plain_text=True)
    base = base if base is not None else Path(path).resolve().parent
    raw = loads(c, text)
    c.unknown(raw, "", {"vessel", "sensors", "sync", "record", "status", "outputs"})
    nums = NUMBERS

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
        rao_ulen_m=c.get(v, "vessel", "rao_ulen", float, 1.0, nums["vessel.rao_ulen"]),
        rao_speed_index=c.get(v, "vessel", "rao_speed_index", int, 0,
                              nums["vessel.rao_speed_index"]))

    sensors_raw = raw.get("sensors", [])
    if not isinstance(sensors_raw, list):
        raise c.fail("sensors", "must be an array of tables ([[sensors]])")
    if not sensors_raw:
        raise c.fail("sensors", "no sensors configured; add at least one [[sensors]] table")
    sensors = tuple(_sensor(c, s, i, base, devices) for i, s in enumerate(sensors_raw))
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

    def sync_num(key: str, default: float) -> float:
        return float(c.get(sy, "sync", key, float, default, nums[f"sync.{key}"]))

    def delay_check(v: str | float) -> str | None:
        if isinstance(v, float):
            return nums["sync.gps_compass_delay"](v)
        return None if v == "auto" else "must be \"auto\" or a number of seconds"

    delay = c.get(sy, "sync", "gps_compass_delay", (str, float), "auto", delay_check)
    sync = SyncConfig(
        heading=c.get(sy, "sync", "heading", str, None, sensor_ref),
        velocity=c.get(sy, "sync", "velocity", str, None, sensor_ref),
        motion=c.get(sy, "sync", "motion", str, None, sensor_ref),
        gps_compass_delay=delay,
        water_speed=c.get(sy, "sync", "water_speed", str, None, sensor_ref),
        sigma_velocity_m_s=sync_num("sigma_velocity", 0.01),
        sigma_heading_deg=sync_num("sigma_heading", 0.1),
        sigma_rot_deg_s=sync_num("sigma_rot", 0.05),
        sigma_attitude_rate_deg_s=sync_num("sigma_attitude_rate", 0.02),
        delay_window_s=sync_num("delay_window", 300.0),
        delay_lowpass_s=sync_num("delay_lowpass", 60.0),
        delay_min_speed_m_s=sync_num("delay_min_speed", 1.5),
    )
    if sync.delay_lowpass_s > sync.delay_window_s:
        # the delay estimator needs the window to hold one low-pass length at least
        raise c.fail("sync.delay_lowpass" if "delay_lowpass" in sy else "sync.delay_window",
                     f"delay_lowpass ({number(sync.delay_lowpass_s)} s) must not be longer "
                     f"than delay_window ({number(sync.delay_window_s)} s)")

    if rao is not None:
        vessel = replace(vessel, rao_table=_check_rao(c, vessel, sync.motion is not None))

    r = c.table(raw.get("record", {}), "record")
    c.unknown(r, "record", {"dir", "enabled", "prefix", "rotate_size_mb", "rotate_minutes",
                            "flush_interval", "queue_size", "max_total_gb", "min_free_gb"})
    rdir = base / c.get(r, "record", "dir", str, "recordings",
                        lambda v: None if v.strip() else "must not be empty")
    try:
        if rdir.exists() and not rdir.is_dir():
            raise c.fail("record.dir", f"not a directory: {rdir}")
    except OSError as e:  # a name too long, a component that is a file ...
        raise c.fail("record.dir", f"cannot use {short(str(rdir))}: {e.strerror}") from None

    def rec_num(key: str, default: float | None) -> float | None:
        val = c.get(r, "record", key, float, default, nums[f"record.{key}"])
        return None if val is None else float(val)

    def opt_positive(key: str, default: float) -> float | None:
        val = r.get(key, default)
        if val is False or (val == 0 and not isinstance(val, bool)):
            return None  # rotation by this criterion switched off
        return rec_num(key, default)

    min_free = r.get("min_free_gb", 1.0)
    record = RecordConfig(
        dir=rdir,
        enabled=c.get(r, "record", "enabled", bool, True),
        prefix=c.get(r, "record", "prefix", str, "gateway",
                     lambda v: None if re.match(r"^[A-Za-z0-9_.-]{1,100}$", v) else
                     "may hold only letters, digits, '_', '-' and '.' (1 to 100 of them)"),
        rotate_size_mb=opt_positive("rotate_size_mb", 256.0),
        rotate_minutes=opt_positive("rotate_minutes", 60.0),
        flush_interval_s=float(c.get(r, "record", "flush_interval", float, 0.5,
                                     nums["record.flush_interval"])),
        queue_size=c.get(r, "record", "queue_size", int, 20000, nums["record.queue_size"]),
        max_total_gb=rec_num("max_total_gb", None),
        min_free_gb=None if min_free == 0 and not isinstance(min_free, bool)
        else rec_num("min_free_gb", 1.0),
    )

    st = c.table(raw.get("status", {}), "status")
    c.unknown(st, "status", {"interval", "log_interval", "silence_factor", "silence_default"})

    def status_num(key: str, default: float) -> float:
        return float(c.get(st, "status", key, float, default, nums[f"status.{key}"]))

    status = StatusConfig(
        interval_s=status_num("interval", 1.0),
        log_interval_s=status_num("log_interval", 60.0),
        silence_factor=status_num("silence_factor", 3.0),
        silence_default_s=status_num("silence_default", 5.0),
    )
    outs_raw = raw.get("outputs", [])
    if not isinstance(outs_raw, list):
        raise c.fail("outputs", "must be an array of tables ([[outputs]])")
    outputs = tuple(_output(c, o, i, devices) for i, o in enumerate(outs_raw))
    return GatewayConfig(path=path, text=text, vessel=vessel, sensors=sensors, sync=sync,
                         record=record, status=status, outputs=outputs)


_OUTPUT_KEYS: Mapping[str, dict[str, tuple[type | tuple[type, ...], object]]] = {
    "udp_nmea": {"address": (str, REQUIRED), "port": (int, REQUIRED),
                 "iec61162_450": (bool, False), "source": (str, "GW0001"), "ttl": (int, 1),
                 "interface": (str, None)},
    "tcp_json": {"port": (int, REQUIRED), "bind": (str, "127.0.0.1"), "topics": (list, None),
                 "queue_size": (int, 2000), "max_clients": (int, 64)},
}

#: The tag block's ``s:`` (source) of NMEA 4.10 / IEC 61162-450: a talker-style identifier
#: (``GW0001``) of printable ASCII without NMEA's reserved characters (``$ * , ! \ ^ ~``, and
#: no space), 1..15 of them. Anything else makes a tag block receivers cannot parse.
_TAG_SOURCE_RE = re.compile(r"^[!-~]{1,15}$")
_NMEA_RESERVED = set("$*,!\\^~")


def _tag_source_check(v: str) -> str | None:
    if _TAG_SOURCE_RE.match(v) and not _NMEA_RESERVED & set(v):
        return None
    return ("must be 1 to 15 printable ASCII characters without spaces or NMEA's reserved "
            "characters $ * , ! \\ ^ ~ (a tag block source such as \"GW0001\")")


def _output(c: Checker, raw_any: object, i: int, devices: bool) -> OutputConfig:
    where = f"outputs[{i}]"
    raw = c.table(raw_any, where)
    kind = c.get(raw, where, "kind", str,
                 check=lambda v: None if v in _OUTPUT_KEYS else
                 f"unknown output kind '{v}'; known: {', '.join(sorted(_OUTPUT_KEYS))}")
    keys = _OUTPUT_KEYS[kind]
    c.unknown(raw, where, {"kind", *keys})
    opts: dict[str, object] = {}
    for k, (kinds, default) in keys.items():
        check = (_tag_source_check if devices else None) \
            if (kind, k) == ("udp_nmea", "source") else NUMBERS.get(f"outputs[{kind}].{k}")
        v = c.get(raw, where, k, kinds, default, check)
        if v is not None:
            opts[k] = v
    # Values the socket calls would refuse only once the daemon sets the output up: checked here
    # so that `gateway check-config` rejects them too. Names are checked for their syntax only
    # (no network while parsing): one that does not resolve is `gateway run`'s exit 2.
    if not devices:
        pass  # replay sets up no output
    elif kind == "udp_nmea":
        # the output's socket is IPv4 (AF_INET, resolved with gethostbyname)
        why = host_problem(str(opts["address"]), ipv6=False)
        if why:
            raise c.fail(f"{where}.address", why.replace("this one must be IPv4",
                                                         "udp_nmea sends over IPv4 only"))
    else:
        why = host_problem(str(opts["bind"]))
        if why:
            raise c.fail(f"{where}.bind", f"{why} (0.0.0.0 for every interface)")
    iface = opts.get("interface")
    if devices and isinstance(iface, str):
        try:
            ipaddress.IPv4Address(iface)
        except ValueError:
            raise c.fail(f"{where}.interface",
                         "must be the IPv4 address of the sending interface, e.g. "
                         "\"192.168.1.10\"") from None
    topics = opts.get("topics")
    if topics is not None and not all(isinstance(t, str) and t.startswith("/")
                                      and "\x00" not in t for t in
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
