"""A new observer is one class plus one registry line (issue 18): a toy first-order DOB defined
here, registered for the tests of this file only, and run through ``simulate`` on the paper's
2-link arm (no fast path: the generic loop) and on the 3-link URDF test arm, ``loop_analysis``
and ``simulate_digital``, each against a reference written here from the toy's definition (a
``solve_ivp`` right-hand side, the loop's characteristic polynomial, the sampled loop written
out).

The toy estimates the lumped disturbance in acceleration units with one first-order low-pass
per joint, ``Q(s) = w / (s + w)``:

    x' = w (q'' - M-bar(q)^-1 (tau - N-bar(q, q')) - x),   d-hat = M-bar(q) x,
    tau = tau_r - d-hat = M-bar (v - x) + N-bar,   x(0) = 0,

so its error form keeps ``y_c = x`` and uses the plant's ``q''`` (``G_acc``) and the
``M-bar(q) P y`` term of the torque (``P y = -x``): the two parts of
:class:`~imdob.observer.base.ErrorForm` the built-in observers leave at zero. In closed loop
``M-bar^-1 (tau - N-bar) = v - x``, hence ``x' = w (q'' - v)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from imdob.controllers import CONTROLLERS
from imdob.errors import InputError, require_positive
from imdob.observer import OBSERVERS
from imdob.observer.base import (
    DigitalBlock,
    DigitalContext,
    DiscretizationMethod,
    ErrorForm,
    Law,
    LinearObserver,
    LoopData,
    Observer,
    StateBlock,
    TableContext,
    Vector,
)
from imdob.scenario.model import load_scenario, signals_at
from imdob.simulation.closed_loop import FusedClosedLoop
from imdob.simulation.generic_loop import GenericClosedLoop
from imdob.simulation.simulate import simulate

DATA = Path(__file__).parents[1] / "data"


@dataclass(frozen=True)
class ToyDOB(Observer):
    """First-order DOB in acceleration units, bandwidth ``w`` [rad/s] (module docstring)."""

    w: float = 200.0

    name: ClassVar[str] = "toy"
    table: ClassVar[str] = "toy"
    label: ClassVar[str] = "toy first-order DOB"
    style: ClassVar[Mapping[str, Any]] = {"color": "#009E73", "ls": ":"}
    help: ClassVar[str] = "a first-order DOB in acceleration units (a test's toy)"
    keys: ClassVar[Mapping[str, str]] = {"w": "bandwidth of Q = w / (s + w) [rad/s], > 0"}

    def __post_init__(self) -> None:
        require_positive("observer.toy.w", self.w)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], key: str, context: TableContext) -> ToyDOB:
        return cls(context.number(f"{key}.w", table.get("w", 200.0)))

    def to_table(self) -> dict[str, Any]:
        return {"w": self.w}

    # linear: (1 - Q) tau = tau_r - Q M-bar s^2 q, so a = 1 - Q, h2 = Q M-bar, B = I
    def frequency_terms(
        self, loop: LoopData, s: np.ndarray, maps: bool = False
    ) -> dict[str, np.ndarray]:
        ss = s[:, None, None]
        eye = np.broadcast_to(np.eye(loop.n), (s.size, loop.n, loop.n))
        Q, one_minus_Q = self.w / (ss + self.w), ss / (ss + self.w)  # 1 - Q without cancelling
        terms = {"a": one_minus_Q, "h2": Q * loop.M_bar, "B": eye}
        if maps:
            terms |= {
                "F": Q * eye,
                "Q": Q * eye,
                "one_minus_Q": one_minus_Q * eye,
                "residual": ss**2 * one_minus_Q * (loop.M - loop.M_bar),
            }
        return terms

    def linear_system(self, loop: LoopData) -> LinearObserver:
        """``xi = x - w q'``: ``xi' = -w xi - w^2 q' - w M-bar^-1 tau``, ``d-hat = M-bar (xi +
        w q')``."""
        n, w, Mb = loop.n, self.w, loop.M_bar
        eye = np.eye(n)
        return LinearObserver(
            A=-w * eye,
            B=np.hstack([-(w**2) * eye, -w * np.linalg.inv(Mb)]),
            C=Mb,
            D=np.hstack([w * Mb, np.zeros((n, n))]),
            state_names=tuple(f"xi[{i}]" for i in range(n)),
        )

    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """``y_c = x``: ``m = M-bar (v - x) + N-bar``, ``x' = w q'' - w (qd'' + kp e1 + kd e2)``."""
        w, eye, zero = self.w, np.eye(n), np.zeros((n, n))
        return ErrorForm(
            T=np.zeros((n, 3 * n)),
            P=np.hstack([zero, zero, -eye]),
            W=None,
            uses_bias=True,
            A=np.hstack([-w * kp * eye, -w * kd * eye, zero]),
            R=np.hstack([zero, zero, -w * eye]),
            G_acc=w * eye,
            G_p=zero,
            G_m=zero,
            E=eye,
            F_r=zero,
            F_dr=zero,
            I_q=zero,
            I_dq=zero,
            blocks=(StateBlock("x"),),
            state_scale=np.ones(n),
        )

    # digital: xi = x - w q' is the low-pass xi' = w (c - xi) of c = -M-bar^-1 (tau - N-bar) - w q'
    def digital_blocks(
        self, loop: LoopData, method: DiscretizationMethod, sample_period: float
    ) -> list[DigitalBlock]:
        n, w, Mb = loop.n, self.w, loop.M_bar
        eye = np.eye(n)
        return [
            DigitalBlock.static(np.hstack([-np.linalg.inv(Mb), -w * eye]), ("tau", "w_m"), ("c",)),
            DigitalBlock.lowpass(method, sample_period * w * eye, "c", "xi"),
            DigitalBlock.static(
                np.hstack([-loop.kp * Mb, -(loop.kd + w) * Mb, -Mb]), ("q", "w_m", "xi"), ("tau",)
            ),
        ]

    def digital_law(self, context: DigitalContext) -> Law:
        n, w = context.n, self.w
        psi, phi = context.method.lowpass(context.sample_period * w * np.eye(n))
        if not np.array_equal(psi, np.eye(n)):
            raise InputError.rule("method", "have no feedthrough for the toy DOB", context.method)
        bias, sat = context.model.bias, context.saturate
        state: dict[str, np.ndarray] = {}

        def toy(k: int, q: Vector, dq: Vector) -> tuple[np.ndarray, np.ndarray]:
            q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
            M, v = context.outer(k, q, dq)
            n_bar = bias(q, dq)
            xi = -w * dq if k == 0 else state["xi"]  # x(0) = 0
            tau = M @ v + n_bar - M @ (xi + w * dq)
            u = np.asarray(sat(tau), dtype=float)
            c = -np.linalg.solve(M, u - n_bar) - w * dq
            state["xi"] = c + phi @ (xi - c)
            return tau, u

        return toy


