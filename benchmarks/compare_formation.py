"""Ours against the two rival formation rules, flown side by side (issue 27 item 5).

The rules: ArduPilot's plane-follow (examples/plane_follow.py) and Paparazzi's
formation (examples/paparazzi_formation.py), both on the same inner loops
(examples/rival_inner.py), against the testbed's own 3D law. Each row is one
rule on one case; the figures, from the run's slot errors (along, cross, up)
and controls:

- ``rms_m``, ``peak_m``: RMS and peak of the slot-error norm over every
  aircraft and tick [m];
- ``worst``: the aircraft with the largest peak;
- ``recovery_s``: after each event (each turn's roll-out, from the frame's
  turn rate, and each link's return, or its cut when never restored), the
  time until every aircraft is within ``--recovery-m`` (1 m, the issue's) of
  its slot and stays there to the end; ``never`` when it is not; ``-``
  without an event;
- ``final_m``: the largest slot-error norm at the run's last tick [m];
- ``effort_deg``: RMS of the surface deflections from trim (elevator,
  aileron, rudder together) [deg]; ``throttle``: RMS of the throttle from trim;
- ``at_limits_s``: time with a surface or the throttle at a limit, per
  aircraft (the mean) [s].

Two sources of runs:

``--scenarios PATH`` (default ``scenarios/formation``): a scenario file, or
every scenario file of a folder, through the testbed's runner
(``xrae_jsbsim.sim.runner.run_scenario``) on ``--plant``, flown with ours
(``--ours KIND``, else the scenario's own ``controller.kind`` unless it
names one of :data:`RIVALS`) and with each of :data:`RIVALS`
(``controller.kind = "plane_follow:factory"``, ...; examples/ on sys.path; on
their default ``[controller.params]``); ``--set KEY=VALUE`` overrides every
run. The seeds are the scenario's, printed per row as
``seed/comms.seed/turbulence.seed``.

``--bare``: the cases of :data:`BARE_CASES` on the bare loop
(benchmarks/formation_bare_loop.py: the native plant, the frame in closed
form with the turn rate stepped in, neighbours one tick late, no noise:
deterministic, no seed).

Both have the reference row ``own slot`` (``rival_inner:own_slot``: each
aircraft flies its own slot on the same inner loops, ``rival_inner.fly_slot``,
and listens to no one): what the inner loops alone make of the slots' motion.

``--out FILE`` writes the table as Markdown (with the command that made it)
between the markers of :data:`BEGIN` and :data:`END` in FILE (``--block NAME``:
the markers of that name, :func:`markers`), appended when FILE has none.

Run by hand (not a test)::

    python benchmarks/compare_formation.py --bare --out docs/formation_rivals.md
    python benchmarks/compare_formation.py --scenarios scenarios/formation --plant native
    python benchmarks/compare_formation.py --ours distributed_3d --scenarios FILE
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for _folder in (ROOT / "examples", ROOT / "benchmarks"):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

__all__ = ["BARE_CASES", "BEGIN", "END", "RIVALS", "Case", "Row", "figures", "main",
           "markdown", "markers", "recovery_s", "rival_overrides", "rollouts_s", "rules",
           "scenario_inputs", "scenario_row", "scenario_rows"]

#: The rival plug-ins and the reference row, by the name the table gives them, and their
#: controller.kind.
RIVALS: dict[str, str] = {"own slot": "rival_inner:own_slot",
                          "plane_follow": "plane_follow:factory",
                          "paparazzi": "paparazzi_formation:factory"}
#: Markers of the table's place in a Markdown file.
BEGIN = "<!-- compare_formation: begin -->"
END = "<!-- compare_formation: end -->"
#: V of four (along, cross, up) [m], ANCHORS.md section 4.
V_SLOTS: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0), (-20.0, -20.0, 0.0), (-20.0, 20.0, 0.0), (-40.0, 40.0, 0.0))
G_MPS2 = 9.80665


@dataclass(frozen=True)
class Case:
    """A bare-loop case: the frame's turn (None: straight) and the link losses."""

    name: str
    duration_s: float
    turn_at_s: float | None = None
    bank_deg: float = 20.0
    turn_deg: float = 90.0
    cuts: tuple[tuple[int, int, float, float], ...] = ()

    def events(self) -> list[tuple[str, float]]:
        """(label, time [s]) of the roll-out and of each link's return."""
        out = []
        if self.turn_at_s is not None:
            w = G_MPS2 * math.tan(math.radians(self.bank_deg)) / 30.0
            out.append(("roll-out", self.turn_at_s + math.radians(self.turn_deg) / w))
        out += [(f"link {i}-{j}", t1) for i, j, _, t1 in self.cuts]
        return out


