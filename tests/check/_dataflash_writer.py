"""A minimal ArduPilot DataFlash (.bin) writer for tests: FMT records, then data records.

Record layout: 0xA3 0x95, the type byte, then the fields packed little-endian as the FMT says.
FMT itself (type 128) is ``Type B, Length B, Name 4s, Format 16s, Columns 64s`` (89 bytes in all).
"""

from __future__ import annotations

import struct

HEAD = b"\xa3\x95"
_STRUCT = {"B": "B", "b": "b", "H": "H", "h": "h", "I": "I", "i": "i", "f": "f", "d": "d", "Q": "Q", "q": "q",
           "L": "i", "e": "i", "n": "4s", "N": "16s", "Z": "64s"}
_SCALE = {"L": 1e7, "e": 100.0}


class DataFlashWriter:
    """Collects records in memory; :meth:`data` gives the log's bytes."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.formats: dict[str, tuple[int, str, str]] = {}
        self._fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def _fmt(self, mtype: int, name: str, fmt: str, columns: str) -> None:
        length = 3 + struct.calcsize("<" + "".join(_STRUCT[c] for c in fmt))
        self.buf += HEAD + bytes([128]) + struct.pack("<BB4s16s64s", mtype, length, name.encode(), fmt.encode(),
                                                      columns.encode())
        self.formats[name] = (mtype, fmt, columns)

    def define(self, mtype: int, name: str, fmt: str, columns: str) -> None:
        self._fmt(mtype, name, fmt, columns)

    def write(self, name: str, **values) -> None:
        mtype, fmt, columns = self.formats[name]
        out = []
        for c, col in zip(fmt, columns.split(",")):
            v = values[col]
            if c in _SCALE:
                v = int(round(v * _SCALE[c]))
            elif c in "nNZ":
                v = str(v).encode()
            out.append(v)
        self.buf += HEAD + bytes([mtype]) + struct.pack("<" + "".join(_STRUCT[c] for c in fmt), *out)

    def data(self) -> bytes:
        return bytes(self.buf)
