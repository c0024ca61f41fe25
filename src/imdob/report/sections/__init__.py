"""The sections of the design report, one module per section.

A builder takes the scenario and a shared ``context`` (where earlier stages leave result
objects that later ones reuse, e.g. the loop analysis for the robustness and time-domain
sections) and returns a :class:`~imdob.report.sections.common.SectionOutput`: document blocks
built from the typed result objects, the JSON data (the results' ``to_dict()``) and named
figures (the results' ``plot()``).
"""

from __future__ import annotations

from imdob.report.sections.choices import choices_section
from imdob.report.sections.common import SectionBuilder, SectionOutput
from imdob.report.sections.digital import digital_section
from imdob.report.sections.frequency import frequency_section
from imdob.report.sections.internal_model import internal_model_section
from imdob.report.sections.observers import observers_section
from imdob.report.sections.physics import with_engine_runs
from imdob.report.sections.robustness import robustness_section
from imdob.report.sections.scenario import scenario_section
from imdob.report.sections.time_domain import time_section

#: ``(results.json key, heading, builder)`` in report order.
SECTIONS: tuple[tuple[str, str, SectionBuilder], ...] = (
    ("scenario", "1. Scenario", scenario_section),
    ("internal_model", "2. Internal model", internal_model_section),
    ("frequency_domain", "3. Frequency domain", frequency_section),
    ("robustness", "4. Robustness", robustness_section),
    ("time_domain", "5. Time domain", with_engine_runs(time_section)),
    ("digital", "6. Digital implementation", digital_section),
    ("observers", "7. Observers compared", observers_section),
    ("choices", "8. Choices and ambiguities", choices_section),
)

__all__ = ["SECTIONS", "SectionBuilder", "SectionOutput"]
