"""The loop analysis in words: the text ``imdob loop`` prints, and the wording the report shares.

:func:`loop_text` writes a :class:`~imdob.loop.analysis.LoopAnalysis` for a terminal;
:func:`nyquist_text` and :func:`scale_text` say the Nyquist cross-check of a verdict and the
admissible inertia scale in the words both the terminal and the report (its frequency-domain
section and summary) use, so the two cannot say the same thing differently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from imdob._display import bound_text, joints_text, stability
from imdob.loop.analysis import PER_JOINT_SCOPE, LoopAnalysis
from imdob.observer import OBSERVERS, InternalModelObserver
from imdob.observer.internal_model import gains_text

if TYPE_CHECKING:
    from imdob.loop.margins import Margins
    from imdob.loop.poles import InertiaScale

__all__ = ["loop_text", "nyquist_text", "scale_text", "verdict_nyquist_text"]

#: The prefix of a margins note that says why the Nyquist count was not determined.
_UNDETERMINED = "Nyquist count not determined: "


def nyquist_text(
    agrees: bool | None, rhp_poles: int | Sequence[int | None] | None, markdown: bool = False
) -> str:
    """The Nyquist cross-check of a verdict from poles, in words.

    Parameters
    ----------
    agrees : bool or None
        Whether Nyquist's ``Z`` equals the number of closed-loop poles in ``Re >= 0``;
        ``None``: the count is not determined.
    rhp_poles : int or sequence of int, or None
        Nyquist's ``Z`` (one per row of a loop-at-a-time verdict), quoted when it disagrees.
    markdown : bool
        Mark the disagreement in bold (the report) instead of capitals only.

    Returns
    -------
    str

    Examples
    --------
    >>> nyquist_text(True, 0), nyquist_text(None, None), nyquist_text(False, [1, 0])
    ('Nyquist agrees', 'Nyquist: not determined', 'Nyquist DISAGREES: Z = [1, 0]')
    """
    if agrees is None:
        return "Nyquist: not determined"
    if agrees:
        return "Nyquist agrees"
    word = "**DISAGREES**" if markdown else "DISAGREES"
    z = list(rhp_poles) if isinstance(rhp_poles, Sequence) else rhp_poles
    return f"Nyquist {word}: Z = {z}"


def verdict_nyquist_text(analysis: LoopAnalysis, observer: str, markdown: bool = False) -> str:
    """The Nyquist cross-check of the whole loop's verdict with one observer, in words
    (:func:`nyquist_text` of :meth:`~imdob.loop.analysis.LoopAnalysis.nyquist_agrees`, quoting
    ``Z`` of each loop-at-a-time row).

    Parameters
    ----------
    analysis : LoopAnalysis
    observer : str
        Which observer (its name).
    markdown : bool
        Mark a disagreement in bold (the report).

    Returns
    -------
    str
    """
    rows = analysis.loop_rows(f"{observer} L_full")
    agrees = analysis.nyquist_agrees(observer)
    return nyquist_text(agrees, [m.closed_loop_rhp_poles for m in rows], markdown)


def scale_text(scale: InertiaScale, markdown: bool = False, brief: bool = False) -> str:
    """The admissible scale of the inertia error of one loop, in words.

    Parameters
    ----------
    scale : InertiaScale
        The bisection's result (:func:`imdob.loop.poles.admissible_scale`).
    markdown : bool
        Mark an actual arm outside the admissible range in bold (the report).
    brief : bool
        The short form of a table cell (the report's summary), without the bracket.

    Returns
    -------
    str
        ``s < 8.934 (first pole crossing into Re >= 0, bracketed to 1e-06); the actual arm
        (s = 1) is inside`` (brief: ``admissible inertia scale s < 8.934 (s = 1 inside)``), or
        what holds when no crossing was bracketed.

    Examples
    --------
    >>> from imdob.loop.poles import InertiaScale
    >>> s = InertiaScale("proposed", 0.5, 0.5000004, 4.0, False, (), 1e-6)
    >>> scale_text(s, brief=True)
    'admissible inertia scale s < 0.5 (s = 1 OUTSIDE)'
    >>> scale_text(s, markdown=True, brief=True)
    'admissible inertia scale s < 0.5 (s = 1 **OUTSIDE**)'
    """
    if scale.admissible is None:
        if brief:
            return "no inertia scale is admissible, not even s = 0"
        return "none: not even the nominal arm (s = 0) is stable"
    if scale.inadmissible is None:
        if brief:
            return f"stable for every tested inertia scale up to s = {scale.s_max:.4g}"
        return f"stable for every tested s up to {scale.s_max:.3g}"
    outside = "**OUTSIDE**" if markdown else "OUTSIDE"
    inside = "inside" if scale.actual_stable else outside
    if brief:
        return f"admissible inertia scale s < {scale.admissible:.4g} (s = 1 {inside})"
    return (
        f"s < {scale.admissible:.4g} (first pole crossing into Re >= 0, bracketed to "
        f"{scale.rtol:.0e}); the actual arm (s = 1) is {inside}"
    )


def _undetermined(m: Margins) -> bool:
    """Whether the margins of a row could not be computed (NaN): its contour did not resolve,
    and its notes say why."""
    return m.nyquist_count is None and not math.isfinite(m.gain_margin) and bool(m.notes)


def loop_text(analysis: LoopAnalysis) -> str:
    """What ``imdob loop`` prints: verdicts, admissible scales, margins, notch depths, the
    predicted steady-state error, the inertia-ratio limits and the notes.

    Parameters
    ----------
    analysis : LoopAnalysis
        The result of :func:`imdob.loop.analysis.loop_analysis`.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    loop = analysis.loop
    proposed = loop.observer("proposed")
    assert isinstance(proposed, InternalModelObserver)  # every loop has the paper's observer
    names = list(analysis.poles)
    labels = {name: OBSERVERS[name].label + ":" for name in names}
    width = max(len(label) for label in labels.values()) + 1
    coupled = analysis.mode == "coupled"
    which = "the coupled linear loop at q*" if coupled else "the linear loop"
    lines = [
        f"{loop.label} (scenario {analysis.scenario_name}, sigma = {proposed.sigma:g}, "
        f"mu = {gains_text(proposed.mu)})",
        f"verdict, from the closed-loop poles of {which}:",
    ]
    for obs, poles in analysis.poles.items():
        check = verdict_nyquist_text(analysis, obs)
        lines.append(
            f"  {labels[obs]:<{width}}{stability(poles.stable)}, max Re pole "
            f"{poles.max_real:.4g} 1/s ({check})"
        )
    lines.append(
        "admissible scale s of the inertia error along M_s = M-bar^(1/2) (M-bar^(-1/2) M "
        "M-bar^(-1/2))^s M-bar^(1/2) (s = 0 nominal, s = 1 the actual arm):"
    )
    for obs, scale in analysis.scale.items():
        lines.append(f"  {labels[obs]:<{width}}{scale_text(scale)}")
    scope = " (coupled loop-at-a-time, tau_r frozen)" if coupled else " (tau_r frozen)"
    rows_l = analysis.margins["proposed L"]
    unresolved = [m.notes[0] for m in rows_l if _undetermined(m)]
    gm = analysis.gain_margin
    with np.errstate(divide="ignore", invalid="ignore"):
        gm_db = float(20 * np.log10(gm))
    margin_line = (
        f"gain margin {bound_text(gm, '.4g')} ({bound_text(gm_db, '.2f')} dB; "
        "python-control convention, < 1 = gain-reduction margin), "
        f"phase margin {bound_text(analysis.phase_margin, '.2f')} deg{scope}"
    )
    if not math.isfinite(gm) and unresolved:
        reason = unresolved[0].removeprefix(_UNDETERMINED)
        margin_line = f"gain and phase margins not determined{scope}: {reason}"
    lines += [
        margin_line,
        "",
        "loop (proposed, L = C m-bar F / m)      GM       PM [deg]  wc [rad/s]  "
        "L closed                   whole loop",
    ]
    for m, full in zip(rows_l, analysis.margins["proposed L_full"], strict=True):
        where = m.label.split(": ", 1)[-1]
        if coupled:
            where = where.replace(loop.label, "coupled arm")
            where = where.replace("(diagonal, SISO)", "alone (decoupled SISO)")
        inner = f"{stability(m.stable)} ({_row_nyquist(m)})"
        whole = f"{stability(full.stable)} ({_row_nyquist(full)})"
        numbers = (
            f"{bound_text(m.gain_margin, '<8.4g')} {bound_text(m.phase_margin, '<9.2f')} "
            f"{bound_text(m.gain_crossover, '<11.4g')}"
        )
        if _undetermined(m):
            numbers = f"{'-':<8} {'-':<9} {'-':<11}"
        lines.append(f"  {where:<36} {numbers} {inner:<26} {whole}")
    lines.append(
        "  verdicts from each closed loop's poles: 'L closed' with tau_r frozen, 'whole loop' "
        "with computed torque" + ("; joint rows are the decoupled joint alone" if coupled else "")
    )
    header = "notch depth |e/tau_d(j w)| [rad/(N m)]   " + " ".join(f"{n:<13}" for n in names)
    lines += ["", header.rstrip()]
    columns = [[n for n in analysis.notches if n.observer == name] for name in names]
    for row in zip(*columns, strict=True):
        cells = " ".join(
            f"{'exact 0' if n.exact_zero else format(n.magnitude, '.3e'):<13}" for n in row
        )
        lines.append(f"  w = {row[0].frequency:<6g}                         {cells}".rstrip())
    first = next(iter(analysis.predictions.values()))
    window = f"[{first.window[0]:g}, {first.window[1]:g}] s"
    lines += ["", "predicted steady-state error peak [rad], window " + window]
    for key, p in analysis.predictions.items():
        peaks, both = joints_text(p.peak), joints_text(p.peak_with_reference)
        lines.append(f"  {key:<22} disturbance: {peaks:<22} with reference: {both}")
    lines += ["", "inertia ratio m/m-bar (fast loop, sigma -> 0), " + PER_JOINT_SCOPE]
    for j in analysis.inertia:
        limit = j.limit
        lines.append(
            f"  joint {j.joint + 1}: actual {j.ratio:.4f}, limit {bound_text(limit.limit, '.6f')} "
            f"(Nyquist) / {bound_text(limit.limit_eig, '.6f')} (eig A_psi), rel. diff "
            f"{bound_text(limit.relative_agreement, '.1e')}, mu/m-bar = "
            f"{limit.mu_over_m_bar:.4g}"
        )
    lines.append(
        f"  max Re eig(A_psi) at (M, M-bar) = {analysis.a_psi_max_real:.4g}; "
        f"|sigma lambda_fast - eig(A_psi)| = {analysis.fast_pole_error:.3g}"
    )
    if analysis.time_responses is not None:
        lines += ["", "linear time response at q* (coupled)   rms(q - q-bar)          ss max |e|"]
        for key, r in analysis.time_responses.items():
            rms = joints_text(r.rms_diff_nominal)
            lines.append(f"  {key:<36} {rms:<23} {joints_text(r.ss_max_error)}")
    lines += [f"note: {n}" for n in analysis.notes]
    return "\n".join(lines)


def _row_nyquist(m: Margins) -> str:
    return nyquist_text(m.nyquist_agrees, m.closed_loop_rhp_poles)
