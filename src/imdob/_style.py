"""Figure style shared by every figure module: legends, the colour-blind palette, magnitudes."""

from __future__ import annotations

import re
import textwrap

import numpy as np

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
