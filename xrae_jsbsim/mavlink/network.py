"""The network that carries every MAVLink frame, with per-link fault injection.

Nodes are named by :class:`Node` (a vehicle, an agent, or the ground
station). A directed :class:`Link` carries frames from one node to another;
links come in three kinds:

- ``ONBOARD``: vehicle i <-> agent i (the aircraft's own bus),
- ``NEIGHBOUR``: agent i -> agent j for every edge of the communication graph
  (both directions),
- ``GCS``: vehicle i <-> ground station.

Every link can be cut at a time and restored at a time (each direction on
its own), lose frames with a seeded probability, and delay them by a fixed
latency plus a uniform jitter. Each link counts frames sent, delivered and
dropped. Delivery is deterministic: frames leave in order of delivery time,
ties in order of sending. A tap (:attr:`Network.tap`, e.g. the run's telemetry
log, :mod:`xrae_jsbsim.mavlink.tlog`) sees every frame once, when it is sent.

With :meth:`Network.guard_neighbours` (every MAVLink control path sets it), a
frame enters agent i's NEIGHBOUR links only if it is agent i's own timely,
bounded shared vector within its radio's rate
(:class:`~xrae_jsbsim.mavlink.neighbour_guard.NeighbourGuard`); a refused frame
is counted there by kind and sender, and never counts as sent (nor does the tap
see it, unless it also goes on a link the guard does not gate).
"""

from __future__ import annotations

import functools
import heapq
import logging
import math
import random
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from enum import Enum

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.faults import LINK_CUT, LINK_LOSS, FaultLog
from xrae_jsbsim.mavlink.neighbour_guard import NeighbourGuard

__all__ = [
    "Link",
    "LinkKind",
    "LinkStats",
    "Network",
    "NetworkError",
    "Node",
    "NodeKind",
    "agent",
    "gcs",
    "vehicle",
]


_log = logging.getLogger(__name__)


class NetworkError(XraeError):
    """A link or fault refers to something the network does not have."""


class NodeKind(Enum):
    """What a network node is."""

    VEHICLE = "vehicle"
    AGENT = "agent"
    GCS = "gcs"


class LinkKind(Enum):
    """What a link connects."""

    ONBOARD = "onboard"
    NEIGHBOUR = "neighbour"
    GCS = "gcs"


@dataclass(frozen=True, order=True)
class Node:
    """A network address: kind and agent number (1..N; 0 for the ground station)."""

    kind: NodeKind
    index: int

    def __str__(self) -> str:
        return f"{self.kind.value}{self.index}" if self.kind is not NodeKind.GCS else "gcs"


def vehicle(i: int) -> Node:
    """Vehicle node of agent ``i``."""
    return Node(NodeKind.VEHICLE, i)


def agent(i: int) -> Node:
    """Agent-controller node of agent ``i``."""
    return Node(NodeKind.AGENT, i)


def gcs() -> Node:
    """The ground-station node."""
    return Node(NodeKind.GCS, 0)


@dataclass
class LinkStats:
    """Frame counters of one directed link [counts]."""

    sent: int = 0
    delivered: int = 0
    dropped_cut: int = 0
    dropped_loss: int = 0

    @property
    def dropped(self) -> int:
        """Frames that never arrived (cut plus random loss)."""
        return self.dropped_cut + self.dropped_loss

    def as_dict(self) -> dict[str, int]:
        """Counters by name, with the total of dropped frames."""
        return {
            "sent": self.sent,
            "delivered": self.delivered,
            "dropped": self.dropped,
            "dropped_cut": self.dropped_cut,
            "dropped_loss": self.dropped_loss,
        }


