"""Figures of the nonlinear closed loop: one run over time, Figs. 2-7 of the paper, and the
same runs of a URDF arm with one panel per joint.

Each function draws from a result object and simulates nothing; the results' ``plot`` methods
call them (:meth:`SimulationResult.plot <imdob.simulation.simulate.SimulationResult.plot>`,
:meth:`PaperReproduction.plot <imdob.simulation.reproduction.PaperReproduction.plot>`). A run
that did not finish is drawn up to its failure, marked with a vertical line and its status.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from imdob.errors import InputError
from imdob.loop.figures import joint_axes

if TYPE_CHECKING:
    from imdob.simulation.reproduction import PaperReproduction
    from imdob.simulation.simulate import SimulationResult

#: ``kind`` of :func:`tracking`: (y-axis label, title, legend stem, the array drawn).
_KINDS: dict[str, tuple[str, str, str, Callable[[SimulationResult], np.ndarray]]] = {
    "error": ("Tracking Error [rad]", "Tracking error qd − q", "e", lambda r: r.e),
    "torque": ("Torque [N m]", "Applied torque", "τ", lambda r: r.tau),
    "disturbance": ("Disturbance Torque [N m]", "Disturbance torque", "τd", lambda r: r.tau_d),
}


def tracking(
    result: SimulationResult,
    kind: str = "angles",
    *,
    ax: Axes | None = None,
    labels: Sequence[str] | None = None,
) -> Figure:
    """One run over time: angles against the reference, the error, the torque or ``tau_d``.

    Each joint keeps one colour; for ``angles`` the reference ``qd`` is a darker dashed line
    drawn over the response ``q``, so it stays visible where they coincide.

    Parameters
    ----------
    result : SimulationResult
        The run.
    kind : {"angles", "error", "torque", "disturbance"}
        ``qd`` and ``q`` (Figs. 2, 4, 5), the tracking error, the applied torque, or
        ``tau_d`` (Fig. 3).
    ax : matplotlib.axes.Axes, optional
        Draw into these axes; default: a new :class:`~matplotlib.figure.Figure` (no pyplot).
    labels : sequence of str, optional
        Legend labels of the ``q`` lines (default ``q1``, ``q2``; ``q̄i`` for ``nominal``).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.

    Raises
    ------
    InputError
        Unknown ``kind``.
    """
    if kind != "angles" and kind not in _KINDS:
        raise InputError.rule("kind", "be angles, error, torque or disturbance", kind)
    if ax is None:
        ax = Figure(figsize=(7.0, 4.2), layout="constrained").add_subplot()
    n = result.q.shape[0]
    colours = [f"C{i}" for i in range(n)]
    if kind == "angles":
        bar = "q̄" if result.controller == "nominal" else "q"
        names = labels or [f"{bar}{i + 1}" for i in range(n)]
        for i in range(n):
            dark = tuple(0.55 * c for c in to_rgb(colours[i]))
            ax.plot(result.t, result.qd[i], "--", color=dark, lw=1.2, zorder=3, label=f"qd{i + 1}")
        for i in range(n):
            ax.plot(result.t, result.q[i], color=colours[i], lw=2.0, alpha=0.75, label=names[i])
        ylabel, title = "Angle [rad]", "Joint angles"
    else:
        ylabel, title, stem, values = _KINDS[kind]
        for i in range(n):
            ax.plot(result.t, values(result)[i], color=colours[i], label=f"{stem}{i + 1}")
    if not result.success:
        ax.axvline(result.t_failure, color="k", lw=1.0, ls=":", label=result.summary)
    ax.set_ylabel(ylabel)
    # The disturbance does not depend on the controller; everything else does.
    ax.set_title(title if kind == "disturbance" else f"{title}: {_run_name(result)}")
    ax.set_xlabel("Time [s]")
    ax.set_xlim(0.0, result.scenario.t_final)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", ncols=2, fontsize=9, framealpha=0.92)
    return ax.get_figure()


def _run_name(result: SimulationResult) -> str:
    """The controller as a figure title names it: the observer's label and its scalar
    parameters (``proposed (internal model), mu = 50, sigma = 0.001``), or computed torque."""
    observer = result.observer
    if observer is None:
        if result.controller == "nominal":
            return "computed torque, nominal arm, no disturbance"
        return "computed torque, actual disturbed arm"
    table = observer.to_table().items()
    scalars = [f"{k} = {v:g}" for k, v in table if isinstance(v, int | float)]
    return ", ".join([observer.label, *scalars])


def paper_figures(rep: PaperReproduction) -> dict[str, Figure]:
    """Figs. 2-7 with the paper's axes and legends, by file stem.

    A figure whose runs all failed is left out (:meth:`PaperReproduction.omitted_figures`
    says why); Figs. 6 and 7 draw the runs that finished and name the ones that did not.

    Parameters
    ----------
    rep : PaperReproduction
        The runs of Section V.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    main = rep.proposed[rep.main_sigma]
    disturbed = next((r for r in rep.disturbed_runs if r.success), rep.ct)
    drawn: dict[str, Callable[[], Figure]] = {
        "fig2_nominal": lambda: _limits(tracking(rep.nominal), (-0.6, 0.8)),
        "fig3_disturbance": lambda: _limits(tracking(disturbed, "disturbance"), (-4, 14)),
        "fig4_computed_torque": lambda: _limits(tracking(rep.ct), (-0.6, 1.2)),
        "fig5_proposed": lambda: _limits(tracking(main), (-0.6, 0.8)),
        "fig6_sigma": lambda: sigma_comparison(rep),
        "fig7_chen": lambda: chen_comparison(rep),
    }
    omitted = rep.omitted_figures()
    return {name: draw() for name, draw in drawn.items() if name not in omitted}


