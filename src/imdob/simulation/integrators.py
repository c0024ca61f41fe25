"""The integrators :func:`~imdob.simulation.simulate.simulate` offers, and its default budget.

:data:`INTEGRATORS` maps each ``method`` name to a function ``integrate(rhs, jacobian, y0, t,
rtol, atol, method) -> Integration`` that samples the solution on the grid ``t`` and says how
many leading samples hold a solution: all of them, or those before the integrator gave up (or
before ``rhs`` started returning NaN, which is how the simulator stops a run). SciPy is
imported when an integrator runs, so the command line can list the names at start-up.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from imdob._registry import Registry

#: Wall-time budget of one run [s]: 400 times the paper's slowest run (0.07 s).
DEFAULT_MAX_SECONDS = 30.0
#: Output intervals LSODA may spend at most this many steps on (far above any normal need).
_MAX_STEPS_PER_SAMPLE = 200_000

#: First step of the retry after LSODA took none, as a share of ``1 / ||df/dy (t0, y0)||``.
_FIRST_STEP_SHARE = 1e-2

Function = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Integration:
    """What an integrator returned.

    Attributes
    ----------
    Y : ndarray, shape (n_states, K)
        States on the grid; only the first ``rows`` columns hold a solution.
    rows : int
        Leading grid samples that hold a finite solution.
    stats : dict
        ``nsteps``, ``nfev``, ``njev``, ``nlu``, ``wall_seconds`` of the integrator call (and
        ``stiff_share`` for LSODA).
    failure : (float, str) or None
        Time reached and the integrator's message, if it gave up.
    """

    Y: np.ndarray
    rows: int
    stats: dict[str, Any]
    failure: tuple[float, str] | None


def lsoda(
    rhs: Function,
    jacobian: Function,
    y0: np.ndarray,
    t: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    method: str = "LSODA",
) -> Integration:
    """LSODA through :func:`scipy.integrate.odeint` over the grid ``t``.

    When LSODA gives up before its first step (its own first step is sized for the
    non-stiff Adams method, and a loop with modes far faster than that can fail every
    corrector iteration), it runs once more from a first step of
    ``1e-2 / ||df/dy (t0, y0)||_inf``, within the fastest mode's time scale.

    When LSODA gives up at output ``k``, odeint has written rows ``0..k-1``, the state it
    reached into row ``k`` and nothing after: ``tcur`` of each call tells which outputs were
    reached.

    Parameters
    ----------
    rhs, jacobian : callable
        ``f(t, y)`` and ``df/dy(t, y)``.
    y0 : ndarray
        Initial state.
    t : ndarray
        Output grid, increasing, ``t[0]`` the initial time.
    rtol : float
    atol : ndarray
        Per state.
    method : str
        ``"LSODA"`` (for the common signature of :data:`INTEGRATORS`).

    Returns
    -------
    Integration
    """
    from scipy.integrate import ODEintWarning, odeint

    start = time.perf_counter()
    first_step = 0.0  # LSODA's own choice
    while True:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ODEintWarning)  # its message is in info
            Y, info = odeint(
                rhs,
                y0,
                t,
                Dfun=jacobian,
                tfirst=True,
                rtol=rtol,
                atol=atol,
                full_output=True,
                mxstep=_MAX_STEPS_PER_SAMPLE,
                h0=first_step,
            )
        if first_step or t.size < 2 or info["nst"][0] > 0 or info["tcur"][0] >= t[1]:
            break
        # no step taken: LSODA's first (non-stiff) step was too large for a loop this fast
        scale = float(np.max(np.sum(np.abs(jacobian(float(t[0]), y0)), axis=1)))
        if not 0 < scale < math.inf:
            break
        first_step = _FIRST_STEP_SHARE / scale
    seconds = time.perf_counter() - start
    reached = info["tcur"] >= t[1:]
    calls = t.size - 1 if reached.all() else int(np.argmin(reached)) + 1
    last = calls - 1  # the statistics of the last call made
    failure = None if reached.all() else (float(info["tcur"][last]), str(info["message"]))
    njev = int(info["nje"][last])
    stats = {
        "nsteps": int(info["nst"][last]),
        "nfev": int(info["nfe"][last]),
        "njev": njev,
        "nlu": njev,
        "wall_seconds": seconds,
        "stiff_share": float(np.mean(info["mused"][:calls] == 2)),
    }
    return Integration(Y.T, finite_columns(Y.T, calls if failure else t.size), stats, failure)


def solve_ivp_method(
    rhs: Function,
    jacobian: Function,
    y0: np.ndarray,
    t: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    method: str = "Radau",
) -> Integration:
    """Radau or BDF of :func:`scipy.integrate.solve_ivp`, stepped here and sampled on ``t`` by
    the dense output of the steps taken.

    Stepping (what :func:`~scipy.integrate.solve_ivp` does inside) stops at the first step
    that is not finite, or that fails because ``rhs`` turned NaN (SciPy's LU refuses NaN).

    Parameters
    ----------
    rhs, jacobian, y0, t, rtol, atol
        As for :func:`lsoda`.
    method : {"Radau", "BDF"}

    Returns
    -------
    Integration
    """
    from scipy.integrate import BDF, OdeSolution, Radau

    start = time.perf_counter()
    stepper = {"Radau": Radau, "BDF": BDF}[method]
    solver = stepper(rhs, float(t[0]), y0, float(t[-1]), rtol=rtol, atol=atol, jac=jacobian)
    times, pieces, failure = [float(t[0])], [], None
    while solver.status == "running":
        try:
            message = solver.step()
        except ValueError:  # SciPy's LU refuses NaN: the run was stopped, or a genuine error
            if np.all(np.isfinite(rhs(solver.t, solver.y))):
                raise
            break
        if solver.status == "failed":
            failure = (float(solver.t), str(message))
            break
        if not np.all(np.isfinite(solver.y)):
            break
        times.append(float(solver.t))
        pieces.append(solver.dense_output())
    seconds = time.perf_counter() - start
    rows = samples_until(t, times[-1])
    Y = np.full((y0.size, t.size), np.nan)
    Y[:, :rows] = OdeSolution(times, pieces)(t[:rows]) if pieces else y0[:, None]
    stats = {
        "nsteps": len(times) - 1,
        "nfev": int(solver.nfev),
        "njev": int(solver.njev),
        "nlu": int(solver.nlu),
        "wall_seconds": seconds,
    }
    return Integration(Y, rows, stats, failure)


def samples_until(t: np.ndarray, when: float) -> int:
    """The number of samples of the increasing grid ``t`` at or before ``when``."""
    return int(np.searchsorted(t, when, side="right"))


def finite_columns(Y: np.ndarray, columns: int) -> int:
    """The number of leading columns of ``Y[:, :columns]`` whose entries are all finite."""
    bad = ~np.all(np.isfinite(Y[:, :columns]), axis=0)
    return int(np.argmax(bad)) if bad.any() else columns


#: Integrators of :func:`~imdob.simulation.simulate.simulate` (``--method``).
INTEGRATORS: Registry[Callable[..., Integration]] = Registry(
    "method",
    {"LSODA": lsoda, "Radau": solve_ivp_method, "BDF": solve_ivp_method},
    {
        "LSODA": "ODEPACK through odeint, Adams or BDF as the loop needs; the default",
        "Radau": "SciPy's Radau IIA, as in solve_ivp, for cross-checks",
        "BDF": "SciPy's BDF, as in solve_ivp, for cross-checks",
    },
)
