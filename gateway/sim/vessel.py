"""A vessel moving and turning in a random sea: track, first-order motions, sensors at lever arms.

Conventions (``docs/interfaces.md``): earth frame north-east-down (NED), body frame x forward,
y starboard, z down; heave positive down, roll positive starboard down, pitch positive bow up,
heading and rate of turn clockwise (to starboard); ``beta = Theta - heading`` with ``Theta`` the
waves' propagation direction, 180 head sea, 0 following, (0, 180) waves from port.

Track
-----
The heading follows a :class:`HeadingSchedule` (turns at a set rate of turn, with the rate ramped at
a set angular acceleration so it changes smoothly). The ship moves through the water at speed U
(constant or piecewise linear in time) along its heading, and the water moves over ground with the
current, so

    p_water(t) = p(0) + int_0^t U (cos psi, sin psi) dt,      p_ground(t) = p_water(t) + U_c t.

Phase bookkeeping
-----------------
The sea (:class:`gateway.sim.sea.Sea`) is defined in the frame moving with the water. Component i
has elevation ``zeta_i(t, p) = Re{a_i exp(i psi_i)}`` with

    psi_i(t) = w_i t - k_i . p_water(t) + phi_i

at the ship's reference point: its phase is evaluated at the ship's *integrated* position, never
as ``w_e t``. Differentiating gives the encounter frequency ``d psi_i / dt = w_i - k_i . V =
w_i - k_i U cos(beta_i)``, with V the velocity through the water; the form stays right when the
ship turns or changes speed (the phase is the integral of w_e, not w_e times t), and the current
does not Doppler-shift what the ship sees. The response in dof d is, for each instant,

    x_d(t) = sum_i Re{ H_d(w_i, beta_i(t)) a_i exp(i psi_i(t)) },   beta_i(t) = Theta_i - psi(t),

with the RAO ``H_d`` of the table interpolated at the component's relative direction at that
instant (quasi-steady in heading: a turn at 1 deg/s changes beta by a few degrees per wave period,
and the transient of a resonant roll is not modelled). **The RAO is evaluated at the wave
frequency w_i, not at the encounter frequency**: exact for speed-dependent tables given against
wave frequency (as VERES writes them) and for zero speed; an approximation when a zero-speed table
is used at speed, where the resonances really sit at encounter frequencies. The motion rates are
the exact time derivatives of these sums,
``Re{(i w_e,i H_d + dH_d/dbeta dbeta/dt) a_i exp(i psi_i)}`` (the second term, from the RAO's
change with heading during a turn, uses the slope of the linear interpolation).

Wave-induced surge and sway
---------------------------
The horizontal first-order velocity of the hull is modelled as the deep-water surface particle
velocity at the reference point, ``u_i = w_i zeta_i`` along the propagation direction (Newman 1977,
eq. 6.23 at z = 0), filtered by a first-order lag ``F(w) = 1 / (1 + i w tau)`` with ``tau =
horizontal_lag_s`` (magnitude 1 / sqrt(1 + (w tau)^2), phase -atan(w tau): the response function
of the GPS-velocity estimator's paper with T = 2 pi tau), evaluated at the wave frequency like the
RAOs. It is decomposed on the body axes with cos(beta_i) (surge) and sin(beta_i) (sway). No
wave-induced yaw: the heading is the schedule's. The horizontal *displacement* this velocity
implies (well under 1 m) is not added to the track positions.

Rigid-body kinematics
---------------------
Euler angles in z-y-x order (yaw psi, then pitch theta, then roll phi), body to NED rotation
``R = Rz(psi) Ry(theta) Rx(phi)`` (Fossen 2021, eq. 2.18), body rates from Euler rates
``omega = T^-1(phi, theta) [phi', theta', psi']`` (Fossen 2021, eq. 2.41):

    p = phi' - psi' sin(theta)
    q = theta' cos(phi) + psi' sin(phi) cos(theta)
    r = -theta' sin(phi) + psi' cos(phi) cos(theta)

A sensor at lever arm r (body frame) is at ``p_ref + R r``; its vertical displacement (positive
down) is ``heave + (R r)_z - r_z``, and its velocity over ground is ``v_ref + R (omega x r)``
(all rotations, not only yaw, no small-angle approximation).

References
----------
.. [1] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed.,
   Wiley 2021, ch. 2 (kinematics) and ch. 10 (encounter frequency, RAO-based simulation).
.. [2] J. N. Newman, "Marine Hydrodynamics", MIT Press 1977, ch. 6 (deep-water particle velocity).
.. [3] O. M. Faltinsen, "Sea Loads on Ships and Offshore Structures", Cambridge University Press
   1990, ch. 2 and 3 (linear superposition, encounter frequency).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.rao import DOFS, RaoTable, wrap_beta
from gateway.sim.sea import Sea

__all__ = [
    "HeadingSchedule",
    "SensorMotion",
    "Vessel",
    "VesselMotion",
    "body_rates",
    "rotation_matrix",
    "sensor_motion",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

# (time x component) elements per block: bounds the working set to ~100 MB in a turn.
_BLOCK_ELEMENTS = 1_000_000
# Step of the numerically integrated track, s (chord error < 1e-4 m at 1 deg/s and 10 m/s).
_TRACK_DT = 0.05


def _wrap180(deg: FloatArray) -> FloatArray:
    w = np.mod(deg + 180.0, 360.0) - 180.0
    return np.asarray(np.where(w == -180.0, 180.0, w), dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# Heading schedule
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Turn:
    start: float
    ramp: float  # time to reach the peak rate, s
    cruise: float  # time at the peak rate, s
    peak: float  # peak rate of turn, deg/s (> 0)
    sign: float  # +1 to starboard, -1 to port
    angle: float  # |change of heading|, deg

    @property
    def end(self) -> float:
        return self.start + 2.0 * self.ramp + self.cruise


@dataclass(frozen=True)
class HeadingSchedule:
    """Heading targets reached by turns at a realistic rate of turn.

    Parameters
    ----------
    targets : sequence of (time_s, heading_deg)
        The first entry is the initial heading (held before and until the next target); each
        further entry starts a turn, the short way round (exactly 180 deg turns to starboard), at
        its time or when the previous turn ends, whichever is later. Times must not decrease.
    rate_deg_s : float
        Rate of turn in a turn, deg/s (default 1).
    accel_deg_s2 : float
        Angular acceleration with which the rate of turn is built up and taken off, deg/s^2
        (default 0.2: 5 s to reach 1 deg/s). The rate of turn is continuous (trapezoidal, or
        triangular for small turns), the heading continuously differentiable.

    Examples
    --------
    >>> s = HeadingSchedule([(0.0, 350.0), (60.0, 20.0)])   # turns to starboard through 0
    >>> float(s.heading_deg(1e3)), float(s.rot_deg_s(80.0))
    (20.0, 1.0)
    """

    targets: Sequence[tuple[float, float]]
    rate_deg_s: float = 1.0
    accel_deg_s2: float = 0.2
    _turns: tuple[_Turn, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        targets = tuple((float(t), float(h)) for t, h in self.targets)
        if not targets:
            raise ValueError("a heading schedule needs at least the initial heading")
        if not (self.rate_deg_s > 0 and self.accel_deg_s2 > 0):
            raise ValueError("rate_deg_s and accel_deg_s2 must be > 0")
        if any(b[0] < a[0] for a, b in itertools.pairwise(targets)):
            raise ValueError("target times must not decrease")
        if not all(math.isfinite(v) for tgt in targets for v in tgt):
            raise ValueError("target times and headings must be finite")
        object.__setattr__(self, "targets", targets)
        r, a = self.rate_deg_s, self.accel_deg_s2
        heading = targets[0][1]
        free_at = -math.inf
        turns: list[_Turn] = []
        for t_k, h_k in targets[1:]:
            delta = float(_wrap180(np.array(h_k - heading)))
            heading = h_k
            if delta == 0.0:
                continue
            d = abs(delta)
            if d >= r * r / a:
                peak, ramp, cruise = r, r / a, (d - r * r / a) / r
            else:
                peak = math.sqrt(d * a)
                ramp, cruise = peak / a, 0.0
            turn = _Turn(max(t_k, free_at), ramp, cruise, peak, math.copysign(1.0, delta), d)
            turns.append(turn)
            free_at = turn.end
        object.__setattr__(self, "_turns", tuple(turns))

    @classmethod
    def constant(cls, heading_deg: float) -> HeadingSchedule:
        """A schedule holding one heading."""
        return cls([(0.0, heading_deg)])

    @property
    def initial_heading_deg(self) -> float:
        return self.targets[0][1]

    @property
    def span_s(self) -> tuple[float, float]:
        """(first turn start, last turn end); (0, 0) without turns."""
        if not self._turns:
            return (0.0, 0.0)
        return (self._turns[0].start, self._turns[-1].end)

    def _progress(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Accumulated signed turn angle (unwrapped, deg) and rate of turn (deg/s) at t."""
        angle = np.zeros_like(t)
        rate = np.zeros_like(t)
        a = self.accel_deg_s2
        for tr in self._turns:
            tau = t - tr.start
            total = 2.0 * tr.ramp + tr.cruise
            up = (tau > 0) & (tau < tr.ramp)
            mid = (tau >= tr.ramp) & (tau < tr.ramp + tr.cruise)
            down = (tau >= tr.ramp + tr.cruise) & (tau < total)
            done = tau >= total
            phi = np.zeros_like(t)
            rt = np.zeros_like(t)
            phi[up] = 0.5 * a * tau[up] ** 2
            rt[up] = a * tau[up]
            phi[mid] = 0.5 * tr.peak * tr.ramp + tr.peak * (tau[mid] - tr.ramp)
            rt[mid] = tr.peak
            phi[down] = tr.angle - 0.5 * a * (total - tau[down]) ** 2
            rt[down] = a * (total - tau[down])
            phi[done] = tr.angle
            angle += tr.sign * phi
            rate += tr.sign * rt
        return angle, rate

    def heading_deg(self, t: ArrayLike) -> FloatArray:
        """Heading in [0, 360) at times t (s)."""
        tt = np.asarray(t, dtype=np.float64)
        angle, _ = self._progress(np.atleast_1d(tt))
        out = np.mod(self.initial_heading_deg + angle, 360.0)
        return np.asarray(out.reshape(tt.shape), dtype=np.float64)

    def rot_deg_s(self, t: ArrayLike) -> FloatArray:
        """Rate of turn (positive to starboard), deg/s, at times t (s)."""
        tt = np.asarray(t, dtype=np.float64)
        _, rate = self._progress(np.atleast_1d(tt))
        return np.asarray(rate.reshape(tt.shape), dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------------


def rotation_matrix(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> FloatArray:
    """Body-to-NED rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (z-y-x Euler angles).

    Parameters
    ----------
    roll_rad, pitch_rad, yaw_rad : array_like
        Euler angles, broadcast together to shape ``s``.

    Returns
    -------
    ndarray, shape s + (3, 3)
        ``R[..., i, j]``; a body vector ``r`` is ``R @ r`` in NED (Fossen 2021, eq. 2.18).
    """
    ph, th, ps = np.broadcast_arrays(
        np.asarray(roll_rad, dtype=np.float64),
        np.asarray(pitch_rad, dtype=np.float64),
        np.asarray(yaw_rad, dtype=np.float64),
    )
    cf, sf, ct, st, cp, sp = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
    r = np.empty((*ph.shape, 3, 3))
    r[..., 0, 0] = cp * ct
    r[..., 0, 1] = -sp * cf + cp * st * sf
    r[..., 0, 2] = sp * sf + cp * cf * st
    r[..., 1, 0] = sp * ct
    r[..., 1, 1] = cp * cf + sf * st * sp
    r[..., 1, 2] = -cp * sf + st * sp * cf
    r[..., 2, 0] = -st
    r[..., 2, 1] = ct * sf
    r[..., 2, 2] = ct * cf
    return r


def body_rates(
    roll_rad: ArrayLike,
    pitch_rad: ArrayLike,
    roll_rate: ArrayLike,
    pitch_rate: ArrayLike,
    yaw_rate: ArrayLike,
) -> FloatArray:
    """Body angular rates (p, q, r) from z-y-x Euler angles and their rates.

    Returns
    -------
    ndarray, shape s + (3,)
        ``omega = T^-1 [roll', pitch', yaw']`` (Fossen 2021, eq. 2.41), in the rates' unit.
    """
    ph, th, dph, dth, dps = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (roll_rad, pitch_rad, roll_rate, pitch_rate,
                                                    yaw_rate))
    )
    out = np.empty((*ph.shape, 3))
    out[..., 0] = dph - dps * np.sin(th)
    out[..., 1] = dth * np.cos(ph) + dps * np.sin(ph) * np.cos(th)
    out[..., 2] = -dth * np.sin(ph) + dps * np.cos(ph) * np.cos(th)
    return out


