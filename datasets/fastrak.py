"""FasTrak 4x4 matrix trajectories (``.traj``) and their ``.traj.res`` ground truth.

The format of ``../shared/data/hand-polhemus-dataset`` (docs/formats.md#device-logs): each
sample is a homogeneous transform of the wrist sensor, written as four lines
of four numbers and a blank line; metres; 100 Hz. The rotation part gives the
sensor's orientation, the last column its position. Files are named
``user<U>_<object><N>.traj`` (the object may contain underscores:
``user3_b_jug2.traj``). The companion ``<file>.res`` holds one ``x y z`` line
per change that happened on the table, in the same frame.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from datasets._text import Table, read_table, read_text
from datasets.errors import LogParseError
from datasets.rotations import matrix_to_quaternion
from datasets.session import Event, Session, TrackerStream

#: Sampling rate of the FasTrak recordings, Hz.
TRAJ_RATE_HZ = 100.0
#: The one station of a ``.traj`` file.
TRAJ_ROLE = "wrist"
#: ``user<U>_<object><N>.traj``; the object is everything between.
TRAJ_NAME = re.compile(r"user(?P<user>\d+)_(?P<object>.+?)(?P<trial>\d+)\.traj")
#: How far the printed bottom row may be from ``0 0 0 1``.
BOTTOM_ROW_TOLERANCE = 1e-6
#: Bytes of a ``.traj`` parsed at a time (see :func:`_read_chunked`): 4 MiB, ~40,000 samples.
CHUNK_BYTES = 4 << 20
#: Name of the ground-truth events of a ``.traj.res`` file.
RES_EVENT = "change"

_Path = str | os.PathLike[str]
_BOTTOM_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def traj_labels(path: _Path) -> dict[str, str]:
    """Labels from a ``user<U>_<object><N>.traj`` name (empty when it does not match).

    Examples
    --------
    >>> traj_labels("pick_and_place/user3_b_jug2.traj")
    {'subject': 'user3', 'object': 'b_jug', 'trial': '2'}
    """
    match = TRAJ_NAME.fullmatch(Path(path).name)
    if match is None:
        return {}
    return {"subject": f"user{match['user']}", "object": match["object"], "trial": match["trial"]}


def read_traj(path: _Path) -> Session:
    """Read a FasTrak ``.traj`` trajectory and its ``.traj.res`` ground truth.

    Parameters
    ----------
    path : path-like
        The ``.traj`` file. A ``<path>.res`` beside it, if present, gives
        ``truth_events``.

    Returns
    -------
    Session
        ``tracker``: one station ``wrist``, ``frame="file"`` (the file's own
        axes), ``t`` (n,) s at 100 Hz, positions (n, 1, 3) m, orientations
        (n, 1, 4) from the rotation part. Labels ``subject``, ``object``,
        ``trial`` from the file name when it follows the dataset's naming.
        ``truth_events``: ``Event("change", nan, (x, y, z))`` per ``.res`` line.

    Raises
    ------
    DatasetError
        Missing file.
    LogParseError
        At the first line that is not four numbers, a bottom row that is not
        ``0 0 0 1`` (a sample out of step), a truncated last sample, an empty
        file, or a ``.res`` line that is not three numbers.
    """
    stream = _read_chunked(path)
    if stream is None:
        stream = _tracker_stream(path, read_table(path, read_text(path), 4, "a matrix row"))
    name = Path(path).name
    res = Path(f"{os.fspath(path)}.res")
    return Session(
        name=name[: -len(".traj")] if name.endswith(".traj") else Path(path).stem,
        labels=traj_labels(path),
        tracker=stream,
        truth_events=read_res(res) if res.is_file() else (),
        source={"tracker": name, "format": "fastrak-traj", "rate_hz": "100", "units": "m"},
    )


def _tracker_stream(path: _Path, table: Table) -> TrackerStream:
    """The wrist stream of a ``.traj`` file's rows (the whole file, or one chunk of it)."""
    rows = table.values.shape[0]
    if rows == 0:
        raise LogParseError(
            path, None, "4x4 matrices, four lines of four numbers each", "an empty file"
        )
    if rows % 4:
        line, text = _short_block(table)
        raise LogParseError(path, line, "a complete 4x4 matrix (four rows)", text)
    matrices = table.values.reshape(-1, 4, 4)
    off = np.flatnonzero(np.abs(matrices[:, 3, :] - _BOTTOM_ROW).max(axis=1) > BOTTOM_ROW_TOLERANCE)
    if off.size:
        line, text = table.locate(4 * int(off[0]) + 3)
        raise LogParseError(path, line, "the bottom row 0 0 0 1 of a matrix", text)
    n = matrices.shape[0]
    return TrackerStream(
        t=np.arange(n) / TRAJ_RATE_HZ,
        positions=matrices[:, None, :3, 3].copy(),
        orientations=matrix_to_quaternion(matrices[:, None, :3, :3]),
        stations=(TRAJ_ROLE,),
        frame="file",
    )


