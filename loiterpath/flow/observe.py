"""Observe the vehicle: fresh telemetry only, the vehicle clock, the aircraft's state.

Telemetry that queued up while nobody read the link (a TCP socket left open for minutes) is old
but would be stamped "received now": read as the state it makes the aircraft seem to fly thousands
of seconds per wall second. :func:`drain` discards it before observing, and :func:`fit_clock`
refuses a clock rate that is implausible or unsteady, so a stale pose is never planned from.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from ..errors import OperationError

#: vehicle seconds per wall second outside this range are not a flying vehicle's clock
CLOCK_RATE_RANGE = (0.05, 500.0)
#: the two halves of the observation window must agree on the clock rate within this fraction
CLOCK_STEADY_FRACTION = 0.3
#: the largest receive-delay spread (RMS, wall s) taken for a link's jitter; more is queued telemetry
MAX_JITTER_S = 0.25
#: a state whose newest sample is older than this (wall s) is not fresh
FRESH_S = 0.5
#: vehicle time going back by more than this (s) is a reboot, not a reordered packet
REBOOT_S = 10.0


@dataclass(frozen=True)
class AircraftState:
    """What the aircraft was doing over the observation window (vehicle clock, seconds)."""

    time_s: float
    received_s: float
    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    alt_amsl_m: float
    course_deg: float
    groundspeed_ms: float
    turn_rate_dps: float  # course rate, positive = turning right (clockwise seen from above)
    clock_rate: float  # vehicle seconds per wall second
    airspeed_ms: float
    mode: str


@dataclass(frozen=True)
class VehicleClock:
    """Vehicle time against the local monotonic clock: ``vehicle_s = rate * (wall_s + downlink_s) +
    offset_s``. ``offset_s`` comes from the least-delayed sample (delays only ever add), and
    ``downlink_s`` is half the command round trip (the telemetry's own flight time)."""

    rate: float
    offset_s: float
    downlink_s: float = 0.0
    rate_se: float = 0.0  # the rate's standard error (least squares): large on a short, jittery window

    def vehicle_at(self, wall_s: float) -> float:
        return self.rate * (wall_s + self.downlink_s) + self.offset_s

    def wall_at(self, vehicle_s: float) -> float:
        return (vehicle_s - self.offset_s) / self.rate - self.downlink_s

    def with_downlink(self, downlink_s: float) -> "VehicleClock":
        return VehicleClock(self.rate, self.offset_s, max(float(downlink_s), 0.0), self.rate_se)


def drain(link, *, max_messages: int = 1_000_000) -> int:
    """Read and dispatch everything already queued on ``link`` (listeners see it); returns the count."""
    n = 0
    while n < max_messages and link.recv(0.0) is not None:
        n += 1
    return n


def fit_clock(samples: Sequence[Any]) -> VehicleClock:
    """The vehicle clock from samples (``time_s`` vehicle, ``received_s`` wall), or
    :class:`OperationError` naming what is wrong: too short a window, time going backwards (a
    reboot), a rate outside :data:`CLOCK_RATE_RANGE`, or halves that disagree (a stalled stream)."""
    if len(samples) < 4:
        raise OperationError(f"only {len(samples)} position samples: cannot measure the vehicle clock")
    ts = [s.time_s for s in samples]
    ws = [s.received_s for s in samples]
    if any(b < a for a, b in zip(ts, ts[1:])):
        raise OperationError("the vehicle's clock went backwards during the observation (did it reboot?)")
    dw = ws[-1] - ws[0]
    if dw <= 0.05:
        raise OperationError(f"position samples span only {dw * 1000:.0f} ms of wall time: cannot measure "
                             "the vehicle clock (were they queued?)")
    # least squares over every sample: receive-time jitter averages out (the ends alone carry it whole)
    wm, tm = statistics.fmean(ws), statistics.fmean(ts)
    rate = sum((w - wm) * (t - tm) for w, t in zip(ws, ts)) / sum((w - wm) ** 2 for w in ws)
    lo, hi = CLOCK_RATE_RANGE
    if not lo <= rate <= hi:
        raise OperationError(f"vehicle clock runs {rate:.3g} x the wall clock, outside {lo:g}..{hi:g}: the "
                             "telemetry is stale or bursty; not planning from it")
    # the halves by wall time: a burst of queued samples makes its half run far faster
    w_mid = ws[0] + 0.5 * dw
    halves = []
    for part in ([s for s in samples if s.received_s <= w_mid], [s for s in samples if s.received_s >= w_mid]):
        dwp = part[-1].received_s - part[0].received_s if part else 0.0
        if len(part) >= 2 and dwp > 0.2 * dw:
            halves.append((part[-1].time_s - part[0].time_s) / dwp)
        else:
            halves.append(None)
    if None in halves:
        # one half holds (almost) no wall time: its samples came in a burst
        raise OperationError("vehicle clock unsteady: the position samples came in a burst (queued "
                             "telemetry?); not planning from them")
    # receive jitter (the fit's residual spread, in wall s) makes half-window rates scatter by about
    # 2 x jitter / half span: allowed on top, so that a jittery radio is not taken for a stall
    b = tm - rate * wm
    jitter = math.sqrt(statistics.fmean((t - (rate * w + b)) ** 2 for w, t in zip(ws, ts))) / rate
    if jitter > MAX_JITTER_S:
        # no link's delay varies by seconds: part of the window was queued, not received live
        raise OperationError(f"telemetry delays vary by {jitter:.2f} s (RMS) over the observation window: part "
                             "of it was queued, not live; not planning from it")
    allowed = CLOCK_STEADY_FRACTION + 4.0 * jitter / (0.5 * dw)
    if abs(halves[0] - halves[1]) > allowed * rate:
        raise OperationError(f"vehicle clock unsteady: {halves[0]:.3g} then {halves[1]:.3g} x the wall clock "
                             "over the observation window; not planning from it")
    offset = max(t - rate * w for t, w in zip(ts, ws))
    sxx = sum((w - wm) ** 2 for w in ws)
    rate_se = (jitter * rate) / math.sqrt(sxx) if sxx > 0 else math.inf
    return VehicleClock(rate=rate, offset_s=offset, rate_se=rate_se)


def _wrap180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def measured_true_airspeed(samples: Sequence[Any], wind_ms: Sequence[float] = (0.0, 0.0)) -> Optional[float]:
    """Mean true airspeed (m/s) over telemetry samples: |ground velocity - wind| with the vertical
    speed, from ``vn_ms``/``ve_ms``/``vd_ms`` (else ground speed and course); ``wind_ms`` (east,
    north) m/s. None without samples or when it is not a flying speed (< 5 m/s)."""
    we, wn = float(wind_ms[0]), float(wind_ms[1])
    speeds = []
    for s in samples:
        vn, ve = getattr(s, "vn_ms", None), getattr(s, "ve_ms", None)
        if vn is None or ve is None:
            c = math.radians(s.course_deg)
            vn, ve = s.groundspeed_ms * math.cos(c), s.groundspeed_ms * math.sin(c)
        vd = getattr(s, "vd_ms", 0.0) or 0.0
        v = math.sqrt((ve - we) ** 2 + (vn - wn) ** 2 + vd * vd)
        if math.isfinite(v):
            speeds.append(v)
    if not speeds:
        return None
    tas = statistics.fmean(speeds)
    return tas if tas >= 5.0 else None


def measure_state(samples: Sequence[Any], clock_rate: Optional[float] = None) -> AircraftState:
    """AircraftState from consecutive TelemetrySamples (the last one is the state; rates by fit).
    ``clock_rate``: a measured vehicle clock rate (default: the samples' own span ratio)."""
    if not samples:
        raise OperationError("no position telemetry from the vehicle (GLOBAL_POSITION_INT)")
    last = samples[-1]
    first = samples[0]
    dt_v = last.time_s - first.time_s
    dt_w = last.received_s - first.received_s
    if clock_rate is None:
        clock_rate = dt_v / dt_w if dt_w > 0.2 and dt_v > 0 else 1.0
    courses = [s.course_deg for s in samples]
    turn = 0.0
    if dt_v > 0.2 and len(samples) >= 3:
        unwrapped = [courses[0]]
        for c in courses[1:]:
            unwrapped.append(unwrapped[-1] + _wrap180(c - unwrapped[-1]))
        ts = [s.time_s - first.time_s for s in samples]
        tm, cm = statistics.fmean(ts), statistics.fmean(unwrapped)
        den = sum((t - tm) ** 2 for t in ts)
        if den > 0:
            turn = sum((t - tm) * (c - cm) for t, c in zip(ts, unwrapped)) / den
    speed = statistics.fmean(s.groundspeed_ms for s in samples[-3:])
    return AircraftState(time_s=last.time_s, received_s=last.received_s, lat_deg=last.lat_deg,
                         lon_deg=last.lon_deg, alt_rel_m=last.alt_rel_m, alt_amsl_m=last.alt_amsl_m,
                         course_deg=last.course_deg, groundspeed_ms=speed, turn_rate_dps=turn,
                         clock_rate=clock_rate, airspeed_ms=last.airspeed_ms, mode=last.mode)


class Observer:
    """A link listener that keeps the vehicle's position samples, MISSION_ITEM_REACHED seqs, its wind
    messages and every position message (for the checker). Add with ``link.add_listener(obs)``."""

    def __init__(self, link) -> None:
        from ..link.telemetry import TelemetryState

        self.system = link.target_system
        self.tracker = TelemetryState(link.autopilot, link.target_system)
        if link.last_heartbeat is not None:
            self.tracker.update(link.last_heartbeat)
        self.samples: list = []        # every TelemetrySample, in order
        self.positions: list = []      # the GLOBAL_POSITION_INT messages behind them
        self.reached: list[int] = []
        #: (received wall s, seq, mission_state, mission_mode, vehicle time of the position before it)
        #: of every MISSION_CURRENT: the stream's order dates it on the vehicle's clock
        self.mission_current: list[tuple[float, int, int, int, float]] = []
        self.wind_msg: Any = None      # the newest WIND (ArduPilot) or WIND_COV (PX4)
        self.wind_received_s: Optional[float] = None
        self._taken = 0

    def __call__(self, msg) -> None:
        if msg.get_srcSystem() != self.system:
            return
        mtype = msg.get_type()
        if mtype == "MISSION_ITEM_REACHED":
            self.reached.append(int(msg.seq))
        elif mtype in ("WIND", "WIND_COV"):
            self.wind_msg = msg
            self.wind_received_s = time.monotonic()
        elif mtype == "MISSION_CURRENT":
            self.mission_current.append((time.monotonic(), int(msg.seq), int(getattr(msg, "mission_state", 0) or 0),
                                         int(getattr(msg, "mission_mode", 0) or 0),
                                         self.samples[-1].time_s if self.samples else float("-inf")))
        s = self.tracker.update(msg)
        if s is not None:
            last = self.samples[-1].time_s if self.samples else None
            # a reordered or duplicated position is older than what is known: no use for the state
            # (a jump back of more than REBOOT_S is a reboot, kept so that fit_clock says so)
            if last is not None and last - REBOOT_S < s.time_s <= last:
                return
            self.positions.append(msg)
            self.samples.append(s)

    def forget(self) -> None:
        """Drop what was seen so far (queued, stale telemetry)."""
        self.samples.clear()
        self.positions.clear()
        self.reached.clear()
        self.mission_current.clear()
        self.wind_msg = None
        self._taken = 0

    def take_new(self) -> list:
        """Samples that arrived since the last call."""
        out = self.samples[self._taken:]
        self._taken = len(self.samples)
        return out

    def window(self, seconds: float) -> list:
        """The samples of the last ``seconds`` of wall time."""
        if not self.samples:
            return []
        end = self.samples[-1].received_s
        return [s for s in self.samples if s.received_s >= end - seconds]

    def wait_samples(self, link, count: int, *, after_s: float = 0.0, span_s: float = 0.0,
                     timeout_s: float = 5.0) -> list:
        """Read the link until ``count`` samples received after ``after_s`` spanning ``span_s`` wall
        seconds are here; :class:`OperationError` after ``timeout_s`` without one."""
        deadline = time.monotonic() + timeout_s
        last_n = len(self.samples)
        while True:
            got = [s for s in self.samples if s.received_s > after_s]
            if len(got) >= count and (got[-1].received_s - got[0].received_s) >= span_s:
                return got
            if time.monotonic() > deadline:
                raise OperationError(f"no position telemetry from the vehicle (GLOBAL_POSITION_INT) for "
                                     f"{timeout_s:g} s")
            link.recv(0.05)
            if len(self.samples) != last_n:
                last_n = len(self.samples)
                deadline = time.monotonic() + timeout_s


def check_fresh(state: AircraftState, *, now_s: Optional[float] = None, fresh_s: float = FRESH_S) -> None:
    """:class:`OperationError` when the newest sample is older than ``fresh_s`` wall seconds."""
    now = time.monotonic() if now_s is None else now_s
    age = now - state.received_s
    if age > fresh_s:
        raise OperationError(f"the newest position is {age:.2f} s old (more than {fresh_s:g} s): the telemetry "
                             "stalled; not planning from it")
