"""Telemetry: frozen samples from the vehicle's stream, and a .tlog recorder.

:class:`TelemetryState` folds GLOBAL_POSITION_INT, VFR_HUD, MISSION_CURRENT and HEARTBEAT into a
:class:`TelemetrySample`, one per GLOBAL_POSITION_INT. :func:`samples` yields them from a link.

:class:`TlogRecorder` writes every received packet in pymavlink's telemetry-log format (per packet:
8-byte big-endian receive time in microseconds since the Unix epoch, then the packet's bytes as
received, signature included) to a temporary file that is renamed into place when it closes, so a
reader never sees a half-written log.
"""

from __future__ import annotations

import math
import os
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

from ..atomic import AtomicFile
from .connection import MAVLINK, Link
from .errors import LinkLost, Timeout
from .vehicle import mode_name


@dataclass(frozen=True)
class TelemetrySample:
    """The aircraft's state at one GLOBAL_POSITION_INT.

    ``time_s``: vehicle time since boot (s, from time_boot_ms); ``received_s``: local monotonic
    clock at reception (s). Position WGS84 degrees; ``alt_amsl_m`` above mean sea level and
    ``alt_rel_m`` above home (m); velocity north/east/down (m/s); ``heading_deg`` compass heading
    (deg, from GLOBAL_POSITION_INT.hdg, else the velocity's direction); ``groundspeed_ms`` (m/s,
    horizontal velocity); ``airspeed_ms`` (m/s, VFR_HUD, NaN before one arrives); ``mission_seq``
    (MISSION_CURRENT, None before one); ``mode`` (name) and ``custom_mode``; ``armed``.
    """

    time_s: float
    received_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    vn_ms: float
    ve_ms: float
    vd_ms: float
    heading_deg: float
    groundspeed_ms: float
    airspeed_ms: float
    mission_seq: Optional[int]
    mode: str
    custom_mode: Optional[int]
    armed: Optional[bool]

    @property
    def course_deg(self) -> float:
        """Compass direction of the ground velocity (deg); the heading when not moving."""
        if math.hypot(self.vn_ms, self.ve_ms) < 0.5:
            return self.heading_deg
        return math.degrees(math.atan2(self.ve_ms, self.vn_ms)) % 360.0


class TelemetryState:
    """Accumulates the latest values; :meth:`update` returns a sample on each position message."""

    def __init__(self, autopilot: str = "ardupilot", system: Optional[int] = None):
        self.autopilot = autopilot
        self.system = system
        self.airspeed = math.nan
        self.mission_seq: Optional[int] = None
        self.custom_mode: Optional[int] = None
        self.armed: Optional[bool] = None
        self.last: Optional[TelemetrySample] = None

    def update(self, msg) -> Optional[TelemetrySample]:
        if self.system is not None and msg.get_srcSystem() != self.system:
            return None
        t = msg.get_type()
        if t == "VFR_HUD":
            self.airspeed = float(msg.airspeed)
        elif t == "MISSION_CURRENT":
            self.mission_seq = int(msg.seq)
        elif t == "HEARTBEAT":
            if msg.type != MAVLINK.MAV_TYPE_GCS:
                self.custom_mode = int(msg.custom_mode)
                self.armed = bool(msg.base_mode & MAVLINK.MAV_MODE_FLAG_SAFETY_ARMED)
        elif t == "GLOBAL_POSITION_INT":
            vn, ve, vd = msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0
            if msg.hdg != 65535:
                heading = msg.hdg / 100.0
            else:
                heading = math.degrees(math.atan2(ve, vn)) % 360.0
            self.last = TelemetrySample(
                time_s=msg.time_boot_ms / 1000.0, received_s=time.monotonic(),
                lat_deg=msg.lat / 1e7, lon_deg=msg.lon / 1e7, alt_amsl_m=msg.alt / 1000.0,
                alt_rel_m=msg.relative_alt / 1000.0, vn_ms=vn, ve_ms=ve, vd_ms=vd,
                heading_deg=heading, groundspeed_ms=math.hypot(vn, ve), airspeed_ms=self.airspeed,
                mission_seq=self.mission_seq, mode=mode_name(self.autopilot, self.custom_mode),
                custom_mode=self.custom_mode, armed=self.armed)
            return self.last
        return None


def samples(link: Link, *, duration_s: Optional[float] = None, timeout_s: float = 5.0,
            state: Optional[TelemetryState] = None) -> Iterator[TelemetrySample]:
    """Yield samples as positions arrive, for ``duration_s`` (None = until the caller stops).

    Raises :class:`LinkLost` when no position arrives for ``timeout_s`` seconds.
    """
    st = state or TelemetryState(link.autopilot, link.target_system)
    if link.last_heartbeat is not None:
        st.update(link.last_heartbeat)
    end = None if duration_s is None else time.monotonic() + duration_s
    last = time.monotonic()
    while end is None or time.monotonic() < end:
        wait = 0.25 if end is None else max(min(0.25, end - time.monotonic()), 0.0)
        msg = link.recv(wait)
        if msg is not None:
            s = st.update(msg)
            if s is not None:
                last = time.monotonic()
                yield s
                continue
        if time.monotonic() - last > timeout_s:
            raise LinkLost(f"no position from the vehicle for {timeout_s:g} s (GLOBAL_POSITION_INT)")


def wait_sample(link: Link, *, timeout_s: float = 5.0) -> TelemetrySample:
    """The next telemetry sample (raises :class:`Timeout` if none arrives within ``timeout_s``)."""
    try:
        for s in samples(link, duration_s=timeout_s, timeout_s=timeout_s):
            return s
    except LinkLost:
        pass
    raise Timeout(f"no GLOBAL_POSITION_INT from the vehicle within {timeout_s:g} s "
                  "(is it streaming position? try request_telemetry)")


class TlogRecorder:
    """Record every message a link receives (and, optionally, sends) to a .tlog file.

    Use as a context manager around the flight; the file appears (atomically) at ``path`` on close.
    """

    def __init__(self, link: Link, path: str | os.PathLike, *, include_sent: bool = False):
        self.link = link
        self.path = Path(path)
        self._out = AtomicFile(self.path)
        self.count = 0
        self.include_sent = include_sent
        self._closed = False
        link.add_listener(self._on_message)
        if include_sent:
            link.mav.set_send_callback(self._on_sent)

    def _write(self, buf: bytes) -> None:
        usec = int(time.time() * 1e6) & ~3
        self._out.write(struct.pack(">Q", usec) + bytes(buf))
        self.count += 1

    def _on_message(self, msg) -> None:
        if not self._closed:
            self._write(msg.get_msgbuf())

    def _on_sent(self, msg) -> None:
        if not self._closed:
            self._write(msg.get_msgbuf())

    def close(self) -> Path:
        """Stop recording and move the log into place; returns its path."""
        if self._closed:
            return self.path
        self._closed = True
        self.link.remove_listener(self._on_message)
        if self.include_sent and self.link.mav.send_callback == self._on_sent:
            self.link.mav.send_callback = None
        return self._out.commit()

    def __enter__(self) -> "TlogRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["TelemetrySample", "TelemetryState", "samples", "wait_sample", "TlogRecorder"]
