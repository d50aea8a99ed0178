"""What the local sweep cluster sets on its Dask workers (imported only where Dask is)."""

from __future__ import annotations

import signal
import threading
from typing import Any

from distributed import WorkerPlugin


class IgnoreCtrlC(WorkerPlugin):
    """The local cluster's worker processes ignore SIGINT.

    Ctrl-C in a terminal reaches the whole process group. The sweep's own process stops the
    sweep (the samples done are kept) and closes the cluster; a worker that took the signal
    too printed Dask's traceback. As a plugin it is set on every worker, one started again
    after a loss included.
    """

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():  # where a handler can be set
            signal.signal(signal.SIGINT, signal.SIG_IGN)
