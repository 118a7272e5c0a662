"""The simulation loop: MAVLink path against the direct path, link loss, failsafe."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from controllers.distributed import closed_loop_matrix, design_paper
from controllers.graph import paper_graph
from controllers.law import NeighbourPolicy
from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink import Network
from xrae_jsbsim.mavlink.network import agent, vehicle
from xrae_jsbsim.mavlink.protocol import mavlink2
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, LoopError, SimulationLoop

LIMITS_RAD = (-0.349, 0.349)
PHYSICS_HZ = 100.0
CONTROL_HZ = 50.0
#: Impulses on w [m/s] per agent at 1 s (the paper gives none; chosen to excite every mode).
IMPULSES_MPS = (1.0, -0.5, 0.8, -1.2)


def paper_run(path, duration_s=30.0, network=None, integral=True, height_steps=True,
              control_hz=CONTROL_HZ, physics_hz=PHYSICS_HZ, impulses_at_s=1.0,
              impulses=IMPULSES_MPS):
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, physics_hz, elevator_limits_rad=LIMITS_RAD)
    laws = paper_laws(op, LIMITS_RAD, integral=integral)
    loop = SimulationLoop(plant, laws, LoopConfig(control_hz, path=path), network=network)
    n_ticks = round(duration_s * control_hz)
    for k in range(n_ticks):
        t = k / control_hz
        if abs(t - impulses_at_s) < 1e-9:
            for i, dw in enumerate(impulses):
                plant.apply_w_impulse(i, dw)
        if height_steps and k == round(2.0 * control_hz):
            loop.set_reference(2, height_m=110.0)  # +10 m step for agent 2 at 2 s
            loop.set_reference(4, height_m=95.0)  # -5 m step for agent 4
        loop.step()
    return loop


@pytest.fixture(scope="module")
def direct_and_mavlink():
    return paper_run("direct"), paper_run("mavlink")


@pytest.mark.slow
def test_mavlink_equals_direct_within_float32(direct_and_mavlink):
    direct, mav = direct_and_mavlink
    a, b = direct.record(), mav.record()
    assert a.time_s[-1] == pytest.approx(30.0 - 1 / CONTROL_HZ)
    # Heights within 1e-3 m over 30 s (issue 5); the MAVLink fields are float32,
    # whose resolution at 100 m is 7.6e-6 m, so the difference is quantization only.
    assert np.abs(a.height_m - b.height_m).max() < 1e-3
    # Controls: float32 channels of full scale 0.349 rad resolve ~3e-8 rad;
    # the closed loop keeps the propagated difference far below 1e-4 rad.
    assert np.abs(a.controls - b.controls).max() < 1e-4
    # The same references are tracked, and the steps were actually followed.
    np.testing.assert_array_equal(a.height_ref_m[:, -1], b.height_ref_m[:, -1])
    np.testing.assert_array_equal(a.airspeed_ref_mps[:, -1], b.airspeed_ref_mps[:, -1])
    np.testing.assert_allclose(b.height_m[:, -1], [100.0, 110.0, 100.0, 95.0], atol=0.05)
    # The record holds the references the laws held: agent 2's COMMAND_LONG reached
    # its law at the tick of 2 s (float32 param1: 110 m is exact).
    k = int(np.searchsorted(b.time_s, 2.0))
    assert b.height_ref_m[1, k - 1] == 100.0 and b.height_ref_m[1, k] == 110.0
    np.testing.assert_array_equal(b.height_ref_m[:, -1], [100.0, 110.0, 100.0, 95.0])
    # Fault-free: every law used both its neighbours at every tick after the first
    # (no vector has arrived yet at t = 0), none dropped, no failsafe.
    assert (b.neighbours_used[:, 1:] == 2).all() and (b.neighbours_dropped[:, 1:] == 0).all()
    assert (b.neighbours_dropped[:, 0] == 2).all()
    assert not b.failsafe.any()


@pytest.mark.slow
def test_every_frame_went_through_the_network(direct_and_mavlink):
    _, mav = direct_and_mavlink
    c = mav.counters()
    ticks = 30 * 50
    for i in "1234":
        assert c["vehicles"][i]["commands_accepted"] == ticks  # one command per tick
        assert c["vehicles"][i]["failsafe_activations"] == 0
    assert c["links"]["agent1->agent2"]["delivered"] == ticks  # one vector per tick
    assert c["links"]["agent1->agent2"]["dropped"] == 0
    assert c["vehicles"]["2"]["command_long_accepted"] == 1
    assert c["vehicles"]["1"]["command_long_accepted"] == 0
    acks = mav.path.ground_station.acks
    assert [(s, cmd, res) for _, s, cmd, res in acks] == [
        (2, mavlink2.MAV_CMD_DO_CHANGE_ALTITUDE, mavlink2.MAV_RESULT_ACCEPTED),
        (4, mavlink2.MAV_CMD_DO_CHANGE_ALTITUDE, mavlink2.MAV_RESULT_ACCEPTED),
    ]


def _fig7_network():
    net = Network(4, paper_graph().edges, seed=7, with_gcs=True)
    net.cut(1, 2, at_s=9.2)  # both directions, as in Fig. 7
    return net


@pytest.mark.slow
def test_link_loss_through_network_equals_law_level_model():
    """Fig. 7: impulse on agent 1 at 9 s, link 1-2 lost at 9.2 s."""
    kw = {"duration_s": 20.0, "impulses_at_s": 9.0, "impulses": (2.0, 0.0, 0.0, 0.0),
          "height_steps": False}
    mav = paper_run("mavlink", network=_fig7_network(), **kw)
    direct = paper_run("direct", network=_fig7_network(), **kw)
    intact = paper_run("direct", **kw)
    a, b, c = mav.record(), direct.record(), intact.record()
    # Same response as the law-level link-loss model, within the float32 resolution.
    assert np.abs(a.height_m - b.height_m).max() < 1e-3  # [m]
    # ... and the loss matters: without it the formation (agent 2 most, 4.5 cm)
    # moves by more than 10x that tolerance.
    assert np.abs(c.height_m - b.height_m).max() > 1e-2  # [m]
    # The cut dropped every frame both ways after 9.2 s (10.8 s at 50 Hz = 540 frames).
    links = mav.counters()["links"]
    assert links["agent1->agent2"]["dropped_cut"] == 540
    assert links["agent2->agent1"]["dropped_cut"] == 540
    assert links["agent1->agent3"]["dropped"] == 0
    # Agent 1 dropped neighbour 2 (stale after 0.25 s) and kept 3.
    cmd = mav.path.agents[0].last_command
    assert cmd.neighbours_dropped == (2,)
    assert cmd.neighbours_used == (3,)
    # Agent 1 recovers: back at its 100 m demand within 1 cm at 20 s.
    assert abs(a.height_m[0, -1] - 100.0) < 0.01
    # The record says so tick by tick: agent 1 drops neighbour 2 from 0.25 s after the
    # cut (stale_after_s) on both paths; agent 4 never drops.
    for rec in (a, b):
        t = rec.time_s
        assert (rec.neighbours_dropped[0, t >= 9.2 + 0.25 + 0.021] == 1).all()
        assert (rec.neighbours_dropped[0, (t > 0.03) & (t < 9.2)] == 0).all()
        assert (rec.neighbours_dropped[3, t > 0.03] == 0).all()


@pytest.mark.slow
def test_link_loss_matches_continuous_closed_loop_of_controllers():
    """Without integral action, the sampled loop follows expm of closed_loop_matrix(lost)."""
    design = design_paper(paper_graph())
    hz = 200.0
    net = Network(4, paper_graph().edges, with_gcs=True)
    net.cut(1, 2, at_s=0.0)
    loop = paper_run("mavlink", duration_s=3.0, network=net, integral=False,
                     height_steps=False, control_hz=hz, physics_hz=hz, impulses_at_s=0.0,
                     impulses=(2.0, 0.0, 0.0, 0.0))
    rec = loop.record()
    op = paper_operating_point(height_m=100.0)
    acl = closed_loop_matrix(design, lost_links=[(1, 2)]).toarray()
    x0 = np.zeros(16)
    x0[1] = 2.0  # agent 1's w deviation [m/s]
    cols = [st.U, st.W, st.Q, st.THETA]
    trim = op.state[cols]
    worst = 0.0
    for k in range(0, len(rec.time_s), 20):
        want = (scipy.linalg.expm(acl * rec.time_s[k]) @ x0).reshape(4, 4)
        got = rec.states[:, k][:, cols] - trim
        worst = max(worst, float(np.abs(got - want)[:, 1].max()))
    # Sampling at 200 Hz with a one-tick neighbour delay and ZOH differs from the
    # continuous loop by O(dt): measured 0.013 m/s (0.6 % of the 2 m/s kick);
    # 0.03 m/s (1.5 %) bounds it with margin.
    assert worst < 0.03


@pytest.mark.slow
def test_failsafe_holds_trim_and_resumes():
    op = paper_operating_point(height_m=100.0)
    net = Network(4, paper_graph().edges, with_gcs=True)
    net.cut_link(agent(2), vehicle(2), at_s=5.0, restore_s=6.5)  # commands to vehicle 2 lost
    loop = paper_run("mavlink", duration_s=8.0, network=net, height_steps=False)
    rec = loop.record()
    t = rec.time_s
    fs = rec.failsafe[1]
    # Last command accepted at 4.98 s; timeout 0.5 s -> failsafe from the first tick after 5.48 s.
    first = t[np.argmax(fs)]
    assert first == pytest.approx(5.5, abs=1e-9)
    assert not fs[t < 5.49].any()
    assert fs[(t >= 5.5) & (t < 6.5)].all()
    assert not fs[t >= 6.5].any()  # resumed with the first command after restore
    np.testing.assert_allclose(rec.controls[1, fs], np.tile(op.controls, (fs.sum(), 1)))
    assert not rec.failsafe[[0, 2, 3]].any()
    texts = [(s, sev, txt) for _, s, sev, txt in loop.path.ground_station.statustexts]
    assert texts == [
        (2, mavlink2.MAV_SEVERITY_WARNING, "XRAE2: no valid command for 0.50 s, holding trim"),
        (2, mavlink2.MAV_SEVERITY_NOTICE, "XRAE2: commands resumed"),
    ]


def test_rates_must_divide():
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0)
    with pytest.raises(LoopError, match="multiple of control_hz"):
        SimulationLoop(plant, paper_laws(op, LIMITS_RAD), LoopConfig(30.0))


@pytest.mark.slow
def test_hold_then_drop_policy_runs_through_mavlink():
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, PHYSICS_HZ)
    laws = paper_laws(op, LIMITS_RAD, policy=NeighbourPolicy.hold_then_drop(hold_s=1.0))
    net = _fig7_network()
    loop = SimulationLoop(plant, laws, LoopConfig(CONTROL_HZ), network=net)
    loop.run_until(9.9)  # 0.7 s after the cut: agent 1 still holds 2's last vector
    assert loop.path.agents[0].last_command.neighbours_held == (2,)
    loop.run_until(10.5)  # 1.3 s after: dropped
    assert loop.path.agents[0].last_command.neighbours_dropped == (2,)
