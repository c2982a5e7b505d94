"""``vessel.t_lon``, ``vessel.t_lat`` (issue 19): the hull's surge and sway lags of Arai et al.
2011 eq. 7, in seconds or ``"auto"``, through the parser, ``gateway check-config``, ``gateway run``
on the simulator's devices and ``gateway replay``; bad values are exit 2 naming the key before
anything is opened; the simulator writes its hull's own lags into the config it makes."""

from __future__ import annotations

import math
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gateway.config import GatewayConfig, parse_config
from gateway.errors import ConfigError
from gateway.estimators.gps_velocity.params import GpsVelocityParams
from gateway.recording import iter_messages, read_file_metadata
from gateway.sim.runner import SimRunner, gateway_config_text
from gateway.sim.scenario import DEFAULT_RUN_DIR, demo_scenario, load_scenario
from tests.pipeline import run_gateway

ROOT = Path(__file__).resolve().parents[2]
RAO = ROOT / "config" / "rao" / "research_vessel_30m.csv"
TWO_PI = 2.0 * math.pi

SENSORS = """\
[[sensors]]
name = "gps"
driver = "nmea0183"
port = "/dev/ttyUSB0"

[[sensors]]
name = "mru"
driver = "tss1"
port = "/dev/ttyUSB1"

[record]
dir = "rec"
"""
# the motion-RAO estimator runs: what "auto" calibrates against
MOTION = '[sync]\nmotion = "mru"\n'
RAO_LINE = f"rao = {str(RAO)!r}\n"


def _parse(vessel: str = "", extra: str = "") -> GatewayConfig:
    return parse_config(f"[vessel]\n{vessel}\n" + SENSORS + extra, "cfg.toml",
                        base=Path("/nonexistent"))


def _err(vessel: str, extra: str = "") -> ConfigError:
    with pytest.raises(ConfigError) as ei:
        _parse(vessel, extra)
    assert "\n" not in str(ei.value)
    return ei.value


# -- the parser ---------------------------------------------------------------------------------

def test_defaults_are_the_estimators() -> None:
    cfg = _parse()
    assert cfg.vessel.t_lon_s == cfg.vessel.t_lat_s == TWO_PI
    assert (cfg.vessel.t_lon_auto, cfg.vessel.t_lat_auto) == (False, False)
    assert cfg.gps_velocity == GpsVelocityParams()
    assert cfg.gps_velocity.lag_frequency == "encounter"


def test_the_vessel_lags_go_into_the_estimators_params() -> None:
    cfg = _parse("t_lon = 25\nt_lat = 18.5\n")  # an integer is a number of seconds too
    assert cfg.gps_velocity.t_lon_s == 25.0 and isinstance(cfg.gps_velocity.t_lon_s, float)
    assert cfg.gps_velocity.t_lat_s == 18.5
    assert (cfg.vessel.t_lon_s, cfg.vessel.t_lat_s) == (25.0, 18.5)
    assert cfg.gps_velocity == GpsVelocityParams(t_lon_s=25.0, t_lat_s=18.5)
    # the ends of the range pass
    assert _parse("t_lon = 0\nt_lat = 600\n").gps_velocity.t_lat_s == 600.0


def test_the_gps_velocity_key_alone_means_the_same() -> None:
    cfg = _parse(extra="[gps_velocity]\nt_lon = 30.0\n")  # a config written before issue 19
    assert cfg.gps_velocity.t_lon_s == cfg.vessel.t_lon_s == 30.0
    assert cfg.vessel.t_lat_s == TWO_PI


@pytest.mark.parametrize("key", ["t_lon", "t_lat"])
@pytest.mark.parametrize("value", ["20.0", '"auto"'])
def test_setting_both_is_one_error_naming_both(key: str, value: str) -> None:
    e = _err(f"{RAO_LINE}{key} = {value}\n", f"{MOTION}[gps_velocity]\n{key} = 20.0\n")
    assert e.key == f"vessel.{key}"
    assert f"gps_velocity.{key}" in e.reason


