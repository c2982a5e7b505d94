"""The Foxglove live view's own messages: ``foxglove.LocationFix`` and ``foxglove.FrameTransform``.

Pure functions, no I/O: the GPS position as a ``foxglove.LocationFix`` (the Map panel) and the
hull's attitude and heading as a ``foxglove.FrameTransform`` (the 3D panel), both JSON-encoded with
the minimal JSON Schemas below (Foxglove picks a panel by schema name; JSON-encoded messages of a
well-known schema are accepted as protobuf ones are).

Frames. The gateway's body frame is x forward, y starboard, z down (FRD) in a north-east-down world
(NED); roll is starboard down positive, pitch bow up positive, heading clockwise from north, heave
down positive. Foxglove's 3D panel is z up: the transform is given from a world frame ``world``
that is east-north-up (ENU) to a hull frame ``hull`` that is forward-left-up (FLU), as ROS's REP
103 has them. With ``R_nb = Rz(heading) Ry(pitch) Rx(roll)`` (body FRD to NED, the aerospace
z-y-x sequence) the rotation sent is ``R = P R_nb Q`` with ``P`` NED->ENU (swap x and y, negate z)
and ``Q`` FLU->FRD (negate y and z); the translation is ``(0, 0, -heave_m)`` (z up).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: Where the hull's transform hangs: east-north-up, the 3D panel's fixed frame.
WORLD_FRAME = "world"
#: The hull, forward-left-up, at the vessel's reference point.
HULL_FRAME = "hull"

LOCATION_TOPIC = "/foxglove/location"
TRANSFORM_TOPIC = "/foxglove/transform"

_TIME: dict[str, Any] = {
    "type": "object",
    "properties": {"sec": {"type": "integer", "minimum": 0},
                   "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
}
_VEC3: dict[str, Any] = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in ("x", "y", "z")},
}

#: JSON Schemas of the two well-known Foxglove schemas, restricted to the fields sent.
FOXGLOVE_SCHEMAS: Mapping[str, Mapping[str, Any]] = {
    "foxglove.LocationFix": {
        "title": "foxglove.LocationFix",
        "description": "A navigation satellite fix for any Global Navigation Satellite System",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "latitude": {"type": "number", "description": "degrees, north positive"},
            "longitude": {"type": "number", "description": "degrees, east positive"},
            "altitude": {"type": "number", "description": "m above the WGS 84 ellipsoid"},
            "position_covariance": {"type": "array", "items": {"type": "number"},
                                    "minItems": 9, "maxItems": 9},
            "position_covariance_type": {"type": "integer", "minimum": 0, "maximum": 3},
        },
    },
    "foxglove.FrameTransform": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": _VEC3,
            "rotation": {"type": "object",
                         "properties": {k: {"type": "number"} for k in ("x", "y", "z", "w")}},
        },
    },
}


def _stamp(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def hull_rotation_enu_flu(roll_deg: float, pitch_deg: float,
                          heading_deg: float) -> tuple[tuple[float, float, float], ...]:
    """The rotation matrix of the hull frame (FLU) in the world frame (ENU).

    Parameters
    ----------
    roll_deg, pitch_deg, heading_deg : float
        The gateway's attitude: roll starboard down positive, pitch bow up positive, heading
        clockwise from north.

    Returns
    -------
    tuple of three rows
        ``R`` with ``v_enu = R @ v_flu``: its columns are the hull's forward, left and up axes
        in east-north-up components.
    """
    phi, theta, psi = (math.radians(a) for a in (roll_deg, pitch_deg, heading_deg))
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    # R_nb = Rz(psi) Ry(theta) Rx(phi): body FRD -> NED
    r_nb = ((cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
            (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
            (-st, ct * sf, ct * cf))
    # P (NED -> ENU) swaps the first two rows and negates the third; Q (FLU -> FRD) negates the
    # second and third columns
    rows = (r_nb[1], r_nb[0], tuple(-v for v in r_nb[2]))
    return tuple((r[0], -r[1], -r[2]) for r in rows)


def quaternion_of(m: tuple[tuple[float, float, float], ...]) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix (Shepperd's method, ``w >= 0``).

    Parameters
    ----------
    m : tuple of three rows
        A proper rotation matrix.

    Returns
    -------
    tuple of float
        ``(x, y, z, w)``, Foxglove's order.
    """
    (a, b, c), (d, e, f), (g, h, i) = m
    tr = a + e + i
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((h - f) / s, (c - g) / s, (d - b) / s, 0.25 * s)
    elif a > e and a > i:
        s = 2.0 * math.sqrt(1.0 + a - e - i)
        q = (0.25 * s, (b + d) / s, (c + g) / s, (h - f) / s)
    elif e > i:
        s = 2.0 * math.sqrt(1.0 + e - a - i)
        q = ((b + d) / s, 0.25 * s, (f + h) / s, (c - g) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + i - a - e)
        q = ((c + g) / s, (f + h) / s, 0.25 * s, (d - b) / s)
    # one sign for the same rotation, so that consecutive messages interpolate the short way
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def frame_transform(t_ns: int, roll_deg: float, pitch_deg: float, heading_deg: float,
                    heave_m: float) -> dict[str, Any]:
    """A ``foxglove.FrameTransform`` of the hull (FLU) in the world (ENU), see the module notes.

    Parameters
    ----------
    t_ns : int
        UTC ns of the attitude.
    roll_deg, pitch_deg, heading_deg : float
        The gateway's attitude convention.
    heave_m : float
        Heave, down positive (sent as ``translation.z = -heave_m``).

    Returns
    -------
    dict
        The message, JSON-ready.
    """
    x, y, z, w = quaternion_of(hull_rotation_enu_flu(roll_deg, pitch_deg, heading_deg))
    return {"timestamp": _stamp(t_ns), "parent_frame_id": WORLD_FRAME,
            "child_frame_id": HULL_FRAME,
            "translation": {"x": 0.0, "y": 0.0, "z": -float(heave_m) + 0.0},
            "rotation": {"x": x, "y": y, "z": z, "w": w}}


def location_fix(t_ns: int, position: Mapping[str, Any], frame_id: str) -> dict[str, Any] | None:
    """A ``foxglove.LocationFix`` of a ``gateway.Position`` message.

    Parameters
    ----------
    t_ns : int
        UTC ns of the fix (the record's log time).
    position : mapping
        ``lat_deg``, ``lon_deg`` and optionally ``alt_m``.
    frame_id : str
        The sensor's name.

    Returns
    -------
    dict or None
        The message; None when latitude or longitude is not a finite number.
    """
    lat, lon, alt = position.get("lat_deg"), position.get("lon_deg"), position.get("alt_m")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
               for v in (lat, lon)):
        return None
    altitude = float(alt) if isinstance(alt, int | float) and math.isfinite(alt) else 0.0
    # covariance type 0: unknown (the gateway's messages carry HDOP, not a covariance)
    return {"timestamp": _stamp(t_ns), "frame_id": frame_id, "latitude": float(lat),  # type: ignore[arg-type]
            "longitude": float(lon), "altitude": altitude,  # type: ignore[arg-type]
            "position_covariance": [0.0] * 9, "position_covariance_type": 0}
