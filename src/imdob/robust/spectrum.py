"""Eigenvalues of ``A_psi`` (eq. 14) that keep their accuracy at any ``mu``, and witnesses.

``A_psi`` has entries of size ``mu alpha_i`` and ``mu (M^-1 + M_bar^-1)``, ``n`` eigenvalues of
size ``mu`` and ``n nu`` of size 1, and the small ones decide whether it is Hurwitz. A plain
``eig`` (QR) has a backward error of ``eps ||A_psi||``, so it moves the small eigenvalues by
about ``eps mu max(alpha)``: for the paper's arm at ``mu = 1e20`` it gives ``max Re eig =
+1.6e4`` where eq. (14) built in 80-digit arithmetic gives ``-0.445``.

In the coordinates ``(eta, z = mu xi)`` the matrix is a singularly perturbed system with
``eps = 1 / mu``::

    [[A11, A12], [mu A21, mu A22]],   A11 = I_n (x) A_nu,  A12 = I_n (x) alpha^fl,
                                      A21 = -(M^-1 (x) C_nu),  A22 = -(M^-1 + M_bar^-1).

Chang's transformation ``w = z + L x``, with ``L`` solving ``A22 L = A21 + eps L (A11 - A12
L)``, makes it block triangular, ``[[A_s, A12], [0, A_f]]`` with ``A_s = A11 - A12 L`` and
``A_f = mu (A22 + eps L A12)``, so ``eig(A_psi) = eig(A_s) + eig(A_f)``, each computed on a
matrix of its own scale. ``L`` is found by the fixed-point iteration from ``A22^-1 A21``;
any solution gives the same exact similarity, and the iteration converged for the paper's
arm from ``mu = 50`` (13 iterations) to ``mu = 1e20`` (one), agreeing with 80-digit
arithmetic to 1e-15. A pair where it does not converge (small ``mu``, where ``A_psi`` has no
large entries) gets the plain ``eig`` of ``A_psi``.

:func:`instability_witness` builds the inertia-theorem witness ``H`` for a pair that is not
Hurwitz in the same block form and returns it only when the exact rational check of
:func:`imdob.robust.certificate.witness_holds` accepts it against eq. (14) of the pair's
numbers: a "not Hurwitz" proof is never a rounding artefact.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.observer.fast_matrix import A_psi
from imdob.robust.certificate import exact_a_psi, witness_holds
from imdob.robust.lyapunov import inertia_solution

if TYPE_CHECKING:
    from imdob.robust.sets import UncertaintySet

__all__ = ["eigenvalues", "instability_witness", "max_real", "search_evidence"]

_EPS = float(np.finfo(float).eps)
#: Iterations of the fixed point for ``L`` at most (each step shrinks the error like ``1 / mu``).
_ITERATIONS = 100


def _blocks(
    M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A11, A12`` (shared) and ``A21, A22`` (per pair) of the ``(eta, mu xi)`` coordinates."""
    a = np.asarray(alpha, dtype=float)
    n, nu = M.shape[-1], a.size
    M_inv = np.linalg.inv(M)
    A11 = np.kron(np.eye(n), np.eye(nu, k=1))
    A12 = np.kron(np.eye(n), a[::-1].reshape(nu, 1))
    A21 = -(M_inv[..., :, :, None] * np.eye(1, nu)[0]).reshape(*M.shape[:-2], n, n * nu)
    A22 = -(M_inv + np.linalg.inv(M_bar))
    return A11, A12, A21, A22


