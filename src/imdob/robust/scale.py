"""The largest admissible uncertainty: bisection on the scale of an uncertainty set.

A set is scaled along the geodesic ``M_s = M_bar^(1/2) (M_bar^(-1/2) M M_bar^(-1/2))^s
M_bar^(1/2)`` (:func:`imdob.robust.sets.geodesic`): ``s = 0`` is the nominal arm, ``s = 1`` the
actual one, and every inertia ratio ``r`` (eigenvalue of ``M_bar^-1 M``) becomes ``r^s``.
:func:`admissible_scale` brackets the boundary of condition (15) by proofs on both sides: a
common ``P_psi`` (certificate) at ``s_lo`` and a proof that none exists (dual matrices, or an
``A_psi`` that is not Hurwitz) at ``s_hi``; scales in between where the search proved neither
are reported as inconclusive. It also bisects the largest ``s`` for which every ``A_psi``
(eq. 14) is Hurwitz.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from imdob._display import Display, Displayed
from imdob.errors import InputError
from imdob.observer.fast_matrix import A_psi
from imdob.robust.lyapunov import SearchProgress, common_lyapunov
from imdob.robust.sets import UncertaintySet, alpha_and_mu, build_set
from imdob.robust.spectrum import search_evidence
from imdob.scenario.model import Scenario

__all__ = ["ScaleResult", "admissible_scale"]

#: Words for the proofs of :attr:`CommonLyapunovResult.proof`.
_PROOFS = {
    "certificate": "certificate P",
    "dual": "dual certificate Z",
    "non_hurwitz": "A_psi not Hurwitz",
}


@dataclass(frozen=True, repr=False)
class ScaleResult(Displayed):
    """The boundary of condition (15) along the geodesic scale ``s`` of a set.

    Attributes
    ----------
    admissible : float or None
        Largest ``s`` with a certificate (a common ``P_psi`` at ``s``), within ``rtol`` of
        the first inadmissible one; ``None`` if not even ``s = 0`` (the nominal arm) has one.
    inadmissible : float or None
        Smallest ``s`` above ``admissible`` tested without a certificate (``None``: every
        tested ``s`` up to ``s_max`` had one).
    proved_inadmissible : float or None
        Smallest ``s`` tested with a proof that no ``P_psi`` exists (dual certificate or a
        sample that is not Hurwitz); ``None`` if none was proved.
    hurwitz_limit : float or None
        Same bisection for "``A_psi`` Hurwitz on every sample" (an upper bound on the LMI's).
    tested : tuple of dict
        Every evaluated ``s`` with ``found``, ``status``, ``proof``, ``max_real_eig``,
        ``rho`` and ``reason``.
    rtol : float
    seconds : float
    stopped : str
        Why the bisection stopped early (its time budget), or empty.
    """

    admissible: float | None
    inadmissible: float | None
    hurwitz_limit: float | None
    tested: tuple[dict[str, Any], ...]
    rtol: float
    seconds: float
    proved_inadmissible: float | None = None
    stopped: str = ""

    def entry(self, s: float | None) -> dict[str, Any] | None:
        """The tested entry at scale ``s`` (``None`` if ``s`` is ``None`` or untested)."""
        return next((d for d in self.tested if d["scale"] == s), None)

    @property
    def inconclusive(self) -> tuple[float, ...]:
        """Tested scales where neither a certificate nor a proof of infeasibility was found."""
        return tuple(d["scale"] for d in self.tested if d["status"] == "inconclusive")

    def summary(self) -> str:
        """The bracket in words: what is proved on each side, and what is not."""
        lo, hi = self.admissible, self.proved_inadmissible
        gap = [s for s in self.inconclusive if (lo is None or s > lo) and (hi is None or s < hi)]
        if lo is None and self.entry(0.0) is not None and self.entry(0.0)["proof"]:
            proof = _PROOFS[self.entry(0.0)["proof"]]
            text = f"none: no common P_psi even for the nominal arm (s = 0: {proof})"
        elif lo is None and not self.tested:
            text = "nothing tested"
        else:
            if lo is None:
                first = self.entry(0.0) or self.tested[0]
                text = f"inconclusive: no proof either way at s = {first['scale']:g}: "
                text += str(first["reason"])
            else:
                text = f"a common P_psi exists up to s = {lo:.4g} (certificate)"
            if hi is not None:
                text += f"; none at s = {hi:.4g} ({_PROOFS[self.entry(hi)['proof']]})"
            elif lo is not None and self.inadmissible is None:
                text += " (every tested scale certified)"
            else:
                text += "; no proof that none exists at any tested scale"
        if gap:
            text += "; inconclusive at s = " + ", ".join(f"{s:.4g}" for s in gap)
        if self.stopped:
            text += f"; {self.stopped}"
        return text

    def _display(self) -> Display:
        return "admissible scale of condition (15)", [
            ("verdict", self.summary()),
            ("admissible", self.admissible),
            ("proved inadmissible", self.proved_inadmissible),
            ("Hurwitz limit", self.hurwitz_limit),
            ("scales tested", len(self.tested)),
            ("seconds", self.seconds),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "admissible": self.admissible,
            "inadmissible": self.inadmissible,
            "proved_inadmissible": self.proved_inadmissible,
            "inconclusive": list(self.inconclusive),
            "hurwitz_limit": self.hurwitz_limit,
            "summary": self.summary(),
            "stopped": self.stopped or None,
            "rtol": self.rtol,
            "tested": list(self.tested),
            "seconds": self.seconds,
            "definition": "actual inertia M_s = M_bar^(1/2) (M_bar^(-1/2) M M_bar^(-1/2))^s "
            "M_bar^(1/2): s = 0 nominal, s = 1 actual; inertia ratios r become r^s",
        }

    def plot(self) -> Figure:
        """Tested scales: ``max Re eig(A_psi)``, marked by what was proved there."""
        fig = Figure(figsize=(7.0, 3.8), layout="constrained")
        ax = fig.subplots()
        for status, style, label in (
            ("feasible", {"marker": "o", "color": "C0"}, "common P_ψ found"),
            ("infeasible", {"marker": "x", "color": "k", "ms": 7}, "proved: no common P_ψ"),
            ("inconclusive", {"marker": "s", "mfc": "none", "color": "C3"}, "inconclusive"),
        ):
            pts = [
                (d["scale"], d["max_real_eig"])
                for d in self.tested
                if d["status"] == status and d["max_real_eig"] is not None
            ]
            if pts:
                ax.plot(*zip(*pts, strict=True), ls="none", label=label, **style)
        if self.admissible is not None:
            ax.axvline(
                self.admissible, color="C0", lw=0.9, label=f"admissible s = {self.admissible:.4g}"
            )
        if self.hurwitz_limit is not None:
            ax.axvline(
                self.hurwitz_limit,
                color="0.45",
                lw=0.9,
                ls="--",
                label=f"A_ψ Hurwitz up to s = {self.hurwitz_limit:.4g}",
            )
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_title("Largest admissible uncertainty scale (bisection on s)")
        ax.set_xlabel("geodesic scale s of the inertia error (0 = nominal, 1 = actual arm)")
        ax.set_ylabel("max Re eig(A_ψ)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=8.5, framealpha=0.92)
        return fig


def admissible_scale(
    scenario: Scenario,
    set_name: str = "configuration",
    samples: int | None = None,
    *,
    alpha: Sequence[float] | None = None,
    mu: float | None = None,
    s_max: float = 64.0,
    rtol: float = 1e-2,
    time_limit: float | None = None,
    budget: float | None = None,
    candidates: Sequence[np.ndarray] = (),
    progress: Callable[[SearchProgress], None] | None = None,
    **set_options: Any,
) -> ScaleResult:
    """Bracket the largest scale ``s`` with a common ``P_psi`` by proofs on both sides.

    Starts at ``s = 1`` and doubles while a certificate is found (up to ``s_max``), or tries
    ``s = 0`` if there is none at 1; then bisects to ``rtol`` between the largest certified
    and the smallest uncertified scale. If that one is only inconclusive, a second bisection
    looks for the smallest scale with a proof that no ``P_psi`` exists, between it and the
    first scale found not Hurwitz. Assumes the answer changes once along ``s`` (not
    guaranteed: the scaled sets are not nested); every tested point is reported. Each search
    starts from the certificate of the nearest certified scale below (a cheap candidate) and
    stops at its first proof. A scale whose inertia is not representable (condition number
    >= 1e12, :mod:`imdob.robust.sets`) counts as neither admissible nor Hurwitz (status
    ``"unrepresentable"``).

    Parameters
    ----------
    scenario, set_name, samples, alpha, mu, **set_options
        The set, as for :func:`~imdob.robust.analysis.robust_analysis`.
    s_max : float
        Largest scale tried.
    rtol : float
        Relative width of the final brackets.
    time_limit : float, optional
        Seconds for each search for ``P_psi``; one cut short is inconclusive.
    budget : float, optional
        Seconds for the whole bisection; when spent, no further scale is tested and
        :attr:`ScaleResult.stopped` says so.
    candidates : sequence of ndarray, optional
        ``P`` to try first at every scale (e.g. the certificate at ``s = 1``).
    progress : callable, optional
        Passed to every search (:func:`~imdob.robust.lyapunov.common_lyapunov`).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> res = admissible_scale(load_scenario(), "ratio", 8)
    >>> 7 < res.admissible < res.inadmissible <= res.hurwitz_limit + 0.1
    True
    """
    start = time.perf_counter()
    alpha_t, mu_f = alpha_and_mu(scenario, alpha, mu)
    matrices: dict[float, tuple[np.ndarray | None, float, dict[str, Any]]] = {}
    tested: dict[float, dict[str, Any]] = {}
    certificates: dict[float, np.ndarray] = {}
    stopped: list[str] = []

    def scaled(s: float) -> tuple[np.ndarray | None, float, dict[str, Any]]:
        if s not in matrices:
            try:
                u: UncertaintySet = build_set(set_name, scenario, samples, scale=s, **set_options)
            except InputError:  # inertia ratios r^s beyond double precision: nothing to certify
                matrices[s] = (None, np.inf, {})
                return matrices[s]
            evidence = search_evidence(u, alpha_t, mu_f)
            A = A_psi(u.M, u.M_bar, alpha_t, mu_f)
            matrices[s] = (A, float(evidence["real"].max()), evidence)
        return matrices[s]

    def evaluate(s: float) -> dict[str, Any]:
        if s in tested:
            return tested[s]
        if stopped or (budget is not None and time.perf_counter() - start > budget):
            if not stopped:
                spent = time.perf_counter() - start
                stopped.append(f"stopped after {spent:.0f} s (budget {budget:g} s)")
            raise _BudgetError
        A, max_real, evidence = scaled(s)
        entry: dict[str, Any] = {"scale": s, "max_real_eig": None if A is None else max_real}
        if A is None:
            entry.update(found=False, status="unrepresentable", proof="", rho=None, reason=None)
        else:
            below = [t for t in certificates if t < s]
            start_from = [certificates[max(below)]] if below else []
            res = common_lyapunov(
                A, time_limit=time_limit, candidates=[*start_from, *candidates], progress=progress,
                **evidence,
            )  # fmt: skip
            if res.found:
                certificates[s] = res.P
            entry.update(found=res.found, status=res.status, proof=res.proof, rho=res.rho,
                         reason=res.reason or None)  # fmt: skip
        tested[s] = entry
        return entry

    admissible, inadmissible = _bracket(lambda s: evaluate(s)["found"], 0.0, s_max, rtol)
    hurwitz_limit, not_hurwitz = _bracket(lambda s: scaled(s)[1] < 0, 0.0, s_max, rtol)
    proved = [s for s, e in tested.items() if e["status"] == "infeasible"]
    if inadmissible is not None and tested[inadmissible]["status"] != "infeasible":
        # the first scale without a certificate proved nothing: find the first with a proof
        top = min(proved) if proved else not_hurwitz
        if top is not None and top > inadmissible:
            with contextlib.suppress(_BudgetError):
                evaluate(top)
            _bracket(lambda s: evaluate(s)["status"] != "infeasible", inadmissible, top, rtol)
        proved = [s for s, e in tested.items() if e["status"] == "infeasible"]
    return ScaleResult(
        admissible, inadmissible, hurwitz_limit,
        tuple(tested[s] for s in sorted(tested)), rtol, time.perf_counter() - start,
        min(proved) if proved else None, stopped[0] if stopped else "",
    )  # fmt: skip


class _BudgetError(Exception):
    """The bisection's time budget is spent: no further scale is tested."""


def _bracket(ok, low: float, high: float, rtol: float) -> tuple[float | None, float | None]:
    """Largest ``s`` in ``[low, high]`` with ``ok(s)`` and smallest tested without it.

    From ``low = 0``: tries ``s = 1``, doubling up while ``ok``, else ``s = 0``. From ``low >
    0`` (``ok(low)`` and not ``ok(high)`` known), bisects ``[low, high]`` directly. A spent
    budget ends the search with the bracket found so far.
    """
    lo: float | None = None
    hi: float | None = None
    try:
        if low > 0:
            lo, hi = low, high
        elif ok(1.0):
            lo = 1.0
            while hi is None and lo < high:
                s = min(2 * lo, high)
                if ok(s):
                    lo = s
                else:
                    hi = s
        elif ok(0.0):
            lo, hi = 0.0, 1.0
        else:
            hi = 0.0
        while lo is not None and hi is not None and hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            if ok(mid):
                lo = mid
            else:
                hi = mid
    except _BudgetError:
        pass
    return lo, hi
