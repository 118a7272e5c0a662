"""The rival formation rules of examples/ (plane_follow.py, paparazzi_formation.py) and their
shared inner loops (rival_inner.py): each rule against hand-made ticks in closed form, the
interface check, and short flights on the native plant (benchmarks/formation_bare_loop.py)."""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.graph import paper_graph
from controllers.interface import (
    ControlLimits,
    DesignContext,
    LinearModel,
    NeighbourSample,
    OwnMeasurement,
    References,
    SlotReference,
    Tick,
    TrimPoint,
    check_controller,
)
from controllers.lateral import LATERAL_INPUTS, LATERAL_STATES
from controllers.paper import A_PAPER, B_PAPER, INPUTS, STATES

ROOT = Path(__file__).resolve().parent.parent
#: The rivals' scenario: a V of four through a turn (examples/formation_rivals.toml).
EXAMPLES_SCENARIO = ROOT / "examples" / "formation_rivals.toml"
for _folder in (ROOT / "examples", ROOT / "benchmarks"):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))
rival_inner = importlib.import_module("rival_inner")
plane_follow = importlib.import_module("plane_follow")
paparazzi = importlib.import_module("paparazzi_formation")

G = 9.80665
#: The lateral model of controllers/lateral.py's example (X-RAE1 near 30 m/s).
A_LAT = np.array([[-0.9, -2.6, -29.9, 9.77], [-4.35, -26.0, 12.3, 0.0],
                  [0.88, -3.39, -1.38, 0.0], [0.0, 1.0, -0.086, 0.0]])
B_LAT = np.array([[2.0, 5.1], [177.0, -2.4], [6.8, -33.6], [0.0, 0.0]])
TRIM = TrimPoint(29.89, -2.56, math.atan2(-2.56, 29.89), 100.0, 30.0, 0.0, 0.5)
LIMITS = ControlLimits(-0.35, 0.35)
#: V of four (along, cross, up) [m]: leader, left, right, far right.
V_SLOTS = ((0.0, 0.0, 0.0), (-20.0, -20.0, 0.0), (-20.0, 20.0, 0.0), (-40.0, 40.0, 0.0))


def _contexts(params: dict[str, float] | None = None) -> list[DesignContext]:
    g = paper_graph()
    lon = LinearModel(A_PAPER, B_PAPER, STATES, INPUTS)
    lat = LinearModel(A_LAT, B_LAT, LATERAL_STATES, LATERAL_INPUTS)
    return [DesignContext(i, g.neighbours(i), g, TRIM, LIMITS, lon, lat, 40.0,
                          {"params": dict(params or {})}) for i in g.agents]


def _own(north_m: float = 0.0, east_m: float = 0.0, height_m: float = 100.0,
         airspeed_mps: float = 30.0, psi_rad: float = 0.0) -> OwnMeasurement:
    """Level flight on ``psi_rad`` at ``airspeed_mps`` (body u only, over ground)."""
    return OwnMeasurement(u_mps=airspeed_mps, w_mps=0.0, q_rps=0.0, theta_rad=0.0,
                          height_m=height_m, airspeed_mps=airspeed_mps, north_m=north_m,
                          east_m=east_m, psi_rad=psi_rad)


def _slot(along_m: float, cross_m: float, up_m: float = 0.0, course_rad: float = 0.0
          ) -> SlotReference:
    """A slot of a frame whose reference point is at the origin, 100 m up, flying north."""
    c, s = math.cos(course_rad), math.sin(course_rad)
    return SlotReference(along_m * c - cross_m * s, along_m * s + cross_m * c, 100.0 + up_m,
                         30.0 * c, 30.0 * s, course_rad, 0.0, 30.0, 0.0, along_m, cross_m,
                         up_m)


def _shared(own: OwnMeasurement, slot: SlotReference, **override: float) -> np.ndarray:
    vector = rival_inner.shared_state(own, slot)
    for name, value in override.items():
        vector[rival_inner.SHARED_FIELDS.index(name)] = value
    return vector


def _tick(t_s: float, own: OwnMeasurement, slot: SlotReference,
          neighbours: dict[int, NeighbourSample]) -> Tick:
    return Tick(t_s, own, neighbours, References(100.0, 30.0), slot)


