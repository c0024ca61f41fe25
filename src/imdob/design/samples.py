"""The uncertainty a design must cover, and the torque the model leaves out along the reference.

Samples (``[design]``, :class:`~imdob.scenario.design.DesignRequirements`): ``configurations``
points of the reference ``qd(t)`` at evenly spaced times over the horizon; at each, the model
inertia ``M-bar(q)`` and the actual one at the geodesic scales ``0``, ``s / 2`` and ``s``
(``M_s = M-bar^(1/2) (M-bar^(-1/2) M M-bar^(-1/2))^s M-bar^(1/2)``; ``s = 1`` is the scenario's
actual arm, ``0`` the exact model), and for a URDF arm with payloads that have a
``mass_range``, each payload at its lowest, nominal and highest mass (the inertia is affine in
the mass: :class:`~imdob.robust.sets.ConfigurationSpace`). A finite sample set: the design is
checked at these points, not for every configuration.

The residual ``r(t) = (M(qd) - M-bar(qd)) qd'' + N(qd, qd') - N-bar(qd, qd')`` is what computed
torque leaves to the observer besides ``tau_d`` when the arm tracks exactly. Along a sinusoidal
reference it is a sum of sinusoids at integer combinations of the reference frequencies; its
phasors at the combinations of order <= 3 (and 0) are fitted by least squares over the horizon
(:func:`residual_phasors`; the fit's relative rms residual is kept and reported).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from imdob.robust.sets import configuration_space, geodesic
from imdob.scenario.design import DesignRequirements
from imdob.scenario.model import Scenario, signals_at

#: Points of the reference used for the residual fit.
FIT_POINTS = 2000
#: Largest order ``sum |k_i|`` of the frequency combinations in the residual fit.
FIT_ORDER = 3
#: The most frequencies in the residual fit.
MAX_FIT_FREQUENCIES = 120


@dataclass(frozen=True)
class Phasors:
    """Steady sinusoids ``sum_k Re(P[k] e^{j w_k t})`` per joint.

    Attributes
    ----------
    omega : ndarray, shape (K,)
        Frequencies [rad/s], ``>= 0``.
    P : ndarray, shape (K, n), complex
        Phasors [N m].
    fit_error : float
        Relative rms of what the phasors leave out of the signal they were fitted to (0 for
        exact phasors).
    """

    omega: np.ndarray
    P: np.ndarray
    fit_error: float = 0.0


@dataclass(frozen=True)
class DesignSamples:
    """The inertia pairs of the uncertainty set and the torques to reject.

    Attributes
    ----------
    M, M_bar : ndarray, shape (K, n, n)
        Actual and model inertia at each sample.
    labels : tuple of str
        What each sample is (configuration index, scale, payload mass).
    disturbance : Phasors
        The scenario's ``tau_d`` at its own frequencies.
    residual : Phasors
        The model's residual along the reference (module docstring).
    """

    M: np.ndarray
    M_bar: np.ndarray
    labels: tuple[str, ...]
    disturbance: Phasors
    residual: Phasors

    @property
    def count(self) -> int:
        """Number of samples."""
        return int(self.M.shape[0])


def design_samples(scenario: Scenario, requirements: DesignRequirements) -> DesignSamples:
    """The samples of the module docstring.

    Parameters
    ----------
    scenario : Scenario
    requirements : DesignRequirements

    Returns
    -------
    DesignSamples
    """
    times = np.linspace(0.0, scenario.t_final, requirements.configurations, endpoint=False)
    configurations = signals_at(scenario.reference, times).T
    s = requirements.inertia_scale
    scales = sorted({0.0, s / 2, s})
    M_list, Mb_list, labels = [], [], []
    if scenario.robot is None:
        actual, nominal = scenario.arm("actual"), scenario.arm("nominal")
        points = [
            (t, actual.inertia(q), nominal.inertia(q), "")
            for t, q in zip(times, configurations, strict=True)
        ]
    else:
        space = configuration_space(scenario)
        n = scenario.n
        mass_axes = [
            sorted({float(lo), mass, float(hi)})
            for lo, hi, mass in zip(space.low[n:], space.high[n:], space.masses, strict=True)
        ]
        points = []
        for t, q in zip(times, configurations, strict=True):
            for masses in itertools.product(*mass_axes):
                x = np.concatenate([q, np.asarray(masses, dtype=float)])
                M, Mb = space.inertias(x)
                note = ", ".join(f"payload {m:g} kg" for m in masses)
                points.append((t, M, Mb, note))
    for t, M, Mb, note in points:
        for scale in scales:
            M_list.append(geodesic(Mb, M, scale) if scale != 1.0 else M)
            Mb_list.append(Mb)
            where = ", ".join(x for x in (f"inertia scale {scale:g}", note) if x)
            labels.append(f"qd({t:.3g} s), {where}")
    return DesignSamples(
        np.array(M_list),
        np.array(Mb_list),
        tuple(labels),
        disturbance_phasors(scenario),
        residual_phasors(scenario),
    )


def disturbance_phasors(scenario: Scenario) -> Phasors:
    """``tau_d`` of the scenario as exact phasors (``a sin(w t + phi) = Re(a e^{j(phi - pi/2)}
    e^{j w t})``, the offset at ``w = 0``)."""
    n = scenario.n
    table: dict[float, np.ndarray] = {0.0: np.zeros(n, dtype=complex)}
    for j, signal in enumerate(scenario.disturbance):
        table[0.0][j] += signal.offset
        for part in signal.sinusoids:
            row = table.setdefault(float(part.frequency), np.zeros(n, dtype=complex))
            row[j] += part.amplitude * np.exp(1j * (part.phase - np.pi / 2))
    omega = np.array(sorted(table))
    return Phasors(omega, np.array([table[w] for w in omega]))


def residual_phasors(scenario: Scenario) -> Phasors:
    """The residual ``r(t)`` along the reference fitted by phasors (module docstring)."""
    actual, nominal = scenario.arm("actual"), scenario.arm("nominal")
    t = np.linspace(0.0, scenario.t_final, FIT_POINTS)
    qd, dqd, ddqd = (signals_at(scenario.reference, t, k).T for k in range(3))
    r = np.array(
        [
            (actual.inertia(q) - nominal.inertia(q)) @ a + actual.bias(q, v) - nominal.bias(q, v)
            for q, v, a in zip(qd, dqd, ddqd, strict=True)
        ]
    )
    omega = _combinations(scenario)
    columns = [np.ones_like(t)]
    for w in omega[1:]:
        columns += [np.cos(w * t), np.sin(w * t)]
    basis = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(basis, r, rcond=None)
    left = r - basis @ coef
    scale = float(np.sqrt(np.mean(r**2)))
    fit_error = float(np.sqrt(np.mean(left**2)) / scale) if scale > 0 else 0.0
    P = [coef[0].astype(complex)]
    for i in range(1, len(omega)):
        c, s = coef[2 * i - 1], coef[2 * i]
        P.append(c - 1j * s)  # c cos + s sin = Re((c - j s) e^{j w t})
    return Phasors(omega, np.array(P), fit_error)


def _combinations(scenario: Scenario) -> np.ndarray:
    """0 and the positive ``|sum k_i w_i|`` with ``sum |k_i| <= FIT_ORDER`` over the reference's
    distinct frequencies (at most :data:`MAX_FIT_FREQUENCIES`, lowest order first)."""
    base = sorted({float(p.frequency) for s in scenario.reference for p in s.sinusoids} - {0.0})
    found: list[float] = [0.0]
    for order in range(1, FIT_ORDER + 1):
        for ks in itertools.product(range(-order, order + 1), repeat=len(base)):
            if sum(abs(k) for k in ks) != order:
                continue
            w = abs(sum(k * b for k, b in zip(ks, base, strict=True)))
            if w > 0 and all(abs(w - f) > 1e-9 * max(1.0, w) for f in found):
                found.append(w)
        if len(found) >= MAX_FIT_FREQUENCIES:
            break
    return np.array(sorted(found[:MAX_FIT_FREQUENCIES]))
