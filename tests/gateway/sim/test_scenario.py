"""Scenario files: the demo parses (its file and its text agree), every mistake is a ConfigError
naming the key and the reason, and the example gateway config matches the demo's devices."""

from __future__ import annotations

from pathlib import Path

import pytest

from gateway.config import load_config, parse_config
from gateway.errors import ConfigError
from gateway.sim.runner import gateway_config_text
from gateway.sim.scenario import (
    DEFAULT_RUN_DIR,
    DEMO_SCENARIO,
    DEMO_SCENARIO_PATH,
    demo_scenario,
    load_scenario,
    parse_scenario,
)

ROOT = Path(__file__).resolve().parents[3]

MINIMAL = """\
[[sea]]
hs = 2.0
tp = 9.0
dir_to_deg = 45.0

[[devices]]
name = "gyro"
formats = ["HDT"]
rate_hz = 10
baudrate = 4800
"""


def err(text: str, tmp: Path | None = None) -> ConfigError:
    with pytest.raises(ConfigError) as e:
        parse_scenario(text, "scenario.toml", base=tmp or ROOT)
    return e.value


def test_demo_scenario_file_is_the_demo_text() -> None:
    assert DEMO_SCENARIO_PATH.read_text(encoding="utf-8") == DEMO_SCENARIO
    a, b = demo_scenario(), load_scenario(DEMO_SCENARIO_PATH)
    assert (a.seed, a.sea, a.vessel, a.devices, a.faults, a.truth) == (
        b.seed, b.sea, b.vessel, b.devices, b.faults, b.truth)


def test_demo_scenario_content() -> None:
    sc = demo_scenario()
    assert [d.name for d in sc.devices] == ["gyro", "gps", "mru"]
    gyro, gps, mru = sc.devices
    assert gyro.formats == ("HDT", "ROT") and gyro.rate_hz == 10 and gyro.baudrate == 38400
    assert gyro.delay_s == 0.3
    assert gps.formats == ("RMC", "VTG", "GGA", "ZDA") and gps.rate_hz == 5
    assert gps.every == {"ZDA": 5} and gps.format_rate_hz("ZDA") == 1.0
    assert gps.baudrate == 115200 and gps.lever_arm == (-4.5, 1.2, -12.0)
    assert gps.sigma("velocity_m_s") == 0.01
    assert mru.formats == ("PASHR",) and mru.lever_arm != (0.0, 0.0, 0.0)
    assert len(sc.sea) == 2 and sc.vessel.speed_m_s == ((0.0, 0.0), (1300.0, 0.0), (1400.0, 5.0))
    assert sc.vessel.current_speed_m_s == 0.5 and len(sc.vessel.heading) >= 3
    assert sc.start_utc_ns == 1_767_225_600_000_000_000
    assert sc.compass is gyro and sc.gps is gps and sc.motion_device is mru
    assert gyro.link_path(DEFAULT_RUN_DIR) == DEFAULT_RUN_DIR / "gyro"


def test_example_gateway_config_reads_the_demo_devices() -> None:
    cfg = load_config(ROOT / "config" / "demo.toml")
    sc = demo_scenario()
    assert cfg.vessel.rao is not None and cfg.vessel.rao.is_file()
    for d in sc.devices:
        s = cfg.sensor(d.name)
        assert s.port == str(d.link_path(DEFAULT_RUN_DIR))
        assert (s.baudrate, s.lever_arm, s.latency_s) == (d.baudrate, d.lever_arm, d.latency_s)
    assert (cfg.sync.heading, cfg.sync.velocity, cfg.sync.motion) == ("gyro", "gps", "mru")


def test_derived_gateway_config_parses(tmp_path: Path) -> None:
    sc = demo_scenario()
    cfg = parse_config(gateway_config_text(sc, tmp_path / "run dir"), "<derived>")
    assert [s.port for s in cfg.sensors] == [str(tmp_path / "run dir" / n)
                                            for n in ("gyro", "gps", "mru")]
    assert cfg.sensor("gps").lever_arm == (-4.5, 1.2, -12.0)


def test_minimal_scenario_defaults() -> None:
    sc = parse_scenario(MINIMAL, "s.toml", base=ROOT)
    assert sc.seed == 0 and sc.duration_s is None and sc.start_utc_ns is None
    assert sc.vessel.rao is None and sc.vessel.heading[0].heading_deg == 0.0
    assert sc.sea[0].gamma == 3.3 and sc.sea[0].spreading_s is None
    d = sc.devices[0]
    assert d.lever_arm == (0.0, 0.0, 0.0) and d.latency_s == 0.0 and d.link is None
    assert sc.truth.compass == "gyro" and sc.truth.gps is None


