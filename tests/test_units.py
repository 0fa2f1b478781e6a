"""The units trap: a bare number is SI, so it is accepted only inside the field's plausible
range (``--set controller.model.beta_e=850`` is 850 Pa: refused, with the unit meant), and
plain numbers parse in any float notation (``'1e3'``, ``'4e-5'``).

``python tests/test_units.py`` prints the table of plausible ranges that
docs/spec-format.md holds (a test below checks that the two agree).
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ehbench.control import CONTROLLERS
from ehbench.control.model import PlantModel
from ehbench.control.position import PositionChirp
from ehbench.core.fields import fld, implausible_declarations, plausible_table
from ehbench.core.strict import SpecError, merge
from ehbench.core.units import SIValue, plausibility_error, to_si
from ehbench.reference import REFERENCES
from ehbench.rig.params import RigParams
from ehbench.rig.presets import PRESETS
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "experiments" / "nominal.yaml"
BETA_MSG = (
    "controller.model.beta_e: 850 is 850 Pa, outside the plausible 100 MPa..5 GPa; "
    "did you mean '850 MPa'?"
)


def sections() -> list[tuple[str, type]]:
    """Every parameter dataclass a spec can set: the rig, the controller's model, each
    controller kind, each reference kind, the position chirp."""
    out: list[tuple[str, type]] = [("rig", RigParams), ("controller.model", PlantModel)]
    out += [("controller", e.params_cls) for e in CONTROLLERS.values()]
    out += [("reference", cls) for cls in REFERENCES.values()]
    return out + [("chirps[]", PositionChirp)]


# --- the trap, reproduced -----------------------------------------------------------------


def test_a_bare_bulk_modulus_in_pa_is_refused_with_the_unit_meant():
    with pytest.raises(SpecError) as exc:
        load_spec(NOMINAL, ["controller.model.beta_e=850"])
    assert str(exc.value) == BETA_MSG


def test_the_console_script_exits_2_with_one_line():
    exe = Path(sys.executable).with_name("ehbench")
    cmd = [str(exe), "simulate", str(NOMINAL), "--set", "controller.model.beta_e=850"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.splitlines() == [f"ehbench: error: {BETA_MSG}"]


@pytest.mark.parametrize("value", ["850 MPa", "0.85 GPa", 850e6, "850e6", 850_000_000])
def test_a_unit_or_a_plausible_si_number_is_accepted(value):
    spec = load_spec(NOMINAL, [f"controller.model.beta_e={value}"])
    assert spec.base.controller.model.beta_e == pytest.approx(850e6, rel=1e-12)


def test_a_value_with_a_unit_is_never_refused_for_plausibility():
    spec = load_spec(NOMINAL, ["controller.model.beta_e=50 GPa"])
    assert spec.base.controller.model.beta_e == 50e9


# --- plain numbers in any float notation --------------------------------------------------


@pytest.mark.parametrize(
    ("text", "unit", "si"),
    [("1e3", "1/s", 1e3), ("4e-5", "m^3", 4e-5), ("-2.5E+06", "Pa", -2.5e6), ("750", "1/s", 750.0),
     (" .5 ", "", 0.5), ("3.", "m", 3.0)],
)  # fmt: skip
def test_plain_number_strings_parse_as_numbers(text, unit, si):
    assert to_si(text, unit) == si


def test_float_notation_in_overrides_and_specs():
    spec = load_spec(NOMINAL, ["controller.k_o=1e3", "controller.model.V_b=4e-5"])
    assert spec.base.controller.k_o == 1000.0
    assert spec.base.controller.model.V_b == 4e-5
    model = merge(PlantModel, {"C_L": "2e-12", "beta_e": "8.5e8"}, "controller.model")
    assert (model.C_L, model.beta_e) == (2e-12, 850e6)


# --- the messages -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("override", "message"),
    [("controller.k_o=0.75",
      "controller.k_o: 0.75 is 0.75 1/s, outside the plausible 1 1/s..50000 1/s"),
     ("controller.model.C_L=0.5", "controller.model.C_L: 0.5 is 0.5 m^3/(s*Pa), outside the "
      "plausible -10 cm^3/(s*MPa)..10 cm^3/(s*MPa); did you mean '0.5 cm^3/(s*MPa)'?"),
     ("rig.supply.p_S=20.7", "rig.supply.p_S: 20.7 is 20.7 Pa, outside the plausible "
      "1 MPa..50 MPa; did you mean '20.7 MPa'?"),
     ("rig.actuator.V_b=40", "rig.actuator.V_b: 40 is 40 m^3, outside the plausible "
      "5 cm^3..1000 cm^3; did you mean '40 cm^3'?"),
     ("rig.valve.i_rated=50", "rig.valve.i_rated: 50 is 50 A, outside the plausible "
      "1 mA..1 A; did you mean '50 mA'?"),
     ("reference.T=20", "reference.T: 20 is 20 s, outside the plausible 100 us..10 s; "
      "did you mean '20 ms'?")],
)  # fmt: skip
def test_implausible_bare_numbers_name_the_unit_meant(override, message):
    with pytest.raises(SpecError) as exc:
        load_spec(NOMINAL, [override])
    assert str(exc.value) == message


def test_hard_bounds_keep_their_own_message_and_zero_needs_no_unit():
    with pytest.raises(SpecError, match=r"^controller\.k_o: -1\.0 is not > 0\.0 \[1/s\]$"):
        load_spec(NOMINAL, ["controller.k_o=-1"])
    assert load_spec(NOMINAL, ["rig.supply.p_R=0"]).base.rig.supply.p_R == 0.0


def test_dimensionless_and_computed_values_are_not_checked():
    spec = load_spec(NOMINAL, ["rig.valve.zeta=1e3", "controller.ff=40"])
    assert spec.base.rig.valve.zeta == 1e3
    model = merge(PlantModel(), {"beta_e": SIValue(20e9)}, "controller.model")
    assert model.beta_e == 20e9


def test_no_suggestion_when_no_unit_fits():
    assert plausibility_error(7, 7.0, "Pa", (1e8, 5e9), "MPa") == (
        "7 is 7 Pa, outside the plausible 100 MPa..5 GPa"
    )


# --- every dimensional field declares a plausible range -----------------------------------


def test_every_dimensional_field_has_a_plausible_range_containing_its_default():
    bad = [msg for prefix, cls in sections() for msg in implausible_declarations(cls, prefix)]
    assert bad == []


def test_the_walker_reports_a_field_without_a_range():
    @dataclasses.dataclass(frozen=True)
    class Bad:
        x: float = fld(1.0, "m", "no range")
        y: float = fld(5.0, "m", "default outside", plausible=(0.0, 1.0), shown="mm")
        z: float = fld(1.0, "", "dimensionless: exempt")
        model: PlantModel = PlantModel()

    assert implausible_declarations(Bad, "bad") == [
        "bad.x: no plausible range",
        "bad.y: default 5.0 outside the plausible (0.0, 1.0)",
    ]


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_the_presets_lie_inside_the_plausible_ranges(name):
    rig = PRESETS[name]()
    for section in dataclasses.fields(rig):
        obj = getattr(rig, section.name)
        for f in dataclasses.fields(obj):
            rng, value = f.metadata.get("plausible"), getattr(obj, f.name)
            assert rng is None or rng[0] <= value <= rng[1], (section.name, f.name, value)


def test_the_doc_table_matches_the_declarations():
    text = (ROOT / "docs" / "spec-format.md").read_text()
    m = re.search(r"<!-- plausible: begin -->\n(.*?)\n<!-- plausible: end -->", text, re.S)
    assert m, "docs/spec-format.md lacks the plausible-range table"
    assert m.group(1) == plausible_table(sections()), "regenerate: python tests/test_units.py"


if __name__ == "__main__":
    print(plausible_table(sections()))


def test_quantity_strings_are_memoised_with_the_same_value_and_errors_every_time():
    """to_si caches a quantity string's SI value (a spec's strings are parsed once per
    process): the cached value is bitwise pint's, and a bad string raises on every call."""
    from ehbench.core import units

    units._quantity_si.cache_clear()
    fresh = units._quantity_si.__wrapped__("2.75 cm^3/(s*mA*MPa^0.5)", "m^3/(s*A*Pa^0.5)")
    first = units.to_si("2.75 cm^3/(s*mA*MPa^0.5)", "m^3/(s*A*Pa^0.5)")
    again = units.to_si("2.75 cm^3/(s*mA*MPa^0.5)", "m^3/(s*A*Pa^0.5)")
    assert first == again == fresh and units._quantity_si.cache_info().hits == 1
    for _ in range(2):
        with pytest.raises(ValueError, match="has units of"):
            units.to_si("850 MPa", "m")
    assert units._quantity_si.cache_info().currsize == 1