# ---------------------------------------------------------------- shared pieces
def test_ground_velocity_rotates_the_body_velocity_by_heading_and_pitch() -> None:
    own = OwnMeasurement(30.0, 2.0, 0.0, 0.1, 100.0, 30.0, psi_rad=math.radians(30.0))
    vn, ve, vu = rival_inner.ground_velocity(own)
    # level heading 30 deg, pitch 0.1 rad: horizontal u cos(theta) + w sin(theta), up
    # u sin(theta) - w cos(theta) (exact for phi = 0)
    horizontal = 30.0 * math.cos(0.1) + 2.0 * math.sin(0.1)
    assert vn == pytest.approx(horizontal * math.cos(math.radians(30.0)), abs=1e-12)
    assert ve == pytest.approx(horizontal * math.sin(math.radians(30.0)), abs=1e-12)
    assert vu == pytest.approx(30.0 * math.sin(0.1) - 2.0 * math.cos(0.1), abs=1e-12)


def test_lateral_steady_state_is_a_coordinated_turn_of_the_model() -> None:
    inner = rival_inner.InnerLoops(_contexts()[0], {})
    x, u = inner.lateral_steady_state(math.radians(20.0))
    # A x + B u = 0 with v = 0 and the demanded bank (tolerance: a 4x4 solve, 1e-12)
    assert np.abs(A_LAT @ x + B_LAT @ u).max() < 1e-12
    assert x[0] == 0.0 and x[3] == pytest.approx(math.radians(20.0), abs=0.0)
    # the yaw rate balances gravity in v' (-29.9 r + 9.77 phi + ...): about g phi / V
    assert x[2] == pytest.approx(9.77 * math.radians(20.0) / 29.9, rel=0.05)


def test_longitudinal_steady_state_holds_the_demanded_airspeed_level() -> None:
    inner = rival_inner.InnerLoops(_contexts()[0], {})
    x, u = inner.longitudinal_steady_state(2.0)
    assert np.abs((A_PAPER @ x + B_PAPER @ u)[:3]).max() < 1e-9  # u', w', q' = 0
    assert float(inner.v_row @ x) == pytest.approx(2.0, abs=1e-12)  # dV
    assert float(inner.h_row @ x) == pytest.approx(0.0, abs=1e-12)  # level


def test_course_loop_banks_at_the_feedforward_rate_and_stops_at_the_limit() -> None:
    inner = rival_inner.InnerLoops(_contexts()[0], {"bank_max_deg": 30.0})
    w = G * math.tan(math.radians(20.0)) / 30.0
    on_course = inner.bank_demand(_own(), rival_inner.Guidance(0.0, 100.0, 30.0, w))
    assert on_course == pytest.approx(math.radians(20.0), abs=1e-12)
    far = inner.bank_demand(_own(), rival_inner.Guidance(math.pi / 2, 100.0, 30.0, 0.0))
    assert far == pytest.approx(math.radians(30.0), abs=0.0)


# ---------------------------------------------------------------- plane follow
def _follower(agent: int = 2, **params: float):
    ctx = _contexts(params)[agent - 1]
    return plane_follow.factory(ctx), ctx


def test_plane_follow_targets_the_leader_or_the_neighbour_nearest_it() -> None:
    ctxs = _contexts()
    # paper graph 1-2, 1-3, 2-4, 3-4: 2 and 3 follow 1; 4 follows 2 (1 hop from 1, lower id)
    assert [plane_follow.target_of(c, 1) for c in ctxs] == [None, 1, 1, 2]
    assert [plane_follow.target_of(c, 4) for c in ctxs] == [2, 4, 4, None]


@pytest.mark.parametrize(("roll_deg", "y_m"), [(20.0, -20.0), (20.0, 20.0), (-20.0, 20.0),
                                               (-20.0, -20.0), (30.0, -40.0)])
