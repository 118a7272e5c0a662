"""Growth of the flown response, limit cycles, and whether a run is long enough to judge.

The flight's own evidence on stability, read from the :class:`RunRecord`
and independent of saturation (summary ``formation.growth``,
``formation.limit_cycles``; the verdict that combines them with the
certificates of the loops flown is :mod:`.verdict`).

Growth test (:func:`response_growth`)
-------------------------------------
Signals per agent: pitch rate q [rad/s], body w minus its trim [m/s] and the
elevator minus its trim [rad], the short-period response a delay-unstable
loop shows first. Each is cut into windows of :data:`GROWTH_WINDOW_S`
aligned on the end of the interval judged (the last window is complete),
and each window's RMS is taken about the window's own least-squares line
(a slow drift or a step's new level is not an oscillation). With ``r_1 ..
r_n`` the window RMS and ``r_ref`` the median of the earlier half of
``r_1 .. r_{n-2}`` (the first ``max(1, (n - 1) // 2)`` windows; a median of
all of them lags a response that grows throughout), or the
signal's floor :data:`GROWTH_FLOOR`, whichever is larger: a response that
starts from rest is measured against the smallest response that counts), the
signal grows when all of

- ``r_n / r_ref >= GROWTH_RATIO_MIN`` (3),
- ``r_{n-1} / r_ref >= sqrt(GROWTH_RATIO_MIN)``,
- ``r_n >= r_{n-1}``,

i.e. the response tripled against the early windows and is still growing
over the last two. Where the threshold comes from: the RMS of a stationary
Gaussian response over a window holding N_eff independent samples scatters
with sd(ln r) ~ 1/(2 sqrt(N_eff)). A 4 s window of the short-period and
turbulence response (correlation time <= 0.5 s) holds N_eff >= 4, so
sd(ln r) <= 0.25; ln 3 = 1.10 is 4.4 sd against the reference, and the
second condition (ln sqrt 3 = 2.2 sd) with the ordering r_n >= r_{n-1}
must hold as well. Measured on first-order noise
(``tests/test_growth_verdict.py``), 600 runs of four agents, 30 s,
elevator and q: no alarm at correlation times 0.25, 0.5 and 1 s, largest
ratio 2.05, 2.47 and 2.93; 600 runs each of 12 s and 16 s (3 and 4
windows) at 0.5 s: no alarm (largest ratio 3.17 and 2.96, the other two
conditions failing). A bound of 2 against the median of all earlier
windows gave an alarm in 1 % of the 30 s runs at 0.5 s. A loop that grows
by a factor g per window passes ln 3 / ln g windows past the reference
(g = 1.4, the issue's 52.1 ms case, 1.4 -> 2.0 -> 2.6 -> 3.9 -> 11 deg:
3.3 windows); a constructed 1.4 per window under noise of the same size
at the start is found at 30 s (ratio 4.4), 1.25 per window is not yet
(2.2). The growth figure reported is the largest ``r_n / r_ref`` over the
signals, with the factor per window ``(r_n / r_{n-2}) ** 0.5``.

Limit cycle (:func:`limit_cycles`)
----------------------------------
A surface of an agent (elevator, aileron or rudder: :data:`SURFACES`; the
throttle is no surface and has no angle) is in a limit cycle when it sits at
a limit more than
:data:`~.metrics.SATURATION_FRACTION_MAX` of the samples, at both the upper
and the lower limit (each at least :data:`LIMIT_CYCLE_SIDE_FRACTION` of the
samples), and its deviation from trim has a dominant frequency: the
spectral peak (Hann-windowed periodogram, mean removed) holds at least
:data:`LIMIT_CYCLE_PEAK_SHARE` of the power within +-2 bins. Its frequency
[Hz] is the peak's, its amplitude [rad] half the peak-to-peak deviation.

Too short to judge (:func:`too_short_reason`)
---------------------------------------------
A run can show instability at any length (a divergence, a failsafe, a
certificate), but stability only when the growth test can speak: at least
:data:`GROWTH_MIN_WINDOWS` windows of :data:`GROWTH_WINDOW_S` (12 s). A
shorter run reports ``stable: null`` with the reason. The slowest
closed-loop time constant 1/|abscissa| is not part of the rule: it says how
slowly a stable loop converges (a slow law is "not settled", not unknown),
not how fast an unstable one grows, which is what the length must show.
"""

