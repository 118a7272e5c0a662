"""The formation's moving frame: a reference point flown by commands, and a slot per aircraft.

The formation's *reference point* flies at the commanded airspeed along its
course at the commanded height; every aircraft has a *slot* fixed in the
frame at (along-track forward, cross-track right, up) from it. Commands
change the frame within stated limits (:class:`FrameLimits`):

- **heading**: a turn at the bank limit: turn rate ``g tan(bank_limit) / V``
  (``V`` the airspeed when the command arrives), or a slower rate asked for;
  the turn rate rolls in and out linearly in time over ``bank_limit /
  roll_rate`` seconds, so the feedforward bank ``atan(V w / g)`` is continuous
  (it rises from 0 to the bank limit in that time; its rate at the start is
  ``tan(phi)/phi`` times the roll rate, 1.04 at 20 deg). The turn goes the
  shortest way unless a direction is asked for, and ends with the course on
  the target and the turn rate zero. A heading command during a turn replans
  from the turn rate in force (no jump in turn rate or bank).
- **airspeed** and **height**: ramps at the acceleration and climb-rate limits.
- **shape**, **spacing** or explicit **offsets**: the slots move from where they
  are to the new offsets over ``transition_s`` with a smooth step
  (``3 u^2 - 2 u^3``: positions and velocities continuous).

Exactness. Within a segment (between two commands or two switches of a ramp)
the course is a quadratic and the airspeed a linear function of time, so the
frame is advanced segment by segment from the segment's start, never by
small steps: straight lines and constant-rate arcs in closed form, and the
roll-in and roll-out segments (course quadratic in time: Fresnel integrals)
by 24-point Gauss-Legendre quadrature, exact to rounding on a segment of a
few seconds. The frame's state at a time is a function of that time and the
commands only, never of how often it was asked (:meth:`FormationFrame.state`).

Slots. At offset ``(x, y, z)`` the slot moves as a point of a rigid body: its
ground velocity is ``(V - w y + x_dot) along + (w x + y_dot) cross``, its
feedforward airspeed the norm of that (``V (R - y) / R`` for a slot at cross
offset ``y`` and no along offset in a right turn of radius ``R = V / w``; the
slots' speeds are in the ratio of their turn radii), its feedforward bank
``atan(speed w / g)``. Still air: a wind is the laws' to fly.

Shapes (:data:`SHAPES`, agent ids 1..N in order, ``s`` the spacing [m]); the
reference point is agent 1's slot except where a line across the track is
centred on it:

==============  =================================================================
line_abreast    ``(0, (k - (N-1)/2) s, 0)``: a line across the track, centred
column          ``(-k s, 0, 0)``: one behind the other
echelon_right   ``(-k s, k s, 0)``: each one behind and to the right of the one before
echelon_left    ``(-k s, -k s, 0)``
v               apex at agent 1, then right and left in turn: ``(-m s, +-m s, 0)``
box             two abreast, rows behind: ``(-(k // 2) s, (k % 2 - 1/2) s, 0)``
diamond         lead, left, right, tail ``(0, 0), (-s, -s), (-s, s), (-2 s, 0)``; a
                fifth to eighth agent in a second diamond 3 s behind, and so on
==============  =================================================================

with ``k = i - 1`` for agent ``i``. This module uses numpy and math only, so
that the simulation and the MAVLink side can both hold a frame.
"""

from __future__ import annotations

import bisect
import cmath
import math
from dataclasses import dataclass

import numpy as np

from controllers.interface import SlotReference
from xrae_jsbsim.atmosphere import G0_MPS2
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.vehicle_limits import FORMATION_SHAPES

__all__ = [
    "DIRECTIONS",
    "SHAPES",
    "FormationFrame",
    "FrameCommand",
    "FrameError",
    "FrameLimits",
    "FrameState",
    "shape_offsets",
    "transition_time_s",
    "turn_time_s",
]