@dataclass
class Link:
    """A directed link and its faults.

    Attributes
    ----------
    src, dst
        End nodes.
    kind
        What the link connects.
    loss_probability
        Probability that a frame is lost [0..1], drawn from the link's own seeded generator.
    latency_s
        Fixed delay [s].
    jitter_s
        Extra delay drawn uniformly from [0, jitter_s] [s].
    outages
        Intervals [start, end) [s] during which the link is cut; end may be inf.
    """

    src: Node
    dst: Node
    kind: LinkKind
    loss_probability: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    outages: list[tuple[float, float]] = field(default_factory=list)
    stats: LinkStats = field(default_factory=LinkStats)
    rng: random.Random = field(default_factory=random.Random, repr=False)
    #: Receiver of the frames of this link, ``sink(t_s, frame)``; see :meth:`Network.deliver_due`.
    sink: Callable[[float, bytes], None] | None = field(default=None, repr=False)

    def is_up(self, t_s: float) -> bool:
        """True when the link is not cut at time ``t_s`` [s]."""
        return all(not start <= t_s < end for start, end in self.outages)

    @functools.cached_property
    def name(self) -> str:
        """``src->dst`` (``agent1->agent2``): the link's name in counters and the fault log."""
        return f"{self.src}->{self.dst}"

    @property
    def ideal(self) -> bool:
        """True when the link never loses, delays or cuts a frame."""
        return not (self.outages or self.loss_probability or self.latency_s or self.jitter_s)


