"""Batched laws (controllers.batch): the same commands and shared vectors as the per-agent laws.

Every test flies the per-agent laws (:class:`controllers.law.AgentLaw`, called one by
one through the interface's ``step``) and a :class:`controllers.batch.BatchLaw` built
from identical fresh laws on the same inputs, tick by tick: random states (large
enough to saturate), neighbour samples delivered one tick late with links lost and
samples missing, reference changes, a non-finite measurement. Tolerance 1e-12
(absolute on commands in rad and 0..1, relative-or-absolute on shared vectors): the
issue's; the two differ only in the order of floating-point sums (measured: at most
a few 1e-16).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from controllers.batch import OWN_COLUMNS, BatchLaw, batch_groups, own_array
from controllers.errors import LawError
from controllers.graph import paper_graph
from controllers.integral import design_paper_integral
from controllers.interface import NeighbourSample, OwnMeasurement, References, Tick
from controllers.law import AgentLaw, ControlLimits, NeighbourPolicy, TrimPoint
from xrae_jsbsim.sim.design import design
from xrae_jsbsim.sim.scenario import scenario_from_dict

#: The issue's tolerance on commands and shared vectors.
TOL = 1e-12


def _design_laws(plant: str, **controller: object) -> list[AgentLaw]:
    """Fresh laws of the design service for a 4-agent scenario on ``plant``."""
    weights = ({"R": [50.0, 50.0], "rho": 50.0} if controller.get("design") == "discrete"
               else {})
    s = scenario_from_dict({"name": "batch", "duration_s": 1.0, "plants": [plant],
                            "transport": {"kind": "direct"},
                            "controller": {**weights, **controller}})
    return design(s, plant).laws()


def _measurement(rng: np.random.Generator, trim: TrimPoint, scale: float) -> OwnMeasurement:
    return OwnMeasurement(
        u_mps=trim.u0_mps + scale * rng.normal(0.0, 2.0),
        w_mps=trim.w0_mps + scale * rng.normal(0.0, 2.0),
        q_rps=scale * rng.normal(0.0, 0.2), theta_rad=trim.theta0_rad + scale * rng.normal(0, 0.1),
        height_m=trim.height0_m + scale * rng.normal(0.0, 10.0),
        airspeed_mps=trim.airspeed0_mps + scale * rng.normal(0.0, 2.0),
        v_mps=scale * rng.normal(0.0, 1.0), p_rps=scale * rng.normal(0.0, 0.2),
        r_rps=scale * rng.normal(0.0, 0.2), phi_rad=scale * rng.normal(0.0, 0.2),
        v_air_mps=scale * rng.normal(0.0, 1.0), north_m=float(rng.normal(0.0, 100.0)),
        east_m=float(rng.normal(0.0, 100.0)), psi_rad=float(rng.normal(0.0, 1.0)))


def _fly_both(laws: list[AgentLaw], ticks: int = 60, seed: int = 1, scale: float = 0.2,
              lost_after: dict[int, float] | None = None, never: frozenset[int] = frozenset(),
              bad: tuple[int, int] | None = None, dt_s: float = 0.025) -> dict[str, float]:
    """Fly ``laws`` one by one and a batch of copies side by side; assert they agree at every
    tick; return counts of what was exercised (saturations, held, dropped samples).

    ``lost_after``: edge index -> time [s] after which nothing arrives on it; ``never``:
    edges that never deliver; ``bad``: (tick, agent index) with a NaN measurement.
    """
    batch = BatchLaw(copy.deepcopy(laws))
    rng = np.random.default_rng(seed)
    e = batch.table.n_edges
    size = laws[0].shared_size
    vectors, stamps = np.zeros((e, size)), np.full(e, np.nan)
    seen = {"saturated": 0.0, "held": 0.0, "dropped": 0.0, "max_diff": 0.0}
    refs = np.array([law.references for law in laws], float)
    for k in range(ticks):
        t = k * dt_s
        if k == ticks // 3:
            refs[1] += (10.0, 0.0)
            refs[2] += (0.0, 2.0)
        own = [_measurement(rng, law.trim, scale) for law in laws]
        if bad is not None and bad[0] == k:
            own[bad[1]] = dataclasses.replace(own[bad[1]], q_rps=math.nan)
        arr, v_air = own_array(own)
        out = batch.step(t, arr, vectors, stamps, refs, v_air)
        shared_now = []
        for i, law in enumerate(laws):
            inbox = {int(batch.edge_sender[j]): NeighbourSample(float(stamps[j]), vectors[j])
                     for j in np.nonzero(batch.edge_receiver == i)[0] if not np.isnan(stamps[j])}
            try:
                o = law.step(Tick(t, own[i], inbox, References(*refs[i])))
            except LawError:
                assert not out.ran[i]
                shared_now.append(None)
                continue
            assert out.ran[i]
            c = o.detail
            want = np.array([c.elevator_rad, c.throttle, c.aileron_rad, c.rudder_rad])
            np.testing.assert_allclose(out.commands[i], want, rtol=0, atol=TOL)
            np.testing.assert_allclose(out.shared[i], o.shared, rtol=TOL, atol=TOL)
            np.testing.assert_allclose(out.unsaturated[i], [c.elevator_unsaturated_rad,
                                                            c.throttle_unsaturated],
                                       rtol=0, atol=TOL)
            assert tuple(out.saturated[i]) == (c.elevator_saturated, c.throttle_saturated,
                                               c.aileron_saturated, c.rudder_saturated)
            nb = out.neighbours
            assert (nb.n_used[i], nb.n_held[i], nb.n_dropped[i]) == (
                len(c.neighbours_used), len(c.neighbours_held), len(c.neighbours_dropped))
            seen["max_diff"] = max(seen["max_diff"], float(np.abs(out.commands[i] - want).max()))
            seen["saturated"] += float(out.saturated[i].any())
            seen["held"] += nb.n_held[i]
            seen["dropped"] += nb.n_dropped[i]
            shared_now.append(np.asarray(o.shared))
        np.testing.assert_allclose(batch.references, [law.references for law in laws],
                                   rtol=0, atol=0)
        for j in range(e):  # what each edge delivers at the next tick (one tick late)
            sender = shared_now[int(batch.edge_sender[j]) - int(batch.agent_ids[0])]
            cut = (lost_after or {}).get(j, math.inf) < t or j in never
            if sender is not None and not cut:
                vectors[j], stamps[j] = sender, t
    return seen


@pytest.mark.parametrize(("plant", "controller"), [
    ("linear", {"kind": "distributed_integral"}),
    ("linear", {"kind": "distributed"}),
    ("linear", {"kind": "lqr", "design": "paper"}),
    ("native", {"kind": "distributed_integral", "design": "paper"}),
    ("native", {"kind": "distributed_integral", "design": "discrete"}),
    ("native", {"kind": "distributed", "design": "discrete"}),
    ("native", {"kind": "distributed_integral", "neighbour_policy": "hold_then_drop",
                "hold_s": 0.1, "stale_after_s": 0.05}),
])
def test_batch_gives_the_per_agent_commands(plant: str, controller: dict[str, object]) -> None:
    """Every kind and design of the design service, lateral loop on the native plant."""
    laws = _design_laws(plant, **controller)
    # edge 0 (agent 1's first neighbour) lost at 0.5 s, edge 3 never delivers
    seen = _fly_both(laws, lost_after={0: 0.5}, never=frozenset({3}))
    if any(law.neighbours for law in laws):  # "lqr": each agent on its own, no edge
        assert seen["dropped"] > 0  # the lost and missing links were exercised
    if controller.get("neighbour_policy") == "hold_then_drop":
        assert seen["held"] > 0


def test_batch_saturates_and_holds_its_integrators_as_the_laws_do() -> None:
    """States four times as large as above: commands clip, integrators freeze."""
    laws = _design_laws("native", kind="distributed_integral")
    seen = _fly_both(laws, scale=4.0, seed=7)
    assert seen["saturated"] > 200  # of 240 agent-ticks (measured: all 240 at this seed)


def test_batch_mixes_policies_limits_and_trims_per_agent() -> None:
    """Per-agent policies, limits and trims; a non-finite measurement skips that agent."""
    d = design_paper_integral(paper_graph())
    base = TrimPoint(29.89, -2.56, -0.0854, 100.0, 30.0, -0.05, 0.4)
    laws = []
    for i in range(1, 5):
        trim = TrimPoint(base.u0_mps + 0.1 * i, base.w0_mps, base.theta0_rad, 100.0 + i,
                         30.0, base.elevator0_rad, base.throttle0)
        limits = ControlLimits(-0.2 - 0.05 * i, 0.2 + 0.05 * i, 0.0, 0.9 + 0.02 * i)
        policy = (NeighbourPolicy.hold_then_drop(0.2, 0.05) if i % 2 else
                  NeighbourPolicy.drop(0.05))
        laws.append(AgentLaw(i, d.local_gains(i), trim, limits, policy, d.spec))
    seen = _fly_both(laws, scale=2.0, seed=3, lost_after={1: 0.3, 4: 0.6}, bad=(10, 2))
    assert seen["held"] > 0 and seen["dropped"] > 0 and seen["saturated"] > 0


def test_batch_groups_take_the_built_in_laws_and_leave_the_others() -> None:
    """A formation of built-in laws and another controller: one batch of the built-in ones."""
    laws: list[object] = list(_design_laws("linear"))
    other = object()
    laws[2] = other
    groups, rest = batch_groups(laws)
    assert len(groups) == 1 and groups[0].agent_ids.tolist() == [1, 2, 4]
    assert rest == [2]
    laws[2] = _design_laws("linear")[2]
    laws[2].step = lambda tick: None  # type: ignore[attr-defined]  # a replaced step is kept
    assert batch_groups(laws)[1] == [2]


def test_batch_refuses_what_a_law_refuses() -> None:
    laws = _design_laws("linear")
    batch = BatchLaw(laws)
    arr = np.zeros((4, len(OWN_COLUMNS)))
    vectors = np.zeros((batch.table.n_edges, batch.shared_size))
    stamps = np.full(batch.table.n_edges, np.nan)
    refs = np.array([law.references for law in laws])
    batch.step(1.0, arr, vectors, stamps, refs)
    with pytest.raises(LawError, match="time went back"):
        batch.step(0.5, arr, vectors, stamps, refs)
    with pytest.raises(LawError, match="own has shape"):
        batch.step(2.0, arr[:3], vectors, stamps, refs)
    odd = AgentLaw(1, design_paper_integral(paper_graph()).local_gains(1), laws[0].trim,
                   laws[0].limits, NeighbourPolicy.drop(),
                   design_paper_integral(paper_graph()).spec)
    with pytest.raises(LawError, match="another structure"):
        BatchLaw([odd, *_design_laws("linear", kind="distributed")[1:]])
