"""Uncertainty sets of inertia pairs ``(M, M_bar)`` for the fast subsystem ``A_psi`` (eq. 14).

The paper states condition (15) "for all ``m- I <= M <= m+ I``" (docs/theory.md, section 11).
``A_psi``
depends on the actual inertia ``M`` *and* on the model inertia ``M_bar``, and for an arm both
vary with the configuration, so which pairs are admissible is a modelling choice. Each set
here says which pairs it contains (``UncertaintySet.description``):

``configuration``
    ``(M(q), M_bar(q))`` of the scenario's actual and nominal arm at the *same* ``q``. For the
    2-link arm ``M`` depends on ``q2`` only, through ``cos q2`` (``d2 = m2 l1 lc2 cos q2``), so
    ``q2`` in ``[0, pi]`` covers every configuration.
``box``
    The paper's literal reading: every ``M`` with ``m- I <= M <= m+ I`` (``m-, m+`` the extreme
    eigenvalues of the actual ``M(q)`` over configurations), paired with every nominal
    ``M_bar(q)``.
``ratio``
    ``n = 1``: ``m = r m_bar`` for ``r`` in a band of inertia ratios.

:data:`SETS` is the one registry of these names (parsing, ``--help`` and errors).
:func:`random_arm_set` is not a scenario's set: it draws reproducible random pairs for an
arm with more joints (seven, with a Panda-like spread of inertias) for benchmarks and tests.

Every set can be scaled (``scale = s``) along the geodesic ``M_s = M_bar^(1/2) (M_bar^(-1/2) M
M_bar^(-1/2))^s M_bar^(1/2)``: ``s = 0`` is the nominal arm, ``s = 1`` the actual one, and the
inertia ratios (eigenvalues of ``M_bar^-1 M``) become ``r^s``. Unlike the straight line
``M_bar + s (M - M_bar)`` it stays positive definite for every ``s``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from imdob._registry import Registry
from imdob.errors import InputError, require_finite, require_positive
from imdob.observer.fast_matrix import scaled_pairs
from imdob.observer.filter import validate_alpha
from imdob.plant.friction import rigid_arm
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import Scenario

#: Grid on which the extreme eigenvalues ``m-, m+`` of ``M(q)`` are taken for the box.
_FINE_Q2 = 1441


@dataclass(frozen=True)
class UncertaintySet:
    """A sampled set of inertia pairs ``(M_k, M_bar_k)``.

    Attributes
    ----------
    name : str
        One of :data:`SETS` (or ``"random"``, :func:`random_arm_set`).
    M, M_bar : ndarray, shape (K, n, n)
        Actual and model inertia of each sample.
    where : dict of str to ndarray
        Coordinates of each sample (``"q2"``; for the box also ``"theta"``, ``"m_inv_1"``,
        ``"m_inv_2"``; for the ratio set ``"ratio"``), each of shape ``(K,)``; ``nan`` where
        a coordinate does not apply.
    axis : str
        Key of ``where`` used as the abscissa of plots.
    description : str
        Which pairs the set contains, in words.
    scale : float
        Geodesic scale of the actual inertia (1 = the scenario's actual arm).
    samples : int
        The ``samples`` argument it was built with (the box has ``samples (samples + 2)``
        pairs); 0 if not given.
    """

    name: str
    M: np.ndarray
    M_bar: np.ndarray
    where: dict[str, np.ndarray] = field(repr=False)
    axis: str
    description: str
    scale: float = 1.0
    samples: int = 0

    @property
    def n_samples(self) -> int:
        """Number of pairs ``K``."""
        return int(self.M.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.M.shape[-1])

    def extended(self, other: UncertaintySet, indices: Sequence[int]) -> UncertaintySet:
        """This set with the samples ``indices`` of ``other`` (same coordinates) appended.

        The description says how many were added; ``samples`` stays the argument this set was
        built with, so the set can be rebuilt from it, ``other`` and ``indices``.
        """
        idx = np.asarray(indices, dtype=int)
        if idx.size == 0:
            return self
        where = {k: np.concatenate([v, other.where[k][idx]]) for k, v in self.where.items()}
        description = (
            f"{self.description}; plus {idx.size} sample{'' if idx.size == 1 else 's'} of the "
            f"{other.n_samples}-sample verification set that an earlier P violated (constraint "
            "generation)"
        )
        return UncertaintySet(
            self.name, np.concatenate([self.M, other.M[idx]]),
            np.concatenate([self.M_bar, other.M_bar[idx]]), where, self.axis, description,
            self.scale, self.samples,
        )  # fmt: skip

    def point(self, k: int) -> dict[str, Any]:
        """JSON-ready coordinates of sample ``k`` (``None`` where one does not apply)."""
        out: dict[str, Any] = {"index": int(k)}
        for key, values in self.where.items():
            v = float(values[k])
            out[key] = v if np.isfinite(v) else None
        return out


def geodesic(M_bar: np.ndarray, M: np.ndarray, s: float) -> np.ndarray:
    """``M_bar^(1/2) (M_bar^(-1/2) M M_bar^(-1/2))^s M_bar^(1/2)`` for stacks ``(..., n, n)``.

    Examples
    --------
    >>> geodesic(np.array([[2.0]]), np.array([[8.0]]), 0.5)
    array([[4.]])
    """
    w, V = np.linalg.eigh(M_bar)
    root = (V * np.sqrt(w)[..., None, :]) @ np.swapaxes(V, -1, -2)
    inv_root = (V / np.sqrt(w)[..., None, :]) @ np.swapaxes(V, -1, -2)
    r, U = np.linalg.eigh(inv_root @ M @ inv_root)
    power = (U * r[..., None, :] ** s) @ np.swapaxes(U, -1, -2)
    out = root @ power @ root
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def configuration_set(
    scenario: Scenario, samples: int = 72, *, scale: float = 1.0, seed: int = 0
) -> UncertaintySet:
    """Pairs ``(M(q), M_bar(q))`` of the actual and nominal arm at the same configurations.

    For the paper's two-link arm ``q2`` runs over ``[0, pi]`` (a uniform grid: ``M`` depends
    on ``cos q2`` only). For any other arm (a URDF arm) the configurations are the points of a
    scrambled Sobol sequence (``scipy.stats.qmc``, seeded) in the joint limits (``[-pi, pi]``
    where there are none), so a larger set holds a smaller one with the same seed.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> s = configuration_set(load_scenario(), 5)
    >>> s.M.shape, s.where["q2"][-1] == np.pi
    ((5, 2, 2), np.True_)
    """
    samples = validate_samples(samples)
    scale = require_finite("scale", scale)
    if not isinstance(rigid_arm(scenario.arm("actual")), TwoLinkArm):
        return _sampled_configurations(scenario, samples, scale, seed)
    q2 = np.linspace(0.0, np.pi, samples)
    M, M_bar = _arm_inertias(scenario, q2, scale)
    description = (
        f"configuration: the pairs (M(q), M_bar(q)) of the actual and the nominal arm at the "
        f"same configuration q; M depends on q only through cos q2, so q2 in [0, pi] covers "
        f"every q; {samples} samples uniform in q2"
    )
    return UncertaintySet("configuration", M, M_bar, {"q2": q2}, "q2", description, scale, samples)


def _sampled_configurations(
    scenario: Scenario, samples: int, scale: float, seed: int
) -> UncertaintySet:
    """:func:`configuration_set` for an arm other than the paper's: Sobol points of its
    :class:`ConfigurationSpace`."""
    space = configuration_space(scenario)
    x = space.low + (space.high - space.low) * _sobol(space.dimension, samples, seed)
    M, M_bar = space.inertias(x)
    if scale != 1.0:
        M = _scaled(M_bar, M, scale)
    where = {"sample": np.arange(samples, dtype=float)}
    where |= {name: x[:, j] for j, name in enumerate(space.names)}
    description = (
        f"configuration: the pairs (M(q), M_bar(q)) of the actual and the nominal arm "
        f"({space.n} joints) at the same configuration q; {samples} points of a scrambled Sobol "
        f"sequence (seed {seed}) within the joint limits{space.payload_text}"
    )
    # with a payload mass range its mass is the informative abscissa (the order of Sobol
    # points is not)
    axis = space.names[space.n] if space.masses else "sample"
    return UncertaintySet("configuration", M, M_bar, where, axis, description, scale, samples)


@dataclass(frozen=True)
class ConfigurationSpace:
    """The box a URDF arm's configuration set samples: joint limits times payload masses.

    Coordinates ``x = (q1, ..., qn, m_1, ...)``: the configuration inside the joint limits
    (:func:`configuration_box`) and the mass of each payload with a ``mass_range``
    (:class:`~imdob.scenario.robot.RobotPlant`). A payload of mass ``m`` keeps its centre of
    mass and its inertia per kilogram, so the actual inertia is affine in ``m`` (exactly:
    the joint-space inertia is linear in the links' inertial parameters),
    ``M(q; m) = M(q) + sum_i (m_i / mass_i - 1) (M(q) - M_0i(q))`` with ``M_0i`` the actual
    arm without payload ``i``.

    Attributes
    ----------
    names : tuple of str
        ``q1 ... qn``, then ``payload[i].mass`` per ranged payload.
    low, high : ndarray
        Bounds of each coordinate [rad, kg].
    arms : tuple
        The actual arm, the nominal arm, then the actual arm without each ranged payload.
    masses : tuple of float
        The scenario's mass of each ranged payload (the simulated arm).
    """

    names: tuple[str, ...]
    low: np.ndarray = field(repr=False)
    high: np.ndarray = field(repr=False)
    arms: tuple[Any, ...] = field(repr=False)
    masses: tuple[float, ...] = ()

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.dimension - len(self.masses)

    @property
    def dimension(self) -> int:
        """Number of coordinates."""
        return len(self.names)

    @property
    def payload_text(self) -> str:
        """``, times payload masses ...`` for descriptions (empty without ranges)."""
        if not self.masses:
            return ""
        ranges = ", ".join(
            f"{name} in [{lo:g}, {hi:g}] kg"
            for name, lo, hi in zip(
                self.names[self.n :], self.low[self.n :], self.high[self.n :], strict=True
            )
        )
        return (
            f", times payload masses ({ranges}; centre of mass and inertia per kg kept, the "
            "inertia affine in the mass)"
        )

    def inertias(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(M, M_bar)`` at the points ``x`` (shape ``(K, dimension)`` or ``(dimension,)``)."""
        x = np.asarray(x, dtype=float)
        points = np.atleast_2d(x)
        n = self.n
        actual, nominal, *free = self.arms
        M = np.array([actual.inertia(p[:n]) for p in points])
        M_bar = np.array([nominal.inertia(p[:n]) for p in points])
        for j, (arm, mass) in enumerate(zip(free, self.masses, strict=True)):
            M_0 = np.array([arm.inertia(p[:n]) for p in points])
            M = M + (points[:, n + j] / mass - 1.0)[:, None, None] * (M - M_0)
        M = 0.5 * (M + np.swapaxes(M, 1, 2))
        return (M, M_bar) if x.ndim == 2 else (M[0], M_bar[0])


def configuration_space(scenario: Scenario) -> ConfigurationSpace:
    """The :class:`ConfigurationSpace` of a scenario's URDF arm.

    Parameters
    ----------
    scenario : Scenario
        A scenario with ``[plant] robot`` (its payloads' ``mass_range`` add coordinates).

    Returns
    -------
    ConfigurationSpace
    """
    actual, nominal = scenario.arm("actual"), scenario.arm("nominal")
    low, high = configuration_box(actual)
    names = [f"q{j + 1}" for j in range(actual.n)]
    arms, masses = [actual, nominal], []
    robot = scenario.robot
    for index, lo, hi in () if robot is None else robot.mass_ranges:
        names.append(f"payload[{index}].mass")
        low, high = np.append(low, lo), np.append(high, hi)
        arms.append(robot.payload_free_arm(index))
        masses.append(robot.changes.payloads[index].mass)
    return ConfigurationSpace(tuple(names), low, high, tuple(arms), tuple(masses))


def configuration_box(arm: Any) -> tuple[np.ndarray, np.ndarray]:
    """The joint limits of ``arm`` as a box, ``[-pi, pi]`` where a limit is missing.

    Parameters
    ----------
    arm : Manipulator
        Supplies ``position_limits`` (may be None).

    Returns
    -------
    tuple of ndarray
        Lower and upper bounds per joint.
    """
    n = arm.n
    limits = arm.position_limits
    low, high = (np.full(n, -np.pi), np.full(n, np.pi)) if limits is None else limits
    low = np.where(np.isfinite(low), low, -np.pi)
    high = np.where(np.isfinite(high), high, np.pi)
    return np.asarray(low, dtype=float), np.asarray(high, dtype=float)


def _sobol(n: int, samples: int, seed: int) -> np.ndarray:
    """The first ``samples`` points of a scrambled Sobol sequence in ``[0, 1)^n`` (a larger
    set with the same seed holds a smaller one)."""
    import warnings

    from scipy.stats import qmc

    with warnings.catch_warnings():  # balance properties want powers of 2; prefixes are fine
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d=n, scramble=True, seed=seed).random(samples)


