"""The ``imdob`` command line: a thin shell over the library.

Each subcommand lives in its own module of this package and provides ``register(subparsers,
parents)`` (adds its parser) and ``run(args) -> CommandOutput``. Every subcommand takes
``--scenario FILE`` and ``--json``. Bad input (:class:`~imdob.errors.InputError`, also from
argparse) prints one line on stderr and exits with code 2; a failed simulation
(:class:`~imdob.errors.SimulationError`) or report stage
(:class:`~imdob.errors.ReportError`) exits with code 1, and so does any other failure (a
numerical breakdown, a non-finite number in the results): one line naming the command and the
error, never a traceback. NumPy's RuntimeWarnings (overflow, invalid value) are not printed:
stderr holds at most the one error line (and ``imdob report``'s progress). With the
environment variable ``IMDOB_DEBUG=1`` unexpected failures raise with their traceback and the
warnings are shown, for whoever is chasing a bug.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import shlex
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from imdob.cli.common import CommandOutput, to_jsonable
from imdob.errors import InputError, ReportError, SimulationError

#: Subcommand modules, in the order ``imdob --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "poles",
    "scenario",
    "report",
    "loop",
    "lmi",
    "simulate",
    "digital",
    "design",
    "campaign",
    "export",
)

__all__ = ["COMMANDS", "CommandOutput", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block) and exit code 2.

    Values that start with a minus sign and a digit (``--alpha-poles -1,-2+1j,-2-1j``) are
    taken as values, not options: no imdob option looks like a negative number.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(f"{message} (see `{self.prog} --help`)")


def build_parser() -> argparse.ArgumentParser:
    """The full ``imdob`` parser with every subcommand registered."""
    from imdob._version import __version__

    parser = _Parser(prog="imdob", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"imdob {__version__}")
    common = _Parser(add_help=False)
    common.add_argument(
        "--scenario",
        metavar="FILE",
        default=None,
        help="scenario TOML file (default: the embedded paper scenario, see `imdob scenario`)",
    )
    common.add_argument(
        "--robot",
        metavar="NAME",
        default=None,
        help="a URDF arm instead of the paper's: panda, ur5 or a URDF file, with the template "
        "reference and disturbance of `imdob scenario --robot NAME` (needs the robots extra)",
    )
    common.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout and nothing else"
    )
    # not ``required``: argparse would report a missing COMMAND before an unknown option
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"imdob.cli.{name}").register(subparsers, [common])
    return parser


def _note(message: Warning | str, category: type[Warning], *args: object, **kwargs: object) -> None:
    """Show a warning (a scenario file's deprecated key) as one line on stderr."""
    print(f"imdob: note: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 failure, 2 bad input)."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    command = "imdob"
    debug = os.environ.get("IMDOB_DEBUG") == "1"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default" if debug else "ignore", RuntimeWarning)
            warnings.showwarning = _note  # deprecation notes: one line each on stderr
            parser = build_parser()
            args = parser.parse_args(arguments)
            if args.command is None:
                parser.error("the following arguments are required: COMMAND")
            command = f"imdob {args.command}"
            args.command_line = "imdob " + shlex.join(arguments)
            output: CommandOutput = importlib.import_module(f"imdob.cli.{args.command}").run(args)
            # every result is checked for non-finite numbers, the text as well as the JSON
            data = json.dumps(to_jsonable(output.data), allow_nan=False)
    except InputError as exc:
        return _fail(str(exc), 2)
    except (SimulationError, ReportError) as exc:
        return _fail(str(exc), 1)
    except KeyboardInterrupt:
        print("imdob: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # the one-line promise holds for every failure
        if debug:
            raise
        return _fail(f"{command} failed: {type(exc).__name__}: {exc}", 1)
    if args.json:
        sys.stdout.write(data + "\n")
    elif output.text:
        sys.stdout.write(output.text.rstrip("\n") + "\n")
    return 0


def _fail(message: str, code: int) -> int:
    """Print ``message`` as the single ``imdob: error:`` line on stderr; return ``code``."""
    print("imdob: error: " + " ".join(message.splitlines()), file=sys.stderr)
    return code
