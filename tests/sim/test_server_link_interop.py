"""The project's own MAVLink client (loiterpath.link) against the simulator, with signing required."""

from __future__ import annotations

import pytest
from _server_support import StubVehicle

from loiterpath.mission.items import Mission, MissionItem
from loiterpath.sim import start_simulator

link_connection = pytest.importorskip("loiterpath.link.connection")
link_mission = pytest.importorskip("loiterpath.link.mission")


def test_link_upload_verify_with_passphrase_signing():
    with start_simulator(vehicle=StubVehicle(), require_signing_key="correct horse", speedup=30.0) as sim:
        link = link_connection.connect(sim.connection_string, timeout_s=10.0, signing_key="correct horse")
        try:
            items = (MissionItem(16, 0, lat_deg=47.39, lon_deg=8.54, alt_m=488.0),
                     MissionItem(18, 6, 2.0, 0.0, -300.0, 0.0, 47.40, 8.55, 100.0),
                     MissionItem(19, 6, 30.0, 0.0, -120.0, 1.0, 47.40, 8.55, 100.0))
            result = link_mission.upload(link, Mission(items))
            assert result.verified
            stored = result.stored.items
            assert stored[1].param3 == -300.0 and stored[2].param3 == -1.0   # LOITER_TIME keeps only the sign
        finally:
            link.close()
        assert sim.server.stats["rejected_signing"] == 0
