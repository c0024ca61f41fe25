"""imdob benchmarks: one function per section, ``main`` prints one table (or JSON).

Run ``python analysis/benchmark.py [--repeat 3] [--section NAME ...] [--slow] [--json]``.
Every timing is the median of ``--repeat`` runs in this process. Sections:

* ``simulation`` (issue 3) -- the proposed controller at sigma = 0.001 over 10 s: imdob
  (LSODA + fused right-hand side + analytic Jacobian) against the way a python-control user
  would run it (``control.nlsys`` around a plain NumPy right-hand side,
  ``input_output_response(..., solve_ivp_method="LSODA")``, finite-difference Jacobian) and
  plain ``scipy.integrate.solve_ivp`` (LSODA, Radau, BDF) on that right-hand side. All at the
  same tolerances; every run's rms(q1 - q-bar1) is checked against a reference with 100x
  tighter tolerances (within 0.5%).
* ``accuracy`` (issue 3) -- metrics at sigma = 0.001 with the tolerances tightened tenfold
  (3 significant digits), the q-bar run against the exact nominal error ``exp(Ae t) e(0)``,
  and the tolerance of the torque states (``torque_scale``).
* ``reproduction`` (issue 3) -- ``reproduce_paper`` plus the six PNG figures.
* ``profile`` (issue 3) -- where the time of one simulation goes (cProfile, per-call costs).

* ``lmi`` (issues 4, 12) -- condition (15) on the paper arm for nu = 7, 15, 21, on 512
  random pairs of a 7-joint arm (time, memory), cvxpy + Clarabel and SCS beside each when
  installed; the box set and the admissible-scale bisection.
* ``symbolic`` (issue 2) -- the exact pole certificate, numeric and fully symbolic (nu = 7).
* ``report`` (issue 6) -- the whole design report for the paper scenario.
* ``campaign`` (issue 13) -- 200 paper-arm cases on 1 and 2 local Dask worker processes:
  throughput, overhead per case, worker memory (needs the ``campaign`` extra).
* ``export`` (issue 21) -- the exported C step of the proposed controller for the 7-joint
  Panda template (``imdob export --robot panda``) per call, compiled with ``cc -O2``
  (target < 20 us), beside the Python step the simulation runs (needs a C compiler and the
  ``robots`` extra).

Further sections are ``section_*(options) -> list[Row]`` functions registered in
``SECTIONS``.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import cProfile
import io
import json
import pstats
import statistics
import sys
import tempfile
import time
import timeit
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from imdob.campaign import execute, runner
from imdob.campaign.spec import load_campaign
from imdob.campaign.store import inspect_folder
from imdob.controllers import ComputedTorque
from imdob.exact.certificate import certify_poles
from imdob.observer.fast_matrix import A_psi
from imdob.report.build import build_report
from imdob.robust.analysis import robust_analysis
from imdob.robust.lyapunov import common_lyapunov
from imdob.robust.scale import admissible_scale
from imdob.robust.sets import configuration_set
from imdob.scenario.model import Scenario, load_scenario, signals_at
from imdob.simulation.closed_loop import FusedClosedLoop
from imdob.simulation.reproduction import reproduce_paper
from imdob.simulation.simulate import TORQUE_SCALE, simulate

RTOL, ATOL = 1e-8, 1e-10  # the paper scenario's tolerances
SIGMA = 0.001


@dataclass(frozen=True)
class Options:
    """What every section receives: runs per timing and whether to include slow runs."""

    repeat: int = 3
    slow: bool = False


@dataclass(frozen=True)
class Row:
    """One line of the benchmark table."""

    section: str
    case: str
    seconds: float | None  # median wall time
    value: str  # what was measured besides time
    ok: bool | None = None  # a target met (None: informational)


def median_time(call: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Median wall time of ``repeat`` calls and the last result."""
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


# ------------------------------------------------------------------------- simulation
def plain_rhs(s: Scenario) -> tuple[Callable, np.ndarray]:
    """The proposed loop of ``s`` as a user writes it from the paper (Fig. 1, eq. (11)), in
    ``x = (q, q', zeta, eta)`` for any ``n``: ``tau = tau_r - d-hat``, ``d-hat = -(mu/sigma)
    (zeta - q') + N-bar - C eta``, ``zeta' = -(mu/sigma) M-bar^-1 (zeta - q')``, ``eta^i' =
    A eta^i + B tau^i``. Returns ``f`` and ``x(0)`` (``zeta(0) = q'(0)``, ``eta(0) = 0``)."""
    plant, model, n = s.arm("actual"), s.arm("nominal"), s.n
    observer = s.internal_model_observer()
    F, G, C = observer.internal_model.scaled_matrices()
    A, B, g = F / observer.sigma, G[:, 0] / observer.sigma, observer.mu / observer.sigma

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, dq, zeta, eta = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :].reshape(n, -1)
        qd, dqd, ddqd = (signals_at(s.reference, t, k) for k in range(3))
        bias = model.bias(q, dq)
        tau_r = model.inertia(q) @ (ddqd + s.kp * (qd - q) + s.kd * (dqd - dq)) + bias
        tau = tau_r - (-g * (zeta - dq) + bias - eta @ C[0])
        f = tau + signals_at(s.disturbance, t) - plant.bias(q, dq)
        ddq = np.linalg.solve(plant.inertia(q), f)
        dzeta = -g * np.linalg.solve(model.inertia(q), zeta - dq)
        return np.concatenate([dq, ddq, dzeta, (eta @ A.T + np.outer(tau, B)).ravel()])

    x0 = np.concatenate([s.q0, s.dq0, s.dq0, np.zeros(n * A.shape[0])])
    return rhs, x0


def plain_problem(scenario: Scenario, sigma: float) -> tuple[Callable, np.ndarray, np.ndarray]:
    """The proposed loop as a python-control user writes it: ``x = (q, q', zeta, eta)``.

    Returns the plain NumPy right-hand side, ``x(0)`` and the same absolute-tolerance vector
    imdob uses (``atol`` on angles and rates, ``atol * 10 / sigma`` on ``eta``).
    """
    s = scenario.replace_observer("proposed", sigma=sigma)
    rhs, x0 = plain_rhs(s)
    atol = np.full(x0.size, ATOL)
    atol[6:] = ATOL * TORQUE_SCALE / sigma
    return rhs, x0, atol


