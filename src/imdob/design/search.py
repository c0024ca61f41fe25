"""The design search: every observer along its lines, the finalists confirmed by runs.

For each observer (:func:`~imdob.design.families.search_lines`), each line is scanned at
:data:`GRID` bandwidths evenly spaced in ``log w``; around its best feasible point (the least
predicted error among the points that meet the hard constraints of
:mod:`~imdob.design.evaluate`; without one, the continuous-stable point of most spectral-radius
headroom) the scan is refined :data:`REFINE` times at the geometric midpoints to its
neighbours. The constraint that stops a line is the one the first infeasible
point above its best breaks (or the line's end). The ``finalists`` feasible candidates of
least predicted error over all of an observer's lines are run on the nonlinear arm at the
rate (:func:`~imdob.digital.simulate.simulate_digital`, the requirements' digital settings,
the scenario's horizon); the chosen design is the finalist with the least measured steady-state
error whose run finished and whose commanded torque stayed within the torque limits. When every
finalist fails on the arm (the constraints hold at the samples, not between them), the next
candidates by prediction are run, at most :data:`FALLBACK`, until one holds.

The search stops scanning when the time budget is spent (it says so); finalists already found
are still confirmed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from imdob.design.evaluate import Evaluation, ct_radii, evaluate
from imdob.design.families import Line, search_lines
from imdob.design.result import DesignResult, LineScan, ObserverDesign, Run
from imdob.design.samples import design_samples
from imdob.digital.simulate import simulate_digital
from imdob.errors import InputError
from imdob.observer import OBSERVERS, InternalModelObserver, Observer
from imdob.robust.analysis import robust_analysis
from imdob.scenario.design import DesignRequirements, design_from_mapping
from imdob.scenario.model import Scenario, Signal

#: Bandwidths per line.
GRID = 16
#: Refinement rounds around a line's best point.
REFINE = 3
#: Candidates run after the finalists when every finalist's run failed.
FALLBACK = 6
#: Seconds for the condition (15) search on the chosen design.
CERTIFICATE_SECONDS = 15.0

Progress = Callable[[str], None]


def requirements_of(scenario: Scenario) -> DesignRequirements:
    """The scenario's ``[design]`` requirements, or the defaults (1 kHz, one sample of delay)."""
    if scenario.design is not None:
        return scenario.design
    return design_from_mapping({}, tuple(OBSERVERS))


def design(scenario: Scenario, progress: Progress | None = None) -> DesignResult:
    """Design every observer for ``scenario``'s requirements (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The arm, the task and the ``[design]`` requirements
        (:func:`requirements_of`).
    progress : callable, optional
        Called with one line now and then (the command line prints them on stderr).

    Returns
    -------
    DesignResult

    Raises
    ------
    InputError
        The rate is one no design can meet: computed torque alone, the outer loop every
        observer keeps, is unstable there (one line with its spectral radius).
    """
    start = time.perf_counter()
    req = requirements_of(scenario)
    say = progress or (lambda message: None)
    samples = design_samples(scenario, req)
    kp, kd = scenario.kp, scenario.kd
    ct_rho = ct_radii(samples, req, kp, kd)
    if ct_rho.max() >= 1.0:
        raise InputError.rule(
            "design.sample_rate",
            "let computed torque alone (the outer loop of every design) be stable: its "
            f"spectral radius is {ct_rho.max():.6g} at this rate and delay",
            req.digital.sample_rate,
        )
    ct = evaluate(None, 0.0, samples, req, kp, kd, ct_rho)
    deadline = start + req.time_budget
    names = req.observers or tuple(OBSERVERS)
    designs = []
    budget_hit = False
    for name in names:
        lines = search_lines(scenario, name, req.digital.sample_period)
        scans = []
        for line in lines:
            if time.perf_counter() > deadline:
                budget_hit = True
                break
            scans.append(_scan(line, samples, req, kp, kd, ct_rho, deadline))
            say(f"design: {name}, {line.shape}: best predicted error "
                f"{_text(scans[-1].best)} ({time.perf_counter() - start:.0f} s)")  # fmt: skip
        designs.append(_choose(scenario, name, scans, req, say, bool(lines)))
    ct_run = _run(scenario, req, None)
    say(f"design: computed torque alone: {ct_run.text}")
    certificate = _certificate(scenario, designs, deadline)
    return DesignResult(
        scenario.name, req, samples.labels, samples.residual.fit_error, ct, ct_run,
        tuple(designs), certificate, budget_hit, time.perf_counter() - start,
    )  # fmt: skip


