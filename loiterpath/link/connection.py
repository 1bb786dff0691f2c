"""Open a MAVLink 2 link to a vehicle and pump its messages.

:func:`connect` takes any pymavlink connection string (``udpin:HOST:PORT``, ``udpout:HOST:PORT``,
``tcp:HOST:PORT``, a serial device), forces MAVLink 2 on that connection (its parser and packer are
the v2.0 ``ardupilotmega`` dialect, whatever pymavlink's process-wide default is), optionally signs
(MAVLink 2 signing), and waits for the vehicle's HEARTBEAT, ignoring ground stations, gimbals and
other non-vehicle components. The autopilot family (``"ardupilot"``, ``"px4"``, ``"other"``) comes
from ``HEARTBEAT.autopilot``.

:class:`Link` owns the connection: ``recv``/``recv_match`` with timeouts (monotonic clock), a GCS
HEARTBEAT sent every second while it pumps, listeners called with every received message (the
telemetry recorder uses this), and the vehicle's latest HEARTBEAT and STATUSTEXTs.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import hashlib
import io
import logging
import os
import re
import socket
import stat
import time
from dataclasses import dataclass
from typing import Callable, Deque, Iterable, Optional

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from ..errors import InputError
from ..progress import ProgressCallback
from .errors import ConnectionFailed, LinkLost, NoHeartbeat, SigningRejected

log = logging.getLogger(__name__)

MAVLINK = mavlink2  # the dialect module every message of this package is built with
AUTOPILOT_NAMES = {3: "ardupilot", 12: "px4"}
GCS_HEARTBEAT_PERIOD_S = 1.0
_NOT_VEHICLE_TYPES = frozenset({
    mavlink2.MAV_TYPE_GCS, mavlink2.MAV_TYPE_GIMBAL, mavlink2.MAV_TYPE_ADSB,
    mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_TYPE_ANTENNA_TRACKER,
    mavlink2.MAV_TYPE_CAMERA, mavlink2.MAV_TYPE_FLARM,
})
_HEX_KEY = re.compile(r"^[0-9a-fA-F]{64}$")
#: Network connection kinds (pymavlink's prefixes) -> whether they listen (port 0 = any free port).
NETWORK_KINDS = {"udpin": True, "udp": True, "udpout": False, "tcp": False, "tcpin": True}
CONNECTION_FORMS = ("udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial device "
                    "(/dev/ttyUSB0, /dev/ttyACM0, COM3; optionally DEVICE,BAUD)")
_WINDOWS_PORT = re.compile(r"^(\\\\\.\\)?COM\d+$", re.IGNORECASE)
_KIND = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*):")

Listener = Callable[[object], None]


def signing_key_bytes(key: str | bytes) -> bytes:
    """The 32-byte MAVLink 2 signing key for ``key``.

    64 hexadecimal characters are the key itself; any other text is a passphrase hashed with
    SHA-256 (as MAVProxy's ``signing setup`` does); 32 raw bytes are used as they are.
    """
    if isinstance(key, (bytes, bytearray)):
        if len(key) != 32:
            raise InputError("signing key: raw keys must be exactly 32 bytes")
        return bytes(key)
    if not isinstance(key, str) or not key:
        raise InputError("signing key: give 64 hex characters or a passphrase")
    if _HEX_KEY.match(key):
        return bytes.fromhex(key)
    return hashlib.sha256(key.encode("utf-8")).digest()


def is_vehicle_heartbeat(msg) -> bool:
    """True for a HEARTBEAT from a vehicle's autopilot (not a GCS, gimbal, camera, ...)."""
    if msg.get_type() != "HEARTBEAT":
        return False
    if msg.get_srcComponent() == mavlink2.MAV_COMP_ID_GIMBAL:
        return False
    return msg.type not in _NOT_VEHICLE_TYPES and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID


@dataclass(frozen=True)
class ConnectionSpec:
    """A checked connection string: ``kind`` is one of :data:`NETWORK_KINDS` or ``"serial"``;
    ``host``/``port`` for a network link, ``device``/``baud`` for a serial one (``baud`` None: the
    caller's)."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: Optional[int] = None

    @property
    def url(self) -> str:
        """The string pymavlink opens for a network link."""
        return f"{self.kind}:{self.host}:{self.port}"


def parse_connection(url: str) -> ConnectionSpec:
    """Check a connection string without opening it; :class:`InputError` saying what is wrong.

    Network: ``udpin:``/``udp:``/``tcpin:`` HOST:PORT listen (port 0..65535, 0 = a free one; an
    empty HOST = every interface), ``udpout:``/``tcp:`` HOST:PORT send to or connect (port
    1..65535); HOST must resolve. Anything else that looks like a path (``/dev/ttyUSB0``, ``./pty``,
    ``COM3``) is a serial device, optionally ``DEVICE,BAUD`` as MAVProxy writes it.
    """
    if not isinstance(url, str) or not url.strip():
        raise InputError("connection string is empty (e.g. udpin:127.0.0.1:14550 or tcp:127.0.0.1:5760)")
    if url.startswith(("/", ".", "\\")) or _WINDOWS_PORT.match(url.split(",")[0]):
        return _serial_spec(url)
    m = _KIND.match(url)
    if re.fullmatch(r"[\w.-]+:\d+", url) and (m is None or m.group(1) not in NETWORK_KINDS):
        raise InputError(_say_kind(url))
    if m is None:
        raise InputError(f"{url}: not a connection string; use {CONNECTION_FORMS}")
    kind = m.group(1)
    rest = url[m.end():]
    if kind not in NETWORK_KINDS:
        if kind.lower() in NETWORK_KINDS:
            raise InputError(f"{url}: connection kinds are lower case ({kind.lower()}:...)")
        if re.fullmatch(r"\d+", rest):
            raise InputError(_say_kind(url))
        raise InputError(f"{url}: unknown connection kind {kind!r}; use {CONNECTION_FORMS}")
    listens = NETWORK_KINDS[kind]
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise InputError(f"{url}: no port; write {kind}:HOST:PORT, e.g. {kind}:127.0.0.1:14550")
    if ":" in host or host.startswith("["):
        raise InputError(f"{url}: IPv6 addresses are not supported; use an IPv4 address or a host name")
    low = 0 if listens else 1
    if not re.fullmatch(r"\d{1,5}", port_text):
        raise InputError(f"{url}: port {port_text!r} is not a number {low}..65535")
    port = int(port_text)
    if not low <= port <= 65535:
        raise InputError(f"{url}: port {port} out of range {low}..65535")
    if not host and not listens:
        raise InputError(f"{url}: no host; write {kind}:HOST:PORT, e.g. {kind}:127.0.0.1:{port}")
    if host:
        try:
            socket.getaddrinfo(host, port, socket.AF_INET)
        except (socket.gaierror, UnicodeError) as exc:
            raise InputError(f"{url}: cannot resolve host {host!r} ({getattr(exc, 'strerror', None) or exc})") from None
    return ConnectionSpec(kind, host=host, port=port)


def _say_kind(url: str) -> str:
    return f"{url}: say which way: udpin:{url} listens, udpout:{url} sends to it, tcp:{url} connects"


def _serial_spec(url: str) -> ConnectionSpec:
    device, baud = url, None
    if "," in url and not os.path.exists(url):
        device, _, baud_text = url.rpartition(",")
        if not re.fullmatch(r"\d{1,9}", baud_text.strip()) or int(baud_text) <= 0:
            raise InputError(f"{url}: baud rate {baud_text!r} after the comma is not a positive whole number")
        baud = int(baud_text)
    if not _WINDOWS_PORT.match(device):
        try:
            mode = os.stat(device).st_mode
        except FileNotFoundError:
            raise InputError(f"{device}: no such serial device (is the radio or autopilot plugged in? "
                             "e.g. /dev/ttyUSB0, /dev/ttyACM0)") from None
        except OSError as exc:
            raise InputError(f"{device}: cannot use it as a serial device ({exc.strerror or exc})") from None
        if not stat.S_ISCHR(mode):
            what = "a folder" if stat.S_ISDIR(mode) else "a file"
            raise InputError(f"{device}: is {what}, not a serial device (e.g. /dev/ttyUSB0)")
    return ConnectionSpec("serial", device=device, baud=baud)


def _open_serial(spec: ConnectionSpec, baud: int, source_system: int, source_component: int):
    """pymavlink's serial connection on ``spec.device`` (opened directly: ``mavlink_connection``
    would take a device path with a colon for a UDP address)."""
    try:
        import serial  # noqa: F401  (pyserial; a runtime dependency)
    except ImportError as exc:
        raise ConnectionFailed(f"cannot open {spec.device}: serial links need pyserial "
                               "(pip install pyserial)") from exc
    try:
        return mavutil.mavserial(spec.device, baud=spec.baud or baud, source_system=source_system,
                                 source_component=source_component, autoreconnect=False)
    except Exception as exc:  # serial.SerialException (an OSError subclass with errno) and others
        code = getattr(exc, "errno", None)
        if code == errno.ENOENT:
            raise InputError(f"{spec.device}: no such serial device") from None
        hint = {errno.EACCES: " (permission denied: on Linux, join the dialout group)",
                errno.EBUSY: " (in use by another program)"}.get(code, "")
        raise ConnectionFailed(f"cannot open serial device {spec.device}{hint}: {exc}") from exc


@dataclass(frozen=True)
class VehicleInfo:
    """Who answered: MAVLink ids, autopilot family and numbers from its first HEARTBEAT."""

    system: int
    component: int
    autopilot: str  # "ardupilot", "px4" or "other"
    mav_autopilot: int
    mav_type: int


class Link:
    """A live MAVLink 2 connection to one vehicle. Not thread-safe: use it from one thread.

    Use :func:`connect` to make one. ``target_system``/``target_component`` address the vehicle's
    autopilot; ``source_system``/``source_component`` are this ground station's ids.
    """

    def __init__(self, conn, vehicle: VehicleInfo, *, url: str, heartbeat: object = None,
                 signed: bool = False, send_heartbeats: bool = True):
        self.conn = conn
        self.vehicle = vehicle
        self.url = url
        self.signed = signed
        self.send_heartbeats = send_heartbeats
        self.last_heartbeat = heartbeat
        self.last_heard = time.monotonic()
        self.statustexts: Deque[str] = collections.deque(maxlen=32)
        self._listeners: list[Listener] = []
        self._next_gcs_hb = 0.0
        self._closed = False

    # ----- identity
    @property
    def target_system(self) -> int:
        return self.vehicle.system

    @property
    def target_component(self) -> int:
        return self.vehicle.component

    @property
    def autopilot(self) -> str:
        return self.vehicle.autopilot

    @property
    def source_system(self) -> int:
        return self.conn.mav.srcSystem

    @property
    def source_component(self) -> int:
        return self.conn.mav.srcComponent

    @property
    def mav(self):
        """The pymavlink ``MAVLink`` object (``link.mav.xxx_encode(...)`` builds messages)."""
        return self.conn.mav

    @property
    def armed(self) -> Optional[bool]:
        """Armed flag from the latest vehicle HEARTBEAT (None before any)."""
        hb = self.last_heartbeat
        if hb is None:
            return None
        return bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def custom_mode(self) -> Optional[int]:
        hb = self.last_heartbeat
        return None if hb is None else int(hb.custom_mode)

    # ----- listeners
    def add_listener(self, fn: Listener) -> None:
        """Call ``fn(msg)`` for every message received from now on (until removed)."""
        self._listeners.append(fn)

    def remove_listener(self, fn: Listener) -> None:
        try:
            self._listeners.remove(fn)
        except ValueError:
            pass

    # ----- sending
    def send(self, msg) -> None:
        """Send one message (built with ``link.mav.<name>_encode``)."""
        self.conn.mav.send(msg)

    def send_gcs_heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                     mavlink2.MAV_STATE_ACTIVE)
        self._next_gcs_hb = time.monotonic() + GCS_HEARTBEAT_PERIOD_S

    def _pump_heartbeat(self) -> None:
        if self.send_heartbeats and time.monotonic() >= self._next_gcs_hb:
            self.send_gcs_heartbeat()

    # ----- receiving
    def _read_one(self):
        try:
            msg = self.conn.recv_msg()
        except (OSError, ValueError) as exc:
            raise LinkLost(f"lost link on {self.url}: {exc}") from exc
        if msg is None:
            return None
        if msg.get_type() == "BAD_DATA":
            return False
        return msg

    def _dispatch(self, msg) -> None:
        if msg.get_srcSystem() == self.vehicle.system:
            self.last_heard = time.monotonic()
            mtype = msg.get_type()
            if mtype == "HEARTBEAT" and msg.get_srcComponent() == self.vehicle.component:
                self.last_heartbeat = msg
            elif mtype == "STATUSTEXT":
                text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
                self.statustexts.append(text.rstrip("\x00"))
                log.info("vehicle: %s", text)
        for fn in list(self._listeners):
            fn(msg)

    def recv(self, timeout_s: float):
        """The next message (any source) within ``timeout_s`` seconds, or None."""
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while True:
            self._pump_heartbeat()
            while True:
                msg = self._read_one()
                if msg is None:
                    break
                if msg is False:
                    continue
                self._dispatch(msg)
                return msg
            now = time.monotonic()
            if now >= deadline:
                return None
            wait = min(deadline - now, 0.05)
            if self.send_heartbeats:
                wait = min(wait, max(self._next_gcs_hb - now, 0.0))
            self.conn.select(wait)

    def recv_match(self, types: str | Iterable[str], timeout_s: float, *,
                   condition: Optional[Callable[[object], bool]] = None, from_vehicle: bool = True):
        """The next message of one of ``types`` (from the vehicle, matching ``condition``), or None."""
        wanted = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while True:
            msg = self.recv(max(deadline - time.monotonic(), 0.0))
            if msg is None:
                return None
            if msg.get_type() not in wanted:
                continue
            if from_vehicle and msg.get_srcSystem() != self.vehicle.system:
                continue
            if condition is not None and not condition(msg):
                continue
            return msg

    def addressed_to_me(self, msg) -> bool:
        """True if ``msg``'s target_system/target_component are this GCS (or broadcast 0)."""
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.source_system) and tc in (0, self.source_component)

    def drain(self, seconds: float = 0.0) -> int:
        """Receive (and dispatch) everything for ``seconds``; returns the number of messages."""
        n = 0
        deadline = time.monotonic() + seconds
        while True:
            msg = self.recv(max(deadline - time.monotonic(), 0.0))
            if msg is None:
                return n
            n += 1

    def silence_s(self) -> float:
        """Seconds since anything was last heard from the vehicle."""
        return time.monotonic() - self.last_heard

    def recent_statustext(self, since: int = 0) -> list[str]:
        return list(self.statustexts)[since:]

    # ----- lifetime
    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self.conn.close()
            except OSError:
                pass

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"Link({self.url!r}, system={self.target_system}, component={self.target_component}, "
                f"autopilot={self.autopilot!r}, signed={self.signed})")


