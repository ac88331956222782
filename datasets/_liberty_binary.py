"""The binary (F1) record layout of Polhemus Liberty logs, for :mod:`datasets.liberty`.

Each station record is an 8-byte header (``'L' 'Y'``, uint8 station, uint8
init command, uint8 error, uint8 reserved, little-endian uint16 payload size)
followed by the items of the output list as little-endian float32 (uint32
for frame and timestamp, int32 for distortion). Here the bytes become the
``(m, 1 + k)`` float records that :mod:`datasets.liberty` groups into frames;
validating fields, units and stations is the caller's.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from datasets.errors import LogParseError

#: F1 binary record header: 'L' 'Y', station, init command, error, reserved, payload size.
HEADER = np.dtype(
    [
        ("sync", "S2"),
        ("station", "u1"),
        ("command", "u1"),
        ("error", "u1"),
        ("reserved", "u1"),
        ("size", "<u2"),
    ]
)
#: Little-endian type and count of each item in a binary payload.
ITEMS = {
    "frame": ("<u4", 1),
    "timestamp": ("<u4", 1),
    "position": ("<f4", 3),
    "euler": ("<f4", 3),
    "quaternion": ("<f4", 4),
    "distortion": ("<i4", 1),
}
#: The sync bytes that open every record.
SYNC = b"LY"

_Path = str | os.PathLike[str]


def record_dtype(fields: Sequence[str]) -> np.dtype:
    """The structured dtype of one record: the header, then the items of ``fields``."""
    parts = [(name, ITEMS[name][0], (ITEMS[name][1],)) for name in fields]
    return np.dtype(HEADER.descr + parts)


def locator(dtype: np.dtype) -> Callable[[int], tuple[int | None, str]]:
    """``locate(i)`` for error messages: no line, and record ``i``'s number and byte offset."""

    def locate(i: int) -> tuple[int | None, str]:
        return None, f"record {i + 1} at byte {i * dtype.itemsize}"

    return locate


def decode_records(path: _Path, buf: bytes, fields: Sequence[str]) -> np.ndarray:
    """The records of a binary log as floats, shape ``(m, 1 + k)``: station, then the items.

    Raises
    ------
    LogParseError
        With ``line=None``; ``expected`` names the record number and byte
        offset of the first bad record (sync bytes, payload size,
        truncation), or the log is empty.
    """
    dtype = record_dtype(fields)
    locate = locator(dtype)
    payload = dtype.itemsize - HEADER.itemsize
    m = len(buf) // dtype.itemsize
    if m == 0 and not buf:
        raise LogParseError(path, None, f"binary records of {dtype.itemsize} bytes", "an empty log")
    raw = np.frombuffer(buf, dtype=dtype, count=m)
    bad_sync = np.flatnonzero(raw["sync"] != SYNC)
    bad_size = np.flatnonzero(raw["size"] != payload)
    first_bad = min([int(v) for v in bad_sync[:1]] + [int(v) for v in bad_size[:1]], default=None)
    if first_bad is not None:
        at = locate(first_bad)[1]
        if bad_sync.size and bad_sync[0] == first_bad:
            raise LogParseError(
                path, None, f"sync bytes 'LY' in {at}", repr(bytes(raw["sync"][first_bad]))
            )
        raise LogParseError(
            path,
            None,
            f"payload size {payload} for {', '.join(fields)} in {at}",
            str(int(raw["size"][first_bad])),
        )
    if len(buf) % dtype.itemsize:
        raise LogParseError(
            path,
            None,
            f"a complete {dtype.itemsize}-byte {locate(m)[1]}",
            f"{len(buf) - m * dtype.itemsize} bytes",
        )
    columns = [raw["station"].astype(float)[:, None]]
    columns += [raw[name].astype(float).reshape(m, -1) for name in fields]
    return np.concatenate(columns, axis=1)