#: The bare-loop cases: a V of four at 30 m/s, 100 m; the turn at 20 deg bank from 5 s
#: (13.2 s for 90 deg), straight after; link 1-2 lost 3 s in mid-turn (9 s to 12 s).
BARE_CASES: tuple[Case, ...] = (
    Case("V straight", 30.0),
    Case("V 90 deg turn, 20 deg bank", 60.0, turn_at_s=5.0),
    Case("V turn, link 1-2 lost 9-12 s", 60.0, turn_at_s=5.0, cuts=((1, 2, 9.0, 12.0),)),
)


@dataclass(frozen=True)
class Row:
    """One rule on one case (module docstring)."""

    case: str
    rule: str
    seed: str
    rms_m: float
    peak_m: float
    worst: int
    recovery_s: str
    final_m: float
    effort_deg: float
    throttle: float
    at_limits_s: float


def recovery_s(t_s: np.ndarray, norm_m: np.ndarray, from_s: float, within_m: float
               ) -> float | None:
    """Time [s] from ``from_s`` until every aircraft's error norm (N, T) is within
    ``within_m`` and stays there to the end; None when it never does.

    >>> t = np.arange(6.0)
    >>> recovery_s(t, np.array([[3.0, 3.0, 2.0, 0.5, 0.2, 0.1]]), 1.0, 1.0)
    2.0
    """
    after = t_s >= from_s
    outside = np.any(norm_m > within_m, axis=0) & after
    if not after.any():
        return None
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last + 1 >= t_s.size:
        return None
    return float(t_s[last + 1] - from_s)


def figures(case: str, rule: str, seed: str, t_s: np.ndarray, errors_m: np.ndarray,
            controls: np.ndarray, trim: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            events: Sequence[tuple[str, float]], within_m: float) -> Row:
    """A :class:`Row` from slot errors (N, T, 3), controls (N, T, 4: elevator, aileron,
    rudder, throttle), their trim and limits (4,) and the events (label, time [s])."""
    norm = np.linalg.norm(errors_m, axis=2)
    peaks = norm.max(axis=1)
    surfaces = controls[:, :, :3] - trim[:3]
    throttle = controls[:, :, 3] - trim[3]
    at_limit = np.any((controls <= lower + 1e-9) | (controls >= upper - 1e-9), axis=2)
    dt = float(t_s[1] - t_s[0]) if t_s.size > 1 else 0.0
    recoveries = []
    for label, at_s in events:
        r = recovery_s(t_s, norm, at_s, within_m)
        recoveries.append(f"{label}: {'never' if r is None else f'{r:.1f}'}")
    return Row(case, rule, seed, float(np.sqrt(np.mean(norm**2))), float(peaks.max()),
               int(np.argmax(peaks)) + 1, ", ".join(recoveries) or "-",
               float(norm[:, -1].max()),
               math.degrees(float(np.sqrt(np.mean(surfaces**2)))),
               float(np.sqrt(np.mean(throttle**2))),
               float(at_limit.sum(axis=1).mean() * dt))


def _bare_factories() -> dict[str, Callable[[Any], Any]]:
    import paparazzi_formation
    import plane_follow
    import rival_inner

    return {"own slot": rival_inner.own_slot, "plane_follow": plane_follow.factory,
            "paparazzi": paparazzi_formation.factory}


