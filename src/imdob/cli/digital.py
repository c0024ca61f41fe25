"""``imdob digital``: what the sample rate allows -- limits, sigma_min, and the sampled-data run.

The controller runs at ``--sample-rate`` (or ``--sample-period``); the settings are the
scenario's ``[digital]`` table, the defaults (1 kHz, zoh, no delay, exact sensors) when it has
none -- the paper itself is continuous-time -- and every option overrides one key. Without
``--m-bar`` the arm is linearised at the reference offsets and analysed coupled and per joint;
with ``--m-bar X`` one joint is analysed alone with model inertia X and actual inertia ``--m``
(default: X times that joint's actual/nominal ratio at q*). A design that is unstable at the
rate is a result (exit 0) that says so. ``--simulate CONTROLLER`` also runs the sampled-data
loop on the nonlinear arm -- the paper's or a URDF arm (``--robot``), with every option above;
``--curves`` adds the limit over a sigma grid for every method and delay (drawn in the report
section).
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, replace
from typing import Any

from imdob.cli.common import (
    CommandOutput,
    apply_design_options,
    load_scenario_from_args,
    parse_list,
    to_jsonable,
)
from imdob.errors import InputError, require_positive
from imdob.scenario.digital import key_name
from imdob.scenario.expressions import parse_expression, parse_integer

#: ``[digital]`` keys set by an option (``sample_rate`` by ``--sample-rate``): metavar, help.
_OPTIONS: dict[str, tuple[str, str]] = {
    "sample_rate": ("HZ", "controller rate [Hz] (default: the scenario's; 1000 for the paper)"),
    "sample_period": ("S", "controller period [s], instead of --sample-rate"),
    "method": ("M", "discretization: zoh (default) | tustin | euler"),
    "delay": ("D", "computation delay in samples: 0 (default) | 1"),
    "velocity": ("V", "exact (default) | difference (backward difference of measured q)"),
    "velocity_cutoff": ("HZ", "first-order low-pass on the measured q' [Hz], 0 = none"),
    "encoder_resolution": ("RAD", "angle quantum [rad], 0 = exact"),
    "angle_noise": ("RAD", "white noise on q, standard deviation [rad]"),
    "velocity_noise": ("RAD/S", "white noise on q' [rad/s] (with --velocity exact)"),
    "noise_seed": ("N", "seed of the noise (default 0)"),
    "torque_limits": ("LIST", "saturation per joint [N m], e.g. 40,15"),
    "frequency_mismatch": ("LIST", "true/model frequency - 1: one value, or one per frequency"),
}
_TEXT, _INTEGERS, _LISTS = (
    ("method", "velocity"),
    ("delay", "noise_seed"),
    ("torque_limits", "frequency_mismatch"),
)


def register(
    subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]
) -> None:
    """Add the ``digital`` subcommand."""
    parser = subparsers.add_parser(
        "digital",
        parents=parents,
        help="digital implementation: largest stable sample period, smallest sigma, run",
        description=__doc__.split("\n\n", 1)[1].replace("``", ""),
    )
    rate = parser.add_mutually_exclusive_group()
    for key, (metavar, text) in _OPTIONS.items():
        target = rate if key in ("sample_rate", "sample_period") else parser
        target.add_argument(key_name("--", key), metavar=metavar, help=text)
    parser.add_argument(
        "--sigma", metavar="S", help="override observer.internal_model.sigma, 0 < S < 1"
    )
    parser.add_argument(
        "--alpha-poles", metavar="LIST", help="roots of p_alpha (write --alpha-poles=-1,-2,...)"
    )
    parser.add_argument("--chen-c", metavar="C", help="override observer.chen.c, C > 0")
    parser.add_argument("--m-bar", metavar="X", help="analyse one joint with model inertia X")
    parser.add_argument("--m", metavar="Y", help="actual inertia with --m-bar")
    parser.add_argument("--joint", metavar="J", help="joint for --m-bar (default 1)")
    parser.add_argument(
        "--curves",
        action="store_true",
        help="also the limit over a sigma grid for every method and delay (about 1 s)",
    )
    from imdob.digital.controller import controller_names

    parser.add_argument(
        "--simulate",
        metavar="CONTROLLER",
        help="also run the sampled-data loop: " + " | ".join(controller_names()),
    )
    parser.add_argument("--t-final", metavar="S", help="horizon of --simulate [s]")


def run(args: argparse.Namespace) -> CommandOutput:
    """Analyse (and optionally simulate) the digital loop."""
    from imdob.digital.analysis import digital_analysis, scenario_settings
    from imdob.digital.controller import check_controller
    from imdob.digital.simulate import check_sampled_data, simulate_digital
    from imdob.digital.text import digital_text
    from imdob.scenario.digital import digital_from_mapping

    scenario = apply_design_options(load_scenario_from_args(args), args)
    if args.chen_c is not None:
        chen_c = require_positive("--chen-c", parse_expression("--chen-c", args.chen_c))
        scenario = scenario.replace_observer("chen", c=chen_c)
    base, notes = scenario_settings(scenario)
    settings = digital_from_mapping(_merged(base, args), "--")
    scenario.check_digital(settings, key_path="--")
    controller = None if args.simulate is None else check_controller(args.simulate, "--simulate")
    t_final = None
    if args.t_final is not None:
        t_final = require_positive("--t-final", parse_expression("--t-final", args.t_final))
        if controller is None:
            raise InputError.rule("--t-final", "be given only together with --simulate", t_final)
        scenario.check_digital(settings, t_final, "--")
    if controller is not None:  # before any work
        check_sampled_data(scenario, settings, scenario.t_final if t_final is None else t_final)
    loop = None
    if args.m_bar is not None:
        loop = _single_joint(scenario, args)
    else:
        for option, text in (("--m", args.m), ("--joint", args.joint)):
            if text is not None:
                raise InputError.rule(option, "be given only together with --m-bar", text)
    analysis = digital_analysis(scenario, settings, loop=loop, curves=args.curves, notes=notes)
    data = analysis.to_dict()
    run = None
    if controller is not None:
        run = simulate_digital(scenario, settings, controller, t_final=t_final)
        data["simulation"] = run.to_dict()
    return CommandOutput(data=to_jsonable(data), text=digital_text(analysis, run))


def _merged(base: Any, args: argparse.Namespace) -> dict[str, Any]:
    """The ``[digital]`` mapping of ``base`` with the options given on the command line."""
    mapping: dict[str, Any] = asdict(base)
    mapping["torque_limits"] = list(mapping["torque_limits"] or [])
    mapping["frequency_mismatch"] = list(mapping["frequency_mismatch"])
    for key in _OPTIONS:
        text = getattr(args, key)
        if text is None:
            continue
        if key == "sample_rate":
            del mapping["sample_period"]
        option = key_name("--", key)
        if key in _TEXT:
            mapping[key] = text
        elif key in _INTEGERS:
            mapping[key] = parse_integer(option, text)
        elif key in _LISTS:
            mapping[key] = parse_list(option, text)
        else:
            mapping[key] = parse_expression(option, text)
    return mapping


def _single_joint(scenario: Any, args: argparse.Namespace) -> Any:
    """The SISO loop of ``--m-bar`` (and ``--m``, ``--joint``): that joint's diagonal loop at
    ``q*`` with its inertias replaced."""
    from imdob.loop.linear import LinearLoop

    m_bar = require_positive("--m-bar", parse_expression("--m-bar", args.m_bar))
    joint = 1
    if args.joint is not None:
        joint = parse_integer("--joint", args.joint, low=1, high=scenario.n)
    single = LinearLoop.from_scenario(scenario).joint(joint - 1)
    if args.m is None:
        m = m_bar * single.M[0, 0] / single.M_bar[0, 0]
    else:
        m = require_positive("--m", parse_expression("--m", args.m))
    label = f"joint {joint} alone, m = {m:.4g}, m-bar = {m_bar:.4g}"
    return replace(single, M=[[m]], M_bar=[[m_bar]], label=label)
