"""The part of MAVLink FTP ground stations use on ArduPilot: reading the parameter file.

MAVProxy (and Mission Planner) first fetch ``@PARAM/param.pck`` over FILE_TRANSFER_PROTOCOL, since
ArduPlane's AUTOPILOT_VERSION claims FTP; a vehicle that claims it and does not answer makes them
wait out a timeout before falling back to PARAM_REQUEST_LIST. This serves that file read-only
(OpenFileRO, ReadFile, BurstReadFile, TerminateSession, ResetSessions); another file is
FileNotFound, another opcode Fail, reading past the end EndOfFile, as ArduPlane answers. Packing follows ArduPilot's documented ``param.pck`` layout
(magic 0x671b, counts, then per parameter a type byte, a name-length/common-prefix byte, the name's
new suffix and the little-endian value). No I/O: payloads in, payloads out.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Callable, Iterable

from .params import INT8, INT16, INT32, REAL32

OP_TERMINATE, OP_RESET, OP_LIST, OP_OPEN_RO, OP_READ = 1, 2, 3, 4, 5
OP_BURST_READ = 15
OP_ACK, OP_NAK = 128, 129
ERR_FAIL, ERR_INVALID_SESSION, ERR_EOF, ERR_NOT_FOUND = 1, 4, 6, 10
HEADER = struct.Struct("<HBBBBBBI")        # seq, session, opcode, size, req_opcode, burst_complete, pad, offset
MAX_DATA = 239
PAYLOAD_LEN = HEADER.size + MAX_DATA       # 251, FILE_TRANSFER_PROTOCOL's payload
PARAM_FILE = "@PARAM/param.pck"
MAX_SESSIONS = 4
_PCK_TYPES = {INT8: (1, "<b"), INT16: (2, "<h"), INT32: (3, "<i"), REAL32: (4, "<f")}


def pack_params(params: Iterable[tuple[str, float, int]]) -> bytes:
    """``param.pck`` for (name, value, MAVLink type) in the order served."""
    rows = list(params)
    out = bytearray(struct.pack("<HHH", 0x671B, len(rows), len(rows)))
    last = b""
    for name, value, ptype in rows:
        raw = name.encode("ascii", "replace")[:16]
        common = 0
        while common < min(len(raw) - 1, len(last), 15) and raw[common] == last[common]:
            common += 1
        suffix = raw[common:]
        code, fmt = _PCK_TYPES.get(ptype, _PCK_TYPES[REAL32])
        v = float(value) if code == 4 else int(value)
        out += bytes([code, ((len(suffix) - 1) << 4) | common]) + suffix + struct.pack(fmt, v)
        last = raw
    return bytes(out)


@dataclass
class FtpServer:
    """Read-only FTP sessions over one file source: ``param_file()`` gives the bytes when opened."""

    param_file: Callable[[], bytes]
    sessions: dict[int, bytes] = field(default_factory=dict)

    def handle(self, payload: bytes) -> list[bytes]:
        """Replies (FILE_TRANSFER_PROTOCOL payloads) to one request payload."""
        payload = bytes(payload).ljust(PAYLOAD_LEN, b"\0")
        seq, session, opcode, size, _, _, _, offset = HEADER.unpack_from(payload)
        data = payload[HEADER.size:HEADER.size + min(size, MAX_DATA)]
        reply_seq = (seq + 1) & 0xFFFF

        def ack(body: bytes = b"", *, off: int = offset, sess: int = session, burst_complete: int = 0) -> bytes:
            return _pack(reply_seq, sess, OP_ACK, opcode, burst_complete, off, body)

        def nak(code: int) -> bytes:
            return _pack(reply_seq, session, OP_NAK, opcode, 0, offset, bytes([code]))

        if opcode == OP_RESET:
            self.sessions.clear()
            return [ack()]
        if opcode == OP_TERMINATE:
            self.sessions.pop(session, None)
            return [ack()]
        if opcode == OP_OPEN_RO:
            path = data.split(b"\0", 1)[0].decode("ascii", "replace").split("?", 1)[0]
            if path != PARAM_FILE:
                return [nak(ERR_NOT_FOUND)]
            # the client names the session (as ArduPilot takes it); re-opening one (a retried open)
            # opens it again; the oldest of too many is dropped rather than refusing
            self.sessions.pop(session, None)
            while len(self.sessions) >= MAX_SESSIONS:
                self.sessions.pop(next(iter(self.sessions)))
            self.sessions[session] = self.param_file()
            return [ack(struct.pack("<I", len(self.sessions[session])), off=0)]
        if opcode in (OP_READ, OP_BURST_READ):
            content = self.sessions.get(session)
            if content is None:
                return [nak(ERR_INVALID_SESSION)]
            if offset >= len(content):
                return [nak(ERR_EOF)]
            step = max(1, min(size or MAX_DATA, MAX_DATA))
            if opcode == OP_READ:
                return [ack(content[offset:offset + step])]
            out = []
            for off in range(offset, len(content), step):
                chunk = content[off:off + step]
                out.append(ack(chunk, off=off, burst_complete=int(off + step >= len(content))))
            return out
        return [nak(ERR_FAIL)]          # ArduPlane answers an opcode it does not serve with Fail (measured)


def _pack(seq: int, session: int, opcode: int, req_opcode: int, burst_complete: int, offset: int,
          body: bytes) -> bytes:
    head = HEADER.pack(seq, session & 0xFF, opcode, len(body), req_opcode, burst_complete, 0, offset & 0xFFFFFFFF)
    return (head + body).ljust(PAYLOAD_LEN, b"\0")


def param_entries(table) -> list[tuple[str, float, int]]:
    """(name, value, type) rows of a :class:`~loiterpath.sim.params.ParamTable`, in served order."""
    from .params import param_type

    return [(n, table.get(n), param_type(n)) for n in table.names()]

