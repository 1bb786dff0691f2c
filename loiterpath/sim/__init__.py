"""The embedded fixed-wing simulator: an ArduPlane-like vehicle behind a MAVLink 2 server.

``start_simulator(...)`` starts one on loopback and returns a :class:`SimHandle` (a context manager)::

    with start_simulator(home=(47.397742, 8.545594, 488.0), speedup=20.0) as sim:
        conn = mavutil.mavlink_connection(sim.connection_string)   # "udpout:127.0.0.1:PORT"

``SimVehicle`` (the flight model, :mod:`loiterpath.sim.vehicle`) is imported lazily so this package
imports even while the flight model is not there.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from ..errors import InputError, OperationError
from .server import MODE_MANUAL, SimServer, parse_listen, parse_out

__all__ = ["SimServer", "SimHandle", "SimVehicle", "start_simulator", "parse_listen", "parse_out"]


def __getattr__(name: str) -> Any:
    if name == "SimVehicle":
        return _vehicle_class()
    raise AttributeError(name)


def _vehicle_class() -> Any:
    try:
        module = importlib.import_module(f"{__name__}.vehicle")
    except ModuleNotFoundError as exc:
        if exc.name == f"{__name__}.vehicle":
            raise OperationError("the simulator's flight model (loiterpath.sim.vehicle) is not installed") from exc
        raise
    return module.SimVehicle


@dataclass
class SimHandle:
    """A running simulator.

    ``server``: the :class:`SimServer`; ``vehicle``: the simulated vehicle (hold ``lock`` to touch it
    while running); ``connection_string``: what a pymavlink client opens (``udpout:127.0.0.1:PORT``
    for a UDP endpoint, ``tcp:127.0.0.1:PORT`` for TCP); ``connection_strings``: one per endpoint;
    ``port``: the first endpoint's port. Over UDP the simulator answers whoever sends (ArduPilot's
    ``udpin``), so a client must send something first (e.g. a HEARTBEAT) before it hears anything;
    ``wait_heartbeat()`` alone on a fresh ``udpout`` link waits forever. TCP clients are served from
    the moment they connect.
    """

    server: SimServer
    vehicle: Any

    @property
    def connection_strings(self) -> list[str]:
        return self.server.connection_strings

    @property
    def connection_string(self) -> str:
        return self.server.connection_strings[0]

    @property
    def port(self) -> int:
        return self.server.endpoints[0][2]

    @property
    def lock(self):
        return self.server.lock

    @property
    def sim_time_s(self) -> float:
        """Simulated seconds since the vehicle was created."""
        return self.server.sim_time_s

    def stop(self) -> None:
        """Stop the simulator and close its sockets (idempotent)."""
        self.server.stop()

    def __enter__(self) -> "SimHandle":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _check_home(home: Sequence[float]) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(v) for v in home)
    except (TypeError, ValueError) as exc:
        raise InputError(f"home must be (lat_deg, lon_deg, alt_amsl_m), got {home!r}") from exc
    if not all(math.isfinite(v) for v in (lat, lon, alt)) or abs(lat) > 90 or abs(lon) > 180:
        raise InputError(f"home must be a finite latitude -90..90, longitude -180..180 and altitude, got {home!r}")
    return lat, lon, alt


def start_simulator(*, listen: str | Sequence[str] = "udpin:127.0.0.1:0",
                    home: Sequence[float] = (47.397742, 8.545594, 488.0), speedup: float = 20.0, seed: int = 0,
                    params: Optional[dict[str, float]] = None, wind_ms: Sequence[float] = (0.0, 0.0),
                    gust_ms: float = 0.0, gps_noise_m: float = 0.0,
                    airborne: Optional[Sequence[float]] = None, require_signing_key: Optional[bytes | str] = None,
                    mission_capacity: int = 650, physics_dt_s: float = 0.02, sysid: int = 1,
                    vehicle: Any = None, out: Sequence[str] = ()) -> SimHandle:
    """Start an embedded simulator on loopback and return its :class:`SimHandle`.

    ``listen``: ``"udpin:127.0.0.1:PORT"`` or ``"tcp:127.0.0.1:PORT"`` (or a list of them; port 0 =
    pick a free port). ``home``: (lat deg, lon deg, alt m AMSL). ``speedup``: sim seconds per wall
    second. ``seed``: the vehicle's random seed. ``params``: ArduPlane parameter overrides.
    ``wind_ms``: steady wind velocity (east, north) in m/s, the direction it blows towards. ``airborne``: start in
    flight at (lat, lon, rel_alt_m, compass heading deg). ``require_signing_key``: 32 bytes (or 64 hex
    digits, or a passphrase hashed with SHA-256) to require MAVLink 2 signing. ``vehicle``: an already built vehicle object to serve instead of a new
    ``SimVehicle`` (tests use this). ``out``: ``"udpout:127.0.0.1:PORT"`` addresses sent to from the
    start (QGroundControl waits on 14550, MAVSDK on 14540); ``listen`` may then be empty.
    A new vehicle on the ground boots in MANUAL, as ArduPlane does; ``airborne`` starts in FBWA.
    """
    lat, lon, alt = _check_home(home)
    if isinstance(require_signing_key, str):
        from ..link.connection import signing_key_bytes   # 64 hex digits, or a passphrase

        require_signing_key = signing_key_bytes(require_signing_key)
    if require_signing_key is not None:
        require_signing_key = bytes(require_signing_key)
        if len(require_signing_key) != 32:
            raise InputError(f"signing key must be 32 bytes, got {len(require_signing_key)}")
    if vehicle is None:
        cls = _vehicle_class()
        vehicle = cls(lat, lon, alt, params=params, wind_ms=tuple(wind_ms), gust_ms=gust_ms,
                      gps_noise_m=gps_noise_m, seed=seed, airborne=tuple(airborne) if airborne else None)
        if airborne is None:
            vehicle.set_mode(MODE_MANUAL)
            vehicle.step(0.0)        # the mode-change event, before anyone listens
    server = SimServer(vehicle, listen, speedup=speedup, physics_dt_s=physics_dt_s, sysid=sysid,
                       mission_capacity=mission_capacity, signing_key=require_signing_key, out=out)
    server.start()
    return SimHandle(server=server, vehicle=vehicle)
