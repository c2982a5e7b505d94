"""The ``[sea_state]`` config table (issue 19): its keys are the fields of ``SeaStateParams``
(but ``motion_overlap``, the motion-RAO estimator's own overlap) plus ``enabled``; bad values are
exit 2 naming the key through ``gateway check-config``; and a table given to ``gateway replay``
of a short simulated recording changes ``/waves/sea_state`` as its keys say."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from gateway.config import describe, parse_config
from gateway.config.keys import SEA_STATE, SEA_STATE_DERIVED, Key, docs_table
from gateway.errors import ConfigError
from gateway.estimators.sea_state.params import SeaStateParams
from gateway.recording import iter_messages, read_file_metadata
from gateway.tomlcheck import number

ROOT = Path(__file__).resolve().parents[2]

BASE = """\
[[sensors]]
name = "gps"
driver = "nmea0183"
port = "/dev/ttyUSB0"

[record]
dir = "rec"
"""

NUMBERS = [k for k in SEA_STATE if k.kind in (int, float)]


def _parse(extra: str = "", base: str = BASE) -> Any:
    return parse_config(base + extra, "cfg.toml", base=Path("/nonexistent"))


def _err(extra: str, base: str = BASE) -> ConfigError:
    with pytest.raises(ConfigError) as ei:
        _parse(extra, base)
    return ei.value


def _gateway(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gateway.cli", *args], capture_output=True,
                          text=True, timeout=180, cwd=cwd)


# -- the keys -----------------------------------------------------------------------------------

def test_the_keys_are_the_user_fields_of_the_params_and_enabled() -> None:
    fields = [f for f in dataclasses.fields(SeaStateParams) if f.name not in SEA_STATE_DERIVED]
    assert sorted(SEA_STATE_DERIVED) == ["motion_overlap"]
    assert SEA_STATE[0].name == "enabled" and SEA_STATE[0].default is True
    rows = SEA_STATE[1:]
    assert [k.field for k in rows] == [f.name for f in fields]
    assert [k.default for k in rows] == [f.default for f in fields]
    assert {"max_age", "stall", "lag_sigma_rel", "disagree_sigmas", "hs_sigma_floor",
            "wp_sigma_floor", "dir_sigma_floor", "gamma", "omega_min", "omega_max",
            "n_omega"} <= {k.name for k in rows}
    for k in rows:
        assert not k.name.endswith(("_s", "_deg", "_m")), k.dotted  # no unit in a key
        assert k.doc and k.bound is not None, k.dotted
    assert "motion_overlap" not in {k.name for k in SEA_STATE}


def test_the_defaults_are_the_params_defaults() -> None:
    assert _parse().sea_state == SeaStateParams()
    assert _parse("[sea_state]\nenabled = true\n").sea_state == SeaStateParams()


def test_values_reach_the_params_as_floats() -> None:
    cfg = _parse("[sea_state]\nmax_age = 30\nstall = 20\nlag_sigma_rel = 0\nn_omega = 64\n"
                 "dir_sigma_floor = 5.5\n")
    assert cfg.sea_state == SeaStateParams(max_age_s=30.0, stall_s=20.0, lag_sigma_rel=0.0,
                                           n_omega=64, dir_sigma_floor_deg=5.5)
    assert isinstance(cfg.sea_state.max_age_s, float)
    assert isinstance(cfg.sea_state.n_omega, int)


def test_enabled_false_is_none_and_the_other_keys_are_still_checked() -> None:
    assert _parse("[sea_state]\nenabled = false\nmax_age = 5\n").sea_state is None
    e = _err("[sea_state]\nenabled = false\nmax_age = -5\n")
    assert e.key == "sea_state.max_age", str(e)


@pytest.mark.parametrize("k", NUMBERS, ids=lambda k: k.dotted)
def test_every_number_is_held_to_its_range(k: Key) -> None:
    b = k.bound
    assert b is not None
    outside: list[float] = ([int(b.lo) - 1, int(b.hi) + 1] if k.kind is int else
                            [b.lo if b.lo_open else math.nextafter(b.lo, -math.inf),
                             math.nextafter(b.hi, math.inf), -1.0, 1e300])
    for v in outside:
        e = _err(f"[sea_state]\n{k.name} = {v!r}\n")
        assert e.key == k.dotted, (v, str(e))
        assert f"(got {number(v)})" in e.reason, (v, str(e))
    if k.kind is float:
        for text in ("nan", "inf", "-inf"):
            e = _err(f"[sea_state]\n{k.name} = {text}\n")
            assert e.key == k.dotted and "\n" not in str(e), (text, str(e))
    for v in ([b.hi] if b.lo_open else [b.lo, b.hi]):
        try:  # the ends pass alone; together with the defaults they may still be refused, keyed
            _parse(f"[sea_state]\n{k.name} = {v!r}\n")
        except ConfigError as e:
            assert e.key.startswith("sea_state."), str(e)


@pytest.mark.parametrize(("extra", "key", "reason"), [
    ("omega_max = 0.1\n", "sea_state.omega_max", "omega_max must be finite and > omega_min"),
    ("omega_min = 3.0\n", "sea_state.omega_min", "> omega_min"),
    ("dir_sigma_max = 1\n", "sea_state.dir_sigma_max", "must not be below dir_sigma_floor"),
    ("dir_sigma_floor = 100\n", "sea_state.dir_sigma_floor", "must not be below dir_sigma_floor"),
    ("enabled = \"yes\"\n", "sea_state.enabled", "must be"),
    ("n_omega = 64.5\n", "sea_state.n_omega", "must be an integer"),
    ("max_age_s = 30\n", "sea_state.max_age_s", "unknown key"),
    ("motion_overlap = 0.5\n", "sea_state.motion_overlap", "unknown key"),
])
def test_values_the_fusion_rejects_together_name_the_key(extra: str, key: str,
                                                         reason: str) -> None:
    e = _err("[sea_state]\n" + extra)
    assert e.key == key, str(e)
    assert reason in e.reason, str(e)
    assert "\n" not in str(e)


def test_a_sea_state_that_is_no_table_is_an_error() -> None:
    with pytest.raises(ConfigError) as ei:
        parse_config("sea_state = 3\n" + BASE, "cfg.toml", base=Path("/nonexistent"))
    assert ei.value.key == "sea_state" and "must be a table" in ei.value.reason


def test_check_config_lists_what_a_config_sets() -> None:
    plain = describe(_parse())
    assert "sea_state" not in plain
    text = describe(_parse("[sea_state]\nmax_age = 30\ngamma = 1\n"))
    assert text == plain + "\nsea_state: max_age=30 s, gamma=1"
    off = describe(_parse("[sea_state]\nenabled = false\n"))
    assert off == plain + "\nsea_state: off (no /waves/sea_state)"


def test_the_docs_hold_the_rendered_table() -> None:
    text = (ROOT / "docs" / "interfaces.md").read_text(encoding="utf-8")
    assert "### `[sea_state]` (added)" in text
    assert docs_table("sea_state") in text, \
        "docs/interfaces.md: paste gateway.config.keys.docs_table('sea_state') into [sea_state]"


def test_the_example_configs_table_is_every_key_at_its_default(tmp_path: Path) -> None:
    """``config/example.toml``'s commented ``[sea_state]``, uncommented, is every key at its
    default (so the comment cannot drift from the table)."""
    text = (ROOT / "config" / "example.toml").read_text(encoding="utf-8")
    head, table = text.split("# [sea_state]\n")
    lines = [ln.removeprefix("# ") for ln in table.splitlines() if ln.startswith("# ")]
    assert sorted(ln.split(" = ")[0] for ln in lines) == sorted(k.name for k in SEA_STATE)
    p = tmp_path / "example.toml"
    p.write_text(head.replace('rao = "rao/', f'rao = "{ROOT}/config/rao/')
                 + "[sea_state]\n" + "\n".join(lines) + "\n")
    cfg = parse_config(p.read_text(), str(p), devices=False)
    assert cfg.sea_state == SeaStateParams()


# -- through the real commands ------------------------------------------------------------------

@pytest.mark.parametrize(("extra", "key"), [
    ("max_age = -1\n", "sea_state.max_age"),
    ("stall = nan\n", "sea_state.stall"),
    ("n_omega = 1000000000\n", "sea_state.n_omega"),
    ("omega_max = 0.1\n", "sea_state.omega_max"),
])
def test_check_config_exits_2_naming_the_key(tmp_path: Path, extra: str, key: str) -> None:
    p = tmp_path / "g.toml"
    p.write_text(BASE + "[sea_state]\n" + extra)
    r = _gateway("check-config", "-c", str(p))
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.count("\n") == 1 and key in r.stderr and "Traceback" not in r.stderr


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The demo simulated offline for 300 s and replayed with its own config but one FFT
    segment for the GPS-velocity estimator (the paper's; its default three would need 512 s):
    both estimators publish, the GPS-velocity estimate once (at 70 s), fused again at 80 and
    90 s while it is newest."""
    tmp = tmp_path_factory.mktemp("sea_state_keys")
    rec, out = tmp / "sim.mcap", tmp / "base.mcap"
    r = _gateway("simulate", "--offline", str(rec), "--duration", "300", cwd=tmp)
    assert r.returncode == 0, r.stderr
    text = read_file_metadata(rec)["gateway.config"]["toml"]
    assert text.count("[gps_velocity]\n") == 1
    text = text.replace("[gps_velocity]\n", "[gps_velocity]\nn_avg = 1\n")
    cfg = tmp / "base.toml"
    cfg.write_text(text)
    r = _gateway("replay", str(rec), "--fast", "-o", str(out), "-c", str(cfg), cwd=tmp)
    assert r.returncode == 0, r.stderr
    return {"tmp": tmp, "rec": rec, "text": text, "base": _waves(out)}


