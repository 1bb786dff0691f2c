"""MAVSDK (the gRPC wrapper with its bundled mavsdk_server, as a user installs it from PyPI) against
the simulator and ArduPlane SITL: discovery of a vehicle that sends first, telemetry, parameters,
our ``.plan`` imported, uploaded and downloaded, arming, and starting the mission.

Where the simulator still differs from ArduPlane (issue 15), the assertion states ArduPlane's
behaviour, so it fails on the simulator until the simulator is fixed.
"""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
import sys
import time

import pytest

from _interop_support import HOME, MavsdkServer, exclusive_port, free_port, plane_parm_value, same_stored_item

pytest.importorskip("mavsdk_grpc", reason="MAVSDK-Python (pip install mavsdk-grpc) is a test dependency")
from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.mission_raw import MissionItem  # noqa: E402
from mavsdk_grpc.param import ParamError, ParamResult  # noqa: E402
from mavsdk_grpc.telemetry import FlightMode  # noqa: E402

#: MAVSDK's own default: a ground station listening on UDP 14540 for the vehicle to send first.
MAVSDK_DEFAULT_PORT = 14540
STEP_TIMEOUT_S = 30.0


async def first(stream, pred=lambda _: True):
    """The first value of a MAVSDK stream that satisfies ``pred``."""
    async for value in stream:
        if pred(value):
            return value


async def watch(stream, pred, timeout_s: float, seen: list):
    """The first value satisfying ``pred`` within ``timeout_s`` (None after it); every value in ``seen``."""
    async def scan():
        async for value in stream:
            seen.append(value)
            if pred(value):
                return value
    try:
        return await asyncio.wait_for(scan(), timeout_s)
    except asyncio.TimeoutError:
        return None


class Client:
    """A MAVSDK System on a mavsdk_server, with its own event loop (shared by a module's tests)."""

    def __init__(self, server: MavsdkServer):
        self.server = server
        self.loop = asyncio.new_event_loop()
        self.drone = System(mavsdk_server_address="127.0.0.1", port=server.grpc_port)
        self.run(self.drone.connect())
        self.run(first(self.drone.core.connection_state(), lambda s: s.is_connected))

    def run(self, coro, timeout_s: float = STEP_TIMEOUT_S, what: str = ""):
        try:
            return self.loop.run_until_complete(asyncio.wait_for(coro, timeout_s))
        except asyncio.TimeoutError:
            pytest.fail(f"MAVSDK: no answer within {timeout_s:g} s{': ' + what if what else ''}; "
                        f"mavsdk_server said:\n{self.server.tail()}")

    def close(self) -> None:
        self.server.stop()
        for task in asyncio.all_tasks(self.loop):
            task.cancel()
        self.loop.run_until_complete(asyncio.sleep(0))
        self.loop.close()


@pytest.fixture(scope="module")
def client(target):
    """MAVSDK connected the way its examples do for SITL: listening on a UDP port the vehicle sends to."""
    server = MavsdkServer(target.mavsdk_url).start()
    try:
        c = Client(server)
    except BaseException:
        server.stop()
        raise
    try:
        yield c
    finally:
        c.close()
        assert server.proc.poll() is not None, "mavsdk_server still running after teardown"


def plan_items(path) -> list[dict]:
    """The mission items of our ``.plan`` file, parsed here from its JSON."""
    doc = json.loads(path.read_text())
    items = []
    for it in doc["mission"]["items"]:
        p = it["params"]
        items.append({"command": it["command"], "frame": it["frame"], "params": [float(v) for v in p[:4]],
                      "lat": p[4], "lon": p[5], "alt": p[6], "autocontinue": int(it["autoContinue"])})
    return items


def from_mavsdk(item: MissionItem) -> dict:
    return {"command": item.command, "frame": item.frame,
            "params": [item.param1, item.param2, item.param3, item.param4],
            "lat": item.x / 1e7, "lon": item.y / 1e7, "alt": item.z, "autocontinue": item.autocontinue}


