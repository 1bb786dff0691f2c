"""The wind the plan uses: the user's, else the autopilot's own estimate, and where it came from.

ArduPilot sends ``WIND`` (direction the wind blows *from*, compass degrees; speed m/s); PX4 sends
``WIND_COV`` (``wind_x`` north and ``wind_y`` east, the air's velocity, m/s). The planner takes the
air's velocity as (east, north) m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence

#: the autopilot's estimate is taken as calm below this speed (m/s): EKF noise, not wind
CALM_MS = 0.3


@dataclass(frozen=True)
class WindEstimate:
    """Wind as the air's velocity, (east, north) m/s, and its source: "given", "ArduPilot WIND",
    "PX4 WIND_COV" or "none (calm assumed)"."""

    east_ms: float
    north_ms: float
    source: str

    @property
    def vector(self) -> tuple[float, float]:
        return (self.east_ms, self.north_ms)

    @property
    def speed_ms(self) -> float:
        return math.hypot(self.east_ms, self.north_ms)

    @property
    def from_deg(self) -> float:
        """Compass direction the wind blows from (deg)."""
        return math.degrees(math.atan2(-self.east_ms, -self.north_ms)) % 360.0

    def describe(self) -> str:
        if self.speed_ms < 1e-9:
            return f"wind: calm ({self.source})"
        return f"wind: {self.speed_ms:.1f} m/s from {self.from_deg:03.0f} deg ({self.source})"


def wind_from_message(msg: Any) -> Optional[WindEstimate]:
    """The air's velocity from an ArduPilot WIND or a PX4 WIND_COV message; None when unusable."""
    mtype = msg.get_type()
    if mtype == "WIND":
        speed, frm = float(msg.speed), float(msg.direction)
        if not (math.isfinite(speed) and math.isfinite(frm)) or speed < 0:
            return None
        if speed < CALM_MS:
            return WindEstimate(0.0, 0.0, "ArduPilot WIND")
        a = math.radians(frm)
        return WindEstimate(-speed * math.sin(a), -speed * math.cos(a), "ArduPilot WIND")
    if mtype == "WIND_COV":
        north, east = float(msg.wind_x), float(msg.wind_y)
        if not (math.isfinite(north) and math.isfinite(east)):
            return None
        if math.hypot(north, east) < CALM_MS:
            return WindEstimate(0.0, 0.0, "PX4 WIND_COV")
        return WindEstimate(east, north, "PX4 WIND_COV")
    return None


def choose_wind(given: Optional[Sequence[float]], vehicle_msg: Any) -> WindEstimate:
    """The user's wind when given (even calm, if given explicitly), else the vehicle's, else calm."""
    if given is not None:
        e, n = (float(v) for v in given)
        return WindEstimate(e, n, "given")
    if vehicle_msg is not None:
        est = wind_from_message(vehicle_msg)
        if est is not None:
            return est
    return WindEstimate(0.0, 0.0, "none (calm assumed: the vehicle sent no wind estimate)")
