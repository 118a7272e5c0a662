"""The metrics of a formation flown in a moving frame, one function per quantity.

They read what the loop recorded for a formation with slots
(:attr:`~xrae_jsbsim.sim.record.RunRecord.slot_m`, ``frame`` and
``slot_errors_m``) and return plain numbers; :mod:`.formation_summary` composes
them into the summary's ``slots`` block. Definitions:

- slot errors: each aircraft's position minus its slot's in the frame's axes
  (along-track, cross-track right, height up) [m], and their 3D norm; RMS over
  the samples, peak of the absolute value;
- separation: the smallest 3D distance between any two aircraft at any sample;
- steady part of a turn: where the frame turns (``|turn rate| >``
  :data:`TURN_RATE_MIN_RPS`) at a rate within :data:`STEADY_TURN_TOLERANCE`
  of the turn's largest, for at least :data:`STEADY_TURN_MIN_S` (the frame's
  roll-in and roll-out left out). In it, each aircraft's measured turn rate
  is the change of its ground-track course over the part's duration, set
  against g tan(phi) / V (phi the bank limit, V the frame's mean airspeed);
  the outer and inner aircraft are those whose slots are farthest from and
  nearest to the turn's centre, and their mean airspeeds are set against the
  ratio of their slots' radii;
- recovery after an event (an impulse, a gust, a link cut or restore, a
  reference or formation command): the time from the event until every
  aircraft is within a distance of its slot (3D) and stays within it up to
  the next event that finds it within, or to the end; none when that never
  happens before the run ends;
- control effort: RMS of each control's deviation from trim [rad, throttle
  fraction]; time at limits: samples with any control at a limit times the
  sample interval [s];
- plants: RMS over agents and samples of the 3D difference of two plants'
  slot errors, over the first plant's peak 3D slot error (the cross-check's
  "RMS difference over the native response's peak", :mod:`xrae_jsbsim.analysis.crosscheck`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.atmosphere import G0_MPS2

__all__ = [
    "RECOVERY_DISTANCE_M",
    "STEADY_TURN_MIN_S",
    "STEADY_TURN_TOLERANCE",
    "TURN_RATE_MIN_RPS",
    "control_rms",
    "ground_course_rad",
    "min_separation",
    "plant_difference",
    "recoveries",
    "slot_error_figures",
    "steady_turns",
    "time_at_limits_s",
    "turn_figures",
]

#: Default distance of "back at its slot" for the recovery times [m] (issue 27's Must show:
#: every aircraft back within 1 m of its slot).
RECOVERY_DISTANCE_M = 1.0
#: Smallest |turn rate| of the frame that counts as turning [rad/s] (0.057 deg/s).
TURN_RATE_MIN_RPS = 1e-3
#: Steady part of a turn: |turn rate| within this fraction of the turn's largest.
STEADY_TURN_TOLERANCE = 0.01
#: Shortest steady part that is reported [s].
STEADY_TURN_MIN_S = 1.0
#: Largest N * N * T of the pairwise distances computed at once (160 MB of float64);
#: beyond it, nearest neighbours by a k-d tree per sample.
_PAIRWISE_MAX = 20_000_000


def slot_error_figures(errors_m: np.ndarray, time_s: np.ndarray) -> dict[str, float]:
    """RMS and peak of the slot errors ``errors_m`` (N, T, 3) over agents and samples.

    Returns ``rms_along_m``, ``rms_cross_m``, ``rms_height_m``, ``rms_3d_m``,
    ``peak_along_m``, ``peak_cross_m``, ``peak_height_m``, ``peak_3d_m`` [m] and
    ``peak_3d_t_s`` [s], the time of the 3D peak (one agent: pass (1, T, 3)).

    >>> e = np.zeros((1, 2, 3)); e[0, 1] = [3.0, 4.0, 0.0]
    >>> f = slot_error_figures(e, np.array([0.0, 0.5]))
    >>> f["peak_3d_m"], f["peak_3d_t_s"], round(f["rms_3d_m"], 4)
    (5.0, 0.5, 3.5355)
    """
    e = np.asarray(errors_m, dtype=float)
    norm = np.linalg.norm(e, axis=-1)  # (N, T)
    k = int(np.argmax(norm)) % norm.shape[1]
    out = {f"rms_{a}_m": float(np.sqrt(np.mean(e[..., i] ** 2)))
           for i, a in enumerate(("along", "cross", "height"))}
    out["rms_3d_m"] = float(np.sqrt(np.mean(norm**2)))
    out.update({f"peak_{a}_m": float(np.max(np.abs(e[..., i])))
                for i, a in enumerate(("along", "cross", "height"))})
    out["peak_3d_m"] = float(norm.max())
    out["peak_3d_t_s"] = float(time_s[k])
    return out


def min_separation(states: np.ndarray, time_s: np.ndarray) -> dict[str, Any] | None:
    """Smallest 3D distance between two aircraft (``states`` (N, T, 12)) and when.

    Returns ``distance_m`` [m], ``t_s`` [s] and ``agents`` (the pair, ids from
    1); None with fewer than two aircraft. Nearest neighbours by a k-d tree at
    each sample (N log N, not N^2).

    >>> s = np.zeros((3, 2, 12)); s[1, :, st.EAST] = [30.0, 12.0]; s[2, :, st.NORTH] = 50.0
    >>> min_separation(s, np.array([0.0, 1.0]))
    {'distance_m': 12.0, 't_s': 1.0, 'agents': (1, 2)}
    """
    n = states.shape[0]
    if n < 2:
        return None
    pos = states[:, :, [st.NORTH, st.EAST, st.HEIGHT]]
    closest = _closest_pairwise if n * n * pos.shape[1] <= _PAIRWISE_MAX else _closest_kdtree
    distance, when, i, j = closest(pos)
    a, b = sorted((i, j))
    return {"distance_m": distance, "t_s": float(time_s[when]), "agents": (a + 1, b + 1)}


def _closest_pairwise(pos: np.ndarray) -> tuple[float, int, int, int]:
    """(distance, sample, row i, row j) of the closest pair of ``pos`` (N, T, 3), all at once."""
    n = pos.shape[0]
    d = np.linalg.norm(pos[:, None] - pos[None, :], axis=-1)  # (N, N, T)
    d[np.arange(n), np.arange(n)] = np.inf
    i, j, k = (int(x) for x in np.unravel_index(int(np.argmin(d)), d.shape))
    return float(d[i, j, k]), k, i, j


def _closest_kdtree(pos: np.ndarray) -> tuple[float, int, int, int]:
    """:func:`_closest_pairwise` by each sample's nearest neighbours (a k-d tree)."""
    from scipy.spatial import cKDTree

    best: tuple[float, int, int, int] = (math.inf, 0, 0, 1)
    for k in range(pos.shape[1]):
        d, nearest = cKDTree(pos[:, k]).query(pos[:, k], k=2)
        i = int(np.argmin(d[:, 1]))
        if d[i, 1] < best[0]:
            best = (float(d[i, 1]), k, i, int(nearest[i, 1]))
    return best


