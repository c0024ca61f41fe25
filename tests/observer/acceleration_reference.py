"""Independent references for the tests of the DOB and the ESO (test_dob.py, test_eso.py).

Nothing here calls the plug-ins' own assembly code: the closed loops are written from the
equations of the observers' docstrings, the interconnections from python-control or from the
block equations themselves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import numpy as np
from scipy.integrate import solve_ivp

from imdob.digital.methods import DISCRETIZATIONS
from imdob.observer.base import DigitalBlock, DigitalContext, ErrorForm, Observer, TableContext
from imdob.observer.saturation import saturation
from imdob.scenario.model import Scenario, load_scenario, parse_value
from imdob.simulation.simulate import simulate

#: The paper's linearisation point ``q* = (0, pi/12)`` (docs/theory.md, section 2).
Q_STAR = np.array([0.0, np.pi / 12])
#: What from_table reads besides its table: the paper's two joints and frequencies.
CONTEXT = TableContext(2, (0.0, 2.0, 3.0, 5.0), parse_value)
#: Points of the complex plane for the linear checks: the disturbance's band, a damped point,
#: the observers' bandwidths and beyond [1/s].
POINTS = np.array([0.3j, 2j, 50 + 200j, 700j, 3000j])


@dataclass(frozen=True)
class Loop:
    """The LoopData an observer's linear methods read."""

    M: np.ndarray
    M_bar: np.ndarray
    kp: float = 45.0
    kd: float = 10.0

    @property
    def n(self) -> int:
        return int(self.M.shape[0])


def paper_loop(scenario: Scenario | None = None) -> Loop:
    """The paper arm at ``q*`` (``M``, ``M-bar`` from the scenario's arms)."""
    sc = load_scenario() if scenario is None else scenario
    return Loop(sc.arm("actual").inertia(Q_STAR), sc.arm("nominal").inertia(Q_STAR), sc.kp, sc.kd)


def assert_close(actual: np.ndarray, desired: np.ndarray, rtol: float) -> None:
    """``|actual - desired| <= rtol max |desired|`` entrywise (normwise relative accuracy:
    off-diagonal exact zeros are matched to the rounding of the large entries)."""
    np.testing.assert_allclose(actual, desired, rtol=0, atol=rtol * np.max(np.abs(desired)))