class Network:
    """Routes frames between nodes along links; see the module docstring.

    Parameters
    ----------
    n_agents
        Number of aircraft (agents 1..N); an onboard link pair is created for each.
    edges
        Undirected communication-graph edges (i, j), agents numbered from 1.
    seed
        Seed of the per-link loss and jitter generators.
    with_gcs
        Create a GCS link pair for every vehicle.

    Examples
    --------
    >>> net = Network(3, [(1, 2), (2, 3)], seed=0)
    >>> net.cut(1, 2, at_s=9.2)
    >>> net.send(agent(1), LinkKind.NEIGHBOUR, b"x", t_s=9.0)
    >>> net.send(agent(1), LinkKind.NEIGHBOUR, b"y", t_s=9.3)
    >>> [(str(d), f) for d, _, f in net.due(10.0)]
    [('agent2', b'x')]
    >>> net.link(agent(1), agent(2)).stats.as_dict()["dropped_cut"]
    1
    """

    def __init__(
        self,
        n_agents: int,
        edges: Iterable[tuple[int, int]],
        seed: int = 0,
        with_gcs: bool = False,
    ) -> None:
        self.n_agents = int(n_agents)
        self.seed = int(seed)
        self._links: dict[tuple[Node, Node], Link] = {}
        self._out: dict[tuple[Node, LinkKind], list[Link]] = {}
        self._queue: list[tuple[float, int, Link, bytes]] = []  # delayed frames (heap)
        self._now: list[tuple[Link, bytes]] = []  # frames without delay, in sending order
        self._order = 0
        #: Frames dropped by a cut or lost at random: count, first and last per link.
        self.faults = FaultLog(_log)
        #: The gate of the neighbour links (:meth:`guard_neighbours`); None: no gate.
        self.guard: NeighbourGuard | None = None
        #: Outages added so far (:meth:`cut_link`): a path that caches which links are ever
        #: cut reads them again when this changes.
        self.cut_count = 0
        #: Called ``tap(t_s, frame)`` once per frame sent on one or more links (None: no tap).
        self.tap: Callable[[float, bytes], None] | None = None
        for i in range(1, self.n_agents + 1):
            self._add(vehicle(i), agent(i), LinkKind.ONBOARD)
            self._add(agent(i), vehicle(i), LinkKind.ONBOARD)
            if with_gcs:
                self._add(vehicle(i), gcs(), LinkKind.GCS)
                self._add(gcs(), vehicle(i), LinkKind.GCS)
        self.edges: tuple[tuple[int, int], ...] = tuple(
            (min(i, j), max(i, j)) for i, j in edges
        )
        for i, j in self.edges:
            for a, b in ((i, j), (j, i)):
                if not 1 <= a <= self.n_agents:
                    raise NetworkError(f"edge ({i}, {j}) names agent {a}; agents are 1..{n_agents}")
                self._add(agent(a), agent(b), LinkKind.NEIGHBOUR)

    def _add(self, src: Node, dst: Node, kind: LinkKind) -> None:
        rng = random.Random(f"{self.seed}:{src}:{dst}")
        link = Link(src, dst, kind, rng=rng)
        self._links[(src, dst)] = link
        self._out.setdefault((src, kind), []).append(link)

    # -- configuration -------------------------------------------------------

    def link(self, src: Node, dst: Node) -> Link:
        """Return the directed link src -> dst."""
        try:
            return self._links[(src, dst)]
        except KeyError:
            raise NetworkError(
                f"no link {src} -> {dst}: neighbour links follow the graph edges {self.edges}"
            ) from None

    def links(self) -> list[Link]:
        """All directed links, in creation order."""
        return list(self._links.values())

    def neighbour_links(self, i: int, j: int, both: bool = True) -> list[Link]:
        """The neighbour link agent i -> agent j, and j -> i when ``both``."""
        out = [self.link(agent(i), agent(j))]
        if both:
            out.append(self.link(agent(j), agent(i)))
        return out

    def cut(
        self, i: int, j: int, at_s: float, restore_s: float = math.inf, both: bool = True
    ) -> None:
        """Cut the neighbour link i -> j (and j -> i when ``both``) over [at_s, restore_s) [s]."""
        for link in self.neighbour_links(i, j, both):
            self.cut_link(link.src, link.dst, at_s, restore_s)

    def cut_link(self, src: Node, dst: Node, at_s: float, restore_s: float = math.inf) -> None:
        """Cut any directed link (also onboard or GCS) over [at_s, restore_s) [s]."""
        if not restore_s > at_s:
            raise NetworkError(f"restore time {restore_s} s must be after cut time {at_s} s")
        self.link(src, dst).outages.append((float(at_s), float(restore_s)))
        self.cut_count += 1

    def impair(
        self,
        i: int,
        j: int,
        loss_probability: float = 0.0,
        latency_s: float = 0.0,
        jitter_s: float = 0.0,
        both: bool = True,
    ) -> None:
        """Set loss [0..1], latency [s] and jitter [s] of the neighbour link(s) i - j."""
        if not 0.0 <= loss_probability <= 1.0:
            raise NetworkError(f"loss probability must lie in [0, 1], got {loss_probability}")
        if latency_s < 0.0 or jitter_s < 0.0:
            raise NetworkError(f"latency and jitter must be >= 0 s, got {latency_s}, {jitter_s}")
        for link in self.neighbour_links(i, j, both):
            link.loss_probability = float(loss_probability)
            link.latency_s = float(latency_s)
            link.jitter_s = float(jitter_s)

    def guard_neighbours(self, control_hz: float) -> NeighbourGuard:
        """Gate every NEIGHBOUR link from now on (module docstring) at ``control_hz`` [Hz]."""
        self.guard = NeighbourGuard(control_hz)
        return self.guard

    def is_up(self, src: Node, dst: Node, t_s: float) -> bool:
        """True when the link src -> dst is not cut at ``t_s`` [s]."""
        return self.link(src, dst).is_up(t_s)

    # -- traffic -------------------------------------------------------------

    def send(self, src: Node, kind: LinkKind, frame: bytes, t_s: float) -> None:
        """Send ``frame`` from ``src`` on every link of ``kind`` that leaves it."""
        self.send_on(self._out.get((src, kind), []), frame, t_s)

    def outgoing(self, src: Node, kind: LinkKind) -> list[Link]:
        """The links of ``kind`` that leave ``src`` (for :meth:`send_on` on hot paths)."""
        return list(self._out.get((src, kind), ()))

    def send_on(self, links: list[Link], frame: bytes, t_s: float) -> None:
        """Send ``frame`` on each of ``links`` (as returned by :meth:`outgoing`)."""
        if self.guard is not None and any(k.kind is LinkKind.NEIGHBOUR for k in links):
            links = self._admitted(links, frame, t_s)
        self._put(links, frame, t_s)

    def send_vetted(self, radio: list[Link], frame: bytes, t_s: float,
                    verdict: str | None) -> None:
        """:meth:`send_on` of ``frame`` on one agent's NEIGHBOUR links ``radio``, with the
        guard's ``verdict`` on it already taken in a batch
        (:meth:`~.neighbour_guard.NeighbourGuard.check_batch`): refused (counted by kind
        and sender, sent on no link) unless None."""
        if verdict is not None and radio:
            assert self.guard is not None
            self.guard.refuse(radio[0].src.index, frame, verdict, tuple(k.name for k in radio))
            return
        self._put(radio, frame, t_s)

    def _put(self, links: list[Link], frame: bytes, t_s: float) -> None:
        """Send ``frame`` on each of ``links``, admitted already."""
        if links and self.tap is not None:
            self.tap(t_s, frame)
        for link in links:
            if link.outages or link.loss_probability or link.latency_s or link.jitter_s:
                self._transmit(link, frame, t_s, checked=True)
            else:  # an ideal link (see _transmit): due at once
                link.stats.sent += 1
                self._now.append((link, frame))

    def send_to(self, src: Node, dst: Node, frame: bytes, t_s: float) -> None:
        """Send ``frame`` on the single link src -> dst."""
        self.send_on([self.link(src, dst)], frame, t_s)

    def _admitted(self, links: list[Link], frame: bytes, t_s: float) -> list[Link]:
        """The links of ``links`` that may carry ``frame`` at ``t_s`` [s]: every one but the
        NEIGHBOUR links of a source whose guard refused it (checked and counted once per
        source: one frame to all of an agent's neighbours is one frame of its radio)."""
        guard = self.guard
        assert guard is not None
        verdicts: dict[Node, str | None] = {}
        for link in links:
            src = link.src
            if link.kind is LinkKind.NEIGHBOUR and src not in verdicts:
                verdicts[src] = guard.check(src.index, frame, t_s)
        for src, kind in verdicts.items():
            if kind is not None:
                guard.refuse(src.index, frame, kind, tuple(
                    k.name for k in links if k.src == src and k.kind is LinkKind.NEIGHBOUR))
        return [k for k in links if k.kind is not LinkKind.NEIGHBOUR or verdicts[k.src] is None]

    def _transmit(self, link: Link, frame: bytes, t_s: float, checked: bool = False) -> None:
        if (not checked and self.guard is not None and link.kind is LinkKind.NEIGHBOUR
                and not self._admitted([link], frame, t_s)):
            return
        stats = link.stats
        stats.sent += 1
        delay = 0.0
        if not link.ideal:
            if not link.is_up(t_s):
                stats.dropped_cut += 1
                self.faults.record(LINK_CUT, link.name, t_s,
                                   "frame dropped: the link is cut")
                return
            if link.loss_probability and link.rng.random() < link.loss_probability:
                stats.dropped_loss += 1
                self.faults.record(LINK_LOSS, link.name, t_s,
                                   "frame lost at random")
                return
            delay = link.latency_s
            if link.jitter_s:
                delay += link.rng.uniform(0.0, link.jitter_s)
        if delay == 0.0:
            self._now.append((link, frame))  # due at once: no heap needed
            return
        self._order += 1
        heapq.heappush(self._queue, (t_s + delay, self._order, link, frame))

    def due(self, t_s: float) -> list[tuple[Node, Node, bytes]]:
        """Pop every frame due at or before ``t_s`` [s], in order, as (dst, src, frame)."""
        out: list[tuple[Node, Node, bytes]] = []
        for link, frame in self._due_links(t_s):  # delayed frames first: sent earlier
            link.stats.delivered += 1
            out.append((link.dst, link.src, frame))
        return out

    def deliver_due(self, t_s: float) -> int:
        """Hand every frame due at ``t_s`` [s] to its link's sink, until none is left.

        Frames that sinks send in reply and that fall due at once are delivered
        too. Returns the number of frames delivered.
        """
        count = 0
        while True:
            if self._queue:
                batch = self._due_links(t_s)
            else:  # nothing delayed: the frames sent without delay, in sending order
                batch, self._now = self._now, []
            if not batch:
                break
            for link, frame in batch:
                link.stats.delivered += 1
                sink = link.sink
                if sink is None:
                    raise NetworkError(f"link {link.src} -> {link.dst} has no receiver")
                sink(t_s, frame)
            count += len(batch)
        return count

    def _due_links(self, t_s: float) -> list[tuple[Link, bytes]]:
        q = self._queue
        out: list[tuple[Link, bytes]] = []
        limit = t_s + 1e-9
        while q and q[0][0] <= limit:
            _, _, link, frame = heapq.heappop(q)
            out.append((link, frame))
        if self._now:
            out.extend(self._now)
            self._now = []
        return out

    @property
    def in_flight(self) -> int:
        """Frames sent but not yet delivered."""
        return len(self._queue) + len(self._now)

    def counters(self) -> dict[str, dict[str, int]]:
        """Counters of every link, keyed ``"src->dst"``."""
        return {k.name: k.stats.as_dict() for k in self._links.values()}
