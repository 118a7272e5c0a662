"""The full-motion model, Theorem 4.1 on it, its certificates and the slot law (issue 27).

Tolerances are beside each check with where they come from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from linear3d import fly_linear

from controllers.discrete import DiscreteSpec
from controllers.distributed import closed_loop_eigenvalues
from controllers.errors import DesignParameterError, LawError
from controllers.formation3d import certify_3d, design_3d
from controllers.full_motion import FULL_STATES, full_motion_model, kinematic_rows
from controllers.graph import grid, paper_graph, random_geometric, ring
from controllers.interface import OwnMeasurement, SlotReference, Tick
from controllers.law import NeighbourPolicy
from controllers.law3d import SlotLaw, TurnFeedforward
from controllers.sampled import FormationTiming
from xrae_jsbsim.analysis.linearize import FD_STEPS, full_motion
from xrae_jsbsim.sim.design.models import model_linearization
from xrae_jsbsim.sim.laws import aircraft_law_limits, trim_point

K = FULL_STATES.index
#: The loop the discrete design is made for: 40 Hz, 25 ms, realistic servo and motor lags.
SPEC = DiscreteSpec(40.0, 0.025, (0.04, 0.04, 0.02, 0.02))


@pytest.fixture(scope="module")
def native():
    lin = model_linearization("native", 30.0, 100.0)
    return lin, full_motion(lin)


@pytest.fixture(scope="module")
def discrete(native):
    return design_3d(native[1], paper_graph(), spec=SPEC)


@pytest.fixture(scope="module")
def certificates(native, discrete):
    """{form: (design, certificate with link 1-2 lost)} of the paper graph."""
    cont = design_3d(native[1], paper_graph())
    return {"continuous": (cont, certify_3d(cont, lost_links=[(1, 2)])),
            "discrete": (discrete, certify_3d(discrete, lost_links=[(1, 2)]))}


def test_kinematic_rows_in_closed_form_match_the_finite_differences(native):
    """d(cross)/d(psi) = V0, d(psi)/dr = 1/cos(theta0), d(along)/du = cos(theta0), ...

    Central differences of sin/cos with step h err by V0 h^2 / 6 = 5e-6 for the
    angles (h = 1e-3 rad, V0 = 30 m/s); 1e-6 of margin on top.
    """
    _lin, fm = native
    u0, w0, th0 = fm.u0_mps, fm.w0_mps, fm.theta0_rad
    v0 = math.hypot(u0, w0)
    tol = v0 * FD_STEPS["psi"] ** 2 / 6.0 + 1e-6
    A = fm.A
    assert A[K("cross"), K("psi")] == pytest.approx(v0, abs=tol)
    assert A[K("psi"), K("r")] == pytest.approx(1.0 / math.cos(th0), abs=1e-9)
    assert A[K("along"), K("u")] == pytest.approx(math.cos(th0), abs=1e-9)
    assert A[K("along"), K("w")] == pytest.approx(math.sin(th0), abs=1e-9)
    assert A[K("along"), K("theta")] == pytest.approx(0.0, abs=tol)  # level trim: alpha = theta
    assert A[K("cross"), K("v")] == pytest.approx(1.0, abs=1e-9)
    assert A[K("cross"), K("phi")] == pytest.approx(-w0, abs=tol)
    assert A[K("up"), K("theta")] == pytest.approx(v0, abs=tol)
    rows = kinematic_rows(u0, w0, th0)
    fd = A[[K("psi"), K("along"), K("cross"), K("up")]]
    assert np.max(np.abs(fd - rows)) <= tol


def test_blocks_model_is_the_finite_difference_model_but_for_the_density_gradient(native):
    """The model from the two blocks and the kinematics equals the plant's full Jacobian
    except the u, w, q rows' height column (air density falls with height: 9.4e-4 1/s on
    w' at 100 m, which the blocks leave out) and the kinematic rows' FD error (5e-6)."""
    lin, fm = native
    bl = full_motion_model(lin.longitudinal.A, lin.longitudinal.B, lin.lateral.A,
                           lin.lateral.B, fm.u0_mps, fm.w0_mps, fm.theta0_rad)
    diff = np.abs(bl.A - fm.A)
    diff[[K("u"), K("w"), K("q")], K("up")] = 0.0
    assert diff.max() <= 1e-5
    assert np.abs(fm.A[[K("u"), K("w"), K("q")], K("up")]).max() < 1e-3
    assert np.array_equal(bl.B, fm.B)


@pytest.mark.slow
@pytest.mark.parametrize("form", ["continuous", "discrete"])
def test_identities_union_and_cost_ratio(certificates, form):
    """PAPER-NOTES section 5 on the 3D gain to 1e-9 (ARE solvers' accuracy, measured
    1e-14 continuous, 2e-12 discrete); the union of the blocks' eigenvalues equals the dense
    formation's to 1e-10; the distributed cost is at least the centralized optimum and
    within 1 % of it (measured 1.0001)."""
    d, c = certificates[form]
    assert d.solved == "n_min"
    assert c.identity_relative_error < 1e-9
    assert c.disagreement_identity_relative_error < 1e-9
    assert c.gain_identity_relative_error < 1e-9
    assert c.eigenvalue_match_error is not None and c.eigenvalue_match_error < 1e-10
    assert c.cost_ratio is not None and 1.0 - 1e-9 <= c.cost_ratio < 1.01
    assert c.stable
    if form == "continuous":
        assert c.spectral_bound < 0.0 and c.spectral_bound_after_faults < 0.0
    else:
        assert c.spectral_bound < 1.0 and c.spectral_bound_after_faults < 1.0


def test_blocks_give_the_n_min_gain(native):
    """The two single-agent AREs give the N_min-agent ARE's K and K12 (relative 1e-8: the
    DARE solvers' accuracy on a 69-state problem, measured 2e-12)."""
    full = design_3d(native[1], paper_graph(), spec=SPEC, solve="n_min")
    split = design_3d(native[1], paper_graph(), spec=SPEC, solve="blocks")
    for name in ("K", "K12"):
        a, b = getattr(full.distributed, name), getattr(split.distributed, name)
        assert np.linalg.norm(a - b) <= 1e-8 * np.linalg.norm(a)
    with pytest.raises(DesignParameterError, match="solve"):
        design_3d(native[1], paper_graph(), solve="bogus")


