"""Fixtures for the link tests: a protocol peer per test on an ephemeral loopback port."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from peer import Peer  # noqa: E402

from loiterpath.mission.items import Mission, MissionItem  # noqa: E402

HOME = (-35.363262, 149.165237, 584.0)


def make_mission(n_nav: int = 5, autopilot: str = "ardupilot", *, loiter: bool = True) -> Mission:
    """A mission with ``n_nav`` items after home (ArduPilot) or in total (PX4)."""
    items = []
    if autopilot == "ardupilot":
        items.append(MissionItem(16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2]))
    nwp = n_nav - 1 if loiter else n_nav
    for i in range(nwp):
        items.append(MissionItem(16, lat_deg=HOME[0] + 1e-4 * (i + 1), lon_deg=HOME[1] + 2e-4 * i,
                                 alt_m=100.0 + 0.25 * i))
    if loiter:
        cmd = 18 if autopilot == "ardupilot" else 19
        items.append(MissionItem(cmd, param1=2.0, param3=-123.0 if cmd == 18 else -120.0, param4=1.0,
                                 lat_deg=HOME[0] + 0.01, lon_deg=HOME[1] + 0.01, alt_m=100.0))
    return Mission(tuple(items), autopilot)


@pytest.fixture
def peer_factory():
    peers = []

    def make(**kw) -> Peer:
        p = Peer(**kw)
        p.start()
        peers.append(p)
        return p

    yield make
    for p in peers:
        p.stop()


@pytest.fixture
def linked(peer_factory):
    """(peer, link) factory: ``linked(**peer_options)``."""
    from loiterpath.link import connect

    links = []

    def make(*, client_key=None, **kw):
        p = peer_factory(**kw)
        link = connect(p.connection_string, timeout_s=5.0, signing_key=client_key)
        links.append(link)
        return p, link

    yield make
    for link in links:
        link.close()
