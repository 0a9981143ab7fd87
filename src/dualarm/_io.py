"""Output files and folders: atomic writes, checked folders, all-or-nothing sets of files.

Every file dualarm writes goes through :func:`atomic_write`: a temp file beside the target,
fsynced, then ``os.replace``. Readers never see a partial file, and a run killed mid-write
leaves the old file (or none). A write that fails (read-only filesystem, no permission, disk
full) removes its temp file and raises :class:`~dualarm.errors.OutputError` naming the path.

:func:`output_dir` checks a folder before any long work writes into it; :func:`staged_dir`
makes a set of files appear together or not at all.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from dualarm.errors import OutputError

__all__ = ["atomic_write", "atomic_write_bytes", "output_dir", "output_error", "staged_dir"]

_STAGE_PREFIX = ".staging-"


def output_error(path: Path | str, exc: OSError, what: str = "file") -> OutputError:
    """The :class:`OutputError` of an ``OSError`` met while writing ``path`` (a ``what``)."""
    if exc.errno == errno.ENOSPC:
        reason = "no space left on the device"
    elif exc.errno == errno.EROFS:
        reason = "read-only filesystem"
    elif exc.errno in (errno.EACCES, errno.EPERM):
        reason = "permission denied"
    elif isinstance(exc, NotADirectoryError):
        reason = "a part of the path is a file, not a folder"
    elif isinstance(exc, FileExistsError):
        reason = "a file of that name exists where a folder is needed"
    else:
        reason = exc.strerror or str(exc)
    if exc.filename is not None and str(exc.filename) != str(path):
        reason += f" (at {str(exc.filename)!r})"
    return OutputError(f"cannot write the output {what} {str(path)!r}: {reason}")


def _missing_ancestors(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, deepest first."""
    missing = []
    for path in (folder, *folder.parents):
        if path.exists() or path.is_symlink():
            break
        missing.append(path)
    return missing


def output_dir(path: str | os.PathLike[str], what: str = "folder") -> Path:
    """Create ``path`` (with its parents) and check that files can be written into it.

    The check writes and removes a probe file, so a read-only filesystem or a folder the
    process may not write is found before any work is done (chmod alone does not stop root;
    the probe does not rely on permission bits). Folders this call created are removed again
    when the check fails.

    Args:
        path: the output folder.
        what: what the folder is, for the message ("folder", "folder of --out", ...).

    Returns:
        The folder, with ``~`` expanded.

    Raises:
        OutputError: the folder cannot be created or written; the message names it and why.
    """
    folder = Path(path).expanduser()
    created = _missing_ancestors(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".probe-", suffix=".tmp")
        try:
            os.write(fd, b"dualarm")
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        for made in created:
            with contextlib.suppress(OSError):
                made.rmdir()
        raise output_error(folder, exc, what) from None
    return folder


def _new_file_mode() -> int:
    """The mode ``open()`` gives a new file: ``0o666`` less the process's umask.

    Read from ``/proc/self/status`` (Linux), which leaves the umask alone; elsewhere set and
    restored at once with :func:`os.umask`.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(target: Path, write: Callable[[BinaryIO], object]) -> None:
    """Call ``write(binary file)`` on a temp file beside ``target``, then replace ``target``.

    Raises:
        OutputError: the file cannot be written (its temp file is removed; an existing
            ``target`` is left as it was).
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise output_error(target, exc) from None
    try:
        os.fchmod(fd, _new_file_mode())  # mkstemp's 0600 would outlive the rename
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise output_error(target, exc) from exc
        raise


def atomic_write_bytes(target: Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically (see :func:`atomic_write`)."""
    atomic_write(target, lambda fh: fh.write(data))


@contextlib.contextmanager
def staged_dir(folder: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a hidden staging folder inside ``folder``; on success move its files into it.

    Write a run's set of files into the staging folder; when the block ends without an error
    they are moved into ``folder`` (renames in one filesystem: no copy, no space needed), so
    the set appears together. On an error the staging folder and everything in it are
    removed and ``folder`` holds what it held before.

    Raises:
        OutputError: ``folder`` cannot be written (checked first, see :func:`output_dir`).
    """
    out = output_dir(folder)
    try:
        stage = Path(tempfile.mkdtemp(dir=out, prefix=_STAGE_PREFIX))
    except OSError as exc:
        raise output_error(out, exc, "folder") from None
    try:
        yield stage
        for entry in sorted(stage.iterdir()):
            os.replace(entry, out / entry.name)
    except OutputError as exc:  # name the file where it was to go, not the staging folder
        raise OutputError(str(exc).replace(str(stage), str(out))) from exc
    except OSError as exc:
        raise output_error(out, exc, "folder") from exc
    finally:
        shutil.rmtree(stage, ignore_errors=True)
