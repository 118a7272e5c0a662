"""``xrae-jsbsim agent --id N SCENARIO --port PORT``: one external agent, the protocol's reference.

It designs agent N's controller from the scenario exactly as an in-process
run does (same trim, same design, same plug-in), and flies it as a separate
process over MAVLink 2 on UDP: it sends HEARTBEATs to its vehicle's agent
port (127.0.0.1:PORT, printed by ``xrae-jsbsim run SCENARIO --agents
external``), each with an AUTH_KEY carrying its token before it (unsigned
runs: from ``--token-file``, the run's token file, or the environment
variable ``XRAE_AGENT_TOKEN``; signed runs need none, the key identifies
the agent), and on each VFR_HUD that closes a tick it answers with its
shared vector (DEBUG_FLOAT_ARRAY) and its SET_ACTUATOR_CONTROL_TARGET, the
in-process :class:`~xrae_jsbsim.mavlink.agent.AgentController` doing the
work. It exits 0 on the run's end-of-run signal (a HEARTBEAT of its vehicle
with ``system_status`` MAV_STATE_POWEROFF, behind a STATUSTEXT "run ended at
T s": docs/mavlink.md, "External agents: the agent contract"), or when its vehicle has been
silent for ``--idle-exit`` seconds after the first frame, or after
``--max-wall`` seconds.
"""

from __future__ import annotations

import argparse
import os
import select
import socket
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from controllers.interface import ControlLimits
from xrae_jsbsim.commands._common import bounded_float, bounded_int
from xrae_jsbsim.commands.run import add_signing_arguments, signing_key
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.protocol import ChannelMap, mavlink2
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.external import frame_msgid
from xrae_jsbsim.sim.port_guard import TOKEN_ENV, TokenFileError, read_token
from xrae_jsbsim.sim.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["register", "run"]

#: Longest --idle-exit or --max-wall the command accepts [s] (one day).
MAX_WALL_S = 86_400.0