@pytest.mark.slow
def test_sampled_data_radius_and_delay_margin(discrete):
    """At 40 Hz with 25 ms and the design's lags the loop is stable (radius < 1), whole and
    without link 1-2, with a delay margin above the 25 ms designed for."""
    c = certify_3d(discrete, timing=FormationTiming(40.0, 0.025, "one_tick_old"))
    assert c.loop is not None and c.loop.stable
    assert c.loop.spectral_radius < 1.0 and c.loop.spectral_radius_after_faults < 1.0
    assert c.loop.delay_margin_s > 0.025


def test_closed_loop_poles_of_the_linear_loop(native, discrete):
    """The linear closed loop's poles: the continuous and discrete forms of the same weights
    decay at nearly the same slowest rate (ln(radius) 40 Hz against the abscissa, within
    5 % of each other: ZOH and 25 ms of delay on a 0.18 1/s mode)."""
    cont = closed_loop_eigenvalues(design_3d(native[1], paper_graph()).distributed)
    disc = closed_loop_eigenvalues(discrete.distributed)
    abscissa = float(np.max(cont.real))
    equivalent = math.log(float(np.max(np.abs(disc)))) * 40.0
    assert abscissa < 0.0
    assert equivalent == pytest.approx(abscissa, rel=0.05)


def _laws(design, policy=None):
    trim = trim_point(model_linearization("native", 30.0, 100.0).operating_point)
    pol = NeighbourPolicy.drop() if policy is None else policy
    return trim, [SlotLaw(i, design.local_gains(i), trim, aircraft_law_limits(), pol,
                          design.internal) for i in design.graph.agents]


