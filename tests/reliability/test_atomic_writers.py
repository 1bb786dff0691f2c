"""Every writer of the project is atomic: SIGKILL in the middle of a write leaves the old file intact.

A child process runs one writer with every write into the target's folder slowed down (half the
bytes written and synced, then a long sleep: see ``_slow_writer_child.py``); the parent SIGKILLs it
there. Afterwards the target must hold exactly its old bytes, and nothing else with partial content
may be visible under a non-temporary name.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CHILD = Path(__file__).with_name("_slow_writer_child.py")
WRITERS = {
    "files.write .waypoints": "m.waypoints", "files.write .plan": "m.plan", "files.write .json": "plan.json",
    "files.write .geojson": "route.geojson", "files.write .kml": "route.kml",
    "LoiterModel.save": "model.json", "Report.save": "report.json", "write_report": "report2.json",
    "plot_report": "report.png", "Track.save_csv": "track.csv", "save_tlog": "flight.tlog",
    "plan CLI": "cli.waypoints", "check CLI": "cli-report.json",
}
OLD = b"OLD CONTENT: must survive an interrupted write\n"


def _kill_mid_write(writer: str, target: Path, work: Path) -> None:
    marker = work / "marker"
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.Popen([sys.executable, str(CHILD), writer, str(target), str(marker)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        deadline = time.monotonic() + 60.0
        while not marker.exists():
            if proc.poll() is not None:
                out, err = proc.communicate()
                pytest.fail(f"{writer}: child ended ({proc.returncode}) before writing: {err.decode()[-2000:]}")
            if time.monotonic() > deadline:
                pytest.fail(f"{writer}: the write never started")
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        assert proc.returncode == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        proc.stdout.close()
        proc.stderr.close()


@pytest.mark.parametrize("writer", list(WRITERS))
def test_killed_writer_leaves_the_old_file(writer, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    work = tmp_path / "work"
    work.mkdir()
    target = out / WRITERS[writer]
    target.write_bytes(OLD)
    _kill_mid_write(writer, target, work)
    assert target.read_bytes() == OLD, f"{writer}: the old file was damaged by an interrupted write"
    temp = re.compile(rf"^\.{re.escape(target.name)}\..+\.tmp$")
    others = [p.name for p in out.iterdir() if p != target]
    visible = [n for n in others if not temp.match(n)]
    assert not visible, f"{writer}: left files under other names: {visible}"
    # The child stalled inside a write into this folder, so the new data was being written: with
    # O_TMPFILE (Linux) to an anonymous file, which vanishes with the process; elsewhere to a
    # hidden '.NAME.*.tmp' file.


def test_harness_detects_a_non_atomic_writer(tmp_path):
    """Control: a plain open(..., "w") killed the same way does damage the old file."""
    out, work = tmp_path / "out", tmp_path / "work"
    out.mkdir()
    work.mkdir()
    target = out / "plain.txt"
    target.write_bytes(OLD)
    _kill_mid_write("control: plain open", target, work)
    assert target.read_bytes() != OLD


def test_killed_writer_with_no_old_file_leaves_no_target(tmp_path):
    out, work = tmp_path / "out", tmp_path / "work"
    out.mkdir()
    work.mkdir()
    target = out / "m.waypoints"
    _kill_mid_write("files.write .waypoints", target, work)
    assert not target.exists()


def test_killed_writer_leaves_no_partial_temp_file(tmp_path):
    out, work = tmp_path / "out", tmp_path / "work"
    out.mkdir()
    work.mkdir()
    target = out / "m.plan"
    target.write_bytes(OLD)
    _kill_mid_write("files.write .plan", target, work)
    assert target.read_bytes() == OLD
    assert sorted(p.name for p in out.iterdir()) == [target.name]
