"""``gateway report`` on hostile input: an output it cannot write (a suffix matplotlib does not
know, no suffix, a directory, one of the inputs) is exit 2 with one line before anything is read;
values that are not finite numbers are left out and counted; a message the reader cannot decode
(a 400-digit integer) is reported, the rest drawn."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from mcap.writer import Writer

T0 = 1_765_000_000_000_000_000
PNG = b"\x89PNG\r\n\x1a\n"


@dataclass
class _Run:
    returncode: int
    stdout: str
    stderr: str


Gateway = Callable[..., _Run]


@pytest.fixture
def gateway(capsys: pytest.CaptureFixture[str]) -> Iterator[Gateway]:
    """The ``gateway`` command's entry point in this process; its root logger set-up undone."""
    from gateway.cli import main

    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level

    def run(*args: str) -> _Run:
        capsys.readouterr()
        rc = main(list(args))
        out = capsys.readouterr()
        return _Run(rc, out.out, out.err)

    yield run
    root.handlers[:] = handlers
    root.setLevel(level)


def _estimate(i: int, **fields: object) -> bytes:
    msg: dict[str, object] = {
        "hs_m": 2.0 + 0.01 * i, "tp_s": 11.0, "rel_dir_deg": 170.0, "steady": i > 3,
        "window_end_ns": T0 + i * 60 * 10**9,
        "omega_rad_s": [0.3 + 0.05 * k for k in range(20)],
        "spectrum_m2_s": [0.1 * k for k in range(20)]}
    msg.update(fields)
    return json.dumps(msg).encode()


def _recording(path: Path, extra: list[bytes]) -> Path:
    """20 estimates a minute apart on /waves/motion_rao, then ``extra`` (message bytes)."""
    bodies = [_estimate(i) for i in range(20)] + extra
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("gateway.WavesMotionRao", "jsonschema", b"{}")
        ch = w.register_channel("/waves/motion_rao", "json", sid, {})
        for i, body in enumerate(bodies):
            t = T0 + i * 60 * 10**9
            w.add_message(ch, t, body, t)
        w.finish()  # type: ignore[no-untyped-call]
    return path


def _one_line_exit_2(r: _Run, *words: str) -> None:
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    for w in words:
        assert w in r.stderr


def test_an_output_matplotlib_cannot_write_is_exit_2_before_anything_is_read(
        tmp_path: Path, gateway: Gateway) -> None:
    pytest.importorskip("matplotlib")
    missing = str(tmp_path / "missing.mcap")  # read first, it would be exit 1
    _one_line_exit_2(gateway("report", missing, "-o", str(tmp_path / "r.txt")),
                     "suffix .txt", ".png", ".pdf", ".svg")
    _one_line_exit_2(gateway("report", missing, "-o", str(tmp_path / "report")),
                     "no suffix", ".png")
    d = tmp_path / "figs"
    d.mkdir()
    for out in (str(d), str(d) + "/", str(tmp_path / "new") + "/"):
        _one_line_exit_2(gateway("report", missing, "-o", out), "is a directory")
    _one_line_exit_2(gateway("report", missing, "-o", str(tmp_path / "no" / "r.png")),
                     "does not exist")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs"]
    assert not any(d.iterdir())


def test_an_output_that_is_an_input_is_exit_2_and_the_input_survives(
        tmp_path: Path, gateway: Gateway) -> None:
    pytest.importorskip("matplotlib")
    rec = _recording(tmp_path / "rec.mcap", [])
    data = rec.read_bytes()
    link = tmp_path / "rec.png"  # a name with a suffix matplotlib writes
    link.symlink_to(rec)
    _one_line_exit_2(gateway("report", str(rec), "-o", str(link)), "is also an input")
    _one_line_exit_2(gateway("report", str(link), "-o", str(link)), "is also an input")
    assert rec.read_bytes() == data


def test_values_that_are_not_finite_numbers_are_skipped_and_counted(
        tmp_path: Path, gateway: Gateway) -> None:
    pytest.importorskip("matplotlib")
    extra = [_estimate(20, hs_m="abc"), _estimate(21, hs_m=[1]), _estimate(22, tp_s=True),
             _estimate(23).replace(b'"hs_m": 2.23', b'"hs_m": 1e400'),
             _estimate(24, spectrum_m2_s=["x"] * 20),
             # beyond the float range: the reader leaves the message out, and says so
             _estimate(25).replace(b'"hs_m": 2.25', b'"hs_m": ' + b"9" * 400)]
    assert b"1e400" in extra[3] and b"9" * 400 in extra[5]
    rec = _recording(tmp_path / "rec.mcap", extra)
    out = tmp_path / "r.png"
    r = gateway("report", str(rec), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes().startswith(PNG)
    assert r.stdout.strip() == f"wrote {out}"
    assert ("gateway report: skipped 24 values that are not a finite number (hs_m 3, "
            "spectrum_m2_s 20, tp_s 1)") in r.stderr
    assert "gateway report: damaged: rec.mcap: 1 undecodable messages left out" in r.stderr


def test_a_400_digit_integer_is_not_a_number() -> None:
    # The reader leaves such a message out; the report's own reading does not rely on it.
    from gateway.report import _num, _Values

    assert _num(10**400) != _num(10**400)  # NaN
    v = _Values()
    assert v(10**400, "hs_m") != v(10**400, "hs_m")
    assert v(None, "hs_m") != v(None, "hs_m")  # null is NaN as encoded: absent, not bad
    assert v.bad == {"hs_m": 2}
