"""The paper's Section V: its scenario files, its runs, and its four claims checked on them.

:func:`paper_runs` lists the runs ``xrae-jsbsim paper`` makes (each variant of
each of :data:`PAPER_SCENARIOS` on each of its plants); :func:`evaluate_claims`
checks, on every plant that has the runs a claim needs:

(i)   without integral action the formation is stable and the agents settle
      at different heights (final height spread at least :data:`SPREAD_MIN_M`);
(ii)  with integral action every agent reaches its height demand (|error| <
      :data:`HEIGHT_ERROR_MAX_M` at the end) and its airspeed returns to the trim
      airspeed (|error| <= :data:`AIRSPEED_ERROR_MAX_MPS`);
(iii) the nonlinear responses stay close to the linear ones: RMS of the height
      difference over RMS of the linear height deviation, all agents and
      samples, at most :data:`NRMS_MAX`, for each controller;
(iv)  after the impulse and the link loss of the link-loss scenario (their
      times read from the scenario file's own events) the formation stays
      stable (spectral abscissa with the link lost < 0, settled, frames on the
      link actually dropped) and the impulsed agent recovers (errors as (ii)).

The realistic-aircraft set (:data:`REALISTIC_SCENARIOS`, ``xrae-jsbsim paper
--realistic``) flies the same experiments on the aircraft with its servos,
its motor and a command delay, each with the paper's and the discrete
design: :func:`evaluate_claims_by_design` checks (i), (ii) and (iv) for each
design on its own runs ((iii) needs linear runs, which that set has not).

"Stable" is the run's ``formation.stable``: the design model's spectral
abscissa below zero *and* the flight's own checks (:func:`~xrae_jsbsim.sim.
metrics.flight_checks`: finite and in the envelope, no vehicle in failsafe,
no limit cycle, settled when nothing excites the formation). Every claim
needs every run it reads to be stable. Claim (iii) compares the nonlinear
responses with the linear ones, so it also needs every run it reads to fly
its linear design: not ``formation.saturation_limited`` (elevator or
throttle at a limit more than 10 % of the run). Every claim's ``measured``
names a run that is not stable or is saturation-limited.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.evaluation.metrics import SETTLED_RATE_MPS
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.scenario import Scenario, expand_variants, load_scenario

__all__ = [
    "AIRSPEED_ERROR_MAX_MPS",
    "CLAIM_TEXT",
    "HEIGHT_ERROR_MAX_M",
    "NRMS_MAX",
    "PAPER_SCENARIOS",
    "REALISTIC_SCENARIOS",
    "SINGLE_RUN_CLAIMS",
    "SPREAD_MIN_M",
    "Claim",
    "evaluate_claims",
    "evaluate_claims_by_design",
    "height_nrms",
    "link_loss_events",
    "paper_runs",
    "paper_seeds",
    "scenarios_dir",
    "single_run_claims",
]

#: The claims one run can show on its own (:func:`single_run_claims`).
SINGLE_RUN_CLAIMS: tuple[str, ...] = ("i", "ii", "iv")
#: The paper's scenario files, by role.
PAPER_SCENARIOS: dict[str, str] = {
    "linear": "paper_fig3_4_linear.toml",
    "nonlinear": "paper_fig5_6_nonlinear.toml",
    "link_loss": "paper_fig7_link_loss.toml",
}
#: The paper's experiments on the realistic aircraft (actuators, command delay), by role:
#: each file's variants fly the paper's design and the discrete one.
REALISTIC_SCENARIOS: dict[str, str] = {
    "nonlinear": "realistic/fig5_6_realistic.toml",
    "link_loss": "realistic/fig7_link_loss_realistic.toml",
}
#: (i): smallest final height spread that counts as "different heights" [m]
#: (the paper's Figs. 3 and 5 show spreads of about 0.8 m).
SPREAD_MIN_M = 0.1
#: (ii), (iv): largest |final height error| that counts as "demand reached" [m].
HEIGHT_ERROR_MAX_M = 0.01
#: (ii), (iv): largest |final airspeed error| that counts as "back to trim" [m/s].
AIRSPEED_ERROR_MAX_MPS = 0.05
#: (iii): largest height NRMS of a nonlinear run against the linear one (10 %).
NRMS_MAX = 0.10
CLAIM_TEXT: dict[str, str] = {
    "i": "no integral action: stable, agents settle at different heights",
    "ii": "integral action: height demands reached, airspeed back to 30 m/s",
    "iii": "nonlinear responses close to linear (height NRMS <= 10 %)",
    "iv": "link 1-2 lost after the impulse: stable, agent 1 recovers",
}


def scenarios_dir() -> Path:
    """The checkout's scenarios/ folder (the project is installed editable)."""
    return Path(__file__).resolve().parents[3] / "scenarios"


