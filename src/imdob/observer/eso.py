"""The linear extended-state observer of ADRC (Gao's bandwidth parameterisation) as a plug-in.

Per joint the plant is modelled as ``q'' = u + f`` with the nominal input gain ``b0 = M-bar^-1``,
``u = M-bar(q)^-1 (tau - N-bar(q, q'))``, and the total disturbance ``f = M-bar^-1 d`` (``d =
M-bar q'' + N-bar - tau``) as a polynomial of order ``r``, ``f^(r) = 0`` (``r = 1``: the
classical third-order ESO). The extended state ``xi = (q-hat, q-hat', f-hat, f-hat', ...,
f-hat^(r-1))`` (``r + 2`` states per joint, joint-major) obeys

    xi_1' = xi_2 + l_1 (q - xi_1),   xi_2' = xi_3 + u + l_2 (q - xi_1),
    xi_j' = xi_(j+1) + l_j (q - xi_1)  (j = 3..r+1),   xi_(r+2)' = l_(r+2) (q - xi_1),

with the gains of ``(s + omega_o)^(r+2)``: ``l_k = C(r+2, k) omega_o^k`` (every observer pole at
``-omega_o``). ``d-hat = M-bar f-hat`` and ``tau = M-bar (v - f-hat) + N-bar``: the outer loop
``v`` uses the measured ``q``, ``q'`` like every observer of imdob (ADRC would use ``q-hat``,
``q-hat'``; only ``f-hat`` is fed back here, for a like-for-like comparison).

The observer runs in the coordinates ``eps = q-hat - q`` (``eps' = q-hat' - l_1 eps - q'``), in
every aspect: the state is ``(eps, q-hat', f-hat, ..., f-hat^(r-1))`` per joint (joint-major),
starting at ``eps(0) = 0``, ``q-hat'(0) = q'(0)``, ``f-hat^(j)(0) = 0``. Two reasons: the
innovation ``q - q-hat`` times gains up to ``omega_o^(r+2)`` (1e12 for ``r = 2`` at 1000
rad/s) is the difference of two angles in the ``q-hat`` coordinates, which no integrator
tolerance resolves; and sampled with ``q`` held (the angle form) the ESO's sampled ``f-hat``
aliases the hold's ripple into a bias of order ``omega_o^3 Ts^2 q'`` (measured on the paper
arm: the outer loop's poles move from -5 to -4.6 at ``Ts = 1e-4``, to +1.6 at ``4e-4``; the
rate form leaves them at -4.99). A discrete ESO designed on the sampled model (Miklosovic,
Radke and Gao, 2006) would avoid the rate; imdob does not implement it.

* Linearised at ``q*`` (docs/theory.md, section 13) it is a DOB, ``d-hat = Q_eso (M-bar s^2 q -
  tau)`` with ``1 - Q_eso = s^r (s^2 + l_1 s + l_2) / (s + omega_o)^(r+2)``: ``a = 1 - Q_eso``
  with a zero of order ``r`` at ``s = 0`` (exact), ``B = I``, ``H = Q_eso M-bar s^2``. For ``r
  = 1``, ``Q_eso = (omega_o / (s + omega_o))^3``: the classical DOB of order 3.
* In the error coordinates ``y = (eps, qd' - q-hat', f-hat, ...)`` the closed loop is linear
  apart from ``M-bar(q)`` (``f-hat`` cancels in ``y_2'``).
* Digital: each joint's chain from ``(q', b)``, ``b = M-bar(q_k)^-1 (u_k - N-bar)``, is
  discretized by the method once (:class:`~imdob.observer.dob.AccelerationObserver`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from math import comb
from typing import Any, ClassVar

import numpy as np

from imdob.observer.base import ErrorForm, StateBlock
from imdob.observer.dob import AccelerationObserver, JointChain

#: Largest polynomial order ``r`` of the disturbance model.
MAX_ORDER = 6


def binomial_gains(order: int, omega: float) -> np.ndarray:
    """The binomial gains ``l_k = C(order, k) omega^k``, ``k = 1..order``.

    They are the coefficients of ``(s + omega)^order = s^order + l_1 s^(order-1) + ... +
    l_order``.

    Examples
    --------
    >>> binomial_gains(3, 2.0).tolist()
    [6.0, 12.0, 8.0]
    """
    return np.array([comb(order, k) * omega**k for k in range(1, order + 1)], dtype=float)


@dataclass(frozen=True)
class ExtendedStateObserver(AccelerationObserver):
    """The linear ESO with bandwidth ``omega_o`` and a disturbance polynomial of order ``r``.

    Parameters
    ----------
    omega_o : float
        Observer bandwidth [rad/s], ``> 0``: every pole of the observer error at ``-omega_o``.
        Default 1000, the pole of the proposed observer's ``Q_chi`` (all roots of ``p_alpha``
        at -1, ``sigma = 0.001``) and of the classical DOB's default: the four observers are
        compared at one bandwidth (Gao's rule ``omega_o = 3..10 x`` the outer loop's 6.7 rad/s
        would give a far slower observer than the others).
    order : int
        ``r`` in ``1..6``. Default 1: the classical third-order ESO (a constant ``f``); a zero
        of order ``r`` of ``1 - Q_eso`` at ``s = 0``.

    Examples
    --------
    >>> eso = ExtendedStateObserver()
    >>> eso.gains().tolist()
    [3000.0, 3000000.0, 1000000000.0]
    """

    omega_o: float = 1000.0
    order: int = 1

    bandwidth: ClassVar[str] = "omega_o"
    max_order: ClassVar[int] = MAX_ORDER
    name: ClassVar[str] = "eso"
    table: ClassVar[str] = "eso"
    label: ClassVar[str] = "extended-state observer (ADRC)"
    style: ClassVar[Mapping[str, Any]] = {"color": "#CC79A7", "ls": ":"}
    help: ClassVar[str] = "computed torque and the linear extended-state observer of ADRC"
    keys: ClassVar[Mapping[str, str]] = {
        "omega_o": "observer bandwidth: all poles of (s + omega_o)^(r+2) [rad/s], > 0",
        "order": f"order r of the disturbance polynomial (f^(r) = 0), an integer in 1..{MAX_ORDER}",
    }

    def gains(self) -> np.ndarray:
        """``(l_1, ..., l_(r+2))`` of ``(s + omega_o)^(r+2)``."""
        return binomial_gains(self.order + 2, self.omega_o)

    def filter_pair(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The two parts of ``(p + c)^(r+2) = 1``, ``p = w / (s + w)``, ``c = s / (s + w)``:
        ``1 - Q = c^r (c^2 + (r+2) p c + C(r+2, 2) p^2)`` (the terms ``k <= 2`` of the binomial
        sum) and ``Q = sum_(k=3..r+2) C(r+2, k) p^k c^(r+2-k)``, each without cancellation."""
        s = np.asarray(s, dtype=complex)
        w, r = self.omega_o, self.order
        R = r + 2
        p, c = w / (s + w), s / (s + w)
        q = sum((comb(R, k) * p**k * c ** (R - k) for k in range(3, R + 1)), np.zeros_like(s))
        return q, c**r * (c * c + R * p * c + comb(R, 2) * p * p)

    def chain(self) -> JointChain:
        """``(eps, q-hat', f-hat, ...)`` with ``eps = q-hat - q``: ``x' = A x - e_1 q' + e_2 u``,
        ``A`` with ones on the superdiagonal and ``-l`` in the first column; ``f-hat = x_3``."""
        k = self.order + 2
        A = np.eye(k, k=1)
        A[:, 0] = -self.gains()
        eye = np.eye(k)
        labels = ("eps", "w_hat", *(f"f_hat{j}" for j in range(self.order)))
        return JointChain(A, -eye[0], eye[1], eye[2], 0.0, labels)

    def rest_state(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``eps(0) = 0`` (``q-hat(0) = q(0)``), ``q-hat'(0) = q'(0)``, ``f-hat^(j)(0) = 0``."""
        x = np.zeros((w.size, self.order + 2))
        x[:, 1] = w
        return x

    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """``y_c = (eps, qd' - q-hat', f-hat, ...)`` per joint: ``eps' = e2 - y_2 - l_1 eps``,
        ``y_2' = -kp e1 - kd e2 + l_2 eps``, ``y_j' = y_(j+1) - l_j eps``, ``y_(r+2)' = -l_(r+2)
        eps``; ``tau = M-bar (v - f-hat) + N-bar``."""
        R, g = self.order + 2, self.gains()
        k = n * R
        N = 2 * n + k
        eye, zero = np.eye(n), np.zeros((n, n))
        E1 = np.hstack([eye, zero, np.zeros((n, k))])
        E2 = np.hstack([zero, eye, np.zeros((n, k))])
        Y = [np.zeros((n, N)) for _ in range(R)]
        for j in range(R):
            Y[j][np.arange(n), 2 * n + np.arange(n) * R + j] = 1.0
        rows = [E2 - Y[1] - g[0] * Y[0], -kp * E1 - kd * E2 + g[1] * Y[0]]
        rows += [Y[j + 1] - g[j] * Y[0] for j in range(2, R - 1)]
        rows += [-g[R - 1] * Y[0]]
        A = np.zeros((k, N))
        for j, row in enumerate(rows):
            A[j::R] = row
        sign = np.ones(R)
        sign[1] = -1.0  # y_2 = qd' - q-hat'
        unit = np.zeros((k, n))
        second = unit.copy()
        second[1::R] = eye
        scale = np.tile(np.r_[0.0, 0.0, np.ones(R - 2)], n)  # an angle, a rate, then f-hat
        return ErrorForm(
            T=np.zeros((n, N)),
            P=-Y[2],
            W=None,
            uses_bias=True,
            A=A,
            R=np.zeros((k, 3 * n)),
            G_acc=unit,
            G_p=unit,
            G_m=unit,
            E=np.diag(np.tile(sign, n)),
            F_r=unit,
            F_dr=second,
            I_q=unit,
            I_dq=second,
            blocks=(StateBlock("xi", R),),
            state_scale=scale,
        )
