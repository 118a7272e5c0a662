"""Where the scenario's limits and checks lived before :mod:`xrae_jsbsim.sim.scenario`.

They are in the scenario package now (:mod:`~xrae_jsbsim.sim.scenario.limits`,
:mod:`~xrae_jsbsim.sim.scenario.checks`, :mod:`~xrae_jsbsim.sim.scenario.formation`);
this module re-exports the names it had, so that ``from
xrae_jsbsim.sim.scenario_checks import MAX_EVENTS`` keeps working. New code
imports from :mod:`xrae_jsbsim.sim.scenario`.
"""

from xrae_jsbsim.sim.scenario import *  # noqa: F403  (every public name of the package)
from xrae_jsbsim.sim.scenario import __all__ as __all__
