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

from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from xrae_jsbsim.plants.core import PlantInputError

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


def __getattr__(name: str) -> Any:
    """``PlantInputError``, imported from :mod:`.core` when first asked for.

    The core compiles with numba (which loads scipy): reading the plant names
    (:mod:`.registry`) must not pay for it, so that checking a scenario file
    and the command line stay cheap (tests/test_cli_imports.py).
    """
    if name == "PlantInputError":
        from xrae_jsbsim.plants.core import PlantInputError

        return PlantInputError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
