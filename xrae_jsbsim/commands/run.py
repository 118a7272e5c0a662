"""``xrae-jsbsim run SCENARIO``: run a scenario file and write its results.

Runs every variant of the scenario on every plant it lists (or on
``--plant``) through the MAVLink simulation loop, and writes into ``--out``
(default ``results/<scenario name>``): ``timeseries.csv`` (one per run when
there are several: ``timeseries_<plant>-<variant>.csv``), ``summary.json``,
the figures and ``manifest.json``, atomically (:mod:`xrae_jsbsim.sim.results`).
Exit codes: 0 every run completed; 2 a bad scenario file or override (one
line ``FILE: key.path: what is wrong`` on stderr); 3 a run diverged (a state
became non-finite or left the flight envelope: its results are written, its
``outcome`` in summary.json says which aircraft, when and why).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from xrae_jsbsim.commands._common import finite_float
from xrae_jsbsim.mavlink.signing import key_from_passphrase
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.plots import write_figures
from xrae_jsbsim.sim.results import ResultWriter, add_runs, manifest
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import (
    TRANSPORT_KINDS,
    Scenario,
    ScenarioError,
    expand_variants,
    load_scenario,
)
from xrae_jsbsim.sim.scenario_checks import MAX_REALTIME_FACTOR, MIN_REALTIME_FACTOR

__all__ = ["EXIT_DIVERGED", "add_signing_arguments", "realtime_factor", "redacted_argv",
           "register", "run", "signing_key", "transport_overrides"]

#: Exit code of a run command whose run diverged (an aircraft left the flight envelope).
EXIT_DIVERGED = 3


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario file (MAVLink in-process by default) and write its results",
        description=__doc__.split("\n\n")[0] + "\n\nexit codes: 0 every run completed; "
        "2 a bad scenario file or override;\n"
        f"  {EXIT_DIVERGED} a run diverged (a state became non-finite or left the flight "
        "envelope;\n  its outcome in summary.json says which aircraft, when and why)",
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
    parser.add_argument("--realtime", nargs="?", type=realtime_factor, const=1.0, default=None,
                        metavar="FACTOR",
                        help=f"pace the run at FACTOR x real time, {MIN_REALTIME_FACTOR:g} to "
                        f"{MAX_REALTIME_FACTOR:g} (default 1 when given)")
    parser.add_argument("--allow-large-runs", action="store_true",
                        help="run past the size limits of docs/scenarios.md (sets "
                        "allow_large_runs = true)")
    add_signing_arguments(parser)
    add_external_arguments(parser)
    parser.set_defaults(func=run)


def add_external_arguments(parser: argparse.ArgumentParser) -> None:
    """``--agents external`` and its options (docs/controllers.md, "External agents")."""
    from xrae_jsbsim.sim.external import DEFAULT_PORT_BASE

    parser.add_argument("--agents", choices=("inprocess", "external"), default="inprocess",
                        help="external: run the vehicles and the network only; each agent is "
                        "a separate process on UDP port BASE + i (xrae-jsbsim agent, or yours)")
    parser.add_argument("--lockstep", action="store_true",
                        help="external: advance a tick when every agent's command arrived "
                        "(the default unless --realtime)")
    parser.add_argument("--agent-port-base", type=int, default=DEFAULT_PORT_BASE, metavar="N",
                        help=f"external: vehicle i's agent port is N + i (default "
                        f"{DEFAULT_PORT_BASE}; 0 = ephemeral ports, printed)")
    parser.add_argument("--tick-timeout", type=float, default=1.0, metavar="S",
                        help="external lockstep: wall time to wait for a tick's command [s]")
    parser.add_argument("--connect-timeout", type=float, default=60.0, metavar="S",
                        help="external: wall time to wait for every agent to identify [s]")


def external_settings(args: argparse.Namespace) -> object | None:
    """The :class:`~xrae_jsbsim.sim.external.ExternalSettings` of the arguments, or None."""
    if args.agents != "external":
        if args.lockstep:
            raise ScenarioError("--lockstep", "", "--lockstep needs --agents external")
        return None
    from xrae_jsbsim.sim.external import ExternalSettings

    if args.lockstep and args.realtime is not None:
        raise ScenarioError("--lockstep", "", "choose --lockstep or --realtime, not both")
    return ExternalSettings(port_base=args.agent_port_base, lockstep=args.realtime is None,
                            tick_timeout_s=args.tick_timeout,
                            connect_timeout_s=args.connect_timeout)


def add_signing_arguments(parser: argparse.ArgumentParser) -> None:
    """``--signing-passphrase`` and ``--signing-key-file`` (MAVLink 2 signing)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--signing-passphrase", default=None, metavar="TEXT",
                       help="sign every MAVLink frame with the key of TEXT (SHA-256, as "
                       "MAVProxy's `signing setup TEXT`); recommended with --transport udp")
    group.add_argument("--signing-key-file", type=Path, default=None, metavar="FILE",
                       help="as --signing-passphrase, with the passphrase on FILE's first "
                       "line (keeps it out of the process list)")


def signing_key(args: argparse.Namespace) -> bytes | None:
    """The key of ``--signing-passphrase`` (None without it; a key file goes in the scenario)."""
    if args.signing_passphrase is None:
        return None
    return key_from_passphrase(args.signing_passphrase)


