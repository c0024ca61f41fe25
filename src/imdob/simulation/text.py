"""A closed-loop run in words: the text ``imdob simulate`` prints."""

from __future__ import annotations

from imdob._display import joints_text
from imdob.simulation.simulate import SimulationResult, TorqueUse

__all__ = ["simulation_text", "torque_use_text"]


def torque_use_text(use: TorqueUse) -> str:
    """The peak torque per joint against the arm's effort limit: ``12.3/87 (14 %), 5/- N m``.

    Parameters
    ----------
    use : TorqueUse
        :meth:`SimulationResult.torque_use` of a finished run.

    Returns
    -------
    str

    Examples
    --------
    >>> torque_use_text(TorqueUse((12.3, 5.0), (87.0, 0.0)))
    '12.3/87 (14 %), 5/- N m'
    """
    items = []
    for peak, limit, used in zip(use.peak or (), use.limits, use.used or (), strict=True):
        items.append(
            f"{peak:.3g}/-"
            if limit is None or used is None
            else f"{peak:.3g}/{limit:.3g} ({100 * used:.0f} %)"
        )
    return ", ".join(items) + " N m"


def simulation_text(result: SimulationResult, nominal: SimulationResult | None = None) -> str:
    """What ``imdob simulate`` prints: the run's outcome, its metrics (or why it has none), the
    solver's work and, for a scenario whose sampled-data runs step another engine, a note that
    this run integrates imdob's own dynamics.

    Parameters
    ----------
    result : SimulationResult
        The run (:func:`imdob.simulation.simulate.simulate`).
    nominal : SimulationResult, optional
        The finished ``nominal`` run on the same grid, for ``rms(q - q-bar)``.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    scenario = result.scenario
    sigma = f", sigma = {result.sigma:g}" if result.sigma is not None else ""
    head = f"controller {result.controller}{sigma}"
    where = f"(scenario {scenario.name})"
    samples = result.t.size
    if result.success:
        m = result.metrics(nominal)
        windows = m.windows
        lines = [
            f"{head}: {samples} samples on [0, {scenario.t_final:g}] s {where}",
            f"  rms error [rad]            {joints_text(m.rms_error, '.4g')}   ({windows['rms']})",
            f"  max error, 2nd half [rad]  {joints_text(m.ss_max_error, '.4g')}   "
            f"({windows['ss_max']})",
        ]
        if m.rms_diff_nominal is not None:
            lines.append(f"  rms(q - q-bar) [rad]       {joints_text(m.rms_diff_nominal, '.4g')}")
        use = result.torque_use()
        if use is not None:
            lines.append(f"  peak |tau| / effort        {torque_use_text(use)}   (not enforced)")
    else:
        outcome, detail = result.message.split(" ", 1)
        lines = [
            f"{head}: {outcome.upper()} {detail} {where}",
            f"  no metrics: the run did not finish (samples computed: {samples}, "
            f"on [0, {result.t_failure:.4g}] s of [0, {scenario.t_final:g}] s)",
        ]
    solver = result.solver
    lines.append(
        f"  {solver.method} rtol {solver.rtol:g} atol {solver.atol:g}: "
        f"{solver.nsteps} steps, {solver.nfev} f, {solver.njev} J, "
        f"{solver.wall_seconds:.3f} s"
    )
    if scenario.engine != "imdob":
        lines.append(
            f'note: engine = "{scenario.engine}" steps the actual arm in the sampled-data runs '
            "(imdob digital --simulate, report sections 5 and 6); this continuous run integrates "
            "imdob's own dynamics"
        )
    return "\n".join(lines)
