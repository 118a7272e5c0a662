"""Command freshness and the command-loss failsafe of a vehicle.

A command carries the timestamp of the state it was computed from. The
vehicle accepts it when that stamp is at most ``staleness_s`` older than the
vehicle's clock, not newer than the vehicle's clock plus ``future_tolerance_s``
(a stamp from the future is never adopted: it would make every genuine
command after it "out of order") and not older than the command it already
holds. With no
accepted command for longer than ``timeout_s`` the vehicle holds its trim
controls until commands return. Times are simulation time [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

__all__ = ["CommandWatchdog", "FailsafeSettings", "Verdict"]


@dataclass(frozen=True)
class FailsafeSettings:
    """Freshness limits of commands.

    Attributes
    ----------
    staleness_s
        Oldest state stamp a command may carry, relative to the vehicle's clock [s].
    timeout_s
        Time without an accepted command after which the vehicle holds trim [s].
    future_tolerance_s
        Newest state stamp a command may carry beyond the vehicle's clock [s]
        (a command is computed from a state the vehicle sent, so its stamp is
        never later; the tolerance only absorbs rounding to whole microseconds).
    """

    staleness_s: float = 0.2
    timeout_s: float = 0.5
    future_tolerance_s: float = 0.001

    def __post_init__(self) -> None:
        if not (self.staleness_s > 0.0 and self.timeout_s > 0.0
                and self.future_tolerance_s >= 0.0):
            raise ValueError(
                f"staleness_s and timeout_s must be positive and future_tolerance_s >= 0, "
                f"got {self.staleness_s}, {self.timeout_s}, {self.future_tolerance_s}"
            )


class Verdict(Enum):
    """What the watchdog decided about a command."""

    ACCEPTED = "accepted"
    STALE = "stale"
    FUTURE = "future"
    OUT_OF_ORDER = "out_of_order"


class CommandWatchdog:
    """Decides whether commands are fresh and whether the failsafe is active.

    Examples
    --------
    >>> dog = CommandWatchdog(FailsafeSettings(staleness_s=0.1, timeout_s=0.5))
    >>> dog.offer(stamp_s=1.0, now_s=1.02).value
    'accepted'
    >>> dog.offer(stamp_s=0.8, now_s=1.04).value
    'stale'
    >>> dog.offer(stamp_s=1e9, now_s=1.04).value
    'future'
    >>> dog.update(now_s=1.4), dog.update(now_s=1.6)
    (None, True)
    """

    def __init__(self, settings: FailsafeSettings) -> None:
        self.settings = settings
        self.last_stamp_s = -math.inf
        self.last_accept_s = 0.0  # the vehicle starts at trim; the timeout runs from t = 0
        self.active = False
        self.activations = 0

    def offer(self, stamp_s: float, now_s: float) -> Verdict:
        """Judge a command computed from the state at ``stamp_s``, received at ``now_s``."""
        if stamp_s - now_s > self.settings.future_tolerance_s:
            return Verdict.FUTURE
        if not now_s - stamp_s <= self.settings.staleness_s:  # also rejects NaN stamps
            return Verdict.STALE
        if stamp_s < self.last_stamp_s:
            return Verdict.OUT_OF_ORDER
        self.last_stamp_s = stamp_s
        self.last_accept_s = now_s
        return Verdict.ACCEPTED

    def update(self, now_s: float) -> bool | None:
        """Advance to ``now_s``; return True on entering failsafe, False on leaving, else None."""
        expired = now_s - self.last_accept_s > self.settings.timeout_s + 1e-9
        if expired and not self.active:
            self.active = True
            self.activations += 1
            return True
        if not expired and self.active:
            self.active = False
            return False
        return None
