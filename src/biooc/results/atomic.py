"""Atomic file writing: every file biooc writes (results, summaries, exports, tables) is
written to a temporary file in the target directory and renamed into place only when
complete, so a failure or an interrupt never leaves a half-written file and never destroys
an earlier one."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from biooc.errors import ResultError


def write_atomically(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Create ``path`` by ``write(tmp)`` on a temporary path in the same directory, then
    rename it into place; returns ``path``.

    The file gets the mode a plain ``open()`` would give (mkstemp creates it 0600).

    Raises
    ------
    ResultError
        If the directory does not exist or the file cannot be written.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        msg = f"cannot write {path}: directory {directory} does not exist"
        raise ResultError(msg)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        write(Path(tmp))
        os.replace(tmp, path)
    except OSError as exc:
        msg = f"cannot write {path}: {exc.strerror or exc}"
        raise ResultError(msg) from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
