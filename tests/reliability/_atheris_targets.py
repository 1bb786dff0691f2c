"""atheris (libFuzzer) targets, run in a child process by test_atheris_fuzz.py (optional extra ``fuzz``).

Usage: python _atheris_targets.py TARGET WORKDIR [libFuzzer flags...]; TARGET is ``missions``,
``tracks``, ``solver`` or ``all`` (the first byte picks one of the three: one process, one start-up). An uncaught exception (anything but ValueError / InputError) or a time-out is a
finding: libFuzzer writes the input to WORKDIR and exits non-zero.
"""

from __future__ import annotations

import math
import os
import sys

import atheris

# dependencies first, uninstrumented (instrumenting pymavlink's generated dialect alone takes minutes)
import numpy  # noqa: E402,F401
import pyproj  # noqa: E402,F401
from pymavlink import DFReader, mavutil, mavwp  # noqa: E402,F401
from pymavlink.dialects.v20 import ardupilotmega  # noqa: E402,F401

with atheris.instrument_imports(include=["loiterpath"]):
    from loiterpath.check import read_track
    from loiterpath.dubins import shortest_path_to_circle
    from loiterpath.files import read_mission

TARGET, WORKDIR = sys.argv[1], sys.argv[2]
MISSION_SUFFIXES = (".waypoints", ".plan", ".json")
TRACK_SUFFIXES = (".tlog", ".csv", ".bin")
SEEDS = {
    ".waypoints": b"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.36\t149.16\t584\t1\n"
                  b"1\t0\t3\t16\t0\t5\t0\t0\t-35.35\t149.15\t100\t1\n",
    ".plan": b'{"fileType": "Plan", "version": 1, "groundStation": "QGroundControl", "mission": {"version": 2, '
             b'"firmwareType": 3, "vehicleType": 1, "cruiseSpeed": 22, "hoverSpeed": 5, "plannedHomePosition": '
             b'[-35.36, 149.16, 584], "items": [{"type": "SimpleItem", "autoContinue": true, "command": 16, '
             b'"doJumpId": 1, "frame": 3, "params": [0, 0, 0, null, -35.35, 149.15, 100]}]}, '
             b'"geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2}}',
    ".csv": b"t_s,lat,lon,alt_m\n0,-35.36,149.16,100\n1,-35.3601,149.1601,100\n",
}


def _write(suffix: str, data: bytes) -> str:
    path = os.path.join(WORKDIR, f"input{suffix}")
    with open(path, "wb") as fh:
        fh.write(data)
    return path


def missions(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    suffix = MISSION_SUFFIXES[fdp.ConsumeIntInRange(0, 2)]
    body = fdp.ConsumeBytes(fdp.remaining_bytes())
    if fdp.remaining_bytes() == 0 and len(body) < 4:
        body = SEEDS.get(suffix, b"") + body
    try:
        read_mission(_write(suffix, body))
    except ValueError:
        pass


def tracks(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    suffix = TRACK_SUFFIXES[fdp.ConsumeIntInRange(0, 1)]
    try:
        read_track(_write(suffix, fdp.ConsumeBytes(fdp.remaining_bytes())))
    except ValueError:
        pass


def solver(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    s = 10.0 ** fdp.ConsumeFloatInRange(-3.0, 6.0)
    vals = [fdp.ConsumeFloatInRange(-1.0, 1.0) * s for _ in range(4)]
    r = 10.0 ** fdp.ConsumeFloatInRange(-3.0, 6.0)
    rho = [r, r / 2, 10.0 ** fdp.ConsumeFloatInRange(-3.0, 6.0)][fdp.ConsumeIntInRange(0, 2)]
    th = fdp.ConsumeIntInRange(-4, 4) * math.pi / 2 + [0.0, 1e-12, -1e-12][fdp.ConsumeIntInRange(0, 2)]
    direction = ("cw", "ccw", "either")[fdp.ConsumeIntInRange(0, 2)]
    start, centre = (vals[0], vals[1], th), (vals[2], vals[3])
    span = max(*(abs(v) for v in vals), math.hypot(start[0] - centre[0], start[1] - centre[1]) + r)
    if span > 1e6 * min(r, rho):
        return                        # beyond 1e6 radii: see the xfail tests in test_hostile_solver.py
    try:
        path = shortest_path_to_circle(start, centre, r, rho, direction)
    except ValueError:
        return
    x, y, _ = path.end
    mag = max(abs(v) for v in (*vals, r, rho, 1.0))
    if not (math.isfinite(path.length) and abs(math.hypot(x - centre[0], y - centre[1]) - r) <= 1e-8 * mag):
        raise AssertionError(f"off the circle: {start} {centre} {r} {rho} {direction} -> {path}")


def all_targets(data: bytes) -> None:
    if data:
        (missions, tracks, solver)[data[0] % 3](data[1:])


if __name__ == "__main__":
    fn = {"missions": missions, "tracks": tracks, "solver": solver, "all": all_targets}[TARGET]
    atheris.Setup([sys.argv[0], *sys.argv[3:]], fn)
    atheris.Fuzz()
