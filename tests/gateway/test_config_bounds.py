"""The key table (issue 16): every number of :data:`gateway.config.NUMBERS` is checked against its
bound, with the unit in the message; hosts, URLs, strings and the TOML itself fail as config
errors, never as exceptions of their own."""

from __future__ import annotations

import math

import pytest

from gateway.config import NUMBERS, host_problem, parse_config, port_problem
from gateway.errors import ConfigError
from gateway.tomlcheck import Bound, number

BASE = """\
[[sensors]]
name = "s0"
driver = "nmea0183"
port = "/dev/ttyUSB0"
{s0}
[[sensors]]
name = "n2k"
driver = "nmea2000"
interface = "virtual"
channel = "x"
{n2k}
[[sensors]]
name = "mav"
driver = "mavlink"
url = "udpin:127.0.0.1:0"
{mav}
[sync]
heading = "s0"
velocity = "s0"
delay_window = 3600
{sync}
[record]
dir = "rec"
{record}
[status]
{status}
[[outputs]]
kind = "udp_nmea"
address = "127.0.0.1"
{udp}
[[outputs]]
kind = "tcp_json"
{tcp}
[[outputs]]
kind = "foxglove"
{fox}
"""

#: Where each key of the table goes in BASE, and the dotted key its error names.
PLACES = {
    "sensors[].latency": ("s0", "sensors[0] (s0).latency"),
    "sensors[].expected_interval": ("s0", "sensors[0] (s0).expected_interval"),
    "sensors[].max_length": ("s0", "sensors[0] (s0).max_length"),
    "sensors[].lever_arm": ("s0", "sensors[0] (s0).lever_arm"),
    "sensors[].bitrate": ("n2k", "sensors[1] (n2k).bitrate"),
    "sensors[].source": ("n2k", "sensors[1] (n2k).source"),
    "sensors[].system_id": ("mav", "sensors[2] (mav).system_id"),
    "outputs[udp_nmea].port": ("udp", "outputs[0].port"),
    "outputs[udp_nmea].ttl": ("udp", "outputs[0].ttl"),
    "outputs[tcp_json].port": ("tcp", "outputs[1].port"),
    "outputs[tcp_json].queue_size": ("tcp", "outputs[1].queue_size"),
    "outputs[tcp_json].max_clients": ("tcp", "outputs[1].max_clients"),
    "outputs[foxglove].port": ("fox", "outputs[2].port"),
    "outputs[foxglove].queue_size": ("fox", "outputs[2].queue_size"),
    "outputs[foxglove].max_clients": ("fox", "outputs[2].max_clients"),
}
# vessel.rao_ulen and rao_speed_index need a WAMIT / ShipX file: tests/gateway/test_config.py
KEYS = sorted(k for k in NUMBERS if not k.startswith("vessel."))


def _text(key: str, value: float) -> tuple[str, str]:
    """BASE with ``key`` set to ``value``, and the dotted key an error about it names."""
    slot, err_key = PLACES.get(key, (key.split(".")[0], key))
    name = key.rsplit(".", 1)[1]
    rendered = repr(value) if isinstance(value, float) else str(value)
    fill = {k: "" for k in ("s0", "n2k", "mav", "sync", "record", "status")}
    fill |= {"udp": "port = 60001", "tcp": "port = 0", "fox": ""}  # tcp, udp: port required
    line = f"lever_arm = [{rendered}, 0.0, 0.0]" if name == "lever_arm" else \
        f"{name} = {rendered}"
    fill[slot] = line if name == "port" else (fill[slot] + "\n" + line).strip()
    text = BASE.format(**fill)
    if name == "delay_window":  # BASE's own is there for delay_lowpass's upper bound
        text = text.replace("delay_window = 3600\n", "", 1)
    return text, err_key


def _outside(b: Bound) -> list[float]:
    ints = isinstance(b.lo, int) and isinstance(b.hi, int)
    if ints:
        return [int(b.lo) - 1, int(b.hi) + 1, 2**63]
    below = b.lo if b.lo_open else math.nextafter(b.lo, -math.inf)
    return [below, math.nextafter(b.hi, math.inf), 1e300, -1e300]


@pytest.mark.parametrize("key", KEYS)
def test_every_number_is_held_to_its_bound(key: str) -> None:
    b = NUMBERS[key]
    for v in _outside(b):
        text, err_key = _text(key, v)
        with pytest.raises(ConfigError) as ei:
            parse_config(text, "cfg.toml")
        e = ei.value
        assert e.key == err_key, (key, v, str(e))
        assert b.describe() in e.reason, (key, v, str(e))
        assert f"(got {number(v)})" in e.reason, (key, v, str(e))
    for v in ([b.hi] if b.lo_open else [b.lo, b.hi]):
        text, _ = _text(key, v)
        parse_config(text, "cfg.toml")  # the bounds themselves are allowed


