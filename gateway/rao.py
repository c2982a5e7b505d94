"""Motion transfer functions (RAOs): the table, its interpolation, and readers for three formats.

A :class:`RaoTable` holds complex heave, roll and pitch transfer functions at the vessel reference
point on a grid of wave frequency ``omega_rad_s`` and relative wave direction ``beta_deg``, in the
gateway's one convention (``docs/interfaces.md``):

* body frame x forward, y starboard, z down; heave positive down (m/m), roll positive starboard down
  and pitch positive bow up (deg/m);
* ``beta = Theta - heading`` wrapped to (-180, 180]: 180 head sea, 0 following sea, (0, 180) waves
  from port (Brodtkorb et al. 2018, Fig. 1);
* time factor exp(+i w t): for a wave elevation ``zeta(t) = Re{A exp(i w t)}`` at the reference
  point the response is ``Re{H(w, beta) A exp(i w t)}``.

In that convention the long-wave limits of a freely floating hull are (the hull follows the surface;
``k = w**2 / g``, elevation ``zeta = Re{A exp(i(w t - k (x cos beta + y sin beta)))}``):

* heave -> -1 (z down: the ship rises with the crest);
* pitch -> -i k cos(beta) rad/m (bow up = d zeta / d x), i.e. +i k in head seas;
* roll -> +i k sin(beta) rad/m (starboard down = -d zeta / d y), i.e. +i k for waves from port.

Readers
-------
:func:`read_rao_csv` / :func:`write_rao_csv`
    The gateway's CSV (``docs/interfaces.md``), validated with :class:`gateway.errors.ConfigError`.
:func:`read_shipx_re1`
    ShipX/VERES ``.re1`` motion transfer functions: time factor exp(-i w t), z up, pitch positive
    bow down, heading 0 = head sea and 90 = waves from port, rotations in rad/m
    (``corpus/README.md``, checked on the long-wave limits of the S-175 file). Converted by
    conjugating, negating heave and pitch, ``beta = 180 - heading`` and rad -> deg.
:func:`read_wamit_4`
    WAMIT ``.4`` motion RAOs (WAMIT User Manual, ch. 4 "Output", nondimensionalisation of the
    motions: translations by A, rotations by A/L with L = ULEN). WAMIT's body axes are x forward,
    y port, z up; its time factor is exp(+i w t); its wave heading is the propagation direction
    measured counter-clockwise (towards port) from +x, so 0 = following sea and 90 = waves
    travelling to port, i.e. coming *from starboard*. Hence ``beta = -beta_WAMIT``, heave and pitch
    negated, roll kept, no conjugation.

Every reader reads lines with a length limit and bounds what a file may hold
(:data:`MAX_LINE_CHARS`, :data:`MAX_FILE_CHARS`, :data:`MAX_POINTS` values per dof,
:data:`MAX_GRID_VALUES` distinct frequencies and directions), checks every number it uses (finite,
counts and mode numbers integers in range) and reports any problem as one
:class:`gateway.errors.ConfigError` naming the file and, where there is one, the line.

References
----------
.. [1] A. H. Brodtkorb, D. Nielsen, A. J. Sørensen, "Sea state estimation using vessel response in
   dynamic positioning", Applied Ocean Research 70 (2018) 76-86.
.. [2] WAMIT, Inc., "WAMIT User Manual", version 7, section 4 (output files, ``.4`` = RAOs).
.. [3] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed., Wiley
   2021, ch. 10 (RAO conventions of ShipX/VERES and WAMIT as read by the MSS toolbox).
"""

from __future__ import annotations

import cmath
import csv
import math
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gateway.errors import ConfigError

__all__ = [
    "CSV_HEADER",
    "DOFS",
    "RaoTable",
    "read_rao_csv",
    "read_shipx_re1",
    "read_wamit_4",
    "wrap_beta",
    "write_rao_csv",
]

DOFS: tuple[str, ...] = ("heave", "roll", "pitch")
"""The degrees of freedom a table holds, in CSV order."""

CSV_HEADER: tuple[str, ...] = ("omega_rad_s", "beta_deg", "dof", "amplitude", "phase_deg")
"""The CSV columns, in order (``docs/interfaces.md``)."""

_ROTATIONS = frozenset({"roll", "pitch"})
# Two grid values closer than this (relative to the grid's span) are a duplicate typed twice with a
# rounding difference, not a real grid step.
_GRID_TOL = 1e-9

