"""The discrete closed loop of the linearised arm against independent constructions.

The reference for the single joint (m = m-bar = 1, mu = 50, kp = 45, kd = 10, alpha roots -1,
frequencies {0, 2, 3, 5}) is written here from the paper's equations alone: the internal model
from ``D(s)`` and ``(p + 1)^7`` by polynomial products, the plant and the held signals as one
augmented continuous system stepped by SciPy's matrix exponential (zoh; imdob's own is a
Taylor series), and the trapezoidal and forward-Euler rules applied to the controller's
equations (tustin, euler). It shares no code with :mod:`imdob.digital` (no discretization, no
block, no interconnection).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.linalg import expm

from imdob.digital.analysis import digital_analysis
from imdob.digital.controller import controller_names
from imdob.digital.linear import DigitalLoop, sample_period_limit, sigma_min, with_sigma
from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.observer import OBSERVERS, ChenObserver, InternalModelObserver
from imdob.observer.filter import InternalModel
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario

MU, KP, KD = 50.0, 45.0, 10.0
FREQUENCIES = (0.0, 2.0, 3.0, 5.0)


def reference_controller(sigma: float) -> tuple[np.ndarray, np.ndarray, int]:
    """``(A_C, B_C, nu)``: eta' = A_C eta + B_C r, tau = eta_1 + r, from D(s) and (p + 1)^nu."""
    D = np.array([1.0])
    for w in FREQUENCIES:
        D = np.polymul(D, [1.0, 0.0] if w == 0 else [1.0, 0.0, w * w])
    nu = len(D) - 1
    alpha_fl = np.poly(-np.ones(nu))[1:]  # (alpha_nu, ..., alpha_1) = binomial coefficients
    delta_fl = D[1:]
    scale = sigma ** np.arange(1, nu + 1)
    A = np.eye(nu, k=1)
    A[:, 0] -= scale * delta_fl
    return A / sigma, ((alpha_fl - scale * delta_fl) / sigma)[:, None], nu


def reference_step_matrix(sigma: float, T: float, method: str) -> np.ndarray:
    """One-sample map of x = (q, w, zeta, eta) for the single joint, m = m-bar = 1."""
    A_C, B_C, nu = reference_controller(sigma)
    g = MU / sigma
    n = 3 + nu
    r_row = np.zeros(n)  # r = tau_r - tau_p-hat = -kp q - (kd + g) w + g zeta
    r_row[:3] = [-KP, -KD - g, g]
    u_row = r_row.copy()
    u_row[3] += 1.0  # tau = eta_1 + r
    if method == "zoh":
        # augmented state (x, w_held, r_held, u_held); over a sample the held parts are constant
        N = n + 3
        Ac = np.zeros((N, N))
        Ac[0, 1] = 1.0  # q' = w
        Ac[1, n + 2] = 1.0  # w' = u_held / m
        Ac[2, 2], Ac[2, n] = -g, g  # zeta' = -(g / m-bar)(zeta - w_held)
        Ac[3:n, 3:n] = A_C
        Ac[3:n, n + 1] = B_C[:, 0]
        reset = np.vstack([np.eye(n), np.eye(n)[1], r_row, u_row])
        return (expm(Ac * T) @ reset)[:n]
    plant = np.zeros((2, n))  # exact step of q'' = u with u held
    plant[0, :2], plant[1, 1] = [1.0, T], 1.0
    plant += np.outer([T * T / 2, T], u_row)
    step = np.zeros((n, n))
    step[:2] = plant
    if method == "euler":
        step[2] = np.eye(n)[2] + T * g * (np.eye(n)[1] - np.eye(n)[2])
        step[3:] = np.eye(n)[3:] + T * (A_C @ np.eye(n)[3:] + B_C @ r_row[None, :])
        return step
    # tustin: trapezoidal rule on zeta' = -g (zeta - w) and eta' = A_C eta + B_C r, with the
    # new (q, w) known from the plant step; solve for the new (zeta, eta).
    lhs = np.zeros((n - 2, n - 2))
    rhs = np.zeros((n - 2, n))
    lhs[0, 0] = 1 + T * g / 2
    rhs[0] = np.eye(n)[2] * (1 - T * g / 2) + T * g / 2 * (np.eye(n)[1] + plant[1])
    r_new_known = r_row[0] * plant[0] + r_row[1] * plant[1]  # r_k+1 without the zeta_k+1 part
    lhs[1:, 1:] = np.eye(nu) - T / 2 * A_C
    lhs[1:, 0] = -T / 2 * B_C[:, 0] * r_row[2]
    rhs[1:] = (
        np.eye(n)[3:] + T / 2 * (A_C @ np.eye(n)[3:]) + T / 2 * B_C @ (r_row + r_new_known)[None, :]
    )
    step[2:] = np.linalg.solve(lhs, rhs)
    return step


