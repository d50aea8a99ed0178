"""Files the library writes: atomically, under names reserved atomically, with no temporary
left behind by a writer that died.

Every file is written through :func:`write_atomically`: a temporary file of its own beside the
target (``.NAME.XXXXXXXX.tmp``), locked while it is written, flushed, then renamed over the
target; a reader never sees a partial file and two writers never share a temporary. A writer
killed with SIGKILL leaves its temporary behind, unlocked: the next write into the folder
removes it (:func:`remove_stale_temporaries`).

:func:`reserve_free_name` gives ``STEM``, else ``STEM_2``, ``STEM_3``... by creating the file
exclusively (``O_EXCL``), so two processes never pick the same name.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from robust_impedance.errors import OutputError, RunFileError

try:  # POSIX: a writer holds a lock on its temporary; a dead writer's lock is gone
    import fcntl
except ImportError:  # pragma: no cover - Windows: the age alone says a temporary is stale
    fcntl = None  # type: ignore[assignment]

#: The temporaries of :func:`write_atomically`: ``.NAME.`` + mkstemp's 8 characters + ``.tmp``.
_TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
#: A temporary younger than this [s] is never removed (its writer may not have locked it yet).
STALE_AFTER = 5.0


def _try_lock(fd: int) -> bool:
    if fcntl is None:  # pragma: no cover
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def lock_file(fd: int) -> bool:
    """Take an advisory exclusive lock on an open file, without waiting (held until the file
    is closed: while it is, the file's writer is alive); False when another holds it.
    """
    return _try_lock(fd)


#: Reservations of this process: path -> the open, locked descriptor that says it is alive.
_HELD: dict[str, int] = {}


def _stale_reservation(path: Path) -> bool:
    """Whether ``path`` is a reservation whose process is gone: empty, older than
    :data:`STALE_AFTER`, and unlocked.
    """
    try:
        st = path.stat()
        if st.st_size != 0 or time.time() - st.st_mtime < STALE_AFTER:
            return False
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        return _try_lock(fd)
    finally:
        os.close(fd)


def remove_stale_temporaries(folder: Path) -> list[Path]:
    """Remove the temporaries of :func:`write_atomically` in ``folder`` whose writer is gone
    (unlocked, and older than :data:`STALE_AFTER`); returns those removed. Files of other
    names are never touched.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    now = time.time()
    for entry in entries:
        if not _TEMPORARY.match(entry.name):
            continue
        try:
            if not entry.is_file(follow_symlinks=False) or now - entry.stat().st_mtime < STALE_AFTER:
                continue
            fd = os.open(entry.path, os.O_RDONLY)
        except OSError:
            continue
        try:
            if _try_lock(fd):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed


def write_atomically(path: Path, write: Callable[[IO[bytes]], Any]) -> None:
    """Call ``write(fh)`` on a temporary file of its own beside ``path``, flush it to disk,
    and rename it over ``path`` (so a reader never sees a partial file and two writers never
    share a temporary file). Stale temporaries of dead writers in the folder are removed first.

    Raises:
        RunFileError: the folder is not writable, or ``path`` is a folder (the message names it).
    """
    path = Path(path)
    if path.is_dir():
        raise RunFileError(f"cannot write {path}: it is a folder")
    try:
        mode: int | None = path.stat().st_mode
    except OSError:
        mode = None
    device = mode is not None and (stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISSOCK(mode))
    if (
        str(path) in ("/dev/stdout", "/dev/stderr")
        or (mode is not None and stat.S_ISFIFO(mode))
        or (device and stat.S_ISCHR(mode or 0) and _is_terminal(path))
    ):
        _write_directly(path, write)  # a pipe, the terminal, the standard streams: no temporary, no rename
        return
    if device:
        raise RunFileError(f"cannot write {path}: it is a device, not a file (a rename would replace the device node)")
    remove_stale_temporaries(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise RunFileError(f"cannot write {path}: {exc}") from exc
    try:
        _try_lock(fd)  # held until the file is closed: the temporary is alive
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would ignore the user's umask
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
            os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, RunFileError):
            raise
        raise OutputError(f"cannot write {path}: {exc}") from exc
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _is_terminal(path: Path) -> bool:
    """Whether the character device ``path`` is a terminal."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        return os.isatty(fd)
    finally:
        os.close(fd)


def _write_directly(path: Path, write: Callable[[IO[bytes]], Any]) -> None:
    try:
        with open(path, "wb") as fh:
            write(fh)
            fh.flush()
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc}") from exc


#: The first bytes of a run's journal (the flight recorder: ``loop/record.Journal``).
JOURNAL_MAGIC = b"RI-JOURNAL-1\n"


def drop_journal(path: Path) -> None:
    """Remove ``path`` if it is still a run's journal (its run was saved under another name)."""
    with contextlib.suppress(OSError):
        with open(path, "rb") as fh:
            if fh.read(len(JOURNAL_MAGIC)) != JOURNAL_MAGIC:
                return
        path.unlink()


def write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through :func:`write_atomically`; returns the path."""
    write_atomically(path, lambda fh: fh.write(data))
    return path


def reserve_free_name(folder: Path, stem: str, suffix: str) -> tuple[str, Path]:
    """Reserve ``folder/STEM{suffix}``, else ``STEM_2``, ``STEM_3``...: the first free name,
    created empty and exclusively (two processes never get the same one) and locked while this
    process lives; an empty reservation whose process is gone (unlocked, older than
    :data:`STALE_AFTER`) is taken again. Returns the stem and the path; the caller writes the
    file over it (:func:`write_atomically`, or a run's :class:`~robust_impedance.loop.record.Journal`)
    and then releases it (:func:`release`: removed if still empty).

    Raises:
        RunFileError: the folder is not writable.
    """
    k = 1
    while True:
        name = stem if k == 1 else f"{stem}_{k}"
        path = folder / f"{name}{suffix}"
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            if _stale_reservation(path):  # a killed process's empty reservation: taken again
                with contextlib.suppress(OSError):
                    path.unlink()
                continue
            k += 1
            continue
        except OSError as exc:
            raise RunFileError(f"cannot write into {folder}: {exc}") from exc
        _try_lock(fd)  # held while this process lives: the reservation is not stale
        _HELD[str(path)] = fd
        return name, path


def release(path: Path) -> None:
    """Remove a reservation of :func:`reserve_free_name` that was not written (still empty),
    and let go of its lock.
    """
    fd = _HELD.pop(str(path), None)
    with contextlib.suppress(OSError):
        if path.stat().st_size == 0:
            path.unlink()
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


@contextlib.contextmanager
def reserved(folder: Path, stem: str, suffix: str) -> Iterator[tuple[str, Path]]:
    """:func:`reserve_free_name` for the block; the reservation is released if nothing was written."""
    name, path = reserve_free_name(folder, stem, suffix)
    try:
        yield name, path
    finally:
        release(path)


__all__ = [
    "lock_file",
    "release",
    "remove_stale_temporaries",
    "reserve_free_name",
    "reserved",
    "write_atomically",
    "write_bytes",
]


def compiled_cache_present(module_file: str) -> bool:
    """Whether numba's on-disk cache of a module's compiled functions is there (in
    ``NUMBA_CACHE_DIR`` when it is set, as numba looks there first; else beside the module):
    without it the first run compiles them (seconds).
    """
    module = Path(module_file)
    given = os.environ.get("NUMBA_CACHE_DIR")
    folders = [Path(given)] if given else [module.parent / "__pycache__"]
    return any(any(folder.rglob(f"{module.stem}.*.nbi")) for folder in folders if folder.is_dir())
