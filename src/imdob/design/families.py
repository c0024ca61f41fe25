"""How each observer is searched: lines of candidates along one bandwidth.

Every observer's candidates lie on *lines*: a fixed shape and one bandwidth ``w`` [rad/s] on a
logarithmic axis (:class:`Line`). What the bandwidth is, per observer:

* ``proposed`` -- ``w = 1 / sigma``: with ``p_alpha``'s roots on the unit circle the filter's
  poles are at ``w`` times them (``1 - Q_chi = D(s) / prod(s - r_i / sigma)``, so ``sigma``
  and the roots' scale are one parameter). The shapes: the roots all at ``-1`` (the paper's
  default) or in the Butterworth pattern, and the zeta filter's bandwidth ``kappa w`` for
  ``kappa`` in :data:`ZETA_RATIOS`, by the per-joint gains ``mu_i = kappa m-bar_ii(q*)``
  (``M-bar^-1 K / sigma`` then has about ``kappa w`` on every joint: docs/theory.md,
  section 14);
* ``chen`` -- ``w = c / max_i m-bar_ii(q*)`` (``X = c`` lower-triangular ones, its rate
  ``X M-bar^-1``);
* an observer with a ``bandwidth`` parameter (the classical DOB's ``omega_q``, the ESO's
  ``omega_o``) -- that parameter, its order kept.

An observer none of these describe has no line; the search says so instead of tuning it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from imdob.loop.linear import default_configuration
from imdob.observer import ChenObserver, InternalModelObserver, Observer
from imdob.scenario.model import Scenario

#: Ratios of the zeta filter's bandwidth to the internal-model filter's.
ZETA_RATIOS = (4.0, 16.0, 64.0)
#: The lowest ``1 / sigma`` searched (``sigma < 1``).
LOWEST_SIGMA_INVERSE = 1.5
#: The highest bandwidth searched, times the sample rate [rad/s per Hz]: the internal-model
#: filter and Chen's observer are unstable well before it at one sample of delay; a low-pass
#: DOB or ESO beyond it is a one-step estimate.
TOP = 10.0


@dataclass(frozen=True)
class Line:
    """Candidates of one observer along one bandwidth.

    Attributes
    ----------
    observer : str
        The observer's name.
    shape : str
        What is fixed along the line, in words.
    low, high : float
        The bandwidth range [rad/s].
    build : callable
        ``build(w) -> Observer``.
    """

    observer: str
    shape: str
    low: float
    high: float
    build: Callable[[float], Observer]


def butterworth(nu: int) -> tuple[complex, ...]:
    """The ``nu`` roots of the Butterworth polynomial of unit radius, in conjugate pairs.

    Examples
    --------
    >>> [complex(round(r.real, 6), round(r.imag, 6)) for r in butterworth(3)]
    [(-0.5+0.866025j), (-1+0j), (-0.5-0.866025j)]
    """
    k = np.arange(1, nu + 1)
    roots = np.exp(1j * np.pi * (2 * k + nu - 1) / (2 * nu))
    return tuple(complex(r.real, 0.0) if abs(r.imag) < 1e-12 else complex(r) for r in roots)


def search_lines(scenario: Scenario, name: str, sample_period: float) -> list[Line]:
    """The lines of observer ``name`` for this scenario and sample period (module docstring).

    Parameters
    ----------
    scenario : Scenario
    name : str
        A registered observer.
    sample_period : float
        [s]; the lines end at ``TOP / sample_period``.

    Returns
    -------
    list of Line
        Empty for an observer without a bandwidth.
    """
    base = scenario.observer(name)
    m_bar = np.diag(scenario.arm("nominal").inertia(np.array(default_configuration(scenario))))
    top = TOP / sample_period
    if isinstance(base, InternalModelObserver):
        nu = base.internal_model.nu
        patterns = {"roots of p_alpha at -1": (-1.0 + 0j,) * nu, "Butterworth roots": None}
        lines = []
        for label, roots in patterns.items():
            roots = roots or butterworth(nu)
            for kappa in ZETA_RATIOS:
                mu = tuple(float(kappa * m) for m in m_bar)

                def build(w: float, roots=roots, mu=mu) -> Observer:
                    return base.replace(sigma=1.0 / w, alpha_poles=roots, mu=mu)

                shape = f"{label}, zeta bandwidth {kappa:g} x"
                lines.append(Line(name, shape, LOWEST_SIGMA_INVERSE, top, build))
        return lines
    if isinstance(base, ChenObserver):
        scale = float(m_bar.max())
        return [Line(name, "X = c lower-triangular ones", 0.5, top, lambda w: base.replace(
            c=w * scale))]  # fmt: skip
    parameter = getattr(base, "bandwidth", None)
    if isinstance(parameter, str):
        order = getattr(base, "order", None)
        shape = f"{parameter}, order {order}" if order is not None else parameter
        return [Line(name, shape, 0.5, top, lambda w: base.replace(**{parameter: w}))]
    return []