def test_auto_is_recorded_and_the_estimator_starts_from_the_default() -> None:
    cfg = _parse(f'{RAO_LINE}t_lon = "auto"\nt_lat = 12.0\n', MOTION)
    assert cfg.vessel.t_lon_auto and not cfg.vessel.t_lat_auto
    assert cfg.gps_velocity.t_lon_s == cfg.vessel.t_lon_s == TWO_PI
    assert cfg.gps_velocity.t_lat_s == 12.0


@pytest.mark.parametrize(("vessel", "extra"), [
    ('t_lat = "auto"\n', MOTION),  # no RAO file
    (f't_lat = "auto"\n{RAO_LINE}', ""),  # no motion sensor
])
def test_auto_needs_the_motion_rao_estimator(vessel: str, extra: str) -> None:
    e = _err(vessel, extra)
    assert e.key == "vessel.t_lat"
    assert "motion-RAO" in e.reason and "vessel.rao" in e.reason and "sync.motion" in e.reason


#: (written, what the reason says)
BAD = [("-1.0", "between 0 and 600 s (got -1)"), ("nan", "finite"),
       ('"fast"', "must be \"auto\" or a number of seconds between 0 and 600 s (got 'fast')"),
       ("1e9", "between 0 and 600 s (got 1e+09)"),
       ('"20"', "must be \"auto\" or a number of seconds"),
       ("true", "got a boolean"), ("[20.0]", "must be a string or a number")]


@pytest.mark.parametrize("key", ["t_lon", "t_lat"])
@pytest.mark.parametrize(("value", "reason"), BAD)
def test_a_bad_value_is_one_line_naming_the_key(key: str, value: str, reason: str) -> None:
    e = _err(f"{key} = {value}\n")
    assert e.key == f"vessel.{key}", str(e)
    assert reason in e.reason, str(e)


# -- the commands, real processes ---------------------------------------------------------------

