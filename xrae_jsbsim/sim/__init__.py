"""Simulation: one scenario file flown from start to result.

:mod:`.scenario` (files and their checks), :mod:`.laws` (per-agent laws
from a design), :mod:`.loop` (the control loop, MAVLink and direct paths),
:mod:`.runner` (a scenario run end to end), :mod:`.evaluation` (what a run
measured: metrics, the typed summary and its JSON Schema, the paper's
claims; built from the record, never importing the runner), :mod:`.results` and
:mod:`.plots` (what a run writes). Imports analysis, mavlink, plants,
controllers and the ground floor.
"""
