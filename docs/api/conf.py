"""Sphinx configuration of imdob's API documentation, built from the numpydoc docstrings.

Build (warnings are errors, as in ``.ci/run``)::

    python -m sphinx -W -b html docs/api docs/_build/html

The documented modules are imported from ``src/`` (no install needed). Nothing is fetched:
no intersphinx, no remote theme; the HTML opens offline.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from imdob import __version__  # noqa: E402

project = "imdob"
author = "imdob developers"
copyright = "imdob developers"
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
]
# Pages of the public names and modules, generated at build time into docs/api/generated/
# (not committed).
autosummary_generate = True
autodoc_typehints = "none"  # numpydoc's Parameters sections give the types
autodoc_member_order = "bysource"
# numpydoc lists the attributes and methods of a class itself; no stub page per member.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
# _templates/autosummary/module.rst: the default module page, with every member documented.
templates_path = ["_templates"]
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_show_sourcelink = False
html_copy_source = False


def _skip_type_aliases(
    app: Any, what: str, name: str, obj: Any, skip: bool, options: Any
) -> bool | None:
    """Leave out module-level type aliases (``Pole = tuple[sp.Expr, int]``): autosummary
    would take them for classes and fail on their signature."""
    return True if isinstance(obj, types.GenericAlias) else None


def setup(app: Any) -> None:
    """Register :func:`_skip_type_aliases`."""
    app.connect("autodoc-skip-member", _skip_type_aliases)
