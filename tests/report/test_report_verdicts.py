"""Report section 3 states the verdict of the coupled loop from its poles (issue 14, item 3).

The arm with ``m2 = 5`` has per-joint inertia ratios below the per-joint limits, yet its coupled
linear loop has a pole near +23.9 1/s: the section must say UNSTABLE and that the actual arm is
outside the admissible scale, and the pole is checked here against numpy's eigenvalues of the
closed-loop matrix python-control assembles from the named blocks (a second route).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imdob.loop.blocks import closed_loop_system
from imdob.loop.linear import LinearLoop
from imdob.report.document import Paragraph, Table
from imdob.report.sections.frequency import frequency_section
from imdob.scenario.model import load_scenario


def _verdict_text(blocks) -> str:
    return next(b.text for b in blocks if isinstance(b, Paragraph) and "**Verdict**" in b.text)


def test_paper_verdict_is_stable_with_nyquist_agreeing():
    scenario = load_scenario()
    out = frequency_section(scenario, {})
    text = _verdict_text(out.blocks)
    assert text.count("is stable") == len(scenario.observers) and "Nyquist agrees" in text
    assert "the actual arm (s = 1) is inside" in text
    table = next(b for b in out.blocks if isinstance(b, Table) and "verdict (poles)" in b.header)
    assert all(row[-2] == "stable" and row[-1] == "Nyquist agrees" for row in table.rows)


def test_heavy_link_2_is_unstable_although_each_joint_ratio_is_below_its_limit(tmp_path: Path):
    path = tmp_path / "heavy.toml"
    path.write_text("[plant.actual]\nm2 = 5.0\n", encoding="utf-8")
    scenario = load_scenario(path)
    context: dict = {}
    out = frequency_section(scenario, context)
    text = _verdict_text(out.blocks)
    assert "With proposed (internal model): the coupled linear loop is **UNSTABLE**" in text
    assert "the actual arm (s = 1) is **OUTSIDE**" in text
    analysis = context["loop"]
    assert all(j.ratio < j.limit.limit for j in analysis.inertia)  # the per-joint trap
    # second route: eigenvalues of python-control's interconnection at q*
    loop = LinearLoop.from_scenario(scenario)
    A = np.asarray(closed_loop_system(loop, "proposed").A)
    largest = float(np.max(np.linalg.eigvals(A).real))
    assert largest > 20.0
    assert abs(analysis.poles["proposed"].max_real - largest) < 1e-6 * largest
