"""The flight recorder (docs/architecture.md, "The run file"): a run's record appended to its
file as it goes, so a killed run keeps what it had.
"""

from __future__ import annotations

import json
import os
import struct
import time
from pathlib import Path

import numpy as np

from robust_impedance._files import JOURNAL_MAGIC, lock_file
from robust_impedance.errors import OutputError, RunFileError
from robust_impedance.loop.run_info import RunInfo
from robust_impedance.loop.series import FORMAT_VERSION

#: The longest run time between two journal writes [s] (what a killed process can lose).
JOURNAL_EVERY = 0.1


#: The longest wall time between two syncs of the journal to the disk [s] (what a power cut can lose).
JOURNAL_SYNC = 1.0


class Journal:
    """The flight recorder of a run (docs/architecture.md, "The run file"): the recorder's
    table appended as it fills, into the file the clean run file will replace.

    The file is ``JOURNAL_MAGIC``, an 8-byte little-endian header length, a JSON header (the
    run-file format, the run's info at its start, the table's columns: series name and width,
    in order), then the table's rows, float64 little-endian, appended by :meth:`write`. An
    append-only file survives a kill at any instant: the rows before the last write are whole,
    and a reader drops a cut last row (:meth:`Run.load`). The writes go to the operating
    system (a killed process loses nothing written), and are synced to the disk at most
    :data:`JOURNAL_SYNC` seconds of wall time apart (a power cut loses at most that). The
    loop writes every :data:`JOURNAL_EVERY` seconds of run time, a batch of rows: no I/O on
    the other ticks. The file is created with the user's umask and holds an advisory lock while
    it is written.

    Raises:
        RunFileError: the file cannot be created or written (the message names it).
    """

    def __init__(self, path: str | os.PathLike, info: RunInfo, columns: list[tuple[str, int]]):
        self.path = Path(path)
        self._width = sum(w for _, w in columns)
        header = json.dumps(
            {"format": FORMAT_VERSION, "info": info.to_dict(), "columns": [list(c) for c in columns]}
        ).encode()
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as exc:
            raise RunFileError(f"cannot write the run's journal {self.path}: {exc}") from exc
        lock_file(self._fd)
        self._written = 0
        self._synced = time.monotonic()
        self._write(JOURNAL_MAGIC + struct.pack("<Q", len(header)) + header)

    def _write(self, data: bytes | memoryview) -> None:
        view = memoryview(data).cast("B")
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
        except OSError as exc:
            raise OutputError(f"cannot write the run's journal {self.path}: {exc}") from exc

    def write(self, table: np.ndarray, count: int) -> None:
        """Append the table's rows from the last write up to ``count`` (and sync when the last
        sync is :data:`JOURNAL_SYNC` old).
        """
        if count > self._written:
            rows = np.ascontiguousarray(table[self._written : count], dtype="<f8")
            self._write(rows.data)
            self._written = count
        now = time.monotonic()
        if now - self._synced >= JOURNAL_SYNC:
            self._sync()
            self._synced = now

    def _sync(self) -> None:
        try:
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"cannot sync the run's journal {self.path}: {exc}") from exc

    def close(self) -> None:
        """Sync and close (the file stays: the clean run file is written over it)."""
        if self._fd < 0:
            return
        try:
            self._sync()
        finally:
            os.close(self._fd)
            self._fd = -1


def _is_journal(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(len(JOURNAL_MAGIC)) == JOURNAL_MAGIC
    except OSError:
        return False
