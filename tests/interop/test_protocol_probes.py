"""Differential protocol probes: the embedded simulator answers ground stations as ArduPlane SITL does.

The same probes (``protocol_probes.py``) run against the embedded simulator (always) and are
compared with ArduPlane's answers: those recorded once in ``arduplane_observations.json``
(``measure_arduplane.py`` re-records them), and, with the ``sitl`` marker, a live ArduPlane
SITL probed in the same run. Tolerances are per probe; the differences left on purpose are the
``NOT_SIMULATED`` / ``KNOWN_*`` sets below, each explained in docs/sim-fidelity.md ("Protocol").
"""

from __future__ import annotations

import fcntl
import json
import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import protocol_probes as pp  # noqa: E402

CMAC = (-35.363262, 149.165237, 584.0)
RECORDED = HERE / "arduplane_observations.json"

#: Streamed by ArduPlane, not by the simulator (no terrain database; AVAILABLE_MODES_MONITOR is not in
#: the dialect it encodes with; PARAM_VALUE/STATUSTEXT here are ArduPlane's sensor calibrations).
NOT_SIMULATED = {"TERRAIN_REPORT", "TERRAIN_REQUEST", "AVAILABLE_MODES_MONITOR", "PARAM_VALUE", "STATUSTEXT"}
#: Event messages whose count depends on the flight, not on a stream rate.
EVENTS = {"MISSION_ITEM_REACHED", "STATUSTEXT", "TIMESYNC", "COMMAND_ACK", "HOME_POSITION", "GPS_GLOBAL_ORIGIN"}
#: Parameter values that belong to the flight model (loiterpath/sim/vehicle.py), calibrated separately.
KNOWN_VALUE_DIFFERENCES = {"AIRSPEED_MIN", "PTCH_LIM_MAX_DEG", "PTCH_LIM_MIN_DEG", "TRIM_THROTTLE"}
#: REQUEST_MESSAGE accepted by both, sent only by ArduPlane (not in the simulator's dialect).
KNOWN_NOT_SENT = {"AVAILABLE_MODES"}


# ---------------------------------------------------------------------------------------------- fixtures
def _run(connect: str, first_heartbeat=None) -> dict:
    client = pp.Client(connect)
    try:
        obs = pp.run_all(client, CMAC)
    finally:
        client.close()
    hbs = obs["boot"]["heartbeats"]
    obs["first_heartbeat"] = first_heartbeat if first_heartbeat is not None else (hbs[0][1] if hbs else None)
    return obs


def _once_per_run(request, tmp_path_factory, name: str, compute) -> dict:
    """``compute()`` once per test run, even when xdist spreads this module's tests over workers
    (they share the result through a file, under a lock); always a JSON round trip."""
    workerinput = getattr(request.config, "workerinput", None)
    if workerinput is None:
        return json.loads(json.dumps(compute()))
    root = tmp_path_factory.getbasetemp().parent / f"protocol-probes-{workerinput['testrunuid']}"
    root.mkdir(exist_ok=True)
    data = root / f"{name}.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not data.exists():
            try:
                obs = compute()
            except pytest.skip.Exception as exc:
                obs = {"skip": str(exc.msg)}
            data.write_text(json.dumps(obs))
        obs = json.loads(data.read_text())
    if "skip" in obs:
        pytest.skip(obs["skip"])
    return obs


def _probe_simulator() -> dict:
    from loiterpath.sim import start_simulator

    with start_simulator(listen="tcp:127.0.0.1:0", home=CMAC, speedup=20) as sim:
        return _run(sim.connection_string)


@pytest.fixture(scope="module")
def sim_obs(request, tmp_path_factory) -> dict:
    return _once_per_run(request, tmp_path_factory, "simulator", _probe_simulator)


def _free_instance() -> int:
    from loiterpath.sim.arduplane import free_instance

    return free_instance()


