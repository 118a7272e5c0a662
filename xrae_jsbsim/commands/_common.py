"""Pieces several subcommands share: plant choice, JSON output, matrix tables."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence

import numpy as np

from xrae_jsbsim.plants.registry import NONLINEAR_PLANTS

__all__ = [
    "add_condition_arguments",
    "add_plant_argument",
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


def add_plant_argument(parser: argparse.ArgumentParser) -> None:
    """``--plant native|jsbsim`` (default native)."""
    parser.add_argument("--plant", choices=NONLINEAR_PLANTS, default="native",
                        help="nonlinear plant to use (default: native)")


def add_condition_arguments(parser: argparse.ArgumentParser) -> None:
    """``--plant``, ``--airspeed``, ``--altitude`` and ``--json``: a trim condition."""
    from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M

    add_plant_argument(parser)
    parser.add_argument("--airspeed", type=finite_float, default=DEFAULT_AIRSPEED_MPS,
                        metavar="M_S", help="true airspeed [m/s] (default 30)")
    parser.add_argument("--altitude", type=finite_float, default=DEFAULT_HEIGHT_M,
                        metavar="M", help="height above mean sea level [m] (default 300)")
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
