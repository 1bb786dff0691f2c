"""A bounded, silent reader of ArduPilot DataFlash (.bin) logs, for the track reader.

Layout: each record is ``0xA3 0x95``, a type byte, then the fields packed little-endian as that
type's FMT record says. FMT (type 128) is ``Type B, Length B, Name 4s, Format 16s, Columns 64s``;
``Length`` counts the 3 header bytes.

Every FMT record is checked before it is used: a Length below 3 or not matching its Format, an
unknown format character, a column count that differs from the field count, empty or repeated column
names are refused. An invalid FMT for a message the caller asked for (or one redefining FMT itself)
is an :class:`~loiterpath.errors.InputError` naming the file; another invalid FMT is ignored (its
records are skipped as unreadable bytes) and said in the notes. The scan only moves forward (each step
advances at least one byte), so any input ends; it never prints.
"""

from __future__ import annotations

import mmap
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Collection

from ..errors import InputError

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
_HEADER_LEN = 3

# format character -> (struct code, scale applied to the raw value or None)
FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("32h", None),   # int16[32]
    "b": ("b", None), "B": ("B", None), "h": ("h", None), "H": ("H", None),
    "i": ("i", None), "I": ("I", None), "q": ("q", None), "Q": ("Q", None),
    "f": ("f", None), "d": ("d", None), "g": ("e", None),   # g: half-precision float
    "n": ("4s", None), "N": ("16s", None), "Z": ("64s", None),
    "c": ("h", 0.01), "C": ("H", 0.01), "e": ("i", 0.01), "E": ("I", 0.01),
    "L": ("i", 1e-7),     # latitude / longitude, degrees * 1e7
    "M": ("B", None),     # flight mode number
}
_STRINGS = "nNZ"
_FMT_STRUCT = struct.Struct("<BB4s16s64s")
_FMT_LENGTH = _HEADER_LEN + _FMT_STRUCT.size  # 89


@dataclass(frozen=True)
class _Format:
    mtype: int
    name: str
    length: int
    chars: str
    columns: tuple[str, ...]
    unpack: Any  # struct.Struct.unpack_from


@dataclass(frozen=True)
class DataFlashLog:
    """The records of the asked-for message names (each a dict column -> value) and the reader's notes."""

    records: dict[str, list[dict[str, Any]]]
    notes: tuple[str, ...]


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("ascii")


def _parse_fmt(body: tuple) -> tuple[int, str, _Format | None, str]:
    """(type, name, the format or None, why it is invalid) from an unpacked FMT record."""
    mtype, length = int(body[0]), int(body[1])
    try:
        name = _text(body[2])
    except UnicodeDecodeError:
        return mtype, "", None, "a name that is not ASCII"
    try:
        chars = _text(body[3])
        cols_text = _text(body[4])
    except UnicodeDecodeError:
        return mtype, name, None, "a Format or Columns that is not ASCII"
    if not name.strip() or not name.isprintable():
        return mtype, name, None, "an empty or unprintable name"
    bad = sorted(set(c for c in chars if c not in FORMAT_CHARS))
    if bad:
        return mtype, name, None, f"unknown format character(s) {''.join(bad)!r} in {chars!r}"
    columns = tuple(cols_text.split(",")) if cols_text else ()
    if len(columns) != len(chars):
        return mtype, name, None, (f"{len(columns)} column name(s) ({cols_text!r}) for {len(chars)} field(s) "
                                   f"(Format {chars!r})")
    if any(not c.strip() for c in columns) or len(set(columns)) != len(columns):
        return mtype, name, None, f"empty or repeated column names ({cols_text!r})"
    st = struct.Struct("<" + "".join(FORMAT_CHARS[c][0] for c in chars))
    if length < _HEADER_LEN or length != _HEADER_LEN + st.size:
        return mtype, name, None, (f"Length {length} where Format {chars!r} needs "
                                   f"{_HEADER_LEN + st.size} (3 header bytes + {st.size})")
    return mtype, name, _Format(mtype, name, length, chars, columns, st.unpack_from), ""


def _decode(fmt: _Format, raw: tuple) -> dict[str, Any]:
    out: dict[str, Any] = {}
    k = 0
    for col, c in zip(fmt.columns, fmt.chars):
        if c == "a":
            v: Any = tuple(raw[k:k + 32])
            k += 32
        else:
            v = raw[k]
            k += 1
            if c in _STRINGS:
                v = v.split(b"\0", 1)[0].decode("latin-1")
            else:
                scale = FORMAT_CHARS[c][1]
                if scale is not None:
                    v = v * scale
        out[col] = v
    return out


