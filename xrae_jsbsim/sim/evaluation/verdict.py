"""The stability verdict of a run: the certificate of every loop flown and the flight's growth.

A run flies one loop per set of links lost: the graph before the first
link change, and after each cut or restore of the scenario
(:func:`loop_intervals`). Each loop's certificate is the design service's
sampled-data certificate with those links lost, at the command delay flown
(``Design.sampled_data(lost)``; :func:`flown_loops`), and it governed the
interval ``[t0_s, t1_s)`` until the next change. The flight's evidence is
the growth test and the limit cycles of :mod:`.growth` and the checks of
:func:`~.metrics.flight_checks` (divergence, failsafe, not settled).

:func:`stability_verdict` combines them:

========================  ======================  ===============================
certificates              flight                  verdict (``stable``)
========================  ======================  ===============================
one unstable              grows or fails a check  "unstable" (False)
one unstable              not (yet)               "unstable by the model" (False)
stable or unknown         a limit cycle only      "limit cycle" (False)
stable or unknown         grows or fails a check  "unstable from the flight" (False)
all stable                nothing against         "stable" (True)
none known                nothing against         "no certificate" (None)
any                       run too short           "too short to judge" (None)
========================  ======================  ===============================

A run too short to judge (:func:`~.growth.too_short_reason`) can still be
found unstable: only "stable" needs the length.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from xrae_jsbsim.sim.evaluation.growth import GROWTH_WINDOW_S, response_growth
from xrae_jsbsim.sim.evaluation.summary_types import GrowthTest, LimitCycle, LoopCertificate
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.scenario import Scenario

__all__ = ["Certify", "flown_loops", "growth_line", "loop_intervals", "stability_verdict"]

#: The design's certificate with the given links lost (``Design.sampled_data``), or None.
Certify = Callable[[list[tuple[int, int]]], Mapping[str, Any] | None]


def loop_intervals(scenario: Scenario, end_s: float
                   ) -> list[tuple[float, float, list[tuple[int, int]]]]:
    """``(t0_s, t1_s, lost_links)`` of each loop flown up to ``end_s``, in time order.

    A link is lost from its cut's ``at_s`` until its ``restore_s`` (either
    direction counts: the certificate treats a link as lost or not);
    consecutive intervals with the same links lost are one loop.
    """
    cuts = scenario.comms.cuts
    times = sorted({0.0, float(end_s)}
                   | {c.at_s for c in cuts if c.at_s < end_s}
                   | {c.restore_s for c in cuts if math.isfinite(c.restore_s)
                      and c.restore_s < end_s})
    out: list[tuple[float, float, list[tuple[int, int]]]] = []
    for a, b in itertools.pairwise(times):
        if b <= a:
            continue
        lost = sorted({(min(c.link), max(c.link)) for c in cuts if c.at_s <= a < c.restore_s})
        if out and out[-1][2] == lost:
            out[-1] = (out[-1][0], b, lost)
        else:
            out.append((a, b, lost))
    return out


def flown_loops(scenario: Scenario, record: RunRecord, certify: Certify | None,
                elevator_trim_rad: float, w_trim_mps: float, end_s: float
                ) -> tuple[LoopCertificate, ...]:
    """Each loop flown up to ``end_s`` with its certificate and the growth test over it."""
    end = float(end_s)
    out = []
    for t0, t1, lost in loop_intervals(scenario, end):
        cert = None if certify is None else certify(lost)
        radius = None if cert is None else float(
            cert["spectral_radius_after_faults"] if lost else cert["spectral_radius"])
        growth = GrowthTest.from_dict(response_growth(record, elevator_trim_rad, w_trim_mps,
                                                      t0, t1))
        out.append(LoopCertificate(
            t0_s=t0, t1_s=t1, lost_links=tuple(tuple(e) for e in lost), spectral_radius=radius,
            command_delay_s=None if cert is None else float(cert["command_delay_s"]),
            stable=None if radius is None else bool(radius < 1.0), growth=growth))
    return tuple(out)


def growth_line(g: GrowthTest, where: str) -> str:
    """One line naming a growth: the signal, the agent, the ratio and the factor per window."""
    rms = " -> ".join(f"{v:.3g}" for v in g.window_rms)
    per = "" if g.factor_per_window is None else f", x{g.factor_per_window:.2f} per window"
    return (f"response grows {where}: agent {g.agent} {g.signal} RMS x{g.ratio:.2f} against "
            f"the early windows{per} ({GROWTH_WINDOW_S:g} s windows: {rms})")


def _model_lines(loops: Sequence[LoopCertificate], stable_design: bool | None) -> list[str]:
    lines = []
    for c in loops:
        if c.stable is False:
            lost = ", ".join(f"{i}-{j}" for i, j in c.lost_links) or "none"
            delay = "" if c.command_delay_s is None else f" at {1e3 * c.command_delay_s:.2f} ms"
            lines.append(f"certificate unstable for {c.t0_s:g}-{c.t1_s:g} s (links lost: "
                         f"{lost}): spectral radius {c.spectral_radius:.4f}{delay}")
    if stable_design is False and not lines:
        lines.append("design model unstable (spectral abscissa >= 0)")
    return lines


def _cycle_line(c: LimitCycle) -> str:
    return (f"limit cycle: agent {c.agent} {c.surface} at {c.frequency_hz:.2f} Hz, amplitude "
            f"{c.amplitude_rad:.3f} rad ({math.degrees(c.amplitude_rad):.1f} deg), at a limit "
            f"{100 * c.at_limit_fraction:.0f} % of the samples")


def stability_verdict(flight_reasons: Sequence[str], stable_design: bool | None,
                      loops: Sequence[LoopCertificate], growth: GrowthTest,
                      cycles: Sequence[LimitCycle], too_short: str | None
                      ) -> tuple[bool | None, str, tuple[str, ...]]:
    """``(stable, verdict, reasons)`` of the table in the module docstring."""
    model = _model_lines(loops, stable_design)
    grown = [growth_line(c.growth, f"in {c.t0_s:g}-{c.t1_s:g} s") for c in loops
             if c.growth.growing]
    if growth.growing and not grown:
        grown.append(growth_line(growth, "over the run"))
    flight = list(flight_reasons) + grown
    cycling = [_cycle_line(c) for c in cycles]
    if model and (flight or cycling):
        return False, "unstable", tuple(model + flight + cycling)
    if model:
        return False, "unstable by the model", (*model, "the flight has not (yet) grown "
                                                "within the run")
    if flight:
        return False, "unstable from the flight", tuple(flight + cycling)
    if cycling:
        return False, "limit cycle", tuple(cycling)
    if too_short is not None:
        return None, "too short to judge", (too_short,)
    known = stable_design is not None or any(c.stable is not None for c in loops)
    if not known:
        return None, "no certificate", ("no certificate of the controller and no reason "
                                        "against stability in the flight",)
    return True, "stable", ()
