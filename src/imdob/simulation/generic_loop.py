"""The closed loop plant + observer as an ODE for any ``n``-joint arm, with analytic Jacobian.

:class:`GenericClosedLoop` integrates any :class:`~imdob.plant.base.Manipulator` (the paper's
arm, a URDF arm on Pinocchio) under computed torque and any registered observer
(:data:`imdob.observer.OBSERVERS`), from the observer's law in error coordinates
(:meth:`~imdob.observer.base.Observer.error_form`, :class:`~imdob.observer.base.ErrorForm`).
The states are

    y = (e1, e2, y_c),   e1 = qd - q,   e2 = qd' - q'   (each ``(n,)``),

with the observer's ``k`` states ``y_c`` (``y_c = (s, x)``, ``s = qd' - zeta``, for the
proposed controller, ``z~ = z + X qd'`` for Chen's, nothing for computed torque alone). With
``v = qd'' + kp e1 + kd e2`` the right-hand side is the ErrorForm's,

* ``m = M-bar(q) (v + P y) [+ N-bar(q, q')]``, ``tau = m + T y``, ``p = M-bar(q)^-1 W y``,
* the plant's forward dynamics ``q'' = M(q)^-1 (tau + tau_d - N(q, q'))``
  (``Manipulator.acceleration``, ``aba`` on Pinocchio),
* ``e1' = e2``, ``e2' = qd'' - q''``, ``y_c' = A y + R (qd, qd', qd'') + G_acc q'' + G_p p +
  G_m m``;

computed torque alone is ``m = M-bar v + N-bar``, ``tau = m``. With an actuator lag
(:class:`~imdob.plant.friction.ActuatorLag`, ``actuator=``) the applied torques ``tau_a`` are
``n`` more states after ``y_c``: ``tau_a' = (tau - tau_a) / T_a``, the plant driven by
``tau_a + tau_d`` (the disturbance acts at the joint, not through the actuator), ``tau_a(0)``
the commanded ``tau(0)`` (the actuator at rest on the first command, so ``T_a -> 0`` is the
loop without lag). The Jacobian follows by the
chain rule through ``M``, ``N``, ``M-bar``, ``N-bar`` from the protocol's ``inertia_jacobian``
and ``bias_jacobian`` (``q = qd - e1``, ``q' = qd' - e2``):

    dm/dy = M-bar (dv/dy + P) - (d(M-bar u)/dq, 0, 0) [- (dN-bar/dq, dN-bar/dq', 0)],
    u = v + P y,   d tau/dy = dm/dy + T,   dp/dy = M-bar^-1 W + (M-bar^-1 d(M-bar p)/dq, 0, 0),
    d q''/dy = M^-1 d tau/dy - (d q''/dq, d q''/dq', 0),
    d q''/dq = -M^-1 (dN/dq + d(M q'')/dq),   d q''/dq' = -M^-1 dN/dq';

:func:`acceleration_jacobian` takes ``d q''/dq``, ``d q''/dq'`` and ``M^-1`` from the plant in
one call when it offers them (:class:`~imdob.plant.urdf.UrdfArm`, ``computeABADerivatives``).

Speed: a run costs some 7000 right-hand sides and 450 Jacobians (the Panda's, at the
scenario's tolerances), each a few dozen NumPy and Pinocchio calls whose Python-side overhead
(about 4k instructions each) outweighs their arithmetic. So every part of ``f`` that is affine
in ``y`` is one matrix-vector product (:meth:`GenericClosedLoop._affine_map`), the reference and
disturbance one product with a basis of cosines and sines (:class:`SignalBank`), and the
nonlinear parts ``(q'', p, m)`` enter ``f`` by one more product (only ``q''`` when the
observer needs neither ``p`` nor ``m``). Measured on the Panda with a payload, proposed
controller, sigma = 0.01 (callgrind, instructions per call): ``rhs`` 225k -> 139k,
``jacobian`` 747k -> 451k, :meth:`GenericClosedLoop.from_error_coordinates` 371M -> 214M.

The object has the interface :func:`imdob.simulation.simulate.simulate` integrates
(``rhs``, ``jacobian``, ``initial_state``, ``tolerance_scale``,
``from_error_coordinates``, ``n_obs``), as the fast paths of
:data:`imdob.simulation.closed_loop.FAST_PATHS` do, so any of them can be handed to the same
integrator; :class:`~imdob.simulation.closed_loop.DivergenceError` is raised the same way.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from imdob.errors import InputError
from imdob.observer import OBSERVERS, Observer
from imdob.observer.base import ErrorForm
from imdob.plant.base import Manipulator
from imdob.plant.friction import ActuatorLag
from imdob.scenario.model import Signal
from imdob.simulation.closed_loop import DivergenceError, RunLimits


class SignalBank:
    """Chosen time derivatives of per-joint sums of sinusoids, stacked, as one matrix product.

    A signal is ``offset + sum_k A_k sin(w_k t + phi_k)``; its ``j``-th derivative is
    ``sum_k A_k w_k^j sin(w_k t + phi_k + j pi/2)``. Over the distinct nonzero frequencies
    ``w_u`` of all signals, ``sin(w t + psi) = sin(psi) cos(w t) + cos(psi) sin(w t)`` makes
    every requested row one row of :attr:`matrix` times the :meth:`basis` ``(1, cos(w_1 t),
    sin(w_1 t), ..., cos(w_F t), sin(w_F t))`` (the 1 carries the offsets and the
    zero-frequency terms): a cosine and a sine per frequency however many terms share it (the
    paper's 14 disturbance terms use three), at one time or on a whole grid.

    Parameters
    ----------
    blocks : sequence of (sequence of Signal, int)
        ``(signals, j)``: the rows of the ``j``-th derivatives of ``signals``, in this order.

    Attributes
    ----------
    frequencies : ndarray
        The distinct frequencies, 0 included, ascending.
    matrix : ndarray, shape (size, 1 + 2 F)
        The rows over the basis, ``F`` the number of nonzero frequencies.

    Examples
    --------
    ``(qd, qd', qd'')`` of the paper's reference at ``t = 0``:

    >>> from imdob.scenario.model import load_scenario
    >>> qd = load_scenario().reference
    >>> SignalBank([(qd, 0), (qd, 1), (qd, 2)]).evaluate(0.0).round(4).tolist()
    [0.0, 0.7854, 0.329, 0.0, 0.0, -0.2067]
    """

    def __init__(self, blocks: Sequence[tuple[Sequence[Signal], int]]) -> None:
        terms = {x.frequency for signals, _ in blocks for s in signals for x in s.sinusoids}
        self.frequencies = np.array(sorted({0.0} | terms), dtype=float)
        self._w = self.frequencies[self.frequencies != 0]
        self._frequency_list = self._w.tolist()
        column = {w: 1 + 2 * u for u, w in enumerate(self._frequency_list)}  # cos; sin next
        rows = [(s, j) for signals, j in blocks for s in signals]
        self.size = len(rows)
        self.matrix = np.zeros((self.size, 1 + 2 * self._w.size))
        for r, (s, j) in enumerate(rows):
            if j == 0:
                self.matrix[r, 0] = s.offset
            for x in s.sinusoids:
                gain, psi = x.amplitude * x.frequency**j, x.phase + j * np.pi / 2
                if x.frequency == 0:
                    self.matrix[r, 0] += gain * np.sin(psi)
                else:
                    self.matrix[r, column[x.frequency]] += gain * np.sin(psi)
                    self.matrix[r, column[x.frequency] + 1] += gain * np.cos(psi)

    def basis(self, t: float | np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The basis at ``t``: ``(1 + 2 F,) + t.shape``.

        For a float ``t`` (the right-hand side's path) by :mod:`math` and written into ``out``
        if given (measured: 22k -> 14k instructions per call against the NumPy path, four
        frequencies); for an array by NumPy.
        """
        if isinstance(t, float):
            values = [1.0]
            for w in self._frequency_list:
                values += (math.cos(w * t), math.sin(w * t))
            if out is None:
                return np.array(values)
            out[:] = values
            return out
        wt = np.multiply.outer(self._w, t)
        out = np.empty((1 + 2 * self._w.size, *wt.shape[1:])) if out is None else out
        out[0] = 1.0
        out[1::2] = np.cos(wt)
        out[2::2] = np.sin(wt)
        return out

    def evaluate(self, t: float | np.ndarray) -> np.ndarray:
        """The stacked rows at ``t``: ``(size,) + t.shape``."""
        return self.matrix @ self.basis(t)


def computed_torque_form(n: int) -> ErrorForm:
    """Computed torque alone as an :class:`ErrorForm` without observer states: ``tau = m =
    M-bar v + N-bar``."""
    none = np.zeros((0, n))
    return ErrorForm(
        T=np.zeros((n, 2 * n)),
        P=np.zeros((n, 2 * n)),
        W=None,
        uses_bias=True,
        A=np.zeros((0, 2 * n)),
        R=np.zeros((0, 3 * n)),
        G_acc=none,
        G_p=none,
        G_m=none,
        E=np.zeros((0, 0)),
        F_r=none,
        F_dr=none,
        I_q=none,
        I_dq=none,
        blocks=(),
        state_scale=np.zeros(0),
    )


class GenericClosedLoop:
    """Plant (any Manipulator) + observer + reference + disturbance as ``y' = f(t, y)``.

    Parameters
    ----------
    plant : Manipulator
        The arm the torque acts on (``actual``, or ``nominal`` for the paper's ``q-bar`` run).
    observer : Observer or None
        An instance of a registered observer (:data:`imdob.observer.OBSERVERS`); ``None`` for
        computed torque alone.
    model : Manipulator
        The controller's nominal arm (``M-bar``, ``N-bar``), with the plant's number of joints.
    kp, kd : float
        Gains of the outer loop (eq. 4).
    reference : sequence of Signal
        ``qd`` per joint.
    disturbance : sequence of Signal, optional
        ``tau_d`` per joint (default: none).
    limits : RunLimits, optional
        Default ``RunLimits()``. The right-hand side raises :class:`DivergenceError` when a
        joint's tracking error, its rate or its torque leaves them (or is not finite).
    actuator : ActuatorLag, optional
        A first-order lag between the commanded and the applied torque (``n`` more states,
        ``tau_a``, after the observer's); ``None``: ideal torque sources.

    Examples
    --------
    The paper's arm under Chen's observer: ``y = (e1, e2, z~)``, six states.

    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> chen = GenericClosedLoop(paper.arm("actual"), paper.observer("chen"), paper.arm("nominal"),
    ...                          paper.kp, paper.kd, paper.reference, paper.disturbance)
    >>> chen.n_states, chen.jacobian(1.0, np.zeros(6)).shape
    (6, (6, 6))
    """

    def __init__(
        self,
        plant: Manipulator,
        observer: Observer | None,
        model: Manipulator,
        kp: float,
        kd: float,
        reference: Sequence[Signal],
        disturbance: Sequence[Signal] | None = None,
        *,
        limits: RunLimits | None = None,
        actuator: ActuatorLag | None = None,
    ) -> None:
        if observer is not None:
            OBSERVERS.check_instance(observer)
        self.plant, self.model, self.observer = plant, model, observer
        n = self.n = plant.n
        if model.n != n:
            raise InputError.rule("model", f"have the plant's {n} joints", model.n)
        if len(reference) != n:
            raise InputError.rule("reference", f"have one entry per joint ({n})", len(reference))
        disturbance = [Signal(0.0)] * n if disturbance is None else list(disturbance)
        if len(disturbance) != n:
            raise InputError.rule(
                "disturbance", f"have one entry per joint ({n})", len(disturbance)
            )
        self.kind = "ct" if observer is None else observer.name
        self.kp, self.kd = float(kp), float(kd)
        form = computed_torque_form(n) if observer is None else observer.error_form(n, kp, kd)
        self.form = form
        # rows (qd, qd', qd'', tau_d) over the basis; _affine_map folds them into L
        self.drive = SignalBank([(reference, 0), (reference, 1), (reference, 2), (disturbance, 0)])
        self.limits = RunLimits() if limits is None else limits
        lim = self.limits
        # e1, e2, tau; a list, compared in Python (measured: 12k -> 8k instructions per check
        # against np.abs, <= and count_nonzero)
        self._bounds = np.repeat([lim.angle_error, lim.rate_error, lim.torque], n).tolist()
        self.uses_bias = form.uses_bias
        self.n_obs = form.k
        self._core = 2 * n + form.k  # (e1, e2, y_c); the lag's states follow
        if actuator is not None and actuator.n != n:
            raise InputError.rule("actuator", f"have one entry per joint ({n})", actuator.n)
        self.actuator = actuator
        self._lag = None if actuator is None else 1.0 / np.asarray(actuator.time_constant)
        self.n_states = self._core + (0 if actuator is None else n)
        self._uses_p = form.W is not None
        self._uses_P = bool(np.any(form.P))
        self._jac_lin = self._linear_jacobian()
        self._affine, self._rows = self._affine_map()
        self._G, self._parts = self._nonlinear_map()
        self._A0 = np.zeros((0, 0))  # A - G_m T where G_m reaches (set by _observer_terms)
        if form.W is not None:
            nonzero = np.flatnonzero(np.any(form.W != 0, axis=0))
            self._W_head = form.W[:, : max(n, int(nonzero[-1]) + 1 if nonzero.size else 0)]
        self._jacobian_terms = self._observer_terms()
        self._eye = np.eye(n)
        self._E_inv = np.linalg.inv(form.E) if form.k else form.E

    def _linear_jacobian(self) -> np.ndarray:
        """The part of ``df/dy`` that does not depend on the state: ``e1' = e2`` and the
        observer's ``A``."""
        n, N = self.n, self._core
        J = np.zeros((N, N))
        J[:n, n : 2 * n] = np.eye(n)
        J[2 * n :] = self.form.A
        return J

    def _affine_map(self) -> tuple[np.ndarray, _Rows]:
        """``L`` and its row blocks: every quantity of :meth:`_evaluate` that is affine in ``y``
        is a block of ``L (y, basis(t))``, so one matrix-vector product replaces a dozen small
        NumPy operations per evaluation.

        The blocks (:class:`_Rows`): ``(e1, e2, T y)``, what the run limits bound, then
        ``T y + tau_d`` (so that one addition of ``m`` completes the controller's and the
        plant's torque); ``q``, ``q'``, ``u = v + P y``; ``W y`` when the observer has a ``p``;
        the affine part of ``f``. Entries are exact copies where ``L`` has a single 1 in a row
        (``e1``, ``e2``).
        """
        n, N, form = self.n, self._core, self.form
        S = self.drive.matrix  # rows (qd, qd', qd'', tau_d) over the basis
        qd, dqd, ddqd, taud = (S[k * n : (k + 1) * n] for k in range(4))
        e1, e2, none = np.eye(n, N), np.eye(n, N, n), np.zeros_like(qd)
        f_drive = np.zeros((N, S.shape[1]))
        f_drive[n : 2 * n] = ddqd  # e2' = qd'' - q''
        f_drive[2 * n :] = form.R @ S[: 3 * n]  # R (qd, qd', qd'')
        blocks = [
            (e1, none),
            (e2, none),
            (form.T, none),
            (form.T, taud),
            (-e1, qd),
            (-e2, dqd),
            (self.kp * e1 + self.kd * e2 + form.P, ddqd),
        ]
        if form.W is not None:
            blocks.append((form.W, none))
        blocks.append((self._jac_lin, f_drive))
        L = np.block([[y_part, basis_part] for y_part, basis_part in blocks])
        w_end = L.shape[0] - N
        rows = _Rows(
            check=slice(0, 3 * n),
            torques=slice(2 * n, 4 * n),
            tau=slice(2 * n, 3 * n),
            plant_tau=slice(3 * n, 4 * n),
            q=slice(4 * n, 5 * n),
            dq=slice(5 * n, 6 * n),
            u=slice(6 * n, 7 * n),
            w=slice(7 * n, w_end),
            f=slice(w_end, None),
        )
        return L, rows

    def _nonlinear_map(self) -> tuple[np.ndarray, tuple[str, ...]]:
        """``G`` with ``f = (affine part) + G (q'', p, m)``: ``-I`` into ``e2'``, ``G_acc``,
        ``G_p`` and ``G_m`` into ``y_c'`` (one product in place of three updates; measured:
        27k -> 19k instructions), with the columns of ``p`` and ``m`` only when the observer
        uses them. Without them ``f`` takes ``q''`` by one subtraction."""
        n, form = self.n, self.form
        columns = [np.vstack([np.zeros((n, n)), -np.eye(n), form.G_acc])]
        parts = ["acc"]
        if self._uses_p:
            columns.append(np.vstack([np.zeros((2 * n, n)), form.G_p]))
            parts.append("p")
        if np.any(form.G_m):
            columns.append(np.vstack([np.zeros((2 * n, n)), form.G_m]))
            parts.append("m")
        if parts == ["acc"] and not np.any(form.G_acc):
            parts = []
        return np.hstack(columns), tuple(parts)

    def _observer_terms(self) -> list[tuple[str, slice, np.ndarray | None]]:
        """``(name, rows, block)`` of ``G_m``, ``G_acc``, ``G_p`` (in this order): the span of
        ``y_c'`` rows each reaches and its rows there, so that :meth:`jacobian` adds ``block (dm/dy,
        d q''/dy, dp/dy)`` to those rows only (the proposed controller's ``G_p`` reaches the ``s``
        rows, its ``G_m`` the filter rows and only the ``(e1, e2)`` columns of ``dm/dy``); a
        block that is the identity is ``None`` (added without a product).

        An observer's ``A`` holds ``G_m T`` (the torque's ``T y`` through ``G_m``): the ``G_m``
        term is written as ``A_0 + G_m d tau/dy`` with ``A_0 = A - G_m T`` (:attr:`_A0`, in the
        columns of ``dm/dy``), the torque's derivative summed before the product as the fused
        loop does, which keeps the internal-model filter rows' Jacobian the same to the last bit
        (LSODA's step count at sigma = 0.001 changes by tens of percent under perturbations of
        ``df/dy`` of 1e-16 relative)."""
        n, form = self.n, self.form
        terms = []
        for name, G in (("m", form.G_m), ("acc", form.G_acc), ("p", form.G_p)):
            found = np.flatnonzero(np.any(G != 0, axis=1))
            if found.size and (name != "p" or self._uses_p):
                start, stop = int(found[0]), int(found[-1]) + 1
                block = G[start:stop].copy()
                identity = block.shape == (n, n) and np.array_equal(block, np.eye(n))
                span = slice(2 * n + start, 2 * n + stop)
                terms.append((name, span, None if identity and name != "m" else block))
                if name == "m":
                    width = self._core if self._uses_P else 2 * n
                    self._A0 = form.A[start:stop, :width] - block @ form.T[:, :width]
        return terms

    # ------------------------------------------------------------------ coordinates
    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``y(0)`` for the arm at ``(q0, q0')`` and the observer's own initial state."""
        q0, dq0 = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
        xc = self.form.I_q @ q0 + self.form.I_dq @ dq0
        y0 = self.to_error_coordinates(0.0, q0, dq0, xc)
        if self._lag is None:
            return y0
        return np.concatenate([y0, self._evaluate(0.0, y0)[0][self._rows.tau]])

    def to_error_coordinates(
        self, t: float, q: np.ndarray, dq: np.ndarray, xc: np.ndarray
    ) -> np.ndarray:
        """``(e1, e2, y_c)`` from the physical variables ``(q, q', x_c)`` at time ``t`` (one
        sample): ``y_c = E x_c + F_r qd + F_dr qd'`` (the lag's states, if any, follow them in
        ``y``)."""
        n, form = self.n, self.form
        drive = self.drive.evaluate(t)
        r, dr = drive[:n], drive[n : 2 * n]
        yc = form.E @ np.asarray(xc, dtype=float) + form.F_r @ r + form.F_dr @ dr
        return np.concatenate([r - q, dr - dq, yc])

    def from_error_coordinates(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The physical variables on a grid: ``Y`` is ``(n_states, K)``; arrays are ``(n, K)``.

        Returns ``q``, ``dq``, ``qd``, ``e`` (``= qd - q``), ``tau`` (commanded), ``tau_d``,
        ``tau_a`` (the applied torque, with an actuator lag only) and the observer's named
        state blocks (:attr:`ErrorForm.blocks`: ``(n, K)`` or ``(n, width,
        K)``, e.g. ``zeta`` and ``eta``, or Chen's ``z``), ``x_c = E^-1 (y_c - F_r qd - F_dr
        qd')``. The torque is :meth:`_model_torques` plus ``T Y``, as in :meth:`rhs`.
        """
        n, rows, form = self.n, self._rows, self.form
        Y, applied = Y[: self._core], Y[self._core :]
        basis = self.drive.basis(t)
        drive = self.drive.matrix @ basis
        r, dr = drive[:n], drive[n : 2 * n]
        lin = self._affine[: rows.u.stop] @ np.vstack([Y, basis])  # the blocks up to u
        q, dq, u = lin[rows.q], lin[rows.dq], lin[rows.u]
        tau = lin[rows.tau] + self._model_torques(q, dq, u)
        out = {"q": q, "dq": dq, "qd": r, "e": Y[:n], "tau": tau, "tau_d": drive[3 * n :]}
        if self._lag is not None:
            out["tau_a"] = applied.copy()
        if form.k:
            xc = self._E_inv @ (Y[2 * n :] - form.F_r @ r - form.F_dr @ dr)
            start = 0
            for block in form.blocks:
                size = block.size(n)
                shape = (n, -1) if block.width is None else (n, block.width, -1)
                out[block.name] = xc[start : start + size].reshape(shape)
                start += size
        return out

    def tolerance_scale(self, torque_scale: float) -> np.ndarray:
        """The factor of ``atol`` per state (the simulator's rule).

        ``e1``, ``e2`` and the observer's states of scale 0 (angles, rates) get 1; the others
        ``torque_scale`` times their :attr:`ErrorForm.state_scale` (the internal-model
        filter's realization factor, so that either realization is integrated to one
        accuracy in ``eta`` units); the applied torques of a lag ``torque_scale``.
        """
        scale = np.full(self.n_states, float(torque_scale))
        s = self.form.state_scale
        scale[: 2 * self.n] = 1.0
        scale[2 * self.n : self._core] = np.where(s == 0, 1.0, torque_scale * s)
        return scale

    # ------------------------------------------------------------------ evaluation
    def _model_torques(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``m = M-bar u [+ N-bar]`` (as in :meth:`_evaluate`) at ``K`` samples, ``(n, K)``
        arrays: one ``M-bar`` (and ``N-bar``) per sample, the products in one call (measured:
        248M -> 172M instructions for the 10001 samples of a Panda run)."""
        qs = q.T.copy()  # contiguous rows
        Mb = np.array([self.model.inertia(x) for x in qs])
        tau = np.einsum("kij,jk->ik", Mb, u)
        if self.uses_bias:
            biases = [self.model.bias(x, w) for x, w in zip(qs, dq.T.copy(), strict=True)]
            tau += np.transpose(biases)
        return tau

    def _evaluate(self, t: float, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """What :meth:`rhs` and :meth:`jacobian` share, the run limits checked: ``L (y,
        basis(t))`` with ``m = M-bar u [+ N-bar]`` added to its torque blocks, ``q``, ``q'``
        (views of it), ``M-bar`` and ``m``."""
        n, N, rows = self.n, self._core, self._rows
        z = np.empty(self._affine.shape[1])
        z[:N] = y
        self.drive.basis(t, out=z[N:])
        lin = self._affine.dot(z)  # ndarray.dot: measured 15k -> 12k instructions against @
        q, dq, u = lin[rows.q], lin[rows.dq], lin[rows.u]
        Mb = self.model.inertia(q)
        m = Mb.dot(u)
        if self.uses_bias:
            m += self.model.bias(q, dq)
        torques = lin[rows.torques].reshape(2, n)  # (tau, tau + tau_d)
        torques += m
        # |x| <= bound for e1, e2, tau; NaN compares False
        if not all(map(operator.le, map(abs, lin[rows.check].tolist()), self._bounds)):
            tau = lin[rows.tau]
            raise DivergenceError(t, str(self.limits.violation(y[:n], y[n : 2 * n], tau)))
        return lin, q, dq, Mb, m

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``y' = f(t, y)``; raises :class:`DivergenceError` outside the :class:`RunLimits`."""
        if self._lag is None:
            return self._core_rhs(t, y, None)[0]
        applied = y[self._core :]
        out, tau = self._core_rhs(t, y[: self._core], applied)
        return np.concatenate([out, self._lag * (tau - applied)])

    def _plant_torque(self, lin: np.ndarray, applied: np.ndarray | None) -> np.ndarray:
        """The torque on the plant: ``tau + tau_d``, or ``tau_a + tau_d`` behind a lag."""
        rows = self._rows
        if applied is None:
            return lin[rows.plant_tau]
        return lin[rows.plant_tau] - lin[rows.tau] + applied

    def _core_rhs(
        self, t: float, y: np.ndarray, applied: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``((e1, e2, y_c)', tau)`` at the core state ``y`` and the applied torque."""
        n, rows = self.n, self._rows
        lin, q, dq, Mb, m = self._evaluate(t, y)
        acc = self.plant.acceleration(q, dq, self._plant_torque(lin, applied))
        out = lin[rows.f]  # the affine part of f, a fresh array
        if not self._parts:
            out[n : 2 * n] -= acc
            return out, lin[rows.tau]
        values = {"acc": acc, "m": m}
        if self._uses_p:
            # p = M-bar^-1 W y by Cholesky (M-bar is SPD)
            _, values["p"], info = dposv(Mb, lin[rows.w])
            if info != 0:
                raise DivergenceError(t, "M-bar(q) is not positive definite")
        out += self._G.dot(np.concatenate([values[k] for k in self._parts]))
        return out, lin[rows.tau]

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """Analytic ``df/dy`` (chain rule through ``M``, ``N``, ``M-bar``, ``N-bar``)."""
        n, rows, form, N0 = self.n, self._rows, self.form, self._core
        applied = None if self._lag is None else y[N0:]
        lin, q, dq, Mb, _ = self._evaluate(t, y[:N0])
        u = lin[rows.u]
        # dm/dy; without P only its (e1, e2) columns are nonzero
        d_outer = self.kp * Mb - self.model.inertia_jacobian(q, u)
        if self._uses_P:
            dm = Mb.dot(form.P)
            dm[:, :n] += d_outer
            dm[:, n : 2 * n] += self.kd * Mb
        else:
            dm = np.empty((n, 2 * n))
            dm[:, :n] = d_outer
            dm[:, n : 2 * n] = self.kd * Mb
        if self.uses_bias:
            dn_dq, dn_ddq = self.model.bias_jacobian(q, dq)
            dm[:, :n] -= dn_dq
            dm[:, n : 2 * n] -= dn_ddq
        R = form.T.copy()  # d tau/dy
        R[:, : dm.shape[1]] += dm
        plant_tau = self._plant_torque(lin, applied)
        da_dq, da_ddq, M_inv = acceleration_jacobian(self.plant, q, dq, plant_tau, t)
        if applied is None:
            d_acc = M_inv.dot(R)  # d q''/dy with q = qd - e1, q' = qd' - e2
            J = self._jac_lin.copy()
        else:  # the plant sees tau_a, not tau; tau_a' = (tau - tau_a) / T_a
            d_acc = np.zeros((n, self.n_states))
            d_acc[:, N0:] = M_inv
            J = np.zeros((self.n_states, self.n_states))
            J[:N0, :N0] = self._jac_lin
            J[N0:, :N0] = self._lag[:, None] * R
            J[N0:, N0:] = np.diag(-self._lag)
        d_acc[:, :n] -= da_dq
        d_acc[:, n : 2 * n] -= da_ddq
        J[n : 2 * n] -= d_acc
        values = {"acc": d_acc}
        if self._uses_p:
            Mb_inv = _spd_solve(Mb, self._eye, t)
            p = Mb_inv.dot(lin[rows.w])  # M-bar^-1 W y
            dp = Mb_inv.dot(self._W_head)  # the columns up to W's last nonzero one
            dp[:, :n] += Mb_inv.dot(self.model.inertia_jacobian(q, p))
            values["p"] = dp
        for name, span, block in self._jacobian_terms:
            if name == "m":  # A = A_0 + G_m T: (A_0 + G_m d tau/dy) in dm/dy's columns
                width = dm.shape[1]
                np.add(self._A0, block.dot(R[:, :width]), out=J[span, :width])
            else:
                d = values[name]
                J[span, : d.shape[1]] += d if block is None else block.dot(d)
        return J


class _Rows(NamedTuple):
    """Row blocks of :meth:`GenericClosedLoop._affine_map`'s ``L``."""

    check: slice
    torques: slice
    tau: slice
    plant_tau: slice
    q: slice
    dq: slice
    u: slice
    w: slice
    f: slice


def _spd_solve(A: np.ndarray, B: np.ndarray, t: float) -> np.ndarray:
    """``A^-1 B`` by Cholesky (``dposv``; measured for the Panda's 7 x 7 ``M-bar``: 48k -> 18k
    instructions against ``np.linalg.inv``); :class:`DivergenceError` at ``t`` when ``A`` is
    not positive definite."""
    _, x, info = dposv(A, B)
    if info != 0:
        raise DivergenceError(t, "an inertia matrix is not positive definite")
    return x


def acceleration_jacobian(
    arm: Manipulator, q: np.ndarray, dq: np.ndarray, torque: np.ndarray, t: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(d q''/dq, d q''/dq', M^-1)`` of an arm's forward dynamics at ``(q, q', torque)``.

    By the arm's own ``acceleration_jacobian`` when it has one (:class:`~imdob.plant.urdf.
    UrdfArm`: one ``computeABADerivatives`` in place of ``aba``, two
    ``computeRNEADerivatives``, ``crba`` and a Cholesky solve; measured: the Panda's closed-loop
    Jacobian 583k -> 451k instructions), else from the :class:`~imdob.plant.base.Manipulator`
    protocol: ``d q''/dx = -M^-1 (dN/dx + d(M q'')/dx)`` at the acceleration ``q''`` there.

    Parameters
    ----------
    arm : Manipulator
    q, dq, torque : ndarray
        ``(n,)`` each.
    t : float
        For the :class:`DivergenceError` of an ``M`` that is not positive definite.

    Returns
    -------
    tuple of ndarray
        Each ``(n, n)``.
    """
    own = getattr(arm, "acceleration_jacobian", None)
    if own is not None:
        return own(q, dq, torque)
    M_inv = _spd_solve(arm.inertia(q), np.eye(arm.n), t)
    dn_dq, dn_ddq = arm.bias_jacobian(q, dq)
    d_dq = -M_inv.dot(dn_dq + arm.inertia_jacobian(q, arm.acceleration(q, dq, torque)))
    return d_dq, -M_inv.dot(dn_ddq), M_inv
