"""Robust stability of the fast subsystem: condition (15) over an uncertainty set.

The theorem needs condition (15) on ``A_psi`` of eq. (14) (:mod:`imdob.observer.fast_matrix`): one
``P_psi = P_psi^T > 0`` with ``P_psi A_psi + A_psi^T P_psi <= -I`` for every admissible
inertia. This module scans an uncertainty set (:mod:`imdob.robust.sets`: which pairs ``(M,
M_bar)`` are admissible is a modelling choice, docs/theory.md, section 11) for Hurwitz ``A_psi``,
searches one common ``P_psi`` (:mod:`imdob.robust.lyapunov`, no external SDP solver), verifies
it on a denser grid than the one searched, and writes a certificate that numpy alone re-checks
(:mod:`imdob.robust.certificate`); :mod:`imdob.robust.scale` bisects the largest admissible
uncertainty scale.

For the paper's scenario (alpha roots at -1, mu = 50; ``imdob lmi --json``, ``imdob lmi
--set box --json``, ``imdob lmi --set ratio --json``):

* configuration set: ``A_psi`` is Hurwitz (``max Re eig = -0.4468`` at ``q2 = pi``) and a
  common ``P_psi`` exists (``cond P ~ 1.5e5``; ``V = psi^T P psi`` decays at least like
  ``exp(-0.097 t)``), verified on a 4x denser grid; it survives up to the geodesic scale ``s =
  7.19`` (inertia ratios ``r -> r^s``). From ``s = 7.25`` the EVP value is ~0 (below
  floating-point resolution either way: inconclusive, as Clarabel's "inaccurate" answers
  there), until ``A_psi`` stops being Hurwitz at ``s = 8.70`` (proof: the inertia theorem);
* with ``nu = 3`` (frequencies 0 and 1, ``mu = 5``) the boundary is resolved by proofs on
  both sides: a certificate at ``s = 15.12``, dual matrices at ``s = 15.25`` (24 samples);
* box set (``m- I <= M <= m+ I`` with every ``M_bar(q)``): not Hurwitz (``M = m+ I`` with
  ``M_bar(q2 = 0)``: ``max Re eig = +0.64``), so no ``P_psi`` exists, not even for the
  nominal arm's own inertia spread (scale 0; proof: the inertia theorem);
* ratio set (``n = 1``, ``m_bar = 1``, the arm's band ``[0.835, 1.084]``): feasible up to
  ``s = 7.81``, Hurwitz up to ``s = 8.81`` (``m / m_bar <= 2.032``).

Examples
--------
>>> from imdob.scenario.model import load_scenario
>>> res = robust_analysis(load_scenario(), "configuration", samples=12, scale=False)
>>> res.hurwitz.hurwitz, res.feasible, res.verification.holds
(True, True, True)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from imdob._display import Display, Displayed
from imdob._io import write_npz_atomic
from imdob.errors import InputError, require_positive
from imdob.observer.fast_matrix import A_psi
from imdob.robust.defaults import DEFAULT_TIME_LIMIT, ROBOT_DENSE, STATEMENT
from imdob.robust.lyapunov import (
    CommonLyapunovResult,
    SearchProgress,
    common_lyapunov,
    lmi_eigenvalues,
    spd_extremes,
)
from imdob.robust.scale import ScaleResult, admissible_scale
from imdob.robust.sets import (
    SETS,
    UncertaintySet,
    alpha_and_mu,
    build_set,
    configuration_space,
    gain_scaled,
    geodesic,
    validate_samples,
)
from imdob.robust.spectrum import max_real, search_evidence
from imdob.scenario.model import Scenario

__all__ = [
    "HurwitzScan",
    "RobustResult",
    "Verification",
    "hurwitz_scan",
    "robust_analysis",
    "verify_certificate",
]


#: Abscissa labels of :meth:`RobustResult.plot`, by :attr:`UncertaintySet.axis`.
_AXIS_LABELS = {"q2": "q2 [rad]", "ratio": "inertia ratio r = m / m̄", "sample": "sample k"}


# ------------------------------------------------------------------------- Hurwitz scan
@dataclass(frozen=True)
class HurwitzScan:
    """Largest real part of the eigenvalues of ``A_psi`` over a set.

    Attributes
    ----------
    max_real : ndarray, shape (K,)
        ``max Re eig(A_psi)`` per sample.
    worst : int
        Sample with the largest value.
    where : dict
        Coordinates of ``worst`` (:meth:`UncertaintySet.point`).
    """

    max_real: np.ndarray = field(repr=False)
    worst: int
    where: dict[str, Any]
    local: LocalSearch | None = None

    @property
    def hurwitz(self) -> bool:
        """Whether every sample, and the worst point of the local search, is Hurwitz."""
        return bool(self.value < 0)

    @property
    def value(self) -> float:
        """The largest real part over the set (and at the local search's worst point)."""
        sampled = float(self.max_real.max())
        return sampled if self.local is None else max(sampled, self.local.value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "hurwitz": self.hurwitz,
            "max_real_eig": self.value,
            "at": self.where,
            "local_search": None if self.local is None else self.local.to_dict(),
        }


@dataclass(frozen=True)
class LocalSearch:
    """The worst point a local search found, from the worst samples of a set.

    Attributes
    ----------
    quantity : str
        What was maximised: ``"max Re eig(A_psi)"`` or ``"lambda_max(P A + A^T P + I)"``.
    q : tuple of float
        The configuration [rad] (inside the joint limits).
    value : float
        ``quantity`` there.
    starts : int
        Number of samples the search started from.
    evaluations : int
        Evaluations of ``quantity`` in all.
    payload_masses : tuple of float
        The mass of each payload with a range [kg] (none without ranges).
    """

    quantity: str
    q: tuple[float, ...]
    value: float
    starts: int
    evaluations: int
    payload_masses: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "quantity": self.quantity,
            "q": list(self.q),
            "payload_masses": list(self.payload_masses),
            "value": self.value,
            "starts": self.starts,
            "evaluations": self.evaluations,
        }


