"""The linear longitudinal plant: N aircraft flying model (3) about a trim point.

Each aircraft's longitudinal deviation ``x = [u, w, q, theta]`` from the
operating point obeys ``x_dot = A x_air + B (c - c0)``, where ``x_air`` is
``x`` with the wind's body components removed from ``u`` and ``w`` (the
aerodynamic columns of ``A`` act on the air-relative velocity), ``c`` are the
applied (saturated) controls and ``c0`` the trim controls. Height and north
position come from the linearized kinematics about level flight at pitch
``theta0`` (= alpha0):

    h_dot = sin(theta0) u - cos(theta0) w + V0 theta
    n_dot = V0 + cos(theta0) u + sin(theta0) w

(the theta term of ``n_dot`` vanishes at level trim).

With ``actuators="realistic"`` the elevator and throttle reach the aircraft
through the aircraft file's first-order servo and motor lags, as in
:mod:`xrae_jsbsim.analysis.actuated` (model (3) with its actuator states):
``B`` acts on the positions ``delta``, and ``delta_dot = w (c - c0 - delta)``
with ``w`` the lags of :class:`~xrae_jsbsim.aircraft_data.ActuatorData`
(elevator 30 1/s, motor 10 1/s). The rate limit of the nonlinear plants'
servos is left out (it is not linear; it binds only for elevator steps past
``rate / w``, 10 deg). With ``"ideal"`` (the paper's model) the commands act at once.

Inputs are held between physics steps, so the six states (eight with the
actuators) are advanced exactly with the zero-order-hold transition matrix
``expm`` of the augmented system; the step costs one small matrix product
for all aircraft together. Lateral states
(east, v, p, r, phi, psi) stay at zero, unless the plant is given a lateral
model (``lateral_model``, for a formation in three dimensions): then it also
flies v, p, r, phi linearly and the heading and horizontal position by the
kinematics (:mod:`xrae_jsbsim.plants.linear_lateral`); the longitudinal
part is the same computation either way. Full states are reported as
``trim + deviation`` in the layout of :mod:`xrae_jsbsim.states`.

Ground: as on the nonlinear plants (:mod:`xrae_jsbsim.plants.validity`),
flat terrain at ``terrain_height_m``; every start must be above it, and an
aircraft whose height falls below it after a physics step has *crashed*:
its height is set on the terrain, it is no longer integrated, and
:meth:`LinearPlant.crashed` says so (the loop's flight envelope then ends
the run "diverged: flew into the terrain").

Saturation (and its NaN rule), the wind input and its checks and the
impulse on w are the plant core's (:class:`~xrae_jsbsim.plants.core.PlantCore`);
this module is the backend: the model, its transition matrices and its states.

Sign conventions are those of :mod:`xrae_jsbsim.states`: positive ``w`` is
downward, positive elevator is trailing edge down, the wind is given in NED
with positive down meaning sinking air.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

from controllers.paper import A_PAPER, B_PAPER, INPUTS, STATES
from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import ActuatorData, load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.core import PlantCore
from xrae_jsbsim.plants.linear_lateral import LateralMotion
from xrae_jsbsim.plants.protocol import control_limits
from xrae_jsbsim.plants.protocol import initial_states as plant_initial_states
from xrae_jsbsim.plants.validity import DEFAULT_TERRAIN_HEIGHT_M, check_above_terrain

__all__ = [
    "LinearPlant",
    "LinearPlantError",
    "paper_operating_point",
]

# Columns of the deviation vector z = [u, w, q, theta, height, north, (d_elevator, d_throttle)]:
# the last two, the actuator positions minus trim, only with realistic actuators.
_ZU, _ZW, _ZQ, _ZTH, _ZH, _ZN, _ZE, _ZT = range(8)
# Columns of the held input vector v = [d_elevator, d_throttle, u_wind, w_wind, 1].
_N_INPUTS_AUG = 5


class LinearPlantError(XraeError):
    """The linear model or its operating point is malformed."""


def paper_operating_point(
    height_m: float = 300.0,
    elevator_rad: float = 0.0,
    throttle: float = 0.6,
) -> OperatingPoint:
    """Return the trim of model (3): 30 m/s, pitch from its gravity column.

    ``X_theta = -g cos(theta0)`` and ``Z_theta = -g sin(theta0)`` give
    theta0 = alpha0 = -0.0855 rad (PAPER-NOTES.md section 2). The paper does
    not publish trim controls; the defaults (elevator 0 rad, throttle 0.6) are
    assumptions that only shift the absolute controls the plant reports and
    saturates, never the deviation dynamics.

    Examples
    --------
    >>> op = paper_operating_point()
    >>> round(op.alpha_rad, 4), op.airspeed_mps
    (-0.0855, 30.0)
    """
    theta0 = float(np.arctan2(-A_PAPER[1, 3], -A_PAPER[0, 3]))
    return OperatingPoint(
        airspeed_mps=30.0,
        height_m=height_m,
        alpha_rad=theta0,
        elevator_rad=elevator_rad,
        throttle=throttle,
        residual=0.0,
        plant="linear",
    )


def _check_names(got: Sequence[str], want: Sequence[str], what: str) -> None:
    if tuple(got) != tuple(want):
        raise LinearPlantError(
            f"linear model {what} must be {tuple(want)}, got {tuple(got)}: "
            f"reorder the rows/columns of the model to match"
        )


class LinearPlant(PlantCore):
    """N aircraft on a linear longitudinal model; implements ``Plant`` and ``DerivativeModel``.

    Parameters
    ----------
    operating_point
        Trim about which ``A`` and ``B`` were obtained.
    n_aircraft
        Number of aircraft.
    physics_hz
        Integration rate [Hz].
    A, B
        Longitudinal model, default (3) of the paper. Shapes (4, 4) and (4, 2).
    state_names, input_names
        Names of the rows of ``A`` and the columns of ``B``; must be
        ``("u", "w", "q", "theta")`` and ``("elevator", "throttle")``.
    elevator_limits_rad
        Elevator travel (min, max) [rad]; default the X-RAE1's own limits
        (aircraft/xrae1/), like every other plant. Aileron and rudder take the
        aircraft's limits, throttle 0..1.
    initial_states
        Full states (N, 12) to start from; default every aircraft at trim.
        Only north, height and the longitudinal columns are used.
    actuators
        "ideal" (commands act at once, model (3)) or "realistic" (the aircraft
        file's elevator servo and motor lags in front of ``B``; module docstring).
    actuator_data
        The servo and motor lags to fly with ``actuators="realistic"`` (a
        scenario's ``aircraft.*_time_constant_s``); default the aircraft file's.
    terrain_height_m
        Flat terrain height above mean sea level [m]; every start state must be
        above it. An aircraft that reaches it has crashed (:meth:`crashed`).
    lateral_model
        (A_lat, B_lat) over (v, p, r, phi) and (aileron, rudder): fly the
        lateral motion, heading and horizontal position too (module docstring);
        None: model (3) alone, lateral columns zero.

    Raises
    ------
    XraeError
        An aircraft would start at or below the terrain (as the nonlinear plants).

    Examples
    --------
    >>> plant = LinearPlant(paper_operating_point(), n_aircraft=2, physics_hz=100.0)
    >>> plant.step(100)
    >>> round(plant.time_s, 6), float(abs(plant.states()[:, 2] - 300.0).max()) < 1e-9
    (1.0, True)
    """

    name = "linear"

    def __init__(
        self,
        operating_point: OperatingPoint,
        n_aircraft: int,
        physics_hz: float,
        A: np.ndarray = A_PAPER,
        B: np.ndarray = B_PAPER,
        state_names: Sequence[str] = STATES,
        input_names: Sequence[str] = INPUTS,
        elevator_limits_rad: tuple[float, float] | None = None,
        initial_states: np.ndarray | None = None,
        actuators: str = "ideal",
        actuator_data: ActuatorData | None = None,
        terrain_height_m: float = DEFAULT_TERRAIN_HEIGHT_M,
        lateral_model: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self._lateral: LateralMotion | None = None
        x0 = plant_initial_states(operating_point, n_aircraft, physics_hz, initial_states)
        #: Terrain height above mean sea level [m] (the plant's ground, as the nonlinear ones).
        self.terrain_height_m = check_above_terrain(x0, terrain_height_m)
        self._actuator_data = load_aircraft().actuators if actuator_data is None else actuator_data
        _check_names(state_names, STATES, "states")
        _check_names(input_names, INPUTS, "inputs")
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        if A.shape != (4, 4) or B.shape != (4, 2):
            raise LinearPlantError(f"A must be 4x4 and B 4x2, got {A.shape} and {B.shape}")
        if not (np.isfinite(A).all() and np.isfinite(B).all()):
            raise LinearPlantError("A and B must be finite")
        air_lo, air_hi = control_limits(load_aircraft())
        if elevator_limits_rad is None:
            elevator_limits_rad = (float(air_lo[st.ELEVATOR]), float(air_hi[st.ELEVATOR]))
        lo, hi = elevator_limits_rad
        if not lo < operating_point.elevator_rad < hi:
            raise LinearPlantError(
                f"trim elevator {operating_point.elevator_rad} rad lies outside the "
                f"elevator limits {elevator_limits_rad}: widen the limits"
            )
        # Limits in CONTROL_NAMES order: elevator, aileron, rudder, throttle.
        lower, upper = air_lo.copy(), air_hi.copy()
        lower[st.ELEVATOR], upper[st.ELEVATOR] = lo, hi
        super().__init__(n_aircraft, physics_hz, operating_point.controls, (lower, upper),
                         actuators)
        self.operating_point = operating_point
        self.A = A.copy()
        self.B = B.copy()
        self._v0 = float(operating_point.airspeed_mps)
        self._theta0 = float(operating_point.theta_rad)
        self._trim = operating_point.state.copy()
        # The height deviation at which an aircraft reaches the terrain [m].
        self._ground_dz_m = self.terrain_height_m - float(self._trim[st.HEIGHT])
        self._trim_controls = operating_point.controls.copy()
        self._Fc, self._Gc = self._continuous(self.actuators == "realistic")
        self._F_rigid, self._G_rigid = self._continuous(False)  # trim: lags at rest
        self._Phi_T, self._Gamma_T = self._discretize(1.0 / self.physics_hz)
        self._z = np.zeros((self.n_aircraft, self._Fc.shape[0]))
        self._v = np.zeros((self.n_aircraft, _N_INPUTS_AUG))
        self._v[:, 4] = 1.0
        if lateral_model is not None:
            lag = (self._actuator_data.lags_rps()[st.AILERON] if self.actuators == "realistic"
                   else None)
            self._lateral = LateralMotion(lateral_model[0], lateral_model[1], self.n_aircraft,
                                          self.physics_hz, lag)
            self._lateral.set_initial(x0)
        self._controls_set()
        if initial_states is not None:
            self._set_initial(x0)

    # -- model ---------------------------------------------------------------

    def _continuous(self, lagged: bool) -> tuple[np.ndarray, np.ndarray]:
        """Return (F, G) of z_dot = F z + G v, z = [u w q theta h n (de dT)], v = [de dT uw ww 1].

        With ``lagged`` (realistic actuators) ``B`` acts on the lag states, which the
        commands drive.
        """
        s0, c0 = np.sin(self._theta0), np.cos(self._theta0)
        n = 8 if lagged else 6
        F = np.zeros((n, n))
        F[:4, :4] = self.A
        F[_ZH, [_ZU, _ZW, _ZTH]] = [s0, -c0, self._v0]
        F[_ZN, [_ZU, _ZW]] = [c0, s0]
        G = np.zeros((n, _N_INPUTS_AUG))
        if lagged:
            lags = self._actuator_data.lags_rps()
            w = np.array([lags[st.ELEVATOR], lags[st.THROTTLE]])
            if not np.all(np.isfinite(w) & (w > 0.0)):
                raise LinearPlantError(f"actuator lags must be positive and finite [1/s], "
                                       f"got {w.tolist()}")
            F[:4, [_ZE, _ZT]] = self.B
            F[[_ZE, _ZT], [_ZE, _ZT]] = -w
            G[[_ZE, _ZT], [0, 1]] = w
        else:
            G[:4, :2] = self.B
        G[:4, 2] = -self.A[:, 0]  # the aerodynamic u column acts on u - u_wind
        G[:4, 3] = -self.A[:, 1]  # the aerodynamic w column acts on w - w_wind
        G[_ZN, 4] = self._v0
        return F, G

    def _discretize(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Zero-order-hold (Phi^T, Gamma^T) for row-vector states."""
        n, m = self._Fc.shape[0], _N_INPUTS_AUG
        M = np.zeros((n + m, n + m))
        M[:n, :n] = self._Fc
        M[:n, n:] = self._Gc
        E = scipy.linalg.expm(M * dt_s)
        return E[:n, :n].T.copy(), E[:n, n:].T.copy()

    def _set_initial(self, x: np.ndarray) -> None:
        """Deviations from trim of full states (N, 12) (shape checked by ``initial_states``)."""
        self._z[:, _ZU] = x[:, st.U] - self._trim[st.U]
        self._z[:, _ZW] = x[:, st.W] - self._trim[st.W]
        self._z[:, _ZQ] = x[:, st.Q]
        self._z[:, _ZTH] = x[:, st.THETA] - self._trim[st.THETA]
        self._z[:, _ZH] = x[:, st.HEIGHT] - self._trim[st.HEIGHT]
        self._z[:, _ZN] = x[:, st.NORTH]

    def _wind_body(self, wind_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body (u, w) wind components at the trim pitch, for wings-level flight on north."""
        s0, c0 = np.sin(self._theta0), np.cos(self._theta0)
        wn, wd = wind_ned[..., 0], wind_ned[..., 2]
        return c0 * wn - s0 * wd, s0 * wn + c0 * wd

    # -- DerivativeModel -------------------------------------------------------

    def derivatives(self, state: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Return d(state)/dt (12,) of the linear model, without wind and without saturation.

        Lateral rows are zero; the north row includes the trim ground speed. The
        actuators, when realistic, are taken at rest (positions equal to the
        commands), which is all trim needs.
        """
        x = np.asarray(state, dtype=float)
        c = np.asarray(controls, dtype=float)
        z = np.array([
            x[st.U] - self._trim[st.U],
            x[st.W] - self._trim[st.W],
            x[st.Q],
            x[st.THETA] - self._trim[st.THETA],
            x[st.HEIGHT] - self._trim[st.HEIGHT],
            x[st.NORTH],
        ])
        v = np.array([
            c[st.ELEVATOR] - self._trim_controls[st.ELEVATOR],
            c[st.THROTTLE] - self._trim_controls[st.THROTTLE],
            0.0, 0.0, 1.0,
        ])
        zd = self._F_rigid @ z + self._G_rigid @ v
        out = np.zeros(st.N_STATES)
        out[[st.U, st.W, st.Q, st.THETA, st.HEIGHT, st.NORTH]] = zd
        return out

    # -- Plant -----------------------------------------------------------------

    def states(self) -> np.ndarray:
        """Return full states (N, 12): trim plus deviation, lateral columns zero."""
        out = np.tile(self._trim, (self.n_aircraft, 1))
        z = self._z
        out[:, st.U] += z[:, _ZU]
        out[:, st.W] += z[:, _ZW]
        out[:, st.Q] = z[:, _ZQ]
        out[:, st.THETA] += z[:, _ZTH]
        out[:, st.HEIGHT] += z[:, _ZH]
        out[:, st.NORTH] = z[:, _ZN]
        if self._lateral is not None:
            self._lateral.write(out)
        return out

    def airspeeds_mps(self) -> np.ndarray:
        """True airspeed [m/s] (N,) from the air-relative body velocities."""
        uw, ww = self._wind_body(self._wind)
        u_air = self._trim[st.U] + self._z[:, _ZU] - uw
        w_air = self._trim[st.W] + self._z[:, _ZW] - ww
        if self._lateral is not None:
            v_air = self._lateral.y[:, 0] - self._lateral.inputs[:, 2]
            return np.sqrt(u_air**2 + v_air**2 + w_air**2)
        return np.hypot(u_air, w_air)

    def _controls_set(self) -> None:
        """Hold the applied elevator and throttle deviations from trim as model inputs."""
        self._v[:, 0] = self._u[:, st.ELEVATOR] - self._trim_controls[st.ELEVATOR]
        self._v[:, 1] = self._u[:, st.THROTTLE] - self._trim_controls[st.THROTTLE]
        if self._lateral is not None:
            self._lateral.set_surfaces(
                self._u[:, st.AILERON] - self._trim_controls[st.AILERON],
                self._u[:, st.RUDDER] - self._trim_controls[st.RUDDER])

    def surface_positions(self) -> np.ndarray:
        """Positions the aircraft flies with (N, 4): the lags' outputs when realistic.

        Aileron and rudder have no dynamics without a lateral model.
        """
        out = self._u.copy()
        if self.actuators == "realistic":
            out[:, st.ELEVATOR] = self._trim_controls[st.ELEVATOR] + self._z[:, _ZE]
            out[:, st.THROTTLE] = self._trim_controls[st.THROTTLE] + self._z[:, _ZT]
        if self._lateral is not None:
            surf = self._lateral.surfaces()
            out[:, st.AILERON] = self._trim_controls[st.AILERON] + surf[:, 0]
            out[:, st.RUDDER] = self._trim_controls[st.RUDDER] + surf[:, 1]
        return out

    def crashed(self) -> np.ndarray:
        """Which aircraft have reached the terrain (N,), boolean; they stay where they hit."""
        return self._crashed.copy()

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` exact zero-order-hold steps of 1 / physics_hz.

        An aircraft whose height falls below the terrain after a step is set on
        it and held there from then on (crashed; module docstring).
        """
        if self._lateral is not None:
            self._step_with_lateral(n_steps)
            return
        z = self._z
        forced = self._v @ self._Gamma_T  # inputs are held across the steps
        Phi_T = self._Phi_T
        ground = self._ground_dz_m
        crashed = self._crashed
        any_crashed = bool(crashed.any())
        for _ in range(n_steps):
            held = z
            z = z @ Phi_T + forced
            if any_crashed:  # those on the ground stay where they lie
                z[crashed] = held[crashed]
            if z[:, _ZH].min() < ground:  # rare: one comparison a step otherwise
                low = z[:, _ZH] < ground
                z[low, _ZH] = ground
                crashed |= low
                any_crashed = True
        self._z = z
        self._steps += n_steps

    def _lon_absolute(self, z: np.ndarray) -> np.ndarray:
        """(u, w, q, theta) absolute (N, 4) of deviations z."""
        out = z[:, [_ZU, _ZW, _ZQ, _ZTH]].copy()
        out[:, 0] += self._trim[st.U]
        out[:, 1] += self._trim[st.W]
        out[:, 3] += self._trim[st.THETA]
        return out

    def _step_with_lateral(self, n_steps: int) -> None:
        """:meth:`step` with the lateral motion: the same longitudinal steps, and the lateral
        model, heading and position after each (the wind's body components at the heading
        of the call's start, held over its steps as the controls are)."""
        lat = self._lateral
        assert lat is not None
        self._wind_set(self._wind)
        forced = self._v @ self._Gamma_T
        ground = self._ground_dz_m
        crashed = self._crashed
        z = self._z
        for _ in range(n_steps):
            held = z
            z = z @ self._Phi_T + forced
            z[crashed] = held[crashed]
            low = z[:, _ZH] < ground
            if low.any():
                z[low, _ZH] = ground
                crashed |= low
            lat.step(self._lon_absolute(held), self._lon_absolute(z), ~crashed)
        self._z = z
        self._steps += n_steps

    def _add_w(self, index: int, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` [m/s] to aircraft ``index``'s body w deviation."""
        self._z[index, _ZW] += delta_w_mps

    def _wind_set(self, wind_ned_mps: np.ndarray) -> None:
        """Hold the wind's body (u, w) components at the trim pitch as model inputs."""
        if self._lateral is not None:  # at each aircraft's heading
            self._lateral.set_wind(wind_ned_mps)
            s0, c0 = np.sin(self._theta0), np.cos(self._theta0)
            psi = self._lateral.psi_rad
            along = np.cos(psi) * wind_ned_mps[:, 0] + np.sin(psi) * wind_ned_mps[:, 1]
            self._v[:, 2] = c0 * along - s0 * wind_ned_mps[:, 2]
            self._v[:, 3] = s0 * along + c0 * wind_ned_mps[:, 2]
            return
        uw, ww = self._wind_body(wind_ned_mps)
        self._v[:, 2] = uw
        self._v[:, 3] = ww
