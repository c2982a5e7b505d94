"""Velocity and heave at the reference point from sensors at lever arms (seed 2, eq. 3 and its
rigid-body generalisation).

Conventions (``docs/interfaces.md``): body frame x forward, y starboard, z down, lever arms in
metres in that frame; heading and rate of turn clockwise; roll starboard down, pitch bow up; z-y-x
Euler angles, body to NED ``R = Rz(psi) Ry(theta) Rx(phi)``.

What ``u`` and ``v`` are
------------------------
The reference point's horizontal velocity over ground resolved on the *heading* axes (the levelled
body frame: forward along the heading, starboard across it), i.e. with NED velocity ``(vn, ve)``::

    u =  vn cos(psi) + ve sin(psi),      v = -vn sin(psi) + ve cos(psi).

This is the paper's surge/sway over ground ``U_OG = (u_OG, v_OG)``. It is not the velocity on the
tilted body axes; the two differ by (1 - cos roll) of the vertical velocity, negligible here.

Eq. 3 (yaw only)
----------------
A rigid body turning at ``r`` (rad/s) moves a point at ``(X, Y)`` by ``omega x r = (-r Y, r X)``,
so the velocity at the reference point is the antenna's minus that::

    u = SOG cos(COG - psi) + r Y,        v = SOG sin(COG - psi) - r X          (seed 2, eq. 3)

Full lever arm
--------------
With roll and pitch the antenna velocity over ground is ``v_ref + R (omega x r)`` with the body
rates ``omega = (p, q, r)`` from the Euler angles and their rates (Fossen 2021, eq. 2.41)::

    p = phi' - psi' sin(theta)
    q = theta' cos(phi) + psi' sin(phi) cos(theta)
    r = -theta' sin(phi) + psi' cos(phi) cos(theta)

Resolved on the heading axes the heading drops out: ``Rz(psi)^T R = Ry(theta) Rx(phi)``, so::

    (u, v) = (u_antenna, v_antenna) - [Ry(theta) Rx(phi) (omega x r)]_{x, y}.

With roll and pitch zero this is eq. 3. The roll-rate term is what eq. 3 leaves in: an antenna
12 m above the reference point rolling at 0.1 rad/s moves 1.2 m/s to starboard.

Heave
-----
A point at lever arm ``r`` is displaced vertically by ``(R r)_z - r_z`` from its mean position by
the attitude alone; ``(R r)_z = -sin(theta) x + cos(theta) sin(phi) y + cos(theta) cos(phi) z``
(heading-independent). An MRU reporting heave at its own position therefore gives the reference
point's heave as ``heave_mru - ((R r)_z - r_z)``.

Rates from attitude
-------------------
When the MRU sends no rates, :func:`attitude_rates` differentiates roll and pitch with
:func:`gateway.sync.interp.local_slope`: a least-squares line over a symmetric window (default
+-0.25 s), so no phase lag, 0.3 % attenuation at an 8.5 s roll period, and the noise of n samples
averaged (see :mod:`gateway.sync.interp`).

References
----------
.. [1] Y. Arai, E. Pedersen, N. Kouguchi, K. Yamada, "Onboard Wave Sensing with Velocity
   Information GPS", TransNav 2011 (eqs. 2-5).
.. [2] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed.,
   Wiley 2021, ch. 2.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.sync.interp import local_slope

__all__ = [
    "attitude_rates",
    "body_rates",
    "eq3_velocity",
    "heave_to_reference",
    "heave_to_reference_scalar",
    "levelled_velocity",
    "rigid_body_velocity",
    "rigid_body_velocity_scalar",
    "rotation_offset_levelled",
    "rotation_offset_levelled_scalar",
]

FloatArray = NDArray[np.float64]


def _f(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def _lever(lever_arm: ArrayLike) -> tuple[float, float, float]:
    r = np.asarray(lever_arm, dtype=np.float64).ravel()
    if r.shape != (3,):
        raise ValueError("lever_arm must have 3 components (x fwd, y stbd, z down), m")
    return float(r[0]), float(r[1]), float(r[2])


def levelled_velocity(vn_m_s: ArrayLike, ve_m_s: ArrayLike,
                      heading_deg: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """NED horizontal velocity resolved on the heading axes: (forward, starboard), m/s."""
    h = np.radians(_f(heading_deg))
    vn, ve = _f(vn_m_s), _f(ve_m_s)
    c, s = np.cos(h), np.sin(h)
    return vn * c + ve * s, -vn * s + ve * c


def eq3_velocity(vn_m_s: ArrayLike, ve_m_s: ArrayLike, heading_deg: ArrayLike,
                 rot_deg_s: ArrayLike, lever_arm: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Seed 2, eq. 3: (u, v) at the reference point from the antenna's velocity, yaw only.

    ``u = u_ant + r Y``, ``v = v_ant - r X`` with r the rate of turn in rad/s; the antenna height
    and roll/pitch are ignored. ``SOG cos(COG - psi)`` equals ``vn cos psi + ve sin psi``.

    Parameters
    ----------
    vn_m_s, ve_m_s : array_like
        Antenna velocity over ground, north and east.
    heading_deg, rot_deg_s : array_like
        Heading and rate of turn (positive to starboard) at the velocity epochs.
    lever_arm : array_like, shape (3,)
        Antenna position in the body frame, m (only x and y are used).
    """
    x, y, _ = _lever(lever_arm)
    ua, va = levelled_velocity(vn_m_s, ve_m_s, heading_deg)
    r = np.radians(_f(rot_deg_s))
    return ua + r * y, va - r * x


