"""A stand-in for ArduPilot's ``arduplane`` SITL binary, for testing the launcher.

Parses the options loiterpath passes (the real binary's names), writes what it got to
``fake-arduplane.json`` in its working directory, then serves MAVLink 1 HEARTBEATs (ArduPilot
fixed-wing) on tcp 127.0.0.1:5760+10*instance, one client at a time, as SITL's SERIAL0 does.
``FAKE_ARDUPLANE_MODE`` picks a misbehaviour: ``exit`` (prints and exits 3 at once), ``silent``
(listens, never sends), ``ignore-term`` (ignores SIGTERM), ``copter`` (a quadrotor heartbeat).
On SIGTERM it appends ``terminated`` to ``fake-arduplane.events`` and exits 0.
"""

import argparse
import json
import os
import signal
import socket
import sys
import time

from pymavlink.dialects.v10 import ardupilotmega as mavlink

MODE = os.environ.get("FAKE_ARDUPLANE_MODE", "ok")


def event(text):
    with open("fake-arduplane.events", "a") as fh:
        fh.write(text + "\n")


def on_term(signum, frame):
    event("terminated")
    sys.exit(0)


def main():
    p = argparse.ArgumentParser(prog="arduplane")
    p.add_argument("-M", "--model", required=True)
    p.add_argument("-O", "--home", required=True)
    p.add_argument("-s", "--speedup", type=float, default=1.0)
    p.add_argument("-I", "--instance", type=int, default=0)
    p.add_argument("--defaults", default=None)
    p.add_argument("-w", "--wipe", action="store_true")
    args = p.parse_args()
    lat, lon, alt, hdg = (float(v) for v in args.home.split(","))
    defaults = args.defaults.split(",") if args.defaults else []
    with open("fake-arduplane.json", "w") as fh:
        json.dump({"argv": sys.argv, "cwd": os.getcwd(), "model": args.model,
                   "home": [lat, lon, alt, hdg], "speedup": args.speedup, "instance": args.instance,
                   "defaults": defaults, "defaults_exist": [os.path.isfile(d) for d in defaults],
                   "wipe": args.wipe}, fh)
    print("Creating model %s at speed %.1f" % (args.model, args.speedup), flush=True)
    if MODE == "exit":
        print("Vehicle model (%s) not found" % args.model, flush=True)
        print("fake: giving up", file=sys.stderr, flush=True)
        sys.exit(3)
    signal.signal(signal.SIGTERM, signal.SIG_IGN if MODE == "ignore-term" else on_term)
    port = 5760 + 10 * args.instance
    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", port))
    srv.listen(1)
    print("bind port %u for SERIAL0" % port, flush=True)
    print("Waiting for connection ....", flush=True)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    vtype = mavlink.MAV_TYPE_QUADROTOR if MODE == "copter" else mavlink.MAV_TYPE_FIXED_WING
    while True:
        client, _ = srv.accept()
        event("connected")
        try:
            while True:
                if MODE != "silent":
                    hb = mavlink.MAVLink_heartbeat_message(vtype, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                           0, 0, mavlink.MAV_STATE_STANDBY, 3)
                    client.sendall(hb.pack(mav))
                time.sleep(0.05)
        except OSError:
            client.close()


if __name__ == "__main__":
    main()
