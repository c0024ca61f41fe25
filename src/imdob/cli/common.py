"""Helpers shared by the subcommand modules: output container and list parsing."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from imdob.errors import InputError, require_open_interval
from imdob.expressions import parse_expression
from imdob.serialize import to_jsonable

if TYPE_CHECKING:
    import argparse

    from imdob.scenario import Scenario

__all__ = [
    "CommandOutput",
    "apply_design_options",
    "parse_complex_list",
    "parse_list",
    "to_jsonable",
]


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


def apply_design_options(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with ``--sigma``, ``--frequencies`` and ``--alpha-poles`` applied.

    Options a command does not define are skipped. A new frequency set without
    ``--alpha-poles`` puts every root of ``p_alpha`` at -1 (the default), for its ``nu``.
    """
    changes: dict[str, Any] = {}
    if getattr(args, "sigma", None) is not None:
        value = parse_expression("--sigma", args.sigma)
        changes["sigma"] = require_open_interval("--sigma", value, 0.0, 1.0)
    if getattr(args, "frequencies", None) is not None:
        freqs = tuple(parse_list("--frequencies", args.frequencies))
        changes["frequencies"] = freqs
        changes["alpha_poles"] = (-1.0 + 0j,) * sum(1 if w == 0 else 2 for w in freqs)
    if getattr(args, "alpha_poles", None) is not None:
        changes["alpha_poles"] = tuple(parse_complex_list("--alpha-poles", args.alpha_poles))
    return scenario.replace(**changes) if changes else scenario