def _force_mavlink2(conn, source_system: int, source_component: int) -> None:
    """Give ``conn`` a MAVLink 2 parser/packer regardless of pymavlink's process default."""
    conn.mav = mavlink2.MAVLink(conn, srcSystem=source_system, srcComponent=source_component)
    conn.mav.robust_parsing = True
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    conn.first_byte = False  # never let pymavlink switch the process-wide dialect on first byte


def open_connection(url: str, *, source_system: int = 255, source_component: int = 190,
                    baud: int = 115200, connect_timeout_s: float = 3.0):
    """Open a pymavlink connection (MAVLink 2 forced) without waiting for anything.

    The string is checked first (:func:`parse_connection`: :class:`InputError` for a malformed one,
    a missing serial device or a listening address that is not this machine's); ``baud`` applies
    to a serial device. A ``tcp:`` connection is tried about every 0.5 s for ``connect_timeout_s``.
    pymavlink's own console output while opening is captured and logged (library code does not print).
    """
    spec = parse_connection(url)
    if isinstance(baud, bool) or not isinstance(baud, int) or baud <= 0:
        raise InputError(f"baud rate must be a positive whole number, got {baud!r}")
    if not (1 <= source_system <= 255 and 0 <= source_component <= 255):
        raise InputError("source_system must be 1..255 and source_component 0..255")
    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter):
            if spec.kind == "serial":
                conn = _open_serial(spec, baud, source_system, source_component)
            else:
                conn = mavutil.mavlink_connection(spec.url, source_system=source_system,
                                                  source_component=source_component, autoreconnect=False,
                                                  retries=max(1, int(connect_timeout_s / 0.5)),
                                                  reconnect_delay=0.5)
    except (InputError, ConnectionFailed):
        raise
    except OSError as exc:
        if exc.errno == errno.EADDRNOTAVAIL:
            raise InputError(f"{url}: {spec.host} is not an address of this machine (listen on "
                             "127.0.0.1 or 0.0.0.0)") from None
        raise ConnectionFailed(f"cannot open {url}: {exc.strerror or exc}") from exc
    except Exception as exc:  # ValueError, and bare exceptions pymavlink raises
        raise ConnectionFailed(f"cannot open {url}: {exc}") from exc
    except SystemExit as exc:  # pymavlink exits on some malformed strings; parse_connection should catch them first
        raise InputError(f"{url}: {chatter.getvalue().strip() or 'not a valid connection string'}") from exc
    finally:
        if chatter.getvalue().strip():
            log.debug("pymavlink: %s", chatter.getvalue().strip())
    _force_mavlink2(conn, source_system, source_component)
    return conn