#: What :func:`local_worst_search` and :func:`local_lmi_search` maximise.
HURWITZ_QUANTITY, LMI_QUANTITY = "max Re eig(A_psi)", "lambda_max(P A + A^T P + I)"


def local_worst_search(
    scenario: Scenario,
    scan: HurwitzScan,
    dense: UncertaintySet,
    alpha: Sequence[float],
    mu: float,
    *,
    starts: int = 3,
    evaluations: int = 150,
) -> LocalSearch:
    """Search for the configuration with the largest ``max Re eig(A_psi)`` near the worst samples.

    Bounded L-BFGS-B (finite-difference gradients) in the joint limits and payload mass ranges
    (:class:`~imdob.robust.sets.ConfigurationSpace`), from the ``starts`` worst samples of
    ``scan`` on ``dense`` (a configuration set of a URDF arm), at most ``evaluations``
    function evaluations each. A search, not a proof: it finds a worse point than the samples
    or none.

    Parameters
    ----------
    scenario : Scenario
        Supplies the arms.
    scan : HurwitzScan
        The scan of ``dense``.
    dense : UncertaintySet
        A configuration set with the coordinates of
        :func:`~imdob.robust.sets.configuration_space`.
    alpha : sequence of float
        ``p_alpha``'s coefficients.
    mu : float
        Observer gain.
    starts : int
        Worst samples to start from.
    evaluations : int
        Budget per start.

    Returns
    -------
    LocalSearch
    """

    def worst_real(M: np.ndarray, M_bar: np.ndarray) -> float:
        return float(max_real(M[None], M_bar[None], alpha, mu)[0])

    return _climb(scenario, dense, scan.max_real, worst_real, HURWITZ_QUANTITY, starts,
                  evaluations)  # fmt: skip


def local_lmi_search(
    scenario: Scenario,
    P: np.ndarray,
    verification: Verification,
    dense: UncertaintySet,
    alpha: Sequence[float],
    mu: float,
    *,
    starts: int = 3,
    evaluations: int = 150,
) -> LocalSearch:
    """Search for the configuration with the largest ``lambda_max(P A + A^T P + I)``.

    As :func:`local_worst_search`, for a certificate ``P`` instead of the Hurwitz scan: from
    the ``starts`` samples of ``dense`` where ``P`` has the least margin
    (``verification``). A point with a positive value is a configuration between the samples
    where this ``P`` does not satisfy (15).

    Parameters
    ----------
    scenario, dense, alpha, mu, starts, evaluations
        As for :func:`local_worst_search`.
    P : ndarray
        The certificate.
    verification : Verification
        ``P`` checked on ``dense``.

    Returns
    -------
    LocalSearch
    """

    def lmi(M: np.ndarray, M_bar: np.ndarray) -> float:
        return float(lmi_eigenvalues(P, A_psi(M, M_bar, alpha, mu)[None])[0] + 1.0)

    return _climb(scenario, dense, verification.lmi, lmi, LMI_QUANTITY, starts,
                  evaluations)  # fmt: skip


