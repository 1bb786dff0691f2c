"""Hand over: a mission that changes nothing until the switch, and the switch at the chosen moment.

- **Keep the running hold.** ArduPlane flies its active nav command from a cached copy, so an
  upload in AUTO does not disturb it; still, the new mission keeps that hold at the index the
  vehicle is on (the running mission's items up to it, then the plan), so that anything that
  re-reads the current item (a mode change back into AUTO resumes it) finds the same hold. The
  switch is then DO_SET_MISSION_CURRENT to the item after it. A vehicle in GUIDED, LOITER or any
  other mode (PX4: HOLD) is not flying the mission: the upload changes nothing, the current item
  is set beforehand and the switch is the mode change to AUTO (PX4: MISSION).
- **Switch at the moment.** The command leaves ``uplink_s`` (half the command round trip) before
  the moment, by the vehicle clock; it is re-sent after a few round trips without an ACK (never
  two at once: a second set-current restarts the first item on ArduPlane).
- **When it really switched.** ArduPilot's MISSION_CURRENT (asked for at the telemetry rate) says
  it: ``seq`` moves to the new item, and ``mission_mode`` becomes 1 (``mission_state`` 3, active)
  when AUTO starts the mission. The activation lies between the last message still showing the old
  state and the first showing the new one (each mapped to the vehicle's send time by the clock);
  without such messages, it is taken half way through the command's round trip (which a lost ACK
  stretches: hence the telemetry first).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from ..geo import WGS84
from ..mission.items import Mission
from .observe import VehicleClock

#: commands a vehicle can be holding on: loiter unlimited, turns, time
HOLD_COMMANDS = (17, 18, 19)


@dataclass(frozen=True)
class MissionForHandover:
    """The mission to upload and the item the switch makes current."""

    mission: Mission
    first_seq: int
    kept_items: int  # items of the running mission kept in front of the plan (0: none)


def keep_running_hold(plan_mission: Mission, current: Optional[Mission], current_seq: Optional[int],
                      in_auto: bool) -> MissionForHandover:
    """``plan_mission`` behind the running mission's items up to its current hold, when the vehicle
    is in AUTO on a hold item; else ``plan_mission`` as it is."""
    first = 1 if plan_mission.has_home else 0
    if not in_auto or current is None or current_seq is None:
        return MissionForHandover(plan_mission, first, 0)
    items = current.items
    if not (first <= current_seq < len(items)) or items[current_seq].command not in HOLD_COMMANDS:
        return MissionForHandover(plan_mission, first, 0)
    kept = tuple(items[: current_seq + 1])
    tail = plan_mission.items[1:] if plan_mission.has_home else plan_mission.items
    merged = Mission(kept + tuple(tail), autopilot=plan_mission.autopilot)
    return MissionForHandover(merged, current_seq + 1, current_seq + 1 - first)


@dataclass(frozen=True)
class Switch:
    """When the switch went out and was acknowledged (wall s) and when the vehicle acted on it
    (wall and vehicle s); ``waited_s`` is how long the verified mission waited for the moment."""

    sent_s: float
    acked_s: float
    active_wall_s: float
    active_vehicle_s: float
    waited_s: float
    via: str  # "set current" or "mode"
    timed_by: str = "round trip"  # or "MISSION_CURRENT"
    planned_send_s: float = math.nan  # when it was meant to leave (wall s): sent_s - this = lateness
    moment_vehicle_s: float = math.nan  # when it was meant to take effect (vehicle s)


def send_time(moment_vehicle_s: float, clock: VehicleClock, uplink_s: float) -> float:
    """Wall time to send the switch so that it arrives at ``moment_vehicle_s``."""
    return clock.wall_at(moment_vehicle_s) - uplink_s


#: the window (wall s) of recent telemetry the send time is re-aimed from while waiting
REAIM_WINDOW_S = 1.0


#: a re-aimed send time this far in the past (vehicle s) means the moment is missed: plan again
LATE_VEHICLE_S = 0.1


#: how long (wall s) before the send the moment is re-timed on the aircraft's position, and how often
RETIME_WALL_S = 1.5
RETIME_EVERY_S = 0.1


def wait_for_moment(link, observer, moment_vehicle_s: float, clock: VehicleClock, uplink_s: float,
                    retime: Optional[Callable[[], Optional[float]]] = None) -> tuple[float, VehicleClock, bool, float]:
    """Read the link until it is time to send the switch for ``moment_vehicle_s``; returns the wall
    time it was meant to leave, the clock last used, whether the moment was missed (the vehicle
    clock ran ahead of the wait by more than :data:`LATE_VEHICLE_S`: send nothing, plan again), and
    the moment (vehicle s) finally aimed at. The send time is re-aimed from the newest telemetry on
    every pass: a vehicle clock whose rate drifts (a busy machine, a simulator falling behind and
    catching up) then costs only its drift over the time still to wait, not over the whole wait.
    ``retime()``, called in the last :data:`RETIME_WALL_S` on new telemetry, may move the moment to
    when the aircraft is really at the plan's start (:func:`.moment.retime_moment`; None: stays)."""
    from .observe import fit_clock

    target = send_time(moment_vehicle_s, clock, uplink_s)
    last_retime = -math.inf
    last_sample = None
    while True:
        recent = observer.window(REAIM_WINDOW_S)
        try:
            fresh = fit_clock(recent).with_downlink(clock.downlink_s)
        except Exception:  # noqa: BLE001  (too few or bursty samples: keep the last good clock)
            fresh = None
        if fresh is not None:
            clock = fresh
            target = send_time(moment_vehicle_s, clock, uplink_s)
        now = time.monotonic()
        newest = observer.samples[-1].time_s if observer.samples else None
        if (retime is not None and target - now < RETIME_WALL_S and now - last_retime >= RETIME_EVERY_S
                and newest is not None and newest != last_sample):
            last_retime, last_sample = now, newest
            moved = retime()
            if moved is not None:
                moment_vehicle_s = moved
                # a moment moved into the past is sent now: the aircraft is at the start already
                target = max(send_time(moment_vehicle_s, clock, uplink_s), time.monotonic())
                if target - time.monotonic() <= 0.0:
                    return target, clock, False, moment_vehicle_s
        left = target - time.monotonic()
        if left <= 0:
            return target, clock, -left * clock.rate > LATE_VEHICLE_S, moment_vehicle_s
        if left > 0.02:
            link.recv(min(left - 0.01, 0.02))
        else:
            time.sleep(left)
            return target, clock, False, moment_vehicle_s


