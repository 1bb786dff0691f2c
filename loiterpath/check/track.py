"""Flown tracks: positions over time read from a live link, a .tlog, a DataFlash .bin or a CSV file.

A :class:`Track` keeps the samples exactly as recorded (not sorted, not de-duplicated): the checker
reports out-of-order, duplicate and missing samples instead of hiding them.

Units and frames: ``t_s`` seconds (a monotonic-ish clock of the source: boot time for MAVLink and
DataFlash, with reboots and wraps joined; not UTC), ``lat``/``lon`` WGS84 degrees, ``alt_m`` metres
above home, ``alt_amsl_m`` metres above mean sea level, ``heading_deg`` course over ground in compass
degrees (from north, clockwise), ``groundspeed_ms`` m/s.

CSV columns (a header line is required; extra columns are ignored, order is free)::

    t_s,lat,lon,alt_m[,heading_deg][,groundspeed_ms][,alt_amsl_m]
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence

import numpy as np

from ..atomic import write_bytes_atomic, write_text_atomic
from ..errors import InputError
from ..geo import LocalFrame
from ._dataflash import read_dataflash

CSV_COLUMNS = ("t_s", "lat", "lon", "alt_m")
CSV_OPTIONAL_COLUMNS = ("heading_deg", "groundspeed_ms", "alt_amsl_m")
TRACK_SUFFIXES = (".tlog", ".bin", ".csv")
# A backwards step of the boot clock larger than this (seconds) is a reboot or a wrap, not jitter.
REBOOT_STEP_S = 1.0
_UINT32_MS_WRAP_S = 2**32 / 1000.0
# MAVLink commands whose item defines a loiter circle (centre lat/lon, radius in param3).
LOITER_COMMANDS = (17, 18, 19, 31)


def _arr(v: Any, name: str, n: Optional[int]) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1).copy()
    if n is not None and a.size != n:
        raise InputError(f"track: {name} has {a.size} values but t_s has {n}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Track:
    """A flown track: samples in recording order (see the module docstring for units and frames).

    Holds numpy arrays (read-only), so instances compare by identity.

    ``heading_deg``, ``groundspeed_ms`` and ``alt_amsl_m`` are optional (None when the source does
    not carry them). ``source`` names where the samples came from; ``notes`` records what the reader
    had to do (reboots joined, messages skipped), for the report.
    """

    t_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    alt_m: np.ndarray
    heading_deg: Optional[np.ndarray] = None
    groundspeed_ms: Optional[np.ndarray] = None
    alt_amsl_m: Optional[np.ndarray] = None
    source: str = ""
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        t = _arr(self.t_s, "t_s", None)
        object.__setattr__(self, "t_s", t)
        for name in ("lat", "lon", "alt_m"):
            object.__setattr__(self, name, _arr(getattr(self, name), name, t.size))
        for name in ("heading_deg", "groundspeed_ms", "alt_amsl_m"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _arr(v, name, t.size))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Span of the finite timestamps in seconds (0 for fewer than two)."""
        t = self.t_s[np.isfinite(self.t_s)]
        return float(t.max() - t.min()) if t.size >= 2 else 0.0

    def to_local(self, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
        """Positions in ``frame``: (x east, y north) metres, arrays aligned with ``t_s``."""
        x, y = frame.to_local(self.lat, self.lon)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def with_source(self, source: str) -> "Track":
        """The same samples with another ``source`` label."""
        return Track(self.t_s, self.lat, self.lon, self.alt_m, self.heading_deg, self.groundspeed_ms,
                     self.alt_amsl_m, source, self.notes)

    def slice_time(self, t0: float, t1: float) -> "Track":
        """The samples with ``t0 <= t_s <= t1`` (seconds), in recording order."""
        m = (self.t_s >= t0) & (self.t_s <= t1)
        opt = lambda a: None if a is None else a[m]  # noqa: E731
        return Track(self.t_s[m], self.lat[m], self.lon[m], self.alt_m[m], opt(self.heading_deg),
                     opt(self.groundspeed_ms), opt(self.alt_amsl_m), self.source, self.notes)

    @classmethod
    def from_states(cls, states: Iterable[Any], source: str = "sim") -> "Track":
        """A track from vehicle state snapshots with ``time_s``, ``lat``, ``lon`` (deg),
        ``rel_alt_m``, ``alt_amsl_m`` (m), ``ve``/``vn`` (m/s; the course is their direction) and
        ``groundspeed_ms``, e.g. :meth:`loiterpath.sim.vehicle.SimVehicle.run`'s."""
        rows = [(s.time_s, s.lat, s.lon, s.rel_alt_m, math.degrees(math.atan2(s.ve, s.vn)) % 360.0,
                 s.groundspeed_ms, s.alt_amsl_m) for s in states]
        if not rows:
            raise InputError("no vehicle states to make a track from")
        a = np.asarray(rows, dtype=float)
        return cls(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6], source=source)

    @classmethod
    def from_messages(cls, messages: Iterable[Any], source: str = "live") -> "Track":
        """A track from pymavlink messages (live or from a log); only GLOBAL_POSITION_INT is used.

        Time is ``time_boot_ms`` (reboots and 32-bit wraps joined using the receive time
        ``msg._timestamp``); when the vehicle sends no boot time, the receive time is used. When
        several vehicles appear, the one with the most positions is kept. Raises
        :class:`InputError` when no position message is present.
        """
        rec = _Recorder()
        for msg in messages:
            rec.add(msg)
        return rec.track(source)

    def to_csv_text(self) -> str:
        """The track as CSV text with the documented columns (optional columns when present)."""
        cols = list(CSV_COLUMNS)
        data = [self.t_s, self.lat, self.lon, self.alt_m]
        for name in CSV_OPTIONAL_COLUMNS:
            v = getattr(self, name)
            if v is not None:
                cols.append(name)
                data.append(v)
        buf = io.StringIO()
        buf.write(",".join(cols) + "\n")
        fmt = ["%.3f", "%.8f", "%.8f"] + ["%.3f"] * (len(cols) - 3)
        np.savetxt(buf, np.column_stack(data), delimiter=",", fmt=fmt)
        return buf.getvalue()

    def save_csv(self, path: str | os.PathLike) -> Path:
        """Write the track as CSV atomically (readable by :func:`read_track`)."""
        return write_text_atomic(path, self.to_csv_text())


