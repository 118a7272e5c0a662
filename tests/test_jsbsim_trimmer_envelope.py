"""JSBSim's own trimmer, do_trim(1), over 18-35 m/s x {0, 300, 1000, 3000} m (issue 15 item 6).

With the aircraft file's <alphalimits> it converges wherever our trim
(xrae_jsbsim.analysis.trim) exists and agrees with it to 0.01 deg in alpha
and elevator and 0.001 in throttle (measured worst: 4.0e-4 deg, 1.6e-5).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest

from xrae_jsbsim.aircraft_data import model_file
from xrae_jsbsim.analysis.crosscheck import jsbsim_trimmer
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import TrimError
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel

SPEEDS_MPS = (18.0, 20.0, 22.5, 25.0, 27.5, 30.0, 32.5, 35.0)
HEIGHTS_M = (0.0, 300.0, 1000.0, 3000.0)


@pytest.fixture(scope="module")
def model() -> JSBSimModel:
    return JSBSimModel()


def test_alphalimits_cover_the_envelopes_trims() -> None:
    aero = ET.parse(model_file()).getroot().find("aerodynamics")
    assert aero is not None
    lim = aero.find("alphalimits")
    assert lim is not None and lim.get("unit") == "DEG"
    lo, hi = (float(lim.findtext(k, "nan")) for k in ("min", "max"))
    # [deg] trims of 18-38 m/s, 0-3000 m: -12.6..+6.1; the top below the lift peak (7.9 deg)
    assert lo <= -15.0 and 6.1 < hi < 7.9


@pytest.mark.parametrize("height_m", HEIGHTS_M)
def test_do_trim_full_converges_and_agrees(model: JSBSimModel, height_m: float) -> None:
    checked = 0
    for v in SPEEDS_MPS:
        if (v, height_m) == (18.0, 3000.0):
            continue  # our trim does not exist there (test_no_trim_in_a_stall_says_so)
        op = trim(model, v, height_m)
        alpha, elevator, throttle = jsbsim_trimmer(model, v, height_m, mode=1)
        assert abs(math.degrees(alpha - op.alpha_rad)) <= 0.01  # [deg]
        assert abs(math.degrees(elevator - op.elevator_rad)) <= 0.01  # [deg]
        assert abs(throttle - op.throttle) <= 0.001
        checked += 1
    assert checked == len(SPEEDS_MPS) - (height_m == 3000.0)


def test_no_trim_in_a_stall_says_so(model: JSBSimModel) -> None:
    with pytest.raises(TrimError, match="stalls before it carries the weight"):
        trim(model, 18.0, 3000.0)
