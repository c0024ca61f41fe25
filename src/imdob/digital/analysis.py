"""What the sample rate allows: limits, ``sigma_min``, curves over ``sigma`` and notch depths.

:func:`digital_analysis` is the linear study behind ``imdob digital`` and the report section:
for the scenario's arm linearised at ``q*`` (coupled, and each joint alone), the digital
settings and the scenario's ``sigma``:

* the spectral radius of the discrete closed loop at the scenario's sample period, for every
  observer of the loop (:attr:`LinearLoop.observers`, registry order) and computed torque
  alone -- stable or not;
* ``sample_period_limit`` of each, the proposed one per joint too;
* ``sigma_min``, the smallest ``sigma`` the proposed loop tolerates at that rate;
* :func:`limit_curves` -- the proposed limit over a ``sigma`` grid for every discretization and
  delay, with the other observers' limits (which do not depend on ``sigma``);
* notch depths ``||e / tau_d||`` of every observer's discrete loop at the internal-model
  frequencies.

Results are keyed by the observers' names (``"proposed"``, ``"chen"``, ...), labelled by
their plug-ins (:attr:`~imdob.observer.base.Observer.label`).

The numbers come from :mod:`imdob.digital.linear`; the sampled-data simulation
(:mod:`imdob.digital.simulate`) confirms them on the nonlinear arm (tests: stable at 0.8 times
the predicted limit, diverging at 1.25 times).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob._display import Display, Displayed, data_frame
from imdob.digital import figures
from imdob.digital.controller import CT
from imdob.digital.linear import (
    Boundary,
    DigitalLoop,
    internal_model_observer,
    resolved,
    sample_period_limit,
    sigma_min,
    unresolved_reason,
    with_sigma,
)
from imdob.digital.methods import DISCRETIZATIONS
from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.observer import Observer
from imdob.scenario.digital import DEFAULT_SAMPLE_RATE, DigitalSettings
from imdob.scenario.model import Scenario

if TYPE_CHECKING:
    import pandas as pd

#: ``sigma`` grid of :func:`limit_curves` by default: 9 points, 1e-4 to 0.5.
DEFAULT_SIGMAS: tuple[float, ...] = tuple(float(x) for x in np.geomspace(1e-4, 0.5, 9))


def scenario_settings(scenario: Scenario) -> tuple[DigitalSettings, tuple[str, ...]]:
    """The scenario's ``[digital]`` settings, or the defaults (1 kHz) with a note saying so.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    settings : DigitalSettings
    notes : tuple of str
        Empty when the scenario has a ``[digital]`` table.
    """
    settings = scenario.digital  # None when the scenario has no [digital] table
    if settings is not None:
        return settings, ()
    return DigitalSettings(), (
        "The paper's controller is continuous-time and the scenario has no [digital] table: "
        f"what is not set here takes the defaults, {DEFAULT_SAMPLE_RATE:g} Hz, zero-order-hold "
        "equivalent, no computation delay, exact sensors, no torque limits.",
    )


@dataclass(frozen=True, repr=False)
class LimitCurves(Displayed):
    """``sample_period_limit`` of the proposed loop over ``sigma``, per method and delay.

    Attributes
    ----------
    sigmas : tuple of float
    curves : tuple of (str, int, tuple of float or None)
        ``(method, delay, limits)``; a limit is ``None`` where the scan found none.
    sample_period : float
        The scenario's ``Ts`` (drawn as a line: where it crosses a curve is ``sigma_min``).
    limits : dict of str to float or None
        The limit of every other observer of the loop, by name, with the scenario's method and
        delay (they do not depend on ``sigma``).
    label : str
        The loop (coupled arm at ``q*``, or a joint).
    """

    sigmas: tuple[float, ...]
    curves: tuple[tuple[str, int, tuple[float | None, ...]], ...]
    sample_period: float
    limits: dict[str, float | None]
    label: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``sigmas``, ``{method}_delay{d}`` lists of limits [s] and the other
        observers' ``limits`` (``chen_limit`` too, its key from before observers were plug-ins)."""
        return {
            "label": self.label,
            "sigmas": list(self.sigmas),
            "sample_period_limit": {
                f"{method}_delay{delay}": list(values) for method, delay, values in self.curves
            },
            "sample_period": self.sample_period,
            "chen_limit": self.limits.get("chen"),
            "limits": dict(self.limits),
        }

    def to_pandas(self) -> pd.DataFrame:
        """The curves as a :class:`pandas.DataFrame`: index ``sigma``, one column
        ``"<method> delay <d>"`` of limits [s] per curve (NaN where the scan found none).
        """
        columns = {
            f"{method} delay {delay}": [np.nan if v is None else v for v in values]
            for method, delay, values in self.curves
        }
        return data_frame(columns, self.sigmas, "sigma")

    def _display(self) -> Display:
        return f"sample-period limit over sigma, {self.label}", [
            ("sample period [s]", self.sample_period),
            ("curves", tuple(f"{method} delay {delay}" for method, delay, _ in self.curves)),
            ("sigmas", f"{len(self.sigmas)}, {self.sigmas[0]:.3g} to {self.sigmas[-1]:.3g}"),
            ("other observers' limits [s]", self.limits),
        ]

    def plot(self, ax: Axes | None = None) -> Figure:
        """:func:`imdob.digital.figures.plot_limit_curves`: the rate each ``sigma`` needs."""
        return figures.plot_limit_curves(self, ax)


