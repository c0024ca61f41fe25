"""The digital controllers: computed torque, and every registered observer's discrete law.

At ``t_k = k Ts`` the controller reads ``q_k`` and ``q'_k`` (as measured), the reference at
``t_k``, and computes the torque ``tau_k``; the torque acting on the arm over ``[t_k, t_k+1)``
is ``u_k = sat(tau_k)`` (``delay = 0``) or ``sat(tau_k-1)`` (``delay = 1``, the hold starting
at zero torque). With ``v = qd'' + kp (qd - q) + kd (qd' - q')`` and ``M-bar = M-bar(q_k)``
(:meth:`~imdob.observer.base.DigitalContext.outer`):

* ``ct`` -- computed torque (4): ``tau = M-bar v + N-bar``; no state. It is not an observer but
  the baseline every study keeps (:func:`computed_torque`).
* every observer of :data:`imdob.observer.OBSERVERS` -- ``tau = tau_r - d-hat`` with the
  observer's own difference equations, :meth:`~imdob.observer.base.Observer.digital_law` of
  the plug-in (:class:`~imdob.observer.base.DigitalContext`: model, method, sample period,
  gains, references, saturation). The built-in ones:

  - ``proposed`` (:mod:`imdob.observer.internal_model`): the ``zeta`` filter as a matrix
    low-pass of the measured ``q'`` and per joint the internal-model controller ``C(s) = 1 /
    (1 - Q_chi)`` discretized as one block (``zoh`` keeps its poles exactly at ``exp(+-j w_k
    Ts)``: the sampled loop still has the internal model), updated in the conditioning
    (Hanus) form with the commanded ``sat(tau)``. What each method costs: ``zoh`` holds ``q'``
    over the sample, so on a ramp of ``q'`` the zeta filter's acceleration estimate is off by
    the factor ``s / (1 - e^-s)``, about ``1 + s / 2`` (``s = Ts mu / (sigma m-bar)``, up to
    1.4 at the stability limit); Tustin's and Euler's estimates are exact there, while only
    zoh keeps the internal model exactly (Tustin warps it to ``(2 / Ts) atan(w Ts / 2)``,
    Euler moves it off the unit circle).
  - ``chen`` (:mod:`imdob.observer.chen`): ``z`` as a matrix low-pass with ``S = Ts X
    M-bar(q_k)^-1`` fed with the saturated torque; with ``tustin`` the low-pass has a direct
    feedthrough and ``tau_k`` solves ``tau = a + D sat(tau)``.

:func:`digital_law` gives these laws for any arm model (:class:`~imdob.plant.base.Manipulator`)
on ``(n,)`` arrays. The sampled-data simulation runs it for every arm; for the paper's 2-link
arm some controllers also have the same equations written on floats, registered per (arm,
controller) in :mod:`imdob.digital.simulate`, which agree with these to round-off (tested).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from imdob.digital.methods import DISCRETIZATIONS
from imdob.errors import InputError
from imdob.observer import OBSERVERS, Observer
from imdob.observer.base import DigitalContext, Law, Vector
from imdob.observer.saturation import saturation

if TYPE_CHECKING:  # pragma: no cover
    from imdob.plant.base import Manipulator
    from imdob.scenario.digital import DigitalSettings
    from imdob.scenario.model import Scenario

#: Computed torque alone: the outer loop without an observer, the baseline of every study.
CT = "ct"
#: A digital controller: ``"ct"``, a registered observer's name, or an observer instance.
Controller = str | Observer


def controller_names() -> tuple[str, ...]:
    """The controllers a digital study can implement: every registered observer, then ``ct``.

    Read from :data:`imdob.observer.OBSERVERS` at call time, so an observer registered later
    is included.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> controller_names()[:2], controller_names()[-1]
    (('proposed', 'chen'), 'ct')
    """
    return (*OBSERVERS.names, CT)


def check_controller(controller: object, parameter: str = "controller") -> Controller:
    """``controller`` if it is ``"ct"``, a registered observer's name or an instance of a
    registered observer class; else a one-line :class:`InputError` naming ``parameter``.

    Parameters
    ----------
    controller : object
    parameter : str
        Named in the error message (``--simulate``, ``controller``).

    Returns
    -------
    str or Observer

    Examples
    --------
    >>> check_controller("ct")
    'ct'
    >>> check_controller("pid", "--simulate")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: --simulate must be one of 'proposed', 'chen', ..., 'ct', got 'pid'
    """
    if isinstance(controller, str):
        names = controller_names()
        if controller not in names:
            raise InputError.rule(parameter, f"be one of {', '.join(map(repr, names))}", controller)
        return controller
    return OBSERVERS.check_instance(controller, parameter)


def controller_name(controller: Controller) -> str:
    """The name of a checked controller: ``"ct"`` or the observer's :attr:`~Observer.name`."""
    return controller if isinstance(controller, str) else controller.name


