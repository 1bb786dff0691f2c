"""Track readers: .tlog written with pymavlink, a DataFlash .bin written here, CSV; bad files."""

from __future__ import annotations

import numpy as np
import pytest
from _dataflash_writer import DataFlashWriter
from pymavlink import DFReader
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from loiterpath.check import Track, check_track, read_log, read_track, save_tlog
from loiterpath.check.synthetic import ideal_track
from loiterpath.errors import InputError


WALL0 = 1_700_000_000.0


def _gpi(mav, tr: Track, i: int, boot_ms: int):
    import math

    h = math.radians(tr.heading_deg[i])
    gs = tr.groundspeed_ms[i]
    return mav.global_position_int_encode(
        boot_ms, int(round(tr.lat[i] * 1e7)), int(round(tr.lon[i] * 1e7)), int(round(tr.alt_amsl_m[i] * 1000)),
        int(round(tr.alt_m[i] * 1000)), int(round(gs * math.cos(h) * 100)), int(round(gs * math.sin(h) * 100)), 0,
        int(round(tr.heading_deg[i] * 100)) % 36000)


def _tlog_messages(tr: Track, reboot_at: int | None = None, sysid: int = 1):
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    msgs, stamps = [], []

    def add(m, link, ts):
        m.pack(link)
        msgs.append(m)
        stamps.append(ts)

    add(mav.heartbeat_encode(1, 3, 0, 10, 4), mav, WALL0)
    item = gcs.mission_item_int_encode(1, 1, 2, 6, 18, 0, 1, 3.0, 0.0, -100.0, 0.0, -353632620, 1491652370, 100.0, 0)
    add(item, gcs, WALL0 + 0.01)
    for i in range(len(tr)):
        boot_ms = int(round((tr.t_s[i] + 30.0) * 1000))
        if reboot_at is not None and i >= reboot_at:
            boot_ms = int(round((tr.t_s[i] - tr.t_s[reboot_at]) * 1000)) + 500
        add(_gpi(mav, tr, i, boot_ms), mav, WALL0 + tr.t_s[i] + 0.02)
    return msgs, stamps


@pytest.fixture
def track(plan_ccw):
    return ideal_track(plan_ccw, dt_s=0.2, loiter_turns=1.5)


def test_tlog_round_trip(tmp_path, track, plan_ccw):
    msgs, stamps = _tlog_messages(track)
    p = save_tlog(tmp_path / "f.tlog", msgs, stamps)
    log = read_log(p)
    got = log.track
    assert len(got) == len(track)
    assert np.allclose(got.t_s - got.t_s[0], track.t_s - track.t_s[0], atol=1e-3)
    assert np.allclose(got.lat, track.lat, atol=1.5e-7) and np.allclose(got.lon, track.lon, atol=1.5e-7)
    assert np.allclose(got.alt_m, track.alt_m, atol=1e-3)
    assert np.allclose(got.groundspeed_ms, track.groundspeed_ms, atol=0.02)
    d = (got.heading_deg - track.heading_deg + 180) % 360 - 180
    assert np.all(np.abs(d) < 0.2)
    items = log.loiter_items()
    assert len(items) == 1 and items[0].command == 18 and items[0].param3 == -100.0
    assert items[0].lat == pytest.approx(-35.363262)
    rep = check_track(plan_ccw, got)
    assert rep.passed and rep.metrics.transit.xtrack_max_m < 0.05


def test_tlog_reboot_is_joined(tmp_path, track):
    k = len(track) // 2
    msgs, stamps = _tlog_messages(track, reboot_at=k)
    got = read_track(save_tlog(tmp_path / "r.tlog", msgs, stamps))
    assert np.all(np.diff(got.t_s) > 0)
    assert np.allclose(np.diff(got.t_s), np.diff(track.t_s), atol=2e-3)
    assert any("reboot" in n for n in got.notes)


def test_tlog_keeps_the_vehicle_with_most_positions(tmp_path, track):
    msgs, stamps = _tlog_messages(track)
    other, ost = _tlog_messages(track.slice_time(0, 5), sysid=7)
    got = read_track(save_tlog(tmp_path / "m.tlog", msgs + other, stamps + ost))
    assert len(got) == len(track)
    assert any("kept system 1" in n for n in got.notes)


def test_from_messages_live(track):
    msgs, stamps = _tlog_messages(track)
    for m, ts in zip(msgs, stamps):
        m._timestamp = ts
    got = Track.from_messages(msgs, source="udpin:0.0.0.0:14550")
    assert len(got) == len(track) and got.source.startswith("udpin")
    with pytest.raises(InputError, match="no GLOBAL_POSITION_INT"):
        Track.from_messages(msgs[:2])