def near_home(lat: float, lon: float, tol_deg: float = 1e-4) -> bool:
    return abs(lat - HOME[0]) <= tol_deg and abs(lon - HOME[1]) <= tol_deg


# ----------------------------------------------------------------------------- telemetry
def test_position(client, target):
    # ArduPlane reports ~0,0 until its EKF has a fix, and altitude above 0 until home is set: wait for both
    seen: list = []
    pos = client.run(watch(client.drone.telemetry.position(),
                           lambda p: near_home(p.latitude_deg, p.longitude_deg)
                           and abs(p.absolute_altitude_m - HOME[2]) < 5.0 and abs(p.relative_altitude_m) < 5.0,
                           15.0, seen))
    assert pos is not None, f"no position at home (within 10 m, 5 m up or down); last seen: {seen[-1:]}"


def test_home(client, target):
    home = client.run(first(client.drone.telemetry.home(), lambda h: h.latitude_deg != 0.0), 10.0,
                      what="HOME_POSITION (ArduPlane streams it)")
    assert near_home(home.latitude_deg, home.longitude_deg, 1e-6)
    assert abs(home.absolute_altitude_m - HOME[2]) < 1.0


def test_boot_flight_mode_is_manual(client, target):
    # ArduPlane boots INITIALISING (MAVSDK: UNKNOWN), then MANUAL (about a second later at speedup 10)
    seen: list = []
    mode = client.run(watch(client.drone.telemetry.flight_mode(), lambda m: m == FlightMode.MANUAL, 8.0, seen))
    assert mode == FlightMode.MANUAL, f"flight modes seen: {sorted(set(str(m) for m in seen))}"


# ----------------------------------------------------------------------------- parameters
def test_integer_and_float_parameters(client, target):
    # WP_LOITER_RAD is an INT16 and NAVL1_PERIOD a REAL32 on ArduPlane; MAVSDK asks by the type it was told
    assert client.run(client.drone.param.get_param_int("WP_LOITER_RAD")) == int(plane_parm_value("WP_LOITER_RAD"))
    assert client.run(client.drone.param.get_param_float("NAVL1_PERIOD")) == pytest.approx(
        plane_parm_value("NAVL1_PERIOD"))


def test_parameter_types_are_arduplanes(client, target):
    for name, getter in (("WP_LOITER_RAD", client.drone.param.get_param_float),
                         ("NAVL1_PERIOD", client.drone.param.get_param_int)):
        with pytest.raises(ParamError) as err:
            client.run(getter(name))
        assert err.value._result.result == ParamResult.Result.WRONG_TYPE, f"{name}: {err.value}"


# ----------------------------------------------------------------------------- mission
def import_plan(client, path) -> list[MissionItem]:
    imported = client.run(client.drone.mission_raw.import_qgroundcontrol_mission(str(path)))
    return list(imported.mission_items)


def test_plan_imports_uploads_and_downloads_equal(client, target, mission_files):
    ours = plan_items(mission_files[".plan"])
    items = import_plan(client, mission_files[".plan"])
    # MAVSDK puts the plan's home at seq 0 for ArduPilot, then our items in order
    assert len(items) == len(ours) + 1
    assert near_home(items[0].x / 1e7, items[0].y / 1e7, 1e-6)
    assert [i.seq for i in items] == list(range(len(items)))
    for k, (mine, imp) in enumerate(zip(ours, items[1:]), start=1):
        assert same_stored_item(mine, from_mavsdk(imp)) == [], f"item {k} as MAVSDK imported it"

    client.run(client.drone.mission_raw.upload_mission(items), what="mission upload")
    down = client.run(client.drone.mission_raw.download_mission(), what="mission download")
    assert len(down) == len(items)
    # seq 0 is ArduPilot's home, not the uploaded one; the rest is our mission, as ArduPilot stores it
    assert near_home(down[0].x / 1e7, down[0].y / 1e7, 1e-5)
    for k, (mine, got) in enumerate(zip(ours, down[1:]), start=1):
        assert same_stored_item(mine, from_mavsdk(got)) == [], f"item {k} downloaded"


