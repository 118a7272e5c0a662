"""Shared fixtures: the native and JSBSim models and their trims at the paper's condition,
and flights that tests in several files check.

A session fixture is made once per process: under xdist (addopts ``-n auto``) once per
worker. Tests that share an expensive one carry ``@pytest.mark.xdist_group(NAME)`` with
the fixture's group name below, so that ``--dist loadgroup`` runs them on one worker and
the flight is flown once.
"""

from __future__ import annotations

import pytest

from xrae_jsbsim.analysis import turbulence_check
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel
from xrae_jsbsim.plants.native_model import NativeModel


@pytest.fixture(scope="session")
def native_model() -> NativeModel:
    return NativeModel()


@pytest.fixture(scope="session")
def native_trim(native_model: NativeModel) -> OperatingPoint:
    """Trim at 30 m/s, 300 m ISA (the identification condition)."""
    return trim(native_model)


@pytest.fixture(scope="session")
def jsbsim_model() -> JSBSimModel:
    return JSBSimModel()


@pytest.fixture(scope="session")
def jsbsim_trim(jsbsim_model: JSBSimModel) -> OperatingPoint:
    """JSBSim's trim at 30 m/s, 300 m ISA, by the same routine as the native one."""
    return trim(jsbsim_model)


@pytest.fixture(scope="session")
def milspec_light_record() -> turbulence_check.JSBSimTurbulenceRecord:
    """The cross-check's turbulence flight: 128 JSBSim aircraft through milspec "light" at
    150 m, seed 7, 30 s of warm-up and 60 s sampled at 20 Hz (about 40 s of wall time).

    Its tests carry ``@pytest.mark.xdist_group("jsbsim_milspec_light")``.
    """
    return turbulence_check.jsbsim_turbulence_record()
