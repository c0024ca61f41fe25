"""The linear loop assembled generically from an observer's plug-in (issue 18).

:func:`imdob.loop.poles.closed_loop_matrix` and :mod:`imdob.loop.blocks` know no observer by
name: they read :meth:`~imdob.observer.base.Observer.linear_system` (and the proposed
observer's :meth:`~imdob.observer.base.Observer.two_time_scale`). Checked here against
independent constructions on the paper's arm at ``sigma = 0.1`` (where double precision
resolves ``1 - Q_chi``):

* each joint's loop as a python-control interconnection of transfer functions written by hand
  from the paper's equations (plant ``1 / (m s)``, Chen's ``d-hat = l / (s + l) (m-bar s q' -
  tau)``, the zeta filter ``m-bar s F(s)`` and ``Q_chi = 1 - sigma^nu D(s) / p_alpha(sigma s)``);
* the coupled loop's poles as zeros of ``det(a M s^2 + B M-bar (kd s + kp) + h2 s^2)`` from
  :meth:`~imdob.observer.base.Observer.frequency_terms` (``det(a M + h2)`` with ``tau_r``
  frozen), for every observer of the scenario;
* the loop's observer API (look-up, replacement, errors).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from imdob.errors import InputError
from imdob.loop.fast import FastLoop
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import closed_loop_matrix, closed_loop_poles, rest_state
from imdob.loop.transfer import EXACT, loop_transfer_function
from imdob.observer import OBSERVERS, ChenObserver, InternalModelObserver
from imdob.observer.chen import chen_gain
from imdob.scenario.model import load_scenario

PAPER = load_scenario()
SIGMA = 0.1
ARM = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=SIGMA))


def matched(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative distance from a value of ``a`` to its nearest in ``b`` (both ways),
    after checking that both have as many values."""
    assert len(a) == len(b), (len(a), len(b))
    one = max(np.min(np.abs(b - z)) / abs(z) for z in a)
    two = max(np.min(np.abs(a - z)) / abs(z) for z in b)
    return float(max(one, two))


# ------------------------------------------------------------------ by hand, per joint
def hand_loop(m: float, m_bar: float, observer: str, outer: bool) -> control.LinearICSystem:
    """One joint's loop from transfer functions written here (module docstring).

    ``tau = tau_r - d-hat`` with ``tau_r = m-bar (-kp q - kd q')`` (``outer``) or frozen at 0.
    Without ``outer`` the angle is not fed back, so the plant is ``q' = tau / (m s)`` alone.
    """
    kp, kd = PAPER.kp, PAPER.kd
    blocks = [
        control.tf([1.0], [m, 0.0], inputs="tau", outputs="dq", name="plant"),
    ]
    law = ["-d_hat", "r"]  # r: an input for the interconnection (the poles ignore it)
    if outer:
        blocks += [
            control.tf([1.0], [1.0, 0.0], inputs="dq", outputs="q", name="angle"),
            control.tf([-kp * m_bar], [1.0], inputs="q", outputs="p_part", name="p"),
            control.tf([-kd * m_bar], [1.0], inputs="dq", outputs="d_part", name="d"),
        ]
        law += ["p_part", "d_part"]
    if observer == "chen":
        c = 1000.0
        lc = c / m_bar  # L = X M-bar^-1 with X = c
        # d-hat = l / (s + l) (m-bar s q' - tau) = l m-bar q' - l / (s + l) (l m-bar q' + tau):
        # one first-order filter (two filters of the same pole would duplicate it)
        blocks += [
            control.tf([lc * m_bar], [1.0], inputs="dq", outputs="from_dq", name="o1"),
            control.summing_junction(["from_dq", "tau"], "w", name="w"),
            control.tf([-lc], [1.0, lc], inputs="w", outputs="from_tau", name="o2"),
        ]
    else:
        mu, nu = 50.0, 7
        # D(s) = s (s^2 + 4)(s^2 + 9)(s^2 + 25), p_alpha(p) = (p + 1)^7 (the paper's design)
        D = np.poly([0.0, 2j, -2j, 3j, -3j, 5j, -5j]).real
        p_alpha = np.poly([-1.0] * nu) * SIGMA ** np.arange(nu, -1, -1)  # p_alpha(sigma s)
        q_num = p_alpha - SIGMA**nu * D  # Q_chi = 1 - sigma^nu D / p_alpha(sigma s)
        # d-hat = tau_p-hat - Q_chi tau, tau_p-hat = m-bar s / (1 + sigma m-bar s / mu) q'
        blocks += [
            control.tf(
                [m_bar, 0.0], [SIGMA * m_bar / mu, 1.0], inputs="dq", outputs="from_dq", name="o1"
            ),
            control.tf(-q_num, p_alpha, inputs="tau", outputs="from_tau", name="o2"),
        ]
    blocks += [
        control.summing_junction(["from_dq", "from_tau"], "d_hat", name="observer"),
        control.summing_junction(law, "tau", name="law"),
    ]
    return control.interconnect(blocks, inplist=["r"], outlist=["tau"])


