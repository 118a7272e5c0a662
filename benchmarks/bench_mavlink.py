"""Cost of flying the formation through MAVLink, against direct calls of the same laws.

The 4-agent paper scenario (native plant, integral action, impulses on w at
1 s, a +10 m height step for agent 2 at 2 s) runs ``--duration`` simulated
seconds twice in this process: once with every control action a MAVLink 2
frame through the in-process network, once with the control laws called
directly. Prints the best of ``--repeat`` wall times of each, their ratio
(target of issue 5: at most 1.3), the median ratio of the side-by-side pairs
(less sensitive to load that comes and goes on a shared machine), the
real-time factors and the frames per second through the network.

It also prints the MAVLink path's extra cost per agent-tick (one agent's
share of one control tick) next to what the target allows (0.3 of the direct
cost per agent-tick). benchmarks/bench_mavlink_floor.py measures how low that
extra cost can go in Python.

BLAS runs single-threaded here: OpenBLAS worker threads spin after each call
and add CPU time (not wall time) to whichever path calls BLAS more, which made
the CPU ratio look better than the wall ratio.

Run: ``python benchmarks/bench_mavlink.py [--duration 30] [--repeat 3] [--plant native]
[--signing] [--gcs-telemetry] [--profile]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported (module docstring)

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from xrae_jsbsim.linear_plant import LinearPlant, paper_operating_point  # noqa: E402
from xrae_jsbsim.mavlink import SimulationLoop, key_from_passphrase  # noqa: E402
from xrae_jsbsim.mavlink.formation import paper_laws  # noqa: E402
from xrae_jsbsim.native_plant import NativePlant  # noqa: E402
from xrae_jsbsim.operating_point import OperatingPoint  # noqa: E402
from xrae_jsbsim.plants import derivative_model  # noqa: E402
from xrae_jsbsim.trim import trim  # noqa: E402

PHYSICS_HZ = 120.0
CONTROL_HZ = 40.0
IMPULSES_MPS = (1.0, -0.5, 0.8, -1.2)


def build(plant_name: str, op: OperatingPoint, path: str, signing: bool,
          gcs_telemetry: bool) -> SimulationLoop:
    plant: NativePlant | LinearPlant
    if plant_name == "native":
        plant = NativePlant(op, 4, PHYSICS_HZ)
        emax = plant.data.elevator_max_rad
    else:
        emax = 0.4363
        plant = LinearPlant(op, 4, PHYSICS_HZ, elevator_limits_rad=(-emax, emax))
    key = key_from_passphrase("bench") if signing else None
    return SimulationLoop(plant, paper_laws(op, (-emax, emax)), CONTROL_HZ, path=path,
                          signing_key=key, gcs_telemetry=gcs_telemetry)


def fly(loop: SimulationLoop, duration_s: float) -> tuple[float, float]:
    """Run the scenario; return (wall time, process CPU time) [s] of the loop alone."""
    start, cpu = time.perf_counter(), time.process_time()
    for k in range(round(duration_s * CONTROL_HZ)):
        if k == round(CONTROL_HZ):
            for i, dw in enumerate(IMPULSES_MPS):
                loop.plant.apply_w_impulse(i, dw)
        if k == round(2 * CONTROL_HZ):
            loop.set_reference(2, height_m=110.0)
        loop.step()
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=30.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--plant", choices=("native", "linear"), default="native")
    parser.add_argument("--signing", action="store_true", help="MAVLink 2 signing on")
    parser.add_argument("--gcs-telemetry", action="store_true",
                        help="also send the ground-station streams")
    parser.add_argument("--profile", action="store_true", help="profile one MAVLink run")
    args = parser.parse_args()
    op = (trim(derivative_model("native"), 30.0, 100.0) if args.plant == "native"
          else paper_operating_point())
    best = {"direct": float("inf"), "mavlink": float("inf")}
    best_cpu = dict(best)
    frames = 0
    pair_ratios: list[tuple[float, float]] = []  # (wall, cpu) of each side-by-side pair
    for _ in range(args.repeat):
        pair = {}
        for path in ("direct", "mavlink"):  # side by side, alternating
            loop = build(args.plant, op, path, args.signing, args.gcs_telemetry)
            wall, cpu = fly(loop, args.duration)
            pair[path] = (wall, cpu)
            best[path] = min(best[path], wall)
            best_cpu[path] = min(best_cpu[path], cpu)
            if path == "mavlink":
                frames = sum(c["sent"] for c in loop.network.counters().values())
        pair_ratios.append((pair["mavlink"][0] / pair["direct"][0],
                            pair["mavlink"][1] / pair["direct"][1]))
    ratio = best["mavlink"] / best["direct"]
    agent_ticks = 4 * round(args.duration * CONTROL_HZ)
    print(f"plant {args.plant}, 4 agents, {args.duration:g} s simulated, physics "
          f"{PHYSICS_HZ:g} Hz, control {CONTROL_HZ:g} Hz, signing {args.signing}, "
          f"gcs telemetry {args.gcs_telemetry}")
    for path, wall in best.items():
        print(f"  {path:8s} {wall:7.3f} s wall  {best_cpu[path]:7.3f} s cpu  "
              f"{args.duration / wall:7.1f} x real time  "
              f"{wall / agent_ticks * 1e6:5.1f} us per agent-tick")
    print(f"  frames through the network: {frames} ({frames / best['mavlink']:.0f} per s)")
    print(f"  ratio mavlink / direct: {ratio:.2f} wall, "
          f"{best_cpu['mavlink'] / best_cpu['direct']:.2f} cpu  (target <= 1.3)")
    print(f"  median of the {len(pair_ratios)} side-by-side pairs: "
          f"{statistics.median(r[0] for r in pair_ratios):.2f} wall, "
          f"{statistics.median(r[1] for r in pair_ratios):.2f} cpu")
    direct_tick = best["direct"] / agent_ticks
    extra_us = (best["mavlink"] - best["direct"]) / agent_ticks * 1e6
    print(f"  MAVLink cost per agent-tick: {extra_us:.1f} us; the target allows "
          f"{0.3 * direct_tick * 1e6:.1f} us")
    if args.profile:
        loop = build(args.plant, op, "mavlink", args.signing, args.gcs_telemetry)
        prof = cProfile.Profile()
        prof.runcall(fly, loop, args.duration)
        pstats.Stats(prof).sort_stats("tottime").print_stats(20)


if __name__ == "__main__":
    main()
