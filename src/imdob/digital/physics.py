"""What the actual arm's friction leaves in the tracking error, per controller (issue 20).

:func:`friction_study` runs the sampled-data loop (:func:`~imdob.digital.simulate.
simulate_digital`, the scenario's rate and engine: imdob's RK4 or MuJoCo) of computed torque,
the proposed controller and Chen's observer twice: on the scenario's actual arm, and on the
same arm without its ``[plant.actual.friction]`` (same engine, samples, noise and lag). The
metric, per joint:

* **friction error** ``rms_k(e_k - e0_k)`` over every sample of the horizon, ``e`` the
  tracking error with friction, ``e0`` without: the part of the tracking error the friction
  torque causes (it includes the initial transient);
* **removed** ``1 - friction error / friction error of computed torque``: the share of that
  error the observer rejects, computed torque alone (no observer) rejecting none. The constant
  part of the friction torque (sign of a slow rate) is inside the internal model when 0 is one
  of its frequencies; its sign changes are not, and what is left is mostly their transients.

Without friction in the scenario there is nothing to compare: the study has the runs only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.digital import figures
from imdob.digital.simulate import DigitalRun, simulate_digital
from imdob.errors import InputError
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: The controllers compared by default: computed torque first (the reference of ``removed``).
CONTROLLERS: tuple[str, ...] = ("ct", "proposed", "chen")


@dataclass(frozen=True)
class FrictionShare:
    """One controller's run with friction and the same run without.

    Attributes
    ----------
    run : DigitalRun
        On the scenario's actual arm.
    frictionless : DigitalRun or None
        The same without friction; ``None`` when the scenario has none.
    """

    run: DigitalRun
    frictionless: DigitalRun | None = field(default=None)

    @property
    def controller(self) -> str:
        """``"ct"`` or the observer's name."""
        return self.run.controller

    @property
    def friction_error(self) -> np.ndarray | None:
        """``rms(e - e0)`` per joint [rad]; ``None`` unless both runs finished."""
        other = self.frictionless
        if other is None or not (self.run.success and other.success):
            return None
        return np.sqrt(np.mean((self.run.e - other.e) ** 2, axis=1))

    def removed(self, reference: FrictionShare) -> np.ndarray | None:
        """``1 - friction_error / reference.friction_error`` per joint; ``None`` if either is
        missing or the reference's is zero."""
        mine, theirs = self.friction_error, reference.friction_error
        if mine is None or theirs is None or not np.all(theirs > 0):
            return None
        return 1.0 - mine / theirs


@dataclass(frozen=True)
class FrictionStudy:
    """The runs of :func:`friction_study`, computed torque first.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    engine : str
        What stepped the arm (MuJoCo's description, or imdob's RK4 with its steps).
    settings : DigitalSettings
    shares : tuple of FrictionShare
    """

    scenario: str
    engine: str
    settings: DigitalSettings
    shares: tuple[FrictionShare, ...]

    @property
    def has_friction(self) -> bool:
        """Whether the scenario's actual arm has friction (so the shares compare)."""
        return self.shares[0].frictionless is not None

    def share(self, controller: str) -> FrictionShare:
        """The share of ``controller`` (one line if absent)."""
        for s in self.shares:
            if s.controller == controller:
                return s
        names = [s.controller for s in self.shares]
        raise InputError.rule("controller", f"be one of {names}", controller)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: per controller the run's summary, the friction error and the share
        removed (``None`` where a run did not finish or there is no friction)."""
        reference = self.shares[0]
        out = []
        for s in self.shares:
            error, removed = s.friction_error, s.removed(reference)
            out.append(
                {
                    "controller": s.controller,
                    "run": s.run.to_dict(),
                    "frictionless": None if s.frictionless is None else s.frictionless.to_dict(),
                    "friction_error": None if error is None else error.tolist(),
                    "removed": None if removed is None else removed.tolist(),
                }
            )
        return {
            "scenario": self.scenario,
            "engine": self.engine,
            "sample_rate": self.settings.sample_rate,
            "reference": reference.controller,
            "metric": "friction_error = rms over the horizon of e - e0 per joint (e with "
            "friction, e0 the same run without); removed = 1 - friction_error / that of "
            f"{reference.controller}",
            "controllers": out,
        }

    def plot(self, ax: Axes | None = None) -> Figure:
        """:func:`imdob.digital.figures.plot_friction_error`."""
        return figures.plot_friction_error(self, ax=ax)


def friction_study(
    scenario: Scenario,
    settings: DigitalSettings | None = None,
    controllers: Sequence[str] = CONTROLLERS,
    *,
    t_final: float | None = None,
) -> FrictionStudy:
    """Sampled-data runs of ``controllers`` with the scenario's friction and without it.

    Parameters
    ----------
    scenario : Scenario
        Its actual arm, engine, lag and friction (module docstring).
    settings : DigitalSettings, optional
        Default: the scenario's ``[digital]`` table, else :class:`DigitalSettings`.
    controllers : sequence of str
        ``"ct"`` or observer names; the first is the reference of ``removed``.
    t_final : float, optional
        Override the horizon [s].

    Returns
    -------
    FrictionStudy

    Examples
    --------
    >>> from imdob.plant.friction import JointFriction
    >>> from imdob.scenario.model import load_scenario
    >>> rough = load_scenario().replace(friction=JointFriction([0.3, 0.1], [0.5, 0.2]))
    >>> rough = rough.replace_observer("proposed", sigma=0.3)
    >>> study = friction_study(rough, DigitalSettings(), ("ct", "proposed"), t_final=1.0)
    >>> [round(float(x), 2) for x in study.share("proposed").removed(study.share("ct"))]
    [0.86, 0.84]
    """
    if not controllers:
        raise InputError.rule("controllers", "name at least one controller", list(controllers))
    if settings is None:
        settings = scenario.digital if scenario.digital is not None else DigitalSettings()
    smooth = None if scenario.friction is None else scenario.replace(friction=None)
    shares = []
    for name in controllers:
        run = simulate_digital(scenario, settings, name, t_final=t_final)
        other = (
            None if smooth is None else simulate_digital(smooth, settings, name, t_final=t_final)
        )
        shares.append(FrictionShare(run, other))
    first = shares[0].run
    engine = first.engine or f"imdob RK4, {first.substeps} steps per sample"
    return FrictionStudy(scenario.name, engine, settings, tuple(shares))
