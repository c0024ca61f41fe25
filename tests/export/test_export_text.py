"""imdob.export.text: the text of ``imdob export`` is the exported controller's."""

from __future__ import annotations

import dataclasses

from imdob.export.design import export_controller
from imdob.export.text import controller_text
from imdob.scenario.model import load_scenario


def test_controller_text_quotes_the_export():
    export = export_controller(load_scenario(), "dob")
    planted = dataclasses.replace(
        export,
        joint_names=("shoulder", "elbow"),
        delay=1,
        notes=("first note", "second note"),
    )
    lines = controller_text(planted).splitlines()
    method = export.parameters["method"]
    assert lines == [
        f"exported observer 'dob': 2 joints (shoulder, elbow), C(s) of order {export.nu} per "
        f"joint, {method} at Ts = {export.sample_period:g} s, delay 1",
        "note: first note",
        "note: second note",
    ]
