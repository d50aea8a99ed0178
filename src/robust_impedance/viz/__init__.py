"""Looking at runs: matplotlib figures (:mod:`.figures`) and meshcat replays (:mod:`.meshcat`).

Both are optional extras (``pip install 'robust_impedance[viz]'``), imported only when used.
From Python: ``ri.viz.figures(run, folder)`` writes a run's figures, ``ri.viz.replay(run,
path)`` its self-contained HTML replay (what ``robust-impedance run`` writes beside a run).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from robust_impedance.loop.record import Run
from robust_impedance.viz.figures import plot_run
from robust_impedance.viz.meshcat import export_html


def figures(run: Run, folder: str | os.PathLike, prefix: str = "") -> list[Path]:
    """Write ``run``'s figures into ``folder`` (PNG: the task coordinates against their
    references, the task error, the contact force, s, the joint torques; a contact task's
    phases): the paths written.

    Raises:
        MissingExtraError: matplotlib is not installed (the ``[viz]`` extra).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    return plot_run(run, out, prefix)


def replay(run: Run, path: str | os.PathLike, others: Sequence[Run] = ()) -> Path:
    """Write ``run``'s replay as one self-contained HTML file at ``path`` (meshcat; no server
    or network needed to open it), ``others`` shown translucent beside it: the path written.

    Raises:
        MissingExtraError: meshcat is not installed (the ``[viz]`` extra).
    """
    return export_html(run, path, others)


__all__ = ["figures", "replay"]
