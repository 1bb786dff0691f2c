"""The compiled kernel's candidate bounds (:mod:`loiterpath.dubins._scalar`): the polynomial that
stands in for atan2 is within its stated error, and the bounds it gives hold, in floating point,
around the turn lengths the kernel computes exactly (:func:`_scalar._arc`). A bound that were
wrong would drop the true shortest candidate; the bit-for-bit tests against the full walk would
then fail too, but only on the problems that happen to hit it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import _scalar

TWO_PI = 2.0 * math.pi
KERNELS = [pytest.param(lambda f: f, id="as-run")]
if _scalar.JIT:
    KERNELS.append(pytest.param(lambda f: f.py_func, id="interpreted"))


def test_polynomial_error_is_within_a_quarter_of_the_stated_bound():
    """max |z P(z^2) - atan z| on a dense grid of [0, 1] (the only range used: the octants fold
    onto it) is <= ATAN_ERR / 4, so ATAN_ERR also covers the rounding of the folds."""
    z = np.linspace(0.0, 1.0, 2_000_001)
    w = z * z
    p = np.zeros_like(z)
    for c in reversed(_scalar._ATAN_POLY):
        p = p * w + c
    assert np.max(np.abs(z * p - np.arctan(z))) <= _scalar.ATAN_ERR / 4


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("scale", [1e-9, 1.0, 3e7])
def test_angle_is_atan2_wrapped_as_the_kernel_wraps_it(kernel, scale):
    """_angle(y, x) is within ATAN_ERR of atan2(y, x) + (2 pi if negative), in every octant, on
    the axes (both signs of zero) and at any scale; NaN where both are zero."""
    angle = kernel(_scalar._angle)
    t = np.linspace(-math.pi, math.pi, 20001)
    pts = [(scale * math.sin(a), scale * math.cos(a)) for a in t]
    pts += [(0.0, scale), (-0.0, scale), (0.0, -scale), (-0.0, -scale), (scale, 0.0), (-scale, 0.0),
            (scale, -0.0), (-scale, -0.0)]
    for y, x in pts:
        want = math.atan2(y, x)
        want = want + TWO_PI if want < 0.0 else want
        got = angle(y, x, TWO_PI)
        assert abs(got - want) <= _scalar.ATAN_ERR, (y, x, got, want)
    assert math.isnan(angle(0.0, 0.0, TWO_PI)) and math.isnan(angle(-0.0, -0.0, TWO_PI))


_coord = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=3000, deadline=None, derandomize=True)
@given(ax=_coord, ay=_coord, bx=_coord, by=_coord, s=st.sampled_from([1.0, -1.0]),
       rho=st.floats(1e-3, 1e5), snap=st.sampled_from([0.0, 1e-13, 1e-9, 1e-6, 1e-3]),
       tilt=st.floats(-1e-5, 1e-5))
def test_bounds_hold_around_the_exact_turn(ax, ay, bx, by, s, rho, snap, tilt):
    """lb <= _arc <= ub for the same arguments, for any pair of vectors, including turns within
    the snap width of 0 and of 2 pi (b is a tilted by a tiny angle, so those are hit often)."""
    for kernel in (p.values[0] for p in KERNELS):
        bounds, arc = kernel(_scalar._arc_bounds), kernel(_scalar._arc)
        cases = [(bx, by), (ax * math.cos(tilt) - ay * math.sin(tilt), ax * math.sin(tilt) + ay * math.cos(tilt))]
        for ux, uy in cases:
            exact = arc(rho, s, ax, ay, ux, uy, snap, TWO_PI - snap, TWO_PI)
            lb, ub = bounds(rho, s, ax, ay, ux, uy, snap, TWO_PI - snap, TWO_PI)
            assert lb <= exact <= ub, (ax, ay, ux, uy, s, rho, snap, lb, exact, ub)
            assert kernel(_scalar._arc_lb)(rho, s, ax, ay, ux, uy, snap, TWO_PI - snap, TWO_PI) == lb


@pytest.mark.parametrize("kernel", KERNELS)
def test_bounds_are_tight_away_from_the_snaps(kernel):
    """Off the snap zones the bounds are within 2 ATAN_ERR * rho of each other (what makes them
    prune), and (-inf, inf) where the angle is unknown (a zero vector)."""
    bounds = kernel(_scalar._arc_bounds)
    rho = 50.0
    for a in np.linspace(0.01, TWO_PI - 0.01, 997):
        lb, ub = bounds(rho, 1.0, 1.0, 0.0, math.cos(a), math.sin(a), 1e-13, TWO_PI - 1e-13, TWO_PI)
        assert 0.0 < ub - lb <= 2.0 * _scalar.ATAN_ERR * rho * (1 + 1e-9)
        assert lb <= rho * a <= ub or abs(rho * a - lb) < 1e-9
    assert bounds(rho, 1.0, 0.0, 0.0, 1.0, 0.0, 1e-13, TWO_PI - 1e-13, TWO_PI) == (-math.inf, math.inf)