def section_simulation(options: Options) -> list[Row]:
    """imdob vs python-control vs plain solve_ivp for the proposed loop at sigma = 0.001."""
    import control

    scenario = load_scenario()
    t = scenario.time_grid
    ref_nominal = simulate(scenario, "nominal", rtol=RTOL / 100, atol=ATOL / 100)
    ref = simulate(scenario, "proposed", sigma=SIGMA, rtol=RTOL / 100, atol=ATOL / 100)
    target = _rms(ref.q[0] - ref_nominal.q[0])
    rows = [Row("simulation", "reference (tolerances / 100)", None, f"rms(q1-qbar1) {target:.6g}")]

    def check(q1: np.ndarray) -> tuple[bool, str]:
        rel = _rms(q1 - ref_nominal.q[0]) / target - 1
        return abs(rel) <= 5e-3, f"rms rel. dev. {rel:+.1e}"

    ours, res = median_time(lambda: simulate(scenario, "proposed", sigma=SIGMA), options.repeat)
    ok, dev = check(res.q[0])
    s = res.solver
    rows.append(
        Row(
            "simulation",
            "imdob simulate (LSODA, fused f, analytic J)",
            ours,
            f"{dev}; {s.nsteps} steps, {s.nfev} f, {s.njev} J; target <= 0.7 s",
            ok and ours <= 0.7,
        )
    )
    for method in ("Radau", "BDF"):
        sec, res = median_time(
            lambda m=method: simulate(scenario, "proposed", sigma=SIGMA, method=m), options.repeat
        )
        ok, dev = check(res.q[0])
        rows.append(
            Row(
                "simulation",
                f"imdob simulate method={method}",
                sec,
                f"{dev}; {res.solver.nfev} f",
                ok,
            )
        )

    sec, res = median_time(
        lambda: simulate(scenario, "proposed", sigma=SIGMA, torque_scale=1.0), options.repeat
    )
    ok, dev = check(res.q[0])
    rows.append(
        Row(
            "simulation",
            "imdob simulate, uniform atol 1e-10 (torque_scale=1)",
            sec,
            f"{dev}; {res.solver.nsteps} steps; the literal pair, for comparison",
        )
    )

    rhs, x0, atol = plain_problem(scenario, SIGMA)
    system = control.nlsys(
        lambda t_, x, u, params: rhs(t_, x), None, inputs=0, outputs=x0.size, states=x0.size
    )

    def python_control() -> Any:
        return control.input_output_response(
            system,
            T=t,
            U=0,
            X0=x0,
            solve_ivp_method="LSODA",
            solve_ivp_kwargs={"rtol": RTOL, "atol": atol},
        )

    sec, res = median_time(python_control, options.repeat)
    ok, dev = check(res.states[0])
    rows.append(
        Row(
            "simulation",
            "python-control nlsys + input_output_response LSODA",
            sec,
            f"{dev}; imdob is {sec / ours:.1f}x faster (target >= 10x)",
            ok and sec / ours >= 10,
        )
    )
    if options.slow:
        sec, res = median_time(
            lambda: control.input_output_response(
                system,
                T=t,
                U=0,
                X0=x0,
                solve_ivp_method="LSODA",
                solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
            ),
            1,
        )
        ok, dev = check(res.states[0])
        rows.append(
            Row(
                "simulation",
                "python-control LSODA, uniform atol 1e-10 (1 run)",
                sec,
                f"{dev}; {sec / ours:.0f}x imdob",
                ok,
            )
        )
    for method in ("LSODA", "Radau", "BDF"):
        sec, sol = median_time(
            lambda m=method: solve_ivp(
                rhs, (0.0, t[-1]), x0, method=m, t_eval=t, rtol=RTOL, atol=atol
            ),
            options.repeat,
        )
        ok, dev = check(sol.y[0])
        rows.append(
            Row(
                "simulation",
                f"solve_ivp {method} on the plain f (FD Jacobian)",
                sec,
                f"{dev}; {sol.nfev} f, {sol.njev} J; {sec / ours:.1f}x imdob",
                ok,
            )
        )
    per_call = min(timeit.repeat(lambda: rhs(0.5, x0), number=2000, repeat=3)) / 2000
    rows.append(Row("simulation", "plain NumPy f, one call", None, f"{1e6 * per_call:.1f} us"))
    return rows


# ------------------------------------------------------------------------- accuracy
def _digits_agree(a: float, b: float, digits: int = 3) -> bool:
    """``a`` equals ``b`` to half a unit in the ``digits``-th significant digit of ``b``."""
    unit = 10.0 ** (np.floor(np.log10(abs(b))) - (digits - 1))
    return abs(a - b) <= 0.5 * unit


def exact_nominal_angles(scenario: Scenario) -> np.ndarray:
    """``q-bar = qd - e`` with ``e = exp(Ae t) e(0)``: computed torque on the exact model."""
    t = scenario.time_grid
    e0 = np.concatenate(
        [
            signals_at(scenario.reference, 0.0) - scenario.q0,
            signals_at(scenario.reference, 0.0, 1) - scenario.dq0,
        ]
    )
    e = ComputedTorque.from_scenario(scenario).nominal_error(t, e0)
    return signals_at(scenario.reference, t) - e[:2]


def section_accuracy(options: Options) -> list[Row]:
    """3-digit stability at sigma = 0.001, exact q-bar check, torque-state tolerance study."""
    scenario = load_scenario()
    rows: list[Row] = []
    qbar = exact_nominal_angles(scenario)
    for factor in (1.0, 0.1):
        nominal = simulate(scenario, "nominal", rtol=RTOL * factor, atol=ATOL * factor)
        err = float(np.max(np.abs(nominal.q - qbar)))
        rows.append(
            Row(
                "accuracy",
                f"q-bar run vs exp(Ae t) e(0), tolerances x{factor:g}",
                nominal.solver.wall_seconds,
                f"max |q - q_exact| = {err:.1e} rad",
            )
        )
    for pair in ((RTOL, ATOL), (RTOL / 10, ATOL / 10)):
        base = [simulate(scenario, c, rtol=pair[0], atol=pair[1]) for c in ("nominal", "proposed")]
        tight = [
            simulate(scenario, c, rtol=pair[0] / 10, atol=pair[1] / 10)
            for c in ("nominal", "proposed")
        ]
        m0 = base[1].metrics(base[0]).to_dict()
        m1 = tight[1].metrics(tight[0]).to_dict()
        for key in ("rms_error", "ss_max_error", "rms_diff_nominal"):
            for j in range(2):
                a, b = m0[key][j], m1[key][j]
                rows.append(
                    Row(
                        "accuracy",
                        f"sigma=0.001 rtol {pair[0]:g}: {key}[{j}] vs tolerances/10",
                        None,
                        f"{a:.5g} vs {b:.5g} (rel {a / b - 1:+.1e})",
                        _digits_agree(a, b),
                    )
                )
    for sigma in (0.1, 0.01, 0.001):
        ref = simulate(scenario, "proposed", sigma=sigma, rtol=RTOL / 1000, atol=ATOL / 1000)
        for scale in (None, 1e2 / sigma, 1.0):
            sec, r = median_time(
                lambda s=sigma, k=scale: simulate(scenario, "proposed", sigma=s, torque_scale=k),
                options.repeat,
            )
            name = "default 10/sigma" if scale is None else f"{scale:g}"
            rows.append(
                Row(
                    "accuracy",
                    f"sigma={sigma:g} torque_scale {name}",
                    sec,
                    f"{r.solver.nsteps} steps; max |q - q_ref| = "
                    f"{np.max(np.abs(r.q - ref.q)):.1e} rad",
                )
            )
    return rows


# ------------------------------------------------------------------------- reproduction
def section_reproduction(options: Options) -> list[Row]:
    """All runs of Section V and Figs. 2-7 as PNG; target <= 10 s."""

    def run() -> Any:
        rep = reproduce_paper()
        with tempfile.TemporaryDirectory() as tmp:
            rep.write_figures(tmp)
        return rep

    sec, rep = median_time(run, options.repeat)
    return [
        Row(
            "reproduction",
            "reproduce_paper + 6 PNG figures",
            sec,
            f"simulations {rep.wall_seconds:.2f} s; target <= 10 s",
            sec <= 10,
        )
    ]


