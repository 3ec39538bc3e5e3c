"""Atomic file writing: every file biooc writes (results, summaries, exports, tables) is
written to a temporary file in the target directory and renamed into place only when
complete, so a failure or an interrupt never leaves a half-written file and never destroys
an earlier one.

What may be replaced is checked first (:func:`check_output_file`), by the commands before
they start computing and again by :func:`write_atomically`: a regular file or nothing. A
directory, a FIFO, a device or a dangling symlink is refused, a name ending in ``/`` is a
directory, and a symlink to a regular file is written through (the link stays a link). The
temporary file is created and removed once up front, so that a read-only file system, a
name too long for the file system or a directory like /proc fails in one line before the
work instead of after it.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from biooc import interrupts
from biooc.errors import ResultError

_KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO",
    stat.S_IFSOCK: "a socket",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
}


def _tmp_prefix(path: Path) -> str:
    return f".{path.name}."


def _refuse(path: str | Path, why: str) -> ResultError:
    return ResultError(f"cannot write {path}: {why}")


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENAMETOOLONG:
        return "the file name is too long for the file system"
    if exc.errno == errno.EROFS:
        return "the file system is read-only"
    return exc.strerror or str(exc)


def check_output_file(path: str | Path, *, probe: bool = True) -> Path:
    """The file to write for output ``path``: ``path`` itself, or the regular file a
    symlink points to. Nothing is changed (``probe`` creates and removes a temporary file
    in the directory to learn that it can be written).

    Raises
    ------
    ResultError
        One line naming the path and what is wrong: it ends in a separator, it exists and is
        not a regular file (directory, FIFO, socket, device, a symlink to one, a dangling
        symlink), its directory does not exist, or a temporary file cannot be created there
        (read-only, permissions, name too long, a pseudo file system).
    """
    raw = os.fspath(path)
    if not raw:
        raise _refuse("''", "empty file name")
    if raw.endswith((os.sep, "/")) or Path(raw).name in ("", ".", ".."):
        raise _refuse(raw, "the name ends in a directory separator; give a file name")
    target = Path(raw)
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise _refuse(raw, _reason(exc)) from None
    if info is not None and stat.S_ISLNK(info.st_mode):
        try:
            resolved = target.resolve(strict=True)
            info = os.stat(resolved)
        except (FileNotFoundError, RuntimeError):
            raise _refuse(raw, f"it is a dangling symlink (to {os.readlink(target)})") from None
        except OSError as exc:
            raise _refuse(raw, _reason(exc)) from None
        if not stat.S_ISREG(info.st_mode):
            kind = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
            raise _refuse(raw, f"it is a symlink to {kind} ({resolved}); give a file name")
        target = resolved
    elif info is not None and not stat.S_ISREG(info.st_mode):
        kind = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
        raise _refuse(raw, f"it is {kind}, not a regular file; give a file name")
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise _refuse(raw, f"directory {directory} does not exist")
    if probe:
        try:
            fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=".tmp", dir=directory)
        except OSError as exc:
            raise _refuse(raw, _reason(exc)) from None
        os.close(fd)
        os.unlink(tmp)
    return target


def check_output_dir(path: str | Path) -> Path:
    """``path`` when it is a directory or absent (to be created); a regular file, FIFO or a
    dangling symlink there is refused.

    Raises
    ------
    ResultError
        Naming the path and what it is.
    """
    p = Path(path)
    if p.is_dir():
        return p
    if p.is_symlink() and not p.exists():
        raise ResultError(f"cannot write into {p}: it is a dangling symlink")
    if p.exists() or p.is_symlink():
        kind = _KINDS.get(stat.S_IFMT(os.stat(p).st_mode), "a file")
        raise ResultError(f"cannot write into {p}: it is {kind}, not a directory")
    return p


def write_atomically(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Create ``path`` by ``write(tmp)`` on a temporary path in the same directory, then
    rename it into place; returns ``path``.

    The file gets the mode a plain ``open()`` would give (mkstemp creates it 0600). A
    symlink to a regular file is written through: the file it points to is replaced.

    Raises
    ------
    ResultError
        If ``path`` may not be replaced (:func:`check_output_file`), or the file cannot be
        written.
    """
    path = Path(path)
    target = check_output_file(path, probe=False)
    with interrupts.protect():  # the interrupt watchdog waits for the temporary file's fate
        _write_via_temp(path, target, write)
    return path


def _write_via_temp(path: Path, target: Path, write: Callable[[Path], None]) -> None:
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=".tmp", dir=directory)
    except OSError as exc:
        raise _refuse(path, _reason(exc)) from None
    try:
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        write(Path(tmp))
        os.replace(tmp, target)
    except OSError as exc:
        raise _refuse(path, _reason(exc)) from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
