"""Tick.slot on every control path, the record's slots and frame, and scenario events.

Tolerances: the direct path hands the laws the frame's own SlotReference (exact);
the MAVLink path carries it as float32 in DEBUG_FLOAT_ARRAY XRAE_SLOT, so
positions agree to float32's rounding of numbers up to 1,000 m (1e-4 m) and the
rest to 1e-6 relative. Runs fly the linear plant for a few seconds.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from controllers.interface import ControlOutput, SlotReference, Tick
from xrae_jsbsim.formation_frame import FormationFrame
from xrae_jsbsim.sim.frame_setup import event_command, scenario_frame
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop
from xrae_jsbsim.sim.runner import _build_plant, build_controller, operating_point, run_scenario
from xrae_jsbsim.sim.scenario import ScenarioError, scenario_from_dict

BASE: dict[str, Any] = {
    "name": "frame_paths",
    "duration_s": 6.0,
    "plants": ["linear"],
    "formation": {"graph": "ring:4", "shape": "v", "spacing_m": 25.0, "heading_deg": 0.0},
    "events": [{"time_s": 1.0, "heading_deg": 60.0},
               {"time_s": 2.0, "shape": "line_abreast", "airspeed_mps": 31.0}],
}


class _Recording:
    """A law that keeps every tick it is given (and flies the law it wraps)."""

    def __init__(self, law: Any) -> None:
        self._law = law
        self.ticks: list[Tick] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._law, name)

    def step(self, tick: Tick) -> ControlOutput:
        self.ticks.append(tick)
        return self._law.step(tick)


def _fly(table: dict[str, Any], path: str) -> tuple[list[_Recording], FormationFrame, Any]:
    scenario = scenario_from_dict(table)
    op = operating_point(scenario, "linear")
    controller = build_controller(scenario, "linear")
    frame = scenario_frame(scenario, op)
    assert frame is not None
    plant = _build_plant(scenario, "linear", op, frame)
    laws = [_Recording(law) for law in controller.laws]
    loop = SimulationLoop(plant, laws, LoopConfig(float(scenario.control_hz), path=path,
                                                  limits=controller.limits,
                                                  references=(op.height_m, op.airspeed_mps)),
                          frame=frame)
    events = sorted(scenario.events, key=lambda e: e.time_s)
    for k in range(round(scenario.duration_s * scenario.control_hz)):
        t = k / scenario.control_hz
        while events and events[0].time_s <= t + 1e-9:
            loop.formation_command(event_command(events.pop(0)))
        assert loop.step()
    return laws, frame, loop


def _slot_array(s: SlotReference) -> np.ndarray:
    return np.array(dataclasses.astuple(s))


def test_the_direct_path_hands_every_law_the_frames_slot_and_records_it() -> None:
    laws, frame, loop = _fly(BASE, "direct")
    for i, law in enumerate(laws):
        assert len(law.ticks) == 240
        for tick in law.ticks:
            assert tick.slot == frame.slot(i + 1, tick.t_s)  # exact: the frame's own
    rec = loop.record()
    assert rec.slot_m is not None and rec.frame is not None
    assert rec.slot_m.shape == (4, 240, 3) and rec.frame.shape == (240, 6)
    for k, t in enumerate(rec.time_s):
        np.testing.assert_array_equal(rec.slot_m[:, k], frame.slot_positions(float(t)))
        np.testing.assert_array_equal(rec.frame[k], frame.state(float(t)).row())
    assert rec.frame[-1, 3] > 0.0  # the turn to 60 deg is under way
    assert frame.shape == "line_abreast"


def test_lockstep_mavlink_hands_the_laws_the_direct_paths_slots_within_float32() -> None:
    direct, _, loop_d = _fly(BASE, "direct")
    mavlink, _, loop_m = _fly(BASE, "mavlink")
    for a, b in zip(direct, mavlink, strict=True):
        assert [t.t_s for t in a.ticks] == pytest.approx([t.t_s for t in b.ticks], abs=1e-6)
        for ta, tb in zip(a.ticks, b.ticks, strict=True):
            assert tb.slot is not None and ta.slot is not None
            x, y = _slot_array(ta.slot), _slot_array(tb.slot)
            np.testing.assert_allclose(y[:3], x[:3], atol=1e-4)  # positions to 1,000 m
            np.testing.assert_allclose(y[3:], x[3:], rtol=1e-6, atol=1e-6)
    # the frame took the events from the vehicles at the same ticks: the records agree
    rd, rm = loop_d.record(), loop_m.record()
    np.testing.assert_array_equal(rd.frame, rm.frame)
    np.testing.assert_array_equal(rd.slot_m, rm.slot_m)
    counters = loop_m.counters()
    assert counters["formation_commands_flown"] == 3  # heading; shape and airspeed
    assert counters["reference_commands_sent"] == 4 * 2  # heading + airspeed to 4 vehicles
    assert counters["parameter_commands_sent"] == 4  # XRAE_FORM_SHAPE to 4 vehicles
    acks = loop_m.path.ground_station.acks  # type: ignore[attr-defined]
    assert len(acks) == 8 and {a[3] for a in acks} == {0}  # MAV_RESULT_ACCEPTED


def test_the_paper_formation_has_no_slot_and_no_frame() -> None:
    table = {"name": "heights", "duration_s": 0.5, "plants": ["linear"]}
    result = run_scenario(scenario_from_dict(table))
    assert result.record.slot_m is None and result.record.frame is None
    assert scenario_frame(scenario_from_dict(table), operating_point(
        scenario_from_dict(table), "linear")) is None


def test_a_run_in_a_frame_starts_every_aircraft_in_its_slot_on_the_frames_heading() -> None:
    table = {**BASE, "plants": ["native"], "duration_s": 0.1, "events": [],
             "formation": {**BASE["formation"], "heading_deg": 90.0, "north_m": 100.0}}
    scenario = scenario_from_dict(table)
    op = operating_point(scenario, "native")
    frame = scenario_frame(scenario, op)
    assert frame is not None
    x0 = _build_plant(scenario, "native", op, frame).states()
    slots = frame.slot_positions(0.0)
    np.testing.assert_allclose(x0[:, :3], slots, atol=1e-6)  # the plant's own round trip
    np.testing.assert_allclose(x0[:, 11], math.pi / 2, atol=1e-9)
    assert slots[1].tolist() == pytest.approx([100.0 - 25.0, -25.0, op.height_m])  # v: behind


@pytest.mark.parametrize(("patch", "message"), [
    ({"formation": {"heading_deg": 30.0}},
     "formation.heading_deg: describes the moving formation frame"),
    ({"formation": {"graph": "ring:4", "shape": "v", "slots": [[0, 0, 0]] * 4}},
     "formation.slots: both a shape"),
    ({"formation": {"graph": "ring:4", "slots": [[0, 0, 0]] * 3}},
     "formation.slots: 3 slots for 4 agents"),
    ({"events": [{"time_s": 1.0, "heading_deg": 90.0}]},
     "events[0]: a formation command needs a formation frame"),
    ({"formation": {"graph": "ring:4", "shape": "v"}, "events": [{"time_s": 1.0}]},
     "events[0]: commands nothing"),
    ({"formation": {"graph": "ring:4", "slots": [[0, 0, 0]] * 4},
      "events": [{"time_s": 1.0, "spacing_m": 20.0}]},
     "events[0].spacing_m: the slots are explicit"),
    ({"formation": {"graph": "ring:4", "shape": "v"},
      "events": [{"time_s": 1.0, "airspeed_mps": 60.0}]},
     "events[0].airspeed_mps: 60 m/s puts the airspeed demand at 60 m/s, outside"),
    ({"formation": {"graph": "ring:4", "shape": "wedge"}}, "formation.shape"),
])
def test_bad_frame_keys_are_one_line_naming_the_key(patch: dict[str, Any], message: str
                                                    ) -> None:
    table = {"name": "bad", "duration_s": 5.0, **patch}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(table)
    assert message in str(info.value) and "\n" not in str(info.value)
