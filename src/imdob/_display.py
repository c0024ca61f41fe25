"""How results show in a terminal and a notebook: a short repr, an HTML table, pandas tables.

A result class derives from :class:`Displayed` (and its dataclass decorator says
``repr=False``, so that the generated field-by-field repr, 900 000 characters for a loop
analysis, does not replace this one) and defines :meth:`Displayed._display`: a title (what
the result is) and its rows ``(label, value)``, the verdict first. Then ``repr(result)`` is a
few lines and a notebook shows a small HTML table with the verdict in bold.

Time and frequency data leave as :class:`pandas.DataFrame` through :func:`data_frame` (pandas
is optional: it is imported there, and its absence is a one-line :class:`ImportError`);
:func:`per_joint` names the rows of ``(n, K)`` arrays as the trajectory CSV does (``q1``,
``q2``, ...).

The words every layer shares sit here too, below every package that writes text: the
verdict :func:`stability` (``stable``/``UNSTABLE``, bold in Markdown), :func:`bound_text`
(a margin or limit, ``inf`` when infinite, ``-`` when not determined) and :func:`joints_text`
(one number per joint). Each package's ``text`` module (:mod:`imdob.loop.text`, ...) writes
its results with them for the command line, and the report uses the same functions.

Examples
--------
>>> class Answer(Displayed):
...     def _display(self):
...         return "the question", [("verdict", "42"), ("seconds", 7.5e6)]
>>> print(repr(Answer()))
<Answer: the question>
  verdict: 42
  seconds: 7.5e+06
"""

from __future__ import annotations

import html
import math
import numbers
import re
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

#: ``(title, rows)`` of :meth:`Displayed._display`; the first row is the verdict.
Display = tuple[str, Sequence[tuple[str, Any]]]

#: Rows shown at most, and the width of a shown value and of the verdict (characters).
MAX_ROWS = 10
WIDTH = 88
VERDICT_WIDTH = 200


class Displayed:
    """A short :func:`repr` and a notebook HTML table from :meth:`_display`."""

    def _display(self) -> Display:
        """``(title, rows)``: what the result is, then ``(label, value)`` rows, verdict first."""
        raise NotImplementedError

    def __repr__(self) -> str:
        title, rows = self._display()
        lines = [f"<{type(self).__name__}: {shorten(title)}>"]
        lines += [
            f"  {label}: {text(value, k)}" for k, (label, value) in enumerate(rows[:MAX_ROWS])
        ]
        if len(rows) > MAX_ROWS:
            lines.append(f"  ... {len(rows) - MAX_ROWS} more (to_dict() has everything)")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        title, rows = self._display()
        cells = []
        for k, (label, value) in enumerate(rows[:MAX_ROWS]):
            shown = html.escape(text(value, k))
            cells.append(
                f'<tr><th style="text-align:left">{html.escape(label)}</th>'
                f'<td style="text-align:left">{f"<b>{shown}</b>" if k == 0 else shown}</td></tr>'
            )
        caption = f"<b>{html.escape(type(self).__name__)}</b>: {html.escape(shorten(title))}"
        return (
            f'<table><caption style="text-align:left">{caption}</caption>'
            + "".join(cells)
            + "</table>"
        )


def shorten(value: str, width: int = WIDTH) -> str:
    """``value`` on one line, cut to ``width`` characters (``...`` marks a cut)."""
    value = " ".join(value.split())
    return value if len(value) <= width else value[: width - 3] + "..."


