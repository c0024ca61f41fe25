"""One common Lyapunov matrix for many matrices, without an external SDP solver.

Condition (15) of the paper asks for one ``P = P^T > 0`` with ``P A + A^T P <= -I`` for every
``A`` of a (sampled) set. The inequality is homogeneous in ``P``, so it has a solution exactly
when the *eigenvalue problem* (EVP; Boyd et al., *LMIs in System and Control Theory*, 1994,
sec. 2.2)

    t* = max t   subject to   -(P A_k + A_k^T P) >= t I  (k = 1..K),   P >= 0,   tr P = N

has ``t* > 0``: any ``P`` with ``t > 0`` is positive definite (if ``P x = 0`` then
``x^T (P A + A^T P) x = 0``) and ``P / t`` satisfies (15). The EVP is a small semidefinite
program, solved by :func:`imdob.robust.evp.max_margin` (a primal-dual interior-point method
with Nesterov-Todd scaling, NumPy only).

**The alternative.** For the LMI system ``P >= 0``, ``P A_k + A_k^T P + I <= 0`` (k = 1..K),
Lagrange duality gives dual matrices ``Z_0, Z_1, ..., Z_K >= 0`` with ``Z_0 = sum_k (A_k Z_k
+ Z_k A_k^T)``. Exactly one of these holds:

1. a common ``P`` exists (strictly: ``P > 0``, ``P A_k + A_k^T P < 0`` for all ``k``);
2. there are ``Z_k >= 0``, not all zero, with ``G = sum_k (A_k Z_k + Z_k A_k^T) >= 0``.

Why 2 excludes 1 (the direction a certificate uses): for such ``P``, ``0 <= tr(P G) =
sum_k tr((P A_k + A_k^T P) Z_k) < 0``. In floating point only the strong form can be
checked: ``G > 0`` with its smallest eigenvalue above the rounding error of forming it; then
even ``P >= 0, P != 0`` with ``P A_k + A_k^T P <= 0`` is excluded. With ``sum_k tr Z_k = 1``
every feasible ``(P, t)`` of the EVP has ``t <= upper = -N lambda_min(G)``, so ``upper < 0``
is this certificate. ``Z_k`` is stored as a factor ``V_k`` (``Z_k = V_k V_k^T``), which makes
``Z_k >= 0`` hold by construction, not up to rounding. A sample that is not Hurwitz rules out
1 by itself (Lyapunov's theorem); its proof is the inertia theorem (Ostrowski and Schneider,
1962): a symmetric ``H`` with ``H A + A^T H > 0`` has as many positive eigenvalues as ``A`` has
eigenvalues in the right half-plane, so ``H`` with a positive eigenvalue shows ``A`` is not
Hurwitz (``H`` solves ``A^T H + H A = I``). That proof is accepted only when the exact check of
:func:`imdob.robust.certificate.witness_holds` passes; a sample whose computed eigenvalue is
in the right half-plane without such a witness (within rounding of the imaginary axis) makes
the search inconclusive, not a proof.

A set can also be *weakly* infeasible (``t* = 0`` with every sample Hurwitz); then neither
bound can change sign in floating point and the search reports "inconclusive" with both
bounds, the reason and what was tried.

**Conditioning.** ``A_psi`` (eq. 14) mixes internal-model states with weights up to ``mu C(nu,
nu/2)`` and a fast observer mode, so in its own coordinates the best ``P`` has a condition
number beyond 1e15 for ``nu >= 15``. The search runs on ``D^-1 A_k D`` with a diagonal ``D``
of powers of two (:func:`balance`: LAPACK's balancing of ``sum_k |A_k|``, then the diagonal
of the Lyapunov solution of the mean), looking for ``D P D``. Scaling by powers of two is
exact in floating point, and every reported number is computed again in the original
coordinates from ``P`` alone (:func:`lmi_margins`, which equilibrates ``P`` itself).

**Order of work** (:func:`common_lyapunov`): (i) the Hurwitz scan; (ii) cheap candidates,
Lyapunov solutions of the mean matrix, of the least stable sample, the mean of normalised
Lyapunov solutions of spread samples, and any ``P`` given (from a neighbouring scale), each
checked on every sample; (iii) only then the EVP, with constraint generation: solved on a
few samples, the others checked and the most violated added until none is. The EVP is
solved to a relative gap ``tol`` rather than stopped at the first positive margin: a central
``P`` (the largest trace-normalised margin on the active samples) is the one that also holds
between the samples, on the denser verification grid. The search runs with one BLAS thread
(``threadpoolctl``, when installed): on a loaded two-core machine, threaded LAPACK calls on
the Schur complement stalled a ``nu = 21`` search from 4 s to 36 s (measured).

Measured on the paper's configuration set (72 samples, alpha roots at -1): ``nu = 7`` (``N =
16``) certifies in ~0.1 s; ``nu = 15`` and ``nu = 21`` (``N = 32, 44``), inconclusive without
the balancing, certify in a few seconds.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sl

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # optional: without it BLAS keeps its threads (slower on a loaded machine)
    threadpool_limits = None

from imdob._display import Display, Displayed
from imdob._json import finite_or_none
from imdob.robust.certificate import exact_columns, witness_holds
from imdob.robust.evp import EVPSolution, max_margin, symmetrise

__all__ = [
    "CommonLyapunovResult",
    "SearchProgress",
    "balance",
    "common_lyapunov",
    "decay_rates",
    "inertia_solution",
    "lmi_eigenvalues",
    "lmi_margins",
    "lyapunov",
    "spd_extremes",
]

_EPS = float(np.finfo(float).eps)


def lyapunov(A: np.ndarray, Q: np.ndarray | None = None) -> np.ndarray:
    """The solution ``P`` of ``A^T P + P A = -Q`` (default ``Q = I``).

    ``P > 0`` if and only if ``A`` is Hurwitz (for ``Q > 0``). Uses
    :func:`scipy.linalg.solve_continuous_lyapunov` (Bartels-Stewart).

    Examples
    --------
    >>> lyapunov(np.array([[-1.0]]))
    array([[0.5]])
    """
    A = np.asarray(A, dtype=float)
    Q = np.eye(A.shape[0]) if Q is None else np.asarray(Q, dtype=float)
    P = sl.solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """``2^round(log2 x)`` elementwise (positive ``x``): a scaling that is exact in floats."""
    return np.exp2(np.round(np.log2(x)))


def _similar(A: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``D^-1 A_k D`` for ``D = diag(d)``."""
    return A * d[None, :] / d[:, None]


