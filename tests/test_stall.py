"""Post-stall aerodynamics: the blended flat plate, the same in both plants, and a stall entry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.analysis.identify import trim_alpha_from_paper
from xrae_jsbsim.analysis.trim import level_flight_state, trim
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel, pack_params, static_coefficients
from xrae_jsbsim.plants.native_plant import NativePlant

ALPHAS_RAD = np.radians(np.linspace(-60.0, 80.0, 14001))  # 0.01 deg grid


@pytest.fixture(scope="module")
def curves() -> dict[str, np.ndarray]:
    p = pack_params(load_aircraft())
    cl, cd, cm = np.array([static_coefficients(float(a), p) for a in ALPHAS_RAD]).T
    return {"cl": cl, "cd": cd, "cm": cm}


def test_lift_peaks_at_cl_max_and_breaks(curves: dict[str, np.ndarray]) -> None:
    a = load_aircraft().aero
    i = int(np.argmax(curves["cl"]))
    assert curves["cl"][i] == pytest.approx(a["CL_max"], abs=0.01)  # the file's stated peak
    assert 7.0 < math.degrees(ALPHAS_RAD[i]) < 9.0  # peak before the stall angle 10.5 deg
    # lift break: 5 deg past the stall angle lift is below half its peak
    lo, hi = a["alpha_stall_pos"] + math.radians(5.0), math.radians(45.0)
    past = (lo < ALPHAS_RAD) & (hi > ALPHAS_RAD)
    assert curves["cl"][past].max() < 0.5 * a["CL_max"]
    neg = ALPHAS_RAD < 0.0
    assert curves["cl"][neg].min() == pytest.approx(a["CL_min"], abs=0.01)


def test_drag_rises_and_moment_drops_past_the_stall(curves: dict[str, np.ndarray]) -> None:
    a = load_aircraft().aero
    alpha = ALPHAS_RAD
    cd_attached = a["CD0"] + a["CD_alpha"] * alpha + a["CD_alpha2"] * alpha**2
    cm_attached = a["Cm0"] + a["Cm_alpha"] * alpha
    at = lambda deg: int(np.argmin(np.abs(alpha - math.radians(deg))))  # noqa: E731
    assert curves["cd"][at(20.0)] > 1.5 * cd_attached[at(20.0)]  # separated-flow drag rise
    assert curves["cd"][at(80.0)] > 1.2  # near-flat-plate drag (CN_sep_max 1.38 at 90 deg)
    # nose-down break past the stall, nose-up below the negative stall
    assert curves["cm"][at(15.0)] - cm_attached[at(15.0)] < -0.5
    assert curves["cm"][at(-35.0)] - cm_attached[at(-35.0)] > 0.3


def test_attached_flow_at_trim_is_the_linear_model() -> None:
    # identification at trim is unchanged: the blend is 2e-6 of the way to separated flow
    a = load_aircraft().aero
    p = pack_params(load_aircraft())
    alpha0 = trim_alpha_from_paper()
    cl, _, cm = static_coefficients(alpha0, p)
    assert cl == pytest.approx(a["CL0"] + a["CL_alpha"] * alpha0, abs=1e-5)
    assert cm == pytest.approx(a["Cm0"] + a["Cm_alpha"] * alpha0, abs=1e-5)


@pytest.mark.parametrize("alpha_deg", [-40.0, -22.0, 9.0, 11.0, 20.0, 45.0, 100.0])
def test_both_plants_evaluate_the_same_post_stall_model(alpha_deg: float) -> None:
    native, jsb = NativeModel(), JSBSimModel()
    x = level_flight_state(25.0, 300.0, math.radians(alpha_deg))
    x[st.THETA] = 0.0
    x[st.Q] = 0.2
    u = np.array([-0.1, 0.0, 0.0, 0.5])
    a, b = native.derivatives(x, u), jsb.derivatives(x, u)
    # the agreement of the attached-flow model (JSBSim's unit conversions)
    assert np.max(np.abs(a - b) / (1.0 + np.abs(a))) < 2e-7


def _full_up_elevator(plant_cls: type, op: OperatingPoint, seconds: float) -> np.ndarray:
    plant = plant_cls(op, 1, 120.0)
    u = op.controls.copy()
    u[st.ELEVATOR] = -plant.data.elevator_max_rad  # trailing edge up: nose up
    plant.set_controls(u[None, :])
    rows = []
    for _ in range(int(seconds * 40)):
        plant.step(3)
        x = plant.states()[0]
        rows.append((math.atan2(x[st.W], x[st.U]), x[st.THETA], x[st.HEIGHT]))
    return np.array(rows)


@pytest.fixture(scope="module")
def stall_runs() -> dict[str, np.ndarray]:
    op = trim(NativeModel())
    return {"native": _full_up_elevator(NativePlant, op, 30.0),
            "jsbsim": _full_up_elevator(JSBSimPlant, op, 30.0)}


@pytest.mark.parametrize("plant", ["native", "jsbsim"])
def test_full_up_elevator_stalls_and_drops_the_nose(stall_runs: dict[str, np.ndarray],
                                                    plant: str) -> None:
    a = load_aircraft().aero
    alpha, theta = stall_runs[plant][:, 0], stall_runs[plant][:, 1]
    i_peak = int(np.argmax(alpha))
    assert alpha[i_peak] > a["alpha_stall_pos"] + math.radians(2.0)  # it stalls
    # the nose drops: pitch falls by more than 45 deg from its highest point
    i_top = int(np.argmax(theta))
    assert theta[i_top:].min() < theta[i_top] - math.radians(45.0)
    # no steady flight past the stall angle (the issue saw 21 deg held): the last 10 s
    # stay below the stall angle 10.5 deg, well past the 7.9 deg of the peak lift
    assert alpha[-400:].max() < a["alpha_stall_pos"]
    assert alpha[-400:].mean() > math.radians(7.0)


def test_both_plants_stall_alike(stall_runs: dict[str, np.ndarray]) -> None:
    n, j = stall_runs["native"], stall_runs["jsbsim"]
    assert np.max(np.abs(n[:, 0] - j[:, 0])) < math.radians(0.5)  # alpha within 0.5 deg
    peak_h = np.max(np.abs(n[:, 2] - n[0, 2]))
    rms = float(np.sqrt(np.mean((n[:, 2] - j[:, 2]) ** 2)))
    assert rms < 0.01 * peak_h  # height: 1 % of its excursion
