"""The digital controllers: which continuous blocks are discretized, and how they are wired.

At ``t_k = k Ts`` the controller reads ``q_k`` and ``q'_k`` (as measured), the reference at
``t_k``, and computes the torque ``tau_k``; the torque acting on the arm over ``[t_k, t_k+1)``
is ``u_k = sat(tau_k)`` (``delay = 0``) or ``sat(tau_k-1)`` (``delay = 1``, the hold starting
at zero torque). With ``v = qd'' + kp (qd - q) + kd (qd' - q')`` and ``M-bar = M-bar(q_k)``:

* ``ct`` -- computed torque (4): ``tau = M-bar v + N-bar``; no state.
* ``proposed`` -- the paper's controller in its unit-feedback reading (Fig. 1),
  ``tau = C(s) (tau_r - tau_p-hat)`` with ``C = 1 / (1 - Q_chi)``, as two blocks:

  - the ``zeta`` filter ``zeta' = (mu / sigma) M-bar^-1 (q' - zeta)``, a matrix low-pass of the
    measured ``q'`` (:mod:`imdob.digital.methods`, ``S = Ts (mu / sigma) M-bar(q_k)^-1``), and
    ``r = tau_r - tau_p-hat = M-bar v + (mu / sigma)(zeta - q')`` (``N-bar`` cancels);
  - per joint the internal-model controller ``C(s)`` from ``r`` to ``tau`` in the proof's
    ``eta`` coordinates, ``eta' = A_C eta + (G / sigma) r``, ``tau = C_nu eta + r`` with
    ``A_C = (A_nu - Delta_sigma delta^fl C_nu) / sigma`` (:func:`internal_model_controller`):
    the paper's ``sigma eta' = F eta + G tau`` with ``tau = r + C_nu eta`` substituted, formed
    without the cancellation ``F + G C_nu`` so that its eigenvalues are the internal-model
    frequencies to the last bit. Discretized as one block, ``zoh`` keeps those poles exactly
    at ``exp(+-j w_k Ts)``: the sampled loop still has the internal model. (Discretizing
    ``Q_chi`` alone and closing ``tau = r + Q_chi tau`` at the samples does not: with ``zoh``
    the closed filter's poles move by more than the frequencies themselves.)

  The state update uses the torque actually commanded: ``eta_k+1 = Ad eta_k + Bd (r_k +
  (sat(tau_k) - tau_k) / Dd)``, the conditioning (Hanus) form of ``C``. Without saturation
  it is the plain difference equation; under saturation it is the observer form ``tau = r +
  Q_d sat(tau)`` of Fig. 1 (``Q_d = 1 - 1 / C_d``) fed with the saturated torque: no wind-up
  of the internal model's integrator and oscillators.
  What each method costs: ``zoh`` holds ``q'`` over the sample, so on a ramp of ``q'`` the
  zeta filter's acceleration estimate ``tau_p-hat / m-bar`` is off by the factor ``s / (1 -
  e^-s)``, about ``1 + s / 2`` (``s = Ts mu / (sigma m-bar)``, up to 1.4 at the stability
  limit); Tustin's and Euler's estimates are exact there. So at one ``Ts`` the zoh loop
  tracks worse (on the paper's arm at ``sigma = 0.1``, ``Ts = 1e-4``: 3e-3 rad from the
  continuous run against 4e-5 for Tustin), while only zoh keeps the internal model exactly
  (Tustin warps it to ``(2 / Ts) atan(w Ts / 2)``, Euler moves it off the unit circle). With
  ``q'`` measured by the backward difference, zoh's notches are exact at the samples; with
  the exact ``q'`` sampled they keep a residue of order ``Ts``.
* ``chen`` -- Chen's observer [11], ``z' = X M-bar^-1 (N-bar - u - X q' - z)`` (a matrix
  low-pass with ``S = Ts X M-bar(q_k)^-1``) fed with the saturated torque ``u = sat(tau)``,
  ``d-hat = z + X q'``, ``tau = M-bar v + N-bar - d-hat``. With ``tustin`` the low-pass has a
  direct feedthrough, and ``tau_k`` solves ``tau = a + D sat(tau)`` (:func:`solve_saturated`).

:func:`digital_law` writes these difference equations for any arm model
(:class:`~imdob.plant.base.Manipulator`) with ``(n,)`` vectors: ``M-bar(q_k)`` and
``N-bar(q_k, q'_k)`` from the model, the zeta filter's ``Psi`` and ``Phi`` from the eigenvalues
of the symmetric ``S = Ts (mu / sigma) M-bar^-1`` (:func:`spectral_lowpass`), Chen's from
:meth:`~imdob.digital.methods.Discretization.lowpass`. The sampled-data simulation runs it for
every arm; for the paper's 2-link arm it has the same equations written on floats
(:mod:`imdob.digital.simulate`), which agree with these to round-off (tested).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from imdob._registry import Registry
from imdob.controllers import chen_gain
from imdob.digital.methods import DISCRETIZATIONS, Discretization
from imdob.observer.filter import InternalModel, output_row, shift_matrix
from imdob.observer.saturation import saturation, solve_saturated

if TYPE_CHECKING:  # pragma: no cover
    from imdob.plant.base import Manipulator
    from imdob.scenario.digital import DigitalSettings
    from imdob.scenario.model import Scenario

#: A joint vector of floats: a tuple on the 2-link float path, an ndarray on the generic one.
Vector = Sequence[float]
#: ``law(k, q_k, q'_k) -> (tau_k, sat(tau_k))`` from the measured angles and rates.
Law = Callable[[int, Vector, Vector], tuple[Vector, Vector]]

#: The controllers a digital study can implement.
CONTROLLERS: Registry[str] = Registry(
    "controller",
    {
        "proposed": "computed torque and the internal-model observer (Fig. 1, eq. 11)",
        "chen": "computed torque and Chen's observer [11]",
        "ct": "computed torque (4) alone",
    },
)


def internal_model_controller(
    im: InternalModel,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``C(s) = 1 / (1 - Q_chi(s))`` of one joint, from ``r = tau_r - tau_p-hat`` to ``tau``.

    Parameters
    ----------
    im : InternalModel
        Frequencies, ``alpha`` and ``sigma``.

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, D)``: ``A = (A_nu - Delta_sigma delta^fl C_nu) / sigma`` (companion form,
        eigenvalues ``0, +-j w_k``), ``B = G / sigma``, ``C = C_nu``, ``D = [[1]]``.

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
    scenario: Scenario, method: Discretization, sample_period: float
) -> tuple[np.ndarray, float]:
    """The discrete ``C(s)`` of every joint as one row update (module docstring).

    A joint's row ``[eta_k, w_k]`` (``w_k = r_k + (sat(tau_k) - tau_k) / Dd``, the conditioned
    input) times ``E = [[Ad^T, Ad^T Cd^T], [Bd^T, Bd^T Cd^T]]`` is ``[eta_k+1, Cd eta_k+1]``:
    the state and the next output's part without feedthrough, ``tau_k+1 = Cd eta_k+1 + Dd r``.

    Parameters
    ----------
    scenario : Scenario
        Its internal model (frequencies, ``alpha``, ``sigma``).
    method : Discretization
    sample_period : float
        [s].

    Returns
    -------
    E : ndarray, shape (nu + 1, nu + 1)
    Dd : float
        The feedthrough.
    """
    nu = scenario.internal_model.nu
    Ad, Bd, Cd, Dd = method.lti(*internal_model_controller(scenario.internal_model), sample_period)
    ext = np.zeros((nu + 1, nu + 1))
    ext[:nu, :nu], ext[nu, :nu] = Ad.T, Bd[:, 0]
    ext[:, nu] = ext[:, :nu] @ Cd[0]
    return ext, float(Dd[0, 0])


def spectral_lowpass(
    method: Discretization, gain: float, M: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(Psi, Phi)`` of the low-pass with ``S = gain M^-1``, ``M`` symmetric positive definite.

    ``S`` is symmetric with the eigenvectors ``V`` of ``M`` and eigenvalues ``gain / lambda_i``,
    so ``Psi = V psi(S_i) V^T`` and ``Phi = V phi(S_i) V^T`` with each mode's scalar
    ``psi, phi`` from :attr:`Discretization.lowpass_2x2` of diagonal pairs: for ``zoh`` the
    exponential of an ``n x n`` matrix costs one ``eigh`` instead of 18 products (7 joints:
    about 15 us instead of 80).

    Parameters
    ----------
    method : Discretization
    gain : float
        ``Ts mu / sigma`` for the zeta filter.
    M : ndarray, shape (n, n)

    Returns
    -------
    tuple of ndarray
        ``Psi`` and ``Phi``, each ``(n, n)``.
    """
    lam, V = np.linalg.eigh(M)
    s = (gain / lam).tolist()
    s += s[-1:] * (len(s) % 2)  # an even count: the last mode twice
    psi, phi = [], []
    for a, d in zip(s[::2], s[1::2], strict=True):
        (p1, _, _, p2), (f1, _, _, f2) = method.lowpass_2x2(a, 0.0, 0.0, d)
        psi += [p1, p2]
        phi += [f1, f2]
    n = lam.size
    return (V * psi[:n]) @ V.T, (V * phi[:n]) @ V.T


