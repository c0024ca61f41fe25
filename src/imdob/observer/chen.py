"""Chen et al.'s nonlinear disturbance observer [11] as an :class:`~imdob.observer.base.Observer`.

``z' = -L(q) z + L(q) (N-bar(q, q') - tau - p(q'))``, ``d-hat = z + p(q')``, ``p = X q'``,
``L = X M-bar(q)^-1``, ``tau = tau_r - d-hat``; so ``d-hat' = L (d - d-hat)`` for the lumped
disturbance ``d = M-bar q'' + N-bar - tau``. ``X = c`` times the lower-triangular matrix of
ones (``c [[1, 0], [1, 1]]``, the design of [11] for the 2-link arm; for other ``n`` a choice
of imdob). Initial state ``z(0) = -X q'(0)``: ``d-hat(0) = 0``.

* Linearised at ``q*`` (``N-bar`` lumped into ``tau_d``): ``z' = -L z - L (tau + X q')``; the
  law is ``s tau = (s I + L) tau_r - X s^2 q`` (``a = s``, ``B = s I + L``, ``H = X s^2``).
* In the error coordinates ``z~ = z + X qd'`` the law is linear: ``tau = M-bar v + N-bar - z~ +
  X e2`` and ``z~' = -X (kp e1 + kd e2)``.
* Digital: ``z`` is the matrix low-pass ``z' = X M-bar^-1 (N-bar - u - X q' - z)`` (``S = Ts X
  M-bar(q_k)^-1``) fed with the commanded ``u = sat(tau)``; with ``tustin`` it has a direct
  feedthrough and ``tau_k`` solves ``tau = a + D sat(tau)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from imdob.errors import require_positive
from imdob.observer.base import (
    DigitalBlock,
    DigitalContext,
    DiscretizationMethod,
    ErrorForm,
    Law,
    LinearObserver,
    LoopData,
    Observer,
    StateBlock,
    TableContext,
    Vector,
)
from imdob.observer.saturation import solve_saturated


def chen_gain(c: float, n: int = 2) -> np.ndarray:
    """Chen's observer gain ``X = c * (lower-triangular matrix of ones)``; ``c [[1, 0], [1, 1]]``.

    Examples
    --------
    >>> chen_gain(2.0)
    array([[2., 0.],
           [2., 2.]])
    """
    return c * np.tril(np.ones((n, n)))


@dataclass(frozen=True)
class ChenObserver(Observer):
    """Chen's observer with the gain ``X = c * tril(ones)`` (module docstring).

    Parameters
    ----------
    c : float
        ``> 0`` [1/s on the nominal arm]: the bandwidth of ``d-hat' = X M-bar^-1 (d - d-hat)``.

    Examples
    --------
    >>> ChenObserver(1000.0).gain(2)
    array([[1000.,    0.],
           [1000., 1000.]])
    """

    c: float = 1000.0

    name: ClassVar[str] = "chen"
    table: ClassVar[str] = "chen"
    label: ClassVar[str] = "Chen et al. [11]"
    style: ClassVar[Mapping[str, Any]] = {"color": "#D55E00", "ls": "--"}
    help: ClassVar[str] = "computed torque and Chen's observer [11]"
    keys: ClassVar[Mapping[str, str]] = {
        "c": "gain: X = c * lower-triangular ones (c [[1, 0], [1, 1]] for 2 joints), > 0",
    }
    export_missing: ClassVar[str] = (
        "a step computing exp(-Ts X M-bar^-1) of the non-symmetric rate matrix in C (and, with "
        "tustin, the saturated solve of tau = a + D sat(tau))"
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", require_positive("observer.chen.c", self.c))

    @classmethod
    def from_table(cls, table: Mapping[str, Any], key: str, context: TableContext) -> ChenObserver:
        """``[observer.chen] c``."""
        if "c" not in table:
            return cls()
        return cls(context.number(f"{key}.c", table["c"]))

    def to_table(self) -> dict[str, Any]:
        """``{"c": c}``."""
        return {"c": self.c}

    def gain(self, n: int) -> np.ndarray:
        """``X`` for ``n`` joints, ``(n, n)``."""
        return chen_gain(self.c, n)

    # ------------------------------------------------------------------ linear
    def frequency_terms(
        self, loop: LoopData, s: np.ndarray, maps: bool = False
    ) -> dict[str, np.ndarray]:
        """``a = s``, ``h2 = X``, ``B = s I + L``; ``F = Q = (s I + L)^-1 L``."""
        n = loop.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        ss = s[:, None, None]
        X = self.gain(n)
        Lc = X @ np.linalg.inv(loop.M_bar)
        terms = {
            "a": ss * np.ones((1, 1, 1)),
            "h2": np.broadcast_to(X, (s.size, n, n)),
            "B": ss * eye + Lc,
        }
        if maps:
            F = np.linalg.solve(ss * eye + Lc, np.broadcast_to(Lc, (s.size, n, n)))
            terms |= {
                "F": F,
                "Q": F,
                "one_minus_Q": np.linalg.solve(ss * eye + Lc, ss * eye),
                "residual": ss**3 * (loop.M - loop.M_bar),
            }
        return terms

    def linear_system(self, loop: LoopData) -> LinearObserver:
        """``z' = -L z - L (tau + X q')``, ``d-hat = z + X q'``."""
        n = loop.n
        X = self.gain(n)
        Lc = X @ np.linalg.inv(loop.M_bar)
        return LinearObserver(
            A=-Lc,
            B=np.hstack([-Lc @ X, -Lc]),
            C=np.eye(n),
            D=np.hstack([X, np.zeros((n, n))]),
            state_names=tuple(f"z[{i}]" for i in range(n)),
        )

    # ------------------------------------------------------------------ nonlinear
    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """``y_c = z~ = z + X qd'``: ``tau = M-bar v + N-bar - z~ + X e2``, ``z~' = -X (kp e1
        + kd e2)``."""
        X = self.gain(n)
        N = 3 * n
        eye, zero = np.eye(n), np.zeros((n, n))
        T = np.hstack([zero, X, -eye])
        A = np.hstack([-kp * X, -kd * X, zero])
        return ErrorForm(
            T=T,
            P=np.zeros((n, N)),
            W=None,
            uses_bias=True,
            A=A,
            R=np.zeros((n, 3 * n)),
            G_acc=zero,
            G_p=zero,
            G_m=zero,
            E=eye,
            F_r=zero,
            F_dr=X,
            I_q=zero,
            I_dq=-X,
            blocks=(StateBlock("z"),),
            state_scale=np.ones(n),
        )

    # ------------------------------------------------------------------ digital
    def digital_blocks(
        self, loop: LoopData, method: DiscretizationMethod, sample_period: float
    ) -> list[DigitalBlock]:
        """``u_c = -tau - X w_m``, ``z`` its low-pass with ``S = Ts L``, ``tau = -kp M-bar q -
        (kd M-bar + X) w_m - z``."""
        n, T = loop.n, sample_period
        eye, Mb = np.eye(n), loop.M_bar
        X = self.gain(n)
        Lc = X @ np.linalg.inv(Mb)
        return [
            DigitalBlock.static(np.hstack([-eye, -X]), ("tau", "w_m"), ("u_c",)),
            DigitalBlock.lowpass(method, T * Lc, "u_c", "z"),
            DigitalBlock.static(
                np.hstack([-loop.kp * Mb, -loop.kd * Mb - X, -eye]), ("q", "w_m", "z"), ("tau",)
            ),
        ]

    def digital_law(self, context: DigitalContext) -> Law:
        """The module docstring's difference equations, ``(n,)`` arrays."""
        n, T = context.n, context.sample_period
        X = self.gain(n)
        method, sat, bias = context.method, context.saturate, context.model.bias
        implicit = method.name == "tustin"
        state: dict[str, np.ndarray] = {}  # z, carried to the next sample

        def chen(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
            q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
            M, v = context.outer(k, q, w)
            n_bar = bias(q, w)
            tau_r, xw = M @ v + n_bar, X @ w
            S = T * np.linalg.solve(M.T, X.T).T  # Ts X M-bar^-1
            psi, phi = method.lowpass(S)
            if k == 0 or not implicit:
                z = -xw if k == 0 else state["xi"]  # d-hat(0) = 0
                tau = tau_r - z - xw
                u = np.asarray(sat(tau), dtype=float)
            else:  # z = c + Psi (xi - c), c = N-bar - sat(tau) - X q': tau = a + (I - Psi) sat
                a = tau_r - n_bar - psi @ (state["xi"] - n_bar + xw)
                tau = a + S @ a / 2  # (I - (I - Psi))^-1 = I + S / 2
                u = np.asarray(sat(tau), dtype=float)
                if np.any(u != tau):
                    tau = solve_saturated(a, np.eye(n) - psi, context.torque_limits)
                    u = np.asarray(sat(tau), dtype=float)
                z = tau_r - xw - tau
            c = n_bar - u - xw
            state["xi"] = c + phi @ (z - c)
            return tau, u

        return chen
