"""The ArduPlane SITL launcher against a fake ``arduplane``: command line, wait, stop, errors."""

from __future__ import annotations

import json
import os
import signal
import stat
from pathlib import Path

import pytest
from pymavlink import mavutil

from loiterpath.errors import InputError, OperationError
from loiterpath.sim.arduplane import (
    ArduPlaneSITL, TREE_MODEL_PARAMS, check_binary, default_params_file, find_arduplane,
)

HOME = (47.397742, 8.545594, 488.0, 270.0)


def _record(workdir: Path) -> dict:
    return json.loads((workdir / "fake-arduplane.json").read_text())


def test_project_params_file_is_loadable():
    path = default_params_file()
    assert path is not None and path.name == "plane.parm"
    values = {}
    for line in path.read_text().splitlines():
        assert len(line) < 99, line  # ArduPilot reads parameter files in 100-byte lines
        if not line.strip() or line.startswith("#"):
            continue
        name, value = line.split()
        values[name] = float(value)
    expected = {"AIRSPEED_CRUISE": 22, "ROLL_LIMIT_DEG": 65, "NAVL1_PERIOD": 15, "NAVL1_DAMPING": 0.75,
                "WP_RADIUS": 50, "WP_LOITER_RAD": 80, "TRIM_ARSPD_CM": 2200, "LIM_ROLL_CD": 6500}
    assert {k: values[k] for k in expected} == expected


def test_start_command_line_wait_and_clean_stop(fake_arduplane, sitl_instance, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    sitl = ArduPlaneSITL(binary=fake_arduplane, home=HOME, speedup=5, instance=sitl_instance, workdir=work)
    assert sitl.connection_string == f"tcp:127.0.0.1:{5760 + 10 * sitl_instance}"
    sitl.start(timeout_s=30)
    try:
        assert sitl.running
        assert sitl.heartbeat.type == mavutil.mavlink.MAV_TYPE_FIXED_WING
        assert sitl.heartbeat.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        rec = _record(work)
        assert rec["cwd"] == str(work.resolve())
        assert rec["argv"][1:] == sitl.command()[1:]
        assert rec["model"] == "plane"
        assert rec["home"] == pytest.approx(list(HOME))
        assert rec["speedup"] == 5 and rec["instance"] == sitl_instance and rec["wipe"]
        assert rec["defaults"] == [str(default_params_file())] and all(rec["defaults_exist"])
        # after the probe, a client can connect again and hears the vehicle
        conn = mavutil.mavlink_connection(sitl.connection_string, retries=0)
        try:
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
            assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_FIXED_WING
        finally:
            conn.close()
    finally:
        code = sitl.stop()
    assert code == 0  # it exited by itself on SIGTERM
    assert not sitl.running
    events = (work / "fake-arduplane.events").read_text().split()
    assert events.count("connected") == 2 and events[-1] == "terminated"
    assert work.is_dir()  # a given working folder is kept
    assert sitl.stop() == 0  # idempotent


def test_context_manager_and_temporary_workdir(fake_arduplane, sitl_instance):
    with ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance) as sitl:
        work = sitl.workdir
        assert work is not None and (work / "fake-arduplane.json").is_file()
        assert "Waiting for connection" in "\n".join(sitl.output_tail())
        pid = sitl.pid
    assert not sitl.running
    assert not work.exists()  # the temporary folder is removed
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_sigterm_ignored_escalates_to_sigkill(fake_arduplane, sitl_instance, monkeypatch):
    monkeypatch.setenv("FAKE_ARDUPLANE_MODE", "ignore-term")
    sitl = ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance).start(timeout_s=30)
    assert sitl.stop(timeout_s=0.5) == -signal.SIGKILL


def test_binary_from_environment(fake_arduplane, monkeypatch):
    monkeypatch.setenv("ARDUPLANE", str(fake_arduplane))
    assert find_arduplane() == fake_arduplane.resolve()
    assert ArduPlaneSITL().binary == fake_arduplane.resolve()
    monkeypatch.setenv("PATH", str(fake_arduplane.parent) + os.pathsep + os.environ.get("PATH", ""))
    assert find_arduplane("arduplane") == fake_arduplane.resolve()


