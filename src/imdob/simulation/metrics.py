"""What every time-domain run shares: its status codes, its outcome and its tracking metrics.

A continuous run (:class:`~imdob.simulation.simulate.SimulationResult`) and a sampled-data run
(:class:`~imdob.digital.simulate.DigitalRun`) end the same way (SciPy's convention: ``status``
0 finished, negative not) and are measured by one function, :func:`tracking_metrics`, on the
samples they hold (docs/theory.md, section 12): the rms error over the whole horizon, the
steady-state error ``max |qd - q|`` over its second half, the rms and peak of the applied
torque, and, when given, the rms difference to the nominal run and the share of samples at a
torque limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from imdob._display import Display, Displayed, data_frame, per_joint
from imdob.errors import InputError, SimulationError

if TYPE_CHECKING:
    import pandas as pd

#: ``status`` -> outcome (SciPy's convention: 0 finished, negative failed).
STATUSES: dict[int, str] = {0: "finished", -1: "failed", -2: "diverged", -3: "stopped"}
FINISHED, FAILED, DIVERGED, STOPPED = 0, -1, -2, -3


class RunStatus(Displayed):
    """``success``, ``outcome``, ``summary``, :meth:`raise_for_status`, :meth:`to_pandas` and
    the short repr of a run with the attributes ``controller``, ``status``, ``message``,
    ``t_failure``, the sample times ``t`` and the ``(n, K)`` arrays of :attr:`TRAJECTORIES`."""

    controller: str
    status: int
    message: str
    t_failure: float | None
    t: np.ndarray

    #: The ``(n, K)`` arrays of :meth:`to_pandas`, in column order.
    TRAJECTORIES: ClassVar[tuple[str, ...]] = ("q", "dq", "qd", "e", "tau", "tau_d")

    @property
    def success(self) -> bool:
        """Whether the run reached its horizon."""
        return self.status == FINISHED

    @property
    def outcome(self) -> str:
        """``finished``, ``failed``, ``diverged`` or ``stopped``."""
        return STATUSES[self.status]

    @property
    def summary(self) -> str:
        """``finished`` or ``diverged at t = 1.16 s``, for tables and legends."""
        return self.outcome if self.success else f"{self.outcome} at t = {self.t_failure:.3g} s"

    def raise_for_status(self) -> Any:
        """This run if it finished; else :class:`~imdob.errors.SimulationError` with the time.

        Returns
        -------
        object
            ``self``, for chaining: ``simulate(...).raise_for_status()``.

        Raises
        ------
        SimulationError
            The run failed, diverged or was stopped.
        """
        if not self.success:
            assert self.t_failure is not None
            raise SimulationError(self.t_failure, f"the {self.controller} run {self.message}")
        return self

    def metrics(self) -> TrackingMetrics:
        """The tracking metrics of the finished run (each kind of run computes its own)."""
        raise NotImplementedError

    def to_pandas(self) -> pd.DataFrame:
        """The trajectories as a :class:`pandas.DataFrame`: index ``t`` [s], one column per array
        of :attr:`TRAJECTORIES` and joint (``q1``, ``q2``, ..., as in the trajectory CSV);
        pandas is imported here (a one-line :class:`ImportError` without it).
        """
        arrays = {name: getattr(self, name) for name in self.TRAJECTORIES}
        return data_frame(per_joint(arrays), self.t, "t [s]")

    def _run_rows(self) -> list[tuple[str, Any]]:
        """The rows of the short repr: outcome first, then the metrics of a finished run."""
        rows: list[tuple[str, Any]] = [("outcome", self.summary)]
        if self.success:
            m = self.metrics()
            rows += [
                ("ss max |e| [rad]", m.ss_max_error),
                ("rms e [rad]", m.rms_error),
                ("peak |tau| [N m]", m.peak_torque),
            ]
        return [*rows, ("samples", self.t.size)]

    def _display(self) -> Display:
        return f"{self.controller} run", self._run_rows()


@dataclass(frozen=True)
class TrackingMetrics:
    """Per-joint metrics of one finished run (module docstring for the windows).

    Attributes
    ----------
    rms_error, ss_max_error : tuple of float
        rms of ``qd - q`` over the horizon; max ``|qd - q|`` over its second half [rad].
    rms_torque, peak_torque : tuple of float
        rms and max ``|tau|`` of the torque applied to the arm [N m].
    rms_window, ss_window : (float, float)
        The two windows [s].
    rms_samples, ss_samples : int
        Samples in each window.
    rms_diff_nominal : tuple of float or None
        rms of ``q - q-bar`` against the nominal run, when one was given.
    saturated_share : float or None
        Share of samples with some joint at its torque limit, when the run had limits.
    """

    rms_error: tuple[float, ...]
    ss_max_error: tuple[float, ...]
    rms_torque: tuple[float, ...]
    peak_torque: tuple[float, ...]
    rms_window: tuple[float, float]
    ss_window: tuple[float, float]
    rms_samples: int
    ss_samples: int
    rms_diff_nominal: tuple[float, ...] | None = None
    saturated_share: float | None = None

    @property
    def windows(self) -> dict[str, str]:
        """The two windows as printed: interval and number of samples."""
        return {
            "rms": f"whole horizon [{self.rms_window[0]:g}, {self.rms_window[1]:g}] s, "
            f"{self.rms_samples} samples",
            "ss_max": f"second half [{self.ss_window[0]:g}, {self.ss_window[1]:g}] s, "
            f"{self.ss_samples} samples",
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready; the optional metrics only when they were computed."""
        out: dict[str, Any] = {
            "rms_error": list(self.rms_error),
            "ss_max_error": list(self.ss_max_error),
            "rms_torque": list(self.rms_torque),
            "peak_torque": list(self.peak_torque),
        }
        if self.rms_diff_nominal is not None:
            out["rms_diff_nominal"] = list(self.rms_diff_nominal)
        if self.saturated_share is not None:
            out["saturated_share"] = self.saturated_share
        out["windows"] = self.windows
        return out


