"""TOML text -> :class:`~gateway.config.model.GatewayConfig`, every key read through its row of
:mod:`gateway.config.keys`.

Every problem is a :class:`~gateway.errors.ConfigError` naming the file, the dotted key and the
reason, the first one found: the order keys are read in is part of what a user sees, and is kept.
What a key is alone (type, default, range, choices) comes from its row; what keys say about each
other (a low-pass within its window, a RAO file the estimator can use, a port used twice) is
checked here; what an estimator's parameters say about each other its ``Params`` class checks,
and its ``ValueError`` is an error naming the key.
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from gateway.config.keys import (
    GPS_VELOCITY,
    MOTION_RAO,
    OUTPUTS,
    SEA_STATE,
    SENSORS,
    TRANSPORT_OF_DRIVER,
    Key,
    section,
)
from gateway.config.model import (
    GatewayConfig,
    GpsVelocityParams,
    MotionRaoParams,
    OutputConfig,
    RecordConfig,
    SeaStateParams,
    SensorConfig,
    StatusConfig,
    SyncConfig,
    VesselConfig,
)
from gateway.config.net import host_problem, mavlink_url_problem, port_problem
from gateway.errors import ConfigError
from gateway.tomlcheck import Checker, join, loads, number, short

if TYPE_CHECKING:
    from gateway.rao import RaoSpeeds, RaoTable

_VESSEL = section("vessel")
_SENSOR = section("sensors[]")
_BY_TRANSPORT: Mapping[str, Mapping[str, Key]] = {
    t: {k.name: k for k in SENSORS if k.transport == t} for t in ("stream", "can", "mavlink")}
_SYNC = section("sync")
_RECORD = section("record")
_STATUS = section("status")
_TOP_LEVEL = {"vessel", "sensors", "sync", "record", "status", "outputs", "motion_rao",
              "gps_velocity", "sea_state"}


def _get(c: Checker, raw: Mapping[str, object], where: str, k: Key) -> Any:
    """The value of key ``k`` in ``raw``: its type, default and check."""
    return c.get(raw, where, k.name, k.kind, k.default, k.checker())


def _sensor(c: Checker, raw_any: object, i: int, base: Path, devices: bool) -> SensorConfig:
    where = f"sensors[{i}]"
    raw = c.table(raw_any, where)
    name = _get(c, raw, where, _SENSOR["name"])
    where = f"sensors[{i}] ({name})"
    driver = _get(c, raw, where, _SENSOR["driver"])
    transport = TRANSPORT_OF_DRIVER.get(driver, "stream")
    keys = _BY_TRANSPORT[transport]
    c.unknown(raw, where, set(_SENSOR) | set(keys))

    arm_key = _SENSOR["lever_arm"]
    lever = c.get(raw, where, "lever_arm", list, arm_key.default)
    if len(lever) != 3 or not all(isinstance(x, int | float) and not isinstance(x, bool)
                                  and math.isfinite(x) for x in lever):
        raise c.fail(join(where, "lever_arm"), "must be three numbers [x, y, z] in metres")
    arm = arm_key.bound
    assert arm is not None
    for axis, x in zip("xyz", lever, strict=True):
        if x not in arm:
            raise c.fail(join(where, "lever_arm"),
                         f"{axis} must be {arm.describe()} (got {number(x)})")
    latency = _get(c, raw, where, _SENSOR["latency"])
    expected = _get(c, raw, where, _SENSOR["expected_interval"])

    port: str | None = None
    baud = 0
    options: dict[str, object] = {}
    if transport == "stream":
        port = c.get(raw, where, "port", str, check=port_problem if devices else None)
        baud = _get(c, raw, where, keys["baudrate"])
        options["checksum"] = _get(c, raw, where, keys["checksum"])
        if "max_length" in raw:
            options["max_length"] = _get(c, raw, where, keys["max_length"])
        assert port is not None
        if "://" not in port and not os.path.isabs(port):
            # normpath, not resolve(): a port is usually a stable symlink (/dev/serial/by-id/...,
            # a udev name); resolving it here would pin the gateway to the tty it pointed at
            # when the config was read, and a replugged device (a new ttyUSBn behind the same
            # link) would never be found again.
            port = os.path.normpath(base / port)
    elif transport == "can":
        for k in ("interface", "channel"):
            options[k] = _get(c, raw, where, keys[k])
        _check_can_interface(c, join(where, "interface"), str(options["interface"]))
        options["bitrate"] = _get(c, raw, where, keys["bitrate"])
        if "source" in raw:
            src = raw["source"]
            srcs = src if isinstance(src, list) else [src]
            sb = keys["source"].bound
            assert sb is not None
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
        options["url"] = _get(c, raw, where, keys["url"])
        why = mavlink_url_problem(str(options["url"])) if devices else None
        if why:  # keyed as the daemon has always keyed it
            raise c.fail(f"sensors ({name}).url", why)
        if "baudrate" in raw:
            baud = _get(c, raw, where, keys["baudrate"])
        options["system_id"] = _get(c, raw, where, keys["system_id"])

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


def _check_rao(c: Checker, v: VesselConfig, params: MotionRaoParams | None
               ) -> tuple[RaoTable, RaoSpeeds | None]:
    """Read the RAO file now, and with ``params`` (``sync.motion`` set) build the motion-RAO
    estimator on it as the daemon will: a bad file, or a table that parses but cannot serve the
    estimator (frequencies that do not reach into its band), must fail `gateway check-config`
    too, and `gateway run` with exit 2 naming the key, not with a traceback from the estimator.
    Returns the table of ``vessel.rao_speed_index`` and, when the file holds more than one
    speed, all of them (a speed that does not read, or on another grid, is a bad file too)."""
    from gateway.rao import load_rao, load_rao_speeds  # numpy/scipy: only with an RAO file

    assert v.rao is not None
    try:
        table = load_rao(v.rao, ulen_m=v.rao_ulen_m, speed_index=v.rao_speed_index)
    except ConfigError as e:
        key = "vessel.rao_speed_index" if e.key == "speed_index" else "vessel.rao"
        raise c.fail(key, f"bad RAO file: {e}") from None
    speeds = None
    if v.rao.suffix.lower() == ".re1":  # the one format of several speeds
        try:
            speeds = load_rao_speeds(v.rao, ulen_m=v.rao_ulen_m)
        except ConfigError as e:
            raise c.fail("vessel.rao", f"bad RAO file: {e}") from None
        if len(speeds) < 2:
            speeds = None
    if params is not None:
        from gateway.estimators.motion_rao import MotionRaoEstimator

        try:
            MotionRaoEstimator(table, params)  # a few ms
        except ValueError as e:
            raise c.fail("vessel.rao", f"{v.rao}: cannot serve the motion-RAO estimator: {e}"
                         ) from None
    return table, speeds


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


_P = TypeVar("_P", MotionRaoParams, GpsVelocityParams, SeaStateParams)


def _params(c: Checker, raw: Mapping[str, object], name: str, keys: tuple[Key, ...],
            cls: type[_P], given: Mapping[str, Any] | None = None) -> _P:
    """An estimator's ``Params`` from its table ``name``: each key through its row (``false``
    for None where the parameter is optional), then the class's own checks of the parameters
    together, its ``ValueError`` keyed to the first key it names that the table sets.
    ``given``: fields set by keys of another table (the vessel's lags), already checked."""
    t = c.table(raw.get(name, {}), name)
    c.unknown(t, name, {k.name for k in keys})
    values: dict[str, Any] = dict(given or {})
    for k in keys:
        assert k.field is not None
        if k.off and t.get(k.name) is False:
            values[k.field] = None
        elif k.name in t:
            values[k.field] = _get(c, t, name, k)
    try:
        return cls(**values)
    except ValueError as e:
        reason = str(e)
        named: list[tuple[int, Key]] = []
        for k in sorted(keys, key=lambda k: -len(k.field or "")):
            assert k.field is not None
            m = re.search(rf"\b{k.field}\b", reason)
            if m:
                named.append((m.start(), k))
                reason = re.sub(rf"\b{k.field}\b", k.name, reason)
        named.sort(key=lambda p: p[0])
        # the key the message names that the table sets; else the one it sets (the default
        # it names is not what the user wrote); else the one it names
        by_name = {k.name: k for k in keys}
        key = next((k for _, k in named if k.name in t), None) or \
            next((by_name[n] for n in t if n in by_name), None) or \
            (named[0][1] if named else None)
        raise c.fail(join(name, key.name) if key else name, reason) from None


#: The hull's lags: ``vessel`` key -> the ``GpsVelocityParams`` field it sets.
_LAGS = {"t_lon": "t_lon_s", "t_lat": "t_lat_s"}


def _gps_velocity(c: Checker, raw: Mapping[str, object], v: Mapping[str, object],
                  lags: Mapping[str, float | str], motion_rao: bool) -> GpsVelocityParams:
    """``[gps_velocity]`` with the vessel's lags T_lon, T_lat (eq. 7) in it.

    One meaning, one place: ``vessel.t_lon`` and ``gps_velocity.t_lon`` (kept for configs
    written before the vessel keys) set the same field, so a config setting both is an error
    naming both. ``"auto"`` is calibrated against the motion-RAO estimator, so it needs that
    estimator (``motion_rao``: ``vessel.rao`` and ``sync.motion`` set); until the calibration
    has a value the estimator runs on the default.
    """
    gv = raw.get("gps_velocity", {})
    given: dict[str, float] = {}
    for key, fld in _LAGS.items():
        if key not in v:
            continue
        if isinstance(gv, dict) and key in gv:
            raise c.fail(f"vessel.{key}", f"gps_velocity.{key} sets it too: the hull's lag is "
                         f"set once, as vessel.{key} (remove gps_velocity.{key})")
        val = lags[key]
        if val == "auto":
            if not motion_rao:
                raise c.fail(f"vessel.{key}", '"auto" is calibrated against the motion-RAO '
                             "estimator, which needs vessel.rao and sync.motion; set a number "
                             "of seconds instead")
        else:
            given[fld] = float(val)
    return _params(c, raw, "gps_velocity", GPS_VELOCITY, GpsVelocityParams, given)


def _sea_state(c: Checker, raw: Mapping[str, object]) -> SeaStateParams | None:
    """``[sea_state]``: the fusion's parameters, every key checked (also with ``enabled =
    false``, so that a config switched back on is one the gateway still takes), None when
    ``enabled = false``. ``motion_overlap`` is no key: the processing sets it from
    ``motion_rao.overlap`` where it builds the fuser."""
    t = c.table(raw.get("sea_state", {}), "sea_state")
    c.unknown(t, "sea_state", {k.name for k in SEA_STATE})
    enabled_key, *rows = SEA_STATE
    enabled = _get(c, t, "sea_state", enabled_key)
    fields = {k.name for k in rows}
    params = _params(c, {"sea_state": {n: v for n, v in t.items() if n in fields}},
                     "sea_state", tuple(rows), SeaStateParams)
    return params if enabled else None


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

    Returns
    -------
    GatewayConfig
        The config, every default filled in.

    Raises
    ------
    ConfigError
        For the first problem found, naming file, key and reason.
    """
    c = Checker(path, plain_text=True)
    base = base if base is not None else Path(path).resolve().parent
    raw = loads(c, text)
    c.unknown(raw, "", _TOP_LEVEL)

    v = c.table(raw.get("vessel", {}), "vessel")
    c.unknown(v, "vessel", set(_VESSEL))
    rao_s = _get(c, v, "vessel", _VESSEL["rao"])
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
        name=_get(c, v, "vessel", _VESSEL["name"]), rao=rao,
        rao_ulen_m=_get(c, v, "vessel", _VESSEL["rao_ulen"]),
        rao_speed_index=_get(c, v, "vessel", _VESSEL["rao_speed_index"]))
    # the hull's lags: seconds, or "auto"
    lags: dict[str, float | str] = {k: _get(c, v, "vessel", _VESSEL[k]) for k in _LAGS}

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
    c.unknown(sy, "sync", set(_SYNC))

    def sensor_ref(v: str) -> str | None:
        return None if v in seen else f"names no configured sensor; sensors: {', '.join(seen)}"

    def ref(key: str) -> str | None:
        k = _SYNC[key]
        return c.get(sy, "sync", key, k.kind, k.default, sensor_ref)  # type: ignore[no-any-return]

    def sync_num(key: str) -> float:
        return float(_get(c, sy, "sync", _SYNC[key]))

    delay_key = _SYNC["gps_compass_delay"]
    delay_bound = delay_key.bound
    assert delay_bound is not None

    def delay_check(v: str | float) -> str | None:
        if isinstance(v, float):
            return delay_bound(v)
        return None if v == "auto" else "must be \"auto\" or a number of seconds"

    delay = c.get(sy, "sync", delay_key.name, delay_key.kind, delay_key.default, delay_check)
    sync = SyncConfig(
        heading=ref("heading"), velocity=ref("velocity"), motion=ref("motion"),
        gps_compass_delay=delay, water_speed=ref("water_speed"),
        sigma_velocity_m_s=sync_num("sigma_velocity"),
        sigma_heading_deg=sync_num("sigma_heading"),
        sigma_rot_deg_s=sync_num("sigma_rot"),
        sigma_attitude_rate_deg_s=sync_num("sigma_attitude_rate"),
        delay_window_s=sync_num("delay_window"),
        delay_lowpass_s=sync_num("delay_lowpass"),
        delay_min_speed_m_s=sync_num("delay_min_speed"),
    )
    if sync.delay_lowpass_s > sync.delay_window_s:
        # the delay estimator needs the window to hold one low-pass length at least
        raise c.fail("sync.delay_lowpass" if "delay_lowpass" in sy else "sync.delay_window",
                     f"delay_lowpass ({number(sync.delay_lowpass_s)} s) must not be longer "
                     f"than delay_window ({number(sync.delay_window_s)} s)")

    motion_rao = _params(c, raw, "motion_rao", MOTION_RAO, MotionRaoParams)
    gps_velocity = _gps_velocity(c, raw, v, lags, rao is not None and sync.motion is not None)
    vessel = replace(vessel, t_lon_s=gps_velocity.t_lon_s, t_lat_s=gps_velocity.t_lat_s,
                     t_lon_auto=lags["t_lon"] == "auto", t_lat_auto=lags["t_lat"] == "auto")
    if rao is not None:
        table, speeds = _check_rao(c, vessel, motion_rao if sync.motion is not None else None)
        vessel = replace(vessel, rao_table=table, rao_speeds=speeds)

    sea_state = _sea_state(c, raw)
    auto = [k for k in _LAGS if lags[k] == "auto"]
    if sea_state is None and auto:
        # the processing calibrates the lags on the estimates in the fuser's order: no fuser,
        # no calibration, and "auto" would silently stay at its starting value
        raise c.fail("sea_state.enabled", f'false stops the lag calibration vessel.{auto[0]} = '
                     '"auto" needs; set the lags in seconds or enable the sea state')
    record = _record(c, c.table(raw.get("record", {}), "record"), base)

    st = c.table(raw.get("status", {}), "status")
    c.unknown(st, "status", set(_STATUS))
    status = StatusConfig(**{k.field or k.name: float(_get(c, st, "status", k))
                             for k in _STATUS.values()})
    outs_raw = raw.get("outputs", [])
    if not isinstance(outs_raw, list):
        raise c.fail("outputs", "must be an array of tables ([[outputs]])")
    outputs = tuple(_output(c, o, i, devices) for i, o in enumerate(outs_raw))
    return GatewayConfig(path=path, text=text, vessel=vessel, sensors=sensors, sync=sync,
                         record=record, status=status, outputs=outputs, motion_rao=motion_rao,
                         gps_velocity=gps_velocity, sea_state=sea_state)


def _record(c: Checker, r: dict[str, Any], base: Path) -> RecordConfig:
    """``[record]``: a rotation or a free-space floor of 0 (or false) is off."""
    c.unknown(r, "record", set(_RECORD))
    rdir = base / _get(c, r, "record", _RECORD["dir"])
    try:
        if rdir.exists() and not rdir.is_dir():
            raise c.fail("record.dir", f"not a directory: {rdir}")
    except OSError as e:  # a name too long, a component that is a file ...
        raise c.fail("record.dir", f"cannot use {short(str(rdir))}: {e.strerror}") from None

    def rec_num(key: str) -> float | None:
        val = _get(c, r, "record", _RECORD[key])
        return None if val is None else float(val)

    def opt_positive(key: str) -> float | None:
        val = r.get(key, _RECORD[key].default)
        if val is False or (val == 0 and not isinstance(val, bool)):
            return None  # rotation by this criterion switched off
        return rec_num(key)

    min_free = r.get("min_free_gb", _RECORD["min_free_gb"].default)
    return RecordConfig(
        dir=rdir,
        enabled=_get(c, r, "record", _RECORD["enabled"]),
        prefix=_get(c, r, "record", _RECORD["prefix"]),
        rotate_size_mb=opt_positive("rotate_size_mb"),
        rotate_minutes=opt_positive("rotate_minutes"),
        flush_interval_s=float(_get(c, r, "record", _RECORD["flush_interval"])),
        queue_size=_get(c, r, "record", _RECORD["queue_size"]),
        max_total_gb=rec_num("max_total_gb"),
        min_free_gb=None if min_free == 0 and not isinstance(min_free, bool)
        else rec_num("min_free_gb"),
    )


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
                 check=lambda v: None if v in OUTPUTS else
                 f"unknown output kind '{v}'; known: {', '.join(sorted(OUTPUTS))}")
    keys = OUTPUTS[kind]
    c.unknown(raw, where, {"kind", *(k.name for k in keys)})
    opts: dict[str, object] = {}
    for k in keys:
        check = (_tag_source_check if devices else None) \
            if (kind, k.name) == ("udp_nmea", "source") else k.checker()
        v = c.get(raw, where, k.name, k.kind, k.default, check)
        if v is not None:
            opts[k.name] = v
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
    """Read and validate a config file; see :func:`parse_config`.

    Parameters
    ----------
    path : str or PathLike
        The config file (UTF-8 TOML); relative paths in it are relative to its directory.

    Returns
    -------
    GatewayConfig
        The config.

    Raises
    ------
    ConfigError
        The file cannot be read, or for the first problem in it.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(p), "", "config file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(str(p), "", f"cannot read: {e}") from None
    return parse_config(text, str(p))