def _climb(
    scenario: Scenario,
    dense: UncertaintySet,
    values: np.ndarray,
    objective: Callable[[np.ndarray, np.ndarray], float],
    quantity: str,
    starts: int,
    evaluations: int,
) -> LocalSearch:
    """Maximise ``objective(M(x), M_bar(x))`` by bounded L-BFGS-B from the largest ``values``."""
    from scipy.optimize import minimize

    space = configuration_space(scenario)
    count = [0]

    def value(x: np.ndarray) -> float:
        count[0] += 1
        M, M_bar = space.inertias(x)
        if dense.scale != 1.0:
            M = geodesic(M_bar, M, dense.scale)
        return objective(*gain_scaled(scenario, M, M_bar))

    order = np.argsort(values)[::-1][:starts]
    points = np.column_stack([dense.where[name] for name in space.names])
    best_x, best = points[order[0]], float(values[order[0]])
    for k in order:
        found = minimize(
            lambda x: -value(x),
            points[k],
            method="L-BFGS-B",
            bounds=list(zip(space.low, space.high, strict=True)),
            options={"maxfun": evaluations},
        )
        if -found.fun > best:
            best, best_x = float(-found.fun), np.clip(found.x, space.low, space.high)
    n = space.n
    return LocalSearch(
        quantity, tuple(float(v) for v in best_x[:n]), best, len(order), count[0],
        tuple(float(v) for v in best_x[n:]),
    )  # fmt: skip


def hurwitz_scan(uncertainty: UncertaintySet, alpha: Sequence[float], mu: float) -> HurwitzScan:
    """Scan ``max Re eig(A_psi)`` over every sample of ``uncertainty``.

    The eigenvalues are those of :func:`imdob.robust.spectrum.eigenvalues`, accurate at any
    ``mu`` (``eig`` of ``A_psi`` itself loses ``eps mu`` on the eigenvalues that decide).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> from imdob.robust.sets import configuration_set
    >>> s = load_scenario()
    >>> im = s.observer("proposed")
    >>> scan = hurwitz_scan(configuration_set(s, 5), im.internal_model.alpha, im.mu)
    >>> scan.hurwitz, round(scan.value, 4), scan.where["q2"] == np.pi
    (True, -0.4468, True)
    """
    values = max_real(uncertainty.M, uncertainty.M_bar, alpha, mu)
    worst = int(np.argmax(values))
    return HurwitzScan(values, worst, uncertainty.point(worst))


# ------------------------------------------------------------------------ verification
@dataclass(frozen=True)
class Verification:
    """Independent check of a certificate ``P`` on a set of pairs.

    Attributes
    ----------
    lmi : ndarray, shape (K,)
        ``lambda_max(P A_k + A_k^T P + I)`` per sample; condition (15) holds where ``<= 0``.
    P_min_eig, P_max_eig : float
        Extreme eigenvalues of ``P``.
    worst : int
        Sample with the largest ``lmi`` value; ``where`` its coordinates.
    """

    lmi: np.ndarray = field(repr=False)
    P_min_eig: float
    P_max_eig: float
    worst: int
    where: dict[str, Any]

    @property
    def margin(self) -> float:
        """``max_k lambda_max(P A_k + A_k^T P + I)``: (15) holds on the set iff ``<= 0``."""
        return float(self.lmi.max())

    @property
    def holds(self) -> bool:
        """``P > 0`` and (15) on every sample."""
        return bool(self.P_min_eig > 0 and self.margin <= 0)

    @property
    def strict(self) -> bool:
        """``P > 0`` and ``P A + A^T P < 0`` on every sample (then a rescaled ``P`` gives (15))."""
        return bool(self.P_min_eig > 0 and (self.lmi - 1.0).max() < 0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "n_samples": int(self.lmi.size),
            "margin": self.margin,
            "holds": self.holds,
            "strict": self.strict,
            "P_min_eig": self.P_min_eig,
            "P_max_eig": self.P_max_eig,
            "at": self.where,
        }


