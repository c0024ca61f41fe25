"""``imdob poles``: exact certificate of the poles of ``1/(1 - Q_chi)`` (filter of eq. 11).

Numbers are parsed exactly: decimal and fraction text (``1.5``, ``1e-3``, ``1/3``) become the
rationals they spell; other expressions (``pi/5``) are evaluated in double precision and then
rationalised from their shortest repr; complex ``--alpha-poles`` entries are parsed as Python
complex numbers and each part rationalised the same way (exact for up to 15 significant
digits). See :func:`imdob.exact.numbers.exact_number`.
"""

from __future__ import annotations

import argparse
from typing import Any

from imdob.cli.common import CommandOutput, load_scenario_from_args, parse_complex_list
from imdob.errors import InputError


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``poles`` subcommand."""
    parser = subparsers.add_parser(
        "poles",
        parents=parents,
        help="exact (SymPy) pole certificate of 1/(1 - Q_chi) for the filter of eq. (11)",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    parser.add_argument(
        "--frequencies",
        metavar="LIST",
        help="disturbance frequencies [rad/s], comma-separated, 0 for a constant "
        "(default: the scenario's, else the paper's 0,2,3,5)",
    )
    alpha = parser.add_mutually_exclusive_group()
    alpha.add_argument(
        "--alpha-poles",
        metavar="LIST",
        help="roots of p_alpha, e.g. -1,-2+1j,-2-1j (default: all at -1)",
    )
    alpha.add_argument(
        "--alpha", metavar="LIST", help="coefficients alpha_1,...,alpha_nu of p_alpha"
    )
    parser.add_argument("--sigma", metavar="S", help="0 < sigma < 1 (default: 0.001)")
    parser.add_argument(
        "--symbolic",
        action="store_true",
        help="keep alpha_1..alpha_nu and sigma as symbols",
    )
    parser.add_argument(
        "--symbolic-frequencies",
        action="store_true",
        help="replace the positive frequencies by symbols w_1 < ... < w_k (0 stays)",
    )


def run(args: argparse.Namespace) -> CommandOutput:
    """Build the certificate from the options (and ``--scenario`` defaults)."""
    from imdob.exact.certificate import certify_poles
    from imdob.exact.text import certificate_text

    scenario = load_scenario_from_args(args)
    observer = scenario.internal_model_observer()
    frequencies: list[Any] = list(observer.internal_model.disturbance.frequencies)
    sigma: Any = observer.sigma
    alpha_poles: list[Any] | None = list(observer.alpha_poles or ()) or None
    if args.frequencies is not None:
        frequencies = _items("frequencies", args.frequencies)
        alpha_poles = None  # the scenario's roots are for its own nu
    if args.symbolic:
        given = {"--sigma": args.sigma, "--alpha": args.alpha, "--alpha-poles": args.alpha_poles}
        for option, value in given.items():
            if value is not None:
                raise InputError.rule(option, "not be given with --symbolic", value)
        certificate = certify_poles(
            frequencies, symbolic=True, symbolic_frequencies=args.symbolic_frequencies
        )
    else:
        if args.sigma is not None:
            sigma = args.sigma
        alpha = None if args.alpha is None else _items("alpha", args.alpha)
        if args.frequencies is not None and alpha is None and args.alpha_poles is None:
            _check_default_order(frequencies)
        if args.alpha_poles is not None:
            alpha_poles = parse_complex_list("alpha_poles", args.alpha_poles)
        certificate = certify_poles(
            frequencies,
            sigma=sigma,
            alpha=alpha,
            alpha_poles=None if alpha is not None else alpha_poles,
            symbolic_frequencies=args.symbolic_frequencies,
        )
    return CommandOutput(certificate.to_dict(), certificate_text(certificate))


def _check_default_order(frequencies: list[str]) -> None:
    """``--frequencies`` with the default alpha: nu must be at most ``MAX_DEFAULT_NU``."""
    from imdob.observer.filter import MAX_DEFAULT_NU
    from imdob.scenario.expressions import parse_expression

    try:
        nu = sum(1 if parse_expression("--frequencies", w) == 0 else 2 for w in frequencies)
    except InputError:
        return  # the exact parser names the entry
    if nu > MAX_DEFAULT_NU:
        raise InputError(
            f"--frequencies must give a model order nu <= {MAX_DEFAULT_NU} with the default "
            f"alpha (p_alpha = (s + 1)^nu is not Hurwitz in double precision beyond), got "
            f"{len(frequencies)} frequencies (nu = {nu})"
        )


def _items(name: str, text: str) -> list[str]:
    """Split ``"0, 1.5,7"`` into its entries, kept as text (exact parsing happens later)."""
    if not text.strip():
        return []
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise InputError.rule(name, "be a comma-separated list of numbers", text)
    return items
