"""Ground-station sides of the GCS link: in-process, and UDP on loopback.

A *ground side* is anything attached to the network's ground-station node:
it is handed every frame the vehicles send to the GCS (:meth:`deliver`) and
asked at every control tick for frames to send to the vehicles
(:meth:`poll`), each with the vehicle it goes to or 0 for every vehicle.
Frames for every vehicle are broadcast; the vehicles filter on their target
system and component, as on a shared radio channel.

- :class:`GroundStation`: a scripted in-process ground station (system 255,
  component 190). The simulation loop uses it for reference steps
  (COMMAND_LONG) and tests read what it received.
- :class:`UdpGroundLink`: UDP on 127.0.0.1. Shared (the default): one socket
  sends all vehicles' telemetry to ``127.0.0.1:<gcs_port>`` (where MAVProxy or
  QGroundControl listens) and hands back to every vehicle what the ground
  station sends to that socket. One port per vehicle (``per_vehicle``, the
  scenario's ``transport.gcs_port_per_vehicle``): vehicle i has a socket of
  its own that sends only vehicle i's frames (by their source system) to
  ``127.0.0.1:<gcs_port + i>`` and hands back what arrives there to vehicle i
  only, a broadcast (target system 0) included, as one SITL instance per port
  does; one ground-station instance per vehicle then sees exactly one vehicle.
  Datagrams from any other address than the port's ground station are dropped
  and counted (``refused_source``) unless the link is built with
  ``accept_any_source``. A source address is no proof of identity (any local
  process may bind the ground-station port while the ground station is not
  running): signing is.
"""

from __future__ import annotations

import errno
import socket
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.mavlink.counters import Counters
from xrae_jsbsim.mavlink.protocol import (
    GCS_COMPID,
    GCS_SYSID,
    VEHICLE_COMPID,
    Endpoint,
    mavlink2,
)

__all__ = ["ALL_VEHICLES", "GroundSide", "GroundStation", "TransportError", "UdpGroundLink",
           "UdpStats", "source_system"]

_M = mavlink2
_MAX_DATAGRAM = 65535
_MAX_DATAGRAMS_PER_POLL = 256  # bound on one poll, so a flood cannot stall the loop
#: Offset of the source system in a MAVLink 2 header (STX, len, incompat, compat, seq, sysid)
#: and in a MAVLink 1 header (STX, len, seq, sysid).
_SYSID_AT = {0xFD: 5, 0xFE: 3}
#: Target of :meth:`GroundSide.poll`'s frames for every vehicle.
ALL_VEHICLES = 0


class TransportError(XraeError):
    """A transport could not be set up (port in use, bad address)."""


class GroundSide(Protocol):
    """What the simulation loop needs from a ground-station attachment."""

    def deliver(self, t_s: float, frame: bytes) -> None:
        """Take one frame a vehicle sent to the GCS at simulation time ``t_s`` [s]."""
        ...

    def poll(self, t_s: float) -> list[tuple[int, bytes]]:
        """Return frames to send to the vehicles now: (vehicle system id, or
        :data:`ALL_VEHICLES` for a broadcast, frame)."""
        ...

    def close(self) -> None:
        """Release resources (sockets)."""
        ...


@dataclass
class GroundStation:
    """Scripted in-process ground station; keeps what it receives.

    Attributes
    ----------
    acks
        (time [s], vehicle sysid, command, result) of every COMMAND_ACK.
    statustexts
        (time [s], vehicle sysid, severity, text) of every STATUSTEXT.
    heartbeats
        Vehicle sysid -> number of HEARTBEATs.
    """

    signing_key: bytes | None = None
    acks: list[tuple[float, int, int, int]] = field(default_factory=list)
    statustexts: list[tuple[float, int, int, str]] = field(default_factory=list)
    heartbeats: dict[int, int] = field(default_factory=dict)
    other: dict[str, int] = field(default_factory=dict)
    endpoint: Endpoint = field(init=False)
    _outbox: list[bytes] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        self.endpoint = Endpoint(GCS_SYSID, GCS_COMPID, self.signing_key)

    def command_long(
        self, t_s: float, target_system: int, command: int, params: tuple[float, ...]
    ) -> None:
        """Queue a COMMAND_LONG (up to 7 params) for the next poll."""
        p = [*params, *([0.0] * (7 - len(params)))]
        msg = _M.MAVLink_command_long_message(target_system, VEHICLE_COMPID, command, 0, *p)
        self._outbox.append(self.endpoint.encode(msg, t_s))

    def param_set(self, t_s: float, target_system: int, name: str, value: float) -> None:
        """Queue a PARAM_SET of ``name`` (REAL32) for the next poll; PARAM_VALUE answers."""
        msg = _M.MAVLink_param_set_message(target_system, VEHICLE_COMPID, name.encode("ascii"),
                                           float(value), _M.MAV_PARAM_TYPE_REAL32)
        self._outbox.append(self.endpoint.encode(msg, t_s))

    def send_raw(self, frame: bytes) -> None:
        """Queue arbitrary bytes (tests: forged or malformed frames)."""
        self._outbox.append(frame)

    def deliver(self, t_s: float, frame: bytes) -> None:
        for msg in self.endpoint.parse(frame):
            mtype = msg._type
            src = msg._header.srcSystem
            if mtype == "COMMAND_ACK":
                self.acks.append((t_s, src, msg.command, msg.result))
            elif mtype == "STATUSTEXT":
                text = msg.text
                if isinstance(text, bytes):
                    text = text.decode("ascii", "replace")
                self.statustexts.append((t_s, src, msg.severity, text))
            elif mtype == "HEARTBEAT":
                self.heartbeats[src] = self.heartbeats.get(src, 0) + 1
            else:
                self.other[mtype] = self.other.get(mtype, 0) + 1

    def poll(self, t_s: float) -> list[tuple[int, bytes]]:
        out, self._outbox = self._outbox, []
        return [(ALL_VEHICLES, f) for f in out]

    def close(self) -> None:
        return None


