"""``loiterpath sim``: run the embedded ArduPlane-like simulator until Ctrl-C."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Optional, TextIO

from ..errors import InputError
from ._args import finite_floats

EXAMPLE = """example:
  loiterpath sim --listen udpin:127.0.0.1:14550 --home 47.397742,8.545594,488 --speedup 20
  loiterpath sim --out udpout:127.0.0.1:14550 --out udpout:127.0.0.1:14540
    sends to QGroundControl (UDP 14550) and MAVSDK (UDP 14540), which then find it by themselves
  then, e.g.: mavproxy.py --master udpout:127.0.0.1:14550   (or pymavlink: mavutil.mavlink_connection(
  "udpout:127.0.0.1:14550")); tcp:127.0.0.1:5760 listens for TCP clients instead"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sim", help="run the embedded fixed-wing simulator (ArduPlane-like MAVLink on loopback)",
        description="Run the embedded simulator: a fixed-wing that behaves like ArduPlane behind a MAVLink 2 "
                    "server on loopback, until Ctrl-C.",
        epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--listen", action="append", metavar="ADDR",
                   help="udpin:127.0.0.1:PORT or tcp:127.0.0.1:PORT (repeatable; default udpin:127.0.0.1:14550 "
                        "unless --out is given)")
    p.add_argument("--out", action="append", default=[], metavar="ADDR",
                   help="udpout:127.0.0.1:PORT: send heartbeats and telemetry there from the start, as ArduPilot "
                        "SITL and MAVProxy --out do, and answer what comes back (repeatable)")
    p.add_argument("--home", default="47.397742,8.545594,488", metavar="LAT,LON,ALT",
                   help="home: latitude, longitude (degrees) and altitude (m AMSL)")
    p.add_argument("--speedup", type=float, default=20.0, help="sim seconds per real second (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (gusts, GPS noise)")
    p.add_argument("--wind-from", type=float, default=0.0, metavar="DEG", help="direction the wind blows FROM (deg)")
    p.add_argument("--wind-speed", type=float, default=0.0, metavar="MS", help="steady wind speed (m/s)")
    p.add_argument("--gust", type=float, default=0.0, metavar="MS", help="gust standard deviation (m/s)")
    p.add_argument("--gps-noise", type=float, default=0.0, metavar="M", help="GPS position noise (m, 1 sigma)")
    p.add_argument("--airborne", metavar="LAT,LON,ALT,HDG",
                   help="start flying at this position, altitude above home (m) and compass heading (deg)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="ArduPlane parameter (repeatable)")
    p.add_argument("--signing-key", metavar="K",
                   help="require MAVLink 2 signing: 64 hex digits, or a passphrase (key = SHA-256 of it, as MAVProxy)")
    p.add_argument("--quiet", action="store_true", help="no status line")
    p.set_defaults(func=run)


def signing_key(text: Optional[str]) -> Optional[bytes]:
    """64 hex digits -> those 32 bytes; any other text -> SHA-256 of it (MAVProxy's passphrase rule,
    the same as ``loiterpath.link``'s)."""
    if text is None:
        return None
    from ..link.connection import signing_key_bytes

    return signing_key_bytes(text)


def _params(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for it in items:
        name, sep, val = it.partition("=")
        try:
            out[name.strip()] = float(val)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise InputError(f"--param must look like NAME=VALUE, got {it!r}")
        if not math.isfinite(out[name.strip()]):
            raise InputError(f"--param {name.strip()}: the value must be a finite number, got {val!r}")
    return out


def _check_numbers(args: argparse.Namespace) -> None:
    """One line naming the option for a number the simulator cannot take (exit 2)."""
    for opt, value in (("--gust", args.gust), ("--gps-noise", args.gps_noise), ("--wind-speed", args.wind_speed)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{opt} must be a finite number >= 0, got {value}")
    if not math.isfinite(args.wind_from):
        raise InputError(f"--wind-from must be a finite direction in degrees, got {args.wind_from}")
    if not 0 <= args.seed < 2**63:
        raise InputError(f"--seed must be an integer 0 or more, got {args.seed}")


def _status(handle, stream: TextIO) -> None:
    with handle.lock:
        v = handle.vehicle
        s = v.state()
        links = len(handle.server.links)
        line = (f"\rt={s.time_s:8.1f}s mode={int(v.mode):2d} {'ARMED' if v.armed else 'disarmed'} "
                f"seq={int(v.current_seq):3d} alt={s.rel_alt_m:6.1f}m gs={s.groundspeed_ms:5.1f}m/s links={links}  ")
    stream.write(line)
    stream.flush()


def run(args: argparse.Namespace) -> int:
    from ..mission.turn_radius import wind_from
    from ..sim import start_simulator

    home = finite_floats(args.home, 3, "--home")
    airborne = finite_floats(args.airborne, 4, "--airborne") if args.airborne else None
    if not (math.isfinite(args.speedup) and args.speedup > 0):
        raise InputError(f"--speedup must be a positive number, got {args.speedup}")
    _check_numbers(args)
    from ..sim import parse_out

    for spec in args.out:
        parse_out(spec)                     # bad --out: one line, exit 2, before anything starts
    # with --out only, nothing listens: QGroundControl itself holds 14550
    listen = args.listen or ([] if args.out else ["udpin:127.0.0.1:14550"])
    handle = start_simulator(listen=listen, out=args.out, home=home, speedup=args.speedup, seed=args.seed,
                             params=_params(args.param) or None, wind_ms=wind_from(args.wind_from, args.wind_speed),
                             gust_ms=args.gust, gps_noise_m=args.gps_noise, airborne=airborne,
                             require_signing_key=signing_key(args.signing_key))
    tty = (not args.quiet) and sys.stdout.isatty()
    try:
        if not args.quiet:
            where = []
            if handle.connection_strings:
                where.append(f"listening on {', '.join(handle.connection_strings)}")
            if args.out:
                where.append(f"sending to {', '.join(args.out)}")
            print(f"loiterpath sim: {'; '.join(where)} (speedup {args.speedup:g}); Ctrl-C to stop", file=sys.stderr)
        while handle.server.running:
            if tty:
                _status(handle, sys.stdout)
            time.sleep(0.5)
        return 1
    except KeyboardInterrupt:
        if tty:
            sys.stdout.write("\n")
        return 0
    finally:
        handle.stop()
