"""The n-joint closed loop: against the fused 2-link loop (each fast path of FAST_PATHS), the
paper's laws written in the test (paper_laws.py) and finite differences; the paper's arm
through its URDFs; a Panda run."""

from __future__ import annotations

import itertools
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from paper_laws import PaperLaw, paper_rhs
from scipy.integrate import odeint

from imdob.errors import InputError
from imdob.observer import OBSERVERS, ChenObserver, InternalModelObserver, Observer
from imdob.observer.filter import InternalModel
from imdob.plant.base import Manipulator
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import Signal, Sinusoid, load_scenario, signals_at
from imdob.simulation.closed_loop import FAST_PATHS, DivergenceError, FusedClosedLoop
from imdob.simulation.generic_loop import (
    GenericClosedLoop,
    SignalBank,
    acceleration_jacobian,
)
from imdob.simulation.simulate import TORQUE_SCALE, simulate

DATA = Path(__file__).parents[1] / "data"
PAPER = load_scenario()
PROPOSED = InternalModelObserver.name  # the observer's name in simulate()
KINDS = ("ct", "proposed", "chen")
GAINS = (PAPER.kp, PAPER.kd)


def observer(kind: str, sigma: float = 0.01, realization: str = "scaled") -> Observer | None:
    """The paper's observer ``kind`` (None for computed torque) with its frequency set."""
    if kind == "ct":
        return None
    if kind == "chen":
        return ChenObserver(PAPER.observer("chen").c)
    im = InternalModel.design(
        PAPER.observer("proposed").internal_model.disturbance.frequencies,
        sigma,
        alpha_poles=PAPER.observer("proposed").alpha_poles,
    )
    return InternalModelObserver(PAPER.observer("proposed").mu, im, realization)  # type: ignore[arg-type]


def paper_law(model: Manipulator, kind: str, sigma: float = 0.01) -> PaperLaw:
    """The same controller from the paper's equations (paper_laws.py), on any model."""
    im = InternalModel.design(
        PAPER.observer("proposed").internal_model.disturbance.frequencies,
        sigma,
        alpha_poles=PAPER.observer("proposed").alpha_poles,
    )
    X = PAPER.observer("chen").c * np.tril(np.ones((model.n, model.n)))
    return PaperLaw(kind, model, *GAINS, mu=PAPER.observer("proposed").mu, internal_model=im, X=X)


def generic(plant, model, kind, reference, disturbance=None, sigma=0.01) -> GenericClosedLoop:
    """The generic loop of the paper's controller ``kind`` on ``plant``, model ``model``."""
    return GenericClosedLoop(plant, observer(kind, sigma), model, *GAINS, reference, disturbance)


def signals(home: np.ndarray, scale: np.ndarray) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
    """Reference ``home + 0.3 sin(pi t / 5 + 0.7 i)`` and disturbance at {0, 2, 3, 5} rad/s."""
    reference = tuple(
        Signal(float(h), (Sinusoid(0.3, np.pi / 5, 0.7 * i),)) for i, h in enumerate(home)
    )
    disturbance = tuple(
        Signal(
            0.05 * s,
            (
                Sinusoid(0.04 * s, 2.0, 0.3 * i),
                Sinusoid(0.03 * s, 3.0, 0.5),
                Sinusoid(0.02 * s, 5.0),
            ),
        )
        for i, s in enumerate(scale)
    )
    return reference, disturbance


def blocks(loop: GenericClosedLoop) -> list[slice]:
    """e1, e2 and the controller's blocks (their sizes differ by up to 1/sigma)."""
    n = loop.n
    edges = [0, n, 2 * n] + ([3 * n] if loop.kind == PROPOSED else []) + [loop.n_states]
    return [slice(a, b) for a, b in itertools.pairwise(edges) if b > a]


def in_error_coordinates(loop: GenericClosedLoop, law, t: float, fx: np.ndarray, reference):
    """(q', q'', x_c') of the paper's right-hand side as d/dt of the error coordinates."""
    n = loop.n
    _, dqd, ddqd = (signals_at(reference, t, k) for k in range(3))
    head = [dqd - fx[:n], ddqd - fx[n : 2 * n]]
    if law.kind == "proposed":
        head += [ddqd - fx[2 * n : 3 * n], fx[3 * n :]]
    elif law.kind == "chen":
        head.append(fx[2 * n :] + law.X @ ddqd)
    return np.concatenate(head)