@dataclass(frozen=True)
class LoggedItem:
    """A mission item seen in a log (MISSION_ITEM_INT / MISSION_ITEM in a .tlog, CMD in a .bin).

    ``lat``/``lon`` degrees, ``alt_m`` in the item's frame, ``param3`` as sent (signed loiter radius
    in metres for loiter commands: positive clockwise). ``t_s`` is when it was seen (track clock).
    """

    seq: int
    command: int
    lat: float
    lon: float
    alt_m: float
    param1: float
    param3: float
    t_s: float

    @property
    def is_loiter(self) -> bool:
        return self.command in LOITER_COMMANDS


@dataclass(frozen=True)
class FlightLog:
    """What a log holds for checking and calibrating: the track and the mission items seen."""

    track: Track
    items: tuple[LoggedItem, ...] = ()

    def loiter_items(self) -> tuple[LoggedItem, ...]:
        """The loiter items, the latest version of each sequence number, in sequence order."""
        latest: dict[int, LoggedItem] = {}
        for it in self.items:
            if it.is_loiter:
                latest[it.seq] = it
        return tuple(latest[k] for k in sorted(latest))


def _join_boot_clock(boot_s: np.ndarray, wall_s: np.ndarray) -> tuple[np.ndarray, int]:
    """Boot-clock seconds made continuous across reboots/wraps; returns (t, number of joins).

    At each backwards step larger than :data:`REBOOT_STEP_S` the later samples are shifted so the
    step becomes the receive-time step (or the median sample interval when receive time is absent).
    """
    t = boot_s.astype(float).copy()
    if t.size < 2:
        return t, 0
    d = np.diff(t)
    jumps = np.flatnonzero(d < -REBOOT_STEP_S)
    if jumps.size == 0:
        return t, 0
    pos = d[d > 0]
    typical = float(np.median(pos)) if pos.size else 0.1
    wall_ok = np.all(np.isfinite(wall_s)) and np.any(wall_s != wall_s[0])
    shift = np.zeros_like(t)
    for i in jumps:
        step = float(wall_s[i + 1] - wall_s[i]) if wall_ok else typical
        if not (math.isfinite(step) and step >= 0):
            step = typical
        shift[i + 1:] += (t[i] + step) - t[i + 1]
    return t + shift, int(jumps.size)


