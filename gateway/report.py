"""``gateway report FILE.mcap -o report.png``: the paper's Fig. 3 for any recording.

Top row: time series of Hs, Tp and the relative wave direction from ``/waves/motion_rao`` (and
``/waves/gps_velocity`` and the fused ``/waves/sea_state`` when recorded, in the same panels; the
sea state's Hs with its +-1 sigma band), against the simulator's truth when
``/truth/*`` topics are present; steady estimates drawn solid, the others faint. Bottom row: the
point-wise spectrum at three times (10 %, 50 % and 90 % into the recording, nearest steady
estimate), with the sea state's spectrum nearest that time and the truth's spectrum when the truth
gives the wave systems (Brodtkorb et al. 2018, Fig. 3).

Plotting needs matplotlib, an optional extra (``pip install 'ship-sensor-gateway[report]'``),
never a dependency of the daemon: it is imported inside :func:`make_report` only, through the
object-oriented API (no pyplot, no global backend).

Truth topics (the simulator writes them) are read defensively: ``/truth/sea``
``hs_m`` and ``systems[]`` of {kind, hs_m, tp_s, gamma, dir_to_deg}; ``/truth/vessel``
``heading_deg`` and ``rel_dir_deg[]`` (one per system). Missing or malformed fields are skipped;
a value that is there but is not a finite number (a string, a list, infinity, an integer too
large for a float) is counted as well, and ``gateway report`` says how many it left out.

The output is checked before anything is read (:func:`check_report_output`): its suffix must be a
format matplotlib's canvas writes (``get_supported_filetypes()``), and it must be a file that is
not one of the inputs. One ship's season from a fleet table: :mod:`gateway.report_fleet`.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gateway.errors import GatewayError
from gateway.estimators.gps_velocity.results import accepted_fit
from gateway.outpath import UsageError, check_output
from gateway.recording import iter_messages

__all__ = ["ReportError", "ReportStats", "check_report_output", "main_report", "make_report"]

PathLike = str | os.PathLike[str]

INSTALL_HINT = "pip install 'ship-sensor-gateway[report]'"
TOPICS = ("/waves/motion_rao", "/waves/gps_velocity", "/waves/sea_state", "/truth/sea",
          "/truth/vessel")


class ReportError(GatewayError):
    """The report cannot be made (matplotlib missing, no estimates in the recording)."""


def _float(x: Any) -> float | None:
    """``x`` as a finite float, or None (strings, lists, booleans, non-finite values, integers
    beyond the float range)."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return None
    try:
        v = float(x)
    except OverflowError:  # a 400-digit integer in the JSON
        return None
    return v if math.isfinite(v) else None


def _num(x: Any) -> float:
    """A finite float or NaN (None, strings, lists and non-finite values give NaN)."""
    v = _float(x)
    return math.nan if v is None else v


class _Values:
    """Reads numeric fields, counting by name the values present that are not finite numbers
    (``None`` is JSON's null, the encoding of NaN: absent, not bad)."""

    def __init__(self) -> None:
        self.bad: dict[str, int] = {}

    def __call__(self, x: Any, name: str) -> float:
        v = _float(x)
        if v is None:
            if x is not None:
                self.bad[name] = self.bad.get(name, 0) + 1
            return math.nan
        return v


@dataclass
class _Series:
    t: list[float] = field(default_factory=list)
    hs: list[float] = field(default_factory=list)
    tp: list[float] = field(default_factory=list)
    rel: list[float] = field(default_factory=list)
    steady: list[bool] = field(default_factory=list)
    omega: list[list[float]] = field(default_factory=list)
    spec: list[list[float]] = field(default_factory=list)
    sigma_hs: list[float] = field(default_factory=list)


@dataclass
class _Truth:
    t: list[float] = field(default_factory=list)
    hs: list[float] = field(default_factory=list)
    tp: list[float] = field(default_factory=list)
    systems: list[dict[str, Any]] = field(default_factory=list)
    tv: list[float] = field(default_factory=list)
    rel: list[float] = field(default_factory=list)


def _main_system(systems: Any) -> dict[str, Any] | None:
    """The most energetic wave system of a /truth/sea message."""
    if not isinstance(systems, list):
        return None
    good = [s for s in systems if isinstance(s, dict) and math.isfinite(_num(s.get("hs_m")))]
    return max(good, key=lambda s: _num(s.get("hs_m"))) if good else None


