"""What a vehicle accepts in flight, and how vehicles are addressed: the numbers only.

Two layers read these: :mod:`xrae_jsbsim.mavlink` and :mod:`xrae_jsbsim.sim.external`
(the vehicles enforce the ranges, the ground station takes its system id,
external agents listen on their ports) and the scenario layer
(:mod:`xrae_jsbsim.sim.scenario` checks a scenario's reference steps and
formation size against them when the file is loaded). They live on the
ground floor so that checking a scenario file needs neither pymavlink nor
the MAVLink package: importing the scenario layer stays cheap, and the
command line answers at once (``xrae-jsbsim --version``, a bad scenario's
one-line error).

>>> HEIGHT_RANGE_M, AIRSPEED_RANGE_MPS, GCS_SYSID, AGENT_PORT_BASE
((10.0, 3000.0), (18.0, 45.0), 255, 14600)
"""

from __future__ import annotations

__all__ = ["AGENT_PORT_BASE", "AIRSPEED_RANGE_MPS", "BANK_LIMIT_RANGE_DEG", "FORMATION_SHAPES",
           "GCS_SYSID", "HEIGHT_RANGE_M", "SPACING_RANGE_M"]

#: Heights DO_CHANGE_ALTITUDE accepts by default (MSL) [m]; scenarios are checked against it.
HEIGHT_RANGE_M: tuple[float, float] = (10.0, 3000.0)
#: Airspeeds DO_CHANGE_SPEED accepts by default [m/s]; scenarios are checked against it.
AIRSPEED_RANGE_MPS: tuple[float, float] = (18.0, 45.0)
#: System id of the ground station; vehicles take 1..254 (system ids are 8-bit).
GCS_SYSID: int = 255
#: External agents: vehicle i's agent listens on UDP port AGENT_PORT_BASE + i unless told
#: otherwise (``xrae-jsbsim run --agents external --agent-port-base N``).
AGENT_PORT_BASE: int = 14600
#: The formation's named shapes (:mod:`xrae_jsbsim.formation_frame`), in the order the
#: vehicles' XRAE_FORM_SHAPE parameter indexes them (0 = line_abreast).
FORMATION_SHAPES: tuple[str, ...] = ("line_abreast", "column", "echelon_left",
                                     "echelon_right", "v", "box", "diamond")
#: Spacings of a named shape the vehicles' XRAE_FORM_SPACE accepts [m].
SPACING_RANGE_M: tuple[float, float] = (0.0, 1000.0)
#: Bank limits of a formation turn a scenario may set [deg].
BANK_LIMIT_RANGE_DEG: tuple[float, float] = (1.0, 60.0)
