"""The one record of a run: what the loop's laws held and did, agent-major.

:class:`Recorder` is filled by :class:`~xrae_jsbsim.sim.loop.SimulationLoop`
once per recorded control tick; :meth:`Recorder.record` hands out the
:class:`RunRecord` that the runner, the metrics, the results CSV and the
plots read unchanged. Every per-agent array has the agent first and the
sample second (``height_m[i]`` is agent ``i + 1``'s series), from the loop
to timeseries.csv.

What is recorded at a tick t_k, after the laws ran and the vehicles took
their commands:

- the plant's states and true airspeeds at t_k (before the plant advances);
- the wind each aircraft flies in from t_k, NED, as the plant has it
  (:meth:`~xrae_jsbsim.plants.protocol.Plant.wind_ned`): the environment's
  mean wind, shear, gusts and turbulence, or, with JSBSim's own turbulence,
  JSBSim's total wind, its turbulence included;
- the controls applied from t_k to the next tick;
- saturation as the loop saw it: a control the law clipped at its limit (and
  the vehicle applied) or one the plant clipped;
- the references in force, as each law holds them (changed by the ground
  station's COMMAND_LONG on the MAVLink path); an output the law does not
  integrate keeps its trim value and is flagged untracked;
- whether each vehicle holds trim in failsafe;
- how many neighbour vectors each law used (fresh or held) and dropped;
  a law that did not run this tick (no measurement) used none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xrae_jsbsim import states as st

__all__ = ["FRAME_COLUMNS", "FRAME_COURSE", "Recorder", "RunRecord"]

#: Columns of :attr:`RunRecord.frame`: the formation frame's reference point, its units in
#: the names.
FRAME_COLUMNS: tuple[str, ...] = (
    "frame_north_m", "frame_east_m", "frame_height_m", "frame_course_rad",
    "frame_turn_rate_rps", "frame_airspeed_mps",
)
#: Index of the frame's course in :data:`FRAME_COLUMNS`.
FRAME_COURSE: int = 3


@dataclass(frozen=True)
class RunRecord:
    """What the loop recorded. Shapes: N agents, T samples.

    Attributes
    ----------
    time_s
        Sample times (T,) [s].
    states
        Full states (N, T, 12) (:data:`~xrae_jsbsim.states.STATE_NAMES`).
    airspeed_mps
        True airspeeds (N, T) [m/s].
    controls
        Applied controls (N, T, 4) in :data:`~xrae_jsbsim.states.CONTROL_NAMES`
        order [rad, rad, rad, 0..1].
    saturated
        Controls at a limit (N, T, 4): clipped by the law or by the plant.
    height_ref_m, airspeed_ref_mps
        References in force, as the laws hold them (N, T) [m, m/s].
    failsafe
        Vehicle holding trim for lack of commands (N, T); always False on the direct path.
    neighbours_used, neighbours_dropped
        Neighbour vectors the law used (fresh or held) and dropped at the tick (N, T);
        -1 where the controller does not report them (a plug-in).
    height_tracked, airspeed_tracked
        Whether each agent's law integrates the height / airspeed error (N,).
    wind_ned_mps
        Wind at each aircraft (N, T, 3) NED [m/s] (velocity of the air mass,
        positive down = sinking).
    slot_m
        Each aircraft's slot in the formation's moving frame (N, T, 3): north,
        east, height [m]; None when the scenario flies heights only (no
        ``[formation]`` shape or offsets).
    frame
        The formation frame's reference point (T, 6) in :data:`FRAME_COLUMNS`
        order (north, east, height [m], course [rad, from north clockwise],
        turn rate [rad/s, positive right], airspeed [m/s]); None with ``slot_m``.
    """

    time_s: np.ndarray
    states: np.ndarray
    airspeed_mps: np.ndarray
    controls: np.ndarray
    saturated: np.ndarray
    height_ref_m: np.ndarray
    airspeed_ref_mps: np.ndarray
    failsafe: np.ndarray
    neighbours_used: np.ndarray
    neighbours_dropped: np.ndarray
    height_tracked: tuple[bool, ...]
    airspeed_tracked: tuple[bool, ...]
    wind_ned_mps: np.ndarray
    slot_m: np.ndarray | None = None
    frame: np.ndarray | None = None

    @property
    def slot_errors_m(self) -> np.ndarray | None:
        """Slot errors (N, T, 3): along-track, cross-track (right), height (up) [m], the
        aircraft's position minus its slot's in the frame's axes at each sample; None
        without a formation frame (:meth:`controllers.interface.SlotReference.errors_m`
        at every sample)."""
        if self.slot_m is None or self.frame is None:
            return None
        d = self.states[:, :, [st.NORTH, st.EAST, st.HEIGHT]] - self.slot_m
        course = self.frame[:, FRAME_COURSE]
        c, s = np.cos(course), np.sin(course)
        return np.stack([d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c,
                         d[..., 2]], axis=-1)

    @property
    def n_agents(self) -> int:
        return int(self.states.shape[0])

    @property
    def height_m(self) -> np.ndarray:
        """Heights (N, T) [m]."""
        return self.states[:, :, st.HEIGHT]

    @property
    def u_mps(self) -> np.ndarray:
        """Forward body velocities (N, T) [m/s]."""
        return self.states[:, :, st.U]

    @property
    def w_mps(self) -> np.ndarray:
        """Downward body velocities (N, T) [m/s]."""
        return self.states[:, :, st.W]

    @property
    def q_rps(self) -> np.ndarray:
        """Pitch rates (N, T) [rad/s]."""
        return self.states[:, :, st.Q]

    @property
    def theta_rad(self) -> np.ndarray:
        """Pitch angles (N, T) [rad]."""
        return self.states[:, :, st.THETA]

    @property
    def wind_north_mps(self) -> np.ndarray:
        """North wind (N, T) [m/s]."""
        return self.wind_ned_mps[:, :, 0]

    @property
    def wind_east_mps(self) -> np.ndarray:
        """East wind (N, T) [m/s]."""
        return self.wind_ned_mps[:, :, 1]

    @property
    def wind_down_mps(self) -> np.ndarray:
        """Down wind (N, T) [m/s] (positive: sinking air)."""
        return self.wind_ned_mps[:, :, 2]


class Recorder:
    """Agent-major buffers that grow by doubling; one :meth:`add` per recorded tick.

    Parameters
    ----------
    n_agents
        Number of agents N.
    height_tracked, airspeed_tracked
        Per agent, whether its law integrates that output.
    capacity
        Initial number of samples.
    in_frame
        The run flies a formation frame: :meth:`add` takes the slots and the frame's row
        at every tick (``RunRecord.slot_m``, ``.frame``).

    Examples
    --------
    >>> rec = Recorder(1, (False,), (False,), capacity=1)
    >>> for k in range(3):
    ...     rec.add(0.1 * k, np.zeros((1, 12)), np.full(1, 30.0), np.zeros((1, 4)),
    ...             np.zeros((1, 4), bool), np.array([[100.0, 30.0]]), np.zeros(1, bool),
    ...             np.zeros(1, int), np.zeros(1, int))
    >>> rec.record().states.shape
    (1, 3, 12)
    """

    def __init__(self, n_agents: int, height_tracked: tuple[bool, ...],
                 airspeed_tracked: tuple[bool, ...], capacity: int = 1024,
                 in_frame: bool = False) -> None:
        self.n = int(n_agents)
        self._in_frame = bool(in_frame)
        self._tracked = (tuple(height_tracked), tuple(airspeed_tracked))
        self._k = 0
        self._alloc(max(1, int(capacity)))

    def _alloc(self, cap: int) -> None:
        n = self.n
        new = {
            "time_s": np.empty(cap),
            "states": np.empty((n, cap, st.N_STATES)),
            "airspeed_mps": np.empty((n, cap)),
            "controls": np.empty((n, cap, st.N_CONTROLS)),
            "saturated": np.empty((n, cap, st.N_CONTROLS), bool),
            "references": np.empty((n, cap, 2)),
            "failsafe": np.empty((n, cap), bool),
            "neighbours_used": np.empty((n, cap), np.int32),
            "neighbours_dropped": np.empty((n, cap), np.int32),
            "wind_ned_mps": np.empty((n, cap, 3)),
        }
        if self._in_frame:
            new["slot_m"] = np.empty((n, cap, 3))
            new["frame"] = np.empty((cap, len(FRAME_COLUMNS)))
        old = getattr(self, "_buf", None)
        if old is not None:
            k = self._k
            for name, arr in new.items():
                if name in ("time_s", "frame"):  # sample-major
                    arr[:k] = old[name][:k]
                else:
                    arr[:, :k] = old[name][:, :k]
        self._buf = new
        self._cap = cap

    def __len__(self) -> int:
        return self._k

    def add(self, t_s: float, states: np.ndarray, airspeed_mps: np.ndarray,
            controls: np.ndarray, saturated: np.ndarray, references: np.ndarray,
            failsafe: np.ndarray, neighbours_used: np.ndarray,
            neighbours_dropped: np.ndarray, wind_ned_mps: np.ndarray | None = None,
            slot_m: np.ndarray | None = None, frame_row: np.ndarray | None = None) -> None:
        """Append one tick: per-agent rows (N, ...) as the loop holds them (no wind: calm);
        with a formation frame (``in_frame``) the slots (N, 3) and the frame's row (6,)."""
        if self._k == self._cap:
            self._alloc(2 * self._cap)
        b, k = self._buf, self._k
        b["time_s"][k] = t_s
        b["states"][:, k] = states
        b["airspeed_mps"][:, k] = airspeed_mps
        b["controls"][:, k] = controls
        b["saturated"][:, k] = saturated
        b["references"][:, k] = references
        b["failsafe"][:, k] = failsafe
        b["neighbours_used"][:, k] = neighbours_used
        b["neighbours_dropped"][:, k] = neighbours_dropped
        b["wind_ned_mps"][:, k] = 0.0 if wind_ned_mps is None else wind_ned_mps
        if self._in_frame:
            if slot_m is None or frame_row is None:
                raise ValueError("a recorder in a formation frame records the slots and the "
                                 "frame at every tick")
            b["slot_m"][:, k] = slot_m
            b["frame"][k] = frame_row
        self._k = k + 1

    def record(self) -> RunRecord:
        """The samples so far (copies, trimmed to their number)."""
        b, k = self._buf, self._k
        refs = b["references"][:, :k]
        return RunRecord(
            time_s=b["time_s"][:k].copy(),
            states=b["states"][:, :k].copy(),
            airspeed_mps=b["airspeed_mps"][:, :k].copy(),
            controls=b["controls"][:, :k].copy(),
            saturated=b["saturated"][:, :k].copy(),
            height_ref_m=refs[:, :, 0].copy(),
            airspeed_ref_mps=refs[:, :, 1].copy(),
            failsafe=b["failsafe"][:, :k].copy(),
            neighbours_used=b["neighbours_used"][:, :k].copy(),
            neighbours_dropped=b["neighbours_dropped"][:, :k].copy(),
            height_tracked=self._tracked[0],
            airspeed_tracked=self._tracked[1],
            wind_ned_mps=b["wind_ned_mps"][:, :k].copy(),
            slot_m=b["slot_m"][:, :k].copy() if self._in_frame else None,
            frame=b["frame"][:k].copy() if self._in_frame else None,
        )
