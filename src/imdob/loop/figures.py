"""Figures of the loop analysis from stored results (``matplotlib.figure.Figure``, no pyplot).

Each function draws one result of :mod:`imdob.loop` (its ``plot`` method is a one-line call of
it) and computes nothing that the result does not hold. Those that draw on one axes take
``ax=None``: given, they draw there and return its figure; otherwise they make a figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, Locator, MultipleLocator, NullLocator

from imdob._style import LEGEND, OKABE_ITO, figure_axes, positive, wrap_title
from imdob.observer import OBSERVERS

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from imdob.loop.analysis import FrequencyResponses, LoopAnalysis
    from imdob.loop.fast import InertiaRatioCurve
    from imdob.loop.margins import Margins
    from imdob.loop.poles import InertiaScale
    from imdob.loop.time_response import LinearTimeResponse


def _label(observer: str) -> str:
    """The legend label of the observer called ``observer`` (its plug-in's)."""
    return OBSERVERS[observer].label


def _style(observer: str) -> dict:
    """The line style of the observer called ``observer`` (its plug-in's)."""
    return dict(OBSERVERS[observer].style)


def _marks(ax, frequencies: Sequence[float]) -> None:
    """Grey verticals at the disturbance frequencies (one legend entry for all)."""
    label = "disturbance frequencies ω_k"
    for w in frequencies:
        if w > 0:
            ax.axvline(w, color="0.7", lw=0.8, zorder=0, label=label)
            label = None


class _DecadeLocator(Locator):
    """Major ticks at ``10**(k * step)``: at most about eight, and ``10**0`` among them."""

    def __call__(self):
        return self.tick_values(*self.axis.get_view_interval())

    def tick_values(self, vmin, vmax):
        low, high = sorted(np.log10([max(vmin, 1e-300), max(vmax, 1e-300)]))
        step = max(1, int(np.ceil((high - low) / 8)))
        first = np.floor(low / step) * step
        return 10.0 ** np.arange(first, high + step, step)


def _tidy_log(ax) -> None:
    """Few decade-aligned ticks on a log y axis spanning many decades (readable, fast)."""
    ax.yaxis.set_major_locator(_DecadeLocator())
    ax.yaxis.set_minor_locator(NullLocator())
    ax.grid(True, which="major", alpha=0.3)


#: Where the symmetric-log axis of :func:`inertia_scale` turns linear [1/s]: the poles about
#: the imaginary axis, where the scale becomes inadmissible, stay apart from zero.
SYMLOG_LINEAR = 0.1


def _symlog_decades(ax, values: np.ndarray) -> None:
    """A symmetric-log y axis with a labelled tick at 0 and at every decade from
    :data:`SYMLOG_LINEAR` out to the decade beyond the data, on each side that has data, so
    every value lies between two labelled ticks; the labels are plain numbers."""
    lin = SYMLOG_LINEAR

    def outer(x: float) -> float:
        return 10.0 ** np.ceil(np.log10(max(x, lin)))

    low = -outer(-float(values.min())) if values.min() < 0 else -lin
    high = outer(float(values.max())) if values.max() > 0 else lin
    decades = lin * 10.0 ** np.arange(round(np.log10(max(-low, high) / lin)) + 1)
    ticks = [*(-decades[::-1]), 0.0, *decades]
    ax.set_yscale("symlog", linthresh=lin)
    ax.set_ylim(low, high)
    ax.set_yticks([t for t in ticks if low <= t <= high])
    ax.yaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax.yaxis.set_minor_locator(NullLocator())


#: Most joints drawn as one column of panels; more go into a grid (:func:`joint_axes`).
COLUMN_JOINTS = 3


def joint_axes(
    n: int, *, row_height: float = 3.1, extra: float = 0.7, xlabel: str = ""
) -> tuple[Figure, list[Axes]]:
    """A figure with one panel per joint, sharing the x axis.

    Up to :data:`COLUMN_JOINTS` joints the panels are one column (7 in wide); more go into a
    grid of two columns (three from nine joints) read row by row, the unused cells hidden.

    Parameters
    ----------
    n : int
        Number of joints.
    row_height : float
        Height of a row of the single column [in] (a grid row is 0.8 of it).
    extra : float
        Height for titles and legends [in].
    xlabel : str
        Label of the x axis, set on the lowest panel of each column.

    Returns
    -------
    (Figure, list of Axes)
        The figure and its ``n`` panels in joint order.
    """
    if n <= COLUMN_JOINTS:
        rows, cols, width, height = n, 1, 7.0, row_height
    else:
        cols = 2 if n <= 8 else 3
        rows, width, height = -(-n // cols), 5.5 * cols, 0.8 * row_height
    fig = Figure(figsize=(width, height * rows + extra), layout="constrained")
    grid = np.atleast_1d(fig.subplots(rows, cols, sharex=True)).ravel()
    axes = list(grid[:n])
    for ax in grid[n:]:
        ax.set_visible(False)
    for k, ax in enumerate(axes):
        if k + cols >= n:  # the lowest panel of its column
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel(xlabel)
    return fig, axes


def bode_q(r: FrequencyResponses) -> Figure:
    """``|Q|``, ``|1 - Q|`` and the phase of ``Q`` (joint 1 diagonal entry) for every observer.

    Parameters
    ----------
    r : FrequencyResponses
        The stored responses.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7.0, 7.2), layout="constrained")
    ax_q, ax_one, ax_p = fig.subplots(3, 1, sharex=True, height_ratios=(1, 1.3, 1))
    for obs, maps in r.data.items():
        q = maps["Q"][:, 0, 0]
        one = maps["one_minus_Q"][:, 0, 0]
        ax_q.loglog(r.omega, positive(q), label=_label(obs), **_style(obs))
        ax_one.loglog(r.omega, positive(one), **_style(obs))
        ax_p.semilogx(r.omega, np.degrees(np.unwrap(np.angle(q))), **_style(obs))
    ax_q.set_title(f"Q and 1 − Q, joint 1 (structured evaluation)\n{wrap_title(r.label, 60)}")
    ax_q.set_ylabel("|Q(jω)|")
    ax_one.set_ylabel("|1 − Q(jω)|")
    for ax in (ax_q, ax_one):
        _tidy_log(ax)
    ax_q.legend(loc="lower left", **LEGEND)
    ax_p.set_ylabel("phase of Q(jω) [deg]")
    ax_p.set_xlabel("frequency ω [rad/s]")
    ax_p.grid(True, which="major", alpha=0.3)
    return fig


def bode_error(r: FrequencyResponses) -> Figure:
    """``|e / tau_d|`` per joint (diagonal entries) for every observer and computed torque.

    Parameters
    ----------
    r : FrequencyResponses
        The stored responses (computed torque alone included).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = r.n
    fig, axes = joint_axes(n, xlabel="frequency ω [rad/s]")
    for i, ax in enumerate(axes):
        for obs, maps in r.data.items():
            g = maps["e/tau_d"][:, i, i]
            ax.loglog(r.omega, positive(g), label=_label(obs), **_style(obs))
        ax.loglog(
            r.omega,
            positive(r.computed_torque[:, i, i]),
            color="0.35",
            ls=":",
            label="computed torque",
        )
        _marks(ax, r.frequencies)
        ax.set_ylabel(f"|e{i + 1} / τd{i + 1}| [rad/(N m)]")
        _tidy_log(ax)
    title = f"Disturbance to tracking error, {r.label}\n(exact zeros at 0 and ω_k are gaps)"
    if n <= COLUMN_JOINTS:
        axes[0].set_title(title)
    else:
        fig.suptitle(title)
    axes[0].legend(loc="lower right", **LEGEND)
    return fig


def singular_values(r: FrequencyResponses) -> Figure:
    """Singular values of ``e / tau_d``, ``S_full`` and ``L`` for every observer.

    Parameters
    ----------
    r : FrequencyResponses
        The stored responses.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = {"e/tau_d": "e/τd [rad/(N m)]", "S_full": "S_full", "L": "L"}
    fig = Figure(figsize=(7.0, 8.0), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True)
    for ax, (name, label) in zip(axes, names.items(), strict=True):
        for obs in r.data:
            sv = r.singular_values(obs, name)
            for k in range(sv.shape[1]):
                largest = k == 0
                ax.loglog(
                    r.omega,
                    positive(sv[:, k]),
                    lw=1.6 if largest else 0.9,
                    alpha=1.0 if largest else 0.7,
                    label=f"{_label(obs)}, {'largest' if largest else 'smallest'}"
                    if k in (0, sv.shape[1] - 1)
                    else None,
                    **_style(obs),
                )
        ax.set_ylabel(f"singular values\nof {label}")
        _tidy_log(ax)
    axes[0].set_title(wrap_title(f"MIMO singular values, {r.label}", 60))  # a long q* wraps
    axes[-1].set_xlabel("frequency ω [rad/s]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, frameon=False, fontsize=8.5)
    return fig


def _compress(z: np.ndarray, radius: float = 2.0, rate: float = 0.25) -> np.ndarray:
    """Keep ``|z| <= radius``; beyond, ``radius + rate log10(|z| / radius)`` (same argument)."""
    mag = np.abs(z)
    big = mag > radius
    out = z.copy()
    out[big] = z[big] / mag[big] * (radius + rate * np.log10(mag[big] / radius))
    return out


def _verdict(m: Margins) -> str:
    """``stable`` / ``UNSTABLE`` from the poles, with the Nyquist cross-check."""
    verdict = "stable" if m.stable else "UNSTABLE"
    if m.nyquist_agrees is None:
        return f"{verdict} (poles); Nyquist undetermined"
    check = "agrees" if m.nyquist_agrees else "DISAGREES"
    return f"{verdict} (poles); Nyquist Z = {m.closed_loop_rhp_poles} {check}"


def nyquist(
    m: Margins,
    ax: Axes | None = None,
    *,
    reach: float | None = None,
    label: str | None = None,
    width: int = 44,
) -> Figure:
    """Nyquist curve of one loop, radius compressed beyond ``|L| = 2``, with margins and verdict.

    Parameters
    ----------
    m : Margins
        The loop's margins (its stored :class:`~imdob.loop.margins.NyquistCurve`).
    ax : matplotlib.axes.Axes, optional
        Draw here; default a new figure.
    reach : float, optional
        Half-width of the view (default: the curve's own).
    label : str, optional
        The loop's name in the title (default ``m.label``).
    width : int
        Characters per line of the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (4.6, 4.6))
    theta = np.linspace(0, 2 * np.pi, 200)
    z = _compress(np.asarray(m.nyquist.response))
    reach = 1.08 * max(2.0, float(np.nanmax(np.abs(z)))) if reach is None else reach
    ax.plot(np.cos(theta), np.sin(theta), color="0.6", lw=0.7)
    ax.plot(2 * np.cos(theta), 2 * np.sin(theta), color="0.6", lw=0.7, ls=":")
    ax.plot(z.real, z.imag, "C0", lw=1.1)
    ax.plot(z.real, -z.imag, "C0", lw=0.8, ls="--")
    ax.plot([-1], [0], "+", color="C3", ms=11, mew=1.8)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    numbers = f"GM {m.gain_margin:.3g} ({m.gain_margin_db:.1f} dB), PM {m.phase_margin:.1f}°"
    name = wrap_title(m.label if label is None else label, width)
    ax.set_title(f"{name}\n{numbers}\n{_verdict(m)}", fontsize=8.5)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    return fig


#: Colours of the loops of :func:`bode_margins` (the Okabe-Ito palette without its yellow).
_LOOP_COLOURS = tuple(c for name, c in OKABE_ITO.items() if name != "yellow")
#: Decades of :func:`bode_margins` beyond its crossovers, each side.
_BODE_DECADES = 1.0


def _loop_name(label: str) -> str:
    """``loop 1 at a time`` or ``joint 1 (diagonal, SISO)`` from a :class:`Margins` label."""
    return label.rsplit(", ", 1)[-1].split(": ", 1)[-1]


def _axis_response(m: Margins) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(w, |L| [dB], arg L [deg])`` at the stored Nyquist points on the positive imaginary
    axis (detours left out: gaps at the poles on the axis), the phase unwrapped and shifted by
    a multiple of 360 deg so that it starts in (-360, 0]."""
    s, L = np.asarray(m.nyquist.s), np.asarray(m.nyquist.response)
    keep = (s.real == 0) & (s.imag > 0) & np.isfinite(L) & (L != 0)
    w, L = s.imag[keep], L[keep]
    order = np.argsort(w)
    w, L = w[order], L[order]
    phase = np.degrees(np.unwrap(np.angle(L)))
    if phase.size:
        phase -= 360.0 * np.ceil(phase[0] / 360.0)
    return w, 20 * np.log10(np.abs(L)), phase


def bode_margins(loops: Mapping[str, Sequence[Margins]], *, title: str = "") -> Figure:
    """Bode plots of loop functions with their gain and phase margins marked, in python-control's
    ``bode_plot`` conventions: magnitude in dB, phase in degrees, frequency in rad/s on a log
    axis.

    Each entry of ``loops`` is a magnitude panel above a phase panel with one curve per
    :class:`~imdob.loop.margins.Margins` (the loops at a time of one loop function). As
    ``bode_plot(display_margins=True)`` draws them: a line at 0 dB and at the -180 deg (+ k 360)
    the phase margin is measured from; at each phase crossover a dashed vertical line and a
    solid segment from ``|L|`` to 0 dB (the gain margin); at each gain crossover a dashed
    vertical line and a segment from the -180 deg line to the phase (the phase margin). The
    margins drawn are the stored ones (``gain_margin`` at ``phase_crossover``,
    ``phase_margin`` at ``gain_crossover``); an infinite or undetermined margin is not drawn.
    The segments carry the ``gid`` ``"gain_margin"`` and ``"phase_margin"`` (for tests).

    Parameters
    ----------
    loops : mapping of str to sequence of Margins
        Panel title -> the loops drawn there (the same number in every entry: one legend).
    title : str
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    k = len(loops)
    cols = min(k, 2)
    rows = int(np.ceil(k / cols))
    fig = Figure(figsize=(5.4 * cols, 4.8 * rows + 0.6), layout="constrained")
    grid = fig.add_gridspec(2 * rows, cols)
    handles: list = []
    for n, (name, rows_l) in enumerate(loops.items()):
        r, c = divmod(n, cols)
        mag = fig.add_subplot(grid[2 * r, c])
        phase = fig.add_subplot(grid[2 * r + 1, c], sharex=mag)
        handles = _bode_panel(mag, phase, rows_l)
        mag.set_title(f"{name}\n{_margin_text(rows_l)}", fontsize=8.5)
        mag.tick_params(labelbottom=False)
        phase.set_xlabel("frequency [rad/s]")
    mag.figure.legend(
        handles=handles, loc="outside lower center", ncols=min(len(handles), 4), **LEGEND
    )
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _margin_text(rows: Sequence[Margins]) -> str:
    """The tightest margins of the loops: the gain margin nearest to 0 dB, the smallest phase
    margin, each with its loop and frequency (``-`` where none is finite)."""
    gms = [m for m in rows if np.isfinite(m.gain_margin_db)]
    pms = [m for m in rows if np.isfinite(m.phase_margin)]
    gm = min(gms, key=lambda m: abs(m.gain_margin_db), default=None)
    pm = min(pms, key=lambda m: m.phase_margin, default=None)
    many = len(rows) > 1
    g = (
        "Gm -"
        if gm is None
        else f"Gm {gm.gain_margin_db:.3g} dB at {gm.phase_crossover:.3g} rad/s"
        + (f" ({_loop_name(gm.label)})" if many else "")
    )
    p = (
        "Pm -"
        if pm is None
        else f"Pm {pm.phase_margin:.3g}° at {pm.gain_crossover:.3g} rad/s"
        + (f" ({_loop_name(pm.label)})" if many else "")
    )
    return f"{g}\n{p}"


def _bode_panel(mag: Axes, phase: Axes, rows: Sequence[Margins]) -> list[Line2D]:
    """One loop function's curves and margins on ``mag`` and ``phase`` (see
    :func:`bode_margins`); returns the legend handles, one per loop."""
    handles, marks = [], []
    for m, colour in zip(rows, _LOOP_COLOURS * len(rows), strict=False):
        w, db, deg = _axis_response(m)
        (line,) = mag.semilogx(w, db, color=colour, lw=1.2, label=_loop_name(m.label))
        phase.semilogx(w, deg, color=colour, lw=1.2)
        handles.append(line)
        if np.isfinite(m.gain_margin) and np.isfinite(m.phase_crossover):
            wpc = m.phase_crossover
            marks.append(wpc)
            for ax in (mag, phase):
                ax.axvline(wpc, color=colour, lw=0.8, ls="--")
            mag.plot([wpc, wpc], [-m.gain_margin_db, 0.0], color=colour, lw=2.2,
                     gid="gain_margin")  # fmt: skip
        if np.isfinite(m.phase_margin) and np.isfinite(m.gain_crossover):
            wgc = m.gain_crossover
            marks.append(wgc)
            at = float(np.interp(np.log(wgc), np.log(w), deg))
            base = 180.0 + 360.0 * np.round((at - m.phase_margin - 180.0) / 360.0)
            for ax in (mag, phase):
                ax.axvline(wgc, color=colour, lw=0.8, ls="--")
            phase.axhline(base, color="0.35", lw=0.8)
            phase.plot([wgc, wgc], [base, base + m.phase_margin], color=colour, lw=2.2,
                       gid="phase_margin")  # fmt: skip
    mag.axhline(0.0, color="0.35", lw=0.8)
    if marks:
        low, high = min(marks), max(marks)
        mag.set_xlim(low / 10**_BODE_DECADES, high * 10**_BODE_DECADES)
    _view(mag, phase)
    mag.set_ylabel("magnitude [dB]")
    phase.set_ylabel("phase [deg]")
    for ax in (mag, phase):
        ax.grid(True, which="major", alpha=0.3)
    phase.yaxis.set_major_locator(MultipleLocator(90.0))
    return handles


def _view(mag: Axes, phase: Axes) -> None:
    """The y ranges of the curves inside the x range (plus the reference lines), padded."""
    low, high = mag.get_xlim()
    for ax, refs in ((mag, [0.0]), (phase, [])):
        values = list(refs)
        for line in ax.get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            if line.get_transform() is ax.transData and x.size > 2:
                values += y[(x >= low) & (x <= high) & np.isfinite(y)].tolist()
        lo, hi = min(values), max(values)
        pad = 0.06 * (hi - lo or 1.0)
        ax.set_ylim(lo - pad, hi + pad)


def nyquist_panels(margins: Sequence[Margins], loop_label: str = "") -> Figure:
    """:func:`nyquist` of each loop on one scale, in a grid of panels.

    Up to four loops in two columns; more (an arm of three joints or more: a panel per joint
    alone and per loop at a time) in three columns (six loops) or four, with ``loop_label``
    said once in the title and ``coupled arm`` in the panels.

    Parameters
    ----------
    margins : sequence of Margins
        The loops.
    loop_label : str
        The label of the coupled loop (shortened in the panels of the wide grid).

    Returns
    -------
    matplotlib.figure.Figure
    """
    k = len(margins)
    wide = k > 4
    cols = (3 if k <= 6 else 4) if wide else min(k, 2)
    rows = int(np.ceil(k / cols))
    size = (3.0 * cols, 3.4 * rows + 1.2) if wide else (7.0, 3.9 * rows + 0.9)
    fig = Figure(figsize=size, layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    # One scale for every panel, so the loops compare at a glance.
    reach = 1.08 * max(
        2.0, *(float(np.nanmax(np.abs(_compress(np.asarray(m.nyquist.response))))) for m in margins)
    )
    for ax, m in zip(axes, margins, strict=False):
        if wide:
            label = m.label.replace(loop_label, "coupled arm") if loop_label else m.label
            nyquist(m, ax, reach=reach, label=label, width=34)
        else:
            nyquist(m, ax, reach=reach)
    for ax in axes[k:]:
        ax.set_visible(False)
    handles = [
        Line2D([], [], color="C0", lw=1.1, label="ω > 0"),
        Line2D([], [], color="C0", lw=0.8, ls="--", label="ω < 0"),
        Line2D([], [], color="0.6", lw=0.7, label="|L| = 1"),
        Line2D([], [], color="0.6", lw=0.7, ls=":", label="|L| = 2"),
        Line2D([], [], color="C3", marker="+", ls="", ms=9, mew=1.8, label="−1"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize=8.5, frameon=False)
    where = f"{loop_label}\n" if wide and loop_label else ""
    fig.suptitle(
        "Nyquist plots of L at the plant input (verdicts from the closed-loop poles)\n"
        f"{where}radius compressed beyond |L| = 2 to 2 + log10(|L| / 2) / 4",
        fontsize=11,
    )
    return fig


def inertia_ratio_curve(curve: InertiaRatioCurve, ax: Axes | None = None) -> Figure:
    """The admissible ``m / m-bar`` against ``mu / m-bar`` (log x), with the operating points.

    The Nyquist limit is the line, the ``eig(A_psi)`` root the (sparse) markers on it; the
    legend gives their largest relative difference.

    Parameters
    ----------
    curve : InertiaRatioCurve
        The stored curve.
    ax : matplotlib.axes.Axes, optional
        Draw here; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (7.0, 4.2))
    x = curve.mu_over_m_bar
    ax.semilogx(x, curve.limit, color="C0", lw=1.6, label="limit from Nyquist gain margin")
    ok = np.isfinite(curve.limit) & np.isfinite(curve.limit_eig) & (curve.limit_eig > 0)
    gap = np.max(np.abs(curve.limit[ok] - curve.limit_eig[ok]) / curve.limit_eig[ok], initial=0)
    ax.semilogx(
        x,
        curve.limit_eig,
        "o",
        color="k",
        mfc="none",
        ms=5,
        markevery=0.05,
        label=f"limit from eig(A_ψ) bisection (agrees to {gap:.1g}, relative)",
    )
    ax.fill_between(x, 0.0, curve.limit, color="C0", alpha=0.08, lw=0, label="stable")
    ax.axhline(1.0, color="0.6", lw=0.8, label="m = m̄")
    crowded = len(curve.marks) > COLUMN_JOINTS  # short labels, alternately below and above
    for i, (label, mx, my) in enumerate(curve.marks):
        ax.plot([mx], [my], "s", color="0.2", ms=6, label="operating points" if i == 0 else None)
        text, offset = (label, (6, -10))
        if crowded:
            text, offset = label.split()[-1], (3, 6 if i % 2 else -11)
        ax.annotate(text, (mx, my), textcoords="offset points", xytext=offset, fontsize=8.5)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("μ / m̄ [1/s]")
    ax.set_ylabel("admissible m / m̄")
    ax.set_title(
        "Fast-loop inertia tolerance of one decoupled joint (stable below the curve)\n"
        "per joint only: not sufficient for the coupled arm"
    )
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="outside lower center", ncols=2, fontsize=8.5, frameon=False)
    return fig


def inertia_scale(scale: InertiaScale, ax: Axes | None = None) -> Figure:
    """``max Re`` of the closed-loop poles against the scale ``s`` of the inertia error.

    Parameters
    ----------
    scale : InertiaScale
        The stored scan and bisection.
    ax : matplotlib.axes.Axes, optional
        Draw here; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (7.0, 3.8))
    s, v = (np.array(x) for x in zip(*scale.tested, strict=True))
    ax.plot(s[v < 0], v[v < 0], "o", color="C0", ms=4, label="all poles in Re < 0")
    if np.any(v >= 0):
        ax.plot(s[v >= 0], v[v >= 0], "x", color="C3", ms=6, label="a pole in Re ≥ 0")
    _symlog_decades(ax, v)
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.axvline(1.0, color="0.6", lw=0.8, ls=":", label="actual arm (s = 1)")
    if scale.admissible is not None:
        label = (
            f"admissible s < {scale.admissible:.4g}"
            if scale.inadmissible is not None
            else f"every tested s stable (up to {scale.s_max:.4g})"
        )
        ax.axvline(scale.admissible, color="C0", lw=0.9, label=label)
    ax.set_xlabel("scale s of the inertia error (0 = nominal, 1 = actual arm)")
    ax.set_ylabel("max Re of the closed-loop poles [1/s]")
    ax.set_title(f"Coupled linear loop with the {_label(scale.observer)} observer along M_s")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", **LEGEND)
    return fig


def time_error(
    run: LinearTimeResponse,
    *others: LinearTimeResponse,
    ax: Sequence[Axes] | None = None,
) -> Figure:
    """``e(t)`` per joint (linear axis) and ``max_i |e_i|`` (log axis) against time.

    With ``others`` (e.g. Chen's beside the paper's) on the same axes this is a linear Fig. 7.
    The linear axis is zoomed to the largest error over the second half of the horizon, where
    the observers differ (the initial transient leaves it); the log axis shows the whole run.

    Parameters
    ----------
    run : LinearTimeResponse
        The stored run.
    *others : LinearTimeResponse
        More runs on the same axes.
    ax : pair of matplotlib.axes.Axes, optional
        Linear and log axes to draw on; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig = Figure(figsize=(7.0, 6.4), layout="constrained")
        top, bottom = fig.subplots(2, 1, sharex=True)
    else:
        top, bottom = ax
        fig = top.get_figure()
    runs = [run, *others]
    n = run.e.shape[0]
    grouped = n > COLUMN_JOINTS  # colour per joint and style per observer, instead of the reverse
    for r in runs:
        style = _style(r.observer)
        colour, name = style.get("color"), _label(r.observer)
        for i in range(n):
            if grouped:
                top.plot(r.t, r.e[i], style.get("ls", "-"), color=f"C{i}", lw=0.9)
            else:
                top.plot(
                    r.t, r.e[i], ("-", "--", ":")[i % 3], color=colour, label=f"e{i + 1}, {name}"
                )
        bottom.semilogy(r.t, positive(np.max(np.abs(r.e), axis=0)), color=colour, label=name)
    handles = None
    if grouped:
        handles = [Line2D([], [], color=f"C{i}", label=f"e{i + 1}") for i in range(n)] + [
            Line2D(
                [],
                [],
                color="k",
                ls=_style(r.observer).get("ls", "-"),
                label=_label(r.observer),
            )
            for r in runs
        ]
    top.legend(handles=handles, loc="upper right", ncols=4 if grouped else 2, **LEGEND)
    late = 1.3 * max(float(r.ss_max_error.max()) for r in runs)
    unit = "rad"
    if late > 0:
        top.set_ylim(-late, late)
        k = int(np.floor(np.log10(late)))
        if k != 0:  # the scale in the label, not in an offset text that hits the title
            power = str(k).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
            unit = f"10{power} rad"
            top.yaxis.set_major_formatter(
                FuncFormatter(lambda y, _: f"{y / 10.0**k:g}".replace("-", "\N{MINUS SIGN}"))
            )
    top.set_ylabel(f"tracking error qd − q [{unit}]")
    top.set_title(
        "Linearised loop at q*: tracking error\n"
        "zoomed to the second-half amplitude (top), log magnitude (bottom)"
    )
    bottom.set_ylabel("max over joints |e| [rad]")
    bottom.set_xlabel("time [s]")
    bottom.legend(loc="upper right", **LEGEND)
    for a in (top, bottom):
        a.set_xlim(float(run.t[0]), float(run.t[-1]))
        a.grid(True, alpha=0.3)
    return fig


def loop_figures(analysis: LoopAnalysis) -> dict[str, Figure]:
    """The figures of :func:`imdob.loop.analysis.loop_analysis`, by file stem.

    Bode of ``Q`` and ``1 - Q``, ``e / tau_d``, Nyquist of ``L``, singular values, the
    per-joint inertia-ratio limit against ``mu / m-bar`` (internal-model observer), the
    admissible scale of the coupled loop with the proposed observer and, when computed, the
    linear time responses of every observer.

    Parameters
    ----------
    analysis : LoopAnalysis
        The stored analysis.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    figures = {
        "loop_bode_q": bode_q(analysis.responses),
        "loop_bode_error": bode_error(analysis.responses),
        "loop_nyquist": nyquist_panels(analysis.primary_margins, analysis.loop.label),
        "loop_singular_values": singular_values(analysis.responses),
        "loop_inertia_ratio": inertia_ratio_curve(analysis.curve),
        "loop_admissible_scale": inertia_scale(analysis.scale["proposed"]),
        "loop_bode_margins": bode_margins(
            {
                f"{_label('proposed')}, L (τ_r frozen)": analysis.loop_rows("proposed L"),
                **{
                    f"{_label(o.name)}, L_full": analysis.loop_rows(f"{o.name} L_full")
                    for o in analysis.loop.observers
                },
            },
            title=f"Loop functions at the plant input, {analysis.loop.label}",
        ),
    }
    if analysis.time_responses is not None:
        figures["loop_time_error"] = time_error(*analysis.time_responses.values())
    return figures


__all__ = [
    "bode_error",
    "bode_margins",
    "bode_q",
    "inertia_ratio_curve",
    "inertia_scale",
    "joint_axes",
    "loop_figures",
    "nyquist",
    "nyquist_panels",
    "singular_values",
    "time_error",
]
