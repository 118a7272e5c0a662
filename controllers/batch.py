"""Batched laws: every built-in agent law of a formation evaluated at once.

:class:`BatchLaw` holds the laws of N agents (:class:`controllers.law.AgentLaw`,
each with its own gains, trim, limits, neighbour policy, integrators,
lateral loop and internal states) as agent-major arrays and runs one control
tick of all of them with a few array operations instead of N Python calls:

- own terms: one batched product ``own[i] @ x_i`` over the agents
  (``einsum`` on the stacked (N, m, n) gains);
- neighbour terms: the sum of the usable neighbour vectors of every agent as
  one sparse product ``S @ V`` over the graph (a ``scipy.sparse`` CSR matrix
  of N rows and one column per directed edge, its entries 1 where the edge's
  sample is usable this tick), then ``neighbour[i] @ sum_i``;
- the neighbour policy per agent (DROP or HOLD_THEN_DROP, its staleness and
  hold ages), the conditional integration against windup, the saturation,
  the wings-level loop and the internal model, vectorized.

It gives the same commands and shared vectors as the per-agent laws to
1e-12 (``tests/test_batch_law.py``), and keeps the same state: a
:class:`BatchLaw` built from fresh laws behaves as those laws called one by
one in agent order.

Arrays at one tick (:meth:`BatchLaw.step`); N agents of the batch, E directed
edges (one per agent and neighbour slot, agents in the batch's order, each
agent's neighbours in its gains' order: :attr:`BatchLaw.edge_receiver`,
:attr:`BatchLaw.edge_sender`), n the shared size::

    own            (N, len(OWN_COLUMNS)) float64: the agents' OwnMeasurement fields
    v_air_mps      (N,) float64 air-relative lateral velocity, or None (not measured)
    inbox_vectors  (E, n) float64: the newest vector received on each edge
    inbox_stamps   (E,) float64: its stamp [s]; NaN where nothing was received yet
    references     (N, 2) float64: height [m], airspeed [m/s] demands
    active         (N,) bool or None: agents to run (others keep their state)

The result is a :class:`BatchOutput`: commands (N, 4) in
:class:`~controllers.interface.ControlCommand` order, shared vectors (N, n),
which agents ran, the unsaturated commands, saturation flags and the
neighbour use per edge and per agent. An agent with a non-finite
measurement does not run (``ran`` False, its state unchanged), as a
per-agent law raising :class:`~controllers.errors.LawError` would.

The pieces are general over the law's matrices: :class:`NeighbourTable`
(edges, policy, memory: which samples are usable, and their sum per agent)
and the stacked gain products of :func:`gain_products` serve any law of the
form ``u_i = u0_i - own_i x_i - neighbour_i sum_j x_j``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeGuard

import numpy as np
import scipy.sparse as sp

from controllers.errors import LawError
from controllers.interface import FLOAT32_MAX, OwnMeasurement
from controllers.law import AgentLaw, PolicyKind

__all__ = [
    "OWN_COLUMNS",
    "BatchLaw",
    "BatchOutput",
    "NeighbourTable",
    "NeighbourUse",
    "StackedGains",
    "batch_groups",
    "gain_products",
    "own_array",
]

#: Columns of the ``own`` array (:class:`~controllers.interface.OwnMeasurement`'s fields
#: but ``v_air_mps``, which comes apart: it may be unmeasured).
OWN_COLUMNS: tuple[str, ...] = (
    "u_mps", "w_mps", "q_rps", "theta_rad", "height_m", "airspeed_mps", "v_mps", "p_rps",
    "r_rps", "phi_rad", "north_m", "east_m", "psi_rad",
)
_U, _W, _Q, _THETA, _H, _VA, _V, _P, _R, _PHI = range(10)


def own_array(measurements: Sequence[OwnMeasurement]) -> tuple[np.ndarray, np.ndarray | None]:
    """``(own (N, len(OWN_COLUMNS)), v_air_mps (N,) or None)`` of per-agent measurements.

    ``v_air_mps`` is None when no measurement has it; when some have it, the others
    take their body ``v_mps`` (what :attr:`OwnMeasurement.lateral_v_mps` would give).
    """
    own = np.array([[getattr(m, c) for c in OWN_COLUMNS] for m in measurements], float)
    if all(m.v_air_mps is None for m in measurements):
        return own, None
    return own, np.array([m.lateral_v_mps for m in measurements], float)


def gain_products(gains: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``gains[i] @ x[i]`` for every agent: (N, m, n) by (N, n) -> (N, m)."""
    return np.einsum("imn,in->im", gains, x)


