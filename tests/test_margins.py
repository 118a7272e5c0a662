"""controllers.margins: the paper's design at 40 Hz and its delay margins (PAPER-NOTES.md 7)."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import (
    design_distributed,
    design_paper,
    design_paper_integral,
    paper_graph,
    paper_weights,
)
from controllers.margins import loop_margins, spectral_radii
from controllers.paper import A_PAPER, B_PAPER
from controllers.sampled import FormationTiming

#: PAPER-NOTES.md section 7: (fresh, one tick old) delay margins [s] at 40 Hz; tolerance 0.2 ms.
PAPER_MARGINS_S = {"distributed": (9.7e-3, 6.8e-3), "integral": (9.1e-3, 6.3e-3)}
MARGIN_TOL_S = 0.2e-3


@pytest.fixture(scope="module")
def paper_margins():
    g = paper_graph()
    t = FormationTiming(40.0, 0.0, "one_tick_old")
    return {
        "distributed": loop_margins(design_paper(g), t, lost_links=[(1, 2)]),
        "integral": loop_margins(design_paper_integral(g), t, lost_links=[(1, 2)]),
    }


@pytest.mark.parametrize("kind", ["distributed", "integral"])
def test_paper_design_margins_at_40_hz(paper_margins, kind):
    m = paper_margins[kind]
    fresh, old = PAPER_MARGINS_S[kind]
    assert m.delay_margin_fresh_s == pytest.approx(fresh, abs=MARGIN_TOL_S)
    assert m.delay_margin_one_tick_old_s == pytest.approx(old, abs=MARGIN_TOL_S)
    assert m.delay_margin_s == m.delay_margin_one_tick_old_s  # the timing asked for
    assert m.delay_margin_found
    # without delay the loop is stable but close to the unit circle (poles at 30-50 rad/s)
    assert 0.98 < m.spectral_radius < 1.0
    assert m.stable


def test_link_loss_keeps_the_loop_stable_without_delay(paper_margins):
    for m in paper_margins.values():
        assert m.lost_links == ((1, 2),)
        assert m.spectral_radius_after_faults < 1.0
        assert m.delay_margin_after_faults_s > 0.0


def test_radius_crosses_one_at_the_margin(paper_margins):
    d = design_paper(paper_graph())
    margin = paper_margins["distributed"].delay_margin_one_tick_old_s
    below = spectral_radii(d, FormationTiming(40.0, margin - 1e-5, "one_tick_old"))[0]
    above = spectral_radii(d, FormationTiming(40.0, margin + 1e-5, "one_tick_old"))[0]
    assert below < 1.0 < above


def test_integrators_by_the_law_or_continuous_agree():
    # the law's rectangle rule and a continuous integrator give the same margin within 0.01 ms
    d = design_paper_integral(paper_graph())
    t = FormationTiming(40.0)
    law = loop_margins(d, t, integrators="law")
    cont = loop_margins(d, t, integrators="continuous")
    assert law.delay_margin_fresh_s == pytest.approx(cont.delay_margin_fresh_s, abs=1e-5)
    assert law.delay_margin_one_tick_old_s == pytest.approx(cont.delay_margin_one_tick_old_s,
                                                            abs=1e-5)


def test_actuator_lag_eats_the_margin():
    d = design_paper(paper_graph())
    ideal = loop_margins(d, FormationTiming(40.0))
    lagged = loop_margins(d, FormationTiming(40.0), actuator_time_constants_s=(0.02, 0.0))
    # a 20 ms servo lag alone: the paper's design is unstable with no delay at all
    assert lagged.spectral_radius > 1.0
    assert lagged.delay_margin_s == 0.0
    assert ideal.delay_margin_s > 6e-3


def test_same_gains_on_another_model():
    d = design_paper(paper_graph())
    B = B_PAPER.copy()
    B[2, 0] *= 0.5  # a weaker elevator than assumed: more delay margin
    base = loop_margins(d, FormationTiming(40.0), A_PAPER, B_PAPER)
    weak = loop_margins(d, FormationTiming(40.0), A_PAPER, B)
    assert base.delay_margin_fresh_s == pytest.approx(
        loop_margins(d, FormationTiming(40.0)).delay_margin_fresh_s, abs=1e-12)
    assert weak.delay_margin_fresh_s > base.delay_margin_fresh_s
    assert np.isfinite(weak.spectral_radius)


@pytest.mark.parametrize(
    ("scale", "redesigned_ms", "same_gains_ms"),
    # docs/aircraft.md, "How much rides on B[2][0]": LQR (fresh, one tick old) [ms], to 0.05 ms;
    # None: unstable with no delay
    [(0.5, (19.6, 16.4), (19.1, 15.6)), (1.5, (6.1, 3.3), None)],
)
def test_b20_sensitivity(scale, redesigned_ms, same_gains_ms):
    g = paper_graph()
    q_ii, q_ij = paper_weights(g.d_max)
    B = B_PAPER.copy()
    B[2, 0] *= scale
    red = loop_margins(design_distributed(A_PAPER, B, q_ii, q_ij, 10.0 * np.eye(2), g),
                       FormationTiming(40.0))
    same = loop_margins(design_paper(g), FormationTiming(40.0), A_PAPER, B)
    got = (1e3 * red.delay_margin_fresh_s, 1e3 * red.delay_margin_one_tick_old_s)
    assert got == pytest.approx(redesigned_ms, abs=0.05)
    if same_gains_ms is None:
        assert same.spectral_radius > 1.0 and same.delay_margin_s == 0.0
    else:
        got = (1e3 * same.delay_margin_fresh_s, 1e3 * same.delay_margin_one_tick_old_s)
        assert got == pytest.approx(same_gains_ms, abs=0.05)