def _gust(t_s: float) -> float:
    """1 - cos gust of 3 m/s from the east, 5 s to 7 s."""
    return 1.5 * (1.0 - math.cos(math.pi * (t_s - 5.0))) if 5.0 <= t_s < 7.0 else 0.0


def test_impulses_on_w_and_lateral_gust_back_within_1_m_in_10_s(native, discrete):
    """The paper's impulses on w (0.8, -0.6, 0.5, -0.4 m/s at 1-4 s) and a 3 m/s lateral
    gust (5-7 s) on the linear closed loop: every aircraft back within 1 m of its slot within
    10 s of the last disturbance (measured: the last time above 1 m is 8.0 s, peak 2.1 m)."""
    trim, laws = _laws(discrete)
    kicks = [(1, 1.0, K("w"), 0.8), (2, 2.0, K("w"), -0.6), (3, 3.0, K("w"), 0.5),
             (4, 4.0, K("w"), -0.4)]
    run = fly_linear(native[1], laws, trim, 17.0, kicks=kicks, wind_e_mps=_gust)
    err = run.slot_error_norm_m()
    assert err.max() > 1.0  # the disturbances did move the aircraft off their slots
    assert err[:, run.t_s >= 15.0].max() < 1.0


def test_link_loss_flies_on_what_it_still_receives(native, discrete):
    """Link 1-2 cut from the start (agents 1 and 2 never hear each other): after the
    impulses and the gust every aircraft is still back within 1 m of its slot in 10 s."""
    trim, laws = _laws(discrete)
    kicks = [(1, 1.0, K("w"), 0.8), (2, 2.0, K("w"), -0.6)]

    class Cut(SlotLaw):
        def step(self, tick):
            gone = {1: 2, 2: 1}.get(self.agent_id)
            seen = {j: s for j, s in tick.neighbours.items() if j != gone}
            return super().step(Tick(tick.t_s, tick.own, seen, tick.references, tick.slot))

    cut = [Cut(law.agent_id, law.gains, law.trim, law.limits, law.policy, law.internal)
           for law in laws]
    run = fly_linear(native[1], cut, trim, 17.0, kicks=kicks, wind_e_mps=_gust)
    err = run.slot_error_norm_m()
    assert err.max() > 1.0
    assert err[:, run.t_s >= 15.0].max() < 1.0
    out = cut[0].step(Tick(17.0, _own(trim), {}, None, _slot(trim)))  # type: ignore[arg-type]
    assert out.detail.neighbours_dropped == (2, 3)


def _own(trim):
    return OwnMeasurement(trim.u0_mps, trim.w0_mps, 0.0, trim.theta0_rad, trim.height0_m,
                          trim.airspeed0_mps, north_m=360.0)


def _slot(trim, bank=0.0, rate=0.0):
    return SlotReference(360.0, 0.0, trim.height0_m, 30.0, 0.0, 0.0, rate, 30.0, bank,
                         0.0, 0.0, 0.0)


def test_the_law_at_its_slot_commands_trim_and_refuses_a_tick_without_slot(discrete):
    """On its slot at trim, the law commands trim (to 1e-12 rad) and shares zeros."""
    trim, laws = _laws(discrete)
    out = laws[0].step(Tick(0.0, _own(trim), {}, None, _slot(trim)))  # type: ignore[arg-type]
    c = out.command
    assert c.elevator_rad == pytest.approx(trim.elevator0_rad, abs=1e-12)
    assert c.throttle == pytest.approx(trim.throttle0, abs=1e-12)
    assert abs(c.aileron_rad) < 1e-12 and abs(c.rudder_rad) < 1e-12
    assert np.abs(out.shared).max() < 1e-12 and out.shared.size == discrete.shared_size
    with pytest.raises(LawError, match="slot"):
        laws[1].step(Tick(0.0, _own(trim), {}, None))  # type: ignore[arg-type]