@dataclass(frozen=True, eq=False)
class SensorMotion:
    """What a sensor at a lever arm experiences (arrays of the motion's time shape).

    Attributes
    ----------
    t_s : ndarray
    north_m, east_m : ndarray
        Position of the point over ground, relative to the start of the reference point's track.
    heave_m : ndarray
        Vertical displacement of the point from its mean position, positive down.
    vn_m_s, ve_m_s, vd_m_s : ndarray
        Velocity of the point over ground, NED.
    """

    t_s: FloatArray
    north_m: FloatArray
    east_m: FloatArray
    heave_m: FloatArray
    vn_m_s: FloatArray
    ve_m_s: FloatArray
    vd_m_s: FloatArray


def sensor_motion(
    lever_arm: ArrayLike,
    *,
    heave_m: ArrayLike,
    roll_deg: ArrayLike,
    pitch_deg: ArrayLike,
    heading_deg: ArrayLike,
    roll_rate_deg_s: ArrayLike = 0.0,
    pitch_rate_deg_s: ArrayLike = 0.0,
    rot_deg_s: ArrayLike = 0.0,
    v_ref_ned_m_s: ArrayLike = (0.0, 0.0, 0.0),
    p_ref_ne_m: ArrayLike = (0.0, 0.0),
    t_s: ArrayLike | None = None,
) -> SensorMotion:
    """Rigid-body kinematics of a point at ``lever_arm`` (body frame, m).

    Parameters
    ----------
    lever_arm : array_like, shape (3,)
        Sensor position relative to the reference point, body frame (x fwd, y stbd, z down).
    heave_m, roll_deg, pitch_deg, heading_deg : array_like
        Reference-point heave (down) and z-y-x Euler angles; broadcast to a common shape s.
    roll_rate_deg_s, pitch_rate_deg_s, rot_deg_s : array_like
        Euler angle rates (rot = heading rate).
    v_ref_ned_m_s : array_like, shape s + (3,) or (3,)
        Velocity of the reference point over ground (north, east, down; down = heave rate).
    p_ref_ne_m : array_like, shape s + (2,) or (2,)
        Horizontal position of the reference point.
    t_s : array_like, optional
        Times to carry along.

    Returns
    -------
    SensorMotion
        ``heave = heave_ref + (R r)_z - r_z``, position ``p_ref + (R r)_{N,E}``, velocity
        ``v_ref + R (omega x r)`` with ``omega`` the body rates of :func:`body_rates`.

    Examples
    --------
    A roll rate of 0.1 rad/s moves an antenna 12 m above the reference point at 1.2 m/s to
    starboard (east when heading north):

    >>> m = sensor_motion([0, 0, -12], heave_m=0, roll_deg=0, pitch_deg=0, heading_deg=0,
    ...                   roll_rate_deg_s=math.degrees(0.1))
    >>> round(float(m.ve_m_s), 6)
    1.2
    """
    r = np.asarray(lever_arm, dtype=np.float64)
    if r.shape != (3,):
        raise ValueError("lever_arm must have 3 components (x fwd, y stbd, z down)")
    hv, ph, th, ps, dph, dth, dps = np.broadcast_arrays(
        *(
            np.asarray(v, dtype=np.float64)
            for v in (heave_m, roll_deg, pitch_deg, heading_deg, roll_rate_deg_s,
                      pitch_rate_deg_s, rot_deg_s)
        )
    )
    shape = hv.shape
    rad = np.radians
    rmat = rotation_matrix(rad(ph), rad(th), rad(ps))
    rr = rmat @ r  # R r, shape s + (3,)
    omega = body_rates(rad(ph), rad(th), rad(dph), rad(dth), rad(dps))
    v_rot = np.einsum("...ij,...j->...i", rmat, np.cross(omega, r))
    v_ref = np.broadcast_to(np.asarray(v_ref_ned_m_s, dtype=np.float64), (*shape, 3))
    p_ref = np.broadcast_to(np.asarray(p_ref_ne_m, dtype=np.float64), (*shape, 2))
    v = v_ref + v_rot
    t = np.broadcast_to(np.asarray(0.0 if t_s is None else t_s, dtype=np.float64), shape)
    return SensorMotion(
        t_s=np.array(t),
        north_m=p_ref[..., 0] + rr[..., 0],
        east_m=p_ref[..., 1] + rr[..., 1],
        heave_m=hv + rr[..., 2] - r[2],
        vn_m_s=v[..., 0],
        ve_m_s=v[..., 1],
        vd_m_s=v[..., 2],
    )


