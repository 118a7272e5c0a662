"""Simulation: one scenario file flown from start to result.

:mod:`.scenario` (files and their checks), :mod:`.laws` (per-agent laws
from a design), :mod:`.loop` (the control loop and its :class:`~.loop.LoopConfig`),
:mod:`.control_path` (what the loop asks of a path: :mod:`.direct_path`,
:mod:`.mavlink_path`, and external agents in :mod:`.external`),
:mod:`.runner` (a scenario run end to end), :mod:`.evaluation` (what a run
measured: metrics, the typed summary and its JSON Schema, the paper's
claims; built from the record, never importing the runner), :mod:`.results` and
:mod:`.plots` (what a run writes). Imports analysis, mavlink, plants,
controllers and the ground floor.
"""
