"""The driver table and the drivers' shared primitives.

The table is lazy: ``gateway check-config`` (and anything that only validates names) imports no
driver module, so a config without a MAVLink sensor never loads pymavlink; looking a driver up
imports its module. The primitives every driver and every NMEA writer share have one copy each:
:func:`drivers.base.count_kind`, :func:`drivers.nmea0183.framer.xor_checksum` and
:func:`~drivers.nmea0183.framer.format_sentence`, :func:`drivers.ubx.ubx_checksum`.
"""

from __future__ import annotations

import functools
import json
import operator
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivers import DRIVER_TABLE, DRIVERS, driver_factory
from drivers.base import MAX_KINDS, Counters, count_kind
from drivers.nmea0183 import format_sentence, xor_checksum
from drivers.ubx import ubx_checksum
from gateway.config import TRANSPORT_OF_DRIVER

ROOT = Path(__file__).resolve().parents[2]

#: Driver modules and libraries only a driver needs (the stream drivers that a config of NMEA
#: 0183 sensors does not use, and MAVLink's).
_NOT_NEEDED = ("pymavlink", "drivers.mavlink", "drivers.ubx", "drivers.tss1", "drivers.em3000")


def _modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code`` (which must not print)."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    return set(json.loads(out.splitlines()[-1]))


def _check_config(path: Path) -> str:
    """``gateway check-config -c path`` run through the CLI's own ``main``, stdout swallowed."""
    return ("import contextlib, io\nfrom gateway.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    rc = main(['check-config', '-c', {str(path)!r}])\n"
            "assert rc == 0, rc\n")


def test_check_config_without_mavlink_imports_no_driver_it_does_not_need() -> None:
    mods = _modules_after(_check_config(ROOT / "config" / "example.toml"))
    assert "gateway.config" in mods  # the probe did run check-config
    assert not set(_NOT_NEEDED) & mods, sorted(set(_NOT_NEEDED) & mods)


def test_check_config_with_mavlink_works_and_a_lookup_imports_the_driver(tmp_path: Path) -> None:
    cfg = tmp_path / "mav.toml"
    cfg.write_text('[[sensors]]\nname = "ap"\ndriver = "mavlink"\nurl = "udpin:127.0.0.1:0"\n')
    # validating a MAVLink sensor needs its keys, not its decoder
    assert "pymavlink" not in _modules_after(_check_config(cfg))
    mods = _modules_after(
        _check_config(cfg) + "from drivers import DRIVERS\n"
        "from gateway.config import load_config\n"
        f"s = load_config({str(cfg)!r}).sensors[0]\n"
        "d = DRIVERS[s.driver](s.options)\n"
        "assert type(d).__name__ == 'MavlinkDriver', d\n")
    assert {"drivers.mavlink", "pymavlink"} <= mods


def test_names_length_and_membership_import_nothing() -> None:
    mods = _modules_after("from drivers import DRIVERS\n"
                          "assert 'mavlink' in DRIVERS and 'nope' not in DRIVERS\n"
                          "assert len(DRIVERS) == len(sorted(DRIVERS)) == 6, sorted(DRIVERS)\n")
    assert not {row.module for row in DRIVER_TABLE.values()} & mods


@pytest.mark.parametrize("name", sorted(DRIVER_TABLE))
def test_every_row_builds_a_driver(name: str) -> None:
    factory = DRIVERS[name]
    assert factory is driver_factory(name) is DRIVERS[name]  # imported once, then cached
    assert factory.__module__ == DRIVER_TABLE[name].module
    d = factory({})
    assert d.counters == Counters() and isinstance(dict(d.conventions), dict)
    assert callable(d.feed) and callable(d.decode) and callable(d.reset)
    assert callable(getattr(d, "feed_can", None)) == (DRIVER_TABLE[name].transport == "can")


def test_unknown_driver_and_transports() -> None:
    with pytest.raises(KeyError):
        DRIVERS["nope"]
    assert DRIVERS.get("nope") is None
    assert dict(TRANSPORT_OF_DRIVER) == {"nmea2000": "can", "mavlink": "mavlink"}
    assert {row.transport for row in DRIVER_TABLE.values()} == {"stream", "can", "mavlink"}


def test_count_kind_is_bounded() -> None:
    c = Counters()
    for i in range(MAX_KINDS + 10):
        count_kind(c, f"K{i}")
    count_kind(c, "K0")
    count_kind(c, "new")
    assert len(c.by_kind) == MAX_KINDS + 1
    assert c.by_kind["K0"] == 2 and c.by_kind["OTHER"] == 11 and "new" not in c.by_kind


@given(st.binary(max_size=600))
def test_xor_checksum_is_the_xor_of_the_bytes(body: bytes) -> None:
    assert xor_checksum(body) == functools.reduce(operator.xor, body, 0)


@given(st.text(st.characters(min_codepoint=0x20, max_codepoint=0x7E, exclude_characters="$*"),
               max_size=200))
def test_format_sentence(body: str) -> None:
    ck = functools.reduce(operator.xor, body.encode("ascii"), 0)
    assert format_sentence(body) == f"${body}*{ck:02X}\r\n".encode("ascii")
    assert format_sentence(body, checksum=False) == f"${body}\r\n".encode("ascii")


def test_format_sentence_known_and_non_ascii() -> None:
    # the example sentence of the NMEA 0183 literature, checksum 76h
    gga = "GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,"
    assert format_sentence(gga) == f"${gga}*76\r\n".encode("ascii")
    with pytest.raises(UnicodeEncodeError):
        format_sentence("HEHDT,1\u00b0,T")


@given(st.binary(max_size=300))
def test_ubx_checksum_is_the_fletcher_loop(body: bytes) -> None:
    a = b = 0
    for x in body:  # the u-blox interface description's loop
        a = (a + x) & 0xFF
        b = (b + a) & 0xFF
    assert ubx_checksum(body) == bytes((a, b))
