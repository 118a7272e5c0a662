"""The public per-agent controller interface (controllers/interface.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.graph import paper_graph
from controllers.interface import (
    AgentControl,
    ControlCommand,
    ControllerFaultError,
    ControlLimits,
    ControlOutput,
    DesignContext,
    LinearModel,
    NeighbourSample,
    OwnMeasurement,
    References,
    Tick,
    check_controller,
    check_output,
)
from controllers.paper import A_PAPER, B_PAPER, INPUTS, STATES
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws, trim_point
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

LIMITS = ControlLimits(-0.349, 0.349)
OWN = OwnMeasurement(29.9, -2.5, 0.01, -0.08, 101.0, 30.1)


def test_the_builtin_law_is_an_agent_control_and_step_is_update():
    op = paper_operating_point(height_m=100.0)
    a, b = paper_laws(op, (-0.349, 0.349))[0], paper_laws(op, (-0.349, 0.349))[0]
    assert isinstance(a, AgentControl) and a.shared_size == 7
    assert a.tracked == frozenset({"height", "airspeed"})
    nb = {2: NeighbourSample(0.0, np.full(7, 0.01)), 3: NeighbourSample(0.0, np.zeros(7))}
    b.set_reference(height_m=105.0, airspeed_mps=31.0)
    for k in range(3):
        out = a.step(Tick(k / 40, OWN, nb, References(105.0, 31.0)))
        cmd = b.update(k / 40, OWN, nb)
        assert out.command == ControlCommand(cmd.elevator_rad, cmd.throttle, cmd.aileron_rad,
                                             cmd.rudder_rad)  # exactly the same law
        np.testing.assert_array_equal(out.shared, b.shared_vector())
    assert a.references == (105.0, 31.0)


@pytest.mark.parametrize(("command", "shared", "match"), [
    (ControlCommand(math.nan, 0.5, 0.0, 0.0), [0.0], "non-finite command"),
    (ControlCommand(0.0, math.inf, 0.0, 0.0), [0.0], "non-finite command"),
    (ControlCommand(0.0, 0.5, 0.0, 0.0), [0.0, 1.0], r"shape \(2,\), expected \(1,\)"),
    (ControlCommand(0.0, 0.5, 0.0, 0.0), [math.nan], "non-finite entry"),
    (ControlCommand(0.0, 0.5, 0.0, 0.0), ["a"], "not numeric"),
])
def test_bad_outputs_are_faults(command, shared, match):
    with pytest.raises(ControllerFaultError, match=match):
        check_output(ControlOutput(command, shared), 1, LIMITS)


def test_an_output_of_the_wrong_type_is_a_fault():
    with pytest.raises(ControllerFaultError, match="step returned tuple, not a ControlOutput"):
        check_output((0.0, 0.5), 1, LIMITS)


def test_commands_past_a_limit_are_clipped_to_it():
    cmd, shared, clipped = check_output(
        ControlOutput(ControlCommand(2.0, -0.1, -9.0, 0.1), [1.5]), 1, LIMITS)
    assert clipped and cmd == ControlCommand(0.349, 0.0, -0.35, 0.1)
    assert shared.tolist() == [1.5]
    _, _, clipped = check_output(ControlOutput(ControlCommand(0.1, 0.5, 0.0, 0.0), [1.0]), 1,
                                 LIMITS)
    assert not clipped


class HoldTrim:
    """The smallest controller: trim controls, its height as the shared vector."""

    shared_size = 1
    tracked: frozenset[str] = frozenset()

    def __init__(self, ctx: DesignContext) -> None:
        self.agent_id, self.neighbours, self.trim = ctx.agent_id, ctx.neighbours, ctx.trim
        self.seen: list[dict[int, float]] = []

    def step(self, tick: Tick) -> ControlOutput:
        self.seen.append({j: s.stamp_s for j, s in tick.neighbours.items()})
        tr = self.trim
        return ControlOutput(ControlCommand(tr.elevator0_rad, tr.throttle0, 0.0, 0.0),
                             np.array([tick.own.height_m]))


def _contexts(op):
    g = paper_graph()
    model = LinearModel(A_PAPER, B_PAPER, STATES, INPUTS)
    return [DesignContext(i, g.neighbours(i), g, trim_point(op), LIMITS, model)
            for i in g.agents]


def test_check_controller_names_what_is_wrong():
    ctx = _contexts(paper_operating_point())[0]
    assert check_controller(HoldTrim(ctx), ctx, "x") is not None
    with pytest.raises(ControllerFaultError, match="'x': built for agent 1, asked for agent 2"):
        check_controller(HoldTrim(ctx), _contexts(paper_operating_point())[1], "x")
    bad = HoldTrim(ctx)
    bad.neighbours = (4,)
    with pytest.raises(ControllerFaultError, match=r"has no link to \[4\]"):
        check_controller(bad, ctx, "x")
    bad = HoldTrim(ctx)
    bad.shared_size = 0
    with pytest.raises(ControllerFaultError, match=r"shared_size must be an integer in 1\.\.58"):
        check_controller(bad, ctx, "x")


@pytest.mark.parametrize("path", ["direct", "mavlink"])
def test_a_controller_of_the_interface_flies_both_loop_paths(path):
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 80.0, elevator_limits_rad=(-0.349, 0.349))
    ctrls = [HoldTrim(c) for c in _contexts(op)]
    loop = SimulationLoop(plant, ctrls, LoopConfig(40.0, path=path, limits=LIMITS,
                                                   references=(op.height_m, op.airspeed_mps)))
    loop.run_until(2.0)
    rec = loop.record()
    # Trimmed flight stays trimmed: exactly on the linear plant (float32 channels over
    # MAVLink move the elevator by < 3e-8 rad, far below 1e-6 m of height in 2 s).
    assert np.abs(rec.height_m - 100.0).max() < 1e-6
    assert (rec.height_ref_m == 100.0).all() and (rec.airspeed_ref_mps == 30.0).all()
    # A controller that does not report its neighbour use is recorded as -1 (not known).
    assert (rec.neighbours_used == -1).all() and (rec.neighbours_dropped[:, 1:] == -1).all()
    # Each agent gets its neighbours' vectors of the previous tick, with their stamps.
    assert ctrls[0].seen[0] == {}
    assert ctrls[0].seen[5] == pytest.approx({2: 4 / 40, 3: 4 / 40}, abs=1e-6)  # time_usec


def test_a_law_that_shares_nothing_is_no_fault():
    # shared_size = 0 (a law with no neighbours' vector, tests/test_command_delay.py's
    # damper): the empty vector passes the float32 check (an empty max raised ValueError,
    # so every step of such a law was a fault and it flew trim)
    cmd, shared, clipped = check_output(
        ControlOutput(ControlCommand(0.1, 0.5, 0.0, 0.0), np.zeros(0)), 0, LIMITS)
    assert (cmd.elevator_rad, cmd.throttle, shared.shape, clipped) == (0.1, 0.5, (0,), False)
    assert not shared.flags.writeable


def test_slot_errors_are_the_position_minus_the_slot_in_the_formation_frame():
    """Along-track, cross-track and height errors of a slot whose frame flies east
    (course +90 deg): north is then to the frame's left. Exact to 1e-12 m (rounding)."""
    import math

    from controllers.interface import SlotReference

    slot = SlotReference(north_m=10.0, east_m=200.0, height_m=100.0, velocity_north_mps=0.0,
                         velocity_east_mps=30.0, course_rad=math.pi / 2, turn_rate_rps=0.0,
                         airspeed_mps=30.0, bank_rad=0.0, along_m=-20.0, cross_m=20.0,
                         up_m=0.0)
    along, cross, up = slot.errors_m(north_m=13.0, east_m=205.0, height_m=99.0)
    assert abs(along - 5.0) < 1e-12 and abs(cross + 3.0) < 1e-12 and abs(up + 1.0) < 1e-12


