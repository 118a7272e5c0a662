"""Ground contact ends a flight as crashed; the aerodynamic model's range of validity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.validity import aero_angles_rad, outside_validity

PLANTS = [NativePlant, JSBSimPlant]
TERRAIN_M = 280.0


@pytest.fixture(scope="module")
def op() -> OperatingPoint:
    return trim(NativeModel())


def _glide(plant_cls: type, op: OperatingPoint) -> tuple[object, float, float, list[float]]:
    """Aircraft 0 glides with the motor off, aircraft 1 holds trim; 60 s at most."""
    plant = plant_cls(op, 2, 120.0, terrain_height_m=TERRAIN_M)
    u = np.tile(op.controls, (2, 1))
    u[0, st.THROTTLE] = 0.0
    plant.set_controls(u)
    lowest, t_contact, held = math.inf, math.nan, []
    for _ in range(60 * 40):
        plant.step(3)
        x = plant.states()
        lowest = min(lowest, float(x[:, st.HEIGHT].min()))
        if plant.crashed()[0]:
            if math.isnan(t_contact):
                t_contact = plant.time_s
            held.append(float(x[0, st.NORTH]))
    return plant, lowest, t_contact, held


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_a_glide_ends_on_the_ground_as_crashed(plant_cls: type, op: OperatingPoint) -> None:
    plant, lowest, t_contact, held = _glide(plant_cls, op)
    assert plant.crashed().tolist() == [True, False]
    assert lowest >= TERRAIN_M  # never underground (the issue saw -49 m)
    assert plant.states()[0, st.HEIGHT] == TERRAIN_M
    # 20 m lost in the motor-off phugoid dive: contact after 12.2 s, and it stays put
    assert t_contact == pytest.approx(12.2, abs=0.1)
    assert max(held) - min(held) == 0.0
    assert plant.states()[1, st.HEIGHT] == pytest.approx(300.0, abs=0.05)  # the other flies on


def test_both_plants_touch_down_on_the_same_physics_step(op: OperatingPoint) -> None:
    _, _, t_native, _ = _glide(NativePlant, op)
    _, _, t_jsbsim, _ = _glide(JSBSimPlant, op)
    assert abs(t_native - t_jsbsim) <= 1.0 / 40.0  # within a control tick (3 physics steps)


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_a_start_below_the_terrain_is_refused(plant_cls: type, op: OperatingPoint) -> None:
    with pytest.raises(XraeError, match="at or below the terrain"):
        plant_cls(op, 1, 120.0, terrain_height_m=301.0)


def test_validity_range_of_the_model() -> None:
    data = load_aircraft()
    assert math.degrees(data.alpha_valid_rad[0]) == pytest.approx(-25.0, abs=1e-5)
    assert math.degrees(data.alpha_valid_rad[1]) == pytest.approx(30.0, abs=1e-5)
    x = np.zeros((4, st.N_STATES))
    for row, (alpha_deg, beta_deg) in zip(x, [(-4.9, 0.0), (35.0, 0.0), (0.0, 25.0), (-26.0, 0.0)],
                                          strict=True):
        a, b = math.radians(alpha_deg), math.radians(beta_deg)
        row[st.U:st.W + 1] = 30.0 * np.array([math.cos(a) * math.cos(b), math.sin(b),
                                              math.sin(a) * math.cos(b)])
    angles = aero_angles_rad(x, np.zeros(3))
    assert np.degrees(angles[:, 0]) == pytest.approx([-4.9, 35.0, 0.0, -26.0], abs=1e-9)
    assert np.degrees(angles[:, 1]) == pytest.approx([0.0, 0.0, 25.0, 0.0], abs=1e-9)
    assert outside_validity(angles, data).tolist() == [False, True, True, True]


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_plants_report_leaving_the_range_of_validity(plant_cls: type, op: OperatingPoint) -> None:
    plant = plant_cls(op, 2, 120.0)
    assert plant.outside_validity().tolist() == [False, False]
    # a 20 m/s downdraught (sinking air) on aircraft 1 takes it to alpha -38.6 deg
    plant.set_wind_ned(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 20.0]]))
    assert plant.outside_validity().tolist() == [False, True]
    assert math.degrees(plant.aero_angles_rad()[1, 0]) == pytest.approx(-38.6, abs=0.5)


# ------------------------------------------------------------- the linear plant's ground
def test_the_linear_plant_refuses_a_start_below_the_terrain() -> None:
    from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point

    with pytest.raises(XraeError, match="at or below the terrain"):
        LinearPlant(paper_operating_point(), 1, 120.0, terrain_height_m=301.0)


def test_a_dive_on_the_linear_plant_ends_on_the_ground_as_crashed() -> None:
    """Model (3) at trim, aircraft 0 kicked 5 m/s downward, terrain 1 m below: crashed, held."""
    from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point

    terrain_m = 299.0
    plant = LinearPlant(paper_operating_point(), 2, 120.0, terrain_height_m=terrain_m)
    plant.apply_w_impulse(0, 5.0)  # positive w is down: ~5 m/s sink at once
    lowest, contact_steps = math.inf, -1
    for k in range(240):  # 2 s
        plant.step(1)
        lowest = min(lowest, float(plant.states()[:, st.HEIGHT].min()))
        if contact_steps < 0 and plant.crashed()[0]:
            contact_steps, at_contact = k + 1, plant.states()[0].copy()
    # The same kick without ground (terrain 0 m): the first step below 299 m is the contact.
    free = LinearPlant(paper_operating_point(), 2, 120.0)
    free.apply_w_impulse(0, 5.0)
    below = -1
    for k in range(240):
        free.step(1)
        if below < 0 and free.states()[0, st.HEIGHT] < terrain_m:
            below = k + 1
    assert plant.crashed().tolist() == [True, False]
    assert lowest >= terrain_m  # never underground
    assert contact_steps == below == 37  # 0.31 s: the short period takes the sink off w
    np.testing.assert_array_equal(plant.states()[0], at_contact)  # held where it hit
    assert plant.states()[0, st.HEIGHT] == terrain_m
    assert plant.states()[1, st.HEIGHT] == pytest.approx(300.0, abs=1e-9)  # trim flies on
    plant.apply_w_impulse(0, -5.0)  # a crashed aircraft stays where it lies
    np.testing.assert_array_equal(plant.states()[0], at_contact)


def test_a_linear_run_into_the_terrain_diverges_with_exit_3(tmp_path, capsys) -> None:
    """The paper's linear scenario with the terrain 0.1 m below the formation: agent 1's
    +0.8 m/s kick at 1 s takes it to 299.81 m without ground (measured), so into the
    terrain; the loop's envelope ends the run "diverged"."""
    import json
    from pathlib import Path

    from xrae_jsbsim.cli import main

    scenario = Path(__file__).parents[1] / "scenarios" / "paper_fig3_4_linear.toml"
    code = main(["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet",
                 "--set", "duration_s=4.5", "--set", "aircraft.terrain_height_m=299.9",
                 "--set", "variants={}", "--set", "references=[]"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "flew into the terrain (299.9 m)" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    (run,) = summary["runs"].values()
    assert "flew into the terrain" in run["outcome"]
