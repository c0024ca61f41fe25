"""The A_psi scan of a URDF arm: Sobol configurations inside the joint limits and a local search
for the worst configuration from the worst samples (issue 10: "Hurwitz on N sampled
configurations and at the worst point found by local search", never "for all q")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from imdob.robust.analysis import hurwitz_scan, local_worst_search, robust_analysis
from imdob.robust.sets import configuration_set, configuration_space
from imdob.scenario.model import load_scenario, robot_scenario

DATA = Path(__file__).parents[1] / "data"


def _a_psi(M, M_bar, alpha, mu):
    """Eq. (14) with numpy.kron, independent of imdob."""
    n, nu = M.shape[0], len(alpha)
    gains = mu * np.kron(np.eye(n), np.reshape(alpha[::-1], (nu, 1)))
    top = np.hstack([np.kron(np.eye(n), np.eye(nu, k=1)), gains])
    Mi, Mbi = np.linalg.inv(M), np.linalg.inv(M_bar)
    return np.vstack([top, np.hstack([-np.kron(Mi, np.eye(1, nu)), -mu * (Mi + Mbi)])])


def three_link_scenario(folder: Path, payload: str):
    """The three-link planar arm with ``payload`` (the keys of one [[plant.actual.payload]])."""
    path = folder / "three.toml"
    entries = "".join(
        f"[[reference]]\noffset = {0.3 * i}\nsinusoids = [{{amplitude = 0.1, frequency = 1}}]\n"
        for i in range(3)
    ) + "".join(f"[[disturbance]]\noffset = {i + 1}\n" for i in range(3))
    path.write_text(
        f'[plant]\nrobot = "{DATA / "three_link_planar.urdf"}"\n'
        f"[[plant.actual.payload]]\n{payload}"
        f"{entries}[initial]\nq = [0.0, 0.3, 0.6]\ndq = [0, 0, 0]\n",
        encoding="utf-8",
    )
    return load_scenario(path)


@pytest.fixture(scope="module")
def three_link(tmp_path_factory):
    return three_link_scenario(tmp_path_factory.mktemp("three"), 'link = "tool"\nmass = 3.0\n')


def test_configurations_are_a_seeded_sobol_prefix_inside_the_limits(three_link):
    small, large = configuration_set(three_link, 8), configuration_set(three_link, 32)
    np.testing.assert_array_equal(large.M[:8], small.M)
    low, high = three_link.arm("actual").position_limits
    q = np.column_stack([large.where[f"q{j + 1}"] for j in range(3)])
    assert np.all(q >= low) and np.all(q <= high)
    assert "Sobol" in large.description


def test_local_search_reports_a_point_at_least_as_bad_as_the_samples(three_link):
    dense = configuration_set(three_link, 9)
    observer = three_link.observer("proposed")
    alpha, mu = np.asarray(observer.internal_model.alpha), observer.mu
    scan = hurwitz_scan(dense, alpha, mu)
    found = local_worst_search(three_link, scan, dense, alpha, mu)
    assert found.value >= float(scan.max_real.max()) - 1e-12
    q = np.array(found.q)
    low, high = three_link.arm("actual").position_limits
    assert np.all(q >= low - 1e-12) and np.all(q <= high + 1e-12)
    # the reported value re-computed independently at the reported configuration
    M, M_bar = three_link.arm("actual").inertia(q), three_link.arm("nominal").inertia(q)
    again = float(np.linalg.eigvals(_a_psi(M, M_bar, alpha, mu)).real.max())
    assert again == pytest.approx(found.value, rel=1e-9, abs=1e-12)
    assert found.evaluations > found.starts


@pytest.fixture(scope="module")
def ranged(tmp_path_factory):
    """The three-link arm with a 3 kg payload (offset centre of mass, an inertia) whose mass
    ranges over [0, 5] kg in the robustness check."""
    return three_link_scenario(
        tmp_path_factory.mktemp("ranged"),
        'link = "tool"\nmass = 3.0\ncom = [0.05, 0.01, 0.0]\n'
        "inertia = [1e-3, 0.0, 0.0, 2e-3, 0.0, 2.5e-3]\nmass_range = [0.0, 5.0]\n",
    )


def _direct_inertia(scenario, q, mass):
    """M(q) of the actual arm built by Pinocchio with the payload at ``mass`` (inertia scaled
    with the mass): no use of the affine formula under test."""
    from imdob.plant.robots import load_arm
    from imdob.plant.urdf import ArmChanges, Payload

    robot = scenario.robot
    given = robot.changes.payloads[0]
    payloads = ()
    if mass > 0:
        inertia = tuple(v * mass / given.mass for v in given.inertia)
        payloads = (Payload(mass, given.link, com=given.com, inertia=inertia),)
    arm = load_arm(robot.source, gravity=robot.gravity, changes=ArmChanges(payloads))
    return arm.inertia(q)


def test_payload_mass_is_an_exact_affine_axis_of_the_scan(ranged):
    space = configuration_space(ranged)
    assert space.names == ("q1", "q2", "q3", "payload[0].mass")
    assert space.low[3] == 0.0 and space.high[3] == 5.0 and space.masses == (3.0,)
    rng = np.random.default_rng(3)
    for mass in (0.0, 1.7, 3.0, 5.0):
        q = rng.uniform(-2, 2, 3)
        M, M_bar = space.inertias(np.append(q, mass))
        # one crba per arm, each O(1) in size: agreement to round-off (1e-12 of |M|)
        np.testing.assert_allclose(M, _direct_inertia(ranged, q, mass), rtol=0, atol=1e-12)
        np.testing.assert_allclose(M_bar, ranged.arm("nominal").inertia(q), rtol=0, atol=1e-14)
    samples = configuration_set(ranged, 64)
    m = samples.where["payload[0].mass"]
    assert m.min() >= 0 and m.max() <= 5 and m.max() - m.min() > 4  # the range is covered
    assert "payload[0].mass in [0, 5] kg" in samples.description
    assert samples.axis == "payload[0].mass"  # the plots' abscissa


def test_local_search_covers_the_payload_range(ranged):
    dense = configuration_set(ranged, 17)
    observer = ranged.observer("proposed")
    alpha, mu = np.asarray(observer.internal_model.alpha), observer.mu
    scan = hurwitz_scan(dense, alpha, mu)
    found = local_worst_search(ranged, scan, dense, alpha, mu)
    assert found.value >= float(scan.max_real.max()) - 1e-12
    (mass,) = found.payload_masses
    assert 0 <= mass <= 5
    M = _direct_inertia(ranged, np.array(found.q), mass)
    M_bar = ranged.arm("nominal").inertia(np.array(found.q))
    again = float(np.linalg.eigvals(_a_psi(M, M_bar, alpha, mu)).real.max())
    assert again == pytest.approx(found.value, rel=1e-9, abs=1e-12)


@pytest.fixture(scope="module")
def template():
    """The three-link arm's template scenario (actual arm = model)."""
    return robot_scenario(str(DATA / "three_link_planar.urdf"))


