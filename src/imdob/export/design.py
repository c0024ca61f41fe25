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
from imdob.export.runtime import InternalModelStep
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


#: The step's inputs, in the order of :meth:`InternalModelStep.step` and the C struct.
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
#: The proposed observer's step, equation by equation (:mod:`imdob.export.runtime`).
EQUATIONS: tuple[str, ...] = (
    "v = ddqd + kp (qd - q) + kd (dqd - dq)",
    "K^-1/2 M_bar K^-1/2 = V diag(lambda) V^T, K = diag(gains); s_i = Ts / (sigma lambda_i)",
    "Psi = K^-1/2 V diag(psi(s_i)) V^T K^1/2, Phi likewise with phi(s_i) "
    "(zoh: psi = 1, phi = exp(-s); tustin: psi = 1 / (1 + s/2), phi = 1 - s/2; "
    "euler: psi = 1, phi = 1 - s)",
    "x = Psi (xi - dq)            (zeta_k - q'_k; xi = dq at the first step)",
    "xi <- dq + Phi x",
    "r = M_bar v + (gains / sigma) x   (per joint: tau_r - tau_p-hat; N_bar cancels)",
    "tau_i = C_i eta_i + D_i r_i",
    "u_i = clip(tau_i, -limit_i, limit_i)",
    "eta_i <- A_i eta_i + B_i (r_i + (u_i - tau_i) / D_i)   (conditioned: Hanus form)",
)
#: Units of the parameters.
UNITS: dict[str, str] = {
    "sample_period": "s",
    "kp": "1/s^2",
    "kd": "1/s",
    "sigma": "1",
    "gains": "N m s/rad (mu_i; Lambda = M-bar^-1 K in 1/s)",
    "torque_limits": "N m",
    "A": "1",
    "B": "1 (r in N m to eta in N m)",
    "C": "1",
    "D": "1",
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
        :meth:`InternalModelStep.to_dict`: sample period, method, gains, the per-joint
        discrete ``C(s)`` matrices ``A, B, C, D`` in the ``eta`` coordinates, torque limits.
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
    def nu(self) -> int:
        """States of ``C(s)`` per joint."""
        return len(self.parameters["B"][0])

    @property
    def sample_period(self) -> float:
        """``Ts`` [s]."""
        return float(self.parameters["sample_period"])

    def step(self) -> InternalModelStep:
        """A fresh Python step of this controller (the simulation's own law)."""
        return InternalModelStep.from_dict(self.parameters)

    def state_space(self) -> list[control.StateSpace]:
        """Each joint's discrete ``C(s)`` as a python-control ``StateSpace`` (``dt = Ts``) from
        ``r[i]`` to ``tau[i]`` with states ``eta[i][j]`` (the LTI part of the step)."""
        import control

        p, out = self.parameters, []
        for i in range(self.n):
            out.append(
                control.ss(
                    np.array(p["A"][i]),
                    np.array(p["B"][i]).reshape(-1, 1),
                    np.array(p["C"][i]).reshape(1, -1),
                    np.array([[p["D"][i]]]),
                    dt=self.sample_period,
                    inputs=f"r[{i}]",
                    outputs=f"tau[{i}]",
                    states=[f"eta[{i}][{j}]" for j in range(self.nu)],
                    name=f"C_{self.joint_names[i]}",
                )
            )
        return out

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """``C_i(e^(j w Ts))`` of every joint at the frequencies ``omega`` [rad/s], ``(n, N)``."""
        p, out = self.parameters, []
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.sample_period)
        eye = np.eye(self.nu)
        for A, B, C, D in zip(p["A"], p["B"], p["C"], p["D"], strict=True):
            A, B, C = np.array(A), np.array(B), np.array(C)
            solved = np.array([np.linalg.solve(x * eye - A, B) for x in z])
            out.append(solved @ C + D)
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
            "units": UNITS,
            "inputs": [s.to_dict() for s in INPUTS],
            "outputs": [s.to_dict() for s in OUTPUTS],
            "equations": list(EQUATIONS),
            "initial_state": {
                "eta": "0 (n x nu)",
                "xi": "dq at the first step (the zeta filter at rest)",
                "u_apply": "0 before the first step (delay 1)",
            },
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
    settings.validate_for(scenario.n, scenario.t_final, len(scenario.frequencies))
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