def bare_rows(cases: Sequence[Case], within_m: float) -> list[Row]:
    """Every rule of :func:`_bare_factories` on every case, on the bare loop."""
    import formation_bare_loop as bare

    from controllers.graph import paper_graph

    rows = []
    for case in cases:
        w = G_MPS2 * math.tan(math.radians(case.bank_deg)) / 30.0
        frame = bare.Frame(30.0, 100.0, turn_at_s=case.turn_at_s, turn_rate_rps=w,
                           turn_rad=math.radians(case.turn_deg))
        for rule, factory in _bare_factories().items():
            contexts = bare.native_contexts(paper_graph(), {})
            f = bare.fly(factory, contexts, V_SLOTS, frame, case.duration_s, case.cuts)
            rows.append(figures(case.name, rule, "none", f.t_s, f.slot_errors_m, f.controls,
                                f.trim, f.lower, f.upper,
                                case.events(), within_m))
    return rows


def scenario_rows(where: Path, plant: str, within_m: float,
                  overrides: Sequence[str] = (), ours: str | None = None) -> list[Row]:
    """The scenario file ``where``, or every one of the folder ``where``, each of its
    variants, through the testbed's runner: ours (``ours``, else the scenario's
    ``controller.kind`` unless it names one of :data:`RIVALS`) and each of
    :data:`RIVALS`; ``overrides`` (``--set`` texts) apply to every run."""
    from xrae_jsbsim.sim.scenario import expand_variants, load_scenario

    rows = []
    for path in [where] if where.is_file() else sorted(where.glob("*.toml")):
        base = load_scenario(path, overrides)
        for rule, kind in rules(base.controller.kind, ours).items():
            scenario = base if kind == base.controller.kind else load_scenario(
                path, [*overrides, *rival_overrides(kind)])
            for variant in expand_variants(scenario):
                case = base.name + (f" ({variant.variant})" if variant.variant else "")
                rows.append(scenario_row(variant, case, rule, plant, within_m))
    return rows


def scenario_row(scenario: Any, case: str, rule: str, plant: str, within_m: float) -> Row:
    """One run of ``scenario`` on ``plant`` through the runner, as a :class:`Row`."""
    from xrae_jsbsim.sim.record import FRAME_COLUMNS
    from xrae_jsbsim.sim.runner import run_scenario

    rec = run_scenario(scenario, plant).record
    if rec.slot_errors_m is None:
        raise SystemExit(f"{scenario.source}: no slot errors recorded: not a formation in "
                         "three dimensions (give [formation] a shape or offsets)")
    trim, lower, upper, seed, events = scenario_inputs(scenario, plant)
    if rec.frame is not None:
        rate = rec.frame[:, FRAME_COLUMNS.index("frame_turn_rate_rps")]
        events = [*(("roll-out", t) for t in rollouts_s(rec.time_s, rate)), *events]
    return figures(case, rule, seed, rec.time_s, rec.slot_errors_m, rec.controls, trim,
                   lower, upper, events, within_m)


def rollouts_s(t_s: np.ndarray, turn_rate_rps: np.ndarray) -> list[float]:
    """Times [s] at which the frame's turn rate comes back to zero (each turn's roll-out).

    >>> rollouts_s(np.arange(6.0), np.array([0.0, 0.1, 0.1, 0.0, 0.0, -0.1]))
    [3.0]
    """
    turning = np.abs(turn_rate_rps) > 0.0
    ends = np.flatnonzero(turning[:-1] & ~turning[1:]) + 1
    return [float(t_s[k]) for k in ends]


def rules(scenario_kind: str, ours: str | None) -> dict[str, str]:
    """The rows of a scenario, ``{name: controller.kind}``: ours (``ours``, else the
    scenario's own unless it is one of :data:`RIVALS`), then :data:`RIVALS`.

    >>> list(rules("plane_follow:factory", None))
    ['own slot', 'plane_follow', 'paparazzi']
    >>> rules("distributed_3d", None)["ours (distributed_3d)"]
    'distributed_3d'
    """
    own = ours if ours is not None else scenario_kind
    return {**({} if own in RIVALS.values() else {f"ours ({own})": own}), **RIVALS}


def rival_overrides(kind: str) -> list[str]:
    """The ``--set`` texts that fly ``kind`` instead of the scenario's controller, on the
    rivals' default parameters (ours' ``[controller.params]`` mean nothing to them)."""
    return [f'controller.kind="{kind}"', "controller.params={}"]