def redacted_argv(argv: list[str]) -> list[str]:
    """The command line with the value of ``--signing-passphrase`` replaced by ``***``."""
    out: list[str] = []
    hide = False
    for a in argv:
        if hide:
            out.append("***")
            hide = False
        elif a == "--signing-passphrase":
            out.append(a)
            hide = True
        elif a.startswith("--signing-passphrase="):
            out.append("--signing-passphrase=***")
        else:
            out.append(a)
    return out


def transport_overrides(args: argparse.Namespace) -> list[str]:
    """``--set`` strings for the transport options given on the command line."""
    out = []
    if args.transport is not None:
        out.append(f'transport.kind="{args.transport}"')
    if args.gcs_port is not None:
        out.append(f"transport.gcs_port={int(args.gcs_port)}")
    if args.realtime is not None:
        out.append(f"transport.realtime_factor={float(args.realtime)!r}")
    if getattr(args, "allow_large_runs", False):
        out.append("allow_large_runs=true")
    if getattr(args, "signing_key_file", None) is not None:
        path = str(Path(args.signing_key_file).resolve()).replace("\\", "\\\\")
        out.append(f'transport.signing_key_file="{path}"')
    return out


def _sci(x: float | None) -> str:
    return "      n/a" if x is None else f"{x:9.2e}"


def realtime_factor(text: str) -> float:
    """argparse type of ``--realtime``: a factor within the scenario's bounds."""
    value = finite_float(text)
    if not MIN_REALTIME_FACTOR <= value <= MAX_REALTIME_FACTOR:
        raise argparse.ArgumentTypeError(f"{value:g} is outside {MIN_REALTIME_FACTOR:g}.."
                                         f"{MAX_REALTIME_FACTOR:g} x real time")
    return value


def _announce(line: str) -> None:
    print(line, flush=True)


def _line(r: RunResult) -> str:
    f = r.run_summary.formation
    ratio = r.run_summary.sim_to_wall_ratio
    sa = f.spectral_abscissa_after_faults
    state = ("settled" if f.settled else "NOT settled") + (
        ", NOT stable" if f.stable is False else "") + (
        ", saturation-limited" if f.saturation_limited else "")
    faults = f.controller_faults.total
    lost = () if f.external_agents is None else f.external_agents.lost
    text = (f"  {r.plant:7s} {r.scenario.variant or '-':18s} "
            f"max |height error| {_sci(f.max_abs_final_height_error_m)} m  "
            f"max |airspeed error| {_sci(f.max_abs_final_airspeed_error_mps)} m/s  "
            f"abscissa {'n/a' if sa is None else format(sa, '+.3f')} 1/s  "
            f"{state}  {'n/a' if ratio is None else format(ratio, '6.1f')}x real time"
            + (f"  {faults} CONTROLLER FAULTS" if faults else "")
            + (f"  AGENTS LOST: {', '.join(map(str, lost))}" if lost else ""))
    reasons = f.flight_checks.reasons
    if r.divergence is not None:
        text += f"\n    {r.outcome} (agent {r.divergence.agent_id})"
    elif reasons:
        text += "\n    " + "; ".join(reasons)
    return text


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
    key = signing_key(args)
    try:
        external = external_settings(args)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    with ResultWriter(out) as writer:  # refuses an --out that is not a run's before running
        results = [run_scenario(v, p, progress=progress, signing_key=key, external=external,
                                announce=_announce)
                   for v in variants for p in plants]
        runs = add_runs(writer, results)
        figures = write_figures(results, writer.path)
        seeds = {"seed": scenario.seed, "comms.seed": scenario.comms.seed,
                 "disturbances.turbulence.seed": scenario.disturbances.turbulence.seed,
                 "sensing.seed": scenario.sensing.seed}
        writer.json("manifest.json", manifest([args.scenario], seeds, redacted_argv(sys.argv), {
            "overrides": list(args.overrides), "plants": plants,
            "files": sorted({*writer.names, "manifest.json", "summary.json"})}))
        from xrae_jsbsim.sim.evaluation.summary_types import RunFolderFile

        writer.json("summary.json", RunFolderFile(
            scenario=scenario.name, source=str(args.scenario), figures=tuple(figures),
            runs=runs).to_dict())
        writer.commit()
    if not args.quiet:
        print(f"{scenario.name}: {len(results)} run(s) -> {out}")
        for r in results:
            print(_line(r))
    for r in results:  # lost external agents and faults are warnings even with --quiet
        f = r.run_summary.formation
        for line in () if f.external_agents is None else f.external_agents.events:
            print(f"warning: {r.scenario.label} on {r.plant}: {line}", file=sys.stderr)
        for line in f.controller_faults.last:
            print(f"warning: {r.scenario.label} on {r.plant}: controller fault, {line}",
                  file=sys.stderr)
    diverged = [(r, r.divergence) for r in results if r.divergence is not None]
    for r, d in diverged:
        print(f"{scenario.name}: {r.plant} {r.scenario.variant or '-'}: agent {d.agent_id} "
              f"{d.outcome}", file=sys.stderr)
    return EXIT_DIVERGED if diverged else 0
