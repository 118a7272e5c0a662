"""Ground-station sides of the GCS link: in-process, and UDP on loopback.

A *ground side* is anything attached to the network's ground-station node:
it is handed every frame the vehicles send to the GCS (:meth:`deliver`) and
asked at every control tick for frames to send to the vehicles
(:meth:`poll`). Frames from the ground are broadcast to every vehicle, which
filter on their target system and component, as on a shared radio channel.

- :class:`GroundStation`: a scripted in-process ground station (system 255,
  component 190). The simulation loop uses it for reference steps
  (COMMAND_LONG) and tests read what it received.
- :class:`UdpGroundLink`: one UDP socket on 127.0.0.1 that sends all vehicles'
  telemetry to ``127.0.0.1:<gcs_port>`` (where MAVProxy or QGroundControl
  listens) and hands back what the ground station sends to that socket.
  Datagrams from any other address are dropped and counted
  (``refused_source``) unless the link is built with ``accept_any_source``.
  A source address is no proof of identity (any local process may bind the
  ground-station port while the ground station is not running): signing is.
"""

from __future__ import annotations

import errno
import socket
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

__all__ = ["GroundSide", "GroundStation", "TransportError", "UdpGroundLink", "UdpStats"]

_M = mavlink2
_MAX_DATAGRAM = 65535
_MAX_DATAGRAMS_PER_POLL = 256  # bound on one poll, so a flood cannot stall the loop


class TransportError(XraeError):
    """A transport could not be set up (port in use, bad address)."""


class GroundSide(Protocol):
    """What the simulation loop needs from a ground-station attachment."""

    def deliver(self, t_s: float, frame: bytes) -> None:
        """Take one frame a vehicle sent to the GCS at simulation time ``t_s`` [s]."""
        ...

    def poll(self, t_s: float) -> list[bytes]:
        """Return frames to broadcast to the vehicles now."""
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

    def poll(self, t_s: float) -> list[bytes]:
        out, self._outbox = self._outbox, []
        return out

    def close(self) -> None:
        return None


@dataclass
class UdpStats(Counters):
    """Datagrams of a :class:`UdpGroundLink` [counts]."""

    sent: int = 0
    received: int = 0
    send_errors: int = 0
    refused_source: int = 0


class UdpGroundLink:
    """Vehicles' GCS link over UDP on loopback (see module docstring).

    Parameters
    ----------
    gcs_port
        Port on 127.0.0.1 the ground station listens on (MAVProxy ``--master=udpin:...``).
    bind_port
        Local port of the vehicles' socket; 0 picks a free one.
    accept_any_source
        Take datagrams from any address, not only from ``127.0.0.1:<gcs_port>``
        (e.g. a ground station that sends from another port than it listens on).
    """

    def __init__(
        self, gcs_port: int = 14550, bind_port: int = 0, accept_any_source: bool = False
    ) -> None:
        if not 0 < gcs_port < 65536:
            raise TransportError(f"--gcs-port must be 1..65535, got {gcs_port}")
        self.gcs_address = ("127.0.0.1", int(gcs_port))
        self.accept_any_source = bool(accept_any_source)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(("127.0.0.1", int(bind_port)))
        except OSError as exc:
            self.sock.close()
            raise TransportError(
                f"cannot bind UDP 127.0.0.1:{bind_port}: {exc.strerror}; choose another port"
            ) from None
        self.sock.setblocking(False)
        self.stats = UdpStats()

    @property
    def sent(self) -> int:
        """Datagrams sent to the ground station."""
        return self.stats.sent

    @property
    def received(self) -> int:
        """Datagrams taken from the ground station."""
        return self.stats.received

    @property
    def local_port(self) -> int:
        """Port the vehicles' socket is bound to."""
        return int(self.sock.getsockname()[1])

    def deliver(self, t_s: float, frame: bytes) -> None:
        try:
            self.sock.sendto(frame, self.gcs_address)
            self.stats.sent += 1
        except OSError:
            # Nobody listening yet (ECONNREFUSED on loopback) or buffer full: drop, count.
            self.stats.send_errors += 1

    def poll(self, t_s: float) -> list[bytes]:
        out: list[bytes] = []
        for _ in range(_MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = self.sock.recvfrom(_MAX_DATAGRAM)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                break
            if addr != self.gcs_address and not self.accept_any_source:
                self.stats.refused_source += 1
                continue
            self.stats.received += 1
            out.append(data)
        return out

    def close(self) -> None:
        self.sock.close()
