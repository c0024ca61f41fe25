"""A URDF arm with a payload range: the UR5 template, 0-2 kg at the flange, checked.

Builds the scenario ``imdob scenario --robot ur5`` prints (through the API), adds a 1 kg
payload on the flange whose mass may be anywhere in [0, 2] kg, and checks condition (15) on
sampled configurations times payload masses (a sampled check with a 10 s search budget: its
verdict says certified, proved impossible or inconclusive; the figure shows the Hurwitz margin
shrinking with the payload), the coupled linearised loop at the reference's start, and a 2 s
simulation of the proposed controller. Needs the ``robots`` extra
(``pip install "imdob[robots]"``); the figures go to ``--out`` (default: a temporary folder).

    python examples/urdf_arm.py --out figures
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import imdob
from imdob.scenario.robot import robot_template_text

PAYLOAD = """
[[plant.actual.payload]]
mass = 1.0
com = [0.0, 0.0, 0.05]
inertia = [1e-3, 0.0, 0.0, 1e-3, 0.0, 1e-3]
mass_range = [0.0, 2.0]
"""


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "ur5_payload.toml"
    path.write_text(robot_template_text("ur5") + PAYLOAD, encoding="utf-8")
    scenario = imdob.load_scenario(path)
    robust = imdob.robust_analysis(scenario, samples=24, dense=256, scale=False, time_limit=10)
    loop = imdob.loop_analysis(scenario)
    run = imdob.simulate(scenario.replace(t_final=2.0, samples=2001), "proposed")
    print(robust, loop, run, sep="\n\n")
    robust.plot().savefig(out / "condition_15.png", dpi=100)
    run.plot("error").savefig(out / "tracking_error.png", dpi=100)
    for name, figure in loop.plot().items():  # Bode, Nyquist, singular values, ...
        figure.savefig(out / f"{name}.png", dpi=100)
    print(f"\nthe scenario and the figures are in {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="folder of the figures (default: temporary)")
    args = parser.parse_args()
    main(args.out or Path(tempfile.mkdtemp(prefix="imdob-ur5-")))
