"""Input validation for the solver: ValueError messages name the argument."""

from __future__ import annotations

import math

import numpy as np

DIRECTIONS = ("cw", "ccw", "either")


def pose(name: str, value) -> tuple[float, float, float]:
    """A finite (x, y, theta) triple."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be three numbers (x, y, theta), got {value!r}") from exc
    if arr.shape != (3,):
        raise ValueError(f"{name} must be three numbers (x, y, theta), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def point(name: str, value) -> tuple[float, float]:
    """A finite (x, y) pair."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be two numbers (x, y), got {value!r}") from exc
    if arr.shape != (2,):
        raise ValueError(f"{name} must be two numbers (x, y), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return (float(arr[0]), float(arr[1]))


def positive(name: str, value) -> float:
    """A finite number > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number > 0, got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def direction(value) -> str:
    """One of "cw", "ccw", "either"."""
    if value not in DIRECTIONS:
        raise ValueError(f"direction must be one of {DIRECTIONS}, got {value!r}")
    return value


def batch(name: str, value, n_cols: int | None, n: int | None = None) -> np.ndarray:
    """A float array of shape (N, n_cols) (or (N,) when n_cols is None), broadcast from one row.

    A single row ((n_cols,) or a scalar) is broadcast to N rows when ``n`` is given.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if n_cols is None:
        if arr.ndim == 0 and n is not None:
            arr = np.full(n, float(arr))
        if arr.ndim != 1:
            raise ValueError(f"{name} must have shape (N,) or be a scalar, got shape {arr.shape}")
    else:
        if arr.ndim == 1 and arr.shape[0] == n_cols and n is not None:
            arr = np.broadcast_to(arr, (n, n_cols))
        if arr.ndim != 2 or arr.shape[1] != n_cols:
            raise ValueError(f"{name} must have shape (N, {n_cols}), got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} has {arr.shape[0]} rows, expected {n}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr
