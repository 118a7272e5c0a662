"""One whole run per results folder: build it aside, swap it in with one rename.

A run's files are written into a hidden sibling of the output folder,
``.NAME.partial-PID-XXXX``. :func:`commit_folder` then

1. flushes every file and the folder to disk,
2. checks that the folder it replaces is a results folder (empty, or holding
   exactly the files its ``manifest.json`` lists): a folder with anything
   else in it is never deleted,
3. swaps the new folder in: on Linux one ``renameat2(RENAME_EXCHANGE)``, so
   a reader sees the old run or the new one and never a moment without
   either; elsewhere (or on a file system without it) the old folder is
   first renamed aside to ``.NAME.old-PID-XXXX`` and the new one renamed in,
4. removes the old run (now at the hidden name).

A run killed at any moment leaves the output folder either as the complete
old run or as the complete new one, plus at most one hidden leftover.
:func:`clean_leftovers`, called by the next writer of the same folder,
removes leftovers whose process is gone, after putting an old run back when
a kill fell between the two renames of the fallback.

``FAULT_STEP`` is a test hook: set to k, the process SIGKILLs itself at its
k-th file-system step (tests/test_results_kill.py kills a run at each step).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import shutil
import signal
import tempfile
from pathlib import Path

from xrae_jsbsim.errors import XraeError

__all__ = [
    "LEFTOVER_MARKS",
    "MANIFEST",
    "ResultsError",
    "clean_leftovers",
    "commit_folder",
    "fault_point",
    "new_partial",
    "prepare_target",
    "replaceable_problem",
]

#: The file that lists a results folder's files (under the key ``files``).
MANIFEST = "manifest.json"
#: Hidden siblings a writer leaves while it works: ``.NAME<mark>PID-XXXX``.
LEFTOVER_MARKS: tuple[str, ...] = (".partial-", ".old-")
#: Hidden folders the writer of earlier versions left inside a results folder.
_LEGACY_PARTIAL = ".partial-"

#: Test hook: SIGKILL this process at its FAULT_STEP-th file-system step (None = never).
FAULT_STEP: int | None = None
_steps = 0


class ResultsError(XraeError):
    """The output folder cannot be written or must not be replaced; the message says why."""


def fault_point() -> None:
    """Count one file-system step; die here when it is the :data:`FAULT_STEP`-th (tests)."""
    global _steps
    _steps += 1
    if FAULT_STEP is not None and _steps == FAULT_STEP:
        os.kill(os.getpid(), signal.SIGKILL)


def _fail(out: Path, what: str, exc: OSError) -> ResultsError:
    return ResultsError(f"{out}: {what} ({exc.strerror or exc})")


def replaceable_problem(out: Path) -> str | None:
    """Why ``out`` must not be replaced by a run (None when it may).

    It may when it does not exist, is empty, or holds exactly the files its
    manifest lists (plus hidden leftovers of the previous writer).
    """
    if not out.exists() and not out.is_symlink():
        return None
    if not out.is_dir():
        return "exists and is not a folder"
    entries = {e for e in os.listdir(out) if not e.startswith(_LEGACY_PARTIAL)}
    if not entries:
        return None
    listed: object = None
    with contextlib.suppress(OSError, ValueError, AttributeError):
        listed = json.loads((out / MANIFEST).read_text(encoding="utf-8")).get("files")
    if not isinstance(listed, list):
        return (f"is not empty and holds no {MANIFEST} of a run ({len(entries)} entries): "
                "choose another --out, or empty it")
    extra = sorted(entries - {str(f) for f in listed} - {MANIFEST})
    if extra:
        shown = ", ".join(extra[:5]) + (", ..." if len(extra) > 5 else "")
        return (f"holds files its {MANIFEST} does not list ({shown}): they are not a run's; "
                "move them away or choose another --out")
    return None


def _leftover_pid(entry: str, name: str) -> int | None:
    for mark in LEFTOVER_MARKS:
        prefix = f".{name}{mark}"
        if entry.startswith(prefix):
            pid = entry[len(prefix):].split("-", 1)[0]
            return int(pid) if pid.isdigit() else -1
    return None


def _alive(pid: int) -> bool:
    if pid <= 0 or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_leftovers(out: Path) -> list[Path]:
    """Remove hidden leftovers of killed writers of ``out``; return what was removed.

    When ``out`` is missing and a moved-aside old run is left (a kill between
    the two renames of the fallback), that run is put back first. Leftovers
    of a writer still running are left alone.
    """
    parent, name = out.parent, out.name
    dead = sorted(
        (parent / e for e in os.listdir(parent)
         if (pid := _leftover_pid(e, name)) is not None and not _alive(pid)),
        key=lambda p: p.stat().st_mtime_ns, reverse=True,
    )
    if not out.exists():
        aside = [p for p in dead if ".old-" in p.name[len(name) + 1:]]
        if aside:
            os.rename(aside[0], out)
            dead.remove(aside[0])
    for p in dead:
        shutil.rmtree(p, ignore_errors=True)
    return dead


def prepare_target(out: Path) -> Path:
    """Check ``out`` may be (re)written, clean its leftovers, return the new hidden folder."""
    if out.parent == out:
        raise ResultsError(f"{out}: a file-system root cannot be a results folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        clean_leftovers(out)
    except OSError as exc:
        raise _fail(out, "cannot write results", exc) from None
    problem = replaceable_problem(out)
    if problem is not None:
        raise ResultsError(f"{out}: {problem}")
    return new_partial(out)


def new_partial(out: Path) -> Path:
    """A new empty hidden sibling ``.NAME.partial-PID-XXXX`` of ``out``."""
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-",
                                    dir=out.parent))
    except OSError as exc:
        raise _fail(out, "cannot write results", exc) from None
    fault_point()
    return tmp


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _load_renameat2() -> object | None:
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError, TypeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


#: libc's renameat2 (Linux), or None where there is none (then the two-rename fallback).
RENAMEAT2 = _load_renameat2()


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step; False when this system cannot (use the fallback)."""
    fn = RENAMEAT2
    if fn is None:
        return False
    code = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b),  # type: ignore[operator]
              _RENAME_EXCHANGE)
    if code == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(tmp: Path, out: Path) -> Path | None:
    """Put ``tmp`` at ``out``; return where the old run now is (None when there was none)."""
    if not out.exists() and not out.is_symlink():
        os.rename(tmp, out)
        fault_point()
        return None
    if _exchange(tmp, out):
        fault_point()
        return tmp
    aside = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
    os.rename(out, aside)  # replaces the empty folder just made
    fault_point()
    os.rename(tmp, out)
    fault_point()
    return aside


def _remove(old: Path) -> None:
    for entry in sorted(os.listdir(old)):
        path = old / entry
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        fault_point()
    old.rmdir()


def commit_folder(tmp: Path, out: Path) -> None:
    """Flush ``tmp`` and make it ``out`` in one rename; remove the run it replaces.

    Raises
    ------
    ResultsError
        ``out`` holds something that is not a run (nothing is moved), or a
        rename failed (``out`` is left as it was).
    """
    try:
        for entry in sorted(os.listdir(tmp)):
            _fsync(tmp / entry)
            fault_point()
        _fsync(tmp, directory=True)
        problem = replaceable_problem(out)
        if problem is not None:
            raise ResultsError(f"{out}: {problem}")
        old = _swap_in(tmp, out)
        _fsync(out.parent, directory=True)
        fault_point()
        if old is not None:
            _remove(old)
    except OSError as exc:
        raise _fail(out, "cannot move the results into place", exc) from None
