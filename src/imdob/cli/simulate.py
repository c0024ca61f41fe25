"""``imdob simulate``: one closed-loop run of Section V with its status and metrics.

``--controller`` names a run of :data:`imdob.controllers.CONTROLLERS`: ``nominal`` is computed
torque on the nominal plant without disturbance (the paper's ``q-bar``); ``ct`` is computed
torque on the actual, disturbed plant; every registered observer is a run too (``proposed``, the
paper's controller; ``chen``, Chen's observer [11]; ...). ``--sigma`` and ``--alpha-poles``
apply to the observers that have those parameters (the proposed one). Every finished run other
than ``nominal`` is compared with a nominal run on the same grid (``rms_diff_nominal``).

Exit codes. A run that diverges, that the integrator gives up on or that uses up its budget
(``--max-seconds``) is a result, not a failure of the command: it exits 0, the first line of
the text says ``DIVERGED at t = ...`` (or ``FAILED``, ``STOPPED``) with the quantity, the JSON
has ``success: false``, ``status`` (SciPy's convention: -1 failed, -2 diverged, -3 stopped),
``outcome``, ``message`` and ``t_failure``, every metric is ``null`` (the numbers of a run
that did not finish are not results) and ``--out`` writes the samples computed up to the
failure. Bad input, including a grid or horizon the run cannot resolve
(:func:`imdob.simulation.simulate.check_resolution`), exits 2 before any work; a nominal run
that does not finish, which leaves nothing to compare with, exits 1.

A URDF arm (``--robot NAME`` or a scenario with ``[plant] robot``) reports the torque used
against the URDF's ``effort`` limit per joint (``torque_peak``, ``effort``, ``effort_used``;
not enforced).
"""

from __future__ import annotations

import argparse
from typing import Any

from imdob.cli.common import (
    CommandOutput,
    apply_design_options,
    load_scenario_from_args,
    output_folder,
    to_jsonable,
    write_outputs,
)
from imdob.controllers import CONTROLLERS
from imdob.errors import InputError, require_open_interval, require_positive
from imdob.observer import OBSERVERS
from imdob.scenario.expressions import parse_expression
from imdob.simulation.integrators import DEFAULT_MAX_SECONDS, INTEGRATORS


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``simulate`` subcommand."""
    parser = subparsers.add_parser(
        "simulate",
        parents=parents,
        help=f"simulate one closed loop ({', '.join(CONTROLLERS)}) and print its metrics",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    parser.add_argument(
        "--controller",
        metavar="NAME",
        default="proposed",
        help=f"{CONTROLLERS.help()} (default: proposed)",
    )
    parser.add_argument("--sigma", metavar="S", help="0 < sigma < 1 (default: the scenario's)")
    parser.add_argument(
        "--alpha-poles",
        metavar="LIST",
        help="roots of p_alpha, e.g. -1,-2+1j,-2-1j (default: the scenario's, all at -1)",
    )
    parser.add_argument(
        "--out", metavar="DIR", help="also write DIR/trajectory.csv (t, q, qd, e, tau per sample)"
    )
    parser.add_argument("--rtol", metavar="X", help="relative tolerance (default: the scenario's)")
    parser.add_argument("--atol", metavar="X", help="absolute tolerance (default: the scenario's)")
    parser.add_argument("--method", metavar="NAME", default="LSODA", help=INTEGRATORS.help())
    parser.add_argument(
        "--max-seconds",
        metavar="S",
        default=f"{DEFAULT_MAX_SECONDS:g}",
        help="wall-time budget of each run [s]; a run that uses it up is reported as stopped "
        f"(default {DEFAULT_MAX_SECONDS:g})",
    )


def run(args: argparse.Namespace) -> CommandOutput:
    """Simulate, compute the metrics, optionally write the trajectory."""
    from imdob.simulation.simulate import simulate
    from imdob.simulation.text import simulation_text

    controller = CONTROLLERS.check(args.controller, "--controller")
    method = INTEGRATORS.check(args.method, "--method")
    observer = CONTROLLERS[controller].observer
    for flag, value in (("--sigma", args.sigma), ("--alpha-poles", args.alpha_poles)):
        key = flag[2:].replace("-", "_")
        owners = [name for name, cls in OBSERVERS.items() if key in cls.keys]
        if value is not None and observer not in owners:
            raise InputError(
                f"{flag} applies only to --controller {' or '.join(owners)}, "
                f"got --controller {controller}"
            )
    scenario = apply_design_options(load_scenario_from_args(args), args)
    options: dict[str, Any] = {
        "method": method,
        "max_seconds": require_positive(
            "--max-seconds", parse_expression("--max-seconds", args.max_seconds)
        ),
    }
    if args.rtol is not None:
        options["rtol"] = require_open_interval(
            "--rtol", parse_expression("--rtol", args.rtol), 0.0, 1.0
        )
    if args.atol is not None:
        options["atol"] = require_positive("--atol", parse_expression("--atol", args.atol))
    out_dir = output_folder("--out", args.out, ["trajectory.csv"])

    result = simulate(scenario, controller, **options)
    nominal = None
    if controller != "nominal" and result.success:
        nominal = simulate(scenario, "nominal", **options).raise_for_status()
    data = to_jsonable(result.to_dict(nominal))  # a non-finite number fails before any file
    files: tuple[str, ...] = ()
    if out_dir is not None:
        csv_text = result.trajectory_csv()
        (path,) = write_outputs(
            "--out", out_dir, {"trajectory.csv": (lambda stream: stream.write(csv_text), False)}
        )
        files = (path,)
        data["trajectory"] = path
    text = simulation_text(result, nominal)
    if files:
        text += f"\n  wrote {files[0]}"
    return CommandOutput(data=data, text=text, files=files)