@pytest.fixture(scope="module")
def live_obs(request, tmp_path_factory) -> dict:
    return _once_per_run(request, tmp_path_factory, "arduplane", _probe_arduplane)


def _probe_arduplane() -> dict:
    from loiterpath.sim.arduplane import ArduPlaneSITL, find_arduplane

    path = find_arduplane()
    if path is None:
        pytest.skip("no ArduPlane SITL binary: set ARDUPLANE=/path/to/arduplane (see sitl/README.md)")
    if not os.access(path, os.X_OK):
        pytest.skip(f"ArduPlane SITL binary {path} is not executable")
    sitl = ArduPlaneSITL(binary=path, instance=_free_instance(), speedup=10, home=(*CMAC, 353.0))
    sitl.start(timeout_s=120)
    try:
        return _run(sitl.connection_string, pp.heartbeat_fields(sitl.heartbeat))
    finally:
        sitl.stop()


@pytest.fixture(params=["recorded", pytest.param("live", marks=pytest.mark.sitl)])
def ap(request) -> dict:
    """ArduPlane's observations: recorded (always) or live (sitl)."""
    if request.param == "recorded":
        return json.loads(RECORDED.read_text())
    return request.getfixturevalue("live_obs")


# ---------------------------------------------------------------------------------------------- helpers
def _close(a: float, b: float, rel: float, abs_: float) -> bool:
    return abs(a - b) <= max(abs_, rel * max(abs(a), abs(b)))


def _bits(v: int) -> list[str]:
    return pp.sensor_bits(v)


def _same_bits(label: str, a: dict, b: dict) -> None:
    for k in ("present", "enabled", "health"):
        assert a[k] == b[k], (f"{label} {k}: ArduPlane {_bits(a[k])} simulator {_bits(b[k])}; "
                              f"only ArduPlane {_bits(a[k] & ~b[k])}, only simulator {_bits(b[k] & ~a[k])}")


def _streamed(rates: dict) -> dict:
    return {k: v for k, v in rates.items() if k not in EVENTS}


def _compare_rates(label: str, a: dict, b: dict, rel: float = 0.2, extra_ok: set = frozenset()) -> None:
    a, b = _streamed(a), _streamed(b)
    missing = sorted(set(a) - set(b) - NOT_SIMULATED)
    assert not missing, f"{label}: ArduPlane sends {missing}, the simulator does not"
    extra = sorted(set(b) - set(a) - set(extra_ok))
    assert not extra, f"{label}: the simulator sends {extra}, ArduPlane does not"
    off = {k: (a[k], b[k]) for k in set(a) & set(b) if not _close(a[k], b[k], rel, 0.15)}
    assert not off, f"{label}: rates (ArduPlane, simulator) Hz differ: {off}"


# ---------------------------------------------------------------------------------------------- tests
def test_heartbeats(ap, sim_obs):
    assert sim_obs["first_heartbeat"] == ap["first_heartbeat"]          # INITIALISING, CALIBRATING
    assert sim_obs["boot"]["heartbeats"][-1][1] == ap["boot"]["heartbeats"][-1][1]   # then MANUAL, STANDBY
    for key in ("disarmed_heartbeat", "armed_ground_heartbeat", "flying_heartbeat", "guided_heartbeat"):
        assert sim_obs["flight"][key] == ap["flight"][key], key


def test_sys_status_bits_and_battery(ap, sim_obs):
    # 20 s after boot: the same sensors present (the simulator passes its pre-arm checks sooner, so
    # enabled/health are compared once both are ready, below)
    assert ap["boot"]["sys_status"][-1][1]["present"] == sim_obs["boot"]["sys_status"][-1][1]["present"]
    for key in ("disarmed_sys_status", "armed_ground_sys_status", "flying_sys_status"):
        a, b = ap["flight"][key], sim_obs["flight"][key]
        _same_bits(key, a, b)
        assert _close(a["voltage_battery"], b["voltage_battery"], 0.0, 800), key
        assert abs(a["battery_remaining"] - b["battery_remaining"]) <= 10, key
    assert ap["flight"]["disarmed_sys_status"]["current_battery"] == sim_obs["flight"]["disarmed_sys_status"][
        "current_battery"] == 0
    assert sim_obs["flight"]["flying_sys_status"]["current_battery"] > 500       # > 5 A flying, as ArduPlane
    assert ap["flight"]["flying_sys_status"]["current_battery"] > 500


