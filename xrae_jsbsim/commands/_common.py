"""Pieces several subcommands share: plant choice, JSON output, matrix tables."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Sequence

import numpy as np

from xrae_jsbsim.plants.registry import NONLINEAR_PLANTS

__all__ = [
    "add_condition_arguments",
    "add_plant_argument",
    "bounded_float",
    "bounded_int",
    "finite_float",
    "format_matrix",
    "print_json",
]


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def bounded_float(low: float, high: float, low_open: bool = False) -> Callable[[str], float]:
    """argparse type: a finite float in [low, high] (or (low, high] with ``low_open``)."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if not (low < value if low_open else low <= value) or not value <= high:
            left = "(" if low_open else "["
            raise argparse.ArgumentTypeError(f"{value:g} is outside {left}{low:g}, {high:g}]")
        return value

    return parse


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is outside [{low}, {high}]")
        return value

    return parse


def add_plant_argument(parser: argparse.ArgumentParser) -> None:
    """``--plant native|jsbsim`` (default native)."""
    parser.add_argument("--plant", choices=NONLINEAR_PLANTS, default="native",
                        help="nonlinear plant to use (default: native)")


def add_condition_arguments(parser: argparse.ArgumentParser) -> None:
    """``--plant``, ``--airspeed``, ``--altitude`` and ``--json``: a trim condition."""
    from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M
    from xrae_jsbsim.sim.scenario.limits import MAX_SPEED_MPS, MAX_TRIM_HEIGHT_M

    add_plant_argument(parser)
    parser.add_argument("--airspeed", type=bounded_float(0.0, MAX_SPEED_MPS, low_open=True),
                        default=DEFAULT_AIRSPEED_MPS, metavar="M_S",
                        help=f"true airspeed [m/s], at most {MAX_SPEED_MPS:g} (default 30)")
    parser.add_argument("--altitude", type=bounded_float(-500.0, MAX_TRIM_HEIGHT_M),
                        default=DEFAULT_HEIGHT_M, metavar="M",
                        help="height above mean sea level [m] (default 300)")
    parser.add_argument("--json", action="store_true", help="print JSON")


def print_json(doc: object) -> None:
    """Print ``doc`` as indented JSON."""
    print(json.dumps(doc, indent=2, sort_keys=False))


def format_matrix(M: np.ndarray, rows: Sequence[str], cols: Sequence[str],
                  width: int = 10, digits: int = 4) -> str:
    """A matrix as an aligned text table with row and column names."""
    head = " " * 10 + "".join(f"{c:>{width}}" for c in cols)
    lines = [head]
    for name, row in zip(rows, M, strict=True):
        lines.append(f"{name:>10}" + "".join(f"{v:>{width}.{digits}f}" for v in row))
    return "\n".join(lines)
