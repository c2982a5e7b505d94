"""RAO tables: CSV validation and mirroring, interpolation, and the ShipX/WAMIT readers' conventions
checked on the long-wave limits of real files (heave -> -1, pitch / k -> -i cos beta, roll / k ->
+i sin beta times a dynamic factor)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from gateway.errors import ConfigError
from gateway.rao import (
    CSV_HEADER,
    DOFS,
    RaoTable,
    read_rao_csv,
    read_shipx_re1,
    read_wamit_4,
    write_rao_csv,
)
from tests.corpus import corpus_file

G = 9.81




# ---------------------------------------------------------------------------------------------
# CSV helpers
# ---------------------------------------------------------------------------------------------


def _rows(
    omegas: list[float],
    betas: list[float],
    value: Callable[[float, float], dict[str, complex]] | None = None,
) -> list[str]:
    """CSV rows of a simple analytic table: heave -1, pitch -i k cos b, roll i k sin b (deg/m)."""
    out = []
    for w in omegas:
        k = w * w / G
        for b in betas:
            c = math.cos(math.radians(b))
            s = math.sin(math.radians(b))
            vals = {
                "heave": complex(-1.0, 0.0),
                "roll": 1j * k * s * 180 / math.pi,
                "pitch": -1j * k * c * 180 / math.pi,
            }
            if value is not None:
                vals = value(w, b)
            for dof in DOFS:
                h = vals[dof]
                out.append(
                    f"{w},{b},{dof},{abs(h)!r},{math.degrees(math.atan2(h.imag, h.real))!r}"
                )
    return out


def _write(tmp_path: Path, lines: list[str], name: str = "rao.csv") -> Path:
    p = tmp_path / name
    p.write_text("\n".join([",".join(CSV_HEADER), *lines]) + "\n")
    return p


OMEGAS = [0.2, 0.5, 1.0]
HALF = [0.0, 45.0, 90.0, 135.0, 180.0]
FULL = [-180.0, -135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0]


# ---------------------------------------------------------------------------------------------
# CSV reading, mirroring, round trip
# ---------------------------------------------------------------------------------------------


def test_full_circle_csv_reads_values_exactly(tmp_path: Path) -> None:
    t = read_rao_csv(_write(tmp_path, _rows(OMEGAS, FULL)))
    assert list(t.beta_deg) == FULL
    assert list(t.omega_rad_s) == OMEGAS
    k = 0.5**2 / G
    j = FULL.index(90.0)
    assert t.heave[1, j] == pytest.approx(-1.0)
    assert t.roll[1, j] == pytest.approx(1j * k * 180 / math.pi)
    assert t.pitch[1, FULL.index(180.0)] == pytest.approx(1j * k * 180 / math.pi)


def test_half_circle_csv_is_mirrored(tmp_path: Path) -> None:
    def odd(w: float, b: float) -> dict[str, complex]:
        # distinct values per direction so that the mirror mapping is visible
        return {
            "heave": complex(1.0 + b / 100, 0.3),
            "roll": complex(0.2 + b / 50, -0.7) * (0.0 if b in (0.0, 180.0) else 1.0),
            "pitch": complex(-0.5, 1.0 + b / 90),
        }

    t = read_rao_csv(_write(tmp_path, _rows(OMEGAS, HALF, odd)))
    assert list(t.beta_deg) == FULL
    for b in (45.0, 90.0, 135.0):
        jp, jm = FULL.index(b), FULL.index(-b)
        np.testing.assert_allclose(t.heave[:, jm], t.heave[:, jp], rtol=1e-12)
        np.testing.assert_allclose(t.pitch[:, jm], t.pitch[:, jp], rtol=1e-12)
        # roll antisymmetric: same amplitude, phase + 180
        np.testing.assert_allclose(np.abs(t.roll[:, jm]), np.abs(t.roll[:, jp]), rtol=1e-12)
        dphase = np.angle(t.roll[:, jm] / t.roll[:, jp], deg=True)
        np.testing.assert_allclose(np.abs(dphase), 180.0, atol=1e-9)
    # -180 and 180 are one direction: identical in every dof
    for dof in DOFS:
        np.testing.assert_array_equal(t.table(dof)[:, 0], t.table(dof)[:, -1])
    assert "mirrored" in t.source


def test_csv_round_trip(tmp_path: Path) -> None:
    t = read_rao_csv(_write(tmp_path, _rows(OMEGAS, FULL)))
    out = tmp_path / "out.csv"
    write_rao_csv(t, out)
    assert out.read_text().splitlines()[0] == ",".join(CSV_HEADER)
    t2 = read_rao_csv(out)
    np.testing.assert_allclose(t2.omega_rad_s, t.omega_rad_s)
    np.testing.assert_allclose(t2.beta_deg, t.beta_deg)
    for dof in DOFS:
        np.testing.assert_allclose(t2.table(dof), t.table(dof), rtol=2e-6, atol=1e-12)


def test_row_order_comments_and_blank_lines_are_free(tmp_path: Path) -> None:
    lines = _rows(OMEGAS, FULL)[::-1]
    lines.insert(3, "# a comment")
    lines.insert(5, "")
    t = read_rao_csv(_write(tmp_path, lines))
    assert list(t.omega_rad_s) == OMEGAS


# ---------------------------------------------------------------------------------------------
# CSV validation: every problem is a ConfigError naming file, key and reason
# ---------------------------------------------------------------------------------------------


def _error(tmp_path: Path, lines: list[str], header: str | None = None) -> ConfigError:
    p = tmp_path / "bad.csv"
    head = ",".join(CSV_HEADER) if header is None else header
    p.write_text("\n".join([head, *lines]) + "\n")
    with pytest.raises(ConfigError) as ei:
        read_rao_csv(p)
    assert ei.value.file == str(p)
    return ei.value


def test_missing_dof(tmp_path: Path) -> None:
    lines = [r for r in _rows(OMEGAS, FULL) if ",pitch," not in r]
    e = _error(tmp_path, lines)
    assert e.key == "dof" and "pitch" in e.reason


def test_gap_in_grid(tmp_path: Path) -> None:
    lines = [r for r in _rows(OMEGAS, FULL) if not r.startswith("0.5,90.0,roll")]
    e = _error(tmp_path, lines)
    assert e.key == "grid"
    assert "roll" in e.reason and "omega_rad_s=0.5" in e.reason and "beta_deg=90" in e.reason


def test_grid_differing_between_dofs_is_a_gap(tmp_path: Path) -> None:
    lines = _rows(OMEGAS, FULL) + [r for r in _rows([2.0], FULL) if ",heave," in r]
    e = _error(tmp_path, lines)
    assert e.key == "grid" and "omega_rad_s=2" in e.reason


def test_duplicate_row(tmp_path: Path) -> None:
    lines = _rows(OMEGAS, FULL)
    lines.append(lines[4])
    e = _error(tmp_path, lines)
    assert e.key == f"line {len(lines) + 1}" and "duplicate" in e.reason and "line 6" in e.reason


def test_grid_values_equal_but_for_rounding(tmp_path: Path) -> None:
    lines = _rows(OMEGAS, FULL) + _rows([0.5000000000001], FULL)
    e = _error(tmp_path, lines)
    assert e.key == "omega_rad_s" and "rounding" in e.reason


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("0.3,0.0,heave,nan,0.0", "NaN"),
        ("0.3,0.0,heave,1.0,inf", "infinite"),
        ("0.3,0.0,heave,-1.0,0.0", "negative amplitude"),
        ("0.3,0.0,yaw,1.0,0.0", "unknown dof"),
        ("0.3,0.0,heave,1.0", "columns"),
        ("0.3,0.0,heave,one,0.0", "numbers"),
        ("0.0,0.0,heave,1.0,0.0", "omega_rad_s must be > 0"),
        ("-0.3,0.0,heave,1.0,0.0", "omega_rad_s must be > 0"),
        ("0.3,190.0,heave,1.0,0.0", "beta_deg must lie in [-180, 180]"),
    ],
)
def test_bad_row_names_its_line(tmp_path: Path, row: str, needle: str) -> None:
    lines = _rows(OMEGAS, FULL)
    lines.insert(7, row)
    e = _error(tmp_path, lines)
    assert e.key == "line 9"
    assert needle in e.reason


def test_bad_header(tmp_path: Path) -> None:
    e = _error(tmp_path, _rows(OMEGAS, FULL), header="omega,beta,dof,amp,phase")
    assert e.key == "line 1" and "header" in e.reason


def test_empty_file(tmp_path: Path) -> None:
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(ConfigError, match="empty file"):
        read_rao_csv(p)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as ei:
        read_rao_csv(tmp_path / "nope.csv")
    assert ei.value.key == "" and "cannot read" in ei.value.reason


def test_directions_not_covering_the_circle(tmp_path: Path) -> None:
    # 0..90 is a half-plane subset: mirrored to -90..90, which leaves 90..270 without data
    e = _error(tmp_path, _rows(OMEGAS, [0.0, 45.0, 90.0]))
    assert e.key == "beta_deg" and "cover" in e.reason


def test_single_grid_value_is_rejected(tmp_path: Path) -> None:
    e = _error(tmp_path, _rows([0.5], FULL))
    assert "omega_rad_s" in e.reason


# ---------------------------------------------------------------------------------------------
# Interpolation
# ---------------------------------------------------------------------------------------------


def _table(beta: list[float]) -> RaoTable:
    w = np.array([0.2, 0.4, 0.8])
    b = np.array(beta)
    heave = (w[:, None] + 0j) * (1 + b[None, :] / 1000)
    roll = 1j * w[:, None] ** 2 * np.sin(np.radians(b))[None, :] + 0.01 * b[None, :]
    pitch = -1j * w[:, None] ** 2 * np.cos(np.radians(b))[None, :]
    return RaoTable(w, b, heave, roll, pitch)


def test_interp_exact_at_nodes_and_linear_between() -> None:
    t = _table(FULL)
    for dof in DOFS:
        got = t.interp(dof, t.omega_rad_s[:, None], t.beta_deg[None, :])
        # every node but -180, which wraps to 180 (docs/interfaces.md: beta in (-180, 180])
        np.testing.assert_allclose(got[:, 1:], t.table(dof)[:, 1:], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(got[:, 0], t.table(dof)[:, -1], rtol=1e-14, atol=1e-15)
        # just above -180 the -180 column closes the interval
        near = t.interp(dof, t.omega_rad_s, -180.0 + 1e-9)
        np.testing.assert_allclose(near, t.table(dof)[:, 0], rtol=1e-9, atol=1e-12)
        # at_omega gives the closed-grid nodes that interp interpolates between
        np.testing.assert_allclose(t.at_omega(dof, t.omega_rad_s), t.table(dof), rtol=1e-14)
    mid = t.interp("heave", 0.3, 22.5)
    corners = t.heave[0:2, 4:6]  # omega 0.2, 0.4 x beta 0, 45
    assert mid == pytest.approx(corners.mean())


def test_interp_is_periodic_in_beta() -> None:
    t = _table(FULL)
    for dof in DOFS:
        np.testing.assert_allclose(
            t.interp(dof, 0.4, np.array([-170.0, 190.0, 550.0])),
            t.interp(dof, 0.4, -170.0) * np.ones(3),
            rtol=1e-14,
        )
    # a grid without -180 closes the circle across the last and first nodes
    t2 = _table([-135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0])
    v = t2.interp("roll", 0.4, -157.5)  # halfway between 180 and -135
    assert v == pytest.approx(0.5 * (t2.roll[1, -1] + t2.roll[1, 0]))


def test_interp_outside_the_frequency_range() -> None:
    t = _table(FULL)
    # below: heave held, rotations follow the slope ~ w^2
    assert t.interp("heave", 0.1, 90.0) == pytest.approx(t.interp("heave", 0.2, 90.0))
    assert t.interp("roll", 0.1, 90.0) == pytest.approx(0.25 * t.interp("roll", 0.2, 90.0))
    assert t.interp("pitch", 0.0, 180.0) == 0
    # above: zero
    for dof in DOFS:
        assert t.interp(dof, 5.0, 30.0) == 0
    with pytest.raises(ValueError):
        t.interp("heave", -1.0, 0.0)
    with pytest.raises(KeyError):
        t.interp("yaw", 0.5, 0.0)


def test_table_validation() -> None:
    w = np.array([0.2, 0.4])
    b = np.array(FULL)
    z = np.zeros((2, b.size), complex)
    with pytest.raises(ValueError, match="increasing"):
        RaoTable(w[::-1], b, z, z, z)
    with pytest.raises(ValueError, match="shape"):
        RaoTable(w, b, z[:, :-1], z, z)
    with pytest.raises(ValueError, match="cover"):
        RaoTable(w, np.array([0.0, 45.0, 90.0]), z[:, :3], z[:, :3], z[:, :3])
    t = RaoTable(w, b, z, z, z)
    with pytest.raises(ValueError):
        t.heave[0, 0] = 1.0  # read-only


# ---------------------------------------------------------------------------------------------
# ShipX / VERES .re1 (S-175, MSS toolbox): long-wave limits after conversion
# ---------------------------------------------------------------------------------------------


def _long_wave(t: RaoTable) -> tuple[float, dict[str, np.ndarray]]:
    w = float(t.omega_rad_s[0])
    k = w * w / G
    return k, {
        "heave": t.heave[0],
        "roll": t.roll[0] * math.pi / 180 / k,  # rad/m over k
        "pitch": t.pitch[0] * math.pi / 180 / k,
    }


def test_shipx_re1_long_wave_limits() -> None:
    t = read_shipx_re1(corpus_file("mss/s175.re1"))
    assert t.speed_m_s == 0.0
    assert t.beta_deg[0] == -180 and t.beta_deg[-1] == 180 and t.beta_deg.size == 37
    _, lw = _long_wave(t)
    b = t.beta_deg
    # heave -> -1 (z down): the ship rises with the crest
    np.testing.assert_allclose(lw["heave"], -1.0, atol=2e-3)
    # pitch / k -> -i cos(beta): +i at head sea (bow up on the wave's front)
    np.testing.assert_allclose(lw["pitch"], -1j * np.cos(np.radians(b)), atol=0.035)
    assert lw["pitch"][b == 180][0].imag == pytest.approx(1.0, abs=0.03)
    # roll / k -> +i sin(beta) x (dynamic factor > 0): positive for waves from port
    port = (b > 0) & (b < 180)
    stbd = (b < 0) & (b > -180)
    assert np.all(lw["roll"][port].imag > 0.1 * np.sin(np.radians(b[port])))
    assert np.all(lw["roll"][stbd].imag < 0)
    assert np.all(np.abs(lw["roll"].real) < 0.05)
    assert abs(lw["roll"][b == 0][0]) < 1e-3 and abs(lw["roll"][b == 180][0]) < 1e-3


def test_shipx_re1_speeds_and_errors(tmp_path: Path) -> None:
    path = corpus_file("mss/s175.re1")
    t4 = read_shipx_re1(path, speed_index=4)
    assert t4.speed_m_s > 0 and f"{t4.speed_m_s:g}" in t4.source
    # at speed the long-wave limits are the same
    _, lw = _long_wave(t4)
    np.testing.assert_allclose(lw["heave"], -1.0, atol=0.01)
    with pytest.raises(ConfigError) as ei:
        read_shipx_re1(path, speed_index=5)
    assert ei.value.key == "speed_index"
    truncated = tmp_path / "short.re1"
    truncated.write_text("\n".join(path.read_text().splitlines()[:500]) + "\n")
    with pytest.raises(ConfigError, match="file ends"):
        read_shipx_re1(truncated)


# ---------------------------------------------------------------------------------------------
# WAMIT .4 (FPSO, MSS toolbox): long-wave limits after conversion
# ---------------------------------------------------------------------------------------------


def test_wamit_4_long_wave_limits() -> None:
    t = read_wamit_4(corpus_file("mss/fpso.4"))
    assert t.beta_deg[0] == -180 and t.beta_deg[-1] == 180
    _, lw = _long_wave(t)
    b = t.beta_deg
    np.testing.assert_allclose(lw["heave"], -1.0, atol=1e-4)
    # WAMIT heading 180 (head) -> beta 180; 0 (following) -> 0; pitch / k -> -i cos(beta)
    np.testing.assert_allclose(lw["pitch"], -1j * np.cos(np.radians(b)), atol=5e-3)
    # WAMIT 90 = propagating to port = from starboard -> beta -90: roll / k -> +i sin(beta)
    np.testing.assert_allclose(lw["roll"], 1j * np.sin(np.radians(b)), atol=5e-3)


def test_wamit_4_ulen_scales_rotations_only() -> None:
    path = corpus_file("mss/fpso.4")
    t1 = read_wamit_4(path)
    t10 = read_wamit_4(path, ulen_m=10.0)
    np.testing.assert_allclose(t10.heave, t1.heave)
    np.testing.assert_allclose(t10.pitch, t1.pitch / 10)
    with pytest.raises(ConfigError):
        read_wamit_4(path, ulen_m=0.0)


def test_wamit_4_bad_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.4"
    p.write_text("  0.1E+02  0.0E+00  3  1.0 0.0 1.0\n")
    with pytest.raises(ConfigError) as ei:
        read_wamit_4(p)
    assert ei.value.key == "line 1"
