"""House units: --units m|cm|mm and the refusal of plans that look like centimetres."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cpscene.errors import InputError
from cpscene.house import load_house, parse_house


def _house(w: float, d: float) -> dict[str, object]:
    return {"name": "flat", "rooms": [{"id": "bed", "labels": ["bedroom"],
                                       "polygon": [[0, 0], [w, 0], [w, d], [0, d]]}]}


def test_a_centimetre_plan_is_refused_with_a_hint() -> None:
    with pytest.raises(InputError) as exc:
        parse_house(_house(500, 400))
    msg = str(exc.value)
    assert "$.rooms[0].polygon" in msg
    assert "200000 m2" in msg and "centimetres" in msg and "--units cm" in msg and "20 m2" in msg


def test_a_millimetre_plan_gets_the_millimetre_hint() -> None:
    with pytest.raises(InputError, match="millimetres.*--units mm"):
        parse_house(_house(5000, 4000))


def test_units_scale_the_plan_to_metres() -> None:
    assert parse_house(_house(500, 400), units="cm").rooms[0].area == pytest.approx(20.0)
    assert parse_house(_house(5000, 4000), units="mm").rooms[0].polygon[2] == pytest.approx((5.0, 4.0))
    # an explicit unit is trusted: a 200 x 150 m hall in metres is accepted with --units m
    assert parse_house(_house(200, 150), units="m").rooms[0].area == pytest.approx(30000.0)
    with pytest.raises(InputError, match="unknown length unit"):
        parse_house(_house(5, 4), units="ft")


def test_cli_solve_refuses_a_centimetre_house(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    path = tmp_path / "cm.json"
    path.write_text(json.dumps(_house(500, 400)), encoding="utf-8")
    assert main(["solve", str(path), "--style", "sample:coffee", "-o", str(tmp_path / "out")]) == 2
    assert "--units cm" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    assert load_house(path, units="cm").rooms[0].area == pytest.approx(20.0)