def test_turn_feedforward_is_even_in_pitch_and_odd_in_roll_controls():
    """Interpolated linearly in |bank|; aileron and rudder change sign with the bank."""
    ff = TurnFeedforward((0.0, 0.2, 0.4), (0.0, 0.01, 0.04), (0.0, -0.01, -0.03),
                         (0.0, 0.02, 0.06), (0.0, 0.001, 0.002), (0.0, -0.002, -0.004))
    th, du = ff.at(0.3)
    assert th == pytest.approx(0.025, abs=1e-15)
    assert du.tolist() == pytest.approx([-0.02, 0.04, 0.0015, -0.003], abs=1e-15)
    th_l, du_l = ff.at(-0.3)
    assert th_l == th and du_l[:2].tolist() == du[:2].tolist()
    assert du_l[2:].tolist() == (-du[2:]).tolist()
    with pytest.raises(LawError):
        TurnFeedforward((0.1, 0.2), (0, 0), (0, 0), (0, 0), (0, 0), (0, 0))


@pytest.mark.slow
@pytest.mark.parametrize("graph", [ring(1000), grid(25, 40), random_geometric(1000, 0.08, 1)],
                         ids=["ring", "grid", "rgg"])
def test_scale_to_1000_agents(native, graph):
    """1,000 agents: the gain from the two single-agent AREs (design time independent of N;
    measured 0.1 s against 0.35 s for 4 agents by the N_min ARE), the certificate from
    the adjacency eigenvalues (1,000 blocks of 23 states, never the 23,000-state matrix):
    stable, whole and with a link lost, and the identity by construction (1e-12)."""
    d = design_3d(native[1], graph, spec=SPEC, solve="blocks")
    assert d.solved == "blocks" and d.design_time_s < 10.0  # 0.1 s measured, loaded machine
    c = certify_3d(d, lost_links=[graph.edges[0]])
    assert c.stable and c.spectral_bound < 1.0 and c.spectral_bound_after_faults < 1.0
    assert c.eigenvalue_match_error is None  # no dense formation at 23,000 states
    assert c.identity_relative_error < 1e-12


def test_speed_steady_state_is_level_flight_1_mps_faster(native):
    """The speed feedforward solves u' = w' = q' = 0, up' = 0, along' = 1 m/s of the model
    (residual 1e-12: one 5x5 solve); faster flight needs more throttle and less pitch."""
    from controllers.full_motion import speed_steady_state

    fm = native[1]
    du, dw, dth, de, dt = speed_steady_state(fm)
    x = np.zeros(len(FULL_STATES))
    x[[K("u"), K("w"), K("theta")]] = du, dw, dth
    xdot = fm.A @ x + fm.B @ np.array([de, dt, 0.0, 0.0])
    rows = [K("u"), K("w"), K("q"), K("up")]
    assert np.abs(xdot[rows]).max() < 1e-12
    assert xdot[K("along")] == pytest.approx(1.0, abs=1e-12)
    assert dt > 0.0 and dth < 0.0


def test_acceleration_steady_state_is_level_flight_gaining_1_mps_per_s(native):
    """The acceleration feedforward solves u' = cos(alpha0), w' = sin(alpha0) (1 m/s^2 along
    the trim's velocity), q' = 0, up' = 0, along' = 0 (residual 1e-12: one 5x5 solve); it
    is mostly throttle: about 1 / X_throttle (X_throttle = B[u, throttle] = 1.444 1/s^2)."""
    import math

    from controllers.full_motion import acceleration_steady_state

    fm = native[1]
    du, dw, dth, de, dt = acceleration_steady_state(fm)
    x = np.zeros(len(FULL_STATES))
    x[[K("u"), K("w"), K("theta")]] = du, dw, dth
    xdot = fm.A @ x + fm.B @ np.array([de, dt, 0.0, 0.0])
    alpha0 = math.atan2(fm.w0_mps, fm.u0_mps)
    assert xdot[K("u")] == pytest.approx(math.cos(alpha0), abs=1e-12)
    assert xdot[K("w")] == pytest.approx(math.sin(alpha0), abs=1e-12)
    assert np.abs(xdot[[K("q"), K("up"), K("along")]]).max() < 1e-12
    assert dt == pytest.approx(1.0 / fm.B[K("u"), 1], rel=0.05)
