"""Integration with a real ArduPlane SITL binary (ARDUPLANE=/path/to/arduplane); skipped otherwise."""

from __future__ import annotations

import pytest
from pymavlink import mavutil

pytestmark = pytest.mark.sitl


def test_arduplane_sitl_heartbeat(arduplane_sitl):
    """The launcher's SITL speaks MAVLink as an ArduPilot fixed-wing to a fresh client."""
    assert arduplane_sitl.running
    conn = mavutil.mavlink_connection(arduplane_sitl.connection_string, retries=5, source_system=254)
    try:
        hb = None
        for _ in range(50):
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            if hb is not None and hb.autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
                break
        assert hb is not None, "no HEARTBEAT from ArduPlane SITL"
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.type == mavutil.mavlink.MAV_TYPE_FIXED_WING
        # the parameters loiterpath's plane.parm sets are in effect
        pv = None
        for _ in range(5):
            conn.mav.param_request_read_send(conn.target_system or 1, conn.target_component or 1,
                                             b"WP_LOITER_RAD", -1)
            pv = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                                 condition='PARAM_VALUE.param_id == "WP_LOITER_RAD"')
            if pv is not None:
                break
        assert pv is not None, "no PARAM_VALUE for WP_LOITER_RAD"
        assert pv.param_value == pytest.approx(80.0)
    finally:
        conn.close()
    assert arduplane_sitl.stop() is not None
    assert not arduplane_sitl.running
