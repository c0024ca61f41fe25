"""Torque saturation in the digital laws: ``sat(tau)`` and the solution of
``tau = a + D sat(tau)``."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from imdob.observer.base import Vector


def solve_saturated(
    a: Sequence[float], D: np.ndarray, limits: Sequence[float] | None
) -> np.ndarray:
    """The torque with ``tau = a + D sat(tau)``, ``sat`` clipping joint ``i`` to ``+-limits[i]``.

    Without limits (or when the solution is inside them) ``tau = (I - D)^-1 a``; otherwise the
    joints held at a limit are found by trying every pattern (free, upper, lower) per joint.

    Parameters
    ----------
    a : sequence of float
        ``(n,)``.
    D : ndarray, shape (n, n)
        The feedthrough, with ``I - D`` invertible.
    limits : sequence of float or None
        ``(n,)``, each ``> 0``.

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> D = np.array([[0.2, 0.1], [0.0, 0.3]])
    >>> solve_saturated([1.0, 10.0], D, [5.0, 5.0])
    array([ 1.875, 11.5  ])
    """
    a = np.asarray(a, dtype=float)
    n = a.size
    free = np.linalg.solve(np.eye(n) - D, a)
    if limits is None or np.all(np.abs(free) <= limits):
        return free
    lim = np.asarray(limits, dtype=float)
    for pattern in itertools.product((0.0, 1.0, -1.0), repeat=n):
        held = np.array(pattern) != 0
        sat = np.array(pattern) * lim
        tau = np.empty(n)
        f = ~held
        # free joints: tau_f = a_f + D_ff tau_f + D_fh sat_h; held joints: explicit
        rhs = a[f] + D[np.ix_(f, held)] @ sat[held]
        tau[f] = np.linalg.solve(np.eye(int(f.sum())) - D[np.ix_(f, f)], rhs)
        tau[held] = a[held] + D[np.ix_(held, f)] @ tau[f] + D[np.ix_(held, held)] @ sat[held]
        inside = np.all(np.abs(tau[f]) <= lim[f])
        beyond = np.all(tau[held] * sat[held] >= lim[held] ** 2)
        if inside and beyond:
            return tau
    raise ArithmeticError("tau = a + D sat(tau) has no solution for these limits")


def saturation(limits: Sequence[float] | None) -> Callable[[Vector], Vector]:
    """``sat(tau)``: joint ``i`` clipped to ``+-limits[i]`` (the identity without limits).

    Parameters
    ----------
    limits : sequence of float or None
        ``(n,)``, each ``> 0``.

    Returns
    -------
    callable
        ``sat(tau) -> tuple of float`` (``tau`` itself without limits).

    Examples
    --------
    >>> saturation([1.0, 2.0])((3.0, -3.0))
    (1.0, -2.0)
    """
    if limits is None:
        return lambda tau: tau
    highs = tuple(float(b) for b in limits)
    lows = tuple(-b for b in highs)

    def sat(tau: Vector) -> Vector:
        return tuple(map(min, highs, map(max, lows, tau)))

    return sat
