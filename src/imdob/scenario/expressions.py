"""The one number parser of imdob: command-line options, scenario files and campaign files.

Every number a user writes goes through :func:`parse_expression` (a real number) or
:func:`parse_integer` (a count, an index, a seed), whatever it came from:

* a real number is a constant expression: decimal numbers, ``pi``, ``e``, ``+ - * / **`` and
  parentheses, in ASCII (``"pi/12 + pi/6"``, ``"1e3"``, ``"-0"``). The text is parsed with
  :mod:`ast` and only those nodes are evaluated, in double precision (so
  ``"((9**64)**64)**64"`` overflows at once instead of building a huge integer); nothing is
  passed to ``eval`` or ``sympify``. The value must be finite (``inf``, ``nan`` and ``1e400``
  are refused);
* an integer is written in decimal digits with an optional sign (``"1000"``, ``"-0"``):
  ``1e3``, ``1.5`` and ``pi/2`` are refused, even where their value is a whole number;
* Python's and TOML's other forms, hexadecimal ``0x10``, octal ``0o17``, binary ``0b1010`` and
  ``_`` separators (``1_000``), are refused everywhere. A TOML file's numbers reach imdob as
  values, with their form lost, so :func:`parse_toml` scans the file's text for such number
  tokens in value position (outside strings and comments) and refuses them by key and line.
"""

from __future__ import annotations

import ast
import math
import operator
import re
import tomllib
from typing import Any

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
#: A non-zero digit in the mantissa of a number literal.
_NONZERO_MANTISSA = re.compile(r"^[^eE]*[1-9]")
#: Number literals are plain decimals: Python's hex, octal, binary and ``_`` forms are not.
_DECIMAL_LITERAL = re.compile(r"(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?", re.ASCII)
#: The one integer form: decimal digits with an optional sign.
_DECIMAL_INTEGER = re.compile(r"[-+]?\d+", re.ASCII)
#: The forms refused everywhere, as the rules name them.
_OTHER_FORMS = "not 0x10, 0o17, 0b1010 or 1_000"
#: The rules of the two kinds of number.
NUMBER_RULE = (
    f"be a number or an arithmetic expression of numbers, pi and e (decimal, {_OTHER_FORMS})"
)
INTEGER_RULE = f"be an integer in decimal digits ({_OTHER_FORMS}; not 1e3 or 1.5)"
#: In a TOML file's text: strings and comments (skipped), and bare words (numbers among them).
_TOML_TOKENS = re.compile(
    r'''(?P<skip>"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|'[^'\n]*'|\#[^\n]*)'''
    r"|(?P<word>[A-Za-z0-9_+\-.:]+)"
)
#: A TOML number token in a form imdob refuses: a prefixed integer, or digits with ``_``.
_TOML_OTHER_NUMBER = re.compile(
    r"[-+]?(0[xob][0-9A-Fa-f_]*|[0-9][0-9_]*_[0-9_]*(\.[0-9_]+)?([eE][-+]?[0-9_]+)?"
    r"|[0-9]+\.[0-9_]*_[0-9_]*([eE][-+]?[0-9_]+)?|[0-9.]+[eE][-+]?[0-9]*_[0-9_]*)"
)
_TOML_KEY_PART = r"""(?:[A-Za-z0-9_\-]+|"[^"\n]*"|'[^'\n]*')"""
_TOML_KEY = re.compile(rf"({_TOML_KEY_PART}(?:[ \t]*\.[ \t]*{_TOML_KEY_PART})*)[ \t]*=")
_TOML_TABLE = re.compile(r"^[ \t]*\[\[?[ \t]*([A-Za-z0-9_.\- \t\"']+?)[ \t]*\]", re.MULTILINE)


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
            if not text.isascii():  # Python would read "１" or "٣" as digits, "ｐｉ" as pi
                raise ValueError(text)
            source = text.strip()
            value = _evaluate(ast.parse(source, mode="eval").body, source)
        except _UnderflowError:
            raise InputError.rule(
                name, "be representable as a double-precision number (not 0 by underflow)", text
            ) from None
        except ZeroDivisionError:
            raise InputError.rule(name, "not divide by zero", text) from None
        except OverflowError:
            raise InputError.rule(name, "be finite", text) from None
        except (SyntaxError, ValueError, TypeError):
            raise InputError.rule(name, NUMBER_RULE, text) from None
    else:
        raise InputError.rule(name, "be a number or an arithmetic expression", text)
    if not math.isfinite(value):
        raise InputError.rule(name, "be finite", text)
    return value


def parse_value(name: str, value: object) -> float:
    """A scenario value: a number or arithmetic text (:func:`parse_expression`), nothing else.

    Parameters
    ----------
    name : str
        The key path, for the error message.
    value : object
        As read from TOML.

    Returns
    -------
    float

    Examples
    --------
    >>> parse_value("plant.gravity", True)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: plant.gravity must be a number or an arithmetic expression, got True
    """
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise InputError.rule(name, "be a number or an arithmetic expression", value)
    return parse_expression(name, value)


