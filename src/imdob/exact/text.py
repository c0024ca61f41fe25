"""The pole certificate in words: the text ``imdob poles`` prints."""

from __future__ import annotations

import sympy as sp

from imdob.exact.certificate import SymbolicCertificate
from imdob.exact.typeset import pole_text

__all__ = ["certificate_text"]


def certificate_text(cert: SymbolicCertificate) -> str:
    """What ``imdob poles`` prints: the inputs, ``1 - Q`` factored, the pole table, the checks
    and the verdict.

    Parameters
    ----------
    cert : SymbolicCertificate
        The result of :func:`imdob.exact.certificate.certify_poles`.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    join = ", ".join
    lines = [
        "Pole certificate of 1/(1 - Q_chi(s)), observer filter of eq. (11)",
        f"  frequencies  {join(str(w) for w in cert.frequencies)} rad/s   (nu = {cert.nu})",
        f"  alpha        {join(str(a) for a in cert.alpha)}",
        f"  sigma        {cert.sigma}",
        f"  1 - Q(s)   = {cert.one_minus_q_factored}",
        "",
        f"  {'pole of 1/(1 - Q)':<24}{'multiplicity':<14}expected",
    ]
    expected = cert.expected_poles
    for root, mult in cert.poles:
        match = any(m == mult and sp.expand(root - r) == 0 for r, m in expected)
        lines.append(f"  {pole_text(root):<24}{mult:<14}{'yes' if match else 'NO'}")
    for root, mult in expected:
        if not any(m == mult and sp.expand(root - r) == 0 for r, m in cert.poles):
            lines.append(f"  {pole_text(root):<24}{mult:<14}MISSING")
    lines.append("")
    names = {True: "yes", False: "NO", None: "undecided (see conditions)"}
    lines.extend(f"  {name:<40}{names[value]}" for name, value in cert.checks.items())
    lines.extend(f"  condition: {sp.sstr(c)} != 0" for c in cert.check.conditions)
    lines.extend(f"  assumption: {a}" for a in cert.assumptions)
    if cert.max_abs_one_minus_q_at_frequencies is not None:
        lines.append(
            "  max |1 - Q(j w_k)| in double precision (scaled realization): "
            f"{cert.max_abs_one_minus_q_at_frequencies:.3g}"
        )
    verdict = "yes" if cert.verified else "NO"
    if cert.verified and cert.assumptions:
        verdict += ", under the assumptions above"
    lines.append(f"verified: {verdict}   ({cert.seconds:.3f} s)")
    return "\n".join(lines)
