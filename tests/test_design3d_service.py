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


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["linear", "native"])
def test_box_back_within_1_m_of_its_slots_within_10_s(plant):
    """Direct path, a box of four in the moving frame (wt/frame): the paper's impulses on w
    (0.8, -0.6, 0.5, -0.4 m/s at 1-4 s) and a 3 m/s 1-cos gust from the east (5-7 s) on
    every aircraft. Measured: native peak 2.04 m, the last time above 1 m 7.98 s, 0.16 m at
    15 s (JSBSim: 2.05 m, 7.98 s, 0.16 m; linear with its lateral model: 2.00 m, 7.98 s,
    0.14 m). On the linear plant link 1-2 is also cut at 0.5 s: each aircraft flies its slot
    on what it still receives, and the summary certifies the reduced graph."""
    from xrae_jsbsim.sim.runner import run_scenario

    imps = [{"agent": i, "time_s": float(i), "delta_w_mps": w}
            for i, w in ((1, 0.8), (2, -0.6), (3, 0.5), (4, -0.4))]
    gusts = [{"agent": i, "start_s": 5.0, "duration_s": 2.0,
              "amplitude_ned_mps": [0.0, 3.0, 0.0]} for i in (1, 2, 3, 4)]
    s = scenario_from_dict({
        "name": "design3d_box", "duration_s": 15.5, "plants": [plant],
        "transport": {"kind": "direct"}, "aircraft": {"actuators": "realistic"},
        "formation": {"shape": "box"}, "controller": {"kind": "distributed_3d"},
        "disturbances": {"impulses": imps, "gusts": gusts},
        "comms": {"cuts": [{"link": [1, 2], "at_s": 0.5}] if plant == "linear" else []}})
    result = run_scenario(s, plant)
    rec = result.record
    err = np.linalg.norm(rec.slot_errors_m, axis=2)
    assert err.max() > 1.0  # the disturbances moved them off their slots
    assert err[:, rec.time_s >= 15.0].max() < 1.0
    form = result.summary["formation"]
    assert form["stable"] and form["sampled_data"]["stable"]
    if plant == "linear":  # the reduced graph's certificate (-0.1865 1/s, radius 0.99535)
        assert form["spectral_abscissa_after_faults"] < form["spectral_abscissa"] < 0.0
        assert form["sampled_data"]["spectral_radius_after_faults"] < 1.0


@pytest.mark.slow
def test_mavlink_path_flies_the_slot_law_as_the_direct_path():
    """In-process MAVLink (slots and shared vectors over DEBUG_FLOAT_ARRAY, float32) against
    the direct path: the same slot errors within 1e-3 m over a 3 s run with an impulse
    (float32 rounding of the 19-float vectors and the slots; measured 9.9e-7 m)."""
    from xrae_jsbsim.sim.runner import run_scenario

    errs = {}
    for kind in ("inprocess", "direct"):
        s = scenario_from_dict({
            "name": "design3d_paths", "duration_s": 3.0, "plants": ["native"],
            "transport": {"kind": kind}, "aircraft": {"actuators": "realistic"},
            "formation": {"shape": "box"}, "controller": {"kind": "distributed_3d"},
            "disturbances": {"impulses": [{"agent": 1, "time_s": 1.0, "delta_w_mps": 0.8}]}})
        result = run_scenario(s, "native")
        assert result.summary["formation"]["controller_faults"]["total"] == 0
        errs[kind] = result.record.slot_errors_m
    assert np.abs(errs["direct"]).max() > 0.05
    assert float(np.abs(errs["inprocess"] - errs["direct"]).max()) < 1e-3
