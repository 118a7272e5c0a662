"""Read (and, for ``identify``, rewrite) the X-RAE1 numbers in aircraft/xrae1/.

The JSBSim aircraft file is the one home of the aircraft's numbers. The
native plant never carries its own copy: it reads this module's
:class:`AircraftData`, which is parsed from the same XML that JSBSim loads,
converting JSBSim's units to SI once, here.

What is read:

- ``<metrics>``: wing area, span, chord;
- ``<mass_balance>``: mass and inertias (JSBSim's file convention for the
  product of inertia is the negative of the textbook Jxz, see the file);
- ``<planet>``: radius and GM of the spherical, non-rotating test planet;
- ``<external_reactions>``: the propeller (diameter, full speed n_max and
  the thrust-coefficient table C_T(J) of its thrust force);
- ``<property value=...>`` declarations in ``<flight_control>`` (surface
  limits, actuator lags and rate limits, ``xrae1/actuators/NAME``) and
  ``<aerodynamics>`` (coefficients, ``xrae1/aero/NAME``, and the model's
  range of validity, ``xrae1/validity/*``).
"""

from __future__ import annotations

import itertools
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any

from xrae_jsbsim.errors import AircraftDataError

__all__ = [
    "AIRCRAFT_NAME",
    "FT",
    "LBF",
    "PLANETS",
    "SLUG",
    "ActuatorData",
    "AircraftData",
    "aircraft_root",
    "engine_file",
    "load_aircraft",
    "model_file",
    "planet_axes_m",
    "planet_file",
    "table_lookup",
    "write_aero_coefficients",
    "write_prop_speed",
]

#: Metres per foot (exact).
FT = 0.3048
#: Newtons per pound-force (exact).
LBF = 4.4482216152605
#: Kilograms per slug.
SLUG = LBF / FT
#: ISA sea-level density [kg/m^3], for the static thrust figure.
_RHO_SEA_LEVEL_KGM3 = 1.225

#: Planets a plant can fly: the aircraft file's own non-rotating test sphere,
#: or a definition ``Planets/<name>.xml`` beside it (JSBSim's rotating WGS84 Earth).
PLANETS: tuple[str, ...] = ("test_sphere", "wgs84")

#: Name of the aircraft folder and file under the aircraft root.
AIRCRAFT_NAME = "xrae1"

_UNIT_TO_SI: dict[str, float] = {
    "M": 1.0,
    "FT": FT,
    "IN": 0.0254,
    "M2": 1.0,
    "FT2": FT * FT,
    "KG": 1.0,
    "LBS": 0.45359237,
    "KG*M2": 1.0,
    "SLUG*FT2": SLUG * FT * FT,
    "WATTS": 1.0,
    "FT3/SEC2": FT**3,
    "M3/SEC2": 1.0,
    "RAD/SEC": 1.0,
}

_AERO_PREFIX = "xrae1/aero/"
_LIMIT_PREFIX = "xrae1/limits/"
_VALIDITY_PREFIX = "xrae1/validity/"
_PROP_PREFIX = "xrae1/prop/"
_ACTUATOR_PREFIX = "xrae1/actuators/"


def aircraft_root() -> Path:
    """Return the folder that holds ``xrae1/xrae1.xml`` (JSBSim's aircraft path).

    ``XRAE_AIRCRAFT_DIR`` overrides the default, the ``aircraft/`` folder of
    the source checkout this package runs from.
    """
    env = os.environ.get("XRAE_AIRCRAFT_DIR")
    root = Path(env) if env else Path(__file__).resolve().parent.parent / "aircraft"
    if not (root / AIRCRAFT_NAME / f"{AIRCRAFT_NAME}.xml").is_file():
        raise AircraftDataError(
            f"aircraft definition not found: {root / AIRCRAFT_NAME / (AIRCRAFT_NAME + '.xml')}; "
            "install the project editable from its checkout (pip install -e .) "
            "or set XRAE_AIRCRAFT_DIR to the folder that contains xrae1/"
        )
    return root


def model_file(root: Path | None = None) -> Path:
    """Path of the JSBSim aircraft file."""
    base = aircraft_root() if root is None else root
    return base / AIRCRAFT_NAME / f"{AIRCRAFT_NAME}.xml"


def engine_file(root: Path | None = None) -> Path:
    """Path of the engine file named by the aircraft file's ``<engine file=...>``."""
    path = model_file(root)
    engine = _parse(path).find("propulsion/engine")
    if engine is None or not engine.get("file"):
        raise AircraftDataError(f"{path}: <propulsion> has no <engine file=...>")
    return path.parent / "Engines" / f"{engine.get('file')}.xml"


def planet_file(name: str, root: Path | None = None) -> Path:
    """Path of a planet definition ``Planets/<name>.xml`` beside the aircraft file."""
    path = model_file(root).parent / "Planets" / f"{name}.xml"
    if not path.is_file():
        raise AircraftDataError(f"planet definition not found: {path}")
    return path


def planet_axes_m(path: Path) -> tuple[float, float]:
    """Semi-major and semi-minor axes [m] of a ``<planet>`` file."""
    planet = _parse(path)
    return (_value_si(planet.find("semimajor_axis"), "semimajor_axis", path),
            _value_si(planet.find("semiminor_axis"), "semiminor_axis", path))


@dataclass(frozen=True)
class ActuatorData:
    """Servo and motor dynamics of the aircraft file's ``<actuator>`` components.

    Attributes
    ----------
    surface_lag_rps
        First-order lag w of the elevator, aileron and rudder servos, w / (s + w) [1/s].
    surface_rate_limit_rps
        Surface rate limit [rad/s].
    motor_lag_rps
        First-order lag of the motor/ESC thrust response to the throttle [1/s].
    """

    surface_lag_rps: float = math.inf
    surface_rate_limit_rps: float = math.inf
    motor_lag_rps: float = math.inf

    def lags_rps(self) -> tuple[float, float, float, float]:
        """Lags (elevator, aileron, rudder, throttle) [1/s]."""
        w = self.surface_lag_rps
        return (w, w, w, self.motor_lag_rps)

    def rate_limits(self) -> tuple[float, float, float, float]:
        """Rate limits (elevator, aileron, rudder [rad/s], throttle [1/s], inf = none)."""
        r = self.surface_rate_limit_rps
        return (r, r, r, math.inf)

    def properties(self) -> dict[str, float]:
        """The ``xrae1/actuators/*`` JSBSim properties of these dynamics (finite ones only).

        The inverse of reading them from the file: a plant writes them into its FDM.

        >>> ActuatorData(20.0, 5.0, 10.0).properties()["xrae1/actuators/surface-lag-rps"]
        20.0
        """
        values = {"surface-lag-rps": self.surface_lag_rps,
                  "surface-rate-limit-rps": self.surface_rate_limit_rps,
                  "motor-lag-rps": self.motor_lag_rps}
        return {_ACTUATOR_PREFIX + k: float(v) for k, v in values.items() if math.isfinite(v)}

    def time_constants_s(self) -> tuple[float, float]:
        """(servo, motor) first-order time constants 1 / lag [s]; 0 for an instant one.

        >>> ActuatorData(30.0, 5.0, 10.0).time_constants_s() == (1 / 30.0, 0.1)
        True
        """
        return (1.0 / self.surface_lag_rps if math.isfinite(self.surface_lag_rps) else 0.0,
                1.0 / self.motor_lag_rps if math.isfinite(self.motor_lag_rps) else 0.0)

    def replaced(self, servo_time_constant_s: float | None = None,
                 motor_time_constant_s: float | None = None,
                 servo_rate_limit_rps: float | None = None) -> ActuatorData:
        """A copy with the servo and motor time constants [s] and the servo rate limit
        [rad/s] replaced where given (None: kept).

        >>> ActuatorData(30.0, 5.0, 10.0).replaced(servo_time_constant_s=0.05).surface_lag_rps
        20.0
        """
        given = (("servo time constant [s]", servo_time_constant_s),
                 ("motor time constant [s]", motor_time_constant_s),
                 ("servo rate limit [rad/s]", servo_rate_limit_rps))
        for name, value in given:
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise AircraftDataError(f"{name} must be positive and finite, got {value!r}")
        return replace(
            self,
            surface_lag_rps=(self.surface_lag_rps if servo_time_constant_s is None
                             else 1.0 / servo_time_constant_s),
            motor_lag_rps=(self.motor_lag_rps if motor_time_constant_s is None
                           else 1.0 / motor_time_constant_s),
            surface_rate_limit_rps=(self.surface_rate_limit_rps if servo_rate_limit_rps is None
                                    else float(servo_rate_limit_rps)))


