"""Figures of the digital study from stored results (``matplotlib.figure.Figure``, no pyplot).

Each function draws one result of :mod:`imdob.digital` (its ``plot`` method is a one-line call
of it) and computes nothing the result does not hold. Those that draw on one axes take
``ax=None``: given, they draw there and return its figure; otherwise they make a figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from imdob._style import LEGEND, figure_axes, positive, wrap_title
from imdob.errors import InputError
from imdob.observer import OBSERVERS

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from imdob.digital.analysis import LimitCurves
    from imdob.digital.physics import FrictionStudy
    from imdob.digital.simulate import DigitalRun
    from imdob.digital.tradeoff import MismatchStudy, SigmaSweep

#: Colour per discretization, line style per delay.
METHOD_COLOURS = {"zoh": "C0", "tustin": "C2", "euler": "C1"}
DELAY_STYLES = {0: "-", 1: "--"}
#: What :func:`plot_sweep` can draw, with axis labels.
SWEEP_KINDS = {
    "ss_max_error": "steady-state error max |qd - q| [rad]",
    "rms_torque": "rms applied torque [N m]",
    "rms_torque_noise": "rms torque noise [N m]",
    "peak_torque": "peak applied torque [N m]",
}


def plot_limit_curves(curves: LimitCurves, ax: Axes | None = None) -> Figure:
    """The sample rate each ``sigma`` needs, ``1 / sample_period_limit``, per method and delay.

    The scenario's rate is the horizontal line; where a curve crosses it is that
    combination's ``sigma_min``. The other observers do not depend on ``sigma``: their rates
    are the dotted lines, in their plug-ins' colours.

    Parameters
    ----------
    curves : LimitCurves
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (9.5, 4.4))
    sig = np.array(curves.sigmas)
    others = {name: value for name, value in curves.limits.items() if value}
    levels = [1 / curves.sample_period] + [1 / v for v in others.values()]
    for method, delay, values in curves.curves:
        rate = np.array([1 / v if v else np.nan for v in values])
        levels += rate[np.isfinite(rate)].tolist()
        ax.loglog(
            sig,
            rate,
            DELAY_STYLES[delay],
            color=METHOD_COLOURS[method],
            marker="o",
            ms=3,
            label=f"proposed, {method}, delay {delay}",
        )
    # the range from the data, before the lines: with every curve unstable (no finite rate)
    # autoscaling would see one level only and collapse the log axis (a UserWarning)
    ax.set_ylim(min(levels) / 3, max(levels) * 3)
    ax.axhline(1 / curves.sample_period, color="k", lw=1.2, label="this sample rate")
    for name, value in others.items():
        cls = OBSERVERS[name]
        ax.axhline(1 / value, color=cls.style.get("color"), ls=":", lw=1.2, label=cls.label)
    ax.set_xlabel("σ")
    ax.set_ylabel("sample rate needed for stability [Hz]")
    ax.set_title(wrap_title(f"Largest stable sample period, {curves.label}", 60), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    # beside the axes: inside, it hid the other observers' lines near the bottom
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), **LEGEND)
    return fig


