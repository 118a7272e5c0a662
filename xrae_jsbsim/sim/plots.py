"""Paper-style figures (PNG, matplotlib's Agg renderer; no display needed).

- :func:`plot_run`: height deviation and airspeed deviation of every agent.
- :func:`plot_integral_comparison`: without and with integral action side by
  side, heights (Figs. 3 and 5) or airspeed deviations (Figs. 4 and 6).
- :func:`plot_link_loss`: agent 1's height and airspeed with the impulse and
  link-loss times marked (Fig. 7).
- :func:`plot_plant_overlay`: the nonlinear plants' heights over the linear
  ones (the "close to linear" claim).
- :func:`track_figures` (a formation in a moving frame only): the top view
  (:func:`plot_top_view`), the side view (:func:`plot_side_view`) and the slot
  errors against time with the run's events (:func:`plot_slot_errors`).

Heights are deviations from the trim height [m], airspeeds deviations from
the trim airspeed [m/s], as the paper plots them. Large formations draw at
most :data:`MAX_LINES` agents in colour (those an event touches first, then
evenly chosen ones) and the rest in light grey, so a figure stays readable.
Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot
state), so plotting is safe from worker threads and processes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from xrae_jsbsim.plants.registry import NONLINEAR_PLANTS, PLANT_NAMES
from xrae_jsbsim.sim.record import FRAME_COURSE
from xrae_jsbsim.sim.scenario import Scenario
from xrae_jsbsim.sim.tracks import RunEvent, Tracks, run_events, tracks_of

if TYPE_CHECKING:
    from xrae_jsbsim.sim.runner import RunResult

__all__ = [
    "MAX_LINES",
    "TRACK_MARKER_EVERY_S",
    "along_track_m",
    "paper_figures",
    "plot_integral_comparison",
    "plot_link_loss",
    "plot_plant_overlay",
    "plot_run",
    "plot_side_view",
    "plot_slot_errors",
    "plot_top_view",
    "track_figures",
    "write_figures",
]

#: Largest number of agents drawn in colour in one axes (the others in light grey).
MAX_LINES = 10
_DPI = 110


def _event_agents(result: RunResult) -> list[int]:
    """Rows of the agents that a disturbance, a reference step or a link cut touches."""
    s = result.scenario
    ids = {e.agent for e in s.disturbances.impulses} | {g.agent for g in s.disturbances.gusts}
    ids |= {r.agent for r in s.references} | {a for c in s.comms.cuts for a in c.link}
    return sorted(result.agent_ids.index(a) for a in ids if a in result.agent_ids)


def _shown(result: RunResult) -> list[int]:
    """Rows to draw in colour: every agent, or (large formations) the touched ones first."""
    n = len(result.agent_ids)
    if n <= MAX_LINES:
        return list(range(n))
    rows = _event_agents(result)[:MAX_LINES]
    for k in np.linspace(0, n - 1, MAX_LINES).round().astype(int):
        if len(rows) >= MAX_LINES:
            break
        if int(k) not in rows:
            rows.append(int(k))
    return sorted(rows)


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=_DPI)
    return path


def _agents(ax: Axes, result: RunResult, series: np.ndarray, style: str = "-",
            label_prefix: str = "agent ") -> None:
    shown = _shown(result)
    others = [k for k in range(len(result.agent_ids)) if k not in shown]
    for n, k in enumerate(others):
        ax.plot(result.time_s, series[k], style, lw=0.5, color="0.8",
                label="other agents" if n == 0 else None)
    for k in shown:
        ax.plot(result.time_s, series[k], style, lw=1.2,
                label=f"{label_prefix}{result.agent_ids[k]}")


def _height_axes(ax: Axes, result: RunResult, title: str) -> None:
    h0 = result.operating_point.height_m
    _agents(ax, result, result.height_m - h0)
    if np.any(result.height_ref_m != h0):
        for k in _shown(result):
            ax.plot(result.time_s, result.height_ref_m[k] - h0, ":", color="0.5", lw=0.8)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("height deviation [m]")
    ax.grid(True, alpha=0.3)


def _airspeed_axes(ax: Axes, result: RunResult, title: str) -> None:
    _agents(ax, result, result.airspeed_mps - result.operating_point.airspeed_mps)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"airspeed - {result.operating_point.airspeed_mps:g} m/s [m/s]")
    ax.grid(True, alpha=0.3)


def _legend(ax: Axes, n: int) -> None:
    ax.legend(fontsize=7, ncol=2 if n > 4 else 1, loc="best")


def plot_run(result: RunResult, path: Path) -> Path:
    """Height and airspeed deviations of every agent of one run."""
    fig = Figure(figsize=(10, 4))
    a1, a2 = fig.subplots(1, 2)
    where = f"{result.scenario.label} on {result.plant}"
    _height_axes(a1, result, f"height responses: {where}")
    _airspeed_axes(a2, result, f"airspeed deviation: {where}")
    _legend(a1, len(result.agent_ids))
    fig.tight_layout()
    return _save(fig, path)


def plot_integral_comparison(without: RunResult, with_: RunResult, path: Path,
                             quantity: str) -> Path:
    """Without (left) and with (right) integral action; ``quantity`` "height" or "airspeed"."""
    if quantity not in ("height", "airspeed"):
        raise ValueError(f"quantity must be 'height' or 'airspeed', got {quantity!r}")
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2, sharey=True)
    draw = _height_axes if quantity == "height" else _airspeed_axes
    what = "height responses" if quantity == "height" else "airspeed deviation"
    draw(axes[0], without, f"{what}, {without.plant}: distributed LQR")
    draw(axes[1], with_, f"{what}, {with_.plant}: distributed LQR with integral action")
    _legend(axes[0], len(without.agent_ids))
    fig.tight_layout()
    return _save(fig, path)


def plot_link_loss(result: RunResult, path: Path, agent: int = 1,
                   marks: Sequence[tuple[float, str]] = ()) -> Path:
    """Height and airspeed of ``agent`` (Fig. 7), with vertical lines at ``marks`` (time, label)."""
    k = result.agent_ids.index(agent)
    op = result.operating_point
    fig = Figure(figsize=(10, 4))
    a1, a2 = fig.subplots(1, 2)
    a1.plot(result.time_s, result.height_m[k] - op.height_m, lw=1.4, label=f"agent {agent}")
    a1.plot(result.time_s, result.height_ref_m[k] - op.height_m, ":", color="0.5",
            label="demand")
    a2.plot(result.time_s, result.airspeed_mps[k] - op.airspeed_mps, lw=1.4,
            label=f"agent {agent}")
    for ax in (a1, a2):
        for n, (t, label) in enumerate(marks):
            ax.axvline(t, color="tab:red", ls="--", lw=0.8)
            ax.text(t, 0.97 - 0.06 * n, f" {label}", transform=ax.get_xaxis_transform(),
                    fontsize=7, va="top", color="tab:red")
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    a1.set_ylabel("height deviation [m]")
    a2.set_ylabel(f"airspeed - {op.airspeed_mps:g} m/s [m/s]")
    a1.set_title(f"agent {agent} height, {result.plant}", fontsize=10)
    a2.set_title(f"agent {agent} airspeed, {result.plant}", fontsize=10)
    a1.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def plot_plant_overlay(linear: RunResult, others: Sequence[RunResult], path: Path) -> Path:
    """Heights of nonlinear runs (solid) over the linear run (dashed black), one axes per plant."""
    fig = Figure(figsize=(5.5 * max(1, len(others)), 4))
    axes = np.atleast_1d(fig.subplots(1, max(1, len(others)), sharey=True))
    for ax, r in zip(axes, others, strict=False):
        h0, h0_lin = r.operating_point.height_m, linear.operating_point.height_m
        _agents(ax, r, r.height_m - h0)
        for k in _shown(linear):
            ax.plot(linear.time_s, linear.height_m[k] - h0_lin, "--", color="k", lw=0.8)
        ax.set_title(f"{r.plant} (solid) vs linear (dashed): {r.scenario.label}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("height deviation [m]")
    _legend(axes[0], len(linear.agent_ids))
    fig.tight_layout()
    return _save(fig, path)


def _marks(scenario: Scenario, agent: int) -> list[tuple[float, str]]:
    marks = [(e.time_s, f"impulse {e.delta_w_mps:+g} m/s")
             for e in scenario.disturbances.impulses if e.agent == agent]
    for c in scenario.comms.cuts:
        if agent in c.link:
            marks.append((c.at_s, f"link {c.link[0]}-{c.link[1]} lost"))
            if c.restore_s < scenario.duration_s:
                marks.append((c.restore_s, "restored"))
    return marks


def write_figures(results: Sequence[RunResult], path_for: Callable[[str], Path]) -> list[str]:
    """Every figure that fits ``results`` (runs of one scenario); returns the file names.

    ``path_for(name)`` gives the path to write file ``name`` to. Always one
    ``<plant>[-<variant>].png`` per run; per plant, the side-by-side
    comparison when runs without and with integral action exist; the Fig. 7
    view of the first cut link's lower agent when the scenario cuts links; the track
    figures of a run that flew a formation in a moving frame (:func:`track_figures`).
    """
    names: list[str] = []

    def key(r: RunResult) -> str:
        return f"{r.plant}-{r.scenario.variant}" if r.scenario.variant else r.plant

    for r in results:
        name = f"{key(r)}.png"
        plot_run(r, path_for(name))
        names.append(name)
    by_plant: dict[str, dict[str, RunResult]] = {}
    for r in results:
        by_plant.setdefault(r.plant, {})[r.scenario.controller.kind] = r
    for plant, kinds in by_plant.items():
        if "distributed" in kinds and "distributed_integral" in kinds:
            for quantity in ("height", "airspeed"):
                name = f"integral_comparison_{quantity}_{plant}.png"
                plot_integral_comparison(kinds["distributed"], kinds["distributed_integral"],
                                         path_for(name), quantity)
                names.append(name)
    for r in results:
        cuts = r.scenario.comms.cuts
        if cuts:
            agent = min(cuts[0].link)
            name = f"link_loss_agent{agent}_{key(r)}.png"
            plot_link_loss(r, path_for(name), agent, _marks(r.scenario, agent))
            names.append(name)
    for r in results:
        names += track_figures(r, key(r), path_for)
    return names


def track_figures(result: RunResult, key: str, path_for: Callable[[str], Path]) -> list[str]:
    """A run's track figures when it flew a formation in a moving frame (none otherwise,
    the paper's runs among them): ``tracks_top_<key>.png`` (:func:`plot_top_view`),
    ``tracks_side_<key>.png`` (:func:`plot_side_view`) and ``slot_errors_<key>.png``
    (:func:`plot_slot_errors`); none for a run that recorded no sample."""
    tracks = tracks_of(result.record)
    if not tracks.has_frame or tracks.time_s.size == 0:
        return []
    events = run_events(result.scenario, float(result.time_s[-1]), result.divergence)
    title = f"{result.scenario.label} on {result.plant}"
    names = [f"tracks_top_{key}.png", f"tracks_side_{key}.png", f"slot_errors_{key}.png"]
    plot_top_view(tracks, result.agent_ids, path_for(names[0]), title)
    plot_side_view(tracks, result.agent_ids, path_for(names[1]), title)
    plot_slot_errors(tracks, result.agent_ids, path_for(names[2]), title, events)
    return names


#: Time between two markers on the tracks of the top view [s].
TRACK_MARKER_EVERY_S = 10.0


def _colour_rows(n: int) -> list[int]:
    """Rows drawn in colour in the track figures: the first :data:`MAX_LINES` (slot order)."""
    return list(range(min(n, MAX_LINES)))


def _line_style(k: int, coloured: list[int]) -> tuple[str, float]:
    """Colour and line width of row ``k``: its own colour, or light grey."""
    return (f"C{k % 10}", 1.2) if k in coloured else ("0.75", 0.5)


def plot_top_view(tracks: Tracks, agent_ids: Sequence[int], path: Path, title: str,
                  marker_every_s: float = TRACK_MARKER_EVERY_S) -> Path:
    """Every aircraft's track (solid) and its slot's (dashed) seen from above: east right,
    north up, equal axes; a marker on each every ``marker_every_s`` (dot: aircraft, cross:
    slot), the frame's reference point dotted black."""
    if tracks.slot_m is None or tracks.frame is None:
        raise ValueError("a top view needs a formation frame: the record has no slots")
    fig = Figure(figsize=(7, 7))
    ax = fig.subplots()
    t = tracks.time_s
    marks = np.flatnonzero(np.diff(np.floor((t - t[0]) / marker_every_s), prepend=-1) > 0)
    coloured = _colour_rows(tracks.n_agents)
    ax.plot(tracks.frame[:, 1], tracks.frame[:, 0], ":", color="k", lw=0.8,
            label="formation reference")
    for k, agent in enumerate(agent_ids):
        colour, lw = _line_style(k, coloured)
        label = f"agent {agent}" if k in coloured else None
        ax.plot(tracks.east_m[k], tracks.north_m[k], "-", label=label, color=colour, lw=lw)
        ax.plot(tracks.slot_m[k, :, 1], tracks.slot_m[k, :, 0], "--", color=colour, lw=lw)
        ax.plot(tracks.east_m[k, marks], tracks.north_m[k, marks], "o", ms=3, color=colour)
        ax.plot(tracks.slot_m[k, marks, 1], tracks.slot_m[k, marks, 0], "x", ms=4,
                color=colour)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title(f"tracks (solid) and slots (dashed), marks every {marker_every_s:g} s: "
                 f"{title}", fontsize=9)
    ax.grid(True, alpha=0.3)
    _legend(ax, len(coloured))
    fig.tight_layout()
    return _save(fig, path)


