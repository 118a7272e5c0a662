"""``xrae-jsbsim run SCENARIO``: run a scenario file and write its results.

Runs every variant of the scenario on every plant it lists (or on
``--plant``) through the MAVLink simulation loop, and writes into ``--out``
(default ``results/<scenario name>``): ``timeseries.csv`` and the Tacview
recording ``flight.acmi`` (one of each per run when there are several:
``timeseries_<plant>-<variant>.csv``, ``flight_<plant>-<variant>.acmi``),
``summary.json``, the figures and ``manifest.json``, atomically
(:mod:`xrae_jsbsim.sim.results`).
Exit codes (:mod:`xrae_jsbsim.commands.exit_codes`, the README's table): 0
every run completed and clean; 2 a bad scenario file or override (one line
``FILE: key.path: what is wrong`` on stderr); 3 a run diverged (a state
became non-finite, left the flight envelope or hit the terrain: its results
are written, its ``outcome`` in summary.json says which aircraft, when and
why); 4 every run completed, but with controller faults, a vehicle in
failsafe or refused hostile frames (0 with ``--allow-faults``); 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from xrae_jsbsim.commands._common import bounded_float, finite_float
from xrae_jsbsim.commands.exit_codes import (
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_DIVERGED,
    EXIT_FAULTS,
    EXIT_OK,
    EXIT_UNSTABLE,
    exit_code_help,
)
from xrae_jsbsim.faults import CONTROLLER_FAULT_KINDS
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.scenario import (
    MAX_REALTIME_FACTOR,
    MIN_REALTIME_FACTOR,
    TRANSPORT_KINDS,
    Scenario,
    ScenarioError,
    expand_variants,
    load_scenario,
)
from xrae_jsbsim.vehicle_limits import AGENT_PORT_BASE

if TYPE_CHECKING:
    from xrae_jsbsim.sim.evaluation.summary_types import (
        ClaimsSummary,
        RefusedClaimant,
        RefusedSender,
    )
    from xrae_jsbsim.sim.runner import RunResult, RunStatus

__all__ = ["BENIGN_REJECTIONS", "EXIT_DIVERGED", "EXIT_FAULTS", "MAX_CONNECT_TIMEOUT_S",
           "MAX_TICK_TIMEOUT_S", "add_signing_arguments", "claim_lines",
           "exit_code", "fault_reasons", "flag_overrides", "realtime_factor", "redacted_argv",
           "refused_claimant_line", "refused_sender_lines", "register", "run", "signing_key",
           "startup_line", "token_file",
           "verdict_words"]

#: What running needs and parsing the command line does not (the runner, the MAVLink
#: signing, the results and the figures: pymavlink, scipy, python-control, matplotlib),
#: imported on first use as module attributes (PEP 562), so that ``xrae-jsbsim run
#: bad.toml`` answers at once and a test may still replace ``run_cmd.run_scenario``.
_RUNNING: dict[str, str] = {
    "run_scenario": "xrae_jsbsim.sim.runner",
    "write_figures": "xrae_jsbsim.sim.plots",
    "ResultWriter": "xrae_jsbsim.sim.results",
    "add_runs": "xrae_jsbsim.sim.results",
    "manifest": "xrae_jsbsim.sim.results",
    "key_from_passphrase": "xrae_jsbsim.mavlink.signing",
}


def __getattr__(name: str) -> Any:
    """A name of :data:`_RUNNING`, imported now and kept (``module.name`` afterwards)."""
    module = _RUNNING.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def _running(name: str) -> Any:
    """``name`` of :data:`_RUNNING` as this module holds it (a test's replacement included)."""
    return getattr(sys.modules[__name__], name)


#: Longest ``--tick-timeout`` [s]. A stopped agent holds a lockstep run at most
#: ``absent_after_ticks`` (3) ticks of it, 30 s, before it is lost and no longer waited for.
MAX_TICK_TIMEOUT_S = 10.0
#: Longest ``--connect-timeout`` [s] (one hour): the wait for agents that never identify.
MAX_CONNECT_TIMEOUT_S = 3600.0
#: Default and longest ``--status-every`` [s]: wall time between two status lines
#: (``sim.runner.STATUS_EVERY_S``, repeated here so parsing imports no runner).
STATUS_EVERY_S = 10.0
MAX_STATUS_EVERY_S = 3600.0

#: Kinds of ``formation.mavlink_rejected`` that a delaying link makes of honest frames
#: (a command that arrived too late or after a newer one); every other kind refused is
#: a hostile or broken frame (unsigned, bad signature, replay, wrong source, malformed...).
BENIGN_REJECTIONS: frozenset[str] = frozenset({"stale", "out_of_order", "total"})

#: An agent's MAVLink component id (MAV_COMP_ID_ONBOARD_COMPUTER, ``mavlink.protocol.
#: AGENT_COMPID``), written out: parsing the command line imports no pymavlink.
AGENT_COMPONENT_ID = 191


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario file (MAVLink in-process by default) and write its results",
        description=__doc__.split("\n\n")[0] + "\n\n" + exit_code_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    parser.add_argument("--gcs-port-per-vehicle", action="store_true", default=None,
                        help="udp: one ground-station port per vehicle, N + i for vehicle i "
                        "(sets transport.gcs_port_per_vehicle = true)")
    parser.add_argument("--tlog", choices=("on", "off"), default=None,
                        help="write every MAVLink frame to the results folder's "
                        "telemetry.tlog (default: the scenario's transport.tlog, on)")
    parser.add_argument("--status-every", type=bounded_float(0.0, MAX_STATUS_EVERY_S, True),
                        default=STATUS_EVERY_S, metavar="S",
                        help="when stderr is not a terminal: a one-line status (simulated "
                        "time, real-time factor, faults) every S s of wall time (default "
                        f"{STATUS_EVERY_S:g})")
    parser.add_argument("--realtime", nargs="?", type=realtime_factor, const=1.0, default=None,
                        metavar="FACTOR",
                        help=f"pace the run at FACTOR x real time, {MIN_REALTIME_FACTOR:g} to "
                        f"{MAX_REALTIME_FACTOR:g} (default 1 when given)")
    parser.add_argument("--allow-large-runs", action="store_true",
                        help="run past the size limits of docs/scenarios.md (sets "
                        "allow_large_runs = true)")
    parser.add_argument("--allow-faults", action="store_true",
                        help=f"exit 0, not {EXIT_FAULTS}, when a run completed with controller "
                        "faults, vehicles in failsafe or refused frames (a run that expects "
                        "them: a fault-injection test)")
    add_signing_arguments(parser)
    add_external_arguments(parser)
    parser.set_defaults(func=run)


def add_external_arguments(parser: argparse.ArgumentParser) -> None:
    """``--agents external`` and its options (docs/controllers.md, "External agents")."""
    parser.add_argument("--agents", choices=("inprocess", "external"), default="inprocess",
                        help="external: run the vehicles and the network only; each agent is "
                        "a separate process on UDP port BASE + i (xrae-jsbsim agent, or yours)")
    parser.add_argument("--lockstep", action="store_true",
                        help="external: advance a tick when every agent's command arrived "
                        "(the default unless --realtime)")
    parser.add_argument("--agent-port-base", type=int, default=AGENT_PORT_BASE, metavar="N",
                        help=f"external: vehicle i's agent port is N + i (default "
                        f"{AGENT_PORT_BASE}; 0 = ephemeral ports, printed)")
    parser.add_argument("--tick-timeout", type=bounded_float(0.0, MAX_TICK_TIMEOUT_S, True),
                        default=1.0, metavar="S",
                        help="external lockstep: wall time to wait for a tick's command [s], "
                        f"above 0 and at most {MAX_TICK_TIMEOUT_S:g} (default 1): an agent "
                        "that stops holds the run at most 3 ticks of it, then is lost")
    parser.add_argument("--connect-timeout",
                        type=bounded_float(0.0, MAX_CONNECT_TIMEOUT_S, True), default=60.0,
                        metavar="S", help="external: wall time to wait for every agent to "
                        f"identify [s], above 0 and at most {MAX_CONNECT_TIMEOUT_S:g} "
                        "(default 60)")
    parser.add_argument("--agent-token-file", type=Path, default=None, metavar="FILE",
                        help="external, unsigned: write the agents' tokens here, mode 0600 "
                        "(default: OUT.agent-tokens beside the results folder; removed at "
                        "the end)")


def token_file(args: argparse.Namespace, out: Path) -> Path:
    """Where an external run writes its agents' tokens: ``--agent-token-file``, or
    ``OUT.agent-tokens`` beside the results folder ``out`` (docs/controllers.md)."""
    given = getattr(args, "agent_token_file", None)
    return Path(given) if given is not None else out.parent / f"{out.name}.agent-tokens"


def external_settings(args: argparse.Namespace, out: Path | None = None) -> object | None:
    """The :class:`~xrae_jsbsim.sim.external.ExternalSettings` of the arguments, or None.

    ``out``: the results folder (the agents' token file goes beside it)."""
    if args.agents != "external":
        if args.lockstep:
            raise ScenarioError("--lockstep", "", "--lockstep needs --agents external")
        return None
    from xrae_jsbsim.sim.external import ExternalSettings

    if args.lockstep and args.realtime is not None:
        raise ScenarioError("--lockstep", "", "choose --lockstep or --realtime, not both")
    return ExternalSettings(port_base=args.agent_port_base, lockstep=args.realtime is None,
                            tick_timeout_s=args.tick_timeout,
                            connect_timeout_s=args.connect_timeout,
                            token_file=None if out is None else token_file(args, out))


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
    return bytes(_running("key_from_passphrase")(args.signing_passphrase))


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


def flag_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario keys the command line's flags set, as typed overrides ``{key.path: value}``.

    Applied after ``--set`` (a flag wins over a ``--set`` of the same key),
    checked with the file like any key.

    >>> flag_overrides(argparse.Namespace(transport="udp", gcs_port=None, realtime=2.0))
    {'transport.kind': 'udp', 'transport.realtime_factor': 2.0}
    """
    out: dict[str, Any] = {}
    if args.transport is not None:
        out["transport.kind"] = args.transport
    if args.gcs_port is not None:
        out["transport.gcs_port"] = args.gcs_port
    if getattr(args, "gcs_port_per_vehicle", None):
        out["transport.gcs_port_per_vehicle"] = True
    if getattr(args, "tlog", None) is not None:
        out["transport.tlog"] = args.tlog == "on"
    if args.realtime is not None:
        out["transport.realtime_factor"] = args.realtime
    if getattr(args, "allow_large_runs", False):
        out["allow_large_runs"] = True
    if getattr(args, "signing_key_file", None) is not None:
        out["transport.signing_key_file"] = str(Path(args.signing_key_file).resolve())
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


def _status_printer(status: RunStatus) -> None:
    print(status.line("status"), file=sys.stderr, flush=True)


def startup_line(scenario: Scenario, plant: str, tlog_path: Path | None,
                 signed: bool) -> str | None:
    """The line a run prints as it starts: where its telemetry goes (address or one port per
    vehicle), the vehicles and their system ids, signing on or off, the tlog's path; None
    for a run without a UDP ground link.

    >>> from xrae_jsbsim.sim.scenario.loader import scenario_from_dict
    >>> s = scenario_from_dict({"name": "x", "duration_s": 1.0, "transport": {"kind": "udp"}})
    >>> startup_line(s, "linear", Path("out/telemetry.tlog"), False)
    'x on linear: telemetry UDP to 127.0.0.1:14550 (MAVLink 2), vehicles 1-4 (system ids 1, 2, \
3, 4, component 1), signing off, tlog out/telemetry.tlog'
    """
    t = scenario.transport
    if t.kind != "udp":
        return None
    ids = scenario.agents
    if t.gcs_port_per_vehicle:
        where = "UDP one port per vehicle: " + ", ".join(
            f"vehicle {i} to 127.0.0.1:{t.gcs_port + i}" for i in ids)
    else:
        where = f"UDP to 127.0.0.1:{t.gcs_port}"
    signed = signed or bool(t.signing_key_file)
    return (f"{scenario.label} on {plant}: telemetry {where} (MAVLink 2), vehicles "
            f"{ids[0]}-{ids[-1]} (system ids {', '.join(map(str, ids))}, component 1), "
            f"signing {'on' if signed else 'off'}, tlog {tlog_path or 'off'}")


def _print_startup(scenario: Scenario, plant: str, out: Path, n_runs: int,
                   signed: bool) -> None:
    from xrae_jsbsim.sim.results import tlog_name

    key = f"{plant}-{scenario.variant}" if scenario.variant else plant
    tlog = out / tlog_name(key, n_runs) if scenario.transport.tlog else None
    line = startup_line(scenario, plant, tlog, signed)
    if line is not None:
        print(line, flush=True)


def _line(r: RunResult) -> str:
    f = r.run_summary.formation
    ratio = r.run_summary.sim_to_wall_ratio
    sa = f.spectral_abscissa_after_faults
    state = verdict_words(f.stable, f.settled) + (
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
    slots = r.run_summary.slots
    if slots is not None:
        sep = slots.min_separation
        text += (f"\n    slot error peak {slots.errors.peak_3d_m:.3g} m, RMS "
                 f"{slots.errors.rms_3d_m:.3g} m"
                 + ("" if sep is None else f", closest {sep.distance_m:.3g} m at "
                    f"{sep.t_s:g} s (agents {sep.agents[0]}, {sep.agents[1]})"))
    reasons = f.flight_checks.reasons
    if r.divergence is not None:
        text += f"\n    {r.outcome} (agent {r.divergence.agent_id})"
    elif reasons:
        text += "\n    " + "; ".join(reasons)
    elif f.stable is None and "stable_design" in f.null_reasons:
        text += f"\n    stability not judged: {f.null_reasons['stable_design']}"
    return text


def verdict_words(stable: bool | None, settled: bool) -> str:
    """Stability and settling in two words apart: a slow stable law is "stable, not settled".

    >>> verdict_words(True, False), verdict_words(False, True), verdict_words(None, False)
    ('stable, not settled', 'NOT stable, settled', 'stability not judged, not settled')
    """
    judged = {True: "stable", False: "NOT stable", None: "stability not judged"}[stable]
    return f"{judged}, {'settled' if settled else 'not settled'}"


def _load(args: argparse.Namespace) -> tuple[Scenario, list[Scenario]]:
    """The scenario and its variants, each claim's metric path checked against the summary.

    Raises
    ------
    ScenarioError
        A bad file, override or claim path (one line).
    """
    scenario: Scenario = load_scenario(args.scenario, args.overrides, flag_overrides(args))
    variants = expand_variants(scenario)
    if any(v.claims for v in variants):
        from xrae_jsbsim.sim.evaluation.scenario_claims import check_claims

        for v in variants:
            check_claims(v)
    return scenario, variants


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code."""
    try:
        scenario, variants = _load(args)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    plants = [args.plant] if args.plant else list(scenario.plants)
    out = args.out if args.out is not None else Path("results") / scenario.name
    progress = not args.quiet and sys.stderr.isatty()
    key = signing_key(args)
    try:
        external = external_settings(args, out)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    run_scenario, manifest = _running("run_scenario"), _running("manifest")
    status = None if args.quiet or progress else _status_printer
    with _running("ResultWriter")(out) as writer:  # refuses an --out that is not a run's first
        results = []
        for v in variants:
            for p in plants:
                if not args.quiet:
                    _print_startup(v, p, out, len(variants) * len(plants), key is not None)
                results.append(run_scenario(
                    v, p, progress=progress, signing_key=key, external=external,
                    announce=_announce, status=status, status_every_s=args.status_every,
                    tlog=True))
        runs = _running("add_runs")(writer, results)
        figures = _running("write_figures")(results, writer.path)
        seeds = {"seed": scenario.seed, "comms.seed": scenario.comms.seed,
                 "disturbances.turbulence.seed": scenario.disturbances.turbulence.seed,
                 "sensing.seed": scenario.sensing.seed}
        writer.json("manifest.json", manifest([args.scenario], seeds, redacted_argv(sys.argv), {
            "overrides": list(args.overrides), "plants": plants,
            "files": sorted({*writer.names, "manifest.json", "summary.json"})}))
        from xrae_jsbsim.sim.evaluation.scenario_claims import judge_folder
        from xrae_jsbsim.sim.evaluation.summary_types import RunFolderFile

        claims, plants_compared = judge_folder(scenario, results)
        writer.json("summary.json", RunFolderFile(
            scenario=scenario.name, source=str(args.scenario), figures=tuple(figures),
            runs=runs, claims=claims, plants=plants_compared).to_dict())
        writer.commit()
    if not args.quiet:
        print(f"{scenario.name}: {len(results)} run(s) -> {out}")
        for r in results:
            print(_line(r))
        for line in claim_lines(claims):
            print(line)
    _warnings(results)
    return exit_code(scenario.name, results, getattr(args, "allow_faults", False), claims)


def _warnings(results: Sequence[RunResult]) -> None:
    """Lost external agents, refused senders and faults: warnings, even with ``--quiet``."""
    for r in results:
        f = r.run_summary.formation
        for line in () if f.external_agents is None else f.external_agents.events:
            print(f"warning: {r.scenario.label} on {r.plant}: {line}", file=sys.stderr)
        if f.external_agents is not None and f.external_agents.refused_claimants:
            print(f"warning: {r.scenario.label} on {r.plant}: "
                  f"{refused_claimant_line(f.external_agents.refused_claimants)}", file=sys.stderr)
        for line in refused_sender_lines(f.refused_senders or ()):
            print(f"warning: {r.scenario.label} on {r.plant}: {line}", file=sys.stderr)
        for fault in _controller_faults(r):
            print(f"warning: {r.scenario.label} on {r.plant}: controller fault, "
                  f"{fault.line(fault.first)}" + (f" ({fault.count} in all, the last at t = "
                                                  f"{fault.last.t_s:.3f} s; see run.log)"
                                                  if fault.count > 1 else ""), file=sys.stderr)


def refused_claimant_line(claimants: Sequence[RefusedClaimant]) -> str:
    """The one line naming every sender the agent ports refused (sim/port_guard.py)."""
    return "agent ports refused " + "; ".join(
        f"{c.address} as ({c.system_id}, {c.component_id}) at agent {c.agent}'s port: "
        f"{c.frames} frames, {c.reason}" for c in claimants)


def refused_sender_lines(senders: Sequence[RefusedSender]) -> list[str]:
    """One line per agent that sent refused neighbour frames: how many, of which kinds,
    under which ids other than its own, on which links.

    Examples
    --------
    >>> from xrae_jsbsim.sim.evaluation.summary_types import RefusedSender
    >>> rows = [RefusedSender(1, 1, 191, ("agent1->agent2",), {"future_stamp": 3}, 3)]
    >>> print(refused_sender_lines(rows)[0])
    agent 1 sent 3 neighbour frame(s) the network refused (future_stamp 3), on agent1->agent2
    """
    by_agent: dict[int, list[RefusedSender]] = {}
    for s in senders:
        by_agent.setdefault(s.agent, []).append(s)
    out = []
    for agent_id, rows in sorted(by_agent.items()):
        kinds: dict[str, int] = {}
        for s in rows:
            for kind, n in s.by_kind.items():
                kinds[kind] = kinds.get(kind, 0) + n
        other = [f"system {s.system_id} component {s.component_id}" for s in rows
                 if (s.system_id, s.component_id) != (agent_id, AGENT_COMPONENT_ID)]
        links = sorted({k for s in rows for k in s.links})
        out.append(f"agent {agent_id} sent {sum(kinds.values())} neighbour frame(s) the "
                   "network refused (" + ", ".join(f"{k} {n}" for k, n in kinds.items()) + ")"
                   + (", also as " + ", ".join(other) if other else "")
                   + ", on " + ", ".join(links))
    return out


def _controller_faults(r: RunResult) -> list[Any]:
    """The run's controller faults of every kind, one per (kind, agent), earliest first."""
    if r.log is None:
        return []
    found = [f for kind in CONTROLLER_FAULT_KINDS for f in r.log.first_faults(kind)]
    return sorted(found, key=lambda f: f.first.t_s)


def fault_reasons(r: RunResult) -> list[str]:
    """What of run ``r`` makes it a run with faults (:data:`EXIT_FAULTS`): one phrase each.

    Controller faults (a :class:`~controllers.errors.LawError` included), the
    vehicles that were in failsafe, and the frames the vehicles refused other
    than those a delaying link makes (:data:`BENIGN_REJECTIONS`).
    """
    f = r.run_summary.formation
    out: list[str] = []
    if f.controller_faults.total:
        out.append(f"{f.controller_faults.total} controller fault(s)")
    if f.flight_checks.vehicles_in_failsafe:
        out.append(f"vehicle(s) {list(f.flight_checks.vehicles_in_failsafe)} in failsafe "
                   f"({f.failsafe_time_s:.3g} s)")
    refused = {k: n for k, n in (f.mavlink_rejected or {}).items()
               if k not in BENIGN_REJECTIONS and n}
    if refused:
        out.append(f"{sum(refused.values())} refused frame(s) ("
                   + ", ".join(f"{k} {n}" for k, n in refused.items()) + ")")
    return out


def exit_code(name: str, results: list[RunResult], allow_faults: bool = False,
              claims: ClaimsSummary | None = None) -> int:
    """The exit code of the runs of scenario ``name``, each reason on stderr.

    :data:`EXIT_DIVERGED` when a run diverged; else :data:`EXIT_FAULTS` when a run
    had faults (:func:`fault_reasons`) and ``allow_faults`` is false (0 when it is
    true); else :data:`EXIT_UNSTABLE` when a run's verdict is not stable; else
    :data:`EXIT_CHECK_FAILED` when one of the scenario's ``claims`` is not met (each
    failed claim one line on stderr, whatever the code); else 0 (a run too short to
    judge, or a claim that could not be judged on these runs, says so on stderr).
    """
    failed = _claim_lines(name, claims)
    diverged = [(r, r.divergence) for r in results if r.divergence is not None]
    for r, d in diverged:
        print(f"{name}: {r.plant} {r.scenario.variant or '-'}: agent {d.agent_id} "
              f"{d.outcome}", file=sys.stderr)
    if diverged:
        return EXIT_DIVERGED
    faulty = False
    for r in results:
        reasons = fault_reasons(r)
        faulty = faulty or bool(reasons)
        if reasons:
            print(f"{name}: {r.plant} {r.scenario.variant or '-'}: completed with "
                  + "; ".join(reasons) + (" (allowed: --allow-faults)" if allow_faults else
                                          f": exit {EXIT_FAULTS}; --allow-faults expects them"),
                  file=sys.stderr)
    if faulty:  # the verdict of a faulted run is the faults' (failsafe is a reason against it)
        if not allow_faults:
            return EXIT_FAULTS
        return EXIT_CHECK_FAILED if failed else EXIT_OK
    unstable = False
    for r in results:
        f = r.run_summary.formation
        if f.stable is not True:
            why = "; ".join(f.stability_reasons) or f.stability_verdict
            print(f"{name}: {r.plant} {r.scenario.variant or '-'}: "
                  + (f"not stable ({f.stability_verdict}): {why}: exit {EXIT_UNSTABLE}"
                     if f.stable is False else f"stability not judged: {why}"), file=sys.stderr)
            unstable = unstable or f.stable is False
    if unstable:
        return EXIT_UNSTABLE
    return EXIT_CHECK_FAILED if failed else EXIT_OK


def claim_lines(claims: ClaimsSummary | None) -> list[str]:
    """The scenario's claims as ``run`` prints them: a count, then one line each.

    >>> from xrae_jsbsim.sim.evaluation.formation_types import ClaimResult, ClaimsSummary
    >>> c = ClaimResult("apart", "slots.min_separation.distance_m", ">=", 10.0, "", "native",
    ...                 "", 26.1, True,
    ...                 "slots.min_separation.distance_m = 26.1 (needs >= 10): holds")
    >>> for line in claim_lines(ClaimsSummary(True, (c,), ())):
    ...     print(line)
    claims: 1 of 1 hold
      holds    native  -          apart: slots.min_separation.distance_m = 26.1 (needs >= 10)
    """
    if claims is None:
        return []
    held = sum(c.holds for c in claims.judged)
    out = [f"claims: {held} of {len(claims.judged)} hold"
           + (f", {len(claims.not_judged)} not judged" if claims.not_judged else "")]
    out += [f"  {'holds' if c.holds else 'NOT MET':8s} {c.plant:7s} {c.variant or '-':10s} "
            f"{c.name}: {c.measured.rsplit(': ', 1)[0]}" for c in claims.judged]
    return out


def _claim_lines(name: str, claims: ClaimsSummary | None) -> bool:
    """Print each failed claim, and each claim not judged, on stderr; whether one failed."""
    if claims is None:
        return False
    for c in claims.judged:
        if not c.holds:
            print(f"{name}: {c.plant} {c.variant or '-'}: claim not met: {c.name}: "
                  f"{c.measured}: exit {EXIT_CHECK_FAILED}", file=sys.stderr)
    for line in claims.not_judged:
        print(f"{name}: claim not judged: {line}", file=sys.stderr)
    return not claims.all_hold
