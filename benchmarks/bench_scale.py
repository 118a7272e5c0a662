"""Formations at scale: cost per agent-tick from 4 to 10,000 aircraft (issue 28).

For N = 4, 100, 1,000 and 10,000 X-RAE1s on a grid graph (2x2, 10x10, 25x40,
100x100; d_max <= 4) on the native plant, builds the scenario's controller with
the design service and flies a :class:`~xrae_jsbsim.sim.loop.SimulationLoop`
for a number of control ticks (impulses on w at the first tick of agents 1 and
N), once with the built-in laws batched (:class:`controllers.batch.BatchLaw`,
the default) and once with every law called on its own (the per-agent path,
``LoopConfig(batch=False)``), alternating the two ``--repeat`` times and keeping
the fastest of each. Two configurations:

- ``paper``: the paper's rates and design: 40 Hz control, 120 Hz physics,
  ``design = "paper"`` (rho = 10), ideal actuators;
- ``defaults``: the scenario defaults (discrete design, realistic actuators,
  40 Hz control, 120 Hz physics, their command delay).

Printed per row: the wall time per agent-tick [us] (one agent's share of one
control tick: the law, the plant's three physics steps, the envelope, the
record), the real-time factor, and the batched path's speed-up; beside them, a
bare JSBSim step of the stock c172x at 120 Hz measured in the same run, and the
machine's load average (``os.getloadavg``) before and after. The MAVLink path is a
parameter (``--paths direct,mavlink``): its agents are per-agent until the batched
MAVLink path lands (issue 28 item 2).

Costs are printed as wall time and as the process's CPU time (``time.process_time``):
on a loaded machine the CPU time is the steadier of the two.

``--check`` compares the batched path's CPU cost per agent-tick with the
figures recorded in docs/performance.md (the table after the line
``<!-- bench_scale figures -->``) and exits 1 when one is more than 20 % above
its recorded value (a regression); the machine's load is printed beside, since a
loaded machine reads slower.

Run: ``python benchmarks/bench_scale.py [--sizes 4,100,1000,10000] [--configs paper,defaults]
[--paths direct] [--repeat 3] [--ticks-scale 1.0] [--per-agent-max 1000] [--check]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported (as bench_mavlink)

import argparse  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from bench_native_plant import bare_jsbsim_stepper  # noqa: E402  # benchmarks/ is sys.path[0]

from xrae_jsbsim.mavlink.network import Network  # noqa: E402
from xrae_jsbsim.plants.registry import make_plant  # noqa: E402
from xrae_jsbsim.sim.discrete_design import scenario_actuators  # noqa: E402
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop  # noqa: E402
from xrae_jsbsim.sim.runner import build_controller, operating_point  # noqa: E402
from xrae_jsbsim.sim.scenario import Scenario, scenario_from_dict  # noqa: E402

#: Grid of each formation size (rows, columns).
GRIDS: dict[int, tuple[int, int]] = {4: (2, 2), 100: (10, 10), 1000: (25, 40),
                                     10000: (100, 100)}
#: Control ticks flown at each size (times --ticks-scale): 30 s at N = 4, about 0.1 s of
#: wall time per run on the batched path at the larger sizes.
TICKS: dict[int, int] = {4: 1200, 100: 400, 1000: 120, 10000: 40}
#: The configurations: scenario keys over the defaults.
CONFIGS: dict[str, dict[str, Any]] = {
    "paper": {"control_hz": 40, "physics_hz": 120, "aircraft": {"actuators": "ideal"},
              "controller": {"kind": "distributed_integral", "design": "paper", "rho": 10.0}},
    "defaults": {},
}
#: Control ticks flown before the clock starts.
WARMUP = 2
#: A regression: more than this fraction above the recorded cost per agent-tick.
REGRESSION = 0.20
DOCS = Path(__file__).resolve().parent.parent / "docs" / "performance.md"
MARK = "<!-- bench_scale figures -->"


def scenario(n: int, config: str, path: str) -> Scenario:
    """The benchmark's scenario of ``n`` agents in ``config`` on ``path``."""
    rows, cols = GRIDS[n]
    data: dict[str, Any] = {"name": f"scale_{n}", "duration_s": 1.0, "plants": ["native"],
                            "allow_large_runs": True,
                            "formation": {"graph": f"grid:{rows}x{cols}", "spacing_m": 30.0},
                            "transport": {"kind": "direct" if path == "direct"
                                          else "inprocess"}}
    data.update(CONFIGS[config])
    return scenario_from_dict(data)


