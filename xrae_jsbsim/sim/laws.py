"""Build the per-agent laws of a formation from an operating point and a design.

The bridge between :mod:`xrae_jsbsim` (operating points, plants) and
:mod:`controllers` (designs, laws): the simulation loop, the benchmark and
the tests build their laws here; the scenario runner can too.
"""

from __future__ import annotations

from controllers.distributed import DistributedDesign, design_paper
from controllers.graph import Graph, paper_graph
from controllers.integral import IntegralDesign, design_paper_integral
from controllers.law import AgentLaw, ControlLimits, NeighbourPolicy, TrimPoint
from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import control_limits

__all__ = ["aircraft_law_limits", "laws_from_design", "paper_laws", "trim_point"]


def aircraft_law_limits(elevator_limits_rad: tuple[float, float] | None = None) -> ControlLimits:
    """The law's view of the aircraft file's control limits (the ones every plant applies).

    ``elevator_limits_rad`` (min, max) [rad] overrides the elevator travel only.
    """
    lo, hi = (v.tolist() for v in control_limits(load_aircraft()))
    e_lo, e_hi = elevator_limits_rad or (lo[st.ELEVATOR], hi[st.ELEVATOR])
    return ControlLimits(
        e_lo, e_hi, lo[st.THROTTLE], hi[st.THROTTLE],
        lo[st.AILERON], hi[st.AILERON], lo[st.RUDDER], hi[st.RUDDER])


def trim_point(op: OperatingPoint) -> TrimPoint:
    """The law's view of an operating point (absolute trim values)."""
    return TrimPoint(
        u0_mps=op.u_mps,
        w0_mps=op.w_mps,
        theta0_rad=op.theta_rad,
        height0_m=op.height_m,
        airspeed0_mps=op.airspeed_mps,
        elevator0_rad=op.elevator_rad,
        throttle0=op.throttle,
    )


def laws_from_design(
    design: DistributedDesign | IntegralDesign,
    op: OperatingPoint,
    limits: ControlLimits,
    policy: NeighbourPolicy,
) -> list[AgentLaw]:
    """One :class:`AgentLaw` per agent of ``design``'s graph, agents 1..N in order."""
    spec = design.spec if isinstance(design, IntegralDesign) else None
    graph = design.distributed.graph if isinstance(design, IntegralDesign) else design.graph
    trim = trim_point(op)
    return [
        AgentLaw(i, design.local_gains(i), trim, limits, policy, spec)
        for i in range(1, graph.n_agents + 1)
    ]


def paper_laws(
    op: OperatingPoint,
    elevator_limits_rad: tuple[float, float],
    integral: bool = True,
    policy: NeighbourPolicy | None = None,
    graph: Graph | None = None,
) -> list[AgentLaw]:
    """Section V laws on the paper's graph (or ``graph``): model (3) gains about ``op``.

    ``integral`` selects the height-and-airspeed integral design; the default
    neighbour policy is DROP with the law's default staleness.
    """
    g = paper_graph() if graph is None else graph
    design: DistributedDesign | IntegralDesign = (
        design_paper_integral(g) if integral else design_paper(g)
    )
    limits = aircraft_law_limits(elevator_limits_rad)
    return laws_from_design(design, op, limits, policy or NeighbourPolicy.drop())
