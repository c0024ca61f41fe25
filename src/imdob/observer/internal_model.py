"""The paper's observer with the internal model ``Q_chi`` (Fig. 1, eq. 11) as an observer plug-in.

The controller ``tau = tau_r - d-hat`` with (docs/theory.md, sections 4-9)

* the zeta filter ``zeta' = -(1/sigma) Lambda(q) (zeta - q')``, ``Lambda = M-bar^-1 K`` with
  ``K = diag(mu_1, ..., mu_n)`` (one gain per joint; the paper's ``Lambda = mu M-bar^-1`` when
  they are equal), whose ``tau_p-hat = M-bar zeta' + N-bar = (K/sigma)(q' - zeta) + N-bar``
  estimates the plant's torque;
* per joint the internal-model filter ``Q_chi`` (:class:`~imdob.observer.filter.InternalModel`)
  in the proof's well-conditioned coordinates ``sigma eta' = F eta + G tau`` (``scaled``,
  default) or realization (11) itself (``paper``, entries up to ``sigma^-nu``, for
  cross-checks);
* ``d-hat = tau_p-hat - (I_n ⊗ C_nu) eta``, so ``tau = C(s) (tau_r - tau_p-hat)`` with
  ``C = 1 / (1 - Q_chi)``: ``N-bar`` cancels.

Linearised at ``q*``: ``a = 1 - Q_chi`` (factored as ``sigma^nu D(s) / p_alpha(sigma s)``, the
internal-model zeros exact), ``B = I``, ``H = M-bar F(s) s^2`` with ``F = (I + sigma s K^-1
M-bar)^-1``. The closed loop is singularly perturbed in the states ``w = (q' - zeta) / sigma``
and ``eta`` (:meth:`InternalModelObserver.two_time_scale`; its ``sigma -> 0`` limit is
``A_psi``, eq. 14).

Digital (docs/theory.md, section 10): the zeta filter is a matrix low-pass of the measured
``q'`` (``S = Ts M-bar(q_k)^-1 K / sigma``); ``C(s)`` per joint is discretized as one block
(:func:`internal_model_controller`: its poles stay at the internal-model frequencies under
``zoh``) and updated in the conditioning (Hanus) form with the commanded ``sat(tau)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from imdob._registry import Registry
from imdob.errors import InputError, require_positive
from imdob.export.runtime import InternalModelStep, step_law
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
    TwoTimeScale,
)
from imdob.observer.filter import (
    MAX_DEFAULT_NU,
    DisturbanceModel,
    InternalModel,
    output_row,
    shift_matrix,
    validate_alpha_poles,
    validate_frequencies,
    validate_sigma,
)

Realization = Literal["scaled", "paper"]
#: Coordinates of the internal-model filter states, with the name of those states.
REALIZATIONS: Registry[str] = Registry(
    "realization",
    {"scaled": "eta", "paper": "chi"},
    {
        "scaled": "eta, the proof's well-conditioned coordinates",
        "paper": "chi of realization (11), entries up to sigma^-nu; for cross-checks",
    },
)


@dataclass(frozen=True)
class InternalModelObserver(Observer):
    """The paper's observer (module docstring).

    Parameters
    ----------
    mu : float or tuple of float
        Gain of ``Lambda = M-bar^-1 K``: one for every joint (``K = mu I``, the paper's
        ``Lambda = mu M-bar^-1``) or one per joint (``K = diag(mu)``), each ``> 0``.
    internal_model : InternalModel
        ``Q_chi``: frequency set, ``alpha`` and ``sigma``.
    realization : {"scaled", "paper"}
        Coordinates of the filter states in the nonlinear simulation.
    alpha_poles : tuple of complex, optional
        The roots of ``p_alpha`` as given (written back by :meth:`to_table`); default: the
        roots computed from ``internal_model.alpha`` (rounded: a multiple root splits).

    Examples
    --------
    >>> obs = InternalModelObserver(50.0, InternalModel.design([0, 2, 3, 5], sigma=1e-3))
    >>> obs.sigma, obs.internal_model.nu
    (0.001, 7)
    """

    mu: float | tuple[float, ...]
    internal_model: InternalModel
    realization: Realization = "scaled"
    alpha_poles: tuple[complex, ...] | None = None

    name: ClassVar[str] = "proposed"
    table: ClassVar[str] = "internal_model"
    label: ClassVar[str] = "proposed (internal model)"
    style: ClassVar[Mapping[str, Any]] = {"color": "#0072B2"}
    help: ClassVar[str] = "the paper's controller: computed torque and the internal-model observer"
    keys: ClassVar[Mapping[str, str]] = {
        "mu": "gain of Lambda = M-bar^-1 K, K = diag(mu): one for all joints or one per joint, > 0",
        "sigma": "time-scale parameter, in (0, 1)",
        "alpha_poles": "roots of p_alpha (default: all at -1), Hurwitz, conjugate pairs",
        "frequencies": "internal-model frequencies [rad/s] (default: the disturbance's)",
    }
    export_missing: ClassVar[str] = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", validate_gains(f"observer.{self.table}.mu", self.mu))
        REALIZATIONS.check(self.realization)
        im = self.internal_model
        validate_sigma(im.sigma, im.nu, f"observer.{self.table}.sigma")

    def check_joints(self, n: int) -> None:
        """A per-joint ``mu`` has one entry per joint."""
        if isinstance(self.mu, tuple) and len(self.mu) != n:
            raise InputError.rule(
                f"observer.{self.table}.mu",
                f"be one number or have one entry per joint ({n})",
                list(self.mu),
            )

    @classmethod
    def from_table(
        cls, table: Mapping[str, Any], key: str, context: TableContext
    ) -> InternalModelObserver:
        """``mu``, ``sigma``, ``alpha_poles`` and ``frequencies`` (defaults: the paper's)."""
        if "frequencies" in table:
            values = context.number_list(f"{key}.frequencies", table["frequencies"])
            frequencies = validate_frequencies(values, f"{key}.frequencies")
        else:
            if not context.disturbance_frequencies:
                raise InputError.rule(
                    f"{key}.frequencies", "be given when the disturbance is zero", []
                )
            frequencies = validate_frequencies(
                sorted(context.disturbance_frequencies), f"{key}.frequencies (from the disturbance)"
            )
        nu = DisturbanceModel.from_frequencies(frequencies).nu
        if "alpha_poles" in table:
            poles = context.complex_list(f"{key}.alpha_poles", table["alpha_poles"])
            validate_alpha_poles(poles, nu, f"{key}.alpha_poles")
        else:
            if nu > MAX_DEFAULT_NU:  # the default alpha cannot hold this order: blame the order
                raise InputError(
                    f"{key}.frequencies must give a model order nu <= {MAX_DEFAULT_NU} with the "
                    "default alpha (p_alpha = (s + 1)^nu is not Hurwitz in double precision "
                    f"beyond; or give {key}.alpha_poles), got {len(frequencies)} frequencies "
                    f"(nu = {nu})"
                )
            poles = [-1.0 + 0j] * nu
        sigma = context.number(f"{key}.sigma", table.get("sigma", 0.001))
        validate_sigma(sigma, nu, f"{key}.sigma")
        mu = table.get("mu", 50.0)
        if isinstance(mu, list):
            gains: float | tuple[float, ...] = tuple(context.number_list(f"{key}.mu", mu))
        else:
            gains = context.number(f"{key}.mu", mu)
        return cls(
            validate_gains(f"{key}.mu", gains),
            InternalModel.design(frequencies, sigma, alpha_poles=poles),
            alpha_poles=tuple(poles),
        )

    def to_table(self) -> dict[str, Any]:
        """``mu``, ``sigma``, ``alpha_poles`` (real numbers, or ``{re, im}`` tables) and
        ``frequencies``."""
        im = self.internal_model
        poles = [
            float(p.real) if p.imag == 0 else {"re": float(p.real), "im": float(p.imag)}
            for p in self.poles
        ]
        return {
            "mu": list(self.mu) if isinstance(self.mu, tuple) else self.mu,
            "sigma": self.sigma,
            "alpha_poles": poles,
            "frequencies": [float(w) for w in im.disturbance.frequencies],
        }

    @property
    def poles(self) -> tuple[complex, ...]:
        """The roots of ``p_alpha``: :attr:`alpha_poles` as given, else computed from
        ``internal_model.alpha``."""
        if self.alpha_poles is not None:
            return self.alpha_poles
        return tuple(complex(p) for p in self.internal_model.alpha_poles)

    def replace(self, **changes: Any) -> InternalModelObserver:
        """A copy with ``mu``, ``sigma``, ``alpha_poles``, ``frequencies`` or ``realization``
        changed (``sigma`` alone keeps ``alpha_poles``)."""
        im = self.internal_model
        frequencies = changes.pop("frequencies", None)
        sigma = changes.pop("sigma", im.sigma)
        poles = changes.pop("alpha_poles", None)
        if frequencies is not None or poles is not None:
            design = self.alpha_poles if poles is None else poles
            changes["internal_model"] = InternalModel.design(
                im.disturbance.frequencies if frequencies is None else frequencies,
                sigma,
                alpha_poles=design,
            )
            changes["alpha_poles"] = None if design is None else tuple(complex(p) for p in design)
        elif sigma != im.sigma:  # the same alpha coefficients, exactly
            validate_sigma(sigma, im.nu, f"observer.{self.table}.sigma")
            changes["internal_model"] = dataclasses.replace(im, sigma=sigma)
        return super().replace(**changes)  # type: ignore[return-value]

    def for_joint(self, i: int) -> InternalModelObserver:
        """Joint ``i``'s observer: its own ``mu_i`` (the others' parameters unchanged)."""
        return self if not isinstance(self.mu, tuple) else self.replace(mu=self.mu[i])

    @property
    def sigma(self) -> float:
        """Time-scale parameter ``sigma``."""
        return self.internal_model.sigma

    def joint_gains(self, n: int) -> np.ndarray:
        """``(mu_1, ..., mu_n)``, the diagonal of ``K``.

        Parameters
        ----------
        n : int
            Number of joints; a per-joint ``mu`` must have ``n`` entries.

        Returns
        -------
        ndarray, shape (n,)
        """
        if not isinstance(self.mu, tuple):
            return np.full(n, self.mu)
        if len(self.mu) != n:
            raise InputError.rule(
                "observer.internal_model.mu", f"have one entry per joint ({n})", list(self.mu)
            )
        return np.array(self.mu)

    def gains(self, n: int) -> np.ndarray:
        """``K / sigma`` as a vector: the zeta filter's rates per unit of ``M-bar^-1``
        (``Lambda / sigma = M-bar^-1 diag(gains)``).

        Parameters
        ----------
        n : int
            Number of joints.

        Returns
        -------
        ndarray, shape (n,)
        """
        return self.joint_gains(n) / self.sigma

    @property
    def uniform_gain(self) -> float | None:
        """``mu / sigma`` when every joint has the same ``mu`` (the paper's form), else
        ``None``: the fused fast paths are written for that form."""
        mu = self.mu if not isinstance(self.mu, tuple) else None
        if isinstance(self.mu, tuple) and len(set(self.mu)) == 1:
            mu = self.mu[0]
        return None if mu is None else mu / self.sigma

    @property
    def filter_state_name(self) -> str:
        """``"eta"`` or ``"chi"``."""
        return REALIZATIONS[self.realization]

    def filter_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint ``(A, B, C)`` with ``x' = A x + B tau``, ``Q_chi tau = C x`` in the
        realization's coordinates (physical time)."""
        if self.realization == "paper":
            return self.internal_model.paper_matrices()
        F, G, C = self.internal_model.scaled_matrices()
        return F / self.sigma, G / self.sigma, C

    def filter_state_scale(self) -> np.ndarray:
        """Per-joint factor from ``eta`` to these coordinates: 1, or ``sigma Delta_sigma^-1``
        (``chi_k = sigma^(1-k) eta_k``)."""
        if self.realization == "paper":
            return self.sigma ** (1.0 - np.arange(1.0, self.internal_model.nu + 1))
        return np.ones(self.internal_model.nu)

    def default_torque_scale(self, torque_scale: float) -> float:
        """``torque_scale / sigma``: the filter states carry ``tau`` times ``1 / sigma``."""
        return torque_scale / self.sigma

    def horizon_frequency(self) -> float:
        """The fastest internal-model frequency [rad/s]."""
        return float(max(self.internal_model.disturbance.frequencies))

    def axis_zeros(self) -> tuple[float, ...]:
        """The internal-model frequencies [rad/s]: the zeros of ``1 - Q_chi`` (exact)."""
        return tuple(self.internal_model.disturbance.frequencies)

    # ------------------------------------------------------------------ linear
    def frequency_terms(
        self, loop: LoopData, s: np.ndarray, maps: bool = False
    ) -> dict[str, np.ndarray]:
        """``a = 1 - Q_chi`` (factored), ``h2 = M-bar F``, ``B = I``."""
        n = loop.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        ss = s[:, None, None]
        Mb = loop.M_bar
        im = self.internal_model
        a = im.one_minus_q(s)[:, None, None]
        cs = (self.sigma / self.joint_gains(n))[:, None] * ss  # sigma s K^-1 (rows)
        F = np.linalg.inv(eye + cs * Mb)
        terms = {"a": a, "h2": Mb @ F, "B": eye}
        if maps:
            terms |= {
                "F": F,
                "Q": im.q(s)[:, None, None] * eye,
                "one_minus_Q": a * eye,
                "residual": ss**2 * (a * loop.M - Mb @ (cs * Mb) @ F),
            }
        return terms

    def linear_system(self, loop: LoopData) -> LinearObserver:
        """States ``(zeta, eta)``: ``zeta' = g M-bar^-1 (q' - zeta)``, ``sigma eta' = F eta + G
        tau``, ``d-hat = g (q' - zeta) - (I ⊗ C) eta``, ``g = K / sigma``."""
        n, sigma = loop.n, self.sigma
        g = self.gains(n)
        F, G, C = self.internal_model.scaled_matrices()
        eye = np.eye(n)
        Fk, Gk, Ck = np.kron(eye, F), np.kron(eye, G), np.kron(eye, C)
        Mb_inv = np.linalg.inv(loop.M_bar)
        k = Fk.shape[0]
        A = np.block([[-(Mb_inv * g), np.zeros((n, k))], [np.zeros((k, n)), Fk / sigma]])
        B = np.block([[Mb_inv * g, np.zeros((n, n))], [np.zeros((k, n)), Gk / sigma]])
        nu = self.internal_model.nu
        names = tuple(f"zeta[{i}]" for i in range(n)) + tuple(
            f"eta[{i}][{j}]" for i in range(n) for j in range(nu)
        )
        return LinearObserver(
            A=A,
            B=B,
            C=np.hstack([-np.diag(g), -Ck]),
            D=np.hstack([np.diag(g), np.zeros((n, n))]),
            state_names=names,
        )

    def two_time_scale(self, loop: LoopData) -> TwoTimeScale:
        """``x = (q, q')``, ``z = (w, eta)`` with ``w = (q' - zeta) / sigma`` (docs/theory.md,
        section 9): ``tau = M-bar (-kp q - kd q') - K w + (I ⊗ C) eta``, ``q'' = M^-1 tau``,
        ``sigma w' = M^-1 tau - M-bar^-1 K w``, ``sigma eta' = (I ⊗ F) eta + (I ⊗ G) tau``."""
        n = loop.n
        F, G, C = self.internal_model.scaled_matrices()
        eye, zero = np.eye(n), np.zeros((n, n))
        Fk, Gk, Ck = np.kron(eye, F), np.kron(eye, G), np.kron(eye, C)
        M_inv, Mb = np.linalg.inv(loop.M), loop.M_bar
        tau_x = np.hstack([-loop.kp * Mb, -loop.kd * Mb])  # tau = tau_x x + tau_z z
        mu = self.joint_gains(n)
        tau_z = np.hstack([-np.diag(mu), Ck])
        a11 = np.vstack([np.hstack([zero, eye]), M_inv @ tau_x])
        a12 = np.vstack([np.zeros((n, tau_z.shape[1])), M_inv @ tau_z])
        a21 = np.vstack([M_inv @ tau_x, Gk @ tau_x])
        a22 = np.vstack(
            [
                M_inv @ tau_z - np.hstack([np.linalg.inv(Mb) * mu, np.zeros_like(Ck)]),
                Gk @ tau_z + np.hstack([np.zeros_like(Gk), Fk]),
            ]
        )
        return TwoTimeScale(a11, a12, a21, a22, self.sigma)

    # ------------------------------------------------------------------ nonlinear
    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """``y_c = (s, x)``, ``s = qd' - zeta``, ``x`` the filter states (joint-major):

        ``tau = M-bar v + g (e2 - s) + (I ⊗ C) x`` (``N-bar`` cancels), ``s' = qd'' + M-bar^-1
        g (e2 - s)``, ``x' = (I ⊗ A) x + (I ⊗ B) tau``.
        """
        A_f, B_f, C_f = self.filter_matrices()
        nu, g = A_f.shape[0], np.diag(self.gains(n))
        eye = np.eye(n)
        Ak, Bk, Ck = np.kron(eye, A_f), np.kron(eye, B_f), np.kron(eye, C_f)
        k = n * (1 + nu)
        N = 2 * n + k
        T = np.zeros((n, N))
        T[:, n : 2 * n] = g
        T[:, 2 * n : 3 * n] = -g
        T[:, 3 * n :] = Ck
        A = np.zeros((k, N))
        A[n:, 3 * n :] = Ak
        A[n:] += Bk @ T
        R = np.zeros((k, 3 * n))
        R[:n, 2 * n :] = eye  # s' = qd'' + p
        G_p = np.zeros((k, n))
        G_p[:n] = eye
        G_m = np.zeros((k, n))
        G_m[n:] = Bk
        E = np.eye(k)
        E[:n, :n] = -eye
        F_dr = np.zeros((k, n))
        F_dr[:n] = eye
        I_dq = np.zeros((k, n))
        I_dq[:n] = eye  # zeta(0) = q'(0): the filter starts at rest
        scale = np.concatenate([np.zeros(n), np.tile(self.filter_state_scale(), n)])
        return ErrorForm(
            T=T,
            P=np.zeros((n, N)),
            W=np.hstack([T[:, : 3 * n], np.zeros((n, n * nu))]),  # g (e2 - s)
            uses_bias=False,
            A=A,
            R=R,
            G_acc=np.zeros((k, n)),
            G_p=G_p,
            G_m=G_m,
            E=E,
            F_r=np.zeros((k, n)),
            F_dr=F_dr,
            I_q=np.zeros((k, n)),
            I_dq=I_dq,
            blocks=(StateBlock("zeta"), StateBlock(self.filter_state_name, nu)),
            state_scale=scale,
        )

    # ------------------------------------------------------------------ digital
    def digital_blocks(
        self, loop: LoopData, method: DiscretizationMethod, sample_period: float
    ) -> list[DigitalBlock]:
        """The zeta low-pass of ``w_m``, ``r = tau_r - tau_p-hat``, and ``C(s)`` per joint."""
        n, T, g = loop.n, sample_period, self.gains(loop.n)
        eye, Mb = np.eye(n), loop.M_bar
        r = np.hstack([-loop.kp * Mb, -loop.kd * Mb - np.diag(g), np.diag(g)])
        Ad, Bd, Cd, Dd = method.lti(*internal_model_controller(self.internal_model), T)
        return [
            DigitalBlock.lowpass(method, np.linalg.inv(Mb) * (T * g), "w_m", "zeta"),
            DigitalBlock.static(r, ("q", "w_m", "zeta"), ("r",)),
            DigitalBlock(
                np.kron(eye, Ad),
                np.kron(eye, Bd),
                np.kron(eye, Cd),
                np.kron(eye, Dd),
                ("r",),
                ("tau",),
            ),
        ]

    def digital_step(self, context: DigitalContext) -> InternalModelStep:
        """The discrete controller as the exported object (:mod:`imdob.export.runtime`): per
        joint gain ``mu``, ``C(s)`` discretized by the context's method."""
        n, T = context.n, context.sample_period
        Ad, Bd, Cd, Dd = context.method.lti(*internal_model_controller(self.internal_model), T)
        return InternalModelStep(
            T,
            context.method.name,
            context.kp,
            context.kd,
            self.sigma,
            list(self.joint_gains(n)),
            np.repeat(Ad[None], n, axis=0),
            np.repeat(Bd[:, 0][None], n, axis=0),
            np.repeat(Cd[0][None], n, axis=0),
            np.full(n, Dd[0, 0]),
            context.torque_limits,
        )

    def digital_law(self, context: DigitalContext) -> Law:
        """The difference equations (module docstring): the exported step of
        :meth:`digital_step`, called with ``M-bar(q_k)`` of the context's model."""
        return step_law(self.digital_step(context), context)


def gains_text(mu: float | Sequence[float]) -> str:
    """``mu`` for a person: ``50`` or ``[50, 12]``.

    Examples
    --------
    >>> gains_text(50.0), gains_text((50.0, 12.5))
    ('50', '[50, 12.5]')
    """
    if isinstance(mu, int | float):
        return f"{mu:g}"
    return "[" + ", ".join(f"{m:g}" for m in mu) + "]"


def validate_gains(name: str, mu: float | tuple[float, ...]) -> float | tuple[float, ...]:
    """``mu``: one positive number, or a non-empty tuple of them (one per joint).

    Parameters
    ----------
    name : str
        The key, for the message.
    mu : float or tuple of float

    Returns
    -------
    float or tuple of float
    """
    if not isinstance(mu, tuple):
        return require_positive(name, mu)
    if not mu:
        raise InputError.rule(name, "have one entry per joint (or be one number)", [])
    return tuple(require_positive(f"{name}[{i}]", m) for i, m in enumerate(mu))


def internal_model_controller(
    im: InternalModel,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``C(s) = 1 / (1 - Q_chi(s))`` of one joint, from ``r = tau_r - tau_p-hat`` to ``tau``.

    ``eta' = A_C eta + (G / sigma) r``, ``tau = C_nu eta + r`` with ``A_C = (A_nu - Delta_sigma
    delta^fl C_nu) / sigma``: the paper's ``sigma eta' = F eta + G tau`` with ``tau = r + C_nu
    eta`` substituted, formed without the cancellation ``F + G C_nu`` so that its eigenvalues
    are the internal-model frequencies to the last bit.

    Parameters
    ----------
    im : InternalModel
        Frequencies, ``alpha`` and ``sigma``.

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, D)``: ``A`` in companion form (eigenvalues ``0, +-j w_k``), ``B = G /
        sigma``, ``C = C_nu``, ``D = [[1]]``.

    Examples
    --------
    >>> im = InternalModel.design([0, 2], sigma=0.1)
    >>> A, B, C, D = internal_model_controller(im)
    >>> sorted(np.round(np.linalg.eigvals(A).imag, 9).tolist())
    [-2.0, 0.0, 2.0]
    """
    nu, sigma = im.nu, im.sigma
    _, G, C = im.scaled_matrices()
    scaled_delta = sigma ** np.arange(1.0, nu + 1) * im.disturbance.delta_fl
    A = (shift_matrix(nu) - np.outer(scaled_delta, output_row(nu)[0])) / sigma
    return A, G / sigma, C, np.ones((1, 1))


def internal_model_recursion(
    im: InternalModel, method: DiscretizationMethod, sample_period: float
) -> tuple[np.ndarray, float]:
    """The discrete ``C(s)`` of every joint as one row update.

    A joint's row ``[eta_k, w_k]`` (``w_k = r_k + (sat(tau_k) - tau_k) / Dd``, the conditioned
    input) times ``E = [[Ad^T, Ad^T Cd^T], [Bd^T, Bd^T Cd^T]]`` is ``[eta_k+1, Cd eta_k+1]``:
    the state and the next output's part without feedthrough, ``tau_k+1 = Cd eta_k+1 + Dd r``.

    Parameters
    ----------
    im : InternalModel
    method : DiscretizationMethod
    sample_period : float
        [s].

    Returns
    -------
    E : ndarray, shape (nu + 1, nu + 1)
    Dd : float
        The feedthrough.
    """
    nu = im.nu
    Ad, Bd, Cd, Dd = method.lti(*internal_model_controller(im), sample_period)
    ext = np.zeros((nu + 1, nu + 1))
    ext[:nu, :nu], ext[nu, :nu] = Ad.T, Bd[:, 0]
    ext[:, nu] = ext[:, :nu] @ Cd[0]
    return ext, float(Dd[0, 0])
