"""``make_plan``: from the aircraft's state and a sensor to an immutable :class:`Plan`.

Frames and units: positions in WGS84 degrees; altitudes in metres above home (the mission's
``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``) except ``home[2]`` which is AMSL; headings are compass
degrees (from north, clockwise) at this edge and math radians inside the local frame (the sensor's
azimuthal-equidistant frame, x east, y north, metres). Speeds m/s; wind is a velocity (east,
north) in m/s, the direction the air moves towards.

What the planner does, in order:

1. validates every input (:class:`InputError` naming it);
2. picks the turn radius: the one given, or the larger of the bank-limited radius (with margin,
   at the worst-case ground speed) and the L1-trackable radius (:mod:`.turn_radius`); for the
   ``arcs`` encoding it is raised (by < 1 m) to the flown radius of a whole-metre commanded one;
3. finds the commanded loiter radius: the representable value whose flown circle (by the loiter
   model at the loiter altitude AMSL) is closest to ``radius_m``; the plan targets that flown
   circle (``circle_radius_m``) and commands that value (``commanded_radius_m``);
4. solves the shortest Dubins path to that circle (``loiterpath.dubins.shortest_path_to_circle``);
5. ramps the altitude (:mod:`.sampling`) and encodes the mission (:mod:`.encode`); arcs of less
   than ``SLIVER_ARC_DEG`` are dropped first; an ArduPilot path that reverses its turn without a
   straight between (RL, LR) keeps ``arcs``, each loiter before a reversal left early for the
   bank reversal (``REVERSALS_AS_WAYPOINTS`` restores the old switch to ``waypoints``);
6. computes the expected length and time (ground speed along each heading in the wind).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Optional, Sequence

import numpy as np

from ..dubins.path import tangent_heading
from ..errors import InputError
from ..geo import LocalFrame, check_lat_lon, compass_to_math
from .encode import AFTER, MIN_LOITER_SWEEP_DEG, REVERSAL_LEAD_DEG, Target, check_encoding, encode
from .items import AUTOPILOTS
from .loiter_model import LoiterModel, eas2tas
from .plan import Plan
from .quantize import representable_loiter_radius
from .sampling import (
    DEFAULT_CHORD_TOLERANCE_M, DEFAULT_MAX_CLIMB_GRADIENT, altitude_note, altitude_profile,
    default_min_spacing_m, sample_waypoints,
)
from .turn_radius import (
    DEFAULT_BANK_MARGIN, _finite, l1_distance_m, l1_trackable_radius_m, plan_turn_radius,
    wind_vector,
)

#: Airspeed assumed when only a turn radius is given (ArduPlane SITL AIRSPEED_CRUISE), m/s.
DEFAULT_AIRSPEED_MS = 22.0
#: Furthest start from the sensor the local frame is used for (m).
MAX_RANGE_M = 200_000.0
DIRECTIONS = ("cw", "ccw", "either")
#: A loiter must start within this many commanded radii of its centre (ArduPlane: 3, with margin).
CAPTURE_RADII = 2.7


@lru_cache(maxsize=256)
def local_frame(lat0: float, lon0: float) -> LocalFrame:
    """The (cached, immutable) local frame on (``lat0``, ``lon0``): its Transformer is built once."""
    return LocalFrame(float(lat0), float(lon0))


def _num(name: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    """:func:`.turn_radius._finite` that also refuses booleans (None is refused there)."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    return _finite(name, value, positive=positive, nonneg=nonneg)


def _check_lat_lon(lat: float, lon: float, name: str) -> None:
    """Scalar :func:`loiterpath.geo.check_lat_lon` (same messages), without numpy overhead."""
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        check_lat_lon(lat, lon, name)


def groundspeed_on_track(airspeed: float, wind: tuple[float, float], theta) -> np.ndarray:
    """Ground speed (m/s) holding a track of math heading ``theta`` at ``airspeed`` in ``wind``."""
    wx, wy = wind
    c, s = np.cos(theta), np.sin(theta)
    along = wx * c + wy * s
    cross = -wx * s + wy * c
    return along + np.sqrt(np.maximum(airspeed * airspeed - cross * cross, 1e-9))