def limit_curves(
    loop: LinearLoop,
    settings: DigitalSettings,
    sigmas: Sequence[float] = DEFAULT_SIGMAS,
    methods: Sequence[str] | None = None,
    delays: Sequence[int] = (0, 1),
    rtol: float = 1e-6,
) -> LimitCurves:
    """:func:`~imdob.digital.linear.sample_period_limit` of the proposed loop over ``sigma``.

    Parameters
    ----------
    loop : LinearLoop
    settings : DigitalSettings
        Sample period (drawn), velocity source; the method and delay of the other observers'
        limits.
    sigmas : sequence of float
        Increasing grid, each in ``(0, 1)``.
    methods : sequence of str, optional
        Default: every discretization.
    delays : sequence of int
    rtol : float
        Relative accuracy of each limit (a figure needs no more).

    Returns
    -------
    LimitCurves
    """
    methods = tuple(DISCRETIZATIONS) if methods is None else tuple(methods)
    curves = []
    for method in methods:
        for delay in delays:
            values: list[float | None] = []
            guess = None
            for k, sigma in enumerate(sigmas):
                b = sample_period_limit(
                    with_sigma(loop, sigma),
                    settings,
                    rtol=rtol,
                    method=method,
                    delay=delay,
                    start=guess,
                )
                values.append(b.value if b.status == "found" else None)
                if b.status == "found" and b.value is not None and k + 1 < len(sigmas):
                    guess = 0.8 * b.value * sigmas[k + 1] / sigma
            curves.append((method, int(delay), tuple(values)))
    proposed = internal_model_observer(loop).name
    others = {
        o.name: sample_period_limit(loop, settings, o.name).value
        for o in loop.observers
        if o.name != proposed
    }
    return LimitCurves(
        tuple(float(s) for s in sigmas), tuple(curves), settings.sample_period, others, loop.label
    )


