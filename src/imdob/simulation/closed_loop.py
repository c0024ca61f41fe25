"""The fused 2-link closed loop, the fast paths of the simulator, and the run limits.

:class:`FusedClosedLoop` compiles the 2-link arm of Section V, the computed-torque outer loop
and the paper's observer or Chen's (:mod:`imdob.observer.internal_model`,
:mod:`imdob.observer.chen`) into a scalar right-hand side with an analytic Jacobian. It is a
*fast path* (:data:`FAST_PATHS`): the simulator uses it where it is registered for the plant's
type and the observer's name, and :class:`~imdob.simulation.generic_loop.GenericClosedLoop`,
which runs any registered observer on any arm from its law in error coordinates, everywhere
else; the tests check that both agree. Its states are the generic loop's *error
coordinates*,

    y = (e1, e2, y_c),   e1 = qd - q,   e2 = qd' - q',

with the observer state shifted the same way (``s = qd' - zeta`` for the proposed controller,
``z~ = z + X qd'`` for Chen's), so the small quantities every metric is about are integrated
to the absolute tolerance itself rather than to ``rtol * |q|``. The filter states (``eta``
or ``chi``) are kept as they are. The laws, simplified only where the algebra is exact:

* proposed controller: ``tau = tau_r - tau_p-hat + C x = M-bar v + (mu/sigma)(zeta - q') + C x``
  (``N-bar`` cancels), ``v = qd'' + kp e1 + kd e2``;
* Chen's observer: ``z' = -L z + L(N-bar - tau - X q') = -L M-bar v = -X v`` once
  ``tau = tau_r - z - X q'`` is substituted, so ``z~' = -X (kp e1 + kd e2)``.

The same code evaluates the torque on a whole sample grid (``numpy`` in place of ``math``), so
the recorded ``tau`` is exactly the one integrated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType, ModuleType

import numpy as np

from imdob.errors import InputError, require_positive
from imdob.observer import OBSERVERS, ChenObserver, InternalModelObserver, Observer
from imdob.plant.base import Manipulator
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import Signal


@dataclass(frozen=True)
class RunLimits:
    """Physical sanity bounds of a run: outside them the closed loop has diverged.

    Each bound is per joint and far beyond anything a working loop of an arm reaches (the
    paper's runs stay below 0.7 rad of error, 0.5 rad/s of rate error and 34 N m); a value
    that is not finite is outside every bound.

    Attributes
    ----------
    angle_error : float
        ``|qd_i - q_i|`` [rad]; default ``4 pi``: two full turns, the angles are spinning.
    rate_error : float
        ``|qd_i' - q_i'|`` [rad/s]; default ``1e3``.
    torque : float
        ``|tau_i|`` [N m], the controller's output; default ``1e5``.
    """

    angle_error: float = 4 * math.pi
    rate_error: float = 1e3
    torque: float = 1e5

    def __post_init__(self) -> None:
        for name in ("angle_error", "rate_error", "torque"):
            require_positive(f"limits.{name}", getattr(self, name))

    def violation(
        self, e: Sequence[float], de: Sequence[float], tau: Sequence[float]
    ) -> str | None:
        """What leaves its bound at one instant, as ``"|qd1 - q1| exceeded 12.57 rad (2 turns)"``.

        Parameters
        ----------
        e, de, tau : sequence of float
            Per joint: ``qd - q`` [rad], ``qd' - q'`` [rad/s], ``tau`` [N m].

        Returns
        -------
        str or None
            ``None`` when every value is within its bound.
        """
        found = self.first_violation(*(np.asarray(x, dtype=float)[:, None] for x in (e, de, tau)))
        return None if found is None else found[1]

    def first_violation(
        self, e: np.ndarray, de: np.ndarray, tau: np.ndarray
    ) -> tuple[int, str] | None:
        """The first sample outside the limits and what leaves them there.

        Parameters
        ----------
        e, de, tau : ndarray, shape (n, K)
            Per joint and sample: ``qd - q`` [rad], ``qd' - q'`` [rad/s], ``tau`` [N m].

        Returns
        -------
        (int, str) or None
            The sample and the first quantity (angle, rate, torque; lowest joint first) out of
            bounds there; ``None`` when every sample is within the limits.
        """
        checks = (
            ("|qd{i} - q{i}|", e, self.angle_error, "rad"),
            ("|qd{i}' - q{i}'|", de, self.rate_error, "rad/s"),
            ("|tau{i}|", tau, self.torque, "N m"),
        )
        outside = [~(np.abs(values) <= bound) for _, values, bound, _ in checks]  # NaN too
        bad = np.any(np.concatenate(outside), axis=0)
        if not bad.any():
            return None
        k = int(np.argmax(bad))
        (label, values, bound, unit), out = next(
            (check, out) for check, out in zip(checks, outside, strict=True) if out[:, k].any()
        )
        i = int(np.argmax(out[:, k]))
        name = label.format(i=i + 1)
        if not np.isfinite(values[i, k]):
            return k, f"{name} is not finite"
        turns = f" ({bound / (2 * math.pi):.3g} turns)" if unit == "rad" else ""
        return k, f"{name} exceeded {bound:.4g} {unit}{turns}"

    def to_dict(self) -> dict[str, float]:
        """JSON-ready."""
        return dataclasses.asdict(self)


class DivergenceError(ArithmeticError):
    """Raised inside the right-hand side when the state leaves the :class:`RunLimits`."""

    def __init__(self, t: float, reason: str) -> None:
        self.t = float(t)
        self.reason = reason
        super().__init__(reason)


class _Signals:
    """Two per-joint sums of sinusoids compiled to tuples (``offset``, ``((A, w, phi), ...)``)."""

    def __init__(self, signals: Sequence[Signal] | None) -> None:
        if signals is None:
            signals = (Signal(0.0), Signal(0.0))
        self.terms = tuple(
            (s.offset, tuple((x.amplitude, x.frequency, x.phase) for x in s.sinusoids))
            for s in signals
        )

    def value(self, t: float | np.ndarray, lib: ModuleType) -> list:
        """Values at ``t`` per joint."""
        sin = lib.sin
        out = []
        for offset, sinusoids in self.terms:
            value = offset
            for a, w, phi in sinusoids:
                value = value + a * sin(w * t + phi)
            out.append(value)
        return out

    def derivatives(self, t: float | np.ndarray, lib: ModuleType) -> list:
        """``[x, x', x'']`` per joint."""
        sin, cos = lib.sin, lib.cos
        out = []
        for offset, sinusoids in self.terms:
            x, dx, ddx = offset, 0.0, 0.0
            for a, w, phi in sinusoids:
                s, c = sin(w * t + phi), cos(w * t + phi)
                x, dx, ddx = x + a * s, dx + a * w * c, ddx - a * w * w * s
            out.append((x, dx, ddx))
        return out


class FusedClosedLoop:
    """Plant (2-link arm) + observer + reference + disturbance as ``y' = f(t, y)``.

    Parameters
    ----------
    plant : Manipulator
        The arm the torque acts on (``actual``, or ``nominal`` for the paper's ``q-bar`` run):
        a :class:`TwoLinkArm` (another arm is a one-line :class:`InputError`).
    observer : InternalModelObserver or ChenObserver or None
        The paper's observer, Chen's, or ``None`` for computed torque alone; any other
        observer has no fused path (one-line :class:`InputError`: use the generic loop).
    model : Manipulator
        The controller's nominal arm (``M-bar``, ``N-bar``), a :class:`TwoLinkArm`.
    kp, kd : float
        Gains of the outer loop (eq. 4).
    reference : sequence of Signal
        ``qd`` per joint.
    disturbance : sequence of Signal, optional
        ``tau_d`` per joint (default: none).
    limits : RunLimits, optional
        Default :class:`RunLimits`. The right-hand side raises :class:`DivergenceError` when
        the tracking error, its rate or the torque leaves them (or is not finite).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> s = load_scenario()
    >>> loop = FusedClosedLoop(s.arm("actual"), s.observer("proposed"), s.arm("nominal"),
    ...                        s.kp, s.kd, s.reference, s.disturbance)
    >>> y0 = loop.initial_state(np.array(s.q0), np.array(s.dq0))
    >>> loop.rhs(0.0, y0).shape, loop.jacobian(0.0, y0).shape
    ((20,), (20, 20))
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
    ) -> None:
        if not isinstance(plant, TwoLinkArm) or not isinstance(model, TwoLinkArm):
            raise InputError.rule("plant and model", "be TwoLinkArm instances", type(plant))
        if observer is not None:
            OBSERVERS.check_instance(observer)
            if type(observer) not in (InternalModelObserver, ChenObserver):  # not a subclass
                raise InputError.rule(
                    "observer", "have a fused 2-link path (proposed, chen or None)", observer.name
                )
        self.plant, self.model, self.observer = plant, model, observer
        self.kp, self.kd = float(kp), float(kd)
        self.reference = _Signals(reference)
        self.disturbance = _Signals(disturbance)
        self.limits = RunLimits() if limits is None else limits
        self._plant_c = (plant.d1, plant.d3, plant.h, plant.k1, plant.k2)
        self._model_c = (model.d1, model.d3, model.h, model.k1, model.k2)
        if isinstance(observer, InternalModelObserver):
            self._setup_proposed(observer)
        elif isinstance(observer, ChenObserver):
            self._setup_chen(observer)
        else:
            self.kind, self.n_obs, self.uses_bias = "ct", 0, True
        self.n_states = 4 + self.n_obs
        self._jac0 = self._constant_jacobian()

    @staticmethod
    def supports(observer: Observer | None) -> bool:
        """Whether this loop is written for ``observer``: computed torque, Chen's, and the
        internal-model observer with one ``mu`` for both joints."""
        return not isinstance(observer, InternalModelObserver) or observer.uniform_gain is not None

    # ------------------------------------------------------------------ set-up
    def _setup_proposed(self, c: InternalModelObserver) -> None:
        A, B, C = c.filter_matrices()
        nu = A.shape[0]
        shift, a = (A[0, 1] if nu > 1 else 1.0), -A[:, 0].copy()
        companion = shift * np.eye(nu, k=1) - np.outer(a, np.eye(nu)[0])
        if not (np.array_equal(A, companion) and np.array_equal(C[0], np.eye(nu)[0])):
            raise InputError("the internal-model filter must be in observable canonical form")
        self.kind, self.n_obs, self.uses_bias = "proposed", 2 + 2 * nu, False
        if c.uniform_gain is None:
            raise InputError(
                "the fused 2-link loop needs one mu for both joints (per-joint gains "
                "run on the generic loop)"
            )
        self.nu, self.gain = nu, c.uniform_gain
        self._filter = (float(shift), tuple(a.tolist()), tuple(B[:, 0].tolist()))
        self._A, self._B = A, B[:, 0].copy()

    def _setup_chen(self, c: ChenObserver) -> None:
        self.kind, self.n_obs, self.uses_bias = "chen", 2, True
        self.X = c.gain(2)
        self._X = tuple(self.X.ravel().tolist())

    def _constant_jacobian(self) -> np.ndarray:
        J = np.zeros((self.n_states, self.n_states))
        J[0, 2] = J[1, 3] = 1.0
        if self.kind == "proposed":
            for i in range(2):
                k = 6 + i * self.nu
                J[k : k + self.nu, k : k + self.nu] = self._A
        elif self.kind == "chen":
            J[4:6, 0:2] = -self.kp * self.X
            J[4:6, 2:4] = -self.kd * self.X
        return J

    # ------------------------------------------------------------------ coordinates
    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``y(0)`` for the arm at ``(q0, q0')`` and the observer's own initial state
        (:class:`~imdob.observer.base.ErrorForm`'s ``x_c(0) = I_q q(0) + I_dq q'(0)``)."""
        q0, dq0 = np.asarray(q0, float), np.asarray(dq0, float)
        if self.observer is None:
            return self.to_error_coordinates(0.0, q0, dq0, np.zeros(0))
        form = self.observer.error_form(2, self.kp, self.kd)
        return self.to_error_coordinates(0.0, q0, dq0, form.I_q @ q0 + form.I_dq @ dq0)

    def to_error_coordinates(
        self, t: float, q: np.ndarray, dq: np.ndarray, xc: np.ndarray
    ) -> np.ndarray:
        """``y`` from the paper's variables ``(q, q', x_c)`` at time ``t`` (one sample)."""
        (r1, dr1, _), (r2, dr2, _) = self.reference.derivatives(t, math)
        head = [r1 - q[0], r2 - q[1], dr1 - dq[0], dr2 - dq[1]]
        xc = np.asarray(xc, dtype=float)
        if self.kind == "proposed":
            head += [dr1 - xc[0], dr2 - xc[1]]
            return np.concatenate([head, xc[2:]])
        if self.kind == "chen":
            return np.array(head + (xc + self.X @ np.array([dr1, dr2])).tolist())
        return np.array(head)

    def from_error_coordinates(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The paper's variables on a grid: ``Y`` is ``(n_states, K)``; arrays are ``(2, K)``.

        Returns ``q``, ``dq``, ``qd``, ``e`` (``= qd - q``), ``tau``, ``tau_d`` and the
        controller states (``zeta`` and ``eta``/``chi`` of shape ``(2, nu, K)``, or ``z``).
        """
        rows = list(Y)
        ref = self.reference.derivatives(t, np)
        qd = np.array([ref[0][0], ref[1][0]])
        dqd = np.array([ref[0][1], ref[1][1]])
        e, de = np.array(rows[0:2]), np.array(rows[2:4])
        tau1, tau2, _ = self._torque(t, rows, ref, np)
        out = {
            "q": qd - e,
            "dq": dqd - de,
            "qd": qd,
            "e": e,
            "tau": np.array([tau1, tau2]),
            "tau_d": np.array([v + np.zeros_like(t) for v in self.disturbance.value(t, np)]),
        }
        if self.kind == "proposed":
            out["zeta"] = dqd - np.array(rows[4:6])
            label = self.observer.filter_state_name  # type: ignore[union-attr]
            out[label] = Y[6:].reshape(2, self.nu, -1)
        elif self.kind == "chen":
            out["z"] = np.array(rows[4:6]) - self.X @ dqd
        return out

    def tolerance_scale(self, torque_scale: float) -> np.ndarray:
        """Per-state factor of ``atol``: 1 for angles and rates, ``torque_scale`` for torques.

        The filter states carry the realization's scaling (``chi = sigma Delta^-1 eta``), so both
        realizations are integrated to the same accuracy in ``eta`` units.
        """
        scale = np.ones(self.n_states)
        if self.kind == "proposed":
            per_joint = self.observer.filter_state_scale()  # type: ignore[union-attr]
            scale[6:] = torque_scale * np.tile(per_joint, 2)
        elif self.kind == "chen":
            scale[4:] = torque_scale
        return scale

    # ------------------------------------------------------------------ evaluation
    def _torque(self, t, y, ref, lib):
        """``(tau1, tau2, parts)`` for states ``y`` (a list of scalars or of arrays)."""
        (r1, dr1, ddr1), (r2, dr2, ddr2) = ref
        e11, e12, e21, e22 = y[0], y[1], y[2], y[3]
        q1, q2 = r1 - e11, r2 - e12
        w1, w2 = dr1 - e21, dr2 - e22
        c2 = lib.cos(q2)
        v1 = ddr1 + self.kp * e11 + self.kd * e21
        v2 = ddr2 + self.kp * e12 + self.kd * e22
        d1b, d3b, hb, k1b, k2b = self._model_c
        mb12 = hb * c2 + d3b
        mb11 = d1b + hb * c2 + mb12
        tau1 = mb11 * v1 + mb12 * v2
        tau2 = mb12 * v1 + d3b * v2
        if self.uses_bias:
            hs = hb * lib.sin(q2)
            g2 = k2b * lib.cos(q1 + q2)
            tau1 = tau1 - hs * (2 * w1 * w2 + w2 * w2) + k1b * lib.cos(q1) + g2
            tau2 = tau2 + hs * w1 * w1 + g2
        if self.kind == "proposed":
            u1, u2 = e21 - y[4], e22 - y[5]  # zeta - q'
            tau1 = tau1 + self.gain * u1 + y[6]
            tau2 = tau2 + self.gain * u2 + y[6 + self.nu]
        elif self.kind == "chen":
            x11, x12, x21, x22 = self._X
            tau1 = tau1 - y[4] + x11 * e21 + x12 * e22  # -d-hat = -(z~ - X e2)
            tau2 = tau2 - y[5] + x21 * e21 + x22 * e22
        return tau1, tau2, (q1, q2, w1, w2, c2, v1, v2, mb11, mb12)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``y' = f(t, y)``; raises :class:`DivergenceError` outside the :class:`RunLimits`."""
        vals = y.tolist()
        ref = self.reference.derivatives(t, math)
        dist1, dist2 = self.disturbance.value(t, math)
        tau1, tau2, (q1, q2, w1, w2, c2, _, _, mb11, mb12) = self._torque(t, vals, ref, math)
        d1, d3, h, k1, k2 = self._plant_c
        hs = h * math.sin(q2)
        g2 = k2 * math.cos(q1 + q2)
        f1 = tau1 + dist1 + hs * (2 * w1 * w2 + w2 * w2) - k1 * math.cos(q1) - g2
        f2 = tau2 + dist2 - hs * w1 * w1 - g2
        m12 = h * c2 + d3
        m11 = d1 + h * c2 + m12
        det = m11 * d3 - m12 * m12
        a1 = (d3 * f1 - m12 * f2) / det
        a2 = (m11 * f2 - m12 * f1) / det
        e21, e22 = vals[2], vals[3]
        lim = self.limits
        if not (
            abs(vals[0]) <= lim.angle_error
            and abs(vals[1]) <= lim.angle_error
            and abs(e21) <= lim.rate_error
            and abs(e22) <= lim.rate_error
            and abs(tau1) <= lim.torque
            and abs(tau2) <= lim.torque
        ):
            raise DivergenceError(t, str(lim.violation(vals[0:2], vals[2:4], (tau1, tau2))))
        out = [e21, e22, ref[0][2] - a1, ref[1][2] - a2]
        if self.kind == "proposed":
            out += self._proposed_rates(vals, ref, tau1, tau2, mb11, mb12)
        elif self.kind == "chen":
            x11, x12, x21, x22 = self._X
            p1 = self.kp * vals[0] + self.kd * e21
            p2 = self.kp * vals[1] + self.kd * e22
            out += [-(x11 * p1 + x12 * p2), -(x21 * p1 + x22 * p2)]
        return np.array(out)

    def _proposed_rates(self, y, ref, tau1, tau2, mb11, mb12) -> list[float]:
        """``s' = qd'' + (mu/sigma) M-bar^-1 (zeta - q')`` and the two companion filters."""
        u1, u2 = y[2] - y[4], y[3] - y[5]
        d3b = self._model_c[1]
        g = self.gain / (mb11 * d3b - mb12 * mb12)
        out = [ref[0][2] + g * (d3b * u1 - mb12 * u2), ref[1][2] + g * (mb11 * u2 - mb12 * u1)]
        shift, a, b = self._filter
        nu = self.nu
        for start, tau in ((6, tau1), (6 + nu, tau2)):
            x = y[start : start + nu]
            x0 = x[0]
            out += [shift * x[k + 1] - a[k] * x0 + b[k] * tau for k in range(nu - 1)]
            out.append(-a[nu - 1] * x0 + b[nu - 1] * tau)
        return out

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """Analytic ``df/dy`` (chain rule through ``M``, ``N``, ``M-bar``, ``N-bar``)."""
        vals = y.tolist()
        ref = self.reference.derivatives(t, math)
        _, _, (q1, q2, w1, w2, _, v1, v2, _, _) = self._torque(t, vals, ref, math)
        q, w = np.array([q1, q2]), np.array([w1, w2])
        Mb, dMb = self.model.inertia(q), self.model.inertia_derivative(q)
        M_inv, dM = _inverse_2x2(self.plant.inertia(q)), self.plant.inertia_derivative(q)
        f = self.rhs(t, y)
        acc = np.array([ref[0][2] - f[2], ref[1][2] - f[3]])  # q'' = qd'' - e2'
        # T = d tau / dy; q = qd - e1 and q' = qd' - e2 flip the signs of plant-side partials.
        T = np.zeros((2, self.n_states))
        T[:, 0:2] = self.kp * Mb
        T[:, 1] -= dMb @ np.array([v1, v2])
        T[:, 2:4] = self.kd * Mb
        if self.uses_bias:
            dn_dq, dn_dw = self.model.bias_jacobian(q, w)
            T[:, 0:2] -= dn_dq
            T[:, 2:4] -= dn_dw
        if self.kind == "proposed":
            T[:, 2:4] += self.gain * _EYE2
            T[:, 4:6] = -self.gain * _EYE2
            T[0, 6] = T[1, 6 + self.nu] = 1.0
        elif self.kind == "chen":
            T[:, 2:4] += self.X
            T[:, 4:6] = -_EYE2
        dn_dq, dn_dw = self.plant.bias_jacobian(q, w)
        R = T.copy()
        R[:, 0:2] += dn_dq
        R[:, 1] += dM @ acc
        R[:, 2:4] += dn_dw
        J = self._jac0.copy()
        J[2:4] = -(M_inv @ R)
        if self.kind == "proposed":
            Mb_inv = _inverse_2x2(Mb)
            u = np.array([vals[2] - vals[4], vals[3] - vals[5]])
            J[4:6, 1] = self.gain * (Mb_inv @ (dMb @ (Mb_inv @ u)))
            J[4:6, 2:4] = self.gain * Mb_inv
            J[4:6, 4:6] = -self.gain * Mb_inv
            nu = self.nu
            J[6 : 6 + nu] += self._B[:, None] * T[0]
            J[6 + nu : 6 + 2 * nu] += self._B[:, None] * T[1]
        return J


_EYE2 = np.eye(2)


def _inverse_2x2(m: np.ndarray) -> np.ndarray:
    """Inverse of a 2x2 matrix by the adjugate (the inertia matrices are well conditioned)."""
    (a, b), (c, d) = m.tolist()
    det = a * d - b * c
    return np.array([[d / det, -b / det], [-c / det, a / det]])


#: The fast paths of :func:`imdob.simulation.simulate.simulate`: ``(plant type, observer name
#: or None for computed torque)`` -> a loop class with :class:`FusedClosedLoop`'s signature,
#: used when the controller's model is of the plant's type too; every other pair runs on
#: :class:`~imdob.simulation.generic_loop.GenericClosedLoop`. Each entry is tested against
#: the generic loop (``tests/simulation/test_generic_loop.py``).
FAST_PATHS: Mapping[tuple[type, str | None], type[FusedClosedLoop]] = MappingProxyType(
    {
        (TwoLinkArm, None): FusedClosedLoop,
        (TwoLinkArm, "proposed"): FusedClosedLoop,
        (TwoLinkArm, "chen"): FusedClosedLoop,
    }
)
