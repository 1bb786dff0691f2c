"""The MAVLink command protocol: COMMAND_LONG answered by COMMAND_ACK, with retries.

A retry re-sends the same command with ``confirmation`` incremented (as the spec asks). An ACK of
``MAV_RESULT_IN_PROGRESS`` extends the wait. Any result other than ACCEPTED raises
:class:`CommandRejected` naming the command and the result.
"""

from __future__ import annotations

import time
from typing import Optional, Sequence

from .connection import MAVLINK, Link
from .errors import CommandRejected, LinkLost, Timeout

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5


def command_name(command: int) -> str:
    entry = MAVLINK.enums["MAV_CMD"].get(int(command))
    return entry.name if entry is not None else f"command {command}"


def result_name(result: int) -> str:
    entry = MAVLINK.enums["MAV_RESULT"].get(int(result))
    return entry.name if entry is not None else f"result {result}"


def no_answer_hint(link: Link) -> str:
    """A hint for a silent vehicle: signing needed, or link gone."""
    hb = link.last_heartbeat
    if not link.signed and hb is not None and _carries_signature(hb):
        return " (the vehicle signs its packets: it may require MAVLink 2 signing, give its key)"
    return ""


def _carries_signature(msg) -> bool:
    """True if the packet had a MAVLink 2 signature block (whether or not it was checked)."""
    buf = msg.get_msgbuf()
    return len(buf) > 2 and buf[0] == 0xFD and bool(buf[2] & 0x01)


def send_command(link: Link, command: int, params: Sequence[float] = (), *,
                 confirmation: int = 0) -> None:
    """Send one COMMAND_LONG to the vehicle's autopilot without waiting."""
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    link.send(link.mav.command_long_encode(link.target_system, link.target_component, int(command),
                                           confirmation, *p[:7]))


def command_long(link: Link, command: int, params: Sequence[float] = (), *, timeout_s: float = 1.5,
                 retries: int = 3, accept: Sequence[int] = (MAV_RESULT_ACCEPTED,),
                 error_class=CommandRejected, what: Optional[str] = None) -> int:
    """Send ``command`` with up to 7 ``params`` and wait for its COMMAND_ACK; returns the result.

    Raises ``error_class`` (a :class:`CommandRejected`) if the result is not in ``accept``, and
    :class:`Timeout`/:class:`LinkLost` if no ACK arrives after ``retries`` re-sends of ``timeout_s``.
    """
    name = what or command_name(command)
    st_mark = len(link.statustexts)
    for attempt in range(retries + 1):
        send_command(link, command, params, confirmation=min(attempt, 255))
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            ack = link.recv_match("COMMAND_ACK", remaining,
                                  condition=lambda m: m.command == command and link.addressed_to_me(m))
            if ack is None:
                break
            if ack.result == MAV_RESULT_IN_PROGRESS:
                deadline = time.monotonic() + timeout_s
                continue
            if ack.result in accept:
                return int(ack.result)
            texts = [t for t in list(link.statustexts)[st_mark:] if t]
            why = f" (vehicle says: {'; '.join(texts[-3:])})" if texts else ""
            raise error_class(
                f"{name} refused by the vehicle: {result_name(ack.result)}{why}",
                command=command, command_name=command_name(command), code=int(ack.result),
                code_name=result_name(ack.result))
    total = timeout_s * (retries + 1)
    if link.silence_s() >= total:
        raise LinkLost(f"lost link: nothing heard from the vehicle for {link.silence_s():.1f} s "
                       f"while waiting for the answer to {name}")
    raise Timeout(f"no COMMAND_ACK for {name} after {retries + 1} tries ({total:g} s){no_answer_hint(link)}")
