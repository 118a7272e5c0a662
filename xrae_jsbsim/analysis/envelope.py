"""Both plants over the flight envelope: trim, JSBSim's trimmer, linear models, wings-level loop.

At every point of :data:`ENVELOPE_SPEEDS_MPS` x :data:`ENVELOPE_HEIGHTS_M`
where our trim (:func:`~xrae_jsbsim.analysis.trim.trim`) exists on the
native model, :func:`envelope_points` measures

- native vs JSBSim trim (alpha, elevator [deg], throttle), same routine;
- JSBSim: our trim vs its own full trimmer ``do_trim(1)``;
- JSBSim vs native finite-difference linear models, longitudinal and
  lateral (worst entry / max(rel, abs) as :func:`entry_ratio`);
- the wings-level loop designed on each plant's own linearization for its
  own loop (:func:`~xrae_jsbsim.analysis.lateral_design.loop_timing`,
  ideal actuators): sampled-data spectral radius.

A point without trim is recorded with the reason (the trim error's message).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from xrae_jsbsim.analysis.jsbsim_tools import jsbsim_trimmer
from xrae_jsbsim.analysis.lateral_design import design, loop_timing
from xrae_jsbsim.analysis.linearize import linearize
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import TrimError
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel
from xrae_jsbsim.plants.native_model import NativeModel

__all__ = [
    "ENVELOPE_HEIGHTS_M",
    "ENVELOPE_SPEEDS_MPS",
    "EnvelopePoint",
    "entry_ratio",
    "envelope_points",
]

#: Airspeeds [m/s] and heights [m] of the envelope.
ENVELOPE_SPEEDS_MPS: tuple[float, ...] = (18.0, 20.0, 25.0, 30.0, 35.0)
ENVELOPE_HEIGHTS_M: tuple[float, ...] = (0.0, 300.0, 1000.0, 3000.0)


def entry_ratio(ours: np.ndarray, reference: np.ndarray, rel: float, abs_tol: float) -> float:
    """Worst |ours - reference| / max(rel |reference|, abs_tol) over the entries."""
    ref = np.asarray(reference, dtype=float)
    tol = np.maximum(rel * np.abs(ref), abs_tol)
    return float(np.max(np.abs(np.asarray(ours, dtype=float) - ref) / tol))


@dataclass(frozen=True)
class EnvelopePoint:
    """What :func:`envelope_points` measured at one airspeed [m/s] and height [m].

    ``values`` maps a figure name to its number (``None`` when there is no
    trim, then ``no_trim`` says why): trim differences in deg and throttle,
    linear-model entry ratios, spectral radii.
    """

    airspeed_mps: float
    height_m: float
    values: dict[str, float] = field(default_factory=dict)
    no_trim: str = ""

    @property
    def label(self) -> str:
        """``"30 m/s, 300 m"``."""
        return f"{self.airspeed_mps:g} m/s, {self.height_m:g} m"


def _trim_values(prefix: str, a: tuple[float, float, float],
                 b: tuple[float, float, float]) -> dict[str, float]:
    return {f"{prefix} |d alpha| [deg]": abs(math.degrees(a[0] - b[0])),
            f"{prefix} |d elevator| [deg]": abs(math.degrees(a[1] - b[1])),
            f"{prefix} |d throttle|": abs(a[2] - b[2])}


def _point(native: NativeModel, js: JSBSimModel, v: float, h: float) -> EnvelopePoint:
    try:
        op_n = trim(native, v, h)
        op_j = trim(js, v, h)
    except TrimError as exc:
        return EnvelopePoint(v, h, no_trim=str(exc))
    values = _trim_values("trim native vs JSBSim:",
                          (op_n.alpha_rad, op_n.elevator_rad, op_n.throttle),
                          (op_j.alpha_rad, op_j.elevator_rad, op_j.throttle))
    values.update(_trim_values("JSBSim ours vs do_trim(1):",
                               (op_j.alpha_rad, op_j.elevator_rad, op_j.throttle),
                               jsbsim_trimmer(js, v, h, mode=1)))
    lin_n, lin_j = linearize(native, op_n), linearize(js, op_j)
    for axis, rel, abs_tol in (("longitudinal", 0.01, 0.005), ("lateral", 0.02, 0.01)):
        for matrix in ("A", "B"):
            values[f"{axis} {matrix} JSBSim vs native FD"] = entry_ratio(
                getattr(getattr(lin_j, axis), matrix), getattr(getattr(lin_n, axis), matrix),
                rel, abs_tol)
    for name, lin in (("native", lin_n), ("jsbsim", lin_j)):
        reg = design(lin.lateral, loop_timing(name))
        values[f"wings-level spectral radius ({name})"] = reg.spectral_radius
    return EnvelopePoint(v, h, values)


def envelope_points(speeds_mps: tuple[float, ...] = ENVELOPE_SPEEDS_MPS,
                    heights_m: tuple[float, ...] = ENVELOPE_HEIGHTS_M) -> list[EnvelopePoint]:
    """Measure every point of ``speeds_mps`` x ``heights_m`` (module docstring)."""
    native, js = NativeModel(), JSBSimModel()
    return [_point(native, js, float(v), float(h)) for h in heights_m for v in speeds_mps]