def test_streams_unasked(ap, sim_obs):
    _compare_rates("on the ground", ap["streams"]["rates_hz"], sim_obs["streams"]["rates_hz"])
    _compare_rates("flying", ap["flight"]["flying_rates_hz"], sim_obs["flight"]["flying_rates_hz"])
    # home goes out every few seconds while disarmed, with the EKF origin
    for name in ("HOME_POSITION", "GPS_GLOBAL_ORIGIN"):
        a, b = ap["streams"]["rates_hz"].get(name, 0), sim_obs["streams"]["rates_hz"].get(name, 0)
        assert _close(a, b, 0.5, 0.05), (name, a, b)
    # and the vehicle's own TIMESYNC request about every 10 s
    assert _close(ap["streams"]["rates_hz"]["TIMESYNC"], sim_obs["streams"]["rates_hz"]["TIMESYNC"], 0.5, 0.05)


def test_request_data_stream(ap, sim_obs):
    for phase in ("all_off", "position_4hz", "extra1_2hz"):
        _compare_rates(f"REQUEST_DATA_STREAM {phase}", ap["request_data_stream"][phase],
                       sim_obs["request_data_stream"][phase])


def test_parameter_types_values_and_unknown_names(ap, sim_obs):
    a, b = ap["params"], sim_obs["params"]
    for name, sp in b["params"].items():
        if sp is None:
            assert a["params"][name] is None, f"{name}: ArduPlane has it, the simulator does not serve it"
            continue
        ap_p = a["params"][name]
        assert ap_p is not None, f"{name}: the simulator serves a parameter ArduPlane does not have"
        assert pp.named_type(sp["type"]) == pp.named_type(ap_p["type"]), name
        assert sp["index"] == ap_p["index"] == 65535, name                    # a read by name
        if name not in KNOWN_VALUE_DIFFERENCES:
            assert sp["value"] == pytest.approx(ap_p["value"], rel=1e-6), name
    assert b["index0_read"] == a["index0_read"]
    for probe in ("unknown_read", "bad_index_read", "unknown_set"):
        for obs in (a, b):
            assert "NO_SUCH_PARAM" not in obs[probe]["param_values"], probe
            assert not [t for t in obs[probe]["texts"] if "NO_SUCH" in t or "param" in t.lower()], probe
        assert b[probe]["param_values"] == [], probe       # nothing at all from the simulator
    for label, sa in a["sets"].items():
        sb = b["sets"][label]
        assert sb["echo"] == pytest.approx(sa["echo"], rel=1e-7), label
        if "echo_type" in sa:
            assert sb["echo_type"] == sa["echo_type"] and sb["read_back"] == sa["read_back"], label


def test_autopilot_version(ap, sim_obs):
    a, b = ap["autopilot_version"], sim_obs["autopilot_version"]
    ra, rb = a["request_message"], b["request_message"]
    assert rb["capability_names"] == ra["capability_names"]
    assert rb["flight_sw_version"] >> 16 == ra["flight_sw_version"] >> 16       # major.minor
    assert rb["flight_custom_version"] != "00" * 8 and len(rb["flight_custom_version"]) == 16
    assert b["capabilities_command"] == a["capabilities_command"]


def test_timesync_answer(ap, sim_obs):
    a, b = ap["timesync"], sim_obs["timesync"]
    assert a["answered"] and b["answered"] and a["tc1_nonzero"] and b["tc1_nonzero"]
    assert abs(b["tc1_ns_vs_boot"]) <= 3.0            # the vehicle's boot clock, in ns


