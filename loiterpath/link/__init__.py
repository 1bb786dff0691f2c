"""MAVLink link to a vehicle: connection, mission protocol, vehicle control, telemetry.

One module per capability (as MAVSDK-Python does): :mod:`.connection` (``connect`` -> ``Link``),
:mod:`.mission` (verified ``upload``, ``download``, ``clear``, ``set_current``, ``start_mission``),
:mod:`.vehicle` (arm, modes, message rates, parameters), :mod:`.telemetry` (samples, .tlog recorder).
Errors are in :mod:`.errors`; all are :class:`~loiterpath.errors.OperationError`.
"""

from .connection import Link, VehicleInfo, connect, signing_key_bytes
from .errors import (ArmingRefused, CommandRejected, ConnectionFailed, LinkError, LinkLost,
                     MissionMismatch, ModeChangeFailed, NoHeartbeat, Rejected, SigningRejected, Timeout)
from .mission import (MissionProgress, UploadResult, clear, compare_missions, download, set_current,
                      start_mission, upload, wait_item_reached)
from .telemetry import TelemetrySample, TelemetryState, TlogRecorder, samples, wait_sample
from .vehicle import (FlightParams, ModeChange, arm, disarm, read_flight_params, read_params,
                      request_message_interval, request_telemetry, set_mode)

__all__ = [
    "Link", "VehicleInfo", "connect", "signing_key_bytes",
    "LinkError", "ConnectionFailed", "NoHeartbeat", "SigningRejected", "Timeout", "LinkLost", "Rejected",
    "CommandRejected", "ArmingRefused", "ModeChangeFailed", "MissionMismatch",
    "UploadResult", "MissionProgress", "upload", "download", "clear", "set_current", "start_mission",
    "wait_item_reached", "compare_missions",
    "TelemetrySample", "TelemetryState", "TlogRecorder", "samples", "wait_sample",
    "FlightParams", "ModeChange", "arm", "disarm", "set_mode", "request_message_interval",
    "request_telemetry", "read_params", "read_flight_params",
]