def test_plane_follow_speed_schedule_in_a_turn_is_r_minus_y_over_r(roll_deg: float,
                                                                    y_m: float) -> None:
    law, _ = _follower(2)
    roll = math.radians(roll_deg)
    radius = 30.0**2 / (G * math.tan(roll))  # signed: positive turning right
    ratio, turning = law.turn_ratio(
        rival_inner.NeighbourState.read(np.array(
            [0, 0, 100, 30, 0, 0, roll, 0, 0, 0, 30, 0, 0, 0], dtype=float), 0.0),
        _own(), y_m)
    assert turning
    assert ratio == pytest.approx((radius - y_m) / radius, rel=1e-12)
    outside = (roll > 0) == (y_m < 0)
    assert (ratio > 1.0) == outside  # the outside aircraft flies faster


def test_plane_follow_demands_the_scaled_airspeed_on_its_offset_point() -> None:
    # follower 2 exactly at its offset point (20 m behind, 20 m left) of a leader
    # banked 20 deg right: outside, airspeed 30 (R + 20) / R; the two speed PIDs add
    # 2.5e-4 of the change (FOLLP_*_P) and their I terms: within 2e-3 m/s
    law, _ = _follower(2)
    leader_own, leader_slot = _own(), _slot(0.0, 0.0)
    roll = math.radians(20.0)
    radius = 30.0**2 / (G * math.tan(roll))
    vec = _shared(leader_own, leader_slot, roll_rad=roll)
    tick = _tick(0.0, _own(-20.0, -20.0), _slot(-20.0, -20.0), {1: NeighbourSample(0.0, vec)})
    out = law.step(tick)
    guidance = out.detail["guidance"]
    assert guidance.airspeed_mps == pytest.approx(30.0 * (radius + 20.0) / radius, abs=2e-3)
    assert guidance.height_m == pytest.approx(100.0, abs=1e-12)
    # with the applet's literal line the ratio scales the distance term only: at zero
    # along-track distance the demand stays the target's airspeed (within 2e-3 m/s)
    literal, _ = _follower(2, ratio_scales_airspeed=0.0)
    g0 = literal.step(tick).detail["guidance"]
    assert g0.airspeed_mps == pytest.approx(30.0, abs=2e-3)


def test_plane_follow_extrapolates_the_target_by_velocity_times_age() -> None:
    law, _ = _follower(2)
    own = _own(-20.0, -20.0)
    slot = _slot(-20.0, -20.0)
    leader = rival_inner.NeighbourState.read(
        _shared(_own(), _slot(0.0, 0.0), velocity_north_mps=30.0, velocity_east_mps=4.0),
        0.5)
    north, east, height, y = law.offset_point(_tick(0.5, own, slot, {}), leader)
    # leader at the origin 0.5 s ago at (30, 4) m/s, heading north: offset (-20, -20)
    assert (north, east, height, y) == pytest.approx((15.0 - 20.0, 2.0 - 20.0, 100.0, -20.0),
                                                      abs=1e-12)


def test_plane_follow_offset_rotates_with_the_target_heading() -> None:
    law, _ = _follower(2)
    psi = math.radians(90.0)
    leader = rival_inner.NeighbourState.read(_shared(_own(psi_rad=psi), _slot(0.0, 0.0)),
                                             0.0)
    north, east, _, _ = law.offset_point(_tick(0.0, _own(), _slot(-20.0, -20.0), {}), leader)
    # heading east: 20 m behind is west (-20 east), 20 m left is north (+20 north)
    assert (north, east) == pytest.approx((20.0, -20.0), abs=1e-9)


def test_plane_follow_holds_the_target_heading_then_fails_after_the_timeout() -> None:
    law, _ = _follower(2)
    psi = math.radians(10.0)
    vec = _shared(_own(psi_rad=psi), _slot(0.0, 0.0))
    own, slot = _own(-20.0, -20.0), _slot(-20.0, -20.0)
    law.update(_tick(0.0, own, slot, {1: NeighbourSample(0.0, vec)}))
    stale = {1: NeighbourSample(0.0, vec)}
    # AP_Follow keeps an extrapolated target for 3 s: still following at 2.9 s
    law.update(_tick(2.9, own, slot, stale))
    assert law.state.lost_since_s is None
    # then the countdown: the target's last heading, 10 s (FOLLP_TIMEOUT)
    held = law.update(_tick(3.05, own, slot, stale))
    assert law.state.lost_since_s == pytest.approx(3.05)
    assert held.course_rad == pytest.approx(psi, abs=1e-12)
    assert not law.state.failed
    law.update(_tick(13.0, own, slot, stale))
    assert not law.state.failed  # 9.95 s without a target
    failed = law.update(_tick(13.06, own, slot, stale))
    assert law.state.failed
    assert (failed.height_m, failed.airspeed_mps) == (100.0, 30.0)  # the references
    # latched, as follow_mode.enabled = false: a fresh target does not bring it back
    law.update(_tick(13.1, own, slot, {1: NeighbourSample(13.1, vec)}))
    assert law.state.failed


