"""install.sh's config step: ``record.dir`` set by a TOML-aware edit (systemd/set_record_dir.py,
run as install.sh runs it), every other key and the comments left as they were; a config it cannot
edit safely is left alone with a message; an existing config is kept, and install.sh says so."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

SYSTEMD = Path(__file__).resolve().parents[2] / "systemd"
SCRIPT = SYSTEMD / "set_record_dir.py"
EXAMPLE = Path(__file__).resolve().parents[2] / "config" / "example.toml"
NEW = "/var/lib/gateway/recordings"


def _set(tmp_path: Path, text: str, value: str = NEW) -> tuple[int, str, str]:
    cfg = tmp_path / "gateway.toml"
    cfg.write_text(text)
    r = subprocess.run([sys.executable, str(SCRIPT), str(cfg), value], capture_output=True,
                       text=True, timeout=60)
    return r.returncode, cfg.read_text(), r.stderr


def test_the_example_config_gets_the_state_directory_and_nothing_else(tmp_path: Path) -> None:
    text = EXAMPLE.read_text()
    rc, out, err = _set(tmp_path, text)
    assert rc == 0, err
    before, after = tomllib.loads(text), tomllib.loads(out)
    assert after["record"]["dir"] == NEW
    after["record"]["dir"] = before["record"]["dir"]
    assert after == before
    # one line changed: the comments are all there
    diff = [(a, b) for a, b in zip(text.splitlines(), out.splitlines(), strict=True) if a != b]
    assert diff == [('dir = "../recordings"', f'dir = "{NEW}"')]


@pytest.mark.parametrize("text", [
    # spacing sed's ^dir = did not match; a sensor's own `dir`-like key sed would have rewritten
    '[[sensors]]\nname = "a"\ndir = "x"\n[record]\ndir="../rec"   # where\n',
    '[record]\nprefix = "gw"\n',                      # no dir: added to the table
    '[vessel]\nname = "x"\n',                         # no [record]: added
    'record.dir = "old"\n[vessel]\nname = "x"\n',     # a dotted key at the root
    '[ record ]\n"dir" = \'old\'\n[record.sub]\ndir = "keep"\n',
    'a = """\n[record]\ndir = "in a string"\n"""\n[record]\ndir = "old"\n',
])
def test_record_dir_is_set_whatever_the_toml_spelling(tmp_path: Path, text: str) -> None:
    rc, out, err = _set(tmp_path, text, 'C:\\odd "dir"')
    assert rc == 0, err
    before, after = tomllib.loads(text), tomllib.loads(out)
    assert after["record"]["dir"] == 'C:\\odd "dir"'
    before.setdefault("record", {})["dir"] = after["record"]["dir"]
    assert after == before


@pytest.mark.parametrize("text", ['record = { dir = "old" }\n', "not = [toml\n"])
def test_a_config_it_cannot_edit_safely_is_left_alone(tmp_path: Path, text: str) -> None:
    rc, out, err = _set(tmp_path, text)
    assert rc == 1 and out == text
    assert "record.dir" in err and "by hand" in err


def test_install_sh_uses_the_toml_edit_and_says_when_it_keeps_a_config() -> None:
    sh = (SYSTEMD / "install.sh").read_text()
    assert "sed " not in sh
    assert "set_record_dir.py" in sh
    assert "keeping the existing /etc/gateway/gateway.toml" in sh
    r = subprocess.run(["bash", "-n", str(SYSTEMD / "install.sh")], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0, r.stderr
