"""The observer plug-in interface: one class per disturbance observer, one registry.

Every controller imdob compares is ``tau = tau_r - d-hat``: the computed-torque outer loop
(eq. 4) on the nominal model and a disturbance observer that produces ``d-hat``. An observer is
a frozen dataclass of its parameters that subclasses :class:`Observer` and is registered in
:data:`OBSERVERS` (one line: ``OBSERVERS.register(MyObserver)``). It owns four things; every
analysis of imdob reads them from the plug-in and never branches on its name:

1. **Parameters**: its table ``[observer.<table>]`` of the scenario (:meth:`Observer.from_table`,
   validated with one-line errors, :meth:`Observer.to_table` to write it back; what needs the
   arm, such as a per-joint gain's length, in :meth:`Observer.check_joints`), its label, line
   style and one line of help. A scenario holds the instances
   (:attr:`imdob.scenario.model.Scenario.configured_observers`).
2. **Linear representation** at a configuration ``q*`` (``M = M(q*)``, ``M-bar = M-bar(q*)``,
   gravity and Coriolis terms lumped into ``tau_d``, :class:`LoopData`):

   * :meth:`Observer.frequency_terms`: the exact factors of ``a(s) tau = B(s) tau_r - H(s) q``
     with a *scalar* ``a`` (docs/theory.md, section 9), evaluated without cancellation, so that
     margins, Nyquist counts and notch depths keep the observer's exact zeros;
   * :meth:`Observer.linear_system`: the observer as a state-space system from the measured
     rate ``q'`` and the applied torque ``tau`` to ``d-hat`` (:class:`LinearObserver`), from
     which the closed-loop state matrix and python-control interconnections are assembled;
   * optionally :meth:`Observer.two_time_scale`: the closed loop as a singularly perturbed
     system, for observers whose fast poles scale like ``1 / epsilon`` (the internal-model
     observer's ``sigma``), so that the poles keep full relative accuracy as ``epsilon -> 0``.

3. **Nonlinear law** in the error coordinates of the generic ``n``-joint closed loop
   (:meth:`Observer.error_form`, :class:`ErrorForm`): affine maps around the few nonlinear
   quantities ``M-bar(q)``, ``M-bar(q)^-1``, ``N-bar(q, q')`` and the plant's ``q''``, from
   which the simulator builds the right-hand side and its analytic Jacobian for any arm.
4. **Discrete law** (:meth:`Observer.digital_blocks` for the sampled linear loop,
   :meth:`Observer.digital_law` for the sampled-data simulation): the difference equations at
   the sample period, method and saturation of :class:`DigitalContext`.

Computed torque alone (``ct``) and the nominal run are not observers: they are the outer loop
without ``d-hat``, and every consumer treats them as the baseline.

An object that is not an instance of a registered observer class is refused with one line by
:meth:`ObserverRegistry.check_instance`; nothing runs it as computed torque.
"""

from __future__ import annotations

import contextlib
import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from imdob._registry import Registry
from imdob.errors import InputError

#: A joint vector of floats: a tuple on a float fast path, an ndarray on the generic one.
Vector = Sequence[float] | np.ndarray
#: ``law(k, q_k, q'_k) -> (tau_k, sat(tau_k))`` from the measured angles and rates.
Law = Callable[[int, Vector, Vector], tuple[Vector, Vector]]


class LoopData(Protocol):
    """What the linear representation reads from the loop linearised at ``q*``.

    :class:`imdob.loop.linear.LinearLoop` has these attributes.
    """

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    @property
    def M(self) -> np.ndarray:
        """Actual inertia ``M(q*)``, ``(n, n)``, symmetric positive definite."""
        ...

    @property
    def M_bar(self) -> np.ndarray:
        """Nominal inertia ``M-bar(q*)``, ``(n, n)``, symmetric positive definite."""
        ...

    @property
    def kp(self) -> float:
        """Proportional gain of the outer loop (eq. 4)."""
        ...

    @property
    def kd(self) -> float:
        """Derivative gain of the outer loop (eq. 4)."""
        ...


