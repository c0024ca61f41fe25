"""The closed loop plant + controller as an ODE for any ``n``-joint arm, with analytic Jacobian.

:class:`GenericClosedLoop` is :class:`~imdob.simulation.closed_loop.FusedClosedLoop` for any
:class:`~imdob.plant.base.Manipulator` (the paper's arm, a URDF arm on Pinocchio): the same
states, laws, methods and tolerance rules, written with ``(n,)`` vectors instead of the 2-link
arm's scalars. The states are error coordinates,

    y = (e1, e2, y_c),   e1 = qd - q,   e2 = qd' - q'   (each ``(n,)``),

with ``y_c = (s, x^1, ..., x^n)``, ``s = qd' - zeta``, for the proposed controller (``x^i`` the
filter state of joint ``i``, ``eta^i`` or ``chi^i``, joint-major), ``y_c = z~ = z + X qd'`` for
Chen's observer and nothing for computed torque. The laws of :mod:`imdob.controllers`, with the
same exact simplifications:

* proposed: ``tau = M-bar v + (mu/sigma)(zeta - q') + (I_n ⊗ C) x`` (``N-bar`` cancels),
  ``s' = qd'' + (mu/sigma) M-bar^-1 (zeta - q')``, ``x^i' = A x^i + B tau^i``;
* Chen: ``tau = M-bar v + N-bar - z~ + X e2``, ``z~' = -X (kp e1 + kd e2)``;
* computed torque: ``tau = M-bar v + N-bar``,

with ``v = qd'' + kp e1 + kd e2``; the plant's acceleration is its forward dynamics
(``Manipulator.acceleration``, ``aba`` on Pinocchio). The Jacobian follows by the chain rule
through ``M``, ``N``, ``M-bar``, ``N-bar`` from the protocol's ``inertia_jacobian`` and
``bias_jacobian``: with ``T = d tau/dy`` and ``q'' = M^-1 (tau + tau_d - N)``,

    d q''/dy = M^-1 T - (d q''/dq, d q''/dq', 0)   (q = qd - e1, q' = qd' - e2),
    d q''/dq = -M^-1 (dN/dq + d(M q'')/dq),   d q''/dq' = -M^-1 dN/dq';

:func:`acceleration_jacobian` takes ``d q''/dq``, ``d q''/dq'`` and ``M^-1`` from the plant in
one call when it offers them (:class:`~imdob.plant.urdf.UrdfArm`, ``computeABADerivatives``).

Speed: a run costs some 7000 right-hand sides and 450 Jacobians (the Panda's, at the
scenario's tolerances), each a few dozen NumPy and Pinocchio calls whose Python-side overhead
(about 4k instructions each) outweighs their arithmetic. So every part of ``f`` that is affine
in ``y`` is one matrix-vector product (:meth:`GenericClosedLoop._affine_map`), the reference and
disturbance one product with a basis of cosines and sines (:class:`SignalBank`), and the
nonlinear parts enter ``f`` by one more product. Measured on the Panda with a payload, proposed
controller, sigma = 0.01 (callgrind, instructions per call): ``rhs`` 225k -> 139k,
``jacobian`` 747k -> 451k, :meth:`GenericClosedLoop.from_error_coordinates` 371M -> 214M.

The object has the interface :func:`imdob.simulation.simulate.simulate` integrates
(``rhs``, ``jacobian``, ``initial_state``, ``tolerance_scale``,
``from_error_coordinates``, ``n_obs``), so either loop can be handed to the same integrator;
:class:`~imdob.simulation.closed_loop.DivergenceError` is raised the same way.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from imdob.controllers import AnyController, ChenNDOB, ComputedTorque, InternalModelDOB
from imdob.errors import InputError
from imdob.plant.base import Manipulator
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


class GenericClosedLoop:
    """Plant (any Manipulator) + controller + reference + disturbance as ``y' = f(t, y)``.

    Parameters
    ----------
    plant : Manipulator
        The arm the torque acts on (``actual``, or ``nominal`` for the paper's ``q-bar`` run).
    controller : ComputedTorque or InternalModelDOB or ChenNDOB
        Its model must have as many joints as the plant.
    reference : sequence of Signal
        ``qd`` per joint.
    disturbance : sequence of Signal, optional
        ``tau_d`` per joint (default: none).
    limits : RunLimits, optional
        Default ``RunLimits()``. The right-hand side raises :class:`DivergenceError` when a
        joint's tracking error, its rate or its torque leaves them (or is not finite).

    Examples
    --------
    The paper's arm under Chen's observer: ``y = (e1, e2, z~)``, six states.

    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> chen = GenericClosedLoop(paper.arm("actual"), ChenNDOB.from_scenario(paper),
    ...                          paper.reference, paper.disturbance)
    >>> chen.n_states, chen.jacobian(1.0, np.zeros(6)).shape
    (6, (6, 6))
    """

    def __init__(
        self,
        plant: Manipulator,
        controller: AnyController,
        reference: Sequence[Signal],
        disturbance: Sequence[Signal] | None = None,
        *,
        limits: RunLimits | None = None,
    ) -> None:
        outer = controller if isinstance(controller, ComputedTorque) else controller.outer
        self.plant, self.model, self.controller = plant, outer.model, controller
        n = self.n = plant.n
        if self.model.n != n:
            raise InputError.rule("controller model", f"have the plant's {n} joints", self.model.n)
        if len(reference) != n:
            raise InputError.rule("reference", f"have one entry per joint ({n})", len(reference))
        disturbance = [Signal(0.0)] * n if disturbance is None else list(disturbance)
        if len(disturbance) != n:
            raise InputError.rule(
                "disturbance", f"have one entry per joint ({n})", len(disturbance)
            )
        self.kind = controller.name
        self.kp, self.kd = float(outer.kp), float(outer.kd)
        # rows (qd, qd', qd'', tau_d) over the basis; _affine_map folds them into L
        self.drive = SignalBank([(reference, 0), (reference, 1), (reference, 2), (disturbance, 0)])
        self.limits = RunLimits() if limits is None else limits
        lim = self.limits
        # e1, e2, tau; a list, compared in Python (measured: 12k -> 8k instructions per check
        # against np.abs, <= and count_nonzero)
        self._bounds = np.repeat([lim.angle_error, lim.rate_error, lim.torque], n).tolist()
        self.uses_bias = not isinstance(controller, InternalModelDOB)
        if isinstance(controller, InternalModelDOB):
            A, B, C = controller.filter_matrices()
            self.nu = A.shape[0]
            self.gain = controller.mu / controller.sigma
            # all joints' filters: x' = (I_n ⊗ A) x + (I_n ⊗ B) tau, output (I_n ⊗ C) x
            eye = np.eye(n)
            self._A, self._B, self._C = np.kron(eye, A), np.kron(eye, B), np.kron(eye, C)
            self.n_obs = n * (1 + self.nu)
        elif isinstance(controller, ChenNDOB):
            self.X = np.asarray(controller.gain, dtype=float)
            self.n_obs = n
        else:
            self.n_obs = 0
        self.n_states = 2 * n + self.n_obs
        self._jac_lin, self._torque0 = self._linear_parts()
        self._affine, self._rows = self._affine_map()
        self._eye = np.eye(n)
        if isinstance(controller, InternalModelDOB):
            self._G = self._nonlinear_map()

    def _linear_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """The parts of ``df/dy`` and of ``T = d tau/dy`` that do not depend on the state.

        The observer's part of the torque is linear in ``y``: it is ``T0 y`` with this ``T0``
        (``(mu/sigma)(e2 - s) + (I_n ⊗ C) x`` or ``X e2 - z~``). The ``df/dy`` is that of the
        affine part of ``f``: ``(I_n ⊗ A) + (I_n ⊗ B) T0`` in the filter rows.
        """
        n, N = self.n, self.n_states
        J, T = np.zeros((N, N)), np.zeros((n, N))
        eye = np.eye(n)
        J[:n, n : 2 * n] = eye
        if isinstance(self.controller, InternalModelDOB):
            T[:, n : 2 * n] = self.gain * eye
            T[:, 2 * n : 3 * n] = -self.gain * eye
            T[:, 3 * n :] = self._C
            J[3 * n :, 3 * n :] = self._A
            J[3 * n :] += self._B @ T
        elif isinstance(self.controller, ChenNDOB):
            J[2 * n :, :n] = -self.kp * self.X
            J[2 * n :, n : 2 * n] = -self.kd * self.X
            T[:, n : 2 * n] = self.X
            T[:, 2 * n :] = -eye
        return J, T

    def _affine_map(self) -> tuple[np.ndarray, _Rows]:
        """``L`` and its row blocks: every quantity of :meth:`_evaluate` that is affine in ``y``
        is a block of ``L (y, basis(t))``, so one matrix-vector product replaces a dozen small
        NumPy operations per evaluation.

        The blocks (:class:`_Rows`): ``(e1, e2, T0 y)``, what the run limits bound, then
        ``T0 y + tau_d`` (so that one addition of the model torque completes the controller's
        and the plant's torque); ``q``, ``q'``, ``v``; ``w = (mu/sigma)(zeta - q') =
        (mu/sigma)(e2 - s)`` for the proposed controller; the affine part of ``f``. Entries
        are exact copies where ``L`` has a single 1 in a row (``e1``, ``e2``).
        """
        n, N = self.n, self.n_states
        S = self.drive.matrix  # rows (qd, qd', qd'', tau_d) over the basis
        qd, dqd, ddqd, taud = (S[k * n : (k + 1) * n] for k in range(4))
        e1, e2, none = np.eye(n, N), np.eye(n, N, n), np.zeros_like(qd)
        f_drive = np.zeros((N, S.shape[1]))
        f_drive[n : 2 * n] = ddqd  # e2' = qd'' - q''
        blocks = [
            (e1, none),
            (e2, none),
            (self._torque0, none),
            (self._torque0, taud),
            (-e1, qd),
            (-e2, dqd),
            (self.kp * e1 + self.kd * e2, ddqd),
        ]
        if isinstance(self.controller, InternalModelDOB):
            f_drive[2 * n : 3 * n] = ddqd  # s' = qd'' + M-bar^-1 w
            blocks.append((self.gain * (e2 - np.eye(n, N, 2 * n)), none))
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
            v=slice(6 * n, 7 * n),
            w=slice(7 * n, w_end),
            f=slice(w_end, None),
        )
        return L, rows

    def _nonlinear_map(self) -> np.ndarray:
        """``G`` with ``f = (affine part) + G (q'', M-bar^-1 w, M-bar v)`` for the proposed
        controller: ``-I`` into ``e2'``, ``I`` into ``s'``, ``I_n ⊗ B`` into the filters (one
        product in place of three updates; measured: 27k -> 19k instructions)."""
        n, N = self.n, self.n_states
        G = np.zeros((N, 3 * n))
        G[n : 2 * n, :n] = -np.eye(n)
        G[2 * n : 3 * n, n : 2 * n] = np.eye(n)
        G[3 * n :, 2 * n :] = self._B
        return G

    # ------------------------------------------------------------------ coordinates
    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``y(0)`` for the arm at ``(q0, q0')`` and the controller's own initial state."""
        q0, dq0 = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
        xc = self.controller.initial_state(q0, dq0)
        return self.to_error_coordinates(0.0, q0, dq0, xc)

    def to_error_coordinates(
        self, t: float, q: np.ndarray, dq: np.ndarray, xc: np.ndarray
    ) -> np.ndarray:
        """``y`` from the paper's variables ``(q, q', x_c)`` at time ``t`` (one sample)."""
        n = self.n
        drive = self.drive.evaluate(t)
        r, dr = drive[:n], drive[n : 2 * n]
        xc = np.asarray(xc, dtype=float)
        head = [r - q, dr - dq]
        if isinstance(self.controller, InternalModelDOB):
            head += [dr - xc[:n], xc[n:]]
        elif isinstance(self.controller, ChenNDOB):
            head.append(xc + self.X @ dr)
        return np.concatenate(head)

    def from_error_coordinates(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The paper's variables on a grid: ``Y`` is ``(n_states, K)``; arrays are ``(n, K)``.

        Returns ``q``, ``dq``, ``qd``, ``e`` (``= qd - q``), ``tau``, ``tau_d`` and the
        controller states (``zeta`` and ``eta``/``chi`` of shape ``(n, nu, K)``, or ``z``). The
        torque is :meth:`_model_torques` plus ``T0 Y``, as in :meth:`rhs`.
        """
        n, rows = self.n, self._rows
        basis = self.drive.basis(t)
        drive = self.drive.matrix @ basis
        r, dr = drive[:n], drive[n : 2 * n]
        lin = self._affine[: rows.v.stop] @ np.vstack([Y, basis])  # the blocks up to v
        q, dq, v = lin[rows.q], lin[rows.dq], lin[rows.v]
        tau = lin[rows.tau] + self._model_torques(q, dq, v)
        out = {"q": q, "dq": dq, "qd": r, "e": Y[:n], "tau": tau, "tau_d": drive[3 * n :]}
        if isinstance(self.controller, InternalModelDOB):
            out["zeta"] = dr - Y[2 * n : 3 * n]
            out[self.controller.filter_state_name] = Y[3 * n :].reshape(n, self.nu, -1)
        elif isinstance(self.controller, ChenNDOB):
            out["z"] = Y[2 * n :] - self.X @ dr
        return out

    def tolerance_scale(self, torque_scale: float) -> np.ndarray:
        """The factor of ``atol`` per state (the simulator's rule, as for the fused loop).

        ``e1``, ``e2`` and ``s`` get 1; states in N m get ``torque_scale``, times the
        realization's factor for the filter states (``chi = sigma Delta^-1 eta``) so that either
        realization is integrated to one accuracy in ``eta`` units.
        """
        scale = np.ones(self.n_states)
        n = self.n
        if isinstance(self.controller, InternalModelDOB):
            per_joint = self.controller.filter_state_scale()
            scale[3 * n :] = torque_scale * np.tile(per_joint, n)
        elif isinstance(self.controller, ChenNDOB):
            scale[2 * n :] = torque_scale
        return scale

    # ------------------------------------------------------------------ evaluation
    def _model_torques(self, q: np.ndarray, dq: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque's nonlinear part ``M-bar v [+ N-bar]`` (as in :meth:`_evaluate`) at ``K``
        samples, ``(n, K)`` arrays: one ``M-bar`` (and ``N-bar``) per sample, the products in
        one call (measured: 248M -> 172M instructions for the 10001 samples of a Panda run)."""
        qs = q.T.copy()  # contiguous rows
        Mb = np.array([self.model.inertia(x) for x in qs])
        tau = np.einsum("kij,jk->ik", Mb, v)
        if self.uses_bias:
            biases = [self.model.bias(x, w) for x, w in zip(qs, dq.T.copy(), strict=True)]
            tau += np.transpose(biases)
        return tau

    def _evaluate(self, t: float, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """What :meth:`rhs` and :meth:`jacobian` share, the run limits checked: ``L (y,
        basis(t))`` with the torque's nonlinear part ``M-bar v [+ N-bar]`` added to its torque
        blocks, ``q``, ``q'`` (views of it), ``M-bar``, and that part."""
        n, N, rows = self.n, self.n_states, self._rows
        z = np.empty(self._affine.shape[1])
        z[:N] = y
        self.drive.basis(t, out=z[N:])
        lin = self._affine.dot(z)  # ndarray.dot: measured 15k -> 12k instructions against @
        q, dq, v = lin[rows.q], lin[rows.dq], lin[rows.v]
        Mb = self.model.inertia(q)
        model_tau = Mb.dot(v)
        if self.uses_bias:
            model_tau += self.model.bias(q, dq)
        torques = lin[rows.torques].reshape(2, n)  # (tau, tau + tau_d)
        torques += model_tau
        # |x| <= bound for e1, e2, tau; NaN compares False
        if not all(map(operator.le, map(abs, lin[rows.check].tolist()), self._bounds)):
            tau = lin[rows.tau]
            raise DivergenceError(t, str(self.limits.violation(y[:n], y[n : 2 * n], tau)))
        return lin, q, dq, Mb, model_tau

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``y' = f(t, y)``; raises :class:`DivergenceError` outside the :class:`RunLimits`."""
        n, rows = self.n, self._rows
        lin, q, dq, Mb, model_tau = self._evaluate(t, y)
        acc = self.plant.acceleration(q, dq, lin[rows.plant_tau])
        out = lin[rows.f]  # the affine part of f, a fresh array
        if isinstance(self.controller, InternalModelDOB):
            # s' = qd'' + M-bar^-1 w, by Cholesky (M-bar is SPD); x' += (I_n ⊗ B) M-bar v
            _, p, info = dposv(Mb, lin[rows.w])
            if info != 0:
                raise DivergenceError(t, "M-bar(q) is not positive definite")
            out += self._G.dot(np.concatenate((acc, p, model_tau)))
        else:
            out[n : 2 * n] -= acc
        return out

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """Analytic ``df/dy`` (chain rule through ``M``, ``N``, ``M-bar``, ``N-bar``)."""
        n, rows = self.n, self._rows
        lin, q, dq, Mb, _ = self._evaluate(t, y)
        v = lin[rows.v]
        T = np.empty((n, 2 * n))  # d tau/d(e1, e2) less T0's part; the rest of d tau/dy is T0
        T[:, :n] = self.kp * Mb - self.model.inertia_jacobian(q, v)
        T[:, n:] = self.kd * Mb
        if self.uses_bias:
            dn_dq, dn_ddq = self.model.bias_jacobian(q, dq)
            T[:, :n] -= dn_dq
            T[:, n:] -= dn_ddq
        R = self._torque0.copy()  # d tau/dy
        R[:, : 2 * n] += T
        da_dq, da_ddq, M_inv = acceleration_jacobian(self.plant, q, dq, lin[rows.plant_tau], t)
        J = self._jac_lin.copy()
        e2_rows = J[n : 2 * n]  # e2' = qd'' - q''(q, q', tau) with q = qd - e1, q' = qd' - e2
        np.dot(-M_inv, R, out=e2_rows)
        e2_rows[:, :n] += da_dq
        e2_rows[:, n : 2 * n] += da_ddq
        if isinstance(self.controller, InternalModelDOB):
            Mb_inv = _spd_solve(Mb, self._eye, t)
            p = Mb_inv.dot(lin[rows.w])  # M-bar^-1 w
            J[2 * n : 3 * n, :n] = Mb_inv.dot(self.model.inertia_jacobian(q, p))
            J[2 * n : 3 * n, n : 2 * n] = self.gain * Mb_inv
            J[2 * n : 3 * n, 2 * n : 3 * n] = -self.gain * Mb_inv
            J[3 * n :, : 2 * n] = self._B.dot(R[:, : 2 * n])  # (I_n ⊗ B) d tau/d(e1, e2)
        return J


class _Rows(NamedTuple):
    """Row blocks of :meth:`GenericClosedLoop._affine_map`'s ``L``."""

    check: slice
    torques: slice
    tau: slice
    plant_tau: slice
    q: slice
    dq: slice
    v: slice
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