_VFR_HUD = 74
_HEARTBEAT = 0
_HEARTBEAT_PERIOD_S = 1.0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``agent`` subcommand."""
    parser = subparsers.add_parser(
        "agent", help="run one external agent (the reference MAVLink agent) against a vehicle "
        "of `run --agents external`", description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", type=Path, metavar="SCENARIO", help="scenario TOML file")
    parser.add_argument("--id", dest="agent_id", type=int, required=True, metavar="N",
                        help="agent (and MAVLink system) id, 1..N")
    parser.add_argument("--port", type=bounded_int(1, 65535), required=True, metavar="PORT",
                        help="the vehicle's agent port on 127.0.0.1")
    parser.add_argument("--plant", choices=PLANT_NAMES, default=None,
                        help="the plant the run flies (trim and design; default: the "
                        "scenario's first)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY.PATH=VALUE", help="the same overrides as the run")
    parser.add_argument("--idle-exit", type=bounded_float(0.0, MAX_WALL_S), default=10.0,
                        metavar="S",
                        help="exit after S s without a frame from the vehicle (default 10)")
    parser.add_argument("--max-wall", type=bounded_float(0.0, MAX_WALL_S), default=3600.0,
                        metavar="S",
                        help="exit after S s of wall time in any case (default 3600)")
    parser.add_argument("--token-file", type=Path, default=None, metavar="FILE",
                        help="the run's agent token file (lines 'I TOKEN', printed by the "
                        f"run; default: the token in ${TOKEN_ENV}); unsigned runs only")
    parser.add_argument("--design-file", type=Path, default=None, metavar="FILE",
                        help="a law file (sim/design/law_file.py): when it holds this "
                        "scenario's design on this plant and passes its checks, the law is "
                        "built from it instead of trimming and designing; otherwise the "
                        "agent designs and writes it there for the next agent")
    add_signing_arguments(parser)
    parser.set_defaults(func=run)


def _build(args: argparse.Namespace) -> AgentController:
    key_file = getattr(args, "signing_key_file", None)  # the run's, as `run` reads it
    scenario = load_scenario(args.scenario, args.overrides, {} if key_file is None else {
        "transport.signing_key_file": str(Path(key_file).resolve())})
    plant = args.plant or scenario.plants[0]
    if not 1 <= args.agent_id <= scenario.n_agents:
        raise ScenarioError(str(args.scenario), "", f"agent {args.agent_id} is not in the "
                            f"formation (agents 1..{scenario.n_agents})")
    law, limits, references = _law(scenario, plant, args.agent_id,
                                   getattr(args, "design_file", None))
    from xrae_jsbsim.sim.runner import signing_key as scenario_key

    key = signing_key(args) or scenario_key(scenario)
    return AgentController(law, ChannelMap.from_limits(limits), key, references, limits)


def _law(scenario: Scenario, plant: str, agent_id: int, design_file: Path | None
         ) -> tuple[Any, ControlLimits, tuple[float, float]]:
    """Agent ``agent_id``'s law, the limits and the initial references: from ``design_file``
    when it holds this design and passes its checks, else designed (and written there)."""
    from xrae_jsbsim.sim.design import design_key
    from xrae_jsbsim.sim.design.law_file import LawFileError, read_law_file, write_law_file

    refused = False
    if design_file is not None and os.path.lexists(design_file):
        try:
            made = read_law_file(design_file, design_key(scenario, plant))
            return made.laws[agent_id - 1], made.limits, made.references
        except LawFileError as exc:
            print(f"agent {agent_id}: design file not used: {exc}; designing",
                  file=sys.stderr)
            refused = True
    from xrae_jsbsim.sim.runner import build_controller

    controller = build_controller(scenario, plant)
    op = controller.designed.operating_point
    if design_file is not None and not refused:
        try:
            write_law_file(design_file, controller.designed)
        except LawFileError as exc:
            print(f"agent {agent_id}: {exc}", file=sys.stderr)
    return (controller.laws[agent_id - 1], controller.limits,
            (op.height_m, op.airspeed_mps))


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code."""
    try:
        token = read_token(args.agent_id, args.token_file)
        ctrl = _build(args)
    except (ScenarioError, TokenFileError) as exc:
        print(str(exc), file=sys.stderr)
        return 2
    if token is None and ctrl.endpoint.signing_key is None:
        print(f"agent {args.agent_id}: no token (--token-file or ${TOKEN_ENV}) and no "
              "signing key: the port of an unsigned run will refuse this agent",
              file=sys.stderr)
    vehicle = ("127.0.0.1", int(args.port))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    hello = _hello(ctrl, token)
    start = last_hb = last_rx = time.monotonic()
    heard = False
    try:
        for frame in hello():
            sock.sendto(frame, vehicle)
        while True:
            now = time.monotonic()
            if now - start > args.max_wall or (heard and now - last_rx > args.idle_exit):
                break
            if now - last_hb >= _HEARTBEAT_PERIOD_S:
                for frame in hello():
                    sock.sendto(frame, vehicle)
                last_hb = now
            ready, _, _ = select.select([sock], [], [], 0.2)
            if not ready:
                continue
            frame, addr = sock.recvfrom(2048)
            if addr != vehicle:
                continue
            heard, last_rx = True, time.monotonic()
            if frame_msgid(frame) == _HEARTBEAT:
                if _is_end_of_run(ctrl, frame, args.agent_id):
                    print(f"agent {args.agent_id}: the run ended", file=sys.stderr)
                    break
                continue
            ctrl.receive(frame)
            if frame_msgid(frame) != _VFR_HUD:
                continue
            out = ctrl.step()
            if out is not None:
                sock.sendto(out[1], vehicle)  # the shared vector first, then the command
                sock.sendto(out[0], vehicle)
    except KeyboardInterrupt:
        return 130
    finally:
        sock.close()
    return 0


def _is_end_of_run(ctrl: AgentController, frame: bytes, agent_id: int) -> bool:
    """Whether ``frame`` is the run's end-of-run signal: a HEARTBEAT of the agent's vehicle
    (system ``agent_id``, component 1; signature checked in a signed run) saying
    MAV_STATE_POWEROFF."""
    return any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == agent_id
               and m.get_srcComponent() == 1
               and m.system_status == mavlink2.MAV_STATE_POWEROFF
               for m in ctrl.endpoint.parse(frame))


def _hello(ctrl: AgentController, token: str | None) -> Callable[[], list[bytes]]:
    """The frames the agent identifies with, each second: AUTH_KEY (its token), HEARTBEAT."""
    hb = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
                                            mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                            mavlink2.MAV_STATE_ACTIVE, 3)
    auth = None if token is None else mavlink2.MAVLink_auth_key_message(token.encode("ascii"))

    def frames() -> list[bytes]:
        out = [] if auth is None else [ctrl.endpoint.encode(auth, 0.0)]
        return [*out, ctrl.endpoint.encode(hb, 0.0)]

    return frames