def _path_time(path, airspeed: float, wind: tuple[float, float]) -> float:
    """Time (s) to fly ``path`` at ``airspeed`` in ``wind`` (exact with no wind)."""
    length = path.length
    if length <= 0.0:
        return 0.0
    if wind == (0.0, 0.0):
        return length / airspeed
    n = int(min(400, max(16, length / 5.0)))
    s = (np.arange(n) + 0.5) * (length / n)
    theta = path.pose_at(s)[:, 2]
    return float(np.sum((length / n) / groundspeed_on_track(airspeed, wind, theta)))


def _circle_time(radius: float, direction: str, airspeed: float, wind: tuple[float, float]) -> float:
    """Time (s) for one turn of a circle of ``radius`` m at ``airspeed`` in ``wind``."""
    if wind == (0.0, 0.0):
        return 2.0 * math.pi * radius / airspeed
    n = 72
    phi = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    theta = tangent_heading(phi, direction)
    return float(np.sum((2.0 * math.pi * radius / n) / groundspeed_on_track(airspeed, wind, theta)))


#: Arcs sweeping less than this (deg) are dropped from the solved path before it is encoded: a
#: solver can return a vanishing first or last arc (e.g. R 0 deg, L 189 deg), which would make a
#: path read as a turn reversal; dropping it moves the path's end by well under a millimetre.
SLIVER_ARC_DEG = 0.1
#: Encode ArduPilot paths that reverse their turn without a straight (RL, LR) as ``waypoints``
#: when no encoding is asked for. Off: ``arcs`` now leaves the loiter before a reversal early by
#: encode.REVERSAL_LEAD_DEG and flies such paths closer than waypoints (docs/encodings.md).
REVERSALS_AS_WAYPOINTS = False


def _drop_sliver_arcs(path):
    """``path`` without arcs sweeping less than :data:`SLIVER_ARC_DEG` (the same object if none)."""
    lim = math.radians(SLIVER_ARC_DEG) * path.turn_radius
    keep = tuple(sg for sg in path.segments if sg.kind == "S" or sg.length >= lim)
    if len(keep) == len(path.segments):
        return path
    return type(path)(path.start, keep, path.turn_radius, path.direction)


def _keep_turn(free, circle: float, rho: float, direction: str, turning: str, notes: list):
    """``free`` when it does not reverse the aircraft's current turn, else the shortest path that does
    not (a bank reversal at the start is flown off any path: docs/sim-fidelity.md)."""
    from ..dubins.with_turn import keeps_turn, shortest_path_with_turn

    if keeps_turn(free, turning):
        return free
    kept = shortest_path_with_turn(free.start, (0.0, 0.0), circle, rho, direction, turning)
    notes.append(f"start: the aircraft turns {turning}; the path keeps that turn ({kept.word}, {kept.length:.0f} m) "
                 f"rather than reversing it at once ({free.word}, {free.length:.0f} m)")
    return kept


