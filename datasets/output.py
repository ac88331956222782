"""The output policy of every command that writes (docs/cli.md "Writing").

Two tools, one policy:

:func:`atomic_write`
    One file, written under a temporary name in its own folder, flushed to
    disk (``fsync``) and renamed over the target. The library's writers
    (``write_session_mcap``, ``save_model``, the device-log writers, ...)
    use it, so nothing ever holds half a file.

:class:`OutputPlan`
    The set of files one command run writes, all or nothing. A command

    1. declares every target with :meth:`OutputPlan.add` before any work:
       a target that exists (without ``overwrite``), that the run names twice,
       that is one of the run's inputs, or that is not a regular file stops
       the run with :class:`OutputError` before anything is written;
    2. writes each target to the temporary path :meth:`OutputPlan.stage`
       gives it (or a whole folder's files into :meth:`OutputPlan.stage_folder`),
       with the ordinary writers;
    3. leaves the ``with`` block: on success every staged file is renamed
       into place (:meth:`OutputPlan.commit`); on any exception - bad input,
       a full disk, Ctrl-C, SIGTERM turned into an exception by the CLI -
       :meth:`OutputPlan.rollback` removes the temporaries and puts back what
       stood there before.

    Example::

        plan = OutputPlan(overwrite=overwrite, inputs=sources)
        targets = [plan.add(out / f"{name}.mcap") for name in names]
        with plan:
            for session, target in zip(sessions, targets):
                write_session_mcap(session, plan.stage(target))

The rules, all in this module:

- never replace an existing file unless ``overwrite`` is given, and never a
  file the run reads (compared by resolved path and by inode);
- never write over a FIFO, device, socket or folder; a symlink is followed
  and its target written (the link stays a link);
- new files get ``0666 & ~umask`` and new folders ``0777 & ~umask`` (0644 and
  0755 under umask 022); a replaced file keeps its mode;
- file contents and folder entries are ``fsync``'ed before and after the
  renames;
- rollback never deletes a file this run did not create: a new target is
  removed only while it is still the file this run wrote, and a replaced
  file is restored from a hard-linked backup kept until the commit is done;
- the renames of a commit (and a rollback) run with SIGINT and SIGTERM
  held back (in the main thread, whatever threads exist), so an interrupt
  lands before or after them, never between.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import secrets
import shutil
import signal
import stat
import threading
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from datasets.errors import DatasetError

_Path = str | os.PathLike[str]

#: Permission bits asked for when creating a file or folder; the umask takes its share.
FILE_MODE = 0o666
FOLDER_MODE = 0o777
#: Every temporary name this module makes ends with this (before the target's suffix).
TEMPORARY_MARK = ".tmp"


class OutputError(DatasetError):
    """A target the output policy refuses: it exists, clashes, is an input or not a file.

    The message is the one line the CLI prints, naming the target.
    """

    def __init__(self, path: _Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


# ----------------------------------------------------------------- helpers
def resolve_target(path: _Path) -> Path:
    """Where writing ``path`` really writes: symlinks followed, made absolute.

    A dangling symlink resolves to the file it names, which is then created.
    """
    return Path(os.path.realpath(os.fspath(path)))


def check_regular_target(path: _Path) -> bool:
    """Whether a (resolved) target exists; raise if it is not a regular file.

    Returns
    -------
    bool
        True when a regular file stands at ``path``, False when nothing does.

    Raises
    ------
    OutputError
        When ``path`` is a folder, a FIFO, a device or a socket.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return False
    except NotADirectoryError:
        raise OutputError(path, "expected a path inside a folder; a parent is a file") from None
    if stat.S_ISREG(info.st_mode):
        return True
    kind = ("a folder" if stat.S_ISDIR(info.st_mode) else
            "a FIFO" if stat.S_ISFIFO(info.st_mode) else
            "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else
            "a socket" if stat.S_ISSOCK(info.st_mode) else "not a regular file")
    raise OutputError(path, f"expected a regular file to write, found {kind}; "
                            "nothing was written")


def _temporary_name(target: Path, kind: str = "") -> Path:
    """A fresh hidden name beside ``target`` that keeps its suffix (OpenCV picks
    the container from it): ``.v.3f2a9c.tmp.mp4``."""
    token = secrets.token_hex(4)
    return target.with_name(f".{target.stem}.{token}{kind}{TEMPORARY_MARK}{target.suffix}")


