"""JSON for the library's records: numpy arrays and scalars, paths and tuples as JSON values
(a light module: the CLI's ``--help`` imports it without the numeric stack's heavy parts).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def jsonable(obj: Any) -> Any:
    """``json.dumps``'s ``default``: numpy arrays and scalars, paths and tuples as JSON values."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")
