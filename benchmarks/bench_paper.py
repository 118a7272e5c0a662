"""Wall time of ``xrae-jsbsim paper`` and each scenario's simulated-time / wall-time ratio.

Part 1 runs the command as a user does (a fresh ``xrae-jsbsim paper``
process, so imports and JIT caches count) ``--repeat`` times and keeps the
fastest wall time (target of issue 6: at most 20 s on this 2-core machine).
Part 2 runs every shipped scenario (paper scenarios, the gust field, the
100-agent grid) on each of its plants in this process, one run at a time,
and prints simulated seconds per wall second of the simulation loop, side by
side for the MAVLink in-process transport and direct law calls (targets:
the paper scenarios at least 50x on the native plant, the 100-agent grid at
least 10x).

Run: ``python benchmarks/bench_paper.py [--repeat 2] [--skip-command] [--skip-jsbsim]
[--grid-duration S]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import expand_variants, load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FILES = ("paper_fig3_4_linear", "paper_fig5_6_nonlinear", "paper_fig7_link_loss", "gust_field",
         "grid_100_native")


def command_wall_time(repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            proc = subprocess.run(["xrae-jsbsim", "paper", "--out", out], capture_output=True,
                                  text=True, check=False)
            wall = time.perf_counter() - start
        if proc.returncode != 0:
            print(proc.stdout, proc.stderr, file=sys.stderr)
            raise SystemExit(f"xrae-jsbsim paper exited with {proc.returncode}")
        best = min(best, wall)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--skip-command", action="store_true")
    parser.add_argument("--skip-jsbsim", action="store_true")
    parser.add_argument("--grid-duration", type=float, default=None,
                        help="simulated seconds of the 100-agent grid run (default: the file's)")
    args = parser.parse_args()
    if not args.skip_command:
        wall = command_wall_time(args.repeat)
        print(f"xrae-jsbsim paper: {wall:.1f} s wall (best of {args.repeat}; target <= 20 s)")
    print(f"{'scenario':40s} {'plant':7s} {'sim s':>6s} {'MAVLink':>9s} {'direct':>9s}")
    for name in FILES:
        extra = ([f"duration_s={args.grid_duration}"]
                 if name.startswith("grid") and args.grid_duration else [])
        base = load_scenario(SCENARIOS / f"{name}.toml", extra)
        for variant in expand_variants(base):
            for plant in variant.plants:
                if plant == "jsbsim" and args.skip_jsbsim:
                    continue
                ratios = []
                for transport in ("inprocess", "direct"):
                    s = load_scenario(SCENARIOS / f"{name}.toml",
                                      [*extra, f'transport.kind="{transport}"'])
                    s = next(v for v in expand_variants(s) if v.variant == variant.variant)
                    r = run_scenario(s, plant)
                    ratios.append(s.duration_s / r.wall_time_s)
                print(f"{variant.label:40s} {plant:7s} {variant.duration_s:6.0f} "
                      f"{ratios[0]:8.1f}x {ratios[1]:8.1f}x")


if __name__ == "__main__":
    main()
