"""Mission execution and flight modes as ArduPlane does them, on top of :mod:`loiterpath.sim.l1`.

Frame: local, x east, y north, metres, origin at home; altitudes metres AMSL; bearings compass
degrees. Runs at ArduPlane's navigation rate (10 Hz); the vehicle calls :meth:`Navigator.navigate`.

Behaviour reproduced (learned from ArduPlane's commands_logic.cpp, navigation.cpp, commands.cpp,
mode_loiter.cpp; written here in our own words):

* ``set_next_WP``: the previous waypoint is the last target (cross-tracking) except after a takeoff
  or a mode change, where it is the current position; if the aircraft is already past the new
  waypoint the previous waypoint is reset to the current position;
* NAV_WAYPOINT: reached within ``min(WP_RADIUS * EAS2TAS^2, L1)`` scaled by the turn angle to the
  next leg (param2, when set, overrides it; param3 pass-by moves the target along the leg), or on
  crossing the line through the waypoint perpendicular to the leg;
* loiters (LOITER_TURNS / UNLIM / TIME, RTL, LOITER, GUIDED): radius <= 1 m means WP_LOITER_RAD (its
  sign picks the direction unless the item says counter-clockwise); in AUTO, while the loiter has
  not started and the centre is more than 3 radii away, the aircraft tracks the line towards the
  centre; turns are counted (bearing change to the centre) only once the L1 loop is on the circle;
  after the turns (or time) it waits until lined up with the next item, by ArduPlane master's rule
  (default; mode_loiter.cpp after PR #26102): the aircraft projected onto the circle the loop steers
  to, its tangent there within 10 deg (+10 deg per full lap) of the bearing from that point to the
  next item (for an item inside the circle, of the tangent where the circle meets it, advanced by
  a chord angle); ``SIM_LOIT_EXIT`` 1 / 2 select the 4.5-era rule (own ground course and bearing;
  0.99 / 1.05 x the loiter radius) and the older one (within 1.05 WP_LOITER_RAD exits at once);
  with param4 > 0 (``loiter_xtrack``) the next leg starts from the exit point, otherwise from the
  centre; param2 ("heading required") is not stored by ArduPilot, so the heading wait always
  applies; a 0-turn LOITER_TURNS is left as soon as it is on the circle and lined up;
  NAV_LOITER_TIME flies WP_LOITER_RAD (only the sign of param3 is used);
* NAV_TAKEOFF: heading hold, climb at the climb limit to the item's altitude, then the next leg is
  flown directly from the point where the takeoff completed;
* NAV_RETURN_TO_LAUNCH and the end of the mission switch to RTL: loiter over home at RTL_ALTITUDE;
* DO_JUMP (param1 target, param2 repeats, -1 for ever) and DO_CHANGE_SPEED; other DO commands are
  skipped; a mission re-uploaded while flying leaves the active command flying its cached copy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping, Optional, Sequence

from ..mission.items import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_JUMP,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_INT,
    MAV_SEVERITY_INFO,
    MAV_SEVERITY_NOTICE,
    MAV_SEVERITY_WARNING,
    MissionItem,
)
from .l1 import L1Controller, compass_bearing_deg, wrap_180

if TYPE_CHECKING:
    from .airframe import Airframe

# ArduPlane custom_mode numbers
MODE_MANUAL = 0
MODE_CIRCLE = 1
MODE_STABILIZE = 2
MODE_FBWA = 5
MODE_FBWB = 6
MODE_CRUISE = 7
MODE_AUTO = 10
MODE_RTL = 11
MODE_LOITER = 12
MODE_TAKEOFF = 13
MODE_GUIDED = 15
MODE_NAMES = {
    MODE_MANUAL: "MANUAL", MODE_CIRCLE: "CIRCLE", MODE_STABILIZE: "STABILIZE", MODE_FBWA: "FBWA",
    MODE_FBWB: "FBWB", MODE_CRUISE: "CRUISE", MODE_AUTO: "AUTO", MODE_RTL: "RTL",
    MODE_LOITER: "LOITER", MODE_TAKEOFF: "TAKEOFF", MODE_GUIDED: "GUIDED",
}


_CMD_NAMES = {
    MAV_CMD_NAV_WAYPOINT: "WP", MAV_CMD_NAV_LOITER_UNLIM: "LoitUnlim", MAV_CMD_NAV_LOITER_TURNS: "LoitTurns",
    MAV_CMD_NAV_LOITER_TIME: "LoitTime", MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL", MAV_CMD_NAV_LAND: "Land",
    MAV_CMD_NAV_TAKEOFF: "Takeoff", MAV_CMD_DO_CHANGE_SPEED: "ChangeSpeed", MAV_CMD_DO_JUMP: "Jump",
}
LOITER_RADIUS_DEFAULT = 60.0

#: Loiter-exit ("heading lined up") rules, picked by the simulator-only parameter ``SIM_LOIT_EXIT``:
#: 0 ArduPlane master (PR #26102, 2024: projected position, tangent, chord rule; the default),
#: 1 the 4.5-era rule (own course and bearing; 0.99 / 1.05 x the loiter's radius),
#: 2 older releases (own course and bearing; next item within 1.05 WP_LOITER_RAD exits at once).
LOITER_EXIT_MASTER, LOITER_EXIT_45, LOITER_EXIT_OLD = 0, 1, 2


def loiter_exit_rule(params: Mapping[str, float]) -> int:
    """The loiter-exit rule ``SIM_LOIT_EXIT`` selects (unknown values fall back to master)."""
    try:
        v = int(float(params.get("SIM_LOIT_EXIT", LOITER_EXIT_MASTER)))
    except (TypeError, ValueError):
        return LOITER_EXIT_MASTER
    return v if v in (LOITER_EXIT_MASTER, LOITER_EXIT_45, LOITER_EXIT_OLD) else LOITER_EXIT_MASTER


@dataclass(frozen=True)
class SimEvent:
    """Something the MAVLink layer reports: ``kind`` "reached" (MISSION_ITEM_REACHED seq),
    "current" (new current seq), "text" (STATUSTEXT with ``severity``) or "mode" (mode changed)."""

    kind: str
    seq: Optional[int] = None
    text: str = ""
    severity: int = MAV_SEVERITY_INFO


@dataclass(frozen=True)
class Cmd:
    """One stored mission command in the local frame (x east, y north m; alt AMSL m)."""

    seq: int
    id: int
    p1: float
    p2: float
    p3: float
    p4: float
    x: float
    y: float
    alt: float
    has_latlon: bool
    loiter_ccw: bool
    loiter_xtrack: bool
    alt_raw: float = 0.0   # the altitude as uploaded, in its own frame (m)

    @property
    def is_nav(self) -> bool:
        """ArduPilot's rule: ids up to MAV_CMD_NAV_LAST (95), and NAV_SET_YAW_SPEED (213)."""
        return self.id <= 95 or self.id == 213


