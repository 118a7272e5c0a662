"""ArduPilot's plane-follow rule as a plug-in, written only against the public controller interface.

The rule is the Lua applet ``libraries/AP_Scripting/applets/plane_follow.lua``
of ArduPilot (read at commit 0797cd9dec36603c75f06ad1356488aca9375ba1; the
quotes below are its lines, to find with a text search) with the AP_Follow
library it calls. One aircraft leads; each follower follows one target
aircraft (its ``FOLL_SYSID``) at its offset from it.

**Who follows whom.** The leader (``leader_id``, agent 1 by default) flies
the formation's slot itself (``rival_inner.fly_slot``: the flight plan the
applet leaves to the lead aircraft). A follower's target is the leader when
they share a link; in a graph where it does not, its target is its
neighbour nearest the leader in hops (the lower id on a tie), at the offset
between their slots: a chain of plane-follows, fixed at design time as
``FOLL_SYSID`` is. The offset is the follower's slot minus its target's
(along, cross, up) in the formation frame, rotated by the target's heading
(AP_Follow with ``FOLL_OFS_TYPE`` = 1: ``rotate_vector(off, target_heading_deg)``).

**Each update** (every ``refresh_s`` = 0.05 s, ``FOLLP_REFRESH``: 20 Hz; the
inner loops run at the control rate in between on the demands held):

- the target's position is extrapolated by its velocity over the data's age
  (AP_Follow's estimate) and the offset added
  (``get_target_location_and_velocity_ofs``);
- along- and cross-track distances to that point along the follower's ground
  velocity (``calculate_track_distance``; cross positive when the point is to
  the left, ``return along_track_distance, -cross_track_distance``);
- ``projected_distance = along_track_distance - airspeed_difference *
  DISTANCE_LOOKAHEAD_SECONDS`` with the 3 s look-ahead (``FOLLP_LKAHD``);
- a turn: when the target's roll exceeds 0.1 rad or its roll rate 1 rad/s,
  ``target_turn_radius = vehicle_airspeed * vehicle_airspeed / (9.80665 *
  math.tan(target_attitude.roll + rollspeed_impact))``, the roll extrapolated
  by its rate over the data's age + 1 s (the applet multiplies the rate in
  rad/s by milliseconds, ``rollspeed * (target_attitude.delay_ms + 1000)``;
  here seconds, and the extrapolated roll is kept within the bank limit so
  that the tangent stays finite); the follower's airspeed ratio is
  ``(R - y) / R`` with R signed (positive turning right) and y the follower's
  offset to the right (``FOLL_OFS_Y``): the outside aircraft faster, the
  inside slower, within ``constrain(my_airspeed / target_airspeed, 0.0,
  2.0)``. The applet's inside branch (``turn_radius = target_turn_radius -
  foll_ofs_y``) is this; its outside branch (``target_turn_radius +
  foll_ofs_y``) slows the outside follower too when R and y have opposite
  signs, and is not followed;
- the heading: the target's heading when close (``math.abs(along_track_distance)
  < airspeed_max * 0.75 or ...``, turning, or close/overshot and not too
  wide), else the bearing to the offset point; then the cross-track PID
  ``corrected_heading = desired_track_heading - correction`` with
  ``correction = kp e + kd de/dt + ki integral(e)`` in degrees per metre
  (0.8, 0.5, 0.01; ``FOLLP_XT_*``), the integral within +-100, the
  correction within +-45 deg (``FOLLP_XT_MAX``);
- the airspeed: ``dv_error = along_track_distance * refresh_rate * 2.0``, times
  5 when negative (``fudge factor ... harder to slow down``); the two speed
  PIDs of ``pid.lua`` (``speed_controller``) return their target plus P and I
  terms of gain 2.5e-4 (``FOLLP_D_P``, ``FOLLP_D_I``, ``FOLLP_V_P``,
  ``FOLLP_V_I``; their D terms, behind a 0.005 Hz filter, are left out), so
  the demand is the target's airspeed plus ``dv_error``, within the airspeed
  limits. The turn ratio scales the target's airspeed (``ratio_scales_airspeed``
  = 1, the rule as issue 27 states it); with 0 it scales ``dv_error`` as the
  applet's line ``dv_error = dv_error * turning_airspeed_ratio`` does, which
  leaves the airspeed demand unscaled at zero along-track distance;
- the height: the target's plus the offset's up (``FOLL_ALT_TYPE`` frames aside).

**Losing the target.** AP_Follow drops a target whose data is older than
``AP_FOLLOW_TIMEOUT_MS`` (3000 ms): up to then the extrapolated target is
followed. Without a target the applet counts ``lost_target_countdown`` down
(``FOLLP_TIMEOUT`` = 10 s) holding the target's last heading
(``set_vehicle_heading({heading = save_target_heading1})``, GUIDED keeping
the last height and airspeed demands); the target coming back resets the
count. At zero it switches to ``FOLLP_FAIL_MODE`` (RTL) and disables
following until the pilot re-enables it (``follow_mode.enabled = false``).
Here the fail mode is latched too: the aircraft leaves the formation and
flies the formation's height and airspeed references (``tick.references``)
on the course it held, wings level in still air; RTL itself (home, loiter)
has no counterpart in the testbed.

Inner loops: ``rival_inner.InnerLoops``, the same as examples/paparazzi_formation.py
(the comparison is of the rules). ``[controller.params]``: the keys of
:data:`DEFAULT_PARAMS` and ``rival_inner.DEFAULT_INNER``.

Use it from a scenario with a ``[formation]`` shape: ``controller.kind =
"plane_follow:factory"`` (the module is found next to the scenario file).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rival_inner import (
    DEFAULT_INNER,
    G_MPS2,
    SHARED_FIELDS,
    FormationError,
    Guidance,
    InnerLoops,
    NeighbourState,
    fly_slot,
    ground_velocity,
    hops_to,
    shared_state,
    wrap_pi,
)

from controllers.interface import ControlOutput, DesignContext, OwnMeasurement, Tick

__all__ = ["DEFAULT_PARAMS", "FollowState", "PlaneFollow", "factory", "target_of"]

#: The applet's parameters (FOLLP_*, AP_Follow's timeout) and this plug-in's own.
DEFAULT_PARAMS: dict[str, float] = {
    "leader_id": 1.0,  # FOLL_SYSID of the chain's head
    "refresh_s": 0.05,  # FOLLP_REFRESH [s]
    "lookahead_s": 3.0,  # FOLLP_LKAHD [s]
    "timeout_s": 10.0,  # FOLLP_TIMEOUT [s]
    "follow_timeout_s": 3.0,  # AP_FOLLOW_TIMEOUT_MS / 1000 [s]
    "dist_close_m": 75.0,  # FOLLP_DIST_CLOSE [m]
    "turn_deg": 15.0,  # FOLLP_TURN_DEG [deg]
    "overshoot_deg": 75.0,  # FOLLP_OVRSHT_DEG [deg]
    "wide_turns": 1.0,  # FOLLP_WIDE_TURNS
    "xt_p": 0.8, "xt_i": 0.01, "xt_d": 0.5,  # FOLLP_XT_P/I/D [deg/m, deg/(m s), deg s/m]
    "xt_max_deg": 45.0, "xt_i_max": 100.0,  # FOLLP_XT_MAX [deg], FOLLP_XT_I_MAX [m s]
    "speed_kp": 0.00025, "speed_ki": 0.00025,  # FOLLP_D_P/I = FOLLP_V_P/I
    "ratio_scales_airspeed": 1.0,  # 1: V_target * ratio; 0: the applet's dv_error * ratio
}

#: Roll [rad] and roll rate [rad/s] above which the target counts as turning (the applet's).
TURN_ROLL_RAD: float = 0.1
TURN_ROLL_RATE_RPS: float = 1.0


def target_of(context: DesignContext, leader_id: int) -> int | None:
    """The agent ``context``'s follower follows: the leader if a neighbour, else its
    neighbour nearest the leader in hops (lower id on a tie); None for the leader.

    Raises
    ------
    FormationError
        No neighbour of the agent reaches the leader.
    """
    if context.agent_id == leader_id:
        return None
    hops = hops_to(context, leader_id)
    reachable = [j for j in context.neighbours if j in hops]
    if not reachable:
        raise FormationError(
            f"plane_follow: agent {context.agent_id} has no path to the leader {leader_id} "
            "in the formation's graph: connect it or set [controller.params] leader_id")
    return min(reachable, key=lambda j: (hops[j], j))


@dataclass
class FollowState:
    """What the rule carries from one update to the next."""

    guidance: Guidance | None = None
    lost_since_s: float | None = None
    failed: bool = False
    last_target_heading_rad: float | None = None
    heading_saves: tuple[float | None, float | None] = (None, None)
    heading_saved_at_s: float = -math.inf
    xt_integral: float = 0.0
    xt_last_error: float = 0.0
    speed_i_distance: float = 0.0
    speed_i_velocity: float = 0.0
    next_update_s: float = -math.inf
    t_last_update_s: float | None = None


class PlaneFollow:
    """One aircraft of the plane-follow rule (module docstring); implements AgentControl."""

    shared_size = len(SHARED_FIELDS)
    tracked = frozenset({"height", "airspeed"})

    def __init__(self, context: DesignContext, params: Mapping[str, Any]) -> None:
        known = set(DEFAULT_PARAMS) | set(DEFAULT_INNER)
        unknown = set(params) - known
        if unknown:
            raise FormationError(f"unknown plane_follow parameters {sorted(unknown)}; "
                                 f"known: {sorted(known)}")
        self.p = {**DEFAULT_PARAMS, **{k: float(v) for k, v in params.items()
                                       if k in DEFAULT_PARAMS}}
        self.agent_id = context.agent_id
        self.neighbours = context.neighbours
        self.leader_id = int(self.p["leader_id"])
        self.target_id = target_of(context, self.leader_id)
        self.inner = InnerLoops(context, params)
        self.state = FollowState()

    def step(self, tick: Tick) -> ControlOutput:
        """Guidance every ``refresh_s`` (held in between), inner loops every tick."""
        slot = tick.slot
        if slot is None:
            raise FormationError("plane_follow flies a formation in three dimensions: give "
                                 "the scenario's [formation] a shape or offsets")
        st = self.state
        if self.target_id is None:
            st.guidance = fly_slot(slot, tick.own)
        elif tick.t_s >= st.next_update_s - 1e-9 or st.guidance is None:
            st.guidance = self.update(tick)
            st.next_update_s = tick.t_s + self.p["refresh_s"]
        command, bank = self.inner.command(tick.t_s, tick.own, st.guidance)
        detail = {"guidance": st.guidance, "bank_demand_rad": bank, "failed": st.failed,
                  "target": self.target_id}
        return ControlOutput(command, shared_state(tick.own, slot), detail)

    def update(self, tick: Tick) -> Guidance:
        """One update of the applet's ``Update()`` (module docstring)."""
        st = self.state
        if st.failed:
            return self._fail_guidance(tick)
        sample = None if self.target_id is None else tick.neighbours.get(self.target_id)
        age = math.inf if sample is None else tick.t_s - sample.stamp_s
        if sample is None or age > self.p["follow_timeout_s"]:
            if st.lost_since_s is None:
                st.lost_since_s = tick.t_s
            if tick.t_s - st.lost_since_s >= self.p["timeout_s"] - 1e-9:
                st.failed = True
                return self._fail_guidance(tick)
            return self._hold_guidance(tick)
        st.lost_since_s = None
        target = NeighbourState.read(sample.vector, age)
        return self.follow(tick, target)

    def _hold_guidance(self, tick: Tick) -> Guidance:
        """Lost target, countdown running: the target's last heading, demands kept."""
        st, own = self.state, tick.own
        last = st.guidance
        course = (st.last_target_heading_rad if st.last_target_heading_rad is not None
                  else _course(own))
        if last is None:
            return Guidance(course, tick.references.height_m, tick.references.airspeed_mps)
        return Guidance(course, last.height_m, last.airspeed_mps)

    def _fail_guidance(self, tick: Tick) -> Guidance:
        """Fail mode (latched): the formation's references on the course held."""
        last = self.state.guidance
        course = _course(tick.own) if last is None else last.course_rad
        return Guidance(course, tick.references.height_m, tick.references.airspeed_mps)

    def offset_point(self, tick: Tick, target: NeighbourState
                     ) -> tuple[float, float, float, float]:
        """The target's extrapolated position plus the offset rotated by its heading:
        (north, east, height) [m] and the offset's cross component y [m, right]."""
        slot = tick.slot
        assert slot is not None
        d_along = slot.along_m - target.slot_along_m
        d_cross = slot.cross_m - target.slot_cross_m
        d_up = slot.up_m - target.slot_up_m
        n, e, h = target.extrapolated(target.age_s)
        c, s = math.cos(target.heading_rad), math.sin(target.heading_rad)
        return (n + d_along * c - d_cross * s, e + d_along * s + d_cross * c, h + d_up,
                d_cross)

    def turn_ratio(self, target: NeighbourState, own: OwnMeasurement, y_m: float
                   ) -> tuple[float, bool]:
        """``(R - y) / R`` of the target's turn (module docstring) and whether it turns."""
        p = self.inner.p
        if not (target.airspeed_mps > p["airspeed_min_mps"] and (
                abs(target.roll_rad) > TURN_ROLL_RAD
                or abs(target.roll_rate_rps) > TURN_ROLL_RATE_RPS)):
            return 1.0, False
        limit = math.radians(p["bank_max_deg"])
        roll = target.roll_rad + target.roll_rate_rps * (target.age_s + 1.0)
        roll = min(max(roll, -limit), limit)
        if abs(roll) < 1e-6:
            return 1.0, True
        radius = own.airspeed_mps**2 / (G_MPS2 * math.tan(roll))
        mine = target.airspeed_mps / radius * (radius - y_m)
        if mine > p["airspeed_min_mps"] and target.airspeed_mps > 0.0:
            return min(max(mine / target.airspeed_mps, 0.0), 2.0), True
        return 1.0, True

    def follow(self, tick: Tick, target: NeighbourState) -> Guidance:
        """The applet's guidance with a target in hand (module docstring)."""
        st, own, p = self.state, tick.own, self.p
        north, east, height, y_m = self.offset_point(tick, target)
        along, cross = _track_distances(own, north - own.north_m, east - own.east_m)
        projected = along - (own.airspeed_mps - target.airspeed_mps) * p["lookahead_s"]
        target_angle = self._target_angle(tick.t_s, target.heading_rad)
        st.last_target_heading_rad = target.heading_rad
        close_m = p["dist_close_m"]
        ratio, rolling = self.turn_ratio(target, own, y_m)
        turning = rolling or (abs(projected) < 4.0 * close_m
                              and target_angle > p["turn_deg"])
        bearing = math.atan2(east - own.east_m, north - own.north_m)
        offset_angle = math.degrees(wrap_pi(own.psi_rad - bearing))
        too_close = 0.0 < projected < close_m and offset_angle < p["overshoot_deg"]
        overshot = not too_close and (
            ((projected < 0 or along < 0) and abs(along) < close_m)
            or offset_angle > p["overshoot_deg"])
        too_wide = abs(cross) > close_m / 4.0 and not turning
        v_max = self.inner.p["airspeed_max_mps"]
        by_heading = (abs(along) < v_max * 0.75 or abs(cross) < v_max * 0.25
                      or (turning and (p["wide_turns"] > 0 or y_m == 0.0))
                      or ((abs(projected) < close_m or overshot) and not too_wide))
        desired = target.heading_rad if by_heading else bearing
        course = self._cross_track(tick.t_s, desired, cross)
        airspeed = self._airspeed(along, ratio, target.airspeed_mps, own.airspeed_mps)
        st.t_last_update_s = tick.t_s
        return Guidance(course, height, airspeed)

    def _target_angle(self, t_s: float, heading_rad: float) -> float:
        """The larger heading change [deg] against the target's headings saved 1 s apart."""
        st = self.state
        diffs = [abs(math.degrees(wrap_pi(heading_rad - h))) for h in st.heading_saves
                 if h is not None]
        if t_s - st.heading_saved_at_s > 1.0:
            st.heading_saves = (heading_rad, st.heading_saves[0])
            st.heading_saved_at_s = t_s
        return max(diffs, default=0.0)

    def _cross_track(self, t_s: float, desired_rad: float, cross_m: float) -> float:
        """The applet's ``crosstrackpid:compute``: the heading less the correction [rad]."""
        st, p = self.state, self.p
        dt = 0.0 if st.t_last_update_s is None else t_s - st.t_last_update_s
        rate = (cross_m - st.xt_last_error) / dt if dt > 0.0 else 0.0
        st.xt_integral = min(max(st.xt_integral + cross_m * dt, -p["xt_i_max"]),
                             p["xt_i_max"])
        correction = p["xt_p"] * cross_m + p["xt_d"] * rate + p["xt_i"] * st.xt_integral
        correction = min(max(correction, -p["xt_max_deg"]), p["xt_max_deg"])
        st.xt_last_error = cross_m
        return wrap_pi(desired_rad - math.radians(correction))

    def _airspeed(self, along_m: float, ratio: float, target_mps: float, own_mps: float
                  ) -> float:
        """The airspeed demand [m/s] (module docstring: dv_error and the speed PIDs)."""
        p, lims = self.p, self.inner.p
        dv_error = along_m * p["refresh_s"] * 2.0
        if dv_error < 0.0:
            dv_error *= 5.0
        base = target_mps
        if p["ratio_scales_airspeed"] > 0.0:
            base = target_mps * ratio
        elif 0.0 < ratio < 2.0:
            dv_error *= ratio
        span = lims["airspeed_max_mps"] - lims["airspeed_min_mps"]
        st, dt = self.state, p["refresh_s"]
        st.speed_i_distance = min(max(st.speed_i_distance + p["speed_ki"] * dv_error * dt,
                                      -0.5), 0.5)
        dv = (base - own_mps) + dv_error * (1.0 + p["speed_kp"]) + st.speed_i_distance
        dv = min(max(dv, -span), span)
        st.speed_i_velocity = min(max(st.speed_i_velocity + p["speed_ki"] * dv * dt,
                                      -0.5), 0.5)
        new = own_mps + dv * (1.0 + p["speed_kp"]) + st.speed_i_velocity
        return self.inner.airspeed_limited(new)


def _course(own: OwnMeasurement) -> float:
    """The aircraft's ground course [rad] (its heading when nearly still)."""
    vn, ve, _ = ground_velocity(own)
    return math.atan2(ve, vn) if math.hypot(vn, ve) > 1.0 else own.psi_rad


def _track_distances(own: OwnMeasurement, d_north_m: float, d_east_m: float
                     ) -> tuple[float, float]:
    """The applet's ``calculate_track_distance``: (along, cross) [m] of a point
    ``(d_north_m, d_east_m)`` away along the ground velocity, cross positive to the left."""
    vn, ve, _ = ground_velocity(own)
    speed = math.hypot(vn, ve)
    if speed == 0.0:
        return 0.0, 0.0
    dn, de = vn / speed, ve / speed
    along = d_north_m * dn + d_east_m * de
    right = -d_north_m * de + d_east_m * dn
    return along, -right


def factory(context: DesignContext) -> PlaneFollow:
    """The controller of ``context.agent_id``, parameters from ``[controller.params]``."""
    return PlaneFollow(context, context.params)


