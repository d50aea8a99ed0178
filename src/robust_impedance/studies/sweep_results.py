"""A sweep's results file (``DIR/results.csv``): one row per finished sample, appended and
flushed as it finishes, each row checksummed so a resume keeps only whole ones.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from robust_impedance._files import write_atomically
from robust_impedance.studies.sweep_options import SweepError

#: The columns of results.csv before the parameters.
_HEAD = ("id", "kind", "controller", "status", "reason", "seed")


_TAIL = ("e_peak", "force_error", "tau_tv", "ticks", "t_end", "wall_time", "attempts")


#: The last column of results.csv: a CRC-32 of the row's other fields as written, so that a
#: row cut by a kill or a full disk is recognised and run again, never read as a result.
CHECK_COLUMN = "check"


def row_check(row: Mapping[str, Any], columns: Sequence[str]) -> str:
    """The check of a row: CRC-32 (8 hex digits) of its fields as the CSV writes them."""
    text = "\x1f".join("" if row.get(c) is None else str(row.get(c)) for c in columns if c != CHECK_COLUMN)
    return f"{zlib.crc32(text.encode()):08x}"


def _verified(row: Mapping[str, Any], columns: Sequence[str]) -> bool:
    """Whether a row read back is whole: its check matches (rows of a file without the
    column, from an earlier version, are taken as they are).
    """
    if CHECK_COLUMN not in columns:
        return True
    return row.get(CHECK_COLUMN) == row_check(row, columns)


class Results:
    """``DIR/results.csv`` and ``DIR/sweep.json``: appended row by row, resumable.

    Args:
        folder: The sweep's folder (created).
        fingerprint: The sweep's fingerprint (a folder holding another sweep is refused).
        columns: The CSV's columns.
        meta: What ``sweep.json`` records beside the fingerprint.
    """

    def __init__(self, folder: Path, fingerprint: str, columns: Sequence[str], meta: Mapping[str, Any]):
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepError(f"cannot create the sweep folder {self.folder}: {exc}") from None
        self.path = self.folder / "results.csv"
        info = self.folder / "sweep.json"
        if info.is_file():
            try:
                old = json.loads(info.read_text())
            except (OSError, ValueError) as exc:
                raise SweepError(f"{info} is damaged ({exc}): remove it or use another --out") from None
            if old.get("fingerprint") != fingerprint:
                raise SweepError(
                    f"{self.folder} holds another sweep (fingerprint {old.get('fingerprint', '?')[:12]}, this one "
                    f"{fingerprint[:12]}): resume it with its own scenario and options, or use another --out"
                )
        else:
            text = json.dumps({"fingerprint": fingerprint, **meta}, indent=1, default=str)
            write_atomically(info, lambda fh: fh.write(text.encode()))
        self.columns = [*columns, CHECK_COLUMN]
        self.done: dict[int, dict[str, Any]] = {}
        if self.path.is_file():
            dropped = 0
            with self.path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                header = list(reader.fieldnames or [])
                for r in reader:
                    try:
                        key = int(r["id"])
                    except (KeyError, ValueError, TypeError):
                        dropped += 1
                        continue  # a row cut short by a kill: it is run again
                    if not _verified(r, header):
                        dropped += 1  # cut by a full disk, or edited: run again
                        continue
                    self.done[key] = r
            self._repair(force=dropped > 0 or header != self.columns)
        else:
            with self.path.open("w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    def _repair(self, force: bool = False) -> None:
        """Rewrite the file from its whole, verified rows (a kill can leave half a line, a
        full disk a cut one), each with its check.
        """
        text = self.path.read_text()
        if text.endswith("\n") and not force:
            return
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, self.columns, extrasaction="ignore")
        w.writeheader()
        for r in self.done.values():
            w.writerow({**r, CHECK_COLUMN: row_check(r, self.columns)})
        write_atomically(self.path, lambda fh: fh.write(buf.getvalue().encode()))

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row and flush it to disk.

        Raises:
            SweepError: the row cannot be written (a full disk, a folder gone): the sweep stops,
                with the rows written so far kept for the same command to resume.
        """
        row = {**row, CHECK_COLUMN: row_check(row, self.columns)}
        try:
            with self.path.open("a", newline="") as fh:
                csv.DictWriter(fh, self.columns, extrasaction="ignore").writerow(row)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise SweepError(
                f"cannot write sample {row['id']}'s row to {self.path} ({exc}): the sweep stops; the "
                f"{len(self.done)} rows written are kept, and the same command resumes once it can write"
            ) from None
        self.done[int(row["id"])] = dict(row)


def read_results(folder: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of a sweep's ``results.csv``, sorted by sample id, numbers as floats."""
    path = Path(folder) / "results.csv"
    if not path.is_file():
        raise SweepError(f"no sweep results in {folder} (results.csv not found)")
    rows = []
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        header = list(reader.fieldnames or [])
        for r in reader:
            if not _verified(r, header):
                continue  # a cut row is no result (the next resume runs it again)
            out: dict[str, Any] = {}
            for k, v in r.items():
                if k == CHECK_COLUMN:
                    continue
                if k in ("kind", "controller", "status", "reason"):
                    out[k] = v
                else:
                    try:
                        out[k] = float(v) if v != "" else math.nan
                    except ValueError:
                        out[k] = v
            out["id"] = int(out["id"])
            rows.append(out)
    return sorted(rows, key=lambda r: r["id"])
