"""The Bode figure of the loop functions marks the margins python-control computes.

The loop function is built here independently of imdob, as a python-control transfer function
from the formula of the classical DOB (r = 2) on one joint of inertia m (model m-bar) with
the outer loop closed, docs/theory.md section 9 and 13.1:

    L_full = (H / s^2 + B m-bar (kd s + kp) / s^2) / (m a),  a = 1 - Q,  B = 1,  H = Q m-bar s^2,
    Q = w^2 / (s + w)^2,   1 - Q = s (s + 2 w) / (s + w)^2,

so L_full = (m-bar / m) (w^2 s^2 + (kd s + kp) (s + w)^2) / (s^3 (s + 2 w)).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from figure_checks import assert_readable

from imdob.loop.figures import bode_margins
from imdob.loop.linear import LinearLoop
from imdob.loop.margins import loop_margins
from imdob.observer import ClassicalDOB

M, M_BAR, KP, KD, W = 3.4, 3.85, 45.0, 10.0, 1000.0


def _reference() -> control.TransferFunction:
    s = control.tf("s")
    return (M_BAR / M) * (W**2 * s**2 + (KD * s + KP) * (s + W) ** 2) / (s**3 * (s + 2 * W))


def _marks(fig, gid: str) -> list[np.ndarray]:
    return [
        np.asarray(line.get_xydata(), dtype=float)
        for ax in fig.axes
        for line in ax.get_lines()
        if line.get_gid() == gid
    ]


@pytest.fixture(scope="module")
def figure():
    loop = LinearLoop.siso(M, M_BAR, kp=KP, kd=KD, observers=(ClassicalDOB(W, 2),))
    return bode_margins({"DOB, one joint": loop_margins(loop, "dob", outer=True)})


def test_marked_margins_are_python_controls(figure) -> None:
    gm, pm, _, wpc, wgc, _ = control.stability_margins(_reference())
    (gain,) = _marks(figure, "gain_margin")
    (phase,) = _marks(figure, "phase_margin")
    # The segments stand at the crossovers: imdob refines them by Brent's method to 1e-13
    # relative, python-control from polynomial roots; 1e-8 relative leaves room for the
    # roots' round-off on this well-conditioned degree-4 loop.
    assert gain[:, 0] == pytest.approx([wpc, wpc], rel=1e-8)
    assert phase[:, 0] == pytest.approx([wgc, wgc], rel=1e-8)
    # The gain-margin segment runs from |L(j wpc)| in dB to 0 dB, i.e. its length is the
    # margin in dB; the phase-margin segment from -180 deg (+ k 360) up by the margin.
    assert sorted(gain[:, 1]) == pytest.approx(sorted([-20 * np.log10(gm), 0.0]), abs=1e-6)
    assert phase[1, 1] - phase[0, 1] == pytest.approx(pm, abs=1e-6)
    assert (phase[0, 1] - 180.0) % 360.0 == pytest.approx(0.0, abs=1e-9)


def test_curves_are_the_loop_function_in_db_and_degrees(figure) -> None:
    mag, phase = figure.axes[:2]
    w, db = (np.asarray(v, dtype=float) for v in mag.get_lines()[0].get_data())
    _, deg = (np.asarray(v, dtype=float) for v in phase.get_lines()[0].get_data())
    response = _reference()(1j * w)
    # Same function evaluated two ways (pointwise factors vs. polynomials): round-off only.
    assert db == pytest.approx(20 * np.log10(np.abs(response)), abs=1e-7)
    wrapped = np.angle(np.exp(1j * np.radians(deg - np.degrees(np.angle(response)))))
    assert np.abs(wrapped).max() < 1e-8
    assert mag.get_xscale() == "log" and "dB" in mag.get_ylabel()
    assert "deg" in phase.get_ylabel() and "rad/s" in phase.get_xlabel()


def test_figure_reads(figure) -> None:
    assert_readable(figure)