from __future__ import annotations

import math

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.sim.record import RunRecord

__all__ = [
    "GROWTH_FLOOR",
    "GROWTH_MIN_WINDOWS",
    "GROWTH_RATIO_MIN",
    "GROWTH_WINDOW_S",
    "LIMIT_CYCLE_PEAK_SHARE",
    "LIMIT_CYCLE_SIDE_FRACTION",
    "SURFACES",
    "limit_cycles",
    "response_growth",
    "too_short_reason",
    "window_rms",
]

#: Window of the growth test [s] (module docstring).
GROWTH_WINDOW_S = 4.0
#: Windows the growth test needs (a reference window and the last two).
GROWTH_MIN_WINDOWS = 3
#: Ratio of the last window's RMS to the reference (median of the early ones) that counts as growth.
GROWTH_RATIO_MIN = 3.0
#: The control surfaces the limit-cycle test reads, by name -> control index.
SURFACES: dict[str, int] = {"elevator": st.ELEVATOR, "aileron": st.AILERON, "rudder": st.RUDDER}
#: Smallest last-window RMS that counts as a response (q [rad/s], w [m/s], elevator [rad]):
#: about a tenth of the light-turbulence response, below any sensor's resolution that matters.
GROWTH_FLOOR = {"q_rps": math.radians(0.2), "w_mps": 0.05, "elevator_rad": math.radians(0.1)}
#: Fraction of the samples at each of the two limits for a limit cycle.
LIMIT_CYCLE_SIDE_FRACTION = 0.02
#: Share of the (non-DC) power within +-2 bins of the spectral peak for a dominant frequency.
LIMIT_CYCLE_PEAK_SHARE = 0.3
#: Fraction of an agent's samples at a limit beyond which a run is saturation-limited
#: (:data:`~.metrics.SATURATION_FRACTION_MAX`, repeated to keep this module leaf).
_SATURATED_MIN = 0.10


def window_rms(t_s: np.ndarray, x: np.ndarray, t0_s: float, t1_s: float,
               window_s: float = GROWTH_WINDOW_S) -> np.ndarray:
    """RMS about the least-squares line of ``x`` in complete windows of ``[t0_s, t1_s)``.

    Windows are aligned on ``t1_s`` (the last one ends there), oldest first;
    a window with fewer than 3 samples is left out.
    """
    n = math.floor((t1_s - t0_s) / window_s + 1e-9)
    out = []
    for k in range(n, 0, -1):
        a, b = t1_s - k * window_s, t1_s - (k - 1) * window_s
        m = (t_s >= a) & (t_s < b)
        if np.count_nonzero(m) < 3:
            continue
        tt, xx = t_s[m], x[m]
        coef = np.polyfit(tt - tt[0], xx, 1)
        resid = xx - np.polyval(coef, tt - tt[0])
        out.append(float(np.sqrt(np.mean(resid ** 2))))
    return np.asarray(out)


