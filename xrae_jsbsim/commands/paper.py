"""``xrae-jsbsim paper``: reproduce Section V (Figs. 3-7) and check the paper's four claims.

Runs the paper's scenarios (scenarios/paper_fig3_4_linear.toml on the linear
plant, paper_fig5_6_nonlinear.toml, the same experiment, on the native and
JSBSim plants, paper_fig7_link_loss.toml on all three), each controller
variant, through the MAVLink loop; writes the figures, ``summary.json`` and
``manifest.json`` into ``--out`` and prints one line per claim and plant:

(i)   without integral action the formation is stable (spectral abscissa < 0,
      every |height rate| under 0.01 m/s over the last 2 s) and the agents
      settle at different heights (final height spread at least 0.1 m);
(ii)  with integral action every agent reaches its height demand
      (|error| < 0.01 m at the end) and its airspeed returns to 30 m/s (+/- 0.05);
(iii) the nonlinear responses stay close to the linear ones: RMS of the height
      difference over RMS of the linear height deviation, all agents and
      samples, at most 10 %, for each controller;
(iv)  after the impulse on agent 1 and the loss of link 1-2 the formation
      stays stable (spectral abscissa with the link lost < 0, settled, frames
      on the link actually dropped) and agent 1 recovers (|height error| <
      0.01 m, |airspeed error| <= 0.05 m/s at the end).

Exit code 0 when every claim evaluated holds, 1 when one fails.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xrae_jsbsim.commands._common import bounded_int
from xrae_jsbsim.sim.plots import plot_integral_comparison, plot_link_loss, plot_plant_overlay
from xrae_jsbsim.sim.results import ResultWriter, manifest
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import (
    PLANT_NAMES,
    TRANSPORT_KINDS,
    Scenario,
    ScenarioError,
    expand_variants,
    load_scenario,
)

__all__ = [
    "CLAIM_TEXT",
    "PAPER_SCENARIOS",
    "Claim",
    "evaluate_claims",
    "paper_runs",
    "register",
    "run",
    "scenarios_dir",
]

#: The paper's scenario files, by role.
PAPER_SCENARIOS: dict[str, str] = {
    "linear": "paper_fig3_4_linear.toml",
    "nonlinear": "paper_fig5_6_nonlinear.toml",
    "link_loss": "paper_fig7_link_loss.toml",
}
#: Thresholds of the claims (issue 6, item 5).
SPREAD_MIN_M = 0.1
SETTLED_RATE_MPS = 0.01
HEIGHT_ERROR_MAX_M = 0.01
AIRSPEED_ERROR_MAX_MPS = 0.05
NRMS_MAX = 0.10
CLAIM_TEXT: dict[str, str] = {
    "i": "no integral action: stable, agents settle at different heights",
    "ii": "integral action: height demands reached, airspeed back to 30 m/s",
    "iii": "nonlinear responses close to linear (height NRMS <= 10 %)",
    "iv": "link 1-2 lost after the impulse: stable, agent 1 recovers",
}


def scenarios_dir() -> Path:
    """The checkout's scenarios/ folder (the project is installed editable)."""
    return Path(__file__).resolve().parents[2] / "scenarios"


@dataclass(frozen=True)
class Claim:
    """One claim checked on one plant."""

    claim: str
    plant: str
    holds: bool
    measured: str
    values: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {"claim": self.claim, "text": CLAIM_TEXT[self.claim], "plant": self.plant,
                "holds": self.holds, "measured": self.measured, "values": self.values}


def paper_runs(directory: Path, plants: Sequence[str], overrides: Sequence[str] = ()
               ) -> list[tuple[str, Scenario, str]]:
    """(role, scenario variant, plant) of every run ``paper`` makes, restricted to ``plants``."""
    runs: list[tuple[str, Scenario, str]] = []
    for role, name in PAPER_SCENARIOS.items():
        scenario = load_scenario(directory / name, overrides)
        for variant in expand_variants(scenario):
            runs.extend((role, variant, p) for p in variant.plants if p in plants)
    return runs