def _two_link(scenario: Scenario, name: str) -> None:
    """:class:`InputError` unless the scenario's arm is the paper's two-link arm."""
    if not isinstance(rigid_arm(scenario.arm("actual")), TwoLinkArm):
        raise InputError.rule(
            "set", "be 'configuration' for an arm other than the paper's two-link arm", name
        )


def box_set(scenario: Scenario, samples: int = 24, *, scale: float = 1.0) -> UncertaintySet:
    """Extreme points of ``m- I <= M <= m+ I``, paired with ``M_bar(q)`` over ``q2``.

    ``m-, m+`` are the extreme eigenvalues of the actual ``M(q)`` over ``q2`` in ``[0, pi]``
    (a fine grid of 1441 points). Condition (15) is affine in ``M^-1`` for fixed ``M_bar``, so
    its worst case over the box (the matrix interval ``1/m+ I <= M^-1 <= 1/m- I``) lies at the
    extreme points ``M^-1 = U diag(l_1, l_2) U^T`` with ``l_i`` in ``{1/m+, 1/m-}``. For
    ``n = 2`` these are the two scalar matrices ``I/m+`` and ``I/m-`` and, for ``l_1 != l_2``,
    the circle ``U = rotation(theta)``, ``theta`` in ``[0, pi)``, sampled at ``samples``
    angles. Each of these ``samples + 2`` inertias is paired with ``M_bar(q)`` at ``samples``
    values of ``q2`` (``M_bar`` is not frozen). The Hurwitz scan sees only these extreme
    points: a non-Hurwitz one is a counterexample for the box; Hurwitz extreme points do not
    prove that the interior is Hurwitz (eigenvalues are not affine in ``M^-1``).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> box = box_set(load_scenario(), 4)
    >>> box.n_samples, np.linalg.eigvalsh(box.M[0]).round(4)
    (24, array([3.9198, 3.9198]))
    """
    samples = validate_samples(samples)
    _two_link(scenario, "box")
    fine = np.linspace(0.0, np.pi, max(_FINE_Q2, samples))
    M_fine, _ = _arm_inertias(scenario, fine, scale)
    eigs = np.linalg.eigvalsh(M_fine)
    m_minus, m_plus = float(eigs[:, 0].min()), float(eigs[:, -1].max())
    theta = np.arange(samples) * np.pi / samples
    c, s = np.cos(theta), np.sin(theta)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (T, 2, 2)
    low, high = 1.0 / m_plus, 1.0 / m_minus
    inv = rot @ np.diag([low, high]) @ np.swapaxes(rot, 1, 2)
    inv = np.concatenate([low * np.eye(2)[None], high * np.eye(2)[None], inv])
    first = np.concatenate([[low, high], np.full(samples, low)])
    second = np.concatenate([[low, high], np.full(samples, high)])
    angle = np.concatenate([[np.nan, np.nan], theta])
    q2 = np.linspace(0.0, np.pi, samples)
    _, M_bar = _arm_inertias(scenario, q2, scale)
    count = len(inv)
    M = np.linalg.inv(np.tile(inv, (samples, 1, 1)))
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    where = {
        "q2": np.repeat(q2, count),
        "theta": np.tile(angle, samples),
        "m_inv_1": np.tile(first, samples),
        "m_inv_2": np.tile(second, samples),
    }
    description = (
        f"box: every M with m- I <= M <= m+ I (m- = {m_minus:.6g}, m+ = {m_plus:.6g}: extreme "
        f"eigenvalues of the actual M(q)), paired with every nominal M_bar(q); the LMI is "
        f"affine in M^-1, so it is sampled at the extreme points U diag(l1, l2) U^T, l_i in "
        f"{{1/m+, 1/m-}}: the 2 scalar ones and {samples} rotations theta in [0, pi), times "
        f"{samples} values of q2 in [0, pi] for M_bar"
    )
    return UncertaintySet(
        "box", M, np.repeat(M_bar, count, axis=0), where, "q2", description, scale, samples
    )


