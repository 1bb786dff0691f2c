"""DubinsPath + target circle -> mission items, for the ``arcs`` and ``waypoints`` encodings.

Local frame (the sensor's azimuthal-equidistant frame): x east, y north, metres. Altitudes of
mission items are metres above home (``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``, 6). Loiter radii are
signed as MAVLink has them: positive = clockwise seen from above, negative = counter-clockwise.
No item carries NaN: unused params are 0 (ArduPilot rejects NaN in NAV_LOITER_TURNS).

Encodings (``docs/encodings.md`` has the reasoning):

``arcs`` (ArduPilot only; the ArduPilot default)
    Each turn of the path is a ``NAV_LOITER_TURNS`` with 0 turns around the arc's centre, radius
    commanded so that the *flown* radius is the planned turn radius (by the loiter model),
    direction from the turn (R = clockwise = positive), param4 = 1 so the leg after it is tracked
    from where the aircraft leaves the circle. A straight is a ``NAV_WAYPOINT`` at its end.

    How ArduPlane leaves a 0-turn LOITER_TURNS (ArduPlane/commands_logic.cpp
    ``verify_loiter_turns``, mode_loiter.cpp ``isHeadingLinedUp``): only once its L1 loop is on
    the circle (``reached_loiter_target``) and has swept a sliver of angle, and then when it heads
    within 10 deg of the *next nav item*. Master (ArduPilot PR #26102, 2024; the embedded
    simulator's default) measures that heading at the aircraft's position projected onto the
    circle it steers to (commanded x EAS2TAS^2, the loiter model's ``nav_radius``) as that circle's
    tangent, against the bearing from the projected point; older releases use the aircraft's own
    position and ground course, and leave at once when the next item lies within 1.05
    WP_LOITER_RAD (4.5: 0.99 x the loiter's radius) of the centre. One layout serves both:

    * every exit target lies ``EXIT_TARGET_DISTANCE_M`` (200 m) or more ahead of the arc's end on
      the tangent there: far outside any WP_LOITER_RAD, and far enough that the gap between the
      flown and the nav circle moves the exit by only a few degrees;
    * arc followed by a straight: the straight's end waypoint is the target; for a straight
      shorter than 200 m it is pushed ahead along the straight and its acceptance radius (param2)
      reaches back to the real end, and is moved sideways towards the arc's centre by up to the
      flown/nav radius gap (``STRAIGHT_SHIFT_K``) so that master's projected bearing does not
      exit 5-8 deg earlier still. The exit comes up to the 10 deg tolerance early; the leg from
      the exit point cuts the corner by about a metre;
    * arc followed by another arc (CC and CCC junctions) or ending the path: an *exit marker*
      ``NAV_WAYPOINT`` 200 m ahead on the tangent (between the flown and the nav circle), turned
      10 deg further round the turn so the 10 deg test fires at the arc's end; its acceptance
      radius covers the distance back, so it completes at once and the next loiter (or the
      target) starts at the junction. Before a turn reversal the marker is turned
      ``REVERSAL_LEAD_DEG`` less far round: the loiter is left early for the bank reversal; so is
      a last arc that turns against the target circle (``FINAL_REVERSAL_LEAD_DEG``: on ArduPlane
      SITL the late reversal swung 10-15 m outside the circle and made the capture 5-6 s late);
    * a first arc shorter than ``MIN_FIRST_LOITER_SWEEP_DEG`` followed by a straight is a
      ``NAV_WAYPOINT`` at its end (the chord), not a loiter (a few degrees' entry error would
      cost a whole extra circle).

    Straight ends hand over to the next loiter half a second of flight before the junction
    (param2): ArduPlane's automatic acceptance, ``min(WP_RADIUS, L1)`` scaled by the turn (50-80 m
    before a 90 deg turn to the next loiter's centre), can start a loiter more than 3 commanded
    radii from its centre, and then ArduPlane flies towards the centre first
    (``Plane::update_loiter_update_nav``); in the embedded simulator the lead also halves the
    overshoot into each turn.

``waypoints`` (any autopilot; the PX4 default)
    The path sampled into ``NAV_WAYPOINT`` (see :mod:`loiterpath.mission.sampling`), param2 0
    (the autopilot's own acceptance), the last at the arrival point.

For both, a waypoint at the path's start can come first when the first item is a
``NAV_WAYPOINT`` (a leg tracked as a line), so that the first leg does not run from an earlier
mission's target (``START_ACCEPT_M``; ``start_waypoint``: always for a mission started in AUTO,
by default only before a first straight).

Then, for both: the target loiter at the sensor (ArduPilot ``NAV_LOITER_TURNS``: param1 turns,
param3 signed commanded radius; PX4 ``NAV_LOITER_TIME``: param1 seconds), then
``NAV_LOITER_UNLIM`` at the same centre and signed radius, or ``NAV_RETURN_TO_LAUNCH`` when
``after == "rtl"``. ArduPilot missions start with a home placeholder at seq 0; PX4 missions have
none, and PX4 rejects ``NAV_LOITER_TURNS``, so it gets ``NAV_LOITER_TIME`` and cannot have arcs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..dubins.path import DubinsPath
from ..errors import InputError
from ..geo import LocalFrame
from .items import (
    AUTOPILOTS, MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    Mission, MissionItem,
)
from .quantize import quantize_acceptance_radius, quantize_loiter_turns
from .sampling import Sampling

ENCODINGS = ("arcs", "waypoints")
#: The encoding that flies closest to the plan, per autopilot (docs/encodings.md): on ArduPlane
#: SITL ``arcs`` tracked six routes within 2-8 m RMS where 25 m waypoints missed by 9-34 m (its L1
#: loop steers along the current leg and cannot follow short legs round tight turns, but its loiter
#: controller follows a circle); PX4 has no 0-turn LOITER_TURNS, so it gets ``waypoints``. Paths
#: that reverse their turn (RL/LR) keep ``arcs``, left early before the reversal
#: (``REVERSAL_LEAD_DEG``; docs/encodings.md).
DEFAULT_ENCODING = {"ardupilot": "arcs", "px4": "waypoints"}
AFTER = ("loiter", "rtl")
#: ArduPlane's loiter-exit heading tolerance on the first circle (deg).
EXIT_LEAD_DEG = 10.0
#: Distance (m) ahead of an arc's end at which its exit target is placed: far enough from the
#: arc's centre for every ArduPlane exit test (older ones exit at once for a next item within
#: 1.05 WP_LOITER_RAD of the centre) and to make the flown/nav radius mismatch a few degrees;
#: its acceptance radius (at most 255 m) must still reach back to the arc's end.
EXIT_TARGET_DISTANCE_M = 200.0
#: Extra acceptance (m) of an exit marker beyond its distance from the arc's end.
EXIT_MARKER_MARGIN_M = 15.0
#: A straight's end hands over to the next arc loiter within this many commanded radii of its
#: centre (ArduPlane flies to the centre first beyond 3).
STRAIGHT_END_RADII = 2.7
#: Lead (s of flight) with which a straight's end hands over to the next loiter, to roll in.
STRAIGHT_END_LEAD_S = 0.5
#: Arcs sweeping less than this (deg) are flown as a waypoint corner, not a loiter: ArduPlane
#: only tests the exit once its L1 loop is on the circle, which can come after a short arc's end.
MIN_LOITER_SWEEP_DEG = 0.5
#: The same for the path's first arc when a straight follows it, which the aircraft enters from
#: wherever it really is: a few degrees off the planned heading (a normal prediction error) the L1
#: loop reports the loiter captured only after a short arc's exit heading has passed, and it flies
#: a whole extra circle (+15 s at 52 m turns). Measured in the simulator (52 m turns, entered 4-8
#: deg off): 14-60 deg first arcs cost the circle, 76 deg ones did not. Shorter first arcs fly as
#: a waypoint at the arc's end (the chord; param2 1 m, the best of 0-30 m), which costs transit
#: cross-track as the arc grows (calm air, on-plan start: 1.7 m RMS at 14 deg, 3.4 at 29, 4.0 at 37,
#: 4.8 at 45; about 1 m more entered 6 deg off; a loiter flies 1.6-2.4 m on plan, 25-30 m with the
#: extra circle; a 28 deg corner on an RSR route peaked at 10.2 m against 6.6 m as a loiter), hence
#: 25 deg, where the corner stays within the arcs encoding's 10 m: first arcs of 25-70 deg still
#: risk the extra circle when entered a few degrees off.
MIN_FIRST_LOITER_SWEEP_DEG = 25.0

#: A straight at least this long after an arc gets an *anchor*: a waypoint on it
#: EXIT_TARGET_DISTANCE_M past the arc's end, the arc's exit target instead of the straight's far
#: end. ArduPlane tracks the leg after a loiter from where it left it (param4 = 1), so an arc flown
#: wide puts the whole straight off parallel until its end: on ArduPlane SITL in 8 m/s, a 136 deg
#: first arc at the 65 deg roll limit left 36 m out, and the 1,043 m straight after it converged
#: linearly (21 m RMS). With the anchor the leg from the exit ends 200 m on, and the rest is the
#: planned line from the anchor.
ANCHOR_MIN_STRAIGHT_M = 2.0 * EXIT_TARGET_DISTANCE_M
#: The anchor is accepted this far (m) before it: an aircraft off the line then turns onto the
#: planned line half-way instead of reaching the anchor at an angle and overshooting (15 m).
ANCHOR_ACCEPT_M = 0.5 * EXIT_TARGET_DISTANCE_M

#: Acceptance radius (m) of the path-start waypoint (0: the autopilot's own). ArduPlane tracks a
#: waypoint leg from the previous waypoint, and for the first leg of a mission started while the
#: aircraft is already in AUTO that is the old mission's target (e.g. a hold loiter's centre,
#: ~100 m off the path: the demo once flew 101 m off its 1,300 m first straight). A waypoint at the
#: path's start makes the first real leg start there. ArduPlane's own acceptance scales with the
#: turn at the waypoint: coming from an old target far off the line it completes at once, coming
#: along the line the aircraft passes it. Not wanted when the autopilot takes the aircraft's own
#: position instead (entering AUTO from another mode): the aircraft rolls out of its current turn
#: to reach the start (transit RMS 4.1 -> 6.2 m on a 6 s route out of a hold).
START_ACCEPT_M = 0.0

#: Before a turn reversal (an arc followed by an arc the other way) the exit marker is turned this
#: much less far round, so that the loiter is left that much early: the bank takes about a second
#: to reverse (roll lag and rate limit), during which the aircraft keeps turning the old way and
#: overshoots the junction into the next circle's capture. Measured in the simulator on three
#: RL paths at 52 m turns (calm air): 0 deg 10-67 m RMS (one flew an extra circle), 8-12 deg
#: 3.1-3.6 m RMS, 15-20 deg 3.9-5.0 m; 10 deg is about 0.4 s of flight at 23.5 m/s.
REVERSAL_LEAD_DEG = 10.0
#: The same lead for a last arc that turns against the target circle (the bank reverses into it).
FINAL_REVERSAL_LEAD_DEG = 10.0
#: A straight's end pushed ahead (a straight shorter than EXIT_TARGET_DISTANCE_M after an arc) is
#: moved towards the arc's side by this fraction of (flown - nav radius) x push / 200 m: ArduPlane
#: master measures the exit bearing from the aircraft projected onto the nav circle, inside the
#: flown one, which on the straight's own line would exit atan(gap / 200 m) (5-8 deg) early.
#: Measured (simulator, LSL/RSL paths with 48-80 m straights): 6.3-6.5 m RMS unshifted, 3.8 m at 1.
STRAIGHT_SHIFT_K = 1.0

# roles recorded per item (Plan.extra["item_roles"])
ROLE_HOME, ROLE_ARC, ROLE_EXIT, ROLE_STRAIGHT, ROLE_WAYPOINT = "home", "arc", "arc-exit", "straight-end", "waypoint"
ROLE_CORNER = "arc-corner"  # a short first arc flown as a waypoint at its end
ROLE_ANCHOR = "straight-anchor"  # a waypoint on a long straight, EXIT_TARGET_DISTANCE_M after its arc
ROLE_START = "path-start"  # the path's start, before a first leg that is tracked as a line
ROLE_TARGET, ROLE_HOLD, ROLE_RTL = "target-loiter", "hold-loiter", "rtl"


def default_encoding(autopilot: str) -> str:
    """The encoding used when none is asked for: ``arcs`` on ArduPilot, ``waypoints`` on PX4."""
    if autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {autopilot!r}")
    return DEFAULT_ENCODING[autopilot]


def check_encoding(encoding: Optional[str], autopilot: str) -> str:
    """Validate ``encoding`` for ``autopilot`` (None -> the default); InputError naming it."""
    if encoding is None:
        return default_encoding(autopilot)
    if encoding not in ENCODINGS:
        raise InputError(f"encoding must be one of {', '.join(ENCODINGS)}, got {encoding!r}")
    if encoding == "arcs" and autopilot == "px4":
        raise InputError("encoding: 'arcs' needs ArduPilot's 0-turn NAV_LOITER_TURNS, which PX4 rejects; "
                         "use 'waypoints' for PX4")
    return encoding


@dataclass(frozen=True)
class Target:
    """The loiter at the sensor: local centre (m), commanded |radius| (m), direction, turns, time."""

    center_xy: tuple[float, float]
    commanded_radius_m: float
    direction: str
    turns: float
    alt_m: float
    after: str = "loiter"
    loiter_time_s: float = 0.0  # PX4 NAV_LOITER_TIME seconds

    @property
    def signed_radius_m(self) -> float:
        return self.commanded_radius_m if self.direction == "cw" else -self.commanded_radius_m


@dataclass(frozen=True)
class Encoded:
    """An encoded mission plus the pieces the Plan records.

    ``waypoints_local`` (n, 3): x, y (m, local) and altitude (m above home) of the path points the
    mission steers through (sampled waypoints, or the path's junctions for ``arcs``), the last the
    arrival point. ``roles`` names each item's part (home, arc, arc-exit, straight-end, ...).
    """

    mission: Mission
    waypoints_local: np.ndarray
    roles: tuple[str, ...]
    arc_commanded_radius_m: Optional[float] = None
    notes: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)


class _Rows:
    """Collects items with local positions; converts them to lat/lon in one vectorised call."""

    def __init__(self) -> None:
        self.cmd: list[tuple] = []
        self.x: list[float] = []
        self.y: list[float] = []
        self.roles: list[str] = []

    def add(self, role: str, command: int, x: float, y: float, alt: float,
            p1: float = 0.0, p2: float = 0.0, p3: float = 0.0, p4: float = 0.0) -> None:
        self.cmd.append((command, float(p1), float(p2), float(p3), float(p4), float(alt)))
        self.x.append(float(x))
        self.y.append(float(y))
        self.roles.append(role)

    def add_first(self, role: str, command: int, x: float, y: float, alt: float, p2: float = 0.0) -> None:
        """Put an item before all others (params 1, 3, 4 zero)."""
        self.cmd.insert(0, (command, 0.0, float(p2), 0.0, 0.0, float(alt)))
        self.x.insert(0, float(x))
        self.y.insert(0, float(y))
        self.roles.insert(0, role)

    def items(self, frame: LocalFrame) -> list[MissionItem]:
        if not self.cmd:
            return []
        lat, lon = frame.to_geodetic(np.asarray(self.x), np.asarray(self.y))
        lat = np.atleast_1d(lat)
        lon = np.atleast_1d(lon)
        out = []
        for (command, p1, p2, p3, p4, alt), la, lo, role in zip(self.cmd, lat, lon, self.roles):
            if role == ROLE_RTL:
                la = lo = 0.0
                alt = 0.0
            out.append(MissionItem(command=command, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, param1=p1,
                                   param2=p2, param3=p3, param4=p4, lat_deg=float(la), lon_deg=float(lo),
                                   alt_m=float(alt)))
        return out


def _arc_sign(kind: str) -> float:
    return 1.0 if kind == "R" else -1.0  # R turns clockwise: positive radius


def straight_end_acceptance_m(lead_m: float, arc_commanded_radius_m: float, turn_radius_m: float) -> float:
    """param2 of a straight's end waypoint before an arc loiter: ``lead_m``, capped so the aircraft
    is still well within 3 commanded radii of the next arc's centre when the loiter starts
    (beyond that ArduPlane first flies towards the centre). 0 leaves ArduPlane's automatic value.
    """
    if lead_m <= 0.0:
        return 0.0
    cap = math.sqrt(max((STRAIGHT_END_RADII * arc_commanded_radius_m) ** 2 - turn_radius_m ** 2, 1.0))
    return max(1.0, float(int(min(lead_m, cap, 255.0))))


def arcs_rows(path: DubinsPath, alt_at, *, arc_commanded_radius_m: float, arc_nav_radius_m: float,
              autopilot: str = "ardupilot", lead_m: float = 0.0,
              final_turn: Optional[str] = None) -> tuple[_Rows, np.ndarray]:
    """Items of the ``arcs`` encoding for ``path`` (no home, no target) and the junction points.

    ``alt_at(s)`` gives the altitude (m above home) at arc length ``s``; the commanded radius is
    put in each loiter, the nav radius places the exit markers. ``lead_m`` (m) is the acceptance
    radius of straight ends (see :func:`straight_end_acceptance_m`; 0 = ArduPlane's automatic).
    ``final_turn`` ("R" for a clockwise target circle, "L" counter-clockwise, None unknown): a last
    arc turning the other way is left ``FINAL_REVERSAL_LEAD_DEG`` early, for the bank reversal.
    Returns the rows and an (n, 3) array of junction x, y, altitude after the start.
    """
    rows = _Rows()
    rho = path.turn_radius
    segs = path.segments
    poses = path.junctions
    centres = path.arc_centers()
    bounds = np.concatenate([[0.0], np.cumsum([s.length for s in segs])])
    min_sweep = math.radians(MIN_LOITER_SWEEP_DEG)
    lead = math.radians(EXIT_LEAD_DEG)
    reach = EXIT_TARGET_DISTANCE_M
    mid = 0.5 * (rho + arc_nav_radius_m)  # between the flown and the nav circle
    min_first = math.radians(MIN_FIRST_LOITER_SWEEP_DEG)
    corner_first = len(segs) > 1 and segs[1].kind == "S"  # a short first arc then flies as a corner
    loiter_kinds = [s.kind != "S" and s.length / rho >= (min_first if i == 0 and corner_first else min_sweep)
                    for i, s in enumerate(segs)]
    for i, seg in enumerate(segs):
        s_end = float(bounds[i + 1])
        x1, y1, th1 = poses[i + 1]
        alt = float(alt_at(s_end))
        last = i == len(segs) - 1
        if i == 0 and seg.kind != "S" and not loiter_kinds[0] and corner_first and seg.length / rho > min_sweep:
            # a short first arc before a straight: a waypoint at its end (accepted as the aircraft
            # crosses it, 1 m), the chord of the arc, then the straight's end
            rows.add(ROLE_CORNER, MAV_CMD_NAV_WAYPOINT, x1, y1, alt,
                     p2=quantize_acceptance_radius(1.0, autopilot))
            continue
        if not loiter_kinds[i]:
            # a straight (or an arc too short to be a loiter): a waypoint where it ends, unless a
            # straight follows. It is put on the line ahead, far enough from the previous arc's
            # centre for any exit test, and accepted (param2) as the aircraft reaches the end.
            after_arc = i > 0 and loiter_kinds[i - 1] and seg.kind == "S"
            if after_arc and seg.length >= ANCHOR_MIN_STRAIGHT_M:
                # the arc's exit target on the planned line, so the rest is tracked along it
                ax, ay = poses[i][0] + reach * math.cos(th1), poses[i][1] + reach * math.sin(th1)
                rows.add(ROLE_ANCHOR, MAV_CMD_NAV_WAYPOINT, ax, ay, float(alt_at(float(bounds[i]) + reach)),
                         p2=quantize_acceptance_radius(ANCHOR_ACCEPT_M, autopilot))
            if last or loiter_kinds[i + 1] or segs[i + 1].kind != "S":
                ext = max(0.0, reach - seg.length)
                hand_over = lead_m if last else straight_end_acceptance_m(lead_m, arc_commanded_radius_m, rho)
                accept = quantize_acceptance_radius(min(255.0, math.ceil(ext + hand_over)) if ext + hand_over > 0
                                                    else 0.0, autopilot)
                sx, sy = x1 + ext * math.cos(th1), y1 + ext * math.sin(th1)
                if ext > 0.0 and i > 0 and loiter_kinds[i - 1] and seg.kind == "S":
                    k = -_arc_sign(segs[i - 1].kind)  # +1: the previous arc's centre is to the left
                    shift = STRAIGHT_SHIFT_K * (rho - arc_nav_radius_m) * ext / reach
                    sx += shift * k * -math.sin(th1)
                    sy += shift * k * math.cos(th1)
                rows.add(ROLE_STRAIGHT, MAV_CMD_NAV_WAYPOINT, sx, sy, alt, p2=accept)
            continue
        cx, cy = centres[i]
        sign = _arc_sign(seg.kind)
        rows.add(ROLE_ARC, MAV_CMD_NAV_LOITER_TURNS, cx, cy, alt, p1=0.0,
                 p3=sign * arc_commanded_radius_m, p4=1.0)
        if not last and not loiter_kinds[i + 1] and segs[i + 1].kind == "S":
            continue  # the straight's end waypoint is the exit target
        # exit marker: far ahead on the tangent at the arc's end (between the flown and the nav
        # circle), turned by the exit tolerance further round the turn, accepted at once
        ux, uy = (x1 - cx) / rho, (y1 - cy) / rho
        reverses = not last and segs[i + 1].kind not in ("S", seg.kind) and loiter_kinds[i + 1]
        early = math.radians(REVERSAL_LEAD_DEG) if reverses else 0.0
        if last and final_turn is not None and final_turn != seg.kind:
            early = math.radians(FINAL_REVERSAL_LEAD_DEG)
        th_m = th1 - sign * (lead - early)  # R (cw) turns to smaller math headings
        mx = cx + mid * ux + reach * math.cos(th_m)
        my = cy + mid * uy + reach * math.sin(th_m)
        gap = math.hypot(mx - x1, my - y1)
        accept = quantize_acceptance_radius(min(255.0, math.ceil(gap + EXIT_MARKER_MARGIN_M + early * rho)),
                                            autopilot)
        rows.add(ROLE_EXIT, MAV_CMD_NAV_WAYPOINT, mx, my, alt, p2=accept)
    s_j = bounds[1:] if len(segs) else np.array([0.0])
    xy_j = np.asarray(poses[1:] if len(segs) else poses[:1])[:, :2]
    alts = np.asarray(alt_at(np.asarray(s_j, dtype=float)), dtype=float)
    pts = np.column_stack([xy_j, alts if alts.shape == s_j.shape else np.full(s_j.shape, float(alts))])
    return rows, pts


def waypoints_rows(sampling: Sampling) -> tuple[_Rows, np.ndarray]:
    """Items of the ``waypoints`` encoding: one NAV_WAYPOINT per sampled point (param2 0 = auto)."""
    rows = _Rows()
    for (x, y), alt in zip(sampling.xy_m, sampling.alt_m):
        rows.add(ROLE_WAYPOINT, MAV_CMD_NAV_WAYPOINT, x, y, alt)
    pts = np.column_stack([sampling.xy_m, sampling.alt_m])
    return rows, pts


def target_rows(rows: _Rows, target: Target, autopilot: str) -> None:
    """Append the loiter at the sensor and what follows it (LOITER_UNLIM or RTL)."""
    cx, cy = target.center_xy
    r = target.signed_radius_m
    if autopilot == "ardupilot":
        turns = quantize_loiter_turns(target.turns, autopilot)
        rows.add(ROLE_TARGET, MAV_CMD_NAV_LOITER_TURNS, cx, cy, target.alt_m, p1=turns, p3=r, p4=0.0)
    else:
        rows.add(ROLE_TARGET, MAV_CMD_NAV_LOITER_TIME, cx, cy, target.alt_m,
                 p1=float(target.loiter_time_s), p3=r, p4=0.0)
    if target.after == "rtl":
        rows.add(ROLE_RTL, MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0)
    else:
        rows.add(ROLE_HOLD, MAV_CMD_NAV_LOITER_UNLIM, cx, cy, target.alt_m, p3=r)


def home_item(home: Sequence[float]) -> MissionItem:
    """ArduPilot's seq-0 placeholder: a NAV_WAYPOINT at home (lat, lon deg; alt m AMSL, frame 0)."""
    lat, lon, alt = (float(v) for v in home)
    return MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=MAV_FRAME_GLOBAL, lat_deg=lat, lon_deg=lon,
                       alt_m=alt, current=True)


def encode(path: DubinsPath, frame: LocalFrame, target: Target, *, encoding: str, autopilot: str,
           alt_at, home: Sequence[float], sampling: Optional[Sampling] = None,
           arc_commanded_radius_m: Optional[float] = None, arc_nav_radius_m: Optional[float] = None,
           groundspeed_ms: float = 0.0, start_waypoint: Optional[bool] = None) -> Encoded:
    """Build the whole mission for ``path`` and ``target`` in ``encoding`` for ``autopilot``.

    ``alt_at(s)``: altitude (m above home) at arc length ``s`` (m); ``home``: (lat, lon, alt AMSL)
    for ArduPilot's placeholder. ``sampling`` is required for ``waypoints``; the arc radii for
    ``arcs`` (commanded |radius| put in the items and the nav radius ArduPlane steers to, m);
    ``groundspeed_ms`` sets the straight ends' hand-over lead (``STRAIGHT_END_LEAD_S`` of flight;
    0 leaves ArduPlane's automatic acceptance). ``start_waypoint``: put a waypoint at the path's
    start before a first waypoint leg (True: for a mission started while already in AUTO; False:
    never; None: only before a first straight, the long leg an old target would skew most).
    """
    encoding = check_encoding(encoding, autopilot)
    if encoding == "arcs":
        if arc_commanded_radius_m is None or arc_nav_radius_m is None:
            raise InputError("the arcs encoding needs the arcs' commanded and nav radii")
        rows, pts = arcs_rows(path, alt_at, arc_commanded_radius_m=arc_commanded_radius_m,
                              arc_nav_radius_m=arc_nav_radius_m, autopilot=autopilot,
                              lead_m=STRAIGHT_END_LEAD_S * float(groundspeed_ms),
                              final_turn="R" if target.direction == "cw" else "L")
    else:
        if sampling is None:
            raise InputError("the waypoints encoding needs a sampling of the path")
        rows, pts = waypoints_rows(sampling)
    first = rows.roles[0] if rows.roles else None
    wanted = (first == ROLE_STRAIGHT) if start_waypoint is None else bool(start_waypoint)
    if wanted and first is not None and rows.cmd[0][0] == MAV_CMD_NAV_WAYPOINT:
        # the first leg is tracked as a line: make it start at the path's start (START_ACCEPT_M)
        rows.add_first(ROLE_START, MAV_CMD_NAV_WAYPOINT, path.start[0], path.start[1], float(alt_at(0.0)),
                       p2=quantize_acceptance_radius(START_ACCEPT_M, autopilot))
    target_rows(rows, target, autopilot)
    items = rows.items(frame)
    roles = list(rows.roles)
    if autopilot == "ardupilot":
        items.insert(0, home_item(home))
        roles.insert(0, ROLE_HOME)
    mission = Mission(items=tuple(items), autopilot=autopilot)
    if not all(math.isfinite(v) for it in items for v in (it.param1, it.param2, it.param3, it.param4,
                                                          it.lat_deg, it.lon_deg, it.alt_m)):
        raise InputError("internal error: a mission item holds NaN or inf")  # pragma: no cover
    pts.setflags(write=False)
    return Encoded(mission=mission, waypoints_local=pts, roles=tuple(roles),
                   arc_commanded_radius_m=arc_commanded_radius_m if encoding == "arcs" else None)


__all__ = [
    "ENCODINGS", "DEFAULT_ENCODING", "AFTER", "EXIT_LEAD_DEG", "Target", "Encoded", "default_encoding",
    "check_encoding", "encode", "arcs_rows", "waypoints_rows", "target_rows", "home_item",
    "straight_end_acceptance_m",
]
