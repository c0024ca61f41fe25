"""Exact SymPy numbers from user input, for the symbolic certificate.

Integers stay integers; decimal or fraction text becomes the exact rational it spells
(``"1.5"`` -> ``3/2``, ``"1e-3"`` -> ``1/1000``, ``"1/3"``); a Python ``float`` ``x`` becomes
``sympy.Rational(repr(x))``, the rational its shortest repr spells (``0.1`` -> ``1/10``, not
the binary double); other expressions (``"pi/5"``) are evaluated by
:mod:`imdob.scenario.expressions`
and rationalised the same way; exact SymPy real numbers are kept.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import sympy as sp

from imdob.errors import InputError
from imdob.scenario.expressions import parse_expression

_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)


def exact_number(name: str, value: Any) -> sp.Expr:
    """Convert a user-given real number to an exact SymPy number.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : int, float, str or sympy number
        ``int`` -> ``Integer``; ``float`` -> ``Rational(repr(value))``; decimal or fraction text
        -> the rational it spells; other text ->
        :func:`~imdob.scenario.expressions.parse_expression`,
        then rationalised like a float; exact SymPy real numbers are kept.

    Raises
    ------
    InputError
        Garbage, a non-finite value, or text whose value a double cannot represent.

    Examples
    --------
    >>> exact_number("w", "1.5"), exact_number("w", 0.1), exact_number("w", "1/3")
    (3/2, 1/10, 1/3)
    """
    if isinstance(value, bool):
        raise InputError.rule(name, "be a real number", value)
    if isinstance(value, sp.Basic):
        if value.is_number and value.is_real and not value.has(sp.Float):
            return value
        if isinstance(value, sp.Float):
            return _from_float(name, float(value), value)
        raise InputError.rule(name, "be an exact real number", value)
    if isinstance(value, int | np.integer):
        return sp.Integer(int(value))
    if isinstance(value, float | np.floating):
        return _from_float(name, float(value), value)
    if isinstance(value, str):
        return _from_text(name, value)
    raise InputError.rule(name, "be a real number", value)


def exact_complex(name: str, value: Any) -> sp.Expr:
    """Like :func:`exact_number`, also for complex numbers (real and imaginary part each).

    Examples
    --------
    >>> exact_complex("alpha_poles", -0.5 + 0.25j)
    -1/2 + I/4
    """
    if isinstance(value, complex | np.complexfloating):
        return exact_number(name, float(value.real)) + sp.I * exact_number(name, float(value.imag))
    return exact_number(name, value)


def _from_float(name: str, x: float, shown: object) -> sp.Expr:
    if not math.isfinite(x):
        raise InputError.rule(name, "be a finite real number", shown)
    return sp.Rational(repr(x))


def _from_text(name: str, text: str) -> sp.Expr:
    parts = [part.strip() for part in text.split("/")]
    if len(parts) <= 2 and all(_DECIMAL.fullmatch(part) for part in parts):
        values = [_representable(name, part, text) for part in parts]
        if len(values) == 2:
            if values[1] == 0:
                raise InputError.rule(name, "not divide by zero", text)
            return _representable(name, values[0] / values[1], text)
        return values[0]
    return _from_float(name, parse_expression(name, text), text)  # the one number parser


def _representable(name: str, value: str | sp.Rational, text: str) -> sp.Rational:
    """``value`` as a Rational, refusing what overflows or underflows a double."""
    x = float(value)
    if isinstance(value, str):
        is_zero = not re.search(r"[1-9]", value.lower().split("e")[0])
    else:
        is_zero = value == 0
    if not math.isfinite(x) or (x == 0.0 and not is_zero):
        raise InputError.rule(name, "be representable as a double-precision number", text)
    return sp.Rational(value)