def _short_block(table: Table) -> tuple[int, str]:
    """1-based line and text of the last row of the first matrix that is not four
    rows (matrices are separated by blank lines); the file's last row when the
    blank lines do not tell."""
    start = count = 0
    for number, line in enumerate([*table.lines, ""]):
        if line.split() and not line.lstrip().startswith("#"):
            start, count = (number, 0) if count == 0 else (start, count)
            count += 1
        elif count:
            if count != 4:
                last = start + count - 1
                return last + 1, table.text(last)
            count = 0
    return table.locate(table.values.shape[0] - 1)


def _read_chunked(path: _Path) -> TrackerStream | None:
    """The stream of a well-formed ``.traj``, parsed :data:`CHUNK_BYTES` at a time.

    Parsing a whole file at once holds its bytes, its text, the parser's copy
    and every number as float64 together: about 6x the file (a 100 MB file
    took 0.6 GB). Chunks cut at a blank line between two matrices keep only
    the finished stream (0.8x the file: positions and quaternions) and one
    chunk's worth of parsing. Each chunk is checked as the whole file would
    be; when one holds anything else than whole, well-formed matrices (or no
    blank line to cut at), None is returned and the caller reads the file in
    one piece, so every error names the same line as before.
    """
    try:
        handle = open(path, "rb")
    except OSError:
        return None  # the whole-file path reports it
    parts: list[TrackerStream] = []
    with handle:
        rest = b""
        while True:
            block = handle.read(CHUNK_BYTES)
            data = rest + block
            if not block:
                chunk, rest = data, b""
            else:
                cut = max(data.rfind(b"\n\n"), data.rfind(b"\n\r\n"))
                if cut < 0:
                    return None
                chunk, rest = data[: cut + 1], data[cut + 1 :]
            if chunk.strip():
                try:
                    parts.append(_tracker_stream(path, read_table(
                        path, chunk.decode("ascii", "replace"), 4, "a matrix row")))
                except LogParseError:
                    return None
            if not block:
                break
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    n = sum(part.t.shape[0] for part in parts)
    return TrackerStream(
        t=np.arange(n) / TRAJ_RATE_HZ,
        positions=np.concatenate([part.positions for part in parts]),
        orientations=np.concatenate([part.orientations for part in parts]),
        stations=(TRAJ_ROLE,),
        frame="file",
    )


def read_res(path: _Path) -> tuple[Event, ...]:
    """The ground-truth changes of a ``.traj.res`` file, one ``x y z`` line each.

    Raises
    ------
    LogParseError
        At the first line that is not three numbers.
    """
    points = read_table(path, read_text(path), 3, "a change position x y z").values
    return tuple(
        Event(RES_EVENT, float("nan"), (float(x), float(y), float(z))) for x, y, z in points
    )