_PARSE_ALL = """
import glob, json, sys, yaml
from ehbench.core.units import registry
def strings(node):
    if isinstance(node, dict):
        for v in node.values(): yield from strings(v)
    elif isinstance(node, list):
        for v in node: yield from strings(v)
    elif isinstance(node, str) and any(c.isdigit() for c in node) and len(node) < 60:
        yield node
seen = set()
for path in sorted(glob.glob("experiments/*.yaml") + glob.glob("tests/bad_inputs/*.yaml")):
    try:
        seen.update(strings(yaml.safe_load(open(path))))
    except (yaml.YAMLError, UnicodeDecodeError):  # the bad inputs include broken files
        pass
out = []
for s in sorted(seen) + ["1 psi", "3 bar", "2 gallon/minute", "5 lbf", "1e3 1/s"]:
    try:
        q = registry().Quantity(s).to_base_units()
        out.append([s, repr(float(q.magnitude)), str(q.units)])
    except Exception as exc:
        out.append([s, type(exc).__name__])
print(json.dumps([str(registry().cache_folder), out]))
"""


def test_the_cached_unit_registry_parses_every_spec_string_as_a_fresh_one(tmp_path):
    """pint's definition cache (core.units.registry: built once, then loaded from it)
    gives the same quantities, bit for bit, as a registry built from the text, for every
    quantity-like string of experiments/ and tests/bad_inputs/ and a few foreign units."""
    import json
    import os

    root = Path(__file__).resolve().parents[1]

    def parse(cache: str) -> tuple[str, list]:
        env = dict(os.environ, EHBENCH_UNIT_CACHE=cache, PYTHONPATH=str(root))
        done = subprocess.run([sys.executable, "-c", _PARSE_ALL], cwd=root, env=env,
                              capture_output=True, text=True, check=True)  # fmt: skip
        folder, rows = json.loads(done.stdout)
        return folder, rows

    cache = tmp_path / "units"
    built, first = parse(str(cache))  # builds the cache
    assert Path(built).parent == cache and any(Path(built).glob("*.pickle"))
    loaded, again = parse(str(cache))  # loads it
    none, fresh = parse("off")
    assert none == "None" and len(fresh) > 50
    assert first == fresh and again == fresh
    assert ["3 bar", repr(3e5), "kilogram / meter / second ** 2"] in fresh


