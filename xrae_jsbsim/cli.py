"""The ``xrae-jsbsim`` command line.

Each subcommand lives in its own module under :mod:`xrae_jsbsim.commands`
and exposes ``register(subparsers)``, which adds its parser and sets
``func`` (called with the parsed arguments, returning the exit code).
Errors of this package (:class:`~xrae_jsbsim.errors.XraeError`) become a
one-line message on stderr and exit code 2, never a traceback; Ctrl-C is
exit code 130. ``--version`` prints the installed distribution's version;
every subcommand's ``--help`` ends with examples (:data:`EXAMPLES`).

``--log-level`` (before or after the subcommand; default WARNING) sets what
the console shows of the package's log records (one line each, ``warning:
...``); the package's loggers themselves pass INFO and above whatever it says,
so that each results folder's ``run.log`` holds the run's INFO records. The
handler is the command line's: it is removed again when :func:`main` returns
(the library itself configures none).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import logging
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import NoReturn

from xrae_jsbsim.errors import XraeError

__all__ = ["COMMAND_MODULES", "EXAMPLES", "LOG_LEVELS", "build_parser", "main", "version"]

#: Values of ``--log-level``, most verbose first.
LOG_LEVELS: tuple[str, ...] = ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL")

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
    "agent",
)


#: Examples shown at the end of each subcommand's ``--help``.
EXAMPLES: dict[str, tuple[str, ...]] = {
    "identify": ("xrae-jsbsim identify", "xrae-jsbsim identify --json"),
    "trim": ("xrae-jsbsim trim", "xrae-jsbsim trim --plant jsbsim --airspeed 25 --altitude 500"),
    "linearize": ("xrae-jsbsim linearize", "xrae-jsbsim linearize --plant jsbsim --json"),
    "design": ("xrae-jsbsim design", "xrae-jsbsim design --graph ring:8 --integral",
               "xrae-jsbsim design --graph complete:300 --allow-large-runs"),
    "crosscheck": ("xrae-jsbsim crosscheck", "xrae-jsbsim crosscheck --json"),
    "run": ("xrae-jsbsim run scenarios/paper_fig7_link_loss.toml --plant linear",
            "xrae-jsbsim run scenarios/gust_field.toml --set duration_s=10 --out results/gust10",
            "xrae-jsbsim run scenarios/grid_100_native.toml --transport direct --realtime 2"),
    "paper": ("xrae-jsbsim paper", "xrae-jsbsim paper --plants linear,native --out results/p"),
    "campaign": ("xrae-jsbsim campaign scenarios/campaigns/link_recovery.toml",
                 "xrae-jsbsim campaign scenarios/campaigns/impulse_margin.toml --report-only"),
    "agent": ("xrae-jsbsim agent scenarios/paper_fig7_link_loss.toml --id 1 --port 15001 "
              "--plant linear  # port printed by: xrae-jsbsim run ... --agents external",),
}


def version() -> str:
    """The installed ``xrae-jsbsim`` distribution's version (``unknown`` when not installed)."""
    try:
        return importlib.metadata.version("xrae-jsbsim")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


class _ConsoleFormatter(logging.Formatter):
    """``warning: message``; below WARNING the logger's name too (``debug: xrae_jsbsim.sim...``)."""

    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        level = record.levelname.lower()
        return (f"{level}: {text}" if record.levelno >= logging.WARNING
                else f"{level}: {record.name}: {text}")


@contextmanager
def _console_logging(level_name: str) -> Iterator[None]:
    """Log records at ``level_name`` and above to stderr while the command runs."""
    level = logging.getLevelNamesMapping()[level_name]
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(level)
    handler.setFormatter(_ConsoleFormatter("%(message)s"))
    package = logging.getLogger("xrae_jsbsim")
    root = logging.getLogger()
    before = package.level
    package.setLevel(min(level, logging.INFO))  # run.log keeps INFO whatever the console shows
    root.addHandler(handler)
    try:
        yield
    finally:
        root.removeHandler(handler)
        package.setLevel(before)


def _log_level(text: str) -> str:
    """argparse type of ``--log-level``: a level name, any case."""
    name = text.upper()
    if name not in LOG_LEVELS:
        raise argparse.ArgumentTypeError(f"{text!r} is not one of {', '.join(LOG_LEVELS)}")
    return name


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
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    log_help = "log records shown on the console (default WARNING; run.log keeps INFO)"
    parser.add_argument("--log-level", type=_log_level, default="WARNING", metavar="LEVEL",
                        help=f"{log_help}: {', '.join(LOG_LEVELS)}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"xrae_jsbsim.commands.{name}").register(sub)
    for subcommand in sub.choices.values():  # also after it: run ... --log-level DEBUG
        subcommand.add_argument("--log-level", type=_log_level, default=argparse.SUPPRESS,
                                metavar="LEVEL", help=log_help)
    for name, examples in EXAMPLES.items():
        command = sub.choices.get(name)
        if command is not None:
            command.formatter_class = argparse.RawDescriptionHelpFormatter
            before = f"{command.epilog}\n\n" if command.epilog else ""
            command.epilog = before + "examples:\n" + "\n".join(f"  {e}" for e in examples)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with _console_logging(args.log_level):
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