# ------------------------------------------------------------------------- profile
def section_profile(options: Options) -> list[Row]:
    """cProfile of ``simulate(imdob, sigma=0.001)`` and per-call costs without the profiler."""
    scenario = load_scenario()
    result = simulate(scenario, "proposed")
    profiler = cProfile.Profile()
    profiler.enable()
    simulate(scenario, "proposed")
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in stats.values())
    rows = []
    for (_, _, name), (_, ncalls, _, cumtime, _) in sorted(stats.items(), key=lambda kv: -kv[1][3]):
        if name in ("rhs", "jacobian", "odeint", "from_error_coordinates", "_proposed_rates"):
            rows.append(
                Row(
                    "profile",
                    f"cProfile {name}",
                    cumtime,
                    f"{ncalls} calls, {1e6 * cumtime / ncalls:.1f} us/call under the profiler "
                    f"({100 * cumtime / total:.0f}% of {total:.3f} s)",
                )
            )
    loop = FusedClosedLoop(
        scenario.arm("actual"),
        scenario.observer("proposed"),
        scenario.arm("nominal"),
        scenario.kp,
        scenario.kd,
        scenario.reference,
        scenario.disturbance,
    )
    y = loop.initial_state(np.array(scenario.q0), np.array(scenario.dq0)) + 1e-3
    for name, call in (("rhs", loop.rhs), ("jacobian", loop.jacobian)):
        per_call = min(timeit.repeat(lambda c=call: c(0.5, y), number=2000, repeat=5)) / 2000
        rows.append(Row("profile", f"fused {name}, one call", None, f"{1e6 * per_call:.1f} us"))
    s = result.solver
    rows.append(
        Row(
            "profile",
            "one simulate(imdob, sigma=0.001)",
            s.wall_seconds,
            f"{s.nsteps} steps, {s.nfev} f, {s.njev} J, {s.nlu} LU",
        )
    )
    return rows


# ------------------------------------------------------------------------- lmi (issues 4, 12)
#: Caps of each peer solve (cvxpy with Clarabel or SCS, one run each, in its own process):
#: wall seconds and address space (Clarabel asked for 12 GB at nu = 15 and 29 GB at nu = 21).
LMI_PEER_SECONDS, LMI_PEER_BYTES = 60.0, 4 * 2**30
#: The seven-joint case of issue 12: random pairs (seed 0, inertia error 20 %), verification
#: on independent pairs (seed 1).
LMI_JOINT_PAIRS, LMI_JOINT_CHECK = 512, 2048


def _lmi_frequencies(top: int) -> Scenario:
    """The paper arm with frequencies 0, 1, ..., top (nu = 2 top + 1), every alpha root at -1."""
    nu = 2 * top + 1
    return load_scenario().replace_observer(
        "proposed",
        frequencies=tuple(float(w) for w in range(top + 1)),
        alpha_poles=(-1.0 + 0j,) * nu,
    )


