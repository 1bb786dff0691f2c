"""Hostile files: mission readers (.waypoints, .plan, Plan .json) and track readers (.tlog, .bin, .csv).

Random bytes, byte-level mutations of valid files (flips, cuts, insertions, truncation, repeated
chunks) and, for the JSON formats, structural mutations (any value replaced by any JSON value, keys
dropped) must give an :class:`~loiterpath.errors.InputError` (or another ValueError) or a valid
result: never another exception, never a hang (every call is timed). Bounded: a fixed number of
hypothesis examples per reader, derandomized so CI runs are repeatable.
"""

from __future__ import annotations

import json
import math
import signal
import struct
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav2

from loiterpath.check import Track, read_track, save_tlog
from loiterpath.files import read_mission, read_plan, write
from loiterpath.mission.items import Mission
from loiterpath.mission.plan import Plan

CALL_LIMIT_S = 3.0
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ------------------------------------------------------------------------------------- seed files
def _plan() -> Plan:
    from loiterpath.mission.planner import make_plan

    return make_plan(start_lat=-35.3550, start_lon=149.1500, start_alt_m=100.0, heading_deg=90.0,
                     sensor_lat=-35.363262, sensor_lon=149.175237, radius_m=120.0, loiter_alt_m=120.0,
                     airspeed_ms=22.0, bank_limit_deg=65.0, home=(-35.363262, 149.165237, 584.0))


def _tlog_bytes(n: int = 40) -> bytes:
    mav = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs, stamps = [], []
    t0 = 1_700_000_000.0
    hb = mav.heartbeat_encode(1, 3, 0, 10, 4)
    hb.pack(mav)
    msgs.append(hb)
    stamps.append(t0)
    for i in range(n):
        m = mav.global_position_int_encode(30_000 + 200 * i, -353632620 + 100 * i, 1491652370 + 150 * i,
                                           684_000, 100_000, 1500, 1500, 0, 4500)
        m.pack(mav)
        msgs.append(m)
        stamps.append(t0 + 0.2 * i)
    with tempfile.TemporaryDirectory() as d:
        return save_tlog(Path(d) / "s.tlog", msgs, stamps).read_bytes()


def _bin_bytes(n: int = 40) -> bytes:
    """A small DataFlash log: FMT for FMT and POS, then POS records (written here from the format)."""
    head = b"\xa3\x95"

    def fmt(mtype, name, fmtstr, cols):
        body = struct.calcsize("<" + fmtstr.replace("n", "4s").replace("N", "16s").replace("Z", "64s")
                               .replace("L", "i"))
        return head + bytes([128]) + struct.pack("<BB4s16s64s", mtype, 3 + body, name.encode(),
                                                 fmtstr.encode(), cols.encode())

    out = bytearray(fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    out += fmt(10, "POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")
    for i in range(n):
        out += head + bytes([10]) + struct.pack("<Qiifff", 12_000_000 + 200_000 * i, -353632620 + 100 * i,
                                                1491652370 + 150 * i, 684.0, 100.0, 100.0)
    return bytes(out)


def _csv_bytes(n: int = 40) -> bytes:
    t = [0.2 * i for i in range(n)]
    tr = Track(t_s=t, lat=[-35.36 + 1e-5 * i for i in range(n)], lon=[149.16 + 1e-5 * i for i in range(n)],
               alt_m=[100.0] * n, heading_deg=[45.0] * n, groundspeed_ms=[21.0] * n)
    return tr.to_csv_text().encode()


@pytest.fixture(scope="module")
def seeds() -> dict[str, bytes]:
    plan = _plan()
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for suffix in (".waypoints", ".plan", ".json"):
            out[suffix] = write(plan, Path(d) / f"seed{suffix}").read_bytes()
    out[".tlog"], out[".bin"], out[".csv"] = _tlog_bytes(), _bin_bytes(), _csv_bytes()
    return out


# ------------------------------------------------------------------------------------- mutations
@st.composite
def mutated(draw, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["flip", "cut", "insert", "truncate", "repeat", "overwrite"]))
        n = len(b)
        i = draw(st.integers(0, max(0, n - 1)))
        if op == "flip" and n:
            b[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut" and n:
            del b[i:i + draw(st.integers(1, 64))]
        elif op == "insert":
            b[i:i] = draw(st.binary(min_size=1, max_size=32))
        elif op == "truncate":
            del b[i:]
        elif op == "repeat" and n:
            chunk = b[i:i + draw(st.integers(1, 256))]
            b[i:i] = chunk * draw(st.integers(1, 20))
        elif op == "overwrite" and n:
            junk = draw(st.sampled_from([b"\x00" * 8, b"\xff" * 8, b"nan", b"-1e309", b"1e400", b"\xa3\x95\x80",
                                         b"\xfd\xff\x00\x00", b"NaN", b"inf", b"99999999999999999999"]))
            b[i:i + len(junk)] = junk
    return bytes(b)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats()
    | st.sampled_from([1e308, -1e308, 0.0, -0.0, 1e-320, math.inf, -math.inf, math.nan]) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=8)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


@st.composite
def json_mutated(draw, data: bytes) -> bytes:
    doc = json.loads(data)
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        if draw(st.booleans()) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(json_values)
    text = json.dumps(doc)          # NaN and Infinity come out as bare tokens: readers must cope
    return text.encode()