@pytest.fixture(autouse=True)
def toy_registered():
    """The toy is registered only while a test of this file runs."""
    with OBSERVERS.registered(ToyDOB):
        yield


def toy_rhs(plant, model, w, kp, kd, reference, disturbance):
    """The module docstring's equations in ``(q, q', x)``, nothing from the plug-in."""
    n = plant.n

    def rhs(t: float, state: np.ndarray) -> np.ndarray:
        q, dq, x = state[:n], state[n : 2 * n], state[2 * n :]
        qd, dqd, ddqd = (signals_at(reference, t, k) for k in range(3))
        v = ddqd + kp * (qd - q) + kd * (dqd - dq)
        Mb, Nb = model.inertia(q), model.bias(q, dq)
        tau = Mb @ (v - x) + Nb  # tau_r - d-hat, d-hat = M-bar x
        tau_d = signals_at(disturbance, t)
        ddq = np.linalg.solve(plant.inertia(q), tau + tau_d - plant.bias(q, dq))
        dx = w * (ddq - np.linalg.solve(Mb, tau - Nb) - x)
        return np.concatenate([dq, ddq, dx])

    return rhs


def reference_run(scenario, w: float):
    """``solve_ivp`` (Radau, rtol 1e-11, atol 1e-12) of :func:`toy_rhs` on the scenario's grid."""
    f = toy_rhs(
        scenario.arm("actual"),
        scenario.arm("nominal"),
        w,
        scenario.kp,
        scenario.kd,
        scenario.reference,
        scenario.disturbance,
    )
    n = scenario.n
    x0 = np.concatenate([scenario.q0, scenario.dq0, np.zeros(n)])
    grid = scenario.time_grid
    sol = solve_ivp(f, (0.0, grid[-1]), x0, "Radau", t_eval=grid, rtol=1e-11, atol=1e-12)
    assert sol.success
    return sol.y[:n], sol.y[2 * n :]