def _lmi_child(queue: Any, task: Callable[..., dict[str, Any]], args: tuple, memory: int | None):
    """Run ``task(*args)`` in a child process (address space capped at ``memory`` bytes)."""
    import resource

    if memory is not None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    try:
        out = task(*args)
    except MemoryError:
        out = {"answer": f"fails: needs more than {memory / 2**30:g} GiB"}
    out["max_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    queue.put(out)


def _lmi_isolated(task: Callable[..., dict[str, Any]], args: tuple, seconds: float,
                  memory: int | None = None) -> dict[str, Any]:  # fmt: skip
    """``task(*args)`` in a fresh process: its answer, or why there is none (time, crash)."""
    import multiprocessing
    import queue as queues

    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    child = context.Process(target=_lmi_child, args=(results, task, args, memory))
    child.start()
    try:
        return results.get(timeout=seconds)
    except queues.Empty:
        if child.is_alive():
            return {"answer": f"no answer within {seconds:g} s"}
        cap = "" if memory is None else f" under the {memory / 2**30:g} GiB memory cap"
        return {"answer": f"fails: the process died{cap} (exit code {child.exitcode})"}
    finally:
        child.kill()
        child.join()


def _lmi_peer(A: np.ndarray, solver: str, seconds: float) -> dict[str, Any]:
    """cvxpy + ``solver`` on max t: -(P A_k + A_k^T P) >= t I, P >= 0, tr P = N (as written by
    a user, in the original coordinates); its P is then checked with imdob's lmi_margins."""
    import cvxpy as cp

    from imdob.robust.lyapunov import lmi_margins

    K, N = A.shape[:2]
    P, t = cp.Variable((N, N), symmetric=True), cp.Variable()
    constraints = [P >> 0, cp.trace(P) == N]
    for k in range(K):
        X = P @ A[k]
        constraints.append(-(X + X.T) - t * np.eye(N) >> 0)
    problem = cp.Problem(cp.Maximize(t), constraints)
    limit = {"time_limit": seconds} if solver == "CLARABEL" else {"time_limit_secs": seconds}
    start = time.perf_counter()
    try:
        problem.solve(solver=solver, **limit)
        answer = f"{problem.status}, t = {t.value:.3g}" if t.value is not None else problem.status
    except cp.error.SolverError:
        answer = "fails (solver error)"
    seconds = time.perf_counter() - start
    if P.value is not None:
        held = int(np.count_nonzero(lmi_margins(P.value, A) > 0))
        answer += f"; its P satisfies the LMI on {held} of {K} samples"
    return {"answer": answer, "seconds": seconds}


def _lmi_peer_rows(case: str, A: np.ndarray) -> list[Row]:
    """One row per peer (or one saying cvxpy is absent)."""
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        return [Row("lmi", f"{case}: peers", None, "cvxpy not installed: no peer run")]
    rows = []
    for solver in ("CLARABEL", "SCS"):
        out = _lmi_isolated(_lmi_peer, (A, solver, LMI_PEER_SECONDS), LMI_PEER_SECONDS + 60,
                            LMI_PEER_BYTES)  # fmt: skip
        rows.append(
            Row("lmi", f"{case}: cvxpy + {solver} (1 run)", out.get("seconds"), out["answer"])
        )
    return rows


def _lmi_joints() -> dict[str, Any]:
    """The seven-joint search (run in its own process: time, answer, peak memory)."""
    from imdob.robust.lyapunov import lmi_margins
    from imdob.robust.sets import random_arm_set

    scenario = load_scenario()
    observer = scenario.internal_model_observer()
    alpha, mu = observer.internal_model.alpha, observer.mu
    u = random_arm_set(LMI_JOINT_PAIRS, seed=0, mismatch=0.2)
    A = A_psi(u.M, u.M_bar, alpha, mu)
    start = time.perf_counter()
    res = common_lyapunov(A)
    seconds = time.perf_counter() - start
    held = None
    if res.found:
        other = random_arm_set(LMI_JOINT_CHECK, seed=1, mismatch=0.2)
        held = int(np.count_nonzero(lmi_margins(res.P, A_psi(other.M, other.M_bar, alpha, mu)) > 0))
    return {"seconds": seconds, "status": res.status, "proof": res.proof, "held": held,
            "iterations": res.iterations, "rounds": res.rounds, "active": len(res.active),
            "answer": res.status}  # fmt: skip


def section_lmi(options: Options) -> list[Row]:
    """Condition (15) at scale: nu = 7, 15, 21 on the paper arm, 7 joints, peers beside each.

    Targets (issue 12): nu = 7 under 0.2 s; nu = 15 and 21 (frequencies 0..7 and 0..10,
    alpha roots at -1: every A_psi Hurwitz) conclusive under 10 s; 7 joints (random SPD pairs
    with a Panda-like spread, 512 pairs) conclusive under 60 s and 4 GiB. imdob's timings
    are medians of ``--repeat`` runs (the 7-joint runs each in a fresh process, which also
    gives the peak memory); the peers run once each, capped at LMI_PEER_SECONDS and
    LMI_PEER_BYTES.
    """
    rows: list[Row] = []
    for top, target in ((3, 0.2), (7, 10.0), (10, 10.0)):
        scenario = _lmi_frequencies(top)
        nu = 2 * top + 1
        sec, res = median_time(
            lambda s=scenario: robust_analysis(s, "configuration", 72, scale=False),
            options.repeat,
        )
        verified = res.verification is not None and res.verification.holds
        conclusive = res.search.status != "inconclusive"
        rows.append(
            Row(
                "lmi",
                f"nu = {nu} (P {2 * (nu + 1)} x {2 * (nu + 1)}), 72 configuration pairs",
                sec,
                f"{res.search.status} ({res.search.proof}), verified on {res.dense.n_samples} "
                f"denser pairs {verified}; max Re eig {res.hurwitz.value:.3g}; "
                f"{res.search.iterations} iterations; target < {target:g} s",
                sec < target and conclusive and (verified or not res.feasible),
            )
        )
        u = configuration_set(scenario, 72)
        observer = scenario.internal_model_observer()
        rows += _lmi_peer_rows(
            f"nu = {nu}", A_psi(u.M, u.M_bar, observer.internal_model.alpha, observer.mu)
        )
    runs = [_lmi_isolated(_lmi_joints, (), 600.0) for _ in range(options.repeat)]
    done = [r for r in runs if "seconds" in r]
    if done:
        sec = statistics.median(r["seconds"] for r in done)
        memory = max(r["max_rss_bytes"] for r in done)
        last = done[-1]
        held = ""
        if last["held"] is not None:
            held = f"; its P holds on {last['held']} of {LMI_JOINT_CHECK} independent pairs"
        rows.append(
            Row(
                "lmi",
                f"7 joints, nu = 7 (P 56 x 56), {LMI_JOINT_PAIRS} random pairs",
                sec,
                f"{last['status']} ({last['proof']}), {last['rounds']} rounds, "
                f"{last['iterations']} iterations, {last['active']} active pairs{held}; peak "
                f"memory {memory / 2**30:.2f} GiB; target < 60 s, < 4 GiB",
                sec < 60 and memory < 4 * 2**30 and last["status"] != "inconclusive",
            )
        )
    else:
        rows.append(Row("lmi", "7 joints", None, runs[0]["answer"], False))
    from imdob.robust.sets import random_arm_set

    u = random_arm_set(LMI_JOINT_PAIRS, seed=0, mismatch=0.2)
    scenario = load_scenario()
    observer = scenario.internal_model_observer()
    rows += _lmi_peer_rows(
        "7 joints", A_psi(u.M, u.M_bar, observer.internal_model.alpha, observer.mu)
    )
    sec, res = median_time(lambda: robust_analysis(scenario, "box", scale=False), options.repeat)
    rows.append(
        Row("lmi", "box set: scan + search", sec,
            f"{res.uncertainty.n_samples} pairs, {res.search.status} ({res.search.proof})")
    )  # fmt: skip
    sec, scale = median_time(lambda: admissible_scale(scenario, "configuration", 72), 1)
    rows.append(Row("lmi", "admissible-scale bisection, nu = 7 (1 run)", sec, scale.summary()))
    return rows


# ------------------------------------------------------------------------- symbolic (issue 2)
def section_symbolic(options: Options) -> list[Row]:
    """The exact pole certificate: paper numbers, and alpha, sigma symbolic at nu = 7."""
    rows = []
    for case, kwargs in (
        ("paper certificate (numeric, exact)", {"sigma": 0.001}),
        ("alpha_1..alpha_7 and sigma symbolic", {"symbolic": True}),
    ):
        sec, cert = median_time(lambda k=kwargs: certify_poles([0, 2, 3, 5], **k), options.repeat)
        target = case.startswith("alpha")
        rows.append(
            Row(
                "symbolic",
                case,
                sec,
                f"verified {cert.verified}" + ("; target < 2 s" if target else ""),
                (sec < 2 and cert.verified) if target else None,
            )
        )
    return rows


# ------------------------------------------------------------------------- report (issue 6)
def section_report(options: Options) -> list[Row]:
    """The whole design report for the paper scenario; target < 60 s (30 s aim)."""

    def run() -> Any:
        with tempfile.TemporaryDirectory() as tmp:
            return build_report(load_scenario(), f"{tmp}/paper")

    sec, result = median_time(run, options.repeat)
    stages = ", ".join(f"{k} {v:.2f}" for k, v in result.stage_seconds.items())
    rows = [Row("report", "imdob report (paper scenario)", sec, f"stages [s]: {stages}", sec < 60)]
    from imdob.loop.analysis import loop_analysis

    scenario = load_scenario()
    sec, analysis = median_time(lambda: loop_analysis(scenario), options.repeat)

    def save_figures() -> None:
        for fig in analysis.plot().values():
            fig.savefig(io.BytesIO(), format="png", dpi=120)  # as imdob loop --out

    saved, _ = median_time(save_figures, options.repeat)
    rows.append(
        Row(
            "report",
            "imdob loop --out: the analysis, then drawing and saving its figures",
            sec,
            f"figures {saved:.2f} s ({saved / sec:.1f} x the analysis)",
        )
    )
    rows.append(_blas_threads_row())
    return rows


#: Three processes at once on this 2-core machine, as the test suite's workers and a helper.
_EXPM_SCRIPT = """
import time, numpy as np
from imdob.controllers import ComputedTorque
from imdob.scenario.model import load_scenario
ct = ComputedTorque.from_scenario(load_scenario())
t = np.linspace(0.0, 10.0, 10001)
start = time.perf_counter()
ct.nominal_error(t, np.ones(4))
print(time.perf_counter() - start)
"""


def _blas_threads_row() -> Row:
    """The batched ``expm`` of a nominal-run test in three concurrent processes, with
    OpenBLAS's default threads and with one thread each (what tests/conftest.py sets)."""
    import os
    import subprocess

    medians = {}
    for threads in (None, "1"):
        env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
        if threads is not None:
            env["OPENBLAS_NUM_THREADS"] = threads
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _EXPM_SCRIPT], env=env, stdout=subprocess.PIPE, text=True
            )
            for _ in range(3)
        ]
        medians[threads] = statistics.median(float(p.communicate()[0]) for p in procs)
    return Row(
        "report",
        "batched expm (10001 4x4) in 3 concurrent processes, one BLAS thread each",
        medians["1"],
        f"default BLAS threads {medians[None]:.2f} s ({medians[None] / medians['1']:.1f} x)",
    )


# ------------------------------------------------------------------------- campaign (issue 13)
#: 200 Monte Carlo cases of the paper arm at sigma = 0.01 (+-10 % masses, 10 s each).
CAMPAIGN_CASES = 200
CAMPAIGN_TOML = """
name = "benchmark"
seed = 13
samples = {samples}
outputs = ["simulation"]
[grid]
sigma = [0.01]
[random]
"plant.actual.m?" = {{ distribution = "uniform", low = 0.9, high = 1.1, relative = true }}
"""


