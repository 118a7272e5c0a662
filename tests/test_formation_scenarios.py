"""The formation scenarios of scenarios/formation/ (issue 27 item 7): each loads with its
claims, and flown, reports what its claims read.

Every file loads, every variant's claim paths resolve against the summary's schema,
and each flies the full-motion design in a moving frame. Two flights on the native
plant (the direct path, which flies the frame's slots as the MAVLink path does
within float32: tests/test_formation_paths.py) check the figures the claims read:
the straight flight's recovery after the paper's impulses and the lateral gust
(claim met), and the 90 deg turn's steady part, radii and separation (the figures
of its claims; the slot error and turn rate claims are not met by the 3D law yet:
docs/formation_evaluation.md has the figures).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from xrae_jsbsim.atmosphere import G0_MPS2
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.evaluation.scenario_claims import check_claims
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import expand_variants, load_scenario

FORMATION = Path(__file__).resolve().parents[1] / "scenarios" / "formation"
FILES = sorted(FORMATION.glob("*.toml"))
#: What the issue asks of scenarios/formation/ (item 7 and the Must show), by file.
EXPECTED = {"v_turn_90", "echelon_to_line_abreast", "v_turn_link_loss", "v_turn_turbulence",
            "v_turn_wind", "straight_impulses_gust"}


def test_the_issues_scenarios_are_there():
    assert {p.stem for p in FILES} == EXPECTED


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_each_formation_scenario_loads_with_its_claims(path):
    scenario = load_scenario(path)
    variants = expand_variants(scenario)
    for v in variants:
        check_claims(v)  # every metric path names a figure of the summary
        assert v.formation.in_frame and v.controller.kind == "distributed_3d"
        assert v.claims and all(c.why for c in v.claims)  # each bound says where it is from
    if path.stem == "v_turn_wind":  # 5 m/s from four directions, at every height
        assert sorted(v.disturbances.wind.from_deg for v in variants) == [0, 90, 180, 270]
        assert {(v.disturbances.wind.speed_20ft_mps, v.disturbances.wind.profile)
                for v in variants} == {(5.0, "uniform")}


def _fly(name: str, duration_s: float) -> RunResult:
    s = load_scenario(FORMATION / f"{name}.toml",
                      [f"duration_s={duration_s}", 'transport.kind="direct"'])
    return run_scenario(s, "native")


@pytest.mark.slow
def test_straight_flight_back_within_1_m_of_the_slots_within_10_s_on_native():
    """The paper's impulses on w at 1-4 s, a 3 m/s lateral gust at 5 s; 10 s flown."""
    r = _fly("straight_impulses_gust", 10.0)
    slots, claims = r.run_summary.slots, r.run_summary.claims
    assert slots is not None and claims is not None
    # The gust moves the aircraft sideways: over 1 m off the slots, then back.
    assert slots.errors.peak_cross_m > 1.0 and slots.recoveries[-1].event == "gust on agent 4"
    (claim,) = claims.judged
    assert claim.holds and claim.value == slots.recoveries[-1].recovery_s
    assert claim.value is not None and claim.value <= 10.0


@pytest.fixture(scope="module")
def turn() -> RunResult:
    """The V of four through the 90 deg turn at 20 deg bank, into its roll-out (19 s)."""
    return _fly("v_turn_90", 19.0)


@pytest.mark.slow
def test_the_turns_steady_part_radii_and_separation(turn):
    slots = turn.run_summary.slots
    assert slots is not None
    (t,) = slots.turns
    omega = G0_MPS2 * math.tan(math.radians(20.0)) / 30.0  # 0.1190 rad/s
    # The frame's plan: heading command at 5 s; the turn rate ramps at 0.5 m/s^2 over the
    # inner slot's 40 m (formation_frame: its speed V - w y changes no faster), over
    # ramp_s = omega / (0.5 / 40) = 9.52 s each way, the steady arc between; the steady
    # part is where the turn rate is within 1 % of omega.
    ramp_s = omega / (0.5 / 40.0)
    plateau_s = math.pi / 2 / omega - ramp_s  # 3.68 s
    assert t.t0_s == pytest.approx(5.0 + 0.99 * ramp_s, abs=0.025)  # one sample at 40 Hz
    assert t.t1_s == pytest.approx(5.0 + 1.01 * ramp_s + plateau_s, abs=0.05)
    assert t.expected_turn_rate_rps == pytest.approx(omega, rel=1e-12)
    # the frame flies the bank limit; the mean over the steady part takes in the ramps' last
    # 1 % (0.095 s each end, within 1 % of omega): 2.5e-4 below omega
    assert abs(t.frame_turn_rate_error_fraction) < 1e-3
    # V of 20 m turning right: agent 3 (20 m left) outer, agent 4 (40 m right) inner.
    radius = 30.0 / omega
    assert (t.outer_agent, t.inner_agent) == (3, 4)
    assert t.outer_radius_m == pytest.approx(math.hypot(radius + 20.0, 20.0), rel=1e-6)
    assert t.inner_radius_m == pytest.approx(math.hypot(radius - 40.0, 40.0), rel=1e-6)
    claims = {c.name: c for c in turn.run_summary.claims.judged}
    ratio = claims["outer and inner airspeeds in the ratio of their turn radii within 5 %"]
    assert ratio.value == t.airspeed_ratio_error_fraction and ratio.holds
    apart = claims["minimum separation at least 10 m"]
    assert apart.value == slots.min_separation.distance_m and apart.holds
    # xrae-jsbsim run's line for the run names the same figures.
    from xrae_jsbsim.commands.run import _line

    sep = slots.min_separation
    assert (f"slot error peak {slots.errors.peak_3d_m:.3g} m, RMS {slots.errors.rms_3d_m:.3g} "
            f"m, closest {sep.distance_m:.3g} m at {sep.t_s:g} s") in _line(turn)


@pytest.mark.slow
def test_the_turns_slot_errors_stay_below_3_m(turn):
    """The issue's bound through the roll-in and the steady arc (19 s; the whole 40 s run
    peaks at 1.93 m native, 1.99 m JSBSim: docs/formation_evaluation.md)."""
    claims = {c.name: c for c in turn.run_summary.claims.judged}
    claim = claims["slot errors below 3 m throughout"]
    assert claim.holds and claim.value is not None and claim.value < 3.0
