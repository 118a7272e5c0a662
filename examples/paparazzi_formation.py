"""Paparazzi's formation rule as a plug-in, written only against the public controller interface.

The rule is ``formation_flight()`` of Paparazzi's
``sw/airborne/modules/multi/formation.c`` (read at commit
085db32b86220396ec8a8eb33dc0646bbf079fb6; line numbers are that file's). It
runs in the navigation task, at 4 Hz (``nav_hz``: the slot message goes out
every 4th call, ``if (++_1Hz >= 4)``, line 155, once a second); the inner
loops run at the control rate on the demands held in between.

- **Slots rotated by the leader's course** (``FORM_MODE_COURSE``, lines
  175-183; the module's default ``FORM_MODE`` 0 keeps them fixed north/east,
  issue 27 asks for the course frame, ``course_mode`` = 1). Paparazzi's slot
  (east, north) are then (forward, left) of the course: here the slot's
  (along, cross) of the formation frame, rotated by the leader's course.
- **Consensus on slot errors** (lines 186-215): over every neighbour heard
  within ``FORM_CARROT`` = 2 s (``if (delta_t > FORM_CARROT)`` marks it
  ``LOST``, lines 190-193) and within ``FORM_PROX`` = 20 m of height (line
  198), the position error ``(neighbour extrapolated - own) - (neighbour's
  slot - own slot)`` is summed, north, east and up (lines 199-203), and
  averaged over their number (``_nb = Max(1, nb)``, lines 211-214); the
  speed error is the mean ground speed of all of them and this aircraft
  less its own (line 215).
- **Neighbours extrapolated by velocity x data age**: ``ac->east +
  ac->gspeed * sinf(ac->course) * delta_t`` (lines 199, 201), ``delta_t``
  the age of the neighbour's data (line 190); the height is not
  extrapolated (line 203), nor the leader in the carrot (line 236).
- **Height** (lines 222-230): the leader's height less its slot's plus this
  aircraft's slot, plus ``coef_form_alt`` times the averaged height error;
  the leader flies its own (``nav_altitude``) plus the same correction.
- **Carrot** (lines 232-241): a follower flies to the point ``NOMINAL_AIRSPEED
  * form_carrot`` ahead of the leader on its course, shifted by the slot
  difference (``fly_to_xy``): here the course to that point; the leader
  flies its flight plan, here the formation's slot (``rival_inner.fly_slot``).
- **Speed** (lines 251-256): when a neighbour counted (``if (nb > 0)``),
  ``cruise += coef_form_pos * (form_n * ch + form_e * sh) + coef_form_speed *
  form_speed``: the averaged position error along the own course and the
  speed error. Paparazzi adds them to the cruise *throttle*; here to the
  *airspeed* demand (the formation's airspeed reference as
  ``NOMINAL_AIRSPEED``), which the inner loops hold.

**Gains.** The module's defaults ``FORM_POS_PGAIN``, ``FORM_SPEED_PGAIN``,
``FORM_ALTITUDE_PGAIN`` are 0 (lines 42-56: no formation correction until an
airframe file sets them), so they do not apply: ``k_pos`` = 0.1 (m/s per m),
``k_speed`` = 0.5, ``k_alt`` = 0.3 here, chosen, not the module's.
``FORM_CARROT`` (2 s) and ``FORM_PROX`` (20 m) are the module's (lines 39, 59).

**Beyond the module.** Paparazzi hears every aircraft through its ground
segment; here an aircraft hears only its graph neighbours. A follower with
no fresh leader among its neighbours takes as its reference (for the carrot,
the height and the course of the slot frame) its fresh neighbour nearest the
leader in hops (the lower id on a tie), among those nearer the leader than
itself (so that two aircraft never take each other as reference); with none
fresh it holds its last course, height and airspeed (the module would fly on
to the leader's stale carrot).

Inner loops: ``rival_inner.InnerLoops``, the same as examples/plane_follow.py
(the comparison is of the rules). ``[controller.params]``: the keys of
:data:`DEFAULT_PARAMS` and ``rival_inner.DEFAULT_INNER``.

Use it from a scenario with a ``[formation]`` shape: ``controller.kind =
"paparazzi_formation:factory"`` (the module is found next to the scenario file).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rival_inner import (
    DEFAULT_INNER,
    SHARED_FIELDS,
    FormationError,
    Guidance,
    InnerLoops,
    NeighbourState,
    fly_slot,
    ground_velocity,
    hops_to,
    shared_state,
)

from controllers.interface import ControlOutput, DesignContext, SlotReference, Tick

__all__ = ["DEFAULT_PARAMS", "Consensus", "PaparazziFormation", "consensus", "factory"]

#: The module's constants (FORM_*) and this plug-in's gains (module docstring).
DEFAULT_PARAMS: dict[str, float] = {
    "leader_id": 1.0,  # leader_id
    "nav_hz": 4.0,  # the navigation task's rate [Hz]
    "carrot_s": 2.0,  # FORM_CARROT [s]: the carrot's time ahead and the neighbour timeout
    "prox_m": 20.0,  # FORM_PROX [m]
    "course_mode": 1.0,  # FORM_MODE: 1 = FORM_MODE_COURSE, 0 = slots fixed north/east
    "k_pos": 0.1,  # coef_form_pos [m/s per m] (module default 0)
    "k_speed": 0.5,  # coef_form_speed [1] (module default 0)
    "k_alt": 0.3,  # coef_form_alt [1] (module default 0)
}


@dataclass(frozen=True)
class Consensus:
    """The averaged errors of lines 186-215.

    Attributes
    ----------
    north_m, east_m, up_m
        Mean over the counted neighbours of (neighbour - own) - (its slot - own slot) [m].
    speed_mps
        Mean ground speed of the counted neighbours and this aircraft, less its own [m/s].
    counted
        The neighbours counted (``nb``).
    lost
        The neighbours heard once but older than the timeout (``LOST``).
    """

    north_m: float
    east_m: float
    up_m: float
    speed_mps: float
    counted: tuple[int, ...]
    lost: tuple[int, ...]


def slot_offset_ned(along_m: float, cross_m: float, course_rad: float
                    ) -> tuple[float, float]:
    """A slot's (north, east) offset [m] in the frame rotated by ``course_rad``.

    >>> tuple(round(x, 9) for x in slot_offset_ned(10.0, 5.0, math.pi / 2))
    (-5.0, 10.0)
    """
    c, s = math.cos(course_rad), math.sin(course_rad)
    return along_m * c - cross_m * s, along_m * s + cross_m * c


def consensus(own_ned: tuple[float, float, float], own_slot: tuple[float, float, float],
              own_groundspeed_mps: float, neighbours: Mapping[int, NeighbourState],
              course_rad: float, carrot_s: float, prox_m: float) -> Consensus:
    """Lines 186-215 of formation.c over ``neighbours`` (module docstring).

    ``own_ned`` is (north, east, height) [m], ``own_slot`` (along, cross, up) [m]; the
    slots are rotated by ``course_rad`` (the leader's course, or 0 with slots fixed).
    """
    own_n, own_e = slot_offset_ned(own_slot[0], own_slot[1], course_rad)
    sum_n = sum_e = sum_a = 0.0
    speeds = own_groundspeed_mps
    counted: list[int] = []
    lost: list[int] = []
    for j, ac in sorted(neighbours.items()):
        if ac.age_s > carrot_s:
            lost.append(j)
            continue
        if abs(own_ned[2] - ac.height_m) >= prox_m:
            continue
        slot_n, slot_e = slot_offset_ned(ac.slot_along_m, ac.slot_cross_m, course_rad)
        n, e, _ = ac.extrapolated(ac.age_s)
        sum_n += (n - own_ned[0]) - (slot_n - own_n)
        sum_e += (e - own_ned[1]) - (slot_e - own_e)
        sum_a += (ac.height_m - own_ned[2]) - (ac.slot_up_m - own_slot[2])
        speeds += ac.groundspeed_mps
        counted.append(j)
    nb = max(1, len(counted))
    return Consensus(sum_n / nb, sum_e / nb, sum_a / nb,
                     speeds / (len(counted) + 1) - own_groundspeed_mps,
                     tuple(counted), tuple(lost))


class PaparazziFormation:
    """One aircraft of Paparazzi's formation rule (module docstring); implements AgentControl."""

    shared_size = len(SHARED_FIELDS)
    tracked = frozenset({"height", "airspeed"})

    def __init__(self, context: DesignContext, params: Mapping[str, Any]) -> None:
        known = set(DEFAULT_PARAMS) | set(DEFAULT_INNER)
        unknown = set(params) - known
        if unknown:
            raise FormationError(f"unknown paparazzi_formation parameters {sorted(unknown)}; "
                                 f"known: {sorted(known)}")
        self.p = {**DEFAULT_PARAMS, **{k: float(v) for k, v in params.items()
                                       if k in DEFAULT_PARAMS}}
        self.agent_id = context.agent_id
        self.neighbours = context.neighbours
        self.leader_id = int(self.p["leader_id"])
        hops = hops_to(context, self.leader_id)
        if context.agent_id not in hops:
            raise FormationError(
                f"paparazzi_formation: agent {context.agent_id} has no path to the leader "
                f"{self.leader_id} in the formation's graph: connect it or set "
                "[controller.params] leader_id")
        #: Neighbours in the order they are taken as the reference: only those nearer the
        #: leader than this aircraft (references never loop), nearest first.
        mine = hops[context.agent_id]
        self.preference = tuple(sorted((j for j in context.neighbours
                                        if j in hops and hops[j] < mine),
                                       key=lambda j: (hops[j], j)))
        self.inner = InnerLoops(context, params)
        self.guidance: Guidance | None = None
        self.next_update_s = -math.inf
        self.last: Consensus | None = None

    def step(self, tick: Tick) -> ControlOutput:
        """Guidance at ``nav_hz`` (held in between), inner loops every tick."""
        slot = tick.slot
        if slot is None:
            raise FormationError("paparazzi_formation flies a formation in three dimensions: "
                                 "give the scenario's [formation] a shape or offsets")
        if tick.t_s >= self.next_update_s - 1e-9 or self.guidance is None:
            self.guidance = self.update(tick, slot)
            self.next_update_s = tick.t_s + 1.0 / self.p["nav_hz"]
        command, bank = self.inner.command(tick.t_s, tick.own, self.guidance)
        detail = {"guidance": self.guidance, "bank_demand_rad": bank,
                  "consensus": self.last}
        return ControlOutput(command, shared_state(tick.own, slot), detail)

    def heard(self, tick: Tick) -> dict[int, NeighbourState]:
        """Every neighbour heard so far, read back with its data's age."""
        return {j: NeighbourState.read(s.vector, tick.t_s - s.stamp_s)
                for j, s in tick.neighbours.items() if j in self.neighbours}

    def reference(self, heard: Mapping[int, NeighbourState]) -> NeighbourState | None:
        """The aircraft whose course, position and height the follower's carrot is built
        on: the leader, else the fresh neighbour nearest it (module docstring)."""
        for j in self.preference:
            ac = heard.get(j)
            if ac is not None and ac.age_s <= self.p["carrot_s"]:
                return ac
        return None

    def update(self, tick: Tick, slot: SlotReference) -> Guidance:
        """One call of ``formation_flight()`` (module docstring)."""
        p, own = self.p, tick.own
        vn, ve, _ = ground_velocity(own)
        course_own = math.atan2(ve, vn)
        heard = self.heard(tick)
        is_leader = self.agent_id == self.leader_id
        ref = None if is_leader else self.reference(heard)
        if not is_leader and ref is None:
            self.last = None
            return self._hold(tick)
        frame_course = course_own if ref is None else ref.course_rad
        if p["course_mode"] <= 0.0:
            frame_course = 0.0
        own_slot = (slot.along_m, slot.cross_m, slot.up_m)
        form = consensus((own.north_m, own.east_m, own.height_m), own_slot,
                         math.hypot(vn, ve), heard, frame_course, p["carrot_s"], p["prox_m"])
        self.last = form
        nominal = tick.references.airspeed_mps
        if is_leader or ref is None:
            plan = fly_slot(slot, own)
            height, course, nominal = plan.height_m, plan.course_rad, plan.airspeed_mps
            turn = plan.turn_rate_rps
        else:
            course, height = self._carrot(tick, slot, ref, frame_course, nominal)
            turn = 0.0
        height += p["k_alt"] * form.up_m
        airspeed = nominal
        if form.counted:
            along = form.north_m * math.cos(course_own) + form.east_m * math.sin(course_own)
            airspeed += p["k_pos"] * along + p["k_speed"] * form.speed_mps
        return Guidance(course, height, airspeed, turn)

    def _carrot(self, tick: Tick, slot: SlotReference, ref: NeighbourState,
                frame_course: float, nominal_mps: float) -> tuple[float, float]:
        """The follower's course to the carrot and its height (lines 222-241)."""
        own_n, own_e = slot_offset_ned(slot.along_m, slot.cross_m, frame_course)
        ref_n, ref_e = slot_offset_ned(ref.slot_along_m, ref.slot_cross_m, frame_course)
        ahead = nominal_mps * self.p["carrot_s"]
        north = ref.north_m + ahead * math.cos(ref.course_rad) + (own_n - ref_n)
        east = ref.east_m + ahead * math.sin(ref.course_rad) + (own_e - ref_e)
        course = math.atan2(east - tick.own.east_m, north - tick.own.north_m)
        return course, ref.height_m - ref.slot_up_m + slot.up_m

    def _hold(self, tick: Tick) -> Guidance:
        """No fresh neighbour: the last demands (module docstring)."""
        if self.guidance is not None:
            g = self.guidance
            return Guidance(g.course_rad, g.height_m, g.airspeed_mps)
        vn, ve, _ = ground_velocity(tick.own)
        return Guidance(math.atan2(ve, vn), tick.references.height_m,
                        tick.references.airspeed_mps)


def factory(context: DesignContext) -> PaparazziFormation:
    """The controller of ``context.agent_id``, parameters from ``[controller.params]``."""
    return PaparazziFormation(context, context.params)