def _read(paths: Sequence[PathLike], num: _Values, damaged: list[str]
          ) -> tuple[_Series, _Series, _Series, _Truth, float]:
    rao, gps, fused, truth = _Series(), _Series(), _Series(), _Truth()
    main_index = 0
    t0: float | None = None
    for m in iter_messages(paths, TOPICS, on_truncated=lambda fs: damaged.append(
            f"{fs.path.name}: {fs.summary()}")):
        msg = m.message
        t_abs = m.log_time_ns * 1e-9
        if m.topic == "/waves/motion_rao":
            end = msg.get("window_end_ns")
            if isinstance(end, int) and not isinstance(end, bool):
                end_ns = num(end, "window_end_ns")
                t_abs = end_ns * 1e-9 if math.isfinite(end_ns) else t_abs
        if t0 is None:
            t0 = t_abs
        t = t_abs - t0
        if m.topic in ("/waves/motion_rao", "/waves/sea_state"):
            ser = rao if m.topic == "/waves/motion_rao" else fused
            ser.t.append(t)
            ser.hs.append(num(msg.get("hs_m"), "hs_m"))
            ser.tp.append(num(msg.get("tp_s"), "tp_s"))
            ser.rel.append(num(msg.get("rel_dir_deg"), "rel_dir_deg"))
            ser.steady.append(bool(msg.get("steady", False)))
            ser.sigma_hs.append(num(msg.get("sigma_hs_m"), "sigma_hs_m")
                                if ser is fused else math.nan)
            w, s = msg.get("omega_rad_s"), msg.get("spectrum_m2_s")
            ok = isinstance(w, list) and isinstance(s, list) and len(w) == len(s)
            ser.omega.append([num(x, "omega_rad_s") for x in w]
                             if ok and isinstance(w, list) else [])
            ser.spec.append([num(x, "spectrum_m2_s") for x in s]
                            if ok and isinstance(s, list) else [])
        elif m.topic == "/waves/gps_velocity":
            comps = msg.get("components")
            big = None
            if isinstance(comps, list):
                good = [c for c in comps if isinstance(c, dict)
                        and math.isfinite(num(c.get("amplitude_m"), "amplitude_m"))]
                big = max(good, key=lambda c: _num(c.get("amplitude_m"))) if good else None
            fit = accepted_fit(msg)
            gps.t.append(t)
            if fit is not None:
                # under way: the directional fit the sea state takes
                gps.hs.append(num(fit.get("hs_m"), "hs_m"))
                gps.tp.append(num(fit.get("tp_s"), "tp_s"))
                gps.rel.append(num(fit.get("rel_dir_deg"), "rel_dir_deg"))
            else:
                gps.hs.append(num(msg.get("hs_m"), "hs_m"))
                gps.tp.append(num(big.get("period_s"), "period_s") if big else math.nan)
                gps.rel.append(num(big.get("rel_dir_deg"), "rel_dir_deg") if big else math.nan)
            gps.steady.append(True)
        elif m.topic == "/truth/sea":
            main = _main_system(msg.get("systems"))
            truth.t.append(t)
            truth.hs.append(num(msg.get("hs_m"), "hs_m"))
            truth.tp.append(num(main.get("tp_s"), "tp_s") if main else math.nan)
            systems = msg.get("systems")
            if isinstance(systems, list):
                truth.systems = [s for s in systems if isinstance(s, dict)]
                if main is not None:
                    main_index = truth.systems.index(main)
        elif m.topic == "/truth/vessel":
            rel = msg.get("rel_dir_deg")
            if isinstance(rel, list) and rel:
                v = num(rel[main_index] if main_index < len(rel) else rel[0], "rel_dir_deg")
            else:
                v = num(rel, "rel_dir_deg")
            truth.tv.append(t)
            truth.rel.append(v)
    return rao, gps, fused, truth, (t0 or 0.0)


def _truth_spectrum(systems: Iterable[dict[str, Any]], omega: np.ndarray) -> np.ndarray | None:
    from gateway.spectra import jonswap

    total = np.zeros_like(omega)
    found = False
    for s in systems:
        hs, tp = _num(s.get("hs_m")), _num(s.get("tp_s"))
        gamma = 1.0 if s.get("kind") == "pm" else _num(s.get("gamma"))
        if not (hs > 0 and tp > 0):
            continue
        total += jonswap(omega, hs, tp, gamma if gamma >= 1 else 3.3)
        found = True
    return total if found else None