def _gateway(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def test_check_config_shows_the_lags(tmp_path: Path) -> None:
    p = tmp_path / "g.toml"
    p.write_text(f'[vessel]\n{RAO_LINE}t_lon = 25\nt_lat = "auto"\n' + SENSORS + MOTION)
    r = _gateway("check-config", "-c", str(p), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[2] == ("  hull lags (eq. 7): t_lon=25 s, t_lat=auto (from 6.28319 s until "
                        "calibrated), at the encounter frequency"), r.stdout
    # set in [gps_velocity] (an older config), with the wave setting: the same line says so,
    # and the gps_velocity line does not repeat it
    p.write_text("[vessel]\n" + SENSORS + '[gps_velocity]\nt_lat = 3\nlag_frequency = "wave"\n'
                 "n_avg = 2\n")
    r = _gateway("check-config", "-c", str(p), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[2] == "  hull lags (eq. 7): t_lon=6.28319 s, t_lat=3 s, at the wave frequency"
    assert lines[-1] == "gps_velocity: n_avg=2"


def _listener() -> socket.socket:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    srv.settimeout(0.3)
    return srv


def _connected(srv: socket.socket) -> bool:
    try:
        conn, _ = srv.accept()
    except TimeoutError:
        return False
    conn.close()
    return True


def _device_config(where: Path, port: int, line: str) -> Path:
    """A config in ``where`` whose one sensor is a TCP device of the test and whose recordings
    go to ``where/rec``, not there yet: what `gateway run` opens, the test sees."""
    where.mkdir(exist_ok=True)
    p = where / "g.toml"
    p.write_text(f"[vessel]\n{line}\n[[sensors]]\nname = \"gps\"\ndriver = \"nmea0183\"\n"
                 f"port = \"socket://127.0.0.1:{port}\"\n\n[record]\ndir = \"rec\"\n")
    return p


def test_bad_values_exit_2_before_anything_is_opened(tmp_path: Path) -> None:
    srv = _listener()
    with srv:
        # the control: a good value, and `gateway run` connects and makes its directory
        good = tmp_path / "good"
        cfg = _device_config(good, srv.getsockname()[1], "t_lon = 25.0")
        proc = subprocess.Popen([sys.executable, "-m", "gateway.cli", "run", "-c", str(cfg)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                cwd=good)
        try:
            deadline = time.monotonic() + 30.0
            while not _connected(srv):
                assert proc.poll() is None and time.monotonic() < deadline, proc.stderr
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
        assert (good / "rec").is_dir()
        bad = tmp_path / "bad"
        for key in ("t_lon", "t_lat"):
            for value, reason in BAD[:5]:
                cfg = _device_config(bad, srv.getsockname()[1], f"{key} = {value}")
                for cmd in ("check-config", "run"):
                    r = _gateway(cmd, "-c", str(cfg), cwd=bad)
                    assert r.returncode == 2, (cmd, value, r.stderr)
                    err = r.stderr.strip()
                    assert "\n" not in err and "Traceback" not in err, err
                    assert f"vessel.{key}: " in err and reason in err, err
                    assert not _connected(srv), (cmd, value)
                    assert not (bad / "rec").exists(), (cmd, value)


def _derived(paths: list[Path]) -> list[dict[str, object]]:
    return [m.message for m in iter_messages(paths, ["/waves/gps_velocity"])]


@pytest.mark.timeout(180)
def test_run_on_the_simulators_devices_and_replay_keep_the_keys(tmp_path: Path) -> None:
    """`gateway run` on the demo's devices (real pseudo-terminals) with ``t_lon = 25`` and
    ``t_lat = "auto"``: the recording's stored config keeps both, replay parses them back and
    writes them into its own output."""
    sc = demo_scenario()
    dev = tmp_path / "dev"
    runner = SimRunner(sc, dev)
    text = gateway_config_text(sc, dev, str(tmp_path / "rec"))
    lines = text.splitlines()
    lines[lines.index(f"t_lon = {TWO_PI!r}")] = "t_lon = 25.0"
    lines[lines.index(f"t_lat = {TWO_PI!r}")] = 't_lat = "auto"'
    cfg = tmp_path / "gateway.toml"
    cfg.write_text("\n".join(lines) + "\n")
    r = _gateway("check-config", "-c", str(cfg), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "t_lon=25 s, t_lat=auto (from 6.28319 s until calibrated)" in r.stdout
    log = tmp_path / "gateway.log"
    files = run_gateway(runner, cfg, 8.0, tmp_path / "rec", log)
    assert files, log.read_text()
    stored = read_file_metadata(files[0])["gateway.config"]["toml"]
    assert "t_lon = 25.0\n" in stored and 't_lat = "auto"\n' in stored
    assert sum(1 for _ in iter_messages(files, ["/raw/gps"])) > 20  # data did flow
    out = tmp_path / "replay.mcap"
    r = _gateway("replay", *map(str, files), "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    again = parse_config(read_file_metadata(out)["gateway.config"]["toml"], "replayed",
                         devices=False)
    assert again.gps_velocity.t_lon_s == again.vessel.t_lon_s == 25.0
    assert again.vessel.t_lat_auto and again.gps_velocity.t_lat_s == TWO_PI


def _band_ratio(t1_s: float, t2_s: float, f_hz: float) -> float:
    """F(T1) / F(T2) of eq. 7 at encounter frequency ``f_hz``: what a bin's amplitude is
    multiplied by when T1 is replaced by T2."""
    w = TWO_PI * f_hz

    def f(t_s: float) -> float:
        return 1.0 / math.sqrt(1.0 + (t_s * w / TWO_PI) ** 2)
    return f(t1_s) / f(t2_s)


@pytest.mark.timeout(180)
def test_the_vessel_lags_reach_the_estimator(tmp_path: Path) -> None:
    """The offline simulator under way (5 m/s, the hull lagged at the encounter frequency) and
    three replays with ``vessel.t_lon = vessel.t_lat`` = 0, 2 pi and 20 s: each bin's amplitude
    is divided by F(w_e) of eq. 7, so Hs grows with T, by a factor within F's ratio at the two
    ends of the estimator's band (the same bins and directions in all three: equal lags on both
    axes leave the direction alone)."""
    sc_path = ROOT / "config" / "sim" / "underway.toml"
    sc = load_scenario(sc_path)
    text = gateway_config_text(sc, DEFAULT_RUN_DIR, str(tmp_path / "rec"))
    assert f"t_lon = {TWO_PI!r}\n" in text and "lag_frequency" not in text  # tau = 1 s
    configs = {}
    for t_s in (0.0, TWO_PI, 20.0):
        p = tmp_path / f"g{t_s:.0f}.toml"
        p.write_text(text.replace(f"t_lon = {TWO_PI!r}", f"t_lon = {t_s!r}")
                     .replace(f"t_lat = {TWO_PI!r}", f"t_lat = {t_s!r}"))
        configs[t_s] = p
    rec = tmp_path / "sim.mcap"
    # the GPS-velocity window (3 segments, 512 s) and its margin: 632 s to the first estimate
    r = _gateway("simulate", "--offline", str(rec), "-c", str(sc_path), "--duration", "900",
                 "-g", str(configs[TWO_PI]), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    hs: dict[float, list[float]] = {}
    for t_s, cfg in configs.items():
        out = tmp_path / f"r{t_s:.0f}.mcap"
        # the stored config for 2 pi, -c for the others
        r = _gateway("replay", str(rec), "--fast", "-o", str(out),
                     *(["-c", str(cfg)] if t_s != TWO_PI else []), cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        msgs = _derived([out])
        assert len(msgs) >= 5
        assert all(abs(float(m["speed_through_water_m_s"]) - 5.0) < 0.3  # type: ignore[arg-type]
                   for m in msgs)
        hs[t_s] = [float(m["hs_m"]) for m in msgs]  # type: ignore[arg-type]
    lo_hz, hi_hz = GpsVelocityParams().band_hz
    for t1, t2 in ((0.0, TWO_PI), (TWO_PI, 20.0)):
        lo, hi = _band_ratio(t1, t2, lo_hz), _band_ratio(t1, t2, hi_hz)
        for a, b in zip(hs[t1], hs[t2], strict=True):
            assert lo <= b / a <= hi, (t1, t2, a, b, lo, hi)
    # 2 pi -> 20 s: the waves of this sea (encounter periods of 4-12 s) at least 1.5 times
    assert min(b / a for a, b in zip(hs[TWO_PI], hs[20.0], strict=True)) > 1.5


def test_the_simulator_writes_its_hulls_lags() -> None:
    """T = 2 pi tau from the scenario: the S-175's tau 4 s and 3 s (lagging at the encounter
    frequency, the estimator's default), the demo's one tau = 1 s at the wave frequency (its
    hull has no time constants of its own, so its config says lag_frequency = "wave")."""
    s175 = load_scenario(ROOT / "config" / "sim" / "s175_short_crested.toml")
    cfg = parse_config(gateway_config_text(s175, DEFAULT_RUN_DIR), "s175.toml", devices=False)
    assert s175.vessel.surge_time_const_s == 4.0 and s175.vessel.sway_time_const_s == 3.0
    assert cfg.gps_velocity.t_lon_s == pytest.approx(TWO_PI * 4.0, rel=1e-15)
    assert cfg.gps_velocity.t_lat_s == pytest.approx(TWO_PI * 3.0, rel=1e-15)
    assert cfg.gps_velocity.lag_frequency == "encounter"
    demo = demo_scenario()
    assert demo.vessel.surge_time_const_s is None and demo.vessel.horizontal_lag_s == 1.0
    cfg = parse_config(gateway_config_text(demo, DEFAULT_RUN_DIR), "demo.toml", devices=False)
    assert cfg.gps_velocity.t_lon_s == cfg.gps_velocity.t_lat_s == TWO_PI
    assert cfg.gps_velocity.lag_frequency == "wave"
