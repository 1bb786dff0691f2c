"""A representative part of the arrival matrix flown on real ArduPlane SITL, against the targets.

The whole matrix (every arrival scenario, calm and 5/8 m/s winds from two directions) is
``benchmarks/bench_arrival.py --arduplane``; CI flies a small subset: two straight starts whose last
arc reverses the bank into the circle (the case ``encode.FINAL_REVERSAL_LEAD_DEG`` fixed: 5.5 s
late and 15 m off before), one calm with the naive single ``NAV_LOITER_TURNS`` flown from the
plan's own start pose (LSR into ccw), one in a 5 m/s crosswind (RSL into cw); and two hold starts
(a ccw hold near the circle, calm; a cw hold inside it in 5 m/s), whose plans keep the hold's
bank. Targets (issue 13): captured in the planned direction; transit
cross-track RMS <= 5 m and max <= 15 m; flown radius within 2 % of the asked; captured no later
than 3 s after the plan's capture time; no later after the optimum than the naive mission is after
its own. Skipped, saying why, without ARDUPLANE. Wall time at speed-up 4 on the shared 2-core box:
about 4 min (with the naive flight) and 2 min each for the others.
"""

from __future__ import annotations

import os

import pytest

from _matrix_support import ArduPlaneMatrix, free_instance  # tests/sitl is on sys.path (rootdir conftest)

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

SPEEDUP = float(os.environ.get("LOITERPATH_MATRIX_SPEEDUP", "4"))
#: (scenario name, SIM_WIND_SPD m/s, SIM_WIND_DIR deg it comes from, fly the naive mission too)
CASES = [("outside-ccw", 0.0, 0.0, True), ("outside-cw", 5.0, 270.0, False),
         # hold starts that reversed the bank at the start and looped the first arc (15-18 s late,
         # 40-110 m off) until the plan kept the hold's turn
         ("near-ccw-hold-ccw", 0.0, 0.0, False), ("inside-either", 5.0, 270.0, False)]


def _scenario(name):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
    import _e2e_support as e2e
    return next(s for s in e2e.SCENARIOS if s.name == name)


@pytest.mark.parametrize("name,wind_spd,wind_from,naive", CASES, ids=[c[0] for c in CASES])
def test_matrix_scenario_meets_targets_on_arduplane(arduplane_binary, name, wind_spd, wind_from, naive):
    with ArduPlaneMatrix(arduplane_binary, free_instance(), SPEEDUP, wind=(wind_spd, wind_from)) as m:
        row = m.row(_scenario(name), naive=naive, save_dir=None)
    t = row.targets()
    summary = (f"{name}: rms {row.rms_m:.1f} m, max {row.max_m:.1f} m, R {row.radius_m} / {row.asked_m}, "
               f"late {row.late_s} s, naive late {row.naive_late_s} s, targets {t}")
    assert t["direction"], summary
    assert t["rms<=5"] and t["max<=15"], summary
    assert t["R<=2%"], summary
    assert t["late<=3s"], summary
    if naive:
        assert t["<=naive"], summary