def make_plan(*, start_lat: float, start_lon: float, start_alt_m: float, heading_deg: float,
              sensor_lat: float, sensor_lon: float, radius_m: float, loiter_alt_m: float,
              turn_radius_m: Optional[float] = None, airspeed_ms: Optional[float] = None,
              bank_limit_deg: Optional[float] = None, true_airspeed_ms: Optional[float] = None,
              wind_ms: Sequence[float] = (0.0, 0.0),
              direction: str = "either", turns: float = 1, after: str = "loiter",
              autopilot: str = "ardupilot", encoding: Optional[str] = None,
              loiter_model: Optional[LoiterModel] = None, l1_period_s: float = 15.0,
              l1_damping: float = 0.75, home: Optional[Sequence[float]] = None,
              max_climb_gradient: float = DEFAULT_MAX_CLIMB_GRADIENT,
              max_descent_gradient: Optional[float] = None, bank_margin: float = DEFAULT_BANK_MARGIN,
              chord_tolerance_m: float = DEFAULT_CHORD_TOLERANCE_M,
              min_wp_spacing_m: Optional[float] = None, start_waypoint: Optional[bool] = None,
              turning: Optional[str] = None, roll_limit_deg: Optional[float] = None) -> Plan:
    """Plan the shortest flyable route from the aircraft to a loiter over the sensor.

    Aircraft: ``start_lat``/``start_lon`` (deg), ``start_alt_m`` (m above home), ``heading_deg``
    (compass). Either ``turn_radius_m`` (m; ``airspeed_ms`` optional, default 22 m/s, for times) or
    ``airspeed_ms`` + ``bank_limit_deg`` (deg) from which the radius is derived; ``airspeed_ms`` is
    the autopilot's (equivalent) airspeed, flown at ``EAS2TAS`` times that true airspeed at the
    loiter altitude AMSL, unless ``true_airspeed_ms`` gives the true airspeed the aircraft is
    measured to fly (m/s; e.g. ground velocity minus wind: ArduPlane SITL holds 22 m/s cruise at
    23.5 m/s true at 684 m, where 22 x EAS2TAS is 22.7), which then sets the times (the
    bank-limited turn radius is sized for the faster of the two). ``wind_ms``: wind
    velocity (east, north) m/s. Target: ``sensor_lat``/``sensor_lon``, ``radius_m`` the circle to
    be *flown* (m), ``loiter_alt_m`` (m above home), ``direction`` "cw"/"ccw"/"either", ``turns``
    before ``after`` ("loiter": keep circling, or "rtl"). ``autopilot`` "ardupilot"/"px4";
    ``encoding`` "arcs"/"waypoints" (None: the autopilot's default). ``loiter_model``: flown vs
    commanded radius (None: :meth:`LoiterModel.for_l1_period` of ``l1_period_s`` on ArduPilot,
    the identity on PX4). ``home``: (lat, lon, alt AMSL m) for the EAS2TAS altitude and the seq-0
    placeholder (None: sea level, placeholder at the start). ``turning``: "cw"/"ccw" when the
    aircraft is in a turn that way at the start (a hold): the path then does not start with the
    opposite turn (:func:`loiterpath.dubins.shortest_path_with_turn`). ``max_climb_gradient`` /
    ``max_descent_gradient``: altitude change per metre of path. ``bank_margin``: radius margin
    over the bank limit. ``roll_limit_deg``: the autopilot's own roll limit (deg), when known (as
    ``fly`` reads it): the derived radius then keeps a roll reserve at the worst-case ground speed
    (:mod:`.turn_radius`), which in strong wind is wider than the bank and L1 limits. ``chord_tolerance_m`` / ``min_wp_spacing_m``: waypoint sampling.
    ``start_waypoint``: a waypoint at the path's start before a first waypoint leg (True for a
    mission the vehicle will start while already in AUTO, where ArduPlane tracks that leg from the
    old mission's target; None: only before a first straight; False: never).

    Raises :class:`InputError` naming the argument on bad input.
    """
    # ---- validation ------------------------------------------------------------------------
    start_lat = _num("start_lat", start_lat)
    start_lon = _num("start_lon", start_lon)
    sensor_lat = _num("sensor_lat", sensor_lat)
    sensor_lon = _num("sensor_lon", sensor_lon)
    _check_lat_lon(start_lat, start_lon, "start position (start_lat, start_lon)")
    _check_lat_lon(sensor_lat, sensor_lon, "sensor position (sensor_lat, sensor_lon)")
    if abs(sensor_lat) > 89.5:
        raise InputError("sensor_lat: too close to a pole for the local frame (|lat| must be <= 89.5)")
    start_alt_m = _num("start_alt_m", start_alt_m)
    heading_deg = _num("heading_deg", heading_deg) % 360.0
    radius_m = _num("radius_m", radius_m, positive=True)
    loiter_alt_m = _num("loiter_alt_m", loiter_alt_m)
    if autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {autopilot!r}")
    if direction not in DIRECTIONS:
        raise InputError(f"direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    if after not in AFTER:
        raise InputError(f"after must be one of {', '.join(AFTER)}, got {after!r}")
    encoding_asked = encoding
    encoding = check_encoding(encoding, autopilot)
    turns = _num("turns", turns, nonneg=True)
    if autopilot == "ardupilot" and (turns != int(turns) or turns > 255):
        raise InputError(f"turns: ArduPilot stores whole turns 0-255 (uint8), got {turns:g}")
    wind = wind_vector(wind_ms)
    l1_period_s = _num("l1_period_s", l1_period_s, positive=True)
    l1_damping = _num("l1_damping", l1_damping, positive=True)
    max_climb_gradient = _num("max_climb_gradient", max_climb_gradient, positive=True)
    if max_descent_gradient is not None:
        max_descent_gradient = _num("max_descent_gradient", max_descent_gradient, positive=True)
    chord_tolerance_m = _num("chord_tolerance_m", chord_tolerance_m, positive=True)
    if home is not None:
        try:
            home = tuple(float(v) for v in home)
        except (TypeError, ValueError):
            raise InputError(f"home must be (lat, lon, alt AMSL m), got {home!r}") from None
        if len(home) != 3 or not all(math.isfinite(v) for v in home):
            raise InputError(f"home must be three finite numbers (lat, lon, alt AMSL m), got {home!r}")
        _check_lat_lon(home[0], home[1], "home")
    if turning not in (None, "cw", "ccw"):
        raise InputError(f"turning must be 'cw', 'ccw' or None, got {turning!r}")
    if start_waypoint is not None and not isinstance(start_waypoint, bool):
        raise InputError(f"start_waypoint must be True, False or None, got {start_waypoint!r}")
    if loiter_model is not None and not isinstance(loiter_model, LoiterModel):
        raise InputError(f"loiter_model must be a LoiterModel, got {type(loiter_model).__name__}")
    notes: list[str] = []

    if home is None:
        home_alt_amsl = 0.0
        notes.append("home altitude AMSL not given: true airspeed and loiter radii are for sea level")
    else:
        home_alt_amsl = home[2]
    alt_amsl = home_alt_amsl + loiter_alt_m
    tas_factor = eas2tas(alt_amsl)  # the autopilot holds equivalent airspeed
    true_tas = None if true_airspeed_ms is None else _num("true_airspeed_ms", true_airspeed_ms, positive=True)

    # ---- speeds and turn radius ------------------------------------------------------------
    if turn_radius_m is not None:
        if bank_limit_deg is not None:
            raise InputError("give turn_radius_m or bank_limit_deg (with airspeed_ms), not both")
        rho_req = _num("turn_radius_m", turn_radius_m, positive=True)
        if airspeed_ms is None:
            airspeed = DEFAULT_AIRSPEED_MS
            if true_airspeed_ms is None:
                notes.append(f"airspeed not given: times assume {airspeed:g} m/s")
        else:
            airspeed = _num("airspeed_ms", airspeed_ms, positive=True)
        tas = airspeed * tas_factor if true_tas is None else true_tas
        wind_speed = math.hypot(*wind)
        if wind_speed >= tas:
            raise InputError(f"wind_ms: wind speed {wind_speed:g} m/s must be below the airspeed {tas:g} m/s")
        gs_max = tas + wind_speed
        l1_min = l1_trackable_radius_m(gs_max, l1_period_s, l1_damping)
        if autopilot == "ardupilot" and rho_req < l1_min:
            notes.append(f"turn radius {rho_req:.0f} m is below what ArduPlane's L1 loop holds at "
                         f"{gs_max:.1f} m/s ground speed (about {l1_min:.0f} m)")
        radius_info = {"source": "given", "radius_m": rho_req, "l1_trackable_radius_m": l1_min,
                       "groundspeed_max_ms": gs_max}
    else:
        if airspeed_ms is None or bank_limit_deg is None:
            raise InputError("give turn_radius_m, or airspeed_ms and bank_limit_deg")
        airspeed = _num("airspeed_ms", airspeed_ms, positive=True)
        _num("bank_limit_deg", bank_limit_deg)
        tas = airspeed * tas_factor if true_tas is None else true_tas
        # the radius is sized for the faster of the two (a measured speed is one sample of it)
        tr = plan_turn_radius(max(tas, airspeed * tas_factor), bank_limit_deg, wind, margin=_num("bank_margin", bank_margin, nonneg=True),
                              l1_period_s=l1_period_s, l1_damping=l1_damping, roll_limit_deg=roll_limit_deg)
        rho_req = tr.radius_m
        radius_info = {"source": tr.limited_by, "radius_m": tr.radius_m, "bank_radius_m": tr.bank_radius_m,
                       "l1_trackable_radius_m": tr.l1_radius_m, "groundspeed_max_ms": tr.groundspeed_max_ms,
                       "bank_margin": bank_margin, "roll_reserve_radius_m": tr.roll_radius_m}
        if tr.limited_by == "roll":
            notes.append(f"turn radius {tr.radius_m:.1f} m keeps a roll reserve below the autopilot's "
                         f"{float(roll_limit_deg):g} deg at {tr.groundspeed_max_ms:.1f} m/s ground speed "
                         f"(L1 alone: {tr.l1_radius_m:.1f} m)")

    # ---- loiter model, commanded and flown radii ------------------------------------------------
    if loiter_model is None:
        model = (LoiterModel.for_l1_period(l1_period_s) if autopilot == "ardupilot"
                 else LoiterModel(gain=1.0, offset_m=0.0, use_eas2tas=False))
    else:
        model = loiter_model

    ideal_cmd = model.commanded_for(radius_m, alt_amsl)
    if ideal_cmd < (2.0 if autopilot == "ardupilot" else 1e-3):
        raise InputError(f"radius_m: a {radius_m:g} m circle is tighter than the autopilot flies any "
                         f"commanded loiter (the loiter model flies at least {model.flown_radius(2.0, alt_amsl):.1f} m)")
    try:
        commanded = representable_loiter_radius(ideal_cmd, autopilot, "nearest")
    except InputError as exc:
        raise InputError(f"radius_m: {exc}") from None
    circle = float(model.flown_radius(commanded, alt_amsl))
    if abs(circle - radius_m) > 0.05:
        notes.append(f"loiter: commanding {commanded:g} m (representable) flies {circle:.1f} m "
                     f"for the {radius_m:g} m asked")

    rho = rho_req
    arc_cmd = arc_nav = None
    if encoding == "arcs":
        ideal_arc = model.commanded_for(rho_req, alt_amsl)
        if ideal_arc < 2.0:
            raise InputError(f"turn_radius_m: {rho_req:.1f} m arcs are tighter than any commanded loiter flies "
                             f"(at least {model.flown_radius(2.0, alt_amsl):.1f} m); use the waypoints encoding")
        try:
            arc_cmd = representable_loiter_radius(ideal_arc, autopilot, "up")
        except InputError as exc:
            raise InputError(f"turn_radius_m: {exc}") from None
        rho = float(model.flown_radius(arc_cmd, alt_amsl))
        arc_nav = float(model.nav_radius(arc_cmd, alt_amsl))
        if rho >= CAPTURE_RADII * arc_cmd:
            raise InputError(
                f"turn_radius_m: {rho:.1f} m arcs would be commanded at {arc_cmd:g} m, and ArduPlane flies "
                f"towards a loiter's centre first when further than 3 commanded radii from it; use a larger "
                f"turn radius or the waypoints encoding")
        if rho - rho_req > 0.05:
            notes.append(f"turn radius raised from {rho_req:.1f} to {rho:.1f} m: arcs command a "
                         f"representable {arc_cmd:g} m")
    if autopilot == "ardupilot" and circle >= CAPTURE_RADII * commanded:
        raise InputError(f"radius_m: a {circle:.1f} m circle would be commanded at {commanded:g} m, and "
                         "ArduPlane flies towards a loiter's centre first when further than 3 commanded radii "
                         "from it; ask for a larger radius")
    if circle < rho * (1.0 - 1e-9):
        raise InputError(f"radius_m: the loiter circle ({circle:.1f} m flown) is tighter than the turn "
                         f"radius ({rho:.1f} m); ask for at least {rho:.0f} m")

    # ---- path -------------------------------------------------------------------------------
    frame = local_frame(sensor_lat, sensor_lon)
    x0, y0 = frame.to_local(start_lat, start_lon)
    x0, y0 = float(x0), float(y0)
    rng = math.hypot(x0, y0)
    if rng > MAX_RANGE_M:
        raise InputError(f"start position is {rng / 1000:.0f} km from the sensor; plan within "
                         f"{MAX_RANGE_M / 1000:.0f} km")
    theta0 = float(compass_to_math(heading_deg))
    from ..dubins.circle import shortest_path_to_circle  # lazy: the solver module is heavy-ish

    try:
        path = shortest_path_to_circle((x0, y0, theta0), (0.0, 0.0), circle, rho, direction)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if turning is not None:
        path = _keep_turn(path, circle, rho, direction, turning, notes)
    arrival_dir = path.direction or ("ccw" if direction == "either" else direction)
    if direction != "either" and arrival_dir != direction:  # pragma: no cover - solver contract
        raise InputError(f"direction: the solver arrived {arrival_dir}, not {direction}")
    path = _drop_sliver_arcs(path)
    length = path.length
    kinds = path.word
    # the turns that count (an arc below MIN_LOITER_SWEEP_DEG is not flown as a loiter)
    flown_kinds = "".join(sg.kind for sg in path.segments
                          if sg.kind == "S" or sg.length / path.turn_radius >= math.radians(MIN_LOITER_SWEEP_DEG))
    reverses = any(a + b in ("RL", "LR") for a, b in zip(flown_kinds, flown_kinds[1:]))
    if encoding == "arcs" and reverses:
        if REVERSALS_AS_WAYPOINTS and encoding_asked is None:
            encoding, arc_cmd, arc_nav = "waypoints", None, None
            notes = [n for n in notes if not n.startswith("turn radius raised")]
            notes.append(f"encoding: waypoints, because the path ({kinds}) reverses its turn without a "
                         "straight between")
        else:
            notes.append(f"path {kinds} reverses its turn without a straight between: each loiter before a "
                         f"reversal is left {REVERSAL_LEAD_DEG:g} deg early, for the bank reversal")

    # ---- altitude, sampling, encoding ------------------------------------------------------------
    _, reached, grad = altitude_profile(np.array([length]), length, start_alt_m, loiter_alt_m,
                                        max_climb_gradient, max_descent_gradient)

    def alt_at(s):
        """Altitude (m above home) at arc length ``s`` (m): the ramp of ``altitude_profile``."""
        if isinstance(s, float):
            return start_alt_m + grad * min(max(s, 0.0), length)
        return start_alt_m + grad * np.clip(np.asarray(s, dtype=float), 0.0, length)

    arrival_alt = float(alt_at(length))
    if not reached:
        notes.append(altitude_note(length, start_alt_m, loiter_alt_m, arrival_alt, grad))
    ts = _path_time(path, tas, wind)
    gs_eff = length / ts if ts > 0 else tas
    if gs_eff <= 0 or not math.isfinite(gs_eff):
        gs_eff = tas
    gs_max = tas + math.hypot(*wind)
    min_spacing = (default_min_spacing_m(gs_max) if min_wp_spacing_m is None
                   else _num("min_wp_spacing_m", min_wp_spacing_m, positive=True))
    sampling = None
    if encoding == "waypoints":
        sampling = sample_waypoints(path, start_alt_m=start_alt_m, target_alt_m=loiter_alt_m,
                                    tolerance_m=chord_tolerance_m, min_spacing_m=min_spacing,
                                    max_climb_gradient=max_climb_gradient,
                                    max_descent_gradient=max_descent_gradient,
                                    l1_distance_m=l1_distance_m(gs_max, l1_period_s, l1_damping))
    turn_time = _circle_time(circle, arrival_dir, tas, wind)
    target = Target(center_xy=(0.0, 0.0), commanded_radius_m=commanded, direction=arrival_dir, turns=turns,
                    alt_m=loiter_alt_m, after=after, loiter_time_s=turns * turn_time)
    home_t = home if home is not None else (start_lat, start_lon, 0.0)
    enc = encode(path, frame, target, encoding=encoding, autopilot=autopilot, alt_at=alt_at, home=home_t,
                 sampling=sampling, arc_commanded_radius_m=arc_cmd, arc_nav_radius_m=arc_nav,
                 groundspeed_ms=gs_max, start_waypoint=start_waypoint)
    if autopilot == "px4":
        notes.append("PX4: fixed-wing missions need a landing unless MIS_TKO_LAND_REQ allows none")
    if after == "rtl" and autopilot == "ardupilot":
        notes.append("after the turns ArduPlane waits until it heads towards the RTL item's (0, 0) "
                     "position before leaving the circle (up to one more turn)")

    wp_local = enc.waypoints_local
    lat, lon = frame.to_geodetic(wp_local[:, 0], wp_local[:, 1])
    waypoints = np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon), wp_local[:, 2]])

    extra = {
        "loiter_model": model.to_dict(),
        "loiter_alt_amsl_m": alt_amsl,
        "home_alt_amsl_m": home_alt_amsl,
        "requested_radius_m": radius_m,
        "nav_radius_m": float(model.nav_radius(commanded, alt_amsl)),
        "turn_radius": radius_info,
        "requested_turn_radius_m": rho_req,
        "arc_commanded_radius_m": arc_cmd,
        "arc_nav_radius_m": arc_nav,
        "l1_period_s": l1_period_s,
        "l1_damping": l1_damping,
        "altitude_reached": bool(reached),
        "arrival_alt_m": arrival_alt,
        "climb_gradient": grad,
        "path_word": path.word,
        "path_time_s": ts,
        "loiter_turn_time_s": turn_time,
        "item_roles": list(enc.roles),
        "l1_distance_m": l1_distance_m(gs_max, l1_period_s, l1_damping),
        "true_airspeed_ms": tas,
        "true_airspeed_source": "given" if true_tas is not None else "airspeed_ms x EAS2TAS",
        "sampling": ({"chord_tolerance_m": chord_tolerance_m, "min_spacing_m": min_spacing,
                      "arc_step_m": sampling.arc_step_m} if sampling is not None else None),
        "start_local": [x0, y0, theta0],
        "start_turning": turning,
    }
    return Plan(
        origin_lat=sensor_lat, origin_lon=sensor_lon, start_lat=start_lat, start_lon=start_lon,
        start_alt_m=start_alt_m, start_heading_deg=heading_deg, path=path, circle_radius_m=circle,
        commanded_radius_m=commanded, direction=arrival_dir, turn_radius_m=rho, airspeed_ms=airspeed,
        groundspeed_ms=gs_eff, loiter_alt_m=loiter_alt_m, turns=turns, after=after, encoding=encoding,
        autopilot=autopilot, waypoints=waypoints, mission=enc.mission, expected_length_m=length,
        expected_time_s=ts, home=home, wind_ms=wind, notes=tuple(notes), extra=extra,
    )
