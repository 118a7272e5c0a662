"""The numba direction-cosine matrix of the native model equals :mod:`xrae_jsbsim.frames`.

``frames.body_to_ned`` is the one written-down DCM; the native model's
compiled kernel (``plants/native_model.derivatives_into``) writes its own
copy for numba. The kernel's position rates are ``C_nb @ v_b`` (with the
third row negated: height rate = -down rate), so a unit body velocity along
body axis j reads out column j of its matrix exactly (the other two terms are
multiplied by 0). Those nine entries are compared with ``frames`` on random
attitudes.
"""

from __future__ import annotations

import math

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.frames import body_to_ned
from xrae_jsbsim.plants.native_model import NativeModel

#: Absolute tolerance on each DCM entry (entries are at most 1 in size; numba's
#: libm and numpy's sin/cos may differ by an ulp, 2.2e-16, in a product of three).
DCM_ATOL = 1e-15

#: Random attitudes checked (seeded, so a failure repeats).
N_ATTITUDES = 500


def _kernel_dcm(model: NativeModel, phi: float, theta: float, psi: float) -> np.ndarray:
    """C_nb (3, 3) as the compiled kernel builds it, read from its position rates."""
    c = np.empty((3, 3))
    controls = np.zeros(st.N_CONTROLS)
    for j, axis in enumerate((st.U, st.V, st.W)):
        x = np.zeros(st.N_STATES)
        x[st.HEIGHT] = 300.0
        x[st.PHI], x[st.THETA], x[st.PSI] = phi, theta, psi
        x[axis] = 1.0  # unit body velocity along axis j [m/s]
        rates = model.derivatives(x, controls)
        c[:, j] = rates[st.NORTH], rates[st.EAST], -rates[st.HEIGHT]
    return c


def test_kernel_dcm_equals_frames_on_random_attitudes() -> None:
    model = NativeModel()
    rng = np.random.default_rng(20261216)
    phi = rng.uniform(-math.pi, math.pi, N_ATTITUDES)
    # pitch short of +/-90 deg, where the Euler kinematics are singular
    theta = rng.uniform(-0.49 * math.pi, 0.49 * math.pi, N_ATTITUDES)
    psi = rng.uniform(-math.pi, math.pi, N_ATTITUDES)
    expected = body_to_ned(phi, theta, psi)
    worst = 0.0
    for k in range(N_ATTITUDES):
        got = _kernel_dcm(model, float(phi[k]), float(theta[k]), float(psi[k]))
        worst = max(worst, float(np.abs(got - expected[k]).max()))
    assert worst <= DCM_ATOL, f"largest entry difference {worst:.3e}"


def test_readout_sees_a_known_attitude() -> None:
    # Heading east, level: body x is east, body y south, body z down (closed form).
    got = _kernel_dcm(NativeModel(), 0.0, 0.0, math.pi / 2)
    expected = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(got, expected, atol=1e-15)  # cos(pi/2) = 6.1e-17