@dataclass(frozen=True)
class Claim:
    """One claim checked on one plant."""

    claim: str
    plant: str
    holds: bool
    measured: str
    values: dict[str, Any]
    #: The design the runs flew (``controller.design``: "paper" or "discrete").
    design: str = "paper"

    def as_dict(self) -> dict[str, Any]:
        return {"claim": self.claim, "text": CLAIM_TEXT[self.claim], "plant": self.plant,
                "design": self.design, "holds": self.holds, "measured": self.measured,
                "values": self.values}


def paper_runs(directory: Path, plants: Sequence[str], overrides: Sequence[str] = (),
               scenarios: dict[str, str] = PAPER_SCENARIOS) -> list[tuple[str, Scenario, str]]:
    """(role, scenario variant, plant) of every run ``paper`` makes, restricted to ``plants``.

    ``scenarios``: the files by role (:data:`PAPER_SCENARIOS` or :data:`REALISTIC_SCENARIOS`).
    """
    runs: list[tuple[str, Scenario, str]] = []
    for role, name in scenarios.items():
        scenario = load_scenario(directory / name, overrides)
        for variant in expand_variants(scenario):
            runs.extend((role, variant, p) for p in variant.plants if p in plants)
    return runs


def paper_seeds(scenarios: Sequence[Scenario]) -> dict[str, int]:
    """Every seed of ``scenarios``, keyed ``<name>.<key path>`` (for the manifest)."""
    out: dict[str, int] = {}
    for s in scenarios:
        out[f"{s.name}.seed"] = s.seed
        out[f"{s.name}.comms.seed"] = s.comms.seed
        out[f"{s.name}.disturbances.turbulence.seed"] = s.disturbances.turbulence.seed
    return out


def link_loss_events(scenario: Scenario) -> list[tuple[float, str]]:
    """(time [s], label) of the scenario's impulses and link cuts, in time order."""
    marks = [(e.time_s, f"impulse on agent {e.agent}") for e in scenario.disturbances.impulses]
    marks += [(c.at_s, f"link {c.link[0]}-{c.link[1]} lost") for c in scenario.comms.cuts]
    return sorted(marks)


