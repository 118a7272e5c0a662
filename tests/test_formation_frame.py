"""The formation's moving frame (xrae_jsbsim.formation_frame): closed-form turns, slots, shapes.

Tolerances: the frame is advanced exactly (closed-form lines and arcs, 24-point
Gauss-Legendre on the roll-in and roll-out), so positions agree with an
independent fine quadrature to 1e-6 m and every relation of the formulas holds
to rounding (1e-9 relative); the steady-turn figures are the issue's (turn rate
g tan(phi)/V, slot speeds in the ratio of their radii).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim.atmosphere import G0_MPS2
from xrae_jsbsim.formation_frame import (
    SHAPES,
    FormationFrame,
    FrameCommand,
    FrameError,
    FrameLimits,
    shape_offsets,
    turn_time_s,
)

V = 30.0
LIMITS = FrameLimits()  # 20 deg bank, 10 deg/s roll rate, 0.5 m/s^2
#: The same with an acceleration limit that never binds: turns ramp at the roll rate and
#: shape changes take transition_s, the closed forms of the roll rate the tests check.
ROLL_LIMITED = FrameLimits(acceleration_mps2=1e3)
W = G0_MPS2 * math.tan(math.radians(20.0)) / V  # 0.11898 rad/s
R = V / W  # 252.15 m


def _frame(shape: str = "v", n: int = 4, spacing: float = 20.0,
           limits: FrameLimits = ROLL_LIMITED) -> FormationFrame:
    return FormationFrame(shape_offsets(shape, n, spacing), limits, 0.0, 0.0, 300.0, 0.0, V,
                          shape=shape, spacing_m=spacing)


def test_a_straight_frame_flies_its_course_at_its_airspeed() -> None:
    f = FormationFrame(shape_offsets("column", 2, 10.0), LIMITS, 5.0, -3.0, 200.0,
                       math.radians(30.0), V)
    s = f.state(10.0)
    assert s.north_m == pytest.approx(5.0 + 300.0 * math.cos(math.radians(30.0)), abs=1e-9)
    assert s.east_m == pytest.approx(-3.0 + 300.0 * math.sin(math.radians(30.0)), abs=1e-9)
    slot2 = f.slot(2, 10.0)  # 10 m behind on the course
    assert slot2.north_m == pytest.approx(s.north_m - 10.0 * math.cos(math.radians(30.0)))
    assert slot2.airspeed_mps == pytest.approx(V) and slot2.bank_rad == 0.0


def test_the_90_deg_turn_takes_its_closed_form_time_at_the_bank_limits_turn_rate() -> None:
    f = _frame()
    f.command_heading(5.0, math.pi / 2)
    t_turn = turn_time_s(math.pi / 2, V, LIMITS)
    # roll-in and roll-out of bank/roll rate = 2 s each, the steady arc between
    assert t_turn == pytest.approx((math.pi / 2) / W + 2.0, rel=1e-12)
    assert f.state(5.0 + 2.0).turn_rate_rps == pytest.approx(W, rel=1e-12)
    assert f.state(5.0 + t_turn / 2).turn_rate_rps == pytest.approx(W, rel=1e-12)
    end = f.state(5.0 + t_turn)
    assert end.course_rad == pytest.approx(math.pi / 2, abs=1e-12)
    assert end.turn_rate_rps == 0.0
    assert f.state(5.0 + t_turn - 0.1).course_rad < math.pi / 2


def test_the_steady_arc_has_radius_v_over_w_about_one_centre() -> None:
    f = _frame()
    f.command_heading(0.0, math.pi / 2)
    s0 = f.state(3.0)  # steady from 2 s to the roll-out
    centre = complex(s0.north_m, s0.east_m) + R * 1j * np.exp(1j * s0.course_rad)
    for t in np.linspace(3.0, 13.0, 11):
        s = f.state(float(t))
        assert abs(complex(s.north_m, s.east_m) - centre) == pytest.approx(R, rel=1e-9)


def test_slot_speeds_are_in_the_ratio_of_their_turn_radii() -> None:
    f = _frame("line_abreast", 3, 40.0)  # cross offsets -40, 0, 40 m
    f.command_heading(0.0, math.pi / 2)
    left, mid, right = f.slots(8.0)
    assert mid.airspeed_mps == pytest.approx(V, rel=1e-12)
    assert left.airspeed_mps / mid.airspeed_mps == pytest.approx((R + 40.0) / R, rel=1e-12)
    assert right.airspeed_mps / mid.airspeed_mps == pytest.approx((R - 40.0) / R, rel=1e-12)
    assert right.bank_rad == pytest.approx(math.atan(right.airspeed_mps * W / G0_MPS2))
    assert mid.bank_rad == pytest.approx(math.radians(20.0), rel=1e-12)
    # along offsets too: the speed is w times the distance from the turn's centre
    v4 = _frame("v", 4, 20.0)
    v4.command_heading(0.0, math.pi / 2)
    s = v4.slot(2, 8.0)  # 20 m behind, 20 m right
    assert s.airspeed_mps == pytest.approx(W * math.hypot(R - 20.0, 20.0), rel=1e-12)


def test_slot_velocity_is_the_rigid_body_one_and_the_derivative_of_its_position() -> None:
    f = _frame()
    f.command_heading(1.0, -math.pi / 2)
    for t in (1.5, 4.0, 9.0):  # roll-in, steady, later
        h = 1e-4
        a, b = f.slots(t - h), f.slots(t + h)
        for i, s in enumerate(f.slots(t)):
            assert s.velocity_north_mps == pytest.approx(
                (b[i].north_m - a[i].north_m) / (2 * h), abs=1e-5)
            assert s.velocity_east_mps == pytest.approx(
                (b[i].east_m - a[i].east_m) / (2 * h), abs=1e-5)


def test_roll_in_positions_equal_a_fine_independent_quadrature() -> None:
    f = _frame()
    f.command_heading(0.0, math.pi / 2)
    t = np.linspace(0.0, 2.0, 200_001)  # the roll-in: w = W t / 2
    psi = W * t * t / 4.0
    north = np.trapezoid(V * np.cos(psi), t)
    east = np.trapezoid(V * np.sin(psi), t)
    s = f.state(2.0)
    assert (s.north_m, s.east_m) == (pytest.approx(north, abs=1e-6),
                                     pytest.approx(east, abs=1e-6))


def test_the_state_is_a_function_of_time_and_commands_not_of_how_often_it_was_asked() -> None:
    f, g = _frame(), _frame()
    for frame in (f, g):
        frame.command_heading(2.0, math.radians(135.0))
        frame.command_airspeed(4.0, 33.0)
        frame.command_height(6.0, 320.0)
    for t in np.arange(0.0, 40.0, 0.025):  # f asked at every control tick, g only at the end
        f.state(float(t))
    assert f.state(40.0) == g.state(40.0)
    assert f.state(3.0) == g.state(3.0)  # the history stays


def test_a_command_mid_turn_keeps_turn_rate_and_bank_continuous() -> None:
    f = _frame()
    f.command_heading(0.0, math.pi)  # right
    before = f.state(5.0)
    f.command_heading(5.0, -math.pi / 2)  # now left, the shortest way from about 39 deg
    after = f.state(5.0 + 1e-9)
    assert after.turn_rate_rps == pytest.approx(before.turn_rate_rps, abs=1e-9)
    end = f.state(60.0)
    assert end.course_rad == pytest.approx(-math.pi / 2, abs=1e-12)
    assert end.turn_rate_rps == 0.0


@pytest.mark.parametrize(("direction", "expected_deg"), [(0, -90.0), (1, 270.0), (-1, -90.0)])
def test_the_turn_goes_the_way_asked(direction: int, expected_deg: float) -> None:
    f = _frame()
    f.command_heading(0.0, math.radians(270.0), direction)
    assert math.degrees(f.state(80.0).course_rad) == pytest.approx(expected_deg, abs=1e-9)


def test_a_relative_heading_adds_to_the_course_flown_to() -> None:
    f = _frame()
    f.command_heading(0.0, math.radians(30.0), relative=True)
    f.command_heading(0.5, math.radians(30.0), relative=True)  # during the first turn
    assert math.degrees(f.state(60.0).course_rad) == pytest.approx(60.0, abs=1e-9)


def test_a_turn_rate_cap_slows_the_turn() -> None:
    f = _frame()
    cap = math.radians(3.0)
    f.command_heading(0.0, math.pi / 2, rate_rps=cap)
    assert f.state(10.0).turn_rate_rps == pytest.approx(cap, rel=1e-12)


def test_airspeed_and_height_ramp_at_their_limits() -> None:
    f = _frame(limits=LIMITS)
    f.command_airspeed(1.0, 32.0)  # 0.5 m/s^2: 4 s
    f.command_height(1.0, 310.0)  # 2 m/s: 5 s
    assert f.state(3.0).airspeed_mps == pytest.approx(31.0, rel=1e-12)
    assert f.state(5.0).airspeed_mps == 32.0
    assert f.state(3.5).height_m == pytest.approx(305.0, rel=1e-12)
    assert f.state(6.0).height_m == 310.0
    # distance flown during the ramp: V t + a t^2 / 2
    assert f.state(5.0).north_m == pytest.approx(30.0 * 5.0 + 0.5 * 0.5 * 16.0, abs=1e-9)


def test_the_offsets_of_each_shape() -> None:
    s = 10.0
    expected = {
        "line_abreast": [[0, -15, 0], [0, -5, 0], [0, 5, 0], [0, 15, 0]],
        "column": [[0, 0, 0], [-10, 0, 0], [-20, 0, 0], [-30, 0, 0]],
        "echelon_left": [[0, 0, 0], [-10, -10, 0], [-20, -20, 0], [-30, -30, 0]],
        "echelon_right": [[0, 0, 0], [-10, 10, 0], [-20, 20, 0], [-30, 30, 0]],
        "v": [[0, 0, 0], [-10, 10, 0], [-10, -10, 0], [-20, 20, 0]],
        "box": [[0, -5, 0], [0, 5, 0], [-10, -5, 0], [-10, 5, 0]],
        "diamond": [[0, 0, 0], [-10, -10, 0], [-10, 10, 0], [-20, 0, 0]],
    }
    assert set(expected) == set(SHAPES)
    for shape, rows in expected.items():
        np.testing.assert_array_equal(shape_offsets(shape, 4, s), np.array(rows, float))
    assert shape_offsets("diamond", 5, s)[4].tolist() == [-30.0, 0.0, 0.0]  # a second diamond
    with pytest.raises(FrameError, match="unknown formation shape 'wedge'"):
        shape_offsets("wedge", 4, s)


def test_a_shape_change_moves_the_slots_smoothly_over_the_transition() -> None:
    # limits that leave transition_s (10 s) binding: at 20 deg bank agent 1's 30 m move
    # across would need 10.04 s (transition_time_s), at 30 deg 8.3 s
    f = _frame("echelon_right", 4, 20.0,
               limits=FrameLimits(bank_limit_rad=math.radians(30.0), acceleration_mps2=1e3))
    f.command_shape(10.0, "line_abreast")
    start, end = shape_offsets("echelon_right", 4, 20.0), shape_offsets("line_abreast", 4, 20.0)
    off, rate = f.offsets(10.0)
    np.testing.assert_array_equal(off, start)
    assert not rate.any()  # no jump in slot velocity either
    off, rate = f.offsets(15.0)  # half way: the smooth step is at 1/2, its rate 1.5 / T
    np.testing.assert_allclose(off, (start + end) / 2, atol=1e-12)
    np.testing.assert_allclose(rate, (end - start) * 1.5 / 10.0, atol=1e-12)
    off, rate = f.offsets(20.0)
    np.testing.assert_allclose(off, end, atol=1e-12)
    assert not rate.any()
    f.command_spacing(30.0, 40.0)
    np.testing.assert_allclose(f.offsets(40.0)[0], shape_offsets("line_abreast", 4, 40.0))


def test_explicit_offsets_refuse_a_spacing_and_commands_come_in_time_order() -> None:
    f = FormationFrame(np.array([[0.0, 0.0, 0.0], [-15.0, 12.0, 3.0]]), LIMITS, 0.0, 0.0, 300.0,
                       0.0, V)
    assert f.slot(2, 0.0).height_m == 303.0
    with pytest.raises(FrameError, match="explicit offsets: a spacing applies to a named"):
        f.command_spacing(1.0, 10.0)
    f.command_airspeed(5.0, 31.0)
    with pytest.raises(FrameError, match="last commanded at 5 s"):
        f.command_height(4.0, 310.0)


def test_a_frame_command_flies_each_part() -> None:
    f = _frame()
    FrameCommand(heading_rad=math.pi / 2, bank_limit_rad=math.radians(30.0), airspeed_mps=31.0,
                 shape="column", spacing_m=15.0).apply(f, 0.0)
    assert f.limits.bank_limit_rad == pytest.approx(math.radians(30.0))
    assert f.state(1.0).turn_rate_rps > 0.0
    assert f.airspeed_target_mps == 31.0 and f.shape == "column" and f.spacing_m == 15.0


def test_the_turn_ramps_no_faster_than_the_widest_slot_can_change_speed() -> None:
    """A V of four at 20 m (inner slot 40 m right): its speed V - w y may change at most at
    0.5 m/s^2, so the turn rate ramps at 0.5 / 40 rad/s^2, over W / 0.0125 = 9.52 s, not the
    roll rate's 2 s; the slot's speed rate then equals the limit (1e-9 relative)."""
    f = _frame(limits=LIMITS)
    f.command_heading(0.0, math.pi / 2)
    ramp_s = W / (0.5 / 40.0)
    assert f.state(ramp_s / 2).turn_rate_rps == pytest.approx(W / 2, rel=1e-9)
    assert f.state(ramp_s + 0.5).turn_rate_rps == pytest.approx(W, rel=1e-9)
    h = 1e-3
    rate = (f.slot(4, 3.0 + h).airspeed_mps - f.slot(4, 3.0 - h).airspeed_mps) / (2 * h)
    assert abs(rate) <= 0.5 * (1 + 1e-6)
    # the mid-line slot of a column has no cross offset: the roll rate binds
    col = _frame("column", 3, 20.0, limits=LIMITS)
    col.command_heading(0.0, math.pi / 2)
    assert col.state(2.0).turn_rate_rps == pytest.approx(W, rel=1e-9)


def test_a_shape_change_lasts_as_long_as_its_largest_move_needs() -> None:
    """Echelon right to line abreast at 20 m: agent 4 moves 60 m forward; the smooth step's
    peak acceleration 6 d / T^2 held to 0.5 m/s^2 gives T = sqrt(6 * 60 / 0.5) = 26.83 s."""
    f = _frame("echelon_right", 4, 20.0, limits=LIMITS)
    f.command_shape(10.0, "line_abreast")
    end = shape_offsets("line_abreast", 4, 20.0)
    duration = math.sqrt(6.0 * 60.0 / 0.5)
    off, rate = f.offsets(10.0 + duration)
    np.testing.assert_allclose(off, end, atol=1e-12)
    assert not rate.any()
    assert not np.allclose(f.offsets(10.0 + duration - 1.0)[0], end, atol=1e-3)
