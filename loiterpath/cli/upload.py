"""``loiterpath upload FILE --connect URL``: upload a mission file and verify it by download."""

from __future__ import annotations

from ..errors import OperationError
from ..progress import TerminalProgress
from ._link_args import add_link_arguments, vehicle_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "upload", help="upload a mission file to a vehicle and verify it by download",
        description="Upload a mission (.waypoints, .plan or plan .json) over MAVLink. Success is reported "
                    "only after the mission read back from the vehicle matches the one sent.",
        epilog="example: loiterpath upload mission.waypoints --connect udpin:127.0.0.1:14550")
    p.add_argument("file", metavar="FILE", help="mission file (.waypoints, .plan or a loiterpath plan .json)")
    add_link_arguments(p)
    p.add_argument("--retries", type=int, default=5, help="retries per message (default 5, as the spec)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..files import read_mission
    from ..link import upload

    read_mission(args.file)  # bad file: exit 2 before touching the vehicle
    bar = TerminalProgress(quiet=args.quiet)
    with vehicle_session(args, bar, mission_touched=True) as link:
        conv = "ardupilot" if link.autopilot == "ardupilot" else "px4"
        mission = read_mission(args.file, autopilot=conv)
        res = upload(link, mission, retries=args.retries, progress=bar)
    if not res.verified:  # upload() verifies; never report success otherwise
        raise OperationError("upload finished but was not verified by download")
    print(f"uploaded {res.count} item(s) to system {link.target_system} ({link.autopilot}) and verified by "
          f"download: {res.upload_s:.2f} s upload + {res.verify_s:.2f} s verify"
          + (f" ({res.repeated_requests} repeated request(s), {res.resent} re-sent)"
             if res.repeated_requests or res.resent else ""))
    for note in res.notes:
        print(f"note: {note}")
    return 0