def parse_integer(
    name: str, value: object, *, low: int | None = None, high: int | None = None
) -> int:
    """An integer: a Python ``int`` (as TOML gives it) or text in decimal digits.

    Parameters
    ----------
    name : str
        The parameter or key path, for the error message.
    value : object
        The value (``"1000"``, ``-3``; not ``True``, ``1000.0``, ``"1e3"`` or ``"1_000"``).
    low, high : int, optional
        Inclusive bounds.

    Returns
    -------
    int

    Raises
    ------
    InputError
        One line naming ``name``, the value and the rule (:data:`INTEGER_RULE`, or the bound).

    Examples
    --------
    >>> parse_integer("--samples", " 1000 "), parse_integer("seed", "-0", low=0)
    (1000, 0)
    >>> parse_integer("--workers", "1_0")
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: --workers must be an integer in decimal digits (not 0x10, 0o17, \
0b1010 or 1_000; not 1e3 or 1.5), got '1_0'
    """
    if isinstance(value, int) and not isinstance(value, bool):
        number = value
    elif (
        isinstance(value, str)
        and len(value) <= _MAX_LENGTH
        and _DECIMAL_INTEGER.fullmatch(value.strip())
    ):
        number = int(value.strip())
    else:
        shown = value[:20] + "..." if isinstance(value, str) and len(value) > _MAX_LENGTH else value
        raise InputError.rule(name, INTEGER_RULE, shown)
    if low is not None and number < low:
        raise InputError.rule(name, f"be >= {low}", number)
    if high is not None and number > high:
        raise InputError.rule(name, f"be <= {high}", number)
    return number


def parse_toml(text: str) -> dict[str, Any]:
    """``tomllib.loads(text)``, refusing number tokens in the forms imdob refuses.

    TOML reads ``0x32``, ``0o17``, ``0b1010`` and ``4_5`` as integers (and ``1_000.5`` as a
    float) before imdob sees them; the text is scanned for such tokens in value position
    (strings and comments skipped; a bare key, followed by ``=``, is not a value), so a file
    gets the same decision as the command line.

    Raises
    ------
    tomllib.TOMLDecodeError
        Invalid TOML (checked first).
    InputError
        ``KEY (line L) must be ...``: the first refused token, with its key path.

    Examples
    --------
    >>> parse_toml("[simulation]\\nsamples = 10_001  # a count")
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: simulation.samples (line 2) must be a number in decimal digits \
(not 0x10, 0o17, 0b1010 or 1_000), got '10_001'
    """
    data = tomllib.loads(text)
    for match in _TOML_TOKENS.finditer(text):
        word = match.group("word")
        if word is None or not _TOML_OTHER_NUMBER.fullmatch(word):
            continue
        if text[match.end() :].lstrip(" \t").startswith("="):  # a bare key, not a value
            continue
        start = match.start()
        keys = list(_TOML_KEY.finditer(text, 0, start))
        tables = list(_TOML_TABLE.finditer(text, 0, start))
        table = _plain_key(tables[-1].group(1)) if tables else ""
        key = _plain_key(keys[-1].group(1)) if keys else "value"
        line = text.count("\n", 0, start) + 1
        path = f"{table}.{key}" if table else key
        raise InputError.rule(
            f"{path} (line {line})", f"be a number in decimal digits ({_OTHER_FORMS})", word
        )
    return data


def _plain_key(text: str) -> str:
    """A TOML key as imdob names it: ``"plant" . 'm1'`` -> ``plant.m1``."""
    return ".".join(part.strip().strip("\"'") for part in text.split("."))


class _UnderflowError(ArithmeticError):
    """A non-zero number literal that a double rounds to 0 (``1e-400``)."""


def _evaluate(node: ast.AST, source: str) -> float:
    """Evaluate in floats: no operation can build a huge integer, overflow raises at once."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        literal = ast.get_source_segment(source, node) or ""
        if not _DECIMAL_LITERAL.fullmatch(literal):  # 0x10, 0b1, 0o7, 1_000
            raise ValueError(f"not a decimal number: {literal}")
        value = float(node.value)
        if value == 0.0 and _NONZERO_MANTISSA.match(literal):
            raise _UnderflowError(node.value)
        return value
    if isinstance(node, ast.Name) and node.id in _CONSTANTS:
        return _CONSTANTS[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = _evaluate(node.left, source), _evaluate(node.right, source)
        value = _BINARY[type(node.op)](left, right)
        if isinstance(value, complex):  # (-8) ** (1/3)
            raise TypeError("complex result")
        return value
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_evaluate(node.operand, source))
    raise ValueError(f"unsupported syntax: {type(node).__name__}")
