"""ISA atmosphere identical to JSBSim's standard atmosphere (US 1976).

JSBSim's ``FGStandardAtmosphere`` converts the geometric altitude to a
geopotential one with an Earth radius of 6 356 766 m and evaluates the 1976
standard's layers. This module does the same in SI, with JSBSim's constants
(sea-level pressure 2116.228 psf, R* = 8.31432 J/(mol K), M = 28.9645 g/mol),
so both plants see the same air density to within rounding (tested against
JSBSim in tests/test_atmosphere.py).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "R_AIR_JKGK",
    "atmosphere",
    "density_kgm3",
    "geopotential_height_m",
]

_PSF = 4.4482216152605 / 0.3048**2
#: Sea-level pressure [Pa] (JSBSim's 2116.228 psf).
P0_PA = 2116.228 * _PSF
#: Sea-level temperature [K].
T0_K = 288.15
#: Standard gravity of the geopotential scale [m/s^2].
G0_MPS2 = 9.80665
#: Gas constant of dry air [J/(kg K)], R* / M as in JSBSim.
R_AIR_JKGK = 8.31432 / 28.9645e-3
#: Earth radius of the geopotential conversion [m].
R_EARTH_ISA_M = 6356766.0

# Layer bases (geopotential m) and lapse rates (K/m) of the 1976 standard to 47 km.
_H_BASE = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0])
_LAPSE = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0])


def _layer_tables() -> tuple[np.ndarray, np.ndarray]:
    t_base = [T0_K]
    p_base = [P0_PA]
    for i in range(len(_H_BASE) - 1):
        dh = _H_BASE[i + 1] - _H_BASE[i]
        t1 = t_base[i] + _LAPSE[i] * dh
        if _LAPSE[i] == 0.0:
            p1 = p_base[i] * np.exp(-G0_MPS2 * dh / (R_AIR_JKGK * t_base[i]))
        else:
            p1 = p_base[i] * (t1 / t_base[i]) ** (-G0_MPS2 / (R_AIR_JKGK * _LAPSE[i]))
        t_base.append(t1)
        p_base.append(p1)
    return np.array(t_base), np.array(p_base)


_T_BASE, _P_BASE = _layer_tables()


def geopotential_height_m(height_m: np.ndarray | float) -> np.ndarray:
    """Geopotential height [m] of a geometric height above sea level [m]."""
    h = np.asarray(height_m, dtype=float)
    return h * R_EARTH_ISA_M / (R_EARTH_ISA_M + h)


def atmosphere(height_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Temperature [K], pressure [Pa] and density [kg/m^3] at geometric height [m].

    Valid from sea level to 47 km geopotential; below sea level the first
    layer is extended.

    Examples
    --------
    >>> t, p, rho = atmosphere(0.0)
    >>> round(float(t), 2), round(float(p), 1), round(float(rho), 4)
    (288.15, 101325.5, 1.225)
    """
    hg = geopotential_height_m(height_m)
    i = np.clip(np.searchsorted(_H_BASE, hg, side="right") - 1, 0, len(_H_BASE) - 1)
    lapse = _LAPSE[i]
    t_b = _T_BASE[i]
    dh = hg - _H_BASE[i]
    t = t_b + lapse * dh
    with np.errstate(divide="ignore", invalid="ignore"):
        safe_lapse = np.where(lapse == 0, 1.0, lapse)
        p_grad = _P_BASE[i] * (t / t_b) ** (-G0_MPS2 / (R_AIR_JKGK * safe_lapse))
    p_iso = _P_BASE[i] * np.exp(-G0_MPS2 * dh / (R_AIR_JKGK * t_b))
    p = np.where(lapse == 0.0, p_iso, p_grad)
    rho = p / (R_AIR_JKGK * t)
    return t, p, rho


def density_kgm3(height_m: np.ndarray | float) -> np.ndarray:
    """Air density [kg/m^3] at geometric height above sea level [m]."""
    return atmosphere(height_m)[2]
