"""The loiters of a tour, in the local frame, and their validation.

Local frame x east, y north (m); radius_m is the circle to be flown (m), turns whole or not,
direction "cw", "ccw" or "either" (seen from above), alt_m above home (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

DIRECTIONS = ("cw", "ccw", "either")


@dataclass(frozen=True)
class Loiter:
    """One sensor's loiter: centre (``x_m``, ``y_m``), flown ``radius_m``, ``turns``, ``direction``,
    ``alt_m``; ``name`` for reports."""

    x_m: float
    y_m: float
    radius_m: float
    turns: float = 1.0
    direction: str = "either"
    alt_m: float = 100.0
    name: str = ""

    def __post_init__(self) -> None:
        for field in ("x_m", "y_m", "radius_m", "turns", "alt_m"):
            v = getattr(self, field)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"loiter {self.name or '?'}: {field} must be a finite number, got {v!r}")
            object.__setattr__(self, field, float(v))
        if self.radius_m <= 0.0:
            raise InputError(f"loiter {self.name or '?'}: radius_m must be > 0, got {self.radius_m:g}")
        if self.turns < 0.0:
            raise InputError(f"loiter {self.name or '?'}: turns must be >= 0, got {self.turns:g}")
        if self.direction not in DIRECTIONS:
            raise InputError(f"loiter {self.name or '?'}: direction must be one of {', '.join(DIRECTIONS)}, "
                             f"got {self.direction!r}")

    @property
    def sigmas(self) -> tuple[float, ...]:
        """The allowed circulations, +1 ccw, -1 cw."""
        return {"ccw": (1.0,), "cw": (-1.0,), "either": (1.0, -1.0)}[self.direction]

    @property
    def turns_m(self) -> float:
        """Length (m) of the required turns."""
        return 2.0 * math.pi * self.radius_m * self.turns