def section_campaign(options: Options) -> list[Row]:
    """Campaign throughput on 1 and 2 local worker processes, overhead per case, worker memory.

    Each Dask run is timed from the first task to the last row (the cluster is started, and
    every worker has imported the analyses, before); overhead per case is the workers' time not
    spent inside cases, per case, against the mean case time. Memory is the resident set of
    each worker, sampled about once a second during the runs. Alongside, the same cases run in
    plain processes without Dask (half each on 2): what this machine gives at best when both
    cores work, since a case costs more CPU time with the other core busy. ``--slow`` adds a
    run of ten times as many cases for the memory check.
    """
    if execute.distributed is None:
        return [Row("campaign", "dask not installed", None, "pip install 'imdob[campaign]'")]
    rows: list[Row] = []
    dask_rate: dict[int, float] = {}
    plain_rate: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/campaign.toml"
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(CAMPAIGN_TOML.format(samples=CAMPAIGN_CASES))
        campaign = load_campaign(path)
    for workers in (1, 2):
        with execute.connect(workers=workers) as cluster:
            runs, memory, share, plain = _campaign_runs(cluster, campaign, options.repeat)
            if options.slow and workers == 2:
                many = replace(campaign, samples=10 * CAMPAIGN_CASES)
                _, memory, _, _ = _campaign_runs(cluster, many, 1)
        seconds = statistics.median(r.seconds for r in runs)
        dask_rate[workers] = CAMPAIGN_CASES / seconds
        plain_rate[workers] = CAMPAIGN_CASES / statistics.median(plain)
        case = statistics.median(r.case_seconds / r.ran for r in runs)
        overhead = statistics.median((r.seconds * workers - r.case_seconds) / r.ran for r in runs)
        rows.append(
            Row(
                "campaign",
                f"{CAMPAIGN_CASES} paper-arm cases, sigma = 0.01, {workers} worker(s)",
                seconds,
                f"{dask_rate[workers]:.1f} cases/s (plain processes {plain_rate[workers]:.1f}); "
                f"case {case * 1e3:.1f} ms, overhead {overhead * 1e3:.2f} ms/case "
                f"({overhead / case:.1%}; target < 5%); {runs[-1].tasks} tasks; workers had a "
                f"core {share:.0%} of the time",
                overhead / case < 0.05,
            )
        )
        growth = max(last - first for first, last in memory.values())
        rows.append(
            Row(
                "campaign",
                f"worker memory, {workers} worker(s)",
                None,
                "resident MB first -> last sample: "
                + ", ".join(f"{a / 2**20:.0f} -> {b / 2**20:.0f}" for a, b in memory.values())
                + "; target: growth < 20 MB",
                growth < 20 * 2**20,
            )
        )
    ceiling = plain_rate[2] / plain_rate[1]
    speedup = dask_rate[2] / dask_rate[1]
    rows += [
        Row(
            "campaign",
            "plain processes, no Dask: 2 / 1",
            None,
            f"{ceiling:.2f}x (what this machine gives two processes at the time)",
        ),
        Row(
            "campaign",
            "throughput 2 workers / 1 worker",
            None,
            f"{speedup:.2f}x (target >= 1.8x on 2 cores; {speedup / ceiling:.0%} of the plain "
            "processes' ratio)",
            speedup >= 1.8,
        ),
    ]
    return rows


def _campaign_runs(
    cluster: Any, campaign: Any, repeat: int
) -> tuple[list[Any], dict[str, tuple[int, int]], float, list[float]]:
    """``repeat`` runs of ``campaign`` on ``cluster``, each followed by the same cases in plain
    processes (as many as the cluster's workers, an equal share each).

    Returns the runs, ``{worker: (first, last) resident bytes}``, the median share of the
    run's wall time the workers got a core for (below 1 when other processes compete) and the
    plain processes' wall times.
    """
    samples: dict[str, list[int]] = {}
    last = [0.0]

    def sample(progress: Any) -> None:
        if time.perf_counter() - last[0] >= 1.0 or progress.done == progress.total:
            last[0] = time.perf_counter()
            for worker, (rss, _) in cluster.client.run(_worker_usage).items():
                samples.setdefault(worker, []).append(rss)

    runs, shares, plain = [], [], []
    workers = cluster.workers
    with concurrent.futures.ProcessPoolExecutor(workers) as pool:
        list(pool.map(_warm_up, [campaign] * workers))
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                state = inspect_folder(
                    f"{tmp}/out", campaign.fingerprint, runner.columns(campaign), resume=False
                )
                before = cluster.client.run(_worker_usage)
                runs.append(execute.run_campaign(campaign, state, cluster, progress=sample))
                after = cluster.client.run(_worker_usage)
            cpu = sum(after[w][1] - before[w][1] for w in after if w in before)
            shares.append(cpu / (runs[-1].seconds * len(after)))
            start = time.perf_counter()
            parts = np.array_split(np.arange(campaign.cases), workers)
            list(pool.map(runner.run_batch, [campaign] * workers, [c.tolist() for c in parts]))
            plain.append(time.perf_counter() - start)
    return runs, {w: (v[0], v[-1]) for w, v in samples.items()}, statistics.median(shares), plain


def _warm_up(campaign: Any) -> None:
    """Import the analyses and run one case, then wait, so every pool process gets one."""
    runner.run_case(campaign, 0)
    time.sleep(1.0)


def _worker_usage() -> tuple[int, float]:
    """Resident bytes and CPU seconds (user + system) of this process (run on each worker)."""
    import psutil

    process = psutil.Process()
    times = process.cpu_times()
    return process.memory_info().rss, times.user + times.system


