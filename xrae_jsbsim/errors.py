"""Typed errors. Each message says what went wrong and what to do about it."""

from __future__ import annotations

__all__ = [
    "AircraftDataError",
    "JSBSimLoadError",
    "TrimError",
    "XraeError",
]


class XraeError(Exception):
    """Base class of every error this package raises on purpose."""


class AircraftDataError(XraeError):
    """The aircraft definition is missing, malformed or inconsistent."""


class JSBSimLoadError(XraeError):
    """JSBSim could not load the aircraft (``load_model`` returned False)."""


class TrimError(XraeError):
    """No trim exists at the requested condition; the message names the limit hit."""
