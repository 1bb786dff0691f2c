"""The vector ops of the shared formulas agree with the scalar ones bit for bit, element by element."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from loiterpath.dubins import _families as fam

_SNAP = 1e-9
# Angles where the wrap and the snap decide: signed zeros, the snap and 2*pi boundaries (and their
# neighbouring floats), the range ends of atan2, and NaN.
_EDGES = [0.0, -0.0, _SNAP, -_SNAP, fam.TWO_PI - _SNAP, _SNAP - fam.TWO_PI, math.pi, -math.pi, 1e-300,
          -1e-300, 5e-324, -5e-324, math.nan]
_EDGES += [math.nextafter(a, s) for a in _EDGES[2:6] for s in (-math.inf, math.inf)]


def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=float).view(np.uint64)


def _check_wrap(angles):
    snap = np.full(len(angles), _SNAP)
    got = fam.VECTOR.wrap(np.array(angles, dtype=float), snap)
    want = [fam.SCALAR.wrap(a, _SNAP) for a in angles]
    assert np.array_equal(_bits(got), _bits(want))


def test_wrap_matches_scalar_at_the_edges():
    _check_wrap(_EDGES)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=50))
def test_wrap_matches_scalar(angles):
    _check_wrap(angles)
