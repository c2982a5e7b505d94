"""What ``gateway check-config`` prints of a config it accepts: the vessel, each sensor with its
topics, the synchronisation, the recorder, and the estimators' and the sea-state fusion's
parameters a config sets."""

from __future__ import annotations

from gateway.config.keys import GPS_VELOCITY, MOTION_RAO, SEA_STATE, Key
from gateway.config.model import GatewayConfig, VesselConfig
from gateway.tomlcheck import number


def _rao_source(v: VesselConfig) -> str:
    """What the reader took from the RAO file (speed, ULEN, mirroring), as it says it, and how
    many speeds the file holds when more than one."""
    src = v.rao_table.source if v.rao_table is not None else ""
    src = src.removeprefix(str(v.rao)).strip()  # the path is printed already
    if v.rao_speeds is not None:
        lo, hi = (number(float(u)) for u in v.rao_speeds.speeds_m_s[[0, -1]])
        src += f"; the file has {len(v.rao_speeds)} speeds, {lo}..{hi} m/s"
    return f" {src}" if src else ""


def _lags(cfg: GatewayConfig) -> str:
    """The hull's lags T_lon, T_lat (eq. 7) the GPS-velocity estimator uses, and where."""
    v, gp = cfg.vessel, cfg.gps_velocity

    def one(name: str, t_s: float, auto: bool) -> str:
        # six digits: 2 pi, the default, reads 6.28319 rather than its 16-digit repr
        return f"{name}=auto (from {t_s:.6g} s until calibrated)" if auto \
            else f"{name}={t_s:.6g} s"
    return (f"  hull lags (eq. 7): {one('t_lon', gp.t_lon_s, v.t_lon_auto)}, "
            f"{one('t_lat', gp.t_lat_s, v.t_lat_auto)}, at the {gp.lag_frequency} frequency")


def _set_keys(params: object, keys: tuple[Key, ...],
              elsewhere: frozenset[str] = frozenset()) -> str:
    """``key=value unit`` of each parameter that differs from its default, or ""; not the
    fields in ``elsewhere`` (printed on another line)."""
    out = []
    for k in keys:
        assert k.field is not None
        if k.field in elsewhere:
            continue
        v = getattr(params, k.field)
        if v != k.default:
            # bool before number: True is an int, and "underway=1" is not what the user wrote
            shown = ("false" if v is None or v is False else "true" if v is True
                     else number(v) if isinstance(v, int | float) else v)
            out.append(f"{k.name}={shown}" + (f" {k.unit}" if k.unit and v is not None else ""))
    return ", ".join(out)


def describe(cfg: GatewayConfig) -> str:
    """What ``gateway check-config`` prints: the sensors, their topics and the recorder.

    Parameters
    ----------
    cfg : GatewayConfig
        A parsed config.

    Returns
    -------
    str
        Some lines, without a final newline; the hull's lags under the vessel (always: the
        GPS-velocity estimator's amplitudes scale with them), ``[motion_rao]``,
        ``[gps_velocity]`` and ``[sea_state]`` only when the config sets another parameter of
        theirs (``sea_state: off`` for ``enabled = false``).
    """
    lines = [f"config {cfg.path}: OK", f"vessel: {cfg.vessel.name}"
             + (f" (RAO {cfg.vessel.rao}{_rao_source(cfg.vessel)})" if cfg.vessel.rao
                else " (no RAO file)"), _lags(cfg)]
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
    on_vessel_line = frozenset({"t_lon_s", "t_lat_s", "lag_frequency"})
    for name, params, keys, elsewhere in (
            ("motion_rao", cfg.motion_rao, MOTION_RAO, frozenset[str]()),
            ("gps_velocity", cfg.gps_velocity, GPS_VELOCITY, on_vessel_line)):
        changed = _set_keys(params, keys, elsewhere)
        if changed:
            lines.append(f"{name}: {changed}")
    if cfg.sea_state is None:
        lines.append("sea_state: off (no /waves/sea_state)")
    else:
        changed = _set_keys(cfg.sea_state, tuple(k for k in SEA_STATE if k.field is not None))
        if changed:
            lines.append(f"sea_state: {changed}")
    return "\n".join(lines)
