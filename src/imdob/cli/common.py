"""Helpers shared by the subcommand modules: output container, list parsing, JSON."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from imdob.errors import InputError
from imdob.expressions import parse_expression


@dataclass(frozen=True)
class CommandOutput:
    """What a subcommand produced: ``data`` for ``--json``, ``text`` for people."""

    data: dict[str, Any]
    text: str = ""
    files: tuple[str, ...] = field(default=())


def parse_list(name: str, text: str) -> list[float]:
    """Parse ``"0,2,3,5"`` or ``"pi/5, 1e-3"`` into floats; the error names ``name``."""
    items = [item.strip() for item in text.split(",")]
    if not text.strip() or any(not item for item in items):
        raise InputError.rule(name, "be a comma-separated list of numbers", text)
    return [parse_expression(name, item) for item in items]


def parse_complex_list(name: str, text: str) -> list[complex]:
    """Parse ``"-1,-2+1j,-2-1j"`` into complex numbers (``j`` for the imaginary unit)."""
    items = [item.strip().replace(" ", "") for item in text.split(",")]
    if not text.strip() or any(not item for item in items):
        raise InputError.rule(name, "be a comma-separated list of numbers", text)
    values: list[complex] = []
    for item in items:
        try:
            value = complex(item)
        except ValueError:
            value = complex(parse_expression(name, item))
        if not (math.isfinite(value.real) and math.isfinite(value.imag)):
            raise InputError.rule(name, "contain only finite numbers", item)
        values.append(value)
    return values


def to_jsonable(value: Any) -> Any:
    """Convert NumPy scalars/arrays, tuples and complex numbers to plain JSON types.

    Complex numbers become ``{"re": ..., "im": ...}``. Non-finite floats are an error: JSON
    output never carries a silent NaN.
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, complex | np.complexfloating):
        return {"re": to_jsonable(float(value.real)), "im": to_jsonable(float(value.imag))}
    if isinstance(value, float | np.floating):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"non-finite number {v} in JSON output")
        return v
    return value
