"""The digital study in words: the text ``imdob digital`` prints, and the wording the report
shares (:func:`period_text`, the largest stable sample period in its tables).
"""

from __future__ import annotations

from imdob._display import joints_text
from imdob.digital.analysis import DigitalAnalysis
from imdob.digital.simulate import DigitalRun

__all__ = ["digital_text", "period_text", "run_text"]


def period_text(value: float | None) -> str:
    """The largest stable sample period, with the rate it means.

    Parameters
    ----------
    value : float or None
        :attr:`Boundary.value <imdob.digital.linear.Boundary>` [s]: ``None`` when the scan
        found none, ``0`` when no period is stable.

    Returns
    -------
    str

    Examples
    --------
    >>> period_text(0.0025), period_text(0.0), period_text(None)
    ('0.0025 s (400 Hz)', '0 (unstable)', 'none found')
    """
    if value is None:
        return "none found"
    if value == 0:
        return "0 (unstable)"
    return f"{value:.4g} s ({1 / value:.4g} Hz)"


def run_text(run: DigitalRun) -> str:
    """One sampled-data run: its outcome, the engine that stepped the arm, its metrics.

    Parameters
    ----------
    run : DigitalRun
        The result of :func:`imdob.digital.simulate.simulate_digital`.

    Returns
    -------
    str
    """
    lines = [f"sampled-data run ({run.controller}, {run.t.size} samples): {run.message}"]
    if run.engine is not None:
        lines.append(f"  actual arm stepped by {run.engine} ({run.substeps} per sample)")
    if run.success:
        m = run.metrics()
        lines.append(
            f"  ss max error [rad] {joints_text(m.ss_max_error)}; rms torque [N m] "
            f"{joints_text(m.rms_torque)}; {run.wall_seconds:.2f} s"
        )
    return "\n".join(lines)


def digital_text(analysis: DigitalAnalysis, run: DigitalRun | None = None) -> str:
    """What ``imdob digital`` prints: the settings, each controller's verdict at the rate, the
    largest stable sample periods, ``sigma_min``, the notch depths and the notes.

    Parameters
    ----------
    analysis : DigitalAnalysis
        The result of :func:`imdob.digital.analysis.digital_analysis`.
    run : DigitalRun, optional
        A sampled-data run (``--simulate``), written by :func:`run_text` before the notes.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    s = analysis.settings
    exact = s.encoder_resolution == 0 and s.velocity == "exact" and not s.angle_noise
    sensors = (
        "exact sensors"
        if exact
        else f"q quantum {s.encoder_resolution:g} rad, velocity {s.velocity}"
    )
    rate = s.sample_rate
    lines = [
        f"{analysis.label} (scenario {analysis.scenario}): {rate:g} Hz, {s.method}, "
        f"delay {s.delay}, {sensors}",
        *(f"  {analysis.verdict(name)}" for name in analysis.limits),
        "",
        "largest stable sample period",
        *(f"  {name:<22} {period_text(b.value)}" for name, b in analysis.limits.items()),
        *(
            f"  proposed, joint {i + 1} alone {period_text(b.value)}"
            for i, b in enumerate(analysis.joint_limits)
        ),
    ]
    sm = analysis.sigma_min
    low = "none" if sm.value is None else f"{sm.value:.4g}"
    names = [o.name for o in analysis.observers]
    lines += [
        f"sigma_min at {rate:g} Hz: {low} ({sm.reason}; this scenario: sigma = {analysis.sigma:g})",
        "",
        "notch depth ||e/tau_d|| [rad/(N m)]   continuous   "
        + "".join(f"{'digital ' + name:<19}" for name in names).rstrip(),
    ]
    for n in analysis.notches:
        digital = [
            "unstable" if n.digital[name] is None else f"{n.digital[name]:.3e}" for name in names
        ]
        lines.append(
            f"  w = {n.frequency:<6g}                     {n.continuous:<12.3e} "
            + "".join(f"{v:<19}" for v in digital).rstrip()
        )
    if run is not None:
        lines += ["", run_text(run)]
    lines += [f"note: {n}" for n in analysis.notes]
    return "\n".join(lines)
