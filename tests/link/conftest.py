"""Fixtures for the link tests: a protocol peer per test on an ephemeral loopback port."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from peer import Peer  # noqa: E402

from link_support import HOME, make_mission  # noqa: E402,F401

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
