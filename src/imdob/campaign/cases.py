"""Cases of a campaign: grid points x random draws x controllers, each computed from its index.

Case ``i`` is found without listing the others (a campaign may have a million), in this
order: grid points (first axis slowest), then samples, then controllers, so

    i = (grid_point * samples + sample) * len(controllers) + controller.

Random draws depend only on the campaign seed, the sample number and the axis key:
``numpy.random.SeedSequence(seed, spawn_key=(sample, crc32(key)))``. So they are the same on any
number of workers in any order, the same at every grid point (sample ``k`` is the same
perturbed arm for every sigma: differences over the grid are the design's, not the draws'),
and adding an axis leaves the draws of the others as they were.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from imdob.campaign.keys import build_scenario
from imdob.campaign.spec import Campaign, RandomAxis
from imdob.errors import InputError
from imdob.scenario.model import Scenario


@dataclass(frozen=True)
class Case:
    """One case: where it sits in the campaign and the value of every axis."""

    index: int
    grid_point: int
    sample: int
    controller: str
    values: tuple[tuple[str, Any], ...]

    @property
    def parameters(self) -> dict[str, Any]:
        """``{axis key: value}``, grid axes first."""
        return dict(self.values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "case": self.index,
            "grid_point": self.grid_point,
            "sample": self.sample,
            "controller": self.controller,
            "parameters": self.parameters,
        }


def case_at(campaign: Campaign, index: int) -> Case:
    """Case ``index`` (``0 <= index < campaign.cases``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from imdob.campaign.spec import load_campaign
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "c.toml").write_text('[grid]\\nsigma = [0.1, 0.01]\\nmu = [20, 50]\\n')
    >>> c = load_campaign(folder / "c.toml")
    >>> case_at(c, 3).parameters
    {'observer.internal_model.sigma': 0.01, 'observer.internal_model.mu': 50.0}
    """
    if not 0 <= index < campaign.cases:
        raise InputError.rule("case", f"be in 0..{campaign.cases - 1}", index)
    rest, controller = divmod(index, len(campaign.controllers))
    grid_point, sample = divmod(rest, campaign.samples)
    position = np.unravel_index(grid_point, campaign.shape) if campaign.grid else ()
    values = [(a.key, a.values[int(k)]) for a, k in zip(campaign.grid, position, strict=True)]
    values += list(draws(campaign, sample).items())
    return Case(index, grid_point, sample, campaign.controllers[controller], tuple(values))


def draws(campaign: Campaign, sample: int) -> dict[str, float | int]:
    """The random axes' values of draw ``sample`` (see the module docstring)."""
    return {a.key: draw(a, campaign.seed, sample) for a in campaign.random}


def draw(axis: RandomAxis, seed: int, sample: int) -> float | int:
    """One value of ``axis`` for draw ``sample`` of a campaign with ``seed``.

    Examples
    --------
    >>> a = RandomAxis("plant.actual.m1", "number", "uniform", 0.9, 1.1, 3.3, relative=True)
    >>> draw(a, 7, 0) == draw(a, 7, 0) != draw(a, 7, 1)
    True
    """
    entropy = np.random.SeedSequence(seed, spawn_key=(sample, zlib.crc32(axis.key.encode())))
    rng = np.random.default_rng(entropy)
    if axis.distribution == "integers":
        return int(rng.integers(int(axis.low), int(axis.high), endpoint=True))
    u = rng.random()
    if axis.distribution == "uniform":
        x = axis.low + u * (axis.high - axis.low)
    elif axis.distribution == "loguniform":
        x = float(np.exp(np.log(axis.low) + u * (np.log(axis.high) - np.log(axis.low))))
    else:  # normal, truncated to [low, high] by the inverse of its distribution function
        a, b = (ndtr((bound - axis.mean) / axis.std) for bound in (axis.low, axis.high))
        x = float(axis.mean + axis.std * ndtri(a + u * (b - a)))
    x = min(max(x, axis.low), axis.high)
    return axis.base * x if axis.relative else x


def case_scenario(campaign: Campaign, case: Case) -> Scenario:
    """The scenario of ``case``, named ``<campaign>-case-<index>``.

    Raises
    ------
    InputError
        The values together break a scenario rule.
    """
    return build_scenario(campaign.mapping, case.parameters, case_name(campaign, case.index))


def case_name(campaign: Campaign, index: int) -> str:
    """``<campaign name>-case-<index>``: the scenario name of a case."""
    return f"{campaign.name}-case-{index}"