def _growth_of(r: np.ndarray, floor: float) -> tuple[bool, float, float]:
    """(grows, r_n / r_ref, factor per window) of one signal's window RMS (docstring rule)."""
    if r.size < GROWTH_MIN_WINDOWS:
        return False, math.nan, math.nan
    early = r[:max(1, (r.size - 1) // 2)]  # the earlier half of r_1 .. r_{n-2}
    ref = max(float(np.median(early)), floor)
    ratio = float(r[-1] / ref)
    per_window = float(math.sqrt(r[-1] / r[-3])) if r[-3] > 0.0 else math.inf
    grows = bool(r[-1] >= floor and ratio >= GROWTH_RATIO_MIN
                 and r[-2] >= math.sqrt(GROWTH_RATIO_MIN) * ref and r[-1] >= r[-2])
    return grows, ratio, per_window


def _signals(record: RunRecord, elevator_trim_rad: float, w_trim_mps: float
             ) -> dict[str, np.ndarray]:
    return {"q_rps": record.q_rps, "w_mps": record.w_mps - w_trim_mps,
            "elevator_rad": record.controls[:, :, st.ELEVATOR] - elevator_trim_rad}


def response_growth(record: RunRecord, elevator_trim_rad: float, w_trim_mps: float,
                    t0_s: float, t1_s: float) -> dict[str, object]:
    """The growth test (module docstring) over ``[t0_s, t1_s)``, JSON-ready.

    Returns ``growing``, ``windows`` (complete windows in the interval),
    ``ratio`` (largest last-window RMS over the reference (median of the early ones),
    None with too few windows), ``factor_per_window``, and the ``agent``,
    ``signal`` and ``window_rms`` of the worst signal (the one growing, or
    the largest ratio).
    """
    t = record.time_s
    best: tuple[float, bool, int, str, float, np.ndarray] | None = None
    windows = 0
    for name, series in _signals(record, elevator_trim_rad, w_trim_mps).items():
        for k in range(series.shape[0]):
            r = window_rms(t, series[k], t0_s, t1_s)
            windows = max(windows, int(r.size))
            grows, ratio, per_window = _growth_of(r, GROWTH_FLOOR[name])
            if not math.isfinite(ratio) and not grows:
                continue
            key = (grows, ratio)
            if best is None or key > (best[1], best[0]):
                best = (ratio, grows, k + 1, name, per_window, r)
    if best is None:
        return {"growing": False, "windows": windows, "ratio": None, "factor_per_window": None,
                "agent": None, "signal": None, "window_rms": ()}
    ratio, grows, agent, name, per_window, r = best
    return {"growing": grows, "windows": windows,
            "ratio": ratio if math.isfinite(ratio) else None,
            "factor_per_window": per_window if math.isfinite(per_window) else None,
            "agent": agent, "signal": name, "window_rms": tuple(float(v) for v in r)}


def _dominant_frequency_hz(x: np.ndarray, dt_s: float) -> tuple[float, float]:
    """(peak frequency [Hz], share of the non-DC power within +-2 bins of it)."""
    y = (x - np.mean(x)) * np.hanning(x.size)
    p = np.abs(np.fft.rfft(y)) ** 2
    p[0] = 0.0
    total = float(p.sum())
    if x.size < 8 or total <= 0.0:
        return math.nan, 0.0
    i = int(np.argmax(p))
    share = float(p[max(i - 2, 0): i + 3].sum() / total)
    return float(np.fft.rfftfreq(x.size, dt_s)[i]), share


def limit_cycles(record: RunRecord, trim_controls: float | np.ndarray
                 ) -> list[dict[str, object]]:
    """One entry per agent and surface in a limit cycle (module docstring).

    ``trim_controls``: the trim's controls (4,) in :data:`~xrae_jsbsim.states.CONTROL_NAMES`
    order [rad, rad, rad, fraction], or a scalar: the same trim [rad] for every surface.
    Each entry: ``agent``, ``surface`` (a name of :data:`SURFACES`), ``frequency_hz``,
    ``amplitude_rad`` (half the peak-to-peak deviation from trim),
    ``at_limit_fraction`` and ``peak_power_share``.
    """
    t = record.time_s
    if t.size < 8:
        return []
    dt = float(np.median(np.diff(t)))
    trim = np.broadcast_to(np.asarray(trim_controls, dtype=float), (4,))
    out: list[dict[str, object]] = []
    for k in range(record.n_agents):
        for name, j in SURFACES.items():
            sat = record.saturated[k, :, j]
            dev = record.controls[k, :, j] - trim[j]
            up, down = float(np.mean(sat & (dev > 0))), float(np.mean(sat & (dev < 0)))
            if up + down <= _SATURATED_MIN or min(up, down) < LIMIT_CYCLE_SIDE_FRACTION:
                continue
            f_hz, share = _dominant_frequency_hz(dev, dt)
            if not share >= LIMIT_CYCLE_PEAK_SHARE:
                continue
            out.append({"agent": k + 1, "surface": name, "frequency_hz": f_hz,
                        "amplitude_rad": float((dev.max() - dev.min()) / 2.0),
                        "at_limit_fraction": up + down, "peak_power_share": share})
    return out


def too_short_reason(duration_s: float) -> str | None:
    """Why a run of ``duration_s`` [s] is too short to be judged stable, or None (docstring)."""
    need = GROWTH_MIN_WINDOWS * GROWTH_WINDOW_S
    if duration_s + 1e-9 >= need:
        return None
    return (f"run too short to judge stability: {duration_s:g} s flown, {need:g} s needed "
            f"(the growth test's {GROWTH_MIN_WINDOWS} windows of {GROWTH_WINDOW_S:g} s)")