def _separation(
    M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float], mu: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A_s``, ``A_f`` and ``L`` of Chang's transformation per pair, and where it converged.

    The fixed point is iterated on each pair until its step is below rounding, and given up
    where a step does not at least halve the one before (no separation of time scales to
    speak of: plain ``eig`` is accurate there); ``A_s``, ``A_f`` and ``L`` of those pairs are
    meaningless.
    """
    A11, A12, A21, A22 = _blocks(M, M_bar, alpha)
    eps = 1.0 / mu
    L = np.linalg.solve(A22, A21)
    converged = np.zeros(L.shape[0], dtype=bool)
    previous = np.full(L.shape[0], np.inf)
    active = np.arange(L.shape[0])
    with np.errstate(all="ignore"):
        for _ in range(_ITERATIONS):
            if active.size == 0:
                break
            old = L[active]
            new = np.linalg.solve(A22[active], A21[active] + eps * old @ (A11 - A12 @ old))
            change = np.abs(new - old).max(axis=(1, 2))
            done = np.isfinite(change) & (change <= 8 * _EPS * np.abs(new).max(axis=(1, 2)))
            contracting = np.isfinite(change) & (change <= 0.5 * previous[active])
            L[active], previous[active] = new, change
            converged[active[done]] = True
            active = active[~done & contracting]
        return A11 - A12 @ L, mu * (A22 + eps * L @ A12), L, converged


def eigenvalues(M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float], mu: float) -> np.ndarray:
    """Eigenvalues of ``A_psi`` for a stack of pairs, accurate at any ``mu``.

    Parameters
    ----------
    M, M_bar : ndarray, shape (K, n, n)
        Actual and model inertias (symmetric positive definite).
    alpha : sequence of float
        ``(alpha_1, ..., alpha_nu)``.
    mu : float
        Observer gain.

    Returns
    -------
    ndarray, shape (K, n (nu + 1)), complex
        Slow eigenvalues first, then the fast ones (unordered where plain ``eig`` was used).

    Examples
    --------
    ``n = 1``, ``nu = 2``, ``mu = 1e20`` (60-digit arithmetic: ``-1/3 +- 0.9428090j`` and
    ``-1.5e20``; ``eig`` of ``A_psi`` gives ``-1/3 +- 0.934j``):

    >>> lam = eigenvalues(np.array([[[2.0]]]), np.array([[[1.0]]]), [3.0, 2.0], 1e20)
    >>> np.round(lam[0, :2], 7), float(lam[0, 2].real)
    (array([-0.3333333+0.942809j, -0.3333333-0.942809j]), -1.5e+20)
    """
    M, M_bar = np.asarray(M, dtype=float), np.asarray(M_bar, dtype=float)
    A = A_psi(M, M_bar, alpha, mu)  # validates the pairs, alpha and mu
    slow, fast, _, converged = _separation(M, M_bar, alpha, mu)
    out = np.empty(A.shape[:2], dtype=complex)
    if converged.any():
        out[converged] = np.concatenate(
            [np.linalg.eigvals(slow[converged]), np.linalg.eigvals(fast[converged])], axis=1
        )
    if (~converged).any():
        out[~converged] = np.linalg.eigvals(A[~converged])
    return out


def max_real(M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float], mu: float) -> np.ndarray:
    """``max Re eig(A_psi)`` per pair (:func:`eigenvalues`), shape ``(K,)``."""
    return eigenvalues(M, M_bar, alpha, mu).real.max(axis=1)


def instability_witness(
    M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float], mu: float
) -> np.ndarray | None:
    """``H = H^T`` proving that ``A_psi`` of one pair is not Hurwitz, or ``None``.

    In the block form of the module docstring, ``H_b = diag(H_s, c H_f)`` with ``H_s A_s +
    A_s^T H_s = I``, ``H_f A_f + A_f^T H_f = I`` and ``c > ||H_s A12||^2`` has ``H_b A_b +
    A_b^T H_b > 0``; mapped back to the ``psi`` coordinates by the transformation and the
    scaling of ``xi`` it is the witness (without a converged separation: the Lyapunov
    solution of ``A_psi`` itself). Returned only if :func:`~imdob.robust.certificate.
    witness_holds` accepts it in exact arithmetic, so ``None`` means "not proved unstable":
    the eigenvalue nearest the axis is within rounding of it, or the equation is singular.

    Parameters
    ----------
    M, M_bar : ndarray, shape (n, n)
        One pair.
    alpha, mu
        As for :func:`eigenvalues`.

    Returns
    -------
    ndarray or None
    """
    M, M_bar = np.asarray(M, dtype=float), np.asarray(M_bar, dtype=float)
    slow, fast, L, converged = _separation(M[None], M_bar[None], alpha, mu)
    if converged[0]:
        n_slow = slow.shape[-1]
        H_s, H_f = inertia_solution(slow[0]), inertia_solution(fast[0])
        if H_s is None or H_f is None:
            return None
        coupling = H_s @ _blocks(M, M_bar, alpha)[1]
        c = 2.0 * float(np.linalg.norm(coupling, 2)) ** 2 + 1.0
        T = np.eye(len(M) + n_slow)
        T[n_slow:, :n_slow] = L[0]  # (x, w) = T (x, z)
        H_b = np.zeros_like(T)
        H_b[:n_slow, :n_slow], H_b[n_slow:, n_slow:] = H_s, c * H_f
        scaling = np.concatenate([np.ones(n_slow), np.full(len(M), float(mu))])  # z = mu xi
        H = scaling[:, None] * (T.T @ H_b @ T) * scaling[None, :]
    else:
        H = inertia_solution(A_psi(M, M_bar, alpha, mu))
        if H is None:
            return None
    H = 0.5 * (H + H.T)
    return H if witness_holds(H, exact_a_psi(M, M_bar, alpha, mu))[0] else None


def search_evidence(
    uncertainty: UncertaintySet, alpha: Sequence[float], mu: float
) -> dict[str, Any]:
    """``real`` and ``witness`` for :func:`~imdob.robust.lyapunov.common_lyapunov` on a set.

    The accurate ``max Re eig`` of every pair and a function giving the exactly checked
    witness of one, so that the search's verdict on a sample that is not Hurwitz rests on
    eq. (14) of its numbers rather than on ``eig`` of the rounded ``A_psi``.
    """
    M, M_bar = uncertainty.M, uncertainty.M_bar
    return {
        "real": max_real(M, M_bar, alpha, mu),
        "witness": lambda k: instability_witness(M[k], M_bar[k], alpha, mu),
    }
