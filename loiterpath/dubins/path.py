"""Path objects: immutable segments of a Dubins path and their geometry.

Frame: local, x east, y north, metres; heading theta in radians from +x, counter-clockwise,
wrapped to [0, 2*pi). "L" turns left (counter-clockwise), "R" right (clockwise), "S" is straight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

TWO_PI = 2.0 * math.pi
_KINDS = ("L", "R", "S")
_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}


@dataclass(frozen=True)
class Segment:
    """One piece of a path: ``kind`` "L", "R" or "S" and its ``length`` in metres (> 0)."""

    kind: str
    length: float

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"Segment kind must be 'L', 'R' or 'S', got {self.kind!r}")
        if not (math.isfinite(self.length) and self.length >= 0.0):
            raise ValueError(f"Segment length must be finite and >= 0, got {self.length!r}")


def advance(pose: tuple[float, float, float], kind: str, length: float, turn_radius: float):
    """Pose (x, y, theta) after flying ``length`` metres of ``kind`` from ``pose``."""
    x, y, th = pose
    k = _SIGN[kind]
    if k == 0.0:
        return (x + length * math.cos(th), y + length * math.sin(th), th % TWO_PI)
    th2 = th + k * length / turn_radius
    x2 = x + k * turn_radius * (math.sin(th2) - math.sin(th))
    y2 = y - k * turn_radius * (math.cos(th2) - math.cos(th))
    return (x2, y2, th2 % TWO_PI)


def tangent_heading(bearing, direction: str):
    """Math heading (rad) of a circle's tangent at ``bearing`` (rad, from its centre) when
    circulating in ``direction`` ("ccw" or "cw"); scalars or arrays."""
    return bearing + (math.pi / 2.0 if direction == "ccw" else -math.pi / 2.0)


@dataclass(frozen=True)
class DubinsPath:
    """A curvature-bounded path: a start pose and a sequence of segments flown at ``turn_radius``.

    ``direction`` is the circulation ("cw"/"ccw") at the arrival on a target circle, or None for a
    configuration-to-configuration path. Lengths are metres.
    """

    start: tuple[float, float, float]
    segments: tuple[Segment, ...]
    turn_radius: float
    direction: Optional[str] = None
    #: Poses at the start, the junctions and the end (see :attr:`junctions`): integrated with
    #: :func:`advance` from ``start`` on first use and cached (not set by ``__init__``; see
    #: :meth:`__getattr__`).
    _poses: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        start = tuple(float(v) for v in self.start)
        if len(start) != 3 or not all(math.isfinite(v) for v in start):
            raise ValueError(f"start must be three finite numbers (x, y, theta), got {self.start!r}")
        if not (math.isfinite(self.turn_radius) and self.turn_radius > 0):
            raise ValueError(f"turn_radius must be finite and > 0, got {self.turn_radius!r}")
        if self.direction not in (None, "cw", "ccw"):
            raise ValueError(f"direction must be 'cw', 'ccw' or None, got {self.direction!r}")
        segs = tuple(s for s in self.segments if s.length > 0.0)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "segments", segs)

    def __getattr__(self, name: str):
        """Lazy ``_poses``: called only when the attribute is not set yet (the first access)."""
        if name != "_poses":
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        try:
            pose = self.__dict__["start"]
            segs = self.__dict__["segments"]
            rho = self.__dict__["turn_radius"]
        except KeyError:  # a half-built instance (e.g. while unpickling)
            raise AttributeError(name) from None
        poses = [pose]
        for s in segs:
            pose = advance(pose, s.kind, s.length, rho)
            poses.append(pose)
        out = tuple(poses)
        object.__setattr__(self, "_poses", out)
        return out

    @property
    def word(self) -> str:
        """The segment kinds joined, e.g. "RSL"; "" for an empty path."""
        return "".join(s.kind for s in self.segments)

    @property
    def length(self) -> float:
        """Total length in metres."""
        return float(math.fsum(s.length for s in self.segments))

    @property
    def end(self) -> tuple[float, float, float]:
        """Final pose (x, y, theta) reached by integrating the segments from ``start``."""
        return self._poses[-1]

    @property
    def junctions(self) -> tuple[tuple[float, float, float], ...]:
        """Poses at the start, at every junction between segments, and at the end."""
        return self._poses

    def arc_centers(self) -> tuple[Optional[tuple[float, float]], ...]:
        """Centre (x, y) of each segment's turn circle, None for straight segments."""
        out = []
        for s, (x, y, th) in zip(self.segments, self._poses):
            k = _SIGN[s.kind]
            if k == 0.0:
                out.append(None)
            else:
                out.append((x - k * self.turn_radius * math.sin(th), y + k * self.turn_radius * math.cos(th)))
        return tuple(out)

    def pose_at(self, s) -> np.ndarray:
        """Poses (n, 3) of x, y, theta at arc lengths ``s`` (metres, clipped to [0, length])."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        out = np.empty((s.size, 3))
        if not self.segments:
            out[:] = self.start
            return out
        bounds = np.cumsum([0.0] + [seg.length for seg in self.segments])
        idx = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.segments) - 1)
        poses = np.asarray(self._poses[:-1])
        kinds = np.array([_SIGN[seg.kind] for seg in self.segments])
        x0, y0, th0 = poses[idx, 0], poses[idx, 1], poses[idx, 2]
        ds = s - bounds[idx]
        k = kinds[idx]
        rho = self.turn_radius
        th = th0 + k * ds / rho
        turning = k != 0.0
        kk = np.where(turning, k, 1.0)
        out[:, 0] = np.where(turning, x0 + kk * rho * (np.sin(th) - np.sin(th0)), x0 + ds * np.cos(th0))
        out[:, 1] = np.where(turning, y0 - kk * rho * (np.cos(th) - np.cos(th0)), y0 + ds * np.sin(th0))
        out[:, 2] = np.mod(th, TWO_PI)
        return out

    def sample(self, step: float) -> np.ndarray:
        """Poses (n, 3) at arc lengths 0, step, 2*step, ... below ``length``, plus the exact end."""
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step must be finite and > 0, got {step!r}")
        total = self.length
        s = np.arange(0.0, total, step) if total > 0 else np.zeros(1)
        pts = self.pose_at(s)
        if total > 0:
            pts = np.vstack([pts, np.asarray(self.end)[None, :]])
        return pts

    def to_dict(self) -> dict:
        """A JSON-ready description (start, segments, turn radius, direction)."""
        return {
            "start": list(self.start),
            "segments": [[s.kind, s.length] for s in self.segments],
            "turn_radius": self.turn_radius,
            "direction": self.direction,
            "word": self.word,
            "length": self.length,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "DubinsPath":
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                start=tuple(d["start"]),
                segments=tuple(Segment(str(k), float(v)) for k, v in d["segments"]),
                turn_radius=float(d["turn_radius"]),
                direction=d.get("direction"),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed path description: {exc}") from exc
