"""Reading the text file formats (plan .json, QGC .plan) with errors that name the file."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of ``path``; :class:`InputError` naming the file when unreadable or not text."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a text file ({exc.reason})") from exc