def test_request_message_and_message_interval_answers(ap, sim_obs):
    for name, ra in ap["request_message"].items():
        rb = sim_obs["request_message"][name]
        assert rb["result"] == ra["result"], (name, pp.result_name(ra["result"]), pp.result_name(rb["result"]))
        if name not in KNOWN_NOT_SENT | {"TIMESYNC"}:    # the vehicle sends TIMESYNC requests by itself
            assert rb["sent"] == ra["sent"], name
    for name, ra in ap["message_interval"].items():
        rb = sim_obs["message_interval"][name]
        assert (rb["result"], rb["reset_result"]) == (ra["result"], ra["reset_result"]), name
        if name not in EVENTS | {"HOME_POSITION"}:
            assert _close(ra["rate_hz"], rb["rate_hz"], 0.0, 0.6), (name, ra["rate_hz"], rb["rate_hz"])


def test_mission_item_0_is_home(ap, sim_obs):
    a, b = ap["mission_home"], sim_obs["mission_home"]
    assert (b["upload_result"], b["count"]) == (a["upload_result"], a["count"]) == (0, 3)
    ia, ib = a["item0"], b["item0"]
    assert (ib["command"], ib["frame"], ib["params"]) == (ia["command"], ia["frame"], ia["params"])
    for obs in (ia, ib):
        assert abs(obs["d_lat_deg"]) < 1e-6 and abs(obs["d_lon_deg"]) < 1e-6 and abs(obs["d_alt_m"]) < 1.0


def test_command_answers(ap, sim_obs):
    assert sim_obs["ground_commands"] == ap["ground_commands"]
    keys = ("arm_result", "arm_again", "arm_texts", "takeoff_mode_result", "reached_40m", "takeoff_do_change_speed",
            "reposition_long", "reposition_int", "guided_after_reposition", "guided_do_change_speed",
            "guided_do_change_speed_out_of_range", "guided_do_change_speed_groundspeed", "flying_texts",
            "disarm_in_air", "disarm_texts")
    diffs = {k: (ap["flight"][k], sim_obs["flight"][k]) for k in keys if ap["flight"][k] != sim_obs["flight"][k]}
    assert not diffs, f"(ArduPlane, simulator): {diffs}"


def test_statustexts_are_arduplane_texts(ap, sim_obs):
    # every boot text the simulator sends is one ArduPlane sends; "Throttle armed" on arming; none on
    # a mode change, "No such mode 99" for a mode there is not
    assert set(sim_obs["boot"]["texts"]) <= set(ap["boot"]["texts"])
    assert sim_obs["boot"]["texts"]
    assert sim_obs["flight"]["arm_texts"] == ap["flight"]["arm_texts"] == ["Throttle armed"]
    assert sim_obs["ground_commands"]["mode_texts"] == ap["ground_commands"]["mode_texts"]


def test_parameter_file_over_ftp(ap, sim_obs):
    # MAVProxy's first way to the parameters: MAVLink FTP of @PARAM/param.pck (decoded with its own decoder)
    a, b = ap["ftp_params"], sim_obs["ftp_params"]
    for key in ("open", "burst_stopped_by", "eof_nak", "terminate", "missing_file_nak", "unknown_opcode_nak"):
        assert b[key] == a[key], key
    assert b["read"] == b["length"] > 6 and a["read"] > 6
    for name, got in b["params"].items():
        want = a["params"][name]
        assert (got is None) == (want is None), name
        if got is not None:
            assert got[1] == want[1], name                                    # the same packed type
            if name not in KNOWN_VALUE_DIFFERENCES:
                assert got[0] == pytest.approx(want[0], rel=1e-6), name
    assert b["count"] == sim_obs["params"]["count"]                         # the same set as PARAM_VALUE
