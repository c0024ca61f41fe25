"""Shared by the export tests: a sampled-data run and the exported step replayed on its inputs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imdob.digital.simulate import DigitalRun, simulate_digital
from imdob.export.design import ExportedController, export_controller
from imdob.export.yaml_io import from_yaml, to_yaml
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import Scenario, signals_at


@dataclass(frozen=True)
class Replay:
    """Per sample: the step's state before it, its inputs and its outputs (arrays by sample)."""

    export: ExportedController
    run: DigitalRun
    started: np.ndarray  # (K,)
    xi: np.ndarray  # (K, n)
    u_held: np.ndarray  # (K, n)
    eta: np.ndarray  # (K, n, nu)
    inputs: np.ndarray  # (K, 5 n + n^2 + n): q, dq, qd, dqd, ddqd, M_bar, N_bar
    tau: np.ndarray  # (K, n)
    u: np.ndarray
    xi_next: np.ndarray
    eta_next: np.ndarray
    v: np.ndarray  # the outer loop's v, for the tolerance scales
    x: np.ndarray  # zeta - q'


def replay(scenario: Scenario, settings: DigitalSettings, step=None) -> Replay:
    """A 10 s sampled-data run (generic law) and the exported step driven by its inputs."""
    run = simulate_digital(scenario, settings, "proposed", generic=True, t_final=10.0)
    assert run.success
    export = export_controller(scenario, "proposed", settings)
    step = export.step() if step is None else step
    model = scenario.arm("nominal")
    refs = np.stack([signals_at(scenario.reference, run.t, order) for order in (0, 1, 2)])
    rows: dict[str, list] = {key: [] for key in Replay.__dataclass_fields__}
    step.reset()
    held = np.zeros(scenario.n)
    for k in range(run.t.size):
        q, dq = run.q[:, k], run.dq[:, k]  # exact sensors: the measured values
        qd, dqd, ddqd = refs[:, :, k]
        M, N = model.inertia(q), model.bias(q, dq)
        rows["started"].append(step.xi is not None)
        rows["xi"].append(np.zeros(scenario.n) if step.xi is None else step.xi.copy())
        rows["u_held"].append(held)
        rows["eta"].append(step.eta.copy())
        rows["inputs"].append(np.concatenate([q, dq, qd, dqd, ddqd, M.ravel(), N]))
        xi = dq if step.xi is None else step.xi
        rows["x"].append(xi - dq)  # zoh and euler: Psi = I (tustin: a bound of Psi x)
        rows["v"].append(
            ddqd + export.parameters["kp"] * (qd - q) + export.parameters["kd"] * (dqd - dq)
        )
        tau, u = step.step(q, dq, qd, dqd, ddqd, M, N)
        held = u
        rows["tau"].append(tau)
        rows["u"].append(u)
        rows["xi_next"].append(step.xi.copy())
        rows["eta_next"].append(step.eta.copy())
    arrays = {key: np.array(value) for key, value in rows.items() if key not in ("export", "run")}
    return Replay(export=export, run=run, **arrays)


@dataclass(frozen=True)
class ChainReplay:
    """:class:`Replay` of an acceleration observer (``dob``, ``eso``): the chain's state."""

    export: ExportedController
    run: DigitalRun
    started: np.ndarray  # (K,)
    x: np.ndarray  # (K, n, k) before the step
    u_held: np.ndarray
    inputs: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    x_next: np.ndarray
    v: np.ndarray


def chain_replay(scenario: Scenario, settings: DigitalSettings, observer: str) -> ChainReplay:
    """A 10 s run of ``observer`` (generic law: the exported step itself; the 2-link float law
    is the same arithmetic to round-off, tested in tests/digital) and its exported step, read
    back from the YAML, driven by the run's inputs."""
    run = simulate_digital(scenario, settings, observer, generic=True, t_final=10.0)
    assert run.success
    export = export_controller(scenario, observer, settings)
    step = from_yaml(to_yaml(export)).step()
    model = scenario.arm("nominal")
    refs = np.stack([signals_at(scenario.reference, run.t, order) for order in (0, 1, 2)])
    rows: dict[str, list] = {key: [] for key in ChainReplay.__dataclass_fields__}
    held = np.zeros(scenario.n)
    p = export.parameters
    for k in range(run.t.size):
        q, dq = run.q[:, k], run.dq[:, k]
        qd, dqd, ddqd = refs[:, :, k]
        M, N = model.inertia(q), model.bias(q, dq)
        rows["started"].append(step.x is not None)
        rows["x"].append(np.array(p["rest"]) * dq[:, None] if step.x is None else step.x.copy())
        rows["u_held"].append(held)
        rows["inputs"].append(np.concatenate([q, dq, qd, dqd, ddqd, M.ravel(), N]))
        rows["v"].append(ddqd + p["kp"] * (qd - q) + p["kd"] * (dqd - dq))
        tau, u = step.step(q, dq, qd, dqd, ddqd, M, N)
        held = u
        rows["tau"].append(tau)
        rows["u"].append(u)
        rows["x_next"].append(step.x.copy())
    arrays = {key: np.array(value) for key, value in rows.items() if key not in ("export", "run")}
    return ChainReplay(export=export, run=run, **arrays)
