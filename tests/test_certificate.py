"""cpscene.certificate: the gap formula, the statuses, and `cpscene verify` checking claims."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from cpscene.certificate import check_claims, gaps, recorded_claims, relative_gap, status_of
from cpscene.cli import main
from cpscene.export.scene_json import scene_document
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.verify import evaluate

DATA = Path(__file__).parent / "data"


def test_relative_gap_divides_by_the_value_not_by_one() -> None:
    # G about 0.1: the old max(1, |G|) rule printed 0.01 % for a true 0.1 %
    assert gaps(0.1, 0.0999) == pytest.approx((1e-4, 1e-3))
    assert relative_gap(-2.0, 0.002) == pytest.approx(1e-3)  # joint mode: J < 0, divided by |J|
    assert relative_gap(0.0, 0.0) == 0.0  # G = 0 with a closed gap
    assert math.isinf(relative_gap(0.0, 1e-9))  # G = 0 with any open gap: no finite ratio
    assert gaps(0.1, None) == (None, None)


def test_status_follows_the_relative_gap_and_the_search() -> None:
    assert status_of(0.5e-4, search_complete=False) == "proven_optimal"
    assert status_of(2e-4, search_complete=True) == "optimal_within_gap"
    assert status_of(2e-4, search_complete=False) == "feasible"
    assert status_of(None, search_complete=True) == "optimal_within_gap"
    assert status_of(2e-4, search_complete=False, tolerance=1e-3) == "proven_optimal"


def _fixture() -> tuple[Problem, Scene, float]:
    problem = Problem.from_json_dict(json.loads((DATA / "verify-fixture-problem.json").read_text()))
    scene = Scene.from_json_dict(json.loads((DATA / "verify-fixture-scene.json").read_text()))
    return problem, scene, evaluate(problem, scene).g


def _document(problem: Problem, scene: Scene, g: float, lb: float, status: str) -> dict[str, Any]:
    gap_abs, gap_rel = gaps(g, lb)
    result = {"status": status, "scene": scene.to_json_dict(), "certified_lower_bound": lb,
              "gap_abs": gap_abs, "gap_rel": gap_rel, "tolerance": 1e-4}
    return scene_document(problem, result)


def _verify(tmp_path: Path, problem: Problem, doc: dict[str, Any]) -> int:
    pp, sp = tmp_path / "problem.json", tmp_path / "scene.json"
    pp.write_text(json.dumps(problem.to_json_dict()), encoding="utf-8")
    sp.write_text(json.dumps(doc), encoding="utf-8")
    return main(["verify", str(pp), str(sp)])


def test_verify_accepts_true_claims(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    problem, scene, g = _fixture()
    assert _verify(tmp_path, problem, _document(problem, scene, g, g * (1 - 5e-5), "proven_optimal")) == 0
    assert "claims: 1" in capsys.readouterr().out  # "claims: N of N hold"
    assert _verify(tmp_path, problem, _document(problem, scene, g, g * 0.9, "feasible")) == 0


@pytest.mark.parametrize("tamper, name", [
    (lambda h: h.update(g=0.0), "g"),  # a G the re-score does not reproduce
    (lambda h: h["terms"].update({"G2": h["terms"]["G2"] + 0.01}), "terms.G2"),
    (lambda h: h.update(certified_lower_bound=h["g"] + 0.01, gap_abs=-0.01, gap_rel=-0.01 / h["g"]),
     "certified_lower_bound"),  # the bound above G
    (lambda h: h.update(gap_rel=h["gap_abs"] / max(1.0, h["g"]) / 100), "gap_rel"),  # understated gap
    (lambda h: h.update(gap_abs=h["gap_abs"] / 2), "gap_abs"),
    (lambda h: h.update(feasible=False), "feasible"),
])
def test_verify_refuses_each_false_claim(tmp_path: Path, capsys: pytest.CaptureFixture[str], tamper: Any,
                                         name: str) -> None:
    problem, scene, g = _fixture()
    doc = _document(problem, scene, g, g * 0.9, "feasible")
    tamper(doc["house"])
    assert _verify(tmp_path, problem, doc) == 4
    out = capsys.readouterr().out
    assert f"FALSE {name}:" in out, out


def test_verify_refuses_a_status_the_gap_does_not_support(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    problem, scene, g = _fixture()
    # a 0.1 % gap: within the old absolute 1e-4 (G < 1), not within the relative 1e-4
    doc = _document(problem, scene, g, g * (1 - 1e-3), "proven_optimal")
    assert _verify(tmp_path, problem, doc) == 4
    assert "FALSE status: status 'proven_optimal' needs gap_rel <= 0.0001" in capsys.readouterr().out


def test_claims_of_a_result_json_are_read_too() -> None:
    problem, scene, g = _fixture()
    ev = evaluate(problem, scene)
    claims = recorded_claims({"status": "proven_optimal", "g_exact": g, "terms": dict(ev.terms),
                              "certified_lower_bound": g, "gap_abs": 0.0, "gap_rel": 0.0, "tolerance": 1e-4})
    assert claims is not None
    assert all(c.holds for c in check_claims(claims, ev.g, ev.terms, ev.feasible))
    assert recorded_claims(scene.to_json_dict()) is None  # a bare scene claims nothing
