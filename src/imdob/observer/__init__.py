"""Disturbance observers as plug-ins (:mod:`imdob.observer.base`) and the internal-model math.

Importing the package registers the built-in observers in :data:`OBSERVERS`, one line each, in
the order every table and figure lists them.
"""

from imdob.observer.base import OBSERVERS, Observer
from imdob.observer.chen import ChenObserver
from imdob.observer.internal_model import InternalModelObserver

OBSERVERS.register(InternalModelObserver)
OBSERVERS.register(ChenObserver)

__all__ = ["OBSERVERS", "ChenObserver", "InternalModelObserver", "Observer"]
