"""The parsed config: frozen dataclasses, one per TOML table.

A field's default is the key's default: :mod:`gateway.config.keys` reads it from here (for the
estimators' tables, from their ``Params`` classes), so that it is written once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.estimators.motion_rao.params import MotionRaoParams
from gateway.estimators.sea_state.params import SeaStateParams

if TYPE_CHECKING:
    from gateway.rao import RaoSpeeds, RaoTable

__all__ = ["GatewayConfig", "GpsVelocityParams", "MotionRaoParams", "OutputConfig", "RecordConfig",
           "SeaStateParams", "SensorConfig", "StatusConfig", "SyncConfig", "VesselConfig"]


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
    (and checked) while parsing, so that the estimator does not read the file a second time;
    ``rao_speeds`` every speed of a file that holds more than one (ShipX ``.re1``), else None.

    ``t_lon_s``, ``t_lat_s`` are the hull's surge and sway lags, Arai et al. 2011's T_lon, T_lat
    of eq. 7 (``vessel.t_lon``, ``vessel.t_lat``), as the GPS-velocity estimator starts with them:
    the parser puts the same values into ``GatewayConfig.gps_velocity``, which is what the
    estimator is built from. ``t_lon_auto``, ``t_lat_auto``: the config said ``"auto"``
    (calibrated online against the motion-RAO estimator; until then the value here, the
    default)."""

    name: str = "vessel"
    rao: Path | None = None
    rao_ulen_m: float = 1.0
    rao_speed_index: int = 0
    # the estimator's defaults: one number, written in GpsVelocityParams
    t_lon_s: float = GpsVelocityParams.t_lon_s
    t_lat_s: float = GpsVelocityParams.t_lat_s
    t_lon_auto: bool = False
    t_lat_auto: bool = False
    rao_table: RaoTable | None = field(default=None, compare=False, repr=False)
    rao_speeds: RaoSpeeds | None = field(default=None, compare=False, repr=False)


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
    motion_rao: MotionRaoParams = field(default_factory=MotionRaoParams)
    gps_velocity: GpsVelocityParams = field(default_factory=GpsVelocityParams)
    # ``[sea_state]``; None: ``enabled = false`` (no /waves/sea_state). Its ``motion_overlap`` is
    # the field's default here: the processing sets it from ``motion_rao.overlap``
    sea_state: SeaStateParams | None = field(default_factory=SeaStateParams)

    def sensor(self, name: str) -> SensorConfig:
        for s in self.sensors:
            if s.name == name:
                return s
        raise KeyError(name)
