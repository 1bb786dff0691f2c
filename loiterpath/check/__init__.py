"""Did the aircraft fly the plan? Tracks, metrics against the continuous path and circle, verdicts.

Read a track (:func:`read_track`: .tlog, DataFlash .bin, CSV; live: :meth:`Track.from_messages` or
:func:`record_live` on a link), then :func:`check_track` -> :class:`Report` (``passed``,
``summary_text()``, ``to_json()``); plots in :mod:`loiterpath.check.plot` (matplotlib, the optional
extra ``plot``); loiter-model fitting in :mod:`loiterpath.check.calibrate`.
"""

from .live import record_live
from .metrics import DataQuality, LoiterMetrics, Metrics, TrackSeries, TransitMetrics, compute_metrics
from .report import Report, check_track, write_report
from .track import FlightLog, LoggedItem, Track, read_log, read_track, save_tlog, tlog_bytes
from .verdict import Thresholds, Verdict

__all__ = [
    "DataQuality", "FlightLog", "LoggedItem", "LoiterMetrics", "Metrics", "Report", "Thresholds", "Track",
    "TrackSeries", "TransitMetrics", "Verdict", "check_track", "compute_metrics", "read_log", "read_track",
    "record_live",
    "save_tlog", "tlog_bytes", "write_report",
]