def build(s: Scenario, batch: bool) -> SimulationLoop:
    """A loop of ``s`` on the native plant (as the runner builds it, without sensing)."""
    op = operating_point(s, "native")
    controller = build_controller(s, "native")
    plant = make_plant("native", op, s.n_agents, float(s.physics_hz), None,
                       actuators=s.aircraft.actuators,
                       actuator_data=scenario_actuators(s.aircraft))
    edges = sorted({(min(i, j), max(i, j)) for law in controller.laws
                    for i in [law.agent_id] for j in law.neighbours})
    config = LoopConfig(float(s.control_hz),
                        path="direct" if s.transport.kind == "direct" else "mavlink",
                        limits=controller.limits, references=(op.height_m, op.airspeed_mps),
                        command_delay_steps=controller.designed.delay.loop_steps, batch=batch)
    return SimulationLoop(plant, controller.laws, config,
                          network=Network(s.n_agents, edges, with_gcs=True))


def fly(s: Scenario, batch: bool, ticks: int) -> tuple[float, float]:
    """Wall and process CPU time [s] of ``ticks`` control ticks (the build and WARMUP ticks
    not counted: the first ticks touch the record's fresh pages)."""
    loop = build(s, batch)
    loop.plant.apply_w_impulse(0, 1.0)
    loop.plant.apply_w_impulse(s.n_agents - 1, -1.0)
    for _ in range(WARMUP):
        loop.step()
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(ticks):
        if not loop.step():
            raise SystemExit(f"N = {s.n_agents}: the run diverged ({loop.divergence})")
    return time.perf_counter() - start, time.process_time() - cpu


@dataclass
class Row:
    """One size, configuration and path: best wall times [s] of each form."""

    n: int
    config: str
    path: str
    ticks: int
    control_hz: float
    batched_s: float = math.inf
    per_agent_s: float = math.inf
    batched_cpu_s: float = math.inf
    per_agent_cpu_s: float = math.inf

    def us(self, wall_s: float) -> float:
        return wall_s / (self.n * self.ticks) * 1e6

    def rt(self, wall_s: float) -> float:
        return self.ticks / self.control_hz / wall_s


def measure(sizes: list[int], configs: list[str], paths: list[str], repeat: int,
            scale: float, per_agent_max: int) -> list[Row]:
    """Every row, batched and per-agent alternating ``repeat`` times."""
    rows = []
    for config in configs:
        for path in paths:
            for n in sizes:
                s = scenario(n, config, path)
                row = Row(n, config, path, max(4, round(TICKS[n] * scale)), float(s.control_hz))
                for _ in range(repeat):
                    wall, cpu = fly(s, True, row.ticks)
                    row.batched_s, row.batched_cpu_s = (min(row.batched_s, wall),
                                                        min(row.batched_cpu_s, cpu))
                    if n <= per_agent_max:
                        wall, cpu = fly(s, False, row.ticks)
                        row.per_agent_s, row.per_agent_cpu_s = (
                            min(row.per_agent_s, wall), min(row.per_agent_cpu_s, cpu))
                print(_line(row), flush=True)
                rows.append(row)
    return rows


