"""Integral action: augmentation rows, K_P / K_I split, tracking, stability, anti-windup."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import (
    IntegralSpec,
    IntegralSpecError,
    augment,
    augmented_weights,
    certify,
    closed_loop_eigenvalues,
    closed_loop_matrix,
    conditional_integration,
    design_paper_integral,
    direct_closed_loop_eigenvalues,
    eigenvalue_set_distance,
    paper_graph,
    ring,
    spectral_abscissa,
    trim_pitch_from_model,
)
from controllers.paper import A_PAPER, AIRSPEED_TRIM_MPS, B_PAPER, Q_II_PAPER, Q_IJ_PAPER

SPECS = [IntegralSpec(), IntegralSpec(outputs=("height",)), IntegralSpec(outputs=("airspeed",))]
SPEC_IDS = ["height+airspeed", "height", "airspeed"]


def test_trim_pitch_from_gravity_column():
    theta0 = trim_pitch_from_model(A_PAPER)
    assert np.degrees(theta0) == pytest.approx(-4.896, abs=1e-3)  # PAPER-NOTES 2: about -4.9 deg
    # the gravity column is -g (cos theta0, sin theta0): g comes back as 9.807
    assert np.hypot(A_PAPER[0, 3], A_PAPER[1, 3]) == pytest.approx(9.807, abs=1e-3)


def test_augmented_rows():
    model = augment(A_PAPER, B_PAPER, IntegralSpec())
    th = trim_pitch_from_model(A_PAPER)
    assert model.states == ("u", "w", "q", "theta", "h", "z_h", "z_V")
    np.testing.assert_allclose(
        model.A[4], [np.sin(th), -np.cos(th), 0, AIRSPEED_TRIM_MPS, 0, 0, 0], atol=1e-15
    )  # h_dot row
    np.testing.assert_allclose(model.A[5], [0, 0, 0, 0, 1, 0, 0], atol=0.0)  # z_h_dot = h
    np.testing.assert_allclose(model.A[6], [np.cos(th), np.sin(th), 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(model.A[:4, :4], A_PAPER, atol=0.0)
    np.testing.assert_allclose(model.B[:4], B_PAPER, atol=0.0)
    np.testing.assert_allclose(model.B[4:], 0.0, atol=0.0)


def test_level_flight_climb_rate_closed_form():
    # theta up by 0.01 rad with u, w unchanged tilts the velocity up by 0.01 rad: h_dot = V0 theta
    model = augment(A_PAPER, B_PAPER, IntegralSpec())
    x = np.array([0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    assert (model.A @ x)[4] == pytest.approx(0.3, rel=1e-12)  # 30 m/s * 0.01 rad
    # a velocity change along the trim velocity vector changes airspeed one for one
    th = trim_pitch_from_model(A_PAPER)
    along = np.array([np.cos(th), np.sin(th), 0, 0, 0, 0, 0])
    assert (model.C @ along)[1] == pytest.approx(1.0, rel=1e-12)
    assert (model.A @ along)[4] == pytest.approx(0.0, abs=1e-15)  # no climb


def test_height_only_and_airspeed_only_shapes():
    h_only = augment(A_PAPER, B_PAPER, IntegralSpec(outputs=("height",)))
    assert h_only.states == ("u", "w", "q", "theta", "h", "z_h")
    v_only = augment(A_PAPER, B_PAPER, IntegralSpec(outputs=("airspeed",)))
    assert v_only.states == ("u", "w", "q", "theta", "z_V")  # no h: it would be unobservable


def test_weights_are_block_diagonal_as_documented():
    spec = IntegralSpec(gamma=2.0, rho=5.0)
    model = augment(A_PAPER, B_PAPER, spec)
    own, cross, r = augmented_weights(Q_II_PAPER, Q_IJ_PAPER, model, spec)
    np.testing.assert_allclose(np.diag(own), [0.3, 3, 0.15, 3, 0, 2, 2], atol=0.0)
    np.testing.assert_allclose(np.diag(cross), [-0.1, -1, -0.05, -1, 0, 0, 0], atol=0.0)
    np.testing.assert_allclose(own - np.diag(np.diag(own)), 0.0, atol=0.0)
    np.testing.assert_allclose(r, 5.0 * np.eye(2), atol=0.0)


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_integral_design_identities_and_split(spec):
    design = design_paper_integral(paper_graph(), spec)
    cert = certify(design.distributed)
    assert cert.identity_relative_error < 1e-8
    assert cert.structure_relative_error < 1e-8
    k = design.model.n_proportional
    np.testing.assert_array_equal(np.hstack([design.K_P, design.K_I]), design.distributed.K)
    np.testing.assert_array_equal(np.hstack([design.K12_P, design.K12_I]), design.distributed.K12)
    assert design.K_I.shape == (2, len(spec.outputs))
    assert design.K_P.shape == (2, k)
    assert cert.cost_ratio >= 1.0 - 1e-9


@pytest.mark.parametrize(
    ("spec", "alpha", "alpha_lost"),
    [(SPECS[0], -0.470642, -0.472977), (SPECS[1], -0.183519, -0.206114)],
    ids=SPEC_IDS[:2],
)
def test_paper_integral_stable_with_and_without_link_1_2(spec, alpha, alpha_lost):
    design = design_paper_integral(paper_graph(), spec).distributed
    assert spectral_abscissa(design) == pytest.approx(alpha, abs=1e-6)  # measured
    assert spectral_abscissa(design, [(1, 2)]) == pytest.approx(alpha_lost, abs=1e-6)
    for lost in ((), ((1, 2),)):
        direct = direct_closed_loop_eigenvalues(design, lost)
        assert eigenvalue_set_distance(direct, closed_loop_eigenvalues(design, lost)) < 1e-9
        assert np.max(direct.real) < 0.0


@pytest.mark.parametrize("spec", SPECS[:2], ids=SPEC_IDS[:2])
@pytest.mark.parametrize("lost", [(), ((1, 2),)], ids=["intact", "link 1-2 lost"])
def test_formation_tracks_step_references_without_error(spec, lost):
    # z_dot = C x - r: the equilibrium under constant references has y = r for every agent
    design = design_paper_integral(paper_graph(), spec)
    d = design.distributed
    n, p = d.n_states, len(spec.outputs)
    acl = closed_loop_matrix(d, lost).toarray()
    refs = np.array([[5.0, 1.0], [-3.0, -0.5], [2.0, 0.0], [0.0, 2.0]])[:, :p]  # [m, m/s]
    forcing = np.zeros(4 * n)
    for i in range(4):
        forcing[i * n + n - p : (i + 1) * n] = -refs[i]
    x_ss = np.linalg.solve(acl, -forcing)
    for i in range(4):
        y = design.model.C @ x_ss[i * n : (i + 1) * n]
        np.testing.assert_allclose(y, refs[i], atol=1e-9)  # zero steady-state error


def test_integral_design_on_a_ring():
    design = design_paper_integral(ring(20))
    assert spectral_abscissa(design.distributed) < 0.0


def test_conditional_integration_freezes_only_the_winding_direction():
    k_i = design_paper_integral(paper_graph()).local_gains(1).own[:, 5:]
    z = np.array([0.2, -0.1])
    # airspeed below reference: error < 0; throttle pinned at its upper limit
    error = np.array([0.0, -10.0])
    throttle_effect = -k_i[1, 1] * error[1]
    assert throttle_effect > 0.0  # integrating would raise the throttle further
    pinned = conditional_integration(z, error, 0.02, k_i, (False, True), (False, False))
    np.testing.assert_array_equal(pinned, z)  # exactly frozen
    free = conditional_integration(z, error, 0.02, k_i, (False, False), (False, False))
    np.testing.assert_allclose(free, z + error * 0.02, atol=1e-15)
    # error of the other sign lowers the throttle: allowed while pinned high (unwinding)
    back = conditional_integration(z, -error, 0.02, k_i, (False, True), (False, False))
    np.testing.assert_allclose(back, z - error * 0.02, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"outputs": ("altitude",)}, "distinct names"),
        ({"outputs": ()}, "distinct names"),
        ({"outputs": ("height", "height")}, "distinct names"),
        ({"gamma": 0.0}, "positive"),
        ({"rho": -1.0}, "positive"),
        ({"airspeed0_mps": 0.0}, "trim airspeed"),
    ],
)
def test_bad_specs(kwargs, message):
    with pytest.raises(IntegralSpecError, match=message):
        IntegralSpec(**kwargs)


def test_augment_needs_the_longitudinal_model():
    with pytest.raises(IntegralSpecError, match="longitudinal model"):
        augment(np.eye(3), np.ones((3, 2)), IntegralSpec())
