"""``controller.kind = "distributed_3d"`` in the design service and ``design --full-motion``."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from controllers.full_motion import FULL_STATES
from controllers.law3d import SlotLaw
from xrae_jsbsim.commands import design as design_cmd
from xrae_jsbsim.sim.design import design
from xrae_jsbsim.sim.design.models import full_motion_plant_model, turn_feedforward
from xrae_jsbsim.sim.design.service3d import actuator_lags_3d
from xrae_jsbsim.sim.scenario import CONTROLLER_KINDS, scenario_from_dict


def _scenario(plant: str, **controller: object):
    return scenario_from_dict({
        "name": "design3d", "duration_s": 0.1, "plants": [plant],
        "transport": {"kind": "direct"}, "aircraft": {"actuators": "realistic"},
        "controller": {"kind": "distributed_3d", **controller}})


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["linear", "native"])
def test_the_kind_builds_slot_laws_with_certified_figures(plant):
    """Slot laws on the discrete design (12 states, 3 integrators, 4 actuator lags: 19
    shared); the equivalent abscissa is negative whole and with link 1-2 lost, and the
    sampled-data radius on the plant's own full-motion model is below 1."""
    assert "distributed_3d" in CONTROLLER_KINDS
    s = _scenario(plant)
    d = design(s, plant)
    laws = d.laws()
    assert all(isinstance(law, SlotLaw) for law in laws) and len(laws) == 4
    assert laws[0].shared_size == len(FULL_STATES) + 3 + 4
    assert d.flown.spec.actuator_time_constants_s == actuator_lags_3d(d.key)
    assert d.spectral_abscissa([]) < 0.0 and d.spectral_abscissa([(1, 2)]) < 0.0
    sampled = d.sampled_data([(1, 2)])
    assert sampled is not None and sampled["stable"]
    assert sampled["model"] == f"{plant} full-motion model"
    assert d.feedforward is turn_feedforward(plant, 30.0, s.aircraft.height_m,
                                             s.aircraft.planet)


def test_continuous_form_and_plant_model():
    """design = "paper" is the continuous form; design_model = "plant" designs on the
    plant's own full-motion finite differences."""
    d = design(_scenario("native", design="paper", design_model="plant"), "native")
    assert d.flown.spec is None and d.flown.internal is None
    own = full_motion_plant_model("native", 30.0, d.key.height_m, d.key.planet)
    np.testing.assert_array_equal(d.flown.model.A, own.A)
    assert d.spectral_abscissa([]) < 0.0


@pytest.mark.slow
def test_design_full_motion_json(capsys):
    """``xrae-jsbsim design --full-motion --design discrete --json``: the identity to 1e-9,
    stable whole and without link 1-2, the cost ratio within 1 % above 1."""
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    design_cmd.register(sub)
    args = parser.parse_args(["design", "--full-motion", "--design", "discrete", "--delay-ms",
                              "25", "--actuator-lag-ms", "40,40,20,20", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["form"] == "discrete" and out["inputs"] == ["elevator", "throttle", "aileron",
                                                           "rudder"]
    assert out["identity_relative_error"] < 1e-9
    assert out["stable"] and out["spectral_abscissa_link_1_2_lost"] < 0.0
    assert 1.0 <= out["cost_ratio_to_centralized"] < 1.01
    assert out["certificate"]["loop"]["stable"]
    assert out["actuator_time_constants_s"] == [0.04, 0.04, 0.02, 0.02]
