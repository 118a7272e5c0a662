"""ISA atmosphere: the 1976 standard's published values and JSBSim's own numbers."""

from __future__ import annotations

import jsbsim
import numpy as np
import pytest

from xrae_jsbsim.aircraft_data import FT, SLUG, aircraft_root
from xrae_jsbsim.atmosphere import atmosphere, density_kgm3, geopotential_height_m


def test_sea_level_matches_the_standard() -> None:
    t, p, rho = atmosphere(0.0)
    assert float(t) == pytest.approx(288.15, abs=1e-9)
    # JSBSim's sea-level pressure 2116.228 psf is 101325.54 Pa: within 1 Pa of 101325
    assert float(p) == pytest.approx(101325.0, abs=1.0)
    assert float(rho) == pytest.approx(1.2250, abs=5e-5)  # US 1976 table: 1.2250 kg/m^3


def test_tropopause_temperature() -> None:
    # 11 000 m geopotential is the tropopause: 216.65 K, 22 632 Pa (US 1976 tables)
    h = 11000.0 * 6356766.0 / (6356766.0 - 11000.0)  # geometric height of it
    t, p, _ = atmosphere(h)
    assert float(t) == pytest.approx(216.65, abs=1e-6)
    assert float(p) == pytest.approx(22632.0, rel=1e-4)


def test_geopotential_is_below_geometric() -> None:
    assert float(geopotential_height_m(300.0)) == pytest.approx(299.98584, abs=1e-5)


@pytest.fixture(scope="module")
def fdm() -> jsbsim.FGFDMExec:
    f = jsbsim.FGFDMExec(str(aircraft_root().parent), None)
    f.set_debug_level(0)
    f.set_aircraft_path("aircraft")
    f.set_engine_path("aircraft/xrae1/Engines")
    assert f.load_model("xrae1")
    return f


@pytest.mark.parametrize("height_m", [0.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0, 15000.0])
def test_density_equals_jsbsim(fdm: jsbsim.FGFDMExec, height_m: float) -> None:
    fdm["ic/h-sl-ft"] = height_m / FT
    fdm["ic/vt-fps"] = 30.0 / FT
    fdm.run_ic()
    rho_jsbsim = fdm["atmosphere/rho-slugs_ft3"] * SLUG / FT**3
    # relative 1e-8: the two differ only by floating-point rounding
    assert float(density_kgm3(height_m)) == pytest.approx(rho_jsbsim, rel=1e-8)


def test_vectorized() -> None:
    h = np.array([0.0, 500.0, 12000.0])
    assert density_kgm3(h).shape == (3,)
    assert np.all(np.diff(density_kgm3(h)) < 0)
