"""A small, safe arithmetic parser for numbers written as text (``"pi/12 + pi/6"``).

Scenario files and command-line lists accept constant expressions: numbers, ``pi``, ``e``,
``+ - * / **`` and parentheses. The text is parsed with :mod:`ast` and only those nodes are
evaluated; nothing is passed to ``eval`` or ``sympify``.
"""

from __future__ import annotations

import ast
import math
import operator

from imdob.errors import InputError

_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_MAX_LENGTH = 200


def parse_expression(name: str, text: str | float | int) -> float:
    """Evaluate a constant arithmetic expression to a finite float.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    text : str or float or int
        The expression (``"pi/5"``, ``"-1.5e-3"``, ``"2*(pi/12 + 1)"``) or a number.

    Returns
    -------
    float

    Raises
    ------
    InputError
        If the text is not such an expression or its value is not finite.

    Examples
    --------
    >>> round(parse_expression("phase", "pi/12 + pi/6"), 12)
    0.785398163397
    """
    if isinstance(text, bool):
        raise InputError.rule(name, "be a number or an arithmetic expression", text)
    if isinstance(text, int | float):
        value = float(text)
    elif isinstance(text, str):
        if len(text) > _MAX_LENGTH:
            raise InputError.rule(name, f"be at most {_MAX_LENGTH} characters", text[:20] + "...")
        try:
            tree = ast.parse(text.strip(), mode="eval")
            value = float(_evaluate(tree.body))
        except (SyntaxError, ValueError, TypeError, ZeroDivisionError, OverflowError):
            raise InputError.rule(
                name, "be a number or an arithmetic expression of numbers, pi and e", text
            ) from None
    else:
        raise InputError.rule(name, "be a number or an arithmetic expression", text)
    if not math.isfinite(value):
        raise InputError.rule(name, "be finite", text)
    return value


def _evaluate(node: ast.AST) -> float:
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    if isinstance(node, ast.Name) and node.id in _CONSTANTS:
        return _CONSTANTS[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = _evaluate(node.left), _evaluate(node.right)
        if isinstance(node.op, ast.Pow) and abs(right) > 64:
            raise ValueError("exponent too large")
        return _BINARY[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_evaluate(node.operand))
    raise ValueError(f"unsupported syntax: {type(node).__name__}")