def test_a_registered_toy_is_a_run_and_has_no_fused_path() -> None:
    toy = ToyDOB(200.0)
    assert "toy" in CONTROLLERS and CONTROLLERS["toy"].observer == "toy"
    paper = load_scenario()
    args = (paper.arm("nominal"), paper.kp, paper.kd, paper.reference)
    with pytest.raises(InputError, match="observer must have a fused 2-link path") as info:
        FusedClosedLoop(paper.arm("actual"), toy, *args)
    assert "\n" not in str(info.value)
    loop = GenericClosedLoop(paper.arm("actual"), toy, *args, paper.disturbance)
    assert (loop.kind, loop.n_states) == ("toy", 6)


def test_toy_jacobian_against_central_differences() -> None:
    """The chain rule through d(M-bar(q) P y)/dy and G_acc q'': central differences with
    h = 1e-6 max(1, |y_i|), error ~h^2 f''' + eps f / h, so 1e-6 of each row's largest entry."""
    paper = load_scenario()
    loop = GenericClosedLoop(
        paper.arm("actual"),
        ToyDOB(200.0),
        paper.arm("nominal"),
        paper.kp,
        paper.kd,
        paper.reference,
        paper.disturbance,
    )
    y = np.random.default_rng(4).standard_normal(loop.n_states) * 0.3
    J = loop.jacobian(0.7, y)
    fd = np.empty_like(J)
    for i in range(y.size):
        step = np.zeros_like(y)
        step[i] = h = 1e-6 * max(1.0, abs(y[i]))
        fd[:, i] = (loop.rhs(0.7, y + step) - loop.rhs(0.7, y - step)) / (2 * h)
    scale = np.abs(J).max(axis=1, keepdims=True)
    np.testing.assert_allclose(J / scale, fd / scale, atol=1e-6)


def test_toy_on_the_paper_arm_against_solve_ivp() -> None:
    """simulate() of the toy (generic loop, error coordinates, LSODA at rtol 1e-8, atol 1e-10)
    against the toy's own equations under Radau 1000x tighter, over 2 s. simulate's rtol 1e-8
    on angles of ~1 rad and on x of ~30 rad/s^2 bounds each step's error; accumulated over the
    run the angles agree to 2e-8 rad and x to 2e-6 rad/s^2 (measured 3.3e-9 and 1.9e-7).
    Computed torque alone is off by 0.5 rad there, so the agreement is not the outer loop's."""
    scenario = load_scenario().replace(t_final=2.0, samples=2001)
    run = simulate(scenario, ToyDOB(200.0))
    assert run.success and run.controller == "toy" and sorted(run.states) == ["x"]
    assert run.sigma is None and "alpha_poles" not in run.to_dict()
    q, x = reference_run(scenario, 200.0)
    np.testing.assert_allclose(run.q, q, rtol=0, atol=2e-8)
    np.testing.assert_allclose(run.states["x"], x, rtol=0, atol=2e-6)
    ct = simulate(scenario, "ct")
    assert np.abs(ct.q - q).max() > 1e-2
    by_name = simulate(scenario, "toy")  # the scenario's instance: the table's default w
    np.testing.assert_array_equal(by_name.q, run.q)


def test_toy_on_the_three_link_urdf_arm_against_solve_ivp(tmp_path) -> None:
    """The same on the 3-link planar URDF (Pinocchio), with a 0.5 kg payload on the actual
    arm, over 1 s: angles to 2e-8 rad, x to 2e-6 rad/s^2 as above (measured 4.6e-10 and 3.7e-7,
    |x| ~ 80; computed torque alone is off by 0.48 rad)."""
    pytest.importorskip("pinocchio")
    from imdob.scenario.robot import robot_template_text

    text = robot_template_text(str(DATA / "three_link_planar.urdf"))
    text = text.replace("t_final = 10.0", "t_final = 1.0").replace(
        "samples = 10001", "samples = 1001"
    )
    text = text.replace(
        "# [plant.actual]", '[[plant.actual.payload]]\nmass = 0.5\nlink = "tool"', 1
    )
    path = tmp_path / "three_link.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    assert scenario.n == 3
    run = simulate(scenario, ToyDOB(150.0))
    assert run.success and run.q.shape == (3, 1001)
    q, x = reference_run(scenario, 150.0)
    np.testing.assert_allclose(run.q, q, rtol=0, atol=2e-8)
    np.testing.assert_allclose(run.states["x"], x, rtol=0, atol=2e-6)


