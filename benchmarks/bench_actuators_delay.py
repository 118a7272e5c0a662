"""Cost of realistic actuators and of a command delay, side by side with ideal actuators and none.

Issue 16 made ``aircraft.actuators = "realistic"`` and ``controller.design =
"discrete"`` the defaults of every scenario but the paper's own, and added
``controller.command_delay_s`` (a FIFO between the vehicles and the plant,
:mod:`xrae_jsbsim.sim.command_delay`). This prints, in one run, what they cost
per aircraft-step (one aircraft, one physics step):

- Part 1, the plant alone: ``set_controls`` then ``step(1)`` of N aircraft
  (the worst case, as in ``bench_native_plant.py``), ``actuators="ideal"``
  and ``"realistic"`` alternating in short blocks, fastest block kept; native
  at N = 4 and 100, JSBSim at N = 4.
- Part 2, the loop: Fig. 7's scenario (4 agents, 40 Hz control, 120 Hz
  physics, direct law calls) flown with the four combinations of actuators
  (ideal, realistic) and ``command_delay_s`` (0, 0.025 s = 3 physics
  steps), alternating, fastest of ``--repeat`` runs of each. The design is
  held at ``"paper"`` in all four so that only the measured factor changes.
- Part 3, the 100-agent grid (``scenarios/grid_100_native.toml``, native,
  10 Hz control) on its new defaults (realistic actuators, discrete design,
  rho = 50), with each half of them, and as it was before issue 16 (ideal
  actuators, the paper's design with rho = R = 1000), MAVLink in-process and
  direct, alternating: what the new defaults cost the grid's row of
  ``bench_paper.py``.

Ratios are to the ideal / no-delay case of the same block. Run by hand (not a
test): ``python benchmarks/bench_actuators_delay.py [--duration 10] [--repeat 3]
[--grid-duration 10] [--skip-jsbsim]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

FIG7 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_fig7_link_loss.toml"
PHYSICS_HZ = 120.0
BLOCKS = 7
DELAY_S = 0.025
GRID = FIG7.parent / "grid_100_native.toml"
#: The grid's cases: its defaults (issue 16), each half of them, and the old scenario
#: (ideal actuators, the paper's design with rho = R = 1000, as before issue 16).
_OLD_PAPER = ['controller.design="paper"', "controller.rho=1000.0", "controller.R=[1000.0, 1000.0]"]
GRID_CASES: tuple[tuple[str, list[str]], ...] = (
    ("realistic, discrete", []),
    ("ideal, discrete", ['aircraft.actuators="ideal"']),
    ("realistic, paper 1000", _OLD_PAPER),
    ("ideal, paper 1000 (old)", ['aircraft.actuators="ideal"', *_OLD_PAPER]),
)
CASES = (("ideal", 0.0), ("realistic", 0.0), ("ideal", DELAY_S), ("realistic", DELAY_S))


def plant_stepper(plant_kind: str, n_aircraft: int, actuators: str,
                  elevator_offset_rad: float = 0.01) -> Callable[[int], None]:
    """A function running n ``set_controls`` + ``step(1)`` calls of an N-aircraft plant.

    The controls are trim plus ``elevator_offset_rad``, so that realistic
    actuators have a lag to follow (also used by ``bench_native_plant.py``, at 0).
    """
    if plant_kind == "native":
        op = trim(NativeModel())
        plant: NativePlant | JSBSimPlant = NativePlant(op, n_aircraft, PHYSICS_HZ,
                                                       actuators=actuators)
    else:
        op = trim(JSBSimModel())
        plant = JSBSimPlant(op, n_aircraft, PHYSICS_HZ, actuators=actuators)
    u = np.tile(op.controls, (n_aircraft, 1))
    u[:, 0] += elevator_offset_rad

    def run(n: int) -> None:
        for _ in range(n):
            plant.set_controls(u)
            plant.step(1)

    run(2)  # compile / warm up
    return run


def block_us(run: Callable[[int], None], steps: int) -> float:
    t0 = time.perf_counter()
    run(steps)
    return (time.perf_counter() - t0) / steps * 1e6


def plant_part(skip_jsbsim: bool) -> None:
    print("Part 1: plant alone, set_controls + step(1), us per aircraft-step (fastest block)")
    print(f"{'plant':>7} {'N':>4} {'ideal':>9} {'realistic':>10} {'ratio':>7}")
    rows = [("native", 4), ("native", 100)] + ([] if skip_jsbsim else [("jsbsim", 4)])
    for kind, n in rows:
        ideal, real = plant_stepper(kind, n, "ideal"), plant_stepper(kind, n, "realistic")
        steps = max(20, int((2e3 if kind == "jsbsim" else 2e4) / n))
        a, b = [], []
        for _ in range(BLOCKS):
            a.append(block_us(ideal, steps) / n)
            b.append(block_us(real, steps) / n)
        print(f"{kind:>7} {n:>4} {min(a):>9.3f} {min(b):>10.3f} {min(b) / min(a):>6.2f}x")


def run_us(path: Path, plant: str, overrides: list[str]) -> float:
    """Wall time of one run of the scenario at ``path`` per aircraft-step [us]."""
    s = load_scenario(path, overrides)
    r = run_scenario(s, plant)
    steps = round(s.duration_s * s.physics_hz) * s.n_agents
    return 1e6 * r.wall_time_s / steps


def loop_us(plant: str, actuators: str, delay_s: float, duration_s: float) -> float:
    """Wall time of one direct Fig. 7 run per aircraft-step [us]."""
    return run_us(FIG7, plant, ['transport.kind="direct"', f"duration_s={duration_s}",
                                'controller.design="paper"', f'aircraft.actuators="{actuators}"',
                                f"controller.command_delay_s={delay_s}"])


def loop_part(skip_jsbsim: bool, duration_s: float, repeat: int) -> None:
    print(f"Part 2: the loop, Fig. 7 direct, {duration_s:g} s, us per aircraft-step "
          f"(fastest of {repeat}), ratio to ideal / no delay")
    print(f"{'plant':>7} " + " ".join(f"{f'{a}, {d * 1e3:g} ms':>22}" for a, d in CASES))
    for plant in ("native",) + (() if skip_jsbsim else ("jsbsim",)):
        loop_us(plant, "ideal", 0.0, duration_s)  # warm up: trim cache, numba, JSBSim load
        best = [float("inf")] * len(CASES)
        for _ in range(repeat):
            for i, (act, delay) in enumerate(CASES):
                best[i] = min(best[i], loop_us(plant, act, delay, duration_s))
        cells = " ".join(f"{f'{b:.2f} ({b / best[0]:.2f}x)':>22}" for b in best)
        print(f"{plant:>7} {cells}")


def grid_part(duration_s: float, repeat: int) -> None:
    print(f"Part 3: grid_100_native, {duration_s:g} s, on its defaults and on the old ones, "
          f"us per aircraft-step (fastest of {repeat}), ratio to the old defaults")
    print(f"{'transport':>10} " + " ".join(f"{name:>24}" for name, _ in GRID_CASES))
    for transport in ("inprocess", "direct"):
        base = [f'transport.kind="{transport}"', f"duration_s={duration_s}"]
        run_us(GRID, "native", base + GRID_CASES[0][1])  # warm up
        best = [float("inf")] * len(GRID_CASES)
        for _ in range(repeat):
            for i, (_, overrides) in enumerate(GRID_CASES):
                best[i] = min(best[i], run_us(GRID, "native", base + overrides))
        cells = " ".join(f"{f'{b:.2f} ({b / best[-1]:.2f}x)':>24}" for b in best)
        print(f"{transport:>10} {cells}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0,
                   help="simulated s of a loop run (>= 9: Fig. 7 has an impulse at 9 s)")
    p.add_argument("--repeat", type=int, default=3, help="runs of each loop case")
    p.add_argument("--grid-duration", type=float, default=10.0,
                   help="simulated s of a grid run (>= 3: a height step at 3 s); 0 skips part 3")
    p.add_argument("--skip-jsbsim", action="store_true", help="native plant only")
    args = p.parse_args()
    plant_part(args.skip_jsbsim)
    loop_part(args.skip_jsbsim, args.duration, args.repeat)
    if args.grid_duration > 0:
        grid_part(args.grid_duration, args.repeat)


if __name__ == "__main__":
    main()