def _positive_part(X: np.ndarray, bound: np.ndarray):
    """Which of the symmetric ``X_k`` are positive definite beyond rounding, and their factors.

    ``bound`` bounds ``|X_k|`` entrywise up to the rounding factor (``|P| |A| + |A^T| |P|``
    for ``X = -(P A + A^T P)``). Each ``X_k`` is equilibrated by powers of two from its own
    diagonal (exact; Sylvester's law keeps the signs of the eigenvalues), ``Xs = E X E``, and
    counts as positive definite when ``lambda_min(Xs)`` exceeds ``8 N eps`` times the
    equilibrated bound. Returns ``(good, e, L)``: the mask, the scalings ``e`` (``K x N``) and
    the Cholesky factors ``L`` of ``Xs`` for the good ones.
    """
    X = symmetrise(X)
    N = X.shape[-1]
    diag = np.diagonal(X, axis1=1, axis2=2)
    positive = np.all(diag > 0, axis=1)
    e = _power_of_two(1.0 / np.sqrt(np.where(diag > 0, diag, 1.0)))
    Xs = e[:, :, None] * X * e[:, None, :]
    rounding = 8 * N * _EPS * np.linalg.norm(e[:, :, None] * bound * e[:, None, :], axis=(1, 2))
    good = positive & (np.linalg.eigvalsh(Xs)[:, 0] > rounding)
    L = np.linalg.cholesky(Xs[good]) if good.any() else np.zeros((0, N, N))
    return good, e, L


def _inverse_top(L: np.ndarray, e: np.ndarray, right: np.ndarray | None = None) -> np.ndarray:
    """``lambda_max(R^T E Xs^-1 E R)`` for ``Xs = L L^T`` (``R = I`` by default), per sample."""
    B = np.linalg.solve(L, e[:, :, None] * (np.eye(L.shape[-1]) if right is None else right))
    return np.linalg.eigvalsh(np.swapaxes(B, 1, 2) @ B)[:, -1]