def ratio_set(
    scenario: Scenario,
    samples: int = 72,
    *,
    scale: float = 1.0,
    band: Sequence[float] | None = None,
    m_bar: float = 1.0,
) -> UncertaintySet:
    """``n = 1``: ``m = r m_bar`` for ``r`` in a band (geometric grid, endpoints included).

    ``A_psi`` for ``n = 1`` is similar, by one fixed diagonal scaling, to a matrix that depends
    on ``mu / m_bar`` and ``r = m / m_bar`` only, so ``m_bar`` just sets ``mu / m_bar``. The
    default band is the range of the inertia ratios of the scenario's arm: the eigenvalues of
    ``M_bar(q)^-1 M(q)`` over ``q2``. The LMI is affine in ``1/m``, so its worst case lies at
    the two ends of the band; the interior samples serve the Hurwitz scan. ``scale = s``
    raises the band to the power ``s``.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> ratio_set(load_scenario(), 3, band=(0.5, 2.0)).where["ratio"]
    array([0.5, 1. , 2. ])
    """
    samples = validate_samples(samples)
    m_bar = require_positive("m_bar", m_bar)
    scale = require_finite("scale", scale)
    if band is None:
        _two_link(scenario, "ratio")
        M, M_bar = _arm_inertias(scenario, np.linspace(0.0, np.pi, _FINE_Q2), 1.0)
        r = np.linalg.eigvals(np.linalg.solve(M_bar, M)).real
        band = (float(r.min()), float(r.max()))
    if len(band) != 2:
        raise InputError.rule("ratio", "be two numbers LO,HI", list(band))
    lo, hi = (require_positive("ratio", v) for v in band)
    if lo > hi:
        raise InputError.rule("ratio", "be LO,HI with LO <= HI", [lo, hi])
    ratios = np.geomspace(lo**scale, hi**scale, samples)
    M = (ratios * m_bar).reshape(-1, 1, 1)
    M_bar = np.full_like(M, m_bar)
    description = (
        f"ratio (n = 1): m = r m_bar with m_bar = {m_bar:.6g} and r in [{lo:.6g}, {hi:.6g}]"
        f"^{scale:g}, {samples} samples geometric in r; the LMI is affine in 1/m, so the band's "
        f"ends are its worst case"
    )
    return UncertaintySet(
        "ratio", M, M_bar, {"ratio": ratios}, "ratio", description, scale, samples
    )


