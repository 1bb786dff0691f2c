"""Run the protocol probes once on real ArduPlane SITL (or, with --sim, the embedded simulator) and
save what they saw: ``python tests/interop/measure_arduplane.py [-o FILE] [--sim]``.

The saved ArduPlane observations (``arduplane_observations.json``) are what the simulator is
compared with in CI, where ArduPlane is not needed; the ``sitl`` tests re-check them live.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import protocol_probes as pp  # noqa: E402

CMAC = (-35.363262, 149.165237, 584.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("-o", "--out", default=str(HERE / "arduplane_observations.json"))
    ap.add_argument("--sim", action="store_true", help="probe the embedded simulator instead")
    ap.add_argument("--instance", type=int, default=None, help="SITL instance 1..255 (default: a free one)")
    ap.add_argument("--speedup", type=float, default=10.0)
    args = ap.parse_args()
    t0 = time.monotonic()
    if args.sim:
        from loiterpath.sim import start_simulator

        target = start_simulator(listen="tcp:127.0.0.1:0", home=CMAC, speedup=args.speedup)
        connect = target.connection_string
        boot_hb = None
    else:
        from loiterpath.sim.arduplane import ArduPlaneSITL

        from test_protocol_probes import _free_instance

        instance = args.instance if args.instance is not None else _free_instance()
        target = ArduPlaneSITL(instance=instance, speedup=args.speedup, home=(*CMAC, 353.0))
        target.start(timeout_s=120)
        connect = target.connection_string
        boot_hb = pp.heartbeat_fields(target.heartbeat)
    try:
        client = pp.Client(connect)
        obs = {"first_heartbeat": boot_hb, **pp.run_all(client, CMAC)}
        obs["wall_s"] = round(time.monotonic() - t0, 1)
    finally:
        try:
            client.close()
        except NameError:
            pass
        target.stop()
    Path(args.out).write_text(json.dumps(obs, indent=1, sort_keys=False) + "\n")
    print(f"wrote {args.out} in {obs['wall_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
