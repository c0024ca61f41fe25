"""``imdob lmi``: is ``A_psi`` (eq. 14) Hurwitz, and is there one ``P_psi`` for condition (15)?

Scans an uncertainty set of inertia pairs ``(M, M_bar)`` (``--set``; each set says which
pairs it contains), searches one common ``P_psi`` without an external SDP solver, verifies it
on a denser grid, brackets the largest admissible uncertainty scale by proofs on both sides
(``--no-scale`` skips it) and, with ``--certificate FILE.npz``, writes the proof (``P``, or
dual matrices ``Z``, or an instability witness ``H``) with the sampled ``M``, ``M_bar``,
``alpha``, ``mu`` so that anyone can re-check it with numpy alone; ``--check FILE.npz`` does
that re-check (exit 0: it holds for the set the other options describe; 1: it does not).
Each search has a time budget (``--time-limit``); one that takes longer than a few seconds
reports its progress on stderr.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.cli.common import (
    CommandOutput,
    load_scenario_from_args,
    parse_complex_list,
    parse_list,
    to_jsonable,
)
from imdob.errors import InputError, require_positive
from imdob.robust.certificate import CertificateFormatError, check_arrays, load_arrays
from imdob.robust.defaults import DEFAULT_TIME_LIMIT, ROBOT_DENSE
from imdob.robust.sets import SETS
from imdob.robust.text import CHECK_STATEMENT, check_text, point_text, robust_text
from imdob.scenario.expressions import parse_expression, parse_integer

if TYPE_CHECKING:
    from imdob.robust.lyapunov import SearchProgress
    from imdob.scenario.model import Scenario

#: Most inertia pairs a grid may hold (about 1 GB for the Hurwitz scan of the dense grid).
MAX_PAIRS = 100_000
#: Seconds a search runs before its progress is shown, and between two progress lines.
PROGRESS_AFTER, PROGRESS_EVERY = 3.0, 2.0


class CertificateError(RuntimeError):
    """``--check``: the certificate does not hold (exit code 1, one line)."""


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``lmi`` subcommand."""
    parser = subparsers.add_parser(
        "lmi",
        parents=parents,
        help="Hurwitz scan of A_psi and a common P_psi for condition (15), with certificate",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    parser._negative_number_matcher = re.compile(r"^-\.?\d")  # lists may start with "-"
    parser.add_argument(
        "--set",
        dest="set_name",
        metavar="NAME",
        default=None,
        help=f"uncertainty set: {SETS.help()} (default: configuration; with --check, the file's)",
    )
    parser.add_argument(
        "--samples",
        metavar="N",
        help="samples of the set, >= 2 (default: "
        + ", ".join(f"{name} {kind.samples}" for name, kind in SETS.items())
        + "; the box pairs N (N + 2) inertias; with --check, the file's)",
    )
    parser.add_argument(
        "--dense",
        metavar="N",
        help="samples of the verification grid (default 4 (N - 1) + 1; a URDF arm: "
        f"{ROBOT_DENSE} configurations); at most {MAX_PAIRS} pairs (box: N (N + 2))",
    )
    files = parser.add_mutually_exclusive_group()
    files.add_argument(
        "--certificate", metavar="FILE.npz", help="write the proof (P, or Z, or H, with M, ...)"
    )
    files.add_argument(
        "--check",
        metavar="FILE.npz",
        help="re-check a certificate file (numpy only) for the set the other options describe;"
        " exit 1 if it does not hold",
    )
    alpha = parser.add_mutually_exclusive_group()
    alpha.add_argument(
        "--alpha-poles", metavar="LIST", help="roots of p_alpha (default: the scenario's)"
    )
    alpha.add_argument("--alpha", metavar="LIST", help="coefficients alpha_1,...,alpha_nu")
    parser.add_argument("--mu", metavar="X", help="observer gain mu > 0 (default: the scenario's)")
    parser.add_argument(
        "--ratio", metavar="LO,HI", help="--set ratio: band of m/m_bar (default: the arm's)"
    )
    parser.add_argument(
        "--m-bar", metavar="X", help="--set ratio: model inertia m_bar (default 1; sets mu/m_bar)"
    )
    parser.add_argument(
        "--set-scale",
        metavar="S",
        help="geodesic scale of the actual inertia in the set (0 nominal, 1 actual; default 1;"
        " with --check, the file's)",
    )
    parser.add_argument(
        "--no-scale", action="store_true", help="skip the bisection of the admissible scale"
    )
    parser.add_argument(
        "--time-limit",
        metavar="S",
        help=f"seconds for each search of P_psi (default {DEFAULT_TIME_LIMIT:g}; the scale "
        f"bisection gets 10 x S in all; 'none': no limit); a search cut short is inconclusive",
    )


def run(args: argparse.Namespace) -> CommandOutput:
    """Run :func:`imdob.robust.analysis.robust_analysis` with the options, or ``--check``."""
    from imdob.robust.analysis import robust_analysis

    scenario = load_scenario_from_args(args)
    stored = None if args.check is None else _read_certificate(args.check)
    set_name = SETS.check(
        args.set_name if args.set_name is not None else _stored(stored, "set", "configuration")
    )
    alpha = _alpha(args, scenario.internal_model_observer().internal_model.nu)
    largest_dense = _largest_grid(set_name)
    dense = _integer("--dense", args.dense, largest_dense)
    # without --dense, the verification grid has 4 (samples - 1) + 1 samples
    largest = largest_dense if dense is not None else (largest_dense - 1) // 4 + 1
    samples = _integer("--samples", args.samples, largest)
    certificate = None if args.certificate is None else _certificate_path(args.certificate)
    options = _set_options(args, set_name)
    mu = None if args.mu is None else require_positive("--mu", parse_expression("--mu", args.mu))
    set_scale = 1.0
    if args.set_scale is not None:
        set_scale = parse_expression("--set-scale", args.set_scale)
    elif stored is not None:
        set_scale = float(_stored(stored, "scale_of_set", 1.0))
    if stored is not None:
        if samples is None:  # the file's, held to the option's bound (no dense grid here)
            samples = _stored_count(stored, "samples", largest_dense) or min(
                len(stored["M"]), largest_dense
            )
        if "dense" in stored:
            _stored_count(stored, "dense", largest_dense)
        return _check(args.check, stored, scenario, set_name, samples, set_scale, alpha, mu,
                      options)  # fmt: skip
    result = robust_analysis(
        scenario,
        set_name,
        samples,
        dense=dense,
        alpha=alpha,
        mu=mu,
        scale=not args.no_scale,
        set_scale=set_scale,
        time_limit=_time_limit(args.time_limit),
        progress=_Progress(),
        **options,
    )
    data = to_jsonable(result.to_dict())  # a non-finite number fails before the file
    text = robust_text(result)
    files: tuple[str, ...] = ()
    if certificate is not None:
        try:  # checked again at the moment of replacing: a file put there meanwhile is kept
            path = result.save_certificate(certificate, may_replace=_is_certificate)
        except FileExistsError:
            raise InputError(
                f"--certificate must be a new file or a certificate imdob wrote, got "
                f"{str(certificate)!r}: another file appeared there while the search ran (it "
                "was left alone and the certificate was not written)"
            ) from None
        except OSError as exc:
            raise InputError(
                f"--certificate must be a writable file, got {str(certificate)!r}: {exc.strerror}"
            ) from None
        data["certificate"] = str(path)
        files = (str(path),)
        text += f"\n  certificate written to {path}"
    return CommandOutput(data, text, files)


class _Progress:
    """Progress lines on stderr for a search that has run for more than a few seconds."""

    def __init__(self) -> None:
        self.last = -math.inf

    def __call__(self, p: SearchProgress) -> None:
        now = time.perf_counter()
        if p.seconds < PROGRESS_AFTER or now - self.last < PROGRESS_EVERY:
            return
        self.last = now
        print(
            f"imdob lmi: searching P_psi on {p.active} of {p.samples} pairs: round {p.round}, "
            f"iteration {p.iteration}, margin in [{p.lower:.3g}, {p.upper:.3g}], "
            f"{p.seconds:.0f} s",
            file=sys.stderr,
            flush=True,
        )


def _alpha(args: argparse.Namespace, nu: int) -> np.ndarray | None:
    from imdob.observer.filter import alpha_from_poles, validate_alpha

    if args.alpha_poles is not None:
        return alpha_from_poles(parse_complex_list("alpha_poles", args.alpha_poles), nu)
    if args.alpha is not None:
        return validate_alpha(parse_list("alpha", args.alpha), nu)
    return None


def _set_options(args: argparse.Namespace, set_name: str) -> dict[str, Any]:
    options: dict[str, Any] = {}
    if args.ratio is not None or args.m_bar is not None:
        if set_name != "ratio":
            given = "--ratio" if args.ratio is not None else "--m-bar"
            raise InputError.rule(given, "be given only with --set ratio", set_name)
        if args.ratio is not None:
            options["band"] = parse_list("--ratio", args.ratio)
        if args.m_bar is not None:
            options["m_bar"] = parse_expression("--m-bar", args.m_bar)
    return options


def _time_limit(text: str | None) -> float | None:
    if text is None:
        return DEFAULT_TIME_LIMIT
    if text.strip().lower() == "none":
        return None
    return require_positive("--time-limit", parse_expression("--time-limit", text))


def _largest_grid(set_name: str) -> int:
    """Most samples a grid of the set may have: at most :data:`MAX_PAIRS` pairs."""
    pairs = SETS[set_name].pairs
    low, high = 2, MAX_PAIRS
    while low < high:  # largest n with pairs(n) <= MAX_PAIRS
        mid = (low + high + 1) // 2
        low, high = (mid, high) if pairs(mid) <= MAX_PAIRS else (low, mid - 1)
    return low


def _integer(name: str, text: str | None, largest: int) -> int | None:
    if text is None:
        return None
    value = parse_integer(name, text, low=2)
    if value > largest:
        raise InputError.rule(name, f"be <= {largest} (at most {MAX_PAIRS} inertia pairs)", value)
    return value


def _certificate_path(text: str) -> Path:
    """``--certificate`` as a path to a new or existing file in an existing directory."""
    path = Path(text)
    if not text.strip() or path.is_dir():
        raise InputError.rule("--certificate", "be a file name, not a directory", text)
    if not path.parent.is_dir():
        raise InputError.rule("--certificate", "be in an existing directory", text)
    if path.exists() and not _is_certificate(path):
        raise InputError.rule(
            "--certificate", "be a new file or a certificate imdob wrote (not another file)", text
        )
    return path


def _is_certificate(path: Path) -> bool:
    """Whether ``path`` is an ``.npz`` holding a certificate's pairs (what ``--certificate``
    writes), so replacing it replaces imdob's own output."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {"M", "M_bar", "alpha", "mu"} <= set(npz.files)
    except (OSError, ValueError):
        return False


# ------------------------------------------------------------------------------- --check
def _read_certificate(text: str) -> dict[str, np.ndarray]:
    """The arrays of a certificate file, checked on its own pairs first (malformed: exit 2).

    The file is read once, only the arrays a certificate holds, each bounded before it is
    inflated (:func:`imdob.robust.certificate.load_arrays`)."""
    try:
        stored = load_arrays(text)
        check_arrays(stored)  # validates every array it needs
    except CertificateFormatError as exc:
        raise InputError(f"--check: {exc}") from None
    return stored


def _stored_count(stored: dict[str, np.ndarray], key: str, largest: int) -> int | None:
    """The file's sample count ``key``, held to the same bound as the option."""
    if key not in stored:
        return None
    value = stored[key]
    if value.ndim != 0 or value.dtype.kind not in "iu":
        raise InputError.rule(f"--check: the file's {key!r}", "be an integer", value.tolist())
    count = int(value)
    if not 2 <= count <= largest:
        raise InputError.rule(
            f"--check: the file's {key!r}",
            f"be in 2..{largest} (at most {MAX_PAIRS} inertia pairs)",
            count,
        )
    return count


def _stored(stored: dict[str, np.ndarray] | None, key: str, default: Any) -> Any:
    if stored is None or key not in stored:
        return default
    return stored[key].item() if stored[key].ndim == 0 else stored[key]


def _check(
    path: str,
    stored: dict[str, np.ndarray],
    scenario: Scenario,
    set_name: str,
    samples: int | None,
    set_scale: float,
    alpha: np.ndarray | None,
    mu: float | None,
    options: dict[str, Any],
) -> CommandOutput:
    """``--check``: the file's proof on its own pairs, then for the set the options describe.

    The set is rebuilt from the scenario and the options (by default the file's set name,
    sample count and scale); if its pairs, ``alpha`` or ``mu`` differ from the file's, the
    file's proof is checked against the rebuilt pairs instead, so a certificate for another
    set or design does not hold.
    """
    from imdob.robust.sets import alpha_and_mu, build_set

    own = check_arrays(stored)
    alpha_t, mu_f = alpha_and_mu(scenario, alpha, mu)
    requested = build_set(set_name, scenario, samples, scale=set_scale, **options)
    if "added" in stored and "dense" in stored:  # searched with samples added by refinement
        dense = build_set(set_name, scenario, int(stored["dense"]), scale=set_scale, **options)
        requested = requested.extended(dense, _added(stored["added"], dense.n_samples))
    arrays = {"M": requested.M, "M_bar": requested.M_bar, "alpha": np.array(alpha_t),
              "mu": np.array(mu_f)}  # fmt: skip
    same = all(
        stored[key].shape == value.shape and np.allclose(stored[key], value, rtol=1e-12, atol=0)
        for key, value in arrays.items()
    )
    result = own if same else check_arrays({**stored, **arrays})
    worst = result["worst_sample"]
    data = {
        "check": str(path),
        "holds": bool(result["holds"]),
        "proof": result["proof"],
        "claim": result["claim"],
        "detail": result["detail"],
        "worst_sample": worst,
        "worst_at": None if worst is None else requested.point(worst),
        "set": set_name,
        "description": requested.description,
        "n_samples": requested.n_samples,
        "same_pairs_as_file": same,
        "on_stored_pairs": own,
        "statement": CHECK_STATEMENT,
    }
    data = to_jsonable(data)
    if not data["holds"]:
        where = "" if same else f" for the requested {set_name} set (not the file's pairs)"
        at = (
            ""
            if worst is None
            else f"; worst sample {worst} ({point_text(requested.point(worst))})"
        )
        raise CertificateError(f"certificate {path} does not hold{where}: {result['detail']}{at}")
    return CommandOutput(data, check_text(str(path), result, requested.description))


def _added(added: np.ndarray, dense: int) -> np.ndarray:
    """The file's ``added`` indices: distinct integers of the ``dense``-sample set."""
    if added.ndim != 1 or (added.size and added.dtype.kind not in "iu"):
        raise InputError.rule("--check: the file's 'added'", "be a list of integers", added.shape)
    if added.size and (added.min() < 0 or added.max() >= dense):
        raise InputError.rule(
            "--check: the file's 'added'",
            f"hold sample indices in 0..{dense - 1} of its {dense}-sample verification set",
            f"{int(added.min())}..{int(added.max())}",
        )
    if np.unique(added).size != added.size:
        raise InputError.rule("--check: the file's 'added'", "hold distinct indices", added.size)
    return added
