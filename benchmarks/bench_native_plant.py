"""Native plant cost per aircraft-step, beside a bare JSBSim step of a stock aircraft.

Run by hand (not a test): ``python benchmarks/bench_native_plant.py``.
Prints, in one run, the native plant's cost per aircraft-step for N = 1, 4,
100, 1000 and the cost of one bare ``FGFDMExec.run()`` of JSBSim's c172x at
the same physics rate, and their ratios. Issue 2's targets: at N = 4 no
slower per aircraft-step than bare JSBSim; at N = 1000 at least 10x faster.

Each plant step is one ``step(1)`` call preceded by ``set_controls`` (the
worst case: control at the physics rate), so the Python call overhead is
counted, not hidden behind a batched ``step(n)``.
"""

from __future__ import annotations

import tempfile
import time

import jsbsim
import numpy as np

from xrae_jsbsim.native_model import NativeModel
from xrae_jsbsim.native_plant import NativePlant
from xrae_jsbsim.trim import trim

PHYSICS_HZ = 120.0


def bare_jsbsim_us(steps: int = 20000) -> float:
    """Microseconds per bare ``run()`` of the stock c172x in cruise."""
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    # c172x ships <output> directives: send their CSV to a scratch folder, then mute them
    scratch = tempfile.mkdtemp(prefix="bench_c172x_")
    fdm.set_output_path(scratch)
    fdm.load_model("c172x")
    fdm.disable_output()
    fdm.set_dt(1.0 / PHYSICS_HZ)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    for _ in range(200):
        fdm.run()
    t0 = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return (time.perf_counter() - t0) / steps * 1e6


def native_us_per_aircraft_step(n: int) -> float:
    """Microseconds per aircraft-step of the native plant with N aircraft."""
    op = trim(NativeModel())
    plant = NativePlant(op, n, PHYSICS_HZ)
    u = np.tile(op.controls, (n, 1))
    plant.set_controls(u)
    plant.step(1)  # compile / warm up
    steps = max(50, int(2e5 / n))
    t0 = time.perf_counter()
    for _ in range(steps):
        plant.set_controls(u)
        plant.step(1)
    elapsed = time.perf_counter() - t0
    return elapsed / (steps * n) * 1e6


def main() -> None:
    bare = bare_jsbsim_us()
    print(f"bare JSBSim c172x run(): {bare:8.2f} us per aircraft-step (yardstick)")
    print(f"{'N':>6} {'native us/aircraft-step':>24} {'JSBSim / native':>16}")
    for n in (1, 4, 100, 1000):
        us = native_us_per_aircraft_step(n)
        print(f"{n:>6} {us:>24.3f} {bare / us:>15.1f}x")
    print("targets: N=4 ratio >= 1 (no slower than bare JSBSim); N=1000 ratio >= 10")


if __name__ == "__main__":
    main()
