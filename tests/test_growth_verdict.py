"""Issue 23 items 1-3: stability from the flight's growth and every loop's certificate.

The growth test and the limit-cycle detector on constructed records (known
growth, known frequency, stationary noise), the verdict's table, and short
runs on the linear plant (model (3): a 16 s run at 2400 Hz physics flies in
about 2 s) for the cases of the issue: a growing oscillation under
turbulence, a certificate-unstable loop not yet grown, a run too short.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.sim.evaluation.growth import (
    GROWTH_FLOOR,
    GROWTH_RATIO_MIN,
    GROWTH_WINDOW_S,
    limit_cycles,
    response_growth,
    too_short_reason,
    window_rms,
)
from xrae_jsbsim.sim.evaluation.summary_types import GrowthTest, LimitCycle, LoopCertificate
from xrae_jsbsim.sim.evaluation.verdict import loop_intervals, stability_verdict
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict

FIG7 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_fig7_link_loss.toml"
HZ = 40.0
ELEVATOR_LIMIT_RAD = math.radians(25.0)


def _record(elevator: np.ndarray, q: np.ndarray | None = None,
            saturated: np.ndarray | None = None) -> RunRecord:
    """A record of N agents whose elevator (deviation from trim 0) and q are given (N, T)."""
    n, m = elevator.shape
    states = np.zeros((n, m, 12))
    if q is not None:
        states[:, :, st.Q] = q
    controls = np.zeros((n, m, 4))
    controls[:, :, st.ELEVATOR] = elevator
    sat = np.zeros((n, m, 4), dtype=bool)
    if saturated is not None:
        sat[:, :, st.ELEVATOR] = saturated
    zeros = np.zeros((n, m))
    return RunRecord(time_s=np.arange(m) / HZ, states=states, airspeed_mps=zeros + 30.0,
                     controls=controls, saturated=sat, height_ref_m=zeros, airspeed_ref_mps=zeros,
                     failsafe=zeros.astype(bool), neighbours_used=zeros, neighbours_dropped=zeros,
                     height_tracked=(True,) * n, airspeed_tracked=(True,) * n,
                     wind_ned_mps=np.zeros((n, m, 3)))


def _coloured_noise(rng: np.random.Generator, n: int, m: int, tau_s: float) -> np.ndarray:
    """First-order (Dryden-like) noise of unit variance, correlation time ``tau_s``."""
    from scipy.signal import lfilter

    a = math.exp(-1.0 / (HZ * tau_s))
    e = rng.standard_normal((n, m)) * math.sqrt(1.0 - a * a)
    e[:, 0] = rng.standard_normal(n)  # start in the stationary distribution
    return np.asarray(lfilter([1.0], [1.0, -a], e, axis=1))


# ------------------------------------------------------------------ growth test

def test_window_rms_of_a_sine_about_a_ramp():
    t = np.arange(int(12 * HZ)) / HZ
    x = 0.3 * np.sin(2 * math.pi * 1.5 * t) + 0.05 * t  # the ramp is removed per window
    r = window_rms(t, x, 0.0, 12.0)
    assert r.size == 3
    # RMS of a sine of amplitude 0.3 = 0.212; whole periods in 4 s at 1.5 Hz, the
    # least-squares line takes a little of the sine (measured 0.2086): 2 %
    np.testing.assert_allclose(r, 0.3 / math.sqrt(2.0), rtol=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("tau_s", [0.5, 1.0])
def test_stationary_turbulence_like_response_never_grows(tau_s):
    # 200 runs of four agents, 30 s, first-order noise of correlation time tau_s (0.5 s: the
    # bound the docstring derives the threshold for; 1 s beyond it), elevator 1 deg RMS,
    # q 3 deg/s RMS: no alarm; measured over 600 runs the largest ratio 2.47 (0.5 s) and
    # 2.93 (1 s) against the threshold 3
    rng = np.random.default_rng(23)
    m = int(30 * HZ)
    for _ in range(200):
        el = math.radians(1.0) * _coloured_noise(rng, 4, m, tau_s)
        q = math.radians(3.0) * _coloured_noise(rng, 4, m, tau_s)
        g = response_growth(_record(el, q), 0.0, 0.0, 0.0, 30.0)
        assert g["windows"] == 7
        assert not g["growing"] and g["ratio"] < GROWTH_RATIO_MIN


@pytest.mark.parametrize("factor_per_window", [1.4, 2.0])
def test_a_growing_oscillation_under_noise_is_found_with_its_factor(factor_per_window):
    # an oscillation at 1 Hz growing by the factor per 4 s window from 0.5 deg, under the
    # same noise: found; the factor per window is that of the last three windows, within
    # 15 % (noise of 0.5 deg RMS against an envelope of 0.5 deg x factor^k)
    rng = np.random.default_rng(4)
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    grow = math.radians(0.5) * factor_per_window ** (t / GROWTH_WINDOW_S)
    el = math.radians(0.5) * _coloured_noise(rng, 4, m, 0.5)
    el[2] += grow * np.sin(2 * math.pi * 1.0 * t)
    g = response_growth(_record(el), 0.0, 0.0, 0.0, 30.0)
    assert g["growing"] and g["agent"] == 3 and g["signal"] == "elevator_rad"
    assert g["ratio"] >= GROWTH_RATIO_MIN
    assert g["factor_per_window"] == pytest.approx(factor_per_window, rel=0.15)


def test_a_decaying_transient_after_an_event_does_not_grow():
    # quiet, then a step's oscillation at 20 s decaying with 1 s time constant: the last
    # window is smaller than the one before, so not growing whatever the ratio
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    el = np.where(t >= 20.0, 0.1 * np.exp(-(t - 20.0)) * np.sin(2 * math.pi * t), 0.0)
    g = response_growth(_record(el[None, :]), 0.0, 0.0, 0.0, 30.0)
    assert not g["growing"]


def test_a_response_below_the_floor_does_not_grow():
    # growing by 2 per window but ending at a tenth of the elevator floor: not a response
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    end = 0.1 * GROWTH_FLOOR["elevator_rad"]
    el = end * 2.0 ** ((t - 30.0) / GROWTH_WINDOW_S) * np.sin(2 * math.pi * t)
    assert not response_growth(_record(el[None, :]), 0.0, 0.0, 0.0, 30.0)["growing"]


# ------------------------------------------------------------------ limit cycles

def test_noise_driven_bang_bang_elevator_is_a_limit_cycle_at_its_frequency():
    # the issue's realistic-sensing case: the elevator bangs between +-25 deg at 8.4 Hz on
    # about half the samples; the periodogram's bin is 1/30 s = 0.033 Hz: found within a bin
    rng = np.random.default_rng(1)
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    raw = 1.5 * ELEVATOR_LIMIT_RAD * np.sin(2 * math.pi * 8.4 * t) + 0.1 * rng.standard_normal(m)
    el = np.clip(raw, -ELEVATOR_LIMIT_RAD, ELEVATOR_LIMIT_RAD)
    sat = np.abs(raw) >= ELEVATOR_LIMIT_RAD
    cycles = limit_cycles(_record(el[None, :], saturated=sat[None, :]), 0.0)
    assert len(cycles) == 1
    c = cycles[0]
    assert c["frequency_hz"] == pytest.approx(8.4, abs=1.0 / 30.0)
    assert c["amplitude_rad"] == pytest.approx(ELEVATOR_LIMIT_RAD, rel=1e-12)
    assert 0.4 < c["at_limit_fraction"] < 0.6  # sin beyond 1/1.5: 46 % of a period


def test_an_aileron_banging_between_its_limits_is_named_as_the_aileron():
    # the same bang-bang at 3 Hz on the aileron of agent 2, the elevator quiet: the cycle is
    # found on that surface and that agent only
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    raw = 1.5 * ELEVATOR_LIMIT_RAD * np.sin(2 * math.pi * 3.0 * t)
    rec = _record(np.zeros((2, m)))
    rec.controls[1, :, st.AILERON] = np.clip(raw, -ELEVATOR_LIMIT_RAD, ELEVATOR_LIMIT_RAD)
    rec.saturated[1, :, st.AILERON] = np.abs(raw) >= ELEVATOR_LIMIT_RAD
    cycles = limit_cycles(rec, np.zeros(4))
    assert [(c["agent"], c["surface"]) for c in cycles] == [(2, "aileron")]
    assert cycles[0]["frequency_hz"] == pytest.approx(3.0, abs=1.0 / 30.0)


def test_an_elevator_held_at_one_limit_is_saturation_not_a_cycle():
    # pinned at the upper limit a third of the run (a gust beyond the authority): no cycle
    m = int(30 * HZ)
    t = np.arange(m) / HZ
    el = np.where((t > 5.0) & (t < 15.0), ELEVATOR_LIMIT_RAD, 0.01 * np.sin(t))
    sat = el >= ELEVATOR_LIMIT_RAD
    assert limit_cycles(_record(el[None, :], saturated=sat[None, :]), 0.0) == []


# ------------------------------------------------------------------ the verdict

def _growth(growing: bool) -> GrowthTest:
    return GrowthTest(growing=growing, windows=4, ratio=5.0 if growing else 1.1,
                      factor_per_window=2.0 if growing else 1.0, agent=1, signal="q_rps",
                      window_rms=(0.1, 0.1, 0.2, 0.5) if growing else (0.1, 0.1, 0.1, 0.11))


def _loop(t0: float, t1: float, radius: float | None, growing: bool = False) -> LoopCertificate:
    return LoopCertificate(t0_s=t0, t1_s=t1, lost_links=(), spectral_radius=radius,
                           command_delay_s=None if radius is None else 6.67e-3,
                           stable=None if radius is None else radius < 1.0,
                           growth=_growth(growing))


@pytest.mark.parametrize(("radii", "growing", "cycle", "expected"), [
    ((1.01, 0.99), True, False, (False, "unstable")),
    ((1.01, 0.99), False, False, (False, "unstable by the model")),
    ((0.99, 0.99), True, False, (False, "unstable from the flight")),
    ((0.99, 0.99), False, True, (False, "limit cycle")),
    ((0.99, 0.99), False, False, (True, "stable")),
    ((None, None), False, False, (None, "no certificate")),
    ((None, None), True, False, (False, "unstable from the flight")),
])
def test_verdict_table(radii, growing, cycle, expected):
    loops = (_loop(0.0, 9.2, radii[0], growing), _loop(9.2, 30.0, radii[1]))
    cycles = (LimitCycle(1, "elevator", 8.4, 0.436, 0.5, 0.6),) if cycle else ()
    stable, verdict, reasons = stability_verdict((), None, loops, _growth(False), cycles, None)
    assert (stable, verdict) == expected
    if radii[0] is not None and radii[0] >= 1.0:
        assert "certificate unstable for 0-9.2 s" in reasons[0]
    if growing:
        assert any("response grows in 0-9.2 s" in line and "x5.00" in line for line in reasons)


def test_a_short_run_is_null_unless_the_flight_already_says_unstable():
    short = too_short_reason(1.9)
    assert short is not None and "1.9 s flown" in short
    loops = (_loop(0.0, 1.9, 0.99),)
    assert stability_verdict((), True, loops, _growth(False), (), short)[:2] == (
        None, "too short to judge")
    assert stability_verdict(("vehicle(s) [1] in failsafe",), True, loops, _growth(False), (),
                             short)[:2] == (False, "unstable from the flight")
    # a certificate unstable needs no length either
    assert stability_verdict((), True, (_loop(0.0, 1.9, 1.01),), _growth(False), (),
                             short)[:2] == (False, "unstable by the model")


def test_too_short_rule_counts_the_growth_windows():
    need = 3 * GROWTH_WINDOW_S
    assert too_short_reason(need) is None
    assert too_short_reason(need - 0.1) is not None
    assert "12 s needed" in too_short_reason(need - 0.1)


def test_loop_intervals_follow_cuts_and_restores():
    s = scenario_from_dict({"name": "q", "duration_s": 30.0, "comms": {"cuts": [
        {"link": [1, 2], "at_s": 9.2}, {"link": [3, 4], "at_s": 12.0, "restore_s": 20.0}]}})
    assert loop_intervals(s, 30.0) == [(0.0, 9.2, []), (9.2, 12.0, [(1, 2)]),
                                       (12.0, 20.0, [(1, 2), (3, 4)]), (20.0, 30.0, [(1, 2)])]


# ------------------------------------------------------------------ runs (linear plant)

def _fig7(**over: object):
    data = tomllib.loads(FIG7.read_text())
    for key, value in over.items():
        *path, last = key.split(".")
        node = data
        for p in path:
            node = node.setdefault(p, {})
        node[last] = value
    data["transport"] = {"kind": "direct"}
    data["plants"] = ["linear"]
    return scenario_from_dict(data)


#: The paper's design at 16/2400 s = 6.67 ms of command delay (its margin: 6.3 ms intact).
AT_6_67_MS = {"physics_hz": 2400, "controller.command_delay_s": 16 / 2400}


@pytest.mark.slow
def test_growing_oscillation_under_turbulence_is_unstable_with_growth_and_certificate():
    # the issue's Fig. 7 at 6.67 ms without the cut, light turbulence, 16 s (linear plant):
    # certificate radius 1.0105 (> 1); the elevator RMS grows x51.6 (measured)
    s = _fig7(**AT_6_67_MS, **{"comms.cuts": [], "duration_s": 16.0,
                               "disturbances.turbulence": {"model": "dryden",
                                                           "severity": "light", "seed": 4}})
    f = run_scenario(s, "linear").summary["formation"]
    assert f["stable"] is False and f["stability_verdict"] == "unstable"
    (loop,) = f["loops"]
    assert loop["stable"] is False and loop["spectral_radius"] == pytest.approx(1.0105, abs=1e-4)
    assert f["growth"]["growing"] and f["growth"]["ratio"] > 10.0
    assert any("certificate unstable for 0-16 s" in r for r in f["stability_reasons"])
    assert any("response grows" in r for r in f["stability_reasons"])


@pytest.mark.slow
def test_fig7_at_6_67_ms_lists_the_intact_loop_unstable_for_0_to_9_2_s():
    f = run_scenario(_fig7(**AT_6_67_MS), "linear").summary["formation"]
    intact, cut = f["loops"]
    assert (intact["t0_s"], intact["t1_s"], intact["lost_links"]) == (0.0, 9.2, [])
    assert (cut["t0_s"], cut["t1_s"], cut["lost_links"]) == (9.2, 30.0, [[1, 2]])
    # on model (3): the intact loop's margin is below 6.67 ms, the cut loop's above
    assert intact["stable"] is False and intact["spectral_radius"] > 1.0
    assert cut["stable"] is True and cut["spectral_radius"] < 1.0
    assert f["stable"] is False
    assert f["stability_reasons"][0].startswith("certificate unstable for 0-9.2 s")


def test_certificate_unstable_loop_not_yet_grown_is_unstable_by_the_model():
    # the intact loop at 6.67 ms, calm and no impulse: model (3) at trim does not move, so
    # nothing grows within 12 s, yet the certificate says unstable: never stable
    s = _fig7(**AT_6_67_MS, **{"comms.cuts": [], "disturbances.impulses": [],
                               "duration_s": 12.0})
    f = run_scenario(s, "linear").summary["formation"]
    assert not f["growth"]["growing"]
    assert f["stable"] is False and f["stability_verdict"] == "unstable by the model"


@pytest.mark.slow
def test_the_issue_1_9_s_run_is_null_with_its_reason():
    # agent 1 offset 250 m low, 1.9 s on the native plant (the linear plant leaves its
    # envelope, which is a verdict: False): saturated 100 %, not settled, nothing says
    # unstable yet, and 1.9 s cannot say stable: 12 s are needed
    s = scenario_from_dict({"name": "q", "duration_s": 1.9, "plants": ["native"],
                            "transport": {"kind": "direct"},
                            "formation": {"offsets": [{"agent": 1, "height_m": -250.0}]}})
    f = run_scenario(s, "native").summary["formation"]
    assert f["stable"] is None and f["stability_verdict"] == "too short to judge"
    assert "1.9 s flown" in f["stability_reasons"][0]
    assert "12 s needed" in f["stability_reasons"][0]


def _variant(path: Path, name: str, overrides: list[str]):
    from xrae_jsbsim.sim.scenario import expand_variants, load_scenario

    (v,) = [v for v in expand_variants(load_scenario(path, overrides)) if v.variant == name]
    return v


@pytest.mark.slow
def test_realistic_sensing_on_the_paper_design_is_a_limit_cycle_with_its_frequency():
    # the issue's case, 12 s of Figs. 5-6 with integral action on the native plant: the
    # elevator bangs between +-25 deg; measured over 30 s: 7.8-8.1 Hz, 51-62 % at a limit
    path = FIG7.parent / "paper_fig5_6_nonlinear.toml"
    s = _variant(path, "with_integral", ['sensing.model="realistic"', "duration_s=12.0",
                                         'transport.kind="direct"'])
    f = run_scenario(s, "native").summary["formation"]
    assert f["stable"] is False and f["stability_verdict"] == "limit cycle"
    assert f["saturation_limited"] is False  # cycling, not held at a limit
    assert len(f["limit_cycles"]) == 4
    for c in f["limit_cycles"]:
        assert 6.0 < c["frequency_hz"] < 10.0  # 7.8-8.4 Hz measured (the issue: about 8.4)
        assert c["amplitude_rad"] == pytest.approx(ELEVATOR_LIMIT_RAD, rel=1e-6)
    assert f["stability_reasons"][0].startswith("limit cycle: agent 1 elevator at ")


@pytest.mark.slow
def test_realistic_sensing_on_the_discrete_design_is_no_limit_cycle():
    # the discrete design on the realistic aircraft under the same sensing: no surface at a
    # limit, nothing grows; measured over 30 s: stable, elevator never at a limit
    path = FIG7.parent / "realistic" / "fig5_6_realistic.toml"
    s = _variant(path, "discrete_with_integral", ['sensing.model="realistic"',
                                                  "duration_s=12.0", 'transport.kind="direct"'])
    f = run_scenario(s, "native").summary["formation"]
    assert f["limit_cycles"] == [] and not f["growth"]["growing"]
    assert f["flight_checks"]["max_saturation_fraction"] == 0.0
    assert f["stable"] is True and f["stability_verdict"] == "stable"


@pytest.mark.parametrize("duration_s", [1e-9, 0.0125, 1.0])
def test_runs_of_a_sample_or_a_second_are_null_and_name_the_time_flown(duration_s):
    # the issue's 1e-9 s and 0.0125 s runs (one recorded sample) and a 1 s run, linear plant
    s = scenario_from_dict({"name": "q", "duration_s": duration_s, "plants": ["linear"],
                            "transport": {"kind": "direct"}})
    f = run_scenario(s, "linear").summary["formation"]
    assert f["stable"] is None and f["stability_verdict"] == "too short to judge"
    assert f"{duration_s:g} s flown" in f["stability_reasons"][0]
    (loop,) = f["loops"]  # the one loop flown, over the time flown
    assert (loop["t0_s"], loop["t1_s"]) == (0.0, pytest.approx(duration_s, rel=1e-12))
    assert loop["stable"] is True and f["growth"]["windows"] == 0