#: The keys of from_error_coordinates that are not observer states.
BASE_KEYS = ("q", "dq", "qd", "e", "tau", "tau_d")


# ----------------------------------------------------------------------- the 2-link arm
FUSED_CASES = [
    ("ct", "scaled", 0.001, "actual"),
    ("ct", "scaled", 0.001, "nominal"),
    ("proposed", "scaled", 0.001, "actual"),
    ("proposed", "scaled", 0.1, "actual"),
    ("proposed", "paper", 0.3, "actual"),
    ("chen", "scaled", 0.001, "actual"),
]


@pytest.mark.parametrize(("kind", "realization", "sigma", "plant"), FUSED_CASES)
def test_equals_the_fused_two_link_loop(kind, realization, sigma, plant) -> None:
    """Same states, same laws: f, df/dy and the recorded outputs of each 2-link fast path equal
    GenericClosedLoop's to 1e-12 of each block's largest entry (measured <= 1e-15)."""
    disturbance = PAPER.disturbance if plant == "actual" else None
    law = observer(kind, sigma, realization)
    args = (PAPER.arm(plant), law, PAPER.arm("nominal"), *GAINS, PAPER.reference, disturbance)
    fast = FAST_PATHS[(TwoLinkArm, None if law is None else law.name)]
    fused, generic = fast(*args), GenericClosedLoop(*args)
    assert generic.n_states == fused.n_states and generic.n_obs == fused.n_obs
    rng = np.random.default_rng(5)
    for t in (0.0, 1.7, 8.3):
        y = rng.standard_normal(fused.n_states) * 0.3
        want, got = fused.rhs(t, y), generic.rhs(t, y)
        J_want, J_got = fused.jacobian(t, y), generic.jacobian(t, y)
        for block in blocks(generic):
            np.testing.assert_allclose(
                got[block], want[block], rtol=0, atol=1e-12 * np.abs(want[block]).max()
            )
            np.testing.assert_allclose(
                J_got[block], J_want[block], rtol=0, atol=1e-12 * np.abs(J_want[block]).max()
            )
    grid = np.linspace(0.0, 2.0, 7)
    Y = rng.standard_normal((fused.n_states, grid.size)) * 0.1
    want_out, got_out = (
        fused.from_error_coordinates(grid, Y),
        generic.from_error_coordinates(grid, Y),
    )
    assert sorted(got_out) == sorted(want_out)
    for key, value in want_out.items():
        np.testing.assert_allclose(got_out[key], value, rtol=1e-13, atol=1e-13)
    y0 = generic.initial_state(np.array(PAPER.q0), np.array(PAPER.dq0))
    y0_fused = fused.initial_state(np.array(PAPER.q0), np.array(PAPER.dq0))
    np.testing.assert_allclose(y0, y0_fused, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(generic.tolerance_scale(7.0), fused.tolerance_scale(7.0))


def test_an_observer_without_a_fast_path_runs_on_the_generic_loop() -> None:
    """Chen's observer under another name has no fast path: simulate() runs it on the generic
    loop, which FusedClosedLoop refuses, and gives the fused Chen run's angles to 1e-9 rad and
    its z to 1e-6 relative (two integrations of the same f, rounded differently, at rtol 1e-8,
    atol 1e-10: measured 1.2e-10 rad and 9e-7 N m of |z| ~ 300)."""

    class Renamed(ChenObserver):
        name = "chen_renamed"
        table = "chen_renamed"

    with OBSERVERS.registered(Renamed):
        assert (TwoLinkArm, "chen_renamed") not in FAST_PATHS
        renamed = Renamed(PAPER.observer("chen").c)
        with pytest.raises(InputError, match="observer must have a fused 2-link path"):
            FusedClosedLoop(PAPER.arm("actual"), renamed, PAPER.arm("nominal"), *GAINS, [])
        run = simulate(PAPER, renamed)
        by_name = simulate(PAPER, "chen_renamed")
    fused = simulate(PAPER, "chen")
    assert run.controller == "chen_renamed" and run.success and sorted(run.states) == ["z"]
    np.testing.assert_array_equal(run.q, by_name.q)
    np.testing.assert_allclose(run.q, fused.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.states["z"], fused.states["z"], rtol=1e-6, atol=1e-9)


# ----------------------------------------------------------------------- URDF arms
def _urdf_cases():
    pytest.importorskip("pinocchio")
    from imdob.plant.robots import ROBOTS, load_arm
    from imdob.plant.urdf import ArmChanges, Payload, UrdfArm

    rig = UrdfArm.from_urdf(DATA / "three_link_planar.urdf")
    rig_actual = UrdfArm.from_urdf(
        DATA / "three_link_planar.urdf",
        changes=ArmChanges(
            payloads=(Payload(0.5, "tool", com=(0.02, 0.0, 0.0)),),
            mass_scale={"link1": 1.2},
            armature=(0.05, 0.02, 0.01),
        ),
    )
    panda = load_arm("panda")
    panda_payload = load_arm(
        "panda",
        changes=ArmChanges(payloads=(Payload(1.0, ROBOTS["panda"].flange, com=(0, 0, 0.05)),)),
    )
    return {
        "rig": (rig_actual, rig, np.array([0.3, -0.6, 0.9])),
        "panda": (panda_payload, panda, np.array(ROBOTS["panda"].home)),
    }


@pytest.fixture(scope="module")
def urdf_cases():
    return _urdf_cases()


@pytest.mark.parametrize("arm", ["rig", "panda"])
@pytest.mark.parametrize("kind", KINDS)
def test_urdf_loop_equals_the_paper_laws(urdf_cases, arm, kind) -> None:
    """On a URDF plant with payload, mass scale and armature, controlled on the unchanged URDF:
    f equals the paper's equations in (q, q', x_c) (paper_laws.py, independent of the
    observers' error forms) per block to 1e-10; the recorded torque and states are the paper
    law's."""
    plant, model, home = urdf_cases[arm]
    law = paper_law(model, kind)
    reference, disturbance = signals(home, plant.effort)
    loop = generic(plant, model, kind, reference, disturbance)
    plain = paper_rhs(plant, law, reference, disturbance)
    rng = np.random.default_rng(8)
    n = plant.n
    for t in (0.0, 2.9):
        x = rng.standard_normal(2 * n + law.n_states) * 0.2
        x[:n] += home
        q, dq, xc = x[:n], x[n : 2 * n], x[2 * n :]
        y = loop.to_error_coordinates(t, q, dq, xc)
        want = in_error_coordinates(loop, law, t, plain(t, x), reference)
        got = loop.rhs(t, y)
        for block in blocks(loop):
            np.testing.assert_allclose(
                got[block], want[block], rtol=0, atol=1e-10 * np.abs(want[block]).max()
            )
        out = loop.from_error_coordinates(np.array([t]), y[:, None])
        ref = tuple(signals_at(reference, t, k) for k in range(3))
        np.testing.assert_allclose(out["tau"][:, 0], law.torque(q, dq, xc, ref), rtol=1e-10)
        np.testing.assert_allclose(out["q"][:, 0], q, atol=1e-14)
        states = [out[k].reshape(-1) for k in out if k not in BASE_KEYS]
        np.testing.assert_allclose(np.concatenate([*states, []]), xc, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("arm", ["rig", "panda"])
@pytest.mark.parametrize("kind", KINDS)
def test_urdf_jacobian_against_central_differences(urdf_cases, arm, kind) -> None:
    """Central differences with h = 1e-6 max(1, |y_i|): error ~h^2 f''' + eps f / h, so 1e-6 of
    each row's largest entry (measured <= 3e-9)."""
    plant, model, home = urdf_cases[arm]
    reference, disturbance = signals(home, plant.effort)
    loop = generic(plant, model, kind, reference, disturbance)
    rng = np.random.default_rng(13)
    y = rng.standard_normal(loop.n_states) * 0.2
    t = 1.3
    J = loop.jacobian(t, y)
    fd = np.empty_like(J)
    for i in range(y.size):
        h = 1e-6 * max(1.0, abs(y[i]))
        step = np.zeros_like(y)
        step[i] = h
        fd[:, i] = (loop.rhs(t, y + step) - loop.rhs(t, y - step)) / (2 * h)
    scale = np.abs(J).max(axis=1, keepdims=True)
    np.testing.assert_allclose(J / scale, fd / scale, atol=1e-6)


@pytest.mark.parametrize("arm", ["rig", "panda"])
def test_acceleration_jacobian_paths_agree(urdf_cases, arm) -> None:
    """The plant's own computeABADerivatives (UrdfArm) and the protocol's chain rule (any
    Manipulator) give the same d q''/dq, d q''/dq' and M^-1, to 1e-9 of each one's largest
    entry (two Cholesky solves against ABA's recursion: measured ~1e-14)."""
    plant, _, home = urdf_cases[arm]
    protocol_only = SimpleNamespace(
        n=plant.n,
        inertia=plant.inertia,
        acceleration=plant.acceleration,
        bias_jacobian=plant.bias_jacobian,
        inertia_jacobian=plant.inertia_jacobian,
    )
    rng = np.random.default_rng(3)
    q = home + 0.3 * rng.standard_normal(plant.n)
    dq, tau = rng.standard_normal((2, plant.n))
    fast = acceleration_jacobian(plant, q, dq, tau, 0.0)
    slow = acceleration_jacobian(protocol_only, q, dq, tau, 0.0)  # type: ignore[arg-type]
    for got, want in zip(fast, slow, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_paper_arm_urdf_loop_equals_the_two_link_loop() -> None:
    """Through Pinocchio, the paper's arm gives the fused loop's f and df/dy to 1e-10."""
    pytest.importorskip("pinocchio")
    from imdob.plant.urdf import UrdfArm

    gravity = (0.0, -PAPER.gravity, 0.0)
    nominal = UrdfArm.from_urdf(DATA / "paper_arm_nominal.urdf", gravity=gravity)
    actual = UrdfArm.from_urdf(DATA / "paper_arm_actual.urdf", gravity=gravity)
    rng = np.random.default_rng(21)
    for kind in KINDS:
        urdf = generic(actual, nominal, kind, PAPER.reference, PAPER.disturbance)
        exact = FusedClosedLoop(
            PAPER.arm("actual"),
            observer(kind),
            PAPER.arm("nominal"),
            *GAINS,
            PAPER.reference,
            PAPER.disturbance,
        )
        for t in (0.4, 6.1):
            y = rng.standard_normal(exact.n_states) * 0.3
            for got, want in (
                (urdf.rhs(t, y), exact.rhs(t, y)),
                (urdf.jacobian(t, y), exact.jacobian(t, y)),
            ):
                for block in blocks(urdf):
                    np.testing.assert_allclose(
                        got[block], want[block], rtol=0, atol=1e-10 * np.abs(want[block]).max()
                    )


def test_limits_and_shapes() -> None:
    arms = (PAPER.arm("actual"), None, PAPER.arm("nominal"), *GAINS)
    loop = GenericClosedLoop(*arms, PAPER.reference)
    with pytest.raises(DivergenceError, match=r"\|qd1 - q1\|"):
        loop.rhs(0.3, np.array([20.0, 0.0, 0.0, 0.0]))
    with pytest.raises(DivergenceError, match="not finite"):
        loop.rhs(0.3, np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(InputError, match="reference must have one entry per joint"):
        GenericClosedLoop(*arms, PAPER.reference[:1])
    with pytest.raises(InputError, match="disturbance must have one entry per joint"):
        GenericClosedLoop(*arms, PAPER.reference, PAPER.disturbance * 2)
    with pytest.raises(InputError, match="observer must be an instance of a registered"):
        GenericClosedLoop(arms[0], "chen", *arms[2:], PAPER.reference)  # type: ignore[arg-type]


def test_signal_bank_matches_signal_derivative() -> None:
    """The product form gives Signal.derivative's values, rows in the order asked, at one time
    and on a grid; a signal without sinusoids is its offset, a zero-frequency term a constant."""
    t = np.linspace(0.0, 3.0, 11)
    signals = (*PAPER.disturbance, Signal(0.5), Signal(0.0, (Sinusoid(2.0, 0.0, 0.3),)))
    orders = (2, 0, 1)
    bank = SignalBank([(signals, j) for j in orders])
    assert bank.frequencies.tolist() == [0.0, 2.0, 3.0, 5.0] and bank.size == 12
    want = np.concatenate([signals_at(signals, t, j) for j in orders])
    np.testing.assert_allclose(bank.evaluate(t), want, atol=1e-13)
    want = np.concatenate([signals_at(signals, 1.1, j) for j in orders])
    np.testing.assert_allclose(bank.evaluate(1.1), want, atol=1e-13)
    assert bank.evaluate(1.1).shape == (12,)
    np.testing.assert_array_equal(SignalBank([([Signal(1.0)], 0)]).evaluate(t), np.ones((1, 11)))


# ----------------------------------------------------------------------- integration
def integrate(loop: GenericClosedLoop, q0, dq0, torque_scale: float, t: np.ndarray):
    """LSODA (odeint, as simulate() integrates) with the analytic Jacobian and the scenario's
    tolerances: rtol 1e-8, atol 1e-10, times ``torque_scale`` on torque states."""
    y0 = loop.initial_state(np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float))
    atol = PAPER.atol * loop.tolerance_scale(torque_scale)
    Y = odeint(
        loop.rhs, y0, t, Dfun=loop.jacobian, tfirst=True, rtol=PAPER.rtol, atol=atol, mxstep=200_000
    )
    return loop.from_error_coordinates(t, Y.T)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


@pytest.mark.slow
def test_paper_arm_through_urdf_reproduces_the_rms() -> None:
    """rms(q1 - q-bar1) of the proposed controller, the paper's arm written as two URDFs on
    Pinocchio, against simulate() on TwoLinkArm: 1e-3 relative at sigma = 0.1, 0.01, 0.001
    (measured 4.4e-9, 1.3e-6, 1.2e-4)."""
    pytest.importorskip("pinocchio")
    from imdob.plant.urdf import UrdfArm

    gravity = (0.0, -PAPER.gravity, 0.0)
    nominal = UrdfArm.from_urdf(DATA / "paper_arm_nominal.urdf", gravity=gravity)
    actual = UrdfArm.from_urdf(DATA / "paper_arm_actual.urdf", gravity=gravity)
    t = PAPER.time_grid
    q0, dq0 = PAPER.q0, PAPER.dq0
    q_bar = integrate(generic(nominal, nominal, "ct", PAPER.reference), q0, dq0, TORQUE_SCALE, t)
    exact_nominal = simulate(PAPER, "nominal")
    for sigma in (0.1, 0.01, 0.001):
        s = PAPER.replace_observer("proposed", sigma=sigma)
        loop = generic(actual, nominal, "proposed", s.reference, s.disturbance, sigma=sigma)
        run = integrate(loop, q0, dq0, TORQUE_SCALE / sigma, t)
        exact = simulate(s, PROPOSED)
        want = _rms(exact.q[0] - exact_nominal.q[0])
        got = _rms(run["q"][0] - q_bar["q"][0])
        assert got == pytest.approx(want, rel=1e-3), sigma


@pytest.mark.slow
def test_panda_with_payload_run(urdf_cases, record_property) -> None:
    """Panda, +1 kg on the flange, sigma = 0.01, 10 s: the run finishes in well under 2 s (about
    0.4 s measured, target 1 s), and the proposed controller keeps q within 1e-4 rad of the
    nominal loop's q-bar where computed torque alone is off by tenths of a radian."""
    plant, model, home = urdf_cases["panda"]
    reference, disturbance = signals(home, plant.effort)
    t = np.linspace(0.0, 10.0, 10001)
    q0, dq0 = home + 0.02, np.zeros(plant.n)
    q_bar = integrate(generic(model, model, "ct", reference), q0, dq0, TORQUE_SCALE, t)["q"]
    start = time.perf_counter()
    loop = generic(plant, model, "proposed", reference, disturbance, sigma=0.01)
    run = integrate(loop, q0, dq0, TORQUE_SCALE / 0.01, t)
    wall = time.perf_counter() - start
    record_property("panda_proposed_sigma_0.01_wall_seconds", wall)
    print(f"Panda + 1 kg, proposed, sigma = 0.01, 10 s: {wall:.3f} s")
    assert wall < 2.0
    diff = np.sqrt(np.mean((run["q"] - q_bar) ** 2, axis=1))
    assert np.all(diff < 1e-4), diff
    ct = integrate(generic(plant, model, "ct", reference, disturbance), q0, dq0, TORQUE_SCALE, t)
    assert np.all(np.sqrt(np.mean((ct["q"] - q_bar) ** 2, axis=1)) > 0.1)
