"""Exact check that the poles of ``1/(1 - Q)`` are the poles the internal model should put there.

:func:`check_poles` factors the numerator of ``1 - Q`` exactly, removes what the denominator
cancels, and compares the remaining roots with the expected ones as a multiset (exact
arithmetic, also with free symbols in the coefficients).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

from imdob._display import Display, Displayed
from imdob.exact.polynomials import s

#: A pole and its multiplicity.
Pole = tuple[sp.Expr, int]


@dataclass(frozen=True, repr=False)
class PoleCheck(Displayed):
    """Exact comparison of the poles of ``1/(1 - Q) = denominator / numerator`` with ``expected``.

    Attributes
    ----------
    poles : tuple of (sympy.Expr, int)
        Roots of ``numerator / gcd(numerator, denominator)`` with multiplicities.
    expected : tuple of (sympy.Expr, int)
        The poles that should appear.
    resolved : bool
        Every root was found exactly (``sum of multiplicities == degree``).
    coprime : bool or None
        ``gcd(numerator, denominator) = 1``; ``None`` if that depends on free symbols.
    cancelled : tuple of sympy.Expr
        Roots of the numerator that the denominator cancels (then they are not poles).
    conditions : tuple of sympy.Expr
        Expressions ``denominator(r)`` that must be non-zero for an undecided coprimality.
    matches : bool
        ``poles`` equals ``expected`` as a multiset, exactly.
    """

    poles: tuple[Pole, ...]
    expected: tuple[Pole, ...]
    resolved: bool
    coprime: bool | None
    cancelled: tuple[sp.Expr, ...]
    conditions: tuple[sp.Expr, ...]
    matches: bool

    @property
    def verified(self) -> bool:
        """All roots found, none cancelled, and the multiset equals ``expected``."""
        return self.resolved and self.coprime is not False and self.matches

    def _display(self) -> Display:
        return "exact pole check of 1/(1 - Q)", [
            ("verified", self.verified),
            ("poles", pole_text(self.poles)),
            ("expected", pole_text(self.expected)),
            ("all roots found", self.resolved),
            ("coprime", self.coprime),
            ("cancelled", tuple(str(r) for r in self.cancelled)),
        ]


def pole_text(poles: Sequence[Pole]) -> str:
    """Poles as one line, ``^(m)`` after a pole of multiplicity ``m > 1``.

    Examples
    --------
    >>> pole_text([(sp.Integer(0), 1), (2 * sp.I, 2)])
    '0, 2*I^(2)'
    """
    return ", ".join(sp.sstr(r) + (f"^({m})" if m > 1 else "") for r, m in poles)


def check_poles(numerator: sp.Poly, denominator: sp.Poly, expected: Sequence[Pole]) -> PoleCheck:
    """Poles of ``denominator / numerator`` (polynomials in ``s``), compared with ``expected``.

    The numerator is factored exactly into irreducible factors ``f_i^k_i``; ``gcd(numerator,
    denominator) = prod f_i^j_i`` where ``j_i`` is how often ``f_i`` divides the denominator
    (pseudo-division, exact). The poles are the roots of the ``f_i^(k_i - j_i)``. This is the
    exact gcd for numeric coefficients; it avoids SymPy's multivariate ``gcd``, which needs
    about two minutes for symbolic ``alpha`` and ``sigma`` at ``nu = 7``. When coefficients
    hold free symbols, ``denominator(r)`` is also evaluated at each pole ``r``: an expression
    SymPy cannot decide to be non-zero becomes a condition (coprimality then is ``None``).

    Parameters
    ----------
    numerator : sympy.Poly
        Numerator of ``1 - Q`` (for the filter of eq. (11): ``sigma^nu D(s)``).
    denominator : sympy.Poly
        Denominator of ``1 - Q`` (``p_alpha(sigma s)``).
    expected : sequence of (sympy.Expr, int)
        Expected poles of ``1/(1 - Q)`` with multiplicities.

    Examples
    --------
    >>> expected = [(2 * sp.I, 1), (-2 * sp.I, 1)]
    >>> check = check_poles(sp.Poly(s**2 + 4, s), sp.Poly(s + 1, s), expected)
    >>> check.verified
    True
    >>> check_poles(sp.Poly(s**2 + 4, s), sp.Poly(s**2 + 4, s), check.expected).verified
    False
    """
    content, factors = numerator.factor_list()
    constants = [content, *(f.as_expr() ** k for f, k in factors if f.degree() == 0)]
    conditions = [c for c in constants if c.is_zero is None]
    poles: list[Pole] = []
    cancelled: list[sp.Expr] = []
    resolved = not numerator.is_zero
    for factor, power in factors:
        if factor.degree() == 0:
            continue
        roots, found_all = _roots(factor)
        resolved = resolved and found_all
        shared = _divisions(factor, denominator, power)
        cancelled.extend(r for r, _ in roots if shared)
        poles.extend((r, (power - shared) * m) for r, m in roots if power > shared)
    expected = tuple((sp.sympify(r), int(m)) for r, m in expected)
    poles = list(_ordered_like(poles, expected))
    if (numerator.free_symbols | denominator.free_symbols) - {s}:
        for r, _ in poles:
            value = sp.expand(denominator.as_expr().subs(s, r))
            if value.is_zero:
                cancelled.append(r)
            elif value.is_zero is None:
                conditions.append(value)
    coprime = False if cancelled else (None if conditions else True)
    return PoleCheck(
        poles=tuple(poles),
        expected=expected,
        resolved=resolved,
        coprime=coprime,
        cancelled=tuple(cancelled),
        conditions=tuple(conditions),
        matches=_same_multiset(poles, expected),
    )


def _divisions(factor: sp.Poly, poly: sp.Poly, limit: int) -> int:
    """How often (up to ``limit``) the irreducible ``factor`` divides ``poly`` exactly."""
    count = 0
    while count < limit and not poly.is_zero:
        quotient, remainder = sp.pdiv(poly, factor)
        if not remainder.is_zero:
            break
        poly, count = quotient, count + 1
    return count


def _roots(factor: sp.Poly) -> tuple[list[Pole], bool]:
    """Exact roots of ``factor`` with multiplicities; ``False`` if some were not found."""
    found = sp.roots(factor)
    if sum(found.values()) < factor.degree():
        if factor.free_symbols - {s}:
            return list(found.items()), False
        every = factor.all_roots()  # CRootOf: exact, for any numeric polynomial
        found = {r: every.count(r) for r in dict.fromkeys(every)}
    return list(found.items()), True


def _equal(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.expand(a - b) == 0


def _same_multiset(found: Sequence[Pole], expected: Sequence[Pole]) -> bool:
    remaining = list(expected)
    for r, m in found:
        index = next((i for i, (q, n) in enumerate(remaining) if n == m and _equal(r, q)), None)
        if index is None:
            return False
        remaining.pop(index)
    return not remaining


def _ordered_like(found: Sequence[Pole], expected: Sequence[Pole]) -> tuple[Pole, ...]:
    """``found`` in the order of ``expected`` (unmatched ones last, in SymPy's sort order)."""

    def rank(pole: Pole) -> tuple[int, Any]:
        index = next((i for i, (q, _) in enumerate(expected) if _equal(pole[0], q)), len(expected))
        return index, sp.default_sort_key(pole[0])

    return tuple(sorted(found, key=rank))
