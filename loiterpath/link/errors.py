"""Errors of the MAVLink link. Every one is an :class:`~loiterpath.errors.OperationError` (CLI exit 1).

Each error says what happened in words a pilot can act on, and carries
``mission_may_be_partial``: True when the vehicle's stored mission may now be neither the old one
nor the new one (ArduPilot overwrites its mission item by item during an upload).
"""

from __future__ import annotations

from typing import Optional, Sequence

from ..errors import OperationError

PARTIAL_NOTE = ("the vehicle's mission may now be partial (old and new items mixed): "
                "do not start it; upload again or clear it")
UNCHANGED_NOTE = "the vehicle's mission was not changed"


class LinkError(OperationError):
    """A MAVLink operation failed. ``mission_may_be_partial`` tells whether the stored mission is suspect."""

    def __init__(self, message: str, *, mission_may_be_partial: bool = False):
        super().__init__(message)
        self.mission_may_be_partial = mission_may_be_partial


def _with_mission_note(message: str, partial: Optional[bool]) -> str:
    if partial is None:
        return message
    return f"{message}; {PARTIAL_NOTE if partial else UNCHANGED_NOTE}"


class ConnectionFailed(LinkError):
    """The connection string could not be opened (bad address, port in use, no such device)."""


class NoHeartbeat(LinkError):
    """No vehicle HEARTBEAT arrived within the timeout."""


class SigningRejected(NoHeartbeat):
    """Packets arrived but none passed the MAVLink 2 signature check (wrong key, or unsigned)."""


class Timeout(LinkError):
    """The vehicle did not answer a request within the timeout and retries."""

    def __init__(self, message: str, *, mission_may_be_partial: bool = False,
                 mission_note: Optional[bool] = None):
        super().__init__(_with_mission_note(message, mission_note),
                         mission_may_be_partial=mission_may_be_partial)


class LinkLost(Timeout):
    """Nothing at all (not even a HEARTBEAT) was heard from the vehicle for the timeout."""


class Rejected(LinkError):
    """The vehicle answered with an error code (``code`` and its MAVLink name ``code_name``)."""

    def __init__(self, message: str, *, code: int, code_name: str, seq: Optional[int] = None,
                 mission_may_be_partial: bool = False, mission_note: Optional[bool] = None):
        super().__init__(_with_mission_note(message, mission_note),
                         mission_may_be_partial=mission_may_be_partial)
        self.code = code
        self.code_name = code_name
        self.seq = seq


class CommandRejected(Rejected):
    """A COMMAND_LONG was answered with a COMMAND_ACK result other than ACCEPTED."""

    def __init__(self, message: str, *, command: int, command_name: str, code: int, code_name: str):
        super().__init__(message, code=code, code_name=code_name)
        self.command = command
        self.command_name = command_name


class ArmingRefused(CommandRejected):
    """The vehicle refused to arm or disarm (its STATUSTEXT reasons are in the message)."""


class ModeChangeFailed(LinkError):
    """The vehicle did not switch to the requested flight mode."""


class MissionMismatch(LinkError):
    """The mission downloaded after an upload differs from the one sent (beyond storage tolerances)."""

    def __init__(self, differences: Sequence[str], *, count_sent: int, count_stored: int):
        shown = "; ".join(differences[:5])
        more = f" (and {len(differences) - 5} more)" if len(differences) > 5 else ""
        super().__init__(
            f"verification failed: the mission read back from the vehicle differs from the one sent: "
            f"{shown}{more}; {PARTIAL_NOTE}",
            mission_may_be_partial=True,
        )
        self.differences = tuple(differences)
        self.count_sent = count_sent
        self.count_stored = count_stored
