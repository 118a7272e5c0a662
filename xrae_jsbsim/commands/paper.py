"""``xrae-jsbsim paper``: reproduce Section V (Figs. 3-7) and check the paper's four claims.

Runs the paper's scenarios (scenarios/paper_fig3_4_linear.toml on the linear
plant, paper_fig5_6_nonlinear.toml, the same experiment, on the native and
JSBSim plants, paper_fig7_link_loss.toml on all three), each controller
variant, through the MAVLink loop; writes the figures, ``summary.json`` and
``manifest.json`` into ``--out`` and prints one line per claim and plant.
The claims, their thresholds and how they are measured are in
:mod:`xrae_jsbsim.sim.evaluation.claims`; a claim holds only on runs that are stable in
flight as well as by design.

``--realistic`` flies the same experiments on the realistic aircraft instead
(scenarios/realistic/: servos, motor and a command delay of one control
tick), each with the paper's design and the discrete one, and reports claims
(i), (ii) and (iv) per design and plant; the figures' names then start with
the design.

``--set KEY=VALUE`` overrides a key of every paper run (the same overrides
as ``run --set``), so the claims can be checked under other conditions:
``--set sensing.model=realistic`` has every agent read its vehicle's onboard
EKF instead of the truth (the table then also gives each run's estimator
consistency), ``--set disturbances.turbulence.model=dryden --set
disturbances.turbulence.severity=moderate`` flies the runs through the
standard's turbulence. A claim that fails is printed FAILS with what was
measured; runs that are not stable or saturation-limited are named below
the table. The overrides are kept in ``manifest.json``.

Exit code 0 when every claim evaluated holds, 1 when one fails (with
``--realistic``: the paper's design fails there, docs/controllers.md), 2 on
bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from xrae_jsbsim.commands._common import bounded_int
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.acmi import run_acmi
from xrae_jsbsim.sim.evaluation.claims import (
    CLAIM_TEXT,
    PAPER_SCENARIOS,
    REALISTIC_SCENARIOS,
    Claim,
    evaluate_claims,
    evaluate_claims_by_design,
    paper_runs,
    paper_seeds,
    scenarios_dir,
)
from xrae_jsbsim.sim.evaluation.summary_types import ClaimRecord, EstimatorConsistency, PaperFile
from xrae_jsbsim.sim.plots import paper_figures
from xrae_jsbsim.sim.results import ResultWriter, manifest
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import TRANSPORT_KINDS, Scenario, ScenarioError

__all__ = ["paper_acmi_name", "register", "run"]


def paper_acmi_name(result: RunResult) -> str:
    """``flight_<scenario>-<variant>-<plant>.acmi``: one paper run's ACMI recording (the
    variant ``base`` when the scenario has none)."""
    s = result.scenario
    return f"flight_{s.name}-{s.variant or 'base'}-{result.plant}.acmi"


def _task(item: tuple[str, Scenario, str]) -> RunResult:
    return run_scenario(item[1], item[2])


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand."""
    parser = subparsers.add_parser(
        "paper",
        help="reproduce Section V (Figs. 3-7) on the linear, native and JSBSim plants",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("--out", type=Path, default=Path("results/paper"),
                        help="output folder (default results/paper)")
    parser.add_argument("--plants", default=",".join(PLANT_NAMES),
                        help=f"comma-separated plants to run (default {','.join(PLANT_NAMES)})")
    parser.add_argument("--transport", choices=TRANSPORT_KINDS, default=None,
                        help="override the scenarios' transport (default inprocess MAVLink)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY.PATH=VALUE",
                        help="override a key of every paper scenario, e.g. physics_hz=40, "
                        "sensing.model=realistic, disturbances.turbulence.model=dryden "
                        "(VALUE is parsed as TOML; repeatable)")
    parser.add_argument("--jobs", type=bounded_int(1, 64), default=min(2, os.cpu_count() or 1),
                        help="runs in parallel processes (default: 2 or the CPU count)")
    parser.add_argument("--scenarios", type=Path, default=None,
                        help="folder with the paper's scenario files (default: the checkout's)")
    parser.add_argument("--realistic", action="store_true",
                        help="the experiments on the realistic aircraft (scenarios/realistic/: "
                        "actuators, one tick of command delay), paper and discrete designs, "
                        "claims per design")
    parser.set_defaults(func=run)


def _run_all(items: Sequence[tuple[str, Scenario, str]], jobs: int) -> list[RunResult]:
    if jobs > 1 and len(items) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            return list(pool.map(_task, items))
    return [_task(item) for item in items]


def _figures(results: Sequence[tuple[str, RunResult]], writer: ResultWriter,
             by_design: bool) -> list[str]:
    """The paper's figures; with ``by_design`` one set per design, named ``DESIGN_...``."""
    if not by_design:
        return paper_figures(results, writer.path)
    names: list[str] = []
    for design in dict.fromkeys(r.scenario.controller.design for _, r in results):
        mine = [(role, r) for role, r in results if r.scenario.controller.design == design]

        def path_for(name: str, prefix: str = design) -> Path:
            return writer.path(f"{prefix}_{name}")

        names += [f"{design}_{n}" for n in paper_figures(mine, path_for)]
    return names


def _write(out: Path, directory: Path, plants: Sequence[str], overrides: Sequence[str],
           items: Sequence[tuple[str, Scenario, str]], results: Sequence[tuple[str, RunResult]],
           claims: Sequence[Claim], t0: float, realistic: bool = False) -> None:
    files = REALISTIC_SCENARIOS if realistic else PAPER_SCENARIOS
    with ResultWriter(out) as writer:
        writer.add_logs([r for _, r in results])
        figures = _figures(results, writer, realistic)
        for _, r in results:  # every run's tracks, for Tacview (sim.acmi)
            writer.text(paper_acmi_name(r), run_acmi(r))
        writer.json("manifest.json", manifest(
            [directory / n for n in files.values()],
            paper_seeds([s for _, s, _ in items]), extra={
                "plants": list(plants), "overrides": list(overrides),
                "files": sorted({*writer.names, "manifest.json", "summary.json"})}))
        writer.json("summary.json", PaperFile(
            all_claims_hold=all(c.holds for c in claims),
            claims=tuple(ClaimRecord.from_dict(c.as_dict()) for c in claims),
            wall_time_s=time.perf_counter() - t0,
            figures=tuple(figures),
            runs={f"{r.scenario.name}/{r.scenario.variant or '-'}/{r.plant}": r.run_summary
                  for _, r in results},
        ).to_dict())
        writer.commit()


def _print(claims: Sequence[Claim], results: Sequence[tuple[str, RunResult]], out: Path,
           wall_s: float, by_design: bool = False) -> None:
    ok = all(c.holds for c in claims)
    print(f"{'claim':5s} {'plant':7s} " + ("design   " if by_design else "")
          + f"{'holds':6s} measured")
    for c in claims:
        print(f"({c.claim}){' ' * (4 - len(c.claim))}{c.plant:7s} "
              + (f"{c.design:8s} " if by_design else "")
              + f"{'holds' if c.holds else 'FAILS':6s} {CLAIM_TEXT[c.claim]}: {c.measured}")
    for _, r in results:
        f = r.run_summary.formation
        name = f"{r.scenario.name}/{r.scenario.variant or '-'}/{r.plant}"
        if r.divergence is not None or f.stable is False:
            why = f.stability_reasons or f.flight_checks.reasons
            print(f"NOT stable ({f.stability_verdict}): {name}: {r.outcome}; "
                  f"{'; '.join(why) or 'design unstable'}")
        elif f.stable is None:
            why = f.stability_reasons or (f.null_reasons.get("stable_design",
                                                             "no design figure"),)
            print(f"stability not judged ({f.stability_verdict}): {name}: {'; '.join(why)}")
        if f.flight_checks.settling_expected and not f.settled and f.stable is not False:
            print(f"not settled (a slow response, not an instability): {name}: "
                  f"|height rate| {f.max_final_height_rate_mps:.3g} m/s at the end")
        if f.saturation_limited:
            print(f"saturation-limited: {name}: elevator/throttle at a limit "
                  f"{100 * f.flight_checks.max_saturation_fraction:.0f} % of the run")
        if (est := f.estimator_consistency) is not None:
            print(f"estimator: {name}: {_nees_line(est)}")
    sims = " ".join(f"{r.scenario.name.removeprefix('paper_')}/{r.scenario.variant or '-'}/"
                    f"{r.plant} {_ratio(r.run_summary.sim_to_wall_ratio)}x" for _, r in results)
    print(f"{len(results)} runs, {len(claims)} claims, "
          f"{'all hold' if ok else 'SOME FAIL'}; {wall_s:.1f} s wall -> {out}")
    print(f"sim/wall per run: {sims}")


def _ratio(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.0f}"


def _nees_line(est: EstimatorConsistency) -> str:
    """Mean NEES of the formation's estimates against its intervals (sim.evaluation.metrics).

    The verdict is the one valid within a run: the agents' average NEES at each
    time against chi2(n N) / N (N agents, N draws); one run cannot show more
    (sim.evaluation.metrics.nees_consistency).
    """
    e, a = est.formation, est.across_agents
    lo, hi = a.interval
    verdict = ("consistent" if a.time_average_inside else
               "OPTIMISTIC: errors outside the reported covariance" if a.time_average > hi
               else "conservative: errors well inside the reported covariance")
    return (f"mean NEES {e.mean_nees:.2f} of {est.error_states}; the {a.runs} agents' average "
            f"inside {lo:.2f}-{hi:.2f} (chi2 of {a.dof} dof / {a.runs}) at "
            f"{100 * a.fraction_inside:.0f} % of the times; "
            f"{100 * e.fraction_above_95:.1f} % of samples above the 95 % point: {verdict}")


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
    overrides = list(getattr(args, "overrides", []) or [])
    if args.transport:
        overrides.append(f'transport.kind="{args.transport}"')
    realistic = bool(getattr(args, "realistic", False))
    try:
        items = paper_runs(directory, plants, overrides,
                           REALISTIC_SCENARIOS if realistic else PAPER_SCENARIOS)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    done = _run_all(items, max(1, int(args.jobs)))
    results = [(role, r) for (role, _, _), r in zip(items, done, strict=True)]
    claims = evaluate_claims_by_design(results) if realistic else evaluate_claims(results)
    _write(args.out, directory, plants, overrides, items, results, claims, t0, realistic)
    _print(claims, results, args.out, time.perf_counter() - t0, realistic)
    return 0 if all(c.holds for c in claims) else 1