class _Recorder:
    """Accumulates position and mission messages per system id (no global state)."""

    def __init__(self) -> None:
        self.rows: dict[int, list[tuple[float, ...]]] = {}
        self.items: list[tuple[int, int, float, float, float, float, float, float]] = []
        self.skipped = 0

    def add(self, msg: Any) -> None:
        try:
            mtype = msg.get_type()
        except AttributeError:
            self.skipped += 1
            return
        wall = float(getattr(msg, "_timestamp", float("nan")) or float("nan"))
        if mtype == "GLOBAL_POSITION_INT":
            try:
                src = int(msg.get_srcSystem())
            except Exception:  # noqa: BLE001 - messages built by hand may lack a header
                src = 0
            vx, vy = msg.vx / 100.0, msg.vy / 100.0
            gs = math.hypot(vx, vy)
            if gs > 1.0:
                hdg = math.degrees(math.atan2(vy, vx)) % 360.0  # vx north, vy east -> compass
            elif msg.hdg != 65535:
                hdg = msg.hdg / 100.0
            else:
                hdg = float("nan")
            self.rows.setdefault(src, []).append((
                msg.time_boot_ms / 1000.0, wall, msg.lat * 1e-7, msg.lon * 1e-7,
                msg.relative_alt / 1000.0, hdg, gs, msg.alt / 1000.0,
            ))
        elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            scale = 1e-7 if mtype == "MISSION_ITEM_INT" else 1.0
            self.items.append((int(msg.seq), int(msg.command), msg.x * scale, msg.y * scale,
                               float(msg.z), float(msg.param1), float(msg.param3), wall))

    def track(self, source: str) -> Track:
        if not self.rows:
            raise InputError(f"{source}: no GLOBAL_POSITION_INT messages (no positions to check)")
        src = max(self.rows, key=lambda k: len(self.rows[k]))
        a = np.asarray(self.rows[src], dtype=float)
        notes = []
        if len(self.rows) > 1:
            notes.append(f"positions from {len(self.rows)} systems; kept system {src} ({len(a)} samples)")
        boot, wall = a[:, 0], a[:, 1]
        if np.all(boot == 0.0):
            if not np.all(np.isfinite(wall)):
                raise InputError(f"{source}: positions carry neither boot time nor receive time")
            t, joins = wall - wall[0], 0
            notes.append("no time_boot_ms in positions; used receive time")
        else:
            t, joins = _join_boot_clock(boot, wall)
        if joins:
            notes.append(f"boot clock went backwards {joins} time(s) (reboot or wrap); joined on receive time")
        return Track(t, a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6], a[:, 7], source, tuple(notes))

    def logged_items(self, track: Track, wall0: float) -> tuple[LoggedItem, ...]:
        return tuple(LoggedItem(seq, cmd, lat, lon, alt, p1, p3, (w - wall0) if math.isfinite(w) else float("nan"))
                     for seq, cmd, lat, lon, alt, p1, p3, w in self.items)


def _read_tlog(path: Path) -> FlightLog:
    from pymavlink import mavutil

    # pymavlink may print about bad data: keep it off the terminal (reported in the notes instead)
    chatter = io.StringIO()
    rec = _Recorder()
    n = 0
    # every message returned consumes at least one byte: more calls than bytes means no progress
    max_calls = path.stat().st_size + 16
    with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
        try:
            conn = mavutil.mavlink_connection(str(path), notimestamps=False, robust_parsing=True)
        except Exception as exc:  # noqa: BLE001 - pymavlink raises plain exceptions
            raise InputError(f"{path}: cannot open as a MAVLink telemetry log: {exc}") from exc
        try:
            for _ in range(max_calls):
                try:
                    msg = conn.recv_match(type=["GLOBAL_POSITION_INT", "MISSION_ITEM_INT", "MISSION_ITEM"],
                                          blocking=False)
                except Exception as exc:  # noqa: BLE001
                    raise InputError(f"{path}: unreadable MAVLink data after {n} messages: {exc}") from exc
                if msg is None:
                    break
                if msg.get_type() == "BAD_DATA":
                    continue
                n += 1
                rec.add(msg)
            else:
                raise InputError(f"{path}: the MAVLink parser made no progress (over {max_calls} messages "
                                 f"from {max_calls - 16} bytes); cannot read this .tlog")
        finally:
            try:
                conn.close()
            except Exception:  # noqa: BLE001
                pass
    said = [line.strip() for line in chatter.getvalue().splitlines() if line.strip()]
    if not rec.rows:
        raise InputError(f"{path}: no GLOBAL_POSITION_INT messages in this .tlog (is it a MAVLink telemetry log?)"
                         + (f"; pymavlink said: {said[0][:200]}" if said else ""))
    track = rec.track(str(path))
    if said:
        track = Track(track.t_s, track.lat, track.lon, track.alt_m, track.heading_deg, track.groundspeed_ms,
                      track.alt_amsl_m, track.source,
                      track.notes + (f"pymavlink reported {len(said)} line(s) while reading, first: {said[0][:200]}",))
    src = max(rec.rows, key=lambda k: len(rec.rows[k]))
    first = rec.rows[src][0]
    # map receive time onto the track clock for the mission items
    wall0 = first[1] - track.t_s[0] if math.isfinite(first[1]) else float("nan")
    return FlightLog(track, rec.logged_items(track, wall0))