def build_set(
    name: str, scenario: Scenario, samples: int | None = None, **options: Any
) -> UncertaintySet:
    """The set ``name`` of :data:`SETS`; ``options`` go to its builder.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> build_set("configuration", load_scenario()).n_samples
    72
    """
    kind = SETS.choose(name, "set")
    built = kind.build(scenario, kind.samples if samples is None else samples, **options)
    mu = scenario.internal_model_observer().mu
    if not isinstance(mu, tuple):
        return built
    if built.n != scenario.n:  # the ratio set: one joint, one mu
        raise InputError.rule(
            "set",
            f"be one of the {scenario.n}-joint sets when observer.internal_model.mu is per joint "
            f"(the {name!r} set has n = {built.n} and one mu)",
            name,
        )
    M, M_bar = gain_scaled(scenario, built.M, built.M_bar)
    description = (
        f"{built.description}; scaled for the per-joint gains mu = {list(mu)} "
        f"(D^-1 M D^-1 and D^-1 M-bar D^-1, D = (diag(mu) / {max(mu):g})^(1/2): "
        "the same A_psi up to similarity)"
    )
    return replace(built, M=M, M_bar=M_bar, description=description)


def gain_scaled(scenario: Scenario, M: np.ndarray, M_bar: np.ndarray) -> tuple[np.ndarray, ...]:
    """The pairs of the scalar-gain problem equivalent to the scenario's per-joint ``mu``
    (:func:`~imdob.observer.fast_matrix.scaled_pairs`); the pairs themselves for one ``mu``."""
    mu = scenario.internal_model_observer().mu
    if not isinstance(mu, tuple):
        return M, M_bar
    return scaled_pairs(M, M_bar, mu)[:2]


