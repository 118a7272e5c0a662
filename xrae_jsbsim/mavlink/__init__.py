"""The MAVLink 2 interface: vehicles, agent controllers, network, ground sides.

docs/mavlink.md is the interface contract. Modules, one concept each:
:mod:`.protocol` (ids, units, channel mapping, counting endpoint),
:mod:`.codec` (pymavlink's packer and decoder without the per-frame overhead),
:mod:`.signing`, :mod:`.failsafe`, :mod:`.vehicle`, :mod:`.agent`,
:mod:`.network`, :mod:`.ground` (in-process and UDP ground stations).
The protocol only: the simulation loop that drives these parts (and the
direct path that uses none of them) is :mod:`xrae_jsbsim.sim.loop`.
"""

from xrae_jsbsim.mavlink.agent import AgentController, AgentStats
from xrae_jsbsim.mavlink.failsafe import CommandWatchdog, FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundStation, TransportError, UdpGroundLink
from xrae_jsbsim.mavlink.network import Link, LinkKind, LinkStats, Network, NetworkError
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    GCS_COMPID,
    GCS_SYSID,
    VEHICLE_COMPID,
    ChannelMap,
    Endpoint,
)
from xrae_jsbsim.mavlink.signing import key_from_passphrase
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings, VehicleStats

__all__ = [
    "AGENT_COMPID",
    "GCS_COMPID",
    "GCS_SYSID",
    "VEHICLE_COMPID",
    "AgentController",
    "AgentStats",
    "ChannelMap",
    "CommandWatchdog",
    "Endpoint",
    "FailsafeSettings",
    "GroundStation",
    "Link",
    "LinkKind",
    "LinkStats",
    "Network",
    "NetworkError",
    "TransportError",
    "UdpGroundLink",
    "Vehicle",
    "VehicleSettings",
    "VehicleStats",
    "key_from_passphrase",
]
