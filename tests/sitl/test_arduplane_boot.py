"""Reproductions from issue 13 on the real ArduPlane SITL binary (ARDUPLANE=...); skipped without it.

- an instance above 255 listened elsewhere (ArduPlane keeps -I in 8 bits): the launcher now refuses it,
  and the instance it picks is where the binary serves;
- the first upload right after boot got MAV_MISSION_NO_SPACE ("Only 0 items are supported"): it is
  waited out now;
- the binary alone (no ArduPilot tree, so only sitl/plane.parm) could not arm.
"""

from __future__ import annotations

import shutil

import pytest

from loiterpath.errors import InputError
from loiterpath.mission.items import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT, Mission, MissionItem
from loiterpath.sim.arduplane import ArduPlaneSITL, free_instance

pytestmark = pytest.mark.sitl

HOME = (-35.363262, 149.165237, 584.0)


def _small_mission() -> Mission:
    f = 6
    return Mission((
        MissionItem(MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]),
        MissionItem(MAV_CMD_NAV_WAYPOINT, frame=f, lat_deg=-35.36, lon_deg=149.17, alt_m=100.0),
        MissionItem(MAV_CMD_NAV_LOITER_UNLIM, frame=f, param3=120.0, lat_deg=-35.36, lon_deg=149.17,
                    alt_m=100.0),
    ), autopilot="ardupilot")


def test_instance_above_255_is_refused(arduplane_binary):
    with pytest.raises(InputError, match="modulo 256"):
        ArduPlaneSITL(binary=arduplane_binary, instance=2839)


def test_upload_at_once_after_boot_is_verified(arduplane_binary):
    """Connect and upload the moment the launcher returns, at speed-up 1 (storage gets ready ~0.7 s
    of wall time after the first HEARTBEAT): NO_SPACE is "not yet", and the upload is verified."""
    from loiterpath.link import connect, upload

    inst = free_instance()
    with ArduPlaneSITL(binary=arduplane_binary, instance=inst, speedup=1) as sitl:
        assert sitl.connection_string.endswith(f":{5760 + 10 * inst}")
        with connect(sitl.connection_string, timeout_s=30.0) as link:
            res = upload(link, _small_mission())
    assert res.verified
    assert res.stored is not None and len(res.stored.items) == 3


def test_lone_binary_arms_with_sitl_plane_parm_only(arduplane_binary, tmp_path):
    """A binary outside any ArduPilot tree, with no model file beside it: loiterpath's
    sitl/plane.parm alone passes the pre-arm checks (both simulated IMUs marked calibrated)."""
    from loiterpath.demo import arm_with_retry
    from loiterpath.link import connect, request_telemetry

    lone = tmp_path / "bin" / "arduplane"
    lone.parent.mkdir()
    shutil.copy2(arduplane_binary, lone)
    sitl = ArduPlaneSITL(binary=lone, instance=free_instance(), speedup=5)
    assert [f.name for f in sitl.defaults_files] == ["plane.parm"]
    assert "sitl" in str(sitl.defaults_files[0]) or "loiterpath" in str(sitl.defaults_files[0])
    with sitl:
        with connect(sitl.connection_string, timeout_s=30.0) as link:
            request_telemetry(link, 4.0)
            attempts = arm_with_retry(link, timeout_s=60.0)
    assert attempts >= 1


def test_model_file_beside_a_lone_binary_is_used(arduplane_binary, tmp_path):
    src_tree_model = ArduPlaneSITL(binary=arduplane_binary).defaults_files[0]
    lone = tmp_path / "bin" / "arduplane"
    lone.parent.mkdir()
    shutil.copy2(arduplane_binary, lone)
    shutil.copy2(src_tree_model, lone.parent / "plane.parm")
    sitl = ArduPlaneSITL(binary=lone)
    assert sitl.defaults_files[0] == (lone.parent / "plane.parm").resolve()
    assert len(sitl.defaults_files) == 2  # the model's, then loiterpath's (which wins)


def test_auto_set_right_after_boot_takes_off_at_speedup_2(arduplane_binary):
    """At speed-up 2, AUTO set right after boot was replaced by MANUAL (the RC switch's mode) when
    the RC input came up, and the aircraft armed in MANUAL never took off (bench_handover's staging
    timed out). ``arm_with_retry(mode="AUTO")`` enters AUTO once armed: it climbs."""
    from loiterpath.demo import arm_with_retry, takeoff_mission
    from loiterpath.link import connect, request_telemetry, set_current, set_mode, upload
    from loiterpath.link.telemetry import wait_sample

    with ArduPlaneSITL(binary=arduplane_binary, instance=free_instance(), speedup=2) as sitl:
        with connect(sitl.connection_string, timeout_s=30.0) as link:
            request_telemetry(link, 4.0)
            assert upload(link, takeoff_mission(HOME, HOME[0] + 0.004, HOME[1] + 0.004)).verified
            set_current(link, 1)
            set_mode(link, "AUTO")
            arm_with_retry(link, timeout_s=120.0, mode="AUTO")
            t0 = wait_sample(link, timeout_s=5.0).time_s
            alt = 0.0
            while alt < 10.0:
                s = wait_sample(link, timeout_s=5.0)
                alt = s.alt_rel_m
                assert s.time_s - t0 < 60.0, f"still at {alt:.1f} m after 60 s of vehicle time (mode {link.custom_mode})"
