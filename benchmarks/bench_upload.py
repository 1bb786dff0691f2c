"""Upload + verify time for 10, 100 and 500 mission items on loopback, with and without 10 % loss.

    .venv/bin/python benchmarks/bench_upload.py [--reps 3] [--sizes 10,100,500] [--loss 0,0.1]
                                               [--targets peer,sim]

Targets: ``peer`` is the ArduPilot-like protocol peer of the tests (tests/link/peer.py: MISSION_REQUEST,
re-request after 1 s, quantised storage); ``sim`` the embedded simulator's mission server. Loss is
injected by loiterpath.testing.FaultyRelay between client and vehicle (both directions). Prints a
table: median and worst total time (upload + verifying download), the upload and verify parts, and
re-sent items. Target on loopback: 100 items under 1 s without loss.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "link"))

from loiterpath.link import connect, upload  # noqa: E402
from loiterpath.mission.items import Mission, MissionItem  # noqa: E402
from loiterpath.testing import FaultProfile, FaultyRelay  # noqa: E402

HOME = (-35.363262, 149.165237, 584.0)


def mission(n: int) -> Mission:
    items = [MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])]
    for i in range(n - 1):
        items.append(MissionItem(16, lat_deg=HOME[0] + 1e-4 * (i % 50), lon_deg=HOME[1] + 1e-4 * (i // 50),
                                 alt_m=100.0))
    items.append(MissionItem(18, param1=1, param3=-120.0, lat_deg=HOME[0] + 0.01, lon_deg=HOME[1], alt_m=100))
    return Mission(tuple(items))


def start_target(kind: str):
    if kind == "peer":
        from peer import Peer

        p = Peer(telemetry_hz=2.0, heartbeat_s=1.0, capacity=1000)
        p.start()
        return p, ("127.0.0.1", p.port), p.stop
    from loiterpath.sim import start_simulator

    s = start_simulator(home=HOME, speedup=1.0, airborne=(HOME[0], HOME[1], 100.0, 90.0))
    host, port = s.connection_string.split(":")[1:]
    return s, (host, int(port)), s.stop


def run_cell(kind: str, n: int, loss: float, reps: int, seed0: int) -> dict:
    totals, ups, vers, resent, fails = [], [], [], [], 0
    for r in range(reps):
        target, addr, stop = start_target(kind)
        relay = FaultyRelay(addr, FaultProfile(loss=loss), seed=seed0 + r).start()
        try:
            link = connect(relay.connection_string, timeout_s=10.0)
            try:
                t0 = time.monotonic()
                res = upload(link, mission(n))
                totals.append(time.monotonic() - t0)
                ups.append(res.upload_s)
                vers.append(res.verify_s)
                resent.append(res.resent + res.repeated_requests)
            except Exception as exc:  # a failed cell is reported, never counted as a time
                fails += 1
                print(f"  {kind} n={n} loss={loss:.0%} rep {r}: FAILED: {exc}", file=sys.stderr)
            finally:
                link.close()
        finally:
            relay.stop()
            stop()
    return dict(kind=kind, n=n, loss=loss, totals=totals, ups=ups, vers=vers, resent=resent, fails=fails,
                reps=reps)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--lossy-reps", type=int, default=1, help="repetitions of the lossy cells (slow)")
    ap.add_argument("--sizes", default="10,100,500")
    ap.add_argument("--loss", default="0,0.1")
    ap.add_argument("--targets", default="peer,sim")
    args = ap.parse_args(argv)
    sizes = [int(v) for v in args.sizes.split(",")]
    losses = [float(v) for v in args.loss.split(",")]
    rows = []
    for kind in args.targets.split(","):
        for loss in losses:
            for n in sizes:
                reps = args.reps if loss == 0 else args.lossy_reps
                print(f"running {kind} n={n} loss={loss:.0%} x{reps} ...", file=sys.stderr, flush=True)
                rows.append(run_cell(kind, n, loss, reps, seed0=1000 * n))
    print()
    print(f"{'target':<6} {'items':>5} {'loss':>5} {'ok':>5} {'median s':>9} {'worst s':>8} "
          f"{'upload s':>9} {'verify s':>9} {'resent':>7}")
    for r in rows:
        ok = f"{len(r['totals'])}/{r['reps']}"
        if r["totals"]:
            med = statistics.median(r["totals"])
            print(f"{r['kind']:<6} {r['n']:>5} {r['loss']:>5.0%} {ok:>5} {med:>9.3f} {max(r['totals']):>8.3f} "
                  f"{statistics.median(r['ups']):>9.3f} {statistics.median(r['vers']):>9.3f} "
                  f"{statistics.median(r['resent']):>7.0f}")
        else:
            print(f"{r['kind']:<6} {r['n']:>5} {r['loss']:>5.0%} {ok:>5} {'-':>9} {'-':>8} {'-':>9} {'-':>9} {'-':>7}")
    hundred = [statistics.median(r["totals"]) for r in rows if r["n"] == 100 and r["loss"] == 0 and r["totals"]]
    if hundred:
        print(f"\ntarget: 100 items under 1 s without loss -> {'met' if max(hundred) < 1.0 else 'NOT met'} "
              f"({', '.join(f'{v:.3f} s' for v in hundred)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