# ---------------------------------------------------------------------------------------------
# Vessel
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class VesselMotion:
    """The simulated state of the reference point, one entry per requested time.

    Attributes
    ----------
    t_s : ndarray
    heading_deg, rot_deg_s : ndarray
        Heading [0, 360) and rate of turn (the schedule's; no wave-induced yaw).
    speed_m_s : ndarray
        Speed through the water.
    north_m, east_m : ndarray
        Track over ground (start at ``Vessel.start_*``), without the wave-induced oscillation.
    vn_m_s, ve_m_s, vd_m_s : ndarray
        Velocity over ground of the reference point, NED: speed through the water along the
        heading + current + wave-induced surge and sway; vd = heave rate.
    surge_m_s, sway_m_s : ndarray
        Wave-induced velocity, body axes.
    heave_m, roll_deg, pitch_deg : ndarray
        First-order motions at the reference point (heave down, roll stbd down, pitch bow up).
    heave_rate_m_s, roll_rate_deg_s, pitch_rate_deg_s : ndarray
        Their time derivatives.
    elevation_m : ndarray
        Incident wave elevation (up) at the reference point's mean position: the input the RAOs
        refer to.
    """

    t_s: FloatArray
    heading_deg: FloatArray
    rot_deg_s: FloatArray
    speed_m_s: FloatArray
    north_m: FloatArray
    east_m: FloatArray
    vn_m_s: FloatArray
    ve_m_s: FloatArray
    vd_m_s: FloatArray
    surge_m_s: FloatArray
    sway_m_s: FloatArray
    heave_m: FloatArray
    roll_deg: FloatArray
    pitch_deg: FloatArray
    heave_rate_m_s: FloatArray
    roll_rate_deg_s: FloatArray
    pitch_rate_deg_s: FloatArray
    elevation_m: FloatArray

    def sensor_motion(self, lever_arm: ArrayLike) -> SensorMotion:
        """Motion of a sensor at ``lever_arm`` (body frame, m): see :func:`sensor_motion`."""
        return sensor_motion(
            lever_arm,
            heave_m=self.heave_m,
            roll_deg=self.roll_deg,
            pitch_deg=self.pitch_deg,
            heading_deg=self.heading_deg,
            roll_rate_deg_s=self.roll_rate_deg_s,
            pitch_rate_deg_s=self.pitch_rate_deg_s,
            rot_deg_s=self.rot_deg_s,
            v_ref_ned_m_s=np.stack([self.vn_m_s, self.ve_m_s, self.vd_m_s], axis=-1),
            p_ref_ne_m=np.stack([self.north_m, self.east_m], axis=-1),
            t_s=self.t_s,
        )