def test_the_message_says_value_range_and_unit() -> None:
    text, _ = _text("sensors[].latency", 1e10)
    with pytest.raises(ConfigError) as ei:
        parse_config(text, "cfg.toml")
    assert str(ei.value) == ("cfg.toml: sensors[0] (s0).latency: must be between 0 and 10 s "
                             "(got 1e+10)")


@pytest.mark.parametrize(("host", "ok"), [
    ("127.0.0.1", True), ("::1", True), ("localhost", True), ("gps-1.ship.local", True),
    ("localhost.", True), ("999.1.1.1", False), ("1.2.3", False), ("bad_host", False),
    ("-x-", False), ("", False), ("a" * 64 + ".example", False), ("a:b", False),
    ("h\x00st", False)])
def test_hosts_are_ip_literals_or_host_names(host: str, ok: bool) -> None:
    assert (host_problem(host) is None) == ok, host_problem(host)


def test_ipv6_where_only_ipv4_works() -> None:
    assert host_problem("::1", ipv6=False) is not None
    assert host_problem("127.0.0.1", ipv6=False) is None


@pytest.mark.parametrize(("port", "reason"), [
    ("/dev/ttyUSB0", None), ("socket://127.0.0.1:10110", None), ("socket://[::1]:10110", None),
    ("SOCKET://127.0.0.1:1", None), ("spy:///dev/ttyUSB0", None), ("alt:///dev/ttyS0", None),
    ("socket://127.0.0.1:99999", "port 1..65535"), ("socket://127.0.0.1:0", "port 1..65535"),
    ("socket://127.0.0.1", "port 1..65535"), ("socket://u@h:1", "want socket://HOST:PORT"),
    ("socket://h:1/x", "want socket://HOST:PORT"), ("socket://h:1?logging=debug", "options"),
    ("socket://999.1.1.1:1", "not an IPv4 address"),
    ("sockt://127.0.0.1:1", "unknown URL scheme 'sockt://'"),
    ("../x://y", "unknown URL scheme"), ("loop://", "no file descriptor"),
    ("rfc2217://127.0.0.1:1", "no file descriptor"), ("alt:///dev/x?class=Nope", "unknown class"),
    ("", "must not be empty"), ("   ", "must not be empty")])
def test_ports_the_serial_transport_can_read(port: str, reason: str | None) -> None:
    why = port_problem(port)
    assert (why is None) if reason is None else (why is not None and reason in why), why


@pytest.mark.parametrize(("text", "reason"), [
    ("x = " + "[" * 500 + "]" * 500, "nested too deeply"),
    ("x = " + "{a = " * 500 + "1" + "}" * 500, "nested too deeply"),
    ("x = 1" + "0" * 5000, "not valid TOML"),
    ("[vessel\n", "not valid TOML")])
def test_toml_the_parser_chokes_on_is_a_config_error(text: str, reason: str) -> None:
    with pytest.raises(ConfigError) as ei:
        parse_config(text, "cfg.toml")
    assert ei.value.key == "" and reason in ei.value.reason


def test_a_long_wrong_value_is_quoted_short() -> None:
    text = BASE.format(s0="", n2k="", mav="", sync="", record="", status="",
                       udp="port = 1", tcp="port = 0", fox="")
    text = text.replace('name = "s0"', 'name = "' + "s" * 100_000 + '"', 1)
    text = text.replace('port = "/dev/ttyUSB0"', "port = [" + "1, " * 10_000 + "1]", 1)
    with pytest.raises(ConfigError) as ei:
        parse_config(text.replace('name = "' + "s" * 100_000 + '"', 'name = "s0"'), "cfg.toml")
    assert "must be a string, got an array" in ei.value.reason
    assert len(str(ei.value)) < 200, str(ei.value)


def test_max_clients_reaches_the_tcp_output() -> None:
    from gateway.outputs import OUTPUTS

    text, _ = _text("outputs[tcp_json].max_clients", 3)
    [out] = [o for o in parse_config(text, "cfg.toml").outputs if o.kind == "tcp_json"]
    assert out.options["max_clients"] == 3
    assert OUTPUTS[out.kind](**out.options).max_clients == 3
    text, _ = _text("outputs[tcp_json].queue_size", 5)  # not given: the output's own default
    [out] = [o for o in parse_config(text, "cfg.toml").outputs if o.kind == "tcp_json"]
    assert OUTPUTS[out.kind](**out.options).max_clients == 64


def test_a_sensor_name_is_at_most_64_characters() -> None:
    text, _ = _text("sensors[].latency", 0.0)
    assert 'name = "s0"' in text
    long_ok = text.replace('name = "s0"', f'name = "{"s" * 64}"').replace('"s0"', f'"{"s" * 64}"')
    parse_config(long_ok, "cfg.toml")
    with pytest.raises(ConfigError) as ei:
        parse_config(text.replace('name = "s0"', f'name = "{"s" * 200_000}"'), "cfg.toml")
    assert ei.value.key == "sensors[0].name" and "at most 64" in ei.value.reason
    assert len(str(ei.value)) < 300  # the value itself is not repeated in full
