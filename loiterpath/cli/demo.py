"""``loiterpath demo``: the main job end to end on a simulator, with every output kept."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import InputError
from ..progress import TerminalProgress


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="fly the whole job on a simulator: take off, hold, route to a sensor, loiter, check",
        description="Start the embedded simulator (or ArduPlane SITL with --arduplane), take off to a holding "
                    "point, route to a sensor about 1.5 km away with the 'loiterpath fly' flow (predicted pose, "
                    "shortest flyable path, verified upload, AUTO), loiter the turns, check the track, and "
                    "leave the mission files, the plan, the track (.tlog) and the report with its plot in "
                    "the output folder. Exit 0 when the check passed, 1 otherwise.",
        epilog="examples:\n"
               "  loiterpath demo\n"
               "  loiterpath demo --out run1 --direction cw --turns 2\n"
               "  loiterpath demo --arduplane ~/ardupilot/build/sitl/bin/arduplane --speedup 10",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("--out", default="loiterpath-demo", metavar="DIR",
                   help="output folder (created if needed; default ./loiterpath-demo)")
    p.add_argument("--arduplane", default=None, metavar="PATH",
                   help="run against this ArduPlane SITL binary instead of the embedded simulator")
    p.add_argument("--speedup", type=float, default=None, metavar="N",
                   help="simulation speed-up (default 20 on the embedded simulator, 10 on ArduPlane SITL)")
    p.add_argument("--direction", choices=("cw", "ccw", "either"), default="either",
                   help="loiter direction over the sensor (default: whichever path is shorter)")
    p.add_argument("--turns", type=int, default=1, metavar="N", help="loiter turns over the sensor (default 1)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="embedded simulator's random seed (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..demo import run_demo

    if args.speedup is not None and not (math.isfinite(args.speedup) and args.speedup > 0):
        raise InputError(f"--speedup must be > 0, got {args.speedup:g}")
    if not 1 <= args.turns <= 255:
        raise InputError(f"--turns must be 1..255, got {args.turns}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    bar = TerminalProgress(quiet=args.quiet)
    try:
        res = run_demo(out, arduplane=args.arduplane, speedup=args.speedup, direction=args.direction,
                       turns=args.turns, seed=args.seed, progress=bar)
    finally:
        bar.close()
    for line in res.summary_lines():
        print(line)
    print(f"outputs in {out}/: " + ", ".join(sorted(Path(p).name for p in res.files.values())))
    sys.stdout.flush()
    return 0 if res.passed else 1
