"""The design service: trim, linear models, gains, laws and certificates of a scenario.

- :mod:`~xrae_jsbsim.sim.design.models`: the one trim and linearization per
  condition (plant, planet, airspeed, height);
- :mod:`~xrae_jsbsim.sim.design.service`: :func:`design` ``(scenario, plant)``,
  a frozen :class:`Design` cached on :class:`DesignKey`;
- :mod:`~xrae_jsbsim.sim.design.report`: the ``xrae-jsbsim design`` reports
  (the paper's design on a graph, and its sampled-data certificates).
"""

from xrae_jsbsim.sim.design.models import (
    RunError,
    longitudinal_model,
    model_linearization,
    paper_condition_model,
    trim_operating_point,
)
from xrae_jsbsim.sim.design.service import (
    Controller,
    Design,
    DesignKey,
    design,
    design_key,
    lateral_timing,
)

__all__ = [
    "Controller",
    "Design",
    "DesignKey",
    "RunError",
    "design",
    "design_key",
    "lateral_timing",
    "longitudinal_model",
    "model_linearization",
    "paper_condition_model",
    "trim_operating_point",
]