@dataclass(frozen=True, eq=False)
class Vessel:
    """A vessel: RAOs, heading schedule, speed through the water, current.

    Parameters
    ----------
    rao : RaoTable
        Heave, roll and pitch transfer functions at the reference point.
    heading : HeadingSchedule or float
        The heading schedule, or one constant heading (deg).
    speed_m_s : float or sequence of (time_s, speed_m_s)
        Speed through the water: constant, or knots interpolated linearly (held before the first
        and after the last knot).
    current_speed_m_s, current_dir_to_deg : float
        Current over ground and the direction it sets towards (clockwise from north).
    start_north_m, start_east_m : float
        Position of the reference point at t = 0.
    horizontal_lag_s : float
        Time constant tau of the first-order lag applied to the wave particle velocity for the
        wave-induced surge and sway (module docstring); 0 makes the hull follow the particle
        velocity exactly.
    """

    rao: RaoTable
    heading: HeadingSchedule | float = 0.0
    speed_m_s: float | Sequence[tuple[float, float]] = 0.0
    current_speed_m_s: float = 0.0
    current_dir_to_deg: float = 0.0
    start_north_m: float = 0.0
    start_east_m: float = 0.0
    horizontal_lag_s: float = 1.0
    _schedule: HeadingSchedule = field(init=False, repr=False)
    _speed_knots: tuple[FloatArray, FloatArray] = field(init=False, repr=False)
    _track: tuple[FloatArray, FloatArray, FloatArray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sched = (
            self.heading
            if isinstance(self.heading, HeadingSchedule)
            else HeadingSchedule.constant(float(self.heading))
        )
        object.__setattr__(self, "_schedule", sched)
        if isinstance(self.speed_m_s, int | float):
            knots = (np.array([0.0]), np.array([float(self.speed_m_s)]))
        else:
            arr = np.asarray(self.speed_m_s, dtype=np.float64).reshape(-1, 2)
            if arr.shape[0] == 0 or np.any(np.diff(arr[:, 0]) < 0):
                msg = "speed knots need at least one (time, speed), times not decreasing"
                raise ValueError(msg)
            knots = (arr[:, 0].copy(), arr[:, 1].copy())
        if not np.all(np.isfinite(knots[1])):
            raise ValueError("speeds must be finite")
        object.__setattr__(self, "_speed_knots", knots)
        if self.horizontal_lag_s < 0:
            raise ValueError("horizontal_lag_s must be >= 0")
        # Integrate the water-relative track once over the span where heading or speed change;
        # outside it the ship runs straight at constant speed and the track is extrapolated.
        t0 = min(0.0, sched.span_s[0], float(knots[0][0]))
        t1 = max(0.0, sched.span_s[1], float(knots[0][-1]))
        n = max(2, math.ceil((t1 - t0) / _TRACK_DT) + 1)
        tg = np.linspace(t0, t1 if t1 > t0 else t0 + _TRACK_DT, n)
        vn, ve = self._water_velocity(tg)
        dt = np.diff(tg)
        xn = np.concatenate([[0.0], np.cumsum(0.5 * (vn[1:] + vn[:-1]) * dt)])
        ye = np.concatenate([[0.0], np.cumsum(0.5 * (ve[1:] + ve[:-1]) * dt)])
        xn -= np.interp(0.0, tg, xn)
        ye -= np.interp(0.0, tg, ye)
        object.__setattr__(self, "_track", (tg, xn, ye))

    # -- track ----------------------------------------------------------------------------------

    @property
    def schedule(self) -> HeadingSchedule:
        return self._schedule

    def heading_deg(self, t: ArrayLike) -> FloatArray:
        return self._schedule.heading_deg(t)

    def rot_deg_s(self, t: ArrayLike) -> FloatArray:
        return self._schedule.rot_deg_s(t)

    def speed(self, t: ArrayLike) -> FloatArray:
        """Speed through the water at t, m/s."""
        tk, uk = self._speed_knots
        return np.asarray(np.interp(np.asarray(t, dtype=np.float64), tk, uk), dtype=np.float64)

    def _water_velocity(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        h = np.radians(self._schedule.heading_deg(t))
        u = self.speed(t)
        return u * np.cos(h), u * np.sin(h)

    @property
    def current_ne_m_s(self) -> tuple[float, float]:
        c = math.radians(self.current_dir_to_deg)
        return (self.current_speed_m_s * math.cos(c), self.current_speed_m_s * math.sin(c))

    def position_water(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Reference-point position relative to the water (the sea's frame), north and east, m."""
        tt = np.asarray(t, dtype=np.float64)
        tg, xg, yg = self._track
        vn0, ve0 = self._water_velocity(tg[:1])
        vn1, ve1 = self._water_velocity(tg[-1:])
        xn = np.interp(tt, tg, xg)
        ye = np.interp(tt, tg, yg)
        before, after = tt < tg[0], tt > tg[-1]
        xn = np.where(before, xg[0] + vn0[0] * (tt - tg[0]), xn)
        ye = np.where(before, yg[0] + ve0[0] * (tt - tg[0]), ye)
        xn = np.where(after, xg[-1] + vn1[0] * (tt - tg[-1]), xn)
        ye = np.where(after, yg[-1] + ve1[0] * (tt - tg[-1]), ye)
        return (
            np.asarray(xn + self.start_north_m, dtype=np.float64),
            np.asarray(ye + self.start_east_m, dtype=np.float64),
        )

    def position(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Reference-point track over ground (water track + current drift), north and east, m."""
        tt = np.asarray(t, dtype=np.float64)
        xn, ye = self.position_water(tt)
        cn, ce = self.current_ne_m_s
        return xn + cn * tt, ye + ce * tt

    def encounter_frequency(self, sea: Sea, t: ArrayLike) -> FloatArray:
        """Encounter frequency of every component, shape t.shape + (n_components,), rad/s.

        ``w_e = w - k . V_water = w - k U cos(beta)`` (Fossen 2021, ch. 10); negative in a
        following sea when the ship outruns the wave (its phase then runs backwards), triple-valued
        as a function of w_e there.
        """
        tt = np.asarray(t, dtype=np.float64)
        vn, ve = self._water_velocity(np.atleast_1d(tt).ravel())
        c = sea.components
        we = c.omega_rad_s - np.outer(vn, c.k_north) - np.outer(ve, c.k_east)
        return np.asarray(we.reshape((*tt.shape, len(c))), dtype=np.float64)

    # -- motions --------------------------------------------------------------------------------

    def _steady_gaps(self, t: FloatArray) -> NDArray[np.intp]:
        """For each time, the index of the interval of constant heading and speed it lies in, or
        -1 inside a turn or a speed change (boundaries count as steady)."""
        spans = [(tr.start, tr.end) for tr in self._schedule._turns]
        tk, uk = self._speed_knots
        spans += [
            (float(tk[i]), float(tk[i + 1])) for i in range(tk.size - 1) if uk[i] != uk[i + 1]
        ]
        spans.sort()
        merged: list[list[float]] = []
        for a, b in spans:
            if merged and a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        if not merged:
            return np.zeros(t.shape, dtype=np.intp)
        starts = np.array([m[0] for m in merged])
        ends = np.array([m[1] for m in merged])
        k = np.searchsorted(starts, t, side="left")
        inside = (k > 0) & (t < ends[np.maximum(k - 1, 0)])
        return np.where(inside, -1, k).astype(np.intp)

    def motion(self, sea: Sea, t: ArrayLike) -> VesselMotion:
        """Simulate the vessel in ``sea`` at times ``t``.

        Parameters
        ----------
        sea : Sea
        t : array_like, 1-D
            Times, s (any order, any spacing; uniform sampling is fastest).

        Returns
        -------
        VesselMotion

        Notes
        -----
        The sums over components are evaluated three ways, all exact to rounding:

        * steady running (constant heading and speed) on a uniform time grid: every phase is
          linear in time, so ``exp(i psi(t_b + tau)) = exp(i psi(t_b)) exp(i w_e tau)`` and a run
          is one complex matrix product of an (n_tau x n_comp) table with per-block weights;
        * constant heading otherwise (speed changes, irregular times): the RAOs are fixed and
          each output is a matrix-vector product of cos/sin of the phases;
        * turns: in short blocks (<= 0.5 deg of heading change) the RAO of a component that stays
          between two beta nodes is linear in the heading change, ``H = P - s dh(t)``, which is
          again a matrix product; the few components crossing a node are interpolated per sample.

        One hour at 50 Hz with 600 components takes about a second of straight running and a
        few seconds with turns, in blocks of about 1e6 (time x component) elements.
        """
        tt = np.asarray(t, dtype=np.float64)
        if tt.ndim != 1:
            raise ValueError("t must be 1-D")
        n = tt.size
        heading = self.heading_deg(tt)
        rot = self.rot_deg_s(tt)
        speed = self.speed(tt)
        xw, yw = self.position_water(tt)
        hr = np.radians(heading)
        vwn, vwe = speed * np.cos(hr), speed * np.sin(hr)
        k = _Kin(tt, heading, rot, xw, yw, vwn, vwe)
        ctx = _Components.build(self, sea)
        res = np.empty((n, _NOUT))

        gap = self._steady_gaps(tt)
        bounds = np.concatenate([[0], np.flatnonzero(np.diff(gap)) + 1, [n]]) if n else [0]
        for a, b in itertools.pairwise(bounds):
            a, b = int(a), int(b)
            if gap[a] >= 0 and b - a >= _MIN_STEADY and _uniform(tt[a:b]):
                _steady_run(ctx, k, a, b, res, self)
            else:
                _unsteady_run(ctx, k, a, b, res)

        cn, ce = self.current_ne_m_s
        wn, we_ = res[:, _WN], res[:, _WE]
        surge = wn * np.cos(hr) + we_ * np.sin(hr)
        sway = -wn * np.sin(hr) + we_ * np.cos(hr)
        north, east = self.position(tt)
        return VesselMotion(
            t_s=tt.copy(),
            heading_deg=heading,
            rot_deg_s=rot,
            speed_m_s=speed,
            north_m=north,
            east_m=east,
            vn_m_s=vwn + cn + wn,
            ve_m_s=vwe + ce + we_,
            vd_m_s=res[:, _RATE].copy(),
            surge_m_s=surge,
            sway_m_s=sway,
            heave_m=res[:, _RESP].copy(),
            roll_deg=res[:, _RESP + 1].copy(),
            pitch_deg=res[:, _RESP + 2].copy(),
            heave_rate_m_s=res[:, _RATE].copy(),
            roll_rate_deg_s=res[:, _RATE + 1].copy(),
            pitch_rate_deg_s=res[:, _RATE + 2].copy(),
            elevation_m=res[:, _ELEV].copy(),
        )


# ---------------------------------------------------------------------------------------------
# The sums over components (see Vessel.motion)
# ---------------------------------------------------------------------------------------------

# Output columns: elevation, heave/roll/pitch, their rates, wave-induced velocity north/east.
_ELEV, _RESP, _RATE, _WN, _WE = 0, 1, 4, 7, 8
_NOUT = 9
# Shortest steady run worth the two-level evaluation, samples.
_MIN_STEADY = 64
# Heading change allowed within one turning block, deg (few components cross a 10 deg node).
_TURN_BLOCK_DEG = 0.5


@dataclass(frozen=True)
class _Kin:
    """Per-sample kinematics of the reference point."""

    t: FloatArray
    heading: FloatArray
    rot: FloatArray
    xw: FloatArray
    yw: FloatArray
    vwn: FloatArray
    vwe: FloatArray


@dataclass(frozen=True)
class _Components:
    """Per-component constants of one (vessel, sea) simulation."""

    omega: FloatArray
    kn: FloatArray
    ke: FloatArray
    amp: FloatArray
    phase0: FloatArray
    theta: FloatArray
    rao: RaoTable
    bext: FloatArray
    gtab: ComplexArray  # (nc, nb_ext, 3): a_i H_d(w_i, beta_j)
    vel: ComplexArray  # (nc, 2): lagged particle-velocity amplitude, north and east

    @classmethod
    def build(cls, vessel: Vessel, sea: Sea) -> _Components:
        c = sea.components
        omega, amp = c.omega_rad_s, c.amplitude_m
        bext = vessel.rao.beta_closed_deg
        # a_i H_d(w_i, beta) at the closed beta nodes: linear interpolation between these is
        # exactly RaoTable.interp (bilinear at fixed w_i is linear in beta between nodes).
        gtab = np.stack([amp[:, None] * vessel.rao.at_omega(d, omega) for d in DOFS], axis=-1)
        lag = 1.0 / (1.0 + 1j * omega * vessel.horizontal_lag_s)
        th = np.radians(c.dir_to_deg)
        vel = np.stack([lag * omega * amp * np.cos(th), lag * omega * amp * np.sin(th)], axis=-1,
                       dtype=np.complex128)
        return cls(omega, c.k_north, c.k_east, amp, c.phase_rad, c.dir_to_deg, vessel.rao, bext,
                   gtab, vel)

    def raos_at(self, heading_deg: float) -> ComplexArray:
        """a_i H_d(w_i, Theta_i - heading), shape (nc, 3)."""
        beta = _wrap180(self.theta - heading_deg)
        h = np.stack([self.rao.interp(d, self.omega, beta) for d in DOFS], axis=-1)
        return np.asarray(h * self.amp[:, None], dtype=np.complex128)

    def phase(self, k: _Kin, sl: slice) -> FloatArray:
        return np.asarray(
            np.outer(k.t[sl], self.omega)
            - np.outer(k.xw[sl], self.kn)
            - np.outer(k.yw[sl], self.ke)
            + self.phase0,
            dtype=np.float64,
        )


def _uniform(t: FloatArray) -> bool:
    """Increasing and evenly spaced to 1 microsecond (phase error < 1e-5 rad)."""
    dt = (t[-1] - t[0]) / (t.size - 1)
    return bool(dt > 0 and np.max(np.abs(t - (t[0] + dt * np.arange(t.size)))) <= 1e-6)


def _steady_run(ctx: _Components, k: _Kin, a: int, b: int, res: FloatArray, v: Vessel) -> None:
    """Constant heading and speed, uniform times: exp(i psi(t_b + tau)) = E(t_b) exp(i w_e tau)."""
    n = b - a
    dt = (k.t[b - 1] - k.t[a]) / (n - 1)
    we = ctx.omega - ctx.kn * k.vwn[a] - ctx.ke * k.vwe[a]
    h = ctx.raos_at(float(k.heading[a]))
    cols = np.concatenate(
        [ctx.amp[:, None].astype(np.complex128), h, 1j * we[:, None] * h, ctx.vel], axis=1
    )  # (nc, 9) in the order of the output columns
    ntau = int(np.clip(round(math.sqrt(n)), 64, 2048))
    nblk = -(-n // ntau)
    tb = k.t[a] + dt * ntau * np.arange(nblk)
    xb, yb = v.position_water(tb)
    psi_b = np.outer(tb, ctx.omega) - np.outer(xb, ctx.kn) - np.outer(yb, ctx.ke) + ctx.phase0
    e_b = np.exp(1j * psi_b)  # (nblk, nc)
    e_tau = np.exp(1j * np.outer(dt * np.arange(ntau), we))  # (ntau, nc)
    nc, m = cols.shape
    group = max(1, _BLOCK_ELEMENTS // (ntau * m * 4))
    for g0 in range(0, nblk, group):
        g1 = min(nblk, g0 + group)
        w = (e_b[g0:g1].T[:, :, None] * cols[:, None, :]).reshape(nc, (g1 - g0) * m)
        r = (e_tau @ w).real.reshape(ntau, g1 - g0, m).transpose(1, 0, 2).reshape(-1, m)
        lo = a + g0 * ntau
        hi = min(b, a + g1 * ntau)
        res[lo:hi] = r[: hi - lo]


def _unsteady_run(ctx: _Components, k: _Kin, a: int, b: int, res: FloatArray) -> None:
    """Blocks of direct evaluation: fixed-heading matrix-vector products, or turning blocks."""
    nc = ctx.omega.size
    rows = max(1, _BLOCK_ELEMENTS // max(nc, 1))
    hu = np.degrees(np.unwrap(np.radians(k.heading[a:b])))
    travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(hu)))])
    s = 0
    while s < b - a:
        e = min(b - a, s + rows)
        # A turning block if the heading moves or turns at all (a single sample in a turn has
        # no travel but its rates need the dH/dt term of the turning path).
        if travel[e - 1] > travel[s] or np.any(k.rot[a + s : a + e] != 0.0):
            e = min(e, int(np.searchsorted(travel, travel[s] + _TURN_BLOCK_DEG, "right")))
            e = max(e, s + 1)
            _turning_block(ctx, k, slice(a + s, a + e), hu[s:e], res)
        else:
            _fixed_heading_block(ctx, k, slice(a + s, a + e), res)
        s = e


def _fixed_heading_block(ctx: _Components, k: _Kin, sl: slice, res: FloatArray) -> None:
    psi = ctx.phase(k, sl)
    cos, sin = np.cos(psi), np.sin(psi)
    h = ctx.raos_at(float(k.heading[sl.start]))
    cols = np.concatenate(
        [
            ctx.amp[:, None].astype(np.complex128),
            h,
            1j * ctx.omega[:, None] * h,
            1j * ctx.kn[:, None] * h,
            1j * ctx.ke[:, None] * h,
            ctx.vel,
        ],
        axis=1,
    )  # (nc, 15)
    re = cos @ cols.real - sin @ cols.imag
    res[sl, _ELEV] = re[:, 0]
    res[sl, _RESP : _RESP + 3] = re[:, 1:4]
    res[sl, _RATE : _RATE + 3] = (
        re[:, 4:7] - k.vwn[sl, None] * re[:, 7:10] - k.vwe[sl, None] * re[:, 10:13]
    )
    res[sl, _WN] = re[:, 13]
    res[sl, _WE] = re[:, 14]


def _turning_block(
    ctx: _Components, k: _Kin, sl: slice, hu: FloatArray, res: FloatArray
) -> None:
    """A short block of a turn; ``hu`` is the block's unwrapped heading, deg."""
    psi = ctx.phase(k, sl)
    cos, sin = np.cos(psi), np.sin(psi)
    bext, gtab = ctx.bext, ctx.gtab
    dh = hu - hu[0]  # heading change since the block's start, deg
    beta0 = wrap_beta(ctx.theta - hu[0], float(bext[0]))
    j = np.clip(np.searchsorted(bext, beta0, side="right") - 1, 0, bext.size - 2)
    lo, hi = bext[j], bext[j + 1]
    # beta_i(t) = beta0_i - dh(t): a component stays in its interval unless it crosses a node
    stays = (beta0 - dh.max() >= lo) & (beta0 - dh.min() <= hi)
    idx = np.arange(ctx.omega.size)
    g0, g1 = gtab[idx, j], gtab[idx, j + 1]
    slope = (g1 - g0) / (hi - lo)[:, None]  # per deg of beta
    p = g0 + slope * (beta0 - lo)[:, None]
    keep = stays[:, None]
    p, slope = np.where(keep, p, 0.0), np.where(keep, slope, 0.0)
    om, kn, ke = ctx.omega[:, None], ctx.kn[:, None], ctx.ke[:, None]
    cols = np.concatenate(
        [
            ctx.amp[:, None].astype(np.complex128),
            p, slope,
            1j * om * p, 1j * om * slope,
            1j * kn * p, 1j * kn * slope,
            1j * ke * p, 1j * ke * slope,
            ctx.vel,
        ],
        axis=1,
    )  # (nc, 27)
    re = cos @ cols.real - sin @ cols.imag
    d = dh[:, None]
    vn, ve, rot = k.vwn[sl, None], k.vwe[sl, None], k.rot[sl, None]

    def pair(c0: int) -> FloatArray:  # Re{E @ (X - dh Y)} for the column pair starting at c0
        return np.asarray(re[:, c0 : c0 + 3] - d * re[:, c0 + 3 : c0 + 6], dtype=np.float64)

    res[sl, _ELEV] = re[:, 0]
    res[sl, _RESP : _RESP + 3] = pair(1)
    # d/dt Re{H a E}: i w_e H with w_e = w - kn vn - ke ve, plus dH/dt = -slope * rot
    res[sl, _RATE : _RATE + 3] = pair(7) - vn * pair(13) - ve * pair(19) - rot * re[:, 4:7]
    res[sl, _WN] = re[:, 25]
    res[sl, _WE] = re[:, 26]

    cross = np.flatnonzero(~stays)
    if cross.size:
        # Components crossing a beta node in this block: interpolate per sample.
        e = cos[:, cross] + 1j * sin[:, cross]
        beta = wrap_beta(ctx.theta[cross][None, :] - hu[:, None], float(bext[0]))
        jj = np.clip(np.searchsorted(bext, beta, side="right") - 1, 0, bext.size - 2)
        width = bext[jj + 1] - bext[jj]
        f = (beta - bext[jj]) / width
        c0, c1 = gtab[cross[None, :], jj], gtab[cross[None, :], jj + 1]
        hh = c0 + f[..., None] * (c1 - c0)
        dhdb = (c1 - c0) / width[..., None]
        we = ctx.omega[cross][None, :] - vn * ctx.kn[cross][None, :] - ve * ctx.ke[cross][None, :]
        ee = e[..., None]
        res[sl, _RESP : _RESP + 3] += (hh * ee).real.sum(axis=1)
        res[sl, _RATE : _RATE + 3] += (
            ((1j * we[..., None]) * hh - dhdb * rot[..., None]) * ee
        ).real.sum(axis=1)