#: the switch is re-sent only on evidence that it was lost: no ACK, and a MISSION_CURRENT sent after it
#: should have taken effect (QUICK_RESEND_RTTS round trips, at least QUICK_RESEND_MIN_S) still shows the
#: old state. Silence (a busy machine) is no evidence, and never two at once: a second
#: DO_SET_MISSION_CURRENT restarts the first item on ArduPlane (its arc is then flown again).
#: Without MISSION_CURRENT, a re-send follows COMMAND_TIMEOUT_S of silence.
QUICK_RESEND_RTTS = 2.0
QUICK_RESEND_MIN_S = 0.02
QUICK_TRIES = 3
COMMAND_TIMEOUT_S = 1.5
#: vehicle seconds after the command's expected arrival before an old-state report counts as a loss
SWITCH_SETTLE_VEHICLE_S = 0.2


def _switch_command(link, command: int, params: tuple, rtt_s: float, what: str,
                    state: Optional[Callable[[float], Optional[bool]]] = None) -> tuple[float, float]:
    """Send ``command``; re-send while it looks lost (above), then fall back to the usual retries.
    ``state(since)``: True when the vehicle shows the switch, False when a report received after
    ``since`` still shows the old state, None without such a report. Returns (sent, acked or seen)."""
    from ..link.command import MAV_RESULT_ACCEPTED, command_long, result_name, send_command
    from ..link.errors import CommandRejected

    settle = max(QUICK_RESEND_RTTS * rtt_s, QUICK_RESEND_MIN_S)
    for attempt in range(QUICK_TRIES):
        t_sent = time.monotonic()
        send_command(link, command, params, confirmation=attempt)
        ack = None
        while ack is None and time.monotonic() < t_sent + COMMAND_TIMEOUT_S:
            ack = link.recv_match("COMMAND_ACK", 0.01,
                                  condition=lambda m: m.command == command and link.addressed_to_me(m))
            if ack is None and state is not None:
                seen = state(t_sent + settle)
                if seen:
                    return t_sent, time.monotonic()  # acting on it: its ACK is late or lost
                if seen is False:
                    break  # the vehicle reported the old state after it should have switched: lost
        if ack is not None:
            if ack.result != MAV_RESULT_ACCEPTED:
                raise CommandRejected(f"{what} refused by the vehicle: {result_name(ack.result)}", command=command,
                                      command_name=what, code=int(ack.result), code_name=result_name(ack.result))
            return t_sent, time.monotonic()
    t_sent = time.monotonic()
    command_long(link, command, params, what=what)
    return t_sent, time.monotonic()


