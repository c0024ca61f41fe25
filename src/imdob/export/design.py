"""The scenario's digital controller as an export: parameters, signals, equations, blocks.

:func:`export_controller` takes the scenario's observer at the ``[digital]`` settings (sample
period, discretization, delay, torque limits; the defaults of ``imdob digital`` without the
table) and returns an :class:`ExportedController`: the step object the sampled-data
simulation runs (:mod:`imdob.export.runtime`) with what a host needs around it -- the input and
output signals with their units, the step equations, the initial state, the per-joint discrete
blocks as python-control ``StateSpace`` objects, and notes on what stays with the host (the
sensors' velocity processing). The configuration-dependent terms ``M-bar(q)`` and ``N-bar(q,
q')`` are inputs of the step: the host computes them each period with its own dynamics library.
An observer without an exported step is refused with one line naming what it lacks
(:attr:`imdob.observer.Observer.export_missing`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.digital.analysis import scenario_settings
from imdob.digital.controller import digital_context
from imdob.digital.linear import DigitalLoop
from imdob.errors import InputError
from imdob.export import figures
from imdob.export.runtime import ExportedStep, step_from_dict
from imdob.loop.linear import LinearLoop
from imdob.observer import OBSERVERS

if TYPE_CHECKING:  # pragma: no cover
    import control
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from imdob.scenario.digital import DigitalSettings
    from imdob.scenario.model import Scenario

#: Version of the export's layout (JSON, YAML, C), bumped when a key or signal changes.
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Signal:
    """One signal of the exported step.

    Attributes
    ----------
    name : str
        As in the C structs and the Python step's arguments.
    shape : str
        ``"n"`` or ``"n x n"`` (row-major in C).
    unit : str
    description : str
    """

    name: str
    shape: str
    unit: str
    description: str

    def to_dict(self) -> dict[str, str]:
        """JSON-ready."""
        return {
            "name": self.name,
            "shape": self.shape,
            "unit": self.unit,
            "description": self.description,
        }


#: The step's inputs, in the order of :meth:`~imdob.export.runtime.ExportedStep.step` and
#: the C struct.
INPUTS: tuple[Signal, ...] = (
    Signal("q", "n", "rad", "measured joint angles q_k"),
    Signal("dq", "n", "rad/s", "measured joint rates q'_k (as the verified law saw them)"),
    Signal("qd", "n", "rad", "reference qd(t_k)"),
    Signal("dqd", "n", "rad/s", "reference rate qd'(t_k)"),
    Signal("ddqd", "n", "rad/s^2", "reference acceleration qd''(t_k)"),
    Signal("M_bar", "n x n", "kg m^2", "nominal inertia M-bar(q_k), from the host's model"),
    Signal("N_bar", "n", "N m", "nominal Coriolis and gravity N-bar(q_k, q'_k) (may be unused)"),
)
#: The step's outputs.
OUTPUTS: tuple[Signal, ...] = (
    Signal("tau", "n", "N m", "torque computed at t_k"),
    Signal("u", "n", "N m", "sat(tau): the commanded torque the state advanced with"),
    Signal(
        "u_apply",
        "n",
        "N m",
        "torque to hold over [t_k, t_k+1): u (delay 0) or the previous u (delay 1, zero first)",
    ),
)


@dataclass(frozen=True)
class StepKind:
    """What an export says about one kind of step (:data:`imdob.export.runtime.STEPS`).

    Attributes
    ----------
    name : str
        ``parameters["kind"]``.
    equations : tuple of str
        The step, equation by equation.
    units : dict
        Of the parameters.
    initial_state : dict
        Each state with its initial value.
    block_inputs : tuple of (str, str, str)
        The per-joint LTI block's inputs: the keys of its ``B`` and ``D`` columns and the
        signal name.
    block_output, block_state : str
        Signal names of its output and states.
    response : int
        The input whose response :func:`imdob.export.figures.plot_export` draws.
    response_label : str
        What that response is.
    """

    name: str
    equations: tuple[str, ...]
    units: dict[str, str]
    initial_state: dict[str, str]
    block_inputs: tuple[tuple[str, str, str], ...]
    block_output: str
    block_state: str
    response: int
    response_label: str


_COMMON_UNITS = {"sample_period": "s", "kp": "1/s^2", "kd": "1/s", "torque_limits": "N m"}
#: The kinds of exported step, by ``parameters["kind"]``.
KINDS: dict[str, StepKind] = {
    "internal_model": StepKind(
        "internal_model",
        (
            "v = ddqd + kp (qd - q) + kd (dqd - dq)",
            "K^-1/2 M_bar K^-1/2 = V diag(lambda) V^T, K = diag(gains); "
            "s_i = Ts / (sigma lambda_i)",
            "Psi = K^-1/2 V diag(psi(s_i)) V^T K^1/2, Phi likewise with phi(s_i) "
            "(zoh: psi = 1, phi = exp(-s); tustin: psi = 1 / (1 + s/2), phi = 1 - s/2; "
            "euler: psi = 1, phi = 1 - s)",
            "x = Psi (xi - dq)            (zeta_k - q'_k; xi = dq at the first step)",
            "xi <- dq + Phi x",
            "r = M_bar v + (gains / sigma) x   (per joint: tau_r - tau_p-hat; N_bar cancels)",
            "tau_i = C_i eta_i + D_i r_i",
            "u_i = clip(tau_i, -limit_i, limit_i)",
            "eta_i <- A_i eta_i + B_i (r_i + (u_i - tau_i) / D_i)   (conditioned: Hanus form)",
        ),
        _COMMON_UNITS
        | {
            "sigma": "1",
            "gains": "N m s/rad (mu_i; Lambda = M-bar^-1 K in 1/s)",
            "A": "1",
            "B": "1 (r in N m to eta in N m)",
            "C": "1",
            "D": "1",
        },
        {
            "eta": "0 (n x nu)",
            "xi": "dq at the first step (the zeta filter at rest)",
            "u_apply": "0 before the first step (delay 1)",
        },
        (("B", "D", "r"),),
        "tau",
        "eta",
        0,
        "C(z) = 1 / (1 - Q_chi) from r = tau_r - tau_p-hat to tau",
    ),
    "acceleration": StepKind(
        "acceleration",
        (
            "v = ddqd + kp (qd - q) + kd (dqd - dq)",
            "x_i = rest_i dq_i at the first step (f-hat(0) = 0)",
            "f_hat_i = C_i x_i + D_rate_i dq_i",
            "base = M_bar (v - f_hat) + (1 + D_acc) N_bar",
            "tau_i = base_i / (1 + D_acc_i); with limits and D_acc != 0 (tustin): tau_i = "
            "base_i - D_acc_i clip(tau_i) (held at +-limit_i when free gives |tau_i| > limit_i)",
            "u_i = clip(tau_i, -limit_i, limit_i)",
            "b = M_bar^-1 (u - N_bar)   (nominal acceleration of the commanded torque)",
            "x_i <- A_i x_i + B_rate_i dq_i + B_acc_i b_i",
        ),
        _COMMON_UNITS
        | {
            "A": "1",
            "B_rate": "rad/s per rad/s of the chain's states",
            "B_acc": "s (rad/s^2 to the chain's states)",
            "C": "1/s or 1 (states to f-hat in rad/s^2)",
            "D_rate": "1/s",
            "D_acc": "1",
            "rest": "1 (per rad/s of dq at the first step)",
        },
        {"x": "rest * dq at the first step", "u_apply": "0 before the first step (delay 1)"},
        (("B_rate", "D_rate", "dq"), ("B_acc", "D_acc", "b")),
        "f_hat",
        "x",
        1,
        "-Q(z) from b = M_bar^-1 (u - N_bar) to f-hat",
    ),
}


@dataclass(frozen=True)
class ExportedController:
    """A digital controller ready to leave imdob (module docstring).

    Attributes
    ----------
    observer : str
        The observer's name.
    joint_names : tuple of str
    parameters : dict
        The step's ``to_dict()``: its ``kind`` (:data:`KINDS`), sample period, method, gains,
        the per-joint discrete blocks (the proposed observer's ``C(s)`` as ``A, B, C, D`` in the
        ``eta`` coordinates), torque limits.
    delay : int
        Computation delay in samples (0 or 1): which torque the host holds (``u_apply``).
    spectral_radius : float
        Of the sampled loop linearised at ``q*`` (:class:`~imdob.digital.linear.DigitalLoop`,
        the check of ``imdob digital``): below 1 when the exported design is stable at its
        rate. An unstable design is still exported, with a note saying so.
    notes : tuple of str
        What stays with the host (velocity processing) and where the settings came from.
    """

    observer: str
    joint_names: tuple[str, ...]
    parameters: dict[str, Any] = field(repr=False)
    delay: int
    spectral_radius: float
    notes: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def kind(self) -> StepKind:
        """What kind of step this is (:data:`KINDS`)."""
        return KINDS[self.parameters.get("kind", "internal_model")]

    @property
    def nu(self) -> int:
        """States of the per-joint block (``C(s)``, the chain)."""
        return len(self.parameters["C"][0])

    @property
    def sample_period(self) -> float:
        """``Ts`` [s]."""
        return float(self.parameters["sample_period"])

    def step(self) -> ExportedStep:
        """A fresh Python step of this controller (the simulation's own law)."""
        return step_from_dict(self.parameters)

    def block(self, joint: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The LTI block of ``joint``: ``(A, B, C, D)`` with one column of ``B`` and ``D`` per
        input of :attr:`StepKind.block_inputs`, one output."""
        p, inputs = self.parameters, self.kind.block_inputs
        B = np.column_stack([p[b][joint] for b, _, _ in inputs])
        D = np.array([[p[d][joint] for _, d, _ in inputs]])
        return np.array(p["A"][joint]), B, np.array(p["C"][joint])[None, :], D

    def state_space(self) -> list[control.StateSpace]:
        """Each joint's discrete block as a python-control ``StateSpace`` (``dt = Ts``): the
        proposed observer's ``C(s)`` from ``r[i]`` to ``tau[i]`` with states ``eta[i][j]``,
        the acceleration observers' chain from ``(dq[i], b[i])`` to ``f_hat[i]`` (the LTI
        parts of the step)."""
        import control

        kind, out = self.kind, []
        for i in range(self.n):
            out.append(
                control.ss(
                    *self.block(i),
                    dt=self.sample_period,
                    inputs=[f"{name}[{i}]" for _, _, name in kind.block_inputs],
                    outputs=f"{kind.block_output}[{i}]",
                    states=[f"{kind.block_state}[{i}][{j}]" for j in range(self.nu)],
                    name=f"{kind.block_state}_{self.joint_names[i]}",
                )
            )
        return out

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Each joint's block from its input :attr:`StepKind.response` (the proposed
        observer's ``C``) at ``e^(j w Ts)``, ``omega`` [rad/s]; ``(n, N)``."""
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.sample_period)
        eye, column, out = np.eye(self.nu), self.kind.response, []
        for i in range(self.n):
            A, B, C, D = self.block(i)
            solved = np.array([np.linalg.solve(x * eye - A, B[:, column]) for x in z])
            out.append(solved @ C[0] + D[0, column])
        return np.array(out)

    def to_dict(self) -> dict[str, Any]:
        """The whole export, JSON-ready (the ``json`` format of ``imdob export``)."""
        return {
            "format_version": FORMAT_VERSION,
            "observer": self.observer,
            "joints": list(self.joint_names),
            "n": self.n,
            "nu": self.nu,
            "delay": self.delay,
            "spectral_radius": self.spectral_radius,
            "stable_at_rate": self.spectral_radius < 1.0,
            "parameters": self.parameters,
            "units": self.kind.units,
            "inputs": [s.to_dict() for s in INPUTS],
            "outputs": [s.to_dict() for s in OUTPUTS],
            "equations": list(self.kind.equations),
            "initial_state": self.kind.initial_state,
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExportedController:
        """The export from :meth:`to_dict` (e.g. the JSON or YAML read back)."""
        for key in ("observer", "joints", "parameters", "delay", "spectral_radius"):
            if key not in data:
                raise InputError.rule("export", f"have the key {key!r}", sorted(data))
        return cls(
            str(data["observer"]),
            tuple(data["joints"]),
            dict(data["parameters"]),
            int(data["delay"]),
            float(data["spectral_radius"]),
            tuple(data.get("notes", ())),
        )

    def plot(self, ax: Axes | None = None) -> Figure:
        """:func:`imdob.export.figures.plot_export`: the discrete ``C(s)`` poles per joint."""
        return figures.plot_export(self, ax=ax)


def export_controller(
    scenario: Scenario,
    observer: str = "proposed",
    settings: DigitalSettings | None = None,
    parameter: str = "observer",
) -> ExportedController:
    """The scenario's digital controller for ``observer`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Gains, the observer's parameters, the arm's joint names.
    observer : str
        A registered observer's name.
    settings : DigitalSettings, optional
        Default: the scenario's ``[digital]`` table, else the defaults (a note says so).
    parameter : str
        Named in the error messages (``--observer`` at the command line).

    Returns
    -------
    ExportedController

    Raises
    ------
    InputError
        An unknown observer, or one without an exported step (one line naming what it lacks).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> export = export_controller(load_scenario())
    >>> export.n, export.nu, export.parameters["method"], export.delay
    (2, 7, 'zoh', 0)
    """
    OBSERVERS.check(observer, parameter)
    instance = scenario.observer(observer)
    notes: tuple[str, ...] = ()
    if settings is None:
        settings, notes = scenario_settings(scenario)
    scenario.check_digital(settings)
    context = digital_context(scenario, settings, np.zeros((3, scenario.n, 1)))
    step = instance.digital_step(context)
    if step is None:
        raise InputError.rule(
            parameter,
            f"be an observer with an exported step ({observer} lacks {instance.export_missing})",
            observer,
        )
    radius = DigitalLoop.from_settings(
        LinearLoop.from_scenario(scenario), settings, observer
    ).spectral_radius
    if not radius < 1.0:
        notes += (
            f"UNSTABLE at this rate: the sampled loop linearised at q* has spectral radius "
            f"{radius:.4g} >= 1 (see imdob digital for the largest stable period and the "
            "smallest stable sigma)",
        )
    if settings.velocity == "difference":
        notes += (
            "[digital] velocity = 'difference': the host forms dq as the backward difference "
            "of the measured q, (q_k - q_k-1) / Ts, the first one from the initial rate",
        )
    if settings.velocity_cutoff > 0:
        notes += (
            f"[digital] velocity_cutoff = {settings.velocity_cutoff:g} Hz: the host low-passes "
            "dq with the first-order filter of the method before the step",
        )
    return ExportedController(
        observer=observer,
        joint_names=tuple(scenario.arm("nominal").joint_names),
        parameters=step.to_dict(),
        delay=settings.delay,
        spectral_radius=radius,
        notes=notes,
    )
