"""The flight envelope the models hold in: a state outside it is a diverged run.

:func:`check_envelope` looks at every aircraft's state once per control
tick (the loop calls it before the vehicles sample the plant). The first
aircraft outside the envelope ends the run: its :class:`Divergence` says
which aircraft, when and why, and the runner turns it into the run's
outcome (``"diverged: ..."``) instead of letting a NaN reach the MAVLink
encoders or the metrics.

The bounds, and why:

- every state finite;
- \\|alpha\\| <= :data:`ALPHA_MAX_RAD` and \\|beta\\| <= :data:`BETA_MAX_RAD`: the
  aerodynamic model (aircraft/xrae1/xrae1.xml, the native model, model (3))
  is linear in alpha and beta with the lift clipped at CL_max (alpha about
  +7 deg) and CL_min (about -18 deg); it says nothing meaningful far past
  the stall, and 0.5 rad (28.6 deg) is well past it either way. The angles
  are the plant's own, relative to the air (``plant.aero_angles_rad()``), or,
  for a plant without wind (the linear one), from the body velocity;
- true airspeed within [:data:`AIRSPEED_MIN_MPS`, :data:`AIRSPEED_MAX_MPS`]:
  a third of the X-RAE1's stall speed (about 15 m/s) to over three times
  its 30 m/s cruise;
- height above the ground: the plant's ``terrain_height_m`` (default
  :data:`HEIGHT_MIN_M`); an aircraft a plant holds on the terrain
  (``plant.crashed()``) has flown into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from xrae_jsbsim import states as st

__all__ = [
    "AIRSPEED_MAX_MPS",
    "AIRSPEED_MIN_MPS",
    "ALPHA_MAX_RAD",
    "BETA_MAX_RAD",
    "HEIGHT_MIN_M",
    "Divergence",
    "check_envelope",
]

#: Largest |angle of attack| of the aerodynamic model's range [rad] (module docstring).
ALPHA_MAX_RAD = 0.5
#: Largest |sideslip| of the aerodynamic model's range [rad].
BETA_MAX_RAD = 0.5
#: Slowest sane true airspeed [m/s].
AIRSPEED_MIN_MPS = 5.0
#: Fastest sane true airspeed [m/s].
AIRSPEED_MAX_MPS = 100.0
#: Ground [m]: a height below it has flown into the ground.
HEIGHT_MIN_M = 0.0


@dataclass(frozen=True)
class Divergence:
    """Why and when an aircraft left the envelope.

    Attributes
    ----------
    agent_id
        The aircraft (1..N).
    t_s
        Time of the control tick that found it [s].
    reason
        What was out of range, with the value, e.g. ``"alpha 0.93 rad beyond +-0.5 rad"``.
    """

    agent_id: int
    t_s: float
    reason: str

    @property
    def outcome(self) -> str:
        """``"diverged: <reason> at t=<t> s"`` (the aircraft's outcome in the summary)."""
        return f"diverged: {self.reason} at t={self.t_s:.3f} s"


def _angles(states: np.ndarray) -> np.ndarray:
    """Alpha and beta (N, 2) [rad] from the body velocity over ground (no wind known)."""
    u, v, w = states[:, st.U], states[:, st.V], states[:, st.W]
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = np.sqrt(u * u + v * v + w * w)
        beta = np.arcsin(np.clip(np.where(speed > 0, v / speed, 0.0), -1.0, 1.0))
    return np.column_stack([np.arctan2(w, u), beta])


def _reason(x: np.ndarray, airspeed_mps: float, angles: np.ndarray, ground_m: float
            ) -> str | None:
    if not (np.all(np.isfinite(x)) and math.isfinite(airspeed_mps)):
        bad = [n for n, v in zip(st.STATE_NAMES, x.tolist(), strict=True)
               if not math.isfinite(v)]
        return f"non-finite state ({', '.join(bad) or 'airspeed'})"
    alpha, beta = float(angles[0]), float(angles[1])
    if not abs(alpha) <= ALPHA_MAX_RAD:
        return f"alpha {alpha:.3g} rad beyond +-{ALPHA_MAX_RAD:g} rad"
    if not abs(beta) <= BETA_MAX_RAD:
        return f"sideslip {beta:.3g} rad beyond +-{BETA_MAX_RAD:g} rad"
    if not AIRSPEED_MIN_MPS <= airspeed_mps <= AIRSPEED_MAX_MPS:
        return (f"airspeed {airspeed_mps:.3g} m/s outside {AIRSPEED_MIN_MPS:g}.."
                f"{AIRSPEED_MAX_MPS:g} m/s")
    height = float(x[st.HEIGHT])
    if height < ground_m:
        return f"height {height:.3g} m below the ground ({ground_m:g} m)"
    return None


def check_envelope(t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                   ground_m: float = HEIGHT_MIN_M, angles_rad: np.ndarray | None = None
                   ) -> Divergence | None:
    """The first aircraft of ``states`` (N, 12) outside the envelope at ``t_s``, or None.

    ``ground_m``: height of the terrain [m] (the plant's, default :data:`HEIGHT_MIN_M`);
    ``angles_rad``: alpha and beta (N, 2) [rad] relative to the air when the plant
    knows them (its wind), else they are taken from the body velocity over ground.

    >>> x = np.zeros((1, 12)); x[0, st.U] = 30.0; x[0, st.HEIGHT] = 100.0
    >>> check_envelope(0.0, x, np.array([30.0])) is None
    True
    >>> x[0, st.W] = float("nan")
    >>> check_envelope(1.5, x, np.array([30.0])).outcome
    'diverged: non-finite state (w) at t=1.500 s'
    """
    ang = _angles(states) if angles_rad is None else np.asarray(angles_rad, dtype=float)
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(states).all(axis=1) & np.isfinite(airspeeds_mps)
              & (np.abs(ang[:, 0]) <= ALPHA_MAX_RAD) & (np.abs(ang[:, 1]) <= BETA_MAX_RAD)
              & (airspeeds_mps >= AIRSPEED_MIN_MPS) & (airspeeds_mps <= AIRSPEED_MAX_MPS)
              & (states[:, st.HEIGHT] >= ground_m))
    if ok.all():
        return None
    i = int(np.argmin(ok))
    why = (_reason(states[i], float(airspeeds_mps[i]), ang[i], ground_m)
           or "state outside the envelope")
    return Divergence(i + 1, float(t_s), why)