def plot_sweep(sweep: SigmaSweep, ax: Axes | None = None, kind: str = "ss_max_error") -> Figure:
    """One metric of the ``sigma`` sweep (largest over the joints) for every swept observer.

    Diverged runs are crosses on the bottom axis; the vertical lines are each observer's
    predicted stability boundary; ``peak_torque`` also draws the torque limits.

    Parameters
    ----------
    sweep : SigmaSweep
    ax : matplotlib.axes.Axes, optional
    kind : {"ss_max_error", "rms_torque", "rms_torque_noise", "peak_torque"}

    Returns
    -------
    matplotlib.figure.Figure
    """
    if kind not in SWEEP_KINDS:
        raise InputError.rule("kind", f"be one of {', '.join(SWEEP_KINDS)}", kind)
    fig, ax = figure_axes(ax, (6.0, 4.0))
    for observer in sweep.observers:
        points = sweep.of(observer)
        cls = OBSERVERS[observer]
        style = dict(cls.style)
        x = np.array([p.sigma for p in points])
        y = np.array([max(getattr(p, kind)) if getattr(p, kind) else np.nan for p in points])
        note = sweep.notes.get(observer, "")
        label = cls.label + (f" ({_greek(note)})" if note else "")
        ax.plot(x, np.where(y > 0, y, np.nan), marker="o", ms=4, label=label, **style)
        failed = [p.sigma for p in points if p.outcome != "finished"]
        if failed:
            ax.plot(
                failed,
                [0] * len(failed),
                "x",
                color=style["color"],
                ms=8,
                clip_on=False,
                transform=ax.get_xaxis_transform(),
                label=f"{observer}: diverged",
            )
        b = sweep.boundaries[observer]
        if b.value:
            ax.axvline(b.value, color=style["color"], lw=0.9, ls=":")
    if kind == "peak_torque" and sweep.settings.torque_limits:
        for i, lim in enumerate(sweep.settings.torque_limits):
            ax.axhline(lim, color="0.4", lw=0.8, ls="-.", label="torque limits" if i == 0 else None)
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels ran into each other
    values = [max(getattr(p, kind)) for p in sweep.points if getattr(p, kind)]
    if kind in ("ss_max_error", "rms_torque_noise") and any(v > 0 for v in values):
        ax.set_yscale("log")
    elif kind == "rms_torque_noise":
        ax.text(
            0.5,
            0.5,
            "exact sensors: no torque noise",
            transform=ax.transAxes,
            ha="center",
            color="0.4",
        )
    ax.set_xlabel("σ")
    ax.set_ylabel(SWEEP_KINDS[kind])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", **LEGEND)
    return fig


def sweep_figure(sweep: SigmaSweep) -> Figure:
    """The panels of :func:`plot_sweep` (the torque-noise panel only when there is noise), one
    shared sigma axis and one legend, with the rate and sensors in the title.

    Parameters
    ----------
    sweep : SigmaSweep

    Returns
    -------
    matplotlib.figure.Figure
    """
    noise = any(p.rms_torque_noise and max(p.rms_torque_noise) > 0 for p in sweep.points)
    kinds = [k for k in SWEEP_KINDS if noise or k != "rms_torque_noise"]  # no empty panel
    fig = Figure(figsize=(10.0, 7.0 if len(kinds) == 4 else 4.4), layout="constrained")
    shape = (2, 2) if len(kinds) == 4 else (1, len(kinds))
    axes = fig.subplots(*shape, sharex=True, squeeze=False).ravel()
    for ax, kind in zip(axes, kinds, strict=True):
        plot_sweep(sweep, ax, kind)
        ax.get_legend().remove()  # one legend for the figure, below the panels
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, **LEGEND)
    s = sweep.settings
    fig.suptitle(
        f"σ sweep at {s.sample_rate:g} Hz ({s.method}, delay {s.delay}, "
        f"{'exact sensors' if s.exact_sensors else 'sensors as configured'}); "
        "dotted: predicted stability boundary",
        fontsize=10,
    )
    return fig


def plot_mismatch(study: MismatchStudy, ax: Axes | None = None, kind: str = "notch") -> Figure:
    """``kind="notch"``: ``||e / tau_d||`` at ``w_k (1 + m)`` per frequency and observer;
    ``kind="error"``: the simulated steady-state error against ``m``.

    Parameters
    ----------
    study : MismatchStudy
    ax : matplotlib.axes.Axes, optional
    kind : {"notch", "error"}

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (6.0, 4.0))
    pct = 100 * np.array(study.grid)
    for obs in study.observers:
        observer, style = obs.name, dict(obs.style)
        if kind == "notch":
            rows = np.array(
                [[np.nan if v is None else v for v in r] for r in study.depth[observer]], float
            )
            for k, w in enumerate(study.frequencies):
                ax.semilogy(
                    pct,
                    np.where(rows[:, k] > 0, rows[:, k], np.nan),
                    alpha=0.5 + 0.5 * k / max(1, len(study.frequencies) - 1),
                    label=f"{observer}, ω = {w:g}",
                    **style,
                )
        elif kind == "error":
            err = np.array([np.nan if v is None else v for v in study.error[observer]], float)
            ax.semilogy(
                100 * np.array(study.mismatches),
                err,
                marker="o",
                label=obs.label,
                **style,
            )
        else:
            raise InputError.rule("kind", "be 'notch' or 'error'", kind)
    ax.set_xlabel("frequency mismatch m [%] (true ω = ω_k (1 + m))")
    ax.set_ylabel("||e/τ_d|| [rad/(N m)]" if kind == "notch" else "steady-state error [rad]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", ncols=2 if kind == "notch" else 1, **LEGEND)
    return fig


def mismatch_figure(study: MismatchStudy) -> Figure:
    """Both panels of :func:`plot_mismatch` side by side with one legend, the observers', below
    them (in the notch panel each observer's curves darken with the frequency, as its title
    says).

    Parameters
    ----------
    study : MismatchStudy

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    left, right = fig.subplots(1, 2)
    plot_mismatch(study, left, "notch")
    plot_mismatch(study, right, "error")
    for ax in (left, right):
        ax.get_legend().remove()  # one legend for the figure, below the panels
    frequencies = ", ".join(f"{w:g}" for w in study.frequencies)
    left.set_title(f"notch depth; lighter to darker: ω_k = {frequencies} rad/s", fontsize=9)
    right.set_title("simulated steady-state error", fontsize=9)
    handles, labels = right.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), **LEGEND)
    s = study.settings
    fig.suptitle(
        f"Frequency mismatch at {s.sample_rate:g} Hz ({s.method}): σ = {study.sigma:.3g}",
        fontsize=10,
    )
    return fig