@pytest.mark.parametrize("observer", ["proposed", "chen"])
@pytest.mark.parametrize("joint", [0, 1])
def test_joint_poles_equal_a_hand_built_interconnection(observer, joint):
    """The whole loop's poles equal the hand-built interconnection's (measured <= 2.2e-13
    relative; 1e-9 allows for the realizations' rounding). With ``tau_r`` frozen the hand-built
    loop in ``(q', observer)`` also has the plant's velocity mode at 0 (a constant ``q'`` is
    invisible to ``d-hat``): the library's minimal loop of ``L`` drops exactly that pole."""
    loop = ARM.joint(joint)
    m, m_bar = float(loop.M[0, 0]), float(loop.M_bar[0, 0])
    whole = hand_loop(m, m_bar, observer, outer=True).poles()
    assert matched(closed_loop_poles(loop, observer).poles, whole) < 1e-9
    assert matched(np.linalg.eigvals(closed_loop_matrix(loop, observer)), whole) < 1e-9
    inner = hand_loop(m, m_bar, observer, outer=False).poles()
    velocity = np.abs(inner) < 1e-9 * np.abs(inner).max()  # the one pole at 0 (rounding)
    assert np.count_nonzero(velocity) == 1
    ours = closed_loop_poles(loop, observer, outer=False).poles
    assert matched(ours, inner[~velocity]) < 1e-9 and np.all(ours != 0)


# ------------------------------------------------------------------ the coupled arm, any observer
@pytest.mark.parametrize("observer", [obs.name for obs in ARM.observers])
@pytest.mark.parametrize("outer", [True, False])
def test_coupled_poles_are_zeros_of_the_frequency_factors(observer, outer):
    """Every eigenvalue of the generic state matrix makes ``Den(s) = a M s^2 + B M-bar (kd s +
    kp) + h2 s^2`` singular (``a M + h2`` with ``tau_r`` frozen), ``a``, ``B``, ``h2`` from the
    plug-in's frequency factors (evaluated without any realization): the smallest singular value
    relative to the largest is at rounding level there (measured <= 2.1e-11, the classical
    DOB's; 1e-9 allowed) and far above it off the poles (a point 1% away: measured >= 7e-4,
    1e-5 required), so no eigenvalue is spurious."""
    obs = ARM.observer(observer)
    poles = np.linalg.eigvals(closed_loop_matrix(ARM, obs, outer=outer))
    # (q, q') and the observer's states; with tau_r frozen the observer's alone (minimal)
    assert poles.size == (2 * ARM.n if outer else 0) + obs.linear_system(ARM).A.shape[0]
    assert np.all(poles != 0)

    def conditioning(s: np.ndarray) -> np.ndarray:
        t = obs.frequency_terms(ARM, s)
        ss = s[:, None, None]
        if outer:
            den = t["a"] * ARM.M * ss**2 + t["B"] @ ARM.M_bar * (ARM.kd * ss + ARM.kp)
            den = den + t["h2"] * ss**2
        else:
            den = t["a"] * ARM.M + t["h2"]
        sv = np.linalg.svd(den, compute_uv=False)
        return sv[:, -1] / sv[:, 0]

    assert np.all(conditioning(poles) < 1e-9)
    assert np.all(conditioning(poles * (1 + 0.01j)) > 1e-5)


