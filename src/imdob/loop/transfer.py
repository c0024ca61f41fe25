"""Loop transfer functions in the stretched frequency ``p = sigma s`` as python-control objects.

The loop at the plant input has the form ``L = C(s) K(s)`` with a scalar ``C = Nc / Dc`` and a
polynomial matrix ``K = P / d``:

* proposed, ``tau_r`` frozen: ``C = p_alpha(sigma s) / (sigma^nu D(s))``,
  ``K = M-bar F(s) M^-1``;
* proposed, outer loop closed: the same ``C``, ``K = M-bar (F + (kd s + kp) / s^2) M^-1``;
* Chen, ``tau_r`` frozen: ``C = 1 / s``, ``K = X M^-1``;
* Chen, outer loop closed: ``C = 1 / s``, ``K = (X + (s I + L) M-bar (kd s + kp) / s^2) M^-1``.

Written in ``p = t s`` (``t`` the time scale, ``sigma`` by default) every coefficient is of
order one: ``Dc`` becomes ``prod (p or p^2 + t^2 w^2)``, ``F = (I + (sigma p / (mu t)) M-bar)^-1``.
The loop-at-a-time ``L_i`` (loop ``i`` cut, the other closed) of a 2x2 loop follows without
cancellation from ``L_i = [C K_ii + C^2 det K] / (1 + C K_jj)``:

    L_i = Nc (P_ii Dc d + Nc det P) / (Dc d (Dc d + Nc P_jj)).

The factors are exact formulas of these two observers (:data:`EXACT`); other observers have
their state-space interconnections (:mod:`imdob.loop.blocks`) and imdob's own margins, which need
no polynomials. These are the same transfer functions the :mod:`control` interconnections of
:mod:`imdob.loop.blocks` realise (a test checks it), with exact coefficients, for use with
python-control's tools. Those tools work on the expanded polynomials, whose internal-model
factor ``prod (p^2 + sigma^2 w_k^2)`` loses its roots in rounding as ``sigma`` shrinks (below
``sigma ~ 1e-8`` for the paper's loop python-control's margins and Nyquist counts go wrong):
imdob's own margins and verdicts (:mod:`imdob.loop.margins`) evaluate the factored form instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.observer import ChenObserver, InternalModelObserver, Observer

Poly = np.ndarray  # coefficients, highest power first

#: The observer classes whose loop polynomials have exact formulas here (module docstring).
EXACT: tuple[type[Observer], ...] = (InternalModelObserver, ChenObserver)


def _add(*polys: Poly) -> Poly:
    out = np.zeros(1)
    for p in polys:
        out = np.polyadd(out, p)
    return out


def _mul(*polys: Poly) -> Poly:
    out = np.ones(1)
    for p in polys:
        out = np.polymul(out, p)
    return out


def _trim(p: Poly) -> Poly:
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    return p[nz[0] :] if nz.size else np.zeros(1)


@dataclass(frozen=True)
class LoopPolynomials:
    """``L(p) = Nc(p) / Dc(p) * P(p) / d(p)`` with ``P`` an ``n x n`` matrix of polynomials."""

    Nc: Poly
    Dc: Poly
    P: tuple[tuple[Poly, ...], ...]
    d: Poly
    time_scale: float


def loop_polynomials(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
    *,
    outer: bool = False,
    time_scale: float | None = None,
) -> LoopPolynomials:
    """The factors of the loop at the plant input in ``p = time_scale * s`` (``n <= 2``).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`): an instance of
        one of :data:`EXACT`.
    outer : bool
        Close the computed-torque loop too (``L_full``); default: ``tau_r`` frozen (``L``).
    time_scale : float, optional
        Default the internal-model observer's ``sigma`` (the loop's, for Chen's).

    Returns
    -------
    LoopPolynomials
    """
    n = loop.n
    if n > 2:
        raise InputError.rule("loop size", "be 1 or 2 for transfer functions", n)
    obs = loop.observer(observer)
    if not isinstance(obs, EXACT):
        names = ", ".join(c.name for c in EXACT)
        raise InputError.rule("observer", f"be one of {names} for loop polynomials", obs.name)
    if time_scale is None:
        sigma_of = obs if isinstance(obs, InternalModelObserver) else loop.observer("proposed")
        t = sigma_of.sigma
    else:
        t = float(time_scale)
    M_inv = np.linalg.inv(loop.M)
    Mb = loop.M_bar
    eye = np.eye(n)
    # A matrix polynomial is an array of shape (degree + 1, n, n), highest power first.
    outer_num = np.array([loop.kd * t, loop.kp * t * t])  # (kd s + kp) s^-2 = this / p^2
    if isinstance(obs, InternalModelObserver):
        im = obs.internal_model
        Nc = im.p_alpha * (t / im.sigma) ** np.arange(
            im.nu + 1
        )  # p_alpha(sigma p / t) / (sigma / t)^nu
        Dc = np.ones(1)
        for w in im.disturbance.frequencies:
            Dc = np.polymul(Dc, [1.0, 0.0] if w == 0.0 else [1.0, 0.0, (t * w) ** 2])
        X = (obs.sigma / (obs.joint_gains(n) * t))[:, None] * Mb  # F = (I + p X)^-1
        if n == 1:
            adj = np.array([[[0.0]], [[1.0]]])
            d = np.array([X[0, 0], 1.0])
        else:
            adj = np.array([np.trace(X) * eye - X, eye])  # adj(I + p X), 2 x 2
            d = np.array([np.linalg.det(X), np.trace(X), 1.0])
        P = np.einsum("ij,kjl,lm->kim", Mb, adj, M_inv)
        if outer:  # M-bar (p^2 adj + outer_num d I) M^-1 / (p^2 d)
            p2_adj = np.concatenate([adj, np.zeros((2, n, n))])
            od = np.polymul(outer_num, d)
            od = np.concatenate([np.zeros(p2_adj.shape[0] - od.size), od])
            P = np.einsum("ij,kjl,lm->kim", Mb, p2_adj + od[:, None, None] * eye, M_inv)
            d = np.polymul(d, [1.0, 0.0, 0.0])
    else:
        X = obs.gain(n)
        Lc = X @ np.linalg.inv(Mb)
        Nc, Dc = np.array([t]), np.array([1.0, 0.0])  # 1/s = t/p
        if outer:  # (X p^2 + (p I + t L) M-bar (kd p + kp t)) M^-1 / p^2
            first = np.array([eye, t * Lc]) @ Mb / t  # (p I + t L) M-bar / t, degree 1
            prod = np.array(
                [
                    outer_num[0] * first[0],
                    outer_num[0] * first[1] + outer_num[1] * first[0],
                    outer_num[1] * first[1],
                ]
            )
            P = (np.array([X, np.zeros((n, n)), np.zeros((n, n))]) + prod) @ M_inv
            d = np.array([1.0, 0.0, 0.0])
        else:
            P, d = (X @ M_inv)[None], np.ones(1)
    entries = tuple(tuple(_trim(P[:, i, j]) for j in range(n)) for i in range(n))
    return LoopPolynomials(_trim(Nc), _trim(Dc), entries, _trim(d), t)


def loop_transfer_function(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
    *,
    joint: int | None = None,
    outer: bool = False,
    time_scale: float | None = None,
) -> control.TransferFunction:
    """SISO loop transfer function in ``p = time_scale * s`` (default ``time_scale = sigma``).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`): an instance of
        one of :data:`EXACT`.
    joint : int, optional
        For a 2x2 loop, the loop-at-a-time ``L_i`` (0-based ``i``, the other loop closed);
        required when ``loop.n == 2``.
    outer : bool
        Close the computed-torque loop too (``L_full``).
    time_scale : float, optional
        Default as :func:`loop_polynomials`.

    Returns
    -------
    control.TransferFunction
        SISO, input ``u``, output ``y``.

    Examples
    --------
    >>> from imdob.observer.filter import InternalModel
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=1e-3)
    >>> observers = (InternalModelObserver(50, im), ChenObserver(1000))
    >>> loop = LinearLoop.siso(1.0, 1.0, kp=45, kd=10, observers=observers)
    >>> L = loop_transfer_function(loop)            # p_alpha(p) / (D_sigma(p) (1 + p / 50))
    >>> L.num[0][0].size, L.den[0][0].size
    (8, 9)
    """
    obs = loop.observer(observer)
    pol = loop_polynomials(loop, obs, outer=outer, time_scale=time_scale)
    Nc, Dc, P, d = pol.Nc, pol.Dc, pol.P, pol.d
    if loop.n == 1:
        num, den = _mul(Nc, P[0][0]), _mul(Dc, d)
        name = f"L_{obs.name}"
    else:
        if joint not in (0, 1):
            raise InputError.rule("joint", "be 1 or 2 for the coupled loop-at-a-time", joint)
        i, j = joint, 1 - joint
        det_p = _add(_mul(P[0][0], P[1][1]), -_mul(P[0][1], P[1][0]))
        Dd = _mul(Dc, d)
        num = _mul(Nc, _add(_mul(P[i][i], Dd), _mul(Nc, det_p)))
        den = _mul(Dd, _add(Dd, _mul(Nc, P[j][j])))
        name = f"L{joint + 1}_{obs.name}"
    scale = den[np.flatnonzero(den)[0]]
    return control.tf(_trim(num) / scale, _trim(den) / scale, inputs="u", outputs="y", name=name)


__all__ = ["EXACT", "LoopPolynomials", "loop_polynomials", "loop_transfer_function"]