def body_rates(roll_deg: ArrayLike, pitch_deg: ArrayLike, roll_rate_deg_s: ArrayLike,
               pitch_rate_deg_s: ArrayLike,
               rot_deg_s: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Body angular rates (p, q, r), rad/s, from Euler angles and their rates (deg, deg/s)."""
    ph, th = np.radians(_f(roll_deg)), np.radians(_f(pitch_deg))
    dph, dth, dps = (np.radians(_f(a)) for a in (roll_rate_deg_s, pitch_rate_deg_s, rot_deg_s))
    p = dph - dps * np.sin(th)
    q = dth * np.cos(ph) + dps * np.sin(ph) * np.cos(th)
    r = -dth * np.sin(ph) + dps * np.cos(ph) * np.cos(th)
    return p, q, r


def rotation_offset_levelled(
    lever_arm: ArrayLike, roll_deg: ArrayLike, pitch_deg: ArrayLike,
    roll_rate_deg_s: ArrayLike, pitch_rate_deg_s: ArrayLike, rot_deg_s: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``Ry(theta) Rx(phi) (omega x r)``: the antenna's velocity relative to the reference point on
    the heading axes (forward, starboard, down), m/s."""
    x, y, z = _lever(lever_arm)
    p, q, r = body_rates(roll_deg, pitch_deg, roll_rate_deg_s, pitch_rate_deg_s, rot_deg_s)
    wx = q * z - r * y
    wy = r * x - p * z
    wz = p * y - q * x
    ph, th = np.radians(_f(roll_deg)), np.radians(_f(pitch_deg))
    cf, sf, ct, st = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
    lx = ct * wx + st * sf * wy + st * cf * wz
    ly = cf * wy - sf * wz
    lz = -st * wx + ct * sf * wy + ct * cf * wz
    return lx, ly, lz


def rigid_body_velocity(
    vn_m_s: ArrayLike, ve_m_s: ArrayLike, heading_deg: ArrayLike, rot_deg_s: ArrayLike,
    roll_deg: ArrayLike, pitch_deg: ArrayLike, roll_rate_deg_s: ArrayLike,
    pitch_rate_deg_s: ArrayLike, lever_arm: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """(u, v) at the reference point with the full rigid-body lever arm (module docstring).

    Parameters
    ----------
    vn_m_s, ve_m_s : array_like
        Antenna velocity over ground, north and east.
    heading_deg, rot_deg_s : array_like
        Heading and rate of turn at the epochs.
    roll_deg, pitch_deg, roll_rate_deg_s, pitch_rate_deg_s : array_like
        Attitude and its rates at the epochs (Euler-angle rates, as the MRU payloads carry).
    lever_arm : array_like, shape (3,)
        Antenna position, body frame, m.
    """
    ua, va = levelled_velocity(vn_m_s, ve_m_s, heading_deg)
    lx, ly, _ = rotation_offset_levelled(lever_arm, roll_deg, pitch_deg, roll_rate_deg_s,
                                         pitch_rate_deg_s, rot_deg_s)
    return ua - lx, va - ly


def rotation_offset_levelled_scalar(
    roll_deg: float, pitch_deg: float, roll_rate_deg_s: float, pitch_rate_deg_s: float,
    rot_deg_s: float, lever_arm: tuple[float, float, float],
) -> tuple[float, float, float]:
    """:func:`rotation_offset_levelled` for one epoch, in plain floats (the streaming path)."""
    x, y, z = lever_arm
    d = math.pi / 180.0
    ph, th = roll_deg * d, pitch_deg * d
    dph, dth, dps = roll_rate_deg_s * d, pitch_rate_deg_s * d, rot_deg_s * d
    cf, sf, ct, st = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th)
    p = dph - dps * st
    q = dth * cf + dps * sf * ct
    r = -dth * sf + dps * cf * ct
    wx, wy, wz = q * z - r * y, r * x - p * z, p * y - q * x
    return (ct * wx + st * sf * wy + st * cf * wz, cf * wy - sf * wz,
            -st * wx + ct * sf * wy + ct * cf * wz)


def rigid_body_velocity_scalar(
    vn: float, ve: float, heading_deg: float, rot_deg_s: float, roll_deg: float,
    pitch_deg: float, roll_rate_deg_s: float, pitch_rate_deg_s: float,
    lever_arm: tuple[float, float, float],
) -> tuple[float, float]:
    """:func:`rigid_body_velocity` for one epoch, in plain floats."""
    h = heading_deg * (math.pi / 180.0)
    ch, sh = math.cos(h), math.sin(h)
    lx, ly, _ = rotation_offset_levelled_scalar(roll_deg, pitch_deg, roll_rate_deg_s,
                                                pitch_rate_deg_s, rot_deg_s, lever_arm)
    return vn * ch + ve * sh - lx, -vn * sh + ve * ch - ly


def heave_to_reference(heave_m: ArrayLike, roll_deg: ArrayLike, pitch_deg: ArrayLike,
                       lever_arm: ArrayLike) -> FloatArray:
    """Heave (positive down) at the reference point from heave measured at ``lever_arm``.

    ``heave_ref = heave_sensor - ((R r)_z - r_z)``; e.g. an MRU 10 m forward of the reference
    point with the bow 1 deg up sits ``10 sin(1 deg) = 0.175 m`` higher, so its heave reads
    0.175 m less (more negative, heave is down) than the reference point's.
    """
    x, y, z = _lever(lever_arm)
    ph, th = np.radians(_f(roll_deg)), np.radians(_f(pitch_deg))
    rz = -np.sin(th) * x + np.cos(th) * np.sin(ph) * y + np.cos(th) * np.cos(ph) * z
    return np.asarray(_f(heave_m) - (rz - z), dtype=np.float64)


def heave_to_reference_scalar(heave_m: float, roll_deg: float, pitch_deg: float,
                              lever_arm: tuple[float, float, float]) -> float:
    """:func:`heave_to_reference` for one sample, in plain floats (the streaming path)."""
    x, y, z = lever_arm
    ph, th = math.radians(roll_deg), math.radians(pitch_deg)
    ct = math.cos(th)
    rz = -math.sin(th) * x + ct * math.sin(ph) * y + ct * math.cos(ph) * z
    return heave_m - (rz - z)


def attitude_rates(t_query: ArrayLike, t: ArrayLike, roll_deg: ArrayLike, pitch_deg: ArrayLike,
                   half_window_s: float = 0.25) -> tuple[FloatArray, FloatArray]:
    """Roll and pitch rates (deg/s) by local least-squares slopes (zero phase; see module doc)."""
    return (local_slope(t_query, t, roll_deg, half_window_s),
            local_slope(t_query, t, pitch_deg, half_window_s))