def verify_certificate(
    P: np.ndarray, uncertainty: UncertaintySet, alpha: Sequence[float], mu: float
) -> Verification:
    """Check ``P > 0`` and ``lambda_max(P A + A^T P + I)`` on every pair of ``uncertainty``.

    ``A_psi`` is rebuilt from the pairs; nothing from the search is reused but ``P``. The
    eigenvalues are computed after an exact diagonal equilibration of ``P``
    (:func:`~imdob.robust.lyapunov.lmi_margins`, :func:`~imdob.robust.lyapunov.spd_extremes`),
    so a badly scaled certificate is checked, not its round-off.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> from imdob.robust.sets import configuration_set
    >>> s = load_scenario()
    >>> res = robust_analysis(s, samples=6, scale=False)
    >>> verify_certificate(res.P, configuration_set(s, 61), res.alpha, res.mu).holds
    True
    """
    P = 0.5 * (np.asarray(P, dtype=float) + np.asarray(P, dtype=float).T)
    A = A_psi(uncertainty.M, uncertainty.M_bar, alpha, mu)
    lmi = lmi_eigenvalues(P, A) + 1.0
    low, high = spd_extremes(P)
    worst = int(np.argmax(lmi))
    return Verification(lmi, low, high, worst, uncertainty.point(worst))


def _mark_largest(ax, x: np.ndarray, y: np.ndarray, k: int, key: str, name: str) -> None:
    """Ring the largest sample ``k`` (value and abscissa in the legend) and draw ``y = 0``."""
    value = f"{y[k]:+.3g}".replace("-", "\N{MINUS SIGN}")
    label = f"largest {name}: {value} at {key} = {x[k]:.3g}"
    ax.plot(x[k], y[k], "o", mfc="none", color="k", ms=8, mew=1.4, label=label)
    ax.axhline(0.0, color="k", lw=0.8)


# -------------------------------------------------------------------------- the analysis
@dataclass(frozen=True)
class Refinement:
    """Constraint generation over the verification set: samples a ``P`` violated, added.

    When the ``P`` found on the searched samples fails on the dense set, the most violated
    dense samples are added to the searched set and ``P`` searched again (from the previous
    one), until a ``P`` holds on the whole dense set, the search proves that none exists for
    the enlarged set, the rounds run out or the time limit is reached.

    Attributes
    ----------
    rounds : int
        Searches after the first.
    added : tuple of int
        Indices of the dense samples added, in the order they were added.
    violations : tuple of int
        Dense samples violated by the ``P`` of each round, the first search's included
        (``0`` last: the final ``P`` holds on the dense set).
    seconds : float
        Wall time of the rounds.
    stopped : str
        Why it stopped: ``"verified"``, ``"infeasible"``, ``"inconclusive"``, ``"rounds"`` or
        ``"time_limit"``.
    """

    rounds: int
    added: tuple[int, ...]
    violations: tuple[int, ...]
    seconds: float
    stopped: str

    @property
    def summary(self) -> str:
        """One sentence: rounds, samples added, violations per search, why it stopped."""
        stopped = {
            "verified": "the last P holds on every verification sample",
            "infeasible": "no common P exists for the enlarged set (proved)",
            "inconclusive": "the search on the enlarged set was inconclusive",
            "rounds": f"after {REFINE_ROUNDS} rounds",
            "time_limit": "at the time limit",
        }[self.stopped]
        counts = ", ".join(str(v) for v in self.violations)
        searches = "search" if self.rounds == 1 else "searches"
        return (
            f"{self.rounds} more {searches} with {len(self.added)} violated verification "
            f"sample{'' if len(self.added) == 1 else 's'} added (verification samples violated "
            f"per search: {counts}); stopped {stopped} ({self.seconds:.1f} s)"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "rounds": self.rounds,
            "added": len(self.added),
            "violations": list(self.violations),
            "seconds": self.seconds,
            "stopped": self.stopped,
            "summary": self.summary,
        }


#: Refinement rounds at most (:class:`Refinement`); each adds at most a quarter of the
#: searched samples (at least 8).
REFINE_ROUNDS = 6