def _bin(track: Track, with_pos: bool = True) -> bytes:
    w = DataFlashWriter()
    w.define(10, "POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")
    w.define(11, "GPS", "QBLLeff", "TimeUS,Status,Lat,Lng,Alt,Spd,GCrs")
    w.define(12, "CMD", "QHHHffffLLfB", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame")
    w.write("CMD", TimeUS=1000, CTot=3, CNum=2, CId=18, Prm1=2.0, Prm2=0.0, Prm3=-80.0, Prm4=0.0,
            Lat=-35.363262, Lng=149.165237, Alt=100.0, Frame=3)
    for i in range(len(track)):
        us = int(round((track.t_s[i] + 12.0) * 1e6))
        if with_pos:
            w.write("POS", TimeUS=us, Lat=track.lat[i], Lng=track.lon[i], Alt=track.alt_amsl_m[i],
                    RelHomeAlt=track.alt_m[i], RelOriginAlt=track.alt_m[i])
        w.write("GPS", TimeUS=us + 50, Status=3, Lat=track.lat[i], Lng=track.lon[i], Alt=track.alt_amsl_m[i],
                Spd=track.groundspeed_ms[i], GCrs=track.heading_deg[i])
    return w.data()


def test_dataflash_writer_is_valid_for_dfreader(tmp_path, track):
    p = tmp_path / "w.bin"
    p.write_bytes(_bin(track))
    log = DFReader.DFReader_binary(str(p))
    m = log.recv_match(type="POS")
    assert m.Lat == pytest.approx(track.lat[0], abs=1e-7) and m.RelHomeAlt == pytest.approx(track.alt_m[0])


def test_bin_round_trip(tmp_path, track, plan_ccw):
    p = tmp_path / "f.bin"
    p.write_bytes(_bin(track))
    log = read_log(p)
    got = log.track
    assert len(got) == len(track)
    assert np.allclose(got.t_s, track.t_s + 12.0, atol=1e-6)
    assert np.allclose(got.lat, track.lat, atol=1.5e-7) and np.allclose(got.lon, track.lon, atol=1.5e-7)
    assert np.allclose(got.alt_m, track.alt_m, atol=1e-4)
    assert np.allclose(got.groundspeed_ms, track.groundspeed_ms, atol=1e-3)
    (item,) = log.loiter_items()
    assert item.command == 18 and item.param3 == -80.0 and item.seq == 2
    assert check_track(plan_ccw, got).passed


def test_bin_falls_back_to_gps(tmp_path, track):
    p = tmp_path / "g.bin"
    p.write_bytes(_bin(track, with_pos=False))
    got = read_track(p)
    assert len(got) == len(track)
    assert any("GPS" in n for n in got.notes)
    assert np.allclose(got.alt_m, 0.0, atol=0.02)  # relative to the first fix


def test_csv_round_trip(tmp_path, track):
    p = track.save_csv(tmp_path / "t.csv")
    got = read_track(p)
    assert np.allclose(got.t_s, track.t_s, atol=1e-3)
    assert np.allclose(got.lat, track.lat, atol=1e-8)
    assert got.heading_deg is not None and got.alt_amsl_m is not None
    minimal = tmp_path / "m.csv"
    minimal.write_text("lat,lon,t_s,alt_m,comment\n-35.1,149.1,0,10,a\n-35.1001,149.1,1,11,b\n")
    got = read_track(minimal)
    assert list(got.t_s) == [0.0, 1.0] and got.heading_deg is None


@pytest.mark.parametrize("name,content,match", [
    ("a.gpx", b"<gpx/>", "unknown track format"),
    ("e.tlog", b"", "empty file"),
    ("g.tlog", bytes(range(256)) * 20, "no GLOBAL_POSITION_INT"),
    ("g.bin", b"hello world, not a log", "not an ArduPilot DataFlash"),
    ("h.csv", b"time,lat,lon\n1,2,3\n", "lacks column"),
    ("n.csv", b"t_s,lat,lon,alt_m\n0,1,2,x\n", "line 2"),
    ("o.csv", b"t_s,lat,lon,alt_m\n", "no samples"),
])
def test_bad_files_are_input_errors_naming_the_file(tmp_path, name, content, match):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(InputError, match=match) as ei:
        read_track(p)
    assert name in str(ei.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_track(tmp_path / "nope.tlog")


def test_bin_without_positions(tmp_path):
    w = DataFlashWriter()
    w.define(12, "CMD", "QHHHffffLLfB", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame")
    w.write("CMD", TimeUS=1, CTot=1, CNum=1, CId=16, Prm1=0, Prm2=0, Prm3=0, Prm4=0, Lat=1, Lng=2, Alt=3, Frame=3)
    p = tmp_path / "c.bin"
    p.write_bytes(w.data())
    with pytest.raises(InputError, match="no POS or GPS"):
        read_track(p)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1e5), st.floats(-89.9, 89.9), st.floats(-179.9, 179.9),
                          st.floats(-500, 5000)), min_size=1, max_size=50))
def test_csv_round_trip_any_samples(tmp_path_factory, rows):
    a = np.asarray(rows)
    tr = Track(a[:, 0], a[:, 1], a[:, 2], a[:, 3], source="h")
    p = tr.save_csv(tmp_path_factory.mktemp("csv") / "h.csv")
    got = read_track(p)
    assert np.allclose(got.t_s, tr.t_s, atol=6e-4) and np.allclose(got.lat, tr.lat, atol=6e-9)
    assert np.allclose(got.lon, tr.lon, atol=6e-9) and np.allclose(got.alt_m, tr.alt_m, atol=6e-4)


def test_tlog_without_boot_time_uses_receive_time(tmp_path, track):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs, stamps = [], []
    for i in range(len(track)):
        m = _gpi(mav, track, i, 0)
        m.pack(mav)
        msgs.append(m)
        stamps.append(WALL0 + track.t_s[i])
    got = read_track(save_tlog(tmp_path / "w.tlog", msgs, stamps))
    assert np.allclose(got.t_s, track.t_s - track.t_s[0], atol=2e-6)
    assert any("receive time" in n for n in got.notes)


def test_tlog_boot_clock_wrap_is_joined(tmp_path, track):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs, stamps = [], []
    start_ms = 2**32 - 5000  # the 32-bit millisecond clock wraps 5 s into the log
    for i in range(len(track)):
        m = _gpi(mav, track, i, (start_ms + int(round(track.t_s[i] * 1000))) % 2**32)
        m.pack(mav)
        msgs.append(m)
        stamps.append(WALL0 + track.t_s[i])
    got = read_track(save_tlog(tmp_path / "wrap.tlog", msgs, stamps))
    assert np.allclose(np.diff(got.t_s), np.diff(track.t_s), atol=2e-3)