def switch_now(link, *, in_auto: bool, first_seq: int, clock: VehicleClock, rtt_s: float = 0.05,
               mission_current: Optional[Sequence[tuple]] = None) -> Switch:
    """Send the switch (set current in AUTO, else the mode change to AUTO) and time it; ``rtt_s``:
    the command round trip (wall s) that paces a re-send; ``mission_current``: the observer's
    MISSION_CURRENT log, which tells a lost ACK from a lost command."""
    from ..link.vehicle import MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode_number
    from ..mission.items import MAV_CMD_DO_SET_MISSION_CURRENT

    t0 = time.monotonic()

    def switched(since_wall: float) -> Optional[bool]:
        """True: a report since the call shows the switch; False: one sent (by the vehicle's clock)
        after the command should have taken effect by ``since_wall`` still shows the old state; None:
        no report tells (dispatch times would not do: a starved ground station stamps late)."""
        since_v = clock.vehicle_at(since_wall) + SWITCH_SETTLE_VEHICLE_S
        old_after = False
        for entry in reversed(mission_current or ()):
            received, seq, mstate, mode, sent_v = entry[:5]
            if received < t0:
                break
            if seq == first_seq and (in_auto or mode == 1 or mstate == 3):
                return True
            if sent_v >= since_v:
                old_after = True
        return False if old_after else None

    if in_auto:
        t_sent, t_ack = _switch_command(link, MAV_CMD_DO_SET_MISSION_CURRENT, (first_seq,), rtt_s,
                                        f"set current mission item {first_seq}",
                                        switched if mission_current is not None else None)
        via = "set current"
    else:
        _, (p2, p3) = mode_number(link, "AUTO")
        t_sent, t_ack = _switch_command(link, MAV_CMD_DO_SET_MODE, (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, p2, p3),
                                        rtt_s, "set mode AUTO",
                                        switched if mission_current is not None else None)
        via = "mode"
    active = 0.5 * (t_sent + t_ack)
    return Switch(sent_s=t_sent, acked_s=t_ack, active_wall_s=active, active_vehicle_s=clock.vehicle_at(active),
                  waited_s=0.0, via=via)


def _sent_vehicle_s(clock: VehicleClock, received_wall_s: float) -> float:
    """Vehicle time a message received at ``received_wall_s`` was sent, had it the least delay."""
    return clock.vehicle_at(received_wall_s) - clock.rate * clock.downlink_s


#: the widest bracket (vehicle s) of MISSION_CURRENT messages an activation is timed from
BRACKET_MAX_S = 0.6


def activation_from_telemetry(mission_current: Sequence[tuple], sent_wall_s: float, *,
                              in_auto: bool, first_seq: int, clock: VehicleClock) -> Optional[float]:
    """Vehicle time the switch took effect, from MISSION_CURRENT (see the module doc), or None."""
    def new(entry) -> bool:
        seq, state, mode = entry[1], entry[2], entry[3]
        if in_auto:
            return seq == first_seq
        return seq == first_seq and (mode == 1 or state == 3)

    old_at = None
    for entry in mission_current:
        if new(entry):
            if entry[0] < sent_wall_s or old_at is None:
                return None  # already "new" before the switch went out: this cannot time it
            new_at = _sent_vehicle_s(clock, entry[0])
            if new_at - old_at > BRACKET_MAX_S:
                return None
            return 0.5 * (old_at + new_at)
        old_at = _sent_vehicle_s(clock, entry[0])
    return None


def position_at(samples: Sequence[Any], vehicle_s: float) -> Optional[tuple[float, float]]:
    """(lat, lon) interpolated along the samples at vehicle time ``vehicle_s``; None outside them."""
    for a, b in zip(samples, samples[1:]):
        if a.time_s <= vehicle_s <= b.time_s:
            span = b.time_s - a.time_s
            f = 0.0 if span <= 0 else (vehicle_s - a.time_s) / span
            az, _, d = WGS84.inv(a.lon_deg, a.lat_deg, b.lon_deg, b.lat_deg)
            lon, lat, _ = WGS84.fwd(a.lon_deg, a.lat_deg, az, d * f) if d > 0 else (a.lon_deg, a.lat_deg, 0)
            return float(lat), float(lon)
    return None


@dataclass(frozen=True)
class StartError:
    """Where the aircraft was when the new mission became active, against the plan's start (m):
    the distance, and its along-track part (+: the aircraft was already past the start)."""

    distance_m: float
    along_m: float
    cross_m: float


def start_error(samples: Sequence[Any], active_vehicle_s: float, start_lat: float, start_lon: float,
                start_heading_deg: float) -> Optional[StartError]:
    pos = position_at(samples, active_vehicle_s)
    if pos is None:
        return None
    az, _, d = WGS84.inv(start_lon, start_lat, pos[1], pos[0])
    rel = math.radians(az - start_heading_deg)
    return StartError(distance_m=float(d), along_m=float(d * math.cos(rel)), cross_m=float(d * math.sin(rel)))


def describe_start_error(err: StartError) -> str:
    return (f"hand-over: the aircraft was {err.distance_m:.1f} m from the plan's start when the mission became "
            f"active ({err.along_m:+.1f} m along, {err.cross_m:+.1f} m across)")
