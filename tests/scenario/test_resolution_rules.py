"""Every path that integrates a scenario over time applies the one resolution rule alike.

The rule lives in :mod:`imdob.scenario.resolution` (issue 23, section 3): 8 steps per period of
every frequency a grid has to resolve, at most 100 000 periods on the horizon of the fastest
frequency an integrator follows. Each bad grid, frequency and horizon below is fed to every
command that integrates over time -- ``simulate``, ``loop --time-domain``, ``digital
--simulate`` and ``report`` -- and each must refuse it before any work: exit 2, one line naming
the parameter, the rule and the value, nothing written. A case a path does not integrate
(``simulation.samples`` is not the grid of a sampled-data run, whose samples are its controller's;
nor does that run integrate the observer's internal model) is left out for that path only, and
said so in :data:`CASES`.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from imdob.cli import main
from imdob.digital.simulate import check_sampled_data, simulate_digital
from imdob.errors import InputError
from imdob.loop.time_response import linear_time_response
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import Signal, Sinusoid, load_scenario
from imdob.scenario.resolution import MAX_PERIODS, check_resolution, steps_needed
from imdob.simulation.simulate import simulate

PAPER = load_scenario()

#: The paper's second disturbance, for cases that replace the first.
_SECOND = """
[[disturbance]]
offset = 5.0
sinusoids = [{ amplitude = 2.0, frequency = 2.0 }]
"""

#: name -> (scenario TOML, {path: parameter named in the refusal}). Paths: ``simulate``,
#: ``loop`` (``--time-domain``), ``digital`` (``--simulate proposed``), ``report``.
CASES: dict[str, tuple[str, dict[str, str]]] = {
    # 101 samples on 100 s: the outer loop's mode (6.7 rad/s) needs 856; the linear loop's rms
    # was 0.012 rad on it against 1.1e-6 on a fine grid. Not the digital run's grid.
    "coarse grid": (
        "[simulation]\nt_final = 100\nsamples = 101\n",
        {p: "simulation.samples" for p in ("simulate", "loop", "report")},
    ),
    "fast disturbance": (
        "[[disturbance]]\noffset = 3.0\nsinusoids = [{ amplitude = 5.0, frequency = 1e6 }]\n"
        + _SECOND
        + "[observer.internal_model]\nfrequencies = [0, 2]\n",
        {
            **{p: "simulation.samples" for p in ("simulate", "loop", "report")},
            "digital": "disturbance[0].sinusoids[0].frequency",
        },
    ),
    "fast reference": (
        "[[reference]]\noffset = 0.0\nsinusoids = [{ amplitude = 1e-9, frequency = 1e6 }]\n"
        "[[reference]]\noffset = 0.2\n",
        {
            **{p: "simulation.samples" for p in ("simulate", "loop", "report")},
            "digital": "reference[0].sinusoids[0].frequency",
        },
    ),
    # 1e6 s: the grid cannot resolve the outer loop within 1e6 samples; 1e9 controller samples
    "long horizon": (
        "[simulation]\nt_final = 1e6\nsamples = 1000000\n",
        {
            **{p: "simulation.samples" for p in ("simulate", "loop", "report")},
            "digital": "digital.sample_period",
        },
    ),
    # 1.6e6 periods of the internal model on 10 s: the continuous runs follow each one; the
    # sampled controller's internal model is a difference equation, not integrated
    "fast internal model": (
        "[observer.internal_model]\nfrequencies = [0, 2, 3, 5, 1e6]\n",
        {p: "observer.internal_model.frequencies" for p in ("simulate", "loop", "report")},
    ),
}

_COMMANDS = {
    "simulate": ["simulate"],
    "loop": ["loop", "--time-domain"],
    "digital": ["digital", "--simulate", "proposed"],
    "report": ["report", "--quiet"],
}

_RUNS = [(case, path) for case, (_, named) in CASES.items() for path in named]


@pytest.mark.parametrize(("case", "path"), _RUNS, ids=[f"{c}: {p}" for c, p in _RUNS])
def test_every_time_integration_refuses_alike(
    case: str, path: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, named = CASES[case]
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text, encoding="utf-8")
    argv = [*_COMMANDS[path], "--scenario", str(scenario)]
    out = tmp_path / "out"
    if path in ("simulate", "loop", "report"):
        argv += ["--out", str(out)]
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1 and err.startswith(f"imdob: error: {named[path]} must ")
    assert ", got " in err and ("per period" in err or "at most" in err)
    assert not out.exists() and captured.out == ""


def test_every_path_is_swept() -> None:
    """Each command that integrates over time meets at least one case of each rule."""
    grid = {p for case in ("coarse grid", "long horizon") for p in CASES[case][1]}
    frequency = {p for case in ("fast disturbance", "fast reference") for p in CASES[case][1]}
    assert grid >= {"simulate", "loop", "report"} and frequency == set(_COMMANDS)


def test_the_functions_apply_the_rule_the_commands_do() -> None:
    """The library entry points refuse as their commands: the closed loop, the linear loop
    (every observer, also through ``loop_analysis``) and the sampled-data run."""
    coarse = PAPER.replace(t_final=100.0, samples=101)
    for run in (
        lambda: simulate(coarse, "ct"),
        lambda: linear_time_response(coarse, "chen"),
    ):
        with pytest.raises(InputError, match=r"^simulation\.samples must give 8 samples .* 856"):
            run()
    spinning = PAPER.replace_observer(
        "proposed", frequencies=(0.0, 2.0, 3.0, 5.0, 1e6), alpha_poles=(-1.0 + 0j,) * 9
    )
    with pytest.raises(InputError, match=r"^observer\.internal_model\.frequencies must hold"):
        linear_time_response(spinning, "proposed")
    linear_time_response(spinning.replace(t_final=0.05, samples=11), "chen")  # no internal model
    spin = Signal(0.0, (Sinusoid(1.0, 1e6),))
    with pytest.raises(InputError, match=rf"^disturbance\[0\].* at most {MAX_PERIODS} periods"):
        simulate_digital(PAPER.replace(disturbance=(spin, spin)), DigitalSettings())


def test_sampled_data_steps_resolve_the_fastest_frequency() -> None:
    """A disturbance at 2000 rad/s needs 3 steps per 1 ms sample (8 per period): the default
    takes them, fewer given are refused; the true (mismatched) frequency counts."""
    fast = Signal(0.0, (Sinusoid(0.5, 2000.0),))
    scenario = PAPER.replace(disturbance=(fast, Signal(5.0))).replace_observer(
        "proposed", frequencies=(0.0, 2000.0), alpha_poles=(-1.0 + 0j,) * 3
    )
    assert steps_needed(2000.0, 1e-3) == 3
    settings = DigitalSettings()
    assert check_sampled_data(scenario, settings, 0.05) == 3
    with pytest.raises(InputError, match=r"^substeps must give 8 Runge-Kutta .* >= 3 .*got 2$"):
        simulate_digital(scenario, settings, "ct", t_final=0.05, substeps=2)
    run = simulate_digital(scenario, settings, "ct", t_final=0.05)
    assert run.success and run.substeps == 3
    shifted = DigitalSettings(frequency_mismatch=(0.0, 0.2))  # truly 2400 rad/s: 3.06 steps
    assert check_sampled_data(scenario, shifted, 0.05) == 4
    assert check_sampled_data(PAPER, settings, 10.0) == 1  # the paper's runs are unchanged
    check_resolution(PAPER, PAPER.observer("proposed"))
