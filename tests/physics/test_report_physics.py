"""Report section 5's runs on the actual arm's engine and the friction metric (issue 20)."""

from __future__ import annotations

import numpy as np

from imdob.digital.physics import friction_study
from imdob.plant.friction import ActuatorLag, JointFriction
from imdob.report.document import Image, Table
from imdob.report.sections.common import SectionOutput
from imdob.report.sections.physics import FIGURE, engine_blocks, has_physics, with_engine_runs
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario

ROUGH = (
    load_scenario()
    .replace(friction=JointFriction((0.3, 0.1), (0.5, 0.2), smoothing_velocity=0.01))
    .replace_observer("proposed", sigma=0.3)
)


def test_friction_error_is_the_rms_of_the_difference_the_friction_makes():
    study = friction_study(ROUGH, DigitalSettings(), ("ct", "proposed"), t_final=0.5)
    ct, proposed = study.share("ct"), study.share("proposed")
    # recomputed here from the two runs' errors
    for share in (ct, proposed):
        gap = share.run.e - share.frictionless.e
        assert np.allclose(share.friction_error, np.sqrt(np.mean(gap**2, axis=1)), rtol=1e-15)
    removed = proposed.removed(ct)
    assert np.allclose(removed, 1 - proposed.friction_error / ct.friction_error, rtol=1e-15)
    assert np.all(removed > 0.5)  # the observer rejects most of it (86 %, 84 % over 1 s)
    assert np.all(ct.removed(ct) == 0.0)
    data = study.to_dict()
    assert data["reference"] == "ct" and "rms over the horizon of e - e0" in data["metric"]
    assert [c["controller"] for c in data["controllers"]] == ["ct", "proposed"]
    # the frictionless runs are the same scenario without friction only
    assert proposed.frictionless.settings == proposed.run.settings


def test_the_section_part_has_the_metric_table_and_figure(tmp_path):
    study = friction_study(ROUGH, DigitalSettings(), ("ct", "proposed"), t_final=0.5)
    blocks, figures = engine_blocks(study)
    table = next(b for b in blocks if isinstance(b, Table))
    assert table.header[-2:] == ("friction error per joint [rad]", "removed per joint")
    assert [row[0] for row in table.rows] == ["ct", "proposed"]
    assert table.rows[0][-1] == "0.0 %, 0.0 %"
    assert any(isinstance(b, Image) for b in blocks) and list(figures) == [FIGURE]
    figures[FIGURE].savefig(tmp_path / "friction.png")


def test_scenarios_without_physics_keep_their_section():
    calls = []

    def build(scenario, context):
        calls.append(scenario.name)
        return SectionOutput((), {"x": 1}, {})

    paper = load_scenario()
    assert not has_physics(paper)
    assert with_engine_runs(build)(paper, {}) == SectionOutput((), {"x": 1}, {})
    assert calls == ["paper"]
    assert has_physics(paper.replace(actuator=ActuatorLag((0.001, 0.001))))
