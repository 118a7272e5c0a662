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
from xrae_jsbsim.sim.scenario import ScenarioError, load_scenario, scenario_from_dict

BASE: dict[str, Any] = {
    "name": "frame_paths",
    "duration_s": 3.0,
    "plants": ["linear"],
    "formation": {"graph": "ring:4", "shape": "v", "spacing_m": 25.0, "heading_deg": 0.0},
    "events": [{"time_s": 1.0, "heading_deg": 60.0},
               {"time_s": 2.0, "shape": "line_abreast", "airspeed_mps": 31.0},
               {"time_s": 2.5, "heading_deg": -90.0, "direction": "left"}],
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


@pytest.mark.slow
def test_the_direct_path_hands_every_law_the_frames_slot_and_records_it() -> None:
    laws, frame, loop = _fly(BASE, "direct")
    for i, law in enumerate(laws):
        assert len(law.ticks) == 120
        for tick in law.ticks:
            assert tick.slot == frame.slot(i + 1, tick.t_s)  # exact: the frame's own
    rec = loop.record()
    assert rec.slot_m is not None and rec.frame is not None
    assert rec.slot_m.shape == (4, 120, 3) and rec.frame.shape == (120, 6)
    for k, t in enumerate(rec.time_s):
        np.testing.assert_array_equal(rec.slot_m[:, k], frame.slot_positions(float(t)))
        np.testing.assert_array_equal(rec.frame[k], frame.state(float(t)).row())
    assert rec.frame[-1, 3] > 0.0  # still right of north: on the way left to 270 deg
    assert math.remainder(frame.course_target_rad + math.pi / 2, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-12)
    assert frame.shape == "line_abreast"


@pytest.mark.slow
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
    assert counters["formation_commands_flown"] == 4  # heading; shape and airspeed; heading
    assert counters["reference_commands_sent"] == 4 * 3  # 2 headings + airspeed, 4 vehicles
    assert counters["parameter_commands_sent"] == 4  # XRAE_FORM_SHAPE to 4 vehicles
    acks = loop_m.path.ground_station.acks  # type: ignore[attr-defined]
    assert len(acks) == 12 and {a[3] for a in acks} == {0}  # MAV_RESULT_ACCEPTED


def test_the_paper_formation_has_no_slot_and_no_frame() -> None:
    table = {"name": "heights", "duration_s": 0.5, "plants": ["linear"]}
    result = run_scenario(scenario_from_dict(table))
    assert result.record.slot_m is None and result.record.frame is None
    assert scenario_frame(scenario_from_dict(table), operating_point(
        scenario_from_dict(table), "linear")) is None


@pytest.mark.parametrize("plant", ["native", "jsbsim"])
def test_a_run_in_a_frame_starts_every_aircraft_in_its_slot_on_the_frames_heading(
        plant: str) -> None:
    table = {**BASE, "plants": [plant], "duration_s": 0.1, "events": [],
             "formation": {**BASE["formation"], "heading_deg": 90.0, "north_m": 100.0}}
    scenario = scenario_from_dict(table)
    op = operating_point(scenario, plant)
    frame = scenario_frame(scenario, op)
    assert frame is not None
    aircraft = _build_plant(scenario, plant, op, frame)
    x0 = aircraft.states()
    slots = frame.slot_positions(0.0)
    np.testing.assert_allclose(x0[:, :3], slots, atol=1e-6)  # the plant's own round trip
    np.testing.assert_allclose(x0[:, 11], math.pi / 2, atol=1e-9)
    # heading 090: 25 m behind is 25 m west, 25 m right is 25 m south
    assert slots[1].tolist() == pytest.approx([100.0 - 25.0, -25.0, op.height_m])
    aircraft.step(round(aircraft.physics_hz))  # one second at trim, on the slots' course
    np.testing.assert_allclose(aircraft.states()[:, :3], frame.slot_positions(1.0), atol=1e-3)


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


#: A plug-in whose elevator depends on its slot (a fault without one), for the external run.
SLOT_PLUGIN = '''
import numpy as np
from controllers.interface import ControlCommand, ControlOutput

class SlotLaw:
    shared_size = 1
    tracked = frozenset()

    def __init__(self, ctx):
        self.agent_id, self.neighbours, self.trim = ctx.agent_id, ctx.neighbours, ctx.trim

    def step(self, tick):
        s = tick.slot
        if s is None:
            raise RuntimeError("no slot")
        e = self.trim.elevator0_rad + 1e-3 * s.turn_rate_rps + 1e-6 * s.east_m
        return ControlOutput(ControlCommand(e, self.trim.throttle0, 0.0, 0.0),
                             np.array([s.north_m]))

def factory(ctx):
    return SlotLaw(ctx)
'''


@pytest.mark.slow
@pytest.mark.network
def test_external_agents_get_their_slots_as_in_process_agents_do(tmp_path) -> None:
    import test_external as ext  # the suite's external-run helpers

    (tmp_path / "slotlaw.py").write_text(SLOT_PLUGIN)
    path = tmp_path / "slots.toml"
    path.write_text(
        'name = "slots"\nduration_s = 2.0\nplants = ["linear"]\n'
        '[formation]\ngraph = "path:2"\nshape = "echelon_right"\n'
        '[controller]\nkind = "slotlaw:factory"\n'
        '[[events]]\ntime_s = 0.5\nheading_deg = 45.0\n')
    tokens = tmp_path / "slots.agent-tokens"
    run = ext._Run(path, "linear", token_file=tokens)
    agents = [ext._agent("ours", i, p, path, "linear", token_file=tokens)
              for i, p in run.ports.items()]
    external = run.join(agents)
    inproc = run_scenario(load_scenario(path))
    for r in (external, inproc):
        assert r.counters["controller_faults"]["total"] == 0  # a slot at every tick
    assert external.transport == "external"
    # the same frames to the same code in other processes: the same heights (float32: 1e-3 m)
    assert np.abs(external.height_m - inproc.height_m).max() < 1e-3
    np.testing.assert_array_equal(external.record.slot_m, inproc.record.slot_m)


@pytest.mark.slow
def test_the_runs_own_formation_commands_are_not_outside_changes() -> None:
    result = run_scenario(scenario_from_dict(BASE))  # in-process MAVLink: events over it
    changes = result.run_summary.formation.outside_changes
    assert changes is not None
    assert (changes.references, changes.parameters) == (0, 0)
    assert result.counters["parameter_commands_sent"] == 4  # the shape, to 4 vehicles
    assert result.record.frame is not None
    t_end = float(result.record.time_s[-1])  # ramping to 31 m/s at 0.5 m/s^2 from 2 s
    assert result.record.frame[-1, 5] == pytest.approx(30.0 + 0.5 * (t_end - 2.0), rel=1e-12)