def test_toy_through_loop_analysis_against_its_characteristic_polynomial() -> None:
    """loop_analysis of one joint (m-bar = 2, m = 2.6 kg m^2) analyses the registered toy with
    the built-in observers; its closed-loop poles are the roots of the loop typed from the
    toy's law, m s^2 q = tau and (1 - Q) tau = -m-bar (kd s + kp) q - Q m-bar s^2 q with
    Q = w / (s + w): m s^3 + m-bar (w + kd) s^2 + m-bar (kp + kd w) s + m-bar kp w = 0.
    Three simple, well separated roots (about -5 +- 4.5j and -151): relative 1e-10."""
    from imdob.loop.analysis import loop_analysis

    scenario = load_scenario()
    assert scenario.observer("toy") == ToyDOB(200.0)
    analysis = loop_analysis(scenario, m_bar=2.0, m=2.6)
    assert "toy" in analysis.poles and analysis.stable["toy"]
    m, mb, w, kp, kd = 2.6, 2.0, 200.0, scenario.kp, scenario.kd
    want = np.sort_complex(np.roots([m, mb * (w + kd), mb * (kp + kd * w), mb * kp * w]))
    got = np.sort_complex(analysis.poles["toy"].poles)
    np.testing.assert_allclose(got, want, rtol=1e-10)


def sampled_reference(scenario, w: float, T: float, count: int) -> np.ndarray:
    """The sampled-data loop written out: at each ``t_k`` the toy's law from the sampled
    ``(q, q')`` (``xi = x - w q'`` is the low-pass ``xi' = w (c - xi)`` of ``c = -M-bar^-1
    (tau - N-bar) - w q'``, exact for ``c`` held over the sample), the torque held while
    ``solve_ivp`` (rtol 1e-11) moves the arm under the continuous disturbance. Angles at the
    samples, ``(n, count + 1)``."""
    plant, model = scenario.arm("actual"), scenario.arm("nominal")
    n, decay = scenario.n, np.exp(-w * T)
    q, dq = np.array(scenario.q0, dtype=float), np.array(scenario.dq0, dtype=float)
    xi = -w * dq  # x(0) = 0
    angles = []
    for k in range(count + 1):
        t = k * T
        qd, dqd, ddqd = (signals_at(scenario.reference, t, j) for j in range(3))
        v = ddqd + scenario.kp * (qd - q) + scenario.kd * (dqd - dq)
        Mb, Nb = model.inertia(q), model.bias(q, dq)
        tau = Mb @ (v - (xi + w * dq)) + Nb
        angles.append(q)
        c = -np.linalg.solve(Mb, tau - Nb) - w * dq
        xi = c + decay * (xi - c)

        def arm(s, x, tau=tau):
            tau_d = signals_at(scenario.disturbance, s)
            acc = np.linalg.solve(plant.inertia(x[:n]), tau + tau_d - plant.bias(x[:n], x[n:]))
            return np.concatenate([x[n:], acc])

        sol = solve_ivp(arm, (t, t + T), np.concatenate([q, dq]), rtol=1e-11, atol=1e-13)
        q, dq = sol.y[:n, -1], sol.y[n:, -1]
    return np.array(angles).T


def test_toy_through_simulate_digital_against_a_sampled_reference() -> None:
    """simulate_digital (1 kHz, zoh, the toy's digital_law on the generic path, RK4 with one
    step per sample) against the sampled loop written out with solve_ivp, over 0.3 s: angles
    to 1e-10 rad (RK4's local error ~h^5 q^(5) ~ 1e-15 rad per step at h = 1 ms, 300 steps;
    measured 1.8e-13, while the angles move by 0.12 rad)."""
    from imdob.digital.simulate import simulate_digital
    from imdob.scenario.digital import DigitalSettings

    scenario = load_scenario()
    settings = DigitalSettings()
    run = simulate_digital(scenario, settings, ToyDOB(200.0), t_final=0.3)
    assert run.outcome == "finished" and run.controller == "toy"
    assert run.path == "generic law, two-link float plant"  # no float law of its own
    want = sampled_reference(scenario, 200.0, settings.sample_period, run.t.size - 1)
    np.testing.assert_allclose(run.q, want, rtol=0, atol=1e-10)