def digital_context(
    scenario: Scenario,
    settings: DigitalSettings,
    references: np.ndarray,
    model: Manipulator | None = None,
) -> DigitalContext:
    """What a discrete law reads: the model, the sampling, the gains and the references.

    Parameters
    ----------
    scenario : Scenario
        Gains ``kp``, ``kd``; its nominal arm is the default model.
    settings : DigitalSettings
        Sample period, method, torque limits.
    references : ndarray, shape (3, n, K)
        ``qd``, ``qd'``, ``qd''`` at the samples.
    model : Manipulator, optional
        The controller's model (default the scenario's nominal arm).

    Returns
    -------
    DigitalContext
    """
    return DigitalContext(
        model=scenario.arm("nominal") if model is None else model,
        method=DISCRETIZATIONS[settings.method],
        sample_period=settings.sample_period,
        kp=scenario.kp,
        kd=scenario.kd,
        references=np.ascontiguousarray(np.moveaxis(references, 2, 0)),  # (K, 3, n)
        saturate=saturation(settings.torque_limits),
        torque_limits=settings.torque_limits,
    )


def computed_torque(context: DigitalContext) -> Law:
    """Computed torque (4) at the samples: ``tau = M-bar(q_k) v_k + N-bar(q_k, q'_k)``.

    Parameters
    ----------
    context : DigitalContext

    Returns
    -------
    callable
        ``law(k, q, q') -> (tau, sat(tau))`` on ``(n,)`` arrays.
    """
    bias, sat = context.model.bias, context.saturate

    def law(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
        q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
        M, v = context.outer(k, q, w)
        tau = M @ v + bias(q, w)
        return tau, np.asarray(sat(tau), dtype=float)

    return law


def resolve_observer(scenario: Scenario, controller: Controller) -> Observer | None:
    """The observer of a controller: the scenario's instance of that name, the instance itself,
    or ``None`` for ``ct``.

    Parameters
    ----------
    scenario : Scenario
    controller : str or Observer
        Checked by :func:`check_controller`.

    Returns
    -------
    Observer or None
    """
    controller = check_controller(controller)
    if isinstance(controller, Observer):
        return controller
    return None if controller == CT else scenario.observer(controller)


def digital_law(
    scenario: Scenario,
    settings: DigitalSettings,
    controller: Controller,
    references: np.ndarray,
    model: Manipulator | None = None,
) -> Law:
    """The controller's difference equations (module docstring) for any arm model.

    Parameters
    ----------
    scenario : Scenario
        Gains and the observers' parameters (:attr:`Scenario.observers`).
    settings : DigitalSettings
        Sample period, method, torque limits.
    controller : str or Observer
        ``"ct"``, a registered observer's name (the scenario's instance) or an observer
        instance (:func:`check_controller`).
    references : ndarray, shape (3, n, K)
        ``qd``, ``qd'``, ``qd''`` at the samples.
    model : Manipulator, optional
        The controller's model (default the scenario's nominal arm).

    Returns
    -------
    callable
        ``law(k, q, q') -> (tau, sat(tau))``, ``(n,)`` arrays; it keeps the controller's
        state, so call it once per sample, ``k = 0, 1, ...``.

    Examples
    --------
    >>> from imdob.scenario.digital import DigitalSettings
    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> refs = np.zeros((3, 2, 1))
    >>> law = digital_law(paper, DigitalSettings(), "ct", refs)
    >>> tau, u = law(0, np.zeros(2), np.zeros(2))
    >>> bool(np.allclose(tau, paper.arm("nominal").gravity(np.zeros(2))))
    True
    """
    observer = resolve_observer(scenario, controller)
    context = digital_context(scenario, settings, references, model)
    return computed_torque(context) if observer is None else observer.digital_law(context)
