"""experiments/calibration.yaml: generated, not stale, one rig parameter at a time around the
calibrated preset, inside the RIG-NOTES ranges, and the claim groups of robustness.yaml."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from ehbench.analysis.claims import parse_set
from ehbench.study.groups import expand
from ehbench.study.spec import load_spec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


@pytest.fixture(scope="module")
def gen() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "make_calibration", EXPERIMENTS / "make_calibration.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def cases():
    return expand(load_spec(EXPERIMENTS / "calibration.yaml", ()))


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.update(_flat(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


def test_committed_file_is_what_the_generator_writes(gen, tmp_path):
    assert gen.TARGET.read_text() == gen.render(), "run experiments/make_calibration.py"
    assert gen.main(["--check"]) == 0
    stale = tmp_path / "c.yaml"
    stale.write_text(gen.render().replace("k_o: 750", "k_o: 700"))
    assert gen.main(["--check", "-o", str(stale)]) == 1


def test_every_group_is_a_claim_group_of_a_variant_set(gen, cases):
    sets: dict[str, set[str]] = {}
    for c in cases:
        parsed = parse_set(c.study)
        assert parsed is not None and parsed[1].startswith("@"), c.study
        sets.setdefault(parsed[1], set()).add(parsed[0])
    names = [v.name for v in gen.variants()]
    assert list(sets) == [f"@{n}" for n in names]
    assert names[0] == "nominal" and names.count("nominal") == 1
    assert all(groups == set(gen.GROUPS) for groups in sets.values())
    # one value per parameter other than the preset's: 8 axes, 18 variants, 1 nominal
    assert len(names) == 1 + sum(len(ax.values) - 1 for ax in gen.AXES) == 19


def test_nominal_set_is_the_robustness_study(gen, cases):
    """@nominal repeats robustness.yaml's plain claim groups that the generator lists
    (GROUPS), run for run; a claim group robustness.yaml has and GROUPS does not yet
    (pid_ki, claim C14) is left out until make_calibration.py lists it."""
    robust = expand(load_spec(EXPERIMENTS / "robustness.yaml", ()))
    plain = {
        (c.study, c.position): c.run_id
        for c in robust
        if parse_set(c.study) is not None  # the *_noisy groups are no claim set
        and parse_set(c.study)[1] == ""
        and c.study in gen.GROUPS
    }
    nominal = {
        (c.study.removesuffix("@nominal"), c.position): c.run_id
        for c in cases
        if c.study.endswith("@nominal")
    }
    assert nominal == plain


def test_a_variant_changes_only_its_own_keys(gen, cases):
    """Each listing of a variant differs from the same listing of @nominal only in the keys
    of the variant, to the value the generator declares (SI)."""
    nominal = {
        (c.study.split("@")[0], c.position): _flat(c.case.to_dict())
        for c in cases
        if c.study.endswith("@nominal")
    }
    by_name = {v.name: v for v in gen.variants()}
    axes = {k: ax for ax in gen.AXES for k in ax.keys}
    checked = set()
    for c in cases:
        group, variant = c.study.split("@")
        if variant == "nominal":
            continue
        mine, ref = _flat(c.case.to_dict()), nominal[(group, c.position)]
        diff = {k for k in mine if mine[k] != ref.get(k)} - {"label"}
        want = dict(by_name[variant].sets)
        assert diff == set(want), (c.label, diff)
        for k, v in want.items():
            assert mine[k] == pytest.approx(gen._si(v, axes[k].unit), rel=1e-12)
            checked.add(k)
    assert checked == set(axes)


def test_variants_stay_in_range_and_centred_on_the_preset(gen):
    ax = gen.AXES[0]  # K_s in 0.5 to 30 MN/m
    with pytest.raises(ValueError, match="outside"):
        gen.variants([dataclasses.replace(ax, values=(*ax.values, ("Ks_40MN", "40 MN/m")))])
    with pytest.raises(ValueError, match="no value tried is the preset's"):
        gen.variants([dataclasses.replace(ax, values=ax.values[:2])])
    assert [v.name for v in gen.variants([ax])] == [
        "nominal", "Ks_0.5MN", "Ks_1MN", "Ks_3MN", "Ks_5MN", "Ks_30MN"
    ]  # fmt: skip


def _axis_ids() -> list[str]:
    spec = importlib.util.spec_from_file_location("_mc", EXPERIMENTS / "make_calibration.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return [ax.keys[0] for ax in mod.AXES]


@pytest.mark.parametrize("key", _axis_ids())
def test_every_axis_stays_in_its_stated_range(gen, key):
    """Each axis (not only the first): its values lie in [lo, hi] (SI), one is the preset's,
    and a value 1 % of the span beyond either end is refused (the bool switch has no beyond)."""
    (ax,) = [a for a in gen.AXES if a.keys[0] == key]
    assert ax.lo < ax.hi
    si = [gen._si(v, ax.unit) for _, v in ax.values]
    slack = 1e-12 * max(abs(ax.lo), abs(ax.hi))  # unit conversion rounding (30 cm^3 -> 3e-5)
    assert all(ax.lo - slack <= s <= ax.hi + slack for s in si), (key, si, ax.lo, ax.hi)
    names = [v.name for v in gen.variants([ax])]
    assert names[0] == "nominal" and len(names) == len(ax.values)  # the preset's is skipped
    if ax.unit == "bool":
        return
    span = ax.hi - ax.lo
    for beyond in (ax.hi + 0.01 * span, ax.lo - 0.01 * span):
        bad = dataclasses.replace(ax, values=(*ax.values, ("beyond", beyond)))
        with pytest.raises(ValueError, match="outside"):
            gen.variants([bad])