def validate_samples(samples: object, name: str = "samples") -> int:
    """``samples`` as an ``int >= 2``, else :class:`InputError`.

    Examples
    --------
    >>> validate_samples(1)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: samples must be >= 2, got 1
    """
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer):
        raise InputError.rule(name, "be an integer >= 2", samples)
    if samples < 2:
        raise InputError.rule(name, "be >= 2", int(samples))
    return int(samples)


#: Largest condition number of a scaled inertia: beyond it the ``A_psi`` checks would test
#: round-off (the ratios ``r^s`` spread over more than twelve decades).
_MAX_SCALED_CONDITION = 1e12


def _arm_inertias(scenario: Scenario, q2: np.ndarray, scale: float):
    actual = scenario.arm("actual").inertia_q2(q2)
    nominal = scenario.arm("nominal").inertia_q2(q2)
    return (actual if scale == 1.0 else _scaled(nominal, actual, scale)), nominal


def _scaled(nominal: np.ndarray, actual: np.ndarray, scale: float) -> np.ndarray:
    """The geodesic at ``scale``; :class:`InputError` if that inertia is not representable."""
    with np.errstate(over="ignore", invalid="ignore"):
        actual = geodesic(nominal, actual, scale)
        w = np.linalg.eigvalsh(actual) if np.all(np.isfinite(actual)) else np.array([0.0])
    if not (w.min() > 0 and w.max() / w.min() < _MAX_SCALED_CONDITION):
        raise InputError.rule(
            "scale",
            f"keep the scaled inertia well conditioned (cond < {_MAX_SCALED_CONDITION:.0e})",
            scale,
        )
    return actual


