"""The MAVLink 2 interface: vehicles, agent controllers, network, ground sides, loop.

docs/mavlink.md is the interface contract. Modules, one concept each:
:mod:`.protocol` (ids, units, channel mapping, counting endpoint),
:mod:`.codec` (pymavlink's packer and decoder without the per-frame overhead),
:mod:`.signing`, :mod:`.failsafe`, :mod:`.vehicle`, :mod:`.agent`,
:mod:`.network`, :mod:`.ground` (in-process and UDP ground stations),
:mod:`.loop` (the simulation loop, MAVLink and direct paths),
:mod:`.formation` (per-agent laws from a design and an operating point).
"""

from xrae_jsbsim.mavlink.agent import AgentController, AgentStats
from xrae_jsbsim.mavlink.failsafe import CommandWatchdog, FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundStation, TransportError, UdpGroundLink
from xrae_jsbsim.mavlink.loop import CONTROL_PATHS, LoopError, Records, Sample, SimulationLoop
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
    "CONTROL_PATHS",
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
    "LoopError",
    "Network",
    "NetworkError",
    "Records",
    "Sample",
    "SimulationLoop",
    "TransportError",
    "UdpGroundLink",
    "Vehicle",
    "VehicleSettings",
    "VehicleStats",
    "key_from_passphrase",
]
