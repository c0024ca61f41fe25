"""The runs of ``imdob simulate`` (computed torque alone and every registered observer) and the
computed-torque outer loop, eq. (4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from imdob.controllers import CONTROLLERS, ComputedTorque, Run
from imdob.errors import InputError
from imdob.observer import OBSERVERS, ChenObserver
from imdob.observer.internal_model import REALIZATIONS
from imdob.scenario.model import Signal, load_scenario
from imdob.simulation.generic_loop import GenericClosedLoop

PAPER = load_scenario()
NOMINAL = PAPER.arm("nominal")
RNG = np.random.default_rng(7)


def test_registry_says_what_each_run_is() -> None:
    """nominal: computed torque on the nominal arm without tau_d (the paper's q-bar); ct and
    every registered observer act on the actual, disturbed arm."""
    assert CONTROLLERS.names == ("nominal", "ct", *OBSERVERS.names)
    assert CONTROLLERS.names[:4] == ("nominal", "ct", "proposed", "chen")
    assert CONTROLLERS["nominal"] == Run(None, "nominal", False)
    assert CONTROLLERS["ct"] == Run(None, "actual", True)
    for name in OBSERVERS:
        assert CONTROLLERS[name] == Run(name, "actual", True)
        assert CONTROLLERS.descriptions[name] == OBSERVERS.descriptions[name]
    assert "q-bar" in CONTROLLERS.help() and REALIZATIONS["paper"] == "chi"


def test_unknown_run_is_one_line() -> None:
    with pytest.raises(InputError) as info:
        CONTROLLERS.choose("imdob")  # the paper's controller is called "proposed"
    assert str(info.value) == f"controller must be one of {CONTROLLERS.listing()}, got 'imdob'"


def test_an_observer_registered_later_is_a_run() -> None:
    """The runs are read from the observer registry at each look-up."""

    class Renamed(ChenObserver):
        name = "chen_renamed"
        table = "chen_renamed"

    assert "chen_renamed" not in CONTROLLERS
    with OBSERVERS.registered(Renamed):
        assert CONTROLLERS.choose("chen_renamed") == Run("chen_renamed", "actual", True)
        assert CONTROLLERS.names[-1] == "chen_renamed" and "chen_renamed (" in CONTROLLERS.help()
    assert "chen_renamed" not in CONTROLLERS


#: Ae = [[0, I], [-Kp, -Kd]] of eq. (4) with kp = 45, kd = 10 (Table I), typed from docs/theory.md,
#: section 3.
AE = np.block([[np.zeros((2, 2)), np.eye(2)], [-45.0 * np.eye(2), -10.0 * np.eye(2)]])


def test_computed_torque_linearises_the_nominal_model() -> None:
    """Eq. (4) on M-bar, N-bar driving the nominal arm gives q'' = qd'' + Kp e1 + Kd e2 exactly,
    i.e. e' = Ae e: the closed loop's e' against Ae typed from the paper.

    The plant solve undoes the torque of the law: terms of size <= ~300 (kp |e1| with
    |e1| <= 4, M-bar entries <= 4), so rounding ~1e-13; atol 1e-12."""
    ct = ComputedTorque.from_scenario(PAPER)
    np.testing.assert_array_equal(ct.error_matrix(), AE)
    loop = GenericClosedLoop(NOMINAL, None, NOMINAL, PAPER.kp, PAPER.kd, PAPER.reference)
    for t in RNG.uniform(0, 10, 10):
        e = RNG.uniform(-1, 1, 4)
        np.testing.assert_allclose(loop.rhs(float(t), e), AE @ e, atol=1e-12)
    # kp = 45, kd = 10: s^2 + 10 s + 45 = 0, s = -5 +- j sqrt(20), each twice (semisimple: the
    # joints decouple, so eig is accurate to a few eps; rtol 1e-12)
    eig = np.sort_complex(np.linalg.eigvals(ct.error_matrix()))
    np.testing.assert_allclose(eig, [-5 - 20**0.5 * 1j] * 2 + [-5 + 20**0.5 * 1j] * 2, rtol=1e-12)


def test_nominal_error_solves_the_error_dynamics() -> None:
    """exp(Ae t) e0 against an adaptive integration of e' = Ae e (rtol 1e-12, atol 1e-14 on
    |e| <= 1 over 3 s: global error ~1e-12), with Ae typed from the paper."""
    ct = ComputedTorque.from_scenario(PAPER)
    e0 = np.array([-0.17, 0.175, 0.33, 0.0])
    t = np.linspace(0, 3, 31)
    sol = solve_ivp(lambda _, e: AE @ e, (0, 3), e0, t_eval=t, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ct.nominal_error(t, e0), sol.y, atol=1e-11)


@pytest.mark.parametrize(("kp", "kd"), [(0.0, 10.0), (45.0, -1.0), (-1.0, -1.0)])
def test_non_hurwitz_gains_are_rejected(kp: float, kd: float) -> None:
    with pytest.raises(InputError, match="Hurwitz"):
        ComputedTorque(NOMINAL, kp, kd)


def test_constant_reference_signal_has_no_sinusoids() -> None:
    """The loop accepts plain offsets as references (no sinusoid: a zero basis)."""
    loop = GenericClosedLoop(NOMINAL, None, NOMINAL, PAPER.kp, PAPER.kd, (Signal(0.2),) * 2)
    y0 = loop.initial_state(np.array([0.2, 0.2]), np.zeros(2))
    np.testing.assert_array_equal(loop.rhs(0.0, y0), 0.0)
