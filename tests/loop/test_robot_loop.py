"""``imdob loop`` on URDF arms: the Panda and a 3-link planar arm; the loop-at-a-time of an
n x n loop against python-control's interconnection; figures with one panel per joint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from robot_scenarios import DATA, cli_json, robot_scenario_file

from imdob.cli import main
from imdob.loop.blocks import loop_at_input_system
from imdob.loop.figures import joint_axes
from imdob.loop.linear import LinearLoop
from imdob.loop.margins import loop_function, loop_margins
from imdob.observer import OBSERVERS
from imdob.scenario.model import load_scenario

pytest.importorskip("pinocchio")

THREE_LINK = DATA / "three_link_planar.urdf"


@pytest.fixture(scope="module")
def three_link(tmp_path_factory) -> Path:
    """The 3-link rig's template scenario (3 reference and disturbance entries), 1 s."""
    return robot_scenario_file(tmp_path_factory.mktemp("three"), str(THREE_LINK))


def test_loop_robot_panda(capsys) -> None:
    """7 joints at q* = the reference at t = 0: a verdict per observer from the poles, a row
    per joint alone and per loop at a time (each Nyquist count agreeing with the poles), exact
    notches of the proposed observer, an inertia-ratio limit per joint (two ways)."""
    from imdob.scenario.model import robot_scenario

    data = cli_json(capsys, "loop", "--robot", "panda")
    qd0 = [float(r.derivative(0.0)) for r in robot_scenario("panda").reference]
    assert data["configuration"] == qd0 and len(data["M"]) == 7
    assert all(v["stable"] and v["nyquist_agrees"] for v in data["verdict"].values())
    for key in ("proposed L", "proposed L_full", "chen L", "chen L_full"):
        rows = data["margins"][key]
        assert len(rows) == 14 and all(r["nyquist_agrees"] for r in rows), key
        assert [r["label"].rsplit(", ", 1)[-1] for r in rows[7:]] == [
            f"loop {i} at a time" for i in range(1, 8)
        ]
    assert all(n["exact_zero"] for n in data["notch_depths"] if n["observer"] == "proposed")
    ratios = data["inertia_ratio"]
    assert [r["joint"] for r in ratios] == list(range(1, 8))
    assert all(r["relative_agreement"] < 1e-9 and 1.5 < r["limit_nyquist"] < 2.5 for r in ratios)
    assert data["chen_X"] == (1000.0 * np.tril(np.ones((7, 7)))).tolist()  # X = c L_7
    assert any("no inertia error" in note for note in data["notes"])  # the template: M = M-bar


@pytest.mark.slow  # the 3-link loop with its figures: about 12 s
def test_loop_three_link_scenario_and_figures(capsys, three_link: Path, tmp_path) -> None:
    out = tmp_path / "loop"
    data = cli_json(capsys, "loop", "--scenario", str(three_link), "--out", str(out))
    assert len(data["configuration"]) == 3 and len(data["margins"]["proposed L"]) == 6
    assert all(v["stable"] and v["nyquist_agrees"] for v in data["verdict"].values())
    assert {p.name for p in (out / "figures").iterdir()} >= {"loop_bode_error.png"}
    assert main(["loop", "--scenario", str(three_link), "--configuration", "0,1"]) == 2
    assert "--configuration must have length 3" in capsys.readouterr().err


def three_link_loop(path: Path, sigma: float, scale: float = 1.0) -> LinearLoop:
    """The 3-link rig linearised at its q*, the actual inertia ``scale`` times the model's."""
    loop = LinearLoop.from_scenario(load_scenario(path).replace_observer("proposed", sigma=sigma))
    return loop.with_inertia(scale * loop.M_bar, f"3-link, M = {scale:g} M-bar")