def along_track_m(tracks: Tracks, north_m: np.ndarray, east_m: np.ndarray) -> np.ndarray:
    """Along-track distance [m] of points (N, T): the distance the frame's reference point
    has flown (its path length) plus the points' offset ahead of it along its course."""
    if tracks.frame is None:
        raise ValueError("along-track distance needs a formation frame")
    fr = tracks.frame
    flown = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(fr[:, 0]), np.diff(fr[:, 1])))])
    course = fr[:, FRAME_COURSE]
    ahead = (north_m - fr[:, 0]) * np.cos(course) + (east_m - fr[:, 1]) * np.sin(course)
    return flown + ahead


def plot_side_view(tracks: Tracks, agent_ids: Sequence[int], path: Path, title: str) -> Path:
    """Height against along-track distance (:func:`along_track_m`) of every aircraft
    (solid) and its slot (dashed)."""
    if tracks.slot_m is None:
        raise ValueError("a side view needs a formation frame: the record has no slots")
    fig = Figure(figsize=(10, 4))
    ax = fig.subplots()
    along = along_track_m(tracks, tracks.north_m, tracks.east_m)
    slot_along = along_track_m(tracks, tracks.slot_m[:, :, 0], tracks.slot_m[:, :, 1])
    coloured = _colour_rows(tracks.n_agents)
    for k, agent in enumerate(agent_ids):
        colour, lw = _line_style(k, coloured)
        ax.plot(along[k], tracks.height_m[k], "-",
                label=f"agent {agent}" if k in coloured else None, color=colour, lw=lw)
        ax.plot(slot_along[k], tracks.slot_m[k, :, 2], "--", color=colour, lw=lw)
    ax.set_xlabel("along-track distance [m]")
    ax.set_ylabel("height [m]")
    ax.set_title(f"side view, aircraft (solid) and slots (dashed): {title}", fontsize=9)
    ax.grid(True, alpha=0.3)
    _legend(ax, len(coloured))
    fig.tight_layout()
    return _save(fig, path)


