"""imdob: internal-model disturbance observers for robot manipulators.

Design and verification toolkit for the controller of W. Ha and J. Back, "A Robust
Tracking Controller For Robot Manipulators Embedding Internal Model of Disturbances":
``tau = tau_r - d_hat`` with a disturbance-observer filter ``Q_chi(s)`` whose
``1/(1 - Q_chi)`` has its poles exactly at the disturbance frequencies.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("imdob")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+local"

__all__ = ["__version__"]
