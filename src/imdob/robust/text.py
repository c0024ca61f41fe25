"""Condition (15) in words: the text ``imdob lmi`` prints for a search and for ``--check``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from imdob.observer.internal_model import gains_text
from imdob.robust.defaults import STATEMENT

if TYPE_CHECKING:  # the command line reads this module before it runs an analysis
    from imdob.robust.analysis import LocalSearch, RobustResult

__all__ = ["CHECK_STATEMENT", "check_text", "point_text", "robust_text"]

#: ``--check``'s note: it re-checks the pairs it names and nothing denser.
CHECK_STATEMENT = STATEMENT.replace(
    "It holds here for the sampled pairs, verified on a denser grid,",
    "--check re-checks the proof on exactly the pairs named above (no denser grid):",
)

#: The words of :attr:`CommonLyapunovResult.status <imdob.robust.lyapunov.CommonLyapunovResult>`.
_FOUND = {"feasible": "yes", "infeasible": "no (proved)", "inconclusive": "inconclusive"}


def point_text(point: Mapping[str, Any]) -> str:
    """A sample of an uncertainty set by its coordinates (``q1 = 0.5, q2 = -1``), or by its
    index when it has none (:meth:`UncertaintySet.point <imdob.robust.sets.UncertaintySet>`).

    Examples
    --------
    >>> point_text({"index": 3, "q1": 0.5, "q2": -1.0, "mass": None}), point_text({"index": 3})
    ('q1 = 0.5, q2 = -1', 'index 3')
    """
    return (
        ", ".join(f"{k} = {v:.4g}" for k, v in point.items() if k != "index" and v is not None)
        or f"index {point['index']}"
    )


def _where(local: LocalSearch) -> str:
    """``q = (...)`` and the payload masses of a local search."""
    text = f"q = ({', '.join(f'{x:.4g}' for x in local.q)})"
    if local.payload_masses:
        text += f", payload masses ({', '.join(f'{m:.4g}' for m in local.payload_masses)}) kg"
    return text


def robust_text(result: RobustResult) -> str:
    """What ``imdob lmi`` prints: the Hurwitz scan, the search for a common ``P_psi``, its
    verification, refinement and local search, and the admissible scale.

    Parameters
    ----------
    result : RobustResult
        The result of :func:`imdob.robust.analysis.robust_analysis`.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    u, scan, search = result.uncertainty, result.hurwitz, result.search
    alpha = "(" + ", ".join(f"{a:g}" for a in result.alpha) + ")"
    lines = [
        f"Condition (15) over the {u.name} set (alpha = {alpha}, mu = {gains_text(result.mu)})",
        f"  pairs        {u.description}",
        f"  A_psi Hurwitz on {result.dense.n_samples} pairs: {'yes' if scan.hurwitz else 'no'}  "
        f"(max Re eig = {scan.value:.6g} at {point_text(scan.where)})",
    ]
    local = scan.local
    if local is not None:
        lines.append(
            f"  local search from the {local.starts} worst samples ({local.evaluations} "
            f"evaluations): worst max Re eig = {local.value:.6g} at {_where(local)}; a "
            "search, not a proof"
        )
    lines.append(
        f"  common P_psi on {u.n_samples} pairs: {_FOUND[search.status]} ({search.message})"
    )
    v = result.verification
    if result.feasible and v is not None:
        upper = search.rho_upper
        best = f" (best possible <= {upper:.6g})" if math.isfinite(upper) else ""
        verdict = "(15) holds there" if v.holds else "this P violates (15) there: NOT certified"
        lines += [
            f"  rho = min lambda_min(-(P A + A^T P)) / lambda_max(P) = {search.rho:.6g}{best}; "
            f"V = x^T P x decays like exp(-{search.decay:.4g} t)",
            f"  certificate  P A + A^T P + I <= {result.worst_lmi_eig:.6g} on the searched pairs;"
            f" P_cond = {v.P_max_eig / v.P_min_eig:.4g}",
            f"  verified on {v.lmi.size} denser pairs: margin max lambda_max(P A + A^T P + I)"
            f" = {v.margin:.6g} -> {verdict}",
        ]
    if result.refinement is not None:
        lines.append(f"  refinement   {result.refinement.summary}")
    between = result.lmi_local
    if between is not None:
        found = (
            "no violation found (a search, not a proof)"
            if between.value <= 0
            else "this P violates (15) there: NOT certified"
        )
        lines.append(
            f"  between the samples: local search from the {between.starts} least-margin "
            f"samples ({between.evaluations} evaluations): worst lambda_max(P A + A^T P + I) "
            f"= {between.value:.6g} at {_where(between)}; {found}"
        )
    elif search.status == "inconclusive":
        lines.append(f"  tried        {'; '.join(t['method'] for t in search.tried)}")
    if result.scale is not None:
        limit = result.scale.hurwitz_limit
        lines.append(
            f"  admissible scale (M_s: inertia ratios r -> r^s; s = 1 is the actual arm): "
            f"{result.scale.summary()}; A_psi Hurwitz up to s = "
            f"{'none' if limit is None else format(limit, '.4g')}"
        )
    lines.append(f"  note         {STATEMENT}")
    lines.append(f"  {result.seconds:.2f} s (scan, search, verification)")
    return "\n".join(lines)


def check_text(path: str, check: Mapping[str, Any], description: str) -> str:
    """What ``imdob lmi --check`` prints for a certificate that holds.

    Parameters
    ----------
    path : str
        The certificate file.
    check : mapping
        The result of :func:`imdob.robust.certificate.check_arrays` (``proof``, ``claim``,
        ``detail``).
    description : str
        The pairs it was checked on (the requested set's description).

    Returns
    -------
    str
    """
    return "\n".join(
        [
            f"Certificate {path}: holds ({check['proof']})",
            f"  claim        {check['claim']}",
            f"  pairs        {description}",
            f"  checked      {check['detail']}",
            f"  note         {CHECK_STATEMENT}",
        ]
    )