class StackedGains:
    """Per-agent gains (N, m, n) applied as ``gains[i] @ x[i]``: one matrix product
    ``x @ G.T`` when every agent has the same gain (the usual formation), else
    :func:`gain_products`."""

    def __init__(self, stacked: np.ndarray) -> None:
        self.stacked = np.asarray(stacked, float)
        same = self.stacked.shape[0] > 0 and bool((self.stacked == self.stacked[0]).all())
        self._common = np.ascontiguousarray(self.stacked[0].T) if same else None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(N, m) products for the states ``x`` (N, n)."""
        if self._common is not None:
            return x @ self._common
        return gain_products(self.stacked, x)


@dataclass(frozen=True)
class NeighbourUse:
    """Which neighbour samples an agent's law used at a tick, per edge and per agent.

    Attributes
    ----------
    used, held, dropped
        Per edge (E,) bool: a fresh sample, a held one, none usable.
    n_used, n_held, n_dropped
        Per agent (N,) int: the counts of its edges.
    """

    used: np.ndarray
    held: np.ndarray
    dropped: np.ndarray
    n_used: np.ndarray
    n_held: np.ndarray
    n_dropped: np.ndarray


class NeighbourTable:
    """The graph's directed edges, each agent's neighbour policy and the held samples.

    Parameters
    ----------
    neighbours
        Per agent (in the batch's order), the ids of its neighbours, in the order its
        law sums them.
    agent_ids
        The batch's agent ids, in order.
    hold, stale_after_s, hold_s
        Per agent (N,): HOLD_THEN_DROP or DROP, the staleness age and the hold age [s].
    size
        Length of the shared vectors.
    """

    def __init__(self, neighbours: Sequence[Sequence[int]], agent_ids: Sequence[int],
                 hold: np.ndarray, stale_after_s: np.ndarray, hold_s: np.ndarray,
                 size: int) -> None:
        counts = np.array([len(nb) for nb in neighbours], np.int64)
        self.n_agents = len(agent_ids)
        #: Receiving agent of each edge: its position in the batch (E,).
        self.receiver = np.repeat(np.arange(self.n_agents), counts)
        #: Sending agent of each edge: its id (E,).
        self.sender_id = np.array([j for nb in neighbours for j in nb], np.int64)
        self.n_edges = int(counts.sum())
        indptr = np.concatenate([[0], np.cumsum(counts)])
        #: (N, E) CSR: row i sums agent i's edges; its data set to the usable mask each tick.
        self.matrix = sp.csr_matrix((np.ones(self.n_edges), np.arange(self.n_edges), indptr),
                                    shape=(self.n_agents, self.n_edges))
        self.hold = np.asarray(hold, bool)[self.receiver]
        self.stale_after_s = np.asarray(stale_after_s, float)[self.receiver]
        self.hold_s = np.asarray(hold_s, float)[self.receiver]
        self.memory = np.zeros((self.n_edges, size))
        self.memory_stamp = np.full(self.n_edges, np.nan)

    def usable(self, t_s: float, vectors: np.ndarray, stamps: np.ndarray,
               rows: np.ndarray) -> tuple[np.ndarray, NeighbourUse]:
        """The sum (N, n) of each agent's usable neighbour vectors at ``t_s`` [s], and the use.

        ``rows`` (E,) bool: edges whose receiver runs this tick (only they update the held
        samples, as a law that does not run keeps its memory).
        """
        present = ~np.isnan(stamps)
        if self.hold.any():
            newer = self.hold & present & rows & (
                np.isnan(self.memory_stamp) | (stamps >= self.memory_stamp))
            self.memory[newer] = vectors[newer]
            self.memory_stamp[newer] = stamps[newer]
            vectors = np.where(self.hold[:, None], self.memory, vectors)
            stamps = np.where(self.hold, self.memory_stamp, stamps)
            present = ~np.isnan(stamps)
        age = np.maximum(0.0, t_s - np.where(present, stamps, t_s))
        used = present & (age <= self.stale_after_s)
        held = present & ~used & self.hold & (age <= self.hold_s)
        dropped = ~(used | held)
        self.matrix.data = (used | held).astype(float)
        total = np.asarray(self.matrix @ np.where((used | held)[:, None], vectors, 0.0))
        n = self.n_agents
        use = NeighbourUse(used, held, dropped, np.bincount(self.receiver, used, n).astype(int),
                           np.bincount(self.receiver, held, n).astype(int),
                           np.bincount(self.receiver, dropped, n).astype(int))
        return total, use


@dataclass(frozen=True)
class BatchOutput:
    """One tick of a :class:`BatchLaw` (module docstring).

    Attributes
    ----------
    commands
        Saturated absolute commands (N, 4): elevator [rad], throttle [0..1], aileron,
        rudder [rad] (ControlCommand's order); trim where the agent did not run.
    shared
        Each agent's shared vector (N, n); the previous one where it did not run.
    ran
        (N,) bool: the agent's law ran (active, finite measurement).
    unsaturated
        What the linear law asked for (N, 2): elevator [rad], throttle.
    saturated
        (N, 4) bool, ControlCommand's order: the command was clipped.
    neighbours
        The neighbour use (:class:`NeighbourUse`).
    """

    commands: np.ndarray
    shared: np.ndarray
    ran: np.ndarray
    unsaturated: np.ndarray
    saturated: np.ndarray
    neighbours: NeighbourUse

    def refusal(self, p: int) -> str | None:
        """Why member ``p``'s output that ran is refused, in the per-agent check's words
        (:func:`~controllers.interface.plain_output`): a non-finite command, a non-finite
        shared entry, or one beyond float32's range; None for one that did not run (the
        caller says why it did not)."""
        if not self.ran[p]:
            return None
        if not np.isfinite(self.commands[p]).all():
            return "non-finite command"
        if not np.isfinite(self.shared[p]).all():
            return "shared vector has a non-finite entry"
        worst = float(self.shared[p][np.argmax(np.abs(self.shared[p]))])
        return (f"shared vector entry {worst:.6g} is beyond float32's range "
                f"(+-{FLOAT32_MAX:.8g}): it travels as float32")


def _outputs(law: AgentLaw) -> tuple[str, ...]:
    """The outputs a law integrates, in its spec's order (none without integral action)."""
    return () if law.integral is None else tuple(law.integral.outputs)


def _stack(values: Sequence[Any]) -> np.ndarray:
    return np.array([np.asarray(v, float) for v in values])


class BatchLaw:
    """The built-in laws ``laws`` of a formation, run all at once (module docstring).

    Parameters
    ----------
    laws
        :class:`~controllers.law.AgentLaw` objects of one structure (the same states,
        integrated outputs, internal and lateral loop states); their state (integrators,
        loop states, held samples, last time) is taken as it is now.

    Raises
    ------
    LawError
        No laws, or laws of different structures (say which).
    """

    def __init__(self, laws: Sequence[AgentLaw]) -> None:
        if not laws:
            raise LawError("a batch needs at least one law")
        first = laws[0]
        for law in laws:
            self._check_same(first, law)
        self.laws = tuple(laws)
        self.agent_ids = np.array([law.agent_id for law in laws], np.int64)
        self.n_agents = len(laws)
        self.shared_size = first.shared_size
        self._p = first._p
        self._q = first._eta.size
        self._outputs = () if first.integral is None else first.integral.outputs
        self._tracks_height = bool(first.integral is not None and first.integral.tracks_height)
        self._own = StackedGains(_stack([law.gains.own for law in laws]))
        self._neighbour = StackedGains(_stack([law.gains.neighbour for law in laws]))
        end = self.shared_size - self._q
        self._int_gain = self._own.stacked[:, :, end - self._p:end]
        self._trim_arrays(laws)
        self._limit_arrays(laws)
        self.table = NeighbourTable(
            [law.neighbours for law in laws], self.agent_ids.tolist(),
            np.array([law.policy.kind is PolicyKind.HOLD_THEN_DROP for law in laws]),
            np.array([law.policy.stale_after_s for law in laws]),
            np.array([law.policy.hold_s for law in laws]), self.shared_size)
        self._load_memory(laws)
        self._state_arrays(laws)

    @staticmethod
    def _check_same(first: AgentLaw, law: AgentLaw) -> None:
        if not isinstance(law, AgentLaw):
            raise LawError(f"a batch takes AgentLaw objects, got {type(law).__name__}")
        same = (law.gains.states == first.gains.states and law._p == first._p
                and law._eta.size == first._eta.size
                and (law.lateral is None) == (first.lateral is None)
                and (law.integral is None) == (first.integral is None)
                and _outputs(law) == _outputs(first)
                and (law.lateral is None or first.lateral is None
                     or law.lateral.K.shape == first.lateral.K.shape))
        if not same:
            raise LawError(f"agent {law.agent_id}'s law has another structure than agent "
                           f"{first.agent_id}'s (states {law.gains.states} against "
                           f"{first.gains.states}, integrators, lateral loop or internal "
                           "model): batch laws of one structure together")

    def _trim_arrays(self, laws: Sequence[AgentLaw]) -> None:
        tr = [law.trim for law in laws]
        self._x0 = np.array([[t.u0_mps, t.w0_mps, 0.0, t.theta0_rad, t.height0_m] for t in tr])
        self._u0 = np.array([[t.elevator0_rad, t.throttle0, t.aileron0_rad, t.rudder0_rad]
                             for t in tr])
        self._trim_refs = np.array([[t.height0_m, t.airspeed0_mps] for t in tr])

    def _limit_arrays(self, laws: Sequence[AgentLaw]) -> None:
        lim = [law.limits for law in laws]
        self._lo = np.array([[c.elevator_min_rad, c.throttle_min, c.aileron_min_rad,
                              c.rudder_min_rad] for c in lim])
        self._hi = np.array([[c.elevator_max_rad, c.throttle_max, c.aileron_max_rad,
                              c.rudder_max_rad] for c in lim])

    def _load_memory(self, laws: Sequence[AgentLaw]) -> None:
        """The held samples the laws carry, into the table's memory."""
        table = self.table
        for e in range(table.n_edges):
            sample = laws[table.receiver[e]]._memory.get(int(table.sender_id[e]))
            if sample is not None:
                table.memory[e] = sample.vector
                table.memory_stamp[e] = sample.stamp_s

    def _state_arrays(self, laws: Sequence[AgentLaw]) -> None:
        self._z = _stack([law._z for law in laws]).reshape(self.n_agents, self._p)
        self._eta = _stack([law._eta for law in laws]).reshape(self.n_agents, self._q)
        self._shared = _stack([law._shared for law in laws])
        self._t_last = np.array([np.nan if law._t_last is None else law._t_last
                                 for law in laws])
        self._refs = np.array([law.references for law in laws], float)
        self._t_max = (-np.inf if np.isnan(self._t_last).all()
                       else float(np.nanmax(self._t_last)))
        #: Columns of the references (height 0, airspeed 1) the laws integrate.
        self._tracked_cols = np.array([0 if o == "height" else 1 for o in self._outputs],
                                      np.int64)
        self._lat_cols = np.array([_V, _P, _R, _PHI])
        first = laws[0]
        if first.internal is not None:
            self._phi = StackedGains(_stack([law.internal.Phi  # type: ignore[union-attr]
                                             for law in laws]))
            self._gamma = StackedGains(_stack([law.internal.Gamma  # type: ignore[union-attr]
                                               for law in laws]))
        self._lat_k: StackedGains | None = None
        self._lat_ad: StackedGains | None = None
        self._lat_bd: StackedGains | None = None
        if first.lateral is not None:
            self._lat_k = StackedGains(_stack([law.lateral.K  # type: ignore[union-attr]
                                               for law in laws]))
            n_z = len(first.lateral.loop_states)
            self._lat_ad = StackedGains(_stack([law.lateral.Ad[4:, 4:]  # type: ignore[union-attr]
                                                for law in laws]))
            self._lat_bd = StackedGains(_stack([law.lateral.Bd[4:]  # type: ignore[union-attr]
                                                for law in laws]))
            self._lat_z = _stack([law._lat_z for law in laws]).reshape(self.n_agents, n_z)

    # ------------------------------------------------------------------ views
    @property
    def edge_receiver(self) -> np.ndarray:
        """Position in the batch of each edge's receiving agent (E,)."""
        return self.table.receiver

    @property
    def edge_sender(self) -> np.ndarray:
        """Agent id of each edge's sender (E,)."""
        return self.table.sender_id

    @property
    def integrators(self) -> np.ndarray:
        """Integrator states (N, p), the spec's outputs' order [m s, m]."""
        return self._z.copy()

    @property
    def references(self) -> np.ndarray:
        """(N, 2) height [m], airspeed [m/s] the laws hold (trim for an untracked output)."""
        return self._refs.copy()

    @property
    def tracked(self) -> frozenset[str]:
        """References the laws integrate ("height", "airspeed")."""
        return frozenset(self._outputs)

    # ------------------------------------------------------------------- step
    def _state(self, own: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The augmented deviation states (N, n) with integrators ``z``."""
        cols = [_U, _W, _Q, _THETA, _H] if self._tracks_height else [_U, _W, _Q, _THETA]
        x = own[:, cols] - self._x0[:, :len(cols)]
        return np.concatenate([x, z, self._eta], axis=1)

    def _errors(self, own: np.ndarray) -> np.ndarray:
        """Output minus reference (N, p), the spec's outputs' order."""
        cols = [_H if o == "height" else _VA for o in self._outputs]
        refs = [0 if o == "height" else 1 for o in self._outputs]
        return own[:, cols] - self._refs[:, refs]

    def _command(self, own: np.ndarray, z: np.ndarray, total: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(states (N, n), absolute elevator and throttle (N, 2)) with integrators ``z``."""
        x = self._state(own, z)
        delta = -self._own(x) - self._neighbour(total)
        return x, self._u0[:, :2] + delta

    def _integrate(self, own: np.ndarray, total: np.ndarray, dt: np.ndarray) -> np.ndarray:
        """New integrator states (N, p): conditional integration against windup."""
        _, u = self._command(own, self._z, total)
        at_upper = u > self._hi[:, :2]
        at_lower = u < self._lo[:, :2]
        dz = self._errors(own) * dt[:, None]
        effect = -self._int_gain * dz[:, None, :]  # (N, m, p)
        freeze = np.any((at_upper[:, :, None] & (effect > 0.0))
                        | (at_lower[:, :, None] & (effect < 0.0)), axis=1)
        return self._z + np.where(freeze, 0.0, dz)

    def _lateral(self, own: np.ndarray, v_air: np.ndarray | None) -> np.ndarray:
        """Aileron and rudder deviations (N, 2) of the wings-level loops (zeros without)."""
        if self._lat_k is None:
            return np.zeros((self.n_agents, 2))
        x = np.concatenate([own[:, self._lat_cols], self._lat_z], axis=1)
        if v_air is not None:
            x[:, 0] = v_air
        return -self._lat_k(x)

    def _checked(self, t_s: float, own: np.ndarray, v_air: np.ndarray | None,
                 active: np.ndarray | None) -> np.ndarray:
        """The agents that run (N,) bool: active with finite measurements; LawError for a
        clock that went back or arrays of the wrong shape."""
        n = self.n_agents
        if own.shape != (n, len(OWN_COLUMNS)):
            raise LawError(f"own has shape {own.shape}, expected ({n}, {len(OWN_COLUMNS)}) "
                           "(OWN_COLUMNS)")
        t_s = float(t_s)
        last = self._t_max
        if t_s < last:
            raise LawError(f"time went back from {last} s to {t_s} s: pass a monotonic "
                           "clock to step()")
        run = np.isfinite(own).all(axis=1) & np.isfinite(t_s)
        if v_air is not None:
            run &= np.isfinite(v_air)
        return run if active is None else run & np.asarray(active, bool)

    def step(self, t_s: float, own: np.ndarray, inbox_vectors: np.ndarray,
             inbox_stamps: np.ndarray, references: np.ndarray,
             v_air_mps: np.ndarray | None = None, active: np.ndarray | None = None
             ) -> BatchOutput:
        """One control tick of every law at ``t_s`` [s] (module docstring: the arrays).

        Raises
        ------
        LawError
            ``t_s`` earlier than a previous step's, or arrays of the wrong shape.
        """
        run = self._checked(t_s, own, v_air_mps, active)
        if inbox_vectors.shape != (self.table.n_edges, self.shared_size):
            raise LawError(f"inbox_vectors has shape {inbox_vectors.shape}, expected "
                           f"({self.table.n_edges}, {self.shared_size})")
        if self._p:  # set on every agent called, as AgentLaw.step does before its checks
            cols = self._tracked_cols
            refs = np.asarray(references, float)
            if active is None:
                self._refs[:, cols] = refs[:, cols]
            else:
                called = np.asarray(active, bool)
                self._refs[np.ix_(called, cols)] = refs[called][:, cols]
        total, use = self.table.usable(float(t_s), inbox_vectors, inbox_stamps,
                                       run[self.table.receiver])
        z = self._z
        if self._p:
            dt = np.where(np.isnan(self._t_last), 0.0, t_s - self._t_last)
            z = self._integrate(own, total, dt)
        x, u = self._command(own, z, total)
        lat = self._lateral(own, v_air_mps)
        wanted = np.concatenate([u, self._u0[:, 2:] + lat], axis=1)
        sat = np.minimum(np.maximum(wanted, self._lo), self._hi)
        self._advance(run, z, x, sat, t_s)
        commands = np.where(run[:, None], sat, self._u0)
        return BatchOutput(commands, self._shared.copy(), run, u, (sat != wanted) & run[:, None],
                           use)

    def _advance(self, run: np.ndarray, z: np.ndarray, x: np.ndarray, sat: np.ndarray,
                 t_s: float) -> None:
        """The running agents' states one tick on (the others keep theirs)."""
        sent = sat - self._u0
        if self._lat_ad is not None and self._lat_bd is not None:
            lat_z = self._lat_ad(self._lat_z) + self._lat_bd(sent[:, 2:])
            self._lat_z[run] = lat_z[run]
        self._z[run] = z[run]
        self._shared[run] = x[run]
        self._t_last[run] = float(t_s)
        if run.any():
            self._t_max = max(self._t_max, float(t_s))
        if self._q:
            eta = self._phi(self._eta) + self._gamma(sent[:, :2])
            self._eta[run] = eta[run]


def _plain_law(c: object) -> TypeGuard[AgentLaw]:
    """An AgentLaw as built (its class exactly, no method replaced on the object): what a
    batch computes is then what its step would."""
    return type(c) is AgentLaw and not any(
        callable(getattr(AgentLaw, name, None)) for name in vars(c))


def batch_groups(controllers: Sequence[object]) -> tuple[list[BatchLaw], list[int]]:
    """The batches a formation's controllers make, and the positions of those left alone.

    Built-in laws (:class:`~controllers.law.AgentLaw` itself, no subclass, no method
    replaced on the object) of one structure make one :class:`BatchLaw` each (in agent
    order); a controller of another class makes a batch
    with the others of its class when the class has the optional batch form, a static
    or class method ``batch_form(controllers) -> BatchLaw-like | None``
    (:class:`controllers.interface.BatchControl`); every other controller (a plug-in
    without it, a guarded one) is left to be called on its own: its position is in the
    second list.
    """
    groups: dict[object, list[int]] = {}
    for i, c in enumerate(controllers):
        if _plain_law(c):
            integral = c.integral.outputs if c.integral is not None else None
            key: object = ("AgentLaw", c.gains.states, integral, c._eta.size,
                           None if c.lateral is None else c.lateral.K.shape)
        elif callable(getattr(type(c), "batch_form", None)):
            key = type(c)
        else:
            key = None
        groups.setdefault(key, []).append(i)
    rest = groups.pop(None, [])
    batches: list[BatchLaw] = []
    for key, members in groups.items():
        chosen = [controllers[i] for i in members]
        made = (BatchLaw(chosen) if isinstance(key, tuple)  # type: ignore[arg-type]
                else type(chosen[0]).batch_form(chosen))  # type: ignore[attr-defined]
        if made is None:
            rest.extend(members)
        else:
            batches.append(made)
    return batches, sorted(rest)
