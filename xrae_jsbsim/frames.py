"""Frame conversions: body <-> north-east-down, Euler angles <-> quaternions.

3-2-1 Euler angles (yaw psi, pitch theta, roll phi) [rad]. The one place the
direction cosine matrix is written; every other module converts through
here. The array functions accept scalars or arrays of equal shape and return
arrays with the 3x3 (or 4) axis last; :func:`euler_to_quaternion` and
:func:`quaternion_to_euler` are their scalar twins for per-frame hot paths
(MAVLink), tested equal to them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "air_relative_v_mps",
    "body_to_ned",
    "euler_from_quaternion",
    "euler_to_quaternion",
    "ned_to_body",
    "quaternion_from_euler",
    "quaternion_to_euler",
]


def body_to_ned(phi: np.ndarray | float, theta: np.ndarray | float,
                psi: np.ndarray | float) -> np.ndarray:
    """Direction cosine matrix C_nb, shape (..., 3, 3): v_ned = C_nb @ v_b.

    Examples
    --------
    >>> import numpy as np
    >>> C = body_to_ned(0.0, 0.0, np.pi / 2)   # heading east
    >>> np.round(C @ [1.0, 0.0, 0.0], 12)      # body x points east
    array([0., 1., 0.])
    """
    cph, sph = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cps, sps = np.cos(psi), np.sin(psi)
    c = np.empty((*np.broadcast(cph, cth, cps).shape, 3, 3))
    c[..., 0, 0] = cth * cps
    c[..., 0, 1] = sph * sth * cps - cph * sps
    c[..., 0, 2] = cph * sth * cps + sph * sps
    c[..., 1, 0] = cth * sps
    c[..., 1, 1] = sph * sth * sps + cph * cps
    c[..., 1, 2] = cph * sth * sps - sph * cps
    c[..., 2, 0] = -sth
    c[..., 2, 1] = sph * cth
    c[..., 2, 2] = cph * cth
    return c


def ned_to_body(phi: np.ndarray | float, theta: np.ndarray | float,
                psi: np.ndarray | float) -> np.ndarray:
    """C_bn = C_nb^T, shape (..., 3, 3): v_b = C_bn @ v_ned."""
    return np.swapaxes(body_to_ned(phi, theta, psi), -1, -2)


def air_relative_v_mps(v_mps: np.ndarray | float, phi: np.ndarray | float,
                       theta: np.ndarray | float, psi: np.ndarray | float,
                       wind_ned_mps: np.ndarray) -> np.ndarray | float:
    """Air-relative lateral body velocity v - (C_bn wind)_y [m/s] (V sin(beta)).

    ``v_mps`` the body v over ground, ``wind_ned_mps`` (..., 3) the air mass's
    velocity; scalars in, a float out.

    Examples
    --------
    >>> round(air_relative_v_mps(0.0, 0.0, 0.0, 0.0, np.array([0.0, 3.0, 0.0])), 12)
    -3.0
    """
    y_axis_ned = body_to_ned(phi, theta, psi)[..., :, 1]  # body y in NED
    out = np.asarray(v_mps) - np.sum(y_axis_ned * np.asarray(wind_ned_mps), axis=-1)
    return float(out) if out.ndim == 0 else out


def quaternion_from_euler(phi: np.ndarray | float, theta: np.ndarray | float,
                          psi: np.ndarray | float) -> np.ndarray:
    """Unit quaternion (w, x, y, z), shape (..., 4), rotating NED into body (MAVLink's order)."""
    cr, sr = np.cos(np.multiply(phi, 0.5)), np.sin(np.multiply(phi, 0.5))
    cp, sp = np.cos(np.multiply(theta, 0.5)), np.sin(np.multiply(theta, 0.5))
    cy, sy = np.cos(np.multiply(psi, 0.5)), np.sin(np.multiply(psi, 0.5))
    return np.stack([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ], axis=-1)


def euler_from_quaternion(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi, theta, psi) [rad] from a quaternion (w, x, y, z), shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def euler_to_quaternion(phi_rad: float, theta_rad: float, psi_rad: float) -> list[float]:
    """3-2-1 Euler angles [rad] to the unit quaternion [w, x, y, z] (body to NED).

    Examples
    --------
    >>> q = euler_to_quaternion(0.1, -0.2, 0.3)
    >>> [round(a, 12) for a in quaternion_to_euler(q)]
    [0.1, -0.2, 0.3]
    """
    cr, sr = math.cos(0.5 * phi_rad), math.sin(0.5 * phi_rad)
    cp, sp = math.cos(0.5 * theta_rad), math.sin(0.5 * theta_rad)
    cy, sy = math.cos(0.5 * psi_rad), math.sin(0.5 * psi_rad)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def quaternion_to_euler(q: list[float] | tuple[float, ...]) -> tuple[float, float, float]:
    """Unit quaternion [w, x, y, z] to 3-2-1 Euler angles (phi, theta, psi) [rad]."""
    w, x, y, z = q
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi
