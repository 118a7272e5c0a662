"""The scenario schema: docs/scenarios.md against the declared fields, the engine's rules.

docs/scenarios.md's "Keys" table and the dataclasses of
:mod:`xrae_jsbsim.sim.scenario.spec` must list the same keys, with the same
unit and the same default: the table is written by hand (its meanings say
more than a field's one line), so this test is what keeps the two together.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from xrae_jsbsim.sim.scenario import (
    Scenario,
    ScenarioError,
    apply_values,
    design_defaults,
    load_scenario,
    scenario_from_dict,
)
from xrae_jsbsim.sim.scenario.limits import DESIGN_WEIGHTS
from xrae_jsbsim.sim.scenario.schema import (
    Context,
    SchemaError,
    build,
    key_table,
    required,
    setting,
)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
#: A row of the Keys table: | `key` | type | unit | default | meaning |
_ROW = re.compile(r"^\| `([^`]+)` \| (.*?) \| (.*?) \| (.*?) \| (.*) \|$")


def _documented() -> dict[str, tuple[str, str]]:
    """key -> (unit, default) of every row of docs/scenarios.md's "Keys" table."""
    table = DOCS.read_text().split("\n## Keys\n", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in table.splitlines():
        m = _ROW.match(line)
        if m and m.group(1) != "key":
            rows[m.group(1)] = (m.group(3), m.group(4))
    return rows


def _declared():
    return {r.path: r for r in key_table(Scenario, skip=("variants", "variant"))}


def test_every_declared_key_is_documented_and_every_documented_key_exists():
    documented, declared = set(_documented()), set(_declared())
    assert sorted(declared - documented) == []  # keys the docs forgot
    assert sorted(documented - declared) == []  # keys the docs invent
    assert len(declared) > 80


def test_the_docs_give_each_key_its_declared_unit_and_default():
    documented = _documented()
    wrong = {}
    for path, row in _declared().items():
        unit, default = documented[path]
        if unit != row.unit or not default.startswith(row.default):
            wrong[path] = ((unit, default), (row.unit, row.default))
    assert wrong == {}


def test_the_design_weights_are_the_controllers():
    from controllers.discrete import REALISTIC_R, REALISTIC_RHO
    from controllers.paper import R_PAPER, RHO_INTEGRAL_PAPER

    assert DESIGN_WEIGHTS["paper"] == (tuple(np.diag(R_PAPER)), RHO_INTEGRAL_PAPER)
    assert DESIGN_WEIGHTS["discrete"] == (tuple(REALISTIC_R), REALISTIC_RHO)
    assert design_defaults("discrete") == ((50.0, 50.0), 50.0)


def test_the_engine_reads_any_declared_table_with_the_same_messages():
    @dataclass(frozen=True)
    class Pump:
        volume_m3: float = required("tank volume [m^3]", ge=0.0)
        rate_hz: int = setting(10, "pump rate [Hz]", gt=0, le=100)
        mode: str = setting("on", "on | off", choices=("on", "off"))

    ctx = Context("pump.toml")
    pump = build(Pump, {"volume_m3": 2}, "", ctx)
    assert (pump.rate_hz, pump.mode, pump.volume_m3) == (10, "on", 2.0)
    assert isinstance(pump.volume_m3, float)
    cases = {
        "rate_hs": ({"rate_hs": 1, "volume_m3": 1.0}, "rate_hs: unknown key (did you mean "
                    "'rate_hz'?)"),
        "rate_hz": ({"rate_hz": 0, "volume_m3": 1.0}, "rate_hz: must be greater than 0, got 0"),
        "mode": ({"mode": "onn", "volume_m3": 1.0}, "mode: 'onn' is not one of on, off (did "
                 "you mean 'on'?)"),
        "volume_m3": ({}, "volume_m3: missing required key (tank volume [m^3])"),
    }
    for key, (data, message) in cases.items():
        with pytest.raises(SchemaError) as info:
            build(Pump, data, "", ctx)
        assert str(info.value) == f"pump.toml: {message}"
        assert info.value.key_path == key


def test_typed_overrides_give_the_scenario_that_set_text_gives(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nduration_s = 10.0\n[transport]\nkind = "udp"\n')
    typed = load_scenario(path, values={"transport.kind": "direct",
                                        "transport.realtime_factor": 2.0,
                                        "allow_large_runs": True})
    text = load_scenario(path, ["transport.kind='direct'", "transport.realtime_factor=2.0",
                                "allow_large_runs=true"])
    assert typed == text
    assert (typed.transport.kind, typed.transport.realtime_factor) == ("direct", 2.0)
    # a flag (typed) wins over a --set of the same key, as the flags always did
    both = load_scenario(path, ["transport.kind='inprocess'"], {"transport.kind": "direct"})
    assert both.transport.kind == "direct"
    with pytest.raises(ScenarioError, match=r"transport\.kind: 'tcp' is not one of"):
        load_scenario(path, values={"transport.kind": "tcp"})


def test_apply_values_copies_and_never_edits_the_given_table():
    data = {"references": [{"agent": 1, "time_s": 1.0}]}
    out = apply_values(data, {"references.0.time_s": 2.0})
    assert out["references"][0]["time_s"] == 2.0 and data["references"][0]["time_s"] == 1.0


def test_each_variant_is_validated_once(monkeypatch):
    import xrae_jsbsim.sim.scenario.loader as loader

    calls = []
    real = loader.check_scenario
    monkeypatch.setattr(loader, "check_scenario", lambda s, ctx: (calls.append(s.variant),
                                                                  real(s, ctx)))
    base = scenario_from_dict({"name": "v", "duration_s": 5.0, "variants": {
        "a": {"controller.kind": "distributed"}, "b": {"duration_s": 4.0}}})
    variants = loader.expand_variants(base)
    variants_again = loader.expand_variants(base)
    assert calls == ["", "a", "b"]  # the base once, each variant once, nothing on expansion
    assert [v.variant for v in variants] == ["a", "b"] and variants == variants_again
    assert variants[1].duration_s == 4.0 and variants[0].controller.kind == "distributed"


#: The scenario package bottom to top, as its docstring lists it: each module may import
#: only modules before it (so no cycle can form among them).
PACKAGE_ORDER = ("limits", "schema", "errors", "formation", "claim_spec", "spec", "checks",
                 "overrides", "loader")


def test_the_scenario_package_imports_downward_only():
    import grimp

    graph = grimp.build_graph("xrae_jsbsim", include_external_packages=False)
    prefix = "xrae_jsbsim.sim.scenario."
    found = {m.removeprefix(prefix) for m in graph.modules if m.startswith(prefix)}
    assert found == set(PACKAGE_ORDER)
    upward = []
    for k, name in enumerate(PACKAGE_ORDER):
        imported = {m.removeprefix(prefix) for m in graph.find_modules_directly_imported_by(
            prefix + name) if m.startswith(prefix)}
        upward += [(name, other) for other in imported if other not in PACKAGE_ORDER[:k]]
    assert upward == []