# Limits on what a file may hold, far above any real table (the S-175 file has 36 x 37, the FPSO
# 68 x 37 points), so that a hostile or broken file ends in a ConfigError with bounded memory and
# time instead of an n_omega x n_beta structure of whatever size it implies.
MAX_GRID_VALUES = 2_000
"""Distinct frequencies, and distinct directions, a table may have."""
MAX_POINTS = 200_000
"""(omega, beta) values a file may give per dof."""
MAX_LINE_CHARS = 65_536
"""Characters per line (read with this limit, so a file without line ends costs no more)."""
MAX_FILE_CHARS = 256 * 1024 * 1024
"""Characters per file."""
# Gap points named in the message when a dof lacks part of the grid.
_GAP_EXAMPLES = 3

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def wrap_beta(beta_deg: ArrayLike, start: float = -180.0) -> NDArray[np.float64]:
    """Wrap directions into ``(start, start + 360]``: (-180, 180] by default
    (``docs/interfaces.md``)."""
    b = np.asarray(beta_deg, dtype=np.float64)
    return np.asarray(start + 360.0 - np.mod(start + 360.0 - b, 360.0), dtype=np.float64)


def _wrap180(deg: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles to (-180, 180]."""
    w = np.mod(deg + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)


@dataclass(frozen=True, eq=False)
class RaoTable:
    """Complex heave, roll and pitch transfer functions on an (omega, beta) grid.

    Parameters
    ----------
    omega_rad_s : array_like, shape (n_omega,)
        Wave frequencies, strictly increasing, > 0.
    beta_deg : array_like, shape (n_beta,)
        Relative wave directions in [-180, 180], strictly increasing, covering the circle: the
        wrap-around gap ``beta[0] + 360 - beta[-1]`` may not exceed the largest grid step (so a
        grid -180..180 or -170..180 is accepted, 0..90 is not).
    heave, roll, pitch : array_like of complex, shape (n_omega, n_beta)
        Heave in m/m (positive down), roll and pitch in deg/m (starboard down, bow up), phases for
        the time factor exp(+i w t) with the elevation referred to the reference point.
    source : str
        Where the table came from (file, speed), for messages and metadata.
    speed_m_s : float
        Forward speed the transfer functions were computed for.

    Raises
    ------
    ValueError
        If a grid is not 1-D strictly increasing, out of range, or a table has the wrong shape or
        non-finite values. (The file readers turn every such problem into a ConfigError first.)

    Notes
    -----
    The arrays are stored read-only. Equality is identity (``eq=False``): compare the arrays.
    """

    omega_rad_s: FloatArray
    beta_deg: FloatArray
    heave: ComplexArray
    roll: ComplexArray
    pitch: ComplexArray
    source: str = ""
    speed_m_s: float = 0.0
    _beta_ext: FloatArray = field(init=False, repr=False)
    _beta_idx: NDArray[np.intp] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        omega = np.array(self.omega_rad_s, dtype=np.float64)
        beta = np.array(self.beta_deg, dtype=np.float64)
        for name, g in (("omega_rad_s", omega), ("beta_deg", beta)):
            if g.ndim != 1 or g.size < 2:
                raise ValueError(f"{name} must be 1-D with at least 2 values")
            if not np.all(np.isfinite(g)):
                raise ValueError(f"{name} has non-finite values")
            if not np.all(np.diff(g) > 0):
                raise ValueError(f"{name} must be strictly increasing")
        if omega[0] <= 0:
            raise ValueError("omega_rad_s must be > 0")
        if beta[0] < -180.0 or beta[-1] > 180.0:
            raise ValueError("beta_deg must lie in [-180, 180]")
        wrap_gap = beta[0] + 360.0 - beta[-1]
        if wrap_gap > float(np.max(np.diff(beta))) + 1e-9:
            raise ValueError(
                f"beta_deg {beta[0]:g}..{beta[-1]:g} does not cover the circle "
                f"(no data over {wrap_gap:g} deg between {beta[-1]:g} and {beta[0] + 360:g})"
            )
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "beta_deg", beta)
        for dof in DOFS:
            a = np.array(getattr(self, dof), dtype=np.complex128)
            if a.shape != (omega.size, beta.size):
                raise ValueError(f"{dof} has shape {a.shape}, expected {(omega.size, beta.size)}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{dof} has non-finite values")
            a.flags.writeable = False
            object.__setattr__(self, dof, a)
        omega.flags.writeable = False
        beta.flags.writeable = False
        # Periodic extension in beta: append beta[0] + 360 (same direction as beta[0]) unless the
        # grid already holds both ends of the circle.
        if wrap_gap <= 1e-9:
            ext, idx = beta.copy(), np.arange(beta.size)
            ext.flags.writeable = False
        else:
            ext = np.append(beta, beta[0] + 360.0)
            idx = np.append(np.arange(beta.size), 0)
            ext.flags.writeable = False
        object.__setattr__(self, "_beta_ext", ext)
        object.__setattr__(self, "_beta_idx", idx)

    @property
    def beta_closed_deg(self) -> FloatArray:
        """The beta grid closed around the circle: ``beta_deg`` with ``beta[0] + 360`` appended
        unless both ends of the circle are already there. Interpolating linearly between these
        nodes (evaluated with :meth:`interp`) is exactly what :meth:`interp` does in beta."""
        return self._beta_ext

    def at_omega(self, dof: str, omega: ArrayLike) -> ComplexArray:
        """One dof interpolated in frequency only, at the nodes of :attr:`beta_closed_deg`.

        Parameters
        ----------
        dof : {'heave', 'roll', 'pitch'}
        omega : array_like, shape (n,)
            Wave frequencies, rad/s, >= 0 (same extrapolation as :meth:`interp`).

        Returns
        -------
        ndarray of complex128, shape (n, beta_closed_deg.size)
            Linear interpolation in beta between these columns is exactly :meth:`interp`.
        """
        tab = self.table(dof)
        w = np.atleast_1d(np.asarray(omega, dtype=np.float64))
        i, fw = self._omega_weights(w)
        vals = (1.0 - fw)[:, None] * tab[i] + fw[:, None] * tab[i + 1]
        vals = self._extrapolate(dof, w[:, None], vals)
        return np.asarray(vals[:, self._beta_idx], dtype=np.complex128)

    def _omega_weights(self, w: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        if np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ValueError("omega must be finite and >= 0")
        wg = self.omega_rad_s
        wc = np.clip(w, wg[0], wg[-1])
        i = np.clip(np.searchsorted(wg, wc, side="right") - 1, 0, wg.size - 2)
        return i, (wc - wg[i]) / (wg[i + 1] - wg[i])

    def _extrapolate(self, dof: str, w: FloatArray, vals: ComplexArray) -> ComplexArray:
        """Outside the frequency range: long-wave limits below, zero above (see interp)."""
        wg = self.omega_rad_s
        if dof in _ROTATIONS:
            vals = np.where(w < wg[0], vals * (w / wg[0]) ** 2, vals)
        return np.asarray(np.where(w > wg[-1], 0.0, vals), dtype=np.complex128)

    def table(self, dof: str) -> ComplexArray:
        """The (n_omega, n_beta) complex array of one dof ('heave', 'roll' or 'pitch')."""
        if dof not in DOFS:
            raise KeyError(f"unknown dof {dof!r}; expected one of {', '.join(DOFS)}")
        arr: ComplexArray = getattr(self, dof)
        return arr

    def interp(self, dof: str, omega: ArrayLike, beta: ArrayLike) -> ComplexArray:
        """Interpolate one transfer function at wave frequencies and relative directions.

        Parameters
        ----------
        dof : {'heave', 'roll', 'pitch'}
        omega : array_like
            Wave frequency, rad/s, >= 0.
        beta : array_like
            Relative wave direction, degrees, any value (wrapped periodically).
            ``omega`` and ``beta`` broadcast against each other.

        Returns
        -------
        ndarray of complex128
            The transfer function (heave m/m, roll/pitch deg/m) in the broadcast shape.

        Notes
        -----
        Bilinear in (omega, beta) on the real and imaginary parts, periodic in beta (the segment
        from the last grid direction to the first + 360 closes the circle). Directions are
        wrapped into ``(beta[0], beta[0] + 360]``, i.e. (-180, 180] for the usual grid, as
        ``docs/interfaces.md`` wraps them: if a grid holds both -180 and 180 (one direction) with
        different values, the 180 column is the value at 180 and the -180 column only closes
        the interval (-180, -170]. Outside the frequency range:

        * below ``omega[0]`` the long-wave limits: heave is held at its value at ``omega[0]`` (it
          tends to a constant, -1), roll and pitch are scaled by ``(omega / omega[0])**2`` because
          they follow the wave slope, proportional to ``k = omega**2 / g``;
        * above ``omega[-1]`` zero: waves much shorter than the hull average out over it.
        """
        tab = self.table(dof)
        w_in, b_in = np.broadcast_arrays(
            np.asarray(omega, dtype=np.float64), np.asarray(beta, dtype=np.float64)
        )
        i, fw = self._omega_weights(w_in)
        ext = self._beta_ext
        b = wrap_beta(b_in, float(ext[0]))
        j = np.clip(np.searchsorted(ext, b, side="right") - 1, 0, ext.size - 2)
        fb = (b - ext[j]) / (ext[j + 1] - ext[j])
        j0, j1 = self._beta_idx[j], self._beta_idx[j + 1]
        out = (1.0 - fw) * ((1.0 - fb) * tab[i, j0] + fb * tab[i, j1]) + fw * (
            (1.0 - fb) * tab[i + 1, j0] + fb * tab[i + 1, j1]
        )
        out = self._extrapolate(dof, w_in, out)
        return np.asarray(out, dtype=np.complex128)


# ---------------------------------------------------------------------------------------------
# Building a table from scattered (omega, beta) -> value maps, with mirroring
# ---------------------------------------------------------------------------------------------


def _check_grid(file: str, key: str, values: Iterable[float]) -> FloatArray:
    """Sorted unique grid values; ConfigError when there are too many or two are distinct only by
    rounding."""
    distinct = set(values)
    if len(distinct) > MAX_GRID_VALUES:
        raise ConfigError(file, key, f"{len(distinct)} distinct values; a table may have at most "
                                     f"{MAX_GRID_VALUES} (a scattered, not a gridded, file?)")
    g = np.array(sorted(distinct), dtype=np.float64)
    if g.size >= 2:
        span = g[-1] - g[0]
        d = np.diff(g)
        bad = np.nonzero(d <= _GRID_TOL * max(span, 1.0))[0]
        if bad.size:
            a, b = g[bad[0]], g[bad[0] + 1]
            raise ConfigError(
                file,
                key,
                f"grid values {a!r} and {b!r} differ only by rounding: duplicate or non-monotone "
                "grid",
            )
    return g


def _mirror(
    beta: FloatArray, data: dict[str, ComplexArray]
) -> tuple[FloatArray, dict[str, ComplexArray], bool]:
    """Mirror a half-circle table (all beta in [0, 180] or all in [-180, 0]) to the full circle.

    Port/starboard symmetry: heave and pitch are even in beta, roll is odd (same amplitude, phase
    + 180). Beta = +-180 is one direction, so both ends carry the same values (periodicity wins
    over antisymmetry there; for a symmetric hull roll is zero at 0 and 180 anyway). A grid with
    directions on both sides is returned unchanged.
    """
    inner = beta[(beta != 0.0) & (np.abs(beta) != 180.0)]
    if inner.size == 0 or not (np.all(inner > 0) or np.all(inner < 0)):
        return beta, data, False
    side = 1.0 if inner[0] > 0 else -1.0
    cols: list[int] = []
    canon: list[float] = []
    for c, b in enumerate(beta):
        if abs(b) == 180.0:
            if any(abs(x) == 180.0 for x in canon):
                continue  # -180 and 180 both given: one direction, keep the first
            b = side * 180.0
        cols.append(c)
        canon.append(float(b))
    new_beta = list(canon)
    new_cols = list(cols)
    roll_sign = [1.0] * len(cols)
    for b, c in zip(canon, cols, strict=True):
        if b != 0.0:
            new_beta.append(-b)
            new_cols.append(c)
            roll_sign.append(1.0 if abs(b) == 180.0 else -1.0)
    order = np.argsort(new_beta)
    idx = np.asarray(new_cols)[order]
    out = {dof: v[:, idx] for dof, v in data.items()}
    out["roll"] = out["roll"] * np.asarray(roll_sign)[order]
    return np.asarray(new_beta, dtype=np.float64)[order], out, True


def _gap_message(dof: str, cells: Mapping[tuple[float, float], complex], omega: FloatArray,
                 beta: FloatArray, n_missing: int) -> str:
    """The first few (omega, beta) points ``dof`` lacks, in grid order, and how many more."""
    by_omega: dict[float, set[float]] = {}
    for w, b in cells:
        by_omega.setdefault(w, set()).add(b)
    holes: list[tuple[float, float]] = []
    for w in omega.tolist():
        have = by_omega.get(w, set())
        if len(have) == beta.size:
            continue
        holes.extend((w, b) for b in beta.tolist() if b not in have)
        if len(holes) >= _GAP_EXAMPLES:
            break
    holes = holes[:_GAP_EXAMPLES]
    where = "; ".join(f"omega_rad_s={w:g}, beta_deg={b:g}" for w, b in holes)
    more = f" and {n_missing - len(holes)} more points" if n_missing > len(holes) else ""
    return (f"{dof} has no value at {where}{more}: every dof needs every (omega, beta) of the "
            f"grid ({omega.size} x {beta.size})")


def _assemble(
    file: str,
    rows: Mapping[str, Mapping[tuple[float, float], complex]],
    *,
    source: str,
    speed_m_s: float = 0.0,
) -> RaoTable:
    """Check a scattered table for missing dofs and gaps, mirror if half, build the RaoTable."""
    for dof in DOFS:
        if not rows.get(dof):
            raise ConfigError(file, "dof", f"no rows for dof {dof!r} (need {', '.join(DOFS)})")
    omega = _check_grid(file, "omega_rad_s", (w for d in DOFS for (w, _b) in rows[d]))
    beta = _check_grid(file, "beta_deg", (b for d in DOFS for (_w, b) in rows[d]))
    data: dict[str, ComplexArray] = {}
    for dof in DOFS:
        cells = rows[dof]
        # Every key is on the grid (the grid is the union of the keys), so the holes are counted
        # without listing them: a scattered file would have n_omega x n_beta of them.
        n_missing = omega.size * beta.size - len(cells)
        if n_missing:
            raise ConfigError(file, "grid", _gap_message(dof, cells, omega, beta, n_missing))
        data[dof] = np.array(
            [[cells[(w, b)] for b in beta] for w in omega], dtype=np.complex128
        )
    beta, data, mirrored = _mirror(beta, data)
    if mirrored:
        source += " (mirrored to the full circle)"
    try:
        return RaoTable(omega, beta, data["heave"], data["roll"], data["pitch"], source, speed_m_s)
    except ValueError as e:
        raise ConfigError(file, "beta_deg" if "beta" in str(e) else "grid", str(e)) from None


# ---------------------------------------------------------------------------------------------
# Reading lines with bounds
# ---------------------------------------------------------------------------------------------


def _read_lines(file: str, encoding: str, what: str) -> Iterator[tuple[int, str]]:
    """(line number, line without its end) of a text file, each line and the file bounded.

    Universal newlines (``\\r\\n``, ``\\n`` and ``\\r`` alike, the stdlib's text mode), each
    line read with a limit of :data:`MAX_LINE_CHARS`. ConfigError naming the line when it is
    longer, when the file exceeds :data:`MAX_FILE_CHARS`, or when it cannot be read or decoded.
    """
    try:
        fh = open(file, encoding=encoding, newline=None)  # noqa: SIM115 (closed below)
    except OSError as e:
        raise ConfigError(file, "", f"cannot read {what}: {e}") from None
    with fh:
        lineno = total = 0
        while True:
            try:
                line = fh.readline(MAX_LINE_CHARS + 1)
            except (OSError, UnicodeDecodeError) as e:
                raise ConfigError(file, f"line {lineno + 1}", f"cannot read {what}: {e}") from None
            if not line:
                return
            lineno += 1
            total += len(line)
            if len(line) > MAX_LINE_CHARS:
                raise ConfigError(file, f"line {lineno}",
                                  f"line longer than {MAX_LINE_CHARS} characters")
            if total > MAX_FILE_CHARS:
                raise ConfigError(file, f"line {lineno}",
                                  f"file longer than {MAX_FILE_CHARS} characters")
            yield lineno, line.removesuffix("\n")


def _finite(file: str, lineno: int, v: complex) -> complex:
    """``v``, or ConfigError naming the line when the unit conversion overflowed it."""
    if not cmath.isfinite(v):
        raise ConfigError(file, f"line {lineno}", "value too large (infinite after conversion)")
    return v


def _room(file: str, lineno: int, cells: Mapping[tuple[float, float], complex], dof: str) -> None:
    """ConfigError before a dof gets more values than :data:`MAX_POINTS`."""
    if len(cells) >= MAX_POINTS:
        raise ConfigError(file, f"line {lineno}",
                          f"more than {MAX_POINTS} (omega, beta) values for {dof}")


# ---------------------------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------------------------


def read_rao_csv(path: str | Path) -> RaoTable:
    """Read an RAO file in the gateway's CSV format (``docs/interfaces.md``).

    Parameters
    ----------
    path : str or Path
        The CSV: header ``omega_rad_s,beta_deg,dof,amplitude,phase_deg``, then one row per
        (omega, beta, dof). Row order is free (the grid is the sorted set of values); blank lines
        and lines starting with ``#`` are skipped. A file whose directions all lie in 0..180 (or
        all in -180..0) is mirrored for a port/starboard symmetric hull: heave and pitch
        symmetric, roll antisymmetric (same amplitude, phase + 180).

    Returns
    -------
    RaoTable

    Raises
    ------
    gateway.errors.ConfigError
        With ``key`` ``"line N"`` for a bad row (wrong column count, unparsable or non-finite
        number, omega <= 0, beta outside [-180, 180], unknown dof, negative amplitude, duplicate of
        an earlier row, bad CSV quoting, a line too long, too many values), ``"dof"`` when a dof
        is absent, ``"grid"`` when a dof lacks (omega, beta) combinations of the grid (the first
        few named, the rest counted), ``"omega_rad_s"``/``"beta_deg"`` for grid values equal but
        for rounding, more than :data:`MAX_GRID_VALUES` of them, or directions that do not cover
        the circle, ``""`` when the file cannot be opened.

    Notes
    -----
    A row is one line: a quoted field may not run on into the next line.
    """
    file = str(path)
    rows: dict[str, dict[tuple[float, float], complex]] = {d: {} for d in DOFS}
    first_line: dict[str, dict[tuple[float, float], int]] = {d: {} for d in DOFS}
    header_seen = False
    for lineno, line in _read_lines(file, "utf-8-sig", "RAO file"):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        # One line is one row: a quoted field may not run on into the next lines (a stray quote
        # would otherwise swallow the rest of the file into one field).
        try:
            rec = next(csv.reader([line], strict=True), [])
        except csv.Error as e:
            raise ConfigError(file, f"line {lineno}", f"bad CSV quoting: {e}") from None
        if not rec or not "".join(rec).strip() or rec[0].lstrip().startswith("#"):
            continue
        key = f"line {lineno}"
        cols = [c.strip() for c in rec]
        if not header_seen:
            if tuple(c.lower() for c in cols) != CSV_HEADER:
                raise ConfigError(file, key, f"expected the header {','.join(CSV_HEADER)}")
            header_seen = True
            continue
        if len(cols) != len(CSV_HEADER):
            raise ConfigError(file, key, f"expected {len(CSV_HEADER)} columns, got {len(cols)}")
        try:
            w, b, amp, ph = (float(cols[i]) for i in (0, 1, 3, 4))
        except ValueError:
            msg = "omega, beta, amplitude and phase must be numbers"
            raise ConfigError(file, key, msg) from None
        if not all(math.isfinite(v) for v in (w, b, amp, ph)):
            raise ConfigError(file, key, "NaN or infinite value")
        dof = cols[2].lower()
        if dof not in rows:
            raise ConfigError(file, key, f"unknown dof {cols[2]!r}; expected {', '.join(DOFS)}")
        if w <= 0:
            raise ConfigError(file, key, f"omega_rad_s must be > 0, got {w:g}")
        if not -180.0 <= b <= 180.0:
            raise ConfigError(file, key, f"beta_deg must lie in [-180, 180], got {b:g}")
        if amp < 0:
            raise ConfigError(file, key, f"negative amplitude {amp:g} (put the sign in the phase)")
        if (w, b) in first_line[dof]:
            raise ConfigError(
                file,
                key,
                f"duplicate row for {dof} at omega_rad_s={w:g}, beta_deg={b:g} "
                f"(first at line {first_line[dof][(w, b)]})",
            )
        _room(file, lineno, rows[dof], dof)
        first_line[dof][(w, b)] = lineno
        rows[dof][(w, b)] = _finite(
            file, lineno, amp * complex(math.cos(math.radians(ph)), math.sin(math.radians(ph))))
    if not header_seen:
        raise ConfigError(file, "line 1", f"empty file; expected the header {','.join(CSV_HEADER)}")
    return _assemble(file, rows, source=file)


def write_rao_csv(table: RaoTable, path: str | Path) -> None:
    """Write a table in the gateway's CSV format, the whole (omega, beta) grid, every dof.

    Parameters
    ----------
    table : RaoTable
    path : str or Path

    Notes
    -----
    Amplitudes carry 7 significant digits and phases 1e-4 deg, so a round trip through
    :func:`read_rao_csv` agrees to about 1e-6 relative. Phases are written in (-180, 180]; a zero
    amplitude gets phase 0.
    """
    lines = [",".join(CSV_HEADER)]
    for i, w in enumerate(table.omega_rad_s):
        for j, b in enumerate(table.beta_deg):
            for dof in DOFS:
                h = complex(table.table(dof)[i, j])
                amp = abs(h)
                ph = math.degrees(math.atan2(h.imag, h.real)) if amp > 0 else 0.0
                if ph <= -180.0:
                    ph += 360.0
                lines.append(f"{w:.6f},{b:.4f},{dof},{amp:.6e},{ph:.4f}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# ShipX / VERES .re1
# ---------------------------------------------------------------------------------------------

# Fortran E-format numbers may touch ("-0.43E-02-0.99E+00"): match numbers, do not split on blanks.
_NUM = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[EeDd][-+]?\d+)?")


def _floats(line: str) -> list[float]:
    return [float(s.replace("D", "E").replace("d", "e")) for s in _NUM.findall(line)]


def _count(file: str, lineno: int, name: str, v: float, hi: int) -> int:
    """``v`` as an integer in 1..``hi``; ConfigError naming the line otherwise."""
    if not (math.isfinite(v) and v == int(v) and 1 <= v <= hi):
        raise ConfigError(file, f"line {lineno}",
                          f"{name} must be an integer count 1..{hi}, got {v:g}")
    return int(v)


def read_shipx_re1(path: str | Path, speed_index: int = 0) -> RaoTable:
    """Read heave, roll and pitch from a ShipX/VERES ``.re1`` motion transfer function file.

    Parameters
    ----------
    path : str or Path
        The ``.re1``: 6 title lines; ``rho g``; ``Lpp B T``; ``LCG VCG``; ``nvel nhead nfreq
        ndof``; then per speed a line ``U ...``, per heading a line ``heading_deg``, per
        frequency a line ``omega_rad_s`` followed by ``ndof`` lines ``dof Re Im``
        (``corpus/README.md``).
    speed_index : int
        Which of the ``nvel`` speeds to read (0 = the first).

    Returns
    -------
    RaoTable
        In the gateway convention: values conjugated (exp(-i w t) -> exp(+i w t)), heave negated
        (z up -> z down), pitch negated (bow down -> bow up), roll kept (starboard down in both),
        rotations rad/m -> deg/m, ``beta = 180 - heading`` (VERES heading 0 = head sea, 90 =
        waves from port). Headings 0..180 only are mirrored to the full circle. ``speed_m_s`` is
        the file's speed.

    Raises
    ------
    gateway.errors.ConfigError
        Truncated or malformed file, a count that is not an integer in range (``nhead`` and
        ``nfreq`` at most :data:`MAX_GRID_VALUES`), a non-finite number, ``speed_index`` out of
        range, dofs 3-5 missing, duplicate headings or frequencies.
    """
    file = str(path)
    lines = _read_lines(file, "latin-1", ".re1 file")
    last = 0  # number of the last line read

    def take(n_min: int, what: str) -> tuple[int, list[float]]:
        nonlocal last
        for lineno, line in lines:
            last = lineno
            if lineno <= 6 or not line.strip():  # the title, blank lines
                continue
            vals = _floats(line)
            if len(vals) < n_min:
                raise ConfigError(file, f"line {lineno}", f"expected {what}, got {line[:80]!r}")
            if not all(math.isfinite(v) for v in vals):
                raise ConfigError(file, f"line {lineno}", f"NaN or infinite value in {what}")
            return lineno, vals
        raise ConfigError(file, f"line {last + 1}", f"file ends where {what} was expected")

    take(2, "rho g")
    take(3, "Lpp B T")
    take(2, "LCG VCG")
    counts_line, counts = take(4, "nvel nhead nfreq ndof")
    # The counts only drive loops that read the file (nothing is allocated by them), but a count
    # that is not a sane integer is a broken file: say so on its line.
    nvel, nhead, nfreq, ndof = (
        _count(file, counts_line, name, v, hi)
        for name, v, hi in zip(("nvel", "nhead", "nfreq", "ndof"), counts[:4],
                               (1_000, MAX_GRID_VALUES, MAX_GRID_VALUES, 1_000), strict=True))
    if not 0 <= speed_index < nvel:
        msg = f"{speed_index} out of range: the file has {nvel} speeds"
        raise ConfigError(file, "speed_index", msg)
    if ndof < 5:
        raise ConfigError(file, "ndof", f"file has {ndof} dofs; heave, roll, pitch need 5")
    conv = {3: ("heave", -1.0), 4: ("roll", 180.0 / math.pi), 5: ("pitch", -180.0 / math.pi)}
    rows: dict[str, dict[tuple[float, float], complex]] = {d: {} for d in DOFS}
    speed = 0.0
    for iv in range(nvel):
        u = take(1, "a speed line 'U ...'")[1][0]
        if iv == speed_index:
            speed = u
        for _ in range(nhead):
            heading = take(1, "a heading line")[1][0]
            beta = float(_wrap180(np.array(180.0 - heading)))
            for _ in range(nfreq):
                omega_line, (omega, *_rest) = take(1, "a frequency line")
                if not omega > 0:
                    raise ConfigError(file, f"line {omega_line}",
                                      f"frequency must be > 0 rad/s, got {omega:g}")
                for _ in range(ndof):
                    line_no, vals = take(3, "a line 'dof Re Im'")
                    if iv != speed_index:
                        continue
                    d = _count(file, line_no, "the dof number", vals[0], 1_000)
                    if d not in conv:
                        continue
                    name, factor = conv[d]
                    _room(file, line_no, rows[name], name)
                    if (omega, beta) in rows[name]:
                        raise ConfigError(
                            file,
                            f"line {line_no}",
                            f"duplicate {name} at omega {omega:g}, heading {heading:g}",
                        )
                    rows[name][(omega, beta)] = _finite(
                        file, line_no, factor * complex(vals[1], vals[2]).conjugate())
    return _assemble(
        file,
        rows,
        source=f"{file} speed[{speed_index}] = {speed:g} m/s (ShipX/VERES .re1)",
        speed_m_s=speed,
    )


# ---------------------------------------------------------------------------------------------
# WAMIT .4
# ---------------------------------------------------------------------------------------------


def read_wamit_4(
    path: str | Path, ulen_m: float = 1.0, *, first_column: str = "period"
) -> RaoTable:
    """Read heave, roll and pitch RAOs from a WAMIT ``.4`` file.

    Parameters
    ----------
    path : str or Path
        Lines ``PER BETA I MOD PHA RE IM``: period (s), wave heading (deg), mode (1..6), the
        nondimensional amplitude and phase (deg) and its real and imaginary parts.
    ulen_m : float
        WAMIT's length scale ULEN (m) used in the nondimensionalisation: translations are
        ``xi / A``, rotations ``xi / (A / ULEN)`` (WAMIT User Manual, section 4.1).
    first_column : {'period', 'omega'}
        What the first column holds (WAMIT ``IPEROUT``): period in s (default) or frequency
        in rad/s.

    Returns
    -------
    RaoTable
        Heave = -(RE + i IM) (z up -> z down); roll = (RE + i IM) / ULEN in deg/m (rotation
        about +x with y to port and z up takes port up: starboard down, as the gateway); pitch =
        -(RE + i IM) / ULEN in deg/m (WAMIT pitch about +y to port is bow down); ``beta =
        -BETA`` wrapped (WAMIT heading = propagation direction counter-clockwise from +x: 0
        following, 90 propagating to port = from starboard, 180 head). No conjugation: WAMIT's
        time factor is exp(+i w t). Rows with period <= 0 (WAMIT's zero and infinite period
        limits) are skipped. A heading range 0..180 is mirrored to the full circle.

    Raises
    ------
    gateway.errors.ConfigError
        Malformed line, a non-finite number or a mode that is not an integer, non-positive
        ``ulen_m``, duplicates, gaps, missing modes.
    """
    file = str(path)
    if not ulen_m > 0:
        raise ConfigError(file, "ulen_m", f"must be > 0, got {ulen_m!r}")
    if first_column not in ("period", "omega"):
        raise ConfigError(file, "first_column", "must be 'period' or 'omega'")
    rot = 180.0 / math.pi / ulen_m
    conv = {3: ("heave", -1.0), 4: ("roll", rot), 5: ("pitch", -rot)}
    rows: dict[str, dict[tuple[float, float], complex]] = {d: {} for d in DOFS}
    for lineno, line in _read_lines(file, "latin-1", ".4 file"):
        if not line.strip():
            continue
        vals = _floats(line)
        if len(vals) != 7:
            raise ConfigError(file, f"line {lineno}", "expected 'PER BETA I MOD PHA RE IM'")
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(file, f"line {lineno}", "NaN or infinite value")
        per, beta_w = vals[0], vals[1]
        mode = _count(file, lineno, "the mode I", vals[2], 1_000)
        if per <= 0 or mode not in conv:
            continue
        omega = per if first_column == "omega" else 2.0 * math.pi / per
        if not math.isfinite(omega):
            raise ConfigError(file, f"line {lineno}", f"period {per:g} s is not a period")
        # Round the converted frequency so that the same period typed on many lines gives one
        # grid value (2 pi / T is computed identically, but keep the grid clean regardless).
        omega = float(f"{omega:.12g}")
        beta = float(_wrap180(np.array(-beta_w)))
        name, factor = conv[mode]
        _room(file, lineno, rows[name], name)
        if (omega, beta) in rows[name]:
            raise ConfigError(
                file, f"line {lineno}", f"duplicate mode {mode} at period {per:g}, beta {beta_w:g}"
            )
        rows[name][(omega, beta)] = _finite(file, lineno, factor * complex(vals[5], vals[6]))
    return _assemble(file, rows, source=f"{file} (WAMIT .4, ULEN {ulen_m:g} m)")


def load_rao(path: str | Path, *, ulen_m: float = 1.0, speed_index: int = 0) -> RaoTable:
    """Read an RAO file by its format: ``.csv`` (``docs/interfaces.md``), ShipX/VERES ``.re1``,
    WAMIT ``.4``.

    Parameters
    ----------
    path : str or Path
    ulen_m : float
        WAMIT's length scale (config ``vessel.rao_ulen``), for ``.4`` files.
    speed_index : int
        Which speed of a ShipX file (config ``vessel.rao_speed_index``).

    Raises
    ------
    ConfigError
        The format is unknown or the file is invalid.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return read_rao_csv(p)
    if suffix == ".re1":
        return read_shipx_re1(p, speed_index=speed_index)
    if suffix == ".4":
        return read_wamit_4(p, ulen_m)
    raise ConfigError(str(p), "vessel.rao",
                      "unknown RAO format: want .csv (docs/interfaces.md), .re1 (ShipX) "
                      "or .4 (WAMIT)")
