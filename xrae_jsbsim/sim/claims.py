"""The old name of :mod:`xrae_jsbsim.sim.evaluation.claims` (the paper's runs and claims).

The evaluation layer (:mod:`xrae_jsbsim.sim.evaluation`) holds it now; this
name stays while other modules and scenario tools still import it here.
"""

from xrae_jsbsim.sim.evaluation import claims as _moved
from xrae_jsbsim.sim.evaluation.claims import *  # noqa: F403 (the same names, re-exported)

__all__ = list(_moved.__all__)
