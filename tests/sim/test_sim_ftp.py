"""The simulator's MAVLink FTP parameter file, decoded by MAVProxy's own decoder (an independent reader)."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, strategies as st

from loiterpath.sim.ftp import (ERR_EOF, ERR_FAIL, ERR_INVALID_SESSION, ERR_NOT_FOUND, HEADER, MAX_DATA, OP_ACK,
                                OP_BURST_READ, OP_NAK, OP_OPEN_RO, OP_READ, OP_TERMINATE, PAYLOAD_LEN, FtpServer,
                                pack_params)
from loiterpath.sim.params import INT8, INT16, INT32, REAL32, stored_value

param_ftp = pytest.importorskip("MAVProxy.modules.lib.param_ftp")

_NAME = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789", min_size=1, max_size=16)


@given(st.dictionaries(_NAME, st.tuples(st.sampled_from([INT8, INT16, INT32, REAL32]),
                                        st.floats(-1e6, 1e6, allow_nan=False)), max_size=40))
def test_pack_decodes_with_mavproxy(rows):
    entries = [(n, stored_value(t, v), t) for n, (t, v) in sorted(rows.items())]
    decoded = param_ftp.ftp_param_decode(pack_params(entries))
    assert decoded is not None
    got = [(n.decode(), float(v)) for n, v, _ in decoded.params]
    assert got == [(n, float(struct.unpack("<f", struct.pack("<f", v))[0]) if t == REAL32 else v)
                   for n, v, t in entries]
    types = {INT8: 1, INT16: 2, INT32: 3, REAL32: 4}
    assert [p[2] for p in decoded.params] == [types[t] for _, _, t in entries]


def _req(seq, session, opcode, offset=0, size=0, data=b""):
    return (HEADER.pack(seq, session, opcode, size or len(data), 0, 0, 0, offset) + data).ljust(PAYLOAD_LEN, b"\0")


def _hdr(reply):
    assert len(reply) == PAYLOAD_LEN
    seq, session, opcode, size, req, burst, _, offset = HEADER.unpack_from(reply)
    return dict(seq=seq, session=session, opcode=opcode, size=size, req=req, burst=burst, offset=offset,
                data=reply[HEADER.size:HEADER.size + size])


def test_open_burst_read_eof_and_refusals():
    content = bytes(range(256)) * 3                           # 768 bytes: three full packets and a part
    srv = FtpServer(lambda: content)
    (r,) = map(_hdr, srv.handle(_req(5, 7, OP_OPEN_RO, data=b"@PARAM/param.pck?withdefaults=1")))
    assert (r["opcode"], r["seq"], r["session"], r["req"]) == (OP_ACK, 6, 7, OP_OPEN_RO)
    assert struct.unpack("<I", r["data"])[0] == len(content)
    burst = [_hdr(x) for x in srv.handle(_req(6, 7, OP_BURST_READ, 0, MAX_DATA))]
    assert b"".join(b["data"] for b in burst) == content
    assert [b["offset"] for b in burst] == [0, 239, 478, 717] and [b["burst"] for b in burst] == [0, 0, 0, 1]
    (r,) = map(_hdr, srv.handle(_req(7, 7, OP_READ, 700, 100)))
    assert r["data"] == content[700:] and r["offset"] == 700
    (r,) = map(_hdr, srv.handle(_req(8, 7, OP_READ, len(content), 100)))
    assert (r["opcode"], r["data"]) == (OP_NAK, bytes([ERR_EOF]))
    (r,) = map(_hdr, srv.handle(_req(9, 7, OP_TERMINATE)))
    assert r["opcode"] == OP_ACK and 7 not in srv.sessions
    (r,) = map(_hdr, srv.handle(_req(10, 7, OP_READ, 0, 10)))
    assert r["data"] == bytes([ERR_INVALID_SESSION])
    (r,) = map(_hdr, srv.handle(_req(11, 1, OP_OPEN_RO, data=b"/etc/passwd")))
    assert r["data"] == bytes([ERR_NOT_FOUND])
    (r,) = map(_hdr, srv.handle(_req(12, 1, 200)))
    assert r["data"] == bytes([ERR_FAIL])
    for s in range(10):                                      # sessions never run out: the oldest goes
        assert _hdr(srv.handle(_req(20 + s, s, OP_OPEN_RO, data=b"@PARAM/param.pck"))[0])["opcode"] == OP_ACK
    assert len(srv.sessions) <= 4
