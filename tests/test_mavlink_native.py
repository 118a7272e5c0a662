"""The MAVLink loop on the native 6-DOF plant: same as direct calls, lateral axes included."""

from __future__ import annotations

import numpy as np
import pytest

from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.registry import derivative_model
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

PHYSICS_HZ = 120.0
CONTROL_HZ = 40.0
DURATION_S = 10.0


@pytest.fixture(scope="module")
def op():
    return trim(derivative_model("native"), 30.0, 100.0)


def run(op, path):
    plant = NativePlant(op, 4, PHYSICS_HZ)
    emax = plant.data.elevator_max_rad
    loop = SimulationLoop(plant, paper_laws(op, (-emax, emax)), LoopConfig(CONTROL_HZ, path=path))
    for k in range(round(DURATION_S * CONTROL_HZ)):
        if k == CONTROL_HZ:  # impulses at 1 s [m/s]
            for i, dw in enumerate((1.0, -0.5, 0.8, -1.2)):
                plant.apply_w_impulse(i, dw)
        if k == 2 * CONTROL_HZ:
            loop.set_reference(3, height_m=105.0)
        loop.step()
    return loop


@pytest.mark.slow
def test_native_plant_mavlink_equals_direct(op):
    direct, mav = run(op, "direct").record(), run(op, "mavlink").record()
    # float32 MAVLink fields: heights within 1e-3 m (issue 5), as on the linear plant.
    assert np.abs(direct.height_m - mav.height_m).max() < 1e-3
    # The nonlinear plant flies the same step: agent 3 climbs towards 105 m.
    assert mav.height_m[2, -1] > 103.0
    np.testing.assert_allclose(mav.height_m[[0, 1, 3], -1], 100.0, atol=0.2)
    # Wings stay level with no lateral regulator: no lateral input, no lateral motion.
    assert np.abs(mav.states[:, :, 9]).max() < 1e-6  # phi [rad]