def transfer_matrix(obs: Observer, loop: Loop, s: complex) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` of ``obs.linear_system(loop)`` at ``s``: ``(n, 2n)``."""
    ls = obs.linear_system(loop)
    return ls.C @ np.linalg.solve(s * np.eye(ls.A.shape[0]) - ls.A, ls.B) + ls.D


def error_response_from_terms(obs: Observer, loop: Loop, s: np.ndarray) -> np.ndarray:
    """``e / tau_d = -a Den^-1``, ``Den = a M s^2 + B M-bar (kd s + kp) + h2 s^2``
    (docs/theory.md, section 9), from ``frequency_terms``."""
    t = obs.frequency_terms(loop, s)
    ss = s[:, None, None]
    den = t["a"] * loop.M * ss**2 + t["B"] @ loop.M_bar * (loop.kd * ss + loop.kp) + t["h2"] * ss**2
    return -t["a"] * np.linalg.inv(den)


def closed_loop_from_linear_system(obs: Observer, loop: Loop) -> np.ndarray:
    """The state matrix of ``(q, q', x)``: ``M q'' = tau``, ``tau = -M-bar (kp q + kd q') -
    d-hat``, ``x' = A x + B (q', tau)``, ``d-hat = C x + D (q', tau)``."""
    ls, n = obs.linear_system(loop), loop.n
    k = ls.A.shape[0]
    tau = np.hstack([-loop.kp * loop.M_bar, -loop.kd * loop.M_bar - ls.D[:, :n], -ls.C])
    A = np.zeros((2 * n + k, 2 * n + k))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n] = np.linalg.solve(loop.M, tau)
    A[2 * n :, n : 2 * n] = ls.B[:, :n]
    A[2 * n :, 2 * n :] = ls.A
    A[2 * n :] += ls.B[:, n:] @ tau
    return A


def siso_interconnection(
    q_filter: control.TransferFunction, m: float, m_bar: float, kp: float, kd: float
) -> control.StateSpace:
    """The SISO loop from ``tau_d`` to ``e = -q`` as a python-control interconnection, each
    block once: plant ``q'' = (tau + tau_d) / m``, ``q' = q'' / s``, ``q = q' / s``; observer
    ``d-hat = Q (m-bar q'' - tau)`` (the lumped disturbance through ``Q``, ``Q`` strictly
    proper: no algebraic loop); ``tau = -m-bar (kp q + kd q') - d-hat``."""
    s = control.tf("s")

    def static(gains: list[float], inputs: list[str], output: str) -> control.StateSpace:
        return control.ss([], [], [], [gains], inputs=inputs, outputs=output, name=f"{output}_law")

    blocks = [
        static([1 / m, 1 / m], ["tau", "tau_d"], "acc"),
        control.tf2ss(1 / s, inputs="acc", outputs="w", name="rate"),
        control.tf2ss(1 / s, inputs="w", outputs="q", name="angle"),
        static([m_bar, -1.0], ["acc", "tau"], "d"),
        control.tf2ss(q_filter, inputs="d", outputs="d_hat", name="filter"),
        static([-m_bar * kp, -m_bar * kd, -1.0], ["q", "w", "d_hat"], "tau"),
        static([-1.0], ["q"], "e"),
    ]
    return control.interconnect(blocks, inputs="tau_d", outputs="e")


# --------------------------------------------------------------------- nonlinear loops
@dataclass(frozen=True)
class PaperRun:
    """The paper scenario's arms, reference and disturbance as plain functions of time."""

    scenario: Scenario

    @property
    def actual(self):
        return self.scenario.arm("actual")

    @property
    def nominal(self):
        return self.scenario.arm("nominal")

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qd = self.scenario.reference
        return tuple(np.array([sig.derivative(t, j) for sig in qd], dtype=float) for j in range(3))

    def disturbance(self, t: float) -> np.ndarray:
        return np.array([sig.derivative(t, 0) for sig in self.scenario.disturbance], dtype=float)

    def outer(self, t: float, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        qd, dqd, ddqd = self.reference(t)
        kp, kd = self.scenario.kp, self.scenario.kd
        return ddqd + kp * (qd - q) + kd * (dqd - w)

    def initial(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.scenario.q0, dtype=float), np.array(self.scenario.dq0, dtype=float)


def run_error_form(run: PaperRun, obs: Observer, times: np.ndarray, **tol: float):
    """Integrate the closed loop the ErrorForm implies (its docstring's formulas, evaluated
    here); returns ``(q, d-hat, x_c)`` on ``times``."""
    sc = run.scenario
    n = sc.n
    ef: ErrorForm = obs.error_form(n, sc.kp, sc.kd)
    q0, w0 = run.initial()
    qd, dqd, _ = run.reference(0.0)
    xc0 = ef.I_q @ q0 + ef.I_dq @ w0
    y0 = np.concatenate([qd - q0, dqd - w0, ef.E @ xc0 + ef.F_r @ qd + ef.F_dr @ dqd])

    def torque(t: float, y: np.ndarray) -> tuple[np.ndarray, ...]:
        qd, dqd, ddqd = run.reference(t)
        q, w = qd - y[:n], dqd - y[n : 2 * n]
        v = ddqd + sc.kp * y[:n] + sc.kd * y[n : 2 * n]
        Mb = run.nominal.inertia(q)
        m = Mb @ (v + ef.P @ y) + (run.nominal.bias(q, w) if ef.uses_bias else 0.0)
        tau = m + ef.T @ y
        p = np.linalg.solve(Mb, ef.W @ y) if ef.W is not None else np.zeros(n)
        return q, w, tau, m, p, (qd, dqd, ddqd), Mb @ v + run.nominal.bias(q, w) - tau

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, w, tau, m, p, ref, _ = torque(t, y)
        acc = np.linalg.solve(
            run.actual.inertia(q), tau + run.disturbance(t) - run.actual.bias(q, w)
        )
        yc = ef.A @ y + ef.R @ np.concatenate(ref) + ef.G_acc @ acc + ef.G_p @ p + ef.G_m @ m
        return np.concatenate([y[n : 2 * n], ref[2] - acc, yc])

    sol = solve_ivp(rhs, (times[0], times[-1]), y0, method="LSODA", t_eval=times, **tol)
    assert sol.success, sol.message
    q, d_hat, xc = [], [], []
    for t, y in zip(sol.t, sol.y.T, strict=True):
        qt, _, _, _, _, (qd, dqd, _), dh = torque(t, y)
        q.append(qt)
        d_hat.append(dh)
        xc.append(np.linalg.solve(ef.E, y[2 * n :] - ef.F_r @ qd - ef.F_dr @ dqd))
    return np.array(q), np.array(d_hat), np.array(xc)


def run_physical(
    run: PaperRun,
    x0: np.ndarray,
    observer_rhs: Callable[..., np.ndarray],
    f_hat: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    times: np.ndarray,
    **tol: float,
):
    """Integrate ``(q, q', x)`` in physical coordinates: ``tau = M-bar (v - f-hat) + N-bar``,
    ``q'' = M^-1 (tau + tau_d - N)``, ``x' = observer_rhs(x, q, q', q'', u)`` with ``u =
    M-bar^-1 (tau - N-bar)``; ``f_hat(x, q, q')``. Returns ``(q, d-hat, x, q')`` on ``times``."""
    n = run.scenario.n
    q0, w0 = run.initial()

    def parts(t: float, z: np.ndarray) -> tuple[np.ndarray, ...]:
        q, w, x = z[:n], z[n : 2 * n], z[2 * n :]
        Mb, Nb = run.nominal.inertia(q), run.nominal.bias(q, w)
        fh = f_hat(x, q, w)
        tau = Mb @ (run.outer(t, q, w) - fh) + Nb
        return q, w, x, tau, np.linalg.solve(Mb, tau - Nb), Mb @ fh

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        q, w, x, tau, u, _ = parts(t, z)
        acc = np.linalg.solve(
            run.actual.inertia(q), tau + run.disturbance(t) - run.actual.bias(q, w)
        )
        return np.concatenate([w, acc, observer_rhs(x, q, w, acc, u)])

    z0 = np.concatenate([q0, w0, x0])
    sol = solve_ivp(rhs, (times[0], times[-1]), z0, method="LSODA", t_eval=times, **tol)
    assert sol.success, sol.message
    out = [parts(t, z) for t, z in zip(sol.t, sol.y.T, strict=True)]
    q, d_hat = (np.array([o[j] for o in out]) for j in (0, 5))
    return q, d_hat, sol.y[2 * n :].T, sol.y[n : 2 * n].T


# --------------------------------------------------------------------- digital
def interconnect(blocks: Sequence[DigitalBlock], n: int) -> np.ndarray:
    """``A_cl`` of discrete blocks joined by signal name (each signal one ``n``-vector made by
    exactly one block), algebraic loops solved: ``y = (I - D P)^-1 C x``."""
    names = [o for b in blocks for o in b.outputs]
    where = {name: i for i, name in enumerate(names)}
    nx = sum(b.A.shape[0] for b in blocks)
    nv = n * sum(len(b.inputs) for b in blocks)
    ny = n * len(names)
    A, B = np.zeros((nx, nx)), np.zeros((nx, nv))
    C, D, P = np.zeros((ny, nx)), np.zeros((ny, nv)), np.zeros((nv, ny))
    ix = iv = iy = 0
    for b in blocks:
        k, m, p = b.A.shape[0], n * len(b.inputs), n * len(b.outputs)
        A[ix : ix + k, ix : ix + k], B[ix : ix + k, iv : iv + m] = b.A, b.B
        C[iy : iy + p, ix : ix + k], D[iy : iy + p, iv : iv + m] = b.C, b.D
        for j, name in enumerate(b.inputs):
            P[iv + n * j : iv + n * (j + 1), n * where[name] : n * (where[name] + 1)] = np.eye(n)
        ix, iv, iy = ix + k, iv + m, iy + p
    Y = np.linalg.solve(np.eye(ny) - D @ P, C)
    return A + B @ P @ Y


def sampled_arm(loop: Loop, Ts: float) -> DigitalBlock:
    """``M q'' = u`` with ``u`` held over the sample (exact): outputs ``q`` and ``w_m``."""
    n = loop.n
    eye, m_inv = np.eye(n), np.linalg.inv(loop.M)
    A = np.block([[eye, Ts * eye], [np.zeros((n, n)), eye]])
    B = np.vstack([Ts * Ts / 2 * m_inv, Ts * m_inv])
    return DigitalBlock(A, B, np.eye(2 * n), np.zeros((2 * n, n)), ("tau",), ("q", "w_m"))


def sampled_data_run(run: PaperRun, law, Ts: float, t_final: float, substeps: int = 4):
    """The arm between samples by RK4 (``substeps`` per sample) under the held ``u`` of
    ``law(k, q_k, q'_k)``; returns ``q`` at the samples ``k Ts``."""
    n = run.scenario.n
    q, w = run.initial()
    h = Ts / substeps
    out = []

    def f(t: float, q: np.ndarray, w: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        acc = np.linalg.solve(run.actual.inertia(q), u + run.disturbance(t) - run.actual.bias(q, w))
        return w, acc

    for k in range(round(t_final / Ts) + 1):
        out.append(q.copy())
        _, u = law(k, q, w)
        t = k * Ts
        for j in range(substeps):
            tj = t + j * h
            k1 = f(tj, q, w, u)
            k2 = f(tj + h / 2, q + h / 2 * k1[0], w + h / 2 * k1[1], u)
            k3 = f(tj + h / 2, q + h / 2 * k2[0], w + h / 2 * k2[1], u)
            k4 = f(tj + h, q + h * k3[0], w + h * k3[1], u)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            w = w + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    assert len(out[0]) == n
    return np.array(out)


# --------------------------------------------------------------------- shared checks
def check_terms_against_linear_system(
    obs: Observer, loop: Loop, points: np.ndarray, rtol: float
) -> None:
    """Closing ``tau = tau_r - d-hat`` around ``d-hat = G_w q' + G_tau tau`` (the transfer
    matrix of linear_system) gives ``tau = (I + G_tau)^-1 (tau_r - G_w s q)``, which must be
    ``a^-1 (B tau_r - h2 s^2 q)`` of frequency_terms."""
    terms = obs.frequency_terms(loop, points)
    n = loop.n
    for i, s in enumerate(points):
        G = transfer_matrix(obs, loop, s)
        inv = np.linalg.inv(np.eye(n) + G[:, n:])
        a = terms["a"][i, 0, 0]
        assert_close(inv, terms["B"][i] / a, rtol)
        assert_close(inv @ G[:, :n] * s, terms["h2"][i] * s**2 / a, rtol)


def check_siso_loop(
    obs: Observer, q_filter: control.TransferFunction, joint: int, rtol: float, pole_rtol: float
) -> np.ndarray:
    """A SISO joint of the paper loop (``m = M_jj``, ``m-bar = M-bar_jj``): e / tau_d of
    frequency_terms and the eigenvalues of the loop closed around linear_system against
    :func:`siso_interconnection` with ``q_filter``; returns the poles."""
    full = paper_loop()
    pick = slice(joint, joint + 1)
    loop = Loop(full.M[pick, pick], full.M_bar[pick, pick], full.kp, full.kd)
    sys = siso_interconnection(q_filter, loop.M[0, 0], loop.M_bar[0, 0], loop.kp, loop.kd)
    points = np.array([0.5j, 2j, 5j, 40j, 900j])
    response = error_response_from_terms(obs, loop, points)[:, 0, 0]
    np.testing.assert_allclose(response, sys(points)[:], rtol=rtol)
    expected = np.sort_complex(control.poles(sys))
    actual = np.sort_complex(np.linalg.eigvals(closed_loop_from_linear_system(obs, loop)))
    np.testing.assert_allclose(actual, expected, rtol=pole_rtol)
    return actual


def digital_context(
    scenario: Scenario,
    Ts: float,
    t_final: float,
    method: str = "zoh",
    limits: tuple[float, ...] | None = None,
) -> DigitalContext:
    """What a digital law reads, for the scenario's nominal arm and reference."""
    times = np.arange(round(t_final / Ts) + 1) * Ts
    refs = np.array(
        [[[sig.derivative(t, j) for sig in scenario.reference] for j in range(3)] for t in times]
    )
    return DigitalContext(
        scenario.arm("nominal"),
        DISCRETIZATIONS[method],
        Ts,
        scenario.kp,
        scenario.kd,
        refs,
        saturation(limits),
        limits,
    )


def digital_errors(
    scenario: Scenario, obs: Observer, physical: tuple[Callable, Callable], t_final: float = 0.2
) -> dict[tuple[str, float], float]:
    """``max |q_digital - q_continuous|`` of the sampled-data loop (:func:`sampled_data_run`,
    one RK4 step per sample) for zoh at Ts = 2e-4 and 1e-4 and tustin at 1e-4, against the
    continuous physical loop (``physical = (observer_rhs, f_hat)``) on the 1e-4 grid."""
    run = PaperRun(scenario)
    q0, w0 = run.initial()
    times = np.arange(round(t_final / 1e-4) + 1) * 1e-4
    x0 = obs.rest_state(q0, w0).ravel()
    q_ref = run_physical(run, x0, *physical, times, rtol=1e-10, atol=1e-12)[0]
    errors = {}
    for method, Ts in (("zoh", 2e-4), ("zoh", 1e-4), ("tustin", 1e-4)):
        law = obs.digital_law(digital_context(scenario, Ts, t_final, method))
        q = sampled_data_run(run, law, Ts, t_final, substeps=1)
        errors[method, Ts] = float(np.max(np.abs(q - q_ref[:: round(Ts / 1e-4)])))
    return errors


def digital_poles(obs: Observer, method: str, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop eigenvalues of the sampled paper arm at ``q*`` with ``digital_blocks``, and
    with python-control's c2d (zoh / bilinear) of ``linear_system`` and the static law
    ``tau = -kp M-bar q - kd M-bar w_m - d_hat``, both sorted."""
    loop = paper_loop()
    n = loop.n
    ls = obs.linear_system(loop)
    kind = "zoh" if method == "zoh" else "bilinear"
    sysd = control.c2d(control.ss(ls.A, ls.B, ls.C, ls.D), Ts, kind)
    observer = DigitalBlock(sysd.A, sysd.B, sysd.C, sysd.D, ("w_m", "tau"), ("d_hat",))
    law = DigitalBlock.static(
        np.hstack([-loop.kp * loop.M_bar, -loop.kd * loop.M_bar, -np.eye(n)]),
        ("q", "w_m", "d_hat"),
        ("tau",),
    )
    z_ref = np.linalg.eigvals(interconnect([sampled_arm(loop, Ts), observer, law], n))
    blocks = obs.digital_blocks(loop, DISCRETIZATIONS[method], Ts)
    z = np.linalg.eigvals(interconnect([sampled_arm(loop, Ts), *blocks], n))
    return np.sort_complex(z), np.sort_complex(z_ref)


def simulate_against_physical(
    scenario: Scenario, name: str, physical: Callable[[Observer], tuple[Callable, Callable]]
):
    """``simulate(scenario, controller=name)`` over 1 s and the physical solve_ivp (rtol 1e-10)
    on its grid: ``(result, q, x, q')`` with ``q``, ``x``, ``q'`` sample-major."""
    sc = scenario.replace(t_final=1.0, samples=201)
    result = simulate(sc, controller=name)
    assert result.status == 0
    obs = sc.observer(name)
    run = PaperRun(sc)
    q0, w0 = run.initial()
    tol = {"rtol": 1e-10, "atol": 1e-12}
    q, _, x, w = run_physical(run, obs.rest_state(q0, w0).ravel(), *physical(obs), result.t, **tol)
    return result, q, x.reshape(len(result.t), sc.n, -1), w
