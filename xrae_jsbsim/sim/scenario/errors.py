"""The one error of a scenario file or override: ``FILE: key.path: what is wrong``."""

from __future__ import annotations

from xrae_jsbsim.sim.scenario.schema import Context, SchemaError

__all__ = ["ScenarioError", "scenario_context"]


class ScenarioError(SchemaError):
    """A scenario file or override is wrong: ``FILE: key.path: what is wrong``.

    Attributes
    ----------
    source
        The file (``<dict>`` for a table, ``--set ...`` for an override).
    key_path
        Dotted path of the key (``""`` for the file as a whole).
    problem
        What is wrong, and what to do.
    """


def scenario_context(source: str) -> Context:
    """The :class:`~.schema.Context` whose problems are :class:`ScenarioError`."""
    return Context(source, ScenarioError)
