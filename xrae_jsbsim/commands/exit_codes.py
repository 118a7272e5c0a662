"""The exit codes of the command line, one table for every subcommand and for the README.

A script that runs ``xrae-jsbsim`` reads what happened from the exit code
alone; the README's table "Exit codes" is :data:`EXIT_CODES` (a test reads
both). This module imports nothing, so the command line's entry point may
use it before any subcommand is loaded.

Examples
--------
>>> EXIT_CODES[EXIT_FAULTS].split(";")[0]
'completed with faults'
"""

from __future__ import annotations

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_CHECK_FAILED",
    "EXIT_CODES",
    "EXIT_DIVERGED",
    "EXIT_FAULTS",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "exit_code_help",
]

#: Every run completed without a fault (``paper``: every claim holds). The stability
#: verdict is the summary's (``formation.stable``), not the exit code's.
EXIT_OK = 0
#: ``paper`` / ``crosscheck``: a claim or a figure failed.
EXIT_CHECK_FAILED = 1
#: A bad scenario file, override, flag or plug-in: one line on stderr, nothing ran.
EXIT_BAD_INPUT = 2
#: A run diverged: a state became non-finite, left the flight envelope or hit the terrain.
EXIT_DIVERGED = 3
#: Every run completed, but with controller faults, vehicles in failsafe or refused
#: hostile frames (``run --allow-faults`` when they are expected: then 0).
EXIT_FAULTS = 4
#: Interrupted (Ctrl-C, SIGINT): 128 + 2, the shell's convention.
EXIT_INTERRUPTED = 130

#: What each code means, in the order of the README's table.
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "completed; every run completed without a fault (`paper`: every claim "
             "holds); whether it was stable is `formation.stable` in `summary.json`",
    EXIT_CHECK_FAILED: "check failed; `paper` or `crosscheck`: a claim or a figure failed",
    EXIT_BAD_INPUT: "bad input; a bad scenario file, override, flag or plug-in "
                    "(one line on stderr naming the key; nothing ran)",
    EXIT_DIVERGED: "diverged; a run left the flight envelope, became non-finite or flew "
                   "into the terrain (its results are written; `outcome` says which "
                   "aircraft, when and why)",
    EXIT_FAULTS: "completed with faults; controller faults, a vehicle in failsafe or "
                 "refused hostile frames (`run --allow-faults` expects them: then 0)",
    EXIT_INTERRUPTED: "interrupted; Ctrl-C",
}


def exit_code_help(width: int = 79) -> str:
    """The table as a subcommand's ``--help`` prints it, wrapped to ``width`` columns."""
    import textwrap

    lines = ["exit codes:"]
    for code, text in EXIT_CODES.items():
        lines += textwrap.wrap(text.replace("`", ""), width, initial_indent=f"  {code:3d}  ",
                               subsequent_indent=" " * 7)
    return "\n".join(lines)
