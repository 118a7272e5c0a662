"""Typed errors of :mod:`controllers`. Each message says what is wrong and what to do.

Every error this package raises on purpose derives from :class:`ControllersError`,
so a caller (the CLI, a scenario runner) can turn all of them into a one-line
message with a single ``except`` clause.
"""

from __future__ import annotations

__all__ = [
    "ControllersError",
    "DesignParameterError",
    "GraphError",
    "GraphSpecError",
    "IntegralSpecError",
    "LawError",
    "NotDetectableError",
    "NotStabilizableError",
    "WeightError",
]


class ControllersError(Exception):
    """Base class of every error :mod:`controllers` raises on purpose."""


class GraphError(ControllersError):
    """A communication graph is malformed (unknown agent, self-loop, missing link)."""


class GraphSpecError(GraphError):
    """A textual graph specification (``"ring:8"``) could not be parsed."""


class WeightError(ControllersError):
    """A weight matrix is not symmetric positive (semi)definite or has the wrong shape."""


class NotStabilizableError(ControllersError):
    """The pair (A, B) has an unstable mode that no input can move (PBH test)."""


class NotDetectableError(ControllersError):
    """The pair (Q, A) has an unstable mode the cost does not see (PBH test)."""


class DesignParameterError(ControllersError):
    """The distributed design's parameters (a, b of M = aI - bA(G)) are outside the theorem."""


class IntegralSpecError(ControllersError):
    """The integral-action specification (outputs, gamma, rho) is invalid."""


class LawError(ControllersError):
    """The per-agent control law got inconsistent input (time going back, wrong vector size)."""
