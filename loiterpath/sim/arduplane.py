"""Launcher for a user's ArduPlane SITL binary (ArduPilot's own software-in-the-loop build).

loiterpath does not build or ship ArduPilot; see ``sitl/README.md`` for getting the binary
(``./waf configure --board sitl && ./waf plane`` -> ``build/sitl/bin/arduplane``).

The command line is the one ArduPilot's ``Tools/autotest/sim_vehicle.py`` builds for
``-v ArduPlane -f plane`` (options from ``libraries/AP_HAL_SITL/SITL_cmdline.cpp``)::

    arduplane --model plane --home=LAT,LON,ALT_AMSL,HEADING --speedup N -I INSTANCE \\
              --defaults FILE1,FILE2 [-w]

- ``--defaults`` takes a comma-separated list; later files override earlier ones, and a
  parameter unknown to the firmware is silently ignored (so a file may carry both old and new
  parameter names). Defaults only apply to parameters not already saved in ``eeprom.bin`` in the
  working directory; ``-w`` wipes it first.
- ``-I N`` adds ``10 * N`` to every port; N is kept in 8 bits, so it must be in 0..255. SERIAL0 is a TCP server on ``5760 + 10 * N`` and, by
  default (``tcp:0:wait``), the simulation does not even start until a client connects to it.
  :meth:`ArduPlaneSITL.start` connects there with pymavlink, waits for the first HEARTBEAT of an
  ArduPilot fixed-wing, and closes that probe; SITL keeps running and accepts the next client on
  the same port (:attr:`ArduPlaneSITL.connection_string`).

The binary runs in its own working directory (``eeprom.bin``, ``logs/``, terrain cache), by default
a fresh temporary folder removed by :meth:`~ArduPlaneSITL.stop`; its stdout/stderr go to
``arduplane.log`` there.
"""

from __future__ import annotations

import logging
import math
import os
import random
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections import deque
from pathlib import Path
from typing import Optional, Sequence, Union

from ..errors import InputError, OperationError
from ..geo import check_lat_lon
from ..mission.items import MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_INVALID, MAV_TYPE_FIXED_WING

PathLike = Union[str, os.PathLike]
log = logging.getLogger(__name__)

#: Environment variable naming the arduplane binary.
ENV_BINARY = "ARDUPLANE"
#: SITL's first serial port (MAVLink, TCP server) for instance 0; instance N adds 10 * N.
BASE_PORT = 5760
#: The largest instance: ArduPlane stores ``-I`` in 8 bits.
MAX_INSTANCE = 255
#: ArduPilot's default SITL home (CMAC, Canberra): lat, lon, alt AMSL (m), heading (deg).
DEFAULT_HOME = (-35.363262, 149.165237, 584.0, 353.0)
#: The plane model's defaults inside an ArduPilot source tree.
TREE_MODEL_PARAMS = Path("Tools") / "autotest" / "models" / "plane.parm"
LOG_NAME = "arduplane.log"

#: HEARTBEAT types ArduPlane reports: fixed wing, and the VTOL types of a quadplane.
PLANE_TYPES = frozenset({MAV_TYPE_FIXED_WING, 19, 20, 21, 22, 23, 24, 25})


def default_params_file() -> Optional[Path]:
    """The project's ``sitl/plane.parm`` (packaged copy in ``loiterpath/sim`` first), or None."""
    here = Path(__file__).resolve()
    for candidate in (here.parent / "plane.parm", here.parents[2] / "sitl" / "plane.parm"):
        if candidate.is_file():
            return candidate
    return None


def _resolve(candidate: PathLike) -> Optional[Path]:
    text = os.fspath(candidate)
    if not text:
        return None
    if os.sep not in text and not (os.altsep and os.altsep in text):
        found = shutil.which(text)
        if found:
            return Path(found).resolve()
    path = Path(text).expanduser()
    return path.resolve() if path.is_file() else None


def find_arduplane(explicit: Optional[PathLike] = None) -> Optional[Path]:
    """Locate the arduplane binary: ``explicit`` if given, else ``$ARDUPLANE``, else ``arduplane``
    on PATH. Returns its absolute path, or None when not found (no check that it is executable)."""
    if explicit is not None:
        return _resolve(explicit)
    env = os.environ.get(ENV_BINARY, "").strip()
    if env:
        return _resolve(env)
    found = shutil.which("arduplane")
    return Path(found).resolve() if found else None


