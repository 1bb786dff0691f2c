"""Mission item validation against the wire: an item passes :func:`item_problem` exactly when
pymavlink can pack it as MISSION_ITEM_INT (the independent reference) and, in a global frame, its
position is on Earth; every item that passes survives the .plan and .waypoints files."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from loiterpath import files
from loiterpath.errors import InputError
from loiterpath.mission.items import (
    GLOBAL_FRAMES, NAV_COMMAND_END, Mission, MissionItem, check_items, item_problem,
)

_MAV = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)

ints = st.one_of(st.integers(-5, 70000), st.sampled_from([0, 16, 18, 22, 178, 65535, 65536, 255, 256]))
reals = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                  st.floats(-400, 400), st.sampled_from([0.0, 90.0, -90.0, 180.0, -180.0, 214.7483647, 214.74836475,
                                                         -214.7483648, 3.5e38, 1e39, 1e301]))
items = st.builds(MissionItem, command=ints, frame=st.one_of(st.integers(-1, 300), st.sampled_from(sorted(GLOBAL_FRAMES))),
                  param1=reals, param2=reals, param3=reals, param4=reals,
                  lat_deg=reals, lon_deg=reals, alt_m=reals)


def _packs(item: MissionItem) -> bool:
    try:
        msg = _MAV.mission_item_int_encode(1, 1, 0, item.frame, item.command, 0, 1, item.param1, item.param2,
                                           item.param3, item.param4, item.lat_e7, item.lon_e7, item.alt_m, 0)
        msg.pack(_MAV)
        return True
    except Exception:  # struct.error, OverflowError, ValueError (NaN to int)
        return False


def _on_earth(item: MissionItem) -> bool:
    return item.frame not in GLOBAL_FRAMES or (abs(item.lat_deg) <= 90 and abs(item.lon_deg) <= 180)


def _alt_ok(item: MissionItem) -> bool:
    # our rule beyond the wire: a NAV_* command needs an altitude; infinities are refused (JSON has none)
    return not math.isinf(item.alt_m) and not (math.isnan(item.alt_m) and 0 < item.command < NAV_COMMAND_END)


def _params_ok(item: MissionItem) -> bool:
    return all(math.isnan(v) or abs(v) <= 3.4028234663852886e38 for v in item.params)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(items)
def test_valid_exactly_when_the_encoder_packs_it(item):
    problem = item_problem(item)
    expected_ok = _packs(item) and _on_earth(item) and _alt_ok(item) and _params_ok(item)
    assert (problem is None) == expected_ok, (problem, item)
    if problem is not None:
        assert problem[0] in ("command", "frame", "param1", "param2", "param3", "param4", "lat_deg",
                              "lon_deg", "alt_m")


# (.waypoints keeps 6 decimals: a value within 5e-7 of the int32 edge, 214.7483647 in a local frame,
# can round past it; such items are left out of the read-back property)
valid_items = items.filter(lambda it: item_problem(it) is None and abs(it.lat_deg) < 214.748 and abs(it.lon_deg) < 214.748)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.lists(valid_items, min_size=1, max_size=4))
def test_files_read_back_what_passes(tmp_path_factory, nav):
    home = MissionItem(16, 0, lat_deg=-35.36, lon_deg=149.16, alt_m=584.0, current=True)
    mission = Mission((home, *nav), "ardupilot")
    d = tmp_path_factory.mktemp("rt")
    for name in ("m.plan", "m.waypoints"):
        path = files.write(mission, d / name)
        back = files.read_mission(path)   # never an InputError for an item that passed
        assert len(back.items) == len(mission.items)


def test_check_items_names_item_and_field():
    m = Mission((MissionItem(16, 0), MissionItem(16, 3, lat_deg=math.nan)), "ardupilot")
    with pytest.raises(InputError, match=r"^x.plan: item 1 latitude: got NaN"):
        check_items(m, "x.plan")
