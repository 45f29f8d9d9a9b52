"""A house with an unfurnishable room (partial answer, exit 6) and the wall-clock limit of -t."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import pytest

from cpscene.cli import main

HOUSE = {"name": "flat", "style": "sample:coffee", "rooms": [
    {"id": "bed", "labels": ["bedroom"], "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]},
    # 1.2 x 1.5 m: no bed of the catalogue fits it
    {"id": "box", "labels": ["bedroom"], "polygon": [[5, 0], [6.2, 0], [6.2, 1.5], [5, 1.5]]},
]}


def test_a_house_with_an_unfurnishable_room_is_furnished_elsewhere(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "flat.json"
    path.write_text(json.dumps(HOUSE), encoding="utf-8")
    out = tmp_path / "out"
    assert main(["solve", str(path), "-t", "8", "-o", str(out)]) == 6  # EXIT_PARTIAL
    printed = capsys.readouterr().out
    assert "status: partial" in printed and "room box: left empty" in printed
    # the user required nothing: the message names the list's minimum, not a requirement
    assert re.search(r"the list 'bedroom\.\d+' asks for at least 1", printed) and "required category" not in printed
    doc = json.loads((out / "scene.json").read_text())
    assert doc["house"]["status"] == "partial" and [r["room_id"] for r in doc["rooms"]] == ["bed"]
    assert set(doc["house"]["solver"]["unfurnished"]) == {"box"}
    assert main(["verify", str(path), str(out / "scene.json")]) == 0  # the claims hold
    # --strict: all or nothing, as before
    assert main(["solve", str(path), "-t", "8", "--strict", "-o", str(tmp_path / "strict")]) == 3
    assert not (tmp_path / "strict").exists()


def test_the_time_limit_is_the_wall_clock_of_the_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Reading the house takes 4 s here; -t 8 still bounds the whole command (the benchmark gives
    the precise overshoot; this margin is generous for a loaded machine)."""
    import cpscene.house

    real = cpscene.house.load_house

    def slow(*args: Any, **kwargs: Any) -> Any:
        time.sleep(4.0)
        return real(*args, **kwargs)

    monkeypatch.setattr(cpscene.house, "load_house", slow)
    path = tmp_path / "flat.json"
    path.write_text(json.dumps({**HOUSE, "rooms": HOUSE["rooms"][:1]}), encoding="utf-8")
    t0 = time.perf_counter()
    assert main(["solve", str(path), "-t", "8", "-o", str(tmp_path / "out")]) == 0
    wall = time.perf_counter() - t0
    assert wall < 8 * 1.1 + 1 + 1.5, wall  # before: 4 s of reading + 8 s of solving + writing
