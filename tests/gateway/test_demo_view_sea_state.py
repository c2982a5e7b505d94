"""The demo's live view shows the fused sea state right under the two estimators (issue 19):
each figure with its sigma, the weights in its Hs, and what stays ambiguous."""

from __future__ import annotations

from gateway.demo import Latest
from gateway.estimators.sea_state import fuse_sea_state
from gateway.samples import Record
from tests.gateway.estimators.test_sea_state import _component, _gps, _motion


def test_the_sea_state_line_follows_the_side_by_side_line() -> None:
    m, g = _motion(hs_m=2.0, tp_s=10.0, n_windows=4), _gps((_component(amplitude_m=0.8),))
    st = fuse_sea_state(m, g)
    assert st is not None
    lt = Latest()
    lt.offer([Record("/waves/motion_rao", "", 1, 1, m.to_message()),
              Record("/waves/gps_velocity", "", 1, 1, g.to_message()),
              Record("/waves/sea_state", "", 1, 1, st.to_message())])
    lines = lt.lines()
    i = next(i for i, ln in enumerate(lines) if ln.startswith("side by side"))
    sea = lines[i + 1]
    w = st.weights["hs"]
    assert sea.startswith(f"sea state:  Hs {st.hs_m:.2f} ±{st.sigma_hs_m:.2f} m  "
                          f"Tp {st.tp_s:.1f} ±{st.sigma_tp_s:.1f} s")
    assert f"weights M {w['motion_rao']:.2f} | G {w['gps_velocity']:.2f}" in sea
    assert sea.endswith("steady") and "?" not in sea
    # the GPS alone, its direction unresolved: flagged, never shown as settled
    amb = fuse_sea_state(None, _gps((_component(direction_ambiguous=True),)))
    assert amb is not None
    lt.offer([Record("/waves/sea_state", "", 2, 2, amb.to_message())])
    sea = next(ln for ln in lt.lines() if ln.startswith("sea state:"))
    assert "°?" in sea and "weights M - | G 1.00" in sea
    assert sea.endswith("(direction_ambiguous)")
