"""A small built-in NMEA talker: a gyrocompass, a GPS and an MRU on virtual serial ports.

This is the embedded default's device side until the full simulator (sea, RAOs, lever arms) drives
the ports: a ship on a slow turn with sinusoidal heave, roll and pitch, written as the sentences
real devices send at their real rates. Its values are analytic functions of time, so a test can
check what the gateway decoded against what was sent.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from gateway.sim.ports import VirtualSerialPort, nmea_sentence

KNOT = 1852.0 / 3600.0


@dataclass(frozen=True, slots=True)
class ShipState:
    heading_deg: float
    rot_deg_s: float
    sog_m_s: float
    cog_deg: float
    heave_m: float  # positive down
    roll_deg: float  # positive starboard down
    pitch_deg: float  # positive bow up
    lat_deg: float
    lon_deg: float


def ship_state(t: float) -> ShipState:
    """The talker's ship at ``t`` seconds after start: a 0.2 deg/s turn, 5 m/s, gentle motions."""
    rot = 0.2
    heading = (30.0 + rot * t) % 360.0
    sog = 5.0 + 0.05 * math.sin(2 * math.pi * t / 8.0)
    return ShipState(
        heading_deg=heading, rot_deg_s=rot, sog_m_s=sog, cog_deg=(heading + 2.0) % 360.0,
        heave_m=0.5 * math.sin(2 * math.pi * t / 7.0),
        roll_deg=4.0 * math.sin(2 * math.pi * t / 9.0 + 0.5),
        pitch_deg=1.5 * math.sin(2 * math.pi * t / 6.5 + 1.0),
        lat_deg=63.44 + 1e-5 * t, lon_deg=10.40 + 1e-5 * t,
    )


def _hhmmss(t_utc: float, decimals: int = 2) -> str:
    tm = time.gmtime(t_utc)
    frac = t_utc - math.floor(t_utc)
    s = f"{tm.tm_hour:02d}{tm.tm_min:02d}{tm.tm_sec:02d}"
    return s + (f"{frac:.{decimals}f}"[1:] if decimals else "")


def _latlon(lat: float, lon: float) -> str:
    la, lo = abs(lat), abs(lon)
    return (f"{int(la):02d}{(la - int(la)) * 60:09.6f},{'N' if lat >= 0 else 'S'},"
            f"{int(lo):03d}{(lo - int(lo)) * 60:09.6f},{'E' if lon >= 0 else 'W'}")


def gyro_sentences(s: ShipState) -> bytes:
    return (nmea_sentence(f"HEHDT,{s.heading_deg:.2f},T")
            + nmea_sentence(f"HEROT,{s.rot_deg_s * 60:.2f},A"))


def gps_sentences(s: ShipState, t_utc: float, with_zda: bool) -> bytes:
    kn = s.sog_m_s / KNOT
    tm = time.gmtime(t_utc)
    date = f"{tm.tm_mday:02d}{tm.tm_mon:02d}{tm.tm_year % 100:02d}"
    out = nmea_sentence(f"GPRMC,{_hhmmss(t_utc)},A,{_latlon(s.lat_deg, s.lon_deg)},"
                        f"{kn:.3f},{s.cog_deg:.2f},{date},,,D")
    out += nmea_sentence(f"GPVTG,{s.cog_deg:.2f},T,,M,{kn:.3f},N,{s.sog_m_s * 3.6:.3f},K,D")
    out += nmea_sentence(f"GPGGA,{_hhmmss(t_utc)},{_latlon(s.lat_deg, s.lon_deg)},2,12,0.7,"
                         "12.3,M,41.0,M,,")
    if with_zda:
        out += nmea_sentence(f"GPZDA,{_hhmmss(t_utc)},{tm.tm_mday:02d},{tm.tm_mon:02d},"
                             f"{tm.tm_year},00,00")
    return out


def mru_sentence(s: ShipState, t_utc: float) -> bytes:
    # $PASHR sends heave positive up and roll positive starboard down, pitch bow up.
    return nmea_sentence(
        f"PASHR,{_hhmmss(t_utc, 3)},{s.heading_deg:.2f},T,{s.roll_deg:+.2f},"
        f"{s.pitch_deg:+.2f},{-s.heave_m:+.3f},0.010,0.010,0.050,1,1")


class Talker:
    """Three devices on virtual serial ports in ``directory``: ``gyro``, ``gps`` and ``mru``."""

    DEVICES: ClassVar[dict[str, tuple[int, float]]] = {
        "gyro": (38400, 0.1), "gps": (115200, 0.2), "mru": (19200, 0.1)}

    def __init__(self, directory: str | Path) -> None:
        d = Path(directory)
        self.ports = {name: VirtualSerialPort(d / name, baud)
                      for name, (baud, _p) in self.DEVICES.items()}
        self.sent: dict[str, int] = {name: 0 for name in self.DEVICES}

    def paths(self) -> dict[str, Path]:
        return {n: p.link for n, p in self.ports.items()}

    def sensors_config(self, latency_s: float | None = None) -> str:
        """The ``[[sensors]]`` tables (TOML) of a gateway reading the three ports: ``nmea0183``
        sensors named like the devices, with ``latency`` when given."""
        extra = "" if latency_s is None else f"latency = {latency_s!r}\n"
        return "\n".join(f'[[sensors]]\nname = "{n}"\ndriver = "nmea0183"\nport = "{link}"\n{extra}'
                         for n, link in self.paths().items())

    def open(self) -> None:
        for p in self.ports.values():
            p.plug()

    def close(self) -> None:
        for p in self.ports.values():
            p.unplug()

    async def run(self, stop: asyncio.Event) -> None:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        tick = 0
        # 10 Hz master tick; the GPS talks every other tick, ZDA once a second.
        while not stop.is_set():
            target = t0 + tick * 0.1
            delay = target - loop.time()
            if delay > 0:
                try:
                    await asyncio.wait_for(stop.wait(), timeout=delay)
                    break
                except TimeoutError:
                    pass
            t = tick * 0.1
            t_utc = time.time()
            s = ship_state(t)
            self._write("gyro", gyro_sentences(s), 2)
            self._write("mru", mru_sentence(s, t_utc), 1)
            if tick % 2 == 0:
                self._write("gps", gps_sentences(s, t_utc, tick % 10 == 0),
                            4 if tick % 10 == 0 else 3)
            tick += 1

    def _write(self, name: str, data: bytes, n_sentences: int) -> None:
        if self.ports[name].write(data) == len(data):
            self.sent[name] += n_sentences
