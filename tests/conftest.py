"""Shared fixtures: the native and JSBSim models and their trims at the paper's condition."""

from __future__ import annotations

import pytest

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