def height_nrms(nonlinear: RunResult, linear: RunResult) -> float:
    """RMS of the height-deviation difference over RMS of the linear height deviation."""
    a = nonlinear.height_m - nonlinear.operating_point.height_m
    b = linear.height_m - linear.operating_point.height_m
    n = min(a.shape[1], b.shape[1])
    a, b = a[:, :n], b[:, :n]
    denom = float(np.sqrt(np.mean(b**2)))
    return float(np.sqrt(np.mean((a - b) ** 2)) / denom) if denom > 0 else math.inf


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def _fixed(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def _flown(r: RunResult) -> str:
    """", sampled-data radius R (d = D ms)": the loop flown (none for a plug-in), caveats."""
    sd = r.run_summary.formation.sampled_data
    text = "" if sd is None else (f", sampled-data radius {sd.spectral_radius:.4f} "
                                  f"(d = {1e3 * sd.command_delay_s:.1f} ms)")
    return text + _caveats(r)


def _stable(r: RunResult) -> bool:
    """Stable in design and flight, and flown on the scenario's own references only.

    A reference changed from outside the scenario (a ground station or a
    script on the UDP port) makes the run no evidence for the paper's claims.
    """
    f = r.run_summary.formation
    return bool(f.stable) and not (f.outside_changes is not None
                                   and f.outside_changes.references)


def _linear(r: RunResult) -> bool:
    """The run flew its linear design: no control at a limit over 10 % of the run."""
    return not r.run_summary.formation.saturation_limited


def _caveats(*runs: RunResult) -> str:
    """", NOT stable in flight" and / or ", saturation-limited" for the runs a claim read."""
    text = "" if all(_stable(r) for r in runs) else ", NOT stable in flight"
    limited = [r.run_summary.formation.flight_checks.max_saturation_fraction
               for r in runs if not _linear(r)]
    if limited:
        text += f", saturation-limited ({100 * max(limited):.0f} % of the run at a limit)"
    return text


class _Runs:
    """The runs of one ``paper`` call, found by role, controller kind and plant."""

    def __init__(self, results: Sequence[tuple[str, RunResult]]) -> None:
        self.results = list(results)

    def find(self, role: str, kind: str | None, plant: str) -> RunResult | None:
        roles = ("linear", "nonlinear") if role == "experiment" else (role,)
        for r_role, r in self.results:
            if r_role in roles and r.plant == plant and (
                    kind is None or r.scenario.controller.kind == kind):
                return r
        return None

    def plants(self) -> list[str]:
        return [p for p in PLANT_NAMES if any(r.plant == p for _, r in self.results)]


def _claim_i(r: RunResult, p: str) -> Claim:
    f = r.run_summary.formation
    sa = f.spectral_abscissa
    ok = (_stable(r) and sa is not None and sa < 0
          and f.max_final_height_rate_mps < SETTLED_RATE_MPS
          and f.final_height_spread_m >= SPREAD_MIN_M)
    return Claim("i", p, ok,
                 f"spread {_fmt(f.final_height_spread_m)} m (>= {SPREAD_MIN_M}),"
                 f" max |dh/dt| {_fmt(f.max_final_height_rate_mps)} m/s "
                 f"(< {SETTLED_RATE_MPS}), abscissa {_fixed(sa)} 1/s"
                 + _flown(r),
                 {"final_height_spread_m": f.final_height_spread_m,
                  "max_final_height_rate_mps": f.max_final_height_rate_mps,
                  "spectral_abscissa": sa, "stable": _stable(r)})


def _claim_ii(r: RunResult, p: str) -> Claim:
    f = r.run_summary.formation
    eh, ev = f.max_abs_final_height_error_m, f.max_abs_final_airspeed_error_mps
    ok = (_stable(r) and eh is not None and eh < HEIGHT_ERROR_MAX_M
          and ev <= AIRSPEED_ERROR_MAX_MPS)
    return Claim("ii", p, ok,
                 f"max |height error| {_fmt(eh)} m (< {HEIGHT_ERROR_MAX_M}), "
                 f"max |airspeed - 30| {_fmt(ev)} m/s (<= {AIRSPEED_ERROR_MAX_MPS})"
                 + _flown(r),
                 {"max_abs_final_height_error_m": eh, "max_abs_final_airspeed_error_mps": ev,
                  "stable": _stable(r)})


def _claim_iii(runs: _Runs, p: str) -> Claim | None:
    values: dict[str, Any] = {}
    read: list[RunResult] = []
    for kind, label in (("distributed", "without"), ("distributed_integral", "with")):
        nl, lin = runs.find("experiment", kind, p), runs.find("experiment", kind, "linear")
        if nl is not None and lin is not None:
            values[f"height_nrms_{label}_integral"] = height_nrms(nl, lin)
            read += [nl, lin]
    if not values:
        return None
    worst = max(values.values())
    ok = all(_stable(r) and _linear(r) for r in read) and worst <= NRMS_MAX
    measured = (", ".join(f"{k.split('_')[2]} integral {100 * v:.2f} %"
                          for k, v in values.items()) + f" (<= {100 * NRMS_MAX:g} %)"
                + _caveats(*read))
    return Claim("iii", p, ok, measured, values)


def _claim_iv(r: RunResult, p: str) -> Claim:
    f = r.run_summary.formation
    events = link_loss_events(r.scenario)
    impulsed = next((e.agent for e in r.scenario.disturbances.impulses), 1)
    a = r.run_summary.agents[str(impulsed)]
    # The direct path cuts links at law level and sends no frames to count.
    direct = r.transport == "direct"
    dropped = None if direct else f.links.neighbour.dropped_cut
    eh = None if a.final_height_error_m is None else abs(a.final_height_error_m)
    ev = abs(a.final_airspeed_error_mps)
    sa = f.spectral_abscissa_after_faults
    ok = (_stable(r) and sa is not None and sa < 0 and f.settled
          and (direct or bool(dropped)) and eh is not None and eh < HEIGHT_ERROR_MAX_M
          and ev <= AIRSPEED_ERROR_MAX_MPS)
    cut = "link cut at law level (direct)" if direct else f"{dropped} frames cut"
    return Claim("iv", p, ok,
                 f"abscissa after loss {_fixed(sa)} "
                 f"1/s, {cut}, agent {impulsed} |height error| {_fmt(eh)} m, "
                 f"|airspeed error| {_fmt(ev)} m/s, peak "
                 f"{_fmt(a.peak_height_deviation_m)} m"
                 + _flown(r),
                 {"spectral_abscissa_after_faults": sa,
                  "frames_cut": dropped, "agent1_final_height_error_m": eh,
                  "agent1_final_airspeed_error_mps": ev,
                  "agent1_peak_height_deviation_m": a.peak_height_deviation_m,
                  "settled": f.settled, "stable": _stable(r), "impulsed_agent": impulsed,
                  "events": [{"time_s": t, "event": e} for t, e in events]})


def single_run_claims(result: RunResult, which: Sequence[str]) -> list[Claim]:
    """Claims ``which`` (of :data:`SINGLE_RUN_CLAIMS`) checked on one run, as ``paper`` does.

    (i) on a run without integral action (stable, settled, agents at different
    heights); (ii) on a run with integral action (stable, every demand reached,
    airspeed back); (iv) on a run with an impulse and a link loss (stable, the
    abscissa with the link lost negative, settled, the impulsed agent recovered).
    Claim (iii) compares two runs and cannot be judged on one.

    Raises
    ------
    XraeError
        A claim not in :data:`SINGLE_RUN_CLAIMS`.
    """
    judges = {"i": _claim_i, "ii": _claim_ii, "iv": _claim_iv}
    unknown = [c for c in which if c not in judges]
    if unknown:
        raise XraeError(f"claim(s) {', '.join(map(repr, unknown))} cannot be judged on one "
                        f"run; choose from {', '.join(SINGLE_RUN_CLAIMS)}")
    return [judges[c](result, result.plant) for c in which]


def evaluate_claims(results: Sequence[tuple[str, RunResult]]) -> list[Claim]:
    """Check claims (i)-(iv) on every plant that has the runs they need (module docstring)."""
    runs = _Runs(results)
    claims: list[Claim] = []
    for p in runs.plants():
        r = runs.find("experiment", "distributed", p)
        if r is not None:
            claims.append(_claim_i(r, p))
        r = runs.find("experiment", "distributed_integral", p)
        if r is not None:
            claims.append(_claim_ii(r, p))
        if p != "linear":
            c = _claim_iii(runs, p)
            if c is not None:
                claims.append(c)
        r = runs.find("link_loss", None, p)
        if r is not None:
            claims.append(_claim_iv(r, p))
    return claims


def evaluate_claims_by_design(results: Sequence[tuple[str, RunResult]]) -> list[Claim]:
    """:func:`evaluate_claims` on the runs of each ``controller.design`` apart, in order met."""
    designs = list(dict.fromkeys(r.scenario.controller.design for _, r in results))
    return [dataclasses.replace(c, design=d) for d in designs for c in evaluate_claims(
        [(role, r) for role, r in results if r.scenario.controller.design == d])]
