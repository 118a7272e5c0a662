"""A command delay between the vehicles and the plant (``controller.command_delay_s``).

The delay is the time between the state a command was computed from and the
moment the plant receives it: an autopilot's computation time, a servo bus.
The loop (:mod:`xrae_jsbsim.sim.loop`) hands every command it would set on
the plant to a :class:`CommandPipe` at the physics step it was sent, and the
pipe gives it back ``delay_steps`` physics steps later. Until the first
command falls due the plant holds what it had (trim).

A plant receives commands only between physics steps, so the delay is flown
in whole physics steps: :func:`command_delay_steps` rounds the scenario's
delay to the nearest one (ties up). Rounding, not rejecting, so that a
campaign may sweep or bisect the delay with any values; every figure that
certifies the loop (the summary's ``formation.sampled_data``, the discrete
design's default design delay) uses the delay flown,
:func:`flown_command_delay_s`, which the summary also reports.

The bookkeeping is :class:`CommandDelay` (:func:`command_delay` of a scenario
on a plant), the one place that says what each part of a run takes:

- the loop holds each command :attr:`CommandDelay.loop_steps` physics steps
  (the pipe); on top of it the plant has its own effective delay
  (:data:`~xrae_jsbsim.plants.actuators.COMMAND_DELAY_STEPS`: JSBSim half a step);
- the plant flies :attr:`CommandDelay.flown_s`, their sum, which the
  sampled-data certificates take (``command_delay_s`` of the summary, with its
  two parts ``plant_command_delay_s`` and ``loop_command_delay_s``);
- the discrete design assumes :attr:`CommandDelay.design_s`:
  ``controller.design_delay_s`` where given, else the delay flown;
- the wings-level loop takes the loop's whole steps and the plant's fraction
  apart (:class:`controllers.LoopTiming`).

Examples
--------
>>> command_delay_steps(0.025, 120.0), command_delay_steps(0.005, 120.0)
(3, 1)
>>> flown_command_delay_s(0.005, 120.0)
0.008333333333333333
>>> d = CommandDelay(0.025, 120.0, plant_steps=0.5)
>>> d.loop_steps, round(d.flown_s, 12), d.design_s == d.flown_s
(3, 0.029166666667, True)
>>> pipe = CommandPipe(2)
>>> pipe.push(0, np.array([1.0]))
>>> pipe.pop_due(1) is None, pipe.pop_due(2)
(True, array([1.]))
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from xrae_jsbsim.plants.actuators import COMMAND_DELAY_STEPS

if TYPE_CHECKING:
    from xrae_jsbsim.sim.scenario import Scenario

__all__ = ["CommandDelay", "CommandPipe", "command_delay", "command_delay_steps",
           "flown_command_delay_s", "plant_command_delay_s"]


def command_delay_steps(delay_s: float, physics_hz: float) -> int:
    """The delay ``delay_s`` [s] in whole physics steps of ``1 / physics_hz`` (nearest)."""
    if not (math.isfinite(delay_s) and delay_s >= 0.0):
        raise ValueError(f"a command delay must be finite and >= 0 s, got {delay_s!r}")
    return math.floor(delay_s * float(physics_hz) + 0.5 + 1e-9)


def flown_command_delay_s(delay_s: float, physics_hz: float) -> float:
    """The command delay the loop flies [s]: ``delay_s`` rounded to whole physics steps."""
    return command_delay_steps(delay_s, physics_hz) / float(physics_hz)


def plant_command_delay_s(plant: str, physics_hz: float) -> float:
    """Effective delay [s] between a command set on ``plant`` and its effect (its own)."""
    return COMMAND_DELAY_STEPS.get(plant, 0.0) / float(physics_hz)


@dataclass(frozen=True)
class CommandDelay:
    """The command delay of one run, part by part (module docstring).

    Attributes
    ----------
    requested_s
        ``controller.command_delay_s`` as the scenario gives it [s].
    physics_hz
        Physics rate [Hz]: the loop flies the delay in whole steps of it.
    plant_steps
        The plant's own effective delay [physics steps] (JSBSim 0.5, others 0).
    design_delay_s
        ``controller.design_delay_s`` [s]; None = design for the delay flown.
    """

    requested_s: float
    physics_hz: float
    plant_steps: float = 0.0
    design_delay_s: float | None = None

    @property
    def loop_steps(self) -> int:
        """Whole physics steps the loop holds each command (the pipe's length)."""
        return command_delay_steps(self.requested_s, self.physics_hz)

    @property
    def loop_s(self) -> float:
        """The loop's part of the delay flown [s]: :attr:`loop_steps` physics steps."""
        return flown_command_delay_s(self.requested_s, self.physics_hz)

    @property
    def plant_s(self) -> float:
        """The plant's own part of the delay flown [s]."""
        return self.plant_steps / float(self.physics_hz)

    @property
    def flown_s(self) -> float:
        """What the plant flies [s]: its own delay plus the loop's."""
        return self.plant_s + self.loop_s

    @property
    def design_s(self) -> float:
        """What the discrete design assumes [s]: ``design_delay_s``, else :attr:`flown_s`."""
        return self.flown_s if self.design_delay_s is None else float(self.design_delay_s)


def command_delay(scenario: Scenario, plant: str) -> CommandDelay:
    """The :class:`CommandDelay` of a run of ``scenario`` on ``plant``."""
    c = scenario.controller
    return CommandDelay(float(c.command_delay_s), float(scenario.physics_hz),
                        COMMAND_DELAY_STEPS.get(plant, 0.0), c.design_delay_s)


class CommandPipe:
    """First in, first out: commands pushed at physics step g come out at g + ``delay_steps``.

    Parameters
    ----------
    delay_steps
        The delay [physics steps], >= 1 (a zero delay needs no pipe).
    """

    def __init__(self, delay_steps: int) -> None:
        if not (isinstance(delay_steps, int) and delay_steps >= 1):
            raise ValueError(f"delay_steps must be an integer >= 1, got {delay_steps!r}")
        self.delay_steps = delay_steps
        self._queue: deque[tuple[int, np.ndarray]] = deque()

    def push(self, step: int, controls: np.ndarray) -> None:
        """Send ``controls`` (copied) at physics step ``step``; steps must not decrease."""
        due = step + self.delay_steps
        if self._queue and due < self._queue[-1][0]:
            raise ValueError(f"command sent at step {step} after one sent later")
        self._queue.append((due, np.array(controls, dtype=float)))

    def pop_due(self, step: int) -> np.ndarray | None:
        """The newest command due at or before physics step ``step`` (None: none fell due)."""
        out = None
        queue = self._queue
        while queue and queue[0][0] <= step:
            out = queue.popleft()[1]
        return out

    def due_between(self, first: int, last: int) -> bool:
        """Whether a command falls due at a physics step in ``[first, last]``."""
        return any(first <= due <= last for due, _ in self._queue)

    def __len__(self) -> int:
        return len(self._queue)
