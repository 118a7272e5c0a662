"""Cost of the onboard estimation: a tick of the paper's formation with ideal and realistic sensing.

Run by hand (not a test): ``python benchmarks/bench_sensing.py [--duration S] [--repeat R]``.
Flies Fig. 7's scenario (4 agents, native plant, 40 Hz control) with
``sensing.model = "ideal"`` (the agents read the truth) and ``"realistic"``
(sensors and one 15-state EKF per aircraft, xrae_jsbsim/sensing.py), on the
in-process MAVLink path (ODOMETRY carries the estimate's covariance, computed
every tick) and with direct law calls, and prints the wall time per
aircraft-tick side by side and their difference: what the estimation costs.
A second part times the estimation alone (:class:`OnboardEstimation` fed a
recorded trajectory), split into the filter update and the ODOMETRY
covariance. Shared machines are noisy: each figure is the fastest of
``--repeat`` runs, alternating ideal and realistic so both see the same load.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from xrae_jsbsim.sensing import OnboardEstimation, load_sensor_spec
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

FIG7 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_fig7_link_loss.toml"


def run_cost_us(transport: str, sensing: str, duration_s: float) -> tuple[float, np.ndarray]:
    """Wall time per aircraft-tick [us] of one run, and its recorded states (N, T, 12)."""
    s = load_scenario(FIG7, [f'transport.kind="{transport}"', f'sensing.model="{sensing}"',
                             f"duration_s={duration_s}", 'controller.design="paper"',
                             'aircraft.actuators="ideal"'])
    r = run_scenario(s, "native")
    ticks = round(duration_s * s.control_hz) + 1
    return 1e6 * r.wall_time_s / (ticks * s.n_agents), r.record.states


def estimation_cost_us(states: np.ndarray, control_hz: float = 40.0) -> tuple[float, float]:
    """Estimation alone per aircraft-tick [us]: (filter update, ODOMETRY covariance)."""
    n, t, _ = states.shape
    est = OnboardEstimation(load_sensor_spec(), states[:, 0], 1.0 / control_hz, 0)
    air = np.full(n, 30.0)
    update = cov = 0.0
    for k in range(t):
        t0 = time.perf_counter()
        est.measure(k / control_hz, states[:, k], air)
        t1 = time.perf_counter()
        for i in range(n):
            est.covariances(i)
        update, cov = update + t1 - t0, cov + time.perf_counter() - t1
    return 1e6 * update / (n * t), 1e6 * cov / (n * t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"Fig. 7, 4 agents, native, {args.duration:g} s at 40 Hz; us per aircraft-tick "
          f"(fastest of {args.repeat})")
    print(f"{'path':10s} {'ideal':>8s} {'realistic':>10s} {'estimation':>11s}")
    states = None
    for transport in ("inprocess", "direct"):
        best = {"ideal": float("inf"), "realistic": float("inf")}
        for _ in range(args.repeat):
            for sensing in best:
                cost, states = run_cost_us(transport, sensing, args.duration)
                best[sensing] = min(best[sensing], cost)
        print(f"{transport:10s} {best['ideal']:8.0f} {best['realistic']:10.0f} "
              f"{best['realistic'] - best['ideal']:11.0f}")
    assert states is not None
    update, cov = min(estimation_cost_us(states) for _ in range(args.repeat))
    print(f"estimation alone: filter update {update:.0f} us, ODOMETRY covariance {cov:.0f} us "
          f"per aircraft-tick")


if __name__ == "__main__":
    main()
