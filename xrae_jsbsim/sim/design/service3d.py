"""The design service's ``controller.kind = "distributed_3d"``: the full-motion design.

:func:`design_3d_of` makes :func:`controllers.formation3d.design_3d` for a
:class:`~xrae_jsbsim.sim.design.service.DesignKey`: on the full-motion model
of the plant (``design_model = "plant"``) or of the linear plant (model (3)
with the native lateral block, ``"paper"``:
:func:`~xrae_jsbsim.sim.design.models.full_motion_plant_model`), in the
scenario's form (``design = "discrete"``: the control rate, the delay designed
for and the four actuators' lags; ``"paper"``: continuous), with the plant's
steady-turn feedforward (:func:`~xrae_jsbsim.sim.design.models.turn_feedforward`).
:func:`abscissa_3d` and :func:`sampled_data_3d` are the run summary's design
figures of it: the union's abscissa (the equivalent ``ln(radius) control_hz``
for the discrete form) and the sampled-data radius and delay margins on the
plant's own full-motion model at the delay it flies.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from controllers.discrete import DiscreteSpec
from controllers.distributed import closed_loop_eigenvalues
from controllers.formation3d import DEFAULT_WEIGHTS_3D, Design3D, design_3d
from controllers.graph import Graph
from xrae_jsbsim.sim.command_delay import CommandDelay
from xrae_jsbsim.sim.design.models import full_motion_plant_model, turn_feedforward
from xrae_jsbsim.sim.scenario import ControllerSpec


class DesignKey(Protocol):
    """What of :class:`xrae_jsbsim.sim.design.service.DesignKey` the full-motion design reads."""

    @property
    def plant(self) -> str: ...
    @property
    def planet(self) -> str: ...
    @property
    def airspeed_mps(self) -> float: ...
    @property
    def height_m(self) -> float: ...
    @property
    def actuators(self) -> str: ...
    @property
    def actuator_time_constants_s(self) -> tuple[float, float]: ...
    @property
    def surface_lag_rps(self) -> float: ...
    @property
    def control_hz(self) -> float: ...
    @property
    def physics_hz(self) -> float: ...
    @property
    def delay(self) -> CommandDelay: ...
    @property
    def controller(self) -> ControllerSpec: ...
    @property
    def graph(self) -> Graph: ...

__all__ = ["DesignKey", "abscissa_3d", "actuator_lags_3d", "design_3d_of", "sampled_data_3d"]


def actuator_lags_3d(key: DesignKey) -> tuple[float, float, float, float]:
    """(elevator, throttle, aileron, rudder) first-order lags [s] of the loop; 0 when ideal.

    Elevator and throttle as the height designs take them; aileron and rudder
    the servos' ``1 / surface_lag_rps`` when the actuators are realistic.
    """
    elev, thr = key.actuator_time_constants_s
    surf = 1.0 / key.surface_lag_rps if key.actuators == "realistic" else 0.0
    return (float(elev), float(thr), surf, surf)


def design_3d_of(key: DesignKey) -> dict[str, Any]:
    """gains, distributed, flown, integral and feedforward of the full-motion design of ``key``.

    Raises
    ------
    ControllersError
        From the design (a, b, weights, stabilizability).
    RunError
        No steady turn of the plant for the feedforward.
    """
    c = key.controller
    source = key.plant if c.design_model == "plant" else "linear"
    model = full_motion_plant_model(source, key.airspeed_mps, key.height_m, key.planet)
    spec = (DiscreteSpec(float(key.control_hz), key.delay.design_s, actuator_lags_3d(key))
            if c.design == "discrete" else None)
    made = design_3d(model, key.graph, DEFAULT_WEIGHTS_3D, spec, c.a, c.b)
    return {"gains": tuple(made.local_gains(i) for i in key.graph.agents),
            "distributed": made.distributed, "flown": made, "integral": None,
            "feedforward": turn_feedforward(key.plant, key.airspeed_mps, key.height_m,
                                            key.planet)}


def abscissa_3d(design: Design3D, lost: tuple[tuple[int, int], ...]) -> float:
    """Spectral abscissa [1/s] of the design's own loop with ``lost`` cut.

    The discrete form's is ``ln(spectral radius) * control_hz`` (fresh neighbour vectors).
    """
    d = design.distributed
    eigs = closed_loop_eigenvalues(d, [e for e in lost if d.graph.has_link(*e)])
    if design.spec is None:
        return float(np.max(eigs.real))
    rho = float(np.max(np.abs(eigs)))
    return math.log(rho) * design.spec.control_hz if rho > 0.0 else -math.inf


def sampled_data_3d(key: DesignKey, design: Design3D, lost: tuple[tuple[int, int], ...]
                    ) -> dict[str, Any]:
    """Spectral radius and delay margins of the slot laws on the plant's own full-motion
    model, with the loop's actuators, at the delay the plant flies, with ``lost`` cut."""
    from xrae_jsbsim.sim.evaluation.stability import flown_loop_margins

    own = full_motion_plant_model(key.plant, key.airspeed_mps, key.height_m, key.planet)
    out = flown_loop_margins(design, key.plant, float(key.physics_hz), float(key.control_hz),
                             own.A, own.B, list(lost), actuator_lags_3d(key), key.delay.loop_s)
    out["model"] = f"{key.plant} full-motion model"
    return out