def _seeds(scenarios: Sequence[Scenario]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in scenarios:
        out[f"{s.name}.seed"] = s.seed
        out[f"{s.name}.comms.seed"] = s.comms.seed
        out[f"{s.name}.disturbances.turbulence.seed"] = s.disturbances.turbulence.seed
    return out


def _task(item: tuple[str, Scenario, str]) -> RunResult:
    return run_scenario(item[1], item[2])


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def _nrms(nonlinear: RunResult, linear: RunResult) -> float:
    a = nonlinear.height_m - nonlinear.operating_point.height_m
    b = linear.height_m - linear.operating_point.height_m
    n = min(a.shape[1], b.shape[1])
    a, b = a[:, :n], b[:, :n]
    denom = float(np.sqrt(np.mean(b**2)))
    return float(np.sqrt(np.mean((a - b) ** 2)) / denom) if denom > 0 else math.inf


def evaluate_claims(results: Sequence[tuple[str, RunResult]]) -> list[Claim]:
    """Check claims (i)-(iv) on every plant that has the runs they need."""
    def find(role: str, kind: str | None, plant: str) -> RunResult | None:
        for r_role, r in results:
            roles = ("linear", "nonlinear") if role == "experiment" else (role,)
            if r_role in roles and r.plant == plant and (
                    kind is None or r.scenario.controller.kind == kind):
                return r
        return None

    plants = [p for p in PLANT_NAMES if any(r.plant == p for _, r in results)]
    plants = sorted(plants, key=("linear", "native", "jsbsim").index)
    claims: list[Claim] = []
    for p in plants:
        r = find("experiment", "distributed", p)
        if r is not None:
            f = r.summary["formation"]
            ok = (f["spectral_abscissa"] < 0 and f["max_final_height_rate_mps"] < SETTLED_RATE_MPS
                  and f["final_height_spread_m"] >= SPREAD_MIN_M)
            claims.append(Claim("i", p, ok,
                                f"spread {_fmt(f['final_height_spread_m'])} m (>= {SPREAD_MIN_M}),"
                                f" max |dh/dt| {_fmt(f['max_final_height_rate_mps'])} m/s "
                                f"(< {SETTLED_RATE_MPS}), abscissa "
                                f"{f['spectral_abscissa']:.3f} 1/s",
                                {"final_height_spread_m": f["final_height_spread_m"],
                                 "max_final_height_rate_mps": f["max_final_height_rate_mps"],
                                 "spectral_abscissa": f["spectral_abscissa"]}))
        r = find("experiment", "distributed_integral", p)
        if r is not None:
            f = r.summary["formation"]
            eh, ev = f["max_abs_final_height_error_m"], f["max_abs_final_airspeed_error_mps"]
            claims.append(Claim("ii", p, eh < HEIGHT_ERROR_MAX_M and ev <= AIRSPEED_ERROR_MAX_MPS,
                                f"max |height error| {_fmt(eh)} m (< {HEIGHT_ERROR_MAX_M}), "
                                f"max |airspeed - 30| {_fmt(ev)} m/s (<= "
                                f"{AIRSPEED_ERROR_MAX_MPS})",
                                {"max_abs_final_height_error_m": eh,
                                 "max_abs_final_airspeed_error_mps": ev}))
        if p != "linear":
            values = {}
            for kind, label in (("distributed", "without"), ("distributed_integral", "with")):
                nl, lin = find("experiment", kind, p), find("experiment", kind, "linear")
                if nl is not None and lin is not None:
                    values[f"height_nrms_{label}_integral"] = _nrms(nl, lin)
            if values:
                worst = max(values.values())
                claims.append(Claim("iii", p, worst <= NRMS_MAX,
                                    ", ".join(f"{k.split('_')[2]} integral "
                                              f"{100 * v:.2f} %" for k, v in values.items())
                                    + f" (<= {100 * NRMS_MAX:g} %)", values))
        r = find("link_loss", None, p)
        if r is not None:
            f = r.summary["formation"]
            a1 = r.summary["agents"]["1"]
            # The direct path cuts links at law level and sends no frames to count.
            direct = r.transport == "direct"
            dropped = None if direct else f["links"]["neighbour"]["dropped_cut"]
            eh, ev = abs(a1["final_height_error_m"]), abs(a1["final_airspeed_error_mps"])
            ok = (f["spectral_abscissa_after_faults"] < 0 and f["settled"]
                  and (direct or bool(dropped)) and eh < HEIGHT_ERROR_MAX_M
                  and ev <= AIRSPEED_ERROR_MAX_MPS)
            cut = "link cut at law level (direct)" if direct else f"{dropped} frames cut"
            claims.append(Claim("iv", p, ok,
                                f"abscissa after loss {f['spectral_abscissa_after_faults']:.3f} "
                                f"1/s, {cut}, agent 1 |height error| {_fmt(eh)} m, "
                                f"|airspeed error| {_fmt(ev)} m/s, peak "
                                f"{_fmt(a1['peak_height_deviation_m'])} m",
                                {"spectral_abscissa_after_faults":
                                     f["spectral_abscissa_after_faults"],
                                 "frames_cut": dropped, "agent1_final_height_error_m": eh,
                                 "agent1_final_airspeed_error_mps": ev,
                                 "agent1_peak_height_deviation_m": a1["peak_height_deviation_m"],
                                 "settled": f["settled"]}))
    return claims


def _figures(writer: ResultWriter, results: Sequence[tuple[str, RunResult]]) -> list[str]:
    names: list[str] = []
    fig_no = {"linear": (3, 4), "native": (5, 6), "jsbsim": (5, 6)}
    by: dict[tuple[str, str], RunResult] = {}
    for role, r in results:
        by[("link_loss" if role == "link_loss" else "experiment",
            f"{r.plant}:{r.scenario.controller.kind}")] = r
    for p in ("linear", "native", "jsbsim"):
        wo = by.get(("experiment", f"{p}:distributed"))
        wi = by.get(("experiment", f"{p}:distributed_integral"))
        if wo is not None and wi is not None:
            fh, fv = fig_no[p]
            for quantity, number in (("height", fh), ("airspeed", fv)):
                name = f"fig{number}_{quantity}_{p}.png"
                plot_integral_comparison(wo, wi, writer.path(name), quantity)
                names.append(name)
        ll = by.get(("link_loss", f"{p}:distributed_integral"))
        if ll is not None:
            name = f"fig7_link_loss_{p}.png"
            plot_link_loss(ll, writer.path(name), 1, [(9.0, "impulse"), (9.2, "link 1-2 lost")])
            names.append(name)
    for kind, label in (("distributed", "without_integral"),
                        ("distributed_integral", "with_integral")):
        lin = by.get(("experiment", f"linear:{kind}"))
        others = [by[("experiment", f"{p}:{kind}")] for p in ("native", "jsbsim")
                  if ("experiment", f"{p}:{kind}") in by]
        if lin is not None and others:
            name = f"nonlinear_vs_linear_{label}.png"
            plot_plant_overlay(lin, others, writer.path(name))
            names.append(name)
    return names


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand."""
    parser = subparsers.add_parser(
        "paper",
        help="reproduce Section V (Figs. 3-7) on the linear, native and JSBSim plants",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("--out", type=Path, default=Path("results/paper"),
                        help="output folder (default results/paper)")
    parser.add_argument("--plants", default=",".join(("linear", "native", "jsbsim")),
                        help="comma-separated plants to run (default linear,native,jsbsim)")
    parser.add_argument("--transport", choices=TRANSPORT_KINDS, default=None,
                        help="override the scenarios' transport (default inprocess MAVLink)")
    parser.add_argument("--jobs", type=bounded_int(1, 64), default=min(2, os.cpu_count() or 1),
                        help="runs in parallel processes (default: 2 or the CPU count)")
    parser.add_argument("--scenarios", type=Path, default=None,
                        help="folder with the paper's scenario files (default: the checkout's)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns 0 when every claim holds, 1 otherwise, 2 on bad input."""
    t0 = time.perf_counter()
    plants = [p.strip() for p in str(args.plants).split(",") if p.strip()]
    bad = [p for p in plants if p not in PLANT_NAMES]
    if bad or not plants:
        print(f"--plants: unknown plant(s) {bad}; choose from {', '.join(PLANT_NAMES)}",
              file=sys.stderr)
        return 2
    directory = args.scenarios or scenarios_dir()
    overrides = [f'transport.kind="{args.transport}"'] if args.transport else []
    try:
        items = paper_runs(directory, plants, overrides)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    jobs = max(1, int(args.jobs))
    if jobs > 1 and len(items) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            done = list(pool.map(_task, items))
    else:
        done = [_task(item) for item in items]
    results = [(role, r) for (role, _, _), r in zip(items, done, strict=True)]
    claims = evaluate_claims(results)
    ok = all(c.holds for c in claims)
    with ResultWriter(args.out) as writer:
        figures = _figures(writer, results)
        wall = time.perf_counter() - t0
        writer.json("manifest.json", manifest(
            [directory / n for n in PAPER_SCENARIOS.values()],
            _seeds([s for _, s, _ in items]), extra={
                "plants": plants,
                "files": sorted({*writer.names, "manifest.json", "summary.json"})}))
        writer.json("summary.json", {
            "all_claims_hold": ok,
            "claims": [c.as_dict() for c in claims],
            "wall_time_s": wall,
            "figures": figures,
            "runs": {f"{r.scenario.name}/{r.scenario.variant or '-'}/{r.plant}": r.summary
                     for _, r in results},
        })
        writer.commit()
    print(f"{'claim':5s} {'plant':7s} {'holds':6s} measured")
    for c in claims:
        print(f"({c.claim}){' ' * (4 - len(c.claim))}{c.plant:7s} "
              f"{'holds' if c.holds else 'FAILS':6s} {CLAIM_TEXT[c.claim]}: {c.measured}")
    sims = " ".join(f"{r.scenario.name.removeprefix('paper_')}/{r.scenario.variant or '-'}/"
                    f"{r.plant} {r.summary['sim_to_wall_ratio']:.0f}x" for _, r in results)
    print(f"{len(results)} runs, {len(claims)} claims, "
          f"{'all hold' if ok else 'SOME FAIL'}; {wall:.1f} s wall -> {args.out}")
    print(f"sim/wall per run: {sims}")
    return 0 if ok else 1
