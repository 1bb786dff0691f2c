"""Model the link: how long an upload + verify and a command take on it, measured, with margin.

An upload of ``n`` items is ``n + 1`` request/item exchanges and the ACK; its verifying download
``n + 2`` exchanges: ``2 n + 3`` in all, each costing ``exchange_s`` of wall time (round trip plus
both ends' processing, measured by a timed download of the vehicle's own mission, which has no
side effect). The hand-over moment is chosen ``worst_upload_s`` ahead: the model times
``WORST_FACTOR``, plus two lost packets, plus a fixed ``WORST_PAD_S``, so that a slow exchange or a
loss or two still finish in time (the exchange time is the median item interval of the download, so
a loss there does not inflate it);
when one does not, the flow plans again for a later moment (:mod:`.handover`) and learns the
slower rate (:meth:`LinkModel.learn_upload`). See ``docs/handover.md``.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, replace
from typing import Any, Optional

from ..errors import OperationError

WORST_FACTOR = 2.0
WORST_PAD_S = 0.15
LOSSES_COVERED = 2


@dataclass(frozen=True)
class LatencyEstimate:
    """Predicted time (wall s) until the new mission is active, and how it was obtained."""

    rtt_s: float
    items: int
    plan_s: float
    transfer_s: float
    switch_s: float
    total_s: float
    source: str  # "measured" or "given"
    #: how ``rtt_s`` (wall s per mission exchange) was measured: "upload", "download", "probe", "given"
    calibration: str = "probe"


def estimate_latency(rtt_mission_s: float, rtt_command_s: float, items: int, plan_s: float,
                     since_sample_s: float, *, already_auto: bool = False,
                     calibration: str = "probe") -> LatencyEstimate:
    """The expected (not worst-case) time to an active mission (wall seconds)::

        since + plan + (2 n + 3) rtt_mission + (1.5 | 0.5) rtt_command
    """
    transfer = (2 * items + 3) * rtt_mission_s
    switch = (0.5 if already_auto else 1.5) * rtt_command_s
    return LatencyEstimate(rtt_s=rtt_mission_s, items=items, plan_s=plan_s, transfer_s=transfer,
                           switch_s=switch, total_s=since_sample_s + plan_s + transfer + switch,
                           source="measured", calibration=calibration)


@dataclass(frozen=True)
class LinkModel:
    """Measured link costs (wall s): ``exchange_s`` per mission exchange, ``rtt_cmd_s`` per command
    round trip, ``plan_s`` per planning pass; ``calibration`` says how ``exchange_s`` was measured."""

    exchange_s: float
    rtt_cmd_s: float
    plan_s: float = 0.0
    rtt_cmd_min_s: Optional[float] = None  # the quickest command round trip: the clock's downlink
    calibration: str = "download"
    given_s: Optional[float] = None  # a latency the caller gave instead (whole upload + verify)

    @property
    def uplink_s(self) -> float:
        """One-way command time (half the round trip)."""
        return 0.5 * self.rtt_cmd_s

    @property
    def downlink_min_s(self) -> float:
        """The least-delayed telemetry's flight time (half the quickest round trip): the clock's
        offset comes from the least-delayed sample."""
        return 0.5 * (self.rtt_cmd_min_s if self.rtt_cmd_min_s is not None else self.rtt_cmd_s)

    def upload_s(self, items: int) -> float:
        """Expected upload + verify time of ``items`` items."""
        if self.given_s is not None:
            return self.given_s
        return (2 * items + 3) * self.exchange_s

    def worst_upload_s(self, items: int) -> float:
        """The upload + verify time the moment is chosen to cover: the expected time twice, plus
        :data:`LOSSES_COVERED` lost packets (each costs the uploader's re-send interval, 10 x the
        exchange time within 30..250 ms, and an exchange), plus a fixed pad."""
        if self.given_s is not None:
            return self.given_s
        resend = min(0.25, max(0.03, 10.0 * self.exchange_s))
        losses = LOSSES_COVERED * (resend + self.exchange_s)
        return WORST_FACTOR * self.upload_s(items) + losses + WORST_PAD_S + 2 * self.rtt_cmd_s

    def learn_upload(self, items: int, took_s: float) -> "LinkModel":
        """The model after an upload + verify of ``items`` took ``took_s``: never faster than seen. A
        given latency that an upload overran is dropped for the measured model (with its margin)."""
        given = self.given_s if self.given_s is not None and took_s <= self.given_s else None
        return replace(self, exchange_s=max(self.exchange_s, took_s / (2 * items + 3)), given_s=given,
                       calibration=self.calibration if given is not None or self.given_s is None else "upload")

    def latency(self, items: int, since_sample_s: float, already_auto: bool) -> LatencyEstimate:
        if self.given_s is not None:
            return LatencyEstimate(self.exchange_s, items, self.plan_s, self.given_s, 0.0,
                                   self.given_s + since_sample_s, "given", "given")
        return estimate_latency(self.exchange_s, self.rtt_cmd_s, items, self.plan_s, since_sample_s,
                                already_auto=already_auto, calibration=self.calibration)


def mission_round_trip(link, *, timeout_s: float = 1.0) -> Optional[float]:
    """Seconds for one mission-protocol exchange (MISSION_REQUEST_LIST -> MISSION_COUNT), or None.

    The probe ends with MISSION_ACK(ACCEPTED) so a PX4 vehicle leaves its download state at once.
    """
    from ..link.mission import _is_mission_msg
    from ..mission.items import MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION

    t0 = time.monotonic()
    link.send(link.mav.mission_request_list_encode(link.target_system, link.target_component,
                                                   MAV_MISSION_TYPE_MISSION))
    msg = link.recv_match("MISSION_COUNT", timeout_s, condition=lambda m: _is_mission_msg(link, m))
    dt = time.monotonic() - t0
    link.send(link.mav.mission_ack_encode(link.target_system, link.target_component, MAV_MISSION_ACCEPTED,
                                          MAV_MISSION_TYPE_MISSION))
    return dt if msg is not None else None


@dataclass(frozen=True)
class LinkMeasurement:
    """What measuring the link found: the model, the vehicle's current mission (when downloaded) and notes."""

    model: LinkModel
    current: Any = None
    notes: tuple[str, ...] = ()