def sigma_comparison(rep: PaperReproduction) -> Figure:
    """Fig. 6: ``q1 - q-bar1`` per sigma on the paper's axis, and ``|.|`` on a log axis.

    Parameters
    ----------
    rep : PaperReproduction
        With at least one proposed run that finished.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7.0, 6.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    rms = [v for v in (rep.rms_diff(r) for r in rep.proposed.values()) if v is not None]
    floor = min(rms) * 1e-3
    for s, r in rep.proposed.items():
        if not r.success:
            top.plot([], [], " ", label=f"σ = {s:g}: {r.summary}")
            continue
        diff = r.q[0] - rep.nominal.q[0]
        top.plot(r.t, diff, label=f"σ = {s:g}")
        bottom.semilogy(r.t, np.maximum(np.abs(diff), floor))
    top.set_ylim(-5e-5, 5e-5)
    # The scale goes into the label rather than an offset text that collides with the title.
    top.yaxis.set_major_formatter(_scaled(1e5))
    top.set_ylabel("Difference [10⁻⁵ rad]")
    top.set_title("q1 − q̄1 for each σ: the paper's axis (top), log magnitude (bottom)")
    columns = len(rep.proposed) if not rep.failures else 1
    top.legend(loc="upper right", ncols=columns, fontsize=9, framealpha=0.92)
    bottom.set_ylim(bottom=floor)
    bottom.set_ylabel("|q1 − q̄1| [rad]")
    bottom.set_xlabel("Time [s]")
    _horizon(rep, top, bottom)
    return fig


def chen_comparison(rep: PaperReproduction) -> Figure:
    """Fig. 7: tracking errors of the proposed controller and of Chen's, on the paper's axis
    and, as ``max_i |e_i|``, on a log axis where the steady-state gap shows.

    Parameters
    ----------
    rep : PaperReproduction
        The proposed run at :attr:`~PaperReproduction.main_sigma` and Chen's run (either may
        have failed: it is then named in the legend).

    Returns
    -------
    matplotlib.figure.Figure
        One legend, on the top panel: the bottom panel's curves have their controller's
        colour.
    """
    fig = Figure(figsize=(7.0, 6.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    proposed = f"proposed controller (σ = {rep.main_sigma:g})"
    main = rep.proposed[rep.main_sigma]
    for r, name, colour in ((main, proposed, "C0"), (rep.chen, "Chen's controller", "C3")):
        if not r.success:
            top.plot([], [], " ", label=f"{name}: {r.summary}")
            continue
        for i in range(r.e.shape[0]):
            top.plot(r.t, r.e[i], ("-", "--", ":")[i % 3], color=colour, label=f"e{i + 1} {name}")
        bottom.semilogy(r.t, np.max(np.abs(r.e), axis=0), color=colour)
    top.set_ylim(-5e-3, 5e-3)
    top.yaxis.set_major_formatter(_scaled(1e3))
    top.set_ylabel("Tracking Error [10⁻³ rad]")
    top.set_title("Tracking error qd − q, proposed against Chen's controller")
    top.legend(loc="upper right", ncols=2, fontsize=8.5, framealpha=0.92)
    bottom.set_ylabel("max over joints |e| [rad]")
    bottom.set_title("max over joints |e|, colour as above", fontsize=9)
    bottom.set_xlabel("Time [s]")
    _horizon(rep, top, bottom)
    return fig


def joint_figures(rep: PaperReproduction) -> dict[str, Figure]:
    """The runs of a URDF arm, one panel per joint, by file stem.

    ``time_error``: ``|qd - q|`` of every disturbed run; ``time_diff_nominal``: ``|q - q-bar|``
    of the observers (Fig. 6 per joint); ``time_torque``: the torque of the proposed controller
    at :attr:`~PaperReproduction.main_sigma` and of Chen's against the URDF's effort limit.
    Log magnitudes, where the observers' steady-state errors (orders of magnitude apart) show.

    Parameters
    ----------
    rep : PaperReproduction
        The runs (a run that did not finish is drawn up to its failure and named as such).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    main = rep.proposed[rep.main_sigma]
    observers = [*rep.proposed.values(), rep.chen]
    return {
        "time_error": _per_joint(
            rep, [rep.ct, *observers], lambda r: np.abs(r.e), "|qd − q| [rad]", "Tracking error"
        ),
        "time_diff_nominal": _per_joint(
            rep,
            observers,
            lambda r: np.abs(r.q - rep.nominal.q[:, : r.t.size]),
            "|q − q̄| [rad]",
            "Difference to the nominal loop q̄ (computed torque, nominal arm, no disturbance)",
        ),
        "time_torque": _per_joint(
            rep, [main, rep.chen], lambda r: r.tau, "τ [N m]", "Applied torque", log=False
        ),
    }


