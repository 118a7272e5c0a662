"""Base of the endpoints' counter bags (signing, parsing, vehicle, agent)."""

from __future__ import annotations

__all__ = ["Counters"]


class Counters:
    """Mixin of the ``@dataclass`` counter bags: every field is an int count."""

    def as_dict(self) -> dict[str, int]:
        """Counters by name (JSON-ready)."""
        return dict(self.__dict__)