@dataclass(frozen=True)
class Notch:
    """``||e / tau_d||`` at one internal-model frequency: the continuous proposed loop and
    every observer's discrete loop (``digital``, by name; ``None`` where it is unstable)."""

    frequency: float
    continuous: float
    digital: dict[str, float | None]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``frequency``, ``continuous`` and one key per observer."""
        return {"frequency": self.frequency, "continuous": self.continuous, **self.digital}


@dataclass(frozen=True, repr=False)
class DigitalAnalysis(Displayed):
    """The linear digital study of one scenario (module docstring). Build with
    :func:`digital_analysis`.

    Attributes
    ----------
    scenario : str
        Its name.
    settings : DigitalSettings
    observers : tuple of Observer
        The loop's observers (registry order).
    label : str
        The coupled loop (``coupled arm at q* = ...``) or the single joint.
    spectral_radius : dict of str to float
        Per controller (each observer's name, then ``ct``), at the scenario's sample period.
    limits : dict of str to Boundary
        ``sample_period_limit`` per controller (the coupled loop).
    joint_limits : tuple of Boundary
        The proposed loop per joint (diagonal SISO loops); empty for a single joint.
    sigma_min : Boundary
    notches : tuple of Notch
    curves : LimitCurves or None
    notes : tuple of str
    """

    scenario: str
    settings: DigitalSettings
    observers: tuple[Observer, ...]
    label: str
    spectral_radius: dict[str, float]
    limits: dict[str, Boundary]
    joint_limits: tuple[Boundary, ...]
    sigma_min: Boundary
    notches: tuple[Notch, ...]
    curves: LimitCurves | None
    notes: tuple[str, ...] = ()

    @property
    def sigma(self) -> float:
        """The internal-model observer's ``sigma``."""
        return self._observer("proposed").sigma  # type: ignore[attr-defined]

    def _observer(self, name: str) -> Observer:
        return next(o for o in self.observers if o.name == name)

    def _controller(self, controller: str) -> str:
        if controller not in self.spectral_radius:
            names = ", ".join(map(repr, self.spectral_radius))
            raise InputError.rule("controller", f"be one of {names}", controller)
        return controller

    def name(self, controller: str = "proposed") -> str:
        """The controller in a sentence: the observer's label and its scalar parameters
        (``proposed (internal model), mu = 50, sigma = 0.001``), or ``computed torque``."""
        if self._controller(controller) == CT:
            return "computed torque"
        return describe(self._observer(controller))

    def stable(self, controller: str = "proposed") -> bool:
        """Whether the discrete loop of ``controller`` is stable at the sample period (``False``
        also where that cannot be resolved: :meth:`resolved`)."""
        rho = self.spectral_radius[self._controller(controller)]
        return rho < 1.0 and resolved(rho)

    def resolved(self, controller: str = "proposed") -> bool:
        """Whether the spectral radius of ``controller``'s loop can be told from 1
        (:data:`~imdob.digital.linear.RHO_RESOLUTION`)."""
        return resolved(self.spectral_radius[self._controller(controller)])

    def verdict(self, controller: str = "proposed") -> str:
        """One sentence: stable or not at the rate, and why."""
        rate = self.settings.sample_rate
        rho = self.spectral_radius[self._controller(controller)]
        b = self.limits[controller]
        limit = f"limit {b.value:.4g} s ({1 / b.value:.4g} Hz)" if b.value else b.reason
        name = self.name(controller)
        if not resolved(rho):
            reason = unresolved_reason(rho, self.settings.sample_period)
            return f"{name}: {reason}; {limit}"
        if rho < 1:
            shown = f"{rho:.6f}" if rho < 0.99999 else f"1 - {1 - rho:.3g}"
            return f"{name}: stable at {rate:g} Hz (spectral radius {shown}; {limit})"
        return f"{name}: UNSTABLE at {rate:g} Hz (spectral radius {rho:.4f} > 1; {limit})"

    def to_dict(self) -> dict[str, Any]:
        """The ``imdob digital --json`` object (``sigma`` and ``chen_c``: the keys from before
        observers were plug-ins, beside ``observers``)."""
        s = self.settings
        tables = {o.name: o.to_table() for o in self.observers}
        return {
            "scenario": self.scenario,
            "label": self.label,
            "method": s.method,
            "delay": s.delay,
            "sample_rate": s.sample_rate,
            "sample_period": s.sample_period,
            "sigma": self.sigma,
            "chen_c": tables.get("chen", {}).get("c"),
            "observers": {o.name: o.to_dict() for o in self.observers},
            "stable": self.stable(),
            "verdict": self.verdict(),
            "sample_period_limit": self.limits["proposed"].value,
            "sigma_min": self.sigma_min.value,
            "spectral_radius": dict(self.spectral_radius),
            "limits": {k: b.to_dict() for k, b in self.limits.items()},
            "verdicts": {k: self.verdict(k) for k in self.limits},
            "joint_limits": [b.to_dict() for b in self.joint_limits],
            "sigma_range": self.sigma_min.to_dict(),
            "notch_depths": [n.to_dict() for n in self.notches],
            "curves": None if self.curves is None else self.curves.to_dict(),
            "settings": s.to_dict(),
            "notes": list(self.notes),
        }

    def _display(self) -> Display:
        s = self.settings
        return f"digital loop of {self.scenario} at {s.sample_rate:g} Hz, {self.label}", [
            ("verdict", self.verdict()),
            ("stable", {k: self.stable(k) for k in self.spectral_radius}),
            ("spectral radius", self.spectral_radius),
            ("sample period limit [s]", {k: b.value for k, b in self.limits.items()}),
            ("sigma_min", self.sigma_min.value),
            ("method, delay", f"{s.method}, {s.delay}"),
        ]

    def plot(self, ax: Axes | None = None) -> Figure:
        """:meth:`LimitCurves.plot` of :attr:`curves`."""
        if self.curves is None:
            raise InputError.rule("curves", "be computed to plot them", None)
        return self.curves.plot(ax)


def digital_analysis(
    scenario: Scenario,
    settings: DigitalSettings,
    *,
    loop: LinearLoop | None = None,
    curves: bool = True,
    sigmas: Sequence[float] = DEFAULT_SIGMAS,
    notes: Sequence[str] = (),
) -> DigitalAnalysis:
    """The linear digital study (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Gains, ``sigma``, frequencies, Chen's ``c``; its arm at ``q*`` unless ``loop`` is given.
    settings : DigitalSettings
    loop : LinearLoop, optional
        Default :meth:`LinearLoop.from_scenario` (the coupled arm at the reference offsets).
    curves : bool
        Also compute :func:`limit_curves` (about a second).
    sigmas : sequence of float
        Their grid.
    notes : sequence of str
        Lines carried into the result (what the caller chose and why).

    Returns
    -------
    DigitalAnalysis

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> a = digital_analysis(load_scenario(), DigitalSettings(), curves=False)
    >>> a.stable(), f"{a.limits['proposed'].value:.3g}", f"{a.sigma_min.value:.3g}"
    (False, '6.62e-06', '0.152')
    """
    scenario.check_digital(settings)
    loop = LinearLoop.from_scenario(scenario) if loop is None else loop
    proposed = internal_model_observer(loop)
    names = [o.name for o in loop.observers]
    radius, limits, depth = {}, {}, {}
    omega = np.array(proposed.internal_model.disturbance.frequencies)
    for controller in [*names, CT]:
        dl = DigitalLoop.from_settings(loop, settings, controller)
        radius[controller] = dl.spectral_radius
        limits[controller] = sample_period_limit(loop, settings, controller)
        if controller != CT:
            depth[controller] = dl.notch_depths(omega) if dl.stable else [None] * omega.size
    joints = (
        tuple(sample_period_limit(loop.joint(i), settings) for i in range(loop.n))
        if loop.n > 1
        else ()
    )
    response = loop.response(1j * omega, proposed.name)["e/tau_d"]
    continuous = np.linalg.svd(response, compute_uv=False)[:, 0]
    notches = tuple(
        Notch(float(w), float(continuous[k]), {o: _optional(depth[o][k]) for o in names})
        for k, w in enumerate(omega)
    )
    return DigitalAnalysis(
        scenario=scenario.name,
        settings=settings,
        observers=loop.observers,
        label=loop.label,
        spectral_radius=radius,
        limits=limits,
        joint_limits=joints,
        sigma_min=sigma_min(loop, settings),
        notches=notches,
        curves=limit_curves(loop, settings, sigmas) if curves else None,
        notes=tuple(notes),
    )


def _optional(x: float | None) -> float | None:
    return None if x is None else float(x)


def describe(observer: Observer) -> str:
    """An observer in a sentence: its label and its scalar parameters.

    Parameters
    ----------
    observer : Observer

    Returns
    -------
    str

    Examples
    --------
    >>> from imdob.observer import ChenObserver
    >>> describe(ChenObserver(1000.0))
    'Chen et al. [11], c = 1000'
    """
    scalars = [
        f"{key} = {value:g}"
        for key, value in observer.to_table().items()
        if isinstance(value, int | float) and not isinstance(value, bool)
    ]
    return ", ".join([observer.label, *scalars])
