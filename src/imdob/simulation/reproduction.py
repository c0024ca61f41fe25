"""Reproduction of the paper's Section V: the runs behind Figs. 2-7 and their numbers.

:func:`reproduce_paper` runs the nominal loop (``q-bar``), computed torque on the disturbed
arm, the proposed controller for several ``sigma``, Chen's observer, and the proposed
controller at ``sigma = 0.1`` for other roots of ``p_alpha``; :class:`PaperReproduction`
holds them, computes the table and draws the figures (:mod:`imdob.simulation.figures`) without
simulating again, so ``analysis/reproduce.py`` and the design report quote the same numbers.

Windows (printed with every table): ``rms`` -- over the whole horizon, every sample of the
scenario grid (paper: 10001 samples on [0, 10] s); ``steady-state error`` -- ``max_i max_t
|qd_i - q_i|`` over the second half ``[t_final/2, t_final]``.

A URDF arm (a scenario with ``[plant] robot``) runs a subset that keeps a design report under a
minute (:func:`default_study`): the proposed controller at the scenario's ``sigma`` and ten
times it, no ``alpha`` study; the paper's numbers are not compared (they are for its 2-link
arm) and the figures are one panel per joint (:func:`imdob.simulation.figures.joint_figures`)
instead of Figs. 2-7.

A design can fail: a run that diverges, that the integrator cannot finish or that uses up its
budget keeps its status (:class:`~imdob.simulation.simulate.SimulationResult`: when and why),
is shown as such in the table, and is left out of the numbers and figures that need it, so a
report on an unstable design still says everything else. Only the nominal loop must finish:
without ``q-bar`` nothing can be compared.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from imdob._display import Display, Displayed, text
from imdob.scenario.model import Scenario, load_scenario
from imdob.simulation import figures
from imdob.simulation.simulate import SimulationResult, simulate

#: rms(q1 - q-bar1) [rad] the paper reports, by sigma (Section V).
PAPER_RMS_DIFF: dict[float, float] = {0.1: 5.34e-4, 0.01: 4.19e-5, 0.001: 2.63e-6}
#: Steady-state error magnitudes [rad] the paper reports (proposed, Chen with c = 1000).
PAPER_STEADY_STATE: dict[str, float] = {"proposed": 2e-5, "chen": 5e-4}
#: ``sigma`` values and roots of ``p_alpha`` the paper's arm is run at (Fig. 6, the alpha study).
PAPER_SIGMAS: tuple[float, ...] = (0.1, 0.01, 0.001)
PAPER_ALPHA_ROOTS: tuple[float, ...] = (-0.5, -1.0, -2.0)


def default_study(scenario: Scenario) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The ``sigma`` values and ``alpha`` roots :func:`reproduce_paper` runs by default.

    Parameters
    ----------
    scenario : Scenario
        The study.

    Returns
    -------
    (tuple of float, tuple of float)
        :data:`PAPER_SIGMAS` and :data:`PAPER_ALPHA_ROOTS` for the paper's arm; for a URDF arm
        the scenario's ``sigma`` and ten times it (when below 1) and no ``alpha`` study: the
        slower observer shows how the error scales with ``sigma``, and both runs together take
        about a second on a 7-joint arm.
    """
    if scenario.robot is None:
        return PAPER_SIGMAS, PAPER_ALPHA_ROOTS
    sigma = scenario.internal_model_observer().sigma
    return tuple(s for s in (sigma, 10 * sigma) if s < 1), ()