def plot_slot_errors(tracks: Tracks, agent_ids: Sequence[int], path: Path, title: str,
                     events: Sequence[RunEvent] = ()) -> Path:
    """Slot errors against time, one axes each (along-track, cross-track right, height up),
    a line per aircraft, the ``events`` marked."""
    if tracks.slot_errors_m is None:
        raise ValueError("slot errors need a formation frame: the record has no slots")
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 1, sharex=True)
    coloured = _colour_rows(tracks.n_agents)
    names = ("along-track error [m]", "cross-track error (right) [m]", "height error (up) [m]")
    for j, (ax, name) in enumerate(zip(axes, names, strict=True)):
        for k, agent in enumerate(agent_ids):
            colour, lw = _line_style(k, coloured)
            ax.plot(tracks.time_s, tracks.slot_errors_m[k, :, j], color=colour, lw=lw,
                    label=f"agent {agent}" if k in coloured else None)
        for n, e in enumerate(events):
            ax.axvline(e.time_s, color="tab:red", ls="--", lw=0.8)
            if j == 0:
                ax.text(e.time_s, 0.97 - 0.08 * (n % 6), f" {e.text}", fontsize=7, va="top",
                        color="tab:red", transform=ax.get_xaxis_transform())
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"slot errors: {title}", fontsize=10)
    axes[-1].set_xlabel("time [s]")
    _legend(axes[0], len(coloured))
    fig.tight_layout()
    return _save(fig, path)