def test_plane_follow_target_back_within_the_timeout_resumes_following() -> None:
    law, _ = _follower(2)
    vec = _shared(_own(), _slot(0.0, 0.0))
    own, slot = _own(-20.0, -20.0), _slot(-20.0, -20.0)
    law.update(_tick(0.0, own, slot, {1: NeighbourSample(0.0, vec)}))
    law.update(_tick(5.0, own, slot, {1: NeighbourSample(0.0, vec)}))
    assert law.state.lost_since_s == pytest.approx(5.0)
    law.update(_tick(8.0, own, slot, {1: NeighbourSample(8.0, vec)}))
    assert law.state.lost_since_s is None and not law.state.failed


def test_plane_follow_cross_track_pid_turns_towards_a_point_on_the_left() -> None:
    law, _ = _follower(2)
    vec = _shared(_own(), _slot(0.0, 0.0))
    # follower 5 m right of its offset point, on the leader's heading: cross = +5 (left)
    g = law.update(_tick(0.0, _own(-20.0, -15.0), _slot(-20.0, -20.0),
                         {1: NeighbourSample(0.0, vec)}))
    # first call: no derivative or integral yet, correction 0.8 deg/m x 5 m = 4 deg
    assert math.degrees(g.course_rad) == pytest.approx(-4.0, abs=1e-9)


# ---------------------------------------------------------------- paparazzi
def _state(north_m: float, east_m: float, height_m: float, vn: float, ve: float,
           slot: tuple[float, float, float], age_s: float):
    vec = np.array([north_m, east_m, height_m, vn, ve, 0.0, 0.0, 0.0, 0.0,
                    math.atan2(ve, vn), 30.0, *slot])
    return rival_inner.NeighbourState.read(vec, age_s)


def test_paparazzi_consensus_averages_slot_errors_over_neighbours() -> None:
    # own at its slot (-20, -20) of a frame at the origin flying north; neighbour 1
    # 3 m ahead of its slot, neighbour 4 1 m behind its and 2 m low: mean (1, 0, -1)
    n1 = _state(3.0, 0.0, 100.0, 30.0, 0.0, (0.0, 0.0, 0.0), 0.0)
    n4 = _state(-41.0, 40.0, 98.0, 30.0, 0.0, (-40.0, 40.0, 0.0), 0.0)
    form = paparazzi.consensus((-20.0, -20.0, 100.0), (-20.0, -20.0, 0.0), 30.0,
                               {1: n1, 4: n4}, 0.0, 2.0, 20.0)
    assert (form.north_m, form.east_m, form.up_m) == pytest.approx((1.0, 0.0, -1.0),
                                                                   abs=1e-12)
    assert form.counted == (1, 4) and form.lost == ()
    assert form.speed_mps == pytest.approx(0.0, abs=1e-12)


def test_paparazzi_extrapolates_neighbours_by_velocity_times_age() -> None:
    # neighbour at its slot 0.5 s ago, flying 30 m/s north and 2 m/s east: now 15 m
    # ahead and 1 m right of where it was; the height is not extrapolated (line 203)
    n1 = _state(0.0, 0.0, 100.0, 30.0, 2.0, (0.0, 0.0, 0.0), 0.5)
    form = paparazzi.consensus((-5.0, -20.0, 100.0), (-20.0, -20.0, 0.0), 30.0, {1: n1},
                               0.0, 2.0, 20.0)
    # (n + v t - own) - (slot_j - slot_own) = (15 + 5) - 20 = 0 north, (1 + 20) - 20 = 1 east
    assert (form.north_m, form.east_m) == pytest.approx((0.0, 1.0), abs=1e-12)
    assert form.speed_mps == pytest.approx((30.0 + math.hypot(30.0, 2.0)) / 2 - 30.0,
                                           abs=1e-12)


