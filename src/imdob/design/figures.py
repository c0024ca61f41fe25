"""The design's trade-off figure."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob.observer import OBSERVERS

if TYPE_CHECKING:
    from imdob.design.result import DesignResult, ObserverDesign


def _chosen_scan(design: ObserverDesign):
    if design.chosen is None:
        return design.scans[0] if design.scans else None
    return next(s for s in design.scans if design.chosen in s.points)


def design_tradeoff(result: DesignResult, ax: Axes | None = None) -> Figure:
    """Predicted steady-state error and spectral-radius headroom against bandwidth.

    Per observer, the line of its chosen design: the predicted error at every evaluated
    bandwidth (filled where the hard constraints hold, hollow where they do not), the chosen
    point (star) and its measured error in the sampled-data run (diamond); computed torque's
    measured error as a dashed line. With ``ax`` only the error panel is drawn there; without,
    a second panel shows the headroom ``(1 - rho) / (1 - rho_ct)`` with the required margin.

    Parameters
    ----------
    result : DesignResult
    ax : Axes, optional

    Returns
    -------
    Figure
    """
    ax2: Axes | None = None
    if ax is None:
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11.0, 4.2), layout="constrained")
    else:
        drawn = ax.get_figure(root=True)
        assert isinstance(drawn, Figure)  # an Axes drawn on is in a figure
        fig = drawn
    margin = result.requirements.radius_margin
    for design in result.observers:
        scan = _chosen_scan(design)
        if scan is None:
            continue
        cls = OBSERVERS[design.name]
        color = cls.style.get("color", None)
        w = np.array([p.bandwidth for p in scan.points])
        err = np.array([p.predicted_error for p in scan.points])
        ok = np.array([p.violated(margin) is None for p in scan.points])
        finite = np.isfinite(err)
        ax.plot(w[finite], err[finite], "-", color=color, lw=1, label=cls.label)
        ax.plot(w[ok & finite], err[ok & finite], "o", color=color, ms=4)
        ax.plot(w[~ok & finite], err[~ok & finite], "o", mfc="none", color=color, ms=4)
        if design.chosen is not None:
            ax.plot(design.chosen.bandwidth, design.chosen.predicted_error, "*", ms=12,
                    color=color)  # fmt: skip
            if design.run is not None and design.run.accepted:
                ax.plot(design.chosen.bandwidth, design.run.ss_max_error, "D", ms=6,
                        color=color, mec="black")  # fmt: skip
        if ax2 is not None:
            head = np.array([p.headroom for p in scan.points])
            ax2.plot(w, np.clip(head, -1.0, None), "o-", ms=3, lw=1, color=color,
                     label=cls.label)  # fmt: skip
    ct = result.computed_torque_run
    if ct.accepted:
        ax.axhline(ct.ss_max_error, ls="--", color="0.4", lw=1, label="computed torque (run)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bandwidth w [rad/s] (1/sigma for the proposed observer)")
    ax.set_ylabel("steady-state max |qd - q| [rad]")
    ax.set_title(
        "predicted (o; hollow: a constraint fails; * chosen), measured (diamond)", fontsize=10
    )
    ax.grid(True, which="major", alpha=0.3)
    if ax2 is not None:
        ax2.axhline(margin, color="black", lw=1, ls=":", label=f"required margin {margin:g}")
        ax2.set_xscale("log")
        ax2.set_xlabel("bandwidth w [rad/s]")
        ax2.set_ylabel("(1 - rho) / (1 - rho of computed torque), clipped at -1")
        ax2.set_ylim(-1.05, 1.1)
        ax2.set_title("spectral-radius headroom at the worst sample", fontsize=10)
        ax2.grid(True, alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        fig.legend(handles + h2[-1:], labels + l2[-1:], loc="outside lower center", ncol=3,
                   fontsize=9)  # fmt: skip
    else:
        ax.legend(fontsize=8)
    return fig
