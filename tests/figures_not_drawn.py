"""A fixture for the tests of which files a command writes and keeps, not of what its figures
show (the figure tests and the reports' figure checks draw them): ``Figure.savefig`` writes
the PNG signature alone, without drawing. Drawing is most of such a run (``imdob loop --out``:
``analysis/benchmark.py``, section ``report``, times its analysis and its figures)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from matplotlib.figure import Figure

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _signature_only(self: Figure, fname: Any, **kwargs: Any) -> None:
    if hasattr(fname, "write"):
        fname.write(PNG_SIGNATURE)
    else:
        Path(fname).write_bytes(PNG_SIGNATURE)


@pytest.fixture
def figures_not_drawn(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every ``Figure.savefig`` of the test writes the PNG signature only."""
    monkeypatch.setattr(Figure, "savefig", _signature_only)