class DiscretizationMethod(Protocol):
    """What a discrete law reads from a discretization (:mod:`imdob.digital.methods`)."""

    name: str

    def lti(
        self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, T: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The discrete ``(Ad, Bd, Cd, Dd)`` of a continuous block at the period ``T``."""
        ...

    def lowpass(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Psi, Phi)`` of the low-pass ``x' = (S / T)(u - x)`` (see the module above)."""
        ...

    def lowpass_2x2(
        self, a: float, b: float, c: float, d: float
    ) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
        """:meth:`lowpass` of ``S = [[a, b], [c, d]]`` in closed form, each a row-major
        4-tuple (pure Python, for the sample loop)."""
        ...


@dataclass(frozen=True)
class LinearObserver:
    """An observer at ``q*`` as a state-space system from ``(q', tau)`` to ``d-hat``.

    ``x' = A x + B (q', tau)``, ``d-hat = C x + D (q', tau)`` with ``q'`` the measured rate and
    ``tau`` the torque applied to the arm, each an ``n``-vector; time in seconds. ``d-hat``
    must not depend on ``tau`` directly (``D[:, n:] = 0``, no algebraic loop) nor on ``q``
    (an observer at a fixed ``q*`` is blind to a constant offset of the angle: every observer
    here can be written so, e.g. the ESO in the coordinates ``q-hat - q``).

    Attributes
    ----------
    A : ndarray, shape (k, k)
    B : ndarray, shape (k, 2 n)
        Columns for ``q'`` then ``tau``.
    C : ndarray, shape (n, k)
    D : ndarray, shape (n, 2 n)
    state_names : tuple of str
        One name per state, for python-control's signal names.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]

    def __post_init__(self) -> None:
        k, n = self.A.shape[0], self.C.shape[0]
        shapes = {"A": (k, k), "B": (k, 2 * n), "C": (n, k), "D": (n, 2 * n)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise InputError.rule(name, f"have shape {shape}", np.shape(getattr(self, name)))
        if np.any(self.D[:, n:] != 0):
            raise InputError.rule("D", "have no feedthrough from tau (D[:, n:] = 0)", self.D)
        if len(self.state_names) != k:
            raise InputError.rule("state_names", f"have {k} names", len(self.state_names))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.C.shape[0])


@dataclass(frozen=True)
class TwoTimeScale:
    """A closed loop ``x' = A11 x + A12 z``, ``epsilon z' = A21 x + A22 z`` (all blocks O(1)).

    ``x = (q, q')`` are the slow states; ``z`` the observer's fast states. With ``tau_r``
    frozen the loop of ``L`` is ``epsilon z' = A22 z``.
    """

    a11: np.ndarray
    a12: np.ndarray
    a21: np.ndarray
    a22: np.ndarray
    epsilon: float


@dataclass(frozen=True)
class StateBlock:
    """A named part of an observer's physical state: ``(n,)`` or ``(n, width)`` joint-major."""

    name: str
    width: int | None = None

    def size(self, n: int) -> int:
        """Number of entries for ``n`` joints."""
        return n * (1 if self.width is None else self.width)


@dataclass(frozen=True)
class ErrorForm:
    """An observer's nonlinear law in the error coordinates of the generic closed loop.

    The closed loop's state is ``y = (e1, e2, y_c)`` with ``e1 = qd - q``, ``e2 = qd' - q'``
    (each ``(n,)``) and the observer's ``k`` states ``y_c``; ``N = 2 n + k``. With the outer
    loop's ``v = qd'' + kp e1 + kd e2`` the simulator evaluates

    * ``m = M-bar(q) (v + P y) [+ N-bar(q, q')]``  (``N-bar`` when :attr:`uses_bias`),
    * ``tau = m + T y``  (the torque: computed torque minus ``d-hat``),
    * ``p = M-bar(q)^-1 (W y)``  (when :attr:`W` is given),
    * the plant's ``q'' = M(q)^-1 (tau + tau_d - N(q, q'))``,
    * ``y_c' = A y + R (qd, qd', qd'') + G_acc q'' + G_p p + G_m m``,

    and ``e1' = e2``, ``e2' = qd'' - q''``. Everything but ``M-bar``, ``M-bar^-1``, ``N-bar``
    and ``q''`` is affine, so the right-hand side is a few matrix products and its Jacobian
    follows by the chain rule from the arm's ``inertia_jacobian`` and ``bias_jacobian``.

    The observer's own variables (its physical state ``x_c``, the paper's ``zeta``, ``eta``,
    Chen's ``z``, ...) map to ``y_c`` affinely: ``y_c = E x_c + F_r qd + F_dr qd'``, and its
    initial state is ``x_c(0) = I_q q(0) + I_dq q'(0)``.

    Attributes
    ----------
    T, P, W : ndarray, shape (n, N)
        ``W`` may be ``None`` (no ``p``).
    uses_bias : bool
    A : ndarray, shape (k, N)
    R : ndarray, shape (k, 3 n)
        Columns for ``qd``, ``qd'``, ``qd''``.
    G_acc, G_p, G_m : ndarray, shape (k, n)
    E : ndarray, shape (k, k)
        Invertible.
    F_r, F_dr, I_q, I_dq : ndarray, shape (k, n)
    blocks : tuple of StateBlock
        The physical state ``x_c`` as named blocks, in order (``zeta`` then ``eta``).
    state_scale : ndarray, shape (k,)
        Factor of the simulator's torque ``atol`` per state of ``y_c`` (``0`` for states that
        are angles or rates: these get the plain ``atol``).
    """

    T: np.ndarray
    P: np.ndarray
    W: np.ndarray | None
    uses_bias: bool
    A: np.ndarray
    R: np.ndarray
    G_acc: np.ndarray
    G_p: np.ndarray
    G_m: np.ndarray
    E: np.ndarray
    F_r: np.ndarray
    F_dr: np.ndarray
    I_q: np.ndarray
    I_dq: np.ndarray
    blocks: tuple[StateBlock, ...]
    state_scale: np.ndarray

    def __post_init__(self) -> None:
        n = self.T.shape[0]
        k = self.E.shape[0]
        N = 2 * n + k
        shapes = {
            "T": (n, N),
            "P": (n, N),
            "A": (k, N),
            "R": (k, 3 * n),
            "G_acc": (k, n),
            "G_p": (k, n),
            "G_m": (k, n),
            "E": (k, k),
            "F_r": (k, n),
            "F_dr": (k, n),
            "I_q": (k, n),
            "I_dq": (k, n),
            "state_scale": (k,),
        }
        if self.W is not None:
            shapes["W"] = (n, N)
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise InputError.rule(
                    f"ErrorForm.{name}", f"have shape {shape}", np.shape(getattr(self, name))
                )
        if sum(b.size(n) for b in self.blocks) != k:
            raise InputError.rule("ErrorForm.blocks", f"cover the {k} states", self.blocks)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.T.shape[0])

    @property
    def k(self) -> int:
        """Number of observer states."""
        return int(self.E.shape[0])


@dataclass(frozen=True)
class DigitalContext:
    """What a discrete law needs: the model, the sampling and the outer loop.

    Attributes
    ----------
    model : Manipulator
        The controller's model (``M-bar(q_k)``, ``N-bar(q_k, q'_k)``).
    method : DiscretizationMethod
        ``zoh``, ``tustin`` or ``euler``.
    sample_period : float
        ``Ts`` [s].
    kp, kd : float
        Outer-loop gains.
    references : ndarray, shape (K, 3, n)
        ``(qd, qd', qd'')`` at the samples.
    saturate : callable
        ``sat(tau)``: the torque limits (identity without limits).
    torque_limits : tuple of float or None
        The limits themselves, for laws that solve ``tau = a + D sat(tau)``.
    """

    model: Any
    method: DiscretizationMethod
    sample_period: float
    kp: float
    kd: float
    references: np.ndarray
    saturate: Callable[[Vector], Vector]
    torque_limits: tuple[float, ...] | None

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.references.shape[2])

    def outer(self, k: int, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M-bar(q)`` and ``v = qd'' + kp (qd - q) + kd (qd' - q')`` at sample ``k``."""
        qd, dqd, ddqd = self.references[k]
        return self.model.inertia(q), ddqd + self.kp * (qd - q) + self.kd * (dqd - w)


@dataclass(frozen=True)
class DigitalBlock:
    """A discrete block ``x+ = A x + B v``, ``y = C x + D v`` with named ``n``-vector signals.

    The sampled loop (:class:`imdob.digital.linear.DigitalLoop`) offers the signals ``q`` (the
    measured angle), ``w_m`` (the measured rate) and ``tau`` (the commanded torque); an
    observer's blocks must produce ``tau`` (the whole controller: outer loop and ``d-hat``)
    and may define signals of their own.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    @classmethod
    def static(
        cls, D: np.ndarray, inputs: tuple[str, ...], outputs: tuple[str, ...]
    ) -> DigitalBlock:
        """A block without state: ``y = D v``."""
        return cls(
            np.zeros((0, 0)),
            np.zeros((0, D.shape[1])),
            np.zeros((D.shape[0], 0)),
            D,
            inputs,
            outputs,
        )

    @classmethod
    def lowpass(
        cls, method: DiscretizationMethod, S: np.ndarray, source: str, target: str
    ) -> DigitalBlock:
        """The low-pass ``x' = (S / Ts)(u - x)`` discretized by ``method``, as a block."""
        psi, phi = method.lowpass(S)
        eye = np.eye(S.shape[0])
        return cls(phi @ psi, eye - phi @ psi, psi, eye - psi, (source,), (target,))


@dataclass(frozen=True)
class TableContext:
    """What :meth:`Observer.from_table` may use besides its table.

    Attributes
    ----------
    n : int
        Number of joints.
    disturbance_frequencies : tuple of float
        The distinct frequencies of the scenario's disturbance [rad/s].
    number : callable
        ``number(key, value) -> float``: the one number parser of scenario files (decimal
        arithmetic such as ``"pi/5"``), raising a one-line :class:`InputError` naming ``key``.
    """

    n: int
    disturbance_frequencies: tuple[float, ...]
    number: Callable[[str, Any], float]

    def number_list(self, key: str, value: Any) -> list[float]:
        """A non-empty array of numbers (``key[i]`` named in errors)."""
        if not isinstance(value, list) or not value:
            raise InputError.rule(key, "be a non-empty array of numbers", value)
        return [self.number(f"{key}[{i}]", v) for i, v in enumerate(value)]

    def complex_list(self, key: str, value: Any) -> list[complex]:
        """A non-empty array of numbers or ``{re = .., im = ..}`` tables (complex roots)."""
        if not isinstance(value, list) or not value:
            raise InputError.rule(key, "be a non-empty array of numbers or {re, im} tables", value)
        out: list[complex] = []
        for i, v in enumerate(value):
            sub = f"{key}[{i}]"
            if isinstance(v, Mapping):
                extra = set(v) - {"re", "im"}
                if extra:
                    raise InputError(
                        f"unknown scenario key {sub + '.' + sorted(extra)[0]!r} (known: im, re)"
                    )
                out.append(
                    complex(
                        self.number(sub + ".re", v.get("re", 0.0)),
                        self.number(sub + ".im", v.get("im", 0.0)),
                    )
                )
            else:
                out.append(complex(self.number(sub, v)))
        return out

    def integer(self, key: str, value: Any, low: int = 1, high: int | None = None) -> int:
        """An integer in ``[low, high]`` (TOML integers only; ``True`` is not one)."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError.rule(key, "be an integer", value)
        if value < low or (high is not None and value > high):
            bound = f"in {low}..{high}" if high is not None else f">= {low}"
            raise InputError.rule(key, f"be {bound}", value)
        return value


class Observer(ABC):
    """A disturbance observer: ``tau = tau_r - d-hat`` (module docstring).

    Subclasses are frozen dataclasses of their parameters with the class attributes below, and
    implement the abstract methods. Instances are values: compare, hash and copy them freely.
    """

    #: Name in the CLI, the JSON and the campaign files (``proposed``, ``chen``, ``dob``, ...).
    name: ClassVar[str]
    #: The scenario table ``[observer.<table>]`` of the parameters.
    table: ClassVar[str]
    #: Label for figures and reports.
    label: ClassVar[str]
    #: Matplotlib keyword arguments of its lines (colour-blind-safe colours).
    style: ClassVar[Mapping[str, Any]]
    #: One line for ``--help`` and the README.
    help: ClassVar[str]
    #: ``{key: one line}``: the keys of its table, for the schema and ``imdob scenario``.
    keys: ClassVar[Mapping[str, str]]

    # ------------------------------------------------------------------ parameters
    @classmethod
    @abstractmethod
    def from_table(cls, table: Mapping[str, Any], key: str, context: TableContext) -> Observer:
        """The observer from its scenario table (every key validated, one-line errors).

        Parameters
        ----------
        table : mapping
            The keys of ``[observer.<table>]`` the user gave (may be empty: defaults).
        key : str
            ``"observer.<table>"``, prefix of every error message.
        context : TableContext
        """

    @abstractmethod
    def to_table(self) -> dict[str, Any]:
        """The parameters as a TOML-ready table (``from_table`` of it gives ``self`` back)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the name and the parameters."""
        return {"name": self.name, **self.to_table()}

    def replace(self, **changes: Any) -> Observer:
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def check_joints(self, n: int) -> None:
        """Check the parameters against an arm of ``n`` joints, e.g. that a per-joint parameter
        has ``n`` entries (one line naming the scenario key; default: nothing to check)."""
        return None

    def for_joint(self, i: int) -> Observer:
        """The observer of joint ``i``'s decoupled SISO loop (0-based; default: itself, for an
        observer whose parameters are the same for every joint)."""
        return self

    def default_torque_scale(self, torque_scale: float) -> float:
        """The simulator's ``atol`` factor for states in N m (default: ``torque_scale``)."""
        return torque_scale

    def horizon_frequency(self) -> float | None:
        """The fastest frequency the observer's own states oscillate at, for the simulator's
        horizon rule (``None``: no such frequency)."""
        return None

    # ------------------------------------------------------------------ linear
    @abstractmethod
    def frequency_terms(
        self, loop: LoopData, s: np.ndarray, maps: bool = False
    ) -> dict[str, np.ndarray]:
        """The exact factors of ``a(s) tau = B(s) tau_r - H(s) q`` at the points ``s``.

        Returns ``a`` ``(N, 1, 1)`` (a scalar per point), ``h2 = H / s^2`` and ``B``
        ``(N, n, n)``; with ``maps`` also ``F`` (the low-pass through which the observer
        estimates ``q''``), ``Q`` and ``one_minus_Q`` (its filter and complement, for figures)
        and ``residual = s^2 (a M + h2 - B M-bar)``, the numerator of ``e / qd``, each
        ``(N, n, n)``, evaluated so that exact zeros stay exact.
        """

    @abstractmethod
    def linear_system(self, loop: LoopData) -> LinearObserver:
        """The observer at ``q*`` from ``(q', tau)`` to ``d-hat`` (:class:`LinearObserver`)."""

    def axis_zeros(self) -> tuple[float, ...]:
        """The ``w >= 0`` [rad/s] with ``a(j w) = 0`` exactly in :meth:`frequency_terms`: the
        poles of the loop ``L = K / a`` on the imaginary axis, around which Nyquist's contour
        detours (default ``(0.0,)``: ``a`` has the factor ``s``, an observer that integrates).
        """
        return (0.0,)

    def two_time_scale(self, loop: LoopData) -> TwoTimeScale | None:
        """The closed loop as a singularly perturbed system, or ``None`` (plain eigenvalues).

        Overridden by observers whose fast poles scale like ``1 / epsilon``.
        """
        return None

    # ------------------------------------------------------------------ nonlinear
    @abstractmethod
    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """The law in the generic closed loop's error coordinates (:class:`ErrorForm`)."""

    # ------------------------------------------------------------------ digital
    @abstractmethod
    def digital_blocks(
        self, loop: LoopData, method: DiscretizationMethod, sample_period: float
    ) -> list[DigitalBlock]:
        """The controller at ``q*`` as discrete blocks from ``q``, ``w_m``, ``tau`` to ``tau``."""

    #: What the observer lacks to be exported (:mod:`imdob.export`), named in the one-line
    #: refusal of ``imdob export``; empty when :meth:`digital_step` gives its step.
    export_missing: ClassVar[str] = "a digital_step (its discrete law as an exported step)"

    def digital_step(self, context: DigitalContext) -> Any | None:
        """The discrete law as an exported step object with ``reset()`` and ``step(...)``
        (:mod:`imdob.export.runtime`), or ``None`` (default) if the observer has none
        (:attr:`export_missing` says what is missing)."""
        return None

    @abstractmethod
    def digital_law(self, context: DigitalContext) -> Law:
        """The difference equations on the nonlinear arm: ``law(k, q_k, q'_k) -> (tau, u)``.

        ``u = sat(tau)``; the law keeps its state, so it is called once per sample, ``k = 0, 1,
        ...``, and its state update uses the torque actually commanded (``u``).
        """


