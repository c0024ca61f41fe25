"""``imdob design``: tune every observer for the arm at the sample rate, write the design.

The requirements are the scenario's ``[design]`` table (``imdob scenario`` lists its keys;
absent: 1 kHz, zero-order hold, one sample of delay); ``--sample-rate``, ``--delay`` and
``--time-budget`` override three of them. The search (:mod:`imdob.design.search`) tunes the
internal-model observer (sigma, the roots of p_alpha, one gain per joint) and every peer on
the same terms, confirms the finalists by sampled-data runs and checks condition (15) for the
chosen design. It writes, in ``--out`` (default ``designs/<scenario>/``):

* ``designed.toml`` -- the scenario with the chosen parameters and the ``[digital]`` table of
  the requirements: ``imdob report --scenario designed.toml`` and every other command read it;
* ``design.md`` -- the design report (each observer's tuned result, the binding constraint,
  the condition (15) status and what it means), ``design.json`` and
  ``design_tradeoff.png``.

An infeasible design problem is a result: exit 0, with the binding constraint named. A rate at
which computed torque alone is unstable is bad input (exit 2). Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from imdob.cli.common import (
    CommandOutput,
    load_scenario_from_args,
    output_folder,
    to_jsonable,
    write_outputs,
)
from imdob.errors import InputError
from imdob.observer import OBSERVERS
from imdob.scenario.design import DesignRequirements, design_from_mapping
from imdob.scenario.model import Scenario, move_legacy_keys
from imdob.scenario.toml_text import scenario_toml

FILES = ("designed.toml", "design.md", "design.json", "design_tradeoff.png")


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``design`` subcommand."""
    parser = subparsers.add_parser(
        "design",
        parents=parents,
        help="tune every observer for the arm at the sample rate and write designed.toml",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    parser.add_argument("--out", metavar="DIR", help="output folder (default designs/<name>/)")
    parser.add_argument("--sample-rate", metavar="HZ", help="override [design] sample_rate")
    parser.add_argument("--delay", metavar="N", help="override [design] delay (0 or 1)")
    parser.add_argument("--time-budget", metavar="S", help="override [design] time_budget [s]")


def run(args: argparse.Namespace) -> CommandOutput:
    """Validate, search, write the designed scenario and the design report."""
    from imdob.design.search import design
    from imdob.design.text import design_markdown, design_text

    scenario = load_scenario_from_args(args)
    scenario = scenario.replace(design=_requirements(scenario, args))
    out = output_folder("--out", args.out or f"designs/{scenario.name}", FILES)
    assert out is not None
    progress = None if args.json else _progress
    with _options_named(args):
        result = design(scenario, progress=progress)
    data = to_jsonable(result.to_dict())
    designed = designed_toml(scenario, result, args)
    figure = result.plot()
    report = design_markdown(result)
    outputs = {
        "designed.toml": (lambda f: f.write(designed), False),
        "design.md": (lambda f: f.write(report), False),
        "design.json": (lambda f: f.write(json.dumps(data, indent=1, allow_nan=False)), False),
        "design_tradeoff.png": (lambda f: figure.savefig(f, format="png", dpi=110), True),
    }
    files = write_outputs("--out", out, outputs)
    data["files"] = files
    text = f"{design_text(result)}\n  wrote {', '.join(files)}"
    return CommandOutput(data=data, text=text, files=tuple(files))


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@contextlib.contextmanager
def _options_named(args: argparse.Namespace) -> Iterator[None]:
    """An :class:`InputError` about a requirement given as an option names the option."""
    try:
        yield
    except InputError as exc:
        message = str(exc)
        for option in ("sample_rate", "delay", "time_budget"):
            if getattr(args, option) is not None:
                message = message.replace(f"design.{option}", "--" + option.replace("_", "-"))
        raise InputError(message) from None


def _requirements(scenario: Scenario, args: argparse.Namespace) -> DesignRequirements:
    """The scenario's ``[design]`` table with the command-line overrides, validated once."""
    table: dict[str, Any] = {}
    if scenario.design is not None:
        table = _as_table(scenario.design)
    for option, key in (("sample_rate", "sample_rate"), ("delay", "delay"),
                        ("time_budget", "time_budget")):  # fmt: skip
        value = getattr(args, option)
        if value is not None:
            if key == "sample_rate":
                table.pop("sample_period", None)
            table[key] = value
    with _options_named(args):
        requirements = design_from_mapping(table, tuple(OBSERVERS))
        scenario.check_digital(requirements.digital, key_path="design")
    return requirements


def _as_table(requirements: DesignRequirements) -> dict[str, Any]:
    """Requirements as the ``[design]`` table that reads back to them."""
    return digital_table(requirements.digital) | {
        "radius_margin": requirements.radius_margin,
        "inertia_scale": requirements.inertia_scale,
        "mismatch_band": requirements.mismatch_band,
        "configurations": requirements.configurations,
        "observers": list(requirements.observers),
        "finalists": requirements.finalists,
        "time_budget": requirements.time_budget,
    }


def digital_table(settings: Any) -> dict[str, Any]:
    """A :class:`~imdob.scenario.digital.DigitalSettings` as the ``[digital]`` keys (its
    ``to_dict`` without ``sample_rate``, which excludes ``sample_period``)."""
    return {k: v for k, v in settings.to_dict().items() if k != "sample_rate"}


def designed_toml(scenario: Scenario, result: Any, args: argparse.Namespace) -> str:
    """The user's scenario file with the chosen observers and the ``[digital]`` table."""
    from imdob.scenario.expressions import parse_toml

    mapping: dict[str, Any] = {}
    if args.scenario is not None:
        mapping = parse_toml(Path(args.scenario).read_text(encoding="utf-8"))
    if scenario.robot is not None:  # paths absolute: the file is written elsewhere
        plant = mapping.setdefault("plant", {})
        plant["robot"] = scenario.robot.source
        if scenario.robot.actual_source is not None:
            plant.setdefault("actual", {})["urdf"] = scenario.robot.actual_source
    # the old [controller] spelling of the observers' keys, into their tables (the load gave
    # the deprecation notes): an observer the design does not choose keeps the user's values
    move_legacy_keys(mapping, str(args.scenario))
    mapping["name"] = f"{scenario.name}-designed"
    mapping["description"] = (
        f"{scenario.name} with the observers tuned by imdob design at "
        f"{result.requirements.digital.sample_rate:g} Hz"
    )
    tables = mapping.setdefault("observer", {})
    for observer in result.chosen_observers():
        tables[observer.table] = observer.to_table()
    mapping["digital"] = digital_table(result.requirements.digital)
    mapping["design"] = _as_table(result.requirements)
    comment = (
        f"Written by {args.command_line}.\n"
        "The chosen parameters are in [observer.*], the rate they were designed for in "
        "[digital].\nimdob report --scenario designed.toml shows the design."
    )
    return scenario_toml(mapping, comment)
