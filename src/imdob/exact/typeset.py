"""Formulas of the certificate typeset for reports: LaTeX for Markdown, MathML for HTML.

:func:`equation` gives both renderings of ``lhs = rhs`` from the same SymPy expressions: LaTeX
(``sympy.latex``) and presentation MathML (SymPy's MathML printer), which every current browser
draws natively, with no script or font to load. The left-hand sides name the filter as the
paper does: :data:`ONE_MINUS_Q` is ``1 - Q_chi(s)`` and :data:`INVERSE` is
``1/(1 - Q_chi(s))``, with ``Q_chi`` typeset as Q with subscript chi. :func:`pole_text` writes a
pole as plain text in engineering notation (``2j``, ``-2j``, ``j 3/2``, ``j w_1``), not SymPy's
``2*I``.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.printing.mathml import MathMLPresentationPrinter

from imdob.exact.polynomials import s

#: ``Q_chi(s)``, the filter of eq. (11), as an undefined function of ``s``.
Q_CHI = sp.Function("Q_chi")(s)
#: ``1 - Q_chi(s)``, unevaluated.
ONE_MINUS_Q = sp.Add(1, -Q_CHI, evaluate=False)
#: ``1/(1 - Q_chi(s))``, unevaluated.
INVERSE = sp.Pow(ONE_MINUS_Q, -1, evaluate=False)


@dataclass(frozen=True)
class Formula:
    """One display formula in two renderings of the same expressions.

    Attributes
    ----------
    latex : str
        LaTeX, without delimiters.
    mathml : str
        A presentation MathML ``<math display="block">`` element for HTML (which needs no
        namespace attribute), with the LaTeX as its TeX annotation (not drawn).
    """

    latex: str
    mathml: str


class _Presentation(MathMLPresentationPrinter):
    """SymPy's presentation MathML printer, with an undefined function's name typeset like a
    symbol's (``Q_chi(s)``: Q with subscript chi; SymPy's own prints the name as one word)."""

    def _print_AppliedUndef(self, e: AppliedUndef) -> Any:
        row = self.dom.createElement("mrow")
        row.appendChild(self._print(sp.Symbol(e.func.__name__)))
        for text, arguments in (("(", e.args), (")", ())):
            bracket = self.dom.createElement("mo")
            bracket.appendChild(self.dom.createTextNode(text))
            row.appendChild(bracket)
            for i, argument in enumerate(arguments):
                if i:
                    comma = self.dom.createElement("mo")
                    comma.appendChild(self.dom.createTextNode(","))
                    row.appendChild(comma)
                row.appendChild(self._print(argument))
        return row


def equation(lhs: sp.Expr, rhs: sp.Expr) -> Formula:
    """``lhs = rhs`` in LaTeX and in presentation MathML.

    Parameters
    ----------
    lhs, rhs : sympy.Expr
        The two sides, printed as they are (pass unevaluated expressions such as
        :data:`ONE_MINUS_Q` to keep their form).

    Returns
    -------
    Formula

    Examples
    --------
    >>> f = equation(ONE_MINUS_Q, s / (s + 1))
    >>> f.latex
    '1 - Q_{\\\\chi}{\\\\left(s \\\\right)} = \\\\frac{s}{s + 1}'
    >>> "<msub><mi>Q</mi><mi>&#967;</mi></msub>" in f.mathml
    True
    """
    latex = f"{sp.latex(lhs)} = {sp.latex(rhs)}"
    # SymPy writes a minus as the hyphen "-"; MathML draws U+2212, the minus sign, at its width
    body = (
        _Presentation()
        .doprint(sp.Eq(lhs, rhs, evaluate=False))
        .replace("<mo>-</mo>", "<mo>&#8722;</mo>")
    )
    annotation = f'<annotation encoding="application/x-tex">{html.escape(latex)}</annotation>'
    mathml = f'<math display="block"><semantics><mrow>{body}</mrow>{annotation}</semantics></math>'
    return Formula(latex, mathml)


def pole_text(root: sp.Expr) -> str:
    """A pole as plain text: real part, then the imaginary part with ``j``.

    Examples
    --------
    >>> [pole_text(r) for r in (sp.Integer(0), 2 * sp.I, -2 * sp.I, sp.Rational(-1, 2) + 3 * sp.I)]
    ['0', '2j', '-2j', '-1/2 + 3j']
    >>> w = sp.Symbol("w_1", positive=True)
    >>> [pole_text(-sp.I * w), pole_text(sp.I * sp.Rational(3, 2)), pole_text(sp.I)]
    ['-j w_1', 'j 3/2', 'j']
    """
    real, imag = (sp.simplify(part) for part in root.as_real_imag())
    if imag == 0:
        return sp.sstr(real)
    sign = "-" if imag.could_extract_minus_sign() else "+"
    size = -imag if sign == "-" else imag
    part = "j" if size == 1 else f"{size}j" if size.is_Integer else f"j {sp.sstr(size)}"
    if real == 0:
        return part if sign == "+" else f"-{part}"
    return f"{sp.sstr(real)} {sign} {part}"
