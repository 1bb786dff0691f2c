"""A fault-injecting UDP relay on loopback, for testing links against loss, duplication,
reordering, delay/jitter and outages.

    client --udpout--> [relay port] ==faults==> server (a UDP listener, e.g. the simulator)
    client <---------- [relay port] <==faults== server

The client connects to ``relay.connection_string`` (``udpout:127.0.0.1:PORT``) instead of the
server. Faults are drawn from a seeded generator, so a run is repeatable for a given traffic order.
"""

from __future__ import annotations

import heapq
import random
import select
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Optional


@dataclass(frozen=True)
class FaultProfile:
    """Faults applied to each datagram in both directions.

    ``loss``, ``duplicate`` and ``reorder`` are probabilities in [0, 1]; ``delay_s`` is a fixed
    one-way delay and ``jitter_s`` a uniform extra delay in [0, jitter_s]; ``outages`` are
    (start_s, duration_s) windows, counted from the relay's start, during which everything is dropped.
    """

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    outages: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {v!r}")
        for name in ("delay_s", "jitter_s"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


@dataclass
class RelayStats:
    """Datagram counters (mutable, owned by one relay)."""

    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0


@dataclass(order=True)
class _Pending:
    due: float
    order: int
    data: bytes = field(compare=False)
    upstream: bool = field(compare=False)


class FaultyRelay:
    """UDP relay between one client and a server at ``server_addr`` (host, port), with faults.

    Use as a context manager; ``outage_now(seconds)`` starts an outage on demand (e.g. mid-upload).
    ``drop``: an optional predicate ``drop(datagram, upstream) -> bool`` applied before the random
    faults, for deterministic faults (e.g. "lose the 3 first replies carrying item 40"); ``upstream``
    is True for client -> server. It runs on the relay's thread and must not block.
    """

    def __init__(self, server_addr: tuple[str, int], profile: FaultProfile = FaultProfile(), *,
                 seed: int = 0, host: str = "127.0.0.1", port: int = 0,
                 drop: Optional[Callable[[bytes, bool], bool]] = None):
        self.server_addr = server_addr
        self.profile = profile
        self.drop = drop
        self.stats = RelayStats()
        self._rng = random.Random(seed)
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind((host, port))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind((host, 0))
        self._client: tuple[str, int] | None = None
        self._queue: list[_Pending] = []
        self._held: dict[bool, _Pending | None] = {True: None, False: None}
        self._order = 0
        self._t0 = time.monotonic()
        self._manual_outage_until = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="faulty-relay", daemon=True)

    @property
    def port(self) -> int:
        return self._front.getsockname()[1]

    @property
    def connection_string(self) -> str:
        """What a pymavlink client should connect to."""
        return f"udpout:127.0.0.1:{self.port}"

    def start(self) -> "FaultyRelay":
        self._t0 = time.monotonic()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._front.close()
        self._back.close()

    def __enter__(self) -> "FaultyRelay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def outage_now(self, seconds: float) -> None:
        """Drop everything, both ways, for the next ``seconds``."""
        with self._lock:
            self._manual_outage_until = time.monotonic() + seconds

    def _in_outage(self, now: float) -> bool:
        if now < self._manual_outage_until:
            return True
        t = now - self._t0
        return any(start <= t < start + dur for start, dur in self.profile.outages)

    def _drop_by_predicate(self, data: bytes, upstream: bool) -> bool:
        try:
            return bool(self.drop(data, upstream))  # type: ignore[misc]
        except Exception:  # noqa: BLE001 - a broken test predicate must not stop the relay
            return False

    def _schedule(self, data: bytes, upstream: bool, now: float) -> None:
        p = self.profile
        self.stats.received += 1
        if self.drop is not None and self._drop_by_predicate(data, upstream):
            self.stats.dropped += 1
            return
        if self._in_outage(now) or self._rng.random() < p.loss:
            self.stats.dropped += 1
            return
        copies = 2 if self._rng.random() < p.duplicate else 1
        if copies == 2:
            self.stats.duplicated += 1
        for _ in range(copies):
            due = now + p.delay_s + (self._rng.uniform(0.0, p.jitter_s) if p.jitter_s else 0.0)
            self._order += 1
            item = _Pending(due, self._order, data, upstream)
            held = self._held[upstream]
            if held is None and self._rng.random() < p.reorder:
                self._held[upstream] = item  # sent after the next datagram of this direction
                self.stats.reordered += 1
                continue
            heapq.heappush(self._queue, item)
            if held is not None:
                held.due = item.due
                self._order += 1
                held.order = self._order
                heapq.heappush(self._queue, held)
                self._held[upstream] = None

    def _flush(self, now: float) -> None:
        # A held datagram is not kept forever: release it after 0.2 s.
        for upstream, held in list(self._held.items()):
            if held is not None and now - held.due > 0.2:
                heapq.heappush(self._queue, held)
                self._held[upstream] = None
        while self._queue and self._queue[0].due <= now:
            item = heapq.heappop(self._queue)
            try:
                if item.upstream:
                    self._back.sendto(item.data, self.server_addr)
                elif self._client is not None:
                    self._front.sendto(item.data, self._client)
                self.stats.forwarded += 1
            except OSError:
                self.stats.dropped += 1

    def _run(self) -> None:
        socks = [self._front, self._back]
        while not self._stop.is_set():
            timeout = 0.01 if self._queue or any(self._held.values()) else 0.05
            try:
                ready, _, _ = select.select(socks, [], [], timeout)
            except (OSError, ValueError):
                return
            now = time.monotonic()
            with self._lock:
                for s in ready:
                    try:
                        data, addr = s.recvfrom(65535)
                    except OSError:
                        continue
                    if s is self._front:
                        self._client = addr
                        self._schedule(data, True, now)
                    else:
                        self._schedule(data, False, now)
                self._flush(now)
