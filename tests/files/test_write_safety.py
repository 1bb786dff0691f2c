"""Output paths are checked before anything is written, and a write is whole or absent."""

from __future__ import annotations

import multiprocessing
import os
import signal
import stat

import pytest

from loiterpath import files
from loiterpath.errors import InputError


def test_suffixes():
    assert set(files.SUFFIXES) == {".waypoints", ".plan", ".geojson", ".kml", ".json", ".png"}
    assert files.format_of("a/B.GeoJSON") == "geojson"
    assert files.format_of("plan.json") == "plan-json"


@pytest.mark.parametrize("name", ["route.txt", "route", "route.geo.jsonx", "mission.mission"])
def test_unknown_suffix_refused_and_nothing_written(tmp_path, plan, name):
    target = tmp_path / name
    with pytest.raises(InputError, match="unknown output format"):
        files.check_output_path(target)
    with pytest.raises(InputError, match="unknown output format"):
        files.write(plan, target)
    assert list(tmp_path.iterdir()) == []


def test_missing_folder_refused(tmp_path, plan):
    target = tmp_path / "nope" / "m.waypoints"
    with pytest.raises(InputError, match="does not exist"):
        files.check_output_path(target)
    with pytest.raises(InputError, match="does not exist"):
        files.write(plan, target)
    assert not (tmp_path / "nope").exists()


def test_folder_as_target_refused(tmp_path, plan):
    (tmp_path / "x.plan").mkdir()
    with pytest.raises(InputError, match="is a folder"):
        files.write(plan, tmp_path / "x.plan")


def test_parent_is_a_file_refused(tmp_path, plan):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="does not exist"):
        files.write(plan, tmp_path / "f" / "m.kml")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root may write to a read-only folder")
def test_unwritable_folder_refused(tmp_path, plan):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        for suffix in files.SUFFIXES:
            with pytest.raises(InputError, match="not writable"):
                files.write(plan, ro / f"m{suffix}")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(stat.S_IRWXU)


def test_unwritable_folder_refused_as_root_too(tmp_path, plan, monkeypatch):
    """Same check without relying on file permissions (the test may run as root)."""
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if str(p) == str(tmp_path) else real_access(p, mode, **kw))
    with pytest.raises(InputError, match="not writable"):
        files.check_output_path(tmp_path / "m.geojson")
    assert list(tmp_path.iterdir()) == []


def test_mission_only_formats(tmp_path, plan):
    for suffix in (".waypoints", ".plan"):
        assert files.write(plan.mission, tmp_path / f"m{suffix}").is_file()
    for suffix in (".geojson", ".kml", ".json"):
        with pytest.raises(InputError, match="needs a Plan"):
            files.write(plan.mission, tmp_path / f"m{suffix}")
        assert not (tmp_path / f"m{suffix}").exists()
    with pytest.raises(InputError, match="expected a Plan or a Mission"):
        files.write({"not": "a plan"}, tmp_path / "m.json")


def test_overwrite_replaces_whole_file(tmp_path, make_plan):
    target = tmp_path / "m.waypoints"
    files.write(make_plan(n_waypoints=40), target)
    files.write(make_plan(n_waypoints=3), target)
    assert len(files.read_mission(target)) == 1 + 3 + 2
    assert [p.name for p in tmp_path.iterdir()] == ["m.waypoints"]


def _child_write(plan, target: str, reached) -> None:
    """In the child: write ``plan``, but stop forever once the data is in the temporary file."""

    def stuck_fsync(fd: int) -> None:
        reached.set()
        signal.pause()

    os.fsync = stuck_fsync  # this process only
    files.write(plan, target)


@pytest.mark.parametrize("suffix", files.SUFFIXES)
def test_killed_write_leaves_old_file(tmp_path, make_plan, suffix):
    """Kill (SIGKILL) a child in the middle of a large write: the old file is intact."""
    target = tmp_path / f"big{suffix}"
    files.write(make_plan(n_waypoints=2), target)
    old = target.read_bytes()
    big = make_plan(n_waypoints=5000)
    ctx = multiprocessing.get_context("fork")
    reached = ctx.Event()
    child = ctx.Process(target=_child_write, args=(big, str(target), reached))
    child.start()
    try:
        assert reached.wait(120), "child never reached the write"
        # The new data is being written to a temporary file: anonymous (O_TMPFILE) on Linux, so
        # nothing else is visible in the folder; a hidden named one elsewhere.
        tmps = [p for p in tmp_path.iterdir() if p.name != target.name]
        assert len(tmps) <= 1
        os.kill(child.pid, signal.SIGKILL)
        child.join()
    finally:
        if child.is_alive():
            child.kill()
            child.join()
    assert child.exitcode == -signal.SIGKILL
    assert target.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no debris either
    if suffix in files.MISSION_SUFFIXES:
        assert len(files.read_mission(target)) == len(make_plan(n_waypoints=2).mission)
