"""The parameter table of a vehicle and the MAVLink parameter protocol.

Answers, as the parameter microservice (mavlink.io/en/services/parameter.html)
says:

- PARAM_REQUEST_LIST: every parameter, one PARAM_VALUE each;
- PARAM_REQUEST_READ: ``param_index >= 0`` selects by index (the name is then
  ignored), ``-1`` by name; one PARAM_VALUE;
- PARAM_SET of a writable parameter with a finite value in its range: the
  value is set and PARAM_VALUE carries it; of a read-only parameter, or with
  a value out of range: PARAM_VALUE with the unchanged value (the ground
  station sees that the write did not take).

A name or index the vehicle does not have gets no answer (the spec's rule)
and is counted. Every parameter is ``MAV_PARAM_TYPE_REAL32``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from xrae_jsbsim.mavlink.protocol import mavlink2

__all__ = ["ParamAnswer", "Parameter", "ParameterTable"]

_M = mavlink2


@dataclass
class Parameter:
    """One parameter.

    Attributes
    ----------
    name
        MAVLink name (at most 16 characters).
    value
        Current value, in the unit its description gives.
    writable
        PARAM_SET may change it.
    low, high
        Range a PARAM_SET must respect (inclusive).
    description
        What it is, with its unit.
    whole
        PARAM_SET takes whole numbers only (an index).
    """

    name: str
    value: float
    writable: bool = False
    low: float = -math.inf
    high: float = math.inf
    description: str = ""
    whole: bool = False

    def __post_init__(self) -> None:
        if len(self.name) > 16:
            raise ValueError(f"MAVLink parameter names have at most 16 characters: {self.name}")


#: (what happened, index of the parameter to answer with, or None for no answer).
ParamAnswer = tuple[str, int | None]


class ParameterTable:
    """Parameters in a fixed order; ``on_set(name, value)`` applies an accepted write."""

    def __init__(
        self, params: list[Parameter], on_set: Callable[[str, float], None]
    ) -> None:
        self.params = params
        self._index = {p.name: k for k, p in enumerate(params)}
        self._on_set = on_set

    def __len__(self) -> int:
        return len(self.params)

    def get(self, name: str) -> Parameter:
        """The parameter named ``name`` (KeyError if none)."""
        return self.params[self._index[name]]

    def update(self, name: str, value: float) -> None:
        """Mirror a value the vehicle changed itself (e.g. a reference set by a command)."""
        self.get(name).value = float(value)

    def read(self, name: str, index: int) -> ParamAnswer:
        """PARAM_REQUEST_READ: by ``index`` when >= 0, else by ``name``."""
        if index >= 0:
            return ("read", index) if index < len(self.params) else ("unknown", None)
        k = self._index.get(name)
        return ("read", k) if k is not None else ("unknown", None)

    def set(self, name: str, value: float) -> ParamAnswer:
        """PARAM_SET: returns ("set" | "read_only" | "bad_value" | "unknown", index)."""
        k = self._index.get(name)
        if k is None:
            return "unknown", None
        p = self.params[k]
        if not p.writable:
            return "read_only", k
        if not (math.isfinite(value) and p.low <= value <= p.high
                and (not p.whole or float(value).is_integer())):
            return "bad_value", k
        self._on_set(p.name, float(value))
        p.value = float(value)
        return "set", k

    def message(self, k: int) -> mavlink2.MAVLink_param_value_message:
        """PARAM_VALUE of parameter ``k``."""
        p = self.params[k]
        return _M.MAVLink_param_value_message(
            p.name.encode("ascii"), p.value, _M.MAV_PARAM_TYPE_REAL32, len(self.params), k
        )
