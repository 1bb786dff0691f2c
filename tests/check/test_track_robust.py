"""Track readers on bad input: bounded, silent (nothing on stdout/stderr), InputError naming the file."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from _dataflash_writer import DataFlashWriter
from pymavlink import DFReader
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from loiterpath.check import read_log, read_track, save_tlog
from loiterpath.check._dataflash import read_dataflash
from loiterpath.errors import InputError

POS_FMT = ("QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")


def _fmt_record(mtype: int, length: int, name: bytes, fmt: bytes, cols: bytes) -> bytes:
    return b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", mtype, length, name, fmt, cols)


def _pos_log(n: int = 20, extra: bytes = b"") -> DataFlashWriter:
    w = DataFlashWriter()
    w.buf += extra
    w.define(10, "POS", *POS_FMT)
    for i in range(n):
        w.write("POS", TimeUS=1_000_000 + 100_000 * i, Lat=-35.36 + 1e-5 * i, Lng=149.16, Alt=600.0,
                RelHomeAlt=100.0 + i, RelOriginAlt=100.0)
    return w


def _read_quiet(capfd, path):
    try:
        return read_log(path)
    finally:
        out, err = capfd.readouterr()
        assert out == "" and err == "", (out[:300], err[:300])


@pytest.mark.parametrize("length,fmt,cols,why", [
    (0, b"", b"", "Length 0"),
    (2, b"", b"", "Length 2"),
    (30, b"QLLfff", b"TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt", "Length 30"),
    (35, b"QLLfff", b"TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt,Alt", "7 column name"),
    (35, b"QLLfff", b"TimeUS,Lat,Lng,Alt,Alt,RelOriginAlt", "repeated column"),
    (35, b"QLLff?", b"TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt", "unknown format character"),
])
def test_invalid_fmt_of_a_used_message_is_an_input_error(tmp_path, capfd, length, fmt, cols, why):
    data = _fmt_record(128, 89, b"FMT", b"BBnNZ", b"Type,Length,Name,Format,Columns")
    data += _fmt_record(10, length, b"POS", fmt, cols)
    data += b"\xa3\x95\x0a" + struct.pack("<Qiifff", 1, 2, 3, 4.0, 5.0, 6.0)
    p = tmp_path / "badfmt.bin"
    p.write_bytes(data)
    with pytest.raises(InputError, match=why) as ei:
        _read_quiet(capfd, p)
    assert "badfmt.bin" in str(ei.value) and "POS" in str(ei.value)


def test_invalid_fmt_of_an_unused_message_is_ignored_with_a_note(tmp_path, capfd):
    w = _pos_log(extra=_fmt_record(50, 0, b"XKF1", b"", b""))
    w.buf += b"\xa3\x95\x32" + b"\x00" * 12  # a record of the invalid type: skipped as unreadable bytes
    w.write("POS", TimeUS=9_000_000, Lat=-35.0, Lng=149.0, Alt=600.0, RelHomeAlt=1.0, RelOriginAlt=1.0)
    p = tmp_path / "other.bin"
    p.write_bytes(w.data())
    tr = _read_quiet(capfd, p).track
    assert len(tr) == 21
    assert any("invalid FMT" in n and "XKF1" in n for n in tr.notes)
    assert any("skipped 15 unreadable byte" in n for n in tr.notes)


def test_redefining_fmt_itself_is_an_input_error(tmp_path, capfd):
    w = _pos_log(extra=_fmt_record(128, 40, b"FMT", b"BBnN", b"Type,Length,Name,Format"))
    p = tmp_path / "fmtfmt.bin"
    p.write_bytes(w.data())
    with pytest.raises(InputError, match="redefines FMT itself"):
        _read_quiet(capfd, p)


def test_corrupt_and_truncated_bin_is_silent_and_noted(tmp_path, capfd):
    data = bytearray(_pos_log(40).data())
    data[420:430] = bytes(range(10))      # garbage over a record header
    data = data[:-7]                      # the last record cut short
    p = tmp_path / "corrupt.bin"
    p.write_bytes(bytes(data))
    tr = _read_quiet(capfd, p).track
    assert 35 <= len(tr) < 40 and np.all(np.isfinite(tr.t_s))
    assert any("unreadable byte" in n for n in tr.notes)
    assert any("cut short" in n and "ignored the last 24 byte" in n for n in tr.notes)


def test_non_finite_times_and_positions_are_dropped(tmp_path, capfd):
    w = DataFlashWriter()
    w.define(10, "POS", "fffff", "TimeUS,Lat,Lng,Alt,RelHomeAlt")
    for t, lat in ((1e6, -35.0), (float("nan"), -35.0), (2e6, float("inf")), (3e6, -35.1)):
        w.write("POS", TimeUS=t, Lat=lat, Lng=149.0, Alt=600.0, RelHomeAlt=100.0)
    p = tmp_path / "nan.bin"
    p.write_bytes(w.data())
    tr = _read_quiet(capfd, p).track
    assert list(tr.t_s) == [1.0, 3.0]
    assert any("dropped 2" in n for n in tr.notes)


def test_pos_missing_a_field_is_an_input_error(tmp_path):
    w = DataFlashWriter()
    w.define(10, "POS", "QLf", "TimeUS,Lat,Alt")
    w.write("POS", TimeUS=1, Lat=-35.0, Alt=600.0)
    p = tmp_path / "nolng.bin"
    p.write_bytes(w.data())
    with pytest.raises(InputError, match="POS record lacks field.*Lng"):
        read_track(p)


def test_own_reader_agrees_with_dfreader(tmp_path):
    """Every format character the test writer knows, decoded as pymavlink's DFReader decodes it."""
    w = DataFlashWriter()
    fmt = "QBbHhIiqfdLenNZ"
    cols = "TimeUS,B,b,H,h,I,i,q,f,d,Lat,Alt,Nm,Nn,Txt"
    w.define(20, "TEST", fmt, cols)
    vals = []
    for k in range(5):
        v = dict(TimeUS=10**6 * k + 7, B=200 + k, b=-100 + k, H=60000 + k, h=-30000 + k, I=4_000_000_000 + k,
                 i=-2_000_000_000 + k, q=-2**60 + k, f=1.5 * k, d=1e-3 * k, Lat=-35.1234567 + 1e-7 * k,
                 Alt=123.45 + k, Nm="ab", Nn="sixteen-chars-xx", Txt=f"hello {k}")
        w.write("TEST", **v)
        vals.append(v)
    p = tmp_path / "all.bin"
    p.write_bytes(w.data())
    mine = read_dataflash(p, ["TEST"]).records["TEST"]
    ref = DFReader.DFReader_binary(str(p))
    theirs = []
    while (m := ref.recv_match(type="TEST")) is not None:
        theirs.append({c: getattr(m, c) for c in cols.split(",")})
    ref.close()
    assert len(mine) == len(theirs) == 5
    for a, b in zip(mine, theirs):
        assert a.keys() == b.keys()
        for c in a:
            assert a[c] == pytest.approx(b[c], rel=1e-12, abs=1e-12) if isinstance(b[c], float) else a[c] == b[c], c


def test_csv_with_a_huge_field_is_an_input_error(tmp_path):
    p = tmp_path / "big.csv"
    p.write_text("t_s,lat,lon,alt_m\n0,1,2,\"" + "x" * 200_000 + "\n")
    with pytest.raises(InputError, match="big.csv: line .*not readable as CSV"):
        read_track(p)


def test_corrupt_tlog_is_silent(tmp_path, capfd):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs, stamps = [], []
    for i in range(30):
        m = mav.global_position_int_encode(1000 * i, -353632620 + 100 * i, 1491652370, 684_000, 100_000,
                                           1500, 0, 0, 9000)
        m.pack(mav)
        msgs.append(m)
        stamps.append(1_700_000_000.0 + i)
    p = save_tlog(tmp_path / "c.tlog", msgs, stamps)
    data = bytearray(p.read_bytes())
    for i in range(50, len(data), 97):
        data[i] ^= 0x55
    p.write_bytes(bytes(data))
    try:
        tr = _read_quiet(capfd, p).track
    except InputError as exc:
        assert "c.tlog" in str(exc)
    else:
        assert 0 < len(tr) < 30