def alpha_and_mu(
    scenario: Scenario, alpha: Sequence[float] | None, mu: float | None
) -> tuple[tuple[float, ...], float]:
    """``alpha`` and ``mu`` validated, defaulting to the scenario's (for per-joint gains, the
    ``mu_0 = max(mu)`` of the scaled problem that :func:`build_set` builds)."""
    observer = scenario.internal_model_observer()
    a = observer.internal_model.alpha if alpha is None else validate_alpha(alpha)
    if mu is None:
        m = max(observer.mu) if isinstance(observer.mu, tuple) else observer.mu
    elif isinstance(observer.mu, tuple):  # the scaled sets are built for the scenario's gains
        raise InputError.rule("mu", "be left out when observer.internal_model.mu is per joint", mu)
    else:
        m = require_positive("mu", mu)
    return tuple(float(x) for x in a), float(m)


# ----------------------------------------------------------------- the registry of sets
@dataclass(frozen=True)
class SetKind:
    """One registered uncertainty set.

    Attributes
    ----------
    build : callable
        ``build(scenario, samples, *, scale=1.0, **options) -> UncertaintySet``.
    samples : int
        Default number of samples.
    pairs : callable
        Number of pairs built from ``samples`` (the box pairs ``samples (samples + 2)``).
    """

    build: Callable[..., UncertaintySet]
    samples: int
    pairs: Callable[[int], int]


#: The uncertainty sets of ``imdob lmi --set``, in the order help texts list them.
SETS: Registry[SetKind] = Registry(
    "--set",
    {
        "configuration": SetKind(configuration_set, 72, lambda k: k),
        "box": SetKind(box_set, 24, lambda k: k * (k + 2)),
        "ratio": SetKind(ratio_set, 72, lambda k: k),
    },
    {
        "configuration": "(M(q), M_bar(q)) of the actual and nominal arm at the same q",
        "box": "every M with m- I <= M <= m+ I, with every M_bar(q)",
        "ratio": "n = 1, m = r m_bar for r in a band",
    },
)


# ------------------------------------------------------------- random pairs, many joints
#: Range [kg m^2] of each diagonal entry of the model inertia ``M_bar(q)`` of
#: :func:`random_arm_set`, shoulder to flange: the spread of a Franka Panda's joint-space
#: inertia over its workspace (about 0.005 to 3 kg m^2), set by hand, not computed from its
#: model.
PANDA_INERTIA_RANGE = (
    (0.3, 2.5), (1.0, 3.0), (0.1, 1.0), (0.3, 1.2), (0.02, 0.1), (0.02, 0.06), (0.005, 0.02),
)  # fmt: skip


