"""Shared report builds, and how the suite is split over ``pytest -n`` workers.

``--dist loadgroup`` (``addopts`` in pyproject.toml) sends the tests of one group to one
worker. Every test gets its module as its group (as ``--dist loadfile``: a module's fixtures
are built once), except the modules that name a group of their own
(``pytestmark = pytest.mark.xdist_group(...)``): those share a session fixture below, built
once for all of them.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from imdob.report.build import ReportResult

# One BLAS thread per test process, set before numpy is first imported: the suite runs a
# process per core (pytest -n auto), and OpenBLAS's own threads then fight over the same cores
# (a batched expm in three such processes on 2 cores: 4.9x slower than with one thread each,
# analysis/benchmark.py section report; the matrices here are small, threads gain nothing).
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
assert "numpy" not in sys.modules, "numpy was imported before tests/conftest.py set its threads"

#: The group of the modules that read :func:`paper_report_build` or :func:`robot_report_build`
#: (a test's groups are joined into one name: one group for all of them).
REPORT_BUILDS = "report_builds"

#: A 1 kg payload on the Panda's flange (``[[plant.actual.payload]]``).
PANDA_PAYLOAD = "[[plant.actual.payload]]\nmass = 1.0\ncom = [0.0, 0.0, 0.05]\n"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A test without an ``xdist_group`` mark is grouped with its module (or doctest file)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.as_posix()))


@pytest.fixture(scope="session")
def paper_report_build(tmp_path_factory: pytest.TempPathFactory) -> ReportResult:
    """The paper scenario's report (about 30 s), with its figures."""
    from imdob.report.build import build_report
    from imdob.scenario.model import load_scenario

    return build_report(load_scenario(None), tmp_path_factory.mktemp("paper") / "report")


@pytest.fixture(scope="session")
def robot_report_build(tmp_path_factory: pytest.TempPathFactory) -> ReportResult:
    """The report of a 1 s Panda scenario whose actual arm carries 1 kg on the flange (about
    40 s; section 4's sampled search takes 15)."""
    from robot_scenarios import robot_scenario_file

    from imdob.report.build import build_report
    from imdob.scenario.model import load_scenario

    pytest.importorskip("pinocchio")
    folder = tmp_path_factory.mktemp("panda")
    scenario = robot_scenario_file(
        folder,
        "panda",
        edit=lambda text: text.replace(
            "\n# Reference per joint", PANDA_PAYLOAD + "\n# Reference per joint", 1
        ),
    )
    return build_report(load_scenario(scenario), folder / "out")
