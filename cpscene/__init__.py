"""cpscene: constraint-programming solver for style-compatible multi-room indoor scenes.

The public API is exactly what ``__all__`` lists::

    from cpscene import load_house, solve, SolveParams, load_formulation
    house = load_house("instances/examples/two-bedroom.json")
    result = solve(house, style="sample:coffee", formulation="cpscene",
                   params=SolveParams(time_limit_s=30))
    print(result.status, result.g_exact, result.certified_lower_bound)

    # an exact ablation is a one-line change of the formulation
    no_g2 = load_formulation("cpscene").replace(**{"weights.mu2": 0.0})

Names are imported lazily on first use, so ``import cpscene`` (and ``cpscene --version``) stays
fast; everything else in the package is internal.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from cpscene.errors import CpsceneError as CpsceneError
from cpscene.errors import DataError as DataError
from cpscene.errors import InfeasibleError as InfeasibleError
from cpscene.errors import InputError as InputError
from cpscene.log import logger as logger

#: public name -> module that defines it
_LAZY: dict[str, str] = {
    # solving
    "solve": "cpscene.solve",
    "solve_problem": "cpscene.solve",
    "SolveParams": "cpscene.solve",
    "Result": "cpscene.solve",
    "Incumbent": "cpscene.solve",
    # inputs
    "House": "cpscene.house",
    "Room": "cpscene.house",
    "load_house": "cpscene.house",
    "parse_house": "cpscene.house",
    "Formulation": "cpscene.formulation",
    "load_formulation": "cpscene.formulation",
    # style
    "Palette": "cpscene.style",
    "extract_palette": "cpscene.style",
    "target_palettes": "cpscene.style",
    "target_palettes_with_sources": "cpscene.style",
    # the two problems and their preparation
    "Problem": "cpscene.problem",
    "ListProblem": "cpscene.problem",
    "build_list_problem": "cpscene.prepare",
    "build_problem": "cpscene.prepare",
    # answers and the exact verifier
    "Scene": "cpscene.scene",
    "Evaluation": "cpscene.verify",
    "evaluate": "cpscene.verify",
    "evaluate_lists": "cpscene.lists",
    "evaluate_scene": "cpscene.evaluate",
    # packaged data
    "load_corpus": "cpscene.corpus",
    "load_catalog": "cpscene.catalog",
    "load_finishes": "cpscene.finishes",
    # your own data (imported catalogs and corpora)
    "DataBundle": "cpscene.data.bundle",
    "load_bundle": "cpscene.data.bundle",
    "import_meshes": "cpscene.data.import_mesh",
}

__all__ = [
    "CpsceneError",
    "DataError",
    "InfeasibleError",
    "InputError",
    "__version__",
    "logger",
    *sorted(_LAZY),
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cpscene' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from cpscene.catalog import load_catalog as load_catalog
    from cpscene.corpus import load_corpus as load_corpus
    from cpscene.data.bundle import DataBundle as DataBundle
    from cpscene.data.bundle import load_bundle as load_bundle
    from cpscene.data.import_mesh import import_meshes as import_meshes
    from cpscene.evaluate import evaluate_scene as evaluate_scene
    from cpscene.finishes import load_finishes as load_finishes
    from cpscene.formulation import Formulation as Formulation
    from cpscene.formulation import load_formulation as load_formulation
    from cpscene.house import House as House
    from cpscene.house import Room as Room
    from cpscene.house import load_house as load_house
    from cpscene.house import parse_house as parse_house
    from cpscene.lists import evaluate_lists as evaluate_lists
    from cpscene.prepare import build_list_problem as build_list_problem
    from cpscene.prepare import build_problem as build_problem
    from cpscene.problem import ListProblem as ListProblem
    from cpscene.problem import Problem as Problem
    from cpscene.scene import Scene as Scene
    from cpscene.solve import Incumbent as Incumbent
    from cpscene.solve import Result as Result
    from cpscene.solve import SolveParams as SolveParams
    from cpscene.solve import solve as solve
    from cpscene.solve import solve_problem as solve_problem
    from cpscene.style import Palette as Palette
    from cpscene.style import extract_palette as extract_palette
    from cpscene.style import target_palettes as target_palettes
    from cpscene.style import target_palettes_with_sources as target_palettes_with_sources
    from cpscene.verify import Evaluation as Evaluation
    from cpscene.verify import evaluate as evaluate
