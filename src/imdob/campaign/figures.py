"""Figures of a campaign summary (``matplotlib.figure.Figure``, no pyplot).

Each function draws a stored result of :mod:`imdob.campaign.summary` on ``ax`` (a new figure
when ``ax`` is ``None``) and returns the figure. Colours are colour-blind safe: the Okabe-Ito
colours (:data:`imdob._style.OKABE_ITO`) for shares and lines, viridis for errors.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LinearSegmentedColormap, LogNorm, Normalize
from matplotlib.figure import Figure

from imdob._style import LEGEND, OKABE_ITO, figure_axes

if TYPE_CHECKING:  # pragma: no cover
    from imdob.campaign.summary import Distribution, GridMap

#: Cells with no case to show.
_EMPTY = "0.88"
#: Shares (stability) from vermillion (0) through white to blue (1): no red/green.
SHARE_COLORMAP = LinearSegmentedColormap.from_list(
    "imdob_share", [OKABE_ITO["vermillion"], "#FFFFFF", OKABE_ITO["blue"]]
)


def grid_map(m: GridMap, ax: Any = None) -> Figure:
    """A heat map of ``m`` with each cell's value written in it (empty cells grey).

    Shares (stability) run from vermillion (0) through white to blue (1)
    (:data:`SHARE_COLORMAP`); errors are viridis, on a log colour scale when they span more
    than a decade.
    """
    ny, nx = m.values.shape
    fig, ax = figure_axes(ax, (max(4.8, 1.0 + 0.9 * nx), max(2.6, 1.5 + 0.55 * ny)))
    finite = m.values[np.isfinite(m.values)]
    cmap = (SHARE_COLORMAP if m.share else colormaps["viridis"]).with_extremes(bad=_EMPTY)
    if m.share or not finite.size:
        norm = Normalize(0.0, 1.0)
    elif m.log and finite.min() > 0 and finite.max() > 10 * finite.min():
        norm = LogNorm(finite.min(), finite.max())
    else:
        low, high = float(finite.min()), float(finite.max())
        norm = Normalize(low, high if high > low else low + 1.0)
    image = ax.imshow(
        np.ma.masked_invalid(m.values), cmap=cmap, norm=norm, aspect="auto", origin="lower"
    )
    for j in range(ny):
        for i in range(nx):
            v = m.values[j, i]
            if not np.isfinite(v):
                ax.text(i, j, "none", ha="center", va="center", fontsize=8, color="0.35")
                continue
            r, g, b, _ = cmap(norm(v))
            ink = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
            ax.text(
                i,
                j,
                (f"{v:.0%}" if m.share else f"{v:.3g}") + f"\nn = {m.counts[j, i]}",
                ha="center",
                va="center",
                fontsize=8,
                color=ink,
            )
    ax.set_xticks(range(nx), m.x_labels)
    ax.set_xlabel(m.x_key)
    if m.y_key is None:
        ax.set_yticks([])
    else:
        ax.set_yticks(range(ny), m.y_labels)
        ax.set_ylabel(m.y_key)
    ax.set_title(f"{m.title}\n{m.controller}: {m.statistic}", fontsize=10)
    fig.colorbar(image, ax=ax, shrink=0.9)
    return fig


def distribution(d: Distribution, ax: Any = None) -> Figure:
    """A histogram of ``d`` with its 5 %, 50 % and 95 % quantiles as vertical lines."""
    fig, ax = figure_axes(ax, (6.4, 3.6))
    v = d.values
    bins: Any = int(np.clip(np.sqrt(v.size) * 2, 5, 40))
    if d.log and v.min() > 0 and v.max() > 10 * v.min():
        bins = np.geomspace(v.min(), v.max(), bins + 1)
        ax.set_xscale("log")
    ax.hist(v, bins=bins, color=OKABE_ITO["blue"], alpha=0.75)
    quantiles = d.quantiles
    for q, style in ((0.05, ":"), (0.5, "-"), (0.95, "--")):
        ax.axvline(
            quantiles[q],
            color=OKABE_ITO["vermillion"],
            ls=style,
            lw=1.3,
            label=f"{q:.0%} quantile {quantiles[q]:.3g}",
        )
    ax.set_xlabel(d.title)
    ax.set_ylabel("cases")
    ax.set_title(f"{d.title}\n{d.controller}: {v.size} cases", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", **LEGEND)
    return fig
