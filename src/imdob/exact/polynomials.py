"""Exact polynomial structure of realization (11): ``D(s)``, ``p_alpha(sigma s)``, ``(A, B, C)``.

Realization (11) has ``A = A_nu - a C_nu`` with ``a = Delta_sigma^-1 alpha^fl``: observable
canonical form. With ``r(s) = [s^(nu-1), ..., s, 1]`` one has ``r(s) (sI - A_nu) = [s^nu, 0, ...,
0]`` and ``r(s) a C_nu = (sum_i a_i s^(nu-i)) C_nu``, hence

    r(s) (sI - A) = det(sI - A) C_nu,   det(sI - A) = s^nu + sum_i a_i s^(nu-i),

so ``C_nu (sI - A)^-1 = r(s) / det(sI - A)`` and ``Q_chi = (sum_i B_i s^(nu-i)) / det(sI - A)``:
numerator and denominator are read off ``B`` and the first column of ``A``
(:func:`transfer_polynomials`; polynomial arithmetic only, no ``simplify``, milliseconds even for
symbolic ``alpha`` and ``sigma`` at ``nu = 7``). Multiplied by ``sigma^nu``, the denominator is
``p_alpha(sigma s)``, which :func:`p_alpha_at_sigma_s` builds independently so the certificate
(:mod:`imdob.exact.certificate`) can compare the two.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

#: The Laplace variable.
s = sp.Symbol("s")
#: The symbol used for ``sigma`` when it is kept symbolic.
SIGMA = sp.Symbol("sigma", positive=True)


# --------------------------------------------------------------------------- symbols
def alpha_symbols(nu: int) -> tuple[sp.Symbol, ...]:
    """``(alpha_1, ..., alpha_nu)`` as real SymPy symbols.

    Examples
    --------
    >>> alpha_symbols(2)
    (alpha_1, alpha_2)
    """
    return tuple(sp.Symbol(f"alpha_{i}", real=True) for i in range(1, nu + 1))


def frequency_symbols(count: int) -> tuple[sp.Symbol, ...]:
    """``(w_1, ..., w_count)`` as positive SymPy symbols.

    Examples
    --------
    >>> frequency_symbols(3)
    (w_1, w_2, w_3)
    """
    return tuple(sp.Symbol(f"w_{k}", positive=True) for k in range(1, count + 1))


# --------------------------------------------------------------------------- polynomials
def disturbance_polynomial(frequencies: Sequence[sp.Expr]) -> sp.Poly:
    """``D(s) = s^[0 in set] prod_{w != 0} (s^2 + w^2)`` as a :class:`sympy.Poly` in ``s``.

    Examples
    --------
    >>> disturbance_polynomial([0, 2]).as_expr()
    s**3 + 4*s
    """
    poly = sp.Poly(1, s)
    for w in frequencies:
        poly *= sp.Poly(s, s) if w == 0 else sp.Poly(s**2 + w**2, s)
    return poly


def p_alpha_at_sigma_s(alpha: Sequence[sp.Expr], sigma: sp.Expr) -> sp.Poly:
    """The polynomial ``p_alpha(sigma s)`` in ``s``, from ``alpha`` and ``sigma``.

    ``p_alpha(sigma s) = (sigma s)^nu + alpha_nu (sigma s)^(nu-1) + ... + alpha_1``.

    Examples
    --------
    >>> p_alpha_at_sigma_s([1, 2], sp.Rational(1, 10)).as_expr()
    s**2/100 + s/5 + 1
    """
    nu = len(alpha)
    terms = [(sigma * s) ** nu] + [alpha[k] * (sigma * s) ** k for k in range(nu)]
    return sp.Poly(sp.expand(sp.Add(*terms)), s)


def realization_matrices(
    delta: Sequence[sp.Expr], alpha: Sequence[sp.Expr], sigma: sp.Expr
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Exact ``(A, B, C)`` of realization (11) for one joint.

    ``A = A_nu - Delta_sigma^-1 alpha^fl C_nu``, ``B = Delta_sigma^-1 alpha^fl - delta^fl``,
    ``C = C_nu``; ``delta`` and ``alpha`` are given as ``(x_1, ..., x_nu)``.

    Examples
    --------
    >>> A, B, C = realization_matrices([0], [1], sp.Rational(1, 2))
    >>> A, B, C
    (Matrix([[-2]]), Matrix([[2]]), Matrix([[1]]))
    """
    nu = len(alpha)
    if len(delta) != nu:
        raise ValueError("delta and alpha must have the same length nu")
    column = sp.Matrix([alpha[nu - i] / sigma**i for i in range(1, nu + 1)])
    A = sp.Matrix(nu, nu, lambda i, j: 1 if j == i + 1 else 0)
    A[:, 0] -= column
    B = column - sp.Matrix(list(delta)[::-1])
    C = sp.Matrix(1, nu, lambda _, j: 1 if j == 0 else 0)
    return A, B, C


def transfer_polynomials(
    A: sp.Matrix, B: sp.Matrix, C: sp.Matrix, scale: sp.Expr = 1
) -> tuple[sp.Poly, sp.Poly]:
    """``scale`` times numerator and denominator of ``C (sI - A)^-1 B``, from the structure.

    Requires the observable canonical form ``A = A_nu - a C_nu``, ``C = C_nu`` (checked), for
    which ``C (sI - A)^-1 = [s^(nu-1), ..., 1] / det(sI - A)`` and ``det(sI - A) = s^nu +
    sum_i a_i s^(nu-i)`` (proof in the module docstring). No matrix inverse, no ``simplify``.

    Examples
    --------
    >>> A, B, C = realization_matrices([0], [1], sp.Rational(1, 2))
    >>> num, den = transfer_polynomials(A, B, C)
    >>> num.as_expr(), den.as_expr()
    (2, s + 2)
    """
    nu = A.rows
    shift = sp.Matrix(nu, nu, lambda i, j: 1 if j == i + 1 else 0)
    if A.shape != (nu, nu) or A[:, 1:] != shift[:, 1:] or list(C) != [1] + [0] * (nu - 1):
        raise ValueError("(A, C) is not in observable canonical form A = A_nu - a C_nu, C = C_nu")
    powers = [s ** (nu - i) for i in range(1, nu + 1)]
    det = s**nu - sum(A[i, 0] * powers[i] for i in range(nu))
    num = sum(B[i, 0] * powers[i] for i in range(nu))
    return sp.Poly(sp.expand(scale * num), s), sp.Poly(sp.expand(scale * det), s)