@dataclass(frozen=True, repr=False)
class PaperReproduction(Displayed):
    """The runs of Section V and what the paper reports about them.

    Attributes
    ----------
    scenario : Scenario
    nominal : SimulationResult
        Finished (the reference of every comparison).
    ct, chen : SimulationResult
    proposed : mapping of float to SimulationResult
        The proposed controller by ``sigma`` (descending).
    alpha : mapping of float to SimulationResult
        The proposed controller at ``alpha_sigma`` with every root of ``p_alpha`` at the key.
    alpha_sigma : float
    wall_seconds : float
        Time of all simulations.
    """

    scenario: Scenario
    nominal: SimulationResult
    ct: SimulationResult
    proposed: Mapping[float, SimulationResult]
    chen: SimulationResult
    alpha: Mapping[float, SimulationResult]
    alpha_sigma: float
    wall_seconds: float

    # ------------------------------------------------------------------ numbers
    @property
    def paper_arm(self) -> bool:
        """Whether the scenario is the paper's 2-link arm: the paper's numbers and Figs. 2-7
        apply (``False`` for a URDF arm)."""
        return self.scenario.robot is None

    @property
    def main_sigma(self) -> float:
        """``sigma`` of Figs. 5 and 7: the scenario's (Table I) if simulated, else the smallest."""
        sigma = self.scenario.internal_model_observer().sigma
        return sigma if sigma in self.proposed else min(self.proposed)

    def rms_diff(self, result: SimulationResult, joint: int = 0) -> float | None:
        """rms of ``q_joint - q-bar_joint`` over the whole horizon (``None`` for a failed run)."""
        if not result.success:
            return None
        return result.metrics(self.nominal).rms_diff_nominal[joint]  # type: ignore[index]

    @staticmethod
    def steady_state(result: SimulationResult) -> float | None:
        """Steady-state error magnitude ``max_i max_{t >= t_final/2} |e_i|`` (or ``None``)."""
        return max(result.metrics().ss_max_error) if result.success else None

    def slope(self) -> float | None:
        """Least-squares slope of ``log10 rms(q1 - q-bar1)`` against ``log10 sigma``, over the
        runs that finished (``None`` with fewer than two)."""
        diffs = {s: self.rms_diff(r) for s, r in self.proposed.items()}
        finished = {s: v for s, v in diffs.items() if v is not None}
        if len(finished) < 2:
            return None
        return float(np.polyfit(np.log10(list(finished)), np.log10(list(finished.values())), 1)[0])

    @property
    def runs(self) -> dict[str, SimulationResult]:
        """Every run by name: ``nominal``, ``ct``, ``chen``, ``proposed_sigma_<s>``,
        ``proposed_alpha_<root>``."""
        runs = {"nominal": self.nominal, "ct": self.ct, "chen": self.chen}
        runs.update({f"proposed_sigma_{s:g}": r for s, r in self.proposed.items()})
        runs.update({f"proposed_alpha_{a:g}": r for a, r in self.alpha.items()})
        return runs

    @property
    def failures(self) -> dict[str, SimulationResult]:
        """The runs that did not finish, by run name."""
        return {k: r for k, r in self.runs.items() if not r.success}

    @property
    def disturbed_runs(self) -> list[SimulationResult]:
        """Runs on the disturbed arm (any of them shows the disturbance, Fig. 3), ``ct`` first."""
        return [self.ct, self.chen, *self.proposed.values()]

    def ratio(self, result: SimulationResult) -> float | None:
        """Chen's steady-state error over ``result``'s (``None`` unless both finished)."""
        chen, proposed = self.steady_state(self.chen), self.steady_state(result)
        return None if chen is None or proposed is None else chen / proposed

    @staticmethod
    def paper_ratio() -> float:
        """The paper's Chen / proposed steady-state ratio (5e-4 / 2e-5 = 25)."""
        return PAPER_STEADY_STATE["chen"] / PAPER_STEADY_STATE["proposed"]

    @staticmethod
    def paper_slope() -> float:
        """The same slope from the paper's three numbers."""
        sig = np.log10(list(PAPER_RMS_DIFF))
        return float(np.polyfit(sig, np.log10(list(PAPER_RMS_DIFF.values())), 1)[0])

    def windows(self) -> dict[str, str]:
        """The windows of every number, as printed (intervals and numbers of samples)."""
        windows = self.nominal.metrics().windows
        return {
            "rms": windows["rms"],
            "steady_state": f"max over joints of |qd - q| over the {windows['ss_max']}",
        }

    def _display(self) -> Display:
        failed = ", ".join(self.failures) or "none"
        main = self.proposed[self.main_sigma]
        return f"Section V runs on {self.scenario.name}", [
            ("runs not finished", failed),
            (f"ss error proposed, sigma = {self.main_sigma:g} [rad]", self.steady_state(main)),
            ("ss error chen [rad]", self.steady_state(self.chen)),
            ("chen / proposed", f"{text(self.ratio(main))} (paper {self.paper_ratio():g})"),
            (
                "slope of rms(q1 - q-bar1) in sigma",
                f"{text(self.slope())} (paper {self.paper_slope():.3g})",
            ),
            ("runs", len(self.runs)),
            ("wall seconds", self.wall_seconds),
        ]

    def to_dict(self) -> dict[str, Any]:
        """Every number of the table, JSON-ready; a run that did not finish has ``None`` for its
        numbers and its status (``{"outcome", "t_failure", "message"}``) under ``"failed"``.

        For a URDF arm every ``paper`` entry is ``None`` (the paper's numbers are for its arm)
        and ``alpha_sensitivity`` is ``None`` when no ``alpha`` study was run."""
        chen = self.steady_state(self.chen)
        paper = self.paper_arm
        return {
            "scenario": self.scenario.name,
            "windows": self.windows(),
            "rms_diff_q1": [
                {
                    "sigma": s,
                    "proposed": self.rms_diff(r),
                    "paper": PAPER_RMS_DIFF.get(s) if paper else None,
                    "failed": _failure(r),
                }
                for s, r in self.proposed.items()
            ],
            "slope": {"proposed": self.slope(), "paper": self.paper_slope() if paper else None},
            "steady_state": {
                "chen": chen,
                "chen_failed": _failure(self.chen),
                "proposed": [
                    {
                        "sigma": s,
                        "value": self.steady_state(r),
                        "ratio": self.ratio(r),
                        "failed": _failure(r),
                    }
                    for s, r in self.proposed.items()
                ],
                "paper": {**PAPER_STEADY_STATE, "ratio": self.paper_ratio()} if paper else None,
            },
            "alpha_sensitivity": None
            if not (paper or self.alpha)
            else {
                "sigma": self.alpha_sigma,
                "runs": [
                    {
                        "root": root,
                        "rms_diff_q1": self.rms_diff(r),
                        "steady_state": self.steady_state(r),
                        "failed": _failure(r),
                    }
                    for root, r in self.alpha.items()
                ],
                "paper": PAPER_RMS_DIFF.get(self.alpha_sigma) if paper else None,
            },
            "runs": {
                name: r.to_dict(None if name == "nominal" else self.nominal)
                for name, r in self.runs.items()
            },
            "wall_seconds": self.wall_seconds,
        }

    def table(self) -> str:
        """The comparison with the paper as plain text (windows included)."""

        def row(label: str, *cells: float | None) -> str:
            text = ["-" if c is None else _three_digits(c) for c in cells]
            return f"  {label:<30}" + "".join(f"{c:<14}" for c in text).rstrip()

        def head(label: str, *columns: str) -> str:
            return f"{label:<32}" + "".join(f"{c:<14}" for c in columns).rstrip()

        chen = self.steady_state(self.chen)
        paper = PAPER_STEADY_STATE
        lines = [head("rms(q1 - q-bar1) [rad]", "proposed", "paper")]
        for s, r in self.proposed.items():
            lines.append(row(f"sigma = {s:g}", self.rms_diff(r), PAPER_RMS_DIFF.get(s)))
        lines.append(row("log-log slope vs sigma", self.slope(), self.paper_slope()))
        lines.append(head("steady-state error [rad]", "proposed", "Chen", "Chen/proposed"))
        for s, r in self.proposed.items():
            lines.append(row(f"sigma = {s:g}", self.steady_state(r), chen, self.ratio(r)))
        ratio = self.paper_ratio()
        lines.append(row("paper (sigma not stated)", paper["proposed"], paper["chen"], ratio))
        lines.append(f"Chen's observer: c = {self.scenario.observer('chen').to_table()['c']:g}")
        lines.append(
            head(
                f"alpha sensitivity, sigma = {self.alpha_sigma:g}", "rms(q1-qbar1)", "steady-state"
            )
        )
        for root, r in self.alpha.items():
            lines.append(
                row(f"all roots of p_alpha at {root:g}", self.rms_diff(r), self.steady_state(r))
            )
        lines += ["windows:"] + [f"  {k}: {v}" for k, v in self.windows().items()]
        if self.failures:
            lines += ["runs that did not finish (their numbers are shown as -):"]
            lines += [f"  {k}: {r.message}" for k, r in self.failures.items()]
        return "\n".join(lines)

    # ------------------------------------------------------------------ figures
    def plot(self) -> dict[str, Figure]:
        """The figures by file stem: Figs. 2-7 (:func:`imdob.simulation.figures.paper_figures`)
        for the paper's arm, one panel per joint (:func:`~imdob.simulation.figures.joint_figures`)
        for a URDF arm."""
        return figures.paper_figures(self) if self.paper_arm else figures.joint_figures(self)

    def omitted_figures(self) -> dict[str, str]:
        """The figures :meth:`plot` leaves out, with the reason (which run failed when).

        The per-joint figures of a URDF arm are always drawn (the nominal run finished; a run
        that did not is named in the legend), so none is left out there.
        """
        if not self.paper_arm:
            return {}
        needs = {
            "fig3_disturbance": self.disturbed_runs,
            "fig4_computed_torque": [self.ct],
            "fig5_proposed": [self.proposed[self.main_sigma]],
            "fig6_sigma": list(self.proposed.values()),
            "fig7_chen": [self.proposed[self.main_sigma], self.chen],
        }
        return {
            name: "; ".join(_describe(r) for r in runs)
            for name, runs in needs.items()
            if not any(r.success for r in runs)
        }

    def write_figures(self, directory: str | Path, *, dpi: int = 120) -> list[Path]:
        """Save :meth:`plot` as ``DIR/<name>.png``; return the paths."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, fig in self.plot().items():
            path = out / f"{name}.png"
            fig.savefig(path, dpi=dpi)
            paths.append(path)
        return paths


def _describe(run: SimulationResult) -> str:
    """``proposed (sigma = 0.001) diverged at t = 0.0312 s``."""
    name = run.controller + ("" if run.sigma is None else f" (sigma = {run.sigma:g})")
    return f"{name} {run.summary}"


def _failure(run: SimulationResult) -> dict[str, Any] | None:
    if run.success:
        return None
    return {"outcome": run.outcome, "t_failure": run.t_failure, "message": run.message}


def _three_digits(x: float) -> str:
    """Three significant digits: ``0.0123`` -> ``1.23e-02``, ``25.1`` -> ``25.1``."""
    return f"{x:.3g}" if x == 0 or 0.01 <= abs(x) < 1e4 else f"{x:.2e}"


def reproduce_paper(
    scenario: Scenario | None = None,
    *,
    sigmas: Sequence[float] | None = None,
    alpha_roots: Sequence[float] | None = None,
    alpha_sigma: float = 0.1,
    **options: Any,
) -> PaperReproduction:
    """Run every simulation of Section V (plus the ``alpha`` study) once.

    Parameters
    ----------
    scenario : Scenario, optional
        Default: the paper scenario.
    sigmas : sequence of float, optional
        ``sigma`` values of Fig. 6 (the scenario's ``sigma`` is used for Figs. 5 and 7 when
        it is among them); default :func:`default_study`.
    alpha_roots : sequence of float, optional
        Roots (each of multiplicity ``nu``) of ``p_alpha`` for the sensitivity study; default
        :func:`default_study`.
    alpha_sigma : float
        ``sigma`` of the sensitivity study.
    **options
        Passed to :func:`imdob.simulation.simulate.simulate` (``rtol``, ``atol``, ``method``,
        ``max_seconds``, ...).

    Returns
    -------
    PaperReproduction
        Every run with its status; a run that did not finish is kept, not raised.

    Raises
    ------
    SimulationError
        The nominal run did not finish (nothing can be compared without ``q-bar``).

    Examples
    --------
    >>> rep = reproduce_paper(sigmas=(0.1, 0.01), alpha_roots=(-1.0,))
    >>> sorted(rep.plot())[:2]
    ['fig2_nominal', 'fig3_disturbance']
    """
    scenario = load_scenario() if scenario is None else scenario
    default_sigmas, study_roots = default_study(scenario)
    sigmas = default_sigmas if sigmas is None else sigmas
    alpha_roots = study_roots if alpha_roots is None else alpha_roots
    start = time.perf_counter()
    nu = scenario.internal_model_observer().internal_model.nu
    # q-bar is the reference of every comparison: it must finish
    nominal = simulate(scenario, "nominal", **options).raise_for_status()
    ct = simulate(scenario, "ct", **options)
    proposed = {
        float(s): simulate(scenario, "proposed", sigma=s, **options) for s in sorted(sigmas)[::-1]
    }
    chen = simulate(scenario, "chen", **options)
    default_roots = all(p == -1 for p in scenario.internal_model_observer().poles)
    alpha = {}
    for root in alpha_roots:
        if root == -1.0 and default_roots and float(alpha_sigma) in proposed:
            alpha[float(root)] = proposed[float(alpha_sigma)]
        else:
            alpha[float(root)] = simulate(
                scenario, "proposed", sigma=alpha_sigma, alpha_poles=[root] * nu, **options
            )
    return PaperReproduction(
        scenario=scenario,
        nominal=nominal,
        ct=ct,
        proposed=proposed,
        chen=chen,
        alpha=alpha,
        alpha_sigma=float(alpha_sigma),
        wall_seconds=time.perf_counter() - start,
    )


__all__ = [
    "PAPER_ALPHA_ROOTS",
    "PAPER_RMS_DIFF",
    "PAPER_SIGMAS",
    "PAPER_STEADY_STATE",
    "PaperReproduction",
    "default_study",
    "reproduce_paper",
]
