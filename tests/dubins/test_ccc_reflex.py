"""The CCC candidates whose middle turn is clearly below pi are dropped (``_families.REFLEX_SLACK``):
Dubins' condition (an optimal CCC path's middle arc exceeds pi) says they are never the shortest.
Checked here against the candidates themselves, computed with the drop turned off: none of them
is the answer or ties with it, and dropping them changes no answer. Also the geometry the
compiled kernel's root bound rests on: a root's kept candidate turns 2 pi - phi on the middle
circle."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import _families as fam
from loiterpath.dubins import _scalar
from loiterpath.dubins import shortest_path_to_circle
from loiterpath.dubins.circle import _solve_reference

from reference import RATIO_REGIMES, START_REGIMES, random_suite

#: The middle turns the drop covers (rad): sin(b) > REFLEX_SLACK / 4, b < pi.
B_LO = math.asin(fam.REFLEX_SLACK / 4.0)
B_HI = math.pi - B_LO


def _problems():
    for i, ratio in enumerate(RATIO_REGIMES):
        for j, where in enumerate(START_REGIMES):
            yield from random_suite(ratio, where, 60, 7100 + 10 * i + j)


def _ccc_candidates(q, direction):
    """Every CCC candidate of the problem (drop off): (length, middle turn (rad)) pairs."""
    (x0, y0, th0), (cx, cy) = q["start"], q["center"]
    r, rho = q["radius"], q["turn_radius"]
    px, py = x0 - cx, y0 - cy
    hx, hy = math.cos(th0), math.sin(th0)
    _, tol, *_ = fam.tolerances(fam.SCALAR, x0, y0, cx, cy, px, py, r, rho)
    ctx = fam.context(fam.SCALAR, px, py, hx, hy, r, rho, tol)
    sigmas = {"cw": (-1.0,), "ccw": (1.0,), "either": (1.0, -1.0)}[direction]
    out = []
    for name, params, _ in fam.plan(sigmas):
        if name == "ccc":
            s1, sigma = params
            c1x, c1y, R1 = ctx[("c1", s1)]
            for L, _, g2, _ in fam.ccc(fam.SCALAR, c1x, c1y, R1, hx, hy, r, rho, s1, sigma, tol):
                if L < math.inf:
                    out.append((L, g2 / rho))
    return out


def test_dropped_candidates_are_clearly_longer_than_the_answer(monkeypatch):
    """Every candidate the drop covers is longer than the answer by more than 1e-9 (relative): far
    outside the tie threshold (TIE_REL), so it could never have been picked."""
    answers = {}
    for i, q in enumerate(_problems()):
        answers[i] = shortest_path_to_circle(q["start"], q["center"], q["radius"], q["turn_radius"], "either").length
    monkeypatch.setattr(fam, "REFLEX_SLACK", math.inf)
    covered = 0
    for i, q in enumerate(_problems()):
        for L, b in _ccc_candidates(q, "either"):
            if B_LO < b < B_HI:
                covered += 1
                assert L > answers[i] * (1.0 + 1e-9), (q, L, b, answers[i])
    assert covered > 200, covered  # the check saw real candidates


@pytest.mark.parametrize("direction", ["cw", "ccw", "either"])
def test_dropping_them_changes_no_answer(monkeypatch, direction):
    """The full walk with and without the drop returns the same floats."""
    args = [(*q["start"], *q["center"], q["radius"], q["turn_radius"]) for q in _problems()]
    kept = [_solve_reference(*a, direction) for a in args]
    monkeypatch.setattr(fam, "REFLEX_SLACK", math.inf)
    assert [_solve_reference(*a, direction) for a in args] == kept


# ------------------------------------------------------------------ the compiled kernel's root bound

_TWO_PI = 2.0 * math.pi


@settings(max_examples=400, deadline=None, derandomize=True)
@given(r=st.floats(0.5, 500.0), ratio=st.floats(0.2, 5.0), dist=st.floats(0.0, 5.0),
       bearing=st.floats(0.0, _TWO_PI), heading=st.floats(-math.pi, math.pi),
       direction=st.sampled_from(["cw", "ccw"]))
def test_kept_candidates_of_a_root_have_the_reflex_middle_turn(r, ratio, dist, bearing, heading, direction):
    """What the kernel's root bound assumes (``_scalar.PHI_ERR``, ``reflex_phi``): where the angle phi
    at the middle circle (2 atan2(dd / 2, hd), estimated by _angle) is away from 0 and pi, every
    candidate of the root that is kept turns 2 pi - phi on the middle circle, and the other one
    is dropped."""
    rho = r * ratio
    start = (dist * rho * math.cos(bearing), dist * rho * math.sin(bearing), heading)
    seen = []
    arcs = fam._ccc_arcs

    def spy(ops, s1, K, cchi, schi, ex, ey, c1x, c1y, hh, dd, hx, hy, f, rho_, snap):
        out = arcs(ops, s1, K, cchi, schi, ex, ey, c1x, c1y, hh, dd, hx, hy, f, rho_, snap)
        seen.append((K + math.hypot(c1x, c1y), hh, dd, rho_, out))
        return out

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fam, "_ccc_arcs", spy)
        _solve_reference(*start, 0.0, 0.0, r, rho, direction)
    ph_lo = _scalar.reflex_phi(fam.REFLEX_SLACK)
    for reach, hh, dd, rho_, out in seen:
        ph = 2.0 * _scalar._angle(0.5 * dd, hh, _TWO_PI)
        if reach > _scalar.ROOT_GUARD * rho_ or not ph_lo < ph < math.pi - ph_lo:
            continue
        kept = [g2 for L, _, g2, _ in out if L < math.inf]
        assert len(kept) <= 1, out
        for g2 in kept:
            assert g2 >= rho_ * (_TWO_PI - (ph + _scalar.PHI_ERR)), (g2 / rho_, ph)
            assert abs(g2 / rho_ - (_TWO_PI - 2.0 * math.atan2(0.5 * dd, hh))) < 1e-9