def test_paparazzi_drops_a_neighbour_after_the_timeout_and_far_in_height() -> None:
    old = _state(10.0, 0.0, 100.0, 30.0, 0.0, (0.0, 0.0, 0.0), 2.01)
    high = _state(10.0, 0.0, 125.0, 30.0, 0.0, (0.0, 0.0, 0.0), 0.0)
    form = paparazzi.consensus((0.0, 0.0, 100.0), (0.0, 0.0, 0.0), 30.0, {1: old, 3: high},
                               0.0, 2.0, 20.0)
    assert form.lost == (1,) and form.counted == ()  # 3 is heard but 25 m above (FORM_PROX)
    assert (form.north_m, form.east_m, form.up_m, form.speed_mps) == (0.0, 0.0, 0.0, 0.0)


def test_paparazzi_slots_rotate_with_the_course() -> None:
    # heading east: slot 20 m behind and 20 m left sits 20 m west and 20 m north
    assert paparazzi.slot_offset_ned(-20.0, -20.0, math.pi / 2) == pytest.approx(
        (20.0, -20.0), abs=1e-12)


def test_paparazzi_speed_demand_adds_the_consensus_terms() -> None:
    ctx = _contexts()[1]
    law = paparazzi.factory(ctx)
    leader = rival_inner.shared_state(_own(3.0, 0.0), _slot(0.0, 0.0))
    four = rival_inner.shared_state(_own(-40.0, 40.0), _slot(-40.0, 40.0))
    own = _own(-20.0, -20.0)
    g = law.update(_tick(0.0, own, _slot(-20.0, -20.0),
                         {1: NeighbourSample(0.0, leader), 4: NeighbourSample(0.0, four)}),
                   _slot(-20.0, -20.0))
    # mean error along the course (3 + 0) / 2 = 1.5 m, no speed error: 30 + 0.1 x 1.5
    assert g.airspeed_mps == pytest.approx(30.15, abs=1e-12)
    # carrot 60 m ahead of the leader (30 m/s x 2 s) shifted by the slot: course to it
    expected = math.atan2(-20.0 - (-20.0), 3.0 + 60.0 - 20.0 - (-20.0))
    assert g.course_rad == pytest.approx(expected, abs=1e-12)
    assert g.height_m == pytest.approx(100.0, abs=1e-12)


# ---------------------------------------------------------------- interface
@pytest.mark.parametrize("module", [plane_follow, paparazzi])
def test_rivals_pass_the_interface_check(module) -> None:
    for ctx in _contexts():
        law = check_controller(module.factory(ctx), ctx, module.__name__)
        assert law.shared_size == len(rival_inner.SHARED_FIELDS)
        assert set(law.neighbours) == set(ctx.neighbours)


@pytest.mark.parametrize("module", [plane_follow, paparazzi])
def test_rivals_refuse_unknown_parameters_and_a_tick_without_a_slot(module) -> None:
    with pytest.raises(rival_inner.FormationError, match="unknown"):
        module.factory(_contexts({"k_nonsense": 1.0})[0])
    law = module.factory(_contexts()[1])
    with pytest.raises(rival_inner.FormationError, match=r"\[formation\] a shape"):
        law.step(Tick(0.0, _own(), {}, References(100.0, 30.0), None))


# ---------------------------------------------------------------- flights (native plant)
def _flight(module, frame, duration_s: float, cuts=()):
    import formation_bare_loop as rival_flight  # the native plant (imports xrae_jsbsim)

    contexts = rival_flight.native_contexts(paper_graph(), {})
    return rival_flight.fly(module.factory, contexts, V_SLOTS, frame, duration_s, cuts)