def tracking_metrics(
    t: np.ndarray,
    e: np.ndarray,
    torque: np.ndarray,
    *,
    q: np.ndarray | None = None,
    nominal: tuple[np.ndarray, np.ndarray] | None = None,
    torque_limits: tuple[float, ...] | None = None,
) -> TrackingMetrics:
    """The metrics of a finished run from its samples (the one formula for every run).

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times [s].
    e : ndarray, shape (n, K)
        ``qd - q``.
    torque : ndarray, shape (n, K)
        The torque applied to the arm.
    q : ndarray, shape (n, K), optional
        Angles, with ``nominal`` for ``rms_diff_nominal``.
    nominal : (ndarray, ndarray), optional
        ``(t, q-bar)`` of the nominal run; it must be sampled on ``t``.
    torque_limits : tuple of float, optional
        Per-joint limits, for ``saturated_share`` (a sample is at a limit within 1e-12).

    Returns
    -------
    TrackingMetrics

    Raises
    ------
    InputError
        ``nominal`` sampled on another grid.

    Examples
    --------
    >>> t = np.linspace(0.0, 2.0, 5)
    >>> m = tracking_metrics(t, np.array([[0.0, 1, 0, -2, 0]]), np.ones((1, 5)))
    >>> m.ss_max_error, m.rms_error, m.ss_samples
    ((2.0,), (1.0,), 3)
    """
    t_final = float(t[-1])
    second_half = t >= t_final / 2
    diff = None
    if nominal is not None and q is not None:
        t_nominal, q_nominal = nominal
        if t_nominal.shape != t.shape or not np.array_equal(t_nominal, t):
            raise InputError("nominal run must be sampled on the same grid")
        diff = _rms(q - q_nominal)
    share = None
    if torque_limits is not None:
        at_limit = np.abs(torque) >= np.asarray(torque_limits)[:, None] * (1 - 1e-12)
        share = float(np.mean(np.any(at_limit, axis=0)))
    return TrackingMetrics(
        rms_error=_rms(e),
        ss_max_error=tuple(float(x) for x in np.max(np.abs(e[:, second_half]), axis=1)),
        rms_torque=_rms(torque),
        peak_torque=tuple(float(x) for x in np.max(np.abs(torque), axis=1)),
        rms_window=(float(t[0]), t_final),
        ss_window=(t_final / 2, t_final),
        rms_samples=int(t.size),
        ss_samples=int(np.count_nonzero(second_half)),
        rms_diff_nominal=diff,
        saturated_share=share,
    )


def _rms(x: np.ndarray) -> tuple[float, ...]:
    """rms per row."""
    return tuple(float(v) for v in np.sqrt(np.mean(x * x, axis=1)))