def measure_link(link, command_rtts: list[float], *, timeout_s: float = 1.5, retries: int = 5,
                 calibration: str = "download") -> LinkMeasurement:
    """Time the link: three MISSION_REQUEST_LIST probes, then (``calibration="download"``) a timed
    download of the vehicle's mission, which the hand-over also needs to keep a running hold.
    ``command_rtts``: round trips (s) of the commands sent so far."""
    from ..link import mission as lmission

    notes: list[str] = []
    probes = [dt for dt in (mission_round_trip(link) for _ in range(3)) if dt is not None]
    rtt_cmd = statistics.median(command_rtts) if command_rtts else None
    exchange = statistics.median(probes) if probes else None
    if exchange is None and rtt_cmd is None:
        raise OperationError("the vehicle answered neither commands nor mission requests: cannot measure the "
                             "link latency (is it the right vehicle, does it need signing?)")
    if exchange is None:
        notes.append("no answer to MISSION_REQUEST_LIST: upload latency modelled from command round trips")
    exchange = exchange if exchange is not None else rtt_cmd
    rtt_cmd = rtt_cmd if rtt_cmd is not None else exchange
    current = None
    how = "probe"
    if calibration == "download":
        stamps: list[float] = []
        t0 = time.monotonic()
        try:
            current = lmission.download(link, timeout_s=timeout_s, retries=retries,
                                        progress=lambda done, total, what: stamps.append(time.monotonic()))
        except OperationError as exc:
            notes.append(f"calibration download failed ({exc}): upload latency modelled from probes")
        else:
            # the median item interval: one lost packet (a retry timeout) must not set the rate
            gaps = [b - a for a, b in zip([t0] + stamps, stamps)]
            # a short mission (home alone) gives two intervals: the probes make up the median
            exchange = max(exchange, statistics.median(gaps if len(gaps) >= 3 else gaps + probes))
            how = "download"
    # the first commands of a session are cold (tens of ms under load); a warm exchange bounds them
    rtt_cmd = min(rtt_cmd, 2.0 * exchange)
    quickest = min(command_rtts + probes) if command_rtts or probes else rtt_cmd
    return LinkMeasurement(LinkModel(exchange_s=exchange, rtt_cmd_s=rtt_cmd, calibration=how,
                                     rtt_cmd_min_s=min(quickest, rtt_cmd)), current, tuple(notes))
