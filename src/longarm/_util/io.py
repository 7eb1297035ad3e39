"""Atomic writes, the one implementation for files and the one for folders.

- :func:`atomic_write` (and :func:`atomic_write_text`): a file is written to a temporary file
  beside the target, then renamed onto it; an interrupted or failing write never leaves a
  half-written file at the target path.
- :func:`atomic_dir`: a whole set of files is written into a temporary folder beside the target
  folder, which is swapped in at the end (an atomic exchange where the kernel offers one, else
  two renames); the target holds the complete previous set, or the complete new one, never a
  mix, and files of an earlier run that this one does not write are gone.
- :func:`check_output_dir`: the checks :func:`atomic_dir` makes before writing anything (not a
  file, not on ``/proc``, ``/sys`` or ``/dev``, writable), to run before long work.

Temporary names are ``.<target name>.longarm-<pid>-<random>.{tmp,new,old}``: a later write
beside the same target removes those left by a process that is no longer running (a killed
run). Files and folders get the usual permissions (0666 / 0777 less the umask), not mkstemp's
private 0600. Every ``OSError`` becomes :class:`longarm.errors.OutputError`, which names the
user's path (not the temporary one) and the reason.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno as errno_mod
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from longarm.errors import OutputError

__all__ = [
    "atomic_dir",
    "atomic_write",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "clean_debris",
]

#: Folders no output may go to (kernel and device file systems).
SPECIAL_ROOTS = ("/proc", "/sys", "/dev")
_TAG = "longarm"
_PROCESS_START = time.time()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _prefix(target: Path) -> str:
    return f".{target.name}.{_TAG}-{os.getpid()}-"


def _debris_pattern(name: str) -> re.Pattern[str]:
    # ours: .NAME.longarm-PID-RANDOM.(tmp|new|old); the older format: .NAME.RANDOM.tmp (mkstemp)
    return re.compile(
        rf"^\.{re.escape(name)}\.(?:{_TAG}-(?P<pid>\d+)-[A-Za-z0-9_]+\.(?P<kind>tmp|new|old)"
        r"|[A-Za-z0-9_]{8}\.tmp)$"
    )


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc) or type(exc).__name__


def _output_error(path: Path, exc: OSError, what: str = "cannot write") -> OutputError:
    if isinstance(exc, OutputError):
        return exc
    reason = _reason(exc)
    return OutputError(f"{what} {path}: {reason}", path=path, reason=reason, errno=exc.errno)


def clean_debris(target: str | Path) -> list[Path]:
    """Remove the temporary files and folders of ``target`` left by killed runs: those named by
    a process that is no longer running (or, in the older unnamed format, older than this
    process). Returns what was removed; what cannot be removed is left alone."""
    target = Path(target)
    pattern = _debris_pattern(target.name)
    removed: list[Path] = []
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None:
            continue
        if m["pid"] is not None:
            if _pid_alive(int(m["pid"])):
                continue
        else:
            try:
                if entry.stat(follow_symlinks=False).st_mtime >= _PROCESS_START:
                    continue
            except OSError:
                continue
        path = Path(entry.path)
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Call ``write(fh)`` on a temporary binary file beside ``path``, then rename it to ``path``.

    Raises:
        OutputError: any ``OSError`` on the way (folder not writable, disk full, ...), naming
            ``path`` and the reason; the temporary file is removed.
    """
    path = Path(path)
    clean_debris(path)
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=_prefix(path), suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise _output_error(path, exc) from None
    except BaseException:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))


def _is_under(path: Path, root: str) -> bool:
    return path == Path(root) or Path(root) in path.parents


def _locate(
    target: str | Path, label: str, name: str | None
) -> tuple[Path, Path, Callable[..., OutputError]]:
    """``target`` as an absolute path, its real path (links resolved), and a maker of the
    :class:`OutputError` that names it (``fail(message, reason, errno=None)``)."""
    path = Path(os.path.abspath(target))

    def fail(message: str, reason: str, err: int | None = None) -> OutputError:
        return OutputError(
            f"{label} {target}: {message}", path=path, reason=reason, errno=err, field=name
        )

    return path, Path(os.path.realpath(path)), fail


