"""The online estimator's windows under way: the RAOs at a window's speed, its encounter model
(kept while the speed holds), and the window solved by :func:`.underway.estimate_underway` into
the estimate the topic publishes."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gateway.angles import mod360
from gateway.estimators.motion_rao.results import WaveEstimate
from gateway.estimators.motion_rao.underway import (
    EncounterModel,
    UnderwayParams,
    estimate_underway,
)
from gateway.rao import RaoSpeeds, RaoTable

ComplexArray = NDArray[np.complex128]
FloatArray = NDArray[np.float64]

#: An encounter model built for one speed serves speeds this close to it (m/s): building one is
#: most of an under-way estimate's cost, and the window's mean speed drifts by log noise only.
_MODEL_SPEED_TOL_M_S = 0.01


class UnderwayWindows:
    """Solves the online estimator's windows under way.

    Parameters
    ----------
    omega_e_rad_s : ndarray
        The Welch bins of the windows' cross-spectra (encounter frequency, rad/s).
    rao : RaoTable
        The one table (every speed, flagged ``rao_speed_mismatch`` where its speed is more than
        ``speed_tol_m_s`` off) when ``rao_speeds`` is None.
    rao_speeds : RaoSpeeds or None
        The tables at every speed of the file: the one at a window's speed is interpolated.
    speed_tol_m_s : float
        :attr:`MotionRaoParams.speed_tol_m_s`.
    """

    def __init__(self, omega_e_rad_s: FloatArray, rao: RaoTable, rao_speeds: RaoSpeeds | None,
                 speed_tol_m_s: float) -> None:
        self.omega_e_rad_s = omega_e_rad_s
        self.rao = rao
        self.rao_speeds = rao_speeds
        self.speed_tol_m_s = speed_tol_m_s
        self.params = UnderwayParams()
        self._cache: tuple[float, RaoTable, EncounterModel] | None = None

    def rao_at(self, speed_m_s: float) -> tuple[RaoTable, EncounterModel]:
        """The table at ``speed_m_s`` and its encounter model (kept while the speed stays
        within ``_MODEL_SPEED_TOL_M_S``)."""
        c = self._cache
        if c is not None and abs(c[0] - speed_m_s) <= _MODEL_SPEED_TOL_M_S:
            return c[1], c[2]
        rao = self.rao_speeds.at(speed_m_s) if self.rao_speeds is not None else self.rao
        model = EncounterModel(self.omega_e_rad_s, speed_m_s, rao, self.params)
        self._cache = (speed_m_s, rao, model)
        return rao, model

    def solve(self, c: ComplexArray, speed_m_s: float, heading: float, start_ns: int,
              end_ns: int, steady: bool, n_windows: int, source: str) -> WaveEstimate | None:
        """The window's cross-spectra ``c`` solved under way (None where they cannot be)."""
        try:
            rao, model = self.rao_at(speed_m_s)
            u = estimate_underway(self.omega_e_rad_s, c, speed_m_s, rao, self.params,
                                  heading_deg=heading, model=model)
        except ValueError:
            return None  # too few RAO frequencies seen, or no motion
        flags = []
        if source == "ground":
            flags.append("speed_over_ground")
        if self.rao_speeds is None and abs(rao.speed_m_s - speed_m_s) > self.speed_tol_m_s:
            flags.append("rao_speed_mismatch")
        alts = tuple(
            {"kind": a.kind, "hs_m": a.hs_m, "tp_s": a.tp_s, "rel_dir_deg": a.rel_dir_deg,
             "dir_from_deg": mod360(a.rel_dir_deg + heading + 180.0)}
            for a in u.alternatives)
        return WaveEstimate(
            hs_m=u.hs_m, tp_s=u.tp_s, wp_rad_s=u.wp_rad_s, rel_dir_deg=u.rel_dir_deg,
            dir_to_deg=u.dir_to_deg, dir_from_deg=u.dir_from_deg,
            omega_rad_s=np.asarray(u.omega_rad_s, dtype=np.float64).copy(),
            spectrum_m2_s=np.asarray(u.spectrum_m2_s, dtype=np.float64),
            window_start_ns=int(start_ns), window_end_ns=int(end_ns), steady=steady,
            heading_deg=heading, method="underway", misfit=u.misfit, confidence=u.confidence,
            n_windows=int(n_windows), speed_m_s=speed_m_s, speed_source=source,
            ambiguous=u.ambiguous, alternatives=alts, rao_speed_m_s=float(rao.speed_m_s),
            flags=tuple(flags), extrapolated_fraction=u.extrapolated_fraction)