def reference_radius(sigma: float, T: float, method: str) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(reference_step_matrix(sigma, T, method)))))


def reference_limit(sigma: float, method: str) -> float:
    """Bisection on the reference spectral radius, bracketed in units of sigma m-bar / mu."""
    unit = sigma / MU
    grid = np.linspace(0.2, 3.0, 57) * unit
    stable = [reference_radius(sigma, T, method) < 1 for T in grid]
    first = stable.index(False)
    assert all(stable[:first]) and first > 0
    lo, hi = grid[first - 1], grid[first]
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if reference_radius(sigma, mid, method) < 1 else (lo, mid)
    return (lo + hi) / 2


def siso(sigma: float) -> LinearLoop:
    im = InternalModel.design(FREQUENCIES, sigma)
    observers = (InternalModelObserver(MU, im), ChenObserver(1000.0))
    return LinearLoop.siso(1.0, 1.0, kp=KP, kd=KD, observers=observers)


@pytest.mark.parametrize("method", ["zoh", "tustin", "euler"])
@pytest.mark.parametrize("sigma", [0.1, 0.01, 0.001])
def test_single_joint_limit_matches_independent_reference(sigma, method):
    expected = reference_limit(sigma, method)
    got = sample_period_limit(siso(sigma), DigitalSettings(method=method))
    assert got.status == "found"
    assert got.value == pytest.approx(expected, rel=1e-3)
    # and the spectral radii agree closely on both sides of the boundary
    for factor in (0.8, 1.25):
        T = factor * expected
        mine = DigitalLoop(siso(sigma), T, method=method).spectral_radius
        assert mine == pytest.approx(reference_radius(sigma, T, method), rel=1e-9)


def test_zoh_limit_is_the_issue_measurement():
    # issue 11 measured "close to 1.35 sigma m-bar / mu" for zoh without delay
    for sigma in (0.1, 0.01, 0.001):
        ratio = sample_period_limit(siso(sigma)).value * MU / sigma
        assert 1.3 < ratio < 1.4


# ---------------------------------------------------------------- the coupled arm, two ways
def python_control_loop(dl: DigitalLoop) -> control.StateSpace:
    """The same closed loop assembled by python-control: c2d of each continuous block and
    ``interconnect`` by signal name. (Its ``interconnect`` refuses the algebraic loop of Chen's
    observer under tustin; that case is checked against the nonlinear simulation.)"""
    loop, T, n = dl.loop, dl.sample_period, dl.loop.n
    method = {"zoh": "zoh", "tustin": "bilinear", "euler": "euler"}[dl.method]
    eye, zero = np.eye(n), np.zeros((n, n))

    def names(prefix: str) -> list[str]:
        return [f"{prefix}[{i}]" for i in range(n)]

    def lowpass(rate: np.ndarray, source: str, target: str, name: str) -> control.StateSpace:
        sys = control.ss(-rate, rate, eye, zero)
        return control.c2d(sys, T, method, inputs=names(source), outputs=names(target), name=name)

    def static(D: np.ndarray, inputs: list[str], outputs: list[str], name: str):
        return control.ss([], [], [], D, dt=T, inputs=inputs, outputs=outputs, name=name)

    plant = control.c2d(
        control.ss(
            np.block([[zero, eye], [zero, zero]]),
            np.vstack([zero, np.linalg.inv(loop.M)]),
            np.eye(2 * n),
            np.zeros((2 * n, n)),
        ),
        T,
        "zoh",
        inputs=names("u"),
        outputs=names("q") + names("w"),
        name="plant",
    )
    blocks = [plant]
    if dl.delay:
        blocks.append(
            control.ss(
                zero, eye, eye, zero, dt=T, inputs=names("tau"), outputs=names("u"), name="hold"
            )
        )
    else:
        blocks.append(static(eye, names("tau"), names("u"), "hold"))
    source = "w"
    if dl.velocity == "difference":
        blocks.append(
            control.ss(
                zero,
                eye,
                -eye / T,
                eye / T,
                dt=T,
                inputs=names("q"),
                outputs=names("wd"),
                name="difference",
            )
        )
        source = "wd"
    if dl.velocity_cutoff:
        blocks.append(lowpass(2 * np.pi * dl.velocity_cutoff * eye, source, "wm", "filter"))
    else:
        blocks.append(static(eye, names(source), names("wm"), "sensor"))
    Mb, kp, kd = loop.M_bar, loop.kp, loop.kd
    if dl.controller == "proposed":
        proposed = loop.observer("proposed")
        g = proposed.mu / proposed.sigma
        blocks.append(lowpass(g * np.linalg.inv(Mb), "wm", "zeta", "zeta"))
        blocks.append(
            static(
                np.hstack([-kp * Mb, -kd * Mb - g * eye, g * eye]),
                names("q") + names("wm") + names("zeta"),
                names("r"),
                "r",
            )
        )
        A_C, B_C, nu = reference_controller(proposed.sigma)
        C = np.eye(nu)[:1]
        ck = control.ss(np.kron(eye, A_C), np.kron(eye, B_C), np.kron(eye, C), eye)
        blocks.append(
            control.c2d(
                ck, T, method, inputs=names("r"), outputs=names("tau"), name="internal_model"
            )
        )
    else:
        pattern = np.eye(n) if dl.controller == "chen_diagonal" else np.tril(np.ones((n, n)))
        X = loop.observer(dl.controller).c * pattern  # [11]: c [[1, 0], [1, 1]]
        blocks.append(static(np.hstack([-eye, -X]), names("tau") + names("wm"), names("uc"), "uc"))
        blocks.append(lowpass(X @ np.linalg.inv(Mb), "uc", "z", "chen"))
        blocks.append(
            static(
                np.hstack([-kp * Mb, -kd * Mb - X, -eye]),
                names("q") + names("wm") + names("z"),
                names("tau"),
                "law",
            )
        )
    return control.interconnect(blocks, inputs=[], outputs=names("q") + names("w"))


