"""Figures of the loop analysis from stored results (``matplotlib.figure.Figure``, no pyplot)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, NullLocator

if TYPE_CHECKING:  # pragma: no cover
    from imdob.loop import LinearLoop
    from imdob.loop_analysis import FrequencyResponses
    from imdob.loop_margins import Margins

_STYLE = {"proposed": {"color": "C0"}, "chen": {"color": "C3", "ls": "--"}}
_NAMES = {"proposed": "proposed (internal model)", "chen": "Chen et al. [11]"}


def _marks(ax, loop: LinearLoop) -> None:
    for w in loop.internal_model.disturbance.frequencies:
        if w > 0:
            ax.axvline(w, color="0.75", lw=0.7, zorder=0)


def _tidy_log(ax) -> None:
    """Few ticks on a log y axis spanning many decades (readable, and fast to draw)."""
    ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=9))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.grid(True, which="major", alpha=0.3)


def _positive(x: np.ndarray) -> np.ndarray:
    """Magnitudes for log axes: exact zeros and infinities become gaps (NaN)."""
    x = np.abs(np.asarray(x, dtype=complex)).astype(float)
    return np.where((x > 0) & np.isfinite(x), x, np.nan)


def bode_q(r: FrequencyResponses) -> Figure:
    """``|Q|``, ``|1 - Q|`` and the phase of ``Q`` (joint 1 diagonal entry) for both observers."""
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for obs in ("proposed", "chen"):
        q = r.data[obs]["Q"][:, 0, 0]
        one = r.data[obs]["one_minus_Q"][:, 0, 0]
        ax_m.loglog(r.omega, _positive(q), lw=1.2, label=f"|Q|, {_NAMES[obs]}", **_STYLE[obs])
        ax_m.loglog(
            r.omega,
            _positive(one),
            lw=2.0,
            alpha=0.6,
            label=f"|1 - Q|, {_NAMES[obs]}",
            **_STYLE[obs],
        )
        ax_p.semilogx(r.omega, np.degrees(np.unwrap(np.angle(q))), **_STYLE[obs])
    ax_m.set_ylabel("magnitude")
    ax_m.set_title(f"Q and 1 - Q (structured evaluation), {r.label}")
    _tidy_log(ax_m)
    ax_m.legend(fontsize=7)
    ax_p.set_ylabel("phase of Q [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_p.grid(True, which="both", alpha=0.3)
    return fig


def bode_error(r: FrequencyResponses, loop: LinearLoop) -> Figure:
    """``|e / tau_d|`` per joint (diagonal entries) for both observers and computed torque."""
    n = r.n
    fig = Figure(figsize=(7.0, 3.2 * n + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True))
    s = 1j * r.omega[:, None, None]
    ct = -np.linalg.inv(loop.M * s**2 + loop.M_bar * (loop.kd * s + loop.kp))
    for i, ax in enumerate(axes):
        for obs in ("proposed", "chen"):
            g = r.data[obs]["e/tau_d"][:, i, i]
            ax.loglog(r.omega, _positive(g), label=_NAMES[obs], **_STYLE[obs])
        ax.loglog(r.omega, _positive(ct[:, i, i]), color="0.4", ls=":", label="computed torque")
        _marks(ax, loop)
        ax.set_ylabel(f"|e{i + 1} / tau_d{i + 1}| [rad/(N m)]")
        _tidy_log(ax)
    axes[0].set_title("Disturbance to tracking error; exact zeros at 0 and w_k are gaps")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("frequency [rad/s]")
    return fig


def singular_values(r: FrequencyResponses) -> Figure:
    """Singular values of ``e / tau_d``, ``S_full`` and ``L`` for both observers."""
    names = ("e/tau_d", "S_full", "L")
    fig = Figure(figsize=(7.0, 8.0), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True)
    for ax, name in zip(axes, names, strict=True):
        for obs in ("proposed", "chen"):
            sv = r.singular_values(obs, name)
            for k in range(sv.shape[1]):
                ax.loglog(
                    r.omega,
                    _positive(sv[:, k]),
                    lw=1.4 if k == 0 else 0.9,
                    label=f"{_NAMES[obs]}" if k == 0 else None,
                    **_STYLE[obs],
                )
        ax.set_ylabel(f"singular values of {name}")
        _tidy_log(ax)
    axes[0].set_title(f"MIMO singular values, {r.label}")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("frequency [rad/s]")
    return fig


def _compress(z: np.ndarray, radius: float = 2.0, rate: float = 0.25) -> np.ndarray:
    """Keep ``|z| <= radius``; beyond, ``radius + rate log10(|z| / radius)`` (same argument)."""
    mag = np.abs(z)
    big = mag > radius
    out = z.copy()
    out[big] = z[big] / mag[big] * (radius + rate * np.log10(mag[big] / radius))
    return out


def nyquist(margins: Sequence[Margins]) -> Figure:
    """Nyquist curves (python-control's :class:`NyquistResponseData`) of each loop."""
    k = len(margins)
    cols = min(k, 2)
    rows = int(np.ceil(k / cols))
    fig = Figure(figsize=(5.0 * cols, 4.6 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    theta = np.linspace(0, 2 * np.pi, 200)
    for ax, m in zip(axes, margins, strict=False):
        z = _compress(np.asarray(m.nyquist.response))
        ax.plot(z.real, z.imag, "C0", lw=1.0)
        ax.plot(z.real, -z.imag, "C0", lw=0.8, ls="--")
        ax.plot(np.cos(theta), np.sin(theta), color="0.7", lw=0.6)
        ax.plot([-1], [0], "r+", ms=10)
        ax.set_aspect("equal")
        ax.set_title(
            f"{m.label}\nGM {m.gain_margin:.3g} ({m.gain_margin_db:.1f} dB), "
            f"PM {m.phase_margin:.1f} deg, Z = N + P = {m.closed_loop_rhp_poles}",
            fontsize=8,
        )
        ax.set_xlabel("Re L (|L| > 2: radius 2 + log10(|L| / 2) / 4)")
        ax.set_ylabel("Im L")
        ax.grid(True, alpha=0.3)
    for ax in axes[k:]:
        ax.set_visible(False)
    return fig


__all__ = ["bode_error", "bode_q", "nyquist", "singular_values"]