def _read_bin(path: Path) -> FlightLog:
    try:
        with open(path, "rb") as fh:
            head = fh.read(3)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if len(head) < 3 or head[0] != 0xA3 or head[1] != 0x95:
        raise InputError(f"{path}: not an ArduPilot DataFlash .bin log (no 0xA3 0x95 message header at the start)")
    # our own bounded, silent DataFlash scan (pymavlink's DFReader can loop for ever on a bad FMT and prints)
    df = read_dataflash(path, ("POS", "GPS", "CMD"))
    pos: list[tuple[float, ...]] = []
    gps: list[tuple[float, ...]] = []
    cmds: list[tuple[float, ...]] = []
    dropped = 0
    nan = float("nan")
    for mt, out, cols in (("POS", pos, ("TimeUS", "Lat", "Lng", "RelHomeAlt?", "Alt")),
                          ("GPS", gps, ("TimeUS", "Lat", "Lng", "Alt", "Spd?", "GCrs?", "Status?")),
                          ("CMD", cmds, ("TimeUS", "CNum", "CId", "Lat", "Lng", "Alt", "Prm1", "Prm3"))):
        recs = df.records[mt]
        if not recs:
            continue
        missing = [c for c in cols if not c.endswith("?") and c not in recs[0]]
        if missing:
            raise InputError(f"{path}: {mt} record lacks field(s) {', '.join(missing)} "
                             f"(has {','.join(recs[0]) or 'none'})")
        for r in recs:
            try:
                row = tuple(float(r.get(c[:-1], nan)) if c.endswith("?") else float(r[c]) for c in cols)
            except KeyError as exc:  # a later FMT redefined the message without that field
                raise InputError(f"{path}: {mt} record lacks field {exc}") from None
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{path}: {mt} record has a non-numeric field ({r!r:.200})") from None
            if not all(math.isfinite(v) for v in row[:3]):  # time and position (CMD: time, seq, command)
                dropped += 1
                continue
            row = (row[0] * 1e-6,) + row[1:]
            if mt == "GPS":
                status = row[6]
                row = row[:6]
                if math.isfinite(status) and status < 3:  # no 3D fix
                    continue
            out.append(row)
    notes: list[str] = list(df.notes)
    if dropped:
        notes.append(f"dropped {dropped} POS/GPS/CMD record(s) with a non-finite time, position or number")
    if pos:
        a = np.asarray(pos, dtype=float)
        rel = a[:, 3]
        if not np.all(np.isfinite(rel)):
            rel = a[:, 4] - a[0, 4]
            notes.append("POS has no RelHomeAlt; altitude taken relative to the first sample")
        t = a[:, 0]
        t, joins = _join_boot_clock(t, np.full_like(t, np.nan))
        hdg = None
        gs = None
        if gps:
            g = np.asarray(gps, dtype=float)
            order = np.argsort(g[:, 0], kind="stable")
            g = g[order]
            gs = np.interp(t, g[:, 0], g[:, 4]) if g.shape[0] >= 2 else None
            if g.shape[0] >= 2:
                ang = np.radians(g[:, 5])
                c = np.interp(t, g[:, 0], np.cos(ang))
                s = np.interp(t, g[:, 0], np.sin(ang))
                hdg = np.degrees(np.arctan2(s, c)) % 360.0
        track = Track(t, a[:, 1], a[:, 2], rel, hdg, gs, a[:, 4], str(path), tuple(notes))
    elif gps:
        g = np.asarray(gps, dtype=float)
        notes.append("no POS records; used GPS (altitude relative to the first fix)")
        t, joins = _join_boot_clock(g[:, 0], np.full(g.shape[0], np.nan))
        track = Track(t, g[:, 1], g[:, 2], g[:, 3] - g[0, 3], g[:, 5], g[:, 4], g[:, 3], str(path), tuple(notes))
    else:
        raise InputError(f"{path}: no POS or GPS records in this DataFlash log (no positions to check)")
    if joins:
        track = Track(track.t_s, track.lat, track.lon, track.alt_m, track.heading_deg, track.groundspeed_ms,
                      track.alt_amsl_m, track.source,
                      track.notes + (f"TimeUS went backwards {joins} time(s); joined",))
    items = tuple(LoggedItem(int(c[1]), int(c[2]), c[3], c[4], c[5], c[6], c[7], c[0]) for c in cmds)
    return FlightLog(track, items)