def test_rao_is_relative_to_the_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "sim").mkdir()
    f = tmp_path / "sim" / "s.toml"
    f.write_text(MINIMAL + '\n[vessel]\nrao = "../v.csv"\n')
    e = err(f.read_text(), tmp_path / "sim")
    assert e.key == "vessel.rao" and "file not found" in e.reason
    (tmp_path / "v.csv").write_text("x")
    assert load_scenario(f).vessel.rao == tmp_path / "sim" / ".." / "v.csv"


@pytest.mark.parametrize(("change", "key", "reason"), [
    ("seed = 1\nsed = 2\n", "sed", "unknown key (did you mean 'seed'?)"),
    ("seed = -1\n", "seed", "0 or more"),
    ("duration = 0\n", "duration", "greater than 0"),
    ('start_utc = "2026-01-01T00:00:00"\n', "start_utc", "time zone"),
    ('start_utc = "yesterday"\n', "start_utc", "ISO 8601"),
    ("wave_components = 1\n", "wave_components", "between 2 and 2000"),
    ("[truth]\ncompass = \"gps\"\n", "truth.compass", "names no device"),
    ("[truth]\nrate = 5\n", "truth.rate", "unknown key (did you mean 'rate_hz'?)"),
    ("[vessel]\nspeed = 5\n", "vessel.speed", "did you mean 'speed_m_s'?"),
    ("[vessel]\nspeed_m_s = true\n", "vessel.speed_m_s", "must be a number, got a boolean"),
    ("[vessel]\nlat_deg = 91\n", "vessel.lat_deg", "between -85 and 85"),
    ("[[vessel.heading]]\nt = 10\nheading_deg = 5\n[[vessel.heading]]\nt = 5\n"
     "heading_deg = 9\n", "vessel.heading[1].t", "must not decrease"),
    ("[[vessel.heading]]\nt = 0\n", "vessel.heading[0].heading_deg", "missing (required)"),
    ("[[faults]]\nt = 1\ndevice = \"gps\"\nkind = \"garbage\"\n", "faults[0] (garbage).device",
     "names no device; devices: gyro"),
    ("[[faults]]\nt = 1\ndevice = \"gyro\"\nkind = \"spill\"\n", "faults[0].kind",
     "unknown fault kind 'spill'"),
    ("[[faults]]\nt = 1\ndevice = \"gyro\"\nkind = \"unplug\"\n", "faults[0] (unplug).duration",
     "missing (required)"),
    ("[[faults]]\nt = 1\ndevice = \"gyro\"\nkind = \"stop\"\ncount = 2\nduration = 1\n",
     "faults[0] (stop).count", "unknown key"),
    ("[[faults]]\nt = 1\ndevice = \"gyro\"\nkind = \"checksum\"\ncount = 0\n",
     "faults[0] (checksum).count", "1 or more"),
    ("[[faults]]\nt = -1\ndevice = \"gyro\"\nkind = \"checksum\"\n", "faults[0] (checksum).t",
     "0 or more"),
])
def test_top_level_vessel_truth_fault_errors(change: str, key: str, reason: str) -> None:
    e = err(change + MINIMAL if not change.startswith("[") else MINIMAL + change)
    assert e.file == "scenario.toml" and e.key == key, e
    assert reason in e.reason, e


