"""The release check: the sdist installs and passes its own whole test suite.

    python tests/tools/sdist_suite.py [--keep DIR] [PYTEST ARGS...]

Builds the sdist of this checkout, unpacks it into a temporary folder, makes a fresh virtual
environment there, installs the unpacked tree with its ``test`` extra (``pip install
"TREE[test]"``, which also builds the wheel from the sdist), and runs ``python -m pytest -q`` in
the unpacked tree with that environment. The suite's own sdist test (which builds the sdist once
more and runs a few modules of it) is deselected there. The exit code is pytest's (or 2 when the
build or the install fails). ``.ci/run`` runs it after the suite; it takes about as long as the
suite plus an install.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NESTED = "tests/test_packaging.py::test_the_sdist_carries_and_passes_its_own_tests"


def run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> int:
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, cwd=cwd, env=env, check=False).returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", type=Path, help="work in this (new or empty) folder and keep it")
    args, pytest_args = ap.parse_known_args(argv)
    with tempfile.TemporaryDirectory(prefix="cpscene-sdist-") as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        if run([sys.executable, "-m", "build", "--sdist", "--no-isolation", "-o", str(work / "dist"), str(ROOT)],
               cwd=ROOT) != 0:
            return 2
        (archive,) = (work / "dist").glob("cpscene-*.tar.gz")
        with tarfile.open(archive) as tar:
            tar.extractall(work / "src", filter="data")
        (tree,) = (work / "src").iterdir()
        venv = work / "venv"
        if run([sys.executable, "-m", "venv", str(venv)], cwd=work) != 0:
            return 2
        python = str(venv / "bin" / "python")
        if (run([python, "-m", "pip", "install", "-q", "--upgrade", "pip"], cwd=work) != 0
                or run([python, "-m", "pip", "install", "-q", f"{tree}[test]"], cwd=work) != 0):
            return 2
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(venv)
        return run([python, "-m", "pytest", "-q", "--deselect", NESTED, *pytest_args],
                   cwd=tree, env=env)


if __name__ == "__main__":
    sys.exit(main())