@pytest.mark.parametrize("observer", OBSERVERS.names)
@pytest.mark.parametrize("outer", [False, True])
def test_loop_at_a_time_of_three_joints_equals_the_interconnection(
    three_link, observer, outer
) -> None:
    """L_i = (K_ii - K_ir (a I + K_rr)^-1 K_ri) / a (factored) against python-control's loop
    with joint i cut and the two others closed, evaluated from its state space (sigma = 0.1,
    where the realization is accurate).

    The state-space reference is itself ill-conditioned at low frequency with the outer loop
    closed for the DOB and the ESO (their 1 / (1 - Q) has a pole at s = 0): one rounding of
    every entry of A moves G = C (sI - A)^-1 B by up to ``b = eps |C R| |A| |R B|``,
    R = (sI - A)^-1, which is 5e-6 to 1.7e-5 |G| at 0.05 rad/s on joints 1 and 2 (first-order
    componentwise bound; the test asserts it exceeds 1e-6 there). The tolerance is
    b + 1e-9 |G| (1e-9: the rounding of B, C and the solves, where b is negligible); measured
    at most half of it on every row and frequency. A wrong term in the factored form is an
    O(1) error."""
    loop = three_link_loop(three_link, 0.1)
    w = np.geomspace(0.05, 2e3, 23)
    eps = np.finfo(float).eps
    for i in range(3):
        ours = loop_function(loop, observer, joint=i, outer=outer)(1j * w)
        ic = loop_at_input_system(loop, observer, broken=[i], outer=outer)
        theirs = ic(1j * w).ravel()
        A, B, C = (np.asarray(x) for x in (ic.A, ic.B, ic.C))
        bound = np.empty(w.size)
        for k, wk in enumerate(w):
            R = np.linalg.inv(1j * wk * np.eye(A.shape[0]) - A)
            bound[k] = eps * (np.abs(C @ R) @ np.abs(A) @ np.abs(R @ B))[0, 0]
        assert np.all(np.abs(ours - theirs) <= bound + 1e-9 * np.abs(theirs)), i
        if observer in ("dob", "eso") and outer and i < 2:  # the claim above: ill-conditioned
            assert np.max(bound / np.abs(theirs)) > 1e-6


@pytest.mark.parametrize("observer", OBSERVERS.names)
def test_open_loop_poles_of_the_loop_at_a_time_counted_on_an_unstable_arm(
    three_link, observer
) -> None:
    """With M = 3 M-bar the proposed observer's fast loop is past its inertia-ratio limit
    (about 2): the two other loops closed with loop i open are unstable too, so L_i has
    open-loop poles in the right half-plane (Chen's loop stays stable: P = 0). P, counted by
    Nyquist on det(a I + K_rr) / a^2, equals the right-half-plane poles of python-control's
    interconnection with loop i cut, and Z = N + P equals the closed loop's unstable poles
    (every row agrees). The interconnection also has the poles of 1 / (1 - Q_chi) on the
    imaginary axis (real parts ~1e-14 either side by rounding), hence a count of real parts
    above 1e-6 (measured P = 4 per row: 1.5 +- 19.8j, 1.6 +- 19.8j)."""
    loop = three_link_loop(three_link, 0.1, scale=3.0)
    rows = loop_margins(loop, observer)
    assert len(rows) == 3
    for i, row in enumerate(rows):
        ic = loop_at_input_system(loop, observer, broken=[i])
        assert row.open_loop_rhp_poles == int(np.sum(ic.poles().real > 1e-6)), i
        assert row.nyquist_agrees, row.notes
    if observer == "proposed":
        assert not rows[0].stable and max(r.open_loop_rhp_poles for r in rows) > 0


def test_joint_axes_layouts() -> None:
    """Up to three joints one column (the paper's figures unchanged); seven in a 4 x 2 grid,
    the eighth cell hidden, x tick labels on the lowest panel of each column."""
    fig, axes = joint_axes(2)
    assert isinstance(fig, Figure) and len(axes) == 2 and fig.get_size_inches()[0] == 7.0
    fig, axes = joint_axes(7, xlabel="t")
    assert len(axes) == 7 and len(fig.axes) == 8 and not fig.axes[7].get_visible()
    assert [ax.get_xlabel() for ax in axes] == [""] * 5 + ["t", "t"]
