"""An exported controller in words: the text ``imdob export`` prints."""

from __future__ import annotations

from imdob.export.design import ExportedController

__all__ = ["controller_text"]


def controller_text(export: ExportedController) -> str:
    """What ``imdob export`` prints about the controller it wrote: the observer, the arm's
    joints, the order of ``C(s)``, the discretization, rate and delay, and the notes (a loop
    unstable at the rate among them).

    Parameters
    ----------
    export : ExportedController
        The result of :func:`imdob.export.design.export_controller`.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    return "\n".join(
        [
            f"exported observer {export.observer!r}: {export.n} joints "
            f"({', '.join(export.joint_names)}), C(s) of order {export.nu} per joint, "
            f"{export.parameters['method']} at Ts = {export.sample_period:g} s, "
            f"delay {export.delay}",
            *(f"note: {note}" for note in export.notes),
        ]
    )
