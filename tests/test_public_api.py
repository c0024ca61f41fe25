"""The public API: ``import imdob`` gives a dozen names, cheaply, each documented in numpydoc.

Like python-control's docstring test, the check compares each function's ``Parameters``
section with its signature (every parameter documented, nothing documented that does not
exist) and requires a ``Returns`` section for functions that return something; classes need
a ``Parameters`` or ``Attributes`` section.
"""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
import tomllib
from importlib.resources import files
from pathlib import Path

import pytest

import imdob

SECTION = re.compile(r"^(\s*)([A-Z][A-Za-z ]+)\n\1(-{3,})\s*$", re.MULTILINE)


def sections(doc: str) -> dict[str, str]:
    """``{section title: body}`` of a numpydoc docstring."""
    doc = inspect.cleandoc(doc)
    found = list(SECTION.finditer(doc))
    out = {}
    for k, match in enumerate(found):
        end = found[k + 1].start() if k + 1 < len(found) else len(doc)
        out[match.group(2).strip()] = doc[match.end() : end]
    return out


def documented_names(body: str) -> list[str]:
    """Names of the entries ``name : type`` (or ``a, b : type``) at the section's indent."""
    names = []
    for line in body.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0] if " : " in line else line.strip()
            names += [n.strip().lstrip("*") for n in head.split(",")]
    return [n for n in names if n]


def test_import_imdob_gives_the_public_names_only():
    assert sorted(imdob.__all__) == sorted(
        [
            "__version__",
            "load_scenario",
            "certify_poles",
            "LinearLoop",
            "loop_analysis",
            "robust_analysis",
            "check_certificate",
            "simulate",
            "reproduce_paper",
            "build_report",
            "InputError",
            "SimulationError",
            "ReportError",
        ]
    )
    for name in imdob.__all__:
        assert getattr(imdob, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        imdob.nonexistent  # noqa: B018


def test_import_imdob_imports_no_heavy_library():
    """The names are resolved on first use: ``import imdob`` stays cheap for the CLI."""
    code = (
        "import sys, imdob; "
        "print(sorted(m for m in ('control', 'scipy', 'sympy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


CALLABLES = [n for n in imdob.__all__ if n != "__version__" and not n.endswith("Error")]


@pytest.mark.parametrize("name", CALLABLES)
def test_public_callables_have_numpydoc_sections_matching_the_signature(name):
    obj = getattr(imdob, name)
    doc = obj.__doc__ or ""
    found = sections(doc)
    summary = inspect.cleandoc(doc).splitlines()[0] if doc else ""
    assert summary.strip(), f"{name} has no summary line"
    if inspect.isclass(obj):
        assert "Parameters" in found or "Attributes" in found, f"{name}: no Parameters/Attributes"
        return
    signature = inspect.signature(obj)
    every = list(signature.parameters)  # ``**options`` may be documented, need not be
    params = [
        p.name
        for p in signature.parameters.values()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    if params:
        assert "Parameters" in found, f"{name}: no Parameters section"
        documented = documented_names(found["Parameters"])
        assert set(params) <= set(documented) <= set(every), (
            f"{name}: documented {documented}, signature {every}"
        )
    assert "Returns" in found, f"{name}: no Returns section"


@pytest.mark.parametrize("name", ["InputError", "SimulationError", "ReportError"])
def test_error_types_are_documented(name):
    assert (getattr(imdob, name).__doc__ or "").strip()


def test_the_checker_catches_an_undocumented_parameter():
    def documented(a: int, b: int) -> int:
        """Add.

        Parameters
        ----------
        a : int
            First.

        Returns
        -------
        int
        """
        return a + b

    found = sections(documented.__doc__)
    assert documented_names(found["Parameters"]) == ["a"]
    assert set(inspect.signature(documented).parameters) == {"a", "b"}


def test_the_package_ships_py_typed_for_a_users_type_checker():
    """PEP 561: the marker is in the package and listed as package data, so wheels carry it."""
    assert files("imdob").joinpath("py.typed").is_file()
    pyproject = Path(__file__).parents[1] / "pyproject.toml"
    data = tomllib.loads(pyproject.read_text(encoding="utf-8"))
    assert "py.typed" in data["tool"]["setuptools"]["package-data"]["imdob"]