def _scan(data: Any, path: Path, wanted: Collection[str]) -> DataFlashLog:
    n = len(data)
    fmt_fmt = _Format(FMT_TYPE, "FMT", _FMT_LENGTH, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns"),
                      _FMT_STRUCT.unpack_from)
    formats: dict[int, _Format] = {FMT_TYPE: fmt_fmt}
    records: dict[str, list[dict[str, Any]]] = {name: [] for name in wanted}
    skipped_bytes = 0
    skipped_runs = 0
    ignored_fmts: list[str] = []
    truncated_at = -1
    # per type byte: record length (0: no valid format) and whether to decode it
    lengths = [0] * 256
    decode = [False] * 256
    lengths[FMT_TYPE] = _FMT_LENGTH
    decode[FMT_TYPE] = True

    def define(mtype: int, fmt: _Format | None) -> None:
        if fmt is None:
            formats.pop(mtype, None)
            lengths[mtype], decode[mtype] = 0, False
        else:
            formats[mtype] = fmt
            lengths[mtype], decode[mtype] = fmt.length, fmt.name in records

    ofs = 0
    in_skip = False
    last = n - _HEADER_LEN
    while ofs <= last:
        mlen = lengths[data[ofs + 2]] if data[ofs] == 0xA3 and data[ofs + 1] == 0x95 else 0
        if not mlen:
            # not a record start: jump to the next possible header (always forward)
            nxt = data.find(HEAD, ofs + 1)
            if nxt < 0:
                nxt = n
            skipped_bytes += nxt - ofs
            if not in_skip:
                skipped_runs += 1
                in_skip = True
            ofs = nxt
            continue
        in_skip = False
        end = ofs + mlen   # mlen >= 3: always forward
        if end > n:
            truncated_at = ofs
            break
        mtype = data[ofs + 2]
        if decode[mtype]:
            fmt = formats[mtype]
            raw = fmt.unpack(data, ofs + _HEADER_LEN)
            if mtype == FMT_TYPE:
                ftype, name, new, why = _parse_fmt(raw)
                if ftype == FMT_TYPE:
                    if new is None or new.length != _FMT_LENGTH or new.chars != "BBnNZ":
                        raise InputError(f"{path}: FMT record at byte {ofs} redefines FMT itself "
                                         f"({why or 'with another layout'}); cannot read this DataFlash log")
                elif new is None:
                    old = formats.get(ftype)
                    if name in records or (old is not None and old.name in records):
                        raise InputError(f"{path}: invalid DataFlash FMT record at byte {ofs} for message type "
                                         f"{ftype} ({name or (old.name if old else '?')}): {why}")
                    define(ftype, None)
                    ignored_fmts.append(f"type {ftype} {name!r} at byte {ofs}: {why}")
                else:
                    define(ftype, new)
            else:
                records[fmt.name].append(_decode(fmt, raw))
        ofs = end
    notes: list[str] = []
    if skipped_bytes:
        notes.append(f"skipped {skipped_bytes} unreadable byte(s) in {skipped_runs} place(s) of the DataFlash log")
    if truncated_at >= 0:
        notes.append(f"the DataFlash record at byte {truncated_at} runs past the end of the file (log cut short); "
                     f"ignored the last {n - truncated_at} byte(s)")
    if ignored_fmts:
        shown = "; ".join(ignored_fmts[:3]) + (f"; and {len(ignored_fmts) - 3} more" if len(ignored_fmts) > 3 else "")
        notes.append(f"ignored {len(ignored_fmts)} invalid FMT record(s) of messages not used here ({shown})")
    return DataFlashLog(records, tuple(notes))


def read_dataflash(path: Path, wanted: Collection[str]) -> DataFlashLog:
    """The records named in ``wanted`` from the DataFlash log at ``path`` (see the module docstring).

    Raises :class:`InputError` naming the file when it cannot be read or a FMT it needs is invalid.
    """
    try:
        with open(path, "rb") as fh:
            try:
                data: Any = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            except (ValueError, OSError):   # empty file, or a file system without mmap
                data = fh.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    try:
        return _scan(data, path, wanted)
    finally:
        if isinstance(data, mmap.mmap):
            data.close()