def lmi_margins(P: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``lambda_min(-(P A_k + A_k^T P))`` for a stack ``A`` of shape ``(K, N, N)``.

    ``P`` may be badly scaled (its entries spread over many decades, as certificates for ``nu
    >= 15`` are): a positive margin is computed as ``1 / lambda_max(X^-1)`` from the Cholesky
    factor of the equilibrated ``X = -(P A + A^T P)``, which keeps its relative accuracy, where
    ``eigvalsh`` alone has an absolute error of ``eps |X|``. A sample whose ``X`` is not
    positive definite by more than the rounding error of forming it gets its plain
    ``lambda_min`` capped at 0: its margin is not certified.

    Examples
    --------
    >>> lmi_margins(np.eye(1), np.array([[[-1.0]], [[-3.0]]]))
    array([2., 6.])
    """
    P = symmetrise(np.asarray(P, dtype=float))
    A = np.asarray(A, dtype=float)
    X = -(P @ A + np.swapaxes(A, 1, 2) @ P)
    aP, aA = np.abs(P), np.abs(A)
    good, e, L = _positive_part(X, aP @ aA + np.swapaxes(aA, 1, 2) @ aP)
    out = np.empty(len(A))
    if good.any():
        out[good] = 1.0 / _inverse_top(L, e[good])
    if (~good).any():
        out[~good] = np.minimum(np.linalg.eigvalsh(symmetrise(X[~good]))[:, 0], 0.0)
    return out


def spd_extremes(P: np.ndarray) -> tuple[float, float]:
    """``(lambda_min, lambda_max)`` of a symmetric ``P``, the smallest accurate when ``P > 0``.

    ``lambda_min = 1 / lambda_max(P^-1)`` from the Cholesky factor of ``P`` equilibrated by
    powers of two: a badly scaled ``P > 0`` (cond 1e14 and more) keeps its relative accuracy,
    where ``eigvalsh`` alone has an absolute error of ``eps lambda_max``. Without a factor the
    plain ``eigvalsh`` value is returned.

    Examples
    --------
    >>> spd_extremes(np.diag([1e-14, 1.0]))
    (1e-14, 1.0)
    """
    P = symmetrise(np.asarray(P, dtype=float))
    w = np.linalg.eigvalsh(P)
    good, e, L = _positive_part(P[None], np.abs(P)[None])
    low = 1.0 / float(_inverse_top(L, e)[0]) if good[0] else float(w[0])
    return low, float(w[-1])


def lmi_eigenvalues(P: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of ``P A_k + A_k^T P`` for a stack ``A`` (``-``:func:`lmi_margins`).

    Examples
    --------
    >>> lmi_eigenvalues(np.eye(1), np.array([[[-1.0]], [[-3.0]]]))
    array([-2., -6.])
    """
    return -lmi_margins(P, A)


def decay_rates(P: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``lambda_min(P^-1/2 (-(P A_k + A_k^T P)) P^-1/2)``: ``V = x^T P x`` decays like ``e^-c t``.

    The generalised eigenvalue of ``(-(P A + A^T P), P)`` is invariant under a change of
    coordinates (unlike ``lambda_min(-(P A + A^T P)) / lambda_max(P)``): ``1 / lambda_max(R^T
    X^-1 R)`` with ``P = R R^T``, both from equilibrated Cholesky factors (accurate for badly
    scaled ``P``). Samples whose ``X`` is not certified positive definite get ``nan``.
    Requires ``P > 0``.

    Examples
    --------
    >>> decay_rates(2 * np.eye(1), np.array([[[-1.0]], [[-3.0]]]))
    array([2., 6.])
    """
    P = symmetrise(np.asarray(P, dtype=float))
    A = np.asarray(A, dtype=float)
    out = np.full(len(A), np.nan)
    positive, p, R = _positive_part(P[None], np.abs(P)[None])
    if not positive[0]:
        return out
    R = R[0] / p[0][:, None]  # P = R R^T
    X = -(P @ A + np.swapaxes(A, 1, 2) @ P)
    aP, aA = np.abs(P), np.abs(A)
    good, e, L = _positive_part(X, aP @ aA + np.swapaxes(aA, 1, 2) @ aP)
    if good.any():
        out[good] = 1.0 / _inverse_top(L, e[good], np.broadcast_to(R, L.shape))
    return out


def balance(A: np.ndarray) -> np.ndarray:
    """A diagonal scaling ``d`` (powers of two) under which ``D^-1 A_k D`` is well balanced.

    LAPACK's balancing (``gebal``, without permutation) of ``sum_k |A_k|``, then, if the mean
    of the balanced matrices is Hurwitz, the diagonal of its Lyapunov solution ``P``:
    ``d_i *= P_ii^(-1/2)``, so that the candidate ``P`` has a unit diagonal.

    Examples
    --------
    >>> A = np.array([[[-1.0, 1e4], [0.0, -2.0]]])
    >>> d = balance(A)
    >>> float(np.abs(A[0] * d[None, :] / d[:, None]).max()) < 1e3
    True
    """
    A = np.asarray(A, dtype=float)
    with np.errstate(invalid="ignore"):  # scipy casts the scalings to int too (> 2^63: nan)
        _, (d, _) = sl.matrix_balance(np.abs(A).sum(axis=0), permute=False, separate=True)
    d = np.asarray(d, dtype=float)
    mean = _similar(A, d).mean(axis=0)
    if np.linalg.eigvals(mean).real.max() < 0:
        P = lyapunov(mean)
        diag = np.diagonal(P)
        if np.all(np.isfinite(diag)) and np.all(diag > 0):
            d = d * _power_of_two(diag**-0.5)
    return d


def inertia_solution(A: np.ndarray) -> np.ndarray | None:
    """``H = H^T`` with ``H A + A^T H = I``, or ``None`` if that equation is (nearly) singular.

    By the inertia theorem, ``H A + A^T H > 0`` makes the number of positive eigenvalues of
    ``H`` equal the number of eigenvalues of ``A`` in the open right half-plane: a positive
    eigenvalue of ``H`` proves that ``A`` is not Hurwitz. The equation is singular when two
    eigenvalues of ``A`` sum to zero (an eigenvalue on the imaginary axis, for one).

    Examples
    --------
    >>> inertia_solution(np.array([[1.0, 0.0], [0.0, -2.0]]))
    array([[ 0.5 ,  0.  ],
           [ 0.  , -0.25]])
    """
    A = np.asarray(A, dtype=float)
    lam = np.linalg.eigvals(A)
    if np.abs(lam[:, None] + lam[None, :]).min() <= 1e-8 * max(np.abs(lam).max(), 1e-300):
        return None
    try:
        H = sl.solve_continuous_lyapunov(A.T, np.eye(len(A)))
    except (np.linalg.LinAlgError, ValueError):
        return None
    H = 0.5 * (H + H.T)
    return H if np.all(np.isfinite(H)) else None


# ------------------------------------------------------------------ the search over a set
@dataclass(frozen=True)
class SearchProgress:
    """One progress report of :func:`common_lyapunov` (for a caller that shows progress).

    Attributes
    ----------
    round : int
        Constraint-generation round.
    iteration : int
        Interior-point iteration within the round.
    lower, upper : float
        Bounds on the EVP value on the active samples.
    active, samples : int
        Samples in the EVP and in the set.
    seconds : float
        Since the search started.
    """

    round: int
    iteration: int
    lower: float
    upper: float
    active: int
    samples: int
    seconds: float


@dataclass(frozen=True, repr=False)
class CommonLyapunovResult(Displayed):
    """Outcome of :func:`common_lyapunov`.

    Attributes
    ----------
    status : str
        ``"feasible"`` (``P`` satisfies ``P A_k + A_k^T P < 0`` for every sample, checked in
        the original coordinates), ``"infeasible"`` (proved: a sample is not Hurwitz, or the
        dual matrices ``Z`` make ``sum_k (A_k Z_k + Z_k A_k^T)`` positive definite) or
        ``"inconclusive"``.
    P : ndarray
        Best ``P`` found, in the original coordinates, scaled to ``lambda_max(P) = 1``.
    margins : ndarray
        ``lambda_min(-(P A_k + A_k^T P))`` for every sample (positive = satisfied), by
        :func:`lmi_margins`.
    rho : float
        ``min(margins)`` (with ``lambda_max(P) = 1``).
    rho_upper : float
        Certified upper bound on the best ``rho`` over all ``P`` (``inf`` if not computed).
    trace_lower, trace_upper : float
        Bounds on the trace-normalised EVP value in the balanced coordinates: ``lower > 0``
        certifies, ``upper < 0`` refutes.
    active : tuple of int
        Samples the final EVP was solved on (the others were checked).
    Z : ndarray
        Dual matrices of the EVP on its active samples, in the original coordinates (``Z_k >
        0``, ``sum tr Z_k = 1``).
    phase1_active : tuple of int
        The samples of ``Z``.
    unstable : tuple of int
        Samples that are not Hurwitz (any one of them rules out a common ``P``).
    least_stable : int
        The sample with the largest real part of an eigenvalue.
    iterations, rounds : int
        Interior-point iterations and constraint-generation rounds.
    seconds : float
    message : str
    proof : str
        ``"certificate"`` (``P``), ``"dual"`` (``Z``), ``"non_hurwitz"`` or ``""`` (none).
    reason : str
        Why the search is inconclusive (empty otherwise).
    scaling : ndarray of int
        ``log2`` of the diagonal balancing ``D`` the search ran in.
    Z_factor : ndarray
        ``V_k`` with ``Z_k = V_k V_k^T``, shape ``(len(phase1_active), N, N)``.
    witness : ndarray or None
        ``H`` with ``H A_k + A_k^T H > 0`` and a positive eigenvalue, for ``k =
        least_stable`` when it is proved not Hurwitz (exact check, :func:`inertia_solution`
        or the caller's ``witness``).
    decay : float
        ``min_k`` of :func:`decay_rates` for ``P`` when feasible (else ``nan``).
    tried : tuple of dict
        What was tried, in order: each cheap candidate with its smallest margin (balanced
        coordinates, ``lambda_max(P) = 1``) and the samples it violates, then the
        interior-point search with its rounds, iterations, bounds and status.
    """

    status: str
    P: np.ndarray
    margins: np.ndarray
    rho: float
    rho_upper: float
    trace_lower: float
    trace_upper: float
    active: tuple[int, ...]
    Z: np.ndarray = field(repr=False)
    phase1_active: tuple[int, ...] = ()
    unstable: tuple[int, ...] = ()
    least_stable: int = 0
    iterations: int = 0
    rounds: int = 0
    seconds: float = 0.0
    message: str = ""
    proof: str = ""
    reason: str = ""
    scaling: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int), repr=False)
    Z_factor: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)), repr=False)
    witness: np.ndarray | None = field(default=None, repr=False)
    decay: float = float("nan")
    tried: tuple[dict[str, Any], ...] = ()

    @property
    def found(self) -> bool:
        """Whether a common ``P`` was found (and checked on every sample)."""
        return self.status == "feasible"

    @property
    def worst(self) -> int:
        """The sample that decides: least stable if one is not Hurwitz, else smallest margin."""
        return self.least_stable if self.unstable else int(np.argmin(self.margins))

    def _display(self) -> Display:
        proof = f" (proof: {self.proof})" if self.proof else ""
        return f"common Lyapunov search on {self.margins.size} samples", [
            ("status", self.status + proof),
            ("smallest margin rho", self.rho),
            ("message", self.message or self.reason),
            ("iterations, rounds", (self.iterations, self.rounds)),
            ("seconds", self.seconds),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no matrices)."""
        return {
            "status": self.status,
            "found": self.found,
            "proof": self.proof or None,
            "reason": self.reason or None,
            "rho": self.rho,
            "rho_upper": finite_or_none(self.rho_upper),
            "decay_rate": finite_or_none(self.decay),
            "trace_margin_lower": finite_or_none(self.trace_lower),
            "trace_margin_upper": finite_or_none(self.trace_upper),
            "worst_sample": self.worst,
            "active": list(self.active),
            "unstable": list(self.unstable),
            "iterations": self.iterations,
            "rounds": self.rounds,
            "scaling_log2": [int(v) for v in self.scaling],
            "tried": [dict(t) for t in self.tried],
            "seconds": self.seconds,
            "message": self.message,
        }


@dataclass(frozen=True)
class _Phase:
    solution: EVPSolution
    active: list[int]
    lower: float  # margin of solution.P over all samples (balanced coordinates)
    iterations: int
    rounds: int

    def record(self) -> dict[str, Any]:
        sol = self.solution
        return {
            "method": "interior-point EVP with constraint generation",
            "rounds": self.rounds,
            "iterations": self.iterations,
            "active": len(self.active),
            "lower": finite_or_none(self.lower),
            "upper": finite_or_none(sol.upper),
            "status": sol.status,
        }


def common_lyapunov(
    A: np.ndarray,
    *,
    tol: float = 1e-3,
    initial: int | None = None,
    batch: int | None = None,
    max_rounds: int = 30,
    time_limit: float | None = None,
    candidates: Sequence[np.ndarray] = (),
    progress: Callable[[SearchProgress], None] | None = None,
    real: np.ndarray | None = None,
    witness: Callable[[int], np.ndarray | None] | None = None,
) -> CommonLyapunovResult:
    """Search one ``P > 0`` with ``P A_k + A_k^T P < 0`` for all ``k`` (condition (15)).

    See the module docstring for the order of work (Hurwitz scan, cheap candidates, EVP with
    constraint generation in balanced coordinates) and for the proofs either way. Each EVP
    stops at its first proof (``lower > 0`` or ``upper < 0`` in the balanced coordinates):
    that iterate lies on the central path, away from the boundary of ``P >= 0``, and keeps the
    best decay rate (measured: solving to optimality lowered :func:`decay_rates` up to 10^4-fold
    for ``nu = 21``). A proof that does not survive the check in the original coordinates
    (rounding) is sharpened by solving the same samples to the relative gap ``tol``.

    Parameters
    ----------
    A : ndarray, shape (K, N, N)
        The sampled matrices (e.g. ``A_psi`` over an uncertainty set).
    tol : float
        Relative duality gap of the sharpening EVP.
    initial, batch : int, optional
        Spread samples in the first EVP (default ``max(8, K / 16)``), and most violated
        samples added per round (default ``max(8, initial / 2)``; at least, the batch grows
        with the active set). Measured on 512 seven-joint pairs: 32 and 16 took 21 s and
        three rounds, 8 and 8 took 37 s and five.
    max_rounds : int
        Constraint-generation rounds at most.
    time_limit : float, optional
        Seconds after which no further interior-point iteration starts; the search then
        reports what it has proved so far (``"inconclusive"`` if nothing). Default: none.
    candidates : sequence of ndarray, optional
        Further ``P`` to try first (e.g. the certificate of a neighbouring set).
    progress : callable, optional
        Called with a :class:`SearchProgress` after every interior-point iteration.
    real : ndarray, shape (K,), optional
        ``max Re eig(A_k)`` computed more accurately than ``eig`` of the stack can (e.g.
        :func:`imdob.robust.spectrum.max_real`); default ``eig`` of ``A``.
    witness : callable, optional
        ``witness(k)``: an instability witness ``H`` of sample ``k`` that passed the exact
        check, or ``None``; default :func:`inertia_solution` of ``A[k]`` checked exactly
        against the float matrix ``A[k]``.

    Returns
    -------
    CommonLyapunovResult

    Examples
    --------
    ``[[-1, a], [0, -1]]`` and its transpose share a ``P`` iff ``a < 2`` (then ``P = I`` has
    ``rho = 2 - a``):

    >>> pair = lambda a: np.array([[[-1.0, a], [0.0, -1.0]], [[-1.0, 0.0], [a, -1.0]]])
    >>> res = common_lyapunov(pair(1.0))
    >>> res.status, res.proof, bool(res.rho > 0)
    ('feasible', 'certificate', True)
    >>> res = common_lyapunov(pair(3.0))
    >>> res.status, res.proof
    ('infeasible', 'dual')
    """
    limit = contextlib.nullcontext() if threadpool_limits is None else threadpool_limits(1)
    with limit:
        return _common_lyapunov(
            np.asarray(A, dtype=float), tol, initial, batch, max_rounds, time_limit,
            candidates, progress, real, witness,
        )  # fmt: skip


def _checked_witness(A: np.ndarray) -> np.ndarray | None:
    """:func:`inertia_solution` of ``A`` if it proves, exactly, that ``A`` is not Hurwitz."""
    H = inertia_solution(A)
    return H if H is not None and witness_holds(H, exact_columns(A))[0] else None


def _common_lyapunov(
    A, tol, initial, batch, max_rounds, time_limit, candidates, progress, real, witness_of
) -> CommonLyapunovResult:
    start = time.perf_counter()
    deadline = None if time_limit is None else start + time_limit
    K = A.shape[0]
    initial = max(8, K // 16) if initial is None else initial
    batch = max(8, initial // 2) if batch is None else batch
    real = np.linalg.eigvals(A).real.max(axis=1) if real is None else np.asarray(real, float)
    unstable = tuple(int(k) for k in np.flatnonzero(real >= 0))
    least = int(np.argmax(real))  # the least stable sample: the witness when not Hurwitz
    d = balance(A)
    As = _similar(A, d)
    # A scalar scaling changes nothing but the units of the margins.
    unit = max(float(np.abs(np.linalg.eigvalsh(As + np.swapaxes(As, 1, 2))).max()) / 2, 1e-300)
    As = As / unit
    tried: list[dict[str, Any]] = []
    P0 = _best_candidate(As, real, [d[:, None] * P * d[None, :] for P in candidates], tried)
    phases: list[_Phase] = []
    outcome = _Outcome.of(A, d, None if P0 is None else P0, None)
    if not unstable:
        report = _reporter(progress, start, K)
        first = _initial_samples(As, real, P0, initial)
        phases.append(_generate(As, first, batch, max_rounds, P0, tol, True, deadline, report))
        outcome = _Outcome.of(A, d, phases[-1].solution.P, phases[-1])
        if not outcome.proved and (phases[-1].lower > 0 or phases[-1].solution.upper < 0):
            sharp = _generate(
                As, phases[-1].active, batch, max_rounds, phases[-1].solution.P, tol, False,
                deadline, report,
            )  # fmt: skip
            phases.append(sharp)
            outcome = _Outcome.of(A, d, sharp.solution.P, sharp)
        tried += [phase.record() for phase in phases]
    decision = phases[-1] if phases else None
    status, proof, reason = "inconclusive", "", ""
    witness = None
    if unstable:
        witness = _checked_witness(A[least]) if witness_of is None else witness_of(least)
    if unstable and witness is not None:
        status, proof = "infeasible", "non_hurwitz"
        message = (
            f"sample {least} is not Hurwitz (max real eigenvalue {real[least]:.3g} >= 0; "
            "witness H checked in exact arithmetic), so no P > 0 with P A + A^T P < 0 exists "
            "for it"
        )
    elif unstable:
        reason = (
            f"sample {least} has the computed eigenvalue real part {real[least]:.3g} >= 0, but no "
            "instability witness H survives the exact check (within rounding of the imaginary "
            "axis, or H A + A^T H = I singular)"
        )
        message = f"no certificate either way: {reason}"
    elif outcome.dual:
        status, proof = "infeasible", "dual"
        message = (
            "no common P exists for these samples: the dual matrices Z >= 0 on samples "
            f"{decision.active} make sum_k (A_k Z_k + Z_k A_k^T) positive definite"
        )
    elif outcome.feasible:
        status, proof = "feasible", "certificate"
        message = f"P satisfies P A + A^T P < 0 on all {K} samples (checked directly)"
    else:
        reason = _reason(decision, time_limit)
        message = f"no certificate either way: {reason}"
    trace = (decision.lower, decision.solution.upper) if decision else (-np.inf, np.inf)
    active = tuple(decision.active) if decision else ()
    P, margins = outcome.P, outcome.margins
    return CommonLyapunovResult(
        status=status,
        P=P,
        margins=margins,
        rho=float(margins.min()),
        rho_upper=_rho_upper(A[list(active)], outcome.Z) if status == "feasible" else np.inf,
        trace_lower=float(trace[0]),
        trace_upper=float(trace[1]),
        active=active,
        Z=outcome.Z,
        phase1_active=active,
        unstable=unstable,
        least_stable=least,
        iterations=sum(phase.iterations for phase in phases),
        rounds=sum(phase.rounds for phase in phases),
        seconds=time.perf_counter() - start,
        message=message,
        proof=proof,
        reason=reason,
        scaling=np.round(np.log2(d)).astype(int),
        Z_factor=outcome.V,
        witness=witness,
        decay=float(decay_rates(P, A).min()) if status == "feasible" else float("nan"),
        tried=tuple(tried),
    )


@dataclass(frozen=True)
class _Outcome:
    """A phase's ``P`` and dual, mapped to the original coordinates and checked there."""

    P: np.ndarray
    margins: np.ndarray
    Z: np.ndarray
    V: np.ndarray
    dual: bool

    @property
    def feasible(self) -> bool:
        return bool(self.margins.min() > 0)

    @property
    def proved(self) -> bool:
        return self.feasible or self.dual

    @classmethod
    def of(cls, A: np.ndarray, d: np.ndarray, Ps: np.ndarray | None, phase: _Phase | None):
        Ps = np.eye(len(d)) if Ps is None else Ps
        P = symmetrise(Ps / d[:, None] / d[None, :])
        P = P / np.linalg.eigvalsh(P)[-1]
        Z, V = _dual_in_original(phase, d)
        dual = phase is not None and phase.solution.upper < 0 and _dual_holds(A, phase, V)
        return cls(P, lmi_margins(P, A), Z, V, dual)


def _reporter(progress, start: float, samples: int):
    """``report(round, active)`` -> a ``max_margin`` progress callback (or ``None``)."""
    if progress is None:
        return None

    def report(round_: int, active: int):
        def call(iteration: int, lower: float, upper: float) -> None:
            seconds = time.perf_counter() - start
            progress(SearchProgress(round_, iteration, lower, upper, active, samples, seconds))

        return call

    return report


def _generate(A, active, batch, max_rounds, P0, tol, decide, deadline, report) -> _Phase:
    """Constraint generation around :func:`max_margin`: solve on ``active``, check all, add.

    Samples that violate the active set's ``P`` are added (the ``batch`` most violated, more
    as the active set grows) until none does; while no ``P`` is feasible on the active set,
    those below its margin are added, which sharpens a dual proof.
    """
    active = sorted(active)
    iterations = rounds = 0
    while True:
        rounds += 1
        sol = max_margin(
            A[active], P0=P0, tol=tol, decide=decide, deadline=deadline,
            progress=None if report is None else report(rounds, len(active)),
        )  # fmt: skip
        iterations += sol.iterations
        margins = _plain_margins(sol.P, A)
        threshold = 0.0 if sol.lower > 0 else sol.lower - tol * abs(sol.lower)
        worse = [int(k) for k in np.argsort(margins) if margins[k] < threshold]
        worse = [k for k in worse if k not in active][: max(batch, len(active) // 2)]
        stop = sol.status in ("stalled", "time_limit") or rounds >= max_rounds
        if sol.upper < 0 or not worse or stop:
            return _Phase(sol, active, float(margins.min()), iterations, rounds)
        active = sorted(active + worse)
        if sol.lower > 0:
            P0 = sol.P  # strictly feasible on the old samples: a good start


def _plain_margins(P: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``lambda_min(-(P A_k + A_k^T P))`` in the (balanced) coordinates given."""
    return np.linalg.eigvalsh(-(P @ A + np.swapaxes(A, 1, 2) @ P))[:, 0]


def _best_candidate(A, real, given, tried) -> np.ndarray | None:
    """The cheap candidates, each checked on every sample; the best (largest margin) or ``None``.

    Records each in ``tried`` with its smallest margin (``lambda_max(P) = 1``) and the number
    of samples it violates.
    """
    K = len(A)
    named: list[tuple[str, np.ndarray]] = [("given P", P) for P in given]
    stable = real < 0
    mean = A.mean(axis=0)
    # A candidate is a guess checked on every sample below: scipy's warning that it perturbed
    # a nearly singular Lyapunov equation (a float A_psi at huge mu) changes nothing.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if np.linalg.eigvals(mean).real.max() < 0:
            named.append(("Lyapunov P of the mean A", lyapunov(mean)))
        if stable.any():
            least = int(np.flatnonzero(stable)[np.argmax(real[stable])])
            named.append(("Lyapunov P of the least stable A", lyapunov(A[least])))
            picks = np.unique(np.linspace(0, K - 1, min(K, 16)).round().astype(int))
            solutions = [lyapunov(A[k]) for k in picks if stable[k]]
            if solutions:
                average = np.sum([P / np.trace(P) for P in solutions], axis=0)
                named.append((f"mean of {len(solutions)} normalised Lyapunov P", average))
    best, best_margin = None, -np.inf
    for name, P in named:
        P = symmetrise(np.asarray(P, dtype=float))
        w = np.linalg.eigvalsh(P) if np.all(np.isfinite(P)) else np.array([-1.0])
        if w[0] <= 0:
            tried.append({"method": name, "min_margin": None, "violated": K})
            continue
        margins = _plain_margins(P / w[-1], A)
        tried.append(
            {"method": name, "min_margin": float(margins.min()),
             "violated": int(np.count_nonzero(margins <= 0))}
        )  # fmt: skip
        if margins.min() > best_margin:
            best, best_margin = P / w[-1], float(margins.min())
    return best


def _initial_samples(A: np.ndarray, real: np.ndarray, P0, count: int) -> list[int]:
    """Evenly spread samples, the least stable ones, and those most violated by ``P0``."""
    K, N = A.shape[0], A.shape[1]
    spread = set(np.linspace(0, K - 1, min(K, count)).round().astype(int).tolist())
    extra = max(1, count // 4)
    worst = np.argsort(_plain_margins(np.eye(N) if P0 is None else P0, A))[:extra]
    least = np.argsort(real)[::-1][:extra]
    return sorted(spread | {int(k) for k in worst} | {int(k) for k in least})


def _dual_in_original(phase: _Phase | None, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Z_k = D Z~_k D`` (normalised to ``sum tr Z_k = 1``) and factors ``V_k = D chol(Z~_k)``."""
    if phase is None:
        return np.zeros((0, len(d), len(d))), np.zeros((0, len(d), len(d)))
    Zs = phase.solution.Z
    try:
        Vs = np.linalg.cholesky(Zs)
    except np.linalg.LinAlgError:  # not an interior point after all: no factor, no proof
        w, U = np.linalg.eigh(Zs)
        Vs = U * np.sqrt(np.clip(w, 0.0, None))[:, None, :]
    V = d[None, :, None] * Vs
    Z = V @ np.swapaxes(V, 1, 2)
    total = np.trace(Z, axis1=1, axis2=2).sum()
    return Z / total, V / np.sqrt(total)


def _dual_holds(A: np.ndarray, phase: _Phase, V: np.ndarray) -> bool:
    """``sum_k (A_k Z_k + Z_k A_k^T) > 0`` beyond rounding, in the original coordinates."""
    Aa = A[phase.active]
    AV = Aa @ V
    G = symmetrise((AV @ np.swapaxes(V, 1, 2)).sum(axis=0)) * 2.0
    diag = np.diagonal(G)
    if not np.all(diag > 0):
        return False
    g = _power_of_two(diag**-0.5)
    Gs = g[:, None] * G * g[None, :]
    bound = (
        8
        * len(G)
        * _EPS
        * np.linalg.norm(
            g[:, None] * (np.abs(Aa) @ np.abs(V) @ np.abs(np.swapaxes(V, 1, 2))).sum(0) * g[None, :]
        )
    )
    return bool(np.linalg.eigvalsh(Gs)[0] > bound)


def _rho_upper(A: np.ndarray, Z: np.ndarray) -> float:
    """Certified bound on the best ``rho`` in the original coordinates (weak duality).

    For ``0 <= P <= I`` with ``-(P A_k + A_k^T P) >= t I`` and any ``Z_k >= 0`` with ``sum tr
    Z_k = 1``: ``t <= tr(P (-G)) <= tr((-G)_+)``, ``G = sum_k (A_k Z_k + Z_k A_k^T)``; ``Z``
    is the search's dual in the original coordinates (not optimal for this bound, so it may
    be loose), and the bound is widened by the rounding error of ``eigvalsh``.
    """
    G = symmetrise((A @ Z + Z @ np.swapaxes(A, 1, 2)).sum(axis=0))
    w = np.linalg.eigvalsh(G)
    return float(np.clip(-w, 0.0, None).sum() + len(G) ** 2 * _EPS * np.abs(w).max())


def _reason(phase: _Phase | None, time_limit: float | None) -> str:
    """Why the decision phase proved nothing, with its bounds."""
    if phase is None:
        return "no interior-point phase ran"
    sol = phase.solution
    bounds = (
        f"the trace-normalised margin (balanced coordinates) is in [{phase.lower:.3g}, "
        f"{sol.upper:.3g}] on {len(phase.active)} samples after {phase.iterations} iterations"
    )
    if sol.status == "time_limit":
        return f"{bounds}: the time limit of {time_limit:g} s was reached"
    if sol.upper < 0:
        return (
            f"{bounds}: the dual certificate does not survive the check in the original coordinates"
        )
    if sol.status == "stalled":
        return f"{bounds}: the interior-point method stalled (the floating-point floor: t* ~ 0)"
    return f"{bounds} ({sol.status} after {phase.rounds} rounds)"