# ------------------------------------------------------------------ the state at rest
def test_rest_state_of_the_paper_observers():
    """``x = V q'`` at rest: Chen's ``z = -X q'`` (``d-hat = z + X q' = 0``), the paper's
    ``zeta = q'`` and ``eta = 0`` (measured to 1e-16; least squares, hence 1e-12)."""
    chen = rest_state(ARM.observer("chen").linear_system(ARM))
    assert np.allclose(chen, -chen_gain(1000.0, 2), rtol=0, atol=1e-12 * 1000)
    prop = rest_state(ARM.observer("proposed").linear_system(ARM))
    assert np.allclose(prop[:2], np.eye(2), rtol=0, atol=1e-12)
    assert np.allclose(prop[2:], 0.0, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ the loop's observers
def test_loop_observers_look_up_replace_and_refuse():
    loop = LinearLoop.from_scenario(PAPER)
    assert [o.name for o in loop.observers] == list(OBSERVERS.names)
    assert loop.observer("chen") is loop.observers[1]
    other = ChenObserver(250.0)
    assert loop.observer(other) is other  # an instance need not be the loop's
    swapped = loop.with_observer(other)
    assert swapped.observer("chen") is other
    assert [o.name for o in swapped.observers] == [o.name for o in loop.observers]
    only = LinearLoop(loop.M, loop.M_bar, loop.kp, loop.kd, (loop.observer("proposed"),))
    assert [o.name for o in only.with_observer(other).observers] == ["proposed", "chen"]
    assert only.joint(1).observers == only.observers
    with pytest.raises(InputError, match=r"observer must be one of the loop's observers \("):
        only.observer("chen")
    with pytest.raises(InputError, match="observer must be an instance of a registered"):
        loop.observer(3.0)
    with pytest.raises(InputError, match="observers must have distinct names"):
        LinearLoop(loop.M, loop.M_bar, 45, 10, (ChenObserver(1.0), ChenObserver(2.0)))
    with pytest.raises(InputError, match="observers must be an instance of a registered"):
        LinearLoop(loop.M, loop.M_bar, 45, 10, ("chen",))
    with pytest.raises(InputError, match="observers must be a sequence of observers"):
        LinearLoop(loop.M, loop.M_bar, 45, 10, ChenObserver())
    # the aspects of one observer say so when given another
    with pytest.raises(InputError, match="observer must be an InternalModelObserver"):
        FastLoop.from_loop(loop, loop.observer("chen"))
    inexact = next(o for o in loop.observers if not isinstance(o, EXACT))  # e.g. the DOB
    with pytest.raises(InputError, match="observer must be one of proposed, chen for loop"):
        loop_transfer_function(loop, inexact, joint=0)


def test_to_dict_keeps_the_keys_of_the_json_and_adds_the_observers():
    im = PAPER.observer("proposed").internal_model
    observers = (InternalModelObserver(50.0, im), ChenObserver(1000.0))
    d = LinearLoop.siso(3.4, 3.85, kp=45, kd=10, observers=observers).to_dict()
    assert d["mu"] == 50.0 and d["sigma"] == im.sigma and d["chen_X"] == [[1000.0]]
    assert d["alpha"] == list(im.alpha) and d["frequencies"] == [0.0, 2.0, 3.0, 5.0]
    assert d["observers"]["chen"] == {"name": "chen", "c": 1000.0}
    only = LinearLoop.siso(1.0, 1.0, kp=45, kd=10, observers=observers[1:]).to_dict()
    assert "mu" not in only and list(only["observers"]) == ["chen"]
