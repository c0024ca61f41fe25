"""Checks that a figure reads as drawn: tick labels apart, no empty axes, one legend.

Apply to any ``matplotlib.figure.Figure`` from a test::

    from figure_checks import assert_readable

    assert_readable(fig)              # exactly one legend
    assert_readable(fig, legends=0)   # a heat map: no legend

:func:`figure_problems` returns the problems as sentences (empty when the figure is fine), so a
test can also check one property alone. The figure is drawn first (``fig.canvas.draw()``), so
every bounding box is the one a saved PNG has.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.axis import Axis
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

#: Pixels two tick labels must keep between them (touching labels read as one).
GAP = 1.0


def figure_problems(fig: Figure, *, legends: int | None = 1) -> list[str]:
    """Every readability problem of ``fig``, one sentence each.

    Parameters
    ----------
    fig : Figure
        The figure, as its module returns it.
    legends : int or None
        How many legends (on axes and on the figure together) it must have; ``None``: any.

    Returns
    -------
    list of str
        Overlapping tick labels (axes, axis and both texts), empty axes, a wrong legend count.
    """
    if fig.canvas is None or not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    problems = []
    for number, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        name = f"axes {number} ({ax.get_title() or ax.get_label() or 'untitled'})"
        if not _has_content(ax):
            problems.append(f"{name} is empty")
        for axis_name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            labels = _tick_labels(axis)
            for a, b in combinations(labels, 2):
                box_a = a.get_window_extent(renderer).padded(GAP / 2)
                box_b = b.get_window_extent(renderer).padded(GAP / 2)
                if box_a.overlaps(box_b):
                    problems.append(
                        f"{name}: {axis_name} tick labels {a.get_text()!r} and "
                        f"{b.get_text()!r} overlap"
                    )
    count = len(fig.legends) + sum(ax.get_legend() is not None for ax in fig.axes)
    if legends is not None and count != legends:
        problems.append(f"{count} legends, expected {legends}")
    return problems


def assert_readable(fig: Figure, *, legends: int | None = 1) -> None:
    """Raise ``AssertionError`` listing every problem :func:`figure_problems` finds."""
    problems = figure_problems(fig, legends=legends)
    assert not problems, "; ".join(problems)


def _has_content(ax: Axes) -> bool:
    """Data drawn inside the axes: an image, a collection (scatter, fill, mesh), a patch (bar,
    histogram), a colorbar, or a line in data coordinates with a finite point in view. A note
    written on the axes ("no torque noise") and reference lines (``axhline``) do not count."""
    if ax.images or ax.collections or ax.patches or hasattr(ax, "_colorbar"):
        return True
    view = ax.bbox.padded(1.0)
    for line in ax.get_lines():
        if line.get_visible() and line.get_transform() is ax.transData:
            points = ax.transData.transform(np.asarray(line.get_xydata(), dtype=float))
            finite = points[np.all(np.isfinite(points), axis=1)]
            if any(view.contains(x, y) for x, y in finite):
                return True
    return False


def _tick_labels(axis: Axis) -> list[Text]:
    """The tick labels drawn: visible, not blank, at a tick inside the view interval."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * (high - low)
    ticks = [
        *axis.get_major_ticks(len(axis.get_majorticklocs())),
        *axis.get_minor_ticks(len(axis.get_minorticklocs())),
    ]
    return [
        label
        for tick in ticks
        if low - slack <= tick.get_loc() <= high + slack
        for label in (tick.label1, tick.label2)
        if label.get_visible() and label.get_text().strip()
    ]