def text(value: Any, row: int = 1) -> str:
    """A value as one short line: numbers to 4 significant digits, ``yes``/``no``, ``-`` for
    ``None``, sequences and mappings element by element, arrays by shape past 6 entries (cut
    to :data:`WIDTH` characters, :data:`VERDICT_WIDTH` for the verdict, ``row`` 0).

    Examples
    --------
    >>> text({"proposed": True, "chen": None}), text((0.0123456, 2)), text(np.zeros((2, 50)))
    ('proposed yes, chen -', '(0.01235, 2)', 'array of shape (2, 50)')
    """
    if value is None:
        out = "-"
    elif isinstance(value, str):
        out = value
    elif isinstance(value, bool | np.bool_):
        out = "yes" if value else "no"
    elif isinstance(value, numbers.Integral):
        out = str(int(value))
    elif isinstance(value, numbers.Real):
        out = f"{float(value):.4g}"
    elif isinstance(value, numbers.Complex):
        out = f"{complex(value):.4g}"
    elif isinstance(value, np.ndarray) and value.size > 6:
        out = f"array of shape {value.shape}"
    elif isinstance(value, np.ndarray):
        out = text(tuple(value.tolist()))
    elif isinstance(value, Mapping):
        out = ", ".join(f"{k} {text(v)}" for k, v in value.items())
    elif isinstance(value, list | tuple):
        out = "(" + ", ".join(text(v) for v in value) + ")"
    else:
        out = str(value)
    return shorten(out, VERDICT_WIDTH if row == 0 else WIDTH)


def stability(stable: bool, markdown: bool = False) -> str:
    """The verdict of a closed loop in one word: ``stable`` or ``UNSTABLE`` (``**UNSTABLE**``
    in Markdown: the word that needs attention stands out).

    Examples
    --------
    >>> stability(True), stability(False), stability(False, markdown=True)
    ('stable', 'UNSTABLE', '**UNSTABLE**')
    """
    if stable:
        return "stable"
    return "**UNSTABLE**" if markdown else "UNSTABLE"


def bound_text(x: float | None, spec: str = ".4g") -> str:
    """A margin or limit: ``x`` in ``spec``, ``inf`` when it is infinite or ``None`` (JSON's
    infinite), ``-`` when it is NaN (not determined).

    Examples
    --------
    >>> bound_text(0.98765, ".3g"), bound_text(None), bound_text(float("-inf")), bound_text(
    ...     float("nan"), "<5"
    ... )
    ('0.988', 'inf', '-inf', '-    ')
    """
    if x is None:
        x = math.inf
    if math.isnan(x):
        width = re.match(r"[<>^]?\d*", spec)
        return format("-", width.group() if width else "")
    return format(x, spec)


def joints_text(values: Sequence[float] | np.ndarray, spec: str = ".3g") -> str:
    """One number per joint, ``0.0012, 0.034``.

    Examples
    --------
    >>> joints_text(np.array([0.0012345, 0.034]))
    '0.00123, 0.034'
    """
    return ", ".join(format(float(v), spec) for v in values)


def per_joint(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Columns ``{name}{i + 1}`` from the rows of ``(n, K)`` arrays, in the given order.

    Examples
    --------
    >>> list(per_joint({"q": np.zeros((2, 3)), "e": np.ones((2, 3))}))
    ['q1', 'q2', 'e1', 'e2']
    """
    return {f"{name}{i + 1}": row for name, array in arrays.items() for i, row in enumerate(array)}


def data_frame(
    columns: Mapping[Any, Any],
    index: Any,
    index_name: str | tuple[str, ...],
    column_names: Sequence[str] | None = None,
) -> pd.DataFrame:
    """A :class:`pandas.DataFrame` of ``columns`` on ``index`` (pandas imported here).

    Parameters
    ----------
    columns : mapping
        Column label -> values (tuples as labels make a :class:`pandas.MultiIndex`).
    index : array_like or sequence of array_like
        The rows (time [s] or frequency [rad/s]); one array per level when ``index_name`` is
        a tuple.
    index_name : str or tuple of str
        The name of the index, with its unit (a tuple: the names of its levels).
    column_names : sequence of str, optional
        The names of the column levels.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ImportError
        pandas is not installed (one line: how to install it).
    """
    try:
        import pandas as pd
    except ImportError as error:  # an optional dependency: say how to get it
        raise ImportError("to_pandas needs pandas: pip install pandas") from error
    if isinstance(index_name, tuple):
        rows = pd.MultiIndex.from_arrays([np.asarray(level) for level in index], names=index_name)
    else:
        rows = pd.Index(np.asarray(index), name=index_name)
    frame = pd.DataFrame({key: np.asarray(value) for key, value in columns.items()}, index=rows)
    if column_names is not None:
        frame.columns.names = list(column_names)
    return frame
