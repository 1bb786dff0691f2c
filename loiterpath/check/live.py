"""Record a track live from a MAVLink link (:class:`loiterpath.link.Link`) for checking or calibrating.

Nothing is commanded: the vehicle flies its own mission; this downloads that mission (for the loiter
items' centres and radii), asks for position telemetry and keeps every ``GLOBAL_POSITION_INT``.
Times are the vehicle's boot clock (see :class:`~loiterpath.check.track.Track`).
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Optional

from ..errors import OperationError
from ..progress import ProgressCallback
from .track import FlightLog, LoggedItem, Track, save_tlog


def record_live(link: Any, duration_s: float, *, download_mission: bool = True, telemetry_hz: float = 10.0,
                tlog_path: Optional[str | os.PathLike] = None, stop: Optional[Callable[[], bool]] = None,
                progress: Optional[ProgressCallback] = None) -> FlightLog:
    """Record ``duration_s`` wall-clock seconds (or until ``stop()`` is true) from ``link``.

    Downloads the vehicle's mission first (``download_mission``), so its loiter items are in the
    returned :class:`FlightLog` (their ``t_s`` is NaN: not seen in flight). ``tlog_path`` also saves
    the received messages as a .tlog. Raises :class:`OperationError` when no position arrives.
    """
    from ..link.mission import download
    from ..link.vehicle import request_telemetry

    items: list[LoggedItem] = []
    if download_mission:
        mission = download(link)
        for seq, it in enumerate(mission.items):
            items.append(LoggedItem(seq, it.command, it.lat_deg, it.lon_deg, it.alt_m, it.param1, it.param3,
                                    float("nan")))
    request_telemetry(link, telemetry_hz)
    msgs: list[Any] = []
    keep = ("GLOBAL_POSITION_INT", "MISSION_ITEM_INT", "MISSION_CURRENT", "HEARTBEAT")

    def on_message(msg: Any) -> None:
        if msg.get_type() in keep:
            if not hasattr(msg, "_timestamp") or msg._timestamp is None:
                msg._timestamp = time.time()
            msgs.append(msg)

    link.add_listener(on_message)
    t0 = time.monotonic()
    try:
        while True:
            el = time.monotonic() - t0
            if el >= duration_s or (stop is not None and stop()):
                break
            link.recv(min(0.2, max(duration_s - el, 0.0)))
            if progress:
                progress(min(el, duration_s), duration_s, "recording")
    finally:
        link.remove_listener(on_message)
    if progress:
        progress(duration_s, duration_s, "recorded")
    if not any(m.get_type() == "GLOBAL_POSITION_INT" for m in msgs):
        raise OperationError(f"no GLOBAL_POSITION_INT from the vehicle in {duration_s:g} s of recording")
    track = Track.from_messages(msgs, source=f"live {getattr(link, 'url', 'link')}")
    if tlog_path is not None:
        save_tlog(tlog_path, msgs)
    return FlightLog(track, tuple(items))
