"""The link fault matrix: upload a mission to the embedded simulator through a :class:`FaultyRelay`.

Shared by ``tests/reliability/test_link_faults.py`` and ``benchmarks/bench_faults.py``. One *cell* is a
fault profile (loss, duplication, reordering, or a 3 s outage started mid-upload); one *run* uploads a
100-item ArduPilot mission (home + 99 waypoints) through a relay with that profile and records what
the client said and what the simulator really stored, read straight from the simulator's mission
store (not through the faulty link).

A run's outcome is one of:

* ``"verified"``: the client reported a verified upload and the simulator holds exactly that mission;
* ``"error"``: the client raised an :class:`~loiterpath.errors.OperationError` (a clear failure);
* ``"WRONG"``: the client reported success but the stored mission differs (must never happen);
* ``"CRASH"``: the client raised something that is not an ``OperationError``;
* ``"HANG"``: the upload did not end within the run's wall-clock bound.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Optional

from ..errors import OperationError
from ..mission.items import Mission, MissionItem
from .relay import FaultProfile, FaultyRelay, RelayStats

HOME = (47.397742, 8.545594, 488.0)

#: The matrix: cell name -> (fault profile, seconds of outage started when half the items are sent).
CELLS: dict[str, tuple[FaultProfile, float]] = {
    "loss 0%": (FaultProfile(), 0.0),
    "loss 5%": (FaultProfile(loss=0.05), 0.0),
    "loss 10%": (FaultProfile(loss=0.10), 0.0),
    "loss 20%": (FaultProfile(loss=0.20), 0.0),
    "loss 30%": (FaultProfile(loss=0.30), 0.0),
    "duplicate 5%": (FaultProfile(duplicate=0.05), 0.0),
    "reorder 10%": (FaultProfile(reorder=0.10, jitter_s=0.005), 0.0),
    "outage 3 s mid-upload": (FaultProfile(), 3.0),
}
#: Cells where a 100-item upload is expected to succeed every time (the target).
MUST_SUCCEED = ("loss 0%", "loss 5%", "loss 10%", "loss 20%", "duplicate 5%", "reorder 10%",
                "outage 3 s mid-upload")


def waypoint_mission(n_waypoints: int = 99, home=HOME) -> Mission:
    """An ArduPilot mission: home at seq 0 then ``n_waypoints`` NAV_WAYPOINTs (relative altitude)."""
    items = [MissionItem(16, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2])]
    for i in range(n_waypoints):
        items.append(MissionItem(16, frame=6, param2=float(10 + i % 20),
                                 lat_deg=home[0] + 1e-4 * (i + 1), lon_deg=home[1] + 2e-4 * (i % 10),
                                 alt_m=100.0 + 0.5 * i))
    return Mission(tuple(items), "ardupilot")


@dataclass
class RunResult:
    """One upload through the relay."""

    cell: str
    seed: int
    outcome: str                     # verified / error / WRONG / CRASH / HANG
    elapsed_s: float                 # wall seconds from MISSION_COUNT to the end (connect excluded)
    error: Optional[BaseException] = None
    stored_matches: bool = False     # the simulator's store equals the mission sent
    stored_count: int = 0
    relay: RelayStats = field(default_factory=RelayStats)
    outage_started_at: Optional[int] = None   # items answered when the outage began

    @property
    def ok(self) -> bool:
        return self.outcome == "verified"

    def describe(self) -> str:
        err = "" if self.error is None else f" {type(self.error).__name__}: {self.error}"
        return (f"{self.cell} seed {self.seed}: {self.outcome} in {self.elapsed_s:.1f} s, stored "
                f"{self.stored_count} item(s) {'=' if self.stored_matches else '!='} sent; relay "
                f"{self.relay}{err}")


def stored_mission(sim) -> Mission:
    """The simulator's mission read from its store (home at 0), bypassing MAVLink."""
    with sim.lock:
        return Mission(tuple(sim.server.mission.items()), "ardupilot")


def run_upload(cell: str, seed: int, *, speedup: float = 1.0, n_waypoints: int = 99,
               bound_s: float = 240.0, profile: Optional[FaultProfile] = None,
               outage_s: Optional[float] = None, outage_phase: str = "uploading mission",
               drop=None) -> RunResult:
    """Start a simulator and a relay, connect through it and upload; see the module docstring.

    ``speedup`` scales the simulator's clock, and with it the vehicle's mission-protocol timers
    (ArduPlane re-requests an item after 1 s and cancels after 8 s, in simulated time); the client's
    timers are wall time. ``bound_s`` is the wall-clock limit after which the run counts as a hang.
    ``outage_phase``: the progress phase in which the outage starts at half the items (``"uploading
    mission"`` or ``"verifying (download)"``). ``drop``: a deterministic drop predicate for the relay.
    """
    from ..link import compare_missions, connect, upload
    from ..sim import start_simulator

    base_profile, base_outage = CELLS.get(cell, (FaultProfile(), 0.0))
    profile = base_profile if profile is None else profile
    outage = base_outage if outage_s is None else outage_s
    mission = waypoint_mission(n_waypoints)
    with start_simulator(speedup=speedup, home=HOME, seed=seed) as sim:
        # connect over a clean link, then switch the faults on: the matrix is about the upload
        with FaultyRelay(("127.0.0.1", sim.port), FaultProfile(), seed=seed, drop=drop) as relay:
            link = connect(relay.connection_string, timeout_s=10.0)
            worker: Optional[threading.Thread] = None
            try:
                relay.profile = profile
                result = RunResult(cell=cell, seed=seed, outcome="HANG", elapsed_s=0.0)
                box: dict = {}

                def progress(done, total, what):
                    if (outage > 0 and result.outage_started_at is None and what == outage_phase
                            and done >= total // 2):
                        result.outage_started_at = int(done)
                        relay.outage_now(outage)

                def work():
                    try:
                        box["result"] = upload(link, mission, progress=progress)
                    except BaseException as exc:  # noqa: BLE001 - classified below
                        box["error"] = exc

                t0 = time.monotonic()
                worker = threading.Thread(target=work, name="fault-matrix-upload", daemon=True)
                worker.start()
                worker.join(bound_s)
                result.elapsed_s = time.monotonic() - t0
                stored = stored_mission(sim)
                result.stored_count = len(stored.items)
                result.stored_matches = not compare_missions(mission, stored)
                result.relay = RelayStats(**vars(relay.stats))
                if worker.is_alive():
                    result.outcome = "HANG"
                elif "error" in box:
                    result.error = box["error"]
                    result.outcome = "error" if isinstance(box["error"], OperationError) else "CRASH"
                else:
                    up = box["result"]
                    result.outcome = "verified" if (up.verified and result.stored_matches) else "WRONG"
                return result
            finally:
                if worker is None or not worker.is_alive():   # a hung upload still owns the link
                    link.close()
