"""The per-agent law: equivalence with K~, neighbour policies, link loss, tracking, windup."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from controllers import (
    AgentLaw,
    ControlLimits,
    IntegralSpec,
    LateralRegulator,
    LawError,
    LoopTiming,
    NeighbourPolicy,
    NeighbourSample,
    OwnMeasurement,
    PolicyKind,
    TrimPoint,
    augment,
    closed_loop_eigenvalues,
    design_paper,
    design_paper_integral,
    eigenvalue_set_distance,
    link_loss_closed_loop,
    paper_graph,
    trim_pitch_from_model,
)
from controllers.paper import A_PAPER, AIRSPEED_TRIM_MPS, B_PAPER

THETA0 = trim_pitch_from_model(A_PAPER)
V0 = AIRSPEED_TRIM_MPS
TRIM = TrimPoint(
    u0_mps=V0 * np.cos(THETA0),
    w0_mps=V0 * np.sin(THETA0),
    theta0_rad=THETA0,
    height0_m=100.0,
    airspeed0_mps=V0,
    elevator0_rad=-0.05,
    throttle0=0.6,
)
WIDE = ControlLimits(
    elevator_min_rad=-10.0, elevator_max_rad=10.0, throttle_min=-10.0, throttle_max=10.0
)
LIMITS = ControlLimits(elevator_min_rad=-0.4, elevator_max_rad=0.4)
DROP = NeighbourPolicy.drop(stale_after_s=0.1)


def measurement(x: np.ndarray, h_dev: float = 0.0) -> OwnMeasurement:
    """Absolute measurement for deviation x = (u, w, q, theta) and height deviation [m]."""
    return OwnMeasurement(
        u_mps=TRIM.u0_mps + x[0],
        w_mps=TRIM.w0_mps + x[1],
        q_rps=x[2],
        theta_rad=THETA0 + x[3],
        height_m=TRIM.height0_m + h_dev,
        airspeed_mps=V0 + np.cos(THETA0) * x[0] + np.sin(THETA0) * x[1],
    )


def laws_for(design):
    return {a: AgentLaw(a, design.local_gains(a), TRIM, WIDE, DROP) for a in design.graph.agents}


def deviation(cmd) -> np.ndarray:
    return np.array([cmd.elevator_rad - TRIM.elevator0_rad, cmd.throttle - TRIM.throttle0])


@pytest.fixture(scope="module")
def paper():
    return design_paper(paper_graph())


def test_trim_in_trim_out(paper):
    law = AgentLaw(1, paper.local_gains(1), TRIM, LIMITS, DROP)
    zero = NeighbourSample(0.0, np.zeros(4))
    cmd = law.update(0.0, measurement(np.zeros(4)), {2: zero, 3: zero})
    assert cmd.elevator_rad == pytest.approx(TRIM.elevator0_rad, abs=1e-15)
    assert cmd.throttle == pytest.approx(TRIM.throttle0, abs=1e-15)
    assert (cmd.aileron_rad, cmd.rudder_rad) == (0.0, 0.0)  # no lateral model: trim
    assert cmd.neighbours_used == (2, 3)
    np.testing.assert_allclose(law.shared_vector(), 0.0, atol=1e-14)


@pytest.mark.parametrize("lost", [(), ((1, 2),)], ids=["intact", "link 1-2 lost"])
def test_laws_reproduce_the_global_gain(paper, lost):
    rng = np.random.default_rng(3)
    x = rng.normal(scale=[1.0, 1.0, 0.1, 0.05], size=(4, 4))
    laws = laws_for(paper)
    for agent, law in laws.items():  # first round: publish states
        law.update(0.0, measurement(x[agent - 1]), {})
    shared = {a: NeighbourSample(0.0, law.shared_vector()) for a, law in laws.items()}
    du = []
    for agent, law in laws.items():
        # on a lost link both ends stop receiving: DROP removes the term
        heard = {
            j: s
            for j, s in shared.items()
            if j != agent and not any({agent, j} == set(e) for e in lost)
        }
        du.append(deviation(law.update(0.01, measurement(x[agent - 1]), heard)))
    expected = -(paper.gain_matrix(lost) @ x.ravel())
    np.testing.assert_allclose(np.concatenate(du), expected, atol=1e-12)


def test_link_1_2_loss_closed_loop_is_union_over_shifted_m(paper):
    # M' = 2 I - A(G without 1-2): eigenvalues {0.382, 1.382, 2.618, 3.618} (PAPER-NOTES 5)
    lam = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, 5) / 5.0)
    np.testing.assert_allclose(np.sort(lam), [0.382, 1.382, 2.618, 3.618], atol=5e-4)
    union = np.concatenate(
        [np.linalg.eigvals(A_PAPER - B_PAPER @ (paper.K - m * paper.K12)) for m in lam]
    )
    direct = np.linalg.eigvals(link_loss_closed_loop(paper, [(1, 2)]).toarray())
    assert eigenvalue_set_distance(direct, union) < 1e-9  # relative Hausdorff distance
    assert eigenvalue_set_distance(closed_loop_eigenvalues(paper, [(1, 2)]), union) < 1e-12
    assert np.max(direct.real) < 0.0  # the formation stays stable (Fig. 7)


def test_drop_policy_drops_stale_and_missing(paper):
    law = AgentLaw(1, paper.local_gains(1), TRIM, WIDE, DROP)
    x2 = np.array([1.0, 0.0, 0.0, 0.0])
    x3 = np.array([0.0, 1.0, 0.0, 0.0])
    own = measurement(np.zeros(4))
    fresh = law.update(1.0, own, {2: NeighbourSample(0.95, x2), 3: NeighbourSample(1.0, x3)})
    np.testing.assert_allclose(deviation(fresh), -paper.neighbour_gain @ (x2 + x3), atol=1e-14)
    stale = law.update(1.05, own, {2: NeighbourSample(0.9, x2)})  # age 0.15 s > 0.1 s; 3 missing
    assert (stale.neighbours_used, stale.neighbours_dropped) == ((), (2, 3))
    np.testing.assert_allclose(deviation(stale), 0.0, atol=1e-15)


def test_hold_then_drop_holds_for_hold_s(paper):
    policy = NeighbourPolicy.hold_then_drop(hold_s=0.5, stale_after_s=0.1)
    assert policy.kind is PolicyKind.HOLD_THEN_DROP
    law = AgentLaw(1, paper.local_gains(1), TRIM, WIDE, policy)
    x2 = np.array([0.0, 0.0, 0.0, 0.02])
    own = measurement(np.zeros(4))
    law.update(1.0, own, {2: NeighbourSample(1.0, x2)})
    held = law.update(1.3, own, {})  # age 0.3 s: stale but within hold_s
    assert held.neighbours_held == (2,)
    np.testing.assert_allclose(deviation(held), -paper.neighbour_gain @ x2, atol=1e-14)
    older = law.update(1.4, own, {2: NeighbourSample(0.5, -x2)})  # an older sample never wins
    np.testing.assert_allclose(deviation(older), -paper.neighbour_gain @ x2, atol=1e-14)
    gone = law.update(1.51, own, {})  # age 0.51 s > hold_s
    assert gone.neighbours_dropped == (2, 3)
    np.testing.assert_allclose(deviation(gone), 0.0, atol=1e-15)


def test_saturation_flags_and_unsaturated_values(paper):
    law = AgentLaw(1, paper.local_gains(1), TRIM, LIMITS, DROP)
    cmd = law.update(0.0, measurement(np.array([0.0, 0.0, 0.0, 0.5])), {})  # 0.5 rad nose up
    raw = TRIM.elevator0_rad - paper.own_gain[0] @ np.array([0.0, 0.0, 0.0, 0.5])
    assert cmd.elevator_unsaturated_rad == pytest.approx(raw, abs=1e-15)
    assert raw > 0.4  # nose up -> elevator trailing edge down beyond the limit
    assert cmd.elevator_saturated
    assert cmd.elevator_rad == 0.4
    assert not cmd.throttle_saturated
    assert LIMITS.throttle_min <= cmd.throttle <= LIMITS.throttle_max


def _simulate(design, spec, refs, t_end_s, dt_s=0.02, w_kick=2.0):
    """Four linear agents (3) with height, each run by its AgentLaw: (heights, airspeeds)."""
    plant = augment(A_PAPER, B_PAPER, IntegralSpec(outputs=("height",)))  # rows u, w, q, theta, h
    a5, b5 = plant.A[:5, :5], plant.B[:5]
    big = sla.expm(np.block([[a5, b5], [np.zeros((2, 7))]]) * dt_s)
    ad, bd = big[:5, :5], big[:5, 5:]
    laws = {a: AgentLaw(a, design.local_gains(a), TRIM, LIMITS, DROP, spec) for a in range(1, 5)}
    for a, law in laws.items():
        law.set_reference(**refs[a])
    x = np.zeros((4, 5))
    x[0, 1] = w_kick  # impulse on agent 1's w (the paper's disturbance)
    shared: dict[int, NeighbourSample] = {}
    for k in range(round(t_end_s / dt_s) + 1):
        t = k * dt_s
        cmds = {
            a: law.update(t, measurement(x[a - 1, :4], x[a - 1, 4]), shared)
            for a, law in laws.items()
        }
        shared = {a: NeighbourSample(t, law.shared_vector()) for a, law in laws.items()}
        u = np.array([deviation(cmds[a]) for a in range(1, 5)])
        x = x @ ad.T + u @ bd.T
    airspeed = V0 + np.cos(THETA0) * x[:, 0] + np.sin(THETA0) * x[:, 1]
    return TRIM.height0_m + x[:, 4], airspeed


@pytest.mark.slow
def test_agents_reach_their_height_steps_with_integral_action():
    spec = IntegralSpec()
    design = design_paper_integral(paper_graph(), spec)
    steps = {1: 5.0, 2: -3.0, 3: 2.0, 4: 0.0}
    refs = {a: {"height_m": TRIM.height0_m + s} for a, s in steps.items()}
    heights, airspeeds = _simulate(design, spec, refs, t_end_s=40.0)
    # zero steady-state error: measured residue 1e-9 after 40 s (abscissa -0.47 1/s)
    np.testing.assert_allclose(heights - TRIM.height0_m, list(steps.values()), atol=1e-6)  # [m]
    np.testing.assert_allclose(airspeeds, V0, atol=1e-6)  # back to 30 m/s


@pytest.mark.slow
def test_height_only_integral_law_tracks_height():
    spec = IntegralSpec(outputs=("height",))
    design = design_paper_integral(paper_graph(), spec)
    refs = {a: {"height_m": TRIM.height0_m + 2.0} for a in range(1, 5)}
    heights, _ = _simulate(design, spec, refs, t_end_s=70.0)
    # measured residue 1e-9 after 70 s (abscissa -0.18 1/s); airspeed is not integrated here
    np.testing.assert_allclose(heights - TRIM.height0_m, 2.0, atol=1e-6)  # [m]


def test_integrators_stop_winding_up_when_throttle_is_pinned():
    spec = IntegralSpec()
    design = design_paper_integral(paper_graph(), spec)
    law = AgentLaw(1, design.local_gains(1), TRIM, LIMITS, DROP, spec)
    law.set_reference(airspeed_mps=V0 + 15.0)  # unreachable: throttle runs to 1
    own = measurement(np.zeros(4))  # the aircraft holds trim (throttle cannot do more)
    history = []
    for k in range(400):
        cmd = law.update(0.02 * k, own, {})
        history.append((cmd.throttle_saturated, law.integrators.copy(), cmd.throttle_unsaturated))
    first = next(k for k, (sat, _, _) in enumerate(history) if sat)
    assert cmd.throttle == 1.0
    z_frozen = history[first][1]
    for sat, z, raw in history[first:]:
        assert sat
        np.testing.assert_array_equal(z, z_frozen)  # exactly no further integration
        assert raw == history[first][2]  # the demand does not keep growing
    naive = -15.0 * 0.02 * 399  # what z_V would be without anti-windup [m]
    assert abs(z_frozen[1]) < 0.1 * abs(naive)
    # a reference below the airspeed unwinds at once: the throttle leaves the limit next step
    law.set_reference(airspeed_mps=V0 - 15.0)
    steps = 0
    while law.update(0.02 * (400 + steps), own, {}).throttle_saturated:
        steps += 1
    assert steps <= 2


def _lateral_model() -> tuple[np.ndarray, np.ndarray]:
    """A small-UAV lateral model (v, p, r, phi; aileron, rudder), Aerosonde-like magnitudes."""
    A = np.array(
        [
            [-0.78, 1.42, -24.8, 9.81],
            [-3.87, -22.7, 10.7, 0.0],
            [0.78, -0.12, -1.23, 0.0],
            [0.0, 1.0, 0.04, 0.0],
        ]
    )
    B = np.array([[0.0, 1.49], [130.9, -1.43], [-5.59, -24.9], [0.0, 0.0]])
    return A, B


def test_lateral_regulator_holds_wings_level(paper):
    A, B = _lateral_model()
    lat = LateralRegulator.design(A, B, LoopTiming(40.0, 120.0))
    assert lat.spectral_radius < 1.0
    law = AgentLaw(1, paper.local_gains(1), TRIM, LIMITS, DROP, lateral=lat)
    banked = OwnMeasurement(TRIM.u0_mps, TRIM.w0_mps, 0.0, THETA0, 100.0, V0, phi_rad=0.1)
    cmd = law.update(0.0, banked, {})
    assert cmd.aileron_rad == pytest.approx(float(-(lat.K @ [0, 0, 0, 0.1])[0]), abs=1e-15)
    assert cmd.aileron_rad < 0.0  # right bank -> roll back left (positive aileron rolls right)
    big = OwnMeasurement(TRIM.u0_mps, TRIM.w0_mps, 0.0, THETA0, 100.0, V0, phi_rad=5.0)
    assert law.update(0.1, big, {}).aileron_saturated


def test_law_input_errors(paper):
    law = AgentLaw(1, paper.local_gains(1), TRIM, LIMITS, DROP)
    law.update(1.0, measurement(np.zeros(4)), {})
    with pytest.raises(LawError, match="time went back"):
        law.update(0.5, measurement(np.zeros(4)), {})
    with pytest.raises(LawError, match=r"shape \(3,\), expected \(4,\)"):
        law.update(1.1, measurement(np.zeros(4)), {2: NeighbourSample(1.1, np.zeros(3))})
    bad = measurement(np.array([0.0, np.nan, 0.0, 0.0]))  # airspeed is computed from w too
    with pytest.raises(
        LawError, match=r"non-finite input to agent 1's law \(w_mps, airspeed_mps\)"
    ):
        law.update(1.2, bad, {})
    with pytest.raises(LawError, match="no height integrator"):
        law.set_reference(height_m=120.0)
    with pytest.raises(LawError, match="not agent 2"):
        AgentLaw(2, paper.local_gains(1), TRIM, LIMITS, DROP)
    with pytest.raises(LawError, match="same IntegralSpec"):
        AgentLaw(1, paper.local_gains(1), TRIM, LIMITS, DROP, IntegralSpec())
    with pytest.raises(LawError, match="hold_s"):
        NeighbourPolicy.hold_then_drop(hold_s=0.05, stale_after_s=0.1)
    with pytest.raises(LawError, match="min < max"):
        ControlLimits(elevator_min_rad=0.1, elevator_max_rad=-0.1)
    with pytest.raises(LawError, match="4x4 / 4x2"):
        LateralRegulator.design(np.eye(3), np.ones((3, 2)), LoopTiming(40.0, 120.0))


def test_samples_from_non_neighbours_are_ignored(paper):
    law = AgentLaw(1, paper.local_gains(1), TRIM, WIDE, DROP)
    cmd = law.update(0.0, measurement(np.zeros(4)), {4: NeighbourSample(0.0, np.ones(4))})
    assert cmd.neighbours_dropped == (2, 3)
    np.testing.assert_allclose(deviation(cmd), 0.0, atol=1e-15)