def _per_joint(
    rep: PaperReproduction,
    runs: Sequence[SimulationResult],
    values: Callable[[SimulationResult], np.ndarray],
    ylabel: str,
    title: str,
    *,
    log: bool = True,
) -> Figure:
    """``values(run)[i]`` against time in the panel of joint ``i``, one line per run."""
    n = rep.nominal.q.shape[0]
    fig, axes = joint_axes(n, row_height=2.6, extra=1.2, xlabel="Time [s]")
    arm = rep.scenario.arm("actual")
    effort = arm.effort
    # one colour per run in every figure: computed torque grey, Chen red, sigmas C0, C2, ...
    style = {id(rep.ct): ("0.5", "-"), id(rep.chen): ("C3", "--")}
    style |= {id(r): (f"C{2 * k}", "-") for k, r in enumerate(rep.proposed.values())}
    for run in runs:
        label = _run_name(run) + ("" if run.success else f": {run.summary}")
        colour, ls = style[id(run)]
        data = values(run)
        for i, ax in enumerate(axes):
            y = np.where(data[i] > 0, data[i], np.nan) if log else data[i]
            ax.plot(run.t, y, color=colour, ls=ls, lw=1.0, label=label if i == 0 else None)
            if not run.success and run.t_failure is not None:
                ax.axvline(run.t_failure, color=colour, lw=0.8, ls=":")
    for i, ax in enumerate(axes):
        if log:
            ax.set_yscale("log")
        elif effort is not None and 0 < effort[i] < np.inf:
            for sign in (-1, 1):
                ax.axhline(
                    sign * effort[i],
                    color="0.4",
                    lw=0.8,
                    ls="--",
                    label="effort limit (URDF)" if i == 0 and sign > 0 else None,
                )
        ax.set_ylabel(ylabel, fontsize=9)
        ax.set_title(f"joint {i + 1} ({arm.joint_names[i]})", fontsize=9)
    _horizon(rep, *axes)
    fig.suptitle(f"{title}: {rep.scenario.name}")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8.5, frameon=False)
    return fig


def _horizon(rep: PaperReproduction, *axes: Axes) -> None:
    for ax in axes:
        ax.set_xlim(float(rep.nominal.t[0]), float(rep.nominal.t[-1]))
        ax.grid(True, alpha=0.3)


def _scaled(factor: float) -> FuncFormatter:
    """Tick labels in units of ``1 / factor`` (the axis label names the unit)."""
    return FuncFormatter(lambda y, _: f"{y * factor:g}".replace("-", "\N{MINUS SIGN}"))


def _limits(fig: Figure, ylim: tuple[float, float]) -> Figure:
    """The paper's y-axis, widened (5% margin) where the data leave it."""
    ax = fig.axes[0]
    data = np.concatenate([line.get_ydata() for line in ax.get_lines()])
    low, high = float(np.min(data)), float(np.max(data))
    margin = 0.05 * (high - low)
    ax.set_ylim(min(ylim[0], low - margin), max(ylim[1], high + margin))
    return fig
