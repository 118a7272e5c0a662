"""Delay margins of a distributed design in the digital loop it flies in.

:func:`loop_margins` takes a design (:class:`~controllers.distributed.DistributedDesign`,
:class:`~controllers.integral.IntegralDesign` or
:class:`~controllers.discrete.DiscreteDesign`), the continuous model of the
aircraft it is evaluated on (default: the design's own model; pass a plant's
linearization to see what that aircraft does with the same gains), optional
first-order actuator lags, and the loop timing. It returns the sampled-data
spectral radius at the timing's delay, with the graph whole and with the lost
links removed (M's diagonal kept at a: the neighbour terms of a lost link are
dropped), and the delay margins for both neighbour timings
(:mod:`controllers.sampled`).

Integral action is modelled as the law runs it: the law integrates
``z_k = z_{k-1} + T (y_k - y_ref)`` at the ticks (``integrators = "law"``);
``"continuous"`` treats the integrators as continuous plant states instead
(the two give delay margins within 0.001 ms of each other for the paper's
design at 40 Hz).

Examples
--------
>>> from controllers.distributed import design_paper
>>> from controllers.graph import paper_graph
>>> from controllers.sampled import FormationTiming
>>> m = loop_margins(design_paper(paper_graph()), FormationTiming(40.0, 0.0, "fresh"))
>>> round(m.delay_margin_fresh_s * 1e3, 1), round(m.delay_margin_one_tick_old_s * 1e3, 1)
(9.7, 6.8)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from controllers.distributed import DistributedDesign
from controllers.errors import DesignParameterError
from controllers.graph import Graph, Link
from controllers.integral import IntegralDesign, augment
from controllers.sampled import (
    INTEGRATOR_MODES,
    DelayMargin,
    FormationTiming,
    InternalModel,
    delay_margin,
    sampled_agent,
    spectral_radius,
    with_actuators,
)

__all__ = ["LoopMargins", "SampledLaw", "loop_margins", "sampled_law", "spectral_radii"]



class _HasSampledLaw(Protocol):
    """A design that knows its own sampled law (the discrete design)."""

    def sampled_law(
        self, A: np.ndarray | None, B: np.ndarray | None,
        actuator_time_constants_s: Sequence[float] | None,
    ) -> SampledLaw: ...


@dataclass(frozen=True)
class SampledLaw:
    """Everything :func:`controllers.sampled.sampled_agent` needs for one design on one aircraft.

    Attributes
    ----------
    A, B
        Continuous states s of the loop (plant, h, actuator lags, continuous integrators).
    law_states
        Leading states of s in the law's vector.
    integrator_rows
        C of the law's integrators (p x n_s), or None.
    own_gain, neighbour_gain
        The law's gains on its vector.
    graph
        Communication graph of the design.
    internal
        States the law propagates itself (actuator estimates, commands in flight).
    actuator_time_constants_s
        Lags of the loop's actuators [s] (None: ideal).
    design_delay_s
        Command delay the design assumed [s]; the stable interval is searched around it.
    """

    A: np.ndarray
    B: np.ndarray
    law_states: int
    integrator_rows: np.ndarray | None
    own_gain: np.ndarray
    neighbour_gain: np.ndarray
    graph: Graph
    internal: InternalModel | None = None
    actuator_time_constants_s: tuple[float, ...] | None = None
    design_delay_s: float = 0.0


def sampled_law(
    design: DistributedDesign | IntegralDesign | SampledLaw | _HasSampledLaw,
    A: np.ndarray | None = None,
    B: np.ndarray | None = None,
    actuator_time_constants_s: Sequence[float] | None = None,
    integrators: str = "law",
) -> SampledLaw:
    """The loop of ``design``'s law on the aircraft (A, B) (default: the design's model).

    A, B are the 4-state longitudinal model ``u, w, q, theta`` (for integral
    action it is augmented with h as the design was). A :class:`SampledLaw`
    is returned as it is (a law built by hand, e.g. a decentralized LQR).
    """
    if integrators not in INTEGRATOR_MODES:
        raise DesignParameterError(
            f"unknown integrator model {integrators!r}; choose one of {INTEGRATOR_MODES}"
        )
    if isinstance(design, SampledLaw):
        return design
    if not isinstance(design, (DistributedDesign, IntegralDesign)):
        return design.sampled_law(A, B, actuator_time_constants_s)
    if isinstance(design, IntegralDesign):
        d = design.distributed
        if A is None or B is None:
            A_s, B_s, C = d.A, d.B, design.model.C
        else:
            model = augment(A, B, design.spec)
            A_s, B_s, C = model.A, model.B, model.C
        n_law = A_s.shape[0]
        if integrators == "law":
            n_law = design.model.n_proportional
            A_s, B_s, C = A_s[:n_law, :n_law], B_s[:n_law], C[:, :n_law]
        rows: np.ndarray | None = C if integrators == "law" else None
    else:
        d = design
        A_s = d.A if A is None else np.asarray(A, dtype=float)
        B_s = d.B if B is None else np.asarray(B, dtype=float)
        n_law, rows = A_s.shape[0], None
    A_a, B_a = with_actuators(A_s, B_s, actuator_time_constants_s)
    if rows is not None:
        rows = np.hstack([rows, np.zeros((rows.shape[0], A_a.shape[0] - A_s.shape[0]))])
    taus = None if actuator_time_constants_s is None else tuple(
        float(t) for t in actuator_time_constants_s)
    return SampledLaw(A_a, B_a, n_law, rows, d.own_gain, d.neighbour_gain, d.graph, None, taus)


@dataclass(frozen=True)
class LoopMargins:
    """Sampled-data stability of one design in one loop (see :func:`loop_margins`).

    Attributes
    ----------
    control_hz
        Control rate [Hz].
    command_delay_s
        Delay the spectral radii are computed at [s].
    neighbour_timing
        Timing of the spectral radii (``"fresh"`` or ``"one_tick_old"``).
    actuator_time_constants_s
        First-order lag per input [s] (None: ideal actuators).
    spectral_radius
        Largest |eigenvalue| of the formation's transition matrix, graph whole.
    spectral_radius_after_faults
        The same with ``lost_links`` removed (= spectral_radius when none).
    lost_links
        Links removed for the second figure.
    stable
        Both radii < 1.
    delay_margin_s
        Delay margin at the loop's neighbour timing, graph whole [s]: the largest
        command delay of the interval of stable delays around ``design_delay_s``.
    min_stable_delay_s
        Lower end of that interval [s] (0 for a design that assumed no delay).
    design_delay_s
        The delay the design assumed (0 for the continuous-time designs) [s].
    delay_margin_fresh_s, delay_margin_one_tick_old_s
        Delay margins with fresh / one-tick-old neighbour vectors, graph whole [s].
    delay_margin_after_faults_s
        Delay margin at the loop's timing with ``lost_links`` removed [s].
    delay_margin_found
        False when a margin is only a lower bound (no loss of stability below 4 T).
    """

    control_hz: float
    command_delay_s: float
    neighbour_timing: str
    actuator_time_constants_s: tuple[float, ...] | None
    spectral_radius: float
    spectral_radius_after_faults: float
    lost_links: tuple[Link, ...]
    stable: bool
    delay_margin_s: float
    min_stable_delay_s: float
    design_delay_s: float
    delay_margin_fresh_s: float
    delay_margin_one_tick_old_s: float
    delay_margin_after_faults_s: float
    delay_margin_found: bool

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (lists for tuples)."""
        out = asdict(self)
        out["lost_links"] = [list(e) for e in self.lost_links]
        taus = self.actuator_time_constants_s
        out["actuator_time_constants_s"] = None if taus is None else list(taus)
        return out


