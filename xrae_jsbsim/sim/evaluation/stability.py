"""Sampled-data stability of the loop a run actually flies (summary ``formation.sampled_data``).

The loop: control at ``control_hz``, commands held (ZOH), neighbour vectors
one tick old (the loop delivers the vectors of ``t_{k-1}`` at tick k), and a
command delay that depends on the plant (:func:`plant_command_delay_s`):

- ``linear`` and ``native`` apply a command from the tick it was computed: 0.
- ``jsbsim``: half a physics step, :data:`JSBSIM_INPUT_DELAY_STEPS`, the
  one value of :data:`xrae_jsbsim.plants.actuators.COMMAND_DELAY_STEPS`
  (why and how it was measured is written there);

plus the run's own ``controller.command_delay_s`` (``extra_delay_s``).

The figures are those of :func:`controllers.margins.loop_margins` for the
gains flown, on the plant's own linearization (model (3) for the linear plant).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from controllers.margins import loop_margins
from controllers.sampled import FormationTiming
from xrae_jsbsim.plants.actuators import COMMAND_DELAY_STEPS

__all__ = ["JSBSIM_INPUT_DELAY_STEPS", "flown_loop_margins", "plant_command_delay_s"]

#: Effective delay of a command on the JSBSim plant [physics steps] (module docstring).
JSBSIM_INPUT_DELAY_STEPS: float = COMMAND_DELAY_STEPS["jsbsim"]


def plant_command_delay_s(plant: str, physics_hz: float) -> float:
    """Effective delay [s] between a command set on ``plant`` and its effect."""
    return COMMAND_DELAY_STEPS.get(plant, 0.0) / float(physics_hz)


def flown_loop_margins(
    design: Any,
    plant: str,
    physics_hz: float,
    control_hz: float,
    A: np.ndarray,
    B: np.ndarray,
    lost_links: Sequence[tuple[int, int]] = (),
    actuator_time_constants_s: Sequence[float] | None = None,
    extra_delay_s: float = 0.0,
) -> dict[str, Any]:
    """JSON-ready spectral radius and delay margins of ``design`` in the run's loop.

    ``design`` is anything :func:`controllers.margins.loop_margins` takes; A, B
    the plant's longitudinal linearization; ``extra_delay_s`` the command delay
    the run's loop adds on top of the plant's own (the flown
    ``controller.command_delay_s``, :func:`~xrae_jsbsim.sim.command_delay.
    flown_command_delay_s`). ``command_delay_s`` of the result is their sum,
    ``plant_command_delay_s`` and ``loop_command_delay_s`` the two parts.
    """
    delay = plant_command_delay_s(plant, physics_hz) + float(extra_delay_s)
    timing = FormationTiming(float(control_hz), delay, "one_tick_old")
    m = loop_margins(design, timing, A, B, actuator_time_constants_s, lost_links)
    out = m.as_dict()
    out["model"] = f"{plant} linearization" if plant != "linear" else "model (3)"
    out["plant_command_delay_s"] = plant_command_delay_s(plant, physics_hz)
    out["loop_command_delay_s"] = float(extra_delay_s)
    return out