@pytest.mark.slow
def test_plane_follow_flies_the_outside_faster_in_the_ratio_of_the_radii() -> None:
    import formation_bare_loop as rival_flight

    from xrae_jsbsim import states as st

    w = G * math.tan(math.radians(20.0)) / 30.0
    frame = rival_flight.Frame(30.0, 100.0, turn_at_s=2.0, turn_rate_rps=w,
                               turn_rad=math.pi / 2)
    flight = _flight(plane_follow, frame, 15.0)
    x = flight.states
    speed = np.sqrt(x[:, :, st.U] ** 2 + x[:, :, st.V] ** 2 + x[:, :, st.W] ** 2)
    steady = (flight.t_s > 9.0) & (flight.t_s < 15.0)  # the turn runs 2 s to 15.2 s
    ratio = speed[1, steady].mean() / speed[2, steady].mean()
    radius = 30.0 / w
    # agents 2 (20 m left, outside) and 3 (20 m right, inside) follow the leader's roll:
    # measured 1.185 against (R + 20) / (R - 20) = 1.172; the 5 %
    assert ratio == pytest.approx((radius + 20.0) / (radius - 20.0), rel=0.05)


def test_paparazzi_references_only_aircraft_nearer_the_leader() -> None:
    # paper graph: 2 and 3 may take only the leader, 4 takes 2 then 3 (never each other)
    prefs = [paparazzi.factory(c).preference for c in _contexts()]
    assert prefs == [(), (1,), (1,), (2, 3)]
    law = paparazzi.factory(_contexts()[3])
    three = _state(0.0, 0.0, 100.0, 30.0, 0.0, (0.0, 0.0, 0.0), 0.1)
    stale_two = _state(0.0, 0.0, 100.0, 30.0, 0.0, (0.0, 0.0, 0.0), 2.5)
    assert law.reference({2: stale_two, 3: three}) is three  # 2 lost (FORM_CARROT 2 s)
    assert law.reference({2: stale_two}) is None


def test_comparison_docstring_examples_hold() -> None:
    import doctest

    result = doctest.testmod(compare)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("module", [rival_inner, paparazzi])
def test_examples_docstring_examples_hold(module) -> None:
    # examples/ is outside the suite's doctest paths (testpaths): run them here
    import doctest

    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


# ---------------------------------------------------------------- the comparison
compare = importlib.import_module("compare_formation")


def test_comparison_figures_in_closed_form() -> None:
    t = np.arange(0.0, 10.0, 0.5)  # 20 ticks
    errors = np.zeros((2, t.size, 3))
    errors[0, :, 0] = 3.0  # aircraft 1: 3 m along, then 4 m cross from 6 s: norm 5 m
    errors[0, t >= 6.0, 1] = 4.0
    errors[1, t < 2.0, 2] = 2.0  # aircraft 2: 2 m up before 2 s, then on its slot
    controls = np.tile([0.01, 0.0, 0.0, 0.5], (2, t.size, 1))
    controls[1, :5, 1] = 0.35  # aircraft 2's aileron at its limit 5 ticks = 2.5 s
    trim = np.array([0.0, 0.0, 0.0, 0.5])
    lower, upper = np.array([-0.35, -0.35, -0.35, 0.0]), np.array([0.35, 0.35, 0.35, 1.0])
    row = compare.figures("c", "r", "1", t, errors, controls, trim, lower, upper,
                          [("e", 1.0)], 1.0)
    norm_sq = np.concatenate([np.where(t >= 6.0, 25.0, 9.0), np.where(t < 2.0, 4.0, 0.0)])
    assert row.rms_m == pytest.approx(math.sqrt(norm_sq.mean()), rel=1e-12)
    assert (row.peak_m, row.worst, row.final_m) == (5.0, 1, 5.0)
    assert row.recovery_s == "e: never"  # aircraft 1 never within 1 m
    surfaces_sq = (0.01**2 * 2 * t.size + 0.35**2 * 5) / (2 * t.size * 3)
    assert row.effort_deg == pytest.approx(math.degrees(math.sqrt(surfaces_sq)), rel=1e-12)
    assert row.throttle == 0.0
    assert row.at_limits_s == pytest.approx(2.5 / 2, abs=1e-12)  # mean per aircraft


def test_comparison_recovery_counts_from_the_event_to_staying_within() -> None:
    t = np.arange(0.0, 10.0, 1.0)
    norm = np.array([[0.0, 3.0, 2.0, 0.5, 1.5, 0.9, 0.5, 0.2, 0.1, 0.0]])
    assert compare.recovery_s(t, norm, 1.0, 1.0) == 4.0  # last outside at 4 s
    assert compare.recovery_s(t, norm, 6.0, 1.0) == 0.0
    assert compare.recovery_s(t, norm + 1.5, 1.0, 1.0) is None  # never within