def check_binary(explicit: Optional[PathLike] = None) -> Path:
    """:func:`find_arduplane`, raising :class:`InputError` with the reason when unusable."""
    source = explicit if explicit is not None else os.environ.get(ENV_BINARY, "").strip() or None
    path = find_arduplane(explicit)
    if path is None:
        if source is None:
            raise InputError("no ArduPlane SITL binary: pass --arduplane PATH or set ARDUPLANE=/path/to/arduplane "
                             "(build it in an ArduPilot checkout: ./waf configure --board sitl && ./waf plane)")
        p = Path(os.fspath(source)).expanduser()
        if p.is_dir():
            raise InputError(f"ArduPlane binary {source} is a folder; expected build/sitl/bin/arduplane")
        raise InputError(f"ArduPlane binary {source} does not exist")
    if not os.access(path, os.X_OK):
        raise InputError(f"ArduPlane binary {path} is not executable (chmod +x it?)")
    return path


def tree_model_params(tree: PathLike) -> Path:
    """``Tools/autotest/models/plane.parm`` of an ArduPilot tree; :class:`InputError` if absent."""
    path = Path(tree).expanduser() / TREE_MODEL_PARAMS
    if not path.is_file():
        raise InputError(f"ArduPilot tree {tree}: {TREE_MODEL_PARAMS} not found")
    return path.resolve()


def _tree_of_binary(binary: Path) -> Optional[Path]:
    """The ArduPilot tree a ``build/sitl/bin/arduplane`` binary was built in, if it is one."""
    for parent in list(binary.parents)[:4]:
        if (parent / TREE_MODEL_PARAMS).is_file():
            return parent
    return None


def model_params_beside(binary: Path, model: str = "plane") -> Optional[Path]:
    """The model's defaults shipped beside a lone binary (``<model>.parm`` or ``models/<model>.parm``
    in its folder), or inside the ArduPilot tree it sits in; None when there is none."""
    for candidate in (binary.parent / f"{model}.parm", binary.parent / "models" / f"{model}.parm"):
        if candidate.is_file():
            return candidate.resolve()
    tree = _tree_of_binary(binary)
    if tree is not None:
        path = tree / TREE_MODEL_PARAMS.with_name(f"{model}.parm")
        if path.is_file():
            return path.resolve()
    return None


def _check_home(home: Sequence[float]) -> tuple[float, float, float, float]:
    try:
        lat, lon, alt, hdg = (float(v) for v in home)
    except (TypeError, ValueError) as exc:
        raise InputError(f"home must be (lat, lon, alt_amsl, heading), got {home!r}") from exc
    check_lat_lon(lat, lon, "home")
    if not (math.isfinite(alt) and math.isfinite(hdg)):
        raise InputError("home: altitude and heading must be finite numbers")
    return lat, lon, alt, hdg % 360.0