def _text(best: Evaluation | None) -> str:
    return "none feasible" if best is None else f"{best.predicted_error:.3g} rad"


def _scan(
    line: Line,
    samples,
    req: DesignRequirements,
    kp: float,
    kd: float,
    ct_rho: np.ndarray,
    deadline: float,
) -> LineScan:
    """The grid, then the refinement around the best feasible point."""
    margin = req.radius_margin

    def judge(w: float) -> Evaluation:
        return evaluate(line.build(w), w, samples, req, kp, kd, ct_rho)

    points = [judge(w) for w in np.geomspace(line.low, line.high, GRID)]
    for _ in range(REFINE):
        best = _best(points, margin) or _closest(points)
        if best is None or time.perf_counter() > deadline:
            break
        ws = sorted(p.bandwidth for p in points)
        i = ws.index(best.bandwidth)
        for j in (i - 1, i + 1):
            if 0 <= j < len(ws):
                points.append(judge(math.sqrt(ws[i] * ws[j])))
    points.sort(key=lambda p: p.bandwidth)
    best = _best(points, margin)
    binding = "the line's end"
    if best is not None:
        above = [p for p in points if p.bandwidth > best.bandwidth and p.violated(margin)]
        if above:
            binding = above[0].violated(margin) or binding
        elif any(p.bandwidth > best.bandwidth for p in points):
            binding = "predicted error (it grows again above the best bandwidth)"
    else:
        binding = points[-1].violated(margin) or binding
    return LineScan(line.observer, line.shape, tuple(points), best, binding)


def _closest(points: list[Evaluation]) -> Evaluation | None:
    """Without a feasible point: the continuous-stable point of most headroom (the search
    refines there, where the constraints are nearest to holding)."""
    stable = [p for p in points if p.max_real < 0 and np.isfinite(p.headroom)]
    return max(stable, key=lambda p: p.headroom) if stable else None


def _best(points: list[Evaluation], margin: float) -> Evaluation | None:
    feasible = [p for p in points if p.violated(margin) is None]
    return min(feasible, key=lambda p: p.predicted_error) if feasible else None


def _choose(scenario: Scenario, name: str, scans: list[LineScan], req: DesignRequirements,
            say: Progress, searchable: bool) -> ObserverDesign:  # fmt: skip
    """Confirm the finalists by runs; the best that finishes within the torque limits."""
    feasible = sorted(
        (p for s in scans for p in s.points if p.violated(req.radius_margin) is None),
        key=lambda p: p.predicted_error,
    )
    # the best of every line, then the best overall: the prediction leaves out the sampled
    # tracking of the reference (result.py), so the runs compare the lines' bests too
    ranked = [s.best for s in scans if s.best is not None] + feasible[: req.finalists]
    finalists, seen = [], set()
    for p in ranked:
        if id(p) not in seen:
            seen.add(id(p))
            finalists.append(p)
    runs = []
    for p in finalists:
        runs.append((p, _run(scenario, req, p.observer)))
        say(f"design: {name} finalist at w = {p.bandwidth:.4g} rad/s: measured "
            f"{runs[-1][1].text}")  # fmt: skip
    # a finalist can meet every constraint at the samples and still fail on the arm between
    # them: then the next candidates by prediction, until one holds (at most FALLBACK more)
    rest = [p for p in feasible if id(p) not in seen][:FALLBACK]
    while rest and not any(r.accepted for _, r in runs):
        p = rest.pop(0)
        runs.append((p, _run(scenario, req, p.observer)))
        say(f"design: {name} next candidate at w = {p.bandwidth:.4g} rad/s: measured "
            f"{runs[-1][1].text}")  # fmt: skip
    accepted = [(p, r) for p, r in runs if r.accepted]
    chosen = min(accepted, key=lambda pr: pr[1].ss_max_error) if accepted else None
    floor = None
    if chosen is not None:
        floor = _run(undisturbed(scenario), req, chosen[0].observer)
        say(f"design: {name} chosen, without the disturbance: {floor.text}")
    if not searchable:
        reason = "it has no bandwidth parameter to search; kept at the scenario's"
    elif not feasible:
        reason = "no candidate met the hard constraints: " + ", ".join(
            sorted({s.binding for s in scans})
        )
    elif chosen is None:
        reason = "every finalist's run failed: " + "; ".join(r.text for _, r in runs)
    else:
        reason = ""
    return ObserverDesign(
        name, tuple(scans), tuple(runs), None if chosen is None else chosen[0],
        None if chosen is None else chosen[1], reason, floor,
    )  # fmt: skip


