"""What the sea-state fusion publishes: :class:`SeaState` (one ``/waves/sea_state`` message) and
the figures of one source it rests on, :class:`SourceFigures`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: The sources, in the order they are listed and fused
SOURCES = ("motion_rao", "gps_velocity")

#: The figures fused, each with its own weights
FIGURES = ("hs", "wp", "dir")


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class SourceFigures:
    """One source's figures and their standard deviations, as the fusion uses them.

    Attributes
    ----------
    source : str
        ``'motion_rao'`` or ``'gps_velocity'``.
    hs_m, sigma_hs_m : float
    wp_rad_s, sigma_wp_rad_s : float
        Peak (GPS: the largest component's) wave frequency, absolute domain.
    dir_to_deg, sigma_dir_deg : float
        True propagation direction and its standard deviation.
    dir_ambiguous : bool
        The direction is one of several readings the data allow (the motion-RAO's
        ``ambiguous``; the GPS's unresolved ``direction_ambiguous``).
    heading_deg : float
    steady : bool
    window_start_ns, window_end_ns : int
    """

    source: str
    hs_m: float
    sigma_hs_m: float
    wp_rad_s: float
    sigma_wp_rad_s: float
    dir_to_deg: float
    sigma_dir_deg: float
    dir_ambiguous: bool
    heading_deg: float
    steady: bool
    window_start_ns: int
    window_end_ns: int

    def to_message(self) -> dict[str, Any]:
        """The source's entry of the message's ``inputs``."""
        tp = 2.0 * math.pi / self.wp_rad_s if self.wp_rad_s > 0 else math.nan
        return {"hs_m": _num(self.hs_m), "sigma_hs_m": _num(self.sigma_hs_m),
                "tp_s": _num(tp), "wp_rad_s": _num(self.wp_rad_s),
                "sigma_wp_rad_s": _num(self.sigma_wp_rad_s),
                "dir_from_deg": _num((self.dir_to_deg + 180.0) % 360.0),
                "sigma_dir_deg": _num(self.sigma_dir_deg),
                "dir_ambiguous": bool(self.dir_ambiguous), "steady": bool(self.steady),
                "window_end_ns": int(self.window_end_ns)}


@dataclass(frozen=True, eq=False)
class SeaState:
    """One sea state from the motion-RAO and GPS-velocity estimates: ``/waves/sea_state``.

    Attributes
    ----------
    hs_m, sigma_hs_m : float
        Significant wave height and its standard deviation.
    tp_s, sigma_tp_s : float
        Peak period ``2 pi / wp`` and its standard deviation ``2 pi sigma_wp / wp^2``.
    wp_rad_s, sigma_wp_rad_s : float
        Peak wave frequency (absolute domain) and its standard deviation.
    rel_dir_deg : float
        beta = ``dir_to_deg - heading_deg`` in (-180, 180]: 180 head sea, positive from port.
    dir_to_deg, dir_from_deg : float
        True propagation direction (fused on the circle) and the direction the waves come from.
    sigma_dir_deg : float
    heading_deg : float
        The heading ``rel_dir_deg`` refers to: the newest contributing estimate's.
    omega_rad_s, spectrum_m2_s : ndarray
        S(w), m^2 s / rad: the motion-RAO spectrum scaled to the fused Hs, or with the GPS
        estimate alone a JONSWAP spectrum of its Hs and Tp (``spectrum_source``).
    spectrum_source : str
        ``'motion_rao'``, ``'jonswap'`` or ``''`` (none).
    sources : tuple of str
        The sources that contributed to any figure, in :data:`SOURCES` order.
    weights : dict
        Figure (``hs``, ``wp``, ``dir``) -> source -> weight in [0, 1] (each figure's sum 1).
    inputs : dict
        Source -> its figures and sigmas (:meth:`SourceFigures.to_message`).
    steady : bool
        Every contributing source is steady.
    ambiguous : bool
        Something stays ambiguous (``flags``).
    flags : tuple of str
        What stays ambiguous or disagrees: ``direction_ambiguous``, ``following_sea_ambiguous``
        (the GPS's, unresolved), ``motion_rao_ambiguous``, ``hs_disagree``, ``wp_disagree``,
        ``dir_disagree``.
    resolved : tuple of str
        The GPS ambiguities the motion-RAO direction or period decided
        (``direction_ambiguous``, ``following_sea_ambiguous``).
    alternatives : tuple of dict
        The GPS's remaining alternatives (``kind``, ``branch``, ``period_s``, ``amplitude_m``,
        ``rel_dir_deg``, ``dir_from_deg``), empty when nothing stays ambiguous on its side.
    window_start_ns, window_end_ns : int
        The earliest start and the latest end of the contributing estimates.
    gps_component : int
        The GPS-velocity component read (0: its largest; -1: none), see
        :func:`~gateway.estimators.sea_state.sources.resolve_gps`.
    """

    hs_m: float
    sigma_hs_m: float
    tp_s: float
    sigma_tp_s: float
    wp_rad_s: float
    sigma_wp_rad_s: float
    rel_dir_deg: float
    dir_to_deg: float
    dir_from_deg: float
    sigma_dir_deg: float
    heading_deg: float
    omega_rad_s: FloatArray = field(repr=False)
    spectrum_m2_s: FloatArray = field(repr=False)
    spectrum_source: str
    sources: tuple[str, ...]
    weights: dict[str, dict[str, float]]
    inputs: dict[str, SourceFigures]
    steady: bool
    flags: tuple[str, ...]
    resolved: tuple[str, ...]
    alternatives: tuple[dict[str, Any], ...]
    window_start_ns: int
    window_end_ns: int
    gps_component: int = -1

    @property
    def ambiguous(self) -> bool:
        """Something stays ambiguous (a flag ending in ``_ambiguous``)."""
        return any(f.endswith("_ambiguous") for f in self.flags)

    def to_message(self) -> dict[str, Any]:
        """The JSON-ready ``/waves/sea_state`` message (non-finite numbers become null)."""
        return {
            "hs_m": _num(self.hs_m), "sigma_hs_m": _num(self.sigma_hs_m),
            "tp_s": _num(self.tp_s), "sigma_tp_s": _num(self.sigma_tp_s),
            "wp_rad_s": _num(self.wp_rad_s), "sigma_wp_rad_s": _num(self.sigma_wp_rad_s),
            "rel_dir_deg": _num(self.rel_dir_deg), "dir_to_deg": _num(self.dir_to_deg),
            "dir_from_deg": _num(self.dir_from_deg), "sigma_dir_deg": _num(self.sigma_dir_deg),
            "heading_deg": _num(self.heading_deg),
            "omega_rad_s": [float(w) for w in self.omega_rad_s],
            "spectrum_m2_s": [_num(float(s)) for s in self.spectrum_m2_s],
            "spectrum_source": self.spectrum_source,
            "sources": list(self.sources),
            "weights": {f: {s: float(w) for s, w in ws.items()}
                        for f, ws in self.weights.items()},
            "inputs": {s: f.to_message() for s, f in self.inputs.items()},
            "steady": bool(self.steady),
            "ambiguous": self.ambiguous,
            "flags": list(self.flags),
            "resolved": list(self.resolved),
            "alternatives": [{k: (_num(v) if isinstance(v, float) else v) for k, v in a.items()}
                             for a in self.alternatives],
            "window_start_ns": int(self.window_start_ns),
            "window_end_ns": int(self.window_end_ns),
            "gps_component": int(self.gps_component),
        }