@dataclass(frozen=True)
class AircraftData:
    """The X-RAE1's numbers in SI units.

    Attributes
    ----------
    mass_kg
        Mass [kg].
    wing_area_m2, span_m, chord_m
        Reference area [m^2], span [m], mean aerodynamic chord [m].
    jx_kgm2, jy_kgm2, jz_kgm2, jxz_kgm2
        Inertias about the body axes through the CG [kg m^2]; ``jxz_kgm2``
        in the textbook convention J = [[Jx, 0, -Jxz], [0, Jy, 0], [-Jxz, 0, Jz]].
    thrust_max_n
        Static thrust at full throttle at sea level (ISA) [N]; the thrust
        falls with airspeed (:meth:`thrust_n`), along body x through the CG.
    elevator_max_rad, aileron_max_rad, rudder_max_rad
        Symmetric surface limits [rad].
    planet_radius_m, planet_gm_m3ps2
        Radius [m] and gravitational parameter [m^3/s^2] of the test planet.
    aero
        Aerodynamic coefficients by name (``CL0``, ``CL_alpha``, ...); rate
        derivatives per non-dimensional rate (p b/2V, q c/2V, r b/2V).
    v_ref_mps
        Reference airspeed of the Cm_u term [m/s].
    source
        The aircraft file these numbers were read from.
    alpha_valid_rad
        (lowest, highest) angle of attack [rad] where the aerodynamic model
        is meant to hold (attached flow, the stall, early separated flow).
    beta_valid_rad
        Largest sideslip magnitude [rad] of the model's range of validity.
    prop_diameter_m, prop_speed_max_rps
        Propeller diameter [m] and full-throttle speed n_max [rev/s].
    prop_ct_table
        (advance ratio J, thrust coefficient C_T) points, J increasing.
    actuators
        Servo and motor dynamics (used when a plant runs ``actuators="realistic"``).
    """

    mass_kg: float
    wing_area_m2: float
    span_m: float
    chord_m: float
    jx_kgm2: float
    jy_kgm2: float
    jz_kgm2: float
    jxz_kgm2: float
    thrust_max_n: float
    elevator_max_rad: float
    aileron_max_rad: float
    rudder_max_rad: float
    planet_radius_m: float
    planet_gm_m3ps2: float
    aero: Mapping[str, float]
    v_ref_mps: float
    source: Path
    alpha_valid_rad: tuple[float, float] = (-math.pi, math.pi)
    beta_valid_rad: float = math.pi / 2
    prop_diameter_m: float = 0.0
    prop_speed_max_rps: float = 0.0
    prop_ct_table: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    actuators: ActuatorData = ActuatorData()

    def gravity_mps2(self, height_m: float) -> float:
        """Gravity at ``height_m`` above the test planet's surface [m/s^2]."""
        r = self.planet_radius_m + height_m
        return self.planet_gm_m3ps2 / (r * r)

    def thrust_n(self, throttle: float, airspeed_mps: float, density_kgm3: float) -> float:
        """Propeller thrust [N]: throttle rho n_max^2 D^4 C_T(V / (n_max D)).

        C_T is interpolated linearly in the table and held constant beyond
        its ends, as JSBSim's table lookup (and the native kernel) do.
        """
        n, d = self.prop_speed_max_rps, self.prop_diameter_m
        if n * d <= 0.0:
            return 0.0
        return throttle * density_kgm3 * n * n * d**4 * table_lookup(
            self.prop_ct_table, airspeed_mps / (n * d))

    def surface_limits_rad(self) -> tuple[float, float, float]:
        """(elevator, aileron, rudder) limits [rad], symmetric about zero."""
        return (self.elevator_max_rad, self.aileron_max_rad, self.rudder_max_rad)


def table_lookup(table: tuple[tuple[float, float], ...], key: float) -> float:
    """Value of a 1-D table at ``key``: linear between points, the end values beyond.

    JSBSim's FGTable::GetValue, the rule both plants follow.
    """
    if key <= table[0][0]:
        return table[0][1]
    if key >= table[-1][0]:
        return table[-1][1]
    r = 1
    while table[r][0] < key:
        r += 1
    (x0, y0), (x1, y1) = table[r - 1], table[r]
    return (key - x0) / (x1 - x0) * (y1 - y0) + y0


