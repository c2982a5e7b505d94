"""The error budget of the reference-point velocity (seed 2, eqs. 4 and 5), per sample.

Eq. 4 is the total differential of eq. 3 (:mod:`gateway.sync.leverarm`)::

    du = du_GPS + v (dtheta + r dt) + Y (dr + r' dt)
    dv = dv_GPS - u (dtheta + r dt) - X (dr + r' dt)

with ``du_GPS = dV_N cos(theta) + dV_E sin(theta)``, ``dv_GPS = dV_E cos(theta) - dV_N sin(theta)``,
``u, v`` in these partial derivatives being ``SOG cos(COG - theta)`` and ``SOG sin(COG - theta)``,
the antenna's levelled velocity (the reference point's differs by ``r Y``, ``r X``; the
functions here take whichever the caller gives, the synchroniser gives the antenna's), and ``dt``
the timing error of the heading data: the heading used is the heading at ``t + dt``, so
it is off by ``r dt`` and the rate of turn by ``r' dt``. A compass lagging the GPS by ``d``
seconds, uncorrected, is ``dt = -d``. The paper prints the last term as ``Y dr (1 + dt)``, which
is not dimensionally consistent; the expansion of eq. 3 gives ``Y (dr + r' dt)``, used here.

Eq. 5 is its variance for independent errors (no timing error)::

    sigma_u^2 = sigma_GPS^2 + v^2 sigma_theta^2 + Y^2 sigma_r^2
    sigma_v^2 = sigma_GPS^2 + u^2 sigma_theta^2 + X^2 sigma_r^2

:func:`velocity_sigma` is what ``/nav/body_velocity`` publishes: eq. 5 with the residual uncertainty
of the estimated delay, ``sigma_d``, added to the heading and rate-of-turn terms
(``sigma_theta^2 + (r sigma_d)^2``, ``sigma_r^2 + (r' sigma_d)^2``) and, for the full lever arm,
the roll- and pitch-rate noise through the antenna height (``Z^2 sigma_q^2`` in u,
``Z^2 sigma_p^2`` in v). Sensor errors are taken as white and independent: the sigmas are those of
one interpolated value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SensorSigmas", "eq4_deviation", "eq5_sigma", "velocity_sigma",
           "velocity_sigma_scalar"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SensorSigmas:
    """One-sigma sensor errors the budget uses.

    Parameters
    ----------
    velocity_m_s : float
        VI-GPS velocity, per horizontal component (default 0.01 m/s).
    heading_deg : float
        Heading (default 0.1 deg).
    rot_deg_s : float
        Rate of turn (default 0.05 deg/s).
    attitude_rate_deg_s : float
        Roll and pitch rates, sent or differenced (default 0.02 deg/s).
    """

    velocity_m_s: float = 0.01
    heading_deg: float = 0.1
    rot_deg_s: float = 0.05
    attitude_rate_deg_s: float = 0.02

    def __post_init__(self) -> None:
        for name in ("velocity_m_s", "heading_deg", "rot_deg_s", "attitude_rate_deg_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")


def _f(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def eq4_deviation(
    du_gps: ArrayLike, dv_gps: ArrayLike, u: ArrayLike, v: ArrayLike, x: float, y: float,
    rot_rad_s: ArrayLike, dtheta_rad: ArrayLike, drot_rad_s: ArrayLike, dt_s: ArrayLike = 0.0,
    rot_accel_rad_s2: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Seed 2, eq. 4: the deviation (du, dv) of eq. 3's output from the sensor errors.

    Parameters
    ----------
    du_gps, dv_gps : array_like
        GPS velocity error on the heading axes, m/s.
    u, v : array_like
        Surge and sway over ground, m/s.
    x, y : float
        Antenna position (X_GPS, Y_GPS), m.
    rot_rad_s : array_like
        Rate of turn r.
    dtheta_rad, drot_rad_s : array_like
        Heading and rate-of-turn errors.
    dt_s : array_like
        Timing error of the heading data (heading used = heading at t + dt; a lagging compass,
        uncorrected, is -delay).
    rot_accel_rad_s2 : array_like
        r', for the rate-of-turn error the timing error causes.
    """
    dth = _f(dtheta_rad) + _f(rot_rad_s) * _f(dt_s)
    dr = _f(drot_rad_s) + _f(rot_accel_rad_s2) * _f(dt_s)
    return _f(du_gps) + _f(v) * dth + y * dr, _f(dv_gps) - _f(u) * dth - x * dr


