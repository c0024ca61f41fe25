"""One candidate judged in milliseconds: the hard constraints and the linear prediction.

For each sample of :class:`~imdob.design.samples.DesignSamples` (a pair ``M``, ``M-bar``) the
loop is linearised there (:class:`~imdob.loop.linear.LinearLoop`) and

* the sampled loop at the requirements' rate, discretization, delay and velocity source
  (:class:`~imdob.digital.linear.DigitalLoop`) gives its spectral radius ``rho`` (hard
  constraint: ``1 - rho >= radius_margin (1 - rho_ct)`` with ``rho_ct`` computed torque's at
  the same sample, :class:`~imdob.scenario.design.DesignRequirements`);
* the continuous coupled loop gives its largest pole real part (hard constraint: ``< 0``);
* the sampled loop's response ``H(w) = e / tau_d`` gives the predicted steady-state error
  ``sum_k |H(w_k) P_k|`` per joint (the phasors ``P_k`` of the scenario's disturbance, its
  frequencies moved by each mismatch in ``{-m, 0, +m}``, plus those of the model's residual
  along the reference): a bound on ``max |qd - q|`` of the linearised loop, the objective.

The candidate's numbers are the worst over the samples (and the mismatches). Measured on the
paper arm (2 joints, ``nu = 7``, 15 samples): about 30 ms a candidate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from imdob.design.samples import DesignSamples, Phasors
from imdob.digital.linear import DigitalLoop
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import closed_loop_poles
from imdob.observer import Observer
from imdob.scenario.design import DesignRequirements

#: The constraints, in the order they are checked.
CONSTRAINTS = {
    "spectral radius": "1 - rho >= radius_margin (1 - rho of computed torque) at every sample",
    "continuous stability": "the continuous coupled loop's poles in Re < 0 at every sample",
    "torque limits": "the commanded torque within the torque limits in the sampled-data run",
}


@dataclass(frozen=True)
class Evaluation:
    """One candidate's constraint values and predicted error (module docstring).

    Attributes
    ----------
    bandwidth : float
        The line coordinate [rad/s].
    observer : Observer or None
        ``None`` for computed torque alone.
    radius : float
        Largest spectral radius over the samples.
    headroom : float
        Smallest ``(1 - rho) / (1 - rho_ct)`` over the samples (computed torque's radius at
        the same sample; 1 for computed torque itself).
    max_real : float
        Largest pole real part of the continuous loop over the samples [1/s].
    predicted_error : float
        Worst predicted steady-state error [rad] (``inf`` when a sample is unstable).
    worst_sample : int
        The sample with the largest ``radius``.
    """

    bandwidth: float
    observer: Observer | None
    radius: float
    headroom: float
    max_real: float
    predicted_error: float
    worst_sample: int

    def violated(self, margin: float) -> str | None:
        """The first constraint of :data:`CONSTRAINTS` this candidate breaks (``None``: none;
        the torque limits are checked by the sampled-data runs)."""
        if not self.headroom >= margin:
            return "spectral radius"
        if not self.max_real < 0:
            return "continuous stability"
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (infinite values as ``None``)."""
        return {
            "bandwidth": self.bandwidth,
            "parameters": None if self.observer is None else self.observer.to_table(),
            "radius": _finite(self.radius),
            "headroom": _finite(self.headroom),
            "max_real": _finite(self.max_real),
            "predicted_error": _finite(self.predicted_error),
            "worst_sample": self.worst_sample,
        }


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def evaluate(
    observer: Observer | None,
    bandwidth: float,
    samples: DesignSamples,
    requirements: DesignRequirements,
    kp: float,
    kd: float,
    ct_radius: np.ndarray | None = None,
) -> Evaluation:
    """Judge one candidate (module docstring); ``observer=None`` is computed torque alone.

    Parameters
    ----------
    observer : Observer or None
    bandwidth : float
        Its line coordinate, recorded.
    samples : DesignSamples
    requirements : DesignRequirements
    kp, kd : float
        The outer loop's gains.
    ct_radius : ndarray, optional
        Computed torque's spectral radius at each sample (:func:`ct_radii`), for ``headroom``.

    Returns
    -------
    Evaluation
    """
    d = requirements.digital
    observers = () if observer is None else (observer,)
    controller: Any = "ct" if observer is None else observer
    radius, headroom, max_real, error, worst = 0.0, math.inf, -math.inf, 0.0, 0
    for k in range(samples.count):
        loop = LinearLoop(samples.M[k], samples.M_bar[k], kp, kd, observers)
        dl = DigitalLoop(loop, d.sample_period, controller, d.method, d.delay, d.velocity,
                         d.velocity_cutoff)  # fmt: skip
        rho = dl.spectral_radius
        if rho > radius:
            radius, worst = rho, k
        if ct_radius is not None:
            headroom = min(headroom, (1.0 - rho) / (1.0 - ct_radius[k]))
        if observer is not None:
            max_real = max(max_real, closed_loop_poles(loop, observer).max_real)
        if rho >= 1.0:
            error = math.inf
            continue
        error = max(error, predicted_error(dl, samples, requirements.mismatch_band))
    headroom = 1.0 if ct_radius is None else headroom
    return Evaluation(bandwidth, observer, radius, headroom, max_real, error, worst)


def ct_radii(
    samples: DesignSamples, requirements: DesignRequirements, kp: float, kd: float
) -> np.ndarray:
    """Computed torque's spectral radius at each sample (``(K,)``)."""
    d = requirements.digital
    return np.array(
        [
            DigitalLoop(
                LinearLoop(M, Mb, kp, kd, ()),
                d.sample_period,
                "ct",
                d.method,
                d.delay,
                d.velocity,
                d.velocity_cutoff,
            ).spectral_radius
            for M, Mb in zip(samples.M, samples.M_bar, strict=True)
        ]
    )


def predicted_error(dl: DigitalLoop, samples: DesignSamples, band: float) -> float:
    """``max_joint sum_k |H(w_k) P_k|`` for the disturbance (worst of the mismatches ``{-band,
    0, band}``) plus the residual, for one stable sampled loop."""
    factors = (1.0,) if band == 0 else (1.0 - band, 1.0, 1.0 + band)
    d, r = samples.disturbance, samples.residual
    omega = np.concatenate([d.omega * f for f in factors] + [r.omega])
    H = dl.error_response(omega)  # one batched solve for every frequency
    k = d.omega.size
    parts = [_amplitudes(H[i * k : (i + 1) * k], d) for i in range(len(factors))]
    return float(np.max(np.max(parts, axis=0) + _amplitudes(H[len(factors) * k :], r)))


def _amplitudes(H: np.ndarray, phasors: Phasors) -> np.ndarray:
    """``sum_k |H(w_k) P_k|`` per joint."""
    return np.abs(np.einsum("kij,kj->ki", H, phasors.P)).sum(axis=0)
