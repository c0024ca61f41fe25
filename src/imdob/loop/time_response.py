"""The linearised loop simulated over the scenario's horizon: a linear prediction of Figs. 6-7.

The interconnection of :func:`imdob.loop.blocks.closed_loop_system` (fixed ``M(q*)``,
``M-bar(q*)``) is driven by the reference and by the *lumped* disturbance the linear model
leaves out of the plant, evaluated along the reference:

* ``tau_d - N(qd, qd')`` for an observer whose law cancels ``N-bar`` (the paper's);
* ``tau_d - N(qd, qd') + N-bar(qd, qd')`` for one that feeds ``N-bar`` forward (Chen's:
  :attr:`ErrorForm.uses_bias <imdob.observer.base.ErrorForm>` of its nonlinear law);

from the scenario's initial state, the observer at rest (``d-hat(0) = 0``: its state
:func:`~imdob.loop.poles.rest_state` at ``q'(0)``; ``zeta(0) = q'(0)``, ``eta(0) = 0`` for the
paper's, ``z(0) = -X q'(0)`` for Chen's).
The nominal response ``q-bar`` is computed torque on the nominal linear plant,
``e'' + kd e' + kp e = 0``. Metrics follow ``imdob simulate`` (docs/theory.md, section 12): rms
over the whole
grid, max over the second half. What the linear model cannot show: the variation of ``M(q)``
along the path and ``N(q) - N(qd)``. The grid and horizon follow the rule of every time
integration (:func:`imdob.scenario.resolution.check_resolution`, as ``imdob simulate``): a
grid too coarse for the signals or the outer loop's modes, or a horizon of too many periods of
the observer's own frequencies, is refused before any work.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from scipy.linalg import expm

from imdob._display import Display, Displayed, data_frame, per_joint
from imdob.loop import figures
from imdob.loop.blocks import closed_loop_system
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import rest_state
from imdob.scenario.resolution import check_resolution

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from imdob.observer import Observer
    from imdob.scenario.model import Scenario


@dataclass(frozen=True, eq=False, repr=False)
class LinearTimeResponse(Displayed):
    """Tracking error of the linear loop on the scenario's sample grid.

    ``observer`` is the observer's name, ``parameters`` its table
    (:meth:`~imdob.observer.base.Observer.to_table`). ``e`` and ``e_nominal`` have shape ``(n,
    samples)``; ``q - q-bar = e_nominal - e``.
    """

    observer: str
    parameters: dict[str, Any]
    t: np.ndarray
    e: np.ndarray
    e_nominal: np.ndarray
    wall_seconds: float

    @property
    def rms_error(self) -> np.ndarray:
        """Per joint, rms of ``qd - q`` over the whole horizon [rad]."""
        return np.sqrt(np.mean(self.e**2, axis=1))

    @property
    def ss_max_error(self) -> np.ndarray:
        """Per joint, ``max |qd - q|`` over the second half of the horizon [rad]."""
        late = self.t >= self.t[-1] / 2
        return np.max(np.abs(self.e[:, late]), axis=1)

    @property
    def rms_diff_nominal(self) -> np.ndarray:
        """Per joint, rms of ``q - q-bar`` over the whole horizon [rad] (Fig. 6)."""
        return np.sqrt(np.mean((self.e_nominal - self.e) ** 2, axis=1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready metrics (no trajectories).

        Returns
        -------
        dict
        """
        return {
            "observer": self.observer,
            "parameters": dict(self.parameters),
            "samples": int(self.t.size),
            "t_final": float(self.t[-1]),
            "rms_error": self.rms_error.tolist(),
            "ss_max_error": self.ss_max_error.tolist(),
            "rms_diff_nominal": self.rms_diff_nominal.tolist(),
            "wall_seconds": self.wall_seconds,
        }

    def to_pandas(self) -> pd.DataFrame:
        """The errors as a :class:`pandas.DataFrame`: index ``t`` [s], columns ``e1``, ... and
        ``e_nominal1``, ...
        """
        columns = per_joint({"e": self.e, "e_nominal": self.e_nominal})
        return data_frame(columns, self.t, "t [s]")

    def _display(self) -> Display:
        return f"linear time response, {self.observer}", [
            ("ss max |e| [rad]", tuple(self.ss_max_error)),
            ("rms e [rad]", tuple(self.rms_error)),
            ("samples", self.t.size),
        ]

    def plot(self, *others: LinearTimeResponse, ax: Sequence[Axes] | None = None) -> Figure:
        """``e(t)`` and ``max |e|`` against time: :func:`imdob.loop.figures.time_error`.

        Parameters
        ----------
        *others : LinearTimeResponse
            More runs on the same axes (e.g. Chen's: a linear Fig. 7).
        ax : pair of matplotlib.axes.Axes, optional
            Draw here (linear axis, log axis); default a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return figures.time_error(self, *others, ax=ax)


def linear_time_response(
    scenario: Scenario, observer: str | Observer = "proposed", *, loop: LinearLoop | None = None
) -> LinearTimeResponse:
    """Simulate the linearised closed loop over the scenario's grid (see module docstring).

    Parameters
    ----------
    scenario : Scenario
        Reference, disturbance, initial state, grid and the arm models.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    loop : LinearLoop, optional
        The coupled loop (default :meth:`LinearLoop.from_scenario` at the default ``q*``).

    Returns
    -------
    LinearTimeResponse

    Raises
    ------
    InputError
        A grid or horizon the run cannot resolve
        (:func:`~imdob.scenario.resolution.check_resolution`).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> r = linear_time_response(load_scenario(), "chen")
    >>> bool(4e-4 < r.ss_max_error.max() < 7e-4)     # Fig. 7: about 5e-4 rad for Chen
    True
    """
    start = time.perf_counter()
    loop = LinearLoop.from_scenario(scenario) if loop is None else loop
    obs = loop.observer(observer)
    check_resolution(scenario, obs)
    t = scenario.time_grid
    ref = scenario.reference
    qd, dqd, ddqd = (np.array([r.derivative(t, k) for r in ref]) for k in (0, 1, 2))
    lumped = np.array([d.derivative(t) for d in scenario.disturbance])
    actual = scenario.arm("actual")
    nominal = scenario.arm("nominal")
    feeds_bias = obs.error_form(loop.n, loop.kp, loop.kd).uses_bias
    for k in range(t.size):
        lumped[:, k] -= actual.bias(qd[:, k], dqd[:, k])
        if feeds_bias:
            lumped[:, k] += nominal.bias(qd[:, k], dqd[:, k])
    sys = closed_loop_system(loop, obs)
    x0 = np.zeros(sys.nstates)
    for i in range(loop.n):
        x0[sys.state_labels.index(f"plant_q[{i}]")] = scenario.q0[i]
        x0[sys.state_labels.index(f"plant_dq[{i}]")] = scenario.dq0[i]
    system = obs.linear_system(loop)
    rest = rest_state(system) @ np.asarray(scenario.dq0, dtype=float)  # d-hat(0) = 0
    for name, value in zip(system.state_names, rest, strict=True):
        x0[sys.state_labels.index(f"observer_{name}")] = value
    u = np.vstack([qd, dqd, ddqd, lumped])
    e = control.forced_response(sys, t, u, X0=x0).outputs[: loop.n]
    A = np.array([[0.0, 1.0], [-scenario.kp, -scenario.kd]])
    e0 = np.stack([qd[:, 0] - np.asarray(scenario.q0), dqd[:, 0] - np.asarray(scenario.dq0)])
    dt = t[1] - t[0]
    step = expm(A * dt)
    states = np.empty((t.size, 2, loop.n))
    states[0] = e0
    for k in range(1, t.size):  # uniform grid: powers of one step
        states[k] = step @ states[k - 1]
    return LinearTimeResponse(
        obs.name, obs.to_table(), t, e, states[:, 0, :].T, time.perf_counter() - start
    )


__all__ = ["LinearTimeResponse", "linear_time_response"]