_CONVERT = """
import json, sys
from ehbench.core.units import to_si
out = [repr(to_si(s, u)) for s, u in json.loads(sys.argv[1])]
if sys.argv[2] == "bad":
    try:
        to_si("850 MPa", "m")
    except ValueError as exc:
        out.append(str(exc))
print(json.dumps([out, "pint" in sys.modules]))
"""
_STRINGS = [("850 MPa", "Pa"), ("2.75 cm^3/(s*mA*MPa^0.5)", "m^3/(s*A*Pa^0.5)"),
            ("0.5 cm^3/(s*MPa)", "m^3/(s*Pa)"), ("3 bar", "Pa"), ("750 1/s", "1/s")]  # fmt: skip


def test_converted_strings_are_read_back_bitwise_without_pint(tmp_path):
    """core.unit_cache: a second process reads the conversions of the first bit for bit
    without importing pint (for its good strings; a bad one still gets pint's error, the
    same as with caching off); a corrupted memo is ignored."""
    import json
    import os

    from ehbench.core import unit_cache

    root = Path(__file__).resolve().parents[1]

    def convert(cache: str, bad: str = "bad") -> tuple[list, bool]:
        env = dict(os.environ, EHBENCH_UNIT_CACHE=cache, PYTHONPATH=str(root))
        args = [sys.executable, "-c", _CONVERT, json.dumps(_STRINGS), bad]
        done = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
        return tuple(json.loads(done.stdout))

    off, pint_used = convert("off")
    assert pint_used and "has units of" in off[-1]
    first, pint_used = convert(str(tmp_path))
    assert first == off and pint_used
    (memo,) = tmp_path.glob(f"pint-*/{unit_cache.MEMO_FILE}")
    assert len(json.loads(memo.read_text())) == len(_STRINGS)
    again, pint_used = convert(str(tmp_path))
    assert again == off and pint_used  # the bad string needs pint for its message
    good, pint_used = convert(str(tmp_path), bad="")
    assert good == off[:-1] and not pint_used  # every string known: no pint at all
    memo.write_text("{not json")
    broken, _ = convert(str(tmp_path))
    assert broken == off
