"""Cross-validation of the JSBSim plant against the native plant (and JSBSim's own tools).

Every check is a :class:`Figure`: a measured number beside its tolerance.

- **Trim.** The same routine (:func:`xrae_jsbsim.analysis.trim.trim`) on both models:
  alpha and elevator within 0.05 deg, throttle within 0.005; and the JSBSim
  result against JSBSim's own trimmer (``do_trim``, which puts the elevator
  into ``fcs/pitch-trim-cmd-norm``). At the paper's 30 m/s the identified
  trim elevator is zero, so the trims are also compared at
  :data:`OFF_DESIGN_AIRSPEED_MPS`, where it is not.
- **Linear models.** The same finite differences
  (:func:`xrae_jsbsim.analysis.linearize.linearize`) on both models, every entry
  within max(1 %, 0.005) longitudinally and max(2 %, 0.01) laterally; the
  JSBSim one against the paper's (3) (max(1 %, 0.005)) and against JSBSim's
  own ``FGLinearization`` (max(2 %, 0.01)) after the change of variables
  (Vt, alpha, theta, q) -> (u, w, q, theta) and (beta, phi, p, r) -> (v, phi, p, r).
  A figure is the worst entry's |difference| / tolerance (pass <= 1).
- **Open-loop responses.** Both plants from their trim, 30 s each, to an
  elevator doublet, the impulse on w and a step of vertical wind, sampled
  at :data:`SAMPLE_HZ`: the RMS difference of height and of airspeed must be
  at most 5 % of the native response's peak deviation from trim.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import jsbsim
import numpy as np

from controllers.paper import A_PAPER, B_PAPER
from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import FT
from xrae_jsbsim.analysis.linearize import (
    LATERAL_INPUTS,
    LATERAL_STATES,
    LONGITUDINAL_INPUTS,
    LONGITUDINAL_STATES,
    Linearization,
    LinearModel,
    linearize,
)
from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M, trim
from xrae_jsbsim.errors import TrimError, XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ, Plant

__all__ = [
    "DOUBLET_ELEVATOR_RAD",
    "IMPULSE_W_MPS",
    "INPUT_TIME_S",
    "OFF_DESIGN_AIRSPEED_MPS",
    "RESPONSE_CASES",
    "RESPONSE_DURATION_S",
    "RESPONSE_RMS_FRACTION",
    "SAMPLE_HZ",
    "WIND_STEP_DOWN_MPS",
    "CrosscheckReport",
    "Figure",
    "Response",
    "crosscheck",
    "entry_ratio",
    "jsbsim_linearization",
    "jsbsim_trimmer",
    "open_loop_response",
]

#: Open-loop inputs, all starting at INPUT_TIME_S [s] after trim.
RESPONSE_CASES: tuple[str, ...] = ("elevator-doublet", "w-impulse", "vertical-wind-step")
INPUT_TIME_S = 1.0
#: Doublet: +2 deg elevator (nose down) for 1 s, then -2 deg for 1 s [rad].
DOUBLET_ELEVATOR_RAD = math.radians(2.0)
DOUBLET_HALF_S = 1.0
#: Impulse on w [m/s] (the paper's disturbance).
IMPULSE_W_MPS = 1.0
#: Vertical wind step, positive down = sinking air [m/s].
WIND_STEP_DOWN_MPS = 1.0
RESPONSE_DURATION_S = 30.0
#: Sample (and control) rate of the responses [Hz]; must divide the physics rate.
SAMPLE_HZ = 20.0
#: RMS difference allowed, as a fraction of the native response's peak deviation.
RESPONSE_RMS_FRACTION = 0.05
#: A second trim speed at which the trim elevator is not zero [m/s].
OFF_DESIGN_AIRSPEED_MPS = 25.0

_TRIM_ANGLE_TOL_DEG = 0.05
_TRIM_THROTTLE_TOL = 0.005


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


@dataclass(frozen=True)
class Response:
    """Sampled open-loop response of both plants to one input.

    ``height_m`` and ``airspeed_mps`` map a plant name ("native", "jsbsim")
    to its samples at ``time_s`` [s]; heights [m], airspeeds [m/s].
    """

    case: str
    time_s: np.ndarray
    height_m: dict[str, np.ndarray]
    airspeed_mps: dict[str, np.ndarray]
    trim_height_m: float
    trim_airspeed_mps: float

    def peak_deviation(self, which: str, plant: str = "native") -> float:
        """Largest |deviation from trim| of ``which`` ("height" or "airspeed")."""
        series, trim_value = self._series(which)
        return float(np.max(np.abs(series[plant] - trim_value)))

    def rms_difference(self, which: str) -> float:
        """RMS of (JSBSim - native) over the samples."""
        series, _ = self._series(which)
        return float(np.sqrt(np.mean((series["jsbsim"] - series["native"]) ** 2)))

    def _series(self, which: str) -> tuple[dict[str, np.ndarray], float]:
        if which == "height":
            return self.height_m, self.trim_height_m
        if which == "airspeed":
            return self.airspeed_mps, self.trim_airspeed_mps
        raise XraeError(f"unknown response quantity {which!r}; use 'height' or 'airspeed'")


@dataclass(frozen=True)
class CrosscheckReport:
    """Every figure of the cross-validation, and the responses behind them."""

    figures: tuple[Figure, ...]
    responses: tuple[Response, ...]
    physics_hz: float

    @property
    def passed(self) -> bool:
        """Whether every figure passed."""
        return all(f.passed for f in self.figures)

    def figure(self, name: str) -> Figure:
        """The figure called ``name``."""
        for f in self.figures:
            if f.name == name:
                return f
        raise XraeError(f"no figure {name!r}")

    def as_dict(self) -> dict[str, object]:
        """The ``crosscheck --json`` document."""
        return {
            "physics_hz": self.physics_hz,
            "passed": self.passed,
            "figures": [f.as_dict() for f in self.figures],
            "responses": [
                {
                    "case": r.case,
                    "duration_s": float(r.time_s[-1]),
                    "samples": len(r.time_s),
                    "peak_height_deviation_m": r.peak_deviation("height"),
                    "peak_airspeed_deviation_mps": r.peak_deviation("airspeed"),
                    "rms_height_difference_m": r.rms_difference("height"),
                    "rms_airspeed_difference_mps": r.rms_difference("airspeed"),
                }
                for r in self.responses
            ],
        }

    def format_text(self) -> str:
        """The readable report: one line per figure."""
        width = max(len(f.name) for f in self.figures)
        lines = [f"JSBSim vs native cross-check at {self.physics_hz:g} Hz physics",
                 f"{'figure':<{width}}  {'value':>12}  {'tolerance':>10}  unit"]
        for f in self.figures:
            mark = "pass" if f.passed else "FAIL"
            lines.append(f"{f.name:<{width}}  {f.value:12.4g}  {f.tolerance:10.4g}  "
                         f"{f.unit:<10} {mark}")
        lines.append("all figures pass" if self.passed else
                     f"{sum(not f.passed for f in self.figures)} figure(s) FAIL")
        return "\n".join(lines)


def entry_ratio(ours: np.ndarray, reference: np.ndarray, rel: float, abs_tol: float) -> float:
    """Worst |ours - reference| / max(rel |reference|, abs_tol) over the entries."""
    ref = np.asarray(reference, dtype=float)
    tol = np.maximum(rel * np.abs(ref), abs_tol)
    return float(np.max(np.abs(np.asarray(ours, dtype=float) - ref) / tol))


# ----------------------------------------------------------------------- JSBSim's own tools
def _write_trim_state(model: JSBSimModel, op: OperatingPoint) -> None:
    ac = model.aircraft
    ac.write_ic(op.state)
    ac.write_controls(op.controls, force=True)
    ac.settle_ic()


def jsbsim_trimmer(model: JSBSimModel, airspeed_mps: float = DEFAULT_AIRSPEED_MPS,
                   height_m: float = DEFAULT_HEIGHT_M, mode: int = 1) -> tuple[float, float, float]:
    """Trim with JSBSim's own trimmer, ``do_trim(mode)``.

    ``mode`` 1 is JSBSim's full trim (all six accelerations, with alpha,
    throttle, pitch trim, beta, phi, aileron and rudder), 0 the longitudinal
    one. Both need the aircraft file's ``<alphalimits>`` wherever trim alpha
    is below -5 deg (JSBSim's default range is -5..20 deg).

    Returns
    -------
    alpha_rad, elevator_rad, throttle
        The elevator is ``fcs/elevator-pos-rad``: JSBSim's trimmer moves
        ``fcs/pitch-trim-cmd-norm``, not the elevator command.

    Raises
    ------
    TrimError
        JSBSim's trimmer did not converge.
    """
    fdm = model.fdm
    # Start from level flight at zero alpha, elevator and half throttle.
    _write_trim_state(model, OperatingPoint(airspeed_mps, height_m, 0.0, 0.0, 0.5, 0.0,
                                            model.name))
    try:
        fdm.do_trim(int(mode))
    except jsbsim.TrimFailureError as exc:
        raise TrimError(f"JSBSim's trimmer (mode {mode}) failed at {airspeed_mps:g} m/s, "
                        f"{height_m:g} m: {exc}") from exc
    return (float(fdm["aero/alpha-rad"]), float(fdm["fcs/elevator-pos-rad"]),
            float(fdm["fcs/throttle-cmd-norm"]))


def _jsbsim_matrices(model: JSBSimModel, op: OperatingPoint) -> tuple[
        np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
    _write_trim_state(model, op)
    fdm = model.fdm
    # FGLinearization re-initializes the FDM for each perturbation; with
    # integration suspended those initializations do not advance the state.
    fdm.suspend_integration()
    try:
        lin = jsbsim.FGLinearization(fdm)
        A, B = np.array(lin.system_matrix), np.array(lin.input_matrix)
        x_names, u_names = tuple(lin.x_names), tuple(lin.u_names)
    finally:
        fdm.resume_integration()
    return A, B, x_names, u_names


def jsbsim_linearization(model: JSBSimModel, op: OperatingPoint) -> tuple[LinearModel,
                                                                            LinearModel]:
    """JSBSim's own ``FGLinearization`` about ``op``, in the project's variables.

    JSBSim's states are Vt [ft/s], alpha, theta, q, beta, phi, p, psi, r, ...
    and its inputs normalized commands. With no wind, u = Vt cos(alpha),
    w = Vt sin(alpha) and (beta = 0 at trim) v = Vt beta to first order, so
    with S = d(u, w, q, theta)/d(Vt, alpha, theta, q): A = S A_J S^-1 and
    B = S B_J N, N the command-per-radian scaling.

    Returns
    -------
    longitudinal, lateral
        (u, w, q, theta; elevator, throttle) and (v, p, r, phi; aileron, rudder).
    """
    A_J, B_J, x_names, u_names = _jsbsim_matrices(model, op)
    xi = {n: i for i, n in enumerate(x_names)}
    ui = {n: i for i, n in enumerate(u_names)}
    vt = op.airspeed_mps
    a = op.alpha_rad
    lim = model.data

    # Longitudinal: JSBSim (Vt [m/s], alpha, theta, q) -> (u, w, q, theta).
    lon_j = [xi["Vt"], xi["Alpha"], xi["Theta"], xi["Q"]]
    unit = np.diag([FT, 1.0, 1.0, 1.0])  # Vt in m/s
    A_lon = unit @ A_J[np.ix_(lon_j, lon_j)] @ np.linalg.inv(unit)
    B_lon = unit @ B_J[np.ix_(lon_j, [ui["DeCmd"], ui["ThtlCmd"]])]
    B_lon = B_lon @ np.diag([1.0 / lim.elevator_max_rad, 1.0])
    S = np.array([
        [math.cos(a), -vt * math.sin(a), 0.0, 0.0],
        [math.sin(a), vt * math.cos(a), 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 0.0],
    ])
    lon = LinearModel(A=S @ A_lon @ np.linalg.inv(S), B=S @ B_lon,
                      states=LONGITUDINAL_STATES, inputs=LONGITUDINAL_INPUTS)

    # Lateral: JSBSim (beta, p, r, phi) -> (v, p, r, phi), v = Vt beta.
    lat_j = [xi["Beta"], xi["P"], xi["R"], xi["Phi"]]
    T = np.diag([vt, 1.0, 1.0, 1.0])
    B_lat = B_J[np.ix_(lat_j, [ui["DaCmd"], ui["DrCmd"]])]
    B_lat = B_lat @ np.diag([1.0 / lim.aileron_max_rad, 1.0 / lim.rudder_max_rad])
    lat = LinearModel(A=T @ A_J[np.ix_(lat_j, lat_j)] @ np.linalg.inv(T), B=T @ B_lat,
                      states=LATERAL_STATES, inputs=LATERAL_INPUTS)
    return lon, lat


# ------------------------------------------------------------------------- responses
def _inputs(case: str, op: OperatingPoint) -> Callable[[Plant, float], None]:
    if case == "elevator-doublet":
        def doublet(plant: Plant, t: float) -> None:
            u = op.controls.copy()
            if INPUT_TIME_S <= t < INPUT_TIME_S + DOUBLET_HALF_S:
                u[st.ELEVATOR] += DOUBLET_ELEVATOR_RAD
            elif INPUT_TIME_S + DOUBLET_HALF_S <= t < INPUT_TIME_S + 2 * DOUBLET_HALF_S:
                u[st.ELEVATOR] -= DOUBLET_ELEVATOR_RAD
            plant.set_controls(np.tile(u, (plant.n_aircraft, 1)))
        return doublet
    if case == "w-impulse":
        def impulse(plant: Plant, t: float) -> None:
            if math.isclose(t, INPUT_TIME_S, abs_tol=1e-9):
                plant.apply_w_impulse(0, IMPULSE_W_MPS)
        return impulse
    if case == "vertical-wind-step":
        def wind(plant: Plant, t: float) -> None:
            if math.isclose(t, INPUT_TIME_S, abs_tol=1e-9):
                plant.set_wind_ned(np.tile([0.0, 0.0, WIND_STEP_DOWN_MPS],
                                           (plant.n_aircraft, 1)))
        return wind
    raise XraeError(f"unknown response case {case!r}; use one of {', '.join(RESPONSE_CASES)}")


def open_loop_response(plant: Plant, op: OperatingPoint, case: str,
                       duration_s: float = RESPONSE_DURATION_S,
                       sample_hz: float = SAMPLE_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fly aircraft 0 of ``plant`` open loop from trim through one input.

    Inputs are applied at the sample ticks, before the physics steps of
    that tick.

    Returns
    -------
    time_s, height_m, airspeed_mps
        Samples at 0, 1/sample_hz, ..., duration_s.
    """
    ratio = plant.physics_hz / sample_hz
    if not (ratio >= 1 and math.isclose(ratio, round(ratio))):
        raise XraeError(f"sample rate {sample_hz:g} Hz must divide the physics rate "
                        f"{plant.physics_hz:g} Hz")
    steps = round(ratio)
    apply = _inputs(case, op)
    n = round(duration_s * sample_hz)
    t = np.arange(n + 1) / sample_hz
    h = np.empty(n + 1)
    v = np.empty(n + 1)
    for k, tk in enumerate(t):
        h[k] = plant.states()[0, st.HEIGHT]
        v[k] = plant.airspeeds_mps()[0]
        if k == n:
            break
        apply(plant, float(tk))
        plant.step(steps)
    return t, h, v


# ------------------------------------------------------------------------- the report
def _trim_figures(label: str, alpha: tuple[float, float], elevator: tuple[float, float],
                  throttle: tuple[float, float]) -> list[Figure]:
    return [
        Figure(f"trim {label}: |d alpha|", abs(math.degrees(alpha[0] - alpha[1])),
               _TRIM_ANGLE_TOL_DEG, "deg"),
        Figure(f"trim {label}: |d elevator|", abs(math.degrees(elevator[0] - elevator[1])),
               _TRIM_ANGLE_TOL_DEG, "deg"),
        Figure(f"trim {label}: |d throttle|", abs(throttle[0] - throttle[1]),
               _TRIM_THROTTLE_TOL, "1"),
    ]


def _linear_figures(lin_n: Linearization, lin_j: Linearization, own_lon: LinearModel,
                    own_lat: LinearModel) -> list[Figure]:
    paper = LinearModel(A=A_PAPER, B=B_PAPER, states=LONGITUDINAL_STATES,
                        inputs=LONGITUDINAL_INPUTS)
    # (model, what it is compared with, reference, relative and absolute tolerance)
    pairs = (
        ("lon", "native FD", lin_j.longitudinal, lin_n.longitudinal, 0.01, 0.005),
        ("lon", "paper (3)", lin_j.longitudinal, paper, 0.01, 0.005),
        ("lon", "FGLinearization", lin_j.longitudinal, own_lon, 0.02, 0.01),
        ("lat", "native FD", lin_j.lateral, lin_n.lateral, 0.02, 0.01),
        ("lat", "FGLinearization", lin_j.lateral, own_lat, 0.02, 0.01),
    )
    out = []
    for axis, against, ours, ref, rel, abs_tol in pairs:
        for matrix in ("A", "B"):
            value = entry_ratio(getattr(ours, matrix), getattr(ref, matrix), rel, abs_tol)
            out.append(Figure(f"{axis} {matrix}: JSBSim FD vs {against}, "
                              f"max({rel:.0%}, {abs_tol:g})", value, 1.0, "worst |diff|/tol"))
    return out


def _response_figures(r: Response) -> list[Figure]:
    out = []
    for which, unit in (("height", "m"), ("airspeed", "m/s")):
        peak = r.peak_deviation(which)
        out.append(Figure(f"{r.case}: RMS {which} difference / peak deviation "
                          f"({peak:.3g} {unit})",
                          r.rms_difference(which) / peak, RESPONSE_RMS_FRACTION, "fraction"))
    return out


def crosscheck(airspeed_mps: float = DEFAULT_AIRSPEED_MPS, height_m: float = DEFAULT_HEIGHT_M,
               physics_hz: float = DEFAULT_PHYSICS_HZ,
               duration_s: float = RESPONSE_DURATION_S,
               sample_hz: float = SAMPLE_HZ) -> CrosscheckReport:
    """Run every cross-check of the JSBSim plant against the native plant.

    Examples
    --------
    >>> report = crosscheck(duration_s=2.0)
    >>> report.passed
    True
    """
    native, js = NativeModel(), JSBSimModel()
    figures: list[Figure] = []
    ops: dict[str, OperatingPoint] = {}
    for speed in (airspeed_mps, OFF_DESIGN_AIRSPEED_MPS):
        op_n, op_j = trim(native, speed, height_m), trim(js, speed, height_m)
        if speed == airspeed_mps:
            ops = {"native": op_n, "jsbsim": op_j}
        label = f"{speed:g} m/s"
        figures += _trim_figures(f"{label} native vs JSBSim",
                                 (op_n.alpha_rad, op_j.alpha_rad),
                                 (op_n.elevator_rad, op_j.elevator_rad),
                                 (op_n.throttle, op_j.throttle))
        alpha, elevator, throttle = jsbsim_trimmer(js, speed, height_m)
        figures += _trim_figures(f"{label} JSBSim: ours vs do_trim",
                                 (op_j.alpha_rad, alpha), (op_j.elevator_rad, elevator),
                                 (op_j.throttle, throttle))

    lin_n = linearize(native, ops["native"])
    lin_j = linearize(js, ops["jsbsim"])
    own_lon, own_lat = jsbsim_linearization(js, ops["jsbsim"])
    figures += _linear_figures(lin_n, lin_j, own_lon, own_lat)

    responses = []
    for case in RESPONSE_CASES:
        heights, speeds = {}, {}
        t = np.empty(0)
        plants: dict[str, Plant] = {
            "native": NativePlant(ops["native"], 1, physics_hz),
            "jsbsim": JSBSimPlant(ops["jsbsim"], 1, physics_hz),
        }
        for name, plant in plants.items():
            t, heights[name], speeds[name] = open_loop_response(
                plant, ops[name], case, duration_s, sample_hz)
        r = Response(case=case, time_s=t, height_m=heights, airspeed_mps=speeds,
                     trim_height_m=height_m, trim_airspeed_mps=airspeed_mps)
        responses.append(r)
        figures += _response_figures(r)
    return CrosscheckReport(figures=tuple(figures), responses=tuple(responses),
                            physics_hz=float(physics_hz))