class ObserverRegistry(Registry[type[Observer]]):
    """The registered observer classes, by name, in registration order.

    Examples
    --------
    >>> from imdob.observer import OBSERVERS
    >>> OBSERVERS.names[:2]
    ('proposed', 'chen')
    >>> OBSERVERS.check_instance("chen")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: observer must be an instance of a registered observer (...), got 'chen'
    """

    def __init__(self) -> None:
        super().__init__("observer", {})

    def register(self, cls: type[Observer]) -> type[Observer]:
        """Add an observer class (usable as a decorator); its name must be new.

        The class must subclass :class:`Observer` and set ``name``, ``table``, ``label``,
        ``style``, ``help`` and ``keys``.
        """
        if not (isinstance(cls, type) and issubclass(cls, Observer)):
            raise InputError.rule("observer class", "subclass imdob.observer.Observer", cls)
        for attr in ("name", "table", "label", "style", "help", "keys"):
            if not hasattr(cls, attr):
                raise InputError.rule(f"{cls.__name__}.{attr}", "be set", None)
        if cls.name in self._entries or cls.name in ("ct", "nominal"):
            raise InputError.rule("observer name", "be new (not ct or nominal)", cls.name)
        if any(c.table == cls.table for c in self._entries.values()):
            raise InputError.rule("observer table", "be new", cls.table)
        self._entries[cls.name] = cls
        self.descriptions[cls.name] = cls.help
        return cls

    def unregister(self, name: str) -> None:
        """Remove an observer class (for tests of plug-ins)."""
        self.check(name)
        del self._entries[name]
        del self.descriptions[name]

    @contextlib.contextmanager
    def registered(self, cls: type[Observer]) -> Iterator[type[Observer]]:
        """Register ``cls`` for the duration of a ``with`` block."""
        self.register(cls)
        try:
            yield cls
        finally:
            self.unregister(cls.name)

    def check_instance(self, observer: object, parameter: str = "observer") -> Observer:
        """``observer`` if it is an instance of a registered class; else one line."""
        if isinstance(observer, Observer) and self._entries.get(observer.name) is type(observer):
            return observer
        raise InputError.rule(
            parameter,
            f"be an instance of a registered observer ({self.listing()})",
            observer if isinstance(observer, str | int | float) else type(observer).__name__,
        )


#: Every observer imdob compares; :mod:`imdob.observer` registers the built-in four.
OBSERVERS = ObserverRegistry()


def frozen_array(value: Any) -> np.ndarray:
    """A read-only float copy of ``value`` (for array fields of frozen observers)."""
    a = np.array(value, dtype=float)
    a.flags.writeable = False
    return a


__all__ = [
    "OBSERVERS",
    "DigitalBlock",
    "DigitalContext",
    "DiscretizationMethod",
    "ErrorForm",
    "Law",
    "LinearObserver",
    "LoopData",
    "Observer",
    "ObserverRegistry",
    "StateBlock",
    "TableContext",
    "TwoTimeScale",
    "Vector",
]
