"""Native plant cost per aircraft-step, beside a bare JSBSim step of a stock aircraft.

Run by hand (not a test): ``python benchmarks/bench_native_plant.py``.
Prints, in one run, the native plant's cost per aircraft-step for N = 1, 4,
100, 1000 and the cost of one bare ``FGFDMExec.run()`` of JSBSim's c172x at
the same physics rate, and their ratios. Issue 2's targets: at N = 4 no
slower per aircraft-step than bare JSBSim; at N = 1000 at least 10x faster.

Each plant step is one ``step(1)`` call preceded by ``set_controls`` (the
worst case: control at the physics rate), so the Python call overhead is
counted, not hidden behind a batched ``step(n)``. Shared machines are noisy:
the bare-JSBSim and native measurements alternate in short blocks, and the
fastest block of each is kept, so both see the same machine.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable

import jsbsim
from bench_actuators_delay import block_us, plant_stepper  # benchmarks/ is sys.path[0]

PHYSICS_HZ = 120.0
REPEATS = 7


def bare_jsbsim_stepper() -> Callable[[int], None]:
    """A function running n bare ``run()`` of the stock c172x in cruise."""
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    # c172x ships <output> directives: send their CSV to a scratch folder, then mute them
    fdm.set_output_path(tempfile.mkdtemp(prefix="bench_c172x_"))
    fdm.load_model("c172x")
    fdm.disable_output()
    fdm.set_dt(1.0 / PHYSICS_HZ)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1

    def run(n: int) -> None:
        for _ in range(n):
            fdm.run()

    run(200)
    return run


def main() -> None:
    bare = bare_jsbsim_stepper()
    print(f"{'N':>6} {'bare JSBSim us/step':>20} {'native us/aircraft-step':>24} "
          f"{'JSBSim / native':>16}")
    for n in (1, 4, 100, 1000):
        native = plant_stepper("native", n, "ideal", elevator_offset_rad=0.0)
        steps = max(20, int(2e4 / n))
        b, m = [], []
        for _ in range(REPEATS):
            b.append(block_us(bare, 2000))
            m.append(block_us(native, steps) / n)
        print(f"{n:>6} {min(b):>20.2f} {min(m):>24.3f} {min(b) / min(m):>15.1f}x")
    print("targets: N=4 ratio >= 1 (no slower than bare JSBSim); N=1000 ratio >= 10")


if __name__ == "__main__":
    main()
