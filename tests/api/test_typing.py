"""The modules ``mypy`` checks in ``.ci/run`` are the public API's.

``[tool.mypy] files`` in ``pyproject.toml`` must hold the module of every name ``import imdob``
re-exports (``imdob.PUBLIC``) and of every class of ``imdob.observer.__all__``, so that a new
public name cannot escape the type check; each listed file must exist.
"""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

import imdob
import imdob.observer

ROOT = Path(__file__).resolve().parents[2]


def checked_files() -> set[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return set(config["tool"]["mypy"]["files"])


def module_file(module: str) -> str:
    """``src/imdob/a/b.py`` (or ``.../__init__.py``) of a dotted module name."""
    path = Path(importlib.import_module(module).__file__).resolve()
    return path.relative_to(ROOT).as_posix()


def test_mypy_checks_the_module_of_every_public_name():
    files = checked_files()
    owners = {module for module in imdob.PUBLIC.values()}
    names = [getattr(imdob.observer, name) for name in imdob.observer.__all__]
    owners |= {obj.__module__ for obj in names if isinstance(obj, type)}  # its classes
    owners |= {"imdob", "imdob.observer"}
    missing = sorted(m for m in owners if module_file(m) not in files)
    assert not missing


def test_every_checked_file_exists():
    assert all((ROOT / f).is_file() for f in checked_files())
