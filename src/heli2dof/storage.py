"""Output folders: validation, an exclusive lock, an ``.incomplete`` marker, atomic files.

Every result file is written to a unique temporary name in its own folder
(``.<name>.<random>.tmp``, from :func:`tempfile.mkstemp`) and renamed over the final name
(:func:`os.replace`), so no reader and no interruption ever sees a truncated file under the
final name, and two processes never share a temporary name.

A command that writes a *set* of files into a folder (``run``: trajectory.csv, metrics.json,
...) goes through :class:`OutputFolder`:

1. before any work, the path is validated (a folder, or creatable; writable) and an exclusive
   ``fcntl.flock`` is taken on ``<folder>/.heli2dof.lock``. A second process is refused with
   :class:`~heli2dof.errors.OutputBusy`; the kernel drops the lock when its holder dies, even
   by SIGKILL, so no stale lock survives.
2. :meth:`OutputFolder.writing` writes the marker ``<folder>/.incomplete``, removes the files of
   the previous set (and temporary files a killed run left), writes the new set, and removes
   the marker only when every file of the set is in place. A folder with ``.incomplete`` is
   an interrupted one; rerunning into it replaces the whole set. Interrupted *before* writing
   (during the simulation), the folder keeps its previous complete set untouched.

Files that are no part of a set (``heli2dof tune --out FILE``) are written atomically too.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterable, Iterator

from .errors import OutputBusy, OutputError

LOCK_NAME = ".heli2dof.lock"
MARKER_NAME = ".incomplete"

# What happened to each folder this process touched, for the one line printed on Ctrl-C.
_OUTCOMES: list[tuple[str, str]] = []
_HELD: dict[str, "OutputFolder"] = {}


# ------------------------------------------------------------------ atomic single files
@contextlib.contextmanager
def atomic_path(path: str | Path, mode: str = "w") -> Iterator:
    """Open a unique temporary file beside ``path``; rename it over ``path`` on success.

    Yields an open file object (``mode`` ``"w"`` text or ``"wb"`` binary). On any exception,
    KeyboardInterrupt included, the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with open(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def write_text(path: str | Path, text: str) -> None:
    """``text`` (UTF-8) into ``path``, atomically."""
    with atomic_path(path, "w") as fh:
        fh.write(text)


def write_json(path: str | Path, obj, indent: int | None = 2) -> None:
    """``obj`` as JSON into ``path``, atomically: the one JSON writer of result files.

    NaN and Infinity are refused (``allow_nan=False``: ``ValueError``), since they are not JSON and
    a result holds ``null`` where a value does not apply. ``indent=None`` writes one line.
    """
    write_text(path, json.dumps(obj, indent=indent, allow_nan=False) + "\n")


def write_bytes(path: str | Path, data: bytes) -> None:
    """``data`` into ``path``, atomically."""
    with atomic_path(path, "wb") as fh:
        fh.write(data)


def save_figure(fig, path: str | Path, fmt: str, **kwargs) -> None:
    """``fig.savefig`` into ``path`` in format ``fmt``, atomically."""
    with atomic_path(path, "wb") as fh:
        fig.savefig(fh, format=fmt, **kwargs)


# ------------------------------------------------------------------ validation
def check_output_file(path: str | Path, what: str = "--out") -> Path:
    """A path for a single result file: its folder is creatable and writable, it is not a folder."""
    path = Path(path)
    if str(path) == "" or path.name in ("", ".", ".."):
        raise OutputError(f"{what} {str(path)!r}: expected a file name")
    if path.is_dir():
        raise OutputError(f"{what} {path}: is a folder; expected a file name such as {path / 'tuning.json'}")
    _make_dir(path.parent, what)
    _check_writable(path.parent, what)
    return path


def check_creatable(folder: str | Path, what: str = "--out") -> Path:
    """Without creating anything: ``folder`` is a writable folder, or can be created as one."""
    folder = Path(folder)
    if str(folder) == "":
        raise OutputError(f"{what} '': expected a folder path")
    p = folder
    while not p.exists() and not p.is_symlink() and p != p.parent:
        p = p.parent
    if p == folder and not folder.is_dir():
        raise OutputError(f"{what} {folder}: exists and is not a folder; give a folder path "
                          "(an existing file is never replaced by a results folder)")
    if not p.is_dir():
        raise OutputError(f"{what} {folder}: {p} is a file, not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {folder}: {p} is not writable")
    return folder


def _make_dir(folder: Path, what: str) -> bool:
    """Create ``folder`` (and parents); True if it did not exist. Errors name the path."""
    if folder.is_dir():
        return False
    if folder.exists() or folder.is_symlink():
        raise OutputError(f"{what} {folder}: exists and is not a folder; give a folder path "
                          "(an existing file is never replaced by a results folder)")
    for parent in folder.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"{what} {folder}: {parent} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{what} {folder}: cannot create the folder: {exc.strerror or exc}") from None
    return True


def _check_writable(folder: Path, what: str) -> None:
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".heli2dof-probe.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{what} {folder}: cannot write into the folder: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(tmp)


