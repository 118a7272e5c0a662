"""The ``xrae-jsbsim`` command line.

Each subcommand lives in its own module under :mod:`xrae_jsbsim.commands`
and exposes ``register(subparsers)``, which adds its parser and sets
``func`` (called with the parsed arguments, returning the exit code).
Errors of this package (:class:`~xrae_jsbsim.errors.XraeError`) become a
one-line message on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from xrae_jsbsim.errors import XraeError

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "identify",
    "trim",
    "linearize",
    "design",
    "crosscheck",
    "run",
    "paper",
    "campaign",
)


class _Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one line (exit code 2, no usage dump)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the parser with every available subcommand registered."""
    parser = _Parser(
        prog="xrae-jsbsim",
        description="X-RAE1 formation testbed: plants, trim, linearization, "
        "distributed LQR, MAVLink scenarios.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"xrae_jsbsim.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"xrae_jsbsim.commands.{name}":
                continue  # not built yet
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args))
    except XraeError as exc:
        print(f"xrae-jsbsim {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("xrae-jsbsim: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
