"""Where each aircraft flew, read once from a run's record: positions, attitude, air angles,
slots, slot errors and the run's events.

timeseries.csv's track columns (:mod:`xrae_jsbsim.sim.results`), the track figures
(:mod:`xrae_jsbsim.sim.plots`) and flight.acmi (:mod:`xrae_jsbsim.sim.acmi`) all read
:func:`tracks_of` and :func:`run_events`, so the three say the same thing.

- Positions: north, east and height of the plant's state (flat Earth, NED origin) [m].
- Attitude: roll ``phi``, pitch ``theta``, yaw ``psi`` (3-2-1 Euler angles, yaw clockwise
  from north) [rad].
- Air angles: angle of attack and sideslip of the air-relative body velocity, from the
  state and the wind the record holds (the plant's own wind, its turbulence included),
  with the formula the plants use (:func:`xrae_jsbsim.plants.validity.aero_angles_rad`):
  the plant's alpha and beta at each recorded tick.
- Slots and slot errors (with a formation frame only): the record's ``slot_m`` and
  ``slot_errors_m`` (along-track, cross-track right, up) and the frame's reference point
  (:data:`~xrae_jsbsim.sim.record.FRAME_COLUMNS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.plants.validity import aero_angles_rad
from xrae_jsbsim.sim.record import FRAME_COLUMNS, RunRecord

if TYPE_CHECKING:
    from xrae_jsbsim.sim.envelope import Divergence
    from xrae_jsbsim.sim.scenario import Scenario
    from xrae_jsbsim.sim.scenario.spec import FormationEvent

__all__ = [
    "MAX_RECORD_EVENTS_PER_AGENT",
    "SLOT_QUANTITIES",
    "TRACK_QUANTITIES",
    "RunEvent",
    "Tracks",
    "formation_event_text",
    "record_events",
    "run_events",
    "track_columns",
    "track_table",
    "tracks_of",
]

#: Per-agent track columns of timeseries.csv, every run: position north and east (height is
#: among the older columns), roll, yaw, angle of attack and sideslip.
TRACK_QUANTITIES: tuple[str, ...] = (
    "north_m", "east_m", "roll_rad", "yaw_rad", "alpha_rad", "sideslip_rad",
)
#: Per-agent columns of a run with a formation frame: the slot (north, east, height) and
#: the three slot errors (along-track, cross-track right, height up).
SLOT_QUANTITIES: tuple[str, ...] = (
    "slot_north_m", "slot_east_m", "slot_height_m",
    "slot_along_error_m", "slot_cross_error_m", "slot_height_error_m",
)


@dataclass(frozen=True)
class Tracks:
    """Tracks of N aircraft at T samples, read from a :class:`RunRecord`.

    Attributes
    ----------
    time_s
        Sample times (T,) [s].
    north_m, east_m, height_m
        Positions (N, T) [m] (height above mean sea level, up).
    roll_rad, pitch_rad, yaw_rad
        Euler angles (N, T) [rad] (yaw from north, clockwise; not unwrapped).
    alpha_rad, sideslip_rad
        Angle of attack and sideslip of the air-relative velocity (N, T) [rad].
    airspeed_mps
        True airspeeds (N, T) [m/s].
    slot_m
        Slots (N, T, 3): north, east, height [m]; None without a formation frame.
    slot_errors_m
        Slot errors (N, T, 3): along-track, cross-track (right), height (up) [m]; None
        without a formation frame.
    frame
        The frame's reference point (T, 6) in :data:`FRAME_COLUMNS` order; None without one.
    """

    time_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    height_m: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    alpha_rad: np.ndarray
    sideslip_rad: np.ndarray
    airspeed_mps: np.ndarray
    slot_m: np.ndarray | None
    slot_errors_m: np.ndarray | None
    frame: np.ndarray | None

    @property
    def n_agents(self) -> int:
        return int(self.north_m.shape[0])

    @property
    def has_frame(self) -> bool:
        """Whether the run flew a formation in a moving frame (slots known)."""
        return self.slot_m is not None and self.frame is not None


def tracks_of(record: RunRecord) -> Tracks:
    """The tracks of every aircraft of ``record``.

    Examples
    --------
    >>> from xrae_jsbsim.sim.record import Recorder
    >>> rec = Recorder(1, (False,), (False,), capacity=1)
    >>> x = np.zeros((1, 12)); x[0, st.U] = 30.0; x[0, st.V] = 3.0
    >>> rec.add(0.0, x, np.full(1, 30.15), np.zeros((1, 4)), np.zeros((1, 4), bool),
    ...         np.array([[100.0, 30.0]]), np.zeros(1, bool), np.zeros(1, int),
    ...         np.zeros(1, int))
    >>> round(float(tracks_of(rec.record()).sideslip_rad[0, 0]), 6)  # atan(3 / 30)
    0.099669
    """
    x = record.states
    n, t = x.shape[0], x.shape[1]
    angles = aero_angles_rad(x.reshape(n * t, st.N_STATES),
                             record.wind_ned_mps.reshape(n * t, 3)).reshape(n, t, 2)
    has_frame = record.slot_m is not None and record.frame is not None
    return Tracks(
        time_s=record.time_s, north_m=x[:, :, st.NORTH], east_m=x[:, :, st.EAST],
        height_m=x[:, :, st.HEIGHT], roll_rad=x[:, :, st.PHI], pitch_rad=x[:, :, st.THETA],
        yaw_rad=x[:, :, st.PSI], alpha_rad=angles[:, :, 0], sideslip_rad=angles[:, :, 1],
        airspeed_mps=record.airspeed_mps,
        slot_m=record.slot_m if has_frame else None,
        slot_errors_m=record.slot_errors_m if has_frame else None,
        frame=record.frame if has_frame else None,
    )


def track_columns(agent_ids: tuple[int, ...] | list[int], with_frame: bool) -> list[str]:
    """Names of the track columns of timeseries.csv (after the older columns): per agent
    :data:`TRACK_QUANTITIES` (and :data:`SLOT_QUANTITIES` with a frame), then the frame's
    :data:`FRAME_COLUMNS` once.

    >>> track_columns((1,), False)[:3]
    ['a1.north_m', 'a1.east_m', 'a1.roll_rad']
    >>> track_columns((1, 2), True)[-6:-4]
    ['frame_north_m', 'frame_east_m']
    """
    per_agent = TRACK_QUANTITIES + (SLOT_QUANTITIES if with_frame else ())
    cols = [f"a{a}.{q}" for a in agent_ids for q in per_agent]
    return cols + (list(FRAME_COLUMNS) if with_frame else [])


def track_table(tracks: Tracks) -> np.ndarray:
    """The (T, K) track columns, in :func:`track_columns` order."""
    cols: list[np.ndarray] = []
    for k in range(tracks.n_agents):
        cols += [tracks.north_m[k], tracks.east_m[k], tracks.roll_rad[k], tracks.yaw_rad[k],
                 tracks.alpha_rad[k], tracks.sideslip_rad[k]]
        if tracks.slot_m is not None and tracks.slot_errors_m is not None:
            cols += [tracks.slot_m[k, :, j] for j in range(3)]
            cols += [tracks.slot_errors_m[k, :, j] for j in range(3)]
    if tracks.frame is not None:
        cols += [tracks.frame[:, j] for j in range(len(FRAME_COLUMNS))]
    if not cols:
        return np.empty((tracks.time_s.size, 0))
    return np.column_stack(cols)


def formation_event_text(event: FormationEvent) -> str:
    """A formation command in a few words.

    >>> from xrae_jsbsim.sim.scenario.spec import FormationEvent
    >>> formation_event_text(FormationEvent(time_s=5.0, heading_deg=90.0, direction="right",
    ...                                     bank_limit_deg=20.0))
    'formation: heading 90 deg (right), bank limit 20 deg'
    >>> formation_event_text(FormationEvent(time_s=5.0, heading_deg=-45.0, relative=True,
    ...                                     shape="line_abreast", spacing_m=30.0))
    'formation: turn by -45 deg, shape line_abreast, spacing 30 m'
    """
    what = []
    if event.heading_deg is not None:
        turn = (f"turn by {event.heading_deg:+g} deg" if event.relative
                else f"heading {event.heading_deg:g} deg")
        what.append(turn + ("" if event.direction == "shortest" else f" ({event.direction})"))
    for value, text in ((event.bank_limit_deg, "bank limit {:g} deg"),
                        (event.turn_rate_dps, "turn rate at most {:g} deg/s"),
                        (event.airspeed_mps, "airspeed {:g} m/s"),
                        (event.height_m, "height {:g} m")):
        if value is not None:
            what.append(text.format(value))
    if event.shape:
        what.append(f"shape {event.shape}")
    if event.spacing_m is not None:
        what.append(f"spacing {event.spacing_m:g} m")
    return "formation: " + (", ".join(what) or "no change")


@dataclass(frozen=True)
class RunEvent:
    """Something that happened at one time of a run, to mark in the figures and to
    bookmark in flight.acmi.

    Attributes
    ----------
    time_s
        When [s].
    text
        What, in a few words (``"impulse on agent 1: w +0.5 m/s"``).
    agents
        The aircraft it concerns (agent ids; empty for the whole formation).
    """

    time_s: float
    text: str
    agents: tuple[int, ...] = ()


def run_events(scenario: Scenario, duration_s: float,
               divergence: Divergence | None = None) -> tuple[RunEvent, ...]:
    """The events of a run in time order: the scenario's impulses, gusts, reference steps,
    formation commands (``[[events]]``), link cuts and restores that fall inside
    ``duration_s``, and the divergence that ended it.

    Examples
    --------
    >>> from xrae_jsbsim.sim.scenario import scenario_from_dict
    >>> s = scenario_from_dict({"name": "e", "duration_s": 10.0, "disturbances": {
    ...     "impulses": [{"agent": 1, "time_s": 1.0, "delta_w_mps": 0.5}]},
    ...     "comms": {"cuts": [{"link": [1, 2], "at_s": 4.0, "restore_s": 6.0}]}})
    >>> [(e.time_s, e.text) for e in run_events(s, 10.0)]
    [(1.0, 'impulse on agent 1: w +0.5 m/s'), (4.0, 'link 1-2 lost'), (6.0, 'link 1-2 restored')]
    """
    events = [RunEvent(e.time_s, f"impulse on agent {e.agent}: w {e.delta_w_mps:+g} m/s",
                       (e.agent,)) for e in scenario.disturbances.impulses]
    events += [RunEvent(g.start_s, f"gust at agent {g.agent}: "
                        f"({', '.join(f'{a:g}' for a in g.amplitude_ned_mps)}) m/s NED "
                        f"for {g.duration_s:g} s", (g.agent,))
               for g in scenario.disturbances.gusts]
    for r in scenario.references:
        what = []
        if r.height_step_m is not None:
            what.append(f"height {r.height_step_m:+g} m")
        if r.airspeed_step_mps is not None:
            what.append(f"airspeed {r.airspeed_step_mps:+g} m/s")
        events.append(RunEvent(r.time_s, f"reference step of agent {r.agent}: "
                               f"{', '.join(what) or 'trim'} from trim", (r.agent,)))
    events += [RunEvent(f.time_s, formation_event_text(f)) for f in scenario.events]
    for c in scenario.comms.cuts:
        link = f"link {c.link[0]}-{c.link[1]}" + ("" if c.direction == "both"
                                                   else f" ({c.direction})")
        events.append(RunEvent(c.at_s, f"{link} lost", tuple(c.link)))
        if math.isfinite(c.restore_s):
            events.append(RunEvent(c.restore_s, f"{link} restored", tuple(c.link)))
    events = [e for e in events if e.time_s <= duration_s]
    if divergence is not None:
        events.append(RunEvent(divergence.t_s, f"agent {divergence.agent_id} diverged: "
                               f"{divergence.reason}", (divergence.agent_id,)))
    return tuple(sorted(events, key=lambda e: e.time_s))


#: Most bookmarks of one kind (failsafe, dropped neighbours) per agent: a link that
#: flickers under random loss would otherwise bookmark every tick.
MAX_RECORD_EVENTS_PER_AGENT = 10


def _edges(flags: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices where a boolean series (T,) turns on and off (a start already on counts)."""
    f = np.concatenate([[False], flags.astype(bool)])
    d = np.diff(f.astype(np.int8))
    return np.flatnonzero(d > 0), np.flatnonzero(d < 0)


