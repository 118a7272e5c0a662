"""Cost of the JSBSim plant per aircraft-step, against bare ``fdm.run()`` on the same aircraft.

Side by side in one run, interleaved control tick by control tick so that
every case sees the same machine load:

- ``bare``: ``fdm.run()`` on one X-RAE1 ``FGFDMExec`` at trim, the physics
  steps of one tick;
- ``step N``: ``JSBSimPlant.step()`` of N aircraft, controls held;
- ``loop N``: the plant calls the MAVLink loop (``SimulationLoop.step``)
  makes at each control tick of ``--control-hz``: ``states()``,
  ``airspeeds_mps()``, ``set_controls()`` (a small elevator sweep, so the
  commands really change), ``applied_controls()``, ``saturated()`` and
  ``step()`` to the next tick.

Prints microseconds per aircraft-step (the minimum and the median over the
ticks) and the ratio to bare (target of issue 4: at most 1.5 for the loop).

Run: ``python benchmarks/bench_jsbsim_plant.py [--ticks 3000] [--aircraft 1 4]
[--control-hz 40]``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np

from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_aircraft import JSBSimAircraft
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ

#: Length of the precomputed control sweep [ticks].
SWEEP_TICKS = 64


def bare_tick(op: OperatingPoint, per_tick: int) -> Callable[[int], None]:
    """One control tick of bare fdm.run() on one aircraft at trim."""
    ac = JSBSimAircraft(JSBSimModel().data, DEFAULT_PHYSICS_HZ)
    ac.write_ic(op.state)
    ac.write_controls(op.controls)
    ac.settle_ic()
    run = ac.fdm.run

    def tick(_: int) -> None:
        for _ in range(per_tick):
            run()
    return tick


def step_tick(op: OperatingPoint, n: int, per_tick: int) -> Callable[[int], None]:
    """One control tick of JSBSimPlant.step(), controls held."""
    plant = JSBSimPlant(op, n, DEFAULT_PHYSICS_HZ)

    def tick(_: int) -> None:
        plant.step(per_tick)
    return tick


def loop_tick(op: OperatingPoint, n: int, per_tick: int) -> Callable[[int], None]:
    """One control tick of the plant calls SimulationLoop.step makes."""
    plant = JSBSimPlant(op, n, DEFAULT_PHYSICS_HZ)
    # The controller's output, computed outside the timing: a small elevator sweep.
    sweep = np.tile(op.controls, (SWEEP_TICKS, n, 1))
    sweep[:, :, 0] += 1e-3 * np.sin(0.1 * np.arange(SWEEP_TICKS))[:, None]

    def tick(k: int) -> None:
        plant.states()
        plant.airspeeds_mps()
        plant.set_controls(sweep[k % SWEEP_TICKS])
        plant.applied_controls()
        plant.saturated()
        plant.step(per_tick)
    return tick


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=3000, help="control ticks timed per case")
    parser.add_argument("--aircraft", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--control-hz", type=float, default=40.0,
                        help="control rate [Hz] (default 40, as the paper scenarios)")
    args = parser.parse_args()
    ratio = DEFAULT_PHYSICS_HZ / args.control_hz
    if not math.isclose(ratio, round(ratio)):
        parser.error(f"--control-hz must divide the physics rate {DEFAULT_PHYSICS_HZ:g}")
    per_tick = round(ratio)
    op = trim(JSBSimModel())
    cases: dict[str, tuple[Callable[[int], None], int]] = {"bare": (bare_tick(op, per_tick), 1)}
    for n in args.aircraft:
        cases[f"step N={n}"] = (step_tick(op, n, per_tick), n)
        cases[f"loop N={n}"] = (loop_tick(op, n, per_tick), n)
    samples: dict[str, list[float]] = {key: [] for key in cases}
    clock = time.perf_counter
    for k in range(args.ticks):
        for key, (tick, n) in cases.items():
            start = clock()
            tick(k)
            samples[key].append((clock() - start) / (per_tick * n))
    lo = {key: min(v) for key, v in samples.items()}
    med = {key: float(np.median(v)) for key, v in samples.items()}
    print(f"JSBSim X-RAE1 at {DEFAULT_PHYSICS_HZ:g} Hz physics, {args.ticks} control ticks of "
          f"{per_tick} steps ({args.control_hz:g} Hz); loop = the plant calls of one "
          "SimulationLoop tick")
    print(f"{'case':>10} {'min us/ac-step':>15} {'ratio':>7} "
          f"{'median us/ac-step':>18} {'ratio':>7}")
    for key in cases:
        print(f"{key:>10} {lo[key] * 1e6:15.3f} {lo[key] / lo['bare']:7.3f} "
              f"{med[key] * 1e6:18.3f} {med[key] / med['bare']:7.3f}")


if __name__ == "__main__":
    main()