def connect(url: str, *, timeout_s: float = 10.0, source_system: int = 255,
            source_component: int = 190, signing_key: str | bytes | None = None,
            target_system: Optional[int] = None, baud: int = 115200,
            progress: Optional[ProgressCallback] = None) -> Link:
    """Open ``url`` and wait up to ``timeout_s`` seconds for a vehicle HEARTBEAT.

    Sends a GCS HEARTBEAT every second while waiting (so ``udpout:``/``tcp:`` peers learn of us).
    With ``signing_key`` every outgoing packet is signed and unsigned or wrongly signed incoming
    packets are dropped; the key is never logged. ``target_system`` picks one vehicle when several
    share the link. Raises :class:`NoHeartbeat`, :class:`SigningRejected` or :class:`ConnectionFailed`.
    """
    if not (timeout_s > 0):
        raise InputError(f"timeout must be > 0 s, got {timeout_s!r}")
    key = signing_key_bytes(signing_key) if signing_key is not None else None
    conn = open_connection(url, source_system=source_system, source_component=source_component, baud=baud,
                           connect_timeout_s=min(timeout_s, 3.0))
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None, link_id=0)
    provisional = Link(conn, VehicleInfo(0, 0, "other", 0, 0), url=url, signed=key is not None)
    start = time.monotonic()
    deadline = start + timeout_s
    heard_other = 0
    try:
        while True:
            now = time.monotonic()
            if now >= deadline:
                break
            if progress is not None:
                progress(round(now - start, 1), timeout_s, "waiting for vehicle heartbeat")
            msg = provisional.recv(min(deadline - now, 0.25))
            if msg is None:
                continue
            if is_vehicle_heartbeat(msg) and (target_system is None or msg.get_srcSystem() == target_system):
                info = VehicleInfo(system=msg.get_srcSystem(), component=msg.get_srcComponent(),
                                   autopilot=AUTOPILOT_NAMES.get(int(msg.autopilot), "other"),
                                   mav_autopilot=int(msg.autopilot), mav_type=int(msg.type))
                link = Link(conn, info, url=url, heartbeat=msg, signed=key is not None)
                link._next_gcs_hb = provisional._next_gcs_hb
                log.info("connected to system %d component %d (%s) on %s%s", info.system,
                         info.component, info.autopilot, url, " (signed)" if key is not None else "")
                if progress is not None:
                    progress(timeout_s, timeout_s, "connected")
                return link
            heard_other += 1
    except BaseException:
        conn.close()
        raise
    signing = conn.mav.signing
    bad = signing.badsig_count + signing.reject_count
    conn.close()
    if key is not None and bad > 0:
        raise SigningRejected(
            f"no correctly signed vehicle HEARTBEAT on {url} within {timeout_s:g} s: {bad} packet(s) "
            "had a wrong or missing signature (wrong signing key, or the vehicle does not sign)")
    extra = f" (heard {heard_other} other message(s), none a vehicle HEARTBEAT)" if heard_other else ""
    raise NoHeartbeat(
        f"no vehicle HEARTBEAT on {url} within {timeout_s:g} s{extra}: is the vehicle or simulator "
        "running, and is the connection string right (udpin: listens, udpout:/tcp: connect)?")