def _line(row: Row) -> str:
    none = math.isinf(row.per_agent_s)
    per = "      n/a       n/a" if none else (f"{row.us(row.per_agent_s):9.2f} "
                                              f"{row.us(row.per_agent_cpu_s):9.2f}")
    per_rt = "      n/a" if none else f"{row.rt(row.per_agent_s):8.2f}x"
    speed = "   n/a" if none else f"{row.per_agent_s / row.batched_s:5.1f}x"
    return (f"{row.config:>9} {row.path:>8} {row.n:>6} {row.ticks:>6} "
            f"{row.us(row.batched_s):9.2f} {row.us(row.batched_cpu_s):9.2f} "
            f"{row.rt(row.batched_s):8.2f}x {per} {per_rt} {speed}")


def bare_jsbsim_us(repeat: int) -> tuple[float, float]:
    """Fastest block of 2000 bare c172x steps at 120 Hz: (wall, CPU) [us/step]."""
    run = bare_jsbsim_stepper()
    wall = cpu = math.inf
    for _ in range(max(3, repeat)):
        start, c = time.perf_counter(), time.process_time()
        run(2000)
        wall = min(wall, (time.perf_counter() - start) / 2000 * 1e6)
        cpu = min(cpu, (time.process_time() - c) / 2000 * 1e6)
    return wall, cpu


def recorded() -> dict[tuple[str, str, int], float]:
    """The batched CPU cost per agent-tick [us] docs/performance.md records, by (config, path,
    N): the fourth column of the table after :data:`MARK`."""
    text = DOCS.read_text()
    if MARK not in text:
        raise SystemExit(f"{DOCS}: no line {MARK!r}: nothing recorded to check against")
    out = {}
    for line in text.split(MARK, 1)[1].splitlines()[2:]:
        m = re.match(r"\|\s*(\w+)\s*\|\s*(\w+)\s*\|\s*([\d,]+)\s*\|\s*([\d.]+)\s*\|", line)
        if m is None:
            if line.strip() and not line.startswith("|"):
                break
            continue
        out[m[1], m[2], int(m[3].replace(",", ""))] = float(m[4])
    return out


def check(rows: list[Row]) -> int:
    """1 when a batched cost is more than REGRESSION above its recorded figure, else 0."""
    figures = recorded()
    bad = 0
    for row in rows:
        want = figures.get((row.config, row.path, row.n))
        if want is None:
            print(f"check: {row.config} {row.path} N = {row.n}: no recorded figure")
            continue
        got = row.us(row.batched_cpu_s)
        verdict = "REGRESSION" if got > (1 + REGRESSION) * want else "ok"
        bad += verdict != "ok"
        print(f"check: {row.config} {row.path} N = {row.n}: {got:.2f} us against "
              f"{want:.2f} us recorded ({100 * (got / want - 1):+.0f} %): {verdict}")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    p.add_argument("--sizes", default="4,100,1000,10000")
    p.add_argument("--configs", default="paper,defaults")
    p.add_argument("--paths", default="direct")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--ticks-scale", type=float, default=1.0)
    p.add_argument("--per-agent-max", type=int, default=10000,
                   help="largest N flown on the per-agent path too")
    p.add_argument("--check", action="store_true")
    a = p.parse_args(argv)
    sizes = [int(v) for v in a.sizes.split(",")]
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"(1, 5, 15 min; {os.cpu_count()} CPUs)")
    wall, cpu = bare_jsbsim_us(a.repeat)
    print(f"bare JSBSim c172x step at 120 Hz: {wall:.2f} us wall, {cpu:.2f} us CPU "
          f"(an agent-tick at 40 Hz control holds 3 physics steps)")
    print(f"{'config':>9} {'path':>8} {'N':>6} {'ticks':>6} {'wall us':>9} {'cpu us':>9} "
          f"{'rt':>9} {'wall us':>9} {'cpu us':>9} {'rt':>9} {'gain':>6}")
    print(f"{'':>31} batched (us per agent-tick, real-time factor) | per-agent | "
          f"wall ratio; best of {a.repeat}")
    rows = measure(sizes, a.configs.split(","), a.paths.split(","), a.repeat, a.ticks_scale,
                   a.per_agent_max)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return check(rows) if a.check else 0


if __name__ == "__main__":
    sys.exit(main())
