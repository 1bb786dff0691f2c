"""The ``loiterpath`` command: one sub-command per module in this package.

Each module ``loiterpath.cli.<name>`` defines ``register(subparsers)`` which adds its parser (with an
example in its epilog) and sets ``func=run`` where ``run(args) -> int`` returns the exit code.
Exit codes: 0 success, 1 the operation failed (or a check failed), 2 bad input.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys
from typing import Optional, Sequence

from ..errors import InputError, OperationError

# Sub-command modules, in the order --help lists them. A module not present yet is skipped.
COMMANDS = ("demo", "solve", "plan", "tour", "upload", "download", "fly", "sim", "check", "calibrate")


#: What argparse must read as a value, not an option: anything starting "-digit" or "-.digit", so
#: "-35.36,149.16,584" and "-1e3,-2" are values (argparse's own rule takes only a plain "-35.36").
NEGATIVE_VALUE = re.compile(r"^-\.?\d")


class _Parser(argparse.ArgumentParser):
    """Every loiterpath parser (the sub-commands' too): one-line errors, negative coordinates as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE  # no option name starts with a digit

    def error(self, message: str):  # one clear line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="loiterpath",
        description="Shortest flyable path for a fixed-wing UAV to a loiter over a ground sensor.",
        epilog="example: loiterpath demo   (fly the whole pipeline on the embedded simulator)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"loiterpath {_version()}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (repeat for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue
            raise
        module.register(sub)
    return parser


def _version() -> str:
    from .. import __version__

    return __version__


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"loiterpath {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OperationError as exc:
        print(f"loiterpath {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"loiterpath {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
