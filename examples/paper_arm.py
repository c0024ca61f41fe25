"""The paper's arm end to end: exact poles, the coupled loop, a simulation, a digital rate.

Certifies the poles of ``1/(1 - Q_chi)`` at the disturbance frequencies (exact arithmetic),
analyses the coupled linearised loop (verdict from its poles, admissible inertia scale,
margins), simulates the proposed controller on the nonlinear arm, then asks whether the
paper's sigma = 0.001 can run at 1 kHz (it cannot) and runs the sampled-data loop at a sigma
that can. Each result prints as a few lines (its verdict first); the figures go to ``--out``
(default: a new temporary folder).

    python examples/paper_arm.py --out figures
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import imdob
from imdob.digital.analysis import digital_analysis
from imdob.digital.simulate import simulate_digital
from imdob.scenario.digital import DigitalSettings


def main(out: Path | None = None) -> None:
    out = Path(tempfile.mkdtemp(prefix="imdob-paper-")) if out is None else out
    scenario = imdob.load_scenario()  # the paper's Section V scenario
    certificate = imdob.certify_poles(
        scenario.observer("proposed").internal_model.disturbance.frequencies
    )
    loop = imdob.loop_analysis(scenario)
    run = imdob.simulate(scenario, "proposed")
    rate = DigitalSettings(sample_period=1e-3)  # 1 kHz, zero-order hold
    digital = digital_analysis(scenario, rate, curves=False)
    sigma = 1.5 * digital.sigma_min.value  # the smallest stable sigma at 1 kHz, with a margin
    sampled = simulate_digital(scenario, rate, "proposed", sigma=sigma)
    for result in (certificate, loop, run, digital, sampled):
        print(result, end="\n\n")
    figures = {
        "poles": certificate.plot(),
        "tracking_error": run.plot("error"),
        f"digital_error_sigma_{sigma:.3g}": sampled.plot("error"),
        **loop.plot(),
    }
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png" for name in figures]
    for path, figure in zip(paths, figures.values(), strict=True):
        figure.savefig(path, dpi=100)
    print(f"{len(paths)} figures in {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="folder of the figures (default: temporary)")
    main(parser.parse_args().out)
