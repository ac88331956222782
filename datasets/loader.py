"""Any input path to Sessions: MCAP files, raw folders, ``.traj`` files, Liberty logs.

:func:`find_inputs` expands folders into the inputs they hold (sessions and
videos), :func:`load_source` reads one path into sessions, and
:func:`load_sessions` reads many and adds labels: the one way the commands,
the pipeline and a notebook load their inputs. Videos are found but not
loaded here: they go through the camera path, which the caller passes in.

What a path may be:

- a ``.mcap`` file (one session, :mod:`datasets.mcap_io`);
- a raw session folder, i.e. one holding ``session.json`` (:mod:`datasets.folder`);
- a FasTrak ``.traj`` file (:func:`datasets.fastrak.read_traj`; its
  ``.traj.res`` ground truth is picked up beside it);
- a single Liberty ASCII log (``.txt``, ``.log``, ``.csv``), read with the
  Liberty defaults (frame, position, euler; inches; 240 Hz) and named after
  its stem. One station is taken as the ``wrist``; six as the docs/formats.md#raw-session-folders
  layout thumb, index, middle, ring, pinky, object; other counts keep the
  names ``station<n>``;
- a folder without ``session.json``: every input inside, recursively, sorted
  by path. Hidden files, ``.res`` ground truth, the contents of raw session
  folders, and text files that do not look like a Liberty log (a README) are
  skipped.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace
from pathlib import Path

from datasets.errors import DatasetError
from datasets.fastrak import read_traj
from datasets.folder import is_raw_folder, read_raw_folder
from datasets.liberty import DEFAULT_FIELDS, DEFAULT_RATE_HZ, read_liberty_ascii
from datasets.recording_time import dated_by_file
from datasets.session import Session, TrackerStream

#: Video files are inputs of the camera path, not sessions.
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv")
#: Suffixes of a single Liberty ASCII log.
LOG_SUFFIXES = (".txt", ".log", ".csv")
#: Station roles of a single log by its station count (the example of
#: docs/formats.md#raw-session-folders).
DEFAULT_ROLES = {1: ("wrist",), 6: ("thumb", "index", "middle", "ring", "pinky", "object")}
#: How many bytes of a text file are sniffed to decide whether it is a Liberty log.
SNIFF_BYTES = 4096

_EXPECTED = ("a .mcap file, a raw session folder (with session.json), a .traj file, "
             "a Liberty log (.txt, .log, .csv) or a folder of these")
_NUMBER = rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
#: A Liberty ASCII record: a station token (``1``, ``01``, ``01C``) and numbers.
_LIBERTY_RECORD = re.compile(rb"[ \t]*\d{1,2}[A-Za-z]?(?:[ \t]+" + _NUMBER + rb")+[ \t]*\r?")

_Path = str | os.PathLike[str]


def is_video(path: _Path) -> bool:
    """Whether ``path`` names a video file (by suffix)."""
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


def find_inputs(paths: Iterable[_Path]) -> list[Path]:
    """Expand folders into the session and video inputs they hold.

    Parameters
    ----------
    paths : iterable of path-like
        Files and folders, in the order given; a raw session folder stands
        for itself, another folder for every input inside it (recursively,
        sorted by path).

    Returns
    -------
    list of Path
        Without duplicates, in order: a file reached twice (a symlinked
        sub-folder, a link to a file, the same file given twice) counts once,
        under the first path it was found by; a symlink loop is not followed.

    Raises
    ------
    DatasetError
        For a path that does not exist.
    """
    out: list[Path] = []
    for given in paths:
        path = Path(given)
        if not path.exists():
            raise DatasetError(f"{path}: no such file or folder; expected {_EXPECTED}")
        if path.is_dir() and not is_raw_folder(path):
            out.extend(_scan(path, set()))
        else:
            out.append(path)
    unique: dict[Path, Path] = {}
    for path in out:
        unique.setdefault(path.resolve(), path)
    return list(unique.values())


def _scan(folder: Path, visiting: set[Path]) -> list[Path]:
    """The inputs under ``folder``; ``visiting`` holds the resolved folders above it
    (a symlink back to one of them would recurse for ever)."""
    here = folder.resolve()
    if here in visiting:
        return []
    visiting = visiting | {here}
    found: list[Path] = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):
            continue
        if entry.is_dir():
            found.extend([entry] if is_raw_folder(entry) else _scan(entry, visiting))
        elif _is_input_file(entry):
            found.append(entry)
    return found


def _is_input_file(path: Path) -> bool:
    suffix = path.suffix.lower()
    if suffix in (".mcap", ".traj") or suffix in VIDEO_SUFFIXES:
        return True
    return suffix in LOG_SUFFIXES and _looks_like_liberty(path)


def _looks_like_liberty(path: Path) -> bool:
    """Whether the first record of a text file is a Liberty ASCII record."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(SNIFF_BYTES)
    except OSError:
        return True  # let the reader report it
    for line in head.split(b"\n")[:-1] or [head]:
        if not line.strip() or line.lstrip().startswith(b"#"):
            continue
        return _LIBERTY_RECORD.fullmatch(line) is not None
    return False