# ------------------------------------------------------------------------- digital (issue 11)
def section_digital(options: Options) -> list[Row]:
    """Sampled-data runs of the paper's arm (1 kHz < 0.5 s, 20 kHz < 5 s), their integration
    accuracy, the generic path on the paper's arm and on the UR5, and the linear digital
    analysis."""
    from imdob.digital.analysis import digital_analysis
    from imdob.digital.linear import sample_period_limit, sigma_min, with_sigma
    from imdob.digital.simulate import plant_integration_error, simulate_digital
    from imdob.loop.linear import LinearLoop
    from imdob.observer import ChenObserver, InternalModelObserver
    from imdob.observer.filter import InternalModel
    from imdob.report.sections.digital import digital_section
    from imdob.scenario.digital import DigitalSettings
    from imdob.scenario.model import robot_scenario

    scenario = load_scenario()
    rows: list[Row] = []
    for rate, sigma, target, check in ((1e3, 0.3, 0.5, 16), (2e4, 0.01, 5.0, 8)):
        settings = DigitalSettings(sample_period=1 / rate)
        for controller in ("proposed", "chen", "dob", "eso", "ct"):
            kwargs = {
                "proposed": {"sigma": sigma},
                "chen": {"chen_c": scenario.observer("proposed").mu / sigma},
            }.get(controller, {})
            sec, run = median_time(
                lambda c=controller, k=kwargs, s=settings: simulate_digital(scenario, s, c, **k),
                options.repeat if controller == "proposed" else 1,
            )
            horizon = 10.0 if rate == 1e3 else 1.0
            fine = simulate_digital(
                scenario, settings, controller, substeps=check, t_final=horizon, **kwargs
            )
            steps = run.t.size if rate == 1e3 else fine.t.size
            dev = float(np.max(np.abs(run.q[:, :steps] - fine.q)))
            error = "-" if run.metrics() is None else f"{max(run.metrics().ss_max_error):.3g}"
            label = ", ".join(f"{k} {v:g}" for k, v in kwargs.items()) or controller
            rows.append(
                Row(
                    "digital",
                    f"sampled-data {controller} {rate / 1e3:g} kHz 10 s ({run.t.size} samples)",
                    sec,
                    f"{label}: {run.summary}, ss error {error} rad; "
                    f"|q - q({check} RK4 steps/sample)| <= {dev:.1e} rad over {horizon:g} s"
                    + (f"; target < {target:g} s" if controller == "proposed" else ""),
                    (sec < target and run.success) if controller == "proposed" else None,
                )
            )
    for controller, kwargs in (("proposed", {"sigma": 0.3}), ("dob", {}), ("eso", {})):
        fast_sec, fast = median_time(
            lambda c=controller, k=kwargs: simulate_digital(scenario, DigitalSettings(), c, **k),
            options.repeat,
        )
        sec, generic = median_time(
            lambda c=controller, k=kwargs: simulate_digital(
                scenario, DigitalSettings(), c, generic=True, **k
            ),
            1,
        )
        rows.append(
            Row(
                "digital",
                f"sampled-data {controller} 1 kHz 10 s, generic NumPy path on the paper's arm",
                sec,
                f"{sec / fast_sec:.1f} x the float path ({fast.path}, {fast_sec:.3f} s); "
                f"|q - q(float path)| <= {np.max(np.abs(generic.q - fast.q)):.1e} rad",
            )
        )
    ur5 = robot_scenario("ur5")
    for controller, rate, kwargs in (("ct", 1e3, {}), ("proposed", 1e4, {"sigma": 0.5})):
        settings = DigitalSettings(sample_period=1 / rate)
        horizon = 10.0 if rate == 1e3 else 1.0
        sec, run = median_time(
            lambda c=controller, s=settings, k=kwargs, h=horizon: simulate_digital(
                ur5, s, c, t_final=h, **k
            ),
            1,
        )
        label = ", ".join(f"{k} {v:g}" for k, v in kwargs.items()) or controller
        rows.append(
            Row(
                "digital",
                f"sampled-data {controller} UR5 {rate / 1e3:g} kHz {horizon:g} s "
                f"({run.t.size} samples)",
                sec,
                f"{label}: {run.summary}; {1e6 * sec / run.t.size:.0f} us per sample",
            )
        )
    run = simulate_digital(ur5, DigitalSettings(), "ct", t_final=0.1)
    sec, local = median_time(lambda: plant_integration_error(ur5, run), 1)
    rows.append(
        Row(
            "digital",
            "RK4 sample steps vs DOP853 rtol 1e-12 (UR5, 1 kHz, 100 samples)",
            sec,
            f"largest one-sample error {local:.1e} rad",
            local < 1e-12,
        )
    )
    run = simulate_digital(scenario, DigitalSettings(), sigma=0.3, t_final=1.0)
    sec, local = median_time(lambda: plant_integration_error(scenario, run), 1)
    rows.append(
        Row(
            "digital",
            "RK4 sample steps vs DOP853 rtol 1e-12 (1 kHz, 1000 samples)",
            sec,
            f"largest one-sample error {local:.1e} rad",
            local < 1e-12,
        )
    )
    loop = LinearLoop.from_scenario(scenario)
    sec, limit = median_time(lambda: sample_period_limit(loop), options.repeat)
    rows.append(
        Row(
            "digital",
            "sample_period_limit, coupled, sigma 0.001",
            sec,
            f"{limit.value:.4g} s ({limit.evaluations} loops)",
        )
    )
    sec, low = median_time(lambda: sigma_min(loop), options.repeat)
    rows.append(
        Row(
            "digital",
            "sigma_min at 1 kHz, coupled",
            sec,
            f"{low.value:.4g} ({low.evaluations} loops)",
        )
    )
    ratios = []
    for method in ("zoh", "tustin", "euler"):
        im = InternalModel.design([0, 2, 3, 5], 0.01)
        siso = LinearLoop.siso(
            1.0,
            1.0,
            kp=45,
            kd=10,
            observers=(InternalModelObserver(50.0, im), ChenObserver(1000.0)),
        )
        b = sample_period_limit(with_sigma(siso, 0.01), DigitalSettings(method=method))
        ratios.append(f"{method} {b.value * 50 / 0.01:.4f}")
    rows.append(
        Row(
            "digital",
            "single joint m = m-bar = 1: limit / (sigma m-bar / mu)",
            None,
            ", ".join(ratios),
        )
    )
    sec, _ = median_time(lambda: digital_analysis(scenario, DigitalSettings()), options.repeat)
    rows.append(Row("digital", "digital_analysis with limit curves (paper, 1 kHz)", sec, ""))
    sec, _ = median_time(lambda: digital_section(scenario), 1)
    rows.append(Row("digital", "report section 'Digital implementation' (paper, 1 kHz)", sec, ""))
    return rows


#: The Panda of the issue: the template scenario, +1 kg on the flange of the actual arm.
ROBOT_PAYLOAD = "[[plant.actual.payload]]\nmass = 1.0\ncom = [0.0, 0.0, 0.05]\n"


def panda_scenario(folder: str) -> Scenario:
    """``imdob scenario --robot panda`` with a 1 kg payload on the flange (frequencies
    {0, 2, 3, 5}, sigma = 0.01, 10 s), read back from ``folder/panda.toml``."""
    from imdob.scenario.robot import robot_template_text

    text = robot_template_text("panda").replace(
        "\n# Reference per joint", ROBOT_PAYLOAD + "\n# Reference per joint", 1
    )
    path = Path(folder) / "panda.toml"
    path.write_text(text)
    return load_scenario(path)


def robot_plain_problem(scenario: Scenario, sigma: float) -> tuple[Any, np.ndarray, np.ndarray]:
    """:func:`plain_problem` for any n: ``x = (q, q', zeta, eta)`` around Pinocchio
    (:func:`plain_rhs` on the UrdfArm), ``x(0)`` and imdob's
    absolute tolerances (``atol`` on angles, rates and ``zeta``; ``atol * 10 / sigma`` on
    ``eta``)."""
    s = scenario.replace_observer("proposed", sigma=sigma)
    rhs, x0 = plain_rhs(s)
    atol = np.full(x0.size, s.atol)
    atol[3 * s.n :] = s.atol * TORQUE_SCALE / sigma
    return rhs, x0, atol


def robot_python_control(scenario: Scenario, sigma: float, repeat: int) -> tuple[float, Any, int]:
    """python-control's way on the Pinocchio dynamics: ``control.nlsys`` around
    :func:`robot_plain_problem`, ``input_output_response(solve_ivp_method="LSODA")`` (its
    Jacobian by finite differences) at the scenario's tolerances. Returns the median wall
    time, the last response and the right-hand-side calls per run."""
    import control

    rhs, x0, atol = robot_plain_problem(scenario, sigma)
    calls = [0]

    def counted(t: float, x: np.ndarray, u: Any, params: Any) -> np.ndarray:
        calls[0] += 1
        return rhs(t, x)

    system = control.nlsys(counted, None, inputs=0, outputs=x0.size, states=x0.size)
    seconds, response = median_time(
        lambda: control.input_output_response(
            system,
            T=scenario.time_grid,
            U=0,
            X0=x0,
            solve_ivp_method="LSODA",
            solve_ivp_kwargs={"rtol": scenario.rtol, "atol": atol},
        ),
        repeat,
    )
    return seconds, response, calls[0] // repeat


