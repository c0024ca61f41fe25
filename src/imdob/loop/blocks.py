"""The loop of :class:`~imdob.loop.linear.LinearLoop` as named python-control blocks and
interconnections.

Blocks (signal names in brackets are per joint): ``plant`` (``tau`` or ``u``, ``tau_d`` ->
``q``, ``dq``), ``computed_torque`` (``qd``, ``dqd``, ``ddqd``, ``q``, ``dq`` -> ``tau_r``,
``e``), ``observer`` (``dq``, ``tau`` -> ``d_hat``: the plug-in's
:meth:`~imdob.observer.base.Observer.linear_system`, its states named by the plug-in, e.g.
``observer_zeta[0]``) and the summing junction ``law`` (``tau = tau_r - d_hat``, or ``-d_hat``
with ``tau_r`` frozen). :func:`control.interconnect` joins them by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import control
import numpy as np

from imdob.errors import require_positive
from imdob.observer.filter import signal_names

if TYPE_CHECKING:  # pragma: no cover
    from imdob.loop.linear import LinearLoop
    from imdob.observer import Observer


def loop_blocks(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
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
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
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
    obs = loop.observer(observer)
    t = require_positive("time_scale", time_scale)
    n = loop.n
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
    system = obs.linear_system(loop)
    systems.append(
        control.ss(
            t * system.A,
            t * system.B,
            system.C,
            system.D,
            inputs=signal_names("dq", n) + signal_names("tau", n),
            outputs=signal_names("d_hat", n),
            states=list(system.state_names),
            name="observer",
        )
    )
    law_in.append("-d_hat")
    systems.append(control.summing_junction(inputs=law_in, output="tau", dimension=n, name="law"))
    return systems


def closed_loop_system(
    loop: LinearLoop, observer: str | Observer = "proposed", *, time_scale: float = 1.0
) -> control.LinearICSystem:
    """The closed loop: inputs ``qd, dqd, ddqd, tau_d``; outputs ``e, tau, q``.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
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
        name=f"closed_loop_{loop.observer(observer).name}",
    )


def loop_at_input_system(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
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
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    broken : sequence of int, optional
        Joints cut (default all: the matrix return ratio ``L``); the others stay closed,
        so ``broken=[i]`` is the loop-at-a-time ``L_i``.
    outer : bool
        ``False``: ``tau_r`` frozen, ``L = (H / s^2) M^-1 / a`` (the proposed observer's ``C(s)
        M-bar F(s) M^-1``); ``True``: with the computed-torque loop closed (``L_full``).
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
        name=f"loop_{loop.observer(observer).name}",
    )


__all__ = ["closed_loop_system", "loop_at_input_system", "loop_blocks"]
