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
    "EXIT_UNSTABLE",
    "exit_code_help",
]

#: Every run completed without a fault and no run's verdict is "not stable" (``paper``:
#: every claim holds). A run too short to judge (``formation.stable`` null) is not a
#: bad verdict: its reason is on stderr.
EXIT_OK = 0
#: ``paper`` / ``crosscheck``: a claim or a figure failed; ``run``: a claim the scenario
#: declares (``[[claims]]``) is not met.
EXIT_CHECK_FAILED = 1
#: A bad scenario file, override, flag or plug-in: one line on stderr, nothing ran; or
#: results that could not be written (a full disk): one line, the previous results whole.
EXIT_BAD_INPUT = 2
#: A run diverged: a state became non-finite, left the flight envelope or hit the terrain.
EXIT_DIVERGED = 3
#: Every run completed, but with controller faults, vehicles in failsafe or refused
#: hostile frames (``run --allow-faults`` when they are expected: then 0).
EXIT_FAULTS = 4
#: Every run completed without a fault, but a run's verdict is not stable
#: (``formation.stable`` false: unstable, unstable by the model, a limit cycle;
#: ``formation.stability_verdict`` and ``stability_reasons`` say which and why).
EXIT_UNSTABLE = 5
#: Interrupted (Ctrl-C, SIGINT): 128 + 2, the shell's convention.
EXIT_INTERRUPTED = 130

#: What each code means, in the order of the README's table.
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "completed; every run completed without a fault and none was judged not "
             "stable (`paper`: every claim holds); a run too short to judge "
             "(`formation.stable` null) says so on stderr",
    EXIT_CHECK_FAILED: "check failed; `paper` or `crosscheck`: a claim or a figure failed; "
                       "`run`: a claim of the scenario's `[[claims]]` is not met (each one "
                       "line on stderr; `summary.json`'s `claims` block)",
    EXIT_BAD_INPUT: "bad input; a bad scenario file, override, flag or plug-in "
                    "(one line on stderr naming the key; nothing ran), or results that "
                    "could not be written (a full disk, a file size limit: one line; the "
                    "previous results stay whole)",
    EXIT_DIVERGED: "diverged; a run left the flight envelope, became non-finite or flew "
                   "into the terrain (its results are written; `outcome` says which "
                   "aircraft, when and why)",
    EXIT_FAULTS: "completed with faults; controller faults, a vehicle in failsafe or "
                 "refused hostile frames (`run --allow-faults` expects them: then 0)",
    EXIT_UNSTABLE: "not stable; every run completed without a fault, but a run's "
                   "`formation.stable` is false (unstable, unstable by the model or a limit "
                   "cycle: `formation.stability_verdict` says which)",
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
