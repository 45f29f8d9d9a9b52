"""The public API: every name in cpscene.__all__ resolves, and nothing heavy loads on import."""

from __future__ import annotations

import subprocess
import sys

import cpscene


def test_every_public_name_resolves() -> None:
    for name in cpscene.__all__:
        assert getattr(cpscene, name) is not None, name


def test_unknown_name_is_an_attribute_error() -> None:
    try:
        cpscene.no_such_name  # type: ignore[attr-defined]  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("expected AttributeError")


def test_import_is_light() -> None:
    code = "import sys, cpscene; print(any(m in sys.modules for m in ('ortools', 'numpy', 'tomotopy', 'skimage')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_ortools_only_under_models() -> None:
    code = "import sys, cpscene.verify, cpscene.prepare, cpscene.style, cpscene.house; print('ortools' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
