"""The gateway config that reads a scenario's devices where the simulator sends them.

:func:`gateway_config_text` is what ``gateway simulate`` prints and writes beside its links, what
the offline writer records, and what the demo and the tests run the gateway with.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from gateway.sim.scenario import DEFAULT_RAO, Scenario

__all__ = ["gateway_config_text"]


def _toml_str(s: str) -> str:
    return json.dumps(s)  # a TOML basic string is a JSON string for these characters


def gateway_config_text(scenario: Scenario, run_dir: str | Path,
                        record_dir: str = "recordings") -> str:
    """A gateway config (TOML) reading every device of ``scenario`` where it sends.

    One sensor per device, named like it: a serial device with the driver of its formats
    (``nmea0183``, ``ubx``, ``tss1``, ``em3000``) on its link in ``run_dir`` with its baud rate;
    a CAN device as an ``nmea2000`` sensor on its interface and channel, filtered to its source
    address; a UDP device as a ``mavlink`` sensor on ``udpin:HOST:PORT`` for its system id. Lever
    arm and latency as the device's; ``[sync]`` names the compass, the GPS and the first motion
    device (and the speed log, ``water_speed``, when one sends VHW or PGN 130578); the vessel's RAO
    file when there is one. Paths are absolute, so the text parses from
    anywhere.

    The hull's lags are the simulated hull's, as a user who knows the hull would write them:
    ``vessel.t_lon = 2 pi tau_x``, ``vessel.t_lat = 2 pi tau_y`` (Arai et al. 2011 eq. 7's T; tau
    the scenario's ``surge_time_const_s``, ``sway_time_const_s``, else its ``horizontal_lag_s``).
    A scenario vessel without its own time constants lags at the wave frequency
    (:class:`gateway.sim.vessel.Vessel`), so its config says ``lag_frequency = "wave"`` too; with
    them the hull lags at the encounter frequency, the estimator's default.
    """
    sc = scenario
    rao = sc.vessel.rao or (DEFAULT_RAO if DEFAULT_RAO.is_file() else None)
    lines = [f"# A gateway config for the devices of scenario {sc.path} ({sc.name}),",
             f"# on their links in {run_dir}. Made by gateway.sim.runner.gateway_config_text.",
             "[vessel]", f"name = {_toml_str(sc.vessel.name)}"]
    if rao is not None:
        lines.append(f"rao = {_toml_str(str(Path(rao).resolve()))}")
    hull = sc.vessel
    tau_x = hull.horizontal_lag_s if hull.surge_time_const_s is None else hull.surge_time_const_s
    tau_y = hull.horizontal_lag_s if hull.sway_time_const_s is None else hull.sway_time_const_s
    lines += [f"t_lon = {2.0 * math.pi * tau_x!r}", f"t_lat = {2.0 * math.pi * tau_y!r}"]
    for d in sc.devices:
        lines += ["", "[[sensors]]", f"name = {_toml_str(d.name)}",
                  f"driver = {_toml_str(d.driver)}"]
        if d.transport == "can":
            lines += [f"interface = {_toml_str(d.interface)}",
                      f"channel = {_toml_str(d.channel)}", f"bitrate = {d.bitrate}",
                      f"source = [{d.source}]"]
        elif d.transport == "udp":
            lines += [f"url = {_toml_str(f'udpin:{d.host}:{d.port}')}",
                      f"system_id = {d.system_id}"]
        else:
            lines += [f"port = {_toml_str(str(Path(d.link_path(run_dir)).absolute()))}",
                      f"baudrate = {d.baudrate}"]
        lines += [f"lever_arm = [{', '.join(repr(float(x)) for x in d.lever_arm)}]",
                  f"latency = {d.latency_s!r}",
                  f"expected_interval = {1.0 / d.rate_hz!r}"]
    sync = [("heading", sc.truth.compass), ("velocity", sc.truth.gps),
            ("motion", sc.motion_device.name if sc.motion_device else None),
            ("water_speed", sc.speed_log.name if sc.speed_log else None)]
    lines += ["", "[sync]"] + [f"{k} = {_toml_str(v)}" for k, v in sync if v]
    lines += ['gps_compass_delay = "auto"', ""]
    if hull.surge_time_const_s is None and hull.sway_time_const_s is None:
        lines += ["[gps_velocity]", 'lag_frequency = "wave"', ""]
    lines += ["[record]", f"dir = {_toml_str(record_dir)}", ""]
    return "\n".join(lines)
