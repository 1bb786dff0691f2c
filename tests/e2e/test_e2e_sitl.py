"""The end-to-end flow against a real ArduPlane SITL (ARDUPLANE=/path/to/arduplane); skipped otherwise."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def test_takeoff_hold_route_and_check_on_arduplane(arduplane_sitl, tmp_path):
    """One scenario against real ArduPlane: the demo's takeoff mission, hold, then fly_to_sensor to a
    clockwise 150 m loiter 1.5 km away; the loiter is captured clockwise and the check passes."""
    from loiterpath.demo import CMAC_HOME, arm_with_retry, takeoff_mission, wait_holding, _dest
    from loiterpath.fly import fly_to_sensor
    from loiterpath.link import connect, request_telemetry, set_current, set_mode, upload

    speedup = arduplane_sitl.speedup
    hold = _dest(CMAC_HOME[0], CMAC_HOME[1], 353.0, 900.0)
    sensor = _dest(hold[0], hold[1], 100.0, 1500.0)
    with connect(arduplane_sitl.connection_string, timeout_s=30.0) as link:
        request_telemetry(link, 10.0)
        mission = takeoff_mission(CMAC_HOME, *hold)
        assert upload(link, mission).verified
        set_current(link, 1)
        set_mode(link, "AUTO")
        arm_with_retry(link, timeout_s=120.0, mode="AUTO")
        wait_holding(link, hold[0], hold[1], len(mission.items) - 1, timeout_wall_s=900.0 / speedup + 60.0)
        res = fly_to_sensor(link, sensor_lat=sensor[0], sensor_lon=sensor[1], radius_m=150.0, loiter_alt_m=100.0,
                            direction="cw", turns=1, record_tlog=tmp_path / "track.tlog")
    assert res.upload.verified
    assert res.captured and res.plan.direction == "cw"
    assert res.report is not None and res.report.metrics.loiter.direction == "cw"
    assert res.report.passed, res.report.summary_text()
