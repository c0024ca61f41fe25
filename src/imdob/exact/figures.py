"""Pole map of ``1/(1 - Q_chi)`` from a :class:`~imdob.exact.certificate.SymbolicCertificate` (no
pyplot).

Left: the poles the certificate found (exact, drawn at their values) against the poles the
internal model must put there (``0`` and ``+-j w_k``). Right: the zeros of ``1/(1 - Q_chi)``,
the roots of ``p_alpha(sigma s)``, i.e. the roots of ``p_alpha`` divided by ``sigma``: the
filter's bandwidth. Nothing is recomputed but the numeric roots of that known polynomial. One
legend, under both panels, names the three kinds of marker.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from imdob._style import LEGEND
from imdob.exact.polynomials import p_alpha_at_sigma_s

if TYPE_CHECKING:  # pragma: no cover
    from imdob.exact.certificate import SymbolicCertificate

#: ``1/(1 - Q_chi)`` in matplotlib's mathtext.
_INVERSE = r"$1/(1 - Q_\chi)$"


def pole_map(cert: SymbolicCertificate) -> Figure:
    """The certificate's poles against the expected ones, and the filter's poles.

    Parameters
    ----------
    cert : SymbolicCertificate
        A numeric certificate (frequencies, ``alpha`` and ``sigma`` numbers).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If the certificate holds symbols (there is nothing to place on a plane).

    Examples
    --------
    >>> from imdob.exact.certificate import certify_poles
    >>> fig = pole_map(certify_poles([0, 2]))
    >>> print(fig.axes[0].get_title())
    poles of $1/(1 - Q_\\chi)$: verified
    """
    if not all(x.is_number for x in (*cert.frequencies, *cert.alpha, cert.sigma)):
        raise ValueError("a pole map needs a numeric certificate (no symbols)")
    fig = Figure(figsize=(7.0, 3.8), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=(1, 1.25))
    _poles_panel(left, cert)
    _zeros_panel(right, cert)
    fig.legend(loc="outside lower center", ncols=3, **LEGEND)
    fig.suptitle(
        f"Internal model: {_INVERSE} has its poles exactly at the disturbance frequencies"
        if cert.verified
        else f"Internal model: the poles of {_INVERSE} differ from the disturbance frequencies",
        fontsize=10,
    )
    return fig


def _poles_panel(ax, cert: SymbolicCertificate) -> None:
    expected = np.array([complex(sp.N(r)) for r, _ in cert.expected_poles])
    ax.plot(expected.real, expected.imag, "o", ms=11, mfc="none", mec="0.2", label="poles expected")
    for r, m in cert.poles:
        z = complex(sp.N(r))
        ax.plot(z.real, z.imag, "x", color="C0", ms=8, mew=1.8)
        if m > 1:
            ax.annotate(f"×{m}", (z.real, z.imag), xytext=(7, 4), textcoords="offset points")
    ax.plot([], [], "x", color="C0", ms=8, mew=1.8, label="poles found (exact)")
    span = 1.25 * max(1.0, float(np.max(np.abs(expected.imag))))
    ax.set_xlim(-0.8 * span, 0.8 * span)
    ax.set_ylim(-span, span)
    ax.axhline(0, color="0.6", lw=0.7)
    ax.axvline(0, color="0.6", lw=0.7)
    ax.set_xlabel("Re s [rad/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title(f"poles of {_INVERSE}: {'verified' if cert.verified else 'NOT verified'}")
    ax.grid(True, alpha=0.3)


def _zeros_panel(ax, cert: SymbolicCertificate) -> None:
    poly = p_alpha_at_sigma_s(cert.alpha, cert.sigma)
    # Exact roots (CRootOf) with multiplicities: a repeated root such as the paper's
    # (s + 1000)^7 would come back from a floating-point solver spread by ~eps^(1/7).
    groups = Counter(complex(sp.N(r)) for r in poly.all_roots())
    scale = max(abs(z) for z in groups)
    for z, m in groups.items():
        ax.plot(z.real, z.imag, "o", color="C0", ms=7, mfc="none", mew=1.6)
        if m > 1:
            ax.annotate(f"×{m}", (z.real, z.imag), xytext=(7, 4), textcoords="offset points")
    label = r"zeros: roots of $p_\alpha(\sigma s)$ = roots of $p_\alpha$ / $\sigma$"
    ax.plot([], [], "o", color="C0", mfc="none", mew=1.6, label=label)
    ax.axhline(0, color="0.6", lw=0.7)
    ax.axvline(0, color="0.6", lw=0.7)
    ax.set_xlim(-1.2 * scale, 0.2 * scale)
    ax.set_ylim(-0.7 * scale, 0.7 * scale)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=4))  # labels like -1200 need room
    ax.set_xlabel("Re s [rad/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title(f"zeros of {_INVERSE}: roots of $p_\\alpha(\\sigma s)$")
    ax.grid(True, alpha=0.3)
