"""``loiterpath solve``: the shortest Dubins path from a pose to a loiter circle, in a local frame.

Local frame: x east, y north, metres. Headings on the command line and in the output are compass
degrees (from north, clockwise); the solver works in radians from +x counter-clockwise.
"""

from __future__ import annotations

import argparse
import json
import math

from ..errors import InputError

EXAMPLE = """\
example:
  loiterpath solve --start 0,-500 --heading 90 --center 0,0 --radius 120 --turn-radius 60 \\
      --direction cw

  Positions are X,Y in metres (x east, y north) in any local frame; --heading is the compass
  heading in degrees (0 north, 90 east). --method dbm uses the discretisation baseline DBM(N)
  (--levels N arrival angles) instead of the exact solver; --json prints a JSON object.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "solve", help="shortest flyable path from a pose to a loiter circle (local metres)",
        description="Compute the shortest Dubins path from a start pose to a circle, arriving "
                    "tangent to it, and print its word, length, segments and end pose.",
        epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--start", required=True, metavar="X,Y", help="start position (m, x east, y north)")
    p.add_argument("--heading", required=True, metavar="DEG", help="start compass heading (deg)")
    p.add_argument("--center", required=True, metavar="X,Y", help="circle centre (m)")
    p.add_argument("--radius", required=True, metavar="M", help="circle radius (m, > 0)")
    p.add_argument("--turn-radius", required=True, metavar="M", help="minimum turn radius (m, > 0)")
    p.add_argument("--direction", choices=("cw", "ccw", "either"), default="either",
                   help="circulation on arrival seen from above (default: either, the shorter)")
    p.add_argument("--method", choices=("analytic", "dbm"), default="analytic",
                   help="exact solver (default) or the discretisation baseline DBM")
    p.add_argument("--levels", metavar="N", default=None,
                   help="arrival angles sampled by --method dbm (default 360)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")
    p.set_defaults(func=run)


def _number(text, what: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, got {text!r}")
    return v


def _positive(text, what: str) -> float:
    v = _number(text, what)
    if v <= 0.0:
        raise InputError(f"{what} must be > 0, got {text!r}")
    return v


def _xy(text: str, what: str) -> tuple[float, float]:
    parts = str(text).split(",")
    if len(parts) != 2:
        raise InputError(f"{what} must be X,Y in metres, got {text!r}")
    return _number(parts[0].strip(), what), _number(parts[1].strip(), what)


def _levels(text) -> int:
    if text is None:
        return 360
    try:
        v = int(str(text).strip())
    except ValueError:
        raise InputError(f"--levels must be a whole number >= 1, got {text!r}") from None
    if v < 1:
        raise InputError(f"--levels must be a whole number >= 1, got {text!r}")
    return v


def run(args) -> int:
    from ..dubins import dbm_path_to_circle, shortest_path_to_circle
    from ..geo import compass_to_math, math_to_compass

    x0, y0 = _xy(args.start, "--start")
    heading = _number(args.heading, "--heading")
    center = _xy(args.center, "--center")
    radius = _positive(args.radius, "--radius")
    rho = _positive(args.turn_radius, "--turn-radius")
    if args.method == "analytic" and args.levels is not None:
        raise InputError("--levels only applies to --method dbm")
    levels = _levels(args.levels)
    start = (x0, y0, float(compass_to_math(heading)))
    try:
        if args.method == "dbm":
            path = dbm_path_to_circle(start, center, radius, rho, levels=levels, direction=args.direction)
        else:
            path = shortest_path_to_circle(start, center, radius, rho, direction=args.direction)
    except ValueError as exc:  # the solver names the argument
        raise InputError(str(exc)) from None
    ex, ey, eth = path.end
    end_heading = float(math_to_compass(eth))
    method = "analytic" if args.method == "analytic" else f"dbm({levels})"
    if args.json:
        doc = {
            "method": method,
            "word": path.word,
            "length": path.length,
            "direction": path.direction,
            "start": {"x": x0, "y": y0, "heading_deg": heading},
            "center": {"x": center[0], "y": center[1]},
            "radius": radius,
            "turn_radius": rho,
            "segments": [{"kind": s.kind, "length": s.length} for s in path.segments],
            "end": {"x": ex, "y": ey, "heading_deg": end_heading},
        }
        print(json.dumps(doc, indent=2))
        return 0
    names = {"L": "left turn", "R": "right turn", "S": "straight"}
    print(f"{path.word or '(none)'}  {path.length:.3f} m  arriving {path.direction}  [{method}]")
    for i, s in enumerate(path.segments, 1):
        print(f"  {i}. {s.kind}  {s.length:12.3f} m  {names[s.kind]}")
    print(f"end: x {ex:.3f} m, y {ey:.3f} m, heading {end_heading:.2f} deg")
    return 0
