"""The plant core (plants/core.py): one saturation rule and one set of input checks, on all three.

Every test runs on the native, JSBSim and linear plants alike: what the core
promises must not depend on the backend that integrates the aircraft.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.core import (
    NonlinearPlantCore,
    PlantCore,
    PlantInputError,
    saturate_commands,
)
from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.protocol import Plant, capabilities, control_limits

HZ = 120.0
N = 2
PLANT_KINDS = ["native", "jsbsim", "linear"]
LO, HI = control_limits(load_aircraft())


def _build(kind: str, op: OperatingPoint, n: int = N) -> PlantCore:
    if kind == "native":
        return NativePlant(op, n, HZ)
    if kind == "jsbsim":
        return JSBSimPlant(op, n, HZ)
    return LinearPlant(op, n, HZ)


@pytest.fixture
def make(request: pytest.FixtureRequest, native_trim: OperatingPoint,
         jsbsim_trim: OperatingPoint) -> Callable[..., PlantCore]:
    """A factory of the parametrized plant kind at its own trim."""
    kind = request.param
    op = {"native": native_trim, "jsbsim": jsbsim_trim, "linear": paper_operating_point()}[kind]
    return lambda n=N: _build(kind, op, n)


#: Each test of the core's promises runs on every plant.
each_plant = pytest.mark.parametrize("make", PLANT_KINDS, indirect=True)


@each_plant
def test_every_plant_is_a_backend_of_the_core(make: Callable[..., PlantCore]) -> None:
    plant = make()
    assert isinstance(plant, PlantCore)
    assert isinstance(plant, Plant)
    caps = capabilities(plant)
    # Terrain on every plant (the linear one too, issue 23); validity and gusts only where
    # the backend has aerodynamics of its own.
    nonlinear = isinstance(plant, NonlinearPlantCore)
    assert nonlinear == (plant.name != "linear")
    assert caps.crashed is not None and caps.terrain_height_m == 0.0
    assert (caps.outside_validity is not None) == nonlinear
    assert (caps.set_gust_rates_b is not None) == nonlinear


@each_plant
def test_a_nan_command_counts_as_zero_and_inf_saturates(make: Callable[..., PlantCore]) -> None:
    plant = make()
    commands = np.array([
        [np.nan, np.nan, np.nan, np.nan],                     # all NaN: every control 0
        [np.inf, -np.inf, np.nan, np.inf],                    # inf beside a NaN in one call
    ])
    plant.set_controls(commands)
    applied = plant.applied_controls()
    np.testing.assert_array_equal(applied[0], [0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(applied[1], [HI[0], LO[1], 0.0, HI[3]])
    sat = plant.saturated()
    # A NaN is saturated by its 0: the surfaces are centred (inside), the throttle at 0 (its limit).
    np.testing.assert_array_equal(sat[0], [False, False, False, True])
    np.testing.assert_array_equal(sat[1], [True, True, False, True])
    assert np.isfinite(plant.states()).all()
    plant.step(6)
    assert np.isfinite(plant.states()).all()


@each_plant
def test_saturation_at_and_beside_the_limits(make: Callable[..., PlantCore]) -> None:
    plant = make()
    inside = np.nextafter(HI, 0.0)  # the largest command below each upper limit
    inside[3] = 0.5
    commands = np.array([HI * 1.5 + [0, 0, 0, 0.1], inside])
    commands[1, 0] = HI[0]  # exactly at the elevator limit: saturated
    plant.set_controls(commands)
    np.testing.assert_array_equal(plant.applied_controls()[0], HI)
    np.testing.assert_array_equal(plant.applied_controls()[1], commands[1])
    np.testing.assert_array_equal(plant.saturated(),
                                  [[True, True, True, True], [True, False, False, False]])
    plant.set_controls(np.tile(-HI, (N, 1)))  # the lower limits: -max, throttle -1 -> 0
    np.testing.assert_array_equal(plant.applied_controls(), np.tile(LO, (N, 1)))
    assert plant.saturated().all()


@each_plant
def test_wrong_control_shapes_are_refused(make: Callable[..., PlantCore]) -> None:
    plant = make()
    before = plant.applied_controls()
    for bad in (np.zeros(4), np.zeros((N, 3)), np.zeros((N + 1, 4))):
        with pytest.raises(PlantInputError, match=r"controls must have shape \(2, 4\)"):
            plant.set_controls(bad)
    np.testing.assert_array_equal(plant.applied_controls(), before)


@each_plant
@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((N, 2)), np.zeros((N + 1, 3)),
                                 np.zeros((N, 3, 1))])
def test_a_wind_of_the_wrong_shape_is_refused(make: Callable[..., PlantCore],
                                              bad: np.ndarray) -> None:
    plant = make()
    with pytest.raises(PlantInputError, match=r"wind must have shape \(2, 3\)"):
        plant.set_wind_ned(bad)
    np.testing.assert_array_equal(plant.wind_ned(), np.zeros((N, 3)))


@each_plant
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_wind_that_is_not_finite_is_refused_and_nothing_changes(
        make: Callable[..., PlantCore], value: float) -> None:
    plant, reference = make(), make()
    calm = np.array([[2.0, -1.0, 0.5], [0.0, 0.0, 0.0]])
    for p in (plant, reference):
        p.set_wind_ned(calm)
    wind = calm.copy()
    wind[1, 2] = value
    with pytest.raises(PlantInputError, match=r"wind must be finite \[m/s\]; aircraft \[1\]"):
        plant.set_wind_ned(wind)
    np.testing.assert_array_equal(plant.wind_ned(), calm)
    for p in (plant, reference):
        p.step(12)
    # Bit-identical to a plant that never saw the bad wind.
    np.testing.assert_array_equal(plant.states(), reference.states())
    np.testing.assert_array_equal(plant.airspeeds_mps(), reference.airspeeds_mps())


@each_plant
@pytest.mark.parametrize("bad", [np.zeros(3), np.full((N, 3), np.nan), np.zeros((N, 4))])
def test_gust_rates_get_the_same_checks(make: Callable[..., PlantCore], bad: np.ndarray) -> None:
    plant = make()
    if not isinstance(plant, NonlinearPlantCore):
        assert capabilities(plant).set_gust_rates_b is None  # the linear model takes none
        return
    with pytest.raises(PlantInputError, match="gust rates must"):
        plant.set_gust_rates_b(bad)


@each_plant
@pytest.mark.parametrize(("index", "delta", "message"), [
    (-1, 1.0, "no aircraft -1"),
    (N, 1.0, "no aircraft 2"),
    (0.0, 1.0, "must be an integer"),
])
def test_an_impulse_on_no_aircraft_is_refused(
        make: Callable[..., PlantCore], index: int, delta: float, message: str) -> None:
    plant = make()
    before = plant.states()
    with pytest.raises(PlantInputError, match=message):
        plant.apply_w_impulse(index, delta)
    np.testing.assert_array_equal(plant.states(), before)


@each_plant
def test_an_impulse_moves_w_of_one_aircraft(make: Callable[..., PlantCore]) -> None:
    plant = make()
    before = plant.states()
    plant.apply_w_impulse(np.int64(1), 1.5)  # a numpy index is an index
    after = plant.states()
    assert after[1, st.W] - before[1, st.W] == pytest.approx(1.5, abs=1e-9)  # [m/s]
    np.testing.assert_array_equal(after[0], before[0])


@each_plant
def test_trim_commands_beyond_a_limit_start_saturated(make: Callable[..., PlantCore],
                                                      native_trim: OperatingPoint) -> None:
    kind = make().name
    # Model (3)'s trim controls are assumptions (paper_operating_point); the others' a trim's.
    base = paper_operating_point() if kind == "linear" else native_trim
    over = _build(kind, dataclasses.replace(base, throttle=1.2), 1)
    assert over.applied_controls()[0, st.THROTTLE] == 1.0
    assert over.saturated()[0, st.THROTTLE]


def test_the_compiled_rule_is_nan_as_zero_then_np_clip() -> None:
    rng = np.random.default_rng(22)
    commanded = rng.normal(0.0, 1.0, (500, 4))
    commanded[rng.random(commanded.shape) < 0.1] = np.nan
    commanded[rng.random(commanded.shape) < 0.05] = np.inf
    commanded[rng.random(commanded.shape) < 0.05] = -np.inf
    commanded[:4] = np.stack([LO, HI, np.nextafter(LO, HI), np.nextafter(HI, LO)])
    held, applied = np.empty_like(commanded), np.empty_like(commanded)
    saturated = np.empty(commanded.shape, dtype=np.bool_)
    saturate_commands(commanded, LO, HI, held, applied, saturated)
    want_held = np.where(np.isnan(commanded), 0.0, commanded)
    np.testing.assert_array_equal(held, want_held)
    np.testing.assert_array_equal(applied, np.clip(want_held, LO, HI))  # bit for bit
    np.testing.assert_array_equal(saturated, (want_held <= LO) | (want_held >= HI))
    np.testing.assert_array_equal(saturated[:4], [[True] * 4, [True] * 4, [False] * 4,
                                                  [False] * 4])
