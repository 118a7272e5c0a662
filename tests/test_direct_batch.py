"""The direct path with batched laws (sim.direct_batch) flies as every law called on its own.

Each test flies one scenario twice on the direct path, batched (the default) and
per-agent (``LoopConfig(batch=False)``), and compares the records and the fault logs.
Tolerance 1e-9 on states (the issue's for the paper's direct-path results; measured
differences are below 1e-12 here: the batch and the laws differ only in the order of
floating-point sums); the counts and flags compare exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from controllers.interface import ControlOutput, Tick
from xrae_jsbsim.faults import CONTROLLER_FAULT, LINK_CUT
from xrae_jsbsim.mavlink.network import Network
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

LIMITS_RAD = (-0.4363, 0.4363)
#: The issue's tolerance on the direct path's results.
TOL = 1e-9


class Wrapped:
    """A plug-in-like controller (not an AgentLaw) delegating to a built-in law; faults
    from ``fault_from_s`` to ``fault_to_s``."""

    def __init__(self, law: Any, fault_from_s: float = np.inf, fault_to_s: float = np.inf
                 ) -> None:
        self.law = law
        self.agent_id, self.neighbours = law.agent_id, law.neighbours
        self.shared_size, self.tracked = law.shared_size, law.tracked
        self.window = (fault_from_s, fault_to_s)

    def step(self, tick: Tick) -> ControlOutput:
        if self.window[0] <= tick.t_s < self.window[1]:
            raise RuntimeError("sensor bus timeout")
        out = self.law.step(tick)
        return ControlOutput(out.command, out.shared)  # no detail: counts unknown


def _fly(batch: bool, wrap: int | None = None) -> SimulationLoop:
    op = paper_operating_point(height_m=100.0)
    laws: list[Any] = list(paper_laws(op, LIMITS_RAD))
    if wrap is not None:
        laws[wrap - 1] = Wrapped(laws[wrap - 1], 0.5, 0.75)
    plant = LinearPlant(op, 4, 120.0, elevator_limits_rad=LIMITS_RAD)
    net = Network(4, [(1, 2), (1, 3), (2, 4), (3, 4)], with_gcs=True)
    net.cut(1, 2, at_s=0.6)
    net.cut(3, 4, at_s=0.8, restore_s=1.2, both=False)
    config = LoopConfig(40.0, path="direct", batch=batch,
                        references=(op.height_m, op.airspeed_mps))
    loop = SimulationLoop(plant, laws, config, network=net)
    loop.run_until(0.3)
    for i, dw in enumerate((1.0, -0.5, 0.8, -1.2)):
        loop.plant.apply_w_impulse(i, dw)
    loop.run_until(0.5)
    loop.set_reference(2, height_m=110.0, airspeed_mps=31.0)
    loop.run_until(2.0)
    return loop


def _same(a: SimulationLoop, b: SimulationLoop) -> None:
    ra, rb = a.record(), b.record()
    np.testing.assert_allclose(ra.states, rb.states, rtol=0, atol=TOL)
    np.testing.assert_allclose(ra.controls, rb.controls, rtol=0, atol=TOL)
    for name in ("saturated", "failsafe", "neighbours_used", "neighbours_dropped",
                 "height_ref_m", "airspeed_ref_mps"):
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name), err_msg=name)
    fa = [(f.kind, f.source, f.count, f.first.t_s, f.last.t_s, f.last.message)
          for f in a.faults()]
    fb = [(f.kind, f.source, f.count, f.first.t_s, f.last.t_s, f.last.message)
          for f in b.faults()]
    assert fa == fb


def test_batched_direct_path_flies_as_the_per_agent_one() -> None:
    batched, alone = _fly(True), _fly(False)
    assert batched.path.slots and batched.path.rest == []
    assert not alone.path.slots
    _same(batched, alone)
    cuts = {f.source: f.count for f in batched.faults() if f.kind == LINK_CUT}
    # 1-2 both ways from 0.6 s to 2.0 s (56 ticks each), 3->4 over [0.8, 1.2) (16 ticks)
    assert cuts == {"agent1->agent2": 56, "agent2->agent1": 56, "agent3->agent4": 16}
    assert (batched.record().neighbours_dropped > 0).any()


@pytest.mark.parametrize("wrap", [1, 3])
def test_a_mixed_formation_batches_the_built_in_laws(wrap: int) -> None:
    """Agent ``wrap`` is another controller, faulting for 0.25 s; the rest are batched."""
    batched, alone = _fly(True, wrap), _fly(False, wrap)
    assert batched.path.rest == [wrap - 1]
    assert sorted(batched.path.slots[0].batch.agent_ids.tolist()) == sorted(
        set(range(1, 5)) - {wrap})
    _same(batched, alone)
    faults = {f.source: f.count for f in batched.faults() if f.kind == CONTROLLER_FAULT}
    assert faults == {f"agent {wrap}": 10}  # 0.5 <= t < 0.75 at 40 Hz
    used = batched.record().neighbours_used[wrap - 1]
    assert (used == -1).sum() == used.size - 10  # a plug-in: unknown; faulted: none used
    assert (used[20:30] == 0).all()