def load_source(path: _Path) -> list[Session]:
    """Read every session one input path holds (see the module docstring).

    Raises
    ------
    DatasetError
        For a path that does not exist, a video or an unknown file type
        (naming the path and what was expected), and every reader's errors.
    """
    source = Path(path)
    if not source.exists():
        raise DatasetError(f"{source}: no such file or folder; expected {_EXPECTED}")
    if source.is_dir() and not is_raw_folder(source):
        return [s for p in find_inputs([source]) if not is_video(p) for s in load_source(p)]
    if source.is_dir():
        return [read_raw_folder(source)]
    suffix = source.suffix.lower()
    if suffix == ".mcap":
        # the mcap library only when an MCAP is read: `track` needs the
        # loader's file finding, not its readers (30 ms of its start-up)
        from datasets.mcap_io import read_session_mcap

        return [read_session_mcap(source)]
    if suffix == ".traj":
        return [dated_by_file(read_traj(source), source)]
    if suffix in LOG_SUFFIXES:
        return [dated_by_file(_read_single_log(source), source)]
    if suffix in VIDEO_SUFFIXES:
        raise DatasetError(f"{source}: a video, not a session; expected {_EXPECTED} "
                           "(videos go through the camera path)")
    if suffix == ".res":
        raise DatasetError(f"{source}: ground truth of a .traj file; expected {_EXPECTED}")
    raise DatasetError(f"{source}: unknown input type {suffix or '(no suffix)'!r}; "
                       f"expected {_EXPECTED}")


def load_session(path: _Path, *, name: str | None = None) -> Session:
    """The one session ``path`` holds (``plot``'s input, each source of ``import``).

    Parameters
    ----------
    path : path-like
        As :func:`load_source`.
    name : str, optional
        How the messages call the input (the path as the user gave it);
        ``path`` when omitted.

    Raises
    ------
    DatasetError
        When ``path`` holds no session or several (a folder of sessions), and
        as :func:`load_source`.
    """
    sessions = load_source(path)
    if len(sessions) != 1:
        raise DatasetError(f"{name or path}: expected one session (a .mcap file, a raw session "
                           f"folder, a .traj file or a Liberty log), found {len(sessions)}; "
                           "give one of its files")
    return sessions[0]


def _read_single_log(path: Path) -> Session:
    stream = read_liberty_ascii(path)
    roles = DEFAULT_ROLES.get(len(stream.stations), stream.stations)
    tracker = TrackerStream(stream.t, stream.positions, stream.orientations, roles, stream.frame)
    source = {"tracker": path.name, "tracker.format": "liberty-ascii", "tracker.units": "in",
              "tracker.rate_hz": f"{DEFAULT_RATE_HZ:g}", "tracker.fields": ",".join(DEFAULT_FIELDS)}
    return Session(name=path.stem, tracker=tracker, source=source)


def load_sessions(
    paths: Iterable[_Path],
    labels: Mapping[str, str] | None = None,
    *,
    videos: Callable[[Path], Session] | None = None,
    progress: Callable[[list[Path]], Iterable[Path]] | None = None,
    named_by_input: bool = False,
) -> list[Session]:
    """Load every input of ``paths`` (folders expanded) and add ``labels`` to each session.

    Parameters
    ----------
    paths : iterable of path-like
        As :func:`find_inputs`.
    labels : mapping of str to str, optional
        Extra labels (``--label k=v``), overriding the sessions' own.
    videos : callable, optional
        How a video becomes a session (the camera path, which this package
        does not hold); without it videos are skipped.
    progress : callable, optional
        Wraps the list of inputs found before they are read one by one (a
        progress bar); the library itself prints nothing.
    named_by_input : bool
        Name each session after the input it came from (``path``, or
        ``path:name`` when the input holds several), so that the messages of
        later steps name the file.

    Returns
    -------
    list of Session
        In input order.

    Raises
    ------
    DatasetError
        As :func:`find_inputs` and :func:`load_source`.
    """
    found = find_inputs(paths)
    if videos is None:
        found = [p for p in found if not is_video(p)]
    sessions: list[Session] = []
    for path in progress(found) if progress is not None else found:
        loaded = [videos(path)] if videos is not None and is_video(path) else load_source(path)
        if named_by_input:
            loaded = [replace(s, name=str(path) if len(loaded) == 1 else f"{path}:{s.name}")
                      for s in loaded]
        sessions.extend(loaded)
    if labels:
        sessions = [s.with_labels(labels) for s in sessions]
    return sessions
