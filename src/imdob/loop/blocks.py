"""The loop of :class:`~imdob.loop.linear.LinearLoop` as named python-control blocks and
interconnections.

Blocks (signal names in brackets are per joint): ``plant`` (``tau`` or ``u``, ``tau_d`` ->
``q``, ``dq``), ``computed_torque`` (``qd``, ``dqd``, ``ddqd``, ``q``, ``dq`` -> ``tau_r``,
``e``), ``zeta_filter`` (``dq`` -> ``tau_p_hat``), ``q_filter`` (``tau`` -> ``Qtau``, eta
coordinates), ``chen_observer`` (``tau``, ``dq`` -> ``d_hat``) and the summing junction
``law`` (-> ``tau``). :func:`control.interconnect` joins them by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import control
import numpy as np

from imdob.errors import require_positive
from imdob.loop.linear import OBSERVERS
from imdob.observer.filter import signal_names

if TYPE_CHECKING:  # pragma: no cover
    from imdob.loop.linear import LinearLoop, Observer


def loop_blocks(
    loop: LinearLoop,
    observer: Observer = "proposed",
    *,
    time_scale: float = 1.0,
    broken: Sequence[int] = (),
    outer: bool = True,
    disturbance: bool = True,
) -> list[control.StateSpace]:
    """The named blocks of the loop (plant, computed torque, observer, law).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : {"proposed", "chen"}
        Which observer closes the inner loop.
    time_scale : float
        Time unit of the realization in seconds; ``time_scale = sigma`` gives the loop in
        the stretched frequency ``p = sigma s`` (well conditioned for small ``sigma``).
    broken : sequence of int
        Joints whose plant input is cut: the plant reads ``u[i]`` there instead of ``tau[i]``.
    outer : bool
        Include the computed-torque law (``False`` freezes ``tau_r``, the inner loop only).
    disturbance : bool
        Give the plant the input ``tau_d``.

    Returns
    -------
    list of control.StateSpace
        The blocks, with named signals, for :func:`control.interconnect`.
    """
    observer = OBSERVERS.check(observer)
    t = require_positive("time_scale", time_scale)
    n, sigma, mu = loop.n, loop.sigma, loop.mu
    idx = range(n)
    plant_in = [f"u[{i}]" if i in broken else f"tau[{i}]" for i in idx]
    m_inv = np.linalg.inv(loop.M)
    zeros = np.zeros((n, n))
    b_plant = np.vstack([zeros, m_inv])
    b_plant = np.hstack([b_plant, b_plant]) if disturbance else b_plant
    plant = control.ss(
        t * np.block([[zeros, np.eye(n)], [zeros, zeros]]),
        t * b_plant,
        np.eye(2 * n),
        0.0,
        inputs=plant_in + (signal_names("tau_d", n) if disturbance else []),
        outputs=signal_names("q", n) + signal_names("dq", n),
        states=signal_names("q", n) + signal_names("dq", n),
        name="plant",
    )
    systems = [plant]
    law_in: list[str] = []
    if outer:
        Mb = loop.M_bar
        # inputs qd, dqd, ddqd, q, dq; outputs tau_r = Mb (ddqd + kp (qd - q) + kd (dqd - dq)), e
        d_tau = np.hstack([loop.kp * Mb, loop.kd * Mb, Mb, -loop.kp * Mb, -loop.kd * Mb])
        d_err = np.hstack([np.eye(n), zeros, zeros, -np.eye(n), zeros])
        systems.append(
            control.ss(
                [],
                [],
                [],
                np.vstack([d_tau, d_err]),
                inputs=signal_names("qd", n)
                + signal_names("dqd", n)
                + signal_names("ddqd", n)
                + signal_names("q", n)
                + signal_names("dq", n),
                outputs=signal_names("tau_r", n) + signal_names("e", n),
                name="computed_torque",
            )
        )
        law_in.append("tau_r")
    if observer == "proposed":
        a = mu / sigma
        lam = a * np.linalg.inv(loop.M_bar)
        systems.append(
            control.ss(
                -t * lam,
                t * lam,
                -a * np.eye(n),
                a * np.eye(n),
                inputs=signal_names("dq", n),
                outputs=signal_names("tau_p_hat", n),
                states=signal_names("zeta", n),
                name="zeta_filter",
            )
        )
        F, G, C = loop.internal_model.scaled_matrices()
        k = t / sigma
        nu = loop.internal_model.nu
        systems.append(
            control.ss(
                k * np.kron(np.eye(n), F),
                k * np.kron(np.eye(n), G),
                np.kron(np.eye(n), C),
                0.0,
                inputs=signal_names("tau", n),
                outputs=signal_names("Qtau", n),
                states=[f"eta[{i}][{j}]" for i in idx for j in range(nu)],
                name="q_filter",
            )
        )
        law_in += ["-tau_p_hat", "Qtau"]
    else:
        Lc, X = loop.chen_L, loop.chen_X
        systems.append(
            control.ss(
                -t * Lc,
                t * np.hstack([-Lc, -Lc @ X]),
                np.eye(n),
                np.hstack([zeros, X]),
                inputs=signal_names("tau", n) + signal_names("dq", n),
                outputs=signal_names("d_hat", n),
                states=signal_names("z", n),
                name="chen_observer",
            )
        )
        law_in.append("-d_hat")
    systems.append(control.summing_junction(inputs=law_in, output="tau", dimension=n, name="law"))
    return systems


def closed_loop_system(
    loop: LinearLoop, observer: Observer = "proposed", *, time_scale: float = 1.0
) -> control.LinearICSystem:
    """The closed loop: inputs ``qd, dqd, ddqd, tau_d``; outputs ``e, tau, q``.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : {"proposed", "chen"}
        Which observer closes the inner loop.
    time_scale : float
        Time unit of the realization [s]; with ``time_scale = sigma`` the frequency is ``p``.

    Returns
    -------
    control.LinearICSystem
        ``e / tau_d`` is ``sys[e, tau_d]``. Its floating-point frequency response does *not*
        resolve ``1 - Q_chi`` at small ``sigma`` (use :meth:`LinearLoop.response`), nor do its
        eigenvalues keep the slow poles there (use :func:`imdob.loop.poles.closed_loop_poles`).
    """
    n = loop.n
    return control.interconnect(
        loop_blocks(loop, observer, time_scale=time_scale),
        inputs=signal_names("qd", n)
        + signal_names("dqd", n)
        + signal_names("ddqd", n)
        + signal_names("tau_d", n),
        outputs=signal_names("e", n) + signal_names("tau", n) + signal_names("q", n),
        name=f"closed_loop_{observer}",
    )


def loop_at_input_system(
    loop: LinearLoop,
    observer: Observer = "proposed",
    *,
    broken: Sequence[int] | None = None,
    outer: bool = False,
    time_scale: float = 1.0,
) -> control.LinearICSystem:
    """The loop cut at the plant input: input ``u[i]``, output ``y[i] = -tau[i]``.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : {"proposed", "chen"}
        Which observer closes the inner loop.
    broken : sequence of int, optional
        Joints cut (default all: the matrix return ratio ``L``); the others stay closed,
        so ``broken=[i]`` is the loop-at-a-time ``L_i``.
    outer : bool
        ``False``: ``tau_r`` frozen, ``L = C(s) M-bar F(s) M^-1``; ``True``: with the
        computed-torque loop closed (``L_full``).
    time_scale : float
        Time unit of the realization [s] (``sigma``: the frequency is ``p``).

    Returns
    -------
    control.LinearICSystem
    """
    n = loop.n
    cut = tuple(range(n)) if broken is None else tuple(int(i) for i in broken)
    blocks = loop_blocks(
        loop, observer, time_scale=time_scale, broken=cut, outer=outer, disturbance=False
    )
    inputs = [f"u[{i}]" for i in cut]
    return control.interconnect(
        blocks,
        inplist=inputs,
        inputs=inputs,
        outlist=[f"-tau[{i}]" for i in cut],
        outputs=[f"y[{i}]" for i in cut],
        ignore_inputs=[  # reference held at 0
            f"computed_torque.{r}[{i}]" for r in ("qd", "dqd", "ddqd") for i in range(n)
        ]
        if outer
        else None,
        ignore_outputs=[f"{'computed_torque.e' if outer else 'plant.q'}[{i}]" for i in range(n)],
        name=f"loop_{observer}",
    )


__all__ = ["closed_loop_system", "loop_at_input_system", "loop_blocks"]