def test_missing_binary(tmp_path, monkeypatch):
    monkeypatch.delenv("ARDUPLANE", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_arduplane() is None
    with pytest.raises(InputError, match="ARDUPLANE"):
        ArduPlaneSITL()
    with pytest.raises(InputError, match="does not exist"):
        ArduPlaneSITL(binary=tmp_path / "nope" / "arduplane")
    monkeypatch.setenv("ARDUPLANE", str(tmp_path / "gone"))
    with pytest.raises(InputError, match="gone does not exist"):
        check_binary()
    with pytest.raises(InputError, match="is a folder"):
        check_binary(tmp_path)


def test_binary_not_executable(fake_arduplane):
    fake_arduplane.chmod(stat.S_IRUSR | stat.S_IWUSR)
    if os.access(fake_arduplane, os.X_OK):
        pytest.skip("running as a user who can execute anything")
    with pytest.raises(InputError, match="not executable"):
        ArduPlaneSITL(binary=fake_arduplane)


def test_early_exit_reports_last_output(fake_arduplane, sitl_instance, monkeypatch):
    monkeypatch.setenv("FAKE_ARDUPLANE_MODE", "exit")
    sitl = ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance, keep_workdir=True)
    with pytest.raises(OperationError, match=r"exited early with code 3") as exc:
        sitl.start(timeout_s=30)
    assert "Vehicle model (plane) not found" in str(exc.value)
    assert "fake: giving up" in str(exc.value)  # stderr too
    assert not sitl.running


def test_no_heartbeat_in_time(fake_arduplane, sitl_instance, monkeypatch):
    monkeypatch.setenv("FAKE_ARDUPLANE_MODE", "silent")
    sitl = ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance)
    with pytest.raises(OperationError, match="no HEARTBEAT") as exc:
        sitl.start(timeout_s=1.5)
    assert "Waiting for connection" in str(exc.value)
    assert not sitl.running and sitl.workdir is None


def test_not_a_plane(fake_arduplane, sitl_instance, monkeypatch):
    monkeypatch.setenv("FAKE_ARDUPLANE_MODE", "copter")
    with pytest.raises(OperationError, match="not ArduPlane"):
        ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance).start(timeout_s=30)


def test_port_in_use(fake_arduplane, sitl_instance):
    with ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance):
        other = ArduPlaneSITL(binary=fake_arduplane, instance=sitl_instance)
        with pytest.raises(OperationError, match="already in use"):
            other.start(timeout_s=5)


def test_ardupilot_tree_defaults_first(fake_arduplane, tmp_path):
    tree = tmp_path / "ardupilot"
    (tree / TREE_MODEL_PARAMS).parent.mkdir(parents=True)
    (tree / TREE_MODEL_PARAMS).write_text("NAVL1_PERIOD 15\n")
    sitl = ArduPlaneSITL(binary=fake_arduplane, ardupilot_tree=tree)
    assert sitl.defaults_files == ((tree / TREE_MODEL_PARAMS).resolve(), default_params_file())
    i = sitl.command().index("--defaults")
    assert sitl.command()[i + 1] == ",".join(str(f) for f in sitl.defaults_files)
    with pytest.raises(InputError, match="not found"):
        ArduPlaneSITL(binary=fake_arduplane, ardupilot_tree=tmp_path / "empty")
    # a binary inside a tree's build/sitl/bin finds the tree by itself
    bindir = tree / "build" / "sitl" / "bin"
    bindir.mkdir(parents=True)
    exe = bindir / "arduplane"
    exe.write_bytes(fake_arduplane.read_bytes())
    exe.chmod(0o755)
    assert ArduPlaneSITL(binary=exe).defaults_files[0] == (tree / TREE_MODEL_PARAMS).resolve()
    assert ArduPlaneSITL(binary=exe, ardupilot_tree=False, params_file=None).defaults_files == ()
    assert "--defaults" not in ArduPlaneSITL(binary=exe, ardupilot_tree=False, params_file=None).command()


@pytest.mark.parametrize("kwargs, message", [
    ({"home": (95.0, 0.0, 0.0, 0.0)}, "latitude"),
    ({"home": (1.0, 2.0)}, "home must be"),
    ({"speedup": 0}, "speedup"),
    ({"instance": -1}, "instance"),
    ({"instance": 9000}, "0..255"),
    ({"instance": 256}, "modulo 256"),
    ({"params_file": "/no/such.parm"}, "does not exist"),
    ({"workdir": "/no/such/folder"}, "does not exist"),
])
def test_bad_arguments(fake_arduplane, kwargs, message):
    with pytest.raises(InputError, match=message):
        ArduPlaneSITL(binary=fake_arduplane, **kwargs)