def test_comparison_writes_its_table_between_the_markers(tmp_path: Path) -> None:
    row = compare.Row("V", "paparazzi", "none", 1.0, 2.0, 4, "-", 0.5, 0.3, 0.01, 0.0)
    doc = tmp_path / "doc.md"
    doc.write_text(f"# Title\n\nbefore\n{compare.BEGIN}\nold\n{compare.END}\nafter\n")
    compare._write(doc, compare.markdown([row], "cmd"))
    text = doc.read_text()
    assert text.startswith("# Title\n\nbefore\n") and text.endswith("after\n")
    assert "old" not in text
    assert "| V | paparazzi | none | 1.00 | 2.00 | 4 | - | 0.50 | 0.30 | 0.010 | 0.00 |" in text
    # a named block: appended the first time, replaced in place the next
    compare._write(doc, "first\n", "scenarios")
    compare._write(doc, "second\n", "scenarios")
    again = doc.read_text()
    begin, end = compare.markers("scenarios")
    assert again.startswith(text) and again.endswith(f"{begin}\nsecond\n{end}\n")
    assert "first" not in again


@pytest.mark.slow
def test_comparison_flies_every_rule_on_a_bare_case() -> None:
    rows = compare.bare_rows([compare.Case("short", 2.0, cuts=((1, 2, 0.5, 1.0),))], 1.0)
    assert [r.rule for r in rows] == ["own slot", "plane_follow", "paparazzi"]
    for r in rows:  # 2 s straight from the slots at trim: within 0.5 m, back at once
        assert r.peak_m < 0.5 and r.recovery_s == "link 1-2: 0.0"


def test_comparison_reads_a_scenario_s_trim_limits_seeds_and_link_events() -> None:
    from xrae_jsbsim.sim.scenario import load_scenario

    path = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
    rival = load_scenario(path, compare.rival_overrides("plane_follow:factory"))
    assert (rival.controller.kind, dict(rival.controller.params)) == ("plane_follow:factory",
                                                                      {})
    trim, lower, upper, seed, events = compare.scenario_inputs(load_scenario(path), "linear")
    assert seed == "0/0/0"
    assert events == [("link 1-2", 9.2)]  # Fig. 7's cut at 9.2 s, never restored
    assert np.all(lower < trim) and np.all(trim <= upper)
    assert upper[3] == 1.0 and lower[3] == 0.0  # the throttle's range


# ---------------------------------------------------------------- through the runner
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["plane_follow:factory", "paparazzi_formation:factory"])
def test_rivals_fly_a_v_straight_through_the_runner(kind: str) -> None:
    from xrae_jsbsim.sim.runner import run_scenario
    from xrae_jsbsim.sim.scenario import load_scenario

    scenario = load_scenario(EXAMPLES_SCENARIO, [
        f'controller.kind="{kind}"', "duration_s=8.0", "events=[]", "comms.cuts=[]",
        'transport.kind="direct"', "disturbances.impulses=[{agent=2, time_s=0.5, "
        "delta_w_mps=0.5}]"])
    result = run_scenario(scenario, "native")
    errors = result.record.slot_errors_m
    assert errors is not None and errors.shape[0] == 4
    norm = np.linalg.norm(errors, axis=2)
    assert not np.any(result.record.failsafe)  # no controller fault, no failsafe
    # an impulse of 0.5 m/s on agent 2's w: measured peak 0.101 m, 0.014 / 0.015 m at 8 s
    # (plane_follow / paparazzi); bounds with room for a change of trim
    assert norm[1].max() < 0.2 and norm[1, -1] < 0.05
    if kind.startswith("plane_follow"):
        # leader-follower: the leader and agent 3 (following the leader) never see it
        # (measured exactly 0: each starts in its slot at trim); agent 4 follows agent 2
        assert norm[0].max() < 1e-9 and norm[2].max() < 1e-9
        assert norm[3].max() > 0.02
    else:
        # consensus: every aircraft moves with agent 2 (measured 0.010 m and 0.018 m)
        assert norm[0].max() > 1e-3 and norm[2].max() > 1e-3