# ------------------------------------------------------------------ the lock
def take_lock(folder: str | Path, what: str = "--out") -> int:
    """An exclusive ``fcntl.flock`` on ``<folder>/.heli2dof.lock``: the one folder lock of heli2dof.

    Returns the open descriptor that holds it (give it to :func:`release_lock`); the lock file
    holds the pid of its holder, for the message of the next process. The kernel drops the lock
    when its holder dies, SIGKILL included, so no stale lock survives a crash.

    Raises
    ------
    OutputBusy
        Another process (another open file, in this process too) holds the lock.
    OutputError
        The lock file cannot be created.
    """
    folder = Path(folder)
    try:
        fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OutputError(f"{what} {folder}: cannot write into the folder: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = _read_holder(fd)
        os.close(fd)
        raise OutputBusy(f"{what} {folder}: another heli2dof process{holder} is writing into this "
                         "folder; wait for it to finish or choose another --out") from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def release_lock(fd: int) -> None:
    """Release a lock of :func:`take_lock` and close its descriptor (the lock file stays)."""
    with contextlib.suppress(OSError):
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


# ------------------------------------------------------------------ folder sets
class OutputFolder:
    """Exclusive, validated output folder for one set of result files (see the module docstring).

    Parameters
    ----------
    folder : path
    files : names of the files of the set (removed when a new set is written)
    what : how the path was given, for messages (``"--out"``)
    """

    def __init__(self, folder: str | Path, files: Iterable[str], what: str = "--out"):
        self.folder = Path(folder)
        self.files = tuple(files)
        self.what = what
        self._fd: int | None = None
        self._created = False
        self._writing = False
        self._depth = 0
        self._reused: OutputFolder | None = None

    # -- lock
    def __enter__(self) -> "OutputFolder":
        key = _key(self.folder)
        held = _HELD.get(key)
        if held is not None:  # already ours (write_run inside `heli2dof run`): share it
            self._reused = held
            held._depth += 1
            return held
        self._created = _make_dir(self.folder, self.what)
        try:  # interrupted or refused half-way: leave nothing behind
            self._lock()
            _check_writable(self.folder, self.what)
        except BaseException as exc:
            self._release()
            if self._created:
                self._remove_if_created()
            elif not isinstance(exc, OutputError):  # interrupted while taking the lock: nothing changed
                _OUTCOMES.append(("unchanged", str(self.folder)))
            raise
        _HELD[key] = self
        return self

    def _lock(self) -> None:
        try:
            self._fd = take_lock(self.folder, self.what)
        except OutputBusy:
            self._created = False  # someone else's folder now
            raise

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._reused is not None:
            self._reused._depth -= 1
            return
        _HELD.pop(_key(self.folder), None)
        if exc_type is not None:
            if self._writing or (self.folder / MARKER_NAME).exists():
                _OUTCOMES.append(("incomplete", str(self.folder)))
            elif self._created and self._only_lock_left():
                self._release()
                self._remove_if_created()
                _OUTCOMES.append(("nothing", str(self.folder)))
                return
            else:
                _OUTCOMES.append(("unchanged", str(self.folder)))
        else:
            _OUTCOMES.append(("complete", str(self.folder)))
        self._release()

    def _release(self) -> None:
        if self._fd is not None:
            release_lock(self._fd)
            self._fd = None

    def _only_lock_left(self) -> bool:
        try:
            return {p.name for p in self.folder.iterdir()} <= {LOCK_NAME}
        except OSError:
            return False

    def _remove_if_created(self) -> None:
        if self._created:
            with contextlib.suppress(OSError):
                (self.folder / LOCK_NAME).unlink(missing_ok=True)
                self.folder.rmdir()

    # -- the set
    @contextlib.contextmanager
    def writing(self, extra: Iterable[str] = ()) -> Iterator["OutputFolder"]:
        """Marker on, previous set (``files`` and ``extra``) removed; marker off when the block succeeds."""
        target = self._reused or self
        if target._writing:  # nested (write_run inside run_scenario): the outer block owns the marker
            yield target
            return
        marker = target.folder / MARKER_NAME
        write_json(marker, {"pid": os.getpid(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                            "command": " ".join(sys.argv[1:]) or "<python>", "files": list(target.files)},
                   indent=None)
        target._writing = True
        target._remove_previous_set(extra)
        yield target
        marker.unlink()
        target._writing = False

    def _remove_previous_set(self, extra: Iterable[str]) -> None:
        for name in (*self.files, *extra):
            with contextlib.suppress(FileNotFoundError):
                (self.folder / name).unlink()
            for tmp in self.folder.glob(f".{_glob_escape(name)}.*.tmp"):  # left by a killed run
                with contextlib.suppress(OSError):
                    tmp.unlink()


def _glob_escape(name: str) -> str:
    import glob

    return glob.escape(name)


def _key(folder: Path) -> str:
    return os.path.realpath(folder)


def _read_holder(fd: int) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        pid = os.read(fd, 32).decode().strip()
        return f" (pid {int(pid)})" if pid else ""
    except (OSError, ValueError):
        return ""


def is_incomplete(folder: str | Path) -> bool:
    """True if ``folder`` carries the marker of an interrupted or running write."""
    return (Path(folder) / MARKER_NAME).exists()


def reset_outcomes() -> None:
    """Forget what earlier commands of this process wrote (called by the command line)."""
    _OUTCOMES.clear()


def interrupt_summary() -> str:
    """One line: which folders are complete, unchanged, marked incomplete; for Ctrl-C."""
    groups: dict[str, list[str]] = {}
    for what, path in _OUTCOMES:
        groups.setdefault(what, []).append(path)
    parts = []
    if "incomplete" in groups:
        parts.append(f"{', '.join(groups['incomplete'])} marked incomplete ({MARKER_NAME}; rerun to replace it)")
    if "unchanged" in groups:
        parts.append(f"{', '.join(groups['unchanged'])} unchanged (previous files kept)")
    if "complete" in groups:
        parts.append(f"kept the complete results in {', '.join(groups['complete'])}")
    return "; ".join(parts) if parts else "nothing was written"