def _prop_table(section: ET.Element, path: Path) -> tuple[tuple[float, float], ...]:
    data = section.find("function[@name='xrae1/prop/thrust-coefficient']/table/tableData")
    if data is None or not data.text:
        raise AircraftDataError(f"{path}: <external_reactions> lacks the function "
                                "xrae1/prop/thrust-coefficient with a <tableData>")
    values = [float(v) for v in data.text.split()]
    rows = tuple(zip(values[0::2], values[1::2], strict=True))
    if len(rows) < 2 or any(b[0] <= a[0] for a, b in itertools.pairwise(rows)):
        raise AircraftDataError(f"{path}: the C_T(J) table needs two or more rows, J increasing")
    return rows


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise AircraftDataError(f"{path}: cannot read aircraft XML: {exc}") from exc


def _value_si(el: ET.Element | None, what: str, path: Path) -> float:
    if el is None or el.text is None:
        raise AircraftDataError(f"{path}: missing <{what}>")
    unit = el.get("unit", "")
    try:
        value = float(el.text)
    except ValueError as exc:
        raise AircraftDataError(f"{path}: <{what}> is not a number: {el.text!r}") from exc
    if unit not in _UNIT_TO_SI:
        raise AircraftDataError(
            f"{path}: <{what} unit={unit!r}> not understood; use one of {sorted(_UNIT_TO_SI)}"
        )
    return value * _UNIT_TO_SI[unit]


def _declared_properties(section: ET.Element | None) -> dict[str, float]:
    out: dict[str, float] = {}
    if section is None:
        return out
    for prop in section.findall("property"):
        if prop.get("value") is not None and prop.text:
            out[prop.text.strip()] = float(prop.get("value", "nan"))
    return out


def _actuator_data(declared: Mapping[str, float]) -> ActuatorData:
    """The ``xrae1/actuators/*`` of ``<flight_control>`` (KeyError when one is missing)."""
    return ActuatorData(
        surface_lag_rps=declared[_ACTUATOR_PREFIX + "surface-lag-rps"],
        surface_rate_limit_rps=declared[_ACTUATOR_PREFIX + "surface-rate-limit-rps"],
        motor_lag_rps=declared[_ACTUATOR_PREFIX + "motor-lag-rps"],
    )


@lru_cache(maxsize=8)
def _propeller_fields(root: ET.Element, path: Path) -> dict[str, Any]:
    """The propeller's :class:`AircraftData` fields, from ``<external_reactions>``."""
    reactions = root.find("external_reactions")
    if reactions is None:
        raise AircraftDataError(f"{path}: needs <external_reactions> (the propeller)")
    prop = {k[len(_PROP_PREFIX):]: v for k, v in _declared_properties(reactions).items()
            if k.startswith(_PROP_PREFIX)}
    table = _prop_table(reactions, path)
    try:
        d, n = prop["diameter-m"], prop["speed-max-rps"]
    except KeyError as exc:
        raise AircraftDataError(f"{path}: missing declared property {_PROP_PREFIX}{exc.args[0]}"
                                ) from exc
    return {"prop_diameter_m": d, "prop_speed_max_rps": n, "prop_ct_table": table,
            "thrust_max_n": _RHO_SEA_LEVEL_KGM3 * n**2 * d**4 * table[0][1]}


def _validity_fields(aero_props: Mapping[str, float], path: Path) -> dict[str, Any]:
    """The range of validity's :class:`AircraftData` fields, from ``xrae1/validity/*``."""
    valid = {k[len(_VALIDITY_PREFIX):]: v for k, v in aero_props.items()
             if k.startswith(_VALIDITY_PREFIX)}
    try:
        return {"alpha_valid_rad": (valid["alpha-min-rad"], valid["alpha-max-rad"]),
                "beta_valid_rad": valid["beta-max-rad"]}
    except KeyError as exc:
        raise AircraftDataError(
            f"{path}: missing declared property {_VALIDITY_PREFIX}{exc.args[0]}") from exc


