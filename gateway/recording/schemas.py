"""The JSON Schemas (draft 2020-12) of every message the gateway records, by schema name.

Recordings carry ``json`` messages with ``jsonschema`` schemas (``docs/interfaces.md``,
"Recordings"), so that Foxglove and any JSON tool open them as they are. This module is the one
place the schemas live:

- ``gateway.Raw`` and ``gateway.RawCan``: a frame's exact bytes, base64 (what replay reads);
- one schema per payload dataclass of :mod:`drivers.base` (``gateway.Heading``, ``gateway.Motion``,
  ...), *derived* from the dataclass fields, so that adding a payload type to
  :data:`drivers.base.Payload` adds its schema without touching this file;
- ``gateway.Status`` and ``gateway.Event``: the gateway's own health and its discrete events;
- the synchronisation's and the estimators' topics (``gateway.BodyVelocity`` ...).

:data:`SCHEMAS` maps the name to the schema as a plain ``dict`` (JSON-ready); the recorder writes it
into every file. It is also a registry: a component outside the product (the simulator's truth
topics) adds its own with :func:`register_schemas` when it is imported, so that the product never
imports it.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any

from drivers.base import TOPIC_OF, Payload

__all__ = [
    "DRAFT",
    "SCHEMAS",
    "dataclass_schema",
    "payload_types",
    "register_schemas",
    "schema_data",
    "schema_for_payload",
]

#: The JSON Schema dialect every schema here declares.
DRAFT = "https://json-schema.org/draft/2020-12/schema"

# Standard base64 alphabet with padding: what ``base64.b64encode`` writes. ``contentEncoding`` lets
# Foxglove show the field as bytes; the pattern makes a validator actually check it (2020-12 treats
# ``contentEncoding`` as an annotation only).
_BASE64: dict[str, Any] = {
    "type": "string",
    "contentEncoding": "base64",
    "pattern": "^(?:[A-Za-z0-9+/]{4})*(?:[A-Za-z0-9+/]{2}==|[A-Za-z0-9+/]{3}=)?$",
}

_PREFIX = "gateway."


def schema_for_payload(payload_type: type) -> str:
    """The schema name of a payload dataclass, e.g. ``Heading`` -> ``"gateway.Heading"``.

    Parameters
    ----------
    payload_type : type
        A payload dataclass of :mod:`drivers.base` (or an instance's ``type()``).

    Returns
    -------
    str
        The key of its schema in :data:`SCHEMAS`.

    Raises
    ------
    KeyError
        When the type is not a known payload type (it has no schema).
    """
    name = _PREFIX + payload_type.__name__
    if name not in SCHEMAS or payload_type not in payload_types():
        raise KeyError(f"{payload_type!r} is not a payload type of drivers.base")
    return name


def payload_types() -> tuple[type, ...]:
    """Every payload dataclass: the members of :data:`drivers.base.Payload` and of ``TOPIC_OF``.

    Both places are read so that a new payload type gets its schema as soon as it is added to
    either; the order is that of the ``Payload`` union.
    """
    seen: dict[type, None] = {}
    for t in (*typing.get_args(Payload), *TOPIC_OF):
        if isinstance(t, type) and dataclasses.is_dataclass(t):
            seen[t] = None
    return tuple(seen)


def _field_schema(tp: Any) -> tuple[dict[str, Any], bool]:
    """JSON Schema of one annotated field type and whether ``None`` is allowed.

    ``None`` means "not sent": :func:`drivers.base.payload_dict` leaves such fields out, so an
    optional field becomes a property that is not required, and its value (when present) is never
    null.
    """
    origin = typing.get_origin(tp)
    if origin is typing.Union or isinstance(tp, types.UnionType):
        args: tuple[Any, ...] = typing.get_args(tp)
        non_none = [a for a in args if a is not type(None)]
        nullable = len(non_none) != len(args)
        if len(non_none) == 1:
            sub, _ = _field_schema(non_none[0])
            return sub, nullable
        return {"anyOf": [_field_schema(a)[0] for a in non_none]}, nullable
    # bool before int: bool is an int subclass in Python but not in JSON Schema.
    if tp is bool:
        return {"type": "boolean"}, False
    if tp is int:
        return {"type": "integer"}, False
    if tp is float:
        return {"type": "number"}, False
    if tp is str:
        return {"type": "string"}, False
    if tp is bytes:
        return dict(_BASE64), False
    if origin in (list, tuple, typing.Sequence, Iterable) or tp in (list, tuple):
        elems = [a for a in typing.get_args(tp) if a is not Ellipsis]
        items = _field_schema(elems[0])[0] if elems else {}
        return {"type": "array", "items": items}, False
    if origin in (dict, Mapping) or tp is dict:
        args = typing.get_args(tp)
        values = _field_schema(args[1])[0] if len(args) == 2 else {}
        return {"type": "object", "additionalProperties": values}, False
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _object_schema(tp), False
    # Anything else (Any, a Protocol ...): accept whatever the encoder wrote.
    return {}, False


def _object_schema(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    properties: dict[str, Any] = {}
    required: list[str] = []
    for f in dataclasses.fields(cls):
        sub, _nullable = _field_schema(hints[f.name])
        properties[f.name] = sub
        has_default = (
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        # Only a field without a default is certain to be present in every message: a field
        # defaulting to None is left out when not sent, and tools other than the gateway may leave
        # out a defaulted one.
        if not has_default:
            required.append(f.name)
    out: dict[str, Any] = {"type": "object", "properties": properties}
    if required:
        out["required"] = required
    # Payload messages are written from the dataclass alone, so any other key is a bug to catch.
    out["additionalProperties"] = False
    return out


def dataclass_schema(cls: type, name: str | None = None) -> dict[str, Any]:
    """Derive the JSON Schema of a dataclass's fields.

    Parameters
    ----------
    cls : type
        A dataclass. Field types map as ``float`` -> number, ``int`` -> integer, ``bool`` ->
        boolean, ``str`` -> string, ``bytes`` -> base64 string, sequences -> array; ``X | None``
        -> ``X``, not required (the field is left out when it was not sent).
    name : str, optional
        The schema title; ``"gateway.<ClassName>"`` by default.

    Returns
    -------
    dict
        A draft 2020-12 schema with ``title`` and, from the class docstring, ``description``.
    """
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"{cls!r} is not a dataclass")
    schema: dict[str, Any] = {"$schema": DRAFT, "title": name or _PREFIX + cls.__name__}
    doc = (cls.__doc__ or "").strip()
    if doc:
        schema["description"] = doc.splitlines()[0]
    schema.update(_object_schema(cls))
    return schema


def _raw() -> dict[str, Any]:
    return {
        "$schema": DRAFT,
        "title": "gateway.Raw",
        "description": "One frame's exact bytes as received, delimiters included (base64).",
        "type": "object",
        "properties": {"data": dict(_BASE64)},
        "required": ["data"],
    }


def _raw_can() -> dict[str, Any]:
    return {
        "$schema": DRAFT,
        "title": "gateway.RawCan",
        "description": "One CAN frame: its 29-bit identifier and its data bytes (base64).",
        "type": "object",
        "properties": {
            "id": {"type": "integer", "minimum": 0, "maximum": 0x1FFFFFFF},
            "data": dict(_BASE64),
        },
        "required": ["id", "data"],
    }


_COUNTER: dict[str, Any] = {"type": "integer", "minimum": 0}


def _status() -> dict[str, Any]:
    sensor = {
        "type": "object",
        "properties": {
            "frames": _COUNTER,
            "bytes": _COUNTER,
            "checksum_errors": _COUNTER,
            "resyncs": _COUNTER,
            "gaps": _COUNTER,
            "reconnects": _COUNTER,
            "connected": {"type": "boolean"},
            "silent": {"type": "boolean"},
            "last_frame_age_s": {"type": ["number", "null"]},
        },
        # Any further counter of drivers.base.Counters (garbage_bytes, malformed ...) and its
        # by_kind table ({kind: count}).
        "additionalProperties": {
            "anyOf": [
                _COUNTER,
                {"type": "object", "additionalProperties": _COUNTER},
            ]
        },
    }
    recorder = {
        "type": "object",
        "properties": {
            "recording": {"type": "boolean"},
            "current_path": {"type": ["string", "null"]},
            "files": _COUNTER,
            "messages_written": _COUNTER,
            "bytes_written": _COUNTER,
            "dropped": _COUNTER,
            "queue_depth": _COUNTER,
            "write_errors": _COUNTER,
            "last_error": {"type": ["string", "null"]},
        },
    }
    return {
        "$schema": DRAFT,
        "title": "gateway.Status",
        "description": "The gateway's health: per-sensor counters, recorder, bus and clock.",
        "type": "object",
        "properties": {
            "sensors": {"type": "object", "additionalProperties": sensor},
            "recorder": recorder,
            "bus": {"type": "object"},
            "clock": {"type": "object"},
        },
    }


def _event() -> dict[str, Any]:
    return {
        "$schema": DRAFT,
        "title": "gateway.Event",
        "description": "A discrete event: disconnected, reconnected, clock_step, recording_started",
        "type": "object",
        "properties": {
            "kind": {"type": "string", "minLength": 1},
            "sensor": {"type": "string"},
            "detail": {"type": "string"},
        },
        "required": ["kind"],
        # Flat extras (step_s, path ...), so that a plot panel can use them directly.
        "additionalProperties": {"type": ["number", "string", "boolean"]},
    }


def _flat(name: str, description: str, props: dict[str, Any],
          required: tuple[str, ...]) -> dict[str, Any]:
    return {"$schema": DRAFT, "title": name, "description": description, "type": "object",
            "properties": props, "required": list(required)}


_NUM_OR_NULL: dict[str, Any] = {"type": ["number", "null"]}


def _derived() -> dict[str, dict[str, Any]]:
    """The synchronisation's topics (``/nav/...``, see docs/interfaces.md)."""
    n, b, st = _NUM_OR_NULL, {"type": "boolean"}, {"type": "string"}
    return {
        "gateway.BodyVelocity": _flat(
            "gateway.BodyVelocity",
            "Velocity over ground at the reference point on the heading axes (u forward, v "
            "starboard), its error budget (eqs. 4-5), the heading, rate of turn and delay used, "
            "and the vertical velocity (down) with its source",
            {k: n for k in ("u_m_s", "v_m_s", "sigma_u_m_s", "sigma_v_m_s", "heading_deg",
                            "rot_deg_s", "delay_s", "w_down_m_s")}
            | {"full_lever_arm": b, "vertical_source": {"type": "string",
                                                         "enum": ["gps", "heave_rate", ""]}},
            ("u_m_s", "v_m_s", "sigma_u_m_s", "sigma_v_m_s")),
        "gateway.GpsCompassDelay": _flat(
            "gateway.GpsCompassDelay",
            "The GPS-compass delay: positive when the compass's data are older (it lags)",
            {"delay_s": n, "sigma_s": n, "observable": b, "status": st, "estimated": b},
            ("delay_s", "observable", "status")),
        "gateway.MotionRef": _flat(
            "gateway.MotionRef",
            "Heave (down), roll (starboard down) and pitch (bow up) at the reference point",
            {"heave_m": n, "roll_deg": n, "pitch_deg": n}, ("roll_deg", "pitch_deg")),
        "gateway.WavesMotionRao": _flat(
            "gateway.WavesMotionRao",
            "Sea state from heave, roll and pitch and the vessel's RAOs (Brodtkorb et al. 2018): "
            "Hs, Tp, relative (beta: 180 head sea, positive from port) and true direction, the "
            "point-wise spectrum",
            {k: n for k in ("hs_m", "tp_s", "wp_rad_s", "rel_dir_deg", "dir_to_deg",
                            "dir_from_deg", "heading_deg", "misfit", "confidence")}
            | {"omega_rad_s": {"type": "array", "items": {"type": "number"}},
               "spectrum_m2_s": {"type": "array", "items": n},
               "window_start_ns": {"type": "integer"}, "window_end_ns": {"type": "integer"},
               "steady": b, "method": st, "n_windows": {"type": "integer"},
               "extrapolated_fraction": n,
               # under way only (motion_rao.underway)
               "speed_m_s": n, "rao_speed_m_s": n,
               "speed_source": {"type": "string",
                                "enum": ["log", "gps_velocity", "ground", "none"]},
               "ambiguous": b,
               "alternatives": {"type": "array", "items": {
                   "type": "object", "properties": {
                       "kind": st,
                       **{k: n for k in ("hs_m", "tp_s", "rel_dir_deg", "dir_from_deg")}},
                   "required": ["kind", "hs_m", "tp_s", "rel_dir_deg", "dir_from_deg"]}},
               "flags": {"type": "array", "items": st}},
            ("hs_m", "tp_s", "rel_dir_deg", "steady")),
        "gateway.WavesGpsVelocity": _flat(
            "gateway.WavesGpsVelocity",
            "Current and wave components from the VI-GPS velocities (Arai et al.): current over "
            "ground (to), wave components (period, amplitude, height, relative and true direction, "
            "sigma), Hs from the components, how the water speed was obtained, and under way the "
            "directional fit (one or two systems: Hs, Tp, direction, spreading, sigmas)",
            {"current_speed_m_s": n, "current_dir_to_deg": n, "hs_m": n,
             "components": {"type": "array", "items": {
                 "type": "object", "properties": {
                     k: n for k in ("period_s", "amplitude_m", "height_m", "rel_dir_deg",
                                    "dir_from_deg", "sigma_amplitude_m")},
                 "required": ["period_s", "amplitude_m"]}},
             "sigma_current_m_s": n, "current_observable": b, "heading_deg": n,
             "speed_through_water_m_s": n, "water_speed_source": st, "water_speed_model": st,
             "steady": b, "flags": {"type": "array", "items": st},
             "window_start_ns": {"type": "integer"}, "window_end_ns": {"type": "integer"},
             "fit": {"type": ["object", "null"], "properties": {
                 **{k: n for k in ("hs_m", "sigma_hs_m", "tp_s", "sigma_tp_s", "wp_rad_s",
                                   "rel_dir_deg", "dir_to_deg", "dir_from_deg", "sigma_dir_deg",
                                   "spread_deg", "misfit")},
                 "direction_ambiguous": b, "accepted": b, "n_evaluations": {"type": "integer"},
                 "systems": {"type": "array", "items": {
                     "type": "object", "properties": {
                         **{k: n for k in ("hs_m", "tp_s", "rel_dir_deg", "dir_to_deg",
                                           "dir_from_deg", "spread_deg", "sigma_hs_m",
                                           "sigma_tp_s", "sigma_dir_deg", "mirror_nll")},
                         "direction_basis": st}}},
                 "alternatives": {"type": "array", "items": {
                     "type": "object", "properties": {
                         k: n for k in ("hs_m", "tp_s", "rel_dir_deg", "dir_from_deg", "nll")}}}}}},
            ("current_speed_m_s", "current_dir_to_deg", "hs_m", "components")),
        "gateway.WavesSeaState": _flat(
            "gateway.WavesSeaState",
            "One sea state from both wave estimators: Hs, Tp, wp and the directions (beta: 180 "
            "head sea, positive from port), each with its sigma, the inverse-variance weights of "
            "the motion-RAO and GPS-velocity estimates per figure, the spectrum, and what stays "
            "ambiguous",
            {k: n for k in ("hs_m", "sigma_hs_m", "tp_s", "sigma_tp_s", "wp_rad_s",
                            "sigma_wp_rad_s", "rel_dir_deg", "dir_to_deg", "dir_from_deg",
                            "sigma_dir_deg", "heading_deg")}
            | {"omega_rad_s": {"type": "array", "items": {"type": "number"}},
               "spectrum_m2_s": {"type": "array", "items": n},
               "spectrum_source": {"type": "string", "enum": ["motion_rao", "jonswap", ""]},
               "sources": {"type": "array", "items": {
                   "type": "string", "enum": ["motion_rao", "gps_velocity"]}},
               "weights": {"type": "object", "properties": {
                   k: {"type": "object", "additionalProperties": {
                       "type": "number", "minimum": 0, "maximum": 1}}
                   for k in ("hs", "wp", "dir")}, "required": ["hs", "wp", "dir"]},
               "inputs": {"type": "object", "additionalProperties": {
                   "type": "object", "properties": {
                       **{k: n for k in ("hs_m", "sigma_hs_m", "tp_s", "wp_rad_s",
                                         "sigma_wp_rad_s", "dir_from_deg", "sigma_dir_deg")},
                       "dir_ambiguous": b, "steady": b,
                       "window_end_ns": {"type": "integer"}},
                   "required": ["hs_m", "sigma_hs_m", "window_end_ns"]}},
               "steady": b, "ambiguous": b,
               "flags": {"type": "array", "items": st},
               "resolved": {"type": "array", "items": st},
               "alternatives": {"type": "array", "items": {
                   "type": "object", "properties": {
                       "kind": st, "branch": st,
                       **{k: n for k in ("period_s", "amplitude_m", "rel_dir_deg",
                                         "dir_from_deg")}},
                   "required": ["kind", "period_s", "rel_dir_deg", "dir_from_deg"]}},
               "window_start_ns": {"type": "integer"}, "window_end_ns": {"type": "integer"},
               "gps_component": {"type": "integer", "minimum": -1}},
            ("hs_m", "sigma_hs_m", "tp_s", "rel_dir_deg", "dir_from_deg", "sources", "weights",
             "steady", "window_end_ns")),
        "gateway.LagCalibration": _flat(
            "gateway.LagCalibration",
            "The hull's surge and sway lags of Arai et al. eq. 7 (T_lon, T_lat, s) calibrated "
            "against the motion-RAO spectrum, with their sigmas, and the lags the GPS-velocity "
            "estimator uses (applied where the vessel's t_lon/t_lat say \"auto\")",
            {k: n for k in ("t_lon_s", "t_lat_s", "sigma_t_lon_s", "sigma_t_lat_s",
                            "t_common_s", "sigma_t_common_s", "weight", "dispersion",
                            "t_lon_used_s", "t_lat_used_s")}
            | {"split": b, "valid": b, "applied": b, "t_lon_auto": b, "t_lat_auto": b,
               "n_windows": {"type": "integer"}, "flags": {"type": "array", "items": st},
               "window_end_ns": {"type": "integer"}},
            ("t_lon_s", "t_lat_s", "valid", "applied", "t_lon_used_s", "t_lat_used_s",
             "window_end_ns")),
        "gateway.TimeOffset": _flat(
            "gateway.TimeOffset", "Host UTC minus GPS time (as gpsd's TOFF), robustly tracked",
            {"offset_s": n, "jitter_s": n, "status": st, "verdict": st, "raw_offset_s": n,
             "n_used": {"type": "integer"}, "rejected": {"type": "integer"}},
            ("status", "verdict")),
    }


def _build() -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {"gateway.Raw": _raw(), "gateway.RawCan": _raw_can()}
    for cls in payload_types():
        out[_PREFIX + cls.__name__] = dataclass_schema(cls)
    out["gateway.Status"] = _status()
    out["gateway.Event"] = _event()
    out.update(_derived())
    return out


#: Schema name -> JSON Schema (draft 2020-12): the product's, and those added by
#: :func:`register_schemas`. Treat as read-only otherwise.
SCHEMAS: dict[str, dict[str, Any]] = _build()


def register_schemas(schemas: Mapping[str, Mapping[str, Any]]) -> None:
    """Add schemas defined outside the product (the simulator's truth topics) to :data:`SCHEMAS`.

    Every writer looks its schemas up in :data:`SCHEMAS`, so a registered schema is stored the
    same way by all of them. Registering the same schema again is a no-op (modules are imported
    once, but a test may reload one).

    Parameters
    ----------
    schemas : mapping
        Schema name -> JSON Schema (a JSON-ready mapping).

    Raises
    ------
    ValueError
        A name is already registered with a different schema: one name means one schema in
        every file.
    """
    for name, schema in schemas.items():
        have = SCHEMAS.get(name)
        if have is not None and have != schema:
            raise ValueError(f"schema {name!r} is already registered with a different body")
    for name, schema in schemas.items():
        SCHEMAS.setdefault(name, dict(schema))


def schema_data(name: str, bodies: Mapping[str, Mapping[str, Any]] | None = None) -> bytes:
    """The data of the Schema record every writer stores for schema ``name``: compact JSON.

    Parameters
    ----------
    name : str
        A schema name, e.g. ``gateway.Heading``.
    bodies : mapping, optional
        Bodies to prefer over :data:`SCHEMAS` (replay keeps a copied topic's schema as its
        input stored it, whatever this process has registered).

    Returns
    -------
    bytes
        The body from ``bodies``, else from :data:`SCHEMAS`, else a schema with only ``$schema``
        and ``title`` (a name nothing registered), as ``json.dumps`` with ``(",", ":")``.
    """
    body = ((bodies.get(name) if bodies is not None else None) or SCHEMAS.get(name)
            or {"$schema": DRAFT, "title": name})
    return json.dumps(body, separators=(",", ":")).encode()
