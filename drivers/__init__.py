"""Protocol drivers: sans-I/O framers and decoder tables, one row per protocol.

:data:`DRIVER_TABLE` holds one :class:`DriverRow` per protocol (after python-can's backend table):
the module that implements it, the factory in that module that builds one
:class:`~drivers.base.Driver` per sensor from that sensor's options, and the link the driver reads
(a byte stream, CAN frames, MAVLink). Adding a protocol is adding a row here; the config
validation and the chain builders read the table and nothing else.

The table names modules instead of importing them: a driver module (and what it imports, such as
pymavlink) is imported the first time its factory is looked up in :data:`DRIVERS`, so that
``gateway check-config`` and a daemon without a MAVLink sensor never load pymavlink. The seams
every driver implements (frames, payloads, counters) are in :mod:`drivers.base`.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from types import MappingProxyType
from typing import NamedTuple, cast

from drivers.base import DriverFactory

__all__ = ["DRIVERS", "DRIVER_TABLE", "DriverRow", "driver_factory"]


class DriverRow(NamedTuple):
    """Where a driver lives and what it reads.

    Attributes
    ----------
    module : str
        The module that implements the driver, imported on first use.
    factory : str
        The :data:`~drivers.base.DriverFactory` in ``module``: sensor options -> driver.
    transport : str
        The link the driver reads, which decides the sensor keys the config accepts:
        ``"stream"`` (serial device or ``socket://`` URL), ``"can"`` (CAN frames, the driver has
        ``feed_can``) or ``"mavlink"`` (a MAVLink URL).
    """

    module: str
    factory: str
    transport: str = "stream"


#: The ``driver`` key of a sensor in the config -> where its driver lives. One row per protocol.
DRIVER_TABLE: Mapping[str, DriverRow] = MappingProxyType({
    "nmea0183": DriverRow("drivers.nmea0183", "make_driver"),
    "tss1": DriverRow("drivers.tss1", "make_driver"),
    "em3000": DriverRow("drivers.em3000", "make_driver"),
    "ubx": DriverRow("drivers.ubx", "make_driver"),
    "nmea2000": DriverRow("drivers.nmea2000", "make_driver", "can"),
    "mavlink": DriverRow("drivers.mavlink", "make_driver", "mavlink"),
})

_FACTORIES: dict[str, DriverFactory] = {}


def driver_factory(name: str) -> DriverFactory:
    """The factory of driver ``name``, its module imported the first time it is asked for.

    Parameters
    ----------
    name : str
        A key of :data:`DRIVER_TABLE` (the ``driver`` key of a sensor).

    Returns
    -------
    DriverFactory
        ``options -> driver``: one new driver per call.

    Raises
    ------
    KeyError
        For a name that is not in the table.
    ImportError
        When the driver's module (or a library it needs) cannot be imported.
    """
    factory = _FACTORIES.get(name)
    if factory is None:
        row = DRIVER_TABLE[name]
        module = importlib.import_module(row.module)  # thread-safe: the import lock
        factory = _FACTORIES[name] = cast("DriverFactory", getattr(module, row.factory))
    return factory


class _LazyDrivers(Mapping[str, DriverFactory]):
    """:data:`DRIVER_TABLE` seen as ``name -> factory``; ``in``, ``len`` and iteration import
    nothing, looking a name up imports its module (:func:`driver_factory`)."""

    __slots__ = ()

    def __getitem__(self, name: str) -> DriverFactory:
        return driver_factory(name)

    def __contains__(self, name: object) -> bool:
        # Mapping's own __contains__ would call __getitem__, importing the module to answer
        return name in DRIVER_TABLE

    def __iter__(self) -> Iterator[str]:
        return iter(DRIVER_TABLE)

    def __len__(self) -> int:
        return len(DRIVER_TABLE)

    def __repr__(self) -> str:
        return f"<drivers {', '.join(DRIVER_TABLE)}>"


#: ``driver`` name -> factory (sensor options -> one :class:`~drivers.base.Driver`), lazily
#: imported: ``DRIVERS["mavlink"]`` imports :mod:`drivers.mavlink` and pymavlink, ``"mavlink" in
#: DRIVERS`` and ``sorted(DRIVERS)`` import nothing.
DRIVERS: Mapping[str, DriverFactory] = _LazyDrivers()
