"""The formation commands a vehicle takes from ground stations, and the slot it sends its agent.

A vehicle of a formation flown in a moving frame
(:mod:`xrae_jsbsim.formation_frame`) answers, besides its own services
(:mod:`.services`):

- MAV_CMD_CONDITION_YAW (115): the formation's heading. param1 target course
  [deg from north, 0..360, or a change of course with param4 = 1], param2 turn
  rate [deg/s] (0: the bank limit's), param3 direction (-1 left, 0 shortest, 1
  right), param4 0 absolute / 1 relative. Anything else, or a non-finite value:
  MAV_RESULT_DENIED;
- MAV_CMD_DO_CHANGE_SPEED and MAV_CMD_DO_CHANGE_ALTITUDE: the formation's
  airspeed and height (within the vehicle's ranges), besides its own references;
- PARAM_SET of ``XRAE_FORM_SHAPE`` (an index into
  :data:`~xrae_jsbsim.vehicle_limits.FORMATION_SHAPES`, a whole number; -1 while the
  slots are explicit, which cannot be set), ``XRAE_FORM_SPACE`` (the shape's
  spacing [m]; read-only while the slots are explicit) and ``XRAE_FORM_BANK``
  (the bank limit of the next turns [deg]); PARAM_VALUE answers, and a value out of
  range or not whole is refused (the unchanged value) and counted.

Every accepted command becomes a :class:`~xrae_jsbsim.formation_frame.FrameCommand`
in :attr:`FormationService.commands`; the control path takes them each tick into the
run's one frame (:mod:`xrae_jsbsim.sim.mavlink_path`), which hands each vehicle its
agent's slot of that tick to send (:func:`slot_payload`, DEBUG_FLOAT_ARRAY ``XRAE_SLOT``).
"""

from __future__ import annotations

import math
import struct

from controllers.interface import SlotReference
from xrae_jsbsim.formation_frame import FrameCommand
from xrae_jsbsim.mavlink.params import Parameter
from xrae_jsbsim.mavlink.protocol import SLOT_SIZE, SLOT_VECTOR_NAME, mavlink2
from xrae_jsbsim.vehicle_limits import (
    BANK_LIMIT_RANGE_DEG,
    FORMATION_SHAPES,
    SPACING_RANGE_M,
)

__all__ = ["FORMATION_PARAMS", "FormationService", "slot_from_values", "slot_payload"]

_M = mavlink2
#: The formation's parameters, in the order they follow the vehicle's own.
FORMATION_PARAMS: tuple[str, ...] = ("XRAE_FORM_SHAPE", "XRAE_FORM_SPACE", "XRAE_FORM_BANK")
#: DEBUG_FLOAT_ARRAY in wire order: time_usec, array_id, name[10], the slot's 12 floats.
_SLOT = struct.Struct(f"<QH10s{SLOT_SIZE}f")
_SLOT_NAME = SLOT_VECTOR_NAME.encode("ascii")


def slot_payload(t_s: float, slot: SlotReference) -> bytes:
    """The DEBUG_FLOAT_ARRAY payload of ``slot`` at ``t_s`` [s]: ``XRAE_SLOT``, array_id
    :data:`~.protocol.SLOT_SIZE`, the slot's fields in :class:`SlotReference` order (SI)."""
    return _SLOT.pack(round(t_s * 1e6), SLOT_SIZE, _SLOT_NAME, slot.north_m, slot.east_m,
                      slot.height_m, slot.velocity_north_mps, slot.velocity_east_mps,
                      slot.course_rad, slot.turn_rate_rps, slot.airspeed_mps, slot.bank_rad,
                      slot.along_m, slot.cross_m, slot.up_m)


def slot_from_values(values: tuple[float, ...]) -> SlotReference | None:
    """The slot of the 12 values of an ``XRAE_SLOT`` frame (float32); None if one is not
    finite."""
    if len(values) < SLOT_SIZE or not math.isfinite(sum(values[:SLOT_SIZE])):
        return None
    return SlotReference(*(float(v) for v in values[:SLOT_SIZE]))


class FormationService:
    """The formation commands of one vehicle (module docstring).

    Parameters
    ----------
    shape
        The named shape flown at the start, or None (explicit slots).
    spacing_m
        Its spacing [m].
    bank_limit_deg
        The bank limit of the turns [deg].
    """

    def __init__(self, shape: str | None, spacing_m: float, bank_limit_deg: float) -> None:
        self._shape_index = -1 if shape is None else FORMATION_SHAPES.index(shape)
        self._spacing_m = float(spacing_m)
        self._bank_deg = float(bank_limit_deg)
        #: Accepted commands not yet taken by the control path, oldest first.
        self.commands: list[FrameCommand] = []

    def parameters(self) -> list[Parameter]:
        """XRAE_FORM_SHAPE, XRAE_FORM_SPACE, XRAE_FORM_BANK (:data:`FORMATION_PARAMS`)."""
        explicit = self._shape_index < 0
        return [
            Parameter("XRAE_FORM_SHAPE", float(self._shape_index), True, 0.0,
                      float(len(FORMATION_SHAPES) - 1),
                      "formation shape: index into " + ", ".join(FORMATION_SHAPES)
                      + " (-1: explicit slots)", whole=True),
            Parameter("XRAE_FORM_SPACE", self._spacing_m, not explicit, *SPACING_RANGE_M,
                      "formation spacing of the shape [m]"),
            Parameter("XRAE_FORM_BANK", self._bank_deg, True, *BANK_LIMIT_RANGE_DEG,
                      "bank limit of the formation's turns [deg]"),
        ]

    def on_param_set(self, name: str, value: float) -> None:
        """Take an accepted PARAM_SET of a formation parameter (:data:`FORMATION_PARAMS`)."""
        if name == "XRAE_FORM_SHAPE":
            self._shape_index = int(value)
            self.commands.append(FrameCommand(shape=FORMATION_SHAPES[self._shape_index]))
        elif name == "XRAE_FORM_SPACE":
            self._spacing_m = float(value)
            self.commands.append(FrameCommand(spacing_m=float(value)))
        elif name == "XRAE_FORM_BANK":
            self._bank_deg = float(value)
            self.commands.append(FrameCommand(bank_limit_rad=math.radians(value)))

    def condition_yaw(self, target_deg: float, rate_dps: float, direction: float,
                      relative: float) -> int:
        """MAV_CMD_CONDITION_YAW (module docstring); the MAV_RESULT."""
        if not (math.isfinite(target_deg) and math.isfinite(rate_dps)):
            return _M.MAV_RESULT_DENIED
        if (direction not in (-1.0, 0.0, 1.0) or relative not in (0.0, 1.0)
                or rate_dps < 0.0 or abs(target_deg) > 360.0
                or (relative == 0.0 and target_deg < 0.0)):
            return _M.MAV_RESULT_DENIED
        self.commands.append(FrameCommand(
            heading_rad=math.radians(target_deg), direction=int(direction),
            relative=relative == 1.0, rate_rps=math.radians(rate_dps)))
        return _M.MAV_RESULT_ACCEPTED

    def airspeed(self, airspeed_mps: float) -> None:
        """An accepted DO_CHANGE_SPEED: the formation's airspeed [m/s]."""
        self.commands.append(FrameCommand(airspeed_mps=float(airspeed_mps)))

    def height(self, height_m: float) -> None:
        """An accepted DO_CHANGE_ALTITUDE: the formation's height [m]."""
        self.commands.append(FrameCommand(height_m=float(height_m)))

    def take(self) -> list[FrameCommand]:
        """The accepted commands since the last call, oldest first (and forget them)."""
        out, self.commands = self.commands, []
        return out
