"""A short run made to fly a formation turn: the record of a 2 s linear run whose positions,
headings, slots and frame are replaced by a closed-form 20 deg-bank turn (tests of
timeseries.csv's track columns, the track figures and flight.acmi)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.atmosphere import G0_MPS2
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict

#: The turn: frame airspeed [m/s], bank [rad], turn rate g tan(phi) / V [rad/s] (0.1190).
V_MPS = 30.0
BANK_RAD = math.radians(20.0)
TURN_RATE_RPS = G0_MPS2 * math.tan(BANK_RAD) / V_MPS
#: Slot offsets (along, cross right, up) [m] of agents 1-4: a V of four.
OFFSETS_M = np.array([[0.0, 0.0, 0.0], [-20.0, -20.0, 0.0], [-20.0, 20.0, 0.0],
                      [-40.0, 40.0, 5.0]])
#: Each aircraft's error from its slot (along, cross, up) [m], constant.
ERRORS_M = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0], [-3.0, 1.5, -1.0], [2.5, 0.25, 0.0]])
#: Where the frame starts [m] and its course [rad].
START_NE_M = (1200.0, -800.0)
COURSE0_RAD = math.radians(30.0)


def _rotate(course: np.ndarray, along: np.ndarray, cross: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    return (along * np.cos(course) - cross * np.sin(course),
            along * np.sin(course) + cross * np.cos(course))


def formation_turn(result: RunResult) -> RunResult:
    """``result`` with its record flying the turn: frame, slots, aircraft at slot + ERRORS_M
    (in the frame's axes), yaw = course, roll = bank."""
    rec = result.record
    t = rec.time_s
    course = COURSE0_RAD + TURN_RATE_RPS * t
    radius = V_MPS / TURN_RATE_RPS
    h0 = float(rec.height_m[0, 0])
    # arc of a right turn from START_NE_M at COURSE0_RAD
    fn = START_NE_M[0] + radius * (np.sin(course) - math.sin(COURSE0_RAD))
    fe = START_NE_M[1] - radius * (np.cos(course) - math.cos(COURSE0_RAD))
    frame = np.column_stack([fn, fe, np.full_like(t, h0), course,
                             np.full_like(t, TURN_RATE_RPS), np.full_like(t, V_MPS)])
    n = rec.n_agents
    slot = np.empty((n, t.size, 3))
    states = rec.states.copy()
    for k in range(n):
        dn, de = _rotate(course, np.full_like(t, OFFSETS_M[k, 0]), np.full_like(t, OFFSETS_M[k, 1]))
        slot[k] = np.column_stack([fn + dn, fe + de, h0 + np.full_like(t, OFFSETS_M[k, 2])])
        en, ee = _rotate(course, np.full_like(t, ERRORS_M[k, 0]), np.full_like(t, ERRORS_M[k, 1]))
        states[k, :, st.NORTH] = slot[k, :, 0] + en
        states[k, :, st.EAST] = slot[k, :, 1] + ee
        states[k, :, st.HEIGHT] = slot[k, :, 2] + ERRORS_M[k, 2]
        states[k, :, st.PSI] = course
        states[k, :, st.PHI] = BANK_RAD
    record = dataclasses.replace(rec, states=states, slot_m=slot, frame=frame)
    return dataclasses.replace(result, record=record)


def short_formation_run() -> RunResult:
    """A 2 s linear run of four (impulse at 0.5 s, link 1-2 cut at 1 s) flown as the turn."""
    s = scenario_from_dict({"name": "turn", "duration_s": 2.0, "disturbances": {
        "impulses": [{"agent": 1, "time_s": 0.5, "delta_w_mps": 0.5}]},
        "comms": {"cuts": [{"link": [1, 2], "at_s": 1.0, "restore_s": 1.5}]}})
    return formation_turn(run_scenario(s, "linear"))