def _read_csv(path: Path) -> FlightLog:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a text CSV file ({exc.reason})") from exc
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise InputError(f"{path}: empty CSV file (expected a header line {','.join(CSV_COLUMNS)})") from None
    except csv.Error as exc:
        raise InputError(f"{path}: line 1: not readable as CSV ({exc})") from None
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise InputError(f"{path}: CSV header lacks column(s) {', '.join(missing)} "
                         f"(need {','.join(CSV_COLUMNS)}[,{','.join(CSV_OPTIONAL_COLUMNS)}]; got {','.join(header)})")
    want = list(CSV_COLUMNS) + [c for c in CSV_OPTIONAL_COLUMNS if c in header]
    idx = [header.index(c) for c in want]
    rows = []
    rows_in = enumerate(reader, start=2)
    while True:
        try:
            lineno, row = next(rows_in)
        except StopIteration:
            break
        except csv.Error as exc:
            raise InputError(f"{path}: line {reader.line_num}: not readable as CSV ({exc})") from None
        if not row or all(not c.strip() for c in row):
            continue
        try:
            rows.append([float(row[i]) if row[i].strip() != "" else float("nan") for i in idx])
        except (ValueError, IndexError):
            raise InputError(f"{path}: line {lineno}: expected numbers in columns {','.join(want)}, got {row!r:.300}") from None
    if not rows:
        raise InputError(f"{path}: CSV has a header but no samples")
    a = np.asarray(rows, dtype=float)
    col = {name: a[:, k] for k, name in enumerate(want)}
    return FlightLog(Track(col["t_s"], col["lat"], col["lon"], col["alt_m"], col.get("heading_deg"),
                           col.get("groundspeed_ms"), col.get("alt_amsl_m"), str(path)))


def read_log(path: str | os.PathLike) -> FlightLog:
    """Read a track and the mission items it contains from ``path``, chosen by suffix.

    ``.tlog``: MAVLink telemetry (GLOBAL_POSITION_INT; MISSION_ITEM_INT items); ``.bin``: DataFlash
    (POS, else GPS; CMD items); ``.csv``: the documented columns. Raises :class:`InputError` naming
    the file and the problem for a missing, unknown or unreadable file.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in TRACK_SUFFIXES:
        raise InputError(f"{p}: unknown track format {suffix or '(no suffix)'!r}; use one of {', '.join(TRACK_SUFFIXES)}")
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    if p.stat().st_size == 0:
        raise InputError(f"{p}: empty file")
    if suffix == ".tlog":
        log = _read_tlog(p)
    elif suffix == ".bin":
        log = _read_bin(p)
    else:
        log = _read_csv(p)
    return log


def read_track(path: str | os.PathLike) -> Track:
    """Read a :class:`Track` from a .tlog, .bin or .csv file (see :func:`read_log`)."""
    return read_log(path).track


def tlog_bytes(messages: Sequence[Any], timestamps_s: Optional[Sequence[float]] = None) -> bytes:
    """Encode pymavlink messages as .tlog bytes: each packet preceded by its big-endian uint64 time in us.

    ``timestamps_s`` are UNIX seconds (default: each message's ``_timestamp``). The messages must
    have been packed (sent or ``pack``-ed by a MAVLink object) so that ``get_msgbuf()`` is set.
    """
    out = bytearray()
    for k, msg in enumerate(messages):
        ts = timestamps_s[k] if timestamps_s is not None else getattr(msg, "_timestamp", 0.0)
        buf = msg.get_msgbuf()
        if buf is None:
            raise ValueError(f"message {k} ({msg.get_type()}) was never packed")
        out += struct.pack(">Q", int(round(float(ts) * 1e6))) + bytes(buf)
    return bytes(out)


def save_tlog(path: str | os.PathLike, messages: Sequence[Any], timestamps_s: Optional[Sequence[float]] = None) -> Path:
    """Write received messages as a .tlog atomically (see :func:`tlog_bytes`)."""
    return write_bytes_atomic(path, tlog_bytes(messages, timestamps_s))
