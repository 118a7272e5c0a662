"""``xrae-jsbsim trim``: trim a plant in straight level flight."""

from __future__ import annotations

import argparse
import math

from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.commands._common import add_condition_arguments, print_json
from xrae_jsbsim.plants.registry import derivative_model

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``trim`` subcommand."""
    p = sub.add_parser("trim", help="trim straight level flight (alpha, elevator, throttle)")
    add_condition_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Trim and print the operating point."""
    op = trim(derivative_model(args.plant), args.airspeed, args.altitude)
    if args.json:
        print_json(op.as_dict())
        return 0
    print(f"trim of the {op.plant} plant at {op.airspeed_mps:g} m/s, {op.height_m:g} m (ISA)")
    print(f"  alpha = theta   {op.alpha_rad:+.6f} rad  ({math.degrees(op.alpha_rad):+.4f} deg)")
    elevator_deg = math.degrees(op.elevator_rad)
    print(f"  elevator        {op.elevator_rad:+.6f} rad  ({elevator_deg:+.4f} deg)")
    print(f"  throttle        {op.throttle:.6f}")
    print(f"  U0, W0          {op.u_mps:.4f} m/s, {op.w_mps:+.4f} m/s")
    print(f"  residual        {op.residual:.2e} (largest acceleration left)")
    return 0
