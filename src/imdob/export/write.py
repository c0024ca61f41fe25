"""Writing an export to a folder: ``controller.json``, ``controller.yaml``, the C files.

Every text is formed in memory before the first file is written, and each file is replaced
atomically (:func:`imdob._io.write_text_atomic`): a failure leaves no half-written file.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from imdob._io import write_text_atomic
from imdob._registry import Registry
from imdob.export.c_code import c_sources
from imdob.export.yaml_io import to_yaml

if TYPE_CHECKING:  # pragma: no cover
    from imdob.export.design import ExportedController

#: The formats of ``imdob export --format``.
FORMATS: Registry[str] = Registry(
    "--format",
    {"json": "controller.json", "yaml": "controller.yaml", "c": "imdob_controller.h/.c"},
    {
        "json": "controller.json: parameters, signals, units, equations, initial state",
        "yaml": "controller.yaml: the parameters in a ros2_control layout",
        "c": "imdob_controller.h and imdob_controller.c: C99, no allocation",
    },
)


def export_texts(export: ExportedController, formats: Sequence[str]) -> dict[str, str]:
    """``{file name: text}`` of the requested formats (each checked, in the order given).

    Parameters
    ----------
    export : ExportedController
    formats : sequence of str
        Names of :data:`FORMATS`.

    Returns
    -------
    dict
    """
    texts: dict[str, str] = {}
    for name in formats:
        FORMATS.check(name)
        if name == "json":
            texts["controller.json"] = json.dumps(export.to_dict(), indent=1, allow_nan=False)
        elif name == "yaml":
            texts["controller.yaml"] = to_yaml(export)
        else:
            texts |= c_sources(export)
    return texts


def write_texts(texts: dict[str, str], out: str | Path) -> list[Path]:
    """Write :func:`export_texts` into the folder ``out`` (created if absent), each file
    atomically.

    Parameters
    ----------
    texts : dict
        ``{file name: text}``.
    out : str or Path

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    return [write_text_atomic(folder / name, text) for name, text in texts.items()]


def write_export(export: ExportedController, formats: Sequence[str], out: str | Path) -> list[Path]:
    """Write the requested formats of ``export`` into the folder ``out``.

    Parameters
    ----------
    export : ExportedController
    formats : sequence of str
        Names of :data:`FORMATS`.
    out : str or Path

    Returns
    -------
    list of Path
        The files written.
    """
    return write_texts(export_texts(export, formats), out)
