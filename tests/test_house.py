"""The house schema: parsing, validation with JSON paths, the AI2-THOR reader, round trips."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpscene.errors import InputError
from cpscene.house import House, house_to_json_dict, load_house, parse_house, save_house
from cpscene.vocab import ROOM_TYPES

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "instances" / "examples").glob("*.json"))
PROCTHOR = Path(__file__).resolve().parent / "data" / "procthor_house.json"


def small() -> dict[str, Any]:
    """A 2-room house: a 4 x 3 living room (clockwise, closed ring) and a 2 x 3 kitchen."""
    return {
        "name": "small",
        "style": "sample:coffee",
        "rooms": [
            {
                "id": "living",
                "labels": ["Living Room", "dining"],
                "polygon": [[0, 0], [0, 3], [4, 3], [4, 0], [0, 0]],
                "required": ["sofa"],
                "forbidden": ["bed"],
            },
            {"id": "kitchen", "labels": ["kitchen"], "polygon": [[4, 0], [6, 0], [6, 3], [4, 3]]},
        ],
    }


def refused(data: Any) -> InputError:
    with pytest.raises(InputError) as exc:
        parse_house(data)
    return exc.value


def test_valid_house_is_canonicalised() -> None:
    h = parse_house(small())
    living = h.room("living")
    assert living.labels == ("living_room", "dining_room")
    assert living.area == pytest.approx(12.0)
    assert h.room("kitchen").area == pytest.approx(6.0)
    # stored counter-clockwise, without the closing point
    assert len(living.polygon) == 4
    pts = living.polygon
    signed = sum(pts[i][0] * pts[(i + 1) % 4][1] - pts[(i + 1) % 4][0] * pts[i][1] for i in range(4))
    assert signed > 0
    assert living.required == ("sofa",) and living.forbidden == ("bed",)
    assert h.style == "sample:coffee" and living.style is None


def test_round_trip(tmp_path: Path) -> None:
    h = parse_house(small())
    assert parse_house(house_to_json_dict(h)) == h
    out = tmp_path / "h.json"
    save_house(h, out)
    assert load_house(out) == h
    assert [p.name for p in tmp_path.iterdir()] == ["h.json"]  # no temp file left behind


@settings(max_examples=25, deadline=None)
@given(
    widths=st.lists(st.integers(1, 60), min_size=1, max_size=5),
    depth=st.integers(1, 60),
    labels=st.lists(st.sampled_from(ROOM_TYPES), min_size=5, max_size=5),
)
def test_row_of_rooms_round_trips(widths: list[int], depth: int, labels: list[str]) -> None:
    rooms, x = [], 0.0
    for i, w in enumerate(widths):
        x1 = x + w / 10
        rooms.append({"id": f"r{i}", "labels": [labels[i]], "polygon": [[x, 0], [x1, 0], [x1, depth / 10], [x, depth / 10]]})
        x = x1
    h = parse_house({"name": "row", "rooms": rooms})
    assert parse_house(house_to_json_dict(h)) == h
    assert h.area == pytest.approx(sum(widths) * depth / 100)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_houses_load(path: Path) -> None:
    h = load_house(path)
    assert h.name == path.stem
    assert len(h.rooms) >= 3
    for r in h.rooms:
        assert 2.0 <= r.area <= 70.0, (r.id, r.area)  # plausible room sizes in m2


def test_examples_cover_the_brief() -> None:
    names = {p.stem for p in EXAMPLES}
    assert {"studio", "two-bedroom", "three-bedroom-study", "loft"} <= names
    houses = [load_house(p) for p in EXAMPLES]
    assert any(len(r.polygon) > 4 for h in houses for r in h.rooms)  # a non-rectangular room
    assert ("study", "bedroom") in {r.labels for h in houses for r in h.rooms}


# ------------------------------------------------------------------ refusals, with JSON paths


def mutate(path: list[Any], value: Any) -> dict[str, Any]:
    data = copy.deepcopy(small())
    target: Any = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


def test_self_intersecting_polygon_says_where() -> None:
    bowtie = [[4, 0], [6, 3], [6, 0], [4, 3]]
    e = refused(mutate(["rooms", 1, "polygon"], bowtie))
    assert e.path == "$.rooms[1].polygon"
    assert "Self-intersection" in str(e) and "[5 1.5]" in str(e)


def test_overlapping_rooms() -> None:
    e = refused(mutate(["rooms", 1, "polygon"], [[3.5, 0], [6, 0], [6, 3], [3.5, 3]]))
    assert e.path == "$.rooms[1].polygon"
    assert "overlaps room 'living'" in str(e) and "1.5 m2" in str(e)


def test_touching_rooms_are_fine_even_with_rounding() -> None:
    h = parse_house(mutate(["rooms", 1, "polygon"], [[4 - 1e-9, 0], [6, 0], [6, 3], [4 - 1e-9, 3]]))
    assert len(h.rooms) == 2


def test_unknown_label_lists_known_types() -> None:
    e = refused(mutate(["rooms", 0, "labels"], ["living_room", "garage"]))
    assert e.path == "$.rooms[0].labels[1]"
    assert "garage" in str(e)
    for t in ROOM_TYPES:
        assert t in str(e)


def test_empty_rooms_list() -> None:
    e = refused({"name": "x", "rooms": []})
    assert e.path == "$.rooms" and "empty" in str(e)


@pytest.mark.parametrize(
    ("path", "value", "where", "words"),
    [
        (["rooms", 0, "polygon"], "0,0 4,0 4,3", "$.rooms[0].polygon", "a string"),
        (["rooms", 0, "labels"], [7], "$.rooms[0].labels[0]", "a number"),
        (["rooms", 0, "labels"], "kitchen", "$.rooms[0].labels", "list"),
        (["rooms", 0, "labels"], [], "$.rooms[0].labels", "at least one"),
        (["rooms", 1, "polygon", 2], [6, "3"], "$.rooms[1].polygon[2][1]", "number"),
        (["rooms", 1, "polygon", 2], [6, 3, 0], "$.rooms[1].polygon[2]", "two numbers"),
        (["rooms", 1, "polygon"], [[4, 0], [6, 0]], "$.rooms[1].polygon", "at least 3"),
        (["rooms", 1, "polygon"], [[4, 0], [5, 0], [6, 0]], "$.rooms[1].polygon", "no area"),
        (["rooms", 1, "id"], 3, "$.rooms[1].id", "string"),
        (["rooms", 1, "style"], 3, "$.rooms[1].style", "string"),
        (["name"], None, "$.name", "string"),
        (["rooms"], {"a": 1}, "$.rooms", "list"),
        (["rooms", 0, "required"], ["spaceship"], "$.rooms[0].required[0]", "known categories"),
        (["rooms", 0, "required"], ["sink"], "$.rooms[0].required[0]", "fixture"),
    ],
)
def test_wrong_types_and_values(path: list[Any], value: Any, where: str, words: str) -> None:
    e = refused(mutate(path, value))
    assert e.path == where
    assert words in str(e)


def test_not_an_object() -> None:
    assert refused([1, 2]).path == "$"


def test_duplicate_room_id() -> None:
    e = refused(mutate(["rooms", 1, "id"], "living"))
    assert e.path == "$.rooms[1].id" and "duplicate room id 'living'" in str(e)


def test_unknown_keys() -> None:
    assert refused(mutate(["floors"], 2)).path == "$.floors"
    e = refused(mutate(["rooms", 1, "colour"], "red"))
    assert e.path == "$.rooms[1].colour" and "allowed" in str(e)


def test_missing_key() -> None:
    data = small()
    del data["rooms"][1]["labels"]
    e = refused(data)
    assert e.path == "$.rooms[1]" and "labels" in str(e)


def test_required_and_forbidden_overlap() -> None:
    e = refused(mutate(["rooms", 0, "forbidden"], ["bed", "Sofa"]))
    assert e.path == "$.rooms[0].forbidden[1]"
    assert "'sofa' is both required and forbidden" in str(e)


def test_malformed_json_text(tmp_path: Path) -> None:
    p = tmp_path / "bad.json"
    p.write_text('{"name": "x",\n  "rooms": [\n    {"id": "a",, }\n  ]\n}\n', encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_house(p)
    assert "line 3, column 16" in str(exc.value) and exc.value.path == str(p)


def test_duplicate_json_key_and_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "dup.json"
    p.write_text('{"name": "x", "name": "y", "rooms": []}', encoding="utf-8")
    with pytest.raises(InputError, match="duplicate key 'name'"):
        load_house(p)
    with pytest.raises(InputError, match="cannot read"):
        load_house(tmp_path / "missing.json")


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    p = tmp_path / "h.json"
    p.write_text(json.dumps(mutate(["rooms", 1, "id"], "living")), encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_house(p)
    assert exc.value.path == "$.rooms[1].id" and "h.json" in str(exc.value)


# ------------------------------------------------------------------ AI2-THOR / ProcTHOR


def test_procthor_house_is_read() -> None:
    h = load_house(PROCTHOR)
    assert isinstance(h, House)
    assert h.name == "procthor_house"  # no name in metadata: the file stem
    assert [(r.id, r.labels) for r in h.rooms] == [
        ("room|2", ("kitchen",)),
        ("room|3", ("living_room",)),
        ("room|4", ("bedroom",)),
    ]
    assert [r.area for r in h.rooms] == pytest.approx([12.0, 30.0, 12.0])
    assert parse_house(house_to_json_dict(h)) == h


def thor(room_type: str, **meta: Any) -> dict[str, Any]:
    poly = [{"x": 0, "y": 0, "z": 0}, {"x": 0, "y": 0, "z": 2}, {"x": 3, "y": 0, "z": 2}, {"x": 3, "y": 0, "z": 0}]
    return {"rooms": [{"id": "room|1", "roomType": room_type, "floorPolygon": poly}], "metadata": meta}


@pytest.mark.parametrize(
    ("room_type", "labels"),
    [
        ("Bathroom", ("bathroom",)),
        ("living room", ("living_room",)),
        ("master bedroom", ("bedroom",)),
        ("MasterBedroom", ("bedroom",)),
        ("kitchen and dining area", ("kitchen", "dining_room")),
        ("home office", ("study",)),
    ],
)
def test_thor_room_types_are_mapped(room_type: str, labels: tuple[str, ...]) -> None:
    h = parse_house(thor(room_type, name="holo"))
    assert h.name == "holo"
    assert h.rooms[0].labels == labels
    assert h.rooms[0].area == pytest.approx(6.0)
    assert h.rooms[0].polygon[0] in {(0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 2.0)}


def test_thor_faults_have_paths() -> None:
    e = refused(thor("Garage"))
    assert e.path == "$.rooms[0].roomType" and "kitchen" in str(e)
    data = thor("Kitchen")
    del data["rooms"][0]["floorPolygon"][1]["z"]
    assert refused(data).path == "$.rooms[0].floorPolygon[1]"
    data = thor("Kitchen")
    data["rooms"].append(copy.deepcopy(data["rooms"][0]))
    data["rooms"][1]["id"] = "room|2"
    e = refused(data)
    assert e.path == "$.rooms[1].floorPolygon" and "overlaps" in str(e)


def test_thor_detection() -> None:
    assert refused({"rooms": [], "walls": [], "metadata": {"schema": "1.0.0"}}).path == "$.rooms"
    data = thor("Kitchen")
    del data["rooms"][0]["floorPolygon"]
    e = refused(data)
    assert e.path == "$.rooms[0]" and "floorPolygon" in str(e)
    # the cpscene schema with a stray AI2-THOR key is still read as cpscene (and refused)
    assert refused(mutate(["walls"], [])).path == "$.walls"