def test_refinement_adds_violated_samples_until_p_holds_on_the_dense_set(template):
    """The P found on 72 Sobol configurations violates (15) at one of 285 (measured); the
    refinement adds it, and the final P holds on all 285, re-checked here with numpy alone."""
    three_link = template
    plain = robust_analysis(three_link, samples=72, dense=285, scale=False, refine=False)
    assert plain.feasible and not plain.verification.holds and plain.refinement is None
    assert "fails on the dense grid: not certified" in plain.plot().axes[0].get_title()
    res = robust_analysis(three_link, samples=72, dense=285, scale=False)
    r = res.refinement
    assert r.stopped == "verified" and r.violations[0] > 0 and r.violations[-1] == 0
    assert r.rounds == len(r.violations) - 1 >= 1
    added = list(r.added)
    assert res.uncertainty.n_samples == 72 + len(added)
    np.testing.assert_array_equal(res.uncertainty.M[72:], res.dense.M[added])
    observer = three_link.observer("proposed")
    alpha, mu = np.asarray(observer.internal_model.alpha), observer.mu
    P = res.P
    pairs = zip(res.dense.M, res.dense.M_bar, strict=True)
    worst = max(
        np.linalg.eigvalsh(P @ A + A.T @ P + np.eye(len(P))).max()
        for A in (_a_psi(M, Mb, alpha, mu) for M, Mb in pairs)
    )
    # |P A| ~ 1e7 here: the rounding of forming P A + A^T P is ~1e-8, far below the -1 reserve
    assert worst < -0.5
    assert res.to_dict()["refinement"]["added"] == len(added)
    assert "constraint generation" in res.uncertainty.description
    # between the samples: the local search for the least margin ran from the worst samples
    assert res.lmi_local is not None and res.lmi_local.evaluations > res.lmi_local.starts


def test_refined_certificate_is_rechecked_on_the_same_pairs(tmp_path, capsys):
    import json

    from imdob.cli import main

    cert = tmp_path / "cert.npz"
    base = ["lmi", "--robot", str(DATA / "three_link_planar.urdf"), "--json"]
    assert main([*base, "--samples", "72", "--dense", "285", "--no-scale", "--certificate",
                 str(cert)]) == 0  # fmt: skip
    capsys.readouterr()
    with np.load(cert) as data:
        assert int(data["dense"]) == 285 and len(data["M"]) == 72 + len(data["added"]) > 72
    assert main([*base, "--check", str(cert)]) == 0
    checked = json.loads(capsys.readouterr().out)
    assert checked["holds"] and checked["same_pairs_as_file"]