def section_robot(options: Options) -> list[Row]:
    """The Panda with a payload (issue 10): imdob simulate at sigma = 0.01 and 0.001 against
    python-control on the same Pinocchio dynamics and tolerances
    (:func:`robot_python_control`); every rms(q1 - q-bar1) against a run with 100x tighter
    tolerances (within 0.5 %). The peer at sigma = 0.001 runs only with ``--slow`` (once)."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        scenario = panda_scenario(folder)
    tight = {"rtol": scenario.rtol / 100, "atol": scenario.atol / 100}
    nominal = simulate(scenario, "nominal", **tight).raise_for_status()
    rows: list[Row] = []
    for sigma in (0.01, 0.001):
        case = f"Panda + 1 kg, sigma = {sigma:g}"
        ref = simulate(scenario, "proposed", sigma=sigma, **tight).raise_for_status()
        target = _rms(ref.q[0] - nominal.q[0])
        rows.append(
            Row("robot", f"{case}: reference (tol / 100)", None, f"rms(q1-qbar1) {target:.6g}")
        )

        def check(q1: np.ndarray, target: float = target) -> tuple[bool, str]:
            rel = _rms(q1 - nominal.q[0]) / target - 1
            return abs(rel) <= 5e-3, f"rms rel. dev. {rel:+.1e}"

        ours, res = median_time(
            lambda s=sigma: simulate(scenario, "proposed", sigma=s), options.repeat
        )
        ok, dev = check(res.q[0])
        st = res.solver
        headline = sigma == 0.01
        rows.append(
            Row(
                "robot",
                f"imdob simulate, {case}",
                ours,
                f"{dev}; {st.nsteps} steps, {st.nfev} f, {st.njev} J, integration "
                f"{st.wall_seconds:.3f} s of the run" + ("; target <= 1 s" if headline else ""),
                ok and (ours <= 1.0 or not headline),
            )
        )
        if not (headline or options.slow):
            continue
        sec, out, calls = robot_python_control(scenario, sigma, options.repeat if headline else 1)
        ok, dev = check(out.states[0])
        rows.append(
            Row(
                "robot",
                f"python-control nlsys + LSODA, {case}",
                sec,
                f"{dev}; {calls} f calls; imdob is {sec / ours:.1f}x faster (target >= 15x)",
                ok and sec / ours >= 15,
            )
        )
    return rows


def section_physics(options: Options) -> list[Row]:
    """10 s of the Panda at 1 kHz on MuJoCo (computed torque from Pinocchio each period, the
    scenario's gains, from 0.1 rad off the home posture back to it), per integrator, beside the
    same loop on an RK4 of Pinocchio's forward dynamics (the sampled-data simulation's plant
    step). Needs the ``physics`` extra."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return [Row("physics", "MuJoCo not installed (pip install imdob[physics])", None, "")]
    from imdob.scenario.model import robot_scenario

    scenario = robot_scenario("panda").replace(engine="mujoco")
    model = scenario.arm("nominal")
    n, T, periods = model.n, 1e-3, 10_000
    q0 = np.array(scenario.q0)

    def law(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        v = scenario.kp * (q0 - q) - scenario.kd * dq
        return model.inertia(q) @ v + model.bias(q, dq)

    def mujoco_run(integrator: str) -> Callable[[], np.ndarray]:
        arm = scenario.mujoco_arm(T / 10, integrator)

        def run() -> np.ndarray:
            q, dq = q0 + 0.1, np.zeros(n)
            for _ in range(periods):
                q, dq = arm.step(q, dq, law(q, dq), T)
            return q

        return run

    def rk4_run() -> np.ndarray:
        plant = scenario.arm("actual")
        q, dq, h = q0 + 0.1, np.zeros(n), T / 10
        for _ in range(periods):
            u = law(q, dq)
            for _ in range(10):
                k1q, k1v = dq, plant.acceleration(q, dq, u)
                k2q, k2v = (
                    dq + h / 2 * k1v,
                    plant.acceleration(q + h / 2 * k1q, dq + h / 2 * k1v, u),
                )
                k3q, k3v = (
                    dq + h / 2 * k2v,
                    plant.acceleration(q + h / 2 * k2q, dq + h / 2 * k2v, u),
                )
                k4q, k4v = dq + h * k3v, plant.acceleration(q + h * k3q, dq + h * k3v, u)
                q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                dq = dq + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return q

    rows = []
    sec_rk4, q_rk4 = median_time(rk4_run, options.repeat)
    rows.append(
        Row("physics", "Panda 10 s at 1 kHz, RK4 of Pinocchio (10 steps/period)", sec_rk4, "")
    )
    for integrator in ("implicitfast", "RK4"):
        sec, q = median_time(mujoco_run(integrator), options.repeat)
        dev = float(np.max(np.abs(q - q_rk4)))
        rows.append(
            Row(
                "physics",
                f"Panda 10 s at 1 kHz on MuJoCo, {integrator} (10 steps/period)",
                sec,
                f"max |q - q_RK4(Pinocchio)| at 10 s {dev:.2g} rad; {sec / sec_rk4:.2f}x the RK4 "
                "time (target < 2 s)",
                sec < 2.0,
            )
        )
    # the whole sampled-data simulation (sensors, the digital law, divergence checks): the
    # template's computed torque on MuJoCo against imdob's own RK4 plant step (1 step/sample)
    from imdob.digital.simulate import simulate_digital
    from imdob.scenario.digital import DigitalSettings

    settings = DigitalSettings(sample_period=T)
    timed = {}
    for engine in ("imdob", "mujoco"):
        case = scenario.replace(engine=engine)
        timed[engine] = median_time(
            lambda c=case: simulate_digital(c, settings, "ct"), options.repeat
        )
    ours, peer = timed["mujoco"][0], timed["imdob"][0]
    rows.append(
        Row(
            "physics",
            "Panda 10 s at 1 kHz, simulate_digital ct, imdob's RK4 plant (1 step/sample)",
            peer,
            "",
        )
    )
    rows.append(
        Row(
            "physics",
            "Panda 10 s at 1 kHz, simulate_digital ct, MuJoCo implicitfast (10 steps/sample)",
            ours,
            f"{ours / peer:.2f}x imdob's sampled-data run",
        )
    )
    return rows


# ------------------------------------------------------------------------- design
def section_design(options: Options) -> list[Row]:
    """``imdob design``: one candidate's evaluation against ``loop_analysis`` (what judging a
    candidate cost before), and the whole search on the paper arm (and the Panda with
    ``--slow``)."""
    from imdob.design.evaluate import ct_radii, evaluate
    from imdob.design.families import search_lines
    from imdob.design.samples import design_samples
    from imdob.design.search import design, requirements_of
    from imdob.loop.analysis import loop_analysis

    rows = []
    scenario = load_scenario()
    req = requirements_of(scenario)
    samples = design_samples(scenario, req)
    ct = ct_radii(samples, req, scenario.kp, scenario.kd)
    line = search_lines(scenario, "proposed", req.digital.sample_period)[1]
    candidate = line.build(20.0)
    sec, found = median_time(
        lambda: evaluate(candidate, 20.0, samples, req, scenario.kp, scenario.kd, ct),
        max(5, options.repeat),
    )
    sec_peer, _ = median_time(lambda: loop_analysis(scenario), options.repeat)
    rows.append(
        Row(
            "design",
            f"one candidate, paper arm, {samples.count} uncertainty samples",
            sec,
            f"{1e3 * sec / samples.count:.1f} ms per sample (sampled radius, continuous poles, "
            f"prediction); loop_analysis of one scenario {sec_peer:.2f} s: {sec_peer / sec:.0f}x "
            f"(radius {found.radius:.4f})",
        )
    )
    sec, result = median_time(lambda: design(scenario), 1)
    ratio = result.ratio("proposed")
    rows.append(
        Row(
            "design",
            "imdob design, paper arm, 1 kHz, tustin, one delay (target < 60 s)",
            sec,
            f"proposed {result.observer('proposed').run.text}, tuned Chen "
            f"{result.observer('chen').run.text}: {ratio:.0f}x",
            sec < 60,
        )
    )
    if options.slow:
        panda = load_scenario(Path(__file__).parents[1] / "scenarios/panda_payload_design.toml")
        sec, result = median_time(lambda: design(panda), 1)
        rows.append(
            Row(
                "design",
                "imdob design, Panda, payload 0-2 kg, 1 kHz, one delay (target < 600 s)",
                sec,
                "; ".join(f"{o.name} {o.run.text if o.run else 'none'}" for o in result.observers),
                sec < 600,
            )
        )
    return rows


#: The C benchmark driver of section ``export``: one step per input set read from stdin (a
#: trajectory sampled at 1 kHz), re-initialised every 1000 calls (C(s) integrates, and no loop
#: is closed around it here), timed with the monotonic clock.
_EXPORT_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "imdob_controller.h"
#define SETS 10000
static imdob_inputs inputs[SETS];
int main(int argc, char **argv) {
    imdob_state s; imdob_outputs out; struct timespec t0, t1; long calls, k; int i, j;
    double sink = 0.0;
    if (argc < 2 || (calls = atol(argv[1])) > SETS) return 1;
    for (k = 0; k < calls; ++k) {
        double *fields[] = {inputs[k].q, inputs[k].dq, inputs[k].qd, inputs[k].dqd,
                            inputs[k].ddqd, inputs[k].M_bar, inputs[k].N_bar};
        int sizes[] = {IMDOB_N, IMDOB_N, IMDOB_N, IMDOB_N, IMDOB_N, IMDOB_N * IMDOB_N, IMDOB_N};
        for (j = 0; j < 7; ++j)
            for (i = 0; i < sizes[j]; ++i)
                if (scanf("%lf", &fields[j][i]) != 1) return 1;
    }
    imdob_controller_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < calls; ++k) {
        if (k % 1000 == 0) imdob_controller_init(&s);
        imdob_controller_step(&s, &inputs[k], &out);
        sink += out.tau[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.6g %g\n", ((t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec)) / calls,
           sink);
    return 0;
}
"""


def section_export(options: Options) -> list[Row]:
    """The exported C step for the 7-joint Panda template per call (target < 20 us), median
    of ``--repeat`` runs over a 10 s trajectory at 1 kHz (each joint ``q0 + 0.3 sin``), beside
    the Python step's time on its first 2000 samples."""
    import shutil
    import subprocess

    from imdob.export.c_code import c_sources
    from imdob.export.design import export_controller
    from imdob.scenario.model import robot_scenario

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return [Row("export", "C step, Panda", None, "no C compiler (cc, gcc) on PATH")]
    scenario = robot_scenario("panda")
    export = export_controller(scenario)
    model, n = scenario.arm("nominal"), scenario.n
    calls = 10_000
    t = np.arange(calls) * export.sample_period
    phases = np.arange(n)[:, None]
    q = np.asarray(scenario.q0)[:, None] + 0.3 * np.sin(np.pi * t + phases)
    dq, ddq = 0.3 * np.pi * np.cos(np.pi * t + phases), -0.3 * np.pi**2 * np.sin(np.pi * t + phases)
    sets = [
        [
            q[:, k],
            dq[:, k],
            q[:, k] + 1e-4,
            dq[:, k],
            ddq[:, k],
            model.inertia(q[:, k]),
            model.bias(q[:, k], dq[:, k]),
        ]
        for k in range(calls)
    ]
    text = "\n".join(" ".join(repr(float(x)) for a in row for x in np.ravel(a)) for row in sets)
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        for name, source in c_sources(export).items():
            (root / name).write_text(source)
        (root / "bench.c").write_text(_EXPORT_DRIVER)
        program = root / "bench"
        subprocess.run(
            [
                cc,
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-O2",
                "-I",
                folder,
                str(root / "imdob_controller.c"),
                str(root / "bench.c"),
                "-o",
                str(program),
                "-lm",
            ],
            check=True,
        )
        per_call = []
        for _ in range(options.repeat):
            done = subprocess.run(
                [str(program), str(calls)], input=text, capture_output=True, text=True, check=True
            )
            per_call.append(float(done.stdout.split()[0]))
    c_us = statistics.median(per_call) * 1e6
    step = export.step()
    python_times = []
    for _ in range(options.repeat):
        step.reset()
        start = time.perf_counter()
        for k in range(2000):
            if k % 1000 == 0:
                step.reset()
            step.step(*sets[k])
        python_times.append((time.perf_counter() - start) / 2000)
    py_us = statistics.median(python_times) * 1e6
    return [
        Row(
            "export",
            f"C step, Panda ({n} joints, nu = {export.nu}), per call",
            c_us * 1e-6,
            f"{c_us:.2f} us per call (cc -O2; target < 20 us); the Python step "
            f"{py_us:.1f} us ({py_us / c_us:.0f}x)",
            c_us < 20.0,
        )
    ]


SECTIONS: dict[str, Callable[[Options], list[Row]]] = {
    "simulation": section_simulation,
    "accuracy": section_accuracy,
    "reproduction": section_reproduction,
    "profile": section_profile,
    "lmi": section_lmi,
    "symbolic": section_symbolic,
    "report": section_report,
    "campaign": section_campaign,
    "digital": section_digital,
    "robot": section_robot,
    "physics": section_physics,
    "design": section_design,
    "export": section_export,
}


def format_table(rows: list[Row]) -> str:
    """Plain-text table: section, case, median seconds, measurement, target."""
    width = max(len(r.case) for r in rows)
    lines = [f"{'section':<13} {'case':<{width}} {'median s':>10}  target  measurement"]
    for r in rows:
        sec = f"{r.seconds:10.4f}" if r.seconds is not None else f"{'-':>10}"
        ok = {None: "", True: "met", False: "MISSED"}[r.ok]
        lines.append(f"{r.section:<13} {r.case:<{width}} {sec}  {ok:<6}  {r.value}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the chosen sections and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per timing (median)")
    parser.add_argument("--section", action="append", choices=sorted(SECTIONS))
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--slow", action="store_true", help="include the slow comparison runs")
    args = parser.parse_args(argv)
    options = Options(repeat=args.repeat, slow=args.slow)
    rows: list[Row] = []
    for name in args.section or list(SECTIONS):
        rows += SECTIONS[name](options)
    if args.json:
        print(json.dumps([asdict(r) for r in rows], indent=1))
    else:
        print(format_table(rows))
    return 0 if all(r.ok is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
