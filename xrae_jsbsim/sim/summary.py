"""The old name of :mod:`xrae_jsbsim.sim.evaluation.summary` (the typed summary of a run).

The evaluation layer (:mod:`xrae_jsbsim.sim.evaluation`) holds it now; this
name stays while other modules and scenario tools still import it here.
"""

from xrae_jsbsim.sim.evaluation import summary as _moved
from xrae_jsbsim.sim.evaluation.summary import *  # noqa: F403 (the same names, re-exported)

__all__ = list(_moved.__all__)
