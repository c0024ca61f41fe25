"""What the linear loop predicts: notch depths of ``e / tau_d`` and steady-state error amplitudes.

For a sinusoid ``A sin(w t + phi)`` in ``tau_d`` (or ``qd``) the steady-state error is
``Im(G(j w) A e^{j phi} e^{j w t})`` with ``G = e / tau_d`` (or ``e / qd``), evaluated in the
structured form of :meth:`imdob.loop.linear.LinearLoop.response`; a constant ``c`` gives ``G(0) c``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from imdob._display import Display, Displayed
from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.observer import Observer


@dataclass(frozen=True)
class NotchDepth:
    """``|e / tau_d(j w)|`` (largest singular value) at one internal-model frequency."""

    observer: str
    frequency: float
    magnitude: float
    computed_torque: float

    @property
    def exact_zero(self) -> bool:
        """Whether ``e / tau_d`` vanishes exactly (the internal-model zero)."""
        return self.magnitude == 0.0

    @property
    def attenuation_db(self) -> float | None:
        """Relative to computed torque without observer; ``None`` for an exact zero."""
        if self.exact_zero:
            return None
        return float(20 * np.log10(self.magnitude / self.computed_torque))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready.

        Returns
        -------
        dict
        """
        return {
            "observer": self.observer,
            "frequency": self.frequency,
            "magnitude": self.magnitude,
            "exact_zero": self.exact_zero,
            "computed_torque_magnitude": self.computed_torque,
            "attenuation_db_vs_computed_torque": self.attenuation_db,
        }


@dataclass(frozen=True, eq=False, repr=False)
class SteadyStatePrediction(Displayed):
    """Linear steady-state tracking error ``e = G(j w) d_w`` for each frequency of a signal set.

    ``components`` rows: ``source`` (``"disturbance"`` or ``"reference"``), ``frequency``,
    per-joint ``amplitude`` [rad]. ``peak`` is ``max |e_j(t)|`` over ``window`` of the summed
    disturbance response; ``peak_with_reference`` adds the reference-induced part.
    """

    observer: str
    components: tuple[dict[str, Any], ...]
    peak: np.ndarray
    peak_with_reference: np.ndarray
    window: tuple[float, float]
    joints: tuple[int, ...]

    def _display(self) -> Display:
        return f"predicted steady-state error, {self.observer}", [
            ("peak |e| from tau_d [rad]", self.peak),
            ("with the reference [rad]", self.peak_with_reference),
            ("window [s]", self.window),
            ("joints", tuple(j + 1 for j in self.joints)),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready.

        Returns
        -------
        dict
        """
        return {
            "observer": self.observer,
            "joints": [j + 1 for j in self.joints],
            "window": list(self.window),
            "components": [dict(c) for c in self.components],
            "peak": self.peak.tolist(),
            "peak_with_reference": self.peak_with_reference.tolist(),
        }


def predict_steady_state(
    loop: LinearLoop,
    observer: str | Observer,
    disturbance: Sequence[Any],
    reference: Sequence[Any] = (),
    *,
    window: tuple[float, float] = (5.0, 10.0),
    samples: int = 5001,
    joints: Sequence[int] | None = None,
) -> SteadyStatePrediction:
    """Predicted steady-state error of the linear loop for sinusoidal signals.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    disturbance, reference : sequence of Signal
        One :class:`~imdob.scenario.model.Signal` per loop channel (``tau_d`` [N m], ``qd`` [rad]).
    window : (float, float)
        Time window [s] for the peak (the scenario's second half by default).
    samples : int
        Points of the window for the peak.
    joints : sequence of int, optional
        Arm joints of the channels (labels only).

    Returns
    -------
    SteadyStatePrediction

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> s = load_scenario()
    >>> loop = LinearLoop.from_scenario(s)
    >>> p = predict_steady_state(loop, "proposed", s.disturbance)
    >>> float(p.peak.max()) == 0.0      # every disturbance frequency is in the model
    True
    """
    n = loop.n
    obs = loop.observer(observer)
    if len(disturbance) != n or (reference and len(reference) != n):
        raise InputError.rule("signals", f"have one entry per loop channel ({n})", len(disturbance))
    t = np.linspace(window[0], window[1], samples)
    rows: list[dict[str, Any]] = []
    totals = {"disturbance": np.zeros((n, t.size)), "reference": np.zeros((n, t.size))}
    for source, signals, name in (
        ("disturbance", disturbance, "e/tau_d"),
        ("reference", reference, "e/qd"),
    ):
        for w, phasor in _phasors(signals, n).items():
            G = loop.response(np.array([1j * w]), obs)[name][0]
            e = G @ phasor
            if w == 0.0:
                totals[source] += np.real(e)[:, None]
            else:
                totals[source] += np.imag(e[:, None] * np.exp(1j * w * t)[None, :])
            rows.append({"source": source, "frequency": w, "amplitude": np.abs(e).tolist()})
    peak = np.max(np.abs(totals["disturbance"]), axis=1)
    both = np.max(np.abs(totals["disturbance"] + totals["reference"]), axis=1)
    return SteadyStatePrediction(
        obs.name,
        tuple(rows),
        peak,
        both,
        (float(window[0]), float(window[1])),
        tuple(range(n)) if joints is None else tuple(joints),
    )


def _phasors(signals: Sequence[Any], n: int) -> dict[float, np.ndarray]:
    """``{w: d_w}`` with ``signal = Im(d_w e^{j w t})`` for ``w > 0`` and ``d_0`` the constant."""
    out: dict[float, np.ndarray] = {}
    for i, sig in enumerate(signals):
        if sig.offset:
            out.setdefault(0.0, np.zeros(n, complex))[i] += sig.offset
        for s in sig.sinusoids:
            if s.frequency == 0.0:
                out.setdefault(0.0, np.zeros(n, complex))[i] += s.amplitude * np.sin(s.phase)
            else:
                v = out.setdefault(float(s.frequency), np.zeros(n, complex))
                v[i] += s.amplitude * np.exp(1j * s.phase)
    return dict(sorted(out.items()))


def notch_depths(loop: LinearLoop, frequencies: Sequence[float]) -> tuple[NotchDepth, ...]:
    """:class:`NotchDepth` of every observer of the loop at each frequency (0 included).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    frequencies : sequence of float
        ``w >= 0`` [rad/s] (the internal-model frequencies in
        :func:`~imdob.loop.analysis.loop_analysis`).

    Returns
    -------
    tuple of NotchDepth
        Per observer of the loop, in its order, the frequencies in the given order.
    """
    w = np.array(frequencies, dtype=float)
    s = 1j * w
    ct_mag = np.linalg.svd(loop.computed_torque_error(s), compute_uv=False)[:, 0]
    out = []
    for obs in loop.observers:
        g = loop.response(s, obs)["e/tau_d"]
        mags = np.linalg.svd(g, compute_uv=False)[:, 0]
        out += [
            NotchDepth(obs.name, float(wk), float(mk), float(ck))
            for wk, mk, ck in zip(w, mags, ct_mag, strict=True)
        ]
    return tuple(out)


__all__ = ["NotchDepth", "SteadyStatePrediction", "notch_depths", "predict_steady_state"]
