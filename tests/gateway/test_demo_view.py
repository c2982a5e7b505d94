"""The demo's live view: where both estimators run, one line shows them side by side."""

from __future__ import annotations

from gateway.demo import Latest
from gateway.samples import Record

MIN = 60_000_000_000


def _rec(topic: str, msg: dict[str, object]) -> Record:
    return Record(topic, "", 0, 0, msg)


def test_side_by_side_line_with_ages_and_ambiguity() -> None:
    lt = Latest()
    lt.offer([
        _rec("/waves/motion_rao", {"hs_m": 1.81, "tp_s": 10.9, "dir_from_deg": 28.0,
                                   "rel_dir_deg": -122.0, "steady": True,
                                   "window_end_ns": 100 * MIN}),
        _rec("/waves/gps_velocity", {"hs_m": 1.85, "current_speed_m_s": 0.5,
                                     "current_dir_to_deg": 44.0, "window_end_ns": 137 * MIN,
                                     "components": [
                                         {"period_s": 11.4, "dir_from_deg": 255.0,
                                          "direction_ambiguous": True},
                                         {"period_s": 6.1, "dir_from_deg": 110.0}]}),
        _rec("/truth/sea", {"hs_m": 1.92}),
    ])
    lines = lt.lines()
    both = [ln for ln in lines if ln.startswith("side by side")]
    assert len(both) == 1
    assert "Hs 1.81 | 1.85 | 1.92 m" in both[0]
    assert "T 10.9 | 11.4 s" in both[0]  # the GPS estimator's largest component
    assert "from 28° | 255°?" in both[0]  # unresolved 180-degree ambiguity shown as such
    assert "age 37 min | 0 min" in both[0]
    gps = next(ln for ln in lines if ln.startswith("GPS vel."))
    assert "T 11.4 s" in gps and "current 0.50 m/s to 44°" in gps


def test_the_gps_fit_is_shown_under_its_estimate() -> None:
    fit = {"hs_m": 2.41, "sigma_hs_m": 0.18, "tp_s": 10.6, "dir_from_deg": 31.0,
           "direction_ambiguous": False, "spread_deg": 24.0, "systems": [{}, {}],
           "accepted": True, "misfit": 0.97}
    lt = Latest()
    lt.offer([_rec("/waves/gps_velocity", {"hs_m": 2.0, "components": [], "fit": fit})])
    line = next(ln for ln in lt.lines() if ln.startswith("  GPS fit:"))
    assert "Hs 2.41 ±0.18 m" in line and "Tp 10.6 s" in line and "from 31°" in line
    assert "2 systems" in line and "accepted (misfit 0.97)" in line
    lt.offer([_rec("/waves/gps_velocity", {"hs_m": 2.0, "components": [],
                                           "fit": {**fit, "accepted": False}})])
    assert any("rejected" in ln for ln in lt.lines() if ln.startswith("  GPS fit:"))
    lt.offer([_rec("/waves/gps_velocity", {"hs_m": 2.0, "components": [], "fit": None})])
    assert not any(ln.startswith("  GPS fit:") for ln in lt.lines())


def test_no_side_by_side_line_with_one_estimator() -> None:
    lt = Latest()
    lt.offer([_rec("/waves/gps_velocity", {"hs_m": 1.0, "components": []})])
    lines = lt.lines()
    assert not any(ln.startswith("side by side") for ln in lines)
    assert any(ln.startswith("GPS vel.") and "T -" in ln for ln in lines)


def test_unobservable_current_is_shown_as_unknown() -> None:
    # What the GPS-velocity estimator publishes on a straight leg without a log: a number with a
    # large sigma and current_observable false (truth 0.50 m/s to 45°).
    lt = Latest()
    lt.offer([_rec("/waves/gps_velocity", {
        "hs_m": 1.9, "current_speed_m_s": 0.13, "current_dir_to_deg": 122.0,
        "sigma_current_m_s": 0.41, "current_observable": False,
        "flags": ["current_unobservable"], "components": []})])
    gps = next(ln for ln in lt.lines() if ln.startswith("GPS vel."))
    assert "current unknown (±0.41 m/s)" in gps
    assert "0.13" not in gps and "122" not in gps
    # observable: the number, with its sigma
    lt.offer([_rec("/waves/gps_velocity", {
        "hs_m": 1.9, "current_speed_m_s": 0.48, "current_dir_to_deg": 47.0,
        "sigma_current_m_s": 0.04, "current_observable": True, "flags": [], "components": []})])
    gps = next(ln for ln in lt.lines() if ln.startswith("GPS vel."))
    assert "current 0.48 m/s to 47° (±0.04)" in gps
