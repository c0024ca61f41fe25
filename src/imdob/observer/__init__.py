"""Disturbance observers as plug-ins (:mod:`imdob.observer.base`) and the internal-model math.

Importing the package registers the built-in observers in :data:`OBSERVERS`, one line each, in
the order every table and figure lists them.
"""

from imdob.observer.base import OBSERVERS, Observer
from imdob.observer.chen import ChenObserver
from imdob.observer.dob import ClassicalDOB
from imdob.observer.eso import ExtendedStateObserver
from imdob.observer.internal_model import InternalModelObserver

OBSERVERS.register(InternalModelObserver)
OBSERVERS.register(ChenObserver)
OBSERVERS.register(ClassicalDOB)
OBSERVERS.register(ExtendedStateObserver)

__all__ = [
    "OBSERVERS",
    "ChenObserver",
    "ClassicalDOB",
    "ExtendedStateObserver",
    "InternalModelObserver",
    "Observer",
]
