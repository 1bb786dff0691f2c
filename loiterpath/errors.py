"""Exceptions shared by every layer.

``InputError`` is bad input from a user (the CLI exits 2 with its message); ``OperationError`` is a
failure of something that was tried (the CLI exits 1). Both carry a message meant for a person.
"""

from __future__ import annotations


class LoiterpathError(Exception):
    """Base class of loiterpath's own errors."""


class InputError(LoiterpathError, ValueError):
    """Bad input: the message names the argument and what is wrong with it."""


class OperationError(LoiterpathError, RuntimeError):
    """An operation (upload, flight, file write, ...) failed; the message says what happened."""
