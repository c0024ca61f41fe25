"""The export from Python: one law with the simulation, the formats read back, the blocks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from export_cases import replay

from imdob.cli import main
from imdob.errors import InputError
from imdob.export.design import ExportedController, export_controller
from imdob.export.runtime import InternalModelStep
from imdob.export.yaml_io import from_yaml, read_yaml, to_yaml
from imdob.observer import OBSERVERS
from imdob.observer.internal_model import internal_model_controller
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario, robot_scenario

THREE_LINK = Path(__file__).parents[1] / "data" / "three_link_planar.urdf"


def _json_step(export: ExportedController) -> InternalModelStep:
    return ExportedController.from_dict(json.loads(json.dumps(export.to_dict()))).step()


def _yaml_step(export: ExportedController) -> InternalModelStep:
    return from_yaml(to_yaml(export)).step()


@pytest.mark.parametrize(
    ("arm", "reader"),
    [("paper", _json_step), ("paper", _yaml_step), ("3-link", _yaml_step)],
    ids=["paper-json", "paper-yaml", "3-link-yaml"],
)
def test_the_step_read_back_reproduces_the_simulation_exactly(arm, reader):
    """The step read back from the file, driven open loop by a 10 s run's measured q, q' and
    M-bar, gives the run's torque to the last bit at every sample: the simulation ran this
    very law, and the JSON/YAML hold its doubles exactly (repr round trip)."""
    if arm == "paper":
        scenario, settings = (
            load_scenario().replace_observer("proposed", sigma=0.3),
            DigitalSettings(delay=1),
        )
    else:
        pytest.importorskip("pinocchio")
        scenario = robot_scenario(str(THREE_LINK)).replace_observer("proposed", sigma=0.5, mu=2.0)
        settings = DigitalSettings(torque_limits=(30.0, 12.0, 2.5))
    export = export_controller(scenario, "proposed", settings)
    rec = replay(scenario, settings, reader(export))
    assert np.array_equal(rec.tau, rec.run.tau.T)


def test_per_joint_gains_give_the_matrix_exponential_of_the_zeta_filter():
    """zoh: Phi = expm(-(Ts / sigma) M-bar^-1 K) (SciPy's Pade expm, independent of the
    eigen-decomposition); tustin: Phi = I - S/2, Psi = (I + S/2)^-1. 1e-13: both are within
    a few eps of the exact matrices (S has norm about 1, condition of M-bar about 30)."""
    rng = np.random.default_rng(3)
    F = rng.standard_normal((4, 4))
    M = F @ F.T + 0.5 * np.eye(4)
    gains, T, sigma = np.array([30.0, 70.0, 5.0, 120.0]), 1e-3, 0.05
    S = T / sigma * np.linalg.solve(M, np.diag(gains))
    nu = 2
    blocks = (np.zeros((4, nu, nu)), np.zeros((4, nu)), np.zeros((4, nu)), np.ones(4))
    for method, phi_ref, psi_ref in (
        ("zoh", scipy.linalg.expm(-S), None),
        ("tustin", np.eye(4) - S / 2, np.linalg.inv(np.eye(4) + S / 2)),
    ):
        step = InternalModelStep(T, method, 1.0, 1.0, sigma, gains, *blocks)
        phi, psi = step.lowpass(M)
        assert np.allclose(phi, phi_ref, rtol=0, atol=1e-13)
        if psi_ref is None:
            assert psi is None
        else:
            assert np.allclose(psi, psi_ref, rtol=0, atol=1e-13)


def test_zoh_blocks_are_the_exponential_of_the_continuous_controller():
    """Ad, Bd of each joint against SciPy's expm of [[A, B], [0, 0]] Ts; 1e-12 absolute on
    entries up to about 60 (the expm's error is a few eps of the matrix norm)."""
    scenario = load_scenario()
    export = export_controller(scenario)
    A, B, _, _ = internal_model_controller(scenario.observer("proposed").internal_model)
    nu, T = A.shape[0], export.sample_period
    big = np.zeros((nu + 1, nu + 1))
    big[:nu, :nu], big[:nu, nu:] = A * T, B * T
    E = scipy.linalg.expm(big)
    for i in range(export.n):
        assert np.allclose(export.parameters["A"][i], E[:nu, :nu], rtol=0, atol=1e-12)
        assert np.allclose(export.parameters["B"][i], E[:nu, nu], rtol=0, atol=1e-12)


def test_state_space_objects_keep_the_internal_model():
    """Each joint's discrete C(z) (python-control, dt = Ts) is unbounded at the internal-model
    frequencies (zoh keeps its poles on the unit circle at exp(+-j w_k Ts)): 1 / |C| there is
    below 1e-6 of its value halfway between them."""
    scenario = load_scenario()
    export = export_controller(scenario)
    systems = export.state_space()
    assert [s.dt for s in systems] == [export.sample_period] * export.n
    assert systems[0].input_labels == ["r[0]"] and systems[1].output_labels == ["tau[1]"]
    T = export.sample_period
    for w in (2.0, 3.0, 5.0):
        at = abs(1 / systems[0](np.exp(1j * w * T)))
        between = abs(1 / systems[0](np.exp(1j * (w + 0.5) * T)))
        assert at < 1e-6 * between
    own = export.frequency_response(np.array([1.0, 4.0]))[1]
    reference = [complex(systems[1](np.exp(1j * w * T))) for w in (1.0, 4.0)]
    assert np.allclose(own, reference, rtol=1e-9)  # two solves of a matrix of condition 1e9


@pytest.mark.parametrize(
    "name", [n for n in OBSERVERS.names if load_scenario().observer(n).export_missing]
)
def test_an_observer_without_a_step_is_refused_naming_what_it_lacks(name):
    observer = load_scenario().observer(name)
    with pytest.raises(InputError) as caught:
        export_controller(load_scenario(), name)
    message = str(caught.value)
    assert "\n" not in message and observer.export_missing in message and name in message


def test_yaml_subset_round_trip_and_one_line_errors():
    data = read_yaml('a:\n  b:\n    c: [1.5, -2e-300, "x, y"]\n  d: true\ne: 0.1\n')
    assert data == {"a": {"b": {"c": [1.5, -2e-300, "x, y"]}, "d": True}, "e": 0.1}
    with pytest.raises(InputError, match="YAML line 2 must be a number"):
        read_yaml("a:\n  b: [1, two]\n")
    with pytest.raises(InputError, match="YAML line 1 must be 'key: value'"):
        read_yaml("- a\n")
    export = export_controller(load_scenario(), settings=DigitalSettings(torque_limits=(5.0, 6.0)))
    back = from_yaml(to_yaml(export))
    assert back.parameters == export.parameters and back.joint_names == export.joint_names
    assert back.notes == export.notes


def test_export_figure_draws_a_line_per_joint(tmp_path):
    fig = export_controller(load_scenario()).plot()
    assert len(fig.axes[0].lines) == 2
    fig.savefig(tmp_path / "export.png")


def test_cli_writes_the_three_formats_and_refuses_bad_input(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path / "paper")]) == 0
    names = sorted(p.name for p in (tmp_path / "paper").iterdir())
    assert names == [
        "controller.json",
        "controller.yaml",
        "imdob_controller.c",
        "imdob_controller.h",
    ]
    data = json.loads((tmp_path / "paper" / "controller.json").read_text())
    assert data["n"] == 2 and data["parameters"]["method"] == "zoh"
    capsys.readouterr()
    for argv, option in (
        (["export", "--format", "pdf", "--out", str(tmp_path / "x")], "--format"),
        (["export"], "--out"),
        (["export", "--observer", "chen", "--out", str(tmp_path / "x")], "--observer"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"imdob: error: {option}")
    assert not (tmp_path / "x").exists()  # nothing written before the refusal


PANDA_DESIGN = """
[plant]
robot = "panda"

[observer.internal_model]
mu = 2.0
sigma = 0.5

[digital]
sample_rate = 1000.0
delay = 1
torque_limits = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
"""


def test_cli_exports_the_panda_template_and_a_designed_panda(tmp_path, capsys):
    """The template (sigma = 0.01 at 1 kHz) is exported with a note that the sampled loop is
    unstable; the designed scenario (mu = 2, sigma = 0.5) is stable at its rate, no note."""
    pytest.importorskip("pinocchio")
    assert main(["export", "--robot", "panda", "--json", "--out", str(tmp_path / "t")]) == 0
    template = json.loads(capsys.readouterr().out)
    assert template["n"] == 7 and not template["stable_at_rate"]
    assert any(note.startswith("UNSTABLE at this rate") for note in template["notes"])
    design = tmp_path / "panda.toml"
    design.write_text(PANDA_DESIGN)
    out = tmp_path / "designed"
    assert main(["export", "--scenario", str(design), "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["stable_at_rate"] and summary["notes"] == [] and summary["delay"] == 1
    data = json.loads((out / "controller.json").read_text())
    assert data["n"] == 7 and len(data["parameters"]["A"]) == 7
    assert data["parameters"]["torque_limits"][4] == 12.0
    header = (out / "imdob_controller.h").read_text()
    assert "#define IMDOB_N 7" in header and "#define IMDOB_DELAY 1" in header