def _create_exclusive(path: Path) -> int:
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0),
                   FILE_MODE)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(path: Path) -> None:
    # Makes the renames durable; some file systems cannot open a folder.
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _make_folders(folder: Path, created: list[Path]) -> None:
    """``mkdir -p`` with the umask's mode, remembering each folder it created."""
    missing = []
    current = folder
    while not current.exists():
        missing.append(current)
        current = current.parent
    if not current.is_dir():
        raise OutputError(current, "expected a folder to write into, found a file")
    for path in reversed(missing):
        try:
            os.mkdir(path, FOLDER_MODE)
        except FileExistsError:
            continue
        created.append(path)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back until the block ends, then handled as before.

    Python runs signal handlers in the main thread whatever thread the signal
    reached, so a handler that only notes the signal holds it back even when
    other threads (OpenBLAS's, OpenCV's) exist; masking it in the main thread
    would not: the kernel hands a process's signal to a thread that does not
    mask it. Outside the main thread, where no handler can be set, nothing is
    held back; nor is a signal whose handler was set outside Python (it could
    not be put back). A SIGTERM held back is raised before a SIGINT, since a
    SIGINT's KeyboardInterrupt would leave no chance to raise it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: set[int] = set()
    held = [s for s in (signal.SIGTERM, signal.SIGINT) if signal.getsignal(s) is not None]
    previous = {s: signal.signal(s, lambda signum, _: caught.add(signum)) for s in held}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in held:
            if number in caught:
                signal.raise_signal(number)


# --------------------------------------------------------------- one file
@contextlib.contextmanager
def atomic_write(path: _Path, mode: str = "wb", *, overwrite: bool = True,
                 encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; move it to ``path`` when the block succeeds.

    Parameters
    ----------
    path : path-like
        The file to write. A symlink is followed (its target is written); the
        folder is created if needed.
    mode : {"wb", "w"}
    overwrite : bool, default True
        Whether an existing regular file may be replaced. The library's
        writers replace; commands decide through :class:`OutputPlan`.
    encoding : str, optional
        For text mode; UTF-8 when omitted.

    Raises
    ------
    OutputError
        ``path`` is not a regular file, or exists and ``overwrite`` is false.
        On any exception the temporary file is removed and ``path`` is
        untouched.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', not {mode!r}")
    with atomic_path(path, overwrite=overwrite) as tmp:
        fd = _create_exclusive(tmp)
        handle: IO[Any] = (os.fdopen(fd, "w", encoding=encoding or "utf-8") if mode == "w"
                           else os.fdopen(fd, "wb"))
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())


@contextlib.contextmanager
def atomic_path(path: _Path, *, overwrite: bool = True) -> Iterator[Path]:
    """A temporary file name beside ``path`` for writers that want a name, not a handle
    (OpenCV's ``VideoWriter``); moved to ``path`` when the block succeeds.

    The name keeps ``path``'s suffix and nothing is created at it; the writer
    creates it (with the umask's mode). The rules are those of
    :func:`atomic_write`; on any exception the temporary file is removed.
    """
    target = resolve_target(path)
    exists = check_regular_target(target)
    if exists and not overwrite:
        raise OutputError(path, "exists; give --overwrite to replace it")
    _make_folders(target.parent, [])
    tmp = _temporary_name(target)
    try:
        yield tmp
        _fsync_file(tmp)
        if check_regular_target(target):
            if not overwrite:
                raise OutputError(path, "appeared while it was written; nothing was replaced")
            os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
        os.replace(tmp, target)
        _fsync_folder(target.parent)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _name_the_file(exc, path, {os.fspath(tmp): path})
        raise


def _name_the_file(exc: BaseException, path: _Path | None,
                   temporaries: Mapping[str, _Path]) -> None:
    """Give an ``OSError`` of a write the output's name: a full disk
    (``ENOSPC``) is raised by ``write`` on a file descriptor with no name, or
    by a writer that opened the hidden temporary with that one's name, and
    either way the user would not learn which of the run's outputs (on which
    disk) it was. ``temporaries`` maps each temporary to its output; ``path``
    names one without a name."""
    # only a system error (errno and its text): setting the name of a bare
    # OSError("...") would turn its message into "[Errno None] None: 'path'"
    if not isinstance(exc, OSError) or exc.strerror is None:
        return
    if exc.filename is None:
        if path is not None:
            exc.filename = os.fspath(path)
    elif os.fspath(exc.filename) in temporaries:
        exc.filename = os.fspath(temporaries[os.fspath(exc.filename)])


# ------------------------------------------------------------ many files
@dataclass
class _Target:
    path: Path                          # resolved
    shown: str                          # as the user named it
    staged: Path | None = None
    existed: bool = False
    backup: Path | None = None
    committed: bool = False
    inode: tuple[int, int] | None = None