def _waves(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    out: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    for m in iter_messages(path, lambda t: t.startswith("/waves/")):
        out.setdefault(m.topic, []).append((m.log_time_ns, m.message))
    return out


def _replay(sim: dict[str, Any], name: str, table: str) -> dict[str, list[Any]]:
    cfg = sim["tmp"] / f"{name}.toml"
    cfg.write_text(sim["text"] + "\n[sea_state]\n" + table)
    out = sim["tmp"] / f"{name}.mcap"
    r = _gateway("replay", str(sim["rec"]), "--fast", "-o", str(out), "-c", str(cfg),
                 cwd=sim["tmp"])
    assert r.returncode == 0, r.stderr
    return _waves(out)


def _aged(states: list[tuple[int, dict[str, Any]]]) -> list[int]:
    """The times of the sea states that fused a GPS-velocity estimate older than themselves."""
    return [t for t, m in states
            if "gps_velocity" in m["inputs"] and m["inputs"]["gps_velocity"]["window_end_ns"] < t]


@pytest.mark.timeout(180)
def test_enabled_false_publishes_no_sea_state_and_leaves_the_estimators(
        sim: dict[str, Any]) -> None:
    base = sim["base"]
    assert len(base["/waves/sea_state"]) >= 5
    off = _replay(sim, "off", "enabled = false\n")
    assert "/waves/sea_state" not in off and "/waves/lag_calibration" not in off
    for topic in ("/waves/motion_rao", "/waves/gps_velocity"):
        assert off[topic] == base[topic], topic


@pytest.mark.timeout(180)
def test_a_smaller_max_age_drops_the_older_source(sim: dict[str, Any]) -> None:
    base = sim["base"]["/waves/sea_state"]
    aged = _aged(base)
    assert aged, "no sea state fused an older GPS-velocity estimate: nothing to drop"
    short = _replay(sim, "short", "max_age = 5\n")["/waves/sea_state"]
    assert [t for t, _ in short] == [t for t, _ in base]  # the same times, fewer sources
    assert _aged(short) == []
    by_t = dict(short)
    for t in aged:
        assert by_t[t]["sources"] == ["motion_rao"], t
    # the others (the two estimates of the same time) as before
    assert [m for t, m in short if t not in aged] == [m for t, m in base if t not in aged]


@pytest.mark.timeout(180)
def test_the_sigma_floor_and_the_jonswap_grid_reach_the_fusion(sim: dict[str, Any]) -> None:
    """An Hs sigma floor of 10 m is above both sources' own sigmas: both get it, and the fused
    Hs is their plain mean with sigma 10 / sqrt 2."""
    got = _replay(sim, "floor", "hs_sigma_floor = 10\n")["/waves/sea_state"]
    both = [m for _, m in got if len(m["sources"]) == 2]
    assert both
    for m in both:
        ins = m["inputs"]
        assert [ins[s]["sigma_hs_m"] for s in m["sources"]] == [10.0, 10.0]
        assert m["weights"]["hs"] == {"motion_rao": 0.5, "gps_velocity": 0.5}
        assert m["hs_m"] == pytest.approx(sum(ins[s]["hs_m"] for s in ins) / 2, rel=1e-12)
        assert m["sigma_hs_m"] == pytest.approx(10.0 / math.sqrt(2.0))


def test_enabled_false_with_auto_lags_is_an_error(sim: dict[str, Any]) -> None:
    kept = [ln for ln in sim["text"].splitlines() if not ln.startswith("t_lon =")]
    text = "\n".join(kept).replace("[vessel]\n", '[vessel]\nt_lon = "auto"\n', 1) + "\n"
    assert parse_config(text, "cfg.toml", devices=False).vessel.t_lon_auto
    with pytest.raises(ConfigError) as ei:
        parse_config(text + "\n[sea_state]\nenabled = false\n", "cfg.toml", devices=False)
    assert ei.value.key == "sea_state.enabled" and "vessel.t_lon" in ei.value.reason
