"""Packaging: the install's weight, metadata, one version, the sdist that tests itself, the docs site.

The dependency test reads the metadata of the installed distribution (``importlib.metadata``), so
it checks what ``pip install .`` would pull without building a fresh virtual environment.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import re
import subprocess
import sys
import tarfile
import tomllib
from pathlib import Path

import pytest

import cpscene

ROOT = Path(__file__).resolve().parents[1]
#: what the CLI and the library never need: the HTTP stack, its test client, the cluster runner
NOT_CORE = {"fastapi", "uvicorn", "httpx", "starlette", "dask", "distributed", "pandas"}


def _name(requirement: str) -> str:
    return re.split(r"[\s;\[<>=!~]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _core_requirements() -> list[str]:
    reqs = md.requires("cpscene") or []
    return [r for r in reqs if "extra ==" not in r.replace("'", '"')]


def test_core_install_pulls_no_service_or_cluster_stack() -> None:
    core = {_name(r) for r in _core_requirements()}
    assert core, "the installed cpscene declares no dependencies at all"
    assert {"ortools", "numpy", "matplotlib"} <= core
    assert not core & NOT_CORE, sorted(core & NOT_CORE)


def test_extras_hold_the_service_the_cluster_and_the_tests() -> None:
    extras = set(md.metadata("cpscene").get_all("Provides-Extra") or [])
    assert {"service", "dask", "test"} <= extras
    reqs = md.requires("cpscene") or []

    def of(extra: str) -> set[str]:
        return {_name(r) for r in reqs if f'extra == "{extra}"' in r.replace("'", '"')}

    assert {"fastapi", "uvicorn", "httpx"} <= of("service")
    assert {"dask"} <= of("dask")
    assert {"cpscene", "pytest", "httpx", "jsonschema", "openapi-spec-validator", "mkdocs"} <= of("test")


def test_the_service_tests_need_only_the_service_extra() -> None:
    """``pip install ".[service]" pytest`` runs the service tests: every module they import at
    module level is the standard library, pytest, cpscene and its test helpers, or a module of a
    distribution that the core or the ``service`` extra requires (optional checkers go through
    ``pytest.importorskip``)."""
    import ast

    reqs = md.requires("cpscene") or []
    allowed_dists = {_name(r) for r in reqs
                     if "extra ==" not in r.replace("'", '"') or 'extra == "service"' in r.replace("'", '"')}
    by_module = md.packages_distributions()
    files = sorted((ROOT / "tests").glob("test_service*.py")) + [ROOT / "tests" / "service_helpers.py",
                                                                   ROOT / "tests" / "service_fake_solver.py"]
    assert len(files) >= 5
    ours = {"cpscene", "pytest", "_pytest", "service_helpers", "service_fake_solver"}
    bad: list[str] = []
    for f in files:
        for node in ast.parse(f.read_text(encoding="utf-8")).body:
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in ours or top == "__future__":
                    continue
                dists = {d.lower().replace("_", "-") for d in by_module.get(top, [])}
                if not dists & allowed_dists:
                    bad.append(f"{f.name}: {name} ({', '.join(sorted(dists)) or 'no distribution'})")
    assert not bad, bad


def test_one_version_and_an_spdx_licence() -> None:
    meta = md.metadata("cpscene")
    assert meta["Version"] == cpscene.__version__
    assert meta.get("License-Expression") == "Apache-2.0"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert project["license"] == "Apache-2.0"
    assert set(project["urls"]) >= {"Homepage", "Documentation", "Changelog", "Issues"}
    assert (ROOT / "CHANGELOG.md").is_file()


def test_every_package_folder_is_installed() -> None:
    """A package folder missing from ``[tool.setuptools] packages`` is silently left out of the wheel."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "cpscene").rglob("__init__.py")}
    assert found - listed == set()


def test_python_dash_m_cpscene_version() -> None:
    out = subprocess.run([sys.executable, "-m", "cpscene", "--version"], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == f"cpscene {cpscene.__version__}"


def test_the_examples_are_package_resources(capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    assert main(["demo", "--list"]) == 0
    names = [line.split(":")[0] for line in capsys.readouterr().out.splitlines()]
    assert names == sorted(p.stem for p in (ROOT / "instances" / "examples").glob("*.json"))
    assert "two-bedroom" in names


def test_docs_site_builds_strictly(tmp_path: Path) -> None:
    pytest.importorskip("mkdocs")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "site" / "cli" / "index.html").is_file()


def test_the_sdist_carries_and_passes_its_own_tests(tmp_path: Path) -> None:
    """Build the sdist, unpack it, and from the unpacked tree alone (its ``cpscene`` first on the
    path): collect the whole suite (every data file a test module reads at collection time is
    there) and run a few modules that read tests/data and instances/. The full suite of the
    sdist is the same suite as this one; running it twice would double the test time."""
    pytest.importorskip("build")
    proc = subprocess.run([sys.executable, "-m", "build", "--sdist", "--no-isolation", "-o", str(tmp_path / "dist"), str(ROOT)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (archive,) = (tmp_path / "dist").glob("cpscene-*.tar.gz")
    with tarfile.open(archive) as tar:
        tar.extractall(tmp_path / "src", filter="data")
    (tree,) = (tmp_path / "src").iterdir()
    for needed in ("tests/data/procthor_house.json", "instances/cpscene.solu", "instances/examples/two-bedroom.json",
                   "formulations/cpscene.toml", "mkdocs.yml", "CHANGELOG.md", "cpscene/data/corpus.json"):
        assert (tree / needed).is_file(), needed
    env = {**os.environ, "PYTHONPATH": str(tree)}
    where = subprocess.run([sys.executable, "-c", "import cpscene; print(cpscene.__file__)"], cwd=tree, env=env,
                           capture_output=True, text=True, check=True)
    assert Path(where.stdout.strip()).is_relative_to(tree)
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_house.py", "tests/test_io.py",
         "tests/test_formulation.py", "tests/test_instances.py::test_suite_shape",
         "tests/test_instances.py::test_solu_covers_every_instance"],
        cwd=tree, env=env, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    collect = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--collect-only"],
                             cwd=tree, env=env, capture_output=True, text=True, timeout=300)
    assert collect.returncode == 0, collect.stdout[-3000:]
    assert re.search(r"\d+ tests collected", collect.stdout), collect.stdout[-500:]