def _seam_cuts(deg: np.ndarray) -> np.ndarray:
    """Where a series of directions in (-180, 180] jumps across the seam: the indices before
    which a NaN keeps a plotted line from crossing the whole axis."""
    return np.flatnonzero(np.abs(np.diff(deg)) > 180.0) + 1


def _canvas() -> Any:
    """matplotlib's Agg canvas class; ReportError (with the install hint) without matplotlib."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ReportError(f"the report needs matplotlib: {INSTALL_HINT} ({e})") from None
    return FigureCanvasAgg


def check_report_output(out: PathLike, inputs: Iterable[PathLike] = ()) -> Path:
    """The report's output path, checked before anything is read or drawn.

    Parameters
    ----------
    out : path
        The image to write; its suffix picks the format, as in matplotlib's ``savefig``.
    inputs : iterable of paths
        The recordings, which the output must not be.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    gateway.outpath.UsageError
        ``out`` has no suffix or one matplotlib cannot write (the message lists those it
        can), is a directory, or is one of ``inputs``.
    ReportError
        matplotlib is not installed.
    """
    path = check_output(out, inputs)
    supported = _canvas().get_supported_filetypes()
    fmt = path.suffix[1:].lower()
    if fmt not in supported:
        what = f"suffix .{fmt}" if fmt else "no suffix"
        raise UsageError(f"-o {os.fspath(out)}: {what}; the report can be written as "
                         + ", ".join(f".{k}" for k in sorted(supported)))
    return path


@dataclass
class ReportStats:
    """What :func:`make_report` left out.

    Attributes
    ----------
    skipped_values : dict
        Values that were there but not finite numbers, by field name.
    damaged : list of str
        Per damaged input, what the reader left out (``FILE: summary``).
    """

    skipped_values: dict[str, int] = field(default_factory=dict)
    damaged: list[str] = field(default_factory=list)


def make_report(paths: PathLike | Sequence[PathLike], out_png: PathLike,
                stats: ReportStats | None = None) -> Path:
    """Draw the report of one or more recordings (the rotated files of one run) to an image.

    Parameters
    ----------
    paths : path or sequence of paths
        MCAP files holding ``/waves/motion_rao`` (and optionally ``/waves/gps_velocity``,
        ``/waves/sea_state`` and ``/truth/sea``, ``/truth/vessel``).
    out_png : path
        The image to write (PNG, or any format its suffix names that matplotlib writes).
    stats : ReportStats, optional
        Filled with what was left out (values that are not finite numbers, damaged files).

    Returns
    -------
    Path
        ``out_png``.

    Raises
    ------
    gateway.outpath.UsageError
        ``out_png`` cannot be used (see :func:`check_report_output`); nothing was read.
    ReportError
        matplotlib is not installed, the recording has no ``/waves/motion_rao``, or matplotlib
        failed to write the format.
    gateway.errors.RecordingError
        A file is not MCAP.
    """
    plist: list[PathLike] = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    out = check_report_output(out_png, plist)
    FigureCanvasAgg = _canvas()
    from matplotlib.figure import Figure

    num = _Values()
    st = ReportStats() if stats is None else stats
    rao, gps, fused, truth, _t0 = _read(plist, num, st.damaged)
    st.skipped_values.update(num.bad)
    if not rao.t:
        raise ReportError(f"no /waves/motion_rao messages in {', '.join(map(str, plist))}")

    fig = Figure(figsize=(15, 8.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3)
    t = np.asarray(rao.t)
    steady = np.asarray(rao.steady, dtype=bool)
    blue, green, red, purple = "tab:blue", "tab:green", "tab:red", "tab:purple"

    def series(ax: Any, s: _Series, values: list[float], color: str, label: str,
               wrap: bool = False) -> None:
        tt = np.asarray(s.t, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        st = np.asarray(s.steady, dtype=bool)
        if wrap:  # no line across the +-180 seam
            cut = _seam_cuts(v)
            v = np.insert(v, cut, np.nan)
            tt = np.insert(tt, cut, np.nan)
            st = np.insert(st, cut, False)
        ax.plot(tt, v, color=color, alpha=0.3, lw=1.0)
        ax.plot(tt, np.where(st, v, np.nan), color=color, lw=1.5, label=label)

    quantities = (("hs", "Hs [m]"), ("tp", "Tp [s]"), ("rel", "relative direction [deg]"))
    for ax, (key, ylabel) in zip(axes[0], quantities, strict=True):
        wrap = key == "rel"
        series(ax, rao, getattr(rao, key), blue, "motion RAO", wrap)
        if gps.t:
            series(ax, gps, getattr(gps, key), green, "GPS velocity", wrap)
        if fused.t:
            series(ax, fused, getattr(fused, key), purple, "sea state (fused)", wrap)
            if key == "hs":
                h, sg = np.asarray(fused.hs), np.asarray(fused.sigma_hs)
                ax.fill_between(fused.t, h - sg, h + sg, color=purple, alpha=0.15, lw=0)
        if key == "rel" and truth.tv:
            tv, rel = np.asarray(truth.tv), np.asarray(truth.rel, dtype=np.float64)
            cut = _seam_cuts(rel)
            ax.plot(np.insert(tv, cut, np.nan), np.insert(rel, cut, np.nan), "--", color=red,
                    lw=1.2, label="truth")
        elif key != "rel" and truth.t:
            ax.plot(truth.t, getattr(truth, key), "--", color=red, lw=1.2, label="truth")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if wrap:
            ax.set_ylim(-185, 185)
            ax.set_yticks(range(-180, 181, 90))
    axes[0][0].legend(loc="best", fontsize=8)

    # three spectra: 10 %, 50 %, 90 % into the record, the nearest steady estimate
    have = np.array([len(w) > 0 for w in rao.omega])
    pick_from = np.flatnonzero(have & steady)
    if pick_from.size == 0:
        pick_from = np.flatnonzero(have)
    span = (t[0], t[-1])
    for ax, frac in zip(axes[1], (0.1, 0.5, 0.9), strict=True):
        ax.set_xlabel("wave frequency [rad/s]")
        ax.set_ylabel("S [m$^2$ s]")
        ax.grid(True, alpha=0.3)
        if pick_from.size == 0:
            ax.set_title("no spectrum recorded")
            continue
        target = span[0] + frac * (span[1] - span[0])
        i = int(pick_from[np.argmin(np.abs(t[pick_from] - target))])
        w = np.asarray(rao.omega[i])
        ax.plot(w, rao.spec[i], color=blue, lw=1.5, label="estimate")
        if fused.t:
            tf = np.asarray(fused.t)
            j = int(np.argmin(np.abs(tf - t[i])))
            if fused.omega[j]:
                ax.plot(fused.omega[j], fused.spec[j], color=purple, lw=1.2,
                        label="sea state (fused)")
        ts = _truth_spectrum(truth.systems, w) if truth.systems else None
        if ts is not None:
            ax.plot(w, ts, "--", color=red, lw=1.2, label="truth")
        ax.set_title(f"t = {t[i]:.0f} s" + ("" if rao.steady[i] else " (not steady)"))
        ax.legend(loc="best", fontsize=8)
    names = ", ".join(Path(p).name for p in plist)
    fig.suptitle(f"Sea state estimates: {names}")
    try:
        fig.savefig(out, dpi=100)
    except OSError:
        raise
    except Exception as e:  # a writer's own failure (pgf without LaTeX, a Pillow without AVIF)
        raise ReportError(f"cannot write {out} as .{out.suffix[1:].lower()}: {e}") from e
    return out


def main_report(paths: Sequence[PathLike], out: PathLike) -> int:
    """The ``gateway report`` command.

    Returns
    -------
    int
        0 on success; 2 when ``out`` cannot be used (checked before anything is read); 1 with a
        message on stderr otherwise.
    """
    stats = ReportStats()
    try:
        path = make_report(list(paths), out, stats)
    except UsageError as e:
        print(f"gateway report: {e}", file=sys.stderr)
        return 2
    except GatewayError as e:
        print(f"gateway report: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"gateway report: cannot write {out}: {e}", file=sys.stderr)
        return 1
    for what in stats.damaged:
        print(f"gateway report: damaged: {what}; the rest read", file=sys.stderr)
    skipped = stats.skipped_values
    if skipped:
        n = sum(skipped.values())
        fields = ", ".join(f"{k} {v}" for k, v in sorted(skipped.items()))
        print(f"gateway report: skipped {n} value{'s' if n != 1 else ''} that "
              f"{'are' if n != 1 else 'is'} not a finite number ({fields})", file=sys.stderr)
    print(f"wrote {path}")
    return 0
