"""Figure style shared by every figure module: legends, the colour-blind palette, magnitudes."""

from __future__ import annotations

import re
import textwrap
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: The Okabe-Ito colours (Okabe and Ito, "Color Universal Design", 2008), told apart with
#: every common colour-vision deficiency; no pair of them is a red/green contrast.
OKABE_ITO: dict[str, str] = {
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "green": "#009E73",
    "purple": "#CC79A7",
    "orange": "#E69F00",
    "sky": "#56B4E9",
    "yellow": "#F0E442",
}

#: Keyword arguments of every ``Axes.legend`` call.
LEGEND: dict[str, float] = {"fontsize": 8.5, "framealpha": 0.92}


def positive(x: np.ndarray) -> np.ndarray:
    """Magnitudes for log axes: exact zeros and infinities become gaps (NaN)."""
    x = np.abs(np.asarray(x, dtype=complex)).astype(float)
    return np.where((x > 0) & np.isfinite(x), x, np.nan)


def wrap_title(label: str, width: int = 44) -> str:
    """Wrap a panel title on spaces, but not inside parentheses (``(0, 0.26)`` stays whole,
    and a tuple longer than ``width`` gets a line of its own)."""
    kept = re.sub(r"\([^)]*\)", lambda m: m.group().replace(" ", "\N{NO-BREAK SPACE}"), label)
    return textwrap.fill(kept, width)


def figure_axes(ax: Axes | None, size: tuple[float, float]) -> tuple[Figure, Axes]:
    """``ax`` and the figure it is drawn in, or a new figure of ``size`` [in] with one axes
    (the ``ax=None`` convention of every figure function)."""
    if ax is not None:
        fig = ax.get_figure(root=True)
        assert isinstance(fig, Figure)  # an Axes is drawn in a figure
        return fig, ax
    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot()