def undisturbed(scenario: Scenario) -> Scenario:
    """The scenario without ``tau_d``: what is left of the error is the loop's own (the
    model's residual and the sampled tracking of the reference)."""
    return scenario.replace(disturbance=tuple(Signal(0.0, ()) for _ in range(scenario.n)))


def _run(scenario: Scenario, req: DesignRequirements, observer: Observer | None) -> Run:
    """One sampled-data run at the requirements' digital settings."""
    controller = "ct" if observer is None else observer
    run = simulate_digital(scenario, req.digital, controller)
    limits = req.digital.torque_limits
    peak = np.max(np.abs(run.tau), axis=1) if run.success else None
    over = None
    if peak is not None and limits is not None:
        bad = [j for j in range(len(limits)) if peak[j] > limits[j]]
        over = bad[0] if bad else None
    ss = max(run.metrics().ss_max_error) if run.success else math.inf
    return Run(run.status, run.message, ss, None if peak is None else tuple(peak.tolist()),
               over, run.wall_seconds)  # fmt: skip


def _certificate(scenario: Scenario, designs: list[ObserverDesign], deadline: float) -> dict:
    """Condition (15) for the chosen internal-model design: found / proved impossible /
    inconclusive (docs/theory.md section 14: per-joint gains are the scalar problem on scaled
    pairs)."""
    chosen = next(
        (d.chosen.observer for d in designs if d.name == "proposed" and d.chosen is not None),
        None,
    )
    if not isinstance(chosen, InternalModelObserver):
        return {"status": "not checked", "meaning": "no internal-model design was chosen"}
    designed = scenario.with_observer(chosen)
    set_name = "configuration"
    limit = max(1.0, min(CERTIFICATE_SECONDS, deadline - time.perf_counter()))
    res = robust_analysis(designed, set_name, scale=False, time_limit=limit)
    d = res.to_dict()
    if res.verified:
        status = "found"
        meaning = (
            f"a common P_psi holds at every one of {d['hurwitz_samples']} sampled "
            "configurations and the local search between them found no violation: the "
            "theorem's condition (15) holds on the samples (sampled, not proved for every q); "
            "the theorem then gives stability for sigma below some sigma*, which need not "
            "include the chosen sigma: that rests on the loop verdicts and the runs"
        )
    elif d["status"] == "infeasible":
        status = "proved impossible"
        meaning = (
            "no common P_psi exists for the sampled pairs (proved): the paper's theorem does "
            "not apply to this design; its stability rests on the loop verdicts and runs"
        )
    else:
        status = "inconclusive"
        meaning = (
            f"the search ended {d['status']} in {limit:.0f} s: neither a P_psi nor a proof; "
            "the theorem's condition is open for this design"
        )
    keep = ("n_samples", "hurwitz", "max_real_eig", "feasible", "status", "verified")
    return {"status": status, "meaning": meaning, "set": set_name, "seconds": res.seconds,
            "lmi": {k: d[k] for k in keep if k in d}}  # fmt: skip