def digital_law(
    scenario: Scenario,
    settings: DigitalSettings,
    controller: str,
    references: np.ndarray,
    model: Manipulator | None = None,
) -> Law:
    """The controller's difference equations (module docstring) for any arm model.

    Parameters
    ----------
    scenario : Scenario
        Gains, ``mu``, ``sigma``, Chen's ``c``, internal model.
    settings : DigitalSettings
        Sample period, method, torque limits.
    controller : {"proposed", "chen", "ct"}
    references : ndarray, shape (3, n, K)
        ``qd``, ``qd'``, ``qd''`` at the samples.
    model : Manipulator, optional
        The controller's model (default the scenario's nominal arm).

    Returns
    -------
    callable
        ``law(k, q, q') -> (tau, sat(tau))``, ``(n,)`` arrays; it keeps the controller's
        state, so call it once per sample, ``k = 0, 1, ...``.

    Examples
    --------
    >>> from imdob.scenario.digital import DigitalSettings
    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> refs = np.zeros((3, 2, 1))
    >>> law = digital_law(paper, DigitalSettings(), "ct", refs)
    >>> tau, u = law(0, np.zeros(2), np.zeros(2))
    >>> bool(np.allclose(tau, paper.arm("nominal").gravity(np.zeros(2))))
    True
    """
    model = scenario.arm("nominal") if model is None else model
    method = DISCRETIZATIONS[settings.method]
    T = settings.sample_period
    refs = np.ascontiguousarray(np.moveaxis(references, 2, 0))  # (K, 3, n)
    n = references.shape[1]
    kp, kd = scenario.kp, scenario.kd
    sat = saturation(settings.torque_limits)
    inertia, bias = model.inertia, model.bias

    def outer(k: int, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M-bar(q)`` and ``v = qd'' + kp (qd - q) + kd (qd' - q')``."""
        qd, dqd, ddqd = refs[k]
        return inertia(q), ddqd + kp * (qd - q) + kd * (dqd - w)

    if controller == "ct":

        def computed_torque(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
            q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
            M, v = outer(k, q, w)
            tau = M @ v + bias(q, w)
            return tau, np.asarray(sat(tau), dtype=float)

        return computed_torque
    state: dict[str, np.ndarray] = {}  # zeta, or Chen's z, carried to the next sample

    if controller == "proposed":
        g = scenario.mu / scenario.sigma
        ext, dd = internal_model_recursion(scenario, method, T)
        nu = ext.shape[0] - 1
        state["row"] = np.zeros((n, nu + 1))  # eta(0) = 0

        def proposed(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
            q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
            M, v = outer(k, q, w)
            psi, phi = spectral_lowpass(method, T * g, M)
            xi = w if k == 0 else state["xi"]  # zeta(0) = q'(0): the filter starts at rest
            x = psi @ (xi - w)  # zeta - q'
            state["xi"] = w + phi @ x
            r = M @ v + g * x  # r = tau_r - tau_p-hat
            row = state["row"]
            tau = row[:, nu] + dd * r
            u = np.asarray(sat(tau), dtype=float)
            row[:, nu] = r + (u - tau) / dd
            state["row"] = row @ ext
            return tau, u

        return proposed

    X = chen_gain(scenario.chen_c, n)
    implicit = method.name == "tustin"
    limits = settings.torque_limits

    def chen(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
        q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
        M, v = outer(k, q, w)
        n_bar = bias(q, w)
        tau_r, xw = M @ v + n_bar, X @ w
        S = T * np.linalg.solve(M.T, X.T).T  # Ts X M-bar^-1
        psi, phi = method.lowpass(S)
        if k == 0 or not implicit:
            z = -xw if k == 0 else state["xi"]  # d-hat(0) = 0
            tau = tau_r - z - xw
            u = np.asarray(sat(tau), dtype=float)
        else:  # z = c + Psi (xi - c), c = N-bar - sat(tau) - X q': tau = a + (I - Psi) sat(tau)
            a = tau_r - n_bar - psi @ (state["xi"] - n_bar + xw)
            tau = a + S @ a / 2  # (I - (I - Psi))^-1 = I + S / 2
            u = np.asarray(sat(tau), dtype=float)
            if np.any(u != tau):
                tau = solve_saturated(a, np.eye(n) - psi, limits)
                u = np.asarray(sat(tau), dtype=float)
            z = tau_r - xw - tau
        c = n_bar - u - xw
        state["xi"] = c + phi @ (z - c)
        return tau, u

    return chen