@dataclass(frozen=True, repr=False)
class RobustResult(Displayed):
    """Everything :func:`robust_analysis` found for one uncertainty set.

    Attributes
    ----------
    uncertainty, dense : UncertaintySet
        The searched set and the denser verification set.
    alpha : tuple of float
    mu : float
    hurwitz : HurwitzScan
        On the dense set (it contains more pairs than the searched one).
    search : CommonLyapunovResult
        The search for a common ``P`` on the searched set.
    P : ndarray or None
        The certificate, scaled so that ``P A + A^T P <= -(1 + reserve) I`` on the searched
        samples (condition (15) with a reserve of ``reserve I``), or ``None``.
    verification : Verification or None
        The certificate checked on the dense set.
    scale : ScaleResult or None
        The largest admissible uncertainty scale, when computed.
    reserve : float
    seconds : float
        Wall time of Hurwitz scan, search and verification (not of the scale bisection).
    time_limit : float or None
        Seconds allowed to the search for ``P_psi`` with its refinement (and to each search
        of the scale bisection).
    refinement : Refinement or None
        The constraint generation over the verification set, when the first ``P`` failed it.
    lmi_local : LocalSearch or None
        For a URDF arm's configurations with a certificate: the local search for the worst
        ``lambda_max(P A + A^T P + I)`` between the samples.
    """

    uncertainty: UncertaintySet
    dense: UncertaintySet
    alpha: tuple[float, ...]
    mu: float
    hurwitz: HurwitzScan
    search: CommonLyapunovResult
    P: np.ndarray | None
    verification: Verification | None
    scale: ScaleResult | None
    reserve: float
    seconds: float
    time_limit: float | None = None
    refinement: Refinement | None = None
    lmi_local: LocalSearch | None = None

    @property
    def feasible(self) -> bool:
        """Whether a common ``P_psi`` was found for the searched set."""
        return self.search.found

    @property
    def verified(self) -> bool:
        """A ``P`` was found, holds on the dense set, and the local search found no violation."""
        v = self.verification
        between = self.lmi_local is None or self.lmi_local.value <= 0
        return bool(v is not None and v.holds and between)

    @property
    def worst_lmi_eig(self) -> float | None:
        """``max lambda_max(P A + A^T P + I)`` over the searched samples (``-reserve``)."""
        if self.P is None:
            return None
        A = A_psi(self.uncertainty.M, self.uncertainty.M_bar, self.alpha, self.mu)
        return float(lmi_eigenvalues(self.P, A).max() + 1.0)

    def _display(self) -> Display:
        search = self.search
        if self.verified:
            verdict = f"certified: a common P_psi holds on the {self.dense.n_samples} dense samples"
        elif search.status == "infeasible":
            verdict = f"infeasible: no common P_psi (proof: {search.proof})"
        elif self.feasible:
            verdict = "a P_psi holds on the searched samples, not on the dense set"
        else:
            verdict = f"inconclusive: {search.reason or search.message}"
        rows: list[tuple[str, Any]] = [
            ("verdict (condition (15))", verdict),
            ("A_psi Hurwitz on the set", self.hurwitz.hurwitz),
            ("max Re eig(A_psi) [1/s]", self.hurwitz.value),
            ("worst LMI eigenvalue", self.worst_lmi_eig),
        ]
        if self.scale is not None:
            rows.append(("admissible scale", self.scale.summary()))
        rows.append(("seconds", self.seconds))
        title = f"robust analysis on {self.uncertainty.name}, {self.uncertainty.n_samples} samples"
        return title, rows

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the keys of ``imdob lmi --json``."""
        v = self.verification
        search = self.search
        data: dict[str, Any] = {
            "set": self.uncertainty.name,
            "description": self.uncertainty.description,
            "n_samples": self.uncertainty.n_samples,
            "scale_of_set": self.uncertainty.scale,
            "alpha": list(self.alpha),
            "mu": self.mu,
            "nu": len(self.alpha),
            "n": self.uncertainty.n,
            "hurwitz": self.hurwitz.hurwitz,
            "max_real_eig": self.hurwitz.value,
            "max_real_eig_at": self.hurwitz.where,
            "hurwitz_samples": self.dense.n_samples,
            "local_search": None if self.hurwitz.local is None else self.hurwitz.local.to_dict(),
            "feasible": self.feasible,
            "status": search.status,
            "proof": search.to_dict()["proof"],
            "message": search.message,
            "statement": STATEMENT,
            "worst_lmi_eig": self.worst_lmi_eig,
            "worst_lmi_at": self.uncertainty.point(search.worst),
            "rho": search.rho,
            "rho_upper": search.to_dict()["rho_upper"],
            "decay_rate": search.to_dict()["decay_rate"],
            "P_cond": None if v is None else v.P_max_eig / v.P_min_eig,
            "P_min_eig": None if v is None else v.P_min_eig,
            "P_max_eig": None if v is None else v.P_max_eig,
            "reserve": self.reserve,
            "verification": None if v is None else v.to_dict(),
            "margin": None if v is None else v.margin,
            "verified": self.verified,
            "refinement": None if self.refinement is None else self.refinement.to_dict(),
            "lmi_local_search": None if self.lmi_local is None else self.lmi_local.to_dict(),
            "dense_samples": self.dense.n_samples,
            "search": search.to_dict(),
            "time_limit": self.time_limit,
            "seconds": self.seconds,
        }
        if self.scale is not None:
            data["admissible_scale"] = self.scale.admissible
            data["hurwitz_scale"] = self.scale.hurwitz_limit
            data["scale"] = self.scale.to_dict()
        return data

    def plot(self) -> Figure:
        """``max Re eig(A_psi)`` and ``lambda_max(P A + A^T P + I)`` against the set's axis.

        Without a certificate only the Hurwitz scan is drawn, with the reason in the title.
        """
        P, v = self.P, self.verification
        certified = P is not None and v is not None
        fig = Figure(figsize=(7.0, 6.0 if certified else 4.0), layout="constrained")
        axes = fig.subplots(2 if certified else 1, 1, sharex=True, squeeze=False)[:, 0]
        key = self.uncertainty.axis
        x, y = self.dense.where[key], self.hurwitz.max_real
        dense = f"dense grid ({self.dense.n_samples} samples)"
        ax = axes[0]
        ax.plot(x, y, ".", color="C0", ms=2.5, alpha=0.6, label=dense)
        values, group = np.unique(x, return_inverse=True)
        if values.size < x.size:  # several samples per abscissa (the box): their largest
            top = np.full(values.size, -np.inf)
            np.maximum.at(top, group, y)
            ax.plot(values, top, color="C0", lw=1.2, label=f"largest at each {key}")
        _mark_largest(ax, x, y, self.hurwitz.worst, key, "max Re eig")
        ax.set_ylabel("max Re eig(A_ψ)")
        name = f"{self.uncertainty.name} set"
        if certified:
            if self.verified:
                title = "common P_ψ found and verified on the dense grid"
            elif v is not None and v.holds:
                title = "P_ψ holds on the dense grid, fails where the local search looked"
            else:
                title = "P_ψ of the searched samples fails on the dense grid: not certified"
            ax.set_title(f"{name}: {title}", fontsize=10)
            assert P is not None and v is not None  # certified
            lmi = axes[1]
            lmi.plot(x, v.lmi, ".", color="C0", ms=2.5, alpha=0.6)
            A = A_psi(self.uncertainty.M, self.uncertainty.M_bar, self.alpha, self.mu)
            searched = lmi_eigenvalues(P, A) + 1.0
            lmi.plot(
                self.uncertainty.where[key],
                searched,
                "o",
                mfc="none",
                color="C1",
                ms=5,
                label=f"searched ({self.uncertainty.n_samples} samples)",
            )
            _mark_largest(lmi, x, v.lmi, v.worst, key, "λmax")
            lmi.set_ylabel("λmax(P A_ψ + A_ψᵀ P + I)\n(15) holds where ≤ 0")
        elif not self.hurwitz.hurwitz:
            bad = int(np.count_nonzero(y >= 0))
            ax.set_title(
                f"{name}: no certificate, A_ψ is not Hurwitz on {bad} of {y.size} samples",
                fontsize=10,
            )
        else:
            ax.set_title(
                f"{name}: no certificate, the search for P_ψ is {self.search.status}",
                fontsize=10,
            )
        for a in axes:
            a.grid(True, alpha=0.3)
        axes[-1].set_xlabel(_AXIS_LABELS.get(key, f"{key} [kg]" if key.endswith("mass") else key))
        handles = [h for a in axes for h in a.get_legend_handles_labels()[0]]
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncols=len(handles) if len(handles) <= 3 else 2,
            fontsize=8.5,
            frameon=False,
        )
        return fig

    def save_certificate(
        self, path: str | Path, *, may_replace: Callable[[Path], bool] | None = None
    ) -> Path:
        """Write the proof with the searched ``M``, ``M_bar``, ``alpha``, ``mu`` to ``.npz``.

        With ``may_replace``, an existing file is replaced only if ``may_replace(path)`` is
        true at the moment of replacing, and a new one only while its name is still free
        (else :class:`FileExistsError`; :func:`imdob._io.write_atomic`).

        Atomic (temporary file + rename). The proof is ``P`` (condition (15) holds), the
        factors ``Z_factor`` of the dual matrices on the samples ``Z_samples`` (no ``P``
        exists) or the instability witness ``H`` of sample ``H_sample`` (one ``A_psi`` is not
        Hurwitz); an inconclusive search writes the pairs and no proof. The format is
        described in :mod:`imdob.robust.certificate`, whose
        :func:`~imdob.robust.certificate.check_certificate` re-checks it with numpy alone.
        """
        u, search = self.uncertainty, self.search
        arrays: dict[str, Any] = {
            "found": np.array(self.feasible),
            "status": np.array(search.status),
            "proof": np.array(search.proof),
            "M": u.M,
            "M_bar": u.M_bar,
            "alpha": np.array(self.alpha),
            "mu": np.array(self.mu),
            "nu": np.array(len(self.alpha)),
            "n": np.array(u.n),
            "set": np.array(u.name),
            "description": np.array(u.description),
            "reserve": np.array(self.reserve),
            "samples": np.array(u.samples),
            "scale_of_set": np.array(u.scale),
        }
        if self.refinement is not None:  # the searched set is rebuilt from these
            arrays["added"] = np.array(self.refinement.added, dtype=int)
            arrays["dense"] = np.array(self.dense.n_samples)
        if self.P is not None:
            arrays["P"] = self.P
        elif search.proof == "dual":
            arrays["Z_factor"] = search.Z_factor
            arrays["Z_samples"] = np.array(search.phase1_active)
        elif search.proof == "non_hurwitz" and search.witness is not None:
            arrays["H"] = search.witness
            arrays["H_sample"] = np.array(search.least_stable)
        try:
            return write_npz_atomic(path, arrays, may_replace=may_replace)
        except FileNotFoundError:
            raise InputError.rule("certificate", "be in an existing directory", str(path)) from None


def robust_analysis(
    scenario: Scenario,
    set_name: str = "configuration",
    samples: int | None = None,
    *,
    dense: int | None = None,
    alpha: Sequence[float] | None = None,
    mu: float | None = None,
    reserve: float = 1.0,
    scale: bool = True,
    set_scale: float = 1.0,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    progress: Callable[[SearchProgress], None] | None = None,
    refine: bool = True,
    **set_options: Any,
) -> RobustResult:
    """Hurwitz scan, common ``P_psi`` search and dense verification of condition (15).

    Parameters
    ----------
    scenario : Scenario
        The arm (actual and nominal), ``alpha`` and ``mu`` (unless overridden).
    set_name : str
        The uncertainty set, a name of :data:`~imdob.robust.sets.SETS`.
    samples : int, optional
        Samples of the searched set (default per set: 72, 24, 72); ``>= 2``.
    dense : int, optional
        Samples of the verification set; default ``4 (samples - 1) + 1`` (it contains every
        searched sample and three between each pair), for a URDF arm's Sobol configurations
        :data:`~imdob.robust.defaults.ROBOT_DENSE` (which hold the searched ones).
    alpha : sequence of float, optional
        ``(alpha_1, ..., alpha_nu)``; default the scenario's.
    mu : float, optional
        Default the scenario's.
    reserve : float
        The certificate satisfies ``P A + A^T P <= -(1 + reserve) I`` on the searched samples.
    scale : bool
        Also bisect the largest admissible scale (:func:`admissible_scale`).
    set_scale : float
        Geodesic scale of the actual inertia in the set (1 = the actual arm).
    time_limit : float or None
        Seconds allowed to the search for ``P_psi`` with its refinement, and to each search
        of the bisection (which gets ten times this in all); a search cut short reports
        ``"inconclusive"``, so the admissible scale stays a proved lower bound. Default
        :data:`DEFAULT_TIME_LIMIT`; ``None``: no limit.
    progress : callable, optional
        Called with a :class:`~imdob.robust.lyapunov.SearchProgress` after every
        interior-point iteration of every search (for a progress display).
    refine : bool
        When the ``P`` found fails on the dense set, add the violated samples to the search
        and search again (:class:`Refinement`), within ``time_limit``.
    **set_options
        Passed to the set builder (``band``, ``m_bar`` for the ratio set).

    Returns
    -------
    RobustResult

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> res = robust_analysis(load_scenario(), "ratio", samples=8, scale=False)
    >>> d = res.to_dict()
    >>> d["hurwitz"], d["feasible"], d["verified"], d["worst_lmi_eig"] < -0.99
    (True, True, True, True)
    """
    start = time.perf_counter()
    alpha_t, mu_f = alpha_and_mu(scenario, alpha, mu)
    reserve = require_positive("reserve", reserve)
    samples = validate_samples(samples) if samples is not None else None
    uncertainty = build_set(set_name, scenario, samples, scale=set_scale, **set_options)
    count = uncertainty_count(set_name, samples)
    if dense is not None:
        dense_count = validate_samples(dense, "dense")
    else:
        dense_count = max(ROBOT_DENSE, count) if _sampled_arm(uncertainty) else 4 * (count - 1) + 1
    dense_set = build_set(set_name, scenario, dense_count, scale=set_scale, **set_options)
    hurwitz = hurwitz_scan(dense_set, alpha_t, mu_f)
    if _sampled_arm(dense_set):
        hurwitz = replace(
            hurwitz, local=local_worst_search(scenario, hurwitz, dense_set, alpha_t, mu_f)
        )
    if time_limit is not None:
        time_limit = require_positive("time_limit", time_limit)
    searched_from = time.perf_counter()
    A = A_psi(uncertainty.M, uncertainty.M_bar, alpha_t, mu_f)
    search = common_lyapunov(
        A, time_limit=time_limit, progress=progress, **search_evidence(uncertainty, alpha_t, mu_f)
    )
    P: np.ndarray | None = None
    verification: Verification | None = None
    refinement: Refinement | None = None
    lmi_local: LocalSearch | None = None
    if search.found:
        P = search.P * (1.0 + reserve) / float(search.margins.min())
        verification = verify_certificate(P, dense_set, alpha_t, mu_f)
        if not verification.holds and refine:
            deadline = None if time_limit is None else searched_from + time_limit
            searched, search, P, verification, refinement = _refine(
                uncertainty, dense_set, search, P, verification, alpha_t, mu_f, reserve,
                deadline, progress,
            )  # fmt: skip
            uncertainty = searched
        if P is not None and verification is not None and _sampled_arm(dense_set):
            lmi_local = local_lmi_search(scenario, P, verification, dense_set, alpha_t, mu_f)
    seconds = time.perf_counter() - start
    scale_result = None
    if scale:
        scale_result = admissible_scale(
            scenario, set_name, count, alpha=alpha, mu=mu, time_limit=time_limit,
            budget=None if time_limit is None else 10 * time_limit, progress=progress,
            candidates=(search.P,) if search.found else (), **set_options,
        )  # fmt: skip
    return RobustResult(
        uncertainty, dense_set, alpha_t, mu_f, hurwitz, search, P, verification,
        scale_result, reserve, seconds, time_limit, refinement, lmi_local,
    )  # fmt: skip


def _refine(
    searched: UncertaintySet,
    dense: UncertaintySet,
    search: CommonLyapunovResult,
    P: np.ndarray | None,
    verification: Verification,
    alpha: tuple[float, ...],
    mu: float,
    reserve: float,
    deadline: float | None,
    progress: Callable[[SearchProgress], None] | None,
) -> tuple[UncertaintySet, CommonLyapunovResult, np.ndarray | None, Verification | None,
           Refinement]:  # fmt: skip
    """:class:`Refinement`: add the dense samples the ``P`` violates, search again, repeat.

    ``P`` is the certificate ``verification`` checked; a deadline already passed returns both
    as they are (no round run)."""
    start = time.perf_counter()
    batch = max(8, searched.n_samples // 4)
    added: list[int] = []
    violations = [int(np.count_nonzero(verification.lmi > 0))]
    found = True  # False once a search finds no P (then there is no verification either)
    extended, rounds, stopped = searched, 0, "rounds"
    while rounds < REFINE_ROUNDS:
        if deadline is not None and time.perf_counter() >= deadline:
            stopped = "time_limit"
            break
        order = np.argsort(verification.lmi)[::-1]
        fresh = [int(k) for k in order if verification.lmi[k] > 0 and int(k) not in added]
        added += fresh[:batch]
        extended = searched.extended(dense, added)
        rounds += 1
        A = A_psi(extended.M, extended.M_bar, alpha, mu)
        left = None if deadline is None else max(deadline - time.perf_counter(), 1e-3)
        search = common_lyapunov(
            A, time_limit=left, candidates=(search.P,), progress=progress,
            **search_evidence(extended, alpha, mu),
        )  # fmt: skip
        if not search.found:
            P, found = None, False
            stopped = search.status  # "infeasible" (a proof for the enlarged set) or not
            break
        P = search.P * (1.0 + reserve) / float(search.margins.min())
        verification = verify_certificate(P, dense, alpha, mu)
        violations.append(int(np.count_nonzero(verification.lmi > 0)))
        if verification.holds:
            stopped = "verified"
            break
    refinement = Refinement(
        rounds, tuple(added), tuple(violations), time.perf_counter() - start, stopped
    )
    return extended, search, P, verification if found else None, refinement


def _sampled_arm(uncertainty: UncertaintySet) -> bool:
    """Whether a set holds Sobol configurations of a URDF arm (not the paper's grid)."""
    return "q1" in uncertainty.where


def uncertainty_count(set_name: str, samples: int | None) -> int:
    """The ``samples`` argument a set is built with (its default when ``None``)."""
    kind = SETS.choose(set_name, "set")
    return kind.samples if samples is None else samples
