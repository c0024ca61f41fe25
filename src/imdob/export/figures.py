"""The figure of an export (``matplotlib.figure.Figure``, no pyplot).

:func:`plot_export` draws what a host can check its implementation against: the gain of each
joint's discrete ``C(z) = 1 / (1 - Q_chi)`` on the unit circle up to the Nyquist frequency,
infinite at the internal-model frequencies that the zero-order-hold equivalent keeps exactly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from imdob._style import LEGEND, figure_axes, positive

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from imdob.export.design import ExportedController


def plot_export(export: ExportedController, ax: Axes | None = None) -> Figure:
    """The gain of every joint's block (:meth:`ExportedController.frequency_response`) over
    ``w`` [rad/s], up to ``pi / Ts``.

    Parameters
    ----------
    export : ExportedController
    ax : matplotlib.axes.Axes, optional
        Given: drawn there and its figure returned.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = figure_axes(ax, (6.4, 3.6))
    nyquist = np.pi / export.sample_period
    omega = np.geomspace(nyquist * 1e-5, nyquist, 2000)
    response = export.frequency_response(omega)
    for i, name in enumerate(export.joint_names):
        ax.loglog(
            omega, positive(response[i]), lw=1.2, ls=("-", "--", ":", "-.")[i % 4], label=name
        )
    ax.set_xlabel("frequency w [rad/s]")
    ax.set_ylabel("gain at z = exp(j w Ts)")
    ax.set_title(
        f"{export.observer}: {export.kind.response_label}\n"
        f"per joint, {export.parameters['method']}, Ts = {export.sample_period:g} s",
        fontsize=10,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(**LEGEND)
    return fig
