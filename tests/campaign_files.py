"""Campaign files and runs shared by the campaign tests and the cross-cutting ones
(``from campaign_files import SMALL, write_campaign``; tests/ is on the path, pyproject's
``[tool.pytest.ini_options] pythonpath``)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from imdob.campaign import runner
from imdob.campaign.store import append_rows, inspect_folder, start_folder

#: A 1 s horizon keeps a case at about 0.03 s.
SHORT = "[simulation]\nt_final = 1.0\nsamples = 1001\n"
#: 2 x 2 grid x 3 draws of the link parameters and a payload.
SMALL = """
name = "small"
scenario = "short.toml"
seed = 11
samples = 3
outputs = ["simulation", "a_psi", "sample_period"]

[grid]
sigma = [0.1, 0.03]
mu = [20, 50]

[random]
"plant.actual.m?" = { distribution = "uniform", low = 0.9, high = 1.1, relative = true }
"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }
"""


def write_campaign(
    folder: Path, text: str = SMALL, name: str = "campaign.toml", scenario: str = SHORT
) -> Path:
    """``folder/name`` with ``text`` and ``short.toml`` (``scenario``) beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "short.toml").write_text(scenario, encoding="utf-8")
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def without_timings(text: str) -> list[list[str]]:
    """The rows of a results file's text, wall-time columns removed (they differ between
    runs)."""
    rows = list(csv.reader(io.StringIO(text)))
    keep = [i for i, name in enumerate(rows[0]) if not name.endswith(runner.TIMING_SUFFIX)]
    return [[row[i] for i in keep] for row in rows]


def run_in_process(campaign, out: Path) -> Path:
    """All cases of ``campaign`` run here, rows written as a campaign writes them."""
    cols = runner.columns(campaign)
    state = inspect_folder(out, campaign.fingerprint, cols, resume=False)
    results = start_folder(
        state,
        {"fingerprint": campaign.fingerprint, "columns": [[c.name, c.kind] for c in cols]},
        cols,
    )
    append_rows(results, cols, runner.run_batch(campaign, range(campaign.cases)))
    return results
