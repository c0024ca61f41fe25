"""Defaults of the robustness analysis that the command line states in its help.

Plain constants (no heavy imports), so that ``imdob --help`` stays fast.
"""

from __future__ import annotations

__all__ = ["DEFAULT_TIME_LIMIT", "ROBOT_DENSE", "STATEMENT"]

#: Seconds allowed to each search for ``P_psi`` unless told otherwise (``imdob lmi
#: --time-limit``); the bisection of the admissible scale gets ten times this in all.
DEFAULT_TIME_LIMIT = 60.0

#: Verification (and Hurwitz-scan) samples of a URDF arm's configuration set unless told
#: otherwise (``imdob lmi --dense``): Sobol points, so they hold the searched ones.
ROBOT_DENSE = 4096

#: What condition (15) on the sampled set means for the closed loop (in every result).
STATEMENT = (
    "Condition (15) concerns the fast subsystem A_psi (eq. 14) alone: with it, the theorem "
    "keeps the closed loop in a level set and the tracking error within eps for sigma small "
    "enough, with no bound on sigma given; it says nothing about a particular sigma (check the "
    "closed-loop poles at the scenario's sigma, imdob loop). It holds here for the sampled "
    "pairs, verified on a denser grid, not for every pair of a continuum."
)
