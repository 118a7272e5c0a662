"""Campaign throughput on Dask: the same 1,000-variant native-plant campaign on 1 and 2 workers.

Every variant is a real scenario run (scenarios/campaigns/base_impulse.toml
on the native plant, 10 s, one impulse of random size on a random agent at
a random time), measured by the default campaign task, each row fsynced.
Both clusters are up at once and warmed (numba compilation, trim cache on
every worker); the variants are split into blocks and each block runs on
the 1-worker cluster, then on the 2-worker one, so that whatever else the
machine does weighs on both alike. Wall time is summed per cluster from the
first submission of a block to its last stored row. Target: 2 workers at
least 1.7x the throughput of 1 worker on this 2-core machine.

    python benchmarks/bench_campaign.py [--variants 1000] [--duration-s 10]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from xrae_jsbsim.campaigns.campaign import Campaign, campaign_from_dict
from xrae_jsbsim.campaigns.run import Executor, default_task, open_client, result_columns
from xrae_jsbsim.campaigns.store import ResultStore
from xrae_jsbsim.campaigns.task import ScenarioTask

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "campaigns" / "base_impulse.toml"
TARGET_RATIO = 1.7


def bench_campaign(variants: int, duration_s: float) -> Campaign:
    """A random-sampling campaign of ``variants`` native-plant runs."""
    return campaign_from_dict({
        "campaign": {"scenario": str(BASE), "name": "bench"},
        "sweep": {
            "mode": "random", "samples": variants, "seed": 2026,
            "set": {"plant": "native", "duration_s": duration_s},
            "axis": [
                {"key": "disturbances.impulses.0.agent", "name": "agent", "values": [1, 2, 3, 4]},
                {"key": "disturbances.impulses.0.delta_w_mps", "name": "delta_w_mps",
                 "low": 0.5, "high": 15.0},
                {"key": "disturbances.impulses.0.time_s", "name": "impulse_s",
                 "low": 0.5, "high": duration_s / 2},
            ],
        },
        "criterion": {"recover_within_s": duration_s / 2, "after_s": "${impulse_s}"},
    }, source="bench")


def _spin(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def machine_scaling(n: int = 10_000_000) -> float:
    """How much faster 2 processes finish 2 units of pure Python work than 1 does 1 unit x 2.

    1.0 means the second core adds nothing (taken by other load), 2.0 a free second core.
    """
    import multiprocessing

    start = time.perf_counter()
    _spin(n)
    one = time.perf_counter() - start
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1000, 1000])  # start-up outside the clock
        start = time.perf_counter()
        pool.map(_spin, [n, n])
        two = time.perf_counter() - start
    return 2.0 * one / two


def warm_up(client: Any, task: ScenarioTask, overrides: dict[str, Any]) -> None:
    """Compile (numba) and trim on every worker before any clock starts."""
    workers = list(client.scheduler_info()["workers"])
    futures = [client.submit(task, dict(overrides), key=f"warm-{w}", pure=False, workers=[w])
               for w in workers]
    client.gather(futures)


def main() -> int:
    """Run the benchmark and print the figures; exit 1 below the target ratio."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variants", type=int, default=1000)
    parser.add_argument("--duration-s", type=float, default=10.0)
    parser.add_argument("--blocks", type=int, default=4,
                        help="alternate the two clusters over this many blocks of variants")
    args = parser.parse_args()
    campaign = bench_campaign(args.variants, args.duration_s)
    variants = campaign.variants()
    task = default_task(campaign)
    print(f"campaign: {len(variants)} native-plant variants of {args.duration_s:g} s "
          f"(base {BASE.name}); machine: {os.cpu_count()} cores; the 1- and 2-worker "
          f"clusters alternate over {args.blocks} blocks")
    wall = {1: 0.0, 2: 0.0}
    rows = {1: 0, 2: 0}
    failed = {1: 0, 2: 0}
    busy = {1: 0.0, 2: 0.0}
    load_before = os.getloadavg()[0]
    scaling_before = machine_scaling()
    with tempfile.TemporaryDirectory() as tmp, open_client(workers=1) as one, \
            open_client(workers=2) as two:
        clients = {1: one, 2: two}
        stores = {n: ResultStore(Path(tmp) / f"w{n}.csv", result_columns(campaign))
                  for n in clients}
        for client in clients.values():
            warm_up(client, task, dict(variants[0].overrides))
        size = -(-len(variants) // args.blocks)
        for b in range(args.blocks):
            block = variants[b * size:(b + 1) * size]
            for n, client in clients.items():
                ex = Executor(client, task, stores[n], campaign)
                start = time.perf_counter()
                got = ex.run(block)
                wall[n] += time.perf_counter() - start
                rows[n] += len(got)
                failed[n] += sum(1 for r in got.values() if r["status"] != "ok")
                busy[n] += sum(float(r["elapsed_s"] or 0.0) for r in got.values())
    for n in (1, 2):
        print(f"{n} worker{'s' if n > 1 else ' '}: {rows[n]} rows ({failed[n]} failed) in "
              f"{wall[n]:7.1f} s = {rows[n] / wall[n]:6.2f} variants/s, "
              f"{rows[n] * args.duration_s / wall[n]:6.1f} s simulated per s; mean task "
              f"{busy[n] / rows[n]:.3f} s, workers busy {100 * busy[n] / (n * wall[n]):.0f} %")
    print(f"load average (1 min) before {load_before:.2f}, after {os.getloadavg()[0]:.2f}; "
          f"the machine's own 2-process scaling of pure Python work: {scaling_before:.2f}x "
          f"before, {machine_scaling():.2f}x after (2.0 = a free second core)")
    ratio = (rows[2] / wall[2]) / (rows[1] / wall[1])
    verdict = "meets" if ratio >= TARGET_RATIO else "below"
    print(f"throughput ratio 2 workers / 1 worker: {ratio:.2f}x ({verdict} the "
          f"{TARGET_RATIO}x target)")
    return 0 if ratio >= TARGET_RATIO and failed[1] == failed[2] == 0 else 1




if __name__ == "__main__":
    raise SystemExit(main())
