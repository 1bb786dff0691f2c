"""Child process for test_atomic_writers: run one of the project's writers with every write into the
target's folder slowed down (half the bytes written and synced, a marker file created, then a long
sleep), so the parent can SIGKILL it mid-write.

Usage: python _slow_writer_child.py WRITER TARGET MARKER
"""

from __future__ import annotations

import builtins
import io
import math
import os
import sys
import time

WRITER, TARGET, MARKER = sys.argv[1], os.path.abspath(sys.argv[2]), sys.argv[3]
FOLDER = os.path.dirname(TARGET)


def _in_folder(path) -> bool:
    try:
        return os.path.dirname(os.path.abspath(os.fsdecode(path))) == FOLDER
    except (TypeError, ValueError):
        return False


def _stall(write_half) -> None:
    write_half()
    fd = os.open(MARKER, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.close(fd)
    time.sleep(120)                      # the parent kills us here
    raise SystemExit("not killed")


class _SlowFile:
    """Wraps a file object opened for writing in the target folder."""

    def __init__(self, fh):
        self._fh = fh

    def write(self, data):
        def half():
            self._fh.write(data[: max(1, len(data) // 2)])
            self._fh.flush()
            os.fsync(self._fh.fileno())
        _stall(half)

    def __getattr__(self, name):
        return getattr(self._fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()


def _writing(mode) -> bool:
    return any(c in str(mode) for c in "wax+")


_fdopen, _open, _write = os.fdopen, builtins.open, os.write


def fdopen(fd, *args, **kw):
    fh = _fdopen(fd, *args, **kw)
    mode = args[0] if args else kw.get("mode", "r")
    try:
        path = os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return fh
    return _SlowFile(fh) if _writing(mode) and _in_folder(path) else fh


def open_(file, mode="r", *args, **kw):
    fh = _open(file, mode, *args, **kw)
    if isinstance(file, (str, bytes, os.PathLike)) and _writing(mode) and _in_folder(file):
        return _SlowFile(fh)
    return fh


def write(fd, data):
    try:
        path = os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        path = ""
    if path and _in_folder(path):
        _stall(lambda: (_write(fd, bytes(data)[: max(1, len(data) // 2)]), os.fsync(fd)))
    return _write(fd, data)


def _plan():
    from loiterpath.mission.planner import make_plan

    return make_plan(start_lat=-35.3550, start_lon=149.1500, start_alt_m=100.0, heading_deg=90.0,
                     sensor_lat=-35.363262, sensor_lon=149.175237, radius_m=120.0, loiter_alt_m=120.0,
                     airspeed_ms=22.0, bank_limit_deg=65.0, home=(-35.363262, 149.165237, 584.0))


def _track():
    from loiterpath.check.synthetic import ideal_track

    return ideal_track(_checker_plan(), dt_s=0.5, loiter_turns=1.2)


def _checker_plan():
    from loiterpath.check.synthetic import plan_for_path
    from loiterpath.dubins import shortest_path_to_circle

    path = shortest_path_to_circle((-800.0, -300.0, 0.3), (0.0, 0.0), 120.0, 40.0, "ccw")
    return plan_for_path(path, 120.0, "ccw")


def main() -> None:
    # build everything first (imports, matplotlib) with the real functions
    if WRITER.startswith("files.write"):
        obj = _plan()
    elif WRITER in ("Report.save", "plot_report", "write_report"):
        from loiterpath.check import check_track

        plan, track = _checker_plan(), _track()
        report = check_track(plan, track)
        if WRITER == "plot_report":
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot  # noqa: F401
    elif WRITER == "Track.save_csv":
        track = _track()
    elif WRITER == "save_tlog":
        from pymavlink.dialects.v20 import ardupilotmega as mav2

        mav = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
        msgs = []
        for i in range(20):
            m = mav.global_position_int_encode(1000 * i, -353632620 + 10 * i, 1491652370, 600000, 100000, 0, 0, 0, 0)
            m.pack(mav)
            msgs.append(m)
    elif WRITER == "check CLI":
        from loiterpath.files import write as fwrite

        plan_path = os.path.join(os.path.dirname(MARKER), "plan.json")
        track_path = os.path.join(os.path.dirname(MARKER), "track.csv")
        fwrite(_checker_plan(), plan_path)
        _track().save_csv(track_path)
    import loiterpath.cli  # noqa: F401  (imports done before patching)

    os.fdopen, builtins.open, io.open, os.write = fdopen, open_, open_, write
    if WRITER.startswith("files.write"):
        from loiterpath.files import write as fwrite

        fwrite(obj, TARGET)
    elif WRITER == "LoiterModel.save":
        from loiterpath.mission.loiter_model import LoiterModel

        LoiterModel.for_l1_period(15.0).save(TARGET)
    elif WRITER == "Report.save":
        report.save(TARGET)
    elif WRITER == "write_report":
        from loiterpath.check import write_report

        write_report(report, TARGET)
    elif WRITER == "plot_report":
        from loiterpath.check.plot import plot_report

        plot_report(plan, track, report, TARGET)
    elif WRITER == "Track.save_csv":
        track.save_csv(TARGET)
    elif WRITER == "save_tlog":
        from loiterpath.check import save_tlog

        save_tlog(TARGET, msgs, [1.7e9 + i for i in range(len(msgs))])
    elif WRITER == "plan CLI":
        from loiterpath.cli import main as cli

        cli(["plan", "--from", "-35.355,149.15,100", "--heading", "90", "--sensor", "-35.363262,149.175237",
             "--radius", "120", "--alt", "120", "--airspeed", "22", "--bank-limit", "65", "-o", TARGET])
    elif WRITER == "check CLI":
        from loiterpath.cli import main as cli

        cli(["check", "--plan", plan_path, "--track", track_path, "-o", TARGET, "-q"])
    elif WRITER == "control: plain open":          # NOT atomic: shows the harness catches damage
        with open(TARGET, "w") as fh:
            fh.write("new content, long enough to be cut in half by the slowed write\n")
    else:
        raise SystemExit(f"unknown writer {WRITER}")
    raise SystemExit(f"{WRITER} finished without writing into {FOLDER} through a file (nothing to kill)")


if __name__ == "__main__":
    assert math.isfinite(0.0)
    main()
