"""Arguments and error wording shared by the commands that talk to a vehicle (upload, download, fly)."""

from __future__ import annotations

import argparse
import os
from contextlib import contextmanager
from typing import Iterator, Optional

from ..errors import InputError, OperationError

SIGNING_ENV = "LOITERPATH_SIGNING_KEY"


def add_link_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="udpin:HOST:PORT (listen), udpout:HOST:PORT (send to), tcp:HOST:PORT, tcpin:HOST:PORT, "
                        "or a serial device such as /dev/ttyUSB0 or COM3 (with --baud, or DEVICE,BAUD)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat (default 10)")
    p.add_argument("--signing-key", metavar="K", default=None,
                   help=f"MAVLink 2 signing key: 64 hex characters or a passphrase (SHA-256, as MAVProxy); "
                        f"default ${SIGNING_ENV} if set. Never printed")
    p.add_argument("--baud", type=int, default=115200,
                   help="serial baud rate (default 115200; telemetry radios usually 57600)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def signing_key(args) -> Optional[str]:
    """--signing-key, else $LOITERPATH_SIGNING_KEY (empty there: no signing); an empty option is bad input."""
    if args.signing_key is not None and not args.signing_key:
        raise InputError("--signing-key is empty: give 64 hex characters or a passphrase")
    key = args.signing_key if args.signing_key is not None else os.environ.get(SIGNING_ENV)
    return key or None


def open_link(args, progress=None):
    from ..link import connect

    if not (args.timeout > 0):  # (also NaN)
        raise InputError(f"--timeout must be > 0 s, got {args.timeout:g}")
    if args.baud <= 0:
        raise InputError(f"--baud must be a positive whole number, got {args.baud}")
    try:
        return connect(args.connect, timeout_s=args.timeout, signing_key=signing_key(args), baud=args.baud,
                       progress=progress)
    except InputError as exc:
        if str(exc).startswith(args.connect.split(",")[0]):
            raise InputError(f"--connect {exc}") from None
        raise


@contextmanager
def vehicle_session(args, bar, *, mission_touched: bool, link_progress=None) -> Iterator:
    """The open link for the ``with`` block. A :class:`~loiterpath.link.LinkError` while connecting
    becomes :func:`failure` (mission untouched), one inside the block :func:`failure` with
    ``mission_touched``; on leaving, ``bar`` is closed, then the link."""
    from ..link import LinkError

    try:
        link = open_link(args, progress=link_progress)
    except LinkError as exc:
        raise failure(exc, mission_touched=False) from exc
    try:
        try:
            yield link
        except LinkError as exc:
            raise failure(exc, mission_touched=mission_touched) from exc
        finally:
            bar.close()
    finally:
        link.close()


def failure(exc: Exception, *, mission_touched: bool) -> OperationError:
    """An OperationError whose message always says what became of the vehicle's mission."""
    from ..link.errors import PARTIAL_NOTE, UNCHANGED_NOTE

    text = str(exc)
    partial = bool(getattr(exc, "mission_may_be_partial", False)) and mission_touched
    if PARTIAL_NOTE not in text and UNCHANGED_NOTE not in text:
        if partial:
            text += f"; {PARTIAL_NOTE}"
        elif mission_touched:
            text += "; the vehicle's mission may not be the one sent: check it by download"
        else:
            text += f"; {UNCHANGED_NOTE}"
    err = OperationError(text)
    err.mission_may_be_partial = partial
    return err
