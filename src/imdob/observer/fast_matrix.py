"""The fast-subsystem matrix ``A_psi`` of eq. (14), for one inertia pair or a stack of them.

With ``xi = (zeta - q') / sigma`` the closed loop is a singular perturbation whose fast part
``psi = (eta~, xi~)`` obeys ``sigma psi' = A_psi psi + ...`` with

    A_psi = [[ I_n (x) A_nu,        K (x) alpha^fl         ],
             [ -(M^-1 (x) C_nu),    -(M^-1 + M_bar^-1) K   ]],

of size ``n (nu + 1)``, with ``K = diag(mu_1, ..., mu_n)`` the observer's gains (``K = mu I``
in the paper). With ``D = (K / mu_0)^(1/2)`` for any ``mu_0 > 0`` it is similar, by
``T = diag(D^-1 (x) I_nu, D)``, to the matrix of the scalar gain ``mu_0`` for the scaled pair
``(D^-1 M D^-1, D^-1 M_bar D^-1)`` (docs/theory.md, section 14; :func:`scaled_pairs`).
:mod:`imdob.robust.analysis` scans it over uncertainty sets and checks condition (15);
:mod:`imdob.loop.fast` compares it with the fast poles of the linear loop.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from imdob.errors import InputError, require_positive
from imdob.observer.filter import output_row, shift_matrix, validate_alpha

#: Relative asymmetry tolerated in an inertia matrix.
_SYMMETRY_RTOL = 1e-10


def A_psi(
    M: np.ndarray, M_bar: np.ndarray, alpha: Sequence[float], mu: float | Sequence[float]
) -> np.ndarray:
    """The fast-subsystem matrix of eq. (14) for one pair or a stack of pairs.

    Parameters
    ----------
    M, M_bar : array_like, shape (n, n) or (K, n, n)
        Actual and model inertia, symmetric positive definite.
    alpha : sequence of float
        ``(alpha_1, ..., alpha_nu)``; ``p_alpha`` must be Hurwitz.
    mu : float or sequence of float
        Observer gain, ``Lambda = M_bar^-1 K`` with ``K = mu I`` or ``diag(mu)``; ``> 0``.

    Returns
    -------
    ndarray, shape (n (nu + 1), n (nu + 1)) or (K, ...)
        States ordered ``(eta^1, ..., eta^n, xi)``, ``eta^i`` of length ``nu``.

    Examples
    --------
    >>> A = A_psi([[2.0]], [[1.0]], [1.0, 2.0], 3.0)   # n = 1, nu = 2
    >>> A
    array([[ 0. ,  1. ,  6. ],
           [ 0. ,  0. ,  3. ],
           [-0.5, -0. , -4.5]])
    """
    a = validate_alpha(alpha)
    K = np.array([require_positive("mu", m) for m in np.atleast_1d(np.asarray(mu, dtype=float))])
    M = validate_inertia("M", M)
    M_bar = validate_inertia("M_bar", M_bar)
    if M.shape != M_bar.shape:
        raise InputError.rule("M_bar", f"have the shape of M {M.shape}", M_bar.shape)
    n, nu = M.shape[-1], a.size
    if K.size not in (1, n):
        raise InputError.rule("mu", f"be one number or have one entry per joint ({n})", K.tolist())
    K = np.broadcast_to(K, (n,))
    batch = M.shape[:-2]
    M_inv, M_bar_inv = _spd_inverse(M), _spd_inverse(M_bar)
    out = np.zeros((*batch, n * (nu + 1), n * (nu + 1)))
    out[..., : n * nu, : n * nu] = np.kron(np.eye(n), shift_matrix(nu))
    out[..., : n * nu, n * nu :] = np.kron(np.diag(K), a[::-1].reshape(nu, 1))
    out[..., n * nu :, : n * nu] = -(M_inv[..., :, :, None] * output_row(nu)[0]).reshape(
        *batch, n, n * nu
    )
    out[..., n * nu :, n * nu :] = -(M_inv + M_bar_inv) * K
    return out


def scaled_pairs(
    M: np.ndarray, M_bar: np.ndarray, mu: float | Sequence[float]
) -> tuple[np.ndarray, np.ndarray, float]:
    """The scalar-gain problem equivalent to per-joint gains: ``(D^-1 M D^-1, D^-1 M_bar D^-1,
    mu_0)`` with ``mu_0 = max(mu)`` and ``D = (diag(mu) / mu_0)^(1/2)`` (module docstring).

    ``A_psi`` of the result is similar to ``A_psi(M, M_bar, alpha, mu)`` (the same eigenvalues;
    ``P`` satisfies (15) for one exactly when ``T^T P T`` does for the other), so every
    scalar-gain check (Hurwitz scans, the ``P_psi`` search and its exact certificates) covers
    per-joint gains unchanged. Equal gains give the pairs themselves, bit for bit.

    Parameters
    ----------
    M, M_bar : ndarray, shape (..., n, n)
    mu : float or sequence of float

    Returns
    -------
    tuple
        The scaled ``M``, ``M_bar`` and ``mu_0``.

    Examples
    --------
    >>> M, Mb = np.diag([2.0, 0.5]), np.eye(2)
    >>> Ms, Mbs, mu0 = scaled_pairs(M, Mb, [50.0, 12.5])
    >>> np.diag(Ms).tolist(), np.diag(Mbs).tolist(), mu0
    ([2.0, 2.0], [1.0, 4.0], 50.0)
    """
    K = np.atleast_1d(np.asarray(mu, dtype=float))
    mu0 = float(K.max())
    if np.all(mu0 == K):
        return np.asarray(M, dtype=float), np.asarray(M_bar, dtype=float), mu0
    d_inv = np.sqrt(mu0 / K)
    W = np.outer(d_inv, d_inv)
    return np.asarray(M, dtype=float) * W, np.asarray(M_bar, dtype=float) * W, mu0


def validate_inertia(name: str, M: np.ndarray) -> np.ndarray:
    """``M`` (``(n, n)`` or ``(K, n, n)``) as floats if symmetric positive definite.

    Raises
    ------
    InputError
        Naming the sample when a stack is given, e.g. ``M[3] must be symmetric positive
        definite, got [[1.0, 2.0], [2.0, 1.0]]``.

    Examples
    --------
    >>> validate_inertia("M", [[2.0, 1.0], [1.0, 2.0]]).shape
    (2, 2)
    >>> validate_inertia("M_bar", [[1.0, 2.0], [2.0, 1.0]])
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: M_bar must be symmetric positive definite, got [[1.0, 2.0], [2.0, 1.0]]
    """
    try:
        arr = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise InputError.rule(name, "be a square matrix of numbers", M) from None
    if arr.ndim not in (2, 3) or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] == 0:
        raise InputError.rule(name, "be a square matrix (n, n) or a stack (K, n, n)", arr.shape)
    stack = arr.reshape(-1, *arr.shape[-2:])
    scale = np.maximum(np.abs(stack).max(axis=(1, 2)), 1e-300)
    asymmetry = np.abs(stack - np.swapaxes(stack, 1, 2)).max(axis=(1, 2))
    bad = ~np.all(np.isfinite(stack), axis=(1, 2)) | (asymmetry > _SYMMETRY_RTOL * scale)
    if not bad.any():
        try:
            np.linalg.cholesky(stack)
        except np.linalg.LinAlgError:
            bad = np.array([not _is_positive_definite(Mk) for Mk in stack])
    if bad.any():
        k = int(np.argmax(bad))
        label = name if arr.ndim == 2 else f"{name}[{k}]"
        raise InputError.rule(label, "be symmetric positive definite", stack[k].tolist())
    return 0.5 * (arr + np.swapaxes(arr, -1, -2))


def _is_positive_definite(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


def _spd_inverse(M: np.ndarray) -> np.ndarray:
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    return np.swapaxes(Li, -1, -2) @ Li