def same_spectrum(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    a, b = list(a), list(b)
    if len(a) != len(b):
        return False
    for z in a:
        j = int(np.argmin([abs(z - w) for w in b]))
        if abs(z - b[j]) > tol:
            return False
        b.pop(j)
    return True


@pytest.mark.parametrize(
    ("controller", "method", "delay", "velocity", "cutoff"),
    [
        ("proposed", "zoh", 0, "exact", 0.0),
        ("proposed", "tustin", 1, "exact", 0.0),
        ("proposed", "euler", 0, "difference", 0.0),
        ("proposed", "zoh", 1, "difference", 200.0),
        ("proposed", "tustin", 0, "difference", 200.0),
        ("chen", "zoh", 0, "exact", 0.0),
        ("chen", "zoh", 1, "difference", 50.0),
        ("chen", "euler", 1, "exact", 0.0),
    ],
)
def test_coupled_loop_matches_python_control_interconnection(
    controller, method, delay, velocity, cutoff
):
    loop = with_sigma(LinearLoop.from_scenario(load_scenario()), 0.2)
    dl = DigitalLoop(loop, 8e-4, controller, method, delay, velocity, cutoff)
    reference = python_control_loop(dl)
    assert same_spectrum(dl.poles(), np.linalg.eigvals(reference.A), 1e-9)
    assert dl.spectral_radius == pytest.approx(np.max(np.abs(reference.poles())), rel=1e-9)
    exported = dl.state_space()
    assert exported.dt == 8e-4 and same_spectrum(exported.poles(), dl.poles(), 1e-12)


def test_sigma_min_and_the_period_limit_are_one_boundary():
    scenario = load_scenario()
    loop = LinearLoop.from_scenario(scenario)
    settings = DigitalSettings(sample_period=1e-3, method="tustin", delay=1)
    b = sigma_min(loop, settings)
    assert b.status == "found" and b.upper is None
    back = sample_period_limit(with_sigma(loop, b.value), settings)
    assert back.value == pytest.approx(1e-3, rel=1e-6)
    assert DigitalLoop.from_settings(with_sigma(loop, 1.01 * b.value), settings).stable
    assert not DigitalLoop.from_settings(with_sigma(loop, 0.99 * b.value), settings).stable


def test_limit_of_an_unstable_continuous_loop_is_zero():
    # an actual inertia three times the model's is past the inertia-ratio limit (about 1.9)
    im = InternalModel.design(FREQUENCIES, 0.01)
    observers = (InternalModelObserver(MU, im), ChenObserver(1000.0))
    loop = LinearLoop.siso(3.0, 1.0, kp=KP, kd=KD, observers=observers)
    b = sample_period_limit(loop)
    assert b.status == "unstable" and b.value == 0.0 and "continuous loop" in b.reason


# ---------------------------------------------------------------- notches at the samples
def test_zoh_keeps_the_internal_model_at_the_samples():
    """With the backward-difference velocity the sampled q is the only measurement, and the
    zoh controller's poles exp(+-j w Ts) give exact zeros of the sampled e / tau_d; tustin
    puts them at the warped frequency (2 / Ts) atan(w Ts / 2); euler off the unit circle."""
    loop = with_sigma(LinearLoop.from_scenario(load_scenario()), 0.25)
    T = 1e-3
    off = DigitalLoop(loop, T, velocity="difference").notch_depths([2.2])[0]
    for w in (2.0, 3.0, 5.0):
        zoh = DigitalLoop(loop, T, velocity="difference").notch_depths([w])[0]
        assert zoh < 1e-11 * off
        tustin = DigitalLoop(loop, T, method="tustin", velocity="difference")
        warped = 2 / T * math.atan(w * T / 2)
        assert tustin.notch_depths([warped])[0] < 1e-11 * off < tustin.notch_depths([w])[0]
        euler = DigitalLoop(loop, T, method="euler", velocity="difference")
        assert euler.notch_depths([w])[0] > 1e-3 * off
    # sampling the exact q' as well leaves an O(Ts) residue at the model frequencies
    exact = DigitalLoop(loop, T).notch_depths([2.0])[0]
    assert 1e-5 * off < exact < 1e-2 * off
    assert DigitalLoop(loop, T / 10).notch_depths([2.0])[0] < exact / 5


def test_bad_loop_parameters_are_input_errors():
    loop = siso(0.1)
    for kwargs, text in (
        ({"sample_period": 0.0}, "sample_period must be > 0"),
        ({"sample_period": 1e-3, "delay": 2}, "delay must be 0 or 1"),
        ({"sample_period": 1e-3, "method": "foh"}, "method must be one of"),
        ({"sample_period": 1e-3, "controller": "pid"}, "controller must be one of"),
    ):
        with pytest.raises(InputError, match=text):
            DigitalLoop(loop, **kwargs)


def test_no_stable_sigma_is_a_result():
    # at 10 Hz even sigma = 0.999 gives an observer gain per sample of 5: nothing is stable
    b = sigma_min(siso(0.1), DigitalSettings(sample_period=0.1))
    assert b.status == "unstable" and b.value is None and "for every sigma" in b.reason


# ---------------------------------------------------------------- an observer as a plug-in
class DiagonalChen(ChenObserver):
    """A toy plug-in: Chen's observer with the diagonal gain X = c I (not the paper's [11])."""

    name = "chen_diagonal"
    table = "chen_diagonal"
    label = "Chen, diagonal gain"

    def gain(self, n: int) -> np.ndarray:
        return self.c * np.eye(n)


@pytest.mark.parametrize(
    ("method", "delay", "velocity"), [("zoh", 0, "exact"), ("euler", 1, "difference")]
)
def test_a_registered_toy_observer_is_analysed_like_the_others(method, delay, velocity):
    """A plug-in registered in the test: its discrete loop against the python-control
    interconnection written here from X = c I (spectra to 1e-9, as for the built-in ones), its
    period limit a boundary of that reference, and every study of digital_analysis with a row
    for it."""
    with OBSERVERS.registered(DiagonalChen):
        assert "chen_diagonal" in controller_names()
        base = with_sigma(LinearLoop.from_scenario(load_scenario()), 0.2)
        loop = base.with_observer(DiagonalChen(300.0))
        dl = DigitalLoop(loop, 8e-4, "chen_diagonal", method, delay, velocity)
        reference = python_control_loop(dl)
        assert same_spectrum(dl.poles(), np.linalg.eigvals(reference.A), 1e-9)
        # X = c I is not Chen's X: the toy's loop is its own
        assert not same_spectrum(dl.poles(), DigitalLoop(loop, 8e-4, "chen").poles(), 1e-6)
        settings = DigitalSettings(method=method, delay=delay, velocity=velocity)
        b = sample_period_limit(loop, settings, "chen_diagonal")
        assert b.status == "found"
        for factor, stable in ((0.999, True), (1.001, False)):
            T = factor * b.value
            ref = python_control_loop(dl.replace(sample_period=T))
            assert bool(np.max(np.abs(ref.poles())) < 1) is stable
        analysis = digital_analysis(load_scenario(), settings, loop=loop, curves=False)
        assert analysis.limits["chen_diagonal"].value == pytest.approx(b.value, rel=1e-12)
        assert analysis.verdict("chen_diagonal").startswith("Chen, diagonal gain, c = 300")
        data = analysis.to_dict()
        assert set(data["notch_depths"][0]) >= {"proposed", "chen", "chen_diagonal"}
        assert data["observers"]["chen_diagonal"] == {"name": "chen_diagonal", "c": 300.0}
    with pytest.raises(InputError, match="controller must be an instance of a registered"):
        DigitalLoop(loop, 8e-4, DiagonalChen(300.0))


def test_an_unregistered_object_is_refused_in_one_line():
    loop = siso(0.1)
    for bad in (object(), 3):
        with pytest.raises(InputError, match="controller must be") as err:
            DigitalLoop(loop, 1e-3, bad)
        assert "\n" not in str(err.value)
    with (
        OBSERVERS.registered(DiagonalChen),
        pytest.raises(InputError, match="observer must be one of the loop's observers"),
    ):
        DigitalLoop(loop, 1e-3, "chen_diagonal")  # registered, but not in the loop