@pytest.mark.parametrize(("lines", "key", "reason"), [
    ('formats = ["HDT", "HDX"]', "devices[0] (gyro).formats[1]", "unknown format 'HDX'"),
    ('formats = ["HDT", "HDT"]', "devices[0] (gyro).formats[1]", "listed twice"),
    ("formats = []", "devices[0] (gyro).formats", "at least one format"),
    ("rate_hz = 0", "devices[0] (gyro).rate_hz", "greater than 0"),
    ("baudrate = 1000", "devices[0] (gyro).baudrate", "not a serial baud rate"),
    ("lever_arm = [1, 2]", "devices[0] (gyro).lever_arm", "three numbers"),
    # the gateway config the scenario makes carries it: its bound is the gateway's
    ("lever_arm = [1e300, 0, 0]", "devices[0] (gyro).lever_arm", "between -500 and 500 m"),
    ("latency = 0.1", "devices[0] (gyro).latency", "did you mean 'latency_s'?"),
    ("delay_s = -0.1", "devices[0] (gyro).delay_s", "between 0 and 10 s"),
    ("noise = { heading = 0.1 }", "devices[0] (gyro).noise.heading",
     "did you mean 'heading_deg'?"),
    ("noise = { heading_deg = -1 }", "devices[0] (gyro).noise.heading_deg", "0 or more"),
    ('talker = "he"', "devices[0] (gyro).talker", "two upper-case"),
    ("format_rate_hz = { ROT = 1 }", "devices[0] (gyro).format_rate_hz.ROT",
     "not one of this device's formats"),
    ("format_rate_hz = { HDT = 3 }", "devices[0] (gyro).format_rate_hz.HDT",
     "by a whole number"),
    ("phase_s = 0.5", "devices[0] (gyro).phase_s", "less than the epoch interval 0.1 s"),
    ('link = ""', "devices[0] (gyro).link", "must not be empty"),
])
def test_device_errors(lines: str, key: str, reason: str) -> None:
    text = MINIMAL.replace('formats = ["HDT"]\nrate_hz = 10\nbaudrate = 4800\n', "")
    defaults = {"formats": 'formats = ["HDT"]', "rate_hz": "rate_hz = 10",
                "baudrate": "baudrate = 4800"}
    k = lines.split("=")[0].strip()
    extra = [v for n, v in defaults.items() if n != k] + [lines]
    e = err(text + "\n".join(extra) + "\n")
    assert e.key == key, e
    assert reason in e.reason, e


def test_a_line_too_slow_for_its_sentences() -> None:
    text = MINIMAL.replace('formats = ["HDT"]', 'formats = ["RMC", "VTG", "GGA"]')
    e = err(text)
    assert e.key == "devices[0] (gyro).baudrate"
    assert "4800 Bd carries 480 bytes/s" in e.reason and "RMC+VTG+GGA at 10 Hz" in e.reason


def test_structure_errors() -> None:
    e = err("[[sea]\n")
    assert e.key == "" and "not valid TOML" in e.reason
    e = err(MINIMAL.replace("[[sea]]\nhs = 2.0\ntp = 9.0\ndir_to_deg = 45.0\n", ""))
    assert e.key == "sea" and "no wave systems" in e.reason
    e = err(MINIMAL.replace("hs = 2.0", "hs = 0"))
    assert e.key == "sea[0].hs" and "0 < hs <= 30" in e.reason
    e = err(MINIMAL.replace("hs = 2.0", 'kind = "pierson"\nhs = 2.0'))
    assert e.key == "sea[0].kind"
    e = err(MINIMAL + '\n[[devices]]\nname = "gyro"\nformats = ["HDT"]\nrate_hz = 1\n')
    assert e.key == "devices[1].name" and "duplicate" in e.reason
    e = err(MINIMAL + '\n[[devices]]\nname = "two"\nformats = ["HDT"]\nrate_hz = 1\n'
            'link = "gyro"\n')
    assert e.key == "devices[1] (two).link" and "also used by device 'gyro'" in e.reason
    e = err(MINIMAL.replace('name = "gyro"', 'name = "Gyro"'))
    assert e.key == "devices[0].name" and "[a-z0-9_]+" in e.reason
    e = err("vessel = 3\n" + MINIMAL)
    assert e.key == "vessel" and "must be a table" in e.reason
    with pytest.raises(ConfigError) as ei:
        load_scenario("/nonexistent/scenario.toml")
    assert "scenario file not found" in str(ei.value)


def test_hostile_toml_and_a_bad_udp_host_are_scenario_errors() -> None:
    e = err("x = " + "[" * 5000 + "]" * 5000 + "\n" + MINIMAL)
    assert e.key == "" and "nested too deeply" in e.reason
    e = err("seed = " + "9" * 5000 + "\n" + MINIMAL)
    assert e.key == "" and "not valid TOML" in e.reason
    udp = MINIMAL + ('\n[[devices]]\nname = "ap"\ntransport = "udp"\n'
                     'formats = ["MAVLINK-ATTITUDE"]\nrate_hz = 10\nhost = "999.1.1.1"\n')
    e = err(udp)
    assert e.key == "devices[1] (ap).host", e
