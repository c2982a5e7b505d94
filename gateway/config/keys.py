"""The one table of config keys: name, type, default, range with unit, and what the key does.

The parser (:mod:`gateway.config.parse`) reads every key through its row here, ``gateway
check-config`` describes the estimators' tables from it, and the README's table of the keys this
version adds is rendered from it (:func:`readme_table`; ``tests/gateway/test_config_keys.py``
keeps the README equal to it). Defaults are not written here: a row with a ``field`` takes the
default of that field of its dataclass (:mod:`gateway.config.model`); the rows of ``[motion_rao]``,
``[gps_velocity]`` and ``[sea_state]`` are made from the fields of :class:`MotionRaoParams`,
:class:`GpsVelocityParams` and :class:`SeaStateParams` (key = field name without its unit
suffix, meaning = the first sentence of the field's docstring entry), so that a parameter an
estimator gains is a config key at once. :data:`NUMBERS` is the range of every number outside
the estimators' tables.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

from drivers import DRIVER_TABLE
from gateway.config.model import (
    GpsVelocityParams,
    MotionRaoParams,
    RecordConfig,
    SeaStateParams,
    StatusConfig,
    SyncConfig,
    VesselConfig,
)
from gateway.config.net import baud_check
from gateway.tomlcheck import REQUIRED, Bound, number, short

#: Marks a row whose default is that of its dataclass field.
_FROM_FIELD: Any = object()


@dataclass(frozen=True, slots=True)
class Key:
    """One config key.

    Parameters
    ----------
    section : str
        Where it is written: ``vessel``, ``sensors[]``, ``outputs[tcp_json]``, ``motion_rao`` ...
    name : str
        The key as written (units are not part of a key's name).
    kind : type or tuple of type
        What :meth:`gateway.tomlcheck.Checker.get` accepts (an integer passes for a float).
    default : object
        ``REQUIRED``, None (absent: not set) or the value; see ``field``.
    bound : Bound, optional
        A number's physical range and unit.
    choices : tuple of str
        The strings allowed, for an enumeration.
    field : str, optional
        The dataclass field the value goes to; its default is the key's.
    doc : str
        What the key does (the README's "meaning").
    readme : bool
        Listed in the README's table of the keys this version adds.
    transport : str
        ``sensors[]`` only: the transport a driver-specific key belongs to ("" for every sensor).
    off : bool
        ``false`` sets the field to None (an optional parameter of an estimator).
    check : callable, optional
        A check of its own, instead of ``bound`` and ``choices``.
    shown_default : str, optional
        The default the README says, where absent means another module's default.
    """

    section: str
    name: str
    kind: type | tuple[type, ...]
    default: object = _FROM_FIELD
    bound: Bound | None = None
    choices: tuple[str, ...] = ()
    field: str | None = None
    doc: str = ""
    readme: bool = False
    transport: str = ""
    off: bool = False
    check: Callable[[Any], str | None] | None = None
    shown_default: str | None = None

    @property
    def dotted(self) -> str:
        """``section.name``, as the README and :data:`NUMBERS` name it."""
        return f"{self.section}.{self.name}"

    @property
    def unit(self) -> str:
        return self.bound.unit if self.bound is not None else ""

    def checker(self) -> Callable[[Any], str | None] | None:
        """The ``check`` for :meth:`~gateway.tomlcheck.Checker.get`: own, range or choices."""
        if self.check is not None:
            return self.check
        if self.bound is not None:
            return self.bound
        if self.choices:
            allowed = " or ".join(f'"{c}"' for c in self.choices)
            return lambda v: None if v in self.choices else f"must be {allowed}"
        return None


def _with_defaults(cls: type, *rows: Key) -> tuple[Key, ...]:
    """The rows of one section, each ``_FROM_FIELD`` default taken from ``cls``'s field."""
    defaults = {f.name: f.default for f in dataclasses.fields(cls)}
    return tuple(dataclasses.replace(k, default=defaults[k.field or k.name])
                 if k.default is _FROM_FIELD else k for k in rows)


#: A sensor name: in every topic of the sensor (``/raw/<name>``), so short and plain.
_NAME_RE = re.compile(r"^[a-z0-9_]{1,64}$")

#: How each driver reaches its device (the ``transport`` of its row in the driver table): the keys
#: it needs follow from this. A driver not listed reads a byte stream (serial device or
#: ``socket://`` URL).
TRANSPORT_OF_DRIVER: Mapping[str, str] = {
    name: row.transport for name, row in DRIVER_TABLE.items() if row.transport != "stream"}


def _not_empty(v: str) -> str | None:
    return None if v.strip() else "must not be empty"


#: The range of the hull's lags T_lon, T_lat (eq. 7 of Arai et al. 2011, 2 pi times a time
#: constant): 0 is a hull that follows the water particles exactly, 600 s a time constant of
#: about 95 s, beyond any ship's surge or sway response to waves.
LAG_BOUND = Bound(0.0, 600.0, "s")


def _lag_check(v: str | float) -> str | None:
    """A check of ``vessel.t_lon``, ``vessel.t_lat``: ``"auto"`` or seconds within
    :data:`LAG_BOUND`."""
    if isinstance(v, float):
        return LAG_BOUND(v)
    return None if v == "auto" else \
        f'must be "auto" or a number of seconds {LAG_BOUND.describe()} (got {short(v)})'


_LAG_DOC = ("s, T_{} of Arai et al. 2011 eq. 7, the GPS-velocity estimator's {} response "
            "`F = 1 / sqrt(1 + (T w_e / 2 pi)^2)`: 2 pi times the time constant of the hull's "
            "first-order {} response to the waves' particle velocity. The default 2 pi is a time "
            "constant of 1 s, a small craft's; larger for larger ships (a 175 m hull: 20-30 s). "
            '`"auto"`: calibrated online against the motion-RAO estimator (needs `vessel.rao` and '
            "`sync.motion`), starting from the default. Replaces `gps_velocity.t_{}` (set one of "
            "the two)")

VESSEL: tuple[Key, ...] = _with_defaults(
    VesselConfig,
    Key("vessel", "name", str, field="name"),
    Key("vessel", "rao", str, None),
    Key("vessel", "rao_ulen", float, bound=Bound(0.001, 10_000.0, "m"), field="rao_ulen_m",
        readme=True, doc="WAMIT `.4` files only: the length scale ULEN (m) of the run; rotations "
        "are read as `xi / (A / ULEN)` (an error for any other format)"),
    Key("vessel", "rao_speed_index", int, bound=Bound(0, 1000), field="rao_speed_index",
        readme=True, doc="ShipX `.re1` files only: which of the file's speeds to read (0 = the "
        "first; an error for any other format or past the last)"),
    Key("vessel", "t_lon", (str, float), bound=LAG_BOUND, field="t_lon_s", check=_lag_check,
        readme=True, shown_default="2 pi", doc=_LAG_DOC.format("lon", "surge", "surge", "lon")),
    Key("vessel", "t_lat", (str, float), bound=LAG_BOUND, field="t_lat_s", check=_lag_check,
        readme=True, shown_default="2 pi", doc=_LAG_DOC.format("lat", "sway", "sway", "lat")),
)

SENSORS: tuple[Key, ...] = (
    Key("sensors[]", "name", str, REQUIRED,
        check=lambda v: None if _NAME_RE.match(v) else
        "must match [a-z0-9_]+, at most 64 characters (it is used in topic names)"),
    Key("sensors[]", "driver", str, REQUIRED,
        check=lambda v: None if v in DRIVER_TABLE else
        f"unknown driver '{v}'; known: {', '.join(sorted(DRIVER_TABLE))}"),
    Key("sensors[]", "lever_arm", list, [0.0, 0.0, 0.0], Bound(-500.0, 500.0, "m")),
    Key("sensors[]", "latency", float, 0.0, Bound(0.0, 10.0, "s")),
    Key("sensors[]", "expected_interval", float, None, Bound(0.001, 3600.0, "s"), readme=True,
        doc="seconds between frames the device should keep (used by health checks)"),
    Key("sensors[]", "port", str, REQUIRED, transport="stream"),
    Key("sensors[]", "baudrate", int, 9600, transport="stream", check=baud_check),
    Key("sensors[]", "checksum", str, "required", choices=("required", "optional"),
        transport="stream"),
    # absent: None here, the framer's own 120
    Key("sensors[]", "max_length", int, None, Bound(11, 4096, "bytes"), transport="stream",
        shown_default="120", readme=True, doc="NMEA-framed drivers: longest accepted sentence in "
        "bytes, delimiters included"),
    Key("sensors[]", "interface", str, REQUIRED, transport="can", check=_not_empty),
    Key("sensors[]", "channel", str, REQUIRED, transport="can", check=_not_empty),
    Key("sensors[]", "bitrate", int, 250000, Bound(10_000, 1_000_000, "bit/s"), transport="can"),
    Key("sensors[]", "source", (int, list), None, Bound(0, 253), transport="can"),
    Key("sensors[]", "url", str, REQUIRED, transport="mavlink"),
    Key("sensors[]", "baudrate", int, 57600, transport="mavlink", check=baud_check),
    Key("sensors[]", "system_id", int, None, Bound(0, 255), transport="mavlink"),
)

SYNC: tuple[Key, ...] = _with_defaults(
    SyncConfig,
    Key("sync", "heading", str), Key("sync", "velocity", str), Key("sync", "motion", str),
    Key("sync", "gps_compass_delay", (str, float), bound=Bound(-10.0, 10.0, "s")),
    Key("sync", "water_speed", str),
    Key("sync", "sigma_velocity", float, bound=Bound(0.0, 10.0, "m/s"),
        field="sigma_velocity_m_s", readme=True,
        doc="m/s, one-sigma VI-GPS velocity per component, for the error budget (eqs. 4-5)"),
    Key("sync", "sigma_heading", float, bound=Bound(0.0, 30.0, "deg"), field="sigma_heading_deg",
        readme=True, doc="deg, heading"),
    Key("sync", "sigma_rot", float, bound=Bound(0.0, 30.0, "deg/s"), field="sigma_rot_deg_s",
        readme=True, doc="deg/s, rate of turn"),
    Key("sync", "sigma_attitude_rate", float, bound=Bound(0.0, 30.0, "deg/s"),
        field="sigma_attitude_rate_deg_s", readme=True, doc="deg/s, roll and pitch rates"),
    Key("sync", "delay_window", float, bound=Bound(60.0, 3600.0, "s"), field="delay_window_s",
        readme=True, doc="s of turning data the GPS-compass delay estimate uses"),
    Key("sync", "delay_lowpass", float, bound=Bound(2.0, 600.0, "s"), field="delay_lowpass_s",
        readme=True,
        doc="s, low-pass of both sides of the delay regression (waves averaged out)"),
    Key("sync", "delay_min_speed", float, bound=Bound(0.0, 20.0, "m/s"),
        field="delay_min_speed_m_s", readme=True,
        doc="m/s; slower, the delay is \"not observable\" and the last good value is held"),
)

RECORD: tuple[Key, ...] = _with_defaults(
    RecordConfig,
    Key("record", "dir", str, "recordings", check=_not_empty),
    Key("record", "enabled", bool, readme=True, doc="false: read and publish, record nothing"),
    Key("record", "prefix", str, readme=True,
        check=lambda v: None if re.match(r"^[A-Za-z0-9_.-]{1,100}$", v) else
        "may hold only letters, digits, '_', '-' and '.' (1 to 100 of them)",
        doc="file names are `PREFIX_YYYYmmddTHHMMSSZ.mcap` (UTC start of the file)"),
    Key("record", "rotate_size_mb", float, bound=Bound(0.1, 1_000_000.0, "MB"), readme=True,
        doc="start a new file past this size (0 or false: never)"),
    Key("record", "rotate_minutes", float, bound=Bound(0.01, 10_080.0, "min"), readme=True,
        doc="start a new file after this long (0 or false: never)"),
    Key("record", "flush_interval", float, bound=Bound(0.01, 1.0, "s"), field="flush_interval_s",
        readme=True, doc="seconds between chunk flushes: at most about this much data is at risk "
        "if the process is killed (0.01..1)"),
    Key("record", "queue_size", int, bound=Bound(100, 10_000_000, "records"), readme=True,
        doc="records waiting for the writer thread (when it is behind: a slow disk, a full "
        "chunk, a rotation; otherwise a batch goes straight into the open chunk); past it, new "
        "records are dropped and counted"),
    Key("record", "max_total_gb", float, bound=Bound(0.001, 1_000_000.0, "GB"), readme=True,
        doc="keep the recordings below this total size, oldest removed first"),
    Key("record", "min_free_gb", float, bound=Bound(0.0, 1_000_000.0, "GB"), readme=True,
        doc="keep this much free space on the recordings' file system: the oldest recordings "
        "(`PREFIX_*.mcap` only) are removed first (0: off)"),
)

STATUS: tuple[Key, ...] = _with_defaults(
    StatusConfig,
    Key("status", "interval", float, bound=Bound(0.01, 3600.0, "s"), field="interval_s",
        readme=True, doc="seconds between `/gateway/status` messages"),
    Key("status", "log_interval", float, bound=Bound(0.01, 86_400.0, "s"),
        field="log_interval_s", readme=True, doc="seconds between status summaries in the log"),
    Key("status", "silence_factor", float, bound=Bound(1.0, 1000.0), readme=True,
        doc="a sensor is flagged silent after `silence_factor x expected_interval` without a "
        "frame"),
    Key("status", "silence_default", float, bound=Bound(0.01, 3600.0, "s"),
        field="silence_default_s", readme=True,
        doc="the silence timeout of a sensor without `expected_interval`"),
)

#: The keys of each output kind, in the order they are read; the value goes to the output's class
#: as the keyword argument of that name (absent and None: the class's own default).
OUTPUTS: Mapping[str, tuple[Key, ...]] = {
    "udp_nmea": (
        Key("outputs[udp_nmea]", "address", str, REQUIRED),
        Key("outputs[udp_nmea]", "port", int, REQUIRED, Bound(1, 65535)),  # 0 cannot be sent to
        Key("outputs[udp_nmea]", "iec61162_450", bool, False),
        Key("outputs[udp_nmea]", "source", str, "GW0001"),
        Key("outputs[udp_nmea]", "ttl", int, 1, Bound(0, 255)),
        Key("outputs[udp_nmea]", "interface", str, None),
    ),
    "tcp_json": (
        Key("outputs[tcp_json]", "port", int, REQUIRED, Bound(0, 65535)),  # 0: the OS picks one
        Key("outputs[tcp_json]", "bind", str, "127.0.0.1"),
        Key("outputs[tcp_json]", "topics", list, None),
        Key("outputs[tcp_json]", "queue_size", int, 2000,
            Bound(1, 1_000_000, "lines per client")),
        # systemd/gateway.service's LimitNOFILE=4096 leaves room for one output at the top of this
        Key("outputs[tcp_json]", "max_clients", int, 64, Bound(1, 4096, "clients"), readme=True,
            doc="`tcp_json`: clients served at once; more are refused and counted (`refused` in "
            "the status)"),
    ),
    "foxglove": (
        Key("outputs[foxglove]", "port", int, 8765, Bound(0, 65535)),  # 0: the OS picks one
        Key("outputs[foxglove]", "bind", str, "127.0.0.1"),
        Key("outputs[foxglove]", "topics", list, None),
        Key("outputs[foxglove]", "queue_size", int, 1000,
            Bound(1, 1_000_000, "messages per viewer")),
        # three descriptors a viewer (its socket, the relay's to the SDK server, the SDK's end)
        Key("outputs[foxglove]", "max_clients", int, 16, Bound(1, 1024, "viewers")),
    ),
}


# -- the estimators' tables, made from their Params classes -------------------------------------

#: Unit suffixes of the Params fields, longest first: ``publish_period_s`` is ``publish_period``.
_SUFFIXES = (("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_hz", "Hz"), ("_deg", "deg"), ("_s", "s"),
             ("_m", "m"))


#: A parameter's range, an own check, or (for a string) the choices the config offers.
_Limit = Bound | Callable[[int], str | None] | tuple[str, ...]


def _power_of_two(lo: int, hi: int) -> Callable[[int], str | None]:
    """A check: an integer power of two in ``lo..hi`` (an FFT length)."""
    bound = Bound(lo, hi)

    def check(v: int) -> str | None:
        if v not in bound or v & (v - 1):
            return f"must be a power of two {bound.describe()} (got {number(v)})"
        return None
    return check


def _boolean(v: object) -> str | None:
    """A check: ``true`` or ``false`` (the kind check already holds it; a bool has no range)."""
    return None if isinstance(v, bool) else f"must be true or false (got {v!r})"


#: The physical range of each numeric parameter: generous for any ship, tight enough that what
#: passes runs (a window of hours, not of years; an FFT of at most 2**16 points; a direction grid
#: of at most 3600 points; the change test's history, ``n_avg * 2**(change_scales - 1)`` segment
#: spectra, at most 1024 of them). What the parameters say about each other (a band below
#: Nyquist, a step dividing 360) the Params class checks itself.
_MOTION_RAO_BOUNDS: Mapping[str, _Limit] = {
    "fs_hz": Bound(0.5, 100.0, "Hz"),
    "n_fft": _power_of_two(16, 2**16),
    "n_avg": Bound(1, 32),
    "overlap": Bound(0.0, 0.95),
    "omega_min_rad_s": Bound(0.01, 10.0, "rad/s"),
    "omega_max_rad_s": Bound(0.01, 20.0, "rad/s"),
    "publish_period_s": Bound(1.0, 86_400.0, "s"),
    "max_gap_s": Bound(0.0, 60.0, "s"),
    "heading_tol_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "sign_z": Bound(0.0, 100.0),
    "sign_robust": Bound(0.0, 1.0),
    "paper_dir_step_deg": Bound(1.0, 90.0, "deg"),
    "gain_fraction": Bound(0.0, 1.0, lo_open=True),
    "tolerance": Bound(0.0, 1.0, lo_open=True),
    "max_iter": Bound(1, 100_000),
    "dir_step_deg": Bound(0.1, 90.0, "deg"),
    "memory_s": Bound(1.0, 604_800.0, "s"),
    "rao_floor": Bound(0.0, 10.0),
    "tail_exponent": Bound(1.0, 20.0, lo_open=True),
    "reset_z": Bound(0.0, 100.0, lo_open=True),
    "reset_dir_deg": Bound(0.0, 180.0, "deg"),
    "reset_misfit": Bound(0.0, 1.0),
    "change_scales": Bound(1, 6),
    "local_misfit": Bound(0.0, 1.0),
    "rao_rel_floor": Bound(0.0, 1.0),
    "underway": _boolean,
    "speed_tol_m_s": Bound(0.0, 10.0, "m/s", lo_open=True),
    "min_speed_m_s": Bound(0.0, 20.0, "m/s"),
}

_GPS_VELOCITY_BOUNDS: Mapping[str, _Limit] = {
    "fs_hz": Bound(0.1, 50.0, "Hz"),
    "n_fft": _power_of_two(16, 2**16),
    "n_avg": Bound(1, 32),
    "t_lon_s": Bound(0.0, 600.0, "s"),
    "t_lat_s": Bound(0.0, 600.0, "s"),
    "current_cutoff_hz": Bound(0.0001, 1.0, "Hz"),
    "lowpass_order": Bound(1, 10),
    "min_encounter_hz": Bound(0.0001, 25.0, "Hz"),
    "max_encounter_hz": Bound(0.0001, 25.0, "Hz"),
    "max_wave_freq_rad_s": Bound(0.1, 20.0, "rad/s"),
    "resolve_coherence": Bound(0.0, 1.0),
    "memory_max_age_s": Bound(0.0, 86_400.0, "s"),
    "memory_dir_tol_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "memory_period_tol": Bound(0.0, 2.0, lo_open=True),
    "publish_period_s": Bound(1.0, 86_400.0, "s"),
    "max_gap_s": Bound(0.0, 60.0, "s"),
    "margin_s": Bound(0.0, 36_000.0, "s"),
    "heading_tol_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "max_components": Bound(1, 64),
    "min_component_fraction": Bound(0.0, 0.99),
    "smooth_bins": Bound(1, 101),
    "merge_valley": Bound(0.0, 1.0, lo_open=True),
    "merge_dir_deg": Bound(0.0, 90.0, "deg"),
    "merge_valley_dir": Bound(0.0, 1.0),
    "sigma_velocity_m_s": Bound(0.0, 10.0, "m/s"),
    "current_q_m_s": Bound(0.0, 1.0, "m/s per sqrt(s)"),
    "speed_q_m_s": Bound(0.0, 1.0, "m/s per sqrt(s)"),
    "current_meas_sigma_m_s": Bound(0.0, 10.0, "m/s", lo_open=True),
    "drift_sigma_m": Bound(0.0, 1000.0, "m"),
    "log_sigma_m_s": Bound(0.0, 10.0, "m/s", lo_open=True),
    "log_scale_sigma": Bound(0.0, 1.0),
    "log_scale_q": Bound(0.0, 1.0),
    "current_update_s": Bound(0.0, 3600.0, "s", lo_open=True),
    "current_sigma_max_m_s": Bound(0.0, 10.0, "m/s", lo_open=True),
    "log_max_age_s": Bound(0.0, 3600.0, "s"),
    "fit_systems": Bound(0, 2),
    "fit_min_speed_m_s": Bound(0.0, 50.0, "m/s"),
    "fit_ambiguity_nll": Bound(0.0, 1000.0),
    "fit_max_misfit": Bound(0.0, 1000.0, lo_open=True),
}


def _field_docs(cls: type) -> dict[str, str]:
    """Each field's entry of the ``Parameters`` section of ``cls``'s NumPy docstring, first
    sentence only, with reST's double backticks made Markdown's single ones."""
    lines = (inspect.getdoc(cls) or "").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln == "Parameters") + 2
    docs: dict[str, list[str]] = {}
    names: list[str] = []
    for ln in lines[start:]:
        if ln and not ln.startswith(" "):
            if " : " not in ln:
                break  # the next section
            names = [n.strip() for n in ln.split(" : ", 1)[0].split(",")]
            for n in names:
                docs[n] = []
        elif ln.strip():
            for n in names:
                docs[n].append(ln.strip())
    out = {}
    for n, text in docs.items():
        joined = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", " ".join(text).replace("``", "`"))
        # the first sentence: a full stop before a capital, not one of "eq. 5", "e.g."
        m = re.search(r"(?<!\beq)(?<!\beqs)(?<!e\.g)(?<!i\.e)\.(?:\s+(?=[A-Z])|$)", joined)
        out[n] = joined if joined.startswith("...") or not m else joined[:m.start() + 1]
    return out


def _param_keys(section: str, cls: type, bounds: Mapping[str, _Limit]) -> tuple[Key, ...]:
    """One row per field of the frozen dataclass ``cls``, in its order: type and choices from the
    annotation (or ``bounds``, where it allows fewer), default from the field, meaning from the
    docstring, range from ``bounds``."""
    hints = typing.get_type_hints(cls)
    docs = _field_docs(cls)
    rows = []
    for f in dataclasses.fields(cls):
        name, unit = f.name, ""
        for suffix, u in _SUFFIXES:
            if f.name.endswith(suffix):
                name, unit = f.name.removesuffix(suffix), u
                break
        hint = hints[f.name]
        args = typing.get_args(hint)
        off = type(None) in args  # float | None: ``false`` is None
        base = next(a for a in args if a is not type(None)) if off else hint
        limit = bounds.get(f.name)
        if typing.get_origin(base) is Literal:
            kind: type = str
            choices = limit if isinstance(limit, tuple) else \
                tuple(str(a) for a in typing.get_args(base))
        else:
            kind, choices = base, ()
        bound = limit if isinstance(limit, Bound) else None
        # the range's unit is what an error message says: it must be the field's own
        if bound is not None and bound.unit != unit and unit and not bound.unit.startswith(unit):
            raise AssertionError(f"{cls.__name__}.{f.name}: unit {bound.unit!r}, not {unit!r}")
        doc = docs[f.name].replace("None", "`false`") if off else docs[f.name]
        check = None if isinstance(limit, Bound | tuple) else limit
        rows.append(Key(section, name, kind, f.default, bound, choices, field=f.name, doc=doc,
                        off=off, check=check))
    # a docstring names the fields; the config names the keys
    names = {k.field: k.name for k in rows if k.field is not None and k.field != k.name}
    pattern = re.compile(r"\b(" + "|".join(sorted(names, key=len, reverse=True)) + r")\b")
    return tuple(dataclasses.replace(k, doc=pattern.sub(lambda m: names[m.group()], k.doc))
                 for k in rows)


MOTION_RAO: tuple[Key, ...] = _param_keys("motion_rao", MotionRaoParams, _MOTION_RAO_BOUNDS)
GPS_VELOCITY: tuple[Key, ...] = _param_keys("gps_velocity", GpsVelocityParams,
                                            _GPS_VELOCITY_BOUNDS)

#: The range of each ``SeaStateParams`` field a user sets: a source held for at most a week, a
#: stall of at most an hour (the estimates held meanwhile are memory), sigma floors and caps
#: within what a figure can be (a direction sigma of more than 180 deg says nothing more), a
#: JONSWAP gamma of 1 (Pierson-Moskowitz) to 20 on at most 4096 points. What the fields say
#: about each other (a band with omega_max above omega_min, a direction floor below its cap)
#: the Params class checks.
_SEA_STATE_BOUNDS: Mapping[str, _Limit] = {
    "max_age_s": Bound(0.0, 604_800.0, "s", lo_open=True),
    "stall_s": Bound(1.0, 3600.0, "s"),
    "hs_sigma_floor_m": Bound(0.0, 10.0, "m", lo_open=True),
    "wp_sigma_floor_rad_s": Bound(0.0, 1.0, "rad/s", lo_open=True),
    "dir_sigma_floor_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "dir_sigma_max_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "resolve_max_deg": Bound(0.0, 180.0, "deg", lo_open=True),
    "disagree_sigmas": Bound(0.0, 100.0, lo_open=True),
    "lag_sigma_rel": Bound(0.0, 10.0),
    "motion_sigma_rel": Bound(0.0, 10.0),
    "unseen_sigma_rel": Bound(0.0, 10.0),
    "gps_sigma_rel": Bound(0.0, 10.0),
    "previous_max_age_s": Bound(0.0, 86_400.0, "s"),
    "gamma": Bound(1.0, 20.0),
    "omega_min_rad_s": Bound(0.01, 10.0, "rad/s"),
    "omega_max_rad_s": Bound(0.01, 20.0, "rad/s"),
    "n_omega": Bound(2, 4096),
}

#: ``SeaStateParams`` fields that are not keys: derived from another table where the processing
#: builds the fuser (``motion_overlap`` is ``motion_rao.overlap``, :mod:`gateway.processing`).
SEA_STATE_DERIVED = frozenset({"motion_overlap"})

#: ``[sea_state]``: ``enabled`` (the config's own, no Params field), then one row per user field
#: of :class:`SeaStateParams`.
SEA_STATE: tuple[Key, ...] = (
    Key("sea_state", "enabled", bool, True, check=_boolean,
        doc="false: no `/waves/sea_state` (each estimator still publishes its own topic), nor "
        "the lag calibration run on the fused estimates (`/waves/lag_calibration`; an error with "
        '`vessel.t_lon` or `t_lat` = `"auto"`); the other keys are still checked'),
    *(k for k in _param_keys("sea_state", SeaStateParams, _SEA_STATE_BOUNDS)
      if k.field not in SEA_STATE_DERIVED))

#: Every key, section by section, in the order the README and ``docs/interfaces.md`` list them.
KEYS: tuple[Key, ...] = (VESSEL + SENSORS + SYNC + RECORD + STATUS
                         + tuple(k for rows in OUTPUTS.values() for k in rows)
                         + MOTION_RAO + GPS_VELOCITY + SEA_STATE)

#: Every number a config can hold outside the estimators' tables, with its physical range and
#: unit. Generous for any ship, tight enough that what passes here runs: a latency of 1e10 s would
#: drop every decoded record, a status interval of 1e-300 s spin a core, a queue size of 2**63 be
#: no memory bound at all. Keys as in the README's table, ``[]`` for any index; the baud rates
#: are :data:`~gateway.config.net.BAUDRATES`.
NUMBERS: Mapping[str, Bound] = {
    k.dotted: k.bound for k in KEYS
    if k.bound is not None and k.section not in ("motion_rao", "gps_velocity", "sea_state")}


def section(name: str) -> Mapping[str, Key]:
    """The rows of one table by key (for ``sensors[]``, the keys every sensor takes)."""
    return {k.name: k for k in KEYS if k.section == name and not k.transport}


# -- rendering ----------------------------------------------------------------------------------

def default_text(k: Key) -> str:
    """A default as the README writes it: ``256``, ``true``, ```gateway```, ``none``."""
    d = k.default
    if k.shown_default is not None:
        return k.shown_default
    if d is REQUIRED:
        return "required"
    if d is None:
        return "none"
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, str):
        return f"`{d}`"
    if isinstance(d, int | float):
        return number(d)
    return f"`{d}`"


def readme_table() -> str:
    """The README's table of the keys this version adds, rendered from :data:`KEYS`."""
    lines = ["| key | default | meaning |", "|---|---|---|"]
    lines += [f"| `{k.dotted}` | {default_text(k)} | {k.doc} |" for k in KEYS if k.readme]
    return "\n".join(lines)


def range_text(k: Key) -> str:
    """A key's range as ``docs/interfaces.md`` writes it: ``0.5..100 Hz``, ``"lobe", "argmax"``."""
    if k.choices:
        return ", ".join(f'`"{c}"`' for c in k.choices)
    if k.check is not None and k.field == "n_fft":
        return "a power of two, 16..65536"
    b = k.bound
    if b is None:
        return ""
    unit = f" {b.unit}" if b.unit else ""
    lo = f"more than {number(b.lo)}, at most " if b.lo_open else f"{number(b.lo)}.."
    return f"{lo}{number(b.hi)}{unit}"


def docs_table(name: str) -> str:
    """The table of one estimator section (or ``sea_state``) in ``docs/interfaces.md``,
    rendered from :data:`KEYS`."""
    kinds = {float: "number", int: "integer", str: "string", bool: "bool"}
    lines = ["| key | type | default | range | meaning |", "|---|---|---|---|---|"]
    for k in KEYS:
        if k.section != name:
            continue
        kind = kinds[k.kind] if isinstance(k.kind, type) else "value"
        if k.off:
            kind += " or false"
        default = default_text(k).replace("none", "false (derived)") if k.off else default_text(k)
        lines.append(f"| `{k.name}` | {kind} | {default} | {range_text(k)} | {k.doc} |")
    return "\n".join(lines)
