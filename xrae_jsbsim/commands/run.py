"""``xrae-jsbsim run SCENARIO``: run a scenario file and write its results.

Runs every variant of the scenario on every plant it lists (or on
``--plant``) through the MAVLink simulation loop, and writes into ``--out``
(default ``results/<scenario name>``): ``timeseries.csv`` (one per run when
there are several: ``timeseries_<plant>-<variant>.csv``), ``summary.json``,
the figures and ``manifest.json``, atomically (:mod:`xrae_jsbsim.sim.results`).
A bad scenario file or override is one line ``FILE: key.path: what is wrong``
on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from xrae_jsbsim.sim.plots import write_figures
from xrae_jsbsim.sim.results import ResultWriter, add_runs, manifest
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import (
    PLANT_NAMES,
    TRANSPORT_KINDS,
    Scenario,
    ScenarioError,
    expand_variants,
    load_scenario,
)

__all__ = ["register", "run", "transport_overrides"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario file (MAVLink in-process by default) and write its results",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("scenario", type=Path, metavar="SCENARIO", help="scenario TOML file")
    parser.add_argument("--plant", choices=PLANT_NAMES, default=None,
                        help="run on this plant only (default: the scenario's plants)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: results/<scenario name>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY.PATH=VALUE",
                        help="override a scenario key; VALUE is parsed as TOML (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")
    parser.add_argument("--transport", choices=TRANSPORT_KINDS, default=None,
                        help="inprocess (MAVLink lockstep, default), udp (MAVLink on "
                        "127.0.0.1), direct (laws called without MAVLink)")
    parser.add_argument("--gcs-port", type=int, default=None, metavar="N",
                        help="udp: ground-station port on 127.0.0.1 (default 14550)")
    parser.add_argument("--realtime", nargs="?", type=float, const=1.0, default=None,
                        metavar="FACTOR",
                        help="pace the run at FACTOR x real time (default 1 when given)")
    parser.set_defaults(func=run)


def transport_overrides(args: argparse.Namespace) -> list[str]:
    """``--set`` strings for the transport options given on the command line."""
    out = []
    if args.transport is not None:
        out.append(f'transport.kind="{args.transport}"')
    if args.gcs_port is not None:
        out.append(f"transport.gcs_port={int(args.gcs_port)}")
    if args.realtime is not None:
        out.append(f"transport.realtime_factor={float(args.realtime)!r}")
    return out


def _line(r: RunResult) -> str:
    f = r.summary["formation"]
    ratio = r.summary["sim_to_wall_ratio"]
    sa = f["spectral_abscissa_after_faults"]
    return (f"  {r.plant:7s} {r.scenario.variant or '-':18s} "
            f"max |height error| {f['max_abs_final_height_error_m']:9.2e} m  "
            f"max |airspeed error| {f['max_abs_final_airspeed_error_mps']:9.2e} m/s  "
            f"abscissa {'n/a' if sa is None else format(sa, '+.3f')} 1/s  "
            f"{'settled' if f['settled'] else 'NOT settled'}  "
            f"{ratio:6.1f}x real time"
            + (f"  {faults} CONTROLLER FAULTS" if (faults := f["controller_faults"]["total"])
               else ""))


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code."""
    try:
        scenario: Scenario = load_scenario(args.scenario,
                                           [*args.overrides, *transport_overrides(args)])
        variants = expand_variants(scenario)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    plants = [args.plant] if args.plant else list(scenario.plants)
    out = args.out if args.out is not None else Path("results") / scenario.name
    progress = not args.quiet and sys.stderr.isatty()
    results = [run_scenario(v, p, progress=progress) for v in variants for p in plants]
    with ResultWriter(out) as writer:
        runs = add_runs(writer, results)
        figures = write_figures(results, writer.path)
        seeds = {"seed": scenario.seed, "comms.seed": scenario.comms.seed,
                 "disturbances.turbulence.seed": scenario.disturbances.turbulence.seed}
        writer.json("manifest.json", manifest([args.scenario], seeds, extra={
            "overrides": list(args.overrides), "plants": plants,
            "files": sorted({*writer.names, "manifest.json", "summary.json"})}))
        writer.json("summary.json", {"scenario": scenario.name, "source": str(args.scenario),
                                     "figures": figures, "runs": runs})
        writer.commit()
    if not args.quiet:
        print(f"{scenario.name}: {len(results)} run(s) -> {out}")
        for r in results:
            print(_line(r))
    for r in results:  # faults are warnings even with --quiet: the run did not go as designed
        for line in r.summary["formation"]["controller_faults"].get("last", []):
            print(f"warning: {r.scenario.label} on {r.plant}: controller fault, {line}",
                  file=sys.stderr)
    return 0
