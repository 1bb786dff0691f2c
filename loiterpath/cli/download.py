"""``loiterpath download --connect URL -o FILE``: read the vehicle's mission into a file."""

from __future__ import annotations

from ..progress import TerminalProgress
from ._link_args import add_link_arguments, vehicle_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "download", help="download the vehicle's mission to a file",
        description="Download the mission over MAVLink and write it as .waypoints or .plan (ArduPilot: "
                    "item 0 is the vehicle's home).",
        epilog="example: loiterpath download --connect udpin:127.0.0.1:14550 -o onboard.waypoints")
    add_link_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="output file (.waypoints or .plan)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..files import check_mission_output_path, write
    from ..link import download

    check_mission_output_path(args.output)  # .waypoints or .plan, in a writable folder
    bar = TerminalProgress(quiet=args.quiet)
    with vehicle_session(args, bar, mission_touched=False) as link:
        mission = download(link, progress=bar)
    path = write(mission, args.output)
    n = len(mission.nav_items)
    print(f"downloaded {len(mission.items)} item(s) ({n} after home)" if mission.has_home
          else f"downloaded {n} item(s)", f"from system {link.target_system} ({link.autopilot}) to {path}")
    return 0
