"""Waypoint sampling: spacing bound, junctions, arrival point, resolution, altitude ramp."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loiterpath.dubins.path import DubinsPath, Segment
from loiterpath.mission.sampling import (
    ARC_STEP_L1_FRACTION, altitude_profile, arc_spacing_m, default_min_spacing_m, sample_stations,
    sample_waypoints,
)

RHO = 50.0
LSR = DubinsPath(start=(0.0, 0.0, 0.3), segments=(Segment("L", 120.0), Segment("S", 300.0), Segment("R", 140.0)),
                 turn_radius=RHO, direction="cw")
RLR = DubinsPath(start=(10.0, -5.0, 1.0), segments=(Segment("R", 90.0), Segment("L", 200.0), Segment("R", 60.0)),
                 turn_radius=RHO, direction="cw")


def _junction_s(path):
    return np.cumsum([s.length for s in path.segments])


def _max_chord_deviation(path, start_xy, wps_xy):
    """Largest distance of the dense path from the polyline start -> waypoints (m)."""
    poly = np.vstack([start_xy, wps_xy])
    dense = path.sample(0.25)[:, :2]
    best = np.full(len(dense), np.inf)
    for a, b in zip(poly[:-1], poly[1:]):
        ab = b - a
        t = np.clip(((dense - a) @ ab) / max(ab @ ab, 1e-12), 0.0, 1.0)
        proj = a + t[:, None] * ab
        best = np.minimum(best, np.hypot(*(dense - proj).T))
    return best.max()


@pytest.mark.parametrize("tol", [0.5, 2.0, 5.0])
@pytest.mark.parametrize("path", [LSR, RLR], ids=["LSR", "RLR"])
def test_chord_tolerance_and_spacing_bound(path, tol):
    smp = sample_waypoints(path, start_alt_m=100, target_alt_m=100, tolerance_m=tol, min_spacing_m=2.0)
    step = arc_spacing_m(RHO, tol)
    assert step == pytest.approx(2 * RHO * math.acos(1 - tol / RHO))
    # arc-length gaps inside arcs never exceed the step; straights carry no interior points
    gaps = np.diff(np.concatenate([[0.0], smp.s_m]))
    kinds = [path.segments[int(np.searchsorted(_junction_s(path), s - 1e-9))].kind for s in smp.s_m]
    for g, k in zip(gaps, kinds):
        if k != "S":
            assert g <= step + 1e-9
    assert _max_chord_deviation(path, path.start[:2], smp.xy_m) <= tol + 1e-6


def test_l1_floor_and_quarter_turn_cap():
    assert arc_spacing_m(RHO, 0.5, l1_distance_m=60.0) == pytest.approx(ARC_STEP_L1_FRACTION * 60.0)
    assert arc_spacing_m(RHO, 0.5, l1_distance_m=500.0) == pytest.approx(math.pi * RHO / 2)
    assert arc_spacing_m(RHO, 40.0) == pytest.approx(math.pi * RHO / 2)


@pytest.mark.parametrize("path", [LSR, RLR], ids=["LSR", "RLR"])
def test_junctions_kept_and_last_is_arrival(path):
    smp = sample_waypoints(path, start_alt_m=50, target_alt_m=100, tolerance_m=1.0, min_spacing_m=3.0)
    for sj in _junction_s(path):
        assert np.any(np.abs(smp.s_m - sj) < 1e-9)
    assert np.allclose(smp.xy_m[-1], path.end[:2])
    assert smp.is_junction[-1] and smp.s_m[-1] == pytest.approx(path.length)
    assert smp.s_m[0] > 0  # the start is the aircraft, not a waypoint


def test_min_spacing_drops_tiny_segment_but_keeps_arrival():
    # a 1 m straight between two arcs: its two junctions are closer than the resolution
    path = DubinsPath(start=(0.0, 0.0, 0.0), segments=(Segment("L", 80.0), Segment("S", 1.0), Segment("R", 3.0)),
                      turn_radius=RHO, direction="cw")
    smp = sample_waypoints(path, start_alt_m=0, target_alt_m=0, tolerance_m=1.0, min_spacing_m=5.0)
    pts = np.vstack([path.start[:2], smp.xy_m])
    assert np.all(np.hypot(*np.diff(pts, axis=0).T) >= 5.0 - 1e-9)
    assert np.allclose(smp.xy_m[-1], path.end[:2])


def test_min_spacing_everywhere_on_real_paths():
    for path in (LSR, RLR):
        smp = sample_waypoints(path, start_alt_m=0, target_alt_m=0, tolerance_m=0.05, min_spacing_m=8.0)
        pts = np.vstack([path.start[:2], smp.xy_m])
        assert np.hypot(*np.diff(pts, axis=0).T).min() >= 8.0 - 1e-9


def test_very_short_path_is_one_waypoint_at_arrival():
    path = DubinsPath(start=(0.0, 0.0, 0.0), segments=(Segment("S", 1.5),), turn_radius=RHO)
    smp = sample_waypoints(path, start_alt_m=0, target_alt_m=0, min_spacing_m=4.0)
    assert len(smp) == 1 and np.allclose(smp.xy_m[0], (1.5, 0.0))


def test_default_min_spacing():
    assert default_min_spacing_m(22.0) == pytest.approx(4.4)
    assert default_min_spacing_m(5.0) == 2.0


def test_altitude_linear_ramp_within_gradient():
    s = np.linspace(0, 1000, 11)
    alt, reached, grad = altitude_profile(s, 1000.0, 100.0, 150.0, max_climb_gradient=0.1)
    assert reached and grad == pytest.approx(0.05)
    assert np.allclose(alt, 100 + 0.05 * s)


def test_altitude_too_short_is_absorbed_by_loiter_and_noted():
    smp = sample_waypoints(LSR, start_alt_m=100, target_alt_m=200, max_climb_gradient=0.1, min_spacing_m=2)
    assert not smp.altitude_reached
    assert smp.alt_m[-1] == pytest.approx(100 + 0.1 * LSR.length)
    assert np.all(np.diff(np.concatenate([[100.0], smp.alt_m])) <= 0.1 * np.diff(np.concatenate([[0.0], smp.s_m])) + 1e-9)
    assert smp.notes and "loiter climbs the remaining" in smp.notes[0]


def test_descent_uses_its_own_gradient():
    alt, reached, grad = altitude_profile(np.array([0.0, 500.0]), 500.0, 300.0, 100.0,
                                          max_climb_gradient=0.1, max_descent_gradient=0.2)
    assert not reached and grad == pytest.approx(-0.2) and alt[-1] == pytest.approx(200.0)


def test_sample_stations_include_end_exactly():
    s, j, _ = sample_stations(LSR, 1.0, 2.0)
    assert s[-1] == LSR.length and j[-1]
