"""Plants: N aircraft integrated together, behind one protocol.

:mod:`.protocol` (what trim, linearize and the loop need of a plant),
:mod:`.registry` (the one list of plant names, and the factories),
:mod:`.core` (what every plant does alike: saturation and its NaN rule, wind
and gust inputs with their checks, the impulse on w, crash bookkeeping,
validity), and its backends: :mod:`.native_model` and :mod:`.native_plant`
(the 6-DOF equations of the paper in numba), :mod:`.jsbsim_aircraft` and
:mod:`.jsbsim_plant` (the X-RAE1 in JSBSim: one FDM, then N aircraft) and
:mod:`.linear_plant` (model (3)). Imports only the ground floor
(:mod:`xrae_jsbsim.states`, :mod:`~xrae_jsbsim.frames`, ...).
"""

from xrae_jsbsim.plants.core import PlantInputError
from xrae_jsbsim.plants.protocol import (
    DEFAULT_PHYSICS_HZ,
    DerivativeModel,
    Plant,
    control_limits,
    initial_states,
)
from xrae_jsbsim.plants.registry import (
    NONLINEAR_PLANTS,
    PLANT_NAMES,
    derivative_model,
    make_plant,
)

__all__ = [
    "DEFAULT_PHYSICS_HZ",
    "NONLINEAR_PLANTS",
    "PLANT_NAMES",
    "DerivativeModel",
    "Plant",
    "PlantInputError",
    "control_limits",
    "derivative_model",
    "initial_states",
    "make_plant",
]