def test_record_slot_errors_equal_the_slot_reference_errors_at_every_sample():
    """RunRecord.slot_errors_m is SlotReference.errors_m at each sample (1e-12 m)."""
    import numpy as np

    from controllers.interface import SlotReference
    from xrae_jsbsim import states as st
    from xrae_jsbsim.sim.record import RunRecord

    rng = np.random.default_rng(3)
    n, t = 2, 5
    states = rng.normal(0.0, 50.0, (n, t, st.N_STATES))
    slot = rng.normal(0.0, 50.0, (n, t, 3))
    frame = np.zeros((t, 6))
    frame[:, 3] = rng.uniform(-np.pi, np.pi, t)
    z = np.zeros((n, t))
    rec = RunRecord(np.arange(t) * 0.1, states, z + 30, np.zeros((n, t, 4)),
                    np.zeros((n, t, 4), bool), z, z, z.astype(bool), z, z, (False,) * n,
                    (False,) * n, np.zeros((n, t, 3)), slot_m=slot, frame=frame)
    errors = rec.slot_errors_m
    assert errors is not None
    for i in range(n):
        for k in range(t):
            ref = SlotReference(slot[i, k, 0], slot[i, k, 1], slot[i, k, 2], 0.0, 0.0,
                                frame[k, 3], 0.0, 30.0, 0.0, 0.0, 0.0, 0.0)
            x = states[i, k]
            expected = ref.errors_m(x[st.NORTH], x[st.EAST], x[st.HEIGHT])
            assert np.allclose(errors[i, k], expected, rtol=0.0, atol=1e-12)