# ----------------------------------------------------------------------------- arming, mission start
def test_is_armable(client, target):
    # ArduPlane's SYS_STATUS carries prearm/compass/battery health bits; MAVSDK needs them for is_armable
    health = client.run(first(client.drone.telemetry.health(), lambda h: h.is_armable), 30.0,
                        what="health.is_armable")
    assert health.is_global_position_ok and health.is_home_position_ok


def test_arm_and_start_mission(client, target, mission_files):
    from mavsdk_grpc.action import ActionError

    items = import_plan(client, mission_files[".plan"])
    client.run(client.drone.mission_raw.upload_mission(items), what="mission upload")
    deadline = time.monotonic() + 40.0
    while True:  # ArduPlane refuses to arm until its prearm checks pass a few seconds after boot
        try:
            client.run(client.drone.action.arm(), what="arm")
            break
        except ActionError as exc:
            if time.monotonic() > deadline:
                pytest.fail(f"arming refused for 40 s: {exc}")
            time.sleep(1.0)
    assert client.run(first(client.drone.telemetry.armed(), bool), 10.0, what="armed telemetry")

    client.run(client.drone.mission_raw.start_mission(), what="start mission")
    mode = client.run(first(client.drone.telemetry.flight_mode(), lambda m: m == FlightMode.MISSION), 10.0,
                      what="flight mode MISSION after start")
    assert mode == FlightMode.MISSION
    progress = client.run(first(client.drone.mission_raw.mission_progress(), lambda p: p.current >= 1), 10.0,
                          what="mission progress")
    assert progress.total == len(items)


# ----------------------------------------------------------------------------- default port
@pytest.mark.xdist_group("udp-14540")
@pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning")  # inside mavsdk_grpc's launcher
def test_finds_simulator_on_default_port():
    """A new user's two steps: ``loiterpath sim --out udpout:127.0.0.1:14540``, then a MAVSDK script's
    ``System()`` and ``connect()`` with no address (its bundled server on udpin://0.0.0.0:14540)."""
    with exclusive_port(MAVSDK_DEFAULT_PORT):
        sim = subprocess.Popen([sys.executable, "-m", "loiterpath", "sim", "--out",
                                f"udpout:127.0.0.1:{MAVSDK_DEFAULT_PORT}", "--home", f"{HOME[0]},{HOME[1]},{HOME[2]:g}",
                                "--speedup", "4", "--quiet"],
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        loop = asyncio.new_event_loop()
        drone = System(port=free_port())    # the gRPC port only: 50051 may be another worker's
        proc = None
        try:
            async def scenario():
                nonlocal proc
                connect = asyncio.ensure_future(drone.connect())
                while drone._server_process is None and not connect.done():
                    await asyncio.sleep(0.01)
                proc = drone._server_process
                await connect
                await first(drone.core.connection_state(), lambda s: s.is_connected)
                return await first(drone.telemetry.position(), lambda p: near_home(p.latitude_deg, p.longitude_deg))

            try:
                pos = loop.run_until_complete(asyncio.wait_for(scenario(), STEP_TIMEOUT_S))
            except asyncio.TimeoutError:
                pytest.fail(f"MAVSDK on its default port found no simulator within {STEP_TIMEOUT_S:g} s "
                            f"(loiterpath sim {'exited ' + str(sim.poll()) if sim.poll() is not None else 'running'})")
            assert math.isfinite(pos.absolute_altitude_m)
        finally:
            if proc is None:
                proc = drone._server_process
            if proc is not None:
                proc.kill()
                proc.wait(timeout=10)
            for task in asyncio.all_tasks(loop):
                task.cancel()
            loop.run_until_complete(asyncio.sleep(0))
            loop.close()
            sim.kill()
            out = sim.communicate(timeout=10)[0]
        assert proc is not None and proc.poll() is not None
        assert "Traceback" not in out, out
