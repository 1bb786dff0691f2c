"""Shared values for the link tests (imported by name: no two test folders share it)."""

from __future__ import annotations

from loiterpath.mission.items import Mission, MissionItem

HOME = (-35.363262, 149.165237, 584.0)


def make_mission(n_nav: int = 5, autopilot: str = "ardupilot", *, loiter: bool = True) -> Mission:
    """A mission with ``n_nav`` items after home (ArduPilot) or in total (PX4)."""
    items = []
    if autopilot == "ardupilot":
        items.append(MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]))
    nwp = n_nav - 1 if loiter else n_nav
    for i in range(nwp):
        items.append(MissionItem(16, lat_deg=HOME[0] + 1e-4 * (i + 1), lon_deg=HOME[1] + 2e-4 * i,
                                 alt_m=100.0 + 0.25 * i))
    if loiter:
        cmd = 18 if autopilot == "ardupilot" else 19
        items.append(MissionItem(cmd, param1=2.0, param3=-123.0 if cmd == 18 else -120.0, param4=1.0,
                                 lat_deg=HOME[0] + 0.01, lon_deg=HOME[1] + 0.01, alt_m=100.0))
    return Mission(tuple(items), autopilot)
