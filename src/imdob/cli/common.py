"""Helpers shared by the subcommand modules: output container and list parsing."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from imdob.errors import InputError
from imdob.expressions import parse_expression
from imdob.serialize import to_jsonable

__all__ = ["CommandOutput", "parse_complex_list", "parse_list", "to_jsonable"]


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
