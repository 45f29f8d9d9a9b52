"""The benchmark suite: every instance has a reference value, and every stored value is the
verifier's G of its stored solution (verification only, no solving)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cpscene.bench import find_instances, problem_for_scene, read_solu
from cpscene.house import load_house
from cpscene.scene import Scene
from cpscene.solve import explain_problem
from cpscene.verify import evaluate

ROOT = Path(__file__).resolve().parents[1] / "instances"
FAMILIES = ("s", "m", "l", "xl", "multilabel", "tight", "infeasible")
SOLU = ROOT / "cpscene.solu"


def suite() -> list[Path]:
    return find_instances([ROOT / f for f in FAMILIES])


def test_suite_shape() -> None:
    files = suite()
    assert len(files) >= 40
    names = [f.stem for f in files]
    assert len(set(names)) == len(names)
    counts = {f: len(find_instances([ROOT / f])) for f in FAMILIES}
    sizes = {f: [len(load_house(p).rooms) for p in find_instances([ROOT / f])] for f in ("s", "m", "l", "xl")}
    assert all(1 <= n <= 3 for n in sizes["s"]) and all(4 <= n <= 8 for n in sizes["m"])
    assert all(9 <= n <= 16 for n in sizes["l"]) and all(17 <= n <= 40 for n in sizes["xl"])
    assert min(counts.values()) >= 3
    for f in FAMILIES:
        assert (ROOT / f / "README.md").exists()
    for p in files:  # every house names a style the schema accepts
        assert load_house(p).style is not None


def test_solu_covers_every_instance() -> None:
    entries = read_solu(SOLU)
    names = {p.stem for p in suite()}
    assert names <= set(entries), f"no reference value for {sorted(names - set(entries))}"
    assert set(entries) <= names, f"reference values of unknown instances {sorted(set(entries) - names)}"


def _cases() -> list[Path]:
    return [p for p in suite() if p.parent.name != "infeasible"]


@pytest.mark.parametrize("path", _cases(), ids=lambda p: p.stem)
def test_reference_value_is_verified_g(path: Path) -> None:
    e = read_solu(SOLU)[path.stem]
    if e.kind not in ("opt", "best"):
        pytest.skip(f"{path.stem}: no primal value ({e.kind})")
    sol = ROOT / "solutions" / f"{path.stem}.scene.json"
    scene = Scene.from_json_dict(json.loads(sol.read_text(encoding="utf-8")))
    house = load_house(path)
    ev = evaluate(problem_for_scene(house, scene), scene)
    assert ev.feasible, [v.message for v in ev.violations]
    assert e.value is not None and math.isclose(ev.g, e.value, rel_tol=0, abs_tol=1e-6)
    if e.bestdual is not None:
        assert e.bestdual <= e.value + 1e-9
    if e.kind == "opt":
        assert e.bestdual is not None and e.value - e.bestdual <= 1e-4 * abs(e.value)  # cpscene.certificate


@pytest.mark.parametrize("path", find_instances([ROOT / "infeasible"]), ids=lambda p: p.stem)
def test_infeasible_instances_are_refused_with_reasons(path: Path) -> None:
    from cpscene.bench import prepare_instance

    assert read_solu(SOLU)[path.stem].kind == "inf"
    prep = prepare_instance(path)
    assert prep.problem is not None
    reasons = explain_problem(prep.problem)
    assert reasons, f"{path.stem} is not recognised as infeasible"
    house = load_house(path)
    bad_rooms = {r.id for r in house.rooms if r.required}
    assert all(any(f"room {rid}:" in line for rid in bad_rooms) for line in reasons)