#: The named shapes, in the order a ground station's XRAE_FORM_SHAPE indexes them.
SHAPES: tuple[str, ...] = FORMATION_SHAPES
#: Turn directions of a heading command: -1 left (counter-clockwise), 0 the shortest way,
#: 1 right (clockwise), as MAV_CMD_CONDITION_YAW's param3.
DIRECTIONS: tuple[int, ...] = (-1, 0, 1)
#: Gauss-Legendre nodes and weights on [-1, 1] for the roll-in and roll-out segments.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)
#: Below this heading change over a segment [rad] an arc is integrated by quadrature
#: (its closed form divides by the turn rate).
_ARC_MIN_RAD = 1e-4


class FrameError(XraeError):
    """A formation frame was given what it cannot fly (a shape it does not know, a time
    before its last command, a spacing for explicit offsets); the message says what to do."""


@dataclass(frozen=True)
class FrameLimits:
    """What the formation's reference point may do.

    Attributes
    ----------
    bank_limit_rad
        Bank of the turns [rad]: turn rate ``g tan(bank) / V``.
    roll_rate_rps
        Roll rate [rad/s]: the turn rate ramps over ``bank_limit / roll_rate`` seconds.
    climb_rate_mps
        Height change rate [m/s].
    acceleration_mps2
        Airspeed change rate [m/s^2].
    transition_s
        Time a change of shape, spacing or offsets takes [s].
    """

    bank_limit_rad: float = math.radians(20.0)
    roll_rate_rps: float = math.radians(10.0)
    climb_rate_mps: float = 2.0
    acceleration_mps2: float = 0.5
    transition_s: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 < self.bank_limit_rad < math.radians(80.0):
            raise FrameError(f"bank limit {math.degrees(self.bank_limit_rad):g} deg: "
                             f"give one in (0, 80) deg")
        for name in ("roll_rate_rps", "climb_rate_mps", "acceleration_mps2", "transition_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise FrameError(f"{name} must be positive and finite, got {value}")

    @property
    def roll_time_s(self) -> float:
        """Time of a roll-in (and of a roll-out) to the bank limit [s]."""
        return self.bank_limit_rad / self.roll_rate_rps


@dataclass(frozen=True)
class FrameState:
    """The formation's reference point at a time (SI units, course from north clockwise)."""

    t_s: float
    north_m: float
    east_m: float
    height_m: float
    course_rad: float
    turn_rate_rps: float
    airspeed_mps: float

    def row(self) -> np.ndarray:
        """(6,) in :data:`xrae_jsbsim.sim.record.FRAME_COLUMNS` order, the course wrapped
        into [-pi, pi]."""
        return np.array([self.north_m, self.east_m, self.height_m,
                         math.remainder(self.course_rad, 2.0 * math.pi), self.turn_rate_rps,
                         self.airspeed_mps])


def shape_offsets(shape: str, n_agents: int, spacing_m: float) -> np.ndarray:
    """Slot offsets (N, 3): along (forward), cross (right), up [m] of a named shape.

    >>> shape_offsets("v", 4, 10.0).tolist()
    [[0.0, 0.0, 0.0], [-10.0, 10.0, 0.0], [-10.0, -10.0, 0.0], [-20.0, 20.0, 0.0]]

    Raises
    ------
    FrameError
        An unknown shape, no agent, or a spacing that is not finite and >= 0.
    """
    if shape not in SHAPES:
        raise FrameError(f"unknown formation shape {shape!r}; choose one of {', '.join(SHAPES)}")
    if n_agents < 1:
        raise FrameError(f"a formation needs at least one agent, got {n_agents}")
    if not (math.isfinite(spacing_m) and spacing_m >= 0.0):
        raise FrameError(f"spacing must be finite and >= 0 m, got {spacing_m}")
    k = np.arange(n_agents, dtype=float)
    s = float(spacing_m)
    out = np.zeros((n_agents, 3))
    if shape == "line_abreast":
        out[:, 1] = (k - (n_agents - 1) / 2.0) * s
    elif shape == "column":
        out[:, 0] = -k * s
    elif shape in ("echelon_left", "echelon_right"):
        out[:, 0] = -k * s
        out[:, 1] = (1.0 if shape == "echelon_right" else -1.0) * k * s
    elif shape == "v":
        m = np.floor((k + 1.0) / 2.0)
        side = np.where(k % 2 == 1, 1.0, -1.0)
        out[:, 0] = -m * s
        out[:, 1] = side * m * s
    elif shape == "box":
        out[:, 0] = -np.floor(k / 2.0) * s
        out[:, 1] = (k % 2 - 0.5) * s
    else:  # diamond
        lead = np.array([[0.0, 0.0], [-1.0, -1.0], [-1.0, 1.0], [-2.0, 0.0]])
        group = np.floor(k / 4.0)
        out[:, :2] = lead[(k % 4).astype(int)] * s
        out[:, 0] -= 3.0 * group * s
    return out + 0.0  # no negative zeros


def turn_time_s(heading_change_rad: float, airspeed_mps: float, limits: FrameLimits) -> float:
    """Time a turn from straight flight takes at the bank limit [s]: roll-in, steady arc,
    roll-out (closed form; a short turn never reaches the bank limit).

    >>> round(turn_time_s(math.pi / 2, 30.0, FrameLimits()), 3)
    15.202
    """
    w_max = G0_MPS2 * math.tan(limits.bank_limit_rad) / airspeed_mps
    accel = w_max / limits.roll_time_s
    d = abs(heading_change_rad)
    if d * accel <= w_max * w_max:  # never reaches the bank limit
        return 2.0 * math.sqrt(d / accel)
    return d / w_max + w_max / accel


@dataclass(frozen=True)
class _Phase:
    """A piece of a plan: from ``start_s`` to ``end_s`` the rate is ``rate`` (turn
    acceleration [rad/s^2], airspeed rate [m/s^2] or climb rate [m/s])."""

    start_s: float
    end_s: float
    rate: float


@dataclass(frozen=True)
class _Transition:
    """Offsets moving from ``start`` to ``end`` (N, 3) over [t0_s, t0_s + duration_s]."""

    t0_s: float
    duration_s: float
    start: np.ndarray
    end: np.ndarray

    def at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (N, 3) [m] and their rates (N, 3) [m/s] at ``t_s``."""
        u = min(max((t_s - self.t0_s) / self.duration_s, 0.0), 1.0)
        s = u * u * (3.0 - 2.0 * u)
        ds = 6.0 * u * (1.0 - u) / self.duration_s
        delta = self.end - self.start
        return self.start + delta * s, delta * ds


def transition_time_s(moves_m: np.ndarray, limits: FrameLimits) -> float:
    """How long slots moving by ``moves_m`` (N, 3: along, cross, up [m]) take [s]: the
    limits' ``transition_s``, or longer where the smooth step would ask a slot for more
    than the formation can fly.

    The step ``3 u^2 - 2 u^3`` over ``T`` moves a slot by ``d`` with a peak acceleration
    ``6 d / T^2`` and a peak rate ``1.5 d / T``. So ``T`` is at least
    ``sqrt(6 |d_along| / acceleration)`` (an aircraft gains or sheds speed at the
    acceleration limit), ``1.5 |d_up| / climb_rate`` and
    ``sqrt(6 |d_cross| / (g tan(bank) / 2))`` (half the bank limit's lateral
    acceleration, the rest left to correct errors).

    >>> round(transition_time_s(np.array([[60.0, 0.0, 0.0]]), FrameLimits()), 2)
    26.83
    >>> transition_time_s(np.array([[5.0, 5.0, 2.0]]), FrameLimits())
    10.0
    """
    moves = np.abs(np.asarray(moves_m, dtype=float)).reshape(-1, 3)
    if moves.size == 0:
        return limits.transition_s
    along, cross, up = (float(v) for v in moves.max(axis=0))
    lateral_mps2 = 0.5 * G0_MPS2 * math.tan(limits.bank_limit_rad)
    return max(limits.transition_s, math.sqrt(6.0 * along / limits.acceleration_mps2),
               1.5 * up / limits.climb_rate_mps, math.sqrt(6.0 * cross / lateral_mps2))


@dataclass(frozen=True)
class FrameCommand:
    """One command to the formation frame: what a scenario event or a ground station's
    command asks (each None: unchanged); :meth:`apply` flies it.

    Attributes
    ----------
    heading_rad, direction, relative, rate_rps, bank_limit_rad
        A turn (:meth:`FormationFrame.command_heading`): course [rad], way (-1, 0, 1),
        whether the heading is a change, turn-rate cap [rad/s] (0: the bank limit's), new
        bank limit [rad].
    airspeed_mps, height_m
        The frame's new airspeed [m/s] and height [m].
    shape, spacing_m
        A named shape, and the spacing of the shape [m].
    """

    heading_rad: float | None = None
    direction: int = 0
    relative: bool = False
    rate_rps: float = 0.0
    bank_limit_rad: float | None = None
    airspeed_mps: float | None = None
    height_m: float | None = None
    shape: str | None = None
    spacing_m: float | None = None

    def apply(self, frame: FormationFrame, t_s: float) -> None:
        """Fly this command on ``frame`` from ``t_s`` [s]: shape, spacing, bank limit,
        heading, airspeed, height, in that order."""
        if self.shape is not None:
            spacing = self.spacing_m if self.spacing_m is not None else frame.spacing_m
            frame.command_offsets(t_s, shape_offsets(
                self.shape, frame.n_agents, 30.0 if spacing is None else spacing),
                self.shape, 30.0 if spacing is None else spacing)
        elif self.spacing_m is not None:
            frame.command_spacing(t_s, self.spacing_m)
        if self.heading_rad is not None:
            frame.command_heading(t_s, self.heading_rad, self.direction, self.relative,
                                  self.rate_rps, self.bank_limit_rad)
        elif self.bank_limit_rad is not None:
            frame.set_bank_limit(self.bank_limit_rad)
        if self.airspeed_mps is not None:
            frame.command_airspeed(t_s, self.airspeed_mps)
        if self.height_m is not None:
            frame.command_height(t_s, self.height_m)


class FormationFrame:
    """The formation's reference point and its slots (module docstring).

    Parameters
    ----------
    offsets
        Slot offsets (N, 3) [m]: along (forward), cross (right), up; agent ``i``'s in row
        ``i - 1`` (:func:`shape_offsets` for a named shape).
    limits
        What the reference point may do (:class:`FrameLimits`).
    north_m, east_m, height_m
        The reference point at ``t0_s`` [m].
    course_rad
        Its course at ``t0_s`` [rad from north, clockwise].
    airspeed_mps
        Its airspeed at ``t0_s`` [m/s].
    t0_s
        Start time [s].
    shape, spacing_m
        The named shape and spacing the offsets come from (None: explicit offsets; a
        spacing change is then refused).

    Examples
    --------
    >>> f = FormationFrame(shape_offsets("line_abreast", 2, 20.0), FrameLimits(),
    ...                    0.0, 0.0, 300.0, 0.0, 30.0, shape="line_abreast", spacing_m=20.0)
    >>> f.slot_positions(10.0)[1].round(6).tolist()
    [300.0, 10.0, 300.0]
    """

    def __init__(self, offsets: np.ndarray, limits: FrameLimits, north_m: float,
                 east_m: float, height_m: float, course_rad: float, airspeed_mps: float,
                 t0_s: float = 0.0, shape: str | None = None,
                 spacing_m: float | None = None) -> None:
        offsets = np.array(offsets, dtype=float)
        if offsets.ndim != 2 or offsets.shape[1] != 3 or not len(offsets):
            raise FrameError(f"offsets must be (N, 3) along, cross, up [m], got shape "
                             f"{offsets.shape}")
        values = (north_m, east_m, height_m, course_rad, airspeed_mps, t0_s)
        if not (np.isfinite(offsets).all() and all(map(math.isfinite, values))):
            raise FrameError("a formation frame's start and offsets must be finite")
        if not airspeed_mps > 0.0:
            raise FrameError(f"airspeed must be positive, got {airspeed_mps} m/s")
        self.limits = limits
        self.n_agents = len(offsets)
        self.shape = shape
        self.spacing_m = spacing_m
        start = FrameState(float(t0_s), float(north_m), float(east_m), float(height_m),
                           float(course_rad), 0.0, float(airspeed_mps))
        #: The frame's history and plan: one segment from each command or switch of a
        #: rate on, each with its start state and its rates (advanced from it exactly).
        self._pieces: list[_Piece] = [_Piece(start, 0.0, 0.0, 0.0)]
        self._piece_times: list[float] = [start.t_s]
        self._last_command_s = start.t_s
        self._turn: list[_Phase] = []
        self._course_target = float(course_rad)
        self._speed: _Phase | None = None
        self._airspeed_target = float(airspeed_mps)
        self._climb: _Phase | None = None
        self._height_target = float(height_m)
        self._transitions = [_Transition(float(t0_s), 1.0, offsets, offsets)]

    # -- reading ---------------------------------------------------------------------

    @property
    def t0_s(self) -> float:
        """The frame's start [s]: it can be asked at any time from then on."""
        return self._piece_times[0]

    @property
    def last_command_s(self) -> float:
        """Time of the last command [s]: a new one may not come before it."""
        return self._last_command_s

    @property
    def course_target_rad(self) -> float:
        """The course the frame flies to (its course when not turning) [rad]."""
        return self._course_target

    @property
    def airspeed_target_mps(self) -> float:
        """The airspeed the frame flies to [m/s]."""
        return self._airspeed_target

    @property
    def height_target_m(self) -> float:
        """The height the frame flies to [m]."""
        return self._height_target

    def state(self, t_s: float) -> FrameState:
        """The reference point at ``t_s`` [s] (not before the last command)."""
        times = self._piece_times
        if not t_s >= times[0] - 1e-12:
            raise FrameError(f"the frame starts at {times[0]:g} s: it cannot be asked at "
                             f"{t_s:g} s")
        return _propagate(self._pieces[max(0, bisect.bisect_right(times, t_s) - 1)], t_s)

    def offsets(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Slot offsets (N, 3) [m] (along, cross, up) and their rates (N, 3) [m/s] at ``t_s``."""
        return self._transition(t_s).at(t_s)

    def _transition(self, t_s: float) -> _Transition:
        """The offsets' transition in force at ``t_s`` (the newest that started by then)."""
        k = bisect.bisect_right([tr.t0_s for tr in self._transitions], t_s) - 1
        return self._transitions[max(0, k)]

    def slot_positions(self, t_s: float) -> np.ndarray:
        """Every slot's north, east, height (N, 3) [m] at ``t_s``."""
        f = self.state(t_s)
        off, _ = self.offsets(t_s)
        c, s = math.cos(f.course_rad), math.sin(f.course_rad)
        out = np.empty((self.n_agents, 3))
        out[:, 0] = f.north_m + off[:, 0] * c - off[:, 1] * s
        out[:, 1] = f.east_m + off[:, 0] * s + off[:, 1] * c
        out[:, 2] = f.height_m + off[:, 2]
        return out

    def slots(self, t_s: float) -> list[SlotReference]:
        """Every agent's :class:`~controllers.interface.SlotReference` at ``t_s``, agent 1 first."""
        f = self.state(t_s)
        off, rate = self.offsets(t_s)
        rot = cmath.exp(1j * f.course_rad)
        point = complex(f.north_m, f.east_m)
        w, v = f.turn_rate_rps, f.airspeed_mps
        course = math.remainder(f.course_rad, 2.0 * math.pi)
        out = []
        for (x, y, z), (xd, yd, _) in zip(off.tolist(), rate.tolist(), strict=True):
            pos = point + complex(x, y) * rot
            vel = complex(v + xd - w * y, yd + w * x) * rot
            speed = abs(vel)
            out.append(SlotReference(
                pos.real, pos.imag, f.height_m + z, vel.real, vel.imag, course, w, speed,
                math.atan(speed * w / G0_MPS2), x, y, z))
        return out

    def slot(self, agent_id: int, t_s: float) -> SlotReference:
        """Agent ``agent_id``'s (1..N) slot at ``t_s``."""
        if not 1 <= agent_id <= self.n_agents:
            raise FrameError(f"agent {agent_id} has no slot; agents are 1..{self.n_agents}")
        return self.slots(t_s)[agent_id - 1]

    # -- commands --------------------------------------------------------------------

    def command_heading(self, t_s: float, heading_rad: float, direction: int = 0,
                        relative: bool = False, rate_rps: float = 0.0,
                        bank_limit_rad: float | None = None) -> None:
        """Turn to ``heading_rad`` (from north, clockwise) from ``t_s`` on.

        ``direction``: -1 left, 0 the shortest way, 1 right. ``relative``: turn by
        ``heading_rad`` from the course the frame flies to (its sign gives the way when
        ``direction`` is 0; else its magnitude is turned the way asked). ``rate_rps``
        > 0 caps the turn rate below the bank limit's; ``bank_limit_rad`` changes the
        bank limit from now on.
        """
        if direction not in DIRECTIONS:
            raise FrameError(f"turn direction {direction}: give -1 (left), 0 (shortest) "
                             f"or 1 (right)")
        if not (math.isfinite(heading_rad) and math.isfinite(rate_rps) and rate_rps >= 0.0):
            raise FrameError(f"heading {heading_rad} rad and rate {rate_rps} rad/s must be "
                             f"finite (rate >= 0)")
        if bank_limit_rad is not None:
            self.set_bank_limit(bank_limit_rad)
        now = self._command_at(t_s)
        if relative:
            turn = abs(heading_rad) * direction if direction else heading_rad
            target = self._course_target + turn
        else:
            gap = heading_rad - now.course_rad
            if direction == 0:
                target = now.course_rad + math.remainder(gap, 2.0 * math.pi)
            elif direction > 0:
                target = now.course_rad + gap % (2.0 * math.pi)
            else:
                target = now.course_rad - (-gap) % (2.0 * math.pi)
        lim = self.limits
        w_bank = G0_MPS2 * math.tan(lim.bank_limit_rad) / now.airspeed_mps
        accel = self._turn_acceleration_rps2(t_s, w_bank)
        w_max = min(w_bank, rate_rps) if rate_rps > 0.0 else w_bank
        self._course_target = target
        self._turn = _turn_phases(t_s, now.turn_rate_rps, target - now.course_rad, accel,
                                  w_max)
        self._replan(now)

    def _turn_acceleration_rps2(self, t_s: float, w_bank_rps: float) -> float:
        """The turn rate's ramp [rad/s^2]: the roll rate's, or slower where a slot's speed
        would change faster than the acceleration limit.

        A slot ``y`` m across the track flies at ``V - w y``: while the turn rate ramps at
        ``w'`` its speed changes at ``w' |y|``, and an aircraft cannot shed speed much
        faster than its drag allows (the X-RAE1 at idle: about g / (L/D) = 0.5 m/s^2).
        So the ramp is also held to ``acceleration_mps2 / max |y|``: a V of four with its
        inner slot 40 m across rolls in over 9.5 s at 0.5 m/s^2 instead of 2 s.
        """
        lim = self.limits
        accel = w_bank_rps / lim.roll_time_s
        off, _ = self.offsets(t_s)
        widest_m = float(np.max(np.abs(off[:, 1]))) if off.size else 0.0
        if widest_m > 0.0:
            accel = min(accel, lim.acceleration_mps2 / widest_m)
        return accel

    def set_bank_limit(self, bank_limit_rad: float) -> None:
        """The bank limit of the turns commanded from now on [rad] (a turn in progress
        keeps its plan)."""
        lim = self.limits
        self.limits = FrameLimits(bank_limit_rad, lim.roll_rate_rps, lim.climb_rate_mps,
                                  lim.acceleration_mps2, lim.transition_s)

    def command_airspeed(self, t_s: float, airspeed_mps: float) -> None:
        """Fly to ``airspeed_mps`` from ``t_s`` on, at the acceleration limit."""
        if not (math.isfinite(airspeed_mps) and airspeed_mps > 0.0):
            raise FrameError(f"airspeed must be positive and finite, got {airspeed_mps} m/s")
        now = self._command_at(t_s)
        self._airspeed_target = float(airspeed_mps)
        self._speed = _ramp(t_s, now.airspeed_mps, airspeed_mps, self.limits.acceleration_mps2)
        self._replan(now)

    def command_height(self, t_s: float, height_m: float) -> None:
        """Fly to ``height_m`` from ``t_s`` on, at the climb-rate limit."""
        if not math.isfinite(height_m):
            raise FrameError(f"height must be finite, got {height_m} m")
        now = self._command_at(t_s)
        self._height_target = float(height_m)
        self._climb = _ramp(t_s, now.height_m, height_m, self.limits.climb_rate_mps)
        self._replan(now)

    def command_offsets(self, t_s: float, offsets: np.ndarray, shape: str | None = None,
                        spacing_m: float | None = None) -> None:
        """Move the slots to ``offsets`` (N, 3) [m] over the transition, from where they are
        at ``t_s``; ``shape`` and ``spacing_m`` name them (None: explicit)."""
        offsets = np.array(offsets, dtype=float)
        if offsets.shape != (self.n_agents, 3) or not np.isfinite(offsets).all():
            raise FrameError(f"offsets must be finite, ({self.n_agents}, 3), got shape "
                             f"{offsets.shape}")
        self._replan(self._command_at(t_s))
        start, _ = self.offsets(t_s)
        self._transitions = [tr for tr in self._transitions if tr.t0_s < t_s]
        duration = transition_time_s(offsets - start, self.limits)
        self._transitions.append(_Transition(float(t_s), duration, start, offsets))
        self.shape, self.spacing_m = shape, spacing_m

    def command_shape(self, t_s: float, shape: str) -> None:
        """Change to the named ``shape`` at the spacing in force (30 m after explicit offsets)."""
        spacing = 30.0 if self.spacing_m is None else self.spacing_m
        self.command_offsets(t_s, shape_offsets(shape, self.n_agents, spacing), shape, spacing)

    def command_spacing(self, t_s: float, spacing_m: float) -> None:
        """Change the spacing of the named shape in force.

        Raises
        ------
        FrameError
            The slots are explicit offsets (no shape to space).
        """
        if self.shape is None:
            raise FrameError("the slots are explicit offsets: a spacing applies to a named "
                             "shape; command a shape first")
        self.command_offsets(t_s, shape_offsets(self.shape, self.n_agents, spacing_m),
                             self.shape, spacing_m)

    # -- advancing -------------------------------------------------------------------

    def _command_at(self, t_s: float) -> FrameState:
        """The state at a command's time ``t_s``; the plan after it is dropped (the command
        replans from there, :meth:`_replan`).

        Raises
        ------
        FrameError
            ``t_s`` is before the last command: commands come in time order.
        """
        if not (math.isfinite(t_s) and t_s >= self._last_command_s - 1e-12):
            raise FrameError(f"the frame was last commanded at {self._last_command_s:g} s: "
                             f"a command at {t_s:g} s comes too early (commands in time order)")
        now = self.state(t_s)
        k = bisect.bisect_left(self._piece_times, t_s)
        del self._pieces[max(1, k):], self._piece_times[max(1, k):]
        if k == 0:  # a command at the start: the start's piece is replanned
            del self._pieces[:], self._piece_times[:]
        self._last_command_s = max(self._last_command_s, t_s)
        return now

    def _replan(self, now: FrameState) -> None:
        """Segments from ``now`` on, one per switch of the plans, each started exactly from the
        one before (a plan that ends lands on its target: course, airspeed, height)."""
        t0 = now.t_s
        ends = [p.end_s for p in self._turn]
        ends += [p.end_s for p in (self._speed, self._climb) if p is not None]
        state = now
        for t in [t0, *sorted({t for t in ends if t > t0})]:
            if t > t0:
                a = _propagate(self._pieces[-1], t)
                w, course, v, h = a.turn_rate_rps, a.course_rad, a.airspeed_mps, a.height_m
                if self._turn and t >= self._turn[-1].end_s:  # the turn is over: on target
                    w, course = 0.0, self._course_target
                if self._speed is not None and t >= self._speed.end_s:
                    v = self._airspeed_target
                if self._climb is not None and t >= self._climb.end_s:
                    h = self._height_target
                state = FrameState(t, a.north_m, a.east_m, h, course, w, v)
            self._pieces.append(_Piece(state, *self._rates(t)))
            self._piece_times.append(t)

    def _rates(self, t_s: float) -> tuple[float, float, float]:
        """(turn acceleration, airspeed rate, climb rate) of the plans just after ``t_s``."""
        wdot = next((p.rate for p in self._turn if p.start_s <= t_s < p.end_s), 0.0)
        acc = self._speed.rate if self._speed is not None and t_s < self._speed.end_s else 0.0
        climb = self._climb.rate if self._climb is not None and t_s < self._climb.end_s else 0.0
        return wdot, acc, climb


@dataclass(frozen=True)
class _Piece:
    """A segment of the frame's motion: its start state and its constant rates."""

    start: FrameState
    wdot: float
    acc: float
    climb: float


def _propagate(piece: _Piece, t_s: float) -> FrameState:
    """The state at ``t_s`` inside ``piece`` (exact: :func:`_displacement`)."""
    a = piece.start
    dt = t_s - a.t_s
    if dt <= 0.0:
        return a
    wdot, acc = piece.wdot, piece.acc
    w0, v0, psi0 = a.turn_rate_rps, a.airspeed_mps, a.course_rad
    step = _displacement(dt, psi0, w0, wdot, v0, acc)
    return FrameState(t_s, a.north_m + step.real, a.east_m + step.imag,
                      a.height_m + piece.climb * dt, psi0 + w0 * dt + 0.5 * wdot * dt * dt,
                      w0 + wdot * dt, v0 + acc * dt)


def _displacement(dt: float, psi0: float, w0: float, wdot: float, v0: float,
                  acc: float) -> complex:
    """North + i east [m] flown in ``dt`` with course ``psi0 + w0 t + wdot t^2 / 2`` and
    speed ``v0 + acc t``: closed form on lines and arcs, Gauss-Legendre on ramps."""
    if wdot == 0.0 and w0 == 0.0:
        return (v0 * dt + 0.5 * acc * dt * dt) * cmath.exp(1j * psi0)
    if wdot == 0.0 and abs(w0 * dt) > _ARC_MIN_RAD:
        # integral of (v0 + acc t) e^{i(psi0 + w t)} dt, by parts
        e0, e1 = cmath.exp(1j * psi0), cmath.exp(1j * (psi0 + w0 * dt))
        v1 = v0 + acc * dt
        return (v1 * e1 - v0 * e0) / (1j * w0) + acc * (e1 - e0) / (w0 * w0)
    t = 0.5 * dt * (_GL_X + 1.0)
    psi = psi0 + w0 * t + 0.5 * wdot * t * t
    f = (v0 + acc * t) * np.exp(1j * psi)
    return complex(0.5 * dt * np.dot(_GL_W, f))


def _ramp(t_s: float, start: float, target: float, rate: float) -> _Phase | None:
    """The phase moving ``start`` to ``target`` at ``rate`` (None: already there)."""
    gap = target - start
    if gap == 0.0:
        return None
    return _Phase(t_s, t_s + abs(gap) / rate, math.copysign(rate, gap))


def _turn_phases(t_s: float, w0: float, delta: float, accel: float, w_max: float
                 ) -> list[_Phase]:
    """Turn-acceleration phases from ``t_s`` that change the course by ``delta`` [rad] and end
    with zero turn rate, from turn rate ``w0``: at most ``accel`` [rad/s^2] and, past the
    ramps, ``w_max`` [rad/s] (time-optimal, the classic bang-coast-bang of a double
    integrator; a turn the other way is stopped first, an overshoot turned back)."""
    out: list[_Phase] = []
    t = t_s

    def phase(duration: float, rate: float) -> None:
        nonlocal t
        if duration > 0.0:
            out.append(_Phase(t, t + duration, rate))
            t += duration

    if delta == 0.0 and w0 == 0.0:
        return out
    s = 1.0 if (delta > 0.0 or (delta == 0.0 and w0 < 0.0)) else -1.0
    d, v = s * delta, s * w0
    if v < 0.0:  # turning the other way: stop first (the gap grows by the stopping angle)
        phase(-v / accel, s * accel)
        d += v * v / (2.0 * accel)
        v = 0.0
    stop = v * v / (2.0 * accel)
    if stop > d:  # it would overshoot: stop, then turn back by the overshoot
        phase(v / accel, -s * accel)
        rest = _turn_phases(t, 0.0, s * (d - stop), accel, w_max)
        return out + rest
    peak = math.sqrt(accel * d + 0.5 * v * v)
    if peak <= w_max:
        phase((peak - v) / accel, s * accel)
        phase(peak / accel, -s * accel)
        return out
    ramp = abs(w_max * w_max - v * v) / (2.0 * accel)
    phase(abs(w_max - v) / accel, s * accel * math.copysign(1.0, w_max - v))
    phase((d - ramp - w_max * w_max / (2.0 * accel)) / w_max, 0.0)
    phase(w_max / accel, -s * accel)
    return out
