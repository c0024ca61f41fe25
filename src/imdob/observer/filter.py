"""The internal model of the disturbance and the observer filter Q_chi (paper, eq. 11).

Notation follows ``docs/theory.md`` (sections 1, 4-6). For a frequency set ``W`` (``0`` allowed,
for a
constant) the disturbance's minimal polynomial is

    D(s) = s^[0 in W] * prod_{w in W, w > 0} (s^2 + w^2) = s^nu + delta_nu s^(nu-1) + ... + delta_1,

and ``alpha = (alpha_1, ..., alpha_nu)`` makes ``p_alpha(p) = p^nu + alpha_nu p^(nu-1) + ... +
alpha_1`` Hurwitz. Per joint, the filter of eq. (11) is

    chi' = (A_nu - Delta_sigma^-1 alpha^fl C_nu) chi + (Delta_sigma^-1 alpha^fl - delta^fl) tau,
    Q_chi(s) tau = C_nu chi,

with ``A_nu`` the shift matrix, ``C_nu = [1, 0, ..., 0]`` and ``Delta_sigma = diag(sigma, ...,
sigma^nu)``. It is in observable canonical form, so ``C_nu (sI - A)^-1 = [s^(nu-1), ..., 1] /
det(sI - A)`` and

    1 - Q_chi(s) = sigma^nu D(s) / p_alpha(sigma s).

Realization (11) has entries up to ``sigma^-nu``; the coordinates of the paper's proof,
``eta = sigma^-1 Delta_sigma chi``, give the well-conditioned realization

    sigma eta' = (A_nu - alpha^fl C_nu) eta + (alpha^fl - Delta_sigma delta^fl) tau,
    output C_nu eta = C_nu chi,

which imdob uses for every numerical computation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np

from imdob.errors import InputError, format_value, require_open_interval

if TYPE_CHECKING:
    import control

#: Relative tolerance for pairing complex roots with their conjugates.
_CONJUGATE_RTOL = 1e-9
#: Smallest positive frequency: its square is the smallest normal double.
_SMALLEST_FREQUENCY = float(np.sqrt(np.finfo(float).tiny))
#: ``log`` of the largest double.
_LOG_MAX = float(np.log(np.finfo(float).max))


def shift_matrix(nu: int) -> np.ndarray:
    """``A_nu``: the ``nu x nu`` matrix with ones on the first superdiagonal."""
    return np.eye(nu, k=1)


def output_row(nu: int) -> np.ndarray:
    """``C_nu = [1, 0, ..., 0]`` as a ``1 x nu`` array."""
    row = np.zeros((1, nu))
    row[0, 0] = 1.0
    return row


@dataclass(frozen=True)
class DisturbanceModel:
    """The frequency set of the modelled disturbance and its minimal polynomial ``D(s)``.

    Parameters
    ----------
    frequencies : tuple of float
        Distinct, non-negative angular frequencies [rad/s], sorted ascending; ``0`` stands for
        a constant component. Use :meth:`from_frequencies` to build one from user input.
    """

    frequencies: tuple[float, ...]

    def __post_init__(self) -> None:
        validate_frequencies(self.frequencies)

    @classmethod
    def from_frequencies(cls, frequencies: Sequence[float]) -> DisturbanceModel:
        """Validate and sort a user-given frequency set."""
        values = validate_frequencies(frequencies)
        return cls(tuple(sorted(values)))

    @property
    def nu(self) -> int:
        """Order of the disturbance model, ``deg D``."""
        return sum(1 if w == 0.0 else 2 for w in self.frequencies)

    @cached_property
    def polynomial(self) -> np.ndarray:
        """Coefficients of ``D(s)``, highest power first (``[1, delta_nu, ..., delta_1]``)."""
        poly = np.array([1.0])
        for w in self.frequencies:
            factor = np.array([1.0, 0.0]) if w == 0.0 else np.array([1.0, 0.0, w * w])
            poly = np.polymul(poly, factor)
        return poly

    @property
    def delta(self) -> np.ndarray:
        """``(delta_1, ..., delta_nu)``."""
        return self.polynomial[1:][::-1].copy()

    @property
    def delta_fl(self) -> np.ndarray:
        """``delta^fl = (delta_nu, ..., delta_1)``."""
        return self.polynomial[1:].copy()

    @property
    def expected_poles(self) -> tuple[complex, ...]:
        """Roots of ``D``: ``0`` if present, then ``+j w`` and ``-j w`` for each ``w > 0``."""
        poles: list[complex] = []
        for w in self.frequencies:
            poles.extend([0j] if w == 0.0 else [complex(0, w), complex(0, -w)])
        return tuple(poles)


def validate_frequencies(frequencies: Sequence[float], name: str = "frequencies") -> list[float]:
    """Check a frequency set: non-empty, finite, non-negative, no repeats, ``D(s)`` representable.

    Every positive ``w`` must have ``w^2`` above the smallest normal double, and ``prod (1 +
    w^2)`` (a bound on every coefficient of ``D``) must be finite. Returns the values as floats
    (in the given order); errors name ``name``.
    """
    values = list(frequencies)
    if not values:
        raise InputError.rule(name, "be a non-empty set", values)
    out: list[float] = []
    for w in values:
        try:
            v = float(w)
        except (TypeError, ValueError):
            raise InputError.rule(name, "contain only real numbers", w) from None
        if not np.isfinite(v):
            raise InputError.rule(name, "contain only finite numbers", w)
        if v < 0:
            raise InputError.rule(name, "be >= 0 (0 for a constant)", w)
        if 0 < v < _SMALLEST_FREQUENCY:
            raise InputError.rule(
                name, f"be 0 or >= {_SMALLEST_FREQUENCY:.3g} (w^2 must not underflow)", w
            )
        if v in out:
            raise InputError.rule(name, "not repeat a frequency", w)
        out.append(v)
    if sum(np.logaddexp(0.0, 2.0 * np.log(v)) for v in out if v > 0) >= _LOG_MAX:
        raise InputError.rule(
            name, "keep prod (1 + w^2) below 1.8e308 (D(s) in double precision)", out
        )
    return out


def alpha_from_poles(poles: Sequence[complex], nu: int | None = None) -> np.ndarray:
    """Coefficients ``(alpha_1, ..., alpha_nu)`` of ``p_alpha`` from its roots.

    Parameters
    ----------
    poles : sequence of complex
        Roots of ``p_alpha``; each must have a negative real part, and complex roots must
        come with their conjugates.
    nu : int, optional
        Required number of roots (the order of the disturbance model).

    Raises
    ------
    InputError
        See :func:`validate_alpha_poles`.

    Examples
    --------
    >>> alpha_from_poles([-1, -1])      # p^2 + 2 p + 1
    array([1., 2.])
    """
    return _monic_coefficients(validate_alpha_poles(poles, nu))[1:][::-1].copy()


def validate_alpha_poles(
    poles: Sequence[complex], nu: int | None = None, name: str = "alpha_poles"
) -> np.ndarray:
    """Check roots of ``p_alpha`` and return them as a complex array.

    Parameters
    ----------
    poles : sequence of complex
        The roots.
    nu : int, optional
        Required number of roots (the order of the disturbance model).
    name : str
        Parameter or scenario key named in the error message.

    Returns
    -------
    numpy.ndarray
        The roots, complex.

    Raises
    ------
    InputError
        Unless: ``nu`` roots (if given), finite, each in the open left half-plane, each complex
        root with its conjugate, and ``p_alpha`` built from them finite and Hurwitz in double
        precision (no root so large that a coefficient overflows, none so close to 0 that the
        constant coefficient underflows). The message names the offending root.

    Examples
    --------
    >>> validate_alpha_poles([-1], nu=2)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: alpha_poles must have nu = 2 entries, got [-1]
    """
    roots = np.array([complex(p) for p in poles], dtype=complex)
    if nu is not None and roots.size != nu:
        raise InputError.rule(name, f"have nu = {nu} entries", list(poles))
    if roots.size == 0:
        raise InputError.rule(name, "be non-empty", list(poles))
    if not np.all(np.isfinite(roots)):
        raise InputError.rule(name, "be finite", list(poles))
    for r in roots:
        if r.real >= 0:
            raise InputError(
                f"{name} must lie in the open left half-plane (p_alpha Hurwitz), "
                f"got root {format_value(_shown(r))}"
            )
    unmatched = list(roots[np.abs(roots.imag) > 0])
    while unmatched:
        r = unmatched.pop(0)
        scale = max(abs(r), 1.0)
        partners = [
            i for i, c in enumerate(unmatched) if abs(c - r.conjugate()) <= _CONJUGATE_RTOL * scale
        ]
        if not partners:
            raise InputError(
                f"{name} must contain each complex root with its conjugate, "
                f"got {format_value(r)} without {format_value(r.conjugate())}"
            )
        unmatched.pop(partners[0])
    with np.errstate(over="ignore", invalid="ignore"):
        coefficients = _monic_coefficients(roots)
    if not np.all(np.isfinite(coefficients)):
        largest = roots[np.argmax(np.abs(roots))]
        raise InputError.rule(
            name, "give p_alpha finite coefficients (a root is too large)", _shown(largest)
        )
    if _hurwitz_violation(coefficients) is not None:
        smallest = roots[np.argmin(np.abs(roots))]
        if abs(smallest) < _NEAR_ZERO * max(1.0, float(np.max(np.abs(roots)))):
            raise InputError.rule(
                name,
                "give a p_alpha that is Hurwitz in double precision (a root is too close to 0)",
                _shown(smallest),
            )
        raise InputError.rule(
            name,
            f"give a p_alpha of degree nu = {roots.size} that is still Hurwitz once its "
            "coefficients are rounded to doubles (at this degree rounding alone moves roots "
            f"to the right half-plane; all roots at -1 work up to nu = {MAX_DEFAULT_NU}: use "
            "fewer frequencies or spread the roots)",
            _shown(smallest),
        )
    return roots


#: A root this close to 0 (relative to the largest, at least 1) is blamed for a p_alpha that
#: is not Hurwitz in double precision; otherwise the degree is.
_NEAR_ZERO = 1e-8
#: Largest nu for which p_alpha = (s + 1)^nu (the default alpha) is Hurwitz in double
#: precision (Routh's test on the rounded coefficients; measured: nu = 103 fails).
MAX_DEFAULT_NU = 102


def _shown(root: complex) -> complex | float:
    """A root as an error message shows it: real roots without ``+0j``."""
    return complex(root) if root.imag else float(root.real)


def _monic_coefficients(roots: np.ndarray) -> np.ndarray:
    """``[1, alpha_nu, ..., alpha_1]``: the real coefficients of ``prod (p - r)``."""
    return np.real(np.poly(roots))


def validate_sigma(sigma: float, nu: int, name: str = "sigma") -> float:
    """Check the time scale: ``0 < sigma < 1`` and ``sigma^nu`` a normal double.

    Realization (11) and the simulation tolerances scale with ``sigma^-k`` up to ``k = nu``;
    below the bound they overflow.

    Parameters
    ----------
    sigma : float
        The time-scale parameter.
    nu : int
        Order of the internal model, ``>= 1``.
    name : str
        Parameter or scenario key named in the error message.

    Returns
    -------
    float
        ``sigma``.

    Raises
    ------
    InputError
        ``sigma`` outside ``(0, 1)``, or ``sigma^nu`` below the smallest normal double.

    Examples
    --------
    >>> validate_sigma(0.001, 7)
    0.001
    """
    value = require_open_interval(name, sigma, 0.0, 1.0)
    tiny = np.finfo(float).tiny
    if value**nu < tiny:
        raise InputError.rule(
            name,
            f"be >= {tiny ** (1.0 / nu):.2g} for nu = {nu} (sigma^nu must not underflow)",
            sigma,
        )
    return value


def validate_alpha(
    alpha: Sequence[float], nu: int | None = None, name: str = "alpha"
) -> np.ndarray:
    """Check coefficients ``(alpha_1, ..., alpha_nu)``: right count, finite, ``p_alpha`` Hurwitz.

    Errors name ``name``.
    """
    a = np.array(alpha, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise InputError.rule(name, "be a non-empty list of numbers", list(alpha))
    if nu is not None and a.size != nu:
        raise InputError.rule(name, f"have nu = {nu} entries", list(alpha))
    if not np.all(np.isfinite(a)):
        raise InputError.rule(name, "be finite", list(alpha))
    worst = _hurwitz_violation(np.concatenate(([1.0], a[::-1])))
    if worst is not None:
        raise InputError(
            f"{name} must make p_alpha Hurwitz (all roots in the open left half-plane), "
            f"got root {format_value(_shown(worst))}"
        )
    return a


def _hurwitz_violation(coefficients: np.ndarray) -> complex | None:
    """``None`` if the polynomial (highest power first) is Hurwitz, else its rightmost root."""
    return _hurwitz_violation_of(tuple(float(c) for c in coefficients))


@lru_cache(maxsize=1024)
def _hurwitz_violation_of(coefficients: tuple[float, ...]) -> complex | None:
    """:func:`_hurwitz_violation`, remembered: an analysis checks the same ``alpha`` hundreds
    of times (every ``A_psi`` and changed ``sigma`` of a loop analysis; exact arithmetic)."""
    roots = np.roots(coefficients)
    worst = roots[np.argmax(roots.real)]
    # np.roots rounds: roots on the imaginary axis come out with real parts of either sign,
    # so the decision is the exact Routh test; the computed root only names the culprit.
    if worst.real >= 0 or not _routh_hurwitz(coefficients):
        return complex(worst)
    return None


def _routh_hurwitz(coefficients: Sequence[float]) -> bool:
    """Whether the polynomial (highest power first, leading coefficient > 0) is Hurwitz.

    Routh's test in exact rational arithmetic on the given doubles: every entry of the first
    column must be positive (a zero means a root on the imaginary axis or to its right).
    """
    above = [Fraction(c) for c in coefficients[0::2]]
    below = [Fraction(c) for c in coefficients[1::2]]
    for _ in range(len(coefficients) - 1):
        if not below or below[0] <= 0:
            return False
        below = below + [Fraction(0)] * (len(above) - len(below))
        ratio = above[0] / below[0]
        above, below = below, [x - ratio * y for x, y in zip(above[1:], below[1:], strict=True)]
    return True


@dataclass(frozen=True)
class InternalModel:
    """The observer filter ``Q_chi`` of eq. (11) for one joint.

    Parameters
    ----------
    disturbance : DisturbanceModel
        Frequency set and ``D(s)``.
    alpha : tuple of float
        ``(alpha_1, ..., alpha_nu)``; ``p_alpha`` must be Hurwitz.
    sigma : float
        Time-scale parameter, ``0 < sigma < 1``.

    Examples
    --------
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=0.001)
    >>> im.nu
    7
    >>> float(abs(im.one_minus_q(2j)))
    0.0
    """

    disturbance: DisturbanceModel
    alpha: tuple[float, ...]
    sigma: float

    def __post_init__(self) -> None:
        require_open_interval("sigma", self.sigma, 0.0, 1.0)
        validate_alpha(self.alpha, self.disturbance.nu)

    @classmethod
    def design(
        cls,
        frequencies: Sequence[float],
        sigma: float,
        *,
        alpha_poles: Sequence[complex] | None = None,
        alpha: Sequence[float] | None = None,
    ) -> InternalModel:
        """Build the filter from a frequency set, ``sigma`` and ``alpha`` (roots or coefficients).

        Parameters
        ----------
        frequencies : sequence of float
            Disturbance frequencies [rad/s], ``0`` for a constant.
        sigma : float
            ``0 < sigma < 1``.
        alpha_poles : sequence of complex, optional
            Roots of ``p_alpha``. Default: all at ``-1`` (binomial coefficients).
        alpha : sequence of float, optional
            Coefficients ``(alpha_1, ..., alpha_nu)`` instead of roots.
        """
        disturbance = DisturbanceModel.from_frequencies(frequencies)
        nu = disturbance.nu
        if alpha is not None and alpha_poles is not None:
            raise InputError.rule("alpha", "not be given together with alpha_poles", list(alpha))
        if alpha is not None:
            coefficients = validate_alpha(alpha, nu)
        else:
            coefficients = alpha_from_poles([-1.0] * nu if alpha_poles is None else alpha_poles, nu)
        sigma = require_open_interval("sigma", sigma, 0.0, 1.0)
        return cls(disturbance, tuple(float(a) for a in coefficients), sigma)

    # ----------------------------------------------------------------- polynomials
    @property
    def nu(self) -> int:
        """Order of the internal model."""
        return self.disturbance.nu

    @property
    def alpha_fl(self) -> np.ndarray:
        """``alpha^fl = (alpha_nu, ..., alpha_1)``."""
        return np.array(self.alpha[::-1])

    @property
    def p_alpha(self) -> np.ndarray:
        """Coefficients of ``p_alpha(p)``, highest power first."""
        return np.concatenate(([1.0], self.alpha_fl))

    @property
    def alpha_poles(self) -> np.ndarray:
        """Roots of ``p_alpha``."""
        return np.roots(self.p_alpha)

    @property
    def denominator(self) -> np.ndarray:
        """Coefficients of ``p_alpha(sigma s)`` in ``s``, highest first (bounded by max alpha)."""
        powers = self.sigma ** np.arange(self.nu, -1, -1)
        return self.p_alpha * powers

    @property
    def numerator(self) -> np.ndarray:
        """Coefficients of ``p_alpha(sigma s) - sigma^nu D(s)`` (degree ``nu - 1``)."""
        diff = self.denominator - self.sigma**self.nu * self.disturbance.polynomial
        return diff[1:]

    # ----------------------------------------------------------------- realizations
    def paper_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` of realization (11); ill-conditioned for small ``sigma``."""
        nu = self.nu
        inv_delta = self.sigma ** -np.arange(1.0, nu + 1)
        a_fl = inv_delta * self.alpha_fl
        A = shift_matrix(nu) - np.outer(a_fl, output_row(nu)[0])
        B = (a_fl - self.disturbance.delta_fl).reshape(nu, 1)
        return A, B, output_row(nu)

    def scaled_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F, G, C)`` of the eta coordinates: ``sigma eta' = F eta + G tau``, ``y = C eta``.

        ``F = A_nu - alpha^fl C_nu`` does not depend on ``sigma``; ``G = alpha^fl - Delta_sigma
        delta^fl``.
        """
        nu = self.nu
        F = shift_matrix(nu) - np.outer(self.alpha_fl, output_row(nu)[0])
        Delta = self.sigma ** np.arange(1.0, nu + 1)
        G = (self.alpha_fl - Delta * self.disturbance.delta_fl).reshape(nu, 1)
        return F, G, output_row(nu)

    def paper_realization(self) -> control.StateSpace:
        """Realization (11) of ``Q_chi`` as a :class:`control.StateSpace` (states ``chi``)."""
        import control

        A, B, C = self.paper_matrices()
        return control.ss(
            A, B, C, 0.0, inputs="tau", outputs="Qtau", states=signal_names("chi", self.nu)
        )

    def scaled_realization(self) -> control.StateSpace:
        """Well-conditioned realization of ``Q_chi`` (states ``eta``), same transfer function."""
        import control

        F, G, C = self.scaled_matrices()
        return control.ss(
            F / self.sigma,
            G / self.sigma,
            C,
            0.0,
            inputs="tau",
            outputs="Qtau",
            states=signal_names("eta", self.nu),
        )

    def transfer_function(self) -> control.TransferFunction:
        """``Q_chi(s) = (p_alpha(sigma s) - sigma^nu D(s)) / p_alpha(sigma s)``."""
        import control

        return control.tf(self.numerator, self.denominator, inputs="tau", outputs="Qtau")

    # ----------------------------------------------------------------- evaluation
    def one_minus_q(self, s: complex | np.ndarray) -> np.ndarray:
        """``1 - Q_chi(s) = sigma^nu D(s) / p_alpha(sigma s)``, evaluated in factored form.

        The internal-model zeros are explicit, so the result vanishes exactly at ``s = j w_k``
        and keeps full relative accuracy near them (no cancellation of ``1 - Q``).
        """
        s = np.asarray(s, dtype=complex)
        # p_alpha(sigma s) / sigma^nu = prod (s - r / sigma). Each factor of D is divided by as
        # many of these as its degree: the ratios tend to 1 at large |s|, where the products
        # themselves overflow (|s|^nu > 1e308: |s| > 1e44 for nu = 7, the band of the margins
        # at sigma = 1e-40).
        roots = [r / self.sigma for r in self.alpha_poles]
        value = np.ones_like(s)
        for w in self.disturbance.frequencies:
            factor = [s] if w == 0.0 else [s - 1j * w, s + 1j * w]
            for f in factor:
                value = value * (f / (s - roots.pop(0)) if roots else f)
        for r in roots:
            value = value / (s - r)
        return value

    def q(self, s: complex | np.ndarray) -> np.ndarray:
        """``Q_chi(s)`` evaluated from the scaled realization."""
        F, G, C = self.scaled_matrices()
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        eye = np.eye(self.nu)
        values = [(C @ np.linalg.solve(self.sigma * z * eye - F, G))[0, 0] for z in s.ravel()]
        return np.array(values).reshape(s.shape)


def signal_names(prefix: str, count: int) -> list[str]:
    """``["x[0]", ..., "x[count-1]"]``: python-control signal names for a vector signal."""
    return [f"{prefix}[{i}]" for i in range(count)]