def scenario_inputs(scenario: Any, plant: str
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, list[tuple[str, float]]]:
    """What :func:`figures` needs of a scenario besides its record: the trim controls and
    the limits the design gave the laws (4,: elevator, aileron, rudder, throttle), the
    seeds, and the events (each link's return, or its cut when never restored)."""
    from xrae_jsbsim.sim.design import design

    made = design(scenario, plant)
    op, lim = made.operating_point, made.limits
    trim = np.array([op.elevator_rad, 0.0, 0.0, op.throttle])
    lower = np.array([lim.elevator_min_rad, lim.aileron_min_rad, lim.rudder_min_rad,
                      lim.throttle_min])
    upper = np.array([lim.elevator_max_rad, lim.aileron_max_rad, lim.rudder_max_rad,
                      lim.throttle_max])
    seed = (f"{scenario.seed}/{scenario.comms.seed}/"
            f"{scenario.disturbances.turbulence.seed}")
    events = [(f"link {c.link[0]}-{c.link[1]}",
               c.restore_s if math.isfinite(c.restore_s) else c.at_s)
              for c in scenario.comms.cuts]
    return trim, lower, upper, seed, events


def markdown(rows: Sequence[Row], command: str) -> str:
    """The table as Markdown, with the command that produced it."""
    lines = [f"Produced by `{command}`.", "",
             "| case | rule | seed | slot error RMS [m] | peak [m] | worst | recovery [s] | "
             "final [m] | surfaces RMS [deg] | throttle RMS | at limits [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.case} | {r.rule} | {r.seed} | {r.rms_m:.2f} | {r.peak_m:.2f} | "
                     f"{r.worst} | {r.recovery_s} | {r.final_m:.2f} | {r.effort_deg:.2f} | "
                     f"{r.throttle:.3f} | "
                     f"{r.at_limits_s:.2f} |")
    return "\n".join(lines) + "\n"


def markers(block: str = "") -> tuple[str, str]:
    """The begin and end markers of the table named ``block`` ("" = :data:`BEGIN`, :data:`END`).

    >>> markers("scenarios")[0]
    '<!-- compare_formation scenarios: begin -->'
    """
    if not block:
        return BEGIN, END
    return (f"<!-- compare_formation {block}: begin -->",
            f"<!-- compare_formation {block}: end -->")


def _write(path: Path, table: str, block: str = "") -> None:
    """``table`` between the markers of ``block`` in ``path`` (appended when it has none)."""
    begin, end = markers(block)
    text = path.read_text() if path.exists() else ""
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{begin}\n{table}{end}{tail}"
    else:
        text = f"{text}{begin}\n{table}{end}\n"
    path.write_text(text)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bare", action="store_true", help="fly the bare-loop cases")
    parser.add_argument("--scenarios", type=Path, default=None,
                        help="fly this scenario, or every one of this folder, through the "
                        "runner")
    parser.add_argument("--plant", default="native", help="plant of the scenario runs")
    parser.add_argument("--ours", default=None, metavar="KIND",
                        help="controller.kind of our row (default: the scenario's own)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override of every scenario run (TOML value)")
    parser.add_argument("--recovery-m", type=float, default=1.0,
                        help="distance of the recovery criterion [m]")
    parser.add_argument("--out", type=Path, default=None, help="Markdown file to write")
    parser.add_argument("--block", default="", help="name of the table's markers in --out")
    args = parser.parse_args(argv)
    if not args.bare and args.scenarios is None:
        args.scenarios = ROOT / "scenarios" / "formation"
    rows: list[Row] = []
    if args.bare:
        rows += bare_rows(BARE_CASES, args.recovery_m)
    if args.scenarios is not None:
        if not args.scenarios.exists():
            raise SystemExit(f"{args.scenarios}: no such scenario file or folder (--bare "
                             "flies the bare-loop cases instead)")
        rows += scenario_rows(args.scenarios, args.plant, args.recovery_m, args.overrides,
                              args.ours)
    command = "python benchmarks/compare_formation.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    table = markdown(rows, command.strip())
    print(table, end="")
    if args.out is not None:
        _write(args.out, table, args.block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
