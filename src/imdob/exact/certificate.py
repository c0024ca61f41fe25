"""Exact (SymPy) derivation of the observer filter ``Q_chi`` of eq. (11) and a pole certificate.

The question this module answers exactly: for a frequency set, ``alpha`` and ``sigma``, are the
poles of ``1/(1 - Q_chi(s))`` exactly the disturbance's ``0`` (if present) and ``+-j w_k``, each
simple? :func:`certify_poles` derives ``Q_chi``, ``1 - Q_chi`` and ``1/(1 - Q_chi)`` in exact
arithmetic and returns a :class:`SymbolicCertificate`.

:mod:`imdob.exact.polynomials` reads ``Q_chi`` off the structure of realization (11) and
:mod:`imdob.exact.pole_check` compares the poles; this module turns user input into exact numbers
(:mod:`imdob.exact.numbers`) and assembles the certificate. The certificate *checks*, exactly: that
the
denominator equals ``p_alpha(sigma s)`` built independently from ``alpha``; ``Q_chi`` is strictly
proper; the numerator of ``1 - Q_chi`` is ``sigma^nu D(s)``; no root of it is cancelled by
``p_alpha(sigma s)``; and its roots, found by exact factorization, are the expected poles with
multiplicities.

Symbols. ``alpha_1..alpha_nu``, ``sigma`` and the frequencies may be SymPy symbols. Then:

* poles ``+-j w_k`` stay symbolic. Verification stays decidable: it is structural, the numerator
  of ``1 - Q_chi`` factors exactly as ``sigma^nu s^[0] prod_k (s^2 + w_k^2)``; simple poles need
  the stated assumption ``w_k > 0`` pairwise distinct.
* with symbolic ``alpha`` (or symbolic frequencies) coprimality of ``D(s)`` and ``p_alpha(sigma
  s)`` is not decidable in general: it holds iff ``p_alpha(sigma r) != 0`` for every root ``r``
  of ``D``. Those expressions are reported as conditions, and ``verified`` means "the poles
  match, given these conditions". They always hold when ``p_alpha`` is Hurwitz: ``sigma r`` is
  on the imaginary axis (``sigma`` real) and a Hurwitz polynomial has no root there.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp
from matplotlib.figure import Figure

from imdob._display import Display, Displayed
from imdob.errors import InputError
from imdob.exact.figures import pole_map
from imdob.exact.numbers import exact_complex, exact_number
from imdob.exact.pole_check import Pole, PoleCheck, check_poles, pole_text
from imdob.exact.polynomials import (
    SIGMA,
    alpha_symbols,
    disturbance_polynomial,
    frequency_symbols,
    p_alpha_at_sigma_s,
    realization_matrices,
    transfer_polynomials,
)
from imdob.observer.filter import (
    DisturbanceModel,
    InternalModel,
    alpha_from_poles,
    validate_alpha,
    validate_frequencies,
    validate_sigma,
)
from imdob.scenario.model import load_scenario


@dataclass(frozen=True, repr=False)
class SymbolicCertificate(Displayed):
    """Exact ``Q_chi``, ``1 - Q_chi``, ``1/(1 - Q_chi)`` of eq. (11) and the pole certificate.

    Built by :func:`certify_poles`. ``verified`` is true only if every check in ``checks``
    holds, and the poles match exactly; ``assumptions`` lists what that relies on when symbols
    are involved (empty for fully numeric input: then the certificate is unconditional).

    Attributes
    ----------
    frequencies, alpha : tuple of sympy.Expr
        Exact inputs; ``alpha = (alpha_1, ..., alpha_nu)``.
    sigma : sympy.Expr
    delta : tuple of sympy.Expr
        ``(delta_1, ..., delta_nu)`` of ``D(s)``.
    q, one_minus_q, inverse : sympy.Expr
        ``Q_chi(s)``, ``1 - Q_chi(s)`` and ``1/(1 - Q_chi(s))`` as ratios of expanded polynomials.
    one_minus_q_factored : sympy.Expr
        ``1 - Q_chi`` with its numerator (and, for numeric ``alpha``, denominator) factored.
    check : PoleCheck
        Poles, expected poles, coprimality.
    checks : dict of str to bool or None
        Each exact check by name.
    assumptions : tuple of str
    max_abs_one_minus_q_at_frequencies : float or None
        ``max_k |1 - Q_chi(j w_k)|`` evaluated in double precision from the scaled
        realization (:meth:`InternalModel.q`), an independent floating-point cross-check;
        ``None`` if any input is symbolic.
    seconds : float
        Wall time of the derivation and certificate.
    """

    frequencies: tuple[sp.Expr, ...]
    alpha: tuple[sp.Expr, ...]
    sigma: sp.Expr
    delta: tuple[sp.Expr, ...]
    q: sp.Expr
    one_minus_q: sp.Expr
    inverse: sp.Expr
    one_minus_q_factored: sp.Expr
    check: PoleCheck
    checks: dict[str, bool | None]
    assumptions: tuple[str, ...]
    max_abs_one_minus_q_at_frequencies: float | None
    seconds: float

    @property
    def nu(self) -> int:
        """Order of the internal model, ``deg D``."""
        return len(self.delta)

    @property
    def poles(self) -> tuple[Pole, ...]:
        """Poles of ``1/(1 - Q_chi)`` with multiplicities (exact)."""
        return self.check.poles

    @property
    def expected_poles(self) -> tuple[Pole, ...]:
        """``0`` if in the set, then ``+j w`` and ``-j w`` for each ``w > 0``; each simple."""
        return self.check.expected

    @property
    def verified(self) -> bool:
        """All checks hold (under ``assumptions``) and the poles match exactly."""
        return all(value is not False for value in self.checks.values()) and self.check.verified

    @cached_property
    def latex(self) -> dict[str, str]:
        """LaTeX of ``Q``, ``1 - Q`` (factored), ``1/(1 - Q)`` and the pole set, for reports."""
        poles = ", ".join(sp.latex(r) + (f"^{{({m})}}" if m > 1 else "") for r, m in self.poles)
        return {
            "Q": sp.latex(self.q),
            "one_minus_Q": sp.latex(self.one_minus_q_factored),
            "inverse_one_minus_Q": sp.latex(1 / self.one_minus_q_factored),
            "poles": r"\{" + poles + r"\}",
        }

    def _display(self) -> Display:
        frequencies = ", ".join(sp.sstr(w) for w in self.frequencies)
        verdict = "verified" if self.verified else "NOT verified"
        if self.verified and self.assumptions:
            verdict += f" under {len(self.assumptions)} assumption(s)"
        return f"pole certificate of 1/(1 - Q_chi), frequencies {frequencies}", [
            ("verdict", f"{verdict}: poles {pole_text(self.poles)}"),
            ("sigma", sp.sstr(self.sigma)),
            ("alpha", tuple(sp.sstr(a) for a in self.alpha)),
            ("max |1 - Q_chi(j w_k)| (floats)", self.max_abs_one_minus_q_at_frequencies),
            ("assumptions", self.assumptions),
            ("seconds", self.seconds),
        ]

    def plot(self) -> Figure:
        """Pole map: the exact poles against the expected ones, and the filter's zeros.

        See :func:`imdob.exact.figures.pole_map` (numeric certificates only).
        """
        return pole_map(self)

    def to_dict(self) -> dict[str, Any]:
        """The ``imdob poles --json`` object (the README's keys plus exact strings and LaTeX).

        Examples
        --------
        >>> certify_poles([0, 2]).to_dict()["verified"]
        True
        """
        return {
            "frequencies": [_plain(w) for w in self.frequencies],
            "nu": self.nu,
            "delta": [_plain(d) for d in self.delta],
            "alpha": [_plain(a) for a in self.alpha],
            "sigma": _plain(self.sigma),
            "exact": {
                "frequencies": [str(w) for w in self.frequencies],
                "delta": [str(d) for d in self.delta],
                "alpha": [str(a) for a in self.alpha],
                "sigma": str(self.sigma),
            },
            "Q": str(self.q),
            "one_minus_Q": str(self.one_minus_q_factored),
            "inverse_one_minus_Q": str(self.inverse),
            "poles": [_pole_dict(p) for p in self.poles],
            "expected_poles": [_pole_dict(p) for p in self.expected_poles],
            "checks": dict(self.checks),
            "conditions": [f"{sp.sstr(c)} != 0" for c in self.check.conditions],
            "assumptions": list(self.assumptions),
            "verified": self.verified,
            "max_abs_one_minus_Q_at_frequencies": self.max_abs_one_minus_q_at_frequencies,
            "seconds": self.seconds,
            "latex": self.latex,
        }


def certify_poles(
    frequencies: Sequence[Any] | None = None,
    *,
    sigma: Any = None,
    alpha: Sequence[Any] | None = None,
    alpha_poles: Sequence[Any] | None = None,
    symbolic: bool = False,
    symbolic_frequencies: bool = False,
) -> SymbolicCertificate:
    """Derive ``Q_chi`` of eq. (11) exactly and certify the poles of ``1/(1 - Q_chi)``.

    Parameters
    ----------
    frequencies : sequence, optional
        Disturbance frequencies [rad/s] (``0`` for a constant): numbers, text or SymPy
        symbols (declared positive). Converted exactly, see :func:`exact_number`. Default:
        the embedded paper scenario's (``0, 2, 3, 5``).
    sigma : number, text or sympy.Symbol, optional
        ``0 < sigma < 1``; default: the paper scenario's (``0.001``).
    alpha : sequence, optional
        ``(alpha_1, ..., alpha_nu)``: numbers, text or SymPy symbols.
    alpha_poles : sequence, optional
        Roots of ``p_alpha`` instead (complex roots with their exact conjugates). Default, if
        neither is given: all roots at ``-1``.
    symbolic : bool
        Use the symbols ``alpha_1..alpha_nu`` and ``sigma`` (then ``alpha``, ``alpha_poles`` and
        ``sigma`` must be left at their defaults).
    symbolic_frequencies : bool
        Replace the positive frequencies by ``w_1 < ... < w_k`` (``0`` stays).

    Returns
    -------
    SymbolicCertificate

    Raises
    ------
    InputError
        Bad frequencies, ``alpha``, ``alpha_poles`` or ``sigma`` (one line naming them).

    Examples
    --------
    >>> cert = certify_poles([0, 2, 3, 5])
    >>> cert.nu, cert.verified
    (7, True)
    >>> [r for r, _ in cert.poles]
    [0, 2*I, -2*I, 3*I, -3*I, 5*I, -5*I]
    >>> cert.one_minus_q_factored
    s*(s**2 + 4)*(s**2 + 9)*(s**2 + 25)/(s + 1000)**7
    >>> certify_poles(["1.5"], symbolic=True).one_minus_q_factored
    sigma**2*(4*s**2 + 9)/(4*(alpha_1 + alpha_2*s*sigma + s**2*sigma**2))
    """
    start = time.perf_counter()
    paper = load_scenario().internal_model_observer()
    if frequencies is None:
        frequencies = paper.internal_model.disturbance.frequencies
    freqs = _exact_frequencies(frequencies, symbolic_frequencies)
    D = disturbance_polynomial(freqs)
    nu = D.degree()
    if symbolic:
        if alpha is not None or alpha_poles is not None or sigma is not None:
            raise InputError.rule(
                "symbolic", "not be combined with alpha, alpha_poles or sigma values", True
            )
        alpha_x, sigma_x = alpha_symbols(nu), SIGMA
    else:
        alpha_x = _exact_alpha(alpha, alpha_poles, nu)
        sigma_x = _exact_sigma(paper.sigma if sigma is None else sigma, nu)
    delta = tuple(D.all_coeffs()[1:][::-1])
    num, den = transfer_polynomials(*realization_matrices(delta, alpha_x, sigma_x), sigma_x**nu)
    one_minus = den - num
    expected = _expected_poles(freqs)
    check = check_poles(one_minus, den, expected)
    checks = {
        "denominator_is_p_alpha_sigma_s": (den - p_alpha_at_sigma_s(alpha_x, sigma_x)).is_zero,
        "Q_strictly_proper": num.degree() < nu and den.degree() == nu,
        "one_minus_Q_numerator_is_sigma_nu_D": (one_minus - D * sigma_x**nu).is_zero,
        "poles_resolved": check.resolved,
        "no_pole_cancelled": check.coprime,
        "poles_match_expected": check.matches,
    }
    numeric_alpha = all(a.is_number for a in alpha_x)
    den_expr = sp.factor(den.as_expr()) if numeric_alpha else den.as_expr()
    certificate = SymbolicCertificate(
        frequencies=freqs,
        alpha=alpha_x,
        sigma=sigma_x,
        delta=delta,
        q=num.as_expr() / den.as_expr(),
        one_minus_q=one_minus.as_expr() / den.as_expr(),
        inverse=den.as_expr() / one_minus.as_expr(),
        one_minus_q_factored=sp.factor(one_minus.as_expr()) / den_expr,
        check=check,
        checks=checks,
        assumptions=_assumptions(freqs, alpha_x, sigma_x, check),
        max_abs_one_minus_q_at_frequencies=_float_notch_depth(freqs, alpha_x, sigma_x),
        seconds=0.0,
    )
    return replace(certificate, seconds=time.perf_counter() - start)


def _exact_frequencies(frequencies: Sequence[Any], symbolic: bool) -> tuple[sp.Expr, ...]:
    values = list(frequencies)
    symbols = [w for w in values if isinstance(w, sp.Symbol)]
    for w in symbols:
        if not w.is_positive:
            raise InputError.rule("frequencies", "be declared positive when symbolic", str(w))
    if len(set(symbols)) != len(symbols):
        raise InputError.rule("frequencies", "not repeat a frequency", [str(w) for w in symbols])
    numbers = [exact_number("frequencies", w) for w in values if not isinstance(w, sp.Symbol)]
    if numbers or not symbols:
        validate_frequencies([float(w) for w in numbers])
    numbers.sort(key=float)
    if symbolic:
        positive = [w for w in numbers if w != 0] + symbols
        return tuple(numbers[:1] if numbers and numbers[0] == 0 else []) + frequency_symbols(
            len(positive)
        )
    return tuple(numbers) + tuple(symbols)


def _exact_alpha(
    alpha: Sequence[Any] | None, alpha_poles: Sequence[Any] | None, nu: int
) -> tuple[sp.Expr, ...]:
    if alpha is not None and alpha_poles is not None:
        raise InputError.rule("alpha", "not be given together with alpha_poles", list(alpha))
    if alpha is None:
        return _alpha_from_exact_poles([-1] * nu if alpha_poles is None else alpha_poles, nu)
    values = [a if isinstance(a, sp.Symbol) else exact_number("alpha", a) for a in alpha]
    if all(v.is_number for v in values):
        validate_alpha([float(v) for v in values], nu)
    elif len(values) != nu:
        raise InputError.rule("alpha", f"have nu = {nu} entries", [str(v) for v in values])
    return tuple(values)


def _alpha_from_exact_poles(poles: Sequence[Any], nu: int) -> tuple[sp.Expr, ...]:
    roots = [exact_complex("alpha_poles", r) for r in poles]
    alpha_from_poles([complex(r) for r in roots], nu)  # count, half-plane and conjugate rules
    p = sp.Dummy("p")
    coefficients = sp.Poly(sp.Mul(*[p - r for r in roots]), p).all_coeffs()
    if any(sp.im(c) != 0 for c in coefficients):
        raise InputError.rule(
            "alpha_poles",
            "contain each complex root with its exact conjugate",
            [str(r) for r in roots],
        )
    return tuple(sp.re(c) for c in coefficients[1:][::-1])


def _exact_sigma(sigma: Any, nu: int) -> sp.Expr:
    """``sigma`` exactly; a number must pass the rule every command applies
    (:func:`~imdob.observer.filter.validate_sigma`: ``0 < sigma < 1`` and ``sigma^nu``
    a normal double), since the certificate also evaluates ``1 - Q`` in double precision."""
    if isinstance(sigma, sp.Symbol):
        if not sigma.is_positive:
            raise InputError.rule("sigma", "be declared positive when symbolic", str(sigma))
        return sigma
    value = exact_number("sigma", sigma)
    validate_sigma(float(value), nu)
    return value


def _expected_poles(frequencies: Sequence[sp.Expr]) -> tuple[Pole, ...]:
    poles: list[Pole] = []
    for w in frequencies:
        poles.extend([(sp.Integer(0), 1)] if w == 0 else [(sp.I * w, 1), (-sp.I * w, 1)])
    return tuple(poles)


def _assumptions(
    frequencies: Sequence[sp.Expr], alpha: Sequence[sp.Expr], sigma: sp.Expr, check: PoleCheck
) -> tuple[str, ...]:
    out: list[str] = []
    symbols = [w for w in frequencies if not w.is_number]
    if symbols:
        names = ", ".join(str(w) for w in symbols)
        out.append(f"{names} > 0, pairwise distinct and distinct from the numeric frequencies")
    if not sigma.is_number:
        out.append(f"0 < {sigma} < 1 (only {sigma} != 0 is used)")
    if not all(a.is_number for a in alpha):
        out.append("p_alpha Hurwitz (alpha symbolic)")
    if check.conditions:
        out.append(
            "p_alpha(sigma*r) != 0 for every root r of D: holds when p_alpha is Hurwitz, since "
            "sigma*r is on the imaginary axis and a Hurwitz polynomial has no root there"
        )
    return tuple(out)


def _float_notch_depth(
    frequencies: Sequence[sp.Expr], alpha: Sequence[sp.Expr], sigma: sp.Expr
) -> float | None:
    """``max_k |1 - Q_chi(j w_k)|`` in double precision (scaled realization), or ``None``."""
    if not all(x.is_number for x in (*frequencies, *alpha, sigma)):
        return None
    model = InternalModel(
        DisturbanceModel(tuple(float(w) for w in frequencies)),
        tuple(float(a) for a in alpha),
        float(sigma),
    )
    points = 1j * np.array([float(w) for w in frequencies])
    return float(np.max(np.abs(1.0 - model.q(points))))


def _plain(x: sp.Expr) -> float | str:
    """A float for JSON when ``x`` is a number, else its SymPy string."""
    return float(x) if x.is_number else str(x)


def _pole_dict(pole: Pole) -> dict[str, Any]:
    r, m = pole
    return {"re": _plain(sp.re(r)), "im": _plain(sp.im(r)), "multiplicity": m, "exact": str(r)}