# ------------------------------------------------------------------------------------- the calls
class _Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _read(suffix: str, data: bytes, reader):
    """Write ``data`` to a fresh file and read it: returns the result or the ValueError raised.

    A call running over CALL_LIMIT_S is interrupted (SIGALRM) and fails the test as a hang.
    """
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"f{suffix}"
        p.write_bytes(data)
        t0 = time.monotonic()
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, CALL_LIMIT_S)
        try:
            result = reader(p)
        except ValueError as exc:            # InputError is a ValueError
            result = exc
        except _Hang:
            raise AssertionError(f"{reader.__name__}({suffix}) hung (> {CALL_LIMIT_S} s) on {len(data)} "
                                 f"bytes starting {data[:60]!r}") from None
        except Exception as exc:  # noqa: BLE001 - the point of the test
            raise AssertionError(f"{reader.__name__}({suffix}) raised {type(exc).__name__}: {exc} "
                                 f"for {len(data)} bytes starting {data[:60]!r}") from exc
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
        took = time.monotonic() - t0
    assert took < CALL_LIMIT_S, f"{reader.__name__}({suffix}) took {took:.1f} s on {len(data)} bytes"
    if isinstance(result, ValueError):
        assert str(result), "an error without a message"
    return result


def _bin_fmt(mtype: int, name: str, fmtstr: str, cols: str) -> bytes:
    sizes = {"Q": 8, "L": 4, "f": 4, "B": 1, "n": 4, "N": 16, "Z": 64}
    body = sum(sizes[c] for c in fmtstr)
    return b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", mtype, 3 + body, name.encode(), fmtstr.encode(),
                                           cols.encode())


def test_bin_with_more_columns_than_fields_is_an_input_error(tmp_path):
    from loiterpath.errors import InputError

    data = _bin_fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
    data += _bin_fmt(10, "POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt,Alt")
    for i in range(3):
        data += b"\xa3\x95\x0a" + struct.pack("<Qiifff", 1_000_000 * i, -353632620, 1491652370, 684.0, 100.0, 0.0)
    p = tmp_path / "cols.bin"
    p.write_bytes(data)
    with pytest.raises(InputError):
        read_track(p)


def _check_mission(result):
    if isinstance(result, Mission):
        for it in result.items:
            assert isinstance(it.command, int) and isinstance(it.frame, int)


def _read_mission_any(p):
    """read_mission for the default convention and the other one."""
    m = read_mission(p)
    read_mission(p, autopilot="px4" if m.autopilot == "ardupilot" else "ardupilot") \
        if p.suffix != ".json" else None
    return m


MISSION_SUFFIXES = [".waypoints", ".plan", ".json"]
TRACK_SUFFIXES = [".tlog", ".bin", ".csv"]


def test_seed_files_read_back(seeds):
    for s in MISSION_SUFFIXES:
        assert isinstance(_read(s, seeds[s], read_mission), Mission)
    assert isinstance(_read(".json", seeds[".json"], read_plan), Plan)
    for s in TRACK_SUFFIXES:
        tr = _read(s, seeds[s], read_track)
        assert isinstance(tr, Track) and len(tr) == 40, (s, tr)


@pytest.mark.parametrize("suffix", MISSION_SUFFIXES)
def test_mission_readers_on_random_bytes(suffix):
    @SETTINGS
    @given(st.binary(max_size=2000) | st.text(max_size=500).map(str.encode))
    def run(data):
        _check_mission(_read(suffix, data, _read_mission_any))
    run()


@pytest.mark.parametrize("suffix", MISSION_SUFFIXES)
def test_mission_readers_on_mutated_files(seeds, suffix):
    @SETTINGS
    @given(st.data())
    def run(data):
        blob = data.draw(mutated(seeds[suffix]))
        _check_mission(_read(suffix, blob, _read_mission_any))
        if suffix == ".json":
            _read(suffix, blob, read_plan)
    run()


@pytest.mark.parametrize("suffix", [".plan", ".json"])
def test_json_readers_on_structurally_mutated_files(seeds, suffix):
    @settings(SETTINGS, max_examples=120)
    @given(st.data())
    def run(data):
        blob = data.draw(json_mutated(seeds[suffix]))
        _check_mission(_read(suffix, blob, _read_mission_any))
        if suffix == ".json":
            _read(suffix, blob, read_plan)
    run()


def _check_track(result):
    if isinstance(result, Track):
        assert len(result) > 0
        assert all(math.isfinite(v) for v in result.t_s[:5])


@pytest.mark.parametrize("suffix", TRACK_SUFFIXES)
def test_track_readers_on_random_bytes(suffix):
    @SETTINGS
    @given(st.binary(max_size=4000))
    def run(data):
        _check_track(_read(suffix, data, read_track))
    run()


@pytest.mark.parametrize("suffix", TRACK_SUFFIXES)
def test_track_readers_on_mutated_files(seeds, suffix):
    @settings(SETTINGS, max_examples=100)
    @given(st.data())
    def run(data):
        _check_track(_read(suffix, data.draw(mutated(seeds[suffix])), read_track))
    run()


def test_bin_with_zero_length_format_does_not_hang(tmp_path):
    import subprocess
    import sys

    data = _bin_fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
    data += b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", 10, 0, b"POS", b"", b"")
    data += b"\xa3\x95\x0a" + struct.pack("<Qiifff", 1, 2, 3, 4.0, 5.0, 6.0)
    p = tmp_path / "zero.bin"
    p.write_bytes(data)
    code = ("import sys\nfrom loiterpath.check import read_track\nfrom loiterpath.errors import InputError\n"
            "try:\n    read_track(sys.argv[1])\nexcept InputError:\n    sys.exit(0)\nsys.exit(3)\n")
    try:
        r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, timeout=5)
    except subprocess.TimeoutExpired:
        pytest.fail("read_track did not return within 5 s (hang)")
    assert r.returncode == 0, r.stderr.decode()[-500:]