def stored_loiter_radius(param3: float) -> float:
    """|param3| as ArduPilot stores a LOITER_TURNS radius: whole metres up to 255, then 10 m steps."""
    r = int(abs(param3)) if math.isfinite(param3) else 0
    if r > 255:
        r = min(r // 10, 255) * 10
    return float(r)


def make_cmds(items: Sequence[MissionItem], to_local: Callable[[float, float], tuple[float, float]],
              home_alt: float) -> list[Cmd]:
    """Convert stored mission items (item 0 = home placeholder) to :class:`Cmd`; index = seq."""
    out: list[Cmd] = []
    for seq, it in enumerate(items):
        has_latlon = not (it.lat_e7 == 0 and it.lon_e7 == 0)
        x, y = to_local(it.lat_deg, it.lon_deg)
        alt = float(it.alt_m)
        if it.frame not in (MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT):
            alt += home_alt  # relative (3/6) and, without terrain data, terrain frames
        out.append(Cmd(seq=seq, id=int(it.command), p1=float(it.param1), p2=float(it.param2),
                       p3=float(it.param3), p4=float(it.param4), x=float(x), y=float(y), alt=alt,
                       has_latlon=has_latlon,
                       loiter_ccw=bool(it.param3 < 0.0) if it.command in (
                           MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LOITER_TIME) else False,
                       loiter_xtrack=bool(it.param4 > 0.0) if it.command in (
                           MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_TIME) else False,
                       alt_raw=float(it.alt_m)))
    return out


class _Loc:
    """A mutable target location: x, y (m local), alt (m AMSL), loiter flags."""

    __slots__ = ("x", "y", "alt", "loiter_ccw", "loiter_xtrack")

    def __init__(self, x: float = 0.0, y: float = 0.0, alt: float = 0.0,
                 loiter_ccw: bool = False, loiter_xtrack: bool = False) -> None:
        self.x, self.y, self.alt = x, y, alt
        self.loiter_ccw, self.loiter_xtrack = loiter_ccw, loiter_xtrack

    def copy(self) -> "_Loc":
        return _Loc(self.x, self.y, self.alt, self.loiter_ccw, self.loiter_xtrack)


def _proportion(px: float, py: float, a: _Loc, b: _Loc) -> float:
    """Fraction of the way from a to b of the projection of P (>= 1 once past b's finish line)."""
    dx, dy = b.x - a.x, b.y - a.y
    d2 = dx * dx + dy * dy
    if d2 < 0.001:
        return 1.0
    return ((px - a.x) * dx + (py - a.y) * dy) / d2


class Navigator:
    """ArduPlane's navigation: modes, mission sequencing, L1 targets, altitude and speed targets.

    ``aircraft`` is the :class:`~loiterpath.sim.airframe.Airframe` (read for position/velocity);
    ``params`` the live parameter dict; ``emit`` receives :class:`SimEvent`.
    """

    def __init__(self, aircraft: "Airframe", params: Mapping[str, float], home_alt: float,
                 emit: Callable[[SimEvent], None]) -> None:
        self.ac = aircraft
        self.params = params
        self.home_alt = home_alt
        self.emit = emit
        self.l1 = L1Controller()
        self.cmds: list[Cmd] = []
        self.mode = MODE_FBWA
        self.armed = False
        self.current_seq = 0        # current nav command seq (0 = none)
        self._cmd: Optional[Cmd] = None
        self._mission_running = False
        self._mission_complete = False
        self.prev_wp = _Loc()
        self.next_wp = _Loc()
        self.target_alt = home_alt
        self.target_eas = float(params.get("AIRSPEED_CRUISE", 22.0))
        self.crosstrack = False
        self.next_wp_crosstrack = False
        self.next_turn_angle = 90.0
        self.wp_distance = 0.0
        self.wp_proportion = 0.0
        # loiter state
        self.loiter_direction = 1
        self.loiter_radius = 0.0
        self.loiter_start_time: Optional[float] = None
        self.loiter_sum_cd = 0.0
        self.loiter_total_cd = 0.0
        self.loiter_old_bearing = 0.0
        self.condition_value = 0
        self.loiter_time_max_s = 0.0
        self.loiter_time_start: Optional[float] = None
        # takeoff
        self.takeoff_alt_rel = 0.0
        self.takeoff_complete = True
        self.hold_course_deg: Optional[float] = None
        self.takeoff_mode_loiter: Optional[_Loc] = None
        self.land_complete = False
        # guided
        self.guided_target: Optional[_Loc] = None
        self.guided_radius: Optional[float] = None
        self.new_airspeed: Optional[float] = None
        self._jumps_done: dict[int, int] = {}
        # outputs
        self.lat_acc = 0.0
        self.fixed_roll: Optional[float] = None   # rad; modes that command a bank directly
        self.wings_level = True
        self.climb_override: Optional[float] = None
        self.nav_active = False
        self.time_s = 0.0

    @property
    def in_takeoff(self) -> bool:
        """True while an AUTO NAV_TAKEOFF is under way (the motor may run on the ground)."""
        return self._cmd is not None and self._cmd.id == MAV_CMD_NAV_TAKEOFF and not self.takeoff_complete

    # --- params ------------------------------------------------------------------------------
    def p(self, name: str, default: float) -> float:
        v = self.params.get(name, default)
        try:
            return float(v)
        except (TypeError, ValueError):
            return default

    # --- helpers -----------------------------------------------------------------------------
    def _current_loc(self) -> _Loc:
        return _Loc(self.ac.x, self.ac.y, self.ac.alt)

    def _text(self, text: str, severity: int = MAV_SEVERITY_INFO) -> None:
        self.emit(SimEvent("text", None, text, severity))

    def _next_nav_cmd(self, start: int) -> Optional[Cmd]:
        """The next nav command at or after ``start``, following DO_JUMPs that still have
        repeats left (without counting them), as ArduPilot's look-ahead does."""
        i = max(start, 1)
        hops = 0
        while i < len(self.cmds) and hops < 64:
            c = self.cmds[i]
            if c.is_nav:
                return c
            if c.id == MAV_CMD_DO_JUMP and self._jump_allowed(c):
                i = max(int(c.p1), 1)
                hops += 1
                continue
            i += 1
        return None

    def _jump_allowed(self, c: Cmd) -> bool:
        repeat = int(c.p2)
        return 0 < int(c.p1) < len(self.cmds) and (repeat < 0 or self._jumps_done.get(c.seq, 0) < repeat)

    def _loc_of(self, cmd: Cmd) -> _Loc:
        return _Loc(cmd.x, cmd.y, cmd.alt, cmd.loiter_ccw, cmd.loiter_xtrack)

    def set_next_wp(self, loc: _Loc) -> None:
        """Make ``loc`` the target; previous waypoint per ArduPlane's cross-track rules."""
        cur = self._current_loc()
        if self.next_wp_crosstrack:
            self.prev_wp = self.next_wp.copy()
            self.crosstrack = True
        else:
            self.prev_wp = cur
            self.next_wp_crosstrack = True
            self.crosstrack = False
        self.next_wp = loc
        if _proportion(cur.x, cur.y, self.prev_wp, self.next_wp) >= 1.0 and (
                self.prev_wp.x != self.next_wp.x or self.prev_wp.y != self.next_wp.y):
            self._text("Resetting previous waypoint", MAV_SEVERITY_NOTICE)
            self.prev_wp = cur
        self.target_alt = loc.alt
        self.loiter_angle_reset()
        self._setup_turn_angle()

    def _setup_turn_angle(self) -> None:
        nxt = self._next_nav_cmd(self.current_seq + 1) if self._cmd is not None else None
        if nxt is None or self._cmd is None:
            self.next_turn_angle = 90.0
            return
        c = self._cmd
        next_course = compass_bearing_deg(nxt.x - c.x, nxt.y - c.y)
        course = compass_bearing_deg(self.next_wp.x - self.prev_wp.x, self.next_wp.y - self.prev_wp.y)
        self.next_turn_angle = wrap_180(next_course - course)

    def loiter_angle_reset(self) -> None:
        self.loiter_sum_cd = 0.0
        self.loiter_total_cd = 0.0

    def _loiter_angle_update(self) -> None:
        tb = self.l1.target_bearing_deg * 100.0
        reached = self.l1.reached_loiter_target
        if self.loiter_sum_cd == 0.0 and not reached:
            delta = 0.0
        elif self.loiter_sum_cd == 0.0:
            delta = 1.0
        else:
            delta = tb - self.loiter_old_bearing
        self.loiter_old_bearing = tb
        delta = (delta + 18000.0) % 36000.0 - 18000.0
        self.loiter_sum_cd += delta * self.loiter_direction

    def _set_loiter_direction(self, loc: _Loc) -> None:
        self.loiter_direction = -1 if loc.loiter_ccw else 1

    def _default_loiter_direction(self) -> None:
        self.loiter_direction = -1 if self.p("WP_LOITER_RAD", 80.0) < 0 else 1

    # --- mode changes ------------------------------------------------------------------------
    def set_mode(self, mode: int) -> bool:
        """Enter ``mode`` (ArduPlane custom_mode); False if the simulator does not know it."""
        if mode not in MODE_NAMES:
            return False
        old = self.mode
        if mode == old:
            return True  # ArduPlane ignores a change to the current mode
        if old == MODE_AUTO and mode != MODE_AUTO:
            self._mission_running = False
        self.mode = mode
        if old != mode:
            self.emit(SimEvent("mode", None, MODE_NAMES[mode], MAV_SEVERITY_INFO))
        self.fixed_roll = None
        self.climb_override = None
        self.loiter_start_time = None
        self.next_wp_crosstrack = False
        self.crosstrack = False
        cur = self._current_loc()
        if mode == MODE_AUTO:
            self.next_wp = cur.copy()
            self.prev_wp = cur.copy()
            self._start_or_resume()
        elif mode == MODE_RTL:
            self._do_rtl()
        elif mode == MODE_LOITER:
            self._default_loiter_direction()
            self.prev_wp = cur.copy()
            self.next_wp = cur.copy()
            self.target_alt = cur.alt
            self.loiter_angle_reset()
        elif mode == MODE_GUIDED:
            if self.guided_target is None:
                self.guided_target = cur.copy()
                self.guided_radius = None
            self._set_guided_wp()
        elif mode == MODE_TAKEOFF:
            self.takeoff_mode_loiter = None
            self.hold_course_deg = None
            self.target_alt = self.home_alt + self.p("TKOFF_ALT", 50.0)
        else:
            self.target_alt = cur.alt if not self.ac.on_ground else self.home_alt
        return True

    def _do_rtl(self) -> None:
        self.next_wp_crosstrack = False
        self.crosstrack = False
        self.prev_wp = self._current_loc()
        rtl_alt = self.p("RTL_ALTITUDE", 100.0)
        alt = self.ac.alt if rtl_alt < 0 else self.home_alt + rtl_alt
        self.next_wp = _Loc(0.0, 0.0, alt)
        self.target_alt = alt
        self._default_loiter_direction()
        self.loiter_angle_reset()
        self.loiter_start_time = None

    def set_guided_target(self, x: float, y: float, alt: float, radius: Optional[float]) -> None:
        """Store a GUIDED target (local m, AMSL m) and radius (m, signed; None = WP_LOITER_RAD)."""
        self.guided_target = _Loc(x, y, alt, loiter_ccw=(radius is not None and radius < 0))
        self.guided_radius = radius
        if self.mode == MODE_GUIDED:
            self._set_guided_wp()

    def _set_guided_wp(self) -> None:
        g = self.guided_target
        assert g is not None
        if self.p("WP_LOITER_RAD", 80.0) < 0 or g.loiter_ccw:
            self.loiter_direction = -1
        else:
            self.loiter_direction = 1
        self.prev_wp = self._current_loc()
        self.next_wp = g.copy()
        self.target_alt = g.alt
        self.crosstrack = False
        self.loiter_start_time = None
        self.loiter_angle_reset()
        self._setup_turn_angle()

    # --- mission -----------------------------------------------------------------------------
    def load(self, cmds: list[Cmd]) -> None:
        """Replace the mission. Like ArduPilot, a running nav command keeps flying its cached copy
        until it completes; the next ones are read from the new mission."""
        self.cmds = cmds
        self._mission_complete = False
        self._jumps_done.clear()
        running = self.mode == MODE_AUTO and self._mission_running and self._cmd is not None
        if not running:
            self._cmd = None
            if self.current_seq >= len(cmds) or self.current_seq == 0:
                new = 1 if len(cmds) > 1 else 0
                if new != self.current_seq:
                    self.current_seq = new
                    self.emit(SimEvent("current", new))

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item (0 means 1); starts it now when the mission is running."""
        if seq < 0 or seq >= len(self.cmds) or len(self.cmds) <= 1:
            return False
        seq = max(seq, 1)
        self._mission_complete = False
        if self.mode == MODE_AUTO and self._mission_running:
            self._start_at(seq)
        else:
            if seq != self.current_seq:
                self.current_seq = seq
                self.emit(SimEvent("current", seq))
            self._cmd = None
        return True

    def _start_or_resume(self) -> None:
        if len(self.cmds) <= 1:
            self._mission_running = False
            self._exit_mission("Aircraft in auto without a running mission")
            return
        start = self.current_seq
        if self._mission_complete or start <= 0 or start >= len(self.cmds):
            start = 1
            self._mission_complete = False
            self._jumps_done.clear()
        self._mission_running = True
        self._start_at(start)

    def _start_at(self, seq: int) -> None:
        """Run DO commands from ``seq`` until a nav command, and start it (or end the mission)."""
        i = seq
        hops = 0
        while i < len(self.cmds):
            c = self.cmds[i]
            if c.is_nav:
                if i != self.current_seq:
                    self.current_seq = i
                    self.emit(SimEvent("current", i))
                self._cmd = c
                self._start_command(c)
                return
            self._text(f"Mission: {c.seq} {_CMD_NAMES.get(c.id, str(c.id))}")
            if c.id == MAV_CMD_DO_JUMP:
                hops += 1
                if self._jump_allowed(c) and hops < 64:
                    self._jumps_done[c.seq] = self._jumps_done.get(c.seq, 0) + 1
                    i = max(int(c.p1), 1)
                    continue
            else:
                self._do_command(c)
            i += 1
        self._mission_complete = True
        self._mission_running = False
        self._cmd = None
        self._exit_mission("Mission complete, changing mode to RTL")

    def _exit_mission(self, text: str) -> None:
        if self.mode == MODE_AUTO:
            self.set_mode(MODE_RTL)
            self._text(text)

    def _do_command(self, c: Cmd) -> None:
        if c.id == MAV_CMD_DO_CHANGE_SPEED:
            speed = c.p2
            if speed == -2.0:
                self.new_airspeed = None
            elif self.p("AIRSPEED_MIN", 9.0) <= speed <= self.p("AIRSPEED_MAX", 30.0) and c.p1 in (0.0, 1.0):
                self.new_airspeed = speed
                self._text(f"Set airspeed {int(speed)} m/s")

    def _start_command(self, c: Cmd) -> None:
        self._text(f"Mission: {c.seq} {_CMD_NAMES.get(c.id, str(c.id))}")
        self.loiter_start_time = None
        self.loiter_time_start = None
        self.takeoff_complete = True
        self.l1.reached_loiter_target = False
        loc = self._loc_of(c)
        if not c.has_latlon and c.id != MAV_CMD_NAV_TAKEOFF:
            # "here": the current position, and the current altitude if the altitude is 0 too
            loc.x, loc.y = self.ac.x, self.ac.y
            if c.alt_raw == 0.0:
                loc.alt = self.ac.alt
        if c.id == MAV_CMD_NAV_TAKEOFF:
            self.prev_wp = self._current_loc()
            self.set_next_wp(loc)
            self.takeoff_alt_rel = c.alt - self.home_alt
            self.takeoff_complete = False
            self.hold_course_deg = None
        elif c.id == MAV_CMD_NAV_WAYPOINT:
            self.set_next_wp(loc)
        elif c.id == MAV_CMD_NAV_LAND:
            self.land_complete = False
            self.set_next_wp(loc)
        elif c.id == MAV_CMD_NAV_LOITER_UNLIM:
            self.set_next_wp(loc)
            self._set_loiter_direction(loc)
        elif c.id == MAV_CMD_NAV_LOITER_TURNS:
            self.set_next_wp(loc)
            self._set_loiter_direction(loc)
            turns = max(c.p1, 0.0) if math.isfinite(c.p1) else 0.0
            self.loiter_total_cd = turns * 36000.0
            self.condition_value = 1
        elif c.id == MAV_CMD_NAV_LOITER_TIME:
            self.set_next_wp(loc)
            self._set_loiter_direction(loc)
            self.loiter_time_max_s = max(c.p1, 0.0)
            self.condition_value = 1
        elif c.id == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.set_mode(MODE_RTL)
        else:
            self._text(f"Skipping invalid cmd #{c.id}", MAV_SEVERITY_WARNING)

    def _advance(self) -> None:
        c = self._cmd
        assert c is not None
        self.emit(SimEvent("reached", c.seq))
        self._cmd = None
        self._start_at(c.seq + 1)

    # --- per-cycle navigation ----------------------------------------------------------------
    def navigate(self, time_s: float) -> None:
        """One 10 Hz navigation cycle: update loiter bookkeeping, run the mode, set L1 demands."""
        self.time_s = time_s
        ac = self.ac
        self.wp_distance = math.hypot(self.next_wp.x - ac.x, self.next_wp.y - ac.y)
        self.wp_proportion = _proportion(ac.x, ac.y, self.prev_wp, self.next_wp)
        self._loiter_angle_update()
        self.fixed_roll = None
        self.wings_level = False
        self.climb_override = None
        self.target_eas = self.p("AIRSPEED_CRUISE", 22.0)
        mode = self.mode
        if not self.armed and ac.on_ground:
            self.lat_acc = 0.0
            self.wings_level = True
            return
        if mode == MODE_AUTO:
            if self.new_airspeed is not None:
                self.target_eas = self.new_airspeed
            self._navigate_auto()
        elif mode == MODE_RTL:
            r = self.p("RTL_RADIUS", 0.0)
            self.update_loiter(abs(r) if abs(r) > 1 else 0.0)
        elif mode == MODE_LOITER:
            self.update_loiter(0.0)
        elif mode == MODE_GUIDED:
            r = self.guided_radius
            self.update_loiter(abs(r) if r is not None and abs(r) > 1 else 0.0)
        elif mode == MODE_TAKEOFF:
            self._navigate_takeoff_mode()
        elif mode == MODE_CIRCLE:
            self.fixed_roll = math.radians(self.p("ROLL_LIMIT_DEG", 65.0)) / 3.0
        else:  # MANUAL / FBWA / STABILIZE / FBWB / CRUISE without a pilot: wings level
            self.wings_level = True
            self.l1.update_level_flight(ac.yaw)
        self.lat_acc = self.l1.lat_acc_dem

    def _l1_common(self) -> dict:
        ac = self.ac
        return dict(px=ac.x, py=ac.y, vx=ac.vx, vy=ac.vy, yaw=ac.yaw,
                    period_s=max(self.p("NAVL1_PERIOD", 15.0), 1.0), damping=self.p("NAVL1_DAMPING", 0.75))

    def update_waypoint(self, a: _Loc, b: _Loc) -> None:
        self.l1.update_waypoint(self.time_s, a.x, a.y, b.x, b.y, xtrack_i_gain=self.p("NAVL1_XTRACK_I", 0.02),
                                **self._l1_common())

    def update_loiter(self, radius: float) -> None:
        """ArduPlane's update_loiter: resolve the radius/direction, choose line or circle, and
        start the loiter timer once on the circle (or past the centre's finish line)."""
        if radius <= 1.0:
            wlr = self.p("WP_LOITER_RAD", 80.0)
            radius = LOITER_RADIUS_DEFAULT if abs(wlr) <= 1.0 else abs(wlr)
            if self.next_wp.loiter_ccw:
                self.loiter_direction = -1
            else:
                self.loiter_direction = -1 if wlr < 0 else 1
        self.loiter_radius = radius
        ac = self.ac
        if (self.loiter_start_time is None and self.mode in (MODE_AUTO, MODE_GUIDED) and self.crosstrack
                and math.hypot(self.next_wp.x - ac.x, self.next_wp.y - ac.y) > radius * 3.0):
            self.update_waypoint(self.prev_wp, self.next_wp)
        else:
            self.l1.update_loiter(self.time_s, self.next_wp.x, self.next_wp.y, radius, self.loiter_direction,
                                  eas2tas=ac.eas2tas, lim_bank_deg=self.p("NAVL1_LIM_BANK", 0.0),
                                  target_airspeed_eas=self.target_eas, **self._l1_common())
        if self.loiter_start_time is None and (self.l1.reached_loiter_target or self.wp_proportion > 1.0):
            self.loiter_start_time = self.time_s
            if self.mode == MODE_GUIDED:
                self.emit(SimEvent("reached", 0))

    def _navigate_auto(self) -> None:
        c = self._cmd
        if not self._mission_running or c is None:
            self.wings_level = True
            self.l1.update_level_flight(self.ac.yaw)
            return
        done = False
        if c.id == MAV_CMD_NAV_TAKEOFF:
            done = self._verify_takeoff()
        elif c.id == MAV_CMD_NAV_WAYPOINT:
            done = self._verify_nav_wp(c)
        elif c.id == MAV_CMD_NAV_LOITER_UNLIM:
            r = float(int(abs(c.p3))) if math.isfinite(c.p3) else 0.0  # stored as whole metres
            self.update_loiter(r if r > 1 else 0.0)
        elif c.id == MAV_CMD_NAV_LOITER_TURNS:
            done = self._verify_loiter_turns(c)
        elif c.id == MAV_CMD_NAV_LOITER_TIME:
            done = self._verify_loiter_time()
        elif c.id == MAV_CMD_NAV_LAND:
            done = self._verify_land(c)
        else:
            done = True
        if done and self.mode == MODE_AUTO and self._cmd is c:
            self._advance()

    def _climb_out(self) -> None:
        """Takeoff climb: full climb rate, holding the course of the ground roll (wings level on the ground)."""
        ac = self.ac
        self.climb_override = self.p("TECS_CLMB_MAX", 5.0)
        if self.hold_course_deg is None and ac.groundspeed > 5.0:
            self.hold_course_deg = compass_bearing_deg(ac.vx, ac.vy)
        if self.hold_course_deg is not None:
            self.l1.update_heading_hold(self.hold_course_deg, ac.vx, ac.vy, ac.yaw,
                                        max(self.p("NAVL1_PERIOD", 15.0), 1.0))
        else:
            self.l1.update_level_flight(ac.yaw)
        if ac.on_ground:
            self.wings_level = True

    def _verify_takeoff(self) -> bool:
        ac = self.ac
        self._climb_out()
        rel = ac.alt - self.home_alt
        if rel > self.takeoff_alt_rel:
            self._text(f"Takeoff complete at {rel:.2f}m")
            self.hold_course_deg = None
            self.takeoff_complete = True
            cur = self._current_loc()
            self.next_wp = cur.copy()
            self.prev_wp = cur.copy()
            self.next_wp_crosstrack = False
            self.climb_override = None
            return True
        return False

    def _verify_nav_wp(self, c: Cmd) -> bool:
        ac = self.ac
        acceptance = int(c.p2) if math.isfinite(c.p2) and c.p2 > 0 else 0
        acceptance = min(acceptance, 255)
        passby = int(c.p3) if math.isfinite(c.p3) and c.p3 > 0 else 0
        passby = min(passby, 255)
        target = self.next_wp
        if passby > 0:
            dx, dy = target.x - self.prev_wp.x, target.y - self.prev_wp.y
            d = math.hypot(dx, dy)
            if d > 0:
                target = target.copy()
                target.x += dx / d * passby
                target.y += dy / d * passby
        if self.crosstrack:
            self.update_waypoint(self.prev_wp, target)
        else:
            self.update_waypoint(self._current_loc(), target)
        wmr = self.p("WP_MAX_RADIUS", 0.0)
        if wmr > 0 and self.wp_distance > wmr:
            # not close enough yet: keep going round until within WP_MAX_RADIUS
            if _proportion(ac.x, ac.y, self.prev_wp, target) >= 1.0 and passby == 0:
                self.prev_wp = self._current_loc()
            return False
        if acceptance > 0:
            acc_m = float(acceptance)
        elif passby == 0:
            acc_m = self.l1.turn_distance(self.p("WP_RADIUS", 50.0), ac.eas2tas, self.next_turn_angle)
        else:
            acc_m = 0.0
        dist = math.hypot(target.x - ac.x, target.y - ac.y)
        idx = c.seq
        if dist <= acc_m:
            self._text(f"Reached waypoint #{idx} dist {int(dist)}m")
            return True
        if _proportion(ac.x, ac.y, self.prev_wp, target) >= 1.0:
            self._text(f"Passed waypoint #{idx} dist {int(dist)}m")
            return True
        return False

    def _verify_loiter_turns(self, c: Cmd) -> bool:
        r = stored_loiter_radius(c.p3)
        self.update_loiter(r)
        result = False
        if not self.l1.reached_loiter_target:
            result = False
        elif self.condition_value != 0:
            if self.loiter_sum_cd > self.loiter_total_cd and self.loiter_sum_cd > 1:
                self.condition_value = 0
                result = self._verify_loiter_heading(True)
        else:
            result = self._verify_loiter_heading(False)
        if result:
            self._text("Loiter orbits complete")
        return result

    def _verify_loiter_time(self) -> bool:
        self.update_loiter(0.0)
        result = False
        if self.loiter_time_start is None:
            if self.l1.reached_loiter_target and self.loiter_sum_cd > 1:
                self.loiter_time_start = self.time_s
        elif self.condition_value != 0:
            if self.time_s - self.loiter_time_start > self.loiter_time_max_s:
                self.condition_value = 0
                result = self._verify_loiter_heading(True)
        else:
            result = self._verify_loiter_heading(False)
        if result:
            self._text("Loiter time complete")
        return result

    def _verify_loiter_heading(self, init: bool) -> bool:
        nxt = self._next_nav_cmd(self.current_seq + 1)
        if nxt is None:
            return True
        if init:
            self.loiter_sum_cd = 0.0
        rule = loiter_exit_rule(self.params)
        if rule == LOITER_EXIT_MASTER:
            lined_up = self._lined_up_master(nxt)
        elif rule == LOITER_EXIT_45:
            lined_up = self._lined_up_45(nxt)
        else:
            lined_up = self._lined_up_old(nxt)
        return lined_up

    def _heading_within(self, bearing_deg: float, heading_deg: float, margin_deg: float = 10.0) -> bool:
        """ArduPlane's isHeadingLinedUp_cd: within the margin, widened by 10 deg per full lap; with
        loiter_xtrack the next leg then starts here."""
        expanded = 10.0 * int(abs(self.loiter_sum_cd) // 36000)
        if abs(wrap_180(bearing_deg - heading_deg)) <= margin_deg + expanded:
            if self.next_wp.loiter_xtrack:
                self.next_wp = self._current_loc()
            return True
        return False

    def _lined_up_old(self, nxt: Cmd) -> bool:
        """Releases before 4.5: leave at once for a next item within 1.05 WP_LOITER_RAD of the
        centre, else compare the ground course with the bearing from the aircraft."""
        centre = self.next_wp
        wlr = abs(self.p("WP_LOITER_RAD", 80.0))
        if math.hypot(nxt.x - centre.x, nxt.y - centre.y) < wlr * 1.05:
            return True
        ac = self.ac
        return self._heading_within(compass_bearing_deg(nxt.x - ac.x, nxt.y - ac.y),
                                    compass_bearing_deg(ac.vx, ac.vy))

    def _lined_up_45(self, nxt: Cmd) -> bool:
        """4.5-era rule: thresholds on the loiter's own (commanded) radius: inside 0.99 R leave at
        once, inside 1.05 R a 20 deg margin; ground course vs bearing from the aircraft."""
        centre = self.next_wp
        d = math.hypot(nxt.x - centre.x, nxt.y - centre.y)
        r = abs(self.loiter_radius)
        if d < 0.99 * r:
            return True
        ac = self.ac
        bearing = compass_bearing_deg(nxt.x - ac.x, nxt.y - ac.y)
        return self._heading_within(bearing, compass_bearing_deg(ac.vx, ac.vy),
                                    20.0 if d < 1.05 * r else 10.0)

    def _lined_up_master(self, nxt: Cmd) -> bool:
        """Master (ArduPilot PR #26102): the aircraft projected onto the circle the L1 loop steers
        to (its corrected radius); the tangent there against the bearing from that projected point
        to the next item, or, for an item inside the circle, the tangent where the circle meets
        it advanced by the angle of a chord as long as the item is deep inside."""
        ac = self.ac
        centre = self.next_wp
        nav_r = L1Controller.loiter_radius(abs(self.loiter_radius), ac.eas2tas, self.p("NAVL1_LIM_BANK", 0.0),
                                           self.target_eas)
        if nav_r <= 0.0:
            return True
        tx, ty = nxt.x - centre.x, nxt.y - centre.y
        t_dist = math.hypot(tx, ty)
        if t_dist <= 0.0:
            return True
        ax, ay = ac.x - centre.x, ac.y - centre.y
        a_dist = math.hypot(ax, ay)
        px, py = (ax / a_dist * nav_r, ay / a_dist * nav_r) if a_dist > 0.0 else (0.0, 0.0)
        direction = self.loiter_direction
        if t_dist >= nav_r:
            target_bearing = compass_bearing_deg(tx - px, ty - py)
        else:
            chord = nav_r - t_dist
            seg = math.degrees(2.0 * math.asin(min(1.0, chord / (2.0 * nav_r))))
            target_bearing = compass_bearing_deg(tx, ty) + (90.0 - seg) * direction
        tangent = compass_bearing_deg(px, py) + 90.0 * direction
        return self._heading_within(target_bearing, tangent)

    def _verify_land(self, c: Cmd) -> bool:
        """Simplified landing: fly to the point, then descend straight ahead and stop on the ground."""
        ac = self.ac
        if not self.land_complete:
            self.update_waypoint(self.prev_wp if self.crosstrack else self._current_loc(), self.next_wp)
            if _proportion(ac.x, ac.y, self.prev_wp, self.next_wp) >= 1.0 or self.wp_distance < 5.0:
                self.land_complete = True
                self._text("Flare", MAV_SEVERITY_INFO)
            return False
        self.wings_level = True
        self.l1.update_level_flight(ac.yaw)
        self.target_alt = self.home_alt - 10.0
        self.climb_override = -min(self.p("TECS_SINK_MAX", 5.0), 2.0)
        return False

    def _navigate_takeoff_mode(self) -> None:
        ac = self.ac
        tk_alt = self.home_alt + self.p("TKOFF_ALT", 50.0)
        if self.takeoff_mode_loiter is None:
            if ac.alt >= tk_alt - 1.0 and not ac.on_ground:
                d = self.p("TKOFF_DIST", 200.0)
                self.takeoff_mode_loiter = _Loc(ac.x + d * math.cos(ac.yaw), ac.y + d * math.sin(ac.yaw), tk_alt)
                self.next_wp = self.takeoff_mode_loiter.copy()
                self.prev_wp = self._current_loc()
                self.target_alt = tk_alt
                self._default_loiter_direction()
                self._text(f"Takeoff complete at {ac.alt - self.home_alt:.2f}m")
            else:
                self.target_alt = tk_alt
                self._climb_out()
                return
        self.update_loiter(0.0)
