"""A consensus PI height-and-airspeed law, written only against ``controllers.interface``.

Not an LQR: each aircraft i closes classic loops on its own errors and adds a
consensus term on its neighbours' height errors::

    e_h = h - h_ref,  e_V = V - V_ref,  z_h' = e_h,  z_V' = e_V
    elevator = elevator0 + k_h e_h + k_zh z_h + k_q q + k_theta (theta - theta0)
               + k_c sum_{j fresh} (e_h - e_h,j)
    throttle = throttle0 - k_V e_V - k_zV z_V

(positive elevator is nose down, so a height above the demand pitches the
nose down). The vector it shares is ``[e_h, e_V]`` [m, m/s]; a neighbour
sample older than ``stale_after_s`` is dropped (a lost link). Integrators
freeze while their control sits at a limit (conditional anti-windup). With
a lateral model at hand (the nonlinear plants) a wings-level LQR holds
aileron and rudder; on the linear plant they stay at trim.

It also supplies its formation's linear closed loop (the optional
``closed_loop`` of ``controllers.interface.CertifiedControl``: states u, w, q,
theta, h, z_h, z_V per agent on the context's model, the consensus through
the graph's Laplacian with the lost links cut), so a run reports its
spectral abscissa and ``stable_design`` instead of null.

Gains are ``[controller.params]`` of the scenario, defaults below. On the
paper's model (3) the single-aircraft loop's slowest pole is at -0.38 1/s
and with k_c = 0.005 the formation's stays left of -0.17 1/s up to a
Laplacian eigenvalue of 6 (checked in tests/test_examples.py).

Use it from a scenario: ``controller.kind = "consensus_pi:factory"`` (the
module is found next to the scenario file), see examples/consensus_pi.toml.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import control as ct
import numpy as np

from controllers.interface import (
    ClosedLoop,
    ControlCommand,
    ControlOutput,
    DesignContext,
    Tick,
)

__all__ = ["DEFAULT_GAINS", "ConsensusPI", "factory"]

#: Default gains [rad/m, rad/(m s), rad s/rad, rad/rad, 1/(m/s), 1/m, rad/m] and staleness [s].
DEFAULT_GAINS: dict[str, float] = {
    "k_h": 0.02, "k_zh": 0.009, "k_q": 0.05, "k_theta": 1.0,
    "k_V": 0.3, "k_zV": 0.05, "k_c": 0.005, "stale_after_s": 0.25,
}



def _dlqr(A: np.ndarray, B: np.ndarray, dt_s: float, Q: np.ndarray, R: np.ndarray
          ) -> np.ndarray:
    """Discrete LQR gain of (A, B) sampled with zero-order hold at ``dt_s``."""
    sampled = ct.c2d(ct.ss(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1]))),
                     dt_s, "zoh")
    K, _, _ = ct.dlqr(sampled.A, sampled.B, Q, R)
    return np.asarray(K)

class ConsensusPI:
    """One aircraft's consensus PI law (module docstring); implements AgentControl."""

    shared_size = 2
    tracked = frozenset({"height", "airspeed"})

    def __init__(self, context: DesignContext, gains: Mapping[str, float]) -> None:
        unknown = set(gains) - set(DEFAULT_GAINS)
        if unknown:
            raise ValueError(f"unknown consensus_pi parameters {sorted(unknown)}; "
                             f"known: {sorted(DEFAULT_GAINS)}")
        self.g = {**DEFAULT_GAINS, **{k: float(v) for k, v in gains.items()}}
        self.agent_id = context.agent_id
        self.neighbours = context.neighbours
        self.trim = context.trim
        self.limits = context.limits
        lat = context.lateral_model
        # Wings level: a discrete LQR at the control rate (a continuous design on
        # this fast roll mode would be unstable once sampled at 40 Hz), Bryson
        # weights: v 2 m/s, p and r 0.5 rad/s, phi 0.2 rad; surfaces 0.35 rad.
        self.k_lat = None if lat is None else _dlqr(
            lat.A, lat.B, 1.0 / context.control_hz,
            np.diag([0.25, 4.0, 4.0, 25.0]), np.diag([8.0, 8.0]))
        self.z_h = 0.0
        self.z_v = 0.0
        self.t_last: float | None = None
        self.model, self.graph = context.model, context.graph

    def closed_loop(self, lost_links: tuple[tuple[int, int], ...]) -> ClosedLoop:
        """The formation's continuous closed loop about trim, links ``lost_links`` cut.

        Per agent (u, w, q, theta, h, z_h, z_V): the model's A and B, the height
        rate sin(theta0) u - cos(theta0) w + (u0 cos(theta0) + w0 sin(theta0)) theta
        and the airspeed (u0 u + w0 w) / V0 linearized at trim, the integrators,
        and the law's gains; the consensus adds k_c L (x) (B_e e_h) with L the
        Laplacian of the graph flown. Saturation and anti-windup are not in it.
        """
        g, tr = self.g, self.trim
        th0, u0, w0 = tr.theta0_rad, tr.u0_mps, tr.w0_mps
        v0 = float(np.hypot(u0, w0))
        h_row = np.array([np.sin(th0), -np.cos(th0), 0.0, u0 * np.cos(th0) + w0 * np.sin(th0)])
        v_row = np.array([u0 / v0, w0 / v0, 0.0, 0.0])
        A, B = self.model.A, self.model.B
        own = np.zeros((7, 7))
        own[:4, :4], own[4, :4], own[5, 4], own[6, :4] = A, h_row, 1.0, v_row
        K = np.zeros((2, 7))
        K[0, 2], K[0, 3], K[0, 4], K[0, 5] = g["k_q"], g["k_theta"], g["k_h"], g["k_zh"]
        K[1, :4], K[1, 6] = -g["k_V"] * v_row, -g["k_zV"]
        own[:4, :] += B @ K
        coupling = np.zeros((7, 7))
        coupling[:4, 4] = B[:, 0] * g["k_c"]  # elevator on e_h - e_h,j
        laplacian = np.asarray(self.graph.remove_links(lost_links).laplacian(), dtype=float)
        n = self.graph.n_agents
        return ClosedLoop(np.kron(np.eye(n), own) + np.kron(laplacian, coupling))

    def step(self, tick: Tick) -> ControlOutput:
        g, tr, lim, own = self.g, self.trim, self.limits, tick.own
        e_h = own.height_m - tick.references.height_m
        e_v = own.airspeed_mps - tick.references.airspeed_mps
        dt = 0.0 if self.t_last is None else tick.t_s - self.t_last
        self.t_last = tick.t_s
        consensus = 0.0
        for j in self.neighbours:
            sample = tick.neighbours.get(j)
            if sample is not None and tick.t_s - sample.stamp_s <= g["stale_after_s"]:
                consensus += e_h - float(sample.vector[0])

        def elevator(z_h: float) -> float:
            return (tr.elevator0_rad + g["k_h"] * e_h + g["k_zh"] * z_h + g["k_q"] * own.q_rps
                    + g["k_theta"] * (own.theta_rad - tr.theta0_rad) + g["k_c"] * consensus)

        def throttle(z_v: float) -> float:
            return tr.throttle0 - g["k_V"] * e_v - g["k_zV"] * z_v

        e_held, t_held = elevator(self.z_h), throttle(self.z_v)
        # Conditional integration: no step that drives a saturated control further out.
        if not ((e_held >= lim.elevator_max_rad and e_h > 0)
                or (e_held <= lim.elevator_min_rad and e_h < 0)):
            self.z_h += e_h * dt
        if not ((t_held >= lim.throttle_max and e_v < 0)
                or (t_held <= lim.throttle_min and e_v > 0)):
            self.z_v += e_v * dt
        aileron, rudder = tr.aileron0_rad, tr.rudder0_rad
        if self.k_lat is not None:
            lat = -self.k_lat @ np.array([own.lateral_v_mps, own.p_rps, own.r_rps, own.phi_rad])
            aileron, rudder = aileron + float(lat[0]), rudder + float(lat[1])
        command = ControlCommand(
            elevator_rad=min(max(elevator(self.z_h), lim.elevator_min_rad), lim.elevator_max_rad),
            throttle=min(max(throttle(self.z_v), lim.throttle_min), lim.throttle_max),
            aileron_rad=min(max(aileron, lim.aileron_min_rad), lim.aileron_max_rad),
            rudder_rad=min(max(rudder, lim.rudder_min_rad), lim.rudder_max_rad),
        )
        return ControlOutput(command, np.array([e_h, e_v]))


def factory(context: DesignContext) -> ConsensusPI:
    """The controller of ``context.agent_id``, gains from ``[controller.params]``."""
    params: Mapping[str, Any] = context.params
    return ConsensusPI(context, params)
