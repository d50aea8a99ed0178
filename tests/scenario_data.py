"""Scenario data the tests share."""

from __future__ import annotations

from typing import Any

import robust_impedance as ri


def paper_gains_unexpected(name: str = "paper_elastic") -> dict[str, Any]:
    """A shipped paper scenario without its ``expected_loop_rate_failure``: its paper gains
    fail the 1 ms loop at the start and warn, as in a user's scenario that does not expect it.
    """
    data = ri.load_scenario(name).data
    controller = {k: v for k, v in data["controller"].items() if k != "expected_loop_rate_failure"}
    return {**data, "controller": controller}