def _port_open(port: int, timeout_s: float = 0.2) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _port_bindable(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instance(lo: int = 1, hi: int = MAX_INSTANCE, *, rng: Optional[random.Random] = None) -> int:
    """A SITL instance in ``lo..hi`` whose MAVLink ports (5760, 5762, 5763 + 10 N) are free now.

    Random, so that parallel test workers rarely pick the same one; the caller still gets a clear
    error from :meth:`ArduPlaneSITL.start` if another process takes the ports meanwhile."""
    if not 0 <= lo <= hi <= MAX_INSTANCE:
        raise InputError(f"instance range must lie in 0..{MAX_INSTANCE}, got {lo}..{hi}")
    rng = rng or random.Random()
    candidates = list(range(lo, hi + 1))
    rng.shuffle(candidates)
    for n in candidates:
        if all(_port_bindable(BASE_PORT + 10 * n + k) for k in (0, 2, 3)):
            return n
    raise OperationError(f"no free ArduPlane SITL instance in {lo}..{hi} (ports 5760 + 10 N are all taken)")


def _close_quietly(conn) -> None:
    try:
        conn.close()
    except (OSError, AttributeError):
        pass


class ArduPlaneSITL:
    """One ArduPlane SITL process: command line, start (wait for MAVLink), stop.

    - ``binary``: path or name of ``arduplane``; default ``$ARDUPLANE``, then PATH.
    - ``home``: (lat deg, lon deg, alt m AMSL, heading deg).
    - ``speedup``: simulation speed relative to wall clock (> 0).
    - ``instance``: SITL instance N in 0..255 (ports + 10 * N); MAVLink on tcp:127.0.0.1:5760+10N.
      :func:`free_instance` picks one whose ports are free.
    - ``params_file``: loiterpath's defaults (default: the project's ``sitl/plane.parm``); None
      for none.
    - ``ardupilot_tree``: an ArduPilot checkout whose ``Tools/autotest/models/plane.parm`` is loaded
      first (as sim_vehicle.py does); by default found from the binary's location when it sits in
      a tree's ``build/sitl/bin``. ``False`` disables that lookup.
    - ``workdir``: working folder (kept); default a temporary one removed on :meth:`stop`
      unless ``keep_workdir``.
    - ``wipe``: pass ``-w`` so saved parameters do not mask the defaults.
    - ``extra_args``: appended to the command line as they are.

    Raises :class:`InputError` for bad arguments or an unusable binary.
    """

    def __init__(self, binary: Optional[PathLike] = None,
                 home: Sequence[float] = DEFAULT_HOME,
                 speedup: float = 1.0,
                 instance: int = 0,
                 params_file: Optional[PathLike] = "default",
                 ardupilot_tree: Union[PathLike, None, bool] = None,
                 workdir: Optional[PathLike] = None,
                 wipe: bool = True,
                 keep_workdir: bool = False,
                 model: str = "plane",
                 extra_args: Sequence[str] = ()) -> None:
        self.binary = check_binary(binary)
        self.model = str(model)
        self.home = _check_home(home)
        try:
            self.speedup = float(speedup)
        except (TypeError, ValueError) as exc:
            raise InputError(f"speedup must be a number, got {speedup!r}") from exc
        if not (math.isfinite(self.speedup) and self.speedup > 0):
            raise InputError(f"speedup must be > 0, got {speedup!r}")
        if isinstance(instance, bool) or not isinstance(instance, int) or not 0 <= instance <= MAX_INSTANCE:
            # ArduPlane keeps -I in 8 bits: -I 2839 would serve SERIAL0 on 5760 + 10 * (2839 % 256)
            raise InputError(f"instance must be an integer in 0..{MAX_INSTANCE} (ArduPlane takes -I modulo 256), "
                             f"got {instance!r}")
        self.instance = instance
        self.wipe = bool(wipe)
        self.extra_args = tuple(str(a) for a in extra_args)

        files: list[Path] = []
        if ardupilot_tree not in (None, True, False):
            files.append(tree_model_params(ardupilot_tree))
        elif ardupilot_tree is not False:
            found_model = model_params_beside(self.binary, self.model)
            if found_model is not None:
                files.append(found_model)
            else:
                # sitl/plane.parm alone still arms, but the model's own tuning (rate loops, TECS) is
                # missing, so flights differ from the measured figures
                log.warning("no %s.parm model defaults beside %s or in an ArduPilot tree around it; "
                            "flying with loiterpath's sitl/plane.parm only", self.model, self.binary)
        if params_file == "default":
            found = default_params_file()
            if found is None:
                raise InputError("loiterpath's sitl/plane.parm was not found; pass params_file=PATH (or None)")
            files.append(found)
        elif params_file is not None:
            p = Path(params_file).expanduser()
            if not p.is_file():
                raise InputError(f"parameter file {params_file} does not exist")
            files.append(p.resolve())
        for f in files:
            if "," in str(f):
                raise InputError(f"parameter file path {f} contains a comma, which --defaults cannot take")
        self.defaults_files: tuple[Path, ...] = tuple(files)

        self._workdir_arg = Path(workdir).expanduser() if workdir is not None else None
        if self._workdir_arg is not None and not self._workdir_arg.is_dir():
            raise InputError(f"SITL working folder {workdir} does not exist")
        self.keep_workdir = bool(keep_workdir)
        self.workdir: Optional[Path] = self._workdir_arg
        self._made_workdir = False
        self._proc: Optional[subprocess.Popen] = None
        self._log = None
        self.heartbeat = None  # the first HEARTBEAT message received by start()

    # ------------------------------------------------------------------ description
    @property
    def port(self) -> int:
        """TCP port of SITL's first serial port (MAVLink)."""
        return BASE_PORT + 10 * self.instance

    @property
    def connection_string(self) -> str:
        """pymavlink connection string for the vehicle, e.g. ``tcp:127.0.0.1:5760``."""
        return f"tcp:127.0.0.1:{self.port}"

    @property
    def home_string(self) -> str:
        lat, lon, alt, hdg = self.home
        return f"{lat:.8f},{lon:.8f},{alt:.3f},{hdg:.2f}"

    def command(self) -> list[str]:
        """The argv that :meth:`start` runs."""
        # "--home=" keeps a negative latitude from reading as an option (SITL takes both forms)
        cmd = [str(self.binary), "--model", self.model, f"--home={self.home_string}",
               "--speedup", f"{self.speedup:g}", "-I", str(self.instance)]
        if self.defaults_files:
            cmd += ["--defaults", ",".join(str(f) for f in self.defaults_files)]
        if self.wipe:
            cmd.append("-w")
        return cmd + list(self.extra_args)

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    @property
    def pid(self) -> Optional[int]:
        return self._proc.pid if self._proc is not None else None

    @property
    def log_path(self) -> Optional[Path]:
        return self.workdir / LOG_NAME if self.workdir is not None else None

    def output_tail(self, lines: int = 15) -> list[str]:
        """The last ``lines`` lines the binary printed (stdout and stderr)."""
        path = self.log_path
        if path is None or not path.is_file():
            return []
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            return [line.rstrip("\n") for line in deque(fh, maxlen=lines)]

    def _tail_text(self) -> str:
        tail = self.output_tail()
        return ("; last output:\n    " + "\n    ".join(tail)) if tail else "; it printed nothing"

    # ------------------------------------------------------------------ life cycle
    def start(self, timeout_s: float = 60.0) -> "ArduPlaneSITL":
        """Run the binary and wait (up to ``timeout_s`` wall-clock seconds) for a HEARTBEAT from an
        ArduPilot fixed-wing on :attr:`connection_string`. Returns self.

        Raises :class:`OperationError` when the port is already taken, the binary exits early
        (with its last output lines), no heartbeat arrives in time, or the heartbeat is not
        ArduPlane's. The process is stopped on any failure.
        """
        if self.running:
            raise OperationError(f"ArduPlane SITL is already running (pid {self.pid})")
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise InputError(f"timeout_s must be > 0, got {timeout_s!r}")
        if _port_open(self.port):
            raise OperationError(f"port {self.port} is already in use (another SITL instance?); "
                                 f"choose another instance than {self.instance}")
        if self._workdir_arg is None:
            self.workdir = Path(tempfile.mkdtemp(prefix=f"loiterpath-arduplane-{self.instance}-"))
            self._made_workdir = True
        assert self.workdir is not None
        self._log = open(self.workdir / LOG_NAME, "wb")
        try:
            self._proc = subprocess.Popen(self.command(), cwd=self.workdir, stdin=subprocess.DEVNULL,
                                          stdout=self._log, stderr=subprocess.STDOUT)
        except OSError as exc:
            self._close_log()
            self._cleanup_workdir()
            raise OperationError(f"cannot run {self.binary}: {exc.strerror or exc}") from exc
        try:
            self.heartbeat = self._wait_heartbeat(time.monotonic() + timeout_s, timeout_s)
        except BaseException:
            self.stop()
            raise
        return self

    def _wait_heartbeat(self, deadline: float, timeout_s: float):
        from pymavlink import mavutil

        conn = None
        try:
            while True:
                code = self._proc.poll()
                if code is not None:
                    raise OperationError(f"{self.binary.name} exited early with code {code}{self._tail_text()}")
                now = time.monotonic()
                if now >= deadline:
                    raise OperationError(f"no HEARTBEAT from {self.binary.name} on {self.connection_string} "
                                         f"within {timeout_s:g} s{self._tail_text()}")
                if conn is None:
                    try:
                        conn = mavutil.mavlink_connection(self.connection_string, retries=0,
                                                          source_system=255, source_component=190)
                    except OSError:
                        time.sleep(min(0.1, max(deadline - now, 0.0)))
                        continue
                try:
                    msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=min(0.5, deadline - now))
                except OSError:  # reset by the peer (e.g. while it restarts): connect again
                    _close_quietly(conn)
                    conn = None
                    continue
                if msg is None:
                    continue
                if msg.autopilot == MAV_AUTOPILOT_INVALID:  # a GCS or companion, not the vehicle
                    continue
                if msg.autopilot != MAV_AUTOPILOT_ARDUPILOTMEGA or msg.type not in PLANE_TYPES:
                    raise OperationError(f"{self.binary} is not ArduPlane: HEARTBEAT autopilot {msg.autopilot}, "
                                         f"type {msg.type} (expected autopilot 3, type 1)")
                return msg
        finally:
            if conn is not None:
                _close_quietly(conn)

    def stop(self, timeout_s: float = 10.0) -> Optional[int]:
        """Stop the process: SIGTERM, then SIGKILL after ``timeout_s`` seconds. Returns its exit code
        (negative: killed by that signal), or None if it was never started. Idempotent."""
        code = None
        proc = self._proc
        if proc is not None:
            if proc.poll() is None:
                try:
                    proc.send_signal(signal.SIGTERM)
                    proc.wait(timeout=timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                except ProcessLookupError:
                    pass
            code = proc.returncode
        self._close_log()
        self._cleanup_workdir()
        return code

    def _close_log(self) -> None:
        if self._log is not None:
            try:
                self._log.close()
            finally:
                self._log = None

    def _cleanup_workdir(self) -> None:
        if self._made_workdir and not self.keep_workdir and self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None
            self._made_workdir = False

    def __enter__(self) -> "ArduPlaneSITL":
        if not self.running:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = f"running pid {self.pid}" if self.running else "stopped"
        return f"ArduPlaneSITL({self.binary}, instance {self.instance}, {self.connection_string}, {state})"
