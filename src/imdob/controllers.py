"""The runs ``imdob simulate`` offers, and the computed-torque outer loop they share.

Every controller imdob compares is the computed-torque outer loop, eq. (4), on the nominal
model ``M-bar``, ``N-bar`` (:class:`ComputedTorque`), alone or with a disturbance observer that
produces ``d-hat`` (``tau = tau_r - d-hat``). The observers are plug-ins
(:mod:`imdob.observer`, one class each, registered in :data:`imdob.observer.OBSERVERS`): their
laws live there and nowhere else. :data:`CONTROLLERS` names the runs of ``imdob simulate
--controller NAME``: ``nominal`` and ``ct`` (computed torque alone, on the nominal and on the
actual arm) and one run per registered observer, read from the registry whenever it is
consulted, so an observer registered later (a test's toy) is a run too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from imdob._registry import Registry
from imdob.errors import InputError
from imdob.observer import OBSERVERS
from imdob.plant.base import Manipulator
from imdob.scenario.model import Scenario


@dataclass(frozen=True)
class ComputedTorque:
    """Computed torque on the nominal model, eq. (4).

    ``tau_r = M-bar(q) (qd'' + Kp e1 + Kd e2) + N-bar(q, q')`` with ``e1 = qd - q``,
    ``e2 = qd' - q'``, ``Kp = kp I``, ``Kd = kd I``. On the nominal plant the error obeys
    ``e' = Ae e`` with ``Ae = [[0, I], [-Kp, -Kd]]``, Hurwitz iff ``kp > 0`` and ``kd > 0``.

    Parameters
    ----------
    model : Manipulator
        The nominal arm (``M-bar``, ``N-bar``).
    kp, kd : float
        Proportional and derivative gains, both ``> 0``.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> ct = ComputedTorque.from_scenario(load_scenario())
    >>> bool(np.all(np.linalg.eigvals(ct.error_matrix()).real < 0))
    True
    """

    model: Manipulator
    kp: float
    kd: float

    def __post_init__(self) -> None:
        if not (self.kp > 0 and self.kd > 0):
            raise InputError(
                "kp, kd must make Ae = [[0, I], [-kp I, -kd I]] Hurwitz (kp > 0 and kd > 0), "
                f"got kp = {self.kp!r}, kd = {self.kd!r}"
            )

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ComputedTorque:
        """The outer loop of a scenario on its nominal arm."""
        return cls(scenario.arm("nominal"), scenario.kp, scenario.kd)

    def error_matrix(self) -> np.ndarray:
        """``Ae = [[0, I], [-Kp, -Kd]]`` of the nominal error dynamics ``e' = Ae e``."""
        n = self.model.n
        eye, zero = np.eye(n), np.zeros((n, n))
        return np.block([[zero, eye], [-self.kp * eye, -self.kd * eye]])

    def nominal_error(self, t: np.ndarray, e0: np.ndarray) -> np.ndarray:
        """``e(t) = exp(Ae t) e(0)``: the exact error of this law on its own model, ``(2n, K)``.

        The ``nominal`` run (computed torque on the nominal plant, no disturbance) must follow
        it; the tests and the benchmark use it to check the ``q-bar`` run.
        """
        from scipy.linalg import expm

        t = np.asarray(t, dtype=float)
        return (expm(self.error_matrix() * t[:, None, None]) @ np.asarray(e0, float)).T


@dataclass(frozen=True)
class Run:
    """A ``--controller`` choice: its observer, the arm it drives, whether ``tau_d`` acts.

    Attributes
    ----------
    observer : str or None
        A name of :data:`imdob.observer.OBSERVERS`; ``None`` for computed torque alone.
    arm : {"nominal", "actual"}
        The arm the torque acts on (:meth:`Scenario.arm`).
    disturbed : bool
        Whether the scenario's disturbance ``tau_d`` is applied.
    """

    observer: str | None
    arm: Literal["nominal", "actual"]
    disturbed: bool


class RunRegistry(Registry[Run]):
    """``nominal``, ``ct`` and one run per registered observer, read at each look-up.

    Examples
    --------
    >>> CONTROLLERS.names[:4]
    ('nominal', 'ct', 'proposed', 'chen')
    >>> CONTROLLERS["chen"]
    Run(observer='chen', arm='actual', disturbed=True)
    """

    #: The runs that are not observers: computed torque alone, on two arms.
    BASELINES: ClassVar[dict[str, tuple[Run, str]]] = {
        "nominal": (
            Run(None, "nominal", False),
            "computed torque on the nominal arm without disturbance: the paper's q-bar",
        ),
        "ct": (Run(None, "actual", True), "computed torque alone on the actual, disturbed arm"),
    }

    def __init__(self) -> None:
        # no entries of its own: Registry's look-ups read the two properties below
        self.parameter = "controller"

    @property  # type: ignore[override]
    def _entries(self) -> dict[str, Run]:
        runs = {name: run for name, (run, _) in self.BASELINES.items()}
        return runs | {name: Run(name, "actual", True) for name in OBSERVERS}

    @property  # type: ignore[override]
    def descriptions(self) -> dict[str, str]:
        """The one-line help of every run."""
        baselines = {name: text for name, (_, text) in self.BASELINES.items()}
        return baselines | dict(OBSERVERS.descriptions)


#: The runs of ``imdob simulate``: ``nominal``, ``ct`` and every registered observer.
CONTROLLERS = RunRegistry()

__all__ = ["CONTROLLERS", "ComputedTorque", "Run"]