def _load_cached(path: Path, mtime_ns: int, engine_mtime_ns: int) -> AircraftData:
    root = _parse(path)
    metrics = root.find("metrics")
    mass = root.find("mass_balance")
    planet = root.find("planet")
    if metrics is None or mass is None or planet is None:
        raise AircraftDataError(f"{path}: needs <metrics>, <mass_balance> and <planet>")
    limits = _declared_properties(root.find("flight_control"))
    aero_props = _declared_properties(root.find("aerodynamics"))
    aero = {k[len(_AERO_PREFIX):]: v for k, v in aero_props.items() if k.startswith(_AERO_PREFIX)}
    try:
        v_ref_mps = aero.pop("V_ref-fps") * FT
        lim = {k[len(_LIMIT_PREFIX):]: v for k, v in limits.items()
               if k.startswith(_LIMIT_PREFIX)}
        elevator_max = lim["elevator-max-rad"]
        aileron_max = lim["aileron-max-rad"]
        rudder_max = lim["rudder-max-rad"]
        actuators = _actuator_data(limits)
    except KeyError as exc:
        raise AircraftDataError(f"{path}: missing declared property {exc}") from exc
    a = _value_si(planet.find("semimajor_axis"), "semimajor_axis", path)
    b = _value_si(planet.find("semiminor_axis"), "semiminor_axis", path)
    rate = _value_si(planet.find("rotation_rate"), "rotation_rate", path)
    if not math.isclose(a, b) or rate != 0.0:
        raise AircraftDataError(
            f"{path}: the native model needs a spherical, non-rotating <planet> "
            f"(got a={a} m, b={b} m, rotation {rate} rad/s)"
        )
    return AircraftData(
        mass_kg=_value_si(mass.find("emptywt"), "emptywt", path),
        wing_area_m2=_value_si(metrics.find("wingarea"), "wingarea", path),
        span_m=_value_si(metrics.find("wingspan"), "wingspan", path),
        chord_m=_value_si(metrics.find("chord"), "chord", path),
        jx_kgm2=_value_si(mass.find("ixx"), "ixx", path),
        jy_kgm2=_value_si(mass.find("iyy"), "iyy", path),
        jz_kgm2=_value_si(mass.find("izz"), "izz", path),
        jxz_kgm2=-_value_si(mass.find("ixz"), "ixz", path),
        elevator_max_rad=elevator_max,
        aileron_max_rad=aileron_max,
        rudder_max_rad=rudder_max,
        planet_radius_m=a,
        planet_gm_m3ps2=_value_si(planet.find("GM"), "GM", path),
        aero=MappingProxyType(aero),
        v_ref_mps=v_ref_mps,
        source=path,
        actuators=actuators,
        **_validity_fields(aero_props, path),
        **_propeller_fields(root, path),
    )


def load_aircraft(root: Path | None = None) -> AircraftData:
    """Read the X-RAE1 numbers (cached until the files change)."""
    path = model_file(root)
    eng = engine_file(root)
    return _load_cached(path, path.stat().st_mtime_ns, eng.stat().st_mtime_ns)


def _format(value: float) -> str:
    return f"{value:.10g}"


def write_aero_coefficients(values: Mapping[str, float], root: Path | None = None) -> None:
    """Rewrite ``<property value="...">xrae1/aero/NAME</property>`` in place.

    Comments and layout of the file are kept; every name must already be
    declared in the file (a new coefficient is a model change, made by hand).
    """
    path = model_file(root)
    text = path.read_text()
    for name, value in values.items():
        pattern = re.compile(
            r'(<property value=")([^"]*)("\s*>\s*'
            + re.escape(_AERO_PREFIX + name)
            + r"\s*</property>)"
        )
        replacement = r"\g<1>" + _format(value) + r"\g<3>"
        text, n = pattern.subn(replacement, text)
        if n != 1:
            raise AircraftDataError(
                f"{path}: {_AERO_PREFIX + name} declared {n} times, expected once"
            )
    path.write_text(text)


def write_prop_speed(speed_max_rps: float, root: Path | None = None) -> None:
    """Rewrite the propeller's full-throttle speed ``xrae1/prop/speed-max-rps`` [rev/s]."""
    path = model_file(root)
    text, n = re.subn(
        r'(<property value=")([^"]*)("\s*>\s*' + re.escape(_PROP_PREFIX + "speed-max-rps")
        + r"\s*</property>)",
        lambda m: m.group(1) + _format(speed_max_rps) + m.group(3),
        path.read_text(),
    )
    if n != 1:
        raise AircraftDataError(f"{path}: {_PROP_PREFIX}speed-max-rps declared {n} times, "
                                "expected once")
    path.write_text(text)
