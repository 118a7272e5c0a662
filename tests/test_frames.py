"""Frame conversions: orthonormality and round trips."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as hs

from xrae_jsbsim.frames import (
    body_to_ned,
    euler_from_quaternion,
    ned_to_body,
    quaternion_from_euler,
)

angles = hs.tuples(
    hs.floats(-3.1, 3.1), hs.floats(-1.5, 1.5), hs.floats(-3.1, 3.1)
)


@settings(max_examples=200, deadline=None)
@given(angles)
def test_dcm_is_a_rotation(a: tuple[float, float, float]) -> None:
    C = body_to_ned(*a)
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(C) - 1.0) < 1e-12


@settings(max_examples=200, deadline=None)
@given(angles, hs.tuples(*(hs.floats(-50, 50),) * 3))
def test_body_ned_round_trip(a: tuple[float, float, float], v: tuple[float, ...]) -> None:
    vb = np.array(v)
    np.testing.assert_allclose(ned_to_body(*a) @ (body_to_ned(*a) @ vb), vb, atol=1e-10)


@settings(max_examples=200, deadline=None)
@given(angles)
def test_quaternion_round_trip(a: tuple[float, float, float]) -> None:
    q = quaternion_from_euler(*a)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    np.testing.assert_allclose(euler_from_quaternion(q), a, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(angles)
def test_quaternion_and_dcm_agree(a: tuple[float, float, float]) -> None:
    w, x, y, z = quaternion_from_euler(*a)
    # DCM of a unit quaternion (body-to-NED), standard closed form
    C = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    np.testing.assert_allclose(C, body_to_ned(*a), atol=1e-12)


def test_known_orientations() -> None:
    # nose up 90 deg: body x points up (-down)
    np.testing.assert_allclose(body_to_ned(0.0, np.pi / 2, 0.0) @ [1, 0, 0], [0, 0, -1], atol=1e-15)
    # right wing down 90 deg: body y points down
    np.testing.assert_allclose(body_to_ned(np.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