def eq5_sigma(u: ArrayLike, v: ArrayLike, x: float, y: float, sigma_gps_m_s: float,
              sigma_heading_rad: float, sigma_rot_rad_s: float) -> tuple[FloatArray, FloatArray]:
    """Seed 2, eq. 5: (sigma_u, sigma_v) of eq. 3's output for independent sensor errors."""
    uu, vv = _f(u), _f(v)
    su2 = sigma_gps_m_s**2 + vv**2 * sigma_heading_rad**2 + y**2 * sigma_rot_rad_s**2
    sv2 = sigma_gps_m_s**2 + uu**2 * sigma_heading_rad**2 + x**2 * sigma_rot_rad_s**2
    return np.sqrt(su2), np.sqrt(sv2)


def velocity_sigma(
    u: ArrayLike, v: ArrayLike, lever_arm: ArrayLike, sigmas: SensorSigmas,
    rot_deg_s: ArrayLike = 0.0, rot_accel_deg_s2: ArrayLike = 0.0, sigma_delay_s: float = 0.0,
    full_lever_arm: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """(sigma_u, sigma_v) published with ``/nav/body_velocity`` (module docstring).

    Parameters
    ----------
    u, v : array_like
        Surge and sway over ground, m/s (the antenna's levelled velocity; module docstring).
    lever_arm : array_like, shape (3,)
        Antenna position, body frame, m.
    sigmas : SensorSigmas
    rot_deg_s, rot_accel_deg_s2 : array_like
        Rate of turn and its rate of change at the epoch.
    sigma_delay_s : float
        Standard error of the GPS-compass delay applied.
    full_lever_arm : bool
        Whether roll and pitch rates were used (adds their noise through the antenna height).
    """
    x, y, z = (float(c) for c in np.asarray(lever_arm, dtype=np.float64).ravel())
    d = np.pi / 180.0
    r = _f(rot_deg_s) * d
    rdot = _f(rot_accel_deg_s2) * d
    sth2 = (sigmas.heading_deg * d) ** 2 + (r * sigma_delay_s) ** 2
    sr2 = (sigmas.rot_deg_s * d) ** 2 + (rdot * sigma_delay_s) ** 2
    uu, vv = _f(u), _f(v)
    su2 = sigmas.velocity_m_s**2 + vv**2 * sth2 + y**2 * sr2
    sv2 = sigmas.velocity_m_s**2 + uu**2 * sth2 + x**2 * sr2
    if full_lever_arm:
        sa2 = (sigmas.attitude_rate_deg_s * d) ** 2
        su2 = su2 + z**2 * sa2
        sv2 = sv2 + z**2 * sa2
    return np.sqrt(su2), np.sqrt(sv2)



def velocity_sigma_scalar(u: float, v: float, lever_arm: tuple[float, float, float],
                          sigmas: SensorSigmas, rot_deg_s: float, rot_accel_deg_s2: float,
                          sigma_delay_s: float, full_lever_arm: bool) -> tuple[float, float]:
    """:func:`velocity_sigma` for one epoch, in plain floats (the streaming path)."""
    x, y, z = lever_arm
    d = math.pi / 180.0
    r = rot_deg_s * d
    rdot = rot_accel_deg_s2 * d
    sth2 = (sigmas.heading_deg * d) ** 2 + (r * sigma_delay_s) ** 2
    sr2 = (sigmas.rot_deg_s * d) ** 2 + (rdot * sigma_delay_s) ** 2
    su2 = sigmas.velocity_m_s**2 + v**2 * sth2 + y**2 * sr2
    sv2 = sigmas.velocity_m_s**2 + u**2 * sth2 + x**2 * sr2
    if full_lever_arm:
        sa2 = (sigmas.attitude_rate_deg_s * d) ** 2
        su2 = su2 + z**2 * sa2
        sv2 = sv2 + z**2 * sa2
    return math.sqrt(su2), math.sqrt(sv2)