#: Figure numbers of the paper's height and airspeed figures per plant.
_PAPER_FIGURES: dict[str, tuple[int, int]] = {"linear": (3, 4), "native": (5, 6),
                                              "jsbsim": (5, 6)}


def paper_figures(results: Sequence[tuple[str, RunResult]],
                  path_for: Callable[[str], Path]) -> list[str]:
    """The paper's Figs. 3-7 and the nonlinear-over-linear overlays of ``paper``'s runs.

    ``results`` are (role, run) with role "linear", "nonlinear" or "link_loss"
    (:data:`~xrae_jsbsim.sim.evaluation.claims.PAPER_SCENARIOS`); returns the file names.
    """
    names: list[str] = []
    by: dict[tuple[str, str], RunResult] = {}
    for role, r in results:
        by[("link_loss" if role == "link_loss" else "experiment",
            f"{r.plant}:{r.scenario.controller.kind}")] = r
    plants = [p for p in PLANT_NAMES if p in _PAPER_FIGURES]
    for p in plants:
        wo = by.get(("experiment", f"{p}:distributed"))
        wi = by.get(("experiment", f"{p}:distributed_integral"))
        if wo is not None and wi is not None:
            for quantity, number in zip(("height", "airspeed"), _PAPER_FIGURES[p], strict=True):
                name = f"fig{number}_{quantity}_{p}.png"
                plot_integral_comparison(wo, wi, path_for(name), quantity)
                names.append(name)
        ll = by.get(("link_loss", f"{p}:distributed_integral"))
        if ll is not None:
            name = f"fig7_link_loss_{p}.png"
            agent = min(ll.scenario.comms.cuts[0].link) if ll.scenario.comms.cuts else 1
            plot_link_loss(ll, path_for(name), agent, _marks(ll.scenario, agent))
            names.append(name)
    for kind, label in (("distributed", "without_integral"),
                        ("distributed_integral", "with_integral")):
        lin = by.get(("experiment", f"linear:{kind}"))
        others = [by[("experiment", f"{p}:{kind}")] for p in NONLINEAR_PLANTS
                  if ("experiment", f"{p}:{kind}") in by]
        if lin is not None and others:
            name = f"nonlinear_vs_linear_{label}.png"
            plot_plant_overlay(lin, others, path_for(name))
            names.append(name)
    return names