def record_events(record: RunRecord, agent_ids: tuple[int, ...] | list[int]
                  ) -> tuple[RunEvent, ...]:
    """What the record shows of lost links, in time order: a vehicle entering and leaving
    failsafe (no commands from its agent), and a law starting and stopping to drop neighbour
    vectors (a neighbour silent past its timeout) once it has had them all (at t = 0 none
    has arrived yet); at most :data:`MAX_RECORD_EVENTS_PER_AGENT` of each kind per agent.

    Examples
    --------
    >>> from xrae_jsbsim.sim.record import Recorder
    >>> rec = Recorder(1, (False,), (False,), capacity=1)
    >>> for k, dropped in enumerate([1, 0, 0, 1, 1, 0]):
    ...     rec.add(0.5 * k, np.zeros((1, 12)), np.full(1, 30.0), np.zeros((1, 4)),
    ...             np.zeros((1, 4), bool), np.array([[100.0, 30.0]]), np.zeros(1, bool),
    ...             np.ones(1, int), np.full(1, dropped))
    >>> [(e.time_s, e.text) for e in record_events(rec.record(), (7,))]
    [(1.5, 'agent 7 drops 1 neighbour vector(s)'), (2.5, 'agent 7 has every neighbour again')]
    """
    t = record.time_s
    events: list[RunEvent] = []
    cap = MAX_RECORD_EVENTS_PER_AGENT
    for k, agent in enumerate(agent_ids):
        on, off = _edges(record.failsafe[k])
        events += [RunEvent(float(t[j]), f"vehicle of agent {agent} in failsafe (no "
                            "commands: holding trim)", (agent,)) for j in on[:cap]]
        events += [RunEvent(float(t[j]), f"vehicle of agent {agent} out of failsafe",
                            (agent,)) for j in off[:cap]]
        dropped = record.neighbours_dropped[k]
        whole = np.flatnonzero(dropped == 0)
        if whole.size == 0:
            continue
        after = dropped[whole[0]:]
        on, off = _edges(after > 0)
        events += [RunEvent(float(t[whole[0] + j]), f"agent {agent} drops "
                            f"{int(after[j])} neighbour vector(s)", (agent,)) for j in on[:cap]]
        events += [RunEvent(float(t[whole[0] + j]), f"agent {agent} has every neighbour "
                            "again", (agent,)) for j in off[:cap]]
    return tuple(sorted(events, key=lambda e: e.time_s))