@dataclass
class OutputPlan:
    """The files one command run writes: declared, checked, staged, then committed.

    Parameters
    ----------
    overwrite : bool, default False
        Whether existing files may be replaced (``--overwrite``).
    inputs : iterable of path-like
        The files (and folders) the run reads; none of them may be a target.
        A folder stands for every file inside it.

    Use it as a context manager: the block's success commits, any exception
    (``KeyboardInterrupt`` and ``SystemExit`` included) rolls back.
    """

    overwrite: bool = False
    inputs: Iterable[_Path] = ()
    _targets: dict[Path, _Target] = field(default_factory=dict, init=False, repr=False)
    _order: list[Path] = field(default_factory=list, init=False, repr=False)
    _created_folders: list[Path] = field(default_factory=list, init=False, repr=False)
    _staging_folders: list[tuple[Path, Path]] = field(default_factory=list, init=False,
                                                      repr=False)
    _input_ids: set[tuple[int, int]] = field(default_factory=set, init=False, repr=False)
    _input_paths: set[Path] = field(default_factory=set, init=False, repr=False)
    _done: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        for item in self.inputs:
            self._note_input(Path(item))

    def _note_input(self, path: Path) -> None:
        self._input_paths.add(resolve_target(path))
        with contextlib.suppress(OSError):
            if path.is_dir():
                for child in path.rglob("*"):
                    if child.is_file():
                        self._note_input(child)
                return
            info = os.stat(path)
            self._input_ids.add((info.st_dev, info.st_ino))

    # --------------------------------------------------------- declare
    def add(self, path: _Path) -> Path:
        """Declare a file the run will write, and check it now.

        Returns
        -------
        Path
            The target to pass to :meth:`stage` (``path`` as given).

        Raises
        ------
        OutputError
            ``path`` is declared twice (two outputs with one name), is one of
            the inputs, is not a regular file, or exists and ``overwrite`` is
            false.
        """
        shown = Path(path)
        resolved = resolve_target(shown)
        if resolved in self._targets:
            raise OutputError(shown, "is written twice by this run (two outputs with one "
                                     "name); nothing was written")
        exists = check_regular_target(resolved)
        is_input = resolved in self._input_paths
        if exists and not is_input:
            info = os.stat(resolved)
            is_input = (info.st_dev, info.st_ino) in self._input_ids
        if is_input:
            raise OutputError(shown, "is an input of this run; expected an output path "
                                     "that is not read; nothing was written")
        if exists and not self.overwrite:
            raise OutputError(shown, "exists; give --overwrite to replace it "
                                     "(nothing was written)")
        self._targets[resolved] = _Target(resolved, str(shown), existed=exists)
        self._order.append(resolved)
        return shown

    def _entry(self, path: _Path) -> _Target:
        entry = self._targets.get(resolve_target(path))
        if entry is None:
            raise ValueError(f"{path}: not declared with OutputPlan.add before staging")
        return entry

    # ----------------------------------------------------------- stage
    def stage(self, path: _Path) -> Path:
        """The temporary path to write the declared target ``path`` to.

        It is in the target's folder (created if needed) and keeps its suffix;
        nothing is created at it, so any writer can create it.
        """
        entry = self._entry(path)
        if entry.staged is not None:
            raise ValueError(f"{path}: staged twice")
        _make_folders(entry.path.parent, self._created_folders)
        entry.staged = _temporary_name(entry.path)
        return entry.staged

    def stage_folder(self, folder: _Path) -> Path:
        """A temporary folder whose files become ``folder/<name>`` on commit.

        Every file a writer puts in it must have been declared as
        ``folder/<name>``; files of ``folder`` that the run does not write
        (a user's ``notes.txt``) stay as they are.
        """
        target = resolve_target(folder)
        _make_folders(target, self._created_folders)
        staging = _temporary_name(target / "staging")
        os.mkdir(staging, 0o700)
        self._staging_folders.append((staging, target))
        return staging

    # ---------------------------------------------------------- commit
    def __enter__(self) -> OutputPlan:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 *_: Any) -> None:
        if kind is None:
            self.commit()
        else:
            staged = [p for p in self._order if self._targets[p].staged is not None]
            where = staged[-1] if staged else (
                self._staging_folders[-1][1] if self._staging_folders else None)
            temporaries = {os.fspath(t): p for p in staged
                           if (t := self._targets[p].staged) is not None}
            self.rollback()
            if value is not None:
                _name_the_file(value, where, temporaries)

    def _collect_staging_folders(self) -> None:
        for staging, folder in self._staging_folders:
            for child in sorted(staging.iterdir()):
                entry = self._targets.get(resolve_target(folder / child.name))
                if entry is None or not child.is_file():
                    raise OutputError(folder / child.name, "written but not declared; "
                                                           "nothing was written")
                entry.staged = child

    def commit(self) -> None:
        """Move every staged file into place; on any failure roll everything back.

        Raises
        ------
        OutputError
            A target that did not exist appeared meanwhile (nothing replaced).
        """
        try:
            self._collect_staging_folders()
            staged = [self._targets[p] for p in self._order
                      if self._targets[p].staged is not None]
            for entry in staged:
                assert entry.staged is not None
                _fsync_file(entry.staged)
            with _signals_held():
                for entry in staged:
                    self._commit_one(entry)
                for folder in {e.path.parent for e in staged}:
                    _fsync_folder(folder)
        except BaseException:
            self.rollback()
            raise
        # Every file is in place: what is left is clean-up, which an interrupt must not
        # undo (a rollback without the backups would remove the new files) nor cut short.
        self._done = True
        try:
            self._clean_up(staged)
        except BaseException:
            self._clean_up(staged)
            raise

    def _clean_up(self, committed: list[_Target]) -> None:
        for entry in committed:
            if entry.backup is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(entry.backup)
                entry.backup = None
        self._remove_staging()

    def _commit_one(self, entry: _Target) -> None:
        assert entry.staged is not None
        exists = check_regular_target(entry.path)
        if exists and not (self.overwrite and entry.existed):
            raise OutputError(entry.shown, "appeared while this run was writing it; "
                                           "nothing was replaced")
        if exists:
            os.chmod(entry.staged, stat.S_IMODE(os.stat(entry.path).st_mode))
            backup = _temporary_name(entry.path, ".backup")
            try:
                os.link(entry.path, backup)
            except OSError:
                # No hard links here (FAT, some network shares): a copy will do.
                shutil.copy2(entry.path, backup)
            entry.backup = backup
            os.replace(entry.staged, entry.path)
        else:
            try:
                # link() refuses an existing name: no race can be overwritten.
                os.link(entry.staged, entry.path)
                os.unlink(entry.staged)
            except FileExistsError:
                raise OutputError(entry.shown, "appeared while this run was writing it; "
                                               "nothing was replaced") from None
            except OSError as exc:
                if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EXDEV, errno.EMLINK,
                                     errno.ENOSYS):
                    raise
                os.replace(entry.staged, entry.path)
        info = os.stat(entry.path)
        entry.inode = (info.st_dev, info.st_ino)
        entry.staged = None
        entry.committed = True

    # -------------------------------------------------------- rollback
    def rollback(self) -> None:
        """Undo the run: temporaries removed, replaced files restored, new ones removed.

        A new target is removed only while it is still the file this run
        wrote (another process may have replaced it since); folders are
        removed only when this run created them and they are empty.
        """
        if self._done:
            return
        with _signals_held():
            for path in reversed(self._order):
                entry = self._targets[path]
                if entry.committed:
                    if entry.backup is not None:
                        os.replace(entry.backup, entry.path)
                        entry.backup = None
                    elif self._still_ours(entry):
                        os.unlink(entry.path)
                    entry.committed = False
                for leftover in (entry.staged, entry.backup):
                    if leftover is not None:
                        with contextlib.suppress(FileNotFoundError):
                            os.unlink(leftover)
                if entry.staged is not None:
                    # a writer's own temporary beside the staged name, left
                    # when a signal cut it short: ".<staged stem>.<token>.tmp..."
                    for stray in entry.staged.parent.glob(f".{glob.escape(entry.staged.stem)}.*"):
                        with contextlib.suppress(FileNotFoundError):
                            os.unlink(stray)
                entry.staged = entry.backup = None
            self._remove_staging()
            for folder in reversed(self._created_folders):
                with contextlib.suppress(OSError):
                    os.rmdir(folder)
            self._created_folders.clear()
        self._done = True

    @staticmethod
    def _still_ours(entry: _Target) -> bool:
        try:
            info = os.stat(entry.path)
        except FileNotFoundError:
            return False
        return (info.st_dev, info.st_ino) == entry.inode

    def _remove_staging(self) -> None:
        for staging, _ in self._staging_folders:
            shutil.rmtree(staging, ignore_errors=True)
        self._staging_folders.clear()


__all__ = ["OutputError", "OutputPlan", "atomic_path", "atomic_write", "check_regular_target",
           "resolve_target"]