def source_system(frame: bytes) -> int | None:
    """The source system id in a MAVLink 1 or 2 frame's header (None: not a frame).

    >>> source_system(bytes([0xFD, 9, 0, 0, 7, 3, 1, 0, 0, 0]))
    3
    """
    at = _SYSID_AT.get(frame[0]) if frame else None
    return None if at is None or len(frame) <= at else frame[at]


@dataclass
class UdpStats(Counters):
    """Datagrams of a :class:`UdpGroundLink` [counts].

    ``unroutable``: frames for the ground station from a system with no port
    (one port per vehicle only; none in a run, where only vehicles send to it).
    """

    sent: int = 0
    received: int = 0
    send_errors: int = 0
    refused_source: int = 0
    unroutable: int = 0


class _Port:
    """One socket of a :class:`UdpGroundLink` and the ground station it talks to."""

    __slots__ = ("gcs_address", "sock", "vehicle")

    def __init__(self, gcs_port: int, bind_port: int, vehicle: int) -> None:
        self.gcs_address = ("127.0.0.1", int(gcs_port))
        self.vehicle = vehicle
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(("127.0.0.1", int(bind_port)))
        except OSError as exc:
            self.sock.close()
            raise TransportError(
                f"cannot bind UDP 127.0.0.1:{bind_port}: {exc.strerror}; choose another port"
            ) from None
        self.sock.setblocking(False)


class UdpGroundLink:
    """Vehicles' GCS link over UDP on loopback (see module docstring).

    Parameters
    ----------
    gcs_port
        Port on 127.0.0.1 the ground station listens on (MAVProxy ``--master=udpin:...``);
        with ``per_vehicle``, the base: vehicle i's ground station listens on
        ``gcs_port + i``.
    bind_port
        Local port of the vehicles' socket; 0 picks a free one (every socket of
        ``per_vehicle`` takes a free one).
    accept_any_source
        Take datagrams from any address, not only from the port's ground station
        (e.g. a ground station that sends from another port than it listens on).
    per_vehicle
        The vehicles' system ids, one port each (empty: one port shared by all).
    """

    def __init__(
        self, gcs_port: int = 14550, bind_port: int = 0, accept_any_source: bool = False,
        per_vehicle: Sequence[int] = (),
    ) -> None:
        top = int(gcs_port) + max(per_vehicle, default=0)
        if not 0 < gcs_port < 65536 or top > 65535:
            raise TransportError(f"--gcs-port must be 1..65535, got {gcs_port}" + (
                f" (vehicle {max(per_vehicle)}'s port {top})" if per_vehicle else ""))
        self.gcs_address = ("127.0.0.1", int(gcs_port))
        self.accept_any_source = bool(accept_any_source)
        self.per_vehicle = tuple(int(v) for v in per_vehicle)
        self._ports: list[_Port] = []
        try:
            for v in self.per_vehicle or (ALL_VEHICLES,):
                self._ports.append(_Port(int(gcs_port) + v, 0 if v else bind_port, v))
        except TransportError:
            self.close()
            raise
        self._by_vehicle = {p.vehicle: p for p in self._ports}
        self.sock = self._ports[0].sock
        self.stats = UdpStats()

    @property
    def sent(self) -> int:
        """Datagrams sent to the ground station(s)."""
        return self.stats.sent

    @property
    def received(self) -> int:
        """Datagrams taken from the ground station(s)."""
        return self.stats.received

    @property
    def local_port(self) -> int:
        """Port the vehicles' (first) socket is bound to."""
        return int(self.sock.getsockname()[1])

    @property
    def ground_ports(self) -> dict[int, int]:
        """Ground-station port by vehicle system id (:data:`ALL_VEHICLES`: shared)."""
        return {p.vehicle: p.gcs_address[1] for p in self._ports}

    def deliver(self, t_s: float, frame: bytes) -> None:
        port = self._ports[0] if not self.per_vehicle else self._by_vehicle.get(
            source_system(frame) or -1)
        if port is None:
            self.stats.unroutable += 1
            return
        try:
            port.sock.sendto(frame, port.gcs_address)
            self.stats.sent += 1
        except OSError:
            # Nobody listening yet (ECONNREFUSED on loopback) or buffer full: drop, count.
            self.stats.send_errors += 1

    def poll(self, t_s: float) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        for port in self._ports:
            self._poll_port(port, out)
        return out

    def _poll_port(self, port: _Port, out: list[tuple[int, bytes]]) -> None:
        """Take what waits on ``port``'s socket (at most a bounded number of datagrams)."""
        for _ in range(_MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = port.sock.recvfrom(_MAX_DATAGRAM)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                break
            if addr != port.gcs_address and not self.accept_any_source:
                self.stats.refused_source += 1
                continue
            self.stats.received += 1
            out.append((port.vehicle, data))

    def close(self) -> None:
        for port in self._ports:
            port.sock.close()
