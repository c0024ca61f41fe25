"""imdob: internal-model disturbance observers for robot manipulators.

Design and verification toolkit for the controller of W. Ha and J. Back, "A Robust
Tracking Controller For Robot Manipulators Embedding Internal Model of Disturbances":
``tau = tau_r - d_hat`` with a disturbance-observer filter ``Q_chi(s)`` whose
``1/(1 - Q_chi)`` has its poles exactly at the disturbance frequencies. The theory the code
relies on is written out in ``docs/theory.md``.

The public names below are resolved on first use, so ``import imdob`` (and the command line's
start-up) does not import python-control, SciPy, SymPy or matplotlib until they are needed.

Examples
--------
>>> import imdob
>>> scenario = imdob.load_scenario()
>>> frequencies = scenario.observer("proposed").internal_model.disturbance.frequencies
>>> imdob.certify_poles(frequencies).verified
True
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from imdob._version import __version__

if TYPE_CHECKING:
    from imdob.errors import InputError as InputError
    from imdob.errors import ReportError as ReportError
    from imdob.errors import SimulationError as SimulationError
    from imdob.exact.certificate import certify_poles as certify_poles
    from imdob.loop.analysis import loop_analysis as loop_analysis
    from imdob.loop.linear import LinearLoop as LinearLoop
    from imdob.report.build import build_report as build_report
    from imdob.robust.analysis import robust_analysis as robust_analysis
    from imdob.robust.certificate import check_certificate as check_certificate
    from imdob.scenario.model import load_scenario as load_scenario
    from imdob.simulation.reproduction import reproduce_paper as reproduce_paper
    from imdob.simulation.simulate import simulate as simulate

#: Where each public name lives: ``{name: module}``.
PUBLIC: dict[str, str] = {
    "load_scenario": "imdob.scenario.model",
    "certify_poles": "imdob.exact.certificate",
    "LinearLoop": "imdob.loop.linear",
    "loop_analysis": "imdob.loop.analysis",
    "robust_analysis": "imdob.robust.analysis",
    "check_certificate": "imdob.robust.certificate",
    "simulate": "imdob.simulation.simulate",
    "reproduce_paper": "imdob.simulation.reproduction",
    "build_report": "imdob.report.build",
    "InputError": "imdob.errors",
    "SimulationError": "imdob.errors",
    "ReportError": "imdob.errors",
}

__all__ = ["__version__", *PUBLIC]


def __getattr__(name: str) -> Any:
    """Import the module of a public name on first access (PEP 562)."""
    if name in PUBLIC:
        value = getattr(importlib.import_module(PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'imdob' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *PUBLIC])