def ground_course_rad(states: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """Each aircraft's ground-track course (N, T) [rad, from north clockwise], unwrapped,
    from the gradient of its recorded positions."""
    vn = np.gradient(states[:, :, st.NORTH], time_s, axis=1)
    ve = np.gradient(states[:, :, st.EAST], time_s, axis=1)
    return np.unwrap(np.arctan2(ve, vn), axis=1)


def steady_turns(time_s: np.ndarray, turn_rate_rps: np.ndarray) -> list[tuple[int, int]]:
    """The steady parts of the frame's turns: (first, last) sample indices, in time order.

    >>> t = np.arange(0.0, 10.0, 0.1)
    >>> w = np.clip(np.minimum(t - 2.0, 8.0 - t), 0.0, 1.0) * 0.12  # roll in, hold, roll out
    >>> [(round(float(t[i]), 1), round(float(t[j]), 1)) for i, j in steady_turns(t, w)]
    [(3.0, 7.0)]
    """
    w = np.asarray(turn_rate_rps, dtype=float)
    sign = np.where(np.abs(w) > TURN_RATE_MIN_RPS, np.sign(w), 0.0)
    edges = np.flatnonzero(np.diff(sign) != 0.0) + 1
    out = []
    for lo, hi in zip(np.r_[0, edges], np.r_[edges, w.size], strict=True):
        if sign[lo] == 0.0:
            continue
        seg = np.abs(w[lo:hi])
        plateau = np.flatnonzero(seg >= (1.0 - STEADY_TURN_TOLERANCE) * seg.max())
        i, j = lo + int(plateau[0]), lo + int(plateau[-1])
        if time_s[j] - time_s[i] >= STEADY_TURN_MIN_S - 1e-9:
            out.append((i, j))
    return out


def turn_figures(record_states: np.ndarray, airspeed_mps: np.ndarray, slot_m: np.ndarray,
                 frame: np.ndarray, time_s: np.ndarray, part: tuple[int, int],
                 bank_limit_rad: float | None) -> dict[str, Any]:
    """The figures of one steady part ``part`` (:func:`steady_turns`) of a turn.

    ``frame`` (T, 6) in :data:`~xrae_jsbsim.sim.record.FRAME_COLUMNS` order,
    ``slot_m`` (N, T, 3), ``airspeed_mps`` (N, T). Returns the part's times,
    the frame's mean turn rate and airspeed, the expected rate g tan(phi) / V
    (None without a bank limit), each aircraft's measured rate (by agent id),
    the largest |measured / expected - 1| and the aircraft's mean rate over the
    expected minus 1, and the outer and inner aircraft's
    slot radii, mean airspeeds and ratios (module docstring).
    """
    i, j = part
    t0, t1 = float(time_s[i]), float(time_s[j])
    w = float(np.mean(frame[i:j + 1, 4]))
    v = float(np.mean(frame[i:j + 1, 5]))
    expected = None if bank_limit_rad is None else math.copysign(
        G0_MPS2 * math.tan(bank_limit_rad) / v, w)
    course = ground_course_rad(record_states, time_s)
    measured = (course[:, j] - course[:, i]) / (t1 - t0)
    errors = None if expected is None else measured / expected - 1.0
    m = (i + j) // 2
    c = frame[m, 3]
    centre = frame[m, :2] + (frame[m, 5] / frame[m, 4]) * np.array([-math.sin(c), math.cos(c)])
    radii = np.linalg.norm(slot_m[:, m, :2] - centre, axis=1)
    outer, inner = int(np.argmax(radii)), int(np.argmin(radii))
    va = np.mean(airspeed_mps[:, i:j + 1], axis=1)
    speed_ratio, radius_ratio = float(va[outer] / va[inner]), float(radii[outer] / radii[inner])
    return {
        "t0_s": t0, "t1_s": t1, "frame_turn_rate_rps": w, "frame_airspeed_mps": v,
        "bank_limit_rad": bank_limit_rad, "expected_turn_rate_rps": expected,
        "frame_turn_rate_error_fraction": None if expected is None else w / expected - 1.0,
        "measured_turn_rate_rps": {str(k + 1): float(x) for k, x in enumerate(measured)},
        "max_abs_turn_rate_error_fraction":
            None if errors is None else float(np.max(np.abs(errors))),
        "mean_turn_rate_error_fraction":
            None if expected is None else float(np.mean(measured)) / expected - 1.0,
        "outer_agent": outer + 1, "inner_agent": inner + 1,
        "outer_radius_m": float(radii[outer]), "inner_radius_m": float(radii[inner]),
        "outer_airspeed_mps": float(va[outer]), "inner_airspeed_mps": float(va[inner]),
        "airspeed_ratio": speed_ratio, "radius_ratio": radius_ratio,
        "airspeed_ratio_error_fraction": abs(speed_ratio / radius_ratio - 1.0),
    }


def recoveries(time_s: np.ndarray, errors_3d_m: np.ndarray,
               events: Sequence[tuple[float, str]], distance_m: float) -> list[dict[str, Any]]:
    """Recovery after each event (module docstring), in time order.

    ``errors_3d_m`` (N, T): each aircraft's 3D slot error [m]; ``events``:
    (time [s], label). Each entry: ``t_s``, ``event``, ``recovered_at_s`` and
    ``recovery_s`` (None when not back within ``distance_m`` by the end) and
    ``peak_error_m``, the largest 3D error from the event to its recovery (or
    the end).

    >>> t = np.arange(0.0, 10.0, 0.5)
    >>> e = np.where((t >= 2.0) & (t < 4.0), 3.0, 0.2)[None, :]
    >>> [(r["t_s"], r["recovery_s"]) for r in recoveries(t, e, [(2.0, "kick")], 1.0)]
    [(2.0, 2.0)]
    """
    t = np.asarray(time_s, dtype=float)
    inside = np.all(np.asarray(errors_3d_m) <= distance_m, axis=0)  # NaN: outside
    marks = sorted({int(np.searchsorted(t, te - 1e-9)) for te, _ in events} | {t.size})
    out = []
    for te, label in sorted(events):
        k = int(np.searchsorted(t, te - 1e-9))
        at = _back_inside(inside, k, marks)
        end = t.size if at is None else at + 1
        out.append({"t_s": float(te), "event": label,
                    "recovered_at_s": None if at is None else float(t[at]),
                    "recovery_s": None if at is None else max(0.0, float(t[at]) - te),
                    "peak_error_m": float(np.max(errors_3d_m[:, k:end], initial=0.0))})
    return out


def _back_inside(inside: np.ndarray, k: int, marks: Sequence[int]) -> int | None:
    """First index from ``k`` on whose samples stay inside up to the next mark; None if none."""
    start = k
    for mark in (m for m in marks if m > k):
        if start < mark and inside[mark - 1]:
            outside = np.flatnonzero(~inside[start:mark])
            return start if outside.size == 0 else start + int(outside[-1]) + 1
        start = mark
    return None


def control_rms(controls: np.ndarray, trim: np.ndarray) -> np.ndarray:
    """RMS of each control's deviation from trim over the samples, per agent (N, 4)
    [rad, rad, rad, throttle fraction] (``controls`` (N, T, 4), ``trim`` (4,))."""
    return np.asarray(np.sqrt(np.mean((controls - trim) ** 2, axis=1)))


def time_at_limits_s(saturated: np.ndarray, dt_s: float) -> np.ndarray:
    """Time with any control at a limit, per agent (N,) [s] (``saturated`` (N, T, 4))."""
    return np.asarray(np.count_nonzero(saturated.any(axis=2), axis=1) * dt_s, dtype=float)


def plant_difference(errors_a_m: np.ndarray, errors_b_m: np.ndarray) -> dict[str, float | None]:
    """Two plants' slot errors (N, T, 3) compared: the RMS 3D difference [m] over plant a's
    peak 3D error [m] (samples beyond the shorter run left out; None when that peak is 0).

    >>> a = np.zeros((1, 4, 3)); a[0, :, 0] = [0.0, 2.0, 2.0, 0.0]
    >>> d = plant_difference(a, 1.1 * a)  # RMS of [0, 0.2, 0.2, 0] = 0.2 / sqrt(2)
    >>> round(d["rms_difference_m"], 4), d["peak_m"], round(d["fraction_of_peak"], 4)
    (0.1414, 2.0, 0.0707)
    """
    n = min(errors_a_m.shape[1], errors_b_m.shape[1])
    a, b = errors_a_m[:, :n], errors_b_m[:, :n]
    rms = float(np.sqrt(np.mean(np.sum((b - a) ** 2, axis=-1))))
    peak = float(np.max(np.linalg.norm(a, axis=-1), initial=0.0))
    return {"rms_difference_m": rms, "peak_m": peak,
            "fraction_of_peak": rms / peak if peak > 0.0 else None}