def random_arm_set(
    samples: int = 512,
    *,
    seed: int = 0,
    mismatch: float = 0.05,
    coupling: float = 0.5,
    scale: float = 1.0,
) -> UncertaintySet:
    """Reproducible random pairs ``(M_k, M_bar_k)`` for a 7-joint arm (Panda-like spread).

    Sample ``k`` depends on ``(seed, k)`` only, so a larger set contains a smaller one with
    the same seed (the denser verification set holds the searched samples and new ones):

    * ``M_bar_k = D^(1/2) C D^(1/2)``: ``D`` diagonal, each entry log-uniform in its range of
      :data:`PANDA_INERTIA_RANGE`; ``C = I + coupling S`` with ``S`` a random symmetric
      matrix with zero diagonal and spectral norm 1 (so ``C`` is a correlation-like matrix
      with eigenvalues in ``[1 - coupling, 1 + coupling]``);
    * ``M_k = M_bar_k^(1/2) exp(E) M_bar_k^(1/2)``: ``E`` random symmetric with spectral norm
      ``log(1 + mismatch)``, so every inertia ratio (eigenvalue of ``M_bar^-1 M``) lies in
      ``[1 / (1 + mismatch), 1 + mismatch]`` (the paper's arm: ``[0.835, 1.084]``);
    * ``scale = s`` raises the ratios to the power ``s`` (the geodesic, as for every set).

    Parameters
    ----------
    samples : int
        Number of pairs, ``>= 2``.
    seed : int
        Seed of :func:`numpy.random.default_rng` (with the sample index).
    mismatch : float
        Largest relative inertia error, ``> 0``.
    coupling : float
        Off-diagonal coupling of ``M_bar``, in ``[0, 1)``.
    scale : float
        Geodesic scale of the mismatch.

    Returns
    -------
    UncertaintySet
        Named ``"random"``; ``where["sample"]`` is the sample index.

    Examples
    --------
    >>> u = random_arm_set(3)
    >>> u.M.shape, bool(np.allclose(random_arm_set(5).M[:3], u.M))
    ((3, 7, 7), True)
    """
    samples = validate_samples(samples)
    mismatch = require_positive("mismatch", mismatch)
    coupling = require_finite("coupling", coupling)
    if not 0.0 <= coupling < 1.0:
        raise InputError.rule("coupling", "be in [0, 1)", coupling)
    low, high = np.log(np.array(PANDA_INERTIA_RANGE)).T
    n = len(low)
    M_bar, M = np.empty((samples, n, n)), np.empty((samples, n, n))
    for k in range(samples):
        rng = np.random.default_rng([seed, k])
        root_d = np.exp(0.5 * rng.uniform(low, high))
        C = np.eye(n) + coupling * _unit_symmetric(rng, n, zero_diagonal=True)
        M_bar[k] = root_d[:, None] * C * root_d[None, :]
        w, V = np.linalg.eigh(np.log1p(mismatch) * _unit_symmetric(rng, n, zero_diagonal=False))
        root = _spd_power(M_bar[k], 0.5)
        M[k] = root @ ((V * np.exp(w)) @ V.T) @ root
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    if scale != 1.0:
        M = _scaled(M_bar, M, scale)
    description = (
        f"random: {samples} pairs (M_k, M_bar_k) of a 7-joint arm with a Panda-like inertia "
        f"spread (diagonal of M_bar in [0.005, 3] kg m^2, coupling {coupling:g}), inertia "
        f"ratios in [1/{1 + mismatch:g}, {1 + mismatch:g}]^{scale:g}; seed {seed}"
    )
    where = {"sample": np.arange(samples, dtype=float)}
    return UncertaintySet("random", M, M_bar, where, "sample", description, scale, samples)


def _unit_symmetric(rng: np.random.Generator, n: int, *, zero_diagonal: bool) -> np.ndarray:
    """A random symmetric ``n x n`` matrix of spectral norm 1 (optionally zero diagonal)."""
    X = rng.standard_normal((n, n))
    S = X + X.T
    if zero_diagonal:
        np.fill_diagonal(S, 0.0)
    return S / np.abs(np.linalg.eigvalsh(S)).max()


def _spd_power(M: np.ndarray, power: float) -> np.ndarray:
    """``M^power`` of a symmetric positive definite ``M`` (eigendecomposition)."""
    w, V = np.linalg.eigh(M)
    return (V * w**power) @ V.T
