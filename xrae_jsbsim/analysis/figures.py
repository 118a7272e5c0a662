"""A checked figure: one measured number beside its tolerance.

The cross-checks (:mod:`~xrae_jsbsim.analysis.crosscheck`,
:mod:`~xrae_jsbsim.analysis.turbulence_check`) report their results as
:class:`Figure` rows; it lives here so that both import it and neither
imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Figure"]


@dataclass(frozen=True)
class Figure:
    """One measured number and its tolerance; passes when ``value <= tolerance``."""

    name: str
    value: float
    tolerance: float
    unit: str

    @property
    def passed(self) -> bool:
        """Whether the figure is within its tolerance."""
        return bool(self.value <= self.tolerance)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {"name": self.name, "value": self.value, "tolerance": self.tolerance,
                "unit": self.unit, "passed": self.passed}
