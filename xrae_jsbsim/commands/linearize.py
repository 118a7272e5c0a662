"""``xrae-jsbsim linearize``: finite-difference linear models about trim, beside the paper's (3)."""

from __future__ import annotations

import argparse

import numpy as np

from controllers.paper import A_PAPER, B_PAPER
from xrae_jsbsim.analysis.identify import paper_tolerance
from xrae_jsbsim.analysis.linearize import linearize
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.commands._common import add_condition_arguments, format_matrix, print_json
from xrae_jsbsim.plants.registry import derivative_model

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``linearize`` subcommand."""
    p = sub.add_parser("linearize", help="linearize about trim and compare with the paper's (3)")
    add_condition_arguments(p)
    p.set_defaults(func=run)


def _side_by_side(name: str, ours: np.ndarray, paper: np.ndarray, rows, cols) -> str:
    diff = ours - paper
    tol = np.vectorize(paper_tolerance)(paper)
    worst = float(np.max(np.abs(diff) / tol))
    return "\n".join([
        f"{name} (ours)", format_matrix(ours, rows, cols),
        f"{name} (paper (3))", format_matrix(paper, rows, cols),
        f"{name} difference (ours - paper); worst |diff| / max(0.5 %, 0.002) = {worst:.2f}",
        format_matrix(diff, rows, cols),
    ])


def run(args: argparse.Namespace) -> int:
    """Linearize and print the models."""
    model = derivative_model(args.plant)
    lin = linearize(model, trim(model, args.airspeed, args.altitude))
    if args.json:
        print_json(lin.as_dict())
        return 0
    lon, lat = lin.longitudinal, lin.lateral
    op = lin.operating_point
    print(f"{op.plant} plant linearized at {op.airspeed_mps:g} m/s, {op.height_m:g} m; "
          "states are deviations from trim")
    states = ", ".join(f"{s} [{u}]" for s, u in zip(lon.states, lon.state_units, strict=True))
    inputs = ", ".join(f"{s} [{u}]" for s, u in zip(lon.inputs, lon.input_units, strict=True))
    print(f"states {states}; inputs {inputs}")
    print()
    print(_side_by_side("A", lon.A, A_PAPER, lon.states, lon.states))
    print()
    print(_side_by_side("B", lon.B, B_PAPER, lon.states, lon.inputs))
    print()
    print("height row h_dot = C_h x:")
    print(format_matrix(lin.height_row[None, :], ["h"], lon.states))
    print()
    ours = lon.eigenvalues()
    ref = np.linalg.eigvals(A_PAPER)
    ref = ref[np.lexsort((ref.imag, ref.real))]
    print("eigenvalues (ours | paper):")
    for a, b in zip(ours, ref, strict=True):
        print(f"  {a.real:+9.4f} {a.imag:+9.4f}j   |   {b.real:+9.4f} {b.imag:+9.4f}j")
    print()
    print("lateral model, states " + ", ".join(lat.states) + "; inputs " + ", ".join(lat.inputs))
    print(format_matrix(lat.A, lat.states, lat.states))
    print(format_matrix(lat.B, lat.states, lat.inputs))
    ev = lat.eigenvalues()
    print("lateral eigenvalues: " + ", ".join(f"{e.real:+.4f}{e.imag:+.4f}j" for e in ev))
    return 0
