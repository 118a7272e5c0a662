"""The MAVLink 2 interface: vehicles, agent controllers, network, ground sides.

docs/mavlink.md is the interface contract. Modules, one concept each:
:mod:`.protocol` (ids, units, channel mapping, counting endpoint),
:mod:`.codec` (pymavlink's packer and decoder without the per-frame overhead),
:mod:`.signing`, :mod:`.failsafe`, :mod:`.vehicle`, :mod:`.messages` (its
ground-station messages), :mod:`.services` (what it answers), :mod:`.params`
(its parameter table), :mod:`.agent`, :mod:`.network`, :mod:`.ground`
(in-process and UDP ground stations), :mod:`.counters` (refusals by kind).
The protocol only: the simulation loop that drives these parts (and the
direct path that uses none of them) is :mod:`xrae_jsbsim.sim.loop`.
"""

from xrae_jsbsim.mavlink.agent import AgentController, AgentStats
from xrae_jsbsim.mavlink.counters import REJECTION_KINDS, rejections
from xrae_jsbsim.mavlink.failsafe import CommandWatchdog, FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundStation, TransportError, UdpGroundLink, UdpStats
from xrae_jsbsim.mavlink.network import Link, LinkKind, LinkStats, Network, NetworkError
from xrae_jsbsim.mavlink.params import Parameter, ParameterTable
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    GCS_COMPID,
    GCS_SYSID,
    VEHICLE_COMPID,
    ChannelMap,
    Endpoint,
)
from xrae_jsbsim.mavlink.services import GroundServices
from xrae_jsbsim.mavlink.signing import SigningError, key_from_file, key_from_passphrase
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings, VehicleStats

__all__ = [
    "AGENT_COMPID",
    "GCS_COMPID",
    "GCS_SYSID",
    "REJECTION_KINDS",
    "VEHICLE_COMPID",
    "AgentController",
    "AgentStats",
    "ChannelMap",
    "CommandWatchdog",
    "Endpoint",
    "FailsafeSettings",
    "GroundServices",
    "GroundStation",
    "Link",
    "LinkKind",
    "LinkStats",
    "Network",
    "NetworkError",
    "Parameter",
    "ParameterTable",
    "SigningError",
    "TransportError",
    "UdpGroundLink",
    "UdpStats",
    "Vehicle",
    "VehicleSettings",
    "VehicleStats",
    "key_from_file",
    "key_from_passphrase",
    "rejections",
]