def _greek(text: str) -> str:
    """``mu`` and ``sigma`` as Greek letters, for legends."""
    return text.replace("mu", "μ").replace("sigma", "σ")


def plot_run(run: DigitalRun, kind: str = "error", *, ax: Axes | None = None) -> Figure:
    """The tracking error (``kind="error"``) or applied torque (``"torque"``) of a run.

    Given ``ax``, every joint is a line on it; otherwise each joint gets its own panel (two
    columns from four joints on, shared time axis), titled with the joint's name: the scales
    of a robot's joints differ by orders of magnitude (shoulder and wrist torques).

    Parameters
    ----------
    run : DigitalRun
    ax : matplotlib.axes.Axes, optional
    kind : {"error", "torque"}

    Returns
    -------
    matplotlib.figure.Figure
    """
    if kind not in ("error", "torque"):
        raise InputError.rule("kind", "be 'error' or 'torque'", kind)
    values, label = (run.e, "qd - q [rad]") if kind == "error" else (run.u, "applied torque [N m]")
    names = run.joint_names or tuple(f"joint {i + 1}" for i in range(values.shape[0]))
    s = run.settings
    title = f"{run.controller}, {s.sample_rate:g} Hz {s.method}: {run.summary}"
    if ax is not None:
        fig = ax.get_figure()
        for name, row in zip(names, values, strict=True):
            ax.plot(run.t, row, lw=1.0, label=name)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", **LEGEND)
        return fig
    n = values.shape[0]
    cols = 1 if n < 4 else 2
    rows = -(-n // cols)
    fig = Figure(figsize=(7.0 if cols == 1 else 10.0, 1.2 + 1.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel()
    for i, (panel, name, row) in enumerate(zip(axes, names, values, strict=False)):
        panel.plot(run.t, row, lw=1.0, color=f"C{i % 10}")
        panel.set_title(name, fontsize=9)
        panel.grid(True, alpha=0.3)
    for panel in axes[n:]:
        panel.set_visible(False)
    for panel in axes[max(0, n - cols) : n]:
        panel.set_xlabel("Time [s]")
    fig.supylabel(label, fontsize=10)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_friction_error(study: FrictionStudy, ax: Axes | None = None) -> Figure:
    """What friction adds to the tracking error, per controller: ``max_i |e_i - e0_i|`` over
    the joints against time (log scale), ``e`` with friction, ``e0`` without
    (:class:`~imdob.digital.physics.FrictionShare`). A controller whose runs did not both
    finish is left out (named in the title).

    Parameters
    ----------
    study : FrictionStudy
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (7.0, 3.6))
    missing = []
    for s in study.shares:
        other = s.frictionless
        if other is None or not (s.run.success and other.success):
            missing.append(s.controller)
            continue
        style = {"color": "0.2"} if s.controller == "ct" else dict(OBSERVERS[s.controller].style)
        gap = np.max(np.abs(s.run.e - other.e), axis=0)
        ax.plot(s.run.t, positive(gap), lw=1.0, label=s.controller, **style)
    ax.set_yscale("log")
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("max over joints |e - e0| [rad]")
    title = f"friction's part of the tracking error, {study.settings.sample_rate:g} Hz"
    if missing:
        title += f" (not finished: {', '.join(missing)})"
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if len(missing) < len(study.shares):
        ax.legend(loc="best", **LEGEND)
    return fig