def check_output_dir(
    target: str | Path,
    *,
    replaceable: Callable[[str], bool] | None = None,
    name: str | None = None,
) -> Path:
    """Check that the folder ``target`` can be (re)written by :func:`atomic_dir`, without
    writing anything there. Returns its absolute path.

    Args:
        replaceable: which names an existing ``target`` may hold (the files a previous run
            wrote); a folder holding anything else is refused rather than replaced. ``None``:
            any content.
        name: how to call the folder in messages (e.g. ``"--out"``); default: "output folder".

    Raises:
        OutputError: ``target`` is a file (or a device), is on ``/proc``, ``/sys`` or ``/dev``,
            is a mount point, holds files of something else, or its folder is not writable
            (read-only file system, no permission): a probe folder is created and removed to
            find out.
    """
    path, real, fail = _locate(target, name or "output folder", name)
    for root in SPECIAL_ROOTS:
        if _is_under(real, root):
            raise fail(
                f"is on the special file system {root}, not a place for files; choose a folder "
                "on a disk",
                "special file system",
            )
    if os.path.lexists(path):
        if not real.is_dir():
            kind = "a file" if real.is_file() else "not a folder"
            raise fail(f"is {kind}; give a folder (new or from an earlier run)", "not a folder")
        if os.path.ismount(real):
            raise fail("is a mount point; choose a folder inside it", "mount point")
        cwd = Path(os.path.realpath(os.getcwd()))
        if real == cwd or real in cwd.parents:
            raise fail(
                "is the current folder or holds it, and would be replaced as a whole; give a "
                "folder inside it (e.g. longarm-out)",
                "current folder",
            )
        if replaceable is not None:
            try:
                foreign = sorted(n for n in os.listdir(real) if not replaceable(n))
            except OSError as exc:
                raise fail(f"cannot be read: {_reason(exc)}", _reason(exc), exc.errno) from None
            if foreign:
                shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
                raise fail(
                    f"holds files that are not a longarm result ({shown}); it would be replaced "
                    "as a whole: choose a new or empty folder",
                    "not a longarm result",
                )
    # the folder that will hold the temporary folder: the parent, or the nearest existing
    # ancestor when the parents are still to be created
    parent = real.parent
    while not os.path.lexists(parent) and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise fail(f"cannot be created: {parent} is not a folder", "not a folder")
    try:
        probe = tempfile.mkdtemp(prefix=_prefix(real), suffix=".new", dir=parent)
    except OSError as exc:
        raise fail(
            f"cannot be written: {parent}: {_reason(exc)}", _reason(exc), exc.errno
        ) from None
    os.rmdir(probe)
    return real


def check_output_file(target: str | Path, *, name: str | None = None) -> Path:
    """Check that :func:`atomic_write` can write the file ``target``, without writing it: its
    folder exists and is writable (a probe file is created and removed), it is not a folder,
    and it is not on ``/proc``, ``/sys`` or ``/dev``. Returns its absolute path.

    Raises:
        OutputError: naming the file (as ``name``, e.g. ``"--html"``) and the reason.
    """
    _, real, fail = _locate(target, name or "output file", name)
    for root in SPECIAL_ROOTS:
        if _is_under(real, root):
            raise fail(f"is on the special file system {root}; choose a file on a disk", root)
    if real.is_dir():
        raise fail("is a folder; give a file name", "is a folder")
    if os.path.lexists(real) and not real.is_file():
        raise fail("is not a regular file", "not a regular file")
    if not real.parent.is_dir():
        raise fail(f"directory {real.parent} does not exist", "no such folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=_prefix(real), suffix=".tmp", dir=real.parent)
    except OSError as exc:
        raise fail(
            f"cannot be written: {real.parent}: {_reason(exc)}", _reason(exc), exc.errno
        ) from None
    os.close(fd)
    os.unlink(probe)
    return real


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where the system
    does not offer it."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno_mod.ENOSYS, errno_mod.EINVAL, errno_mod.ENOTSUP, errno_mod.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _restore_interrupted(target: Path) -> None:
    """A run killed between the two renames of a swap left the target missing and the previous
    set in an ``.old`` folder: put it back."""
    if os.path.lexists(target):
        return
    pattern = _debris_pattern(target.name)
    olds = []
    for entry in os.scandir(target.parent):
        m = pattern.match(entry.name)
        if m and m["kind"] == "old" and not _pid_alive(int(m["pid"])) and entry.is_dir():
            olds.append((entry.stat().st_mtime, Path(entry.path)))
    if olds:
        with contextlib.suppress(OSError):
            os.rename(max(olds)[1], target)


@contextlib.contextmanager
def atomic_dir(
    target: str | Path,
    *,
    replaceable: Callable[[str], bool] | None = None,
    name: str | None = None,
) -> Iterator[Path]:
    """Write a folder as a whole: yields a new empty temporary folder beside ``target``; when
    the block ends without an error it replaces ``target`` (whose previous content is removed),
    otherwise it is removed and ``target`` is left as it was.

    ``replaceable`` and ``name``: see :func:`check_output_dir`, which runs first.

    Raises:
        OutputError: the checks of :func:`check_output_dir` fail, or writing fails (an
            ``OSError`` in the block, the disk full, ...): the message names the path under
            ``target``, not the temporary one.
    """
    real = check_output_dir(target, replaceable=replaceable, name=name)
    try:
        real.parent.mkdir(parents=True, exist_ok=True)
        _restore_interrupted(real)
        clean_debris(real)
        staging = Path(tempfile.mkdtemp(prefix=_prefix(real), suffix=".new", dir=real.parent))
        os.chmod(staging, 0o777 & ~_umask())
    except OSError as exc:
        raise _output_error(real, exc) from None
    try:
        yield staging
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        named = Path(os.path.abspath(exc.filename)) if isinstance(exc.filename, str) else None
        err = _output_error(named if named is not None else real, exc)
        if staging == err.path or staging in err.path.parents:
            shown = Path(target) / err.path.relative_to(staging)
            err = OutputError(
                f"cannot write {shown}: {err.reason}",
                path=shown,
                reason=err.reason,
                errno=err.errno,
                field=err.field,
            )
        raise err from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    try:
        _swap_in(staging, real)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise _output_error(Path(target), exc, "cannot replace") from None


def _swap_in(staging: Path, target: Path) -> None:
    if not os.path.lexists(target):
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        old = staging  # now holds the previous set
    else:
        old = Path(tempfile.mkdtemp(prefix=_prefix(target), suffix=".old", dir=target.parent))
        os.rmdir(old)
        os.rename(target, old)
        os.rename(staging, target)
    shutil.rmtree(old, ignore_errors=True)