def _links(lost_links: Iterable[Link]) -> tuple[Link, ...]:
    return tuple(sorted({(min(i, j), max(i, j)) for i, j in lost_links}))


def _radii(law: SampledLaw, timing: FormationTiming, mu: np.ndarray, mu_lost: np.ndarray
           ) -> tuple[float, float]:
    agent = sampled_agent(law.A, law.B, timing, law_states=law.law_states,
                          integrator_rows=law.integrator_rows, internal=law.internal)
    r = spectral_radius(agent, law.own_gain, law.neighbour_gain, mu)
    same = mu_lost is mu
    return r, r if same else spectral_radius(agent, law.own_gain, law.neighbour_gain, mu_lost)


def spectral_radii(
    design: DistributedDesign | IntegralDesign | SampledLaw | _HasSampledLaw,
    timing: FormationTiming,
    A: np.ndarray | None = None,
    B: np.ndarray | None = None,
    actuator_time_constants_s: Sequence[float] | None = None,
    lost_links: Iterable[Link] = (),
    integrators: str = "law",
) -> tuple[float, float]:
    """Spectral radius of ``design``'s sampled formation, graph whole and without ``lost_links``."""
    law = sampled_law(design, A, B, actuator_time_constants_s, integrators)
    lost = _links(lost_links)
    mu = law.graph.adjacency_eigenvalues()
    return _radii(law, timing, mu, law.graph.remove_links(lost).adjacency_eigenvalues()
                  if lost else mu)


def loop_margins(
    design: DistributedDesign | IntegralDesign | SampledLaw | _HasSampledLaw,
    timing: FormationTiming,
    A: np.ndarray | None = None,
    B: np.ndarray | None = None,
    actuator_time_constants_s: Sequence[float] | None = None,
    lost_links: Iterable[Link] = (),
    integrators: str = "law",
) -> LoopMargins:
    """Spectral radii and delay margins of ``design`` flown in the loop ``timing``."""
    law = sampled_law(design, A, B, actuator_time_constants_s, integrators)
    lost = _links(lost_links)
    mu = law.graph.adjacency_eigenvalues()
    mu_lost = law.graph.remove_links(lost).adjacency_eigenvalues() if lost else mu

    def margin(eigs: np.ndarray, neighbours: str) -> DelayMargin:
        return delay_margin(law.A, law.B, law.own_gain, law.neighbour_gain, eigs,
                            FormationTiming(timing.control_hz, 0.0, neighbours),
                            law_states=law.law_states, integrator_rows=law.integrator_rows,
                            internal=law.internal, reference_delay_s=law.design_delay_s)

    fresh, old = margin(mu, "fresh"), margin(mu, "one_tick_old")
    own = fresh if timing.neighbours == "fresh" else old
    after = margin(mu_lost, timing.neighbours) if lost else own
    r, r_lost = _radii(law, timing, mu, mu_lost)
    return LoopMargins(
        control_hz=float(timing.control_hz),
        command_delay_s=float(timing.delay_s),
        neighbour_timing=timing.neighbours,
        actuator_time_constants_s=law.actuator_time_constants_s,
        spectral_radius=r,
        spectral_radius_after_faults=r_lost,
        lost_links=lost,
        stable=bool(r < 1.0 and r_lost < 1.0),
        delay_margin_s=own.delay_margin_s,
        min_stable_delay_s=own.min_stable_delay_s,
        design_delay_s=law.design_delay_s,
        delay_margin_fresh_s=fresh.delay_margin_s,
        delay_margin_one_tick_old_s=old.delay_margin_s,
        delay_margin_after_faults_s=after.delay_margin_s,
        delay_margin_found=fresh.found and old.found and after.found,
    )
