"""The formulation files in formulations/ and the strict loader."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from cpscene.errors import InputError
from cpscene.formulation import FORMULATIONS_DIR, Formulation, load_formulation

FILES = sorted(FORMULATIONS_DIR.glob("*.toml"))

#: file stem -> the dotted keys (and values) in which it differs from cpscene.toml
CHANGES: dict[str, dict[str, Any]] = {
    "ablation-no-g1": {"weights.mu1": 0.0},
    "ablation-no-g2": {"weights.mu2": 0.0},
    "ablation-no-g3": {"weights.mu3": 0.0},
    "ablation-no-h2": {"weights.lambda": 0.0},
    "ablation-magic-decorator": {"g2.variant": "magic_decorator"},
    "paper-g3-sign": {"g3.variant": "paper"},
    "linear-hue": {"g3.hue": "linear", "g3.distance": "hsv"},
    "weighted-palette": {"g3.matching": "weighted"},
    "paper-h2": {"h.h2": "paper"},
    "jaccard-h2": {"h.h2": "jaccard"},
    "expectation-h2": {"h.h2": "expectation"},
    "sigma-g1": {"g1.variant": "sigma"},
    "g1-product": {"g1.encoding": "product"},
    "g1-coarse": {"g1.encoding": "coarse"},
    "g2-pairs": {"g2.encoding": "pairs"},
    "g2-classes": {"g2.encoding": "classes"},
    "paper": {"g3.variant": "paper", "g3.hue": "linear", "g3.distance": "hsv", "h.h2": "paper", "g2.shift": False,
              "g3.fidelity": 0.0, "g3.hybrid": "literal", "g3.matching": "extracted"},
    "paper-encodable": {"g3.variant": "paper", "g3.hue": "linear", "g3.distance": "hsv", "h.h2": "paper",
                        "g2.shift": False, "g3.fidelity": 0.0, "g3.hybrid": "literal"},
    "coherence": {"coherence.variant": "family"},
    "coherence-strong": {"coherence.variant": "family", "coherence.weight": 1.0 / 3.0},
    "paper-g3-sign-no-fidelity": {"g3.variant": "paper", "g3.fidelity": 0.0, "g3.distance": "hsv"},
}


def flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def diff(a: Formulation, b: Formulation) -> dict[str, Any]:
    fa, fb = flat(a.to_dict()), flat(b.to_dict())
    assert fa.keys() == fb.keys()
    return {k: fb[k] for k in fa if k not in ("name", "description") and fa[k] != fb[k]}


def test_all_expected_files_exist() -> None:
    stems = {p.stem for p in FILES}
    assert set(CHANGES) | {"cpscene"} <= stems


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_file_loads_with_name_and_description(path: Path) -> None:
    f = Formulation.from_toml(path)
    assert f.name == path.stem
    assert len(f.description) > 20
    assert load_formulation(path.stem) == f


def test_cpscene_toml_is_exactly_the_defaults() -> None:
    assert diff(Formulation(), load_formulation("cpscene")) == {}


@pytest.mark.parametrize("stem", sorted(CHANGES))
def test_file_differs_from_cpscene_in_exactly_its_keys(stem: str) -> None:
    assert diff(load_formulation("cpscene"), load_formulation(stem)) == CHANGES[stem]


def test_paper_values_are_the_printed_ones() -> None:
    f = load_formulation("paper")
    assert f.weights.mu1 == f.weights.mu2 == f.weights.mu3 == pytest.approx(1 / 3, abs=1e-16)
    assert f.weights.lam == 1.0
    assert f.g3.w == (1.0, 1.0, 3.0)
    assert f.g2.xi == 1e-5
    assert f.h.score_threshold == 2.5
    assert f.lists.similarity_threshold == 0.95
    assert (f.h.multilabel, f.g1.variant) == ("sum", "squared")


def test_unknown_key_names_the_key(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\n[g3]\nhue = "circular"\nhew = "linear"\n', encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_formulation(p)
    assert "g3.hew" in str(exc.value)
    assert "hue" in str(exc.value)  # the allowed keys are listed


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ('[g3]\nhue = "spiral"\n', "g3.hue"),
        ("[weights]\nmu1 = -0.5\n", "weights.mu1"),
        ('[weights]\nlambda = "one"\n', "weights.lambda"),
        ("[g3]\nw = [1.0, 1.0]\n", "g3.w"),
        ("[g1]\nresolution = 2.5\n", "g1.resolution"),
        ("[nope]\nx = 1\n", "nope"),
    ],
)
def test_bad_value_names_the_key(tmp_path: Path, body: str, key: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(body, encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_formulation(p)
    assert key in str(exc.value)


def test_malformed_toml_is_input_error(tmp_path: Path) -> None:
    p = tmp_path / "broken.toml"
    p.write_text("[weights\nmu1 = 1\n", encoding="utf-8")
    with pytest.raises(InputError, match="not valid TOML"):
        load_formulation(p)



def test_non_utf8_toml_is_input_error(tmp_path: Path) -> None:
    p = tmp_path / "latin1.toml"
    p.write_bytes("name = \"caf\u00e9\"\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8") as exc:
        load_formulation(p)
    assert str(p) in str(exc.value)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_number_is_input_error(tmp_path: Path, value: str) -> None:
    p = tmp_path / "nan.toml"
    p.write_text(f"[weights]\nmu1 = {value}\n", encoding="utf-8")
    with pytest.raises(InputError, match="finite") as exc:
        load_formulation(p)
    assert "weights.mu1" in str(exc.value)

def test_unknown_name_lists_known_ones() -> None:
    with pytest.raises(InputError) as exc:
        load_formulation("no-such-formulation")
    msg = str(exc.value)
    assert "no-such-formulation" in msg
    for stem in ("cpscene", "paper", "ablation-no-g2", "linear-hue"):
        assert stem in msg
