"""Polhemus Liberty logs: continuous ASCII and binary (F1) output (docs/formats.md#device-logs).

A Liberty frame holds one record per station, in station order. Each record
starts with the station (ASCII: a token such as ``01``, ``1`` or ``01C``;
binary: an 8-byte header) followed by the items of the output list in the
order given by ``fields``:

========== ===================================== =======
item       values                                numbers
========== ===================================== =======
frame      uint32 frame counter                  1
timestamp  uint32, milliseconds                  1
position   x, y, z in ``units`` (``in``, ``cm``) 3
euler      azimuth, elevation, roll, degrees     3
           (Z-Y'-X'' intrinsic)
quaternion w, x, y, z                            4
distortion int 0-2                               1
========== ===================================== =======

Readers convert to metres and to the session frame (Polhemus +x forward,
+y right, +z down becomes x, -y, -z); the ASCII writer does the inverse. The byte
layout of binary records is in :mod:`datasets._liberty_binary`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from datasets import _liberty_binary as _binary
from datasets._text import integral, read_bytes, read_table, read_text
from datasets.errors import LogParseError, SessionFormatError
from datasets.output import atomic_write
from datasets.rotations import (
    euler_zyx_to_quaternion,
    polhemus_to_session_position,
    polhemus_to_session_quaternion,
    quaternion_to_euler_zyx,
)
from datasets.session import TrackerStream

#: Numbers each output item contributes to a record.
FIELD_WIDTHS = {
    "frame": 1,
    "timestamp": 1,
    "position": 3,
    "euler": 3,
    "quaternion": 4,
    "distortion": 1,
}
#: Metres per unit of the Liberty position output.
UNIT_METRES = {"in": 0.0254, "cm": 0.01}
#: Default Liberty output list and rate (docs/formats.md#device-logs).
DEFAULT_FIELDS = ("frame", "position", "euler")
DEFAULT_RATE_HZ = 240.0
#: Station numbers a Liberty system can report.
MAX_STATION = 16
#: Decimals written per item: 4 for positions and angles keeps a round trip
#: within 1e-4 in and 1e-3 deg; quaternions get 6.
_DECIMALS = {"position": 4, "euler": 4, "quaternion": 6}

_Path = str | os.PathLike[str]


def check_fields(path: _Path, fields: Sequence[str], units: str) -> int:
    """Validate an output list and units; return the numbers per record (station excluded).

    Raises
    ------
    SessionFormatError
        Naming the file and ``fields`` or ``units``.
    """
    if units not in UNIT_METRES:
        raise SessionFormatError(path, "units", f"one of {', '.join(UNIT_METRES)}, not {units!r}")
    for name in fields:
        if name not in FIELD_WIDTHS:
            raise SessionFormatError(
                path, "fields", f"Liberty output items from {', '.join(FIELD_WIDTHS)}, not {name!r}"
            )
    if len(set(fields)) != len(fields):
        raise SessionFormatError(path, "fields", f"each output item once, not {list(fields)}")
    if "position" not in fields:
        raise SessionFormatError(path, "fields", "an output list that includes 'position'")
    return sum(FIELD_WIDTHS[name] for name in fields)


def _check_format(path: _Path, fields: Sequence[str], units: str, rate_hz: float) -> int:
    """:func:`check_fields`, and a frame rate > 0; what every reader and writer checks first."""
    width = check_fields(path, fields, units)
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise SessionFormatError(path, "rate_hz", f"a frame rate > 0 Hz, not {rate_hz!r}")
    return width


def _columns(fields: Sequence[str]) -> dict[str, slice]:
    """Column range of each item in a record (column 0 is the station)."""
    out, column = {}, 1
    for name in fields:
        out[name] = slice(column, column + FIELD_WIDTHS[name])
        column += FIELD_WIDTHS[name]
    return out


def _to_stream(
    path: _Path,
    records: np.ndarray,
    fields: Sequence[str],
    units: str,
    rate_hz: float,
    stations: Mapping[str, str] | None,
    locate: Callable[[int], tuple[int | None, str]],
) -> TrackerStream:
    """Group validated records ``(m, 1 + k)`` into frames and convert units.

    ``locate(i)`` gives ``(line, text)`` of record ``i`` for error messages
    (binary logs give ``(None, "record i at byte b")``).
    """
    station = records[:, 0]
    numbers = np.unique(station).astype(int)
    s = numbers.size
    expected_station = np.resize(numbers, station.size)
    mismatch = np.flatnonzero(station != expected_station)
    listing = ", ".join(str(v) for v in numbers)
    if mismatch.size:
        i = int(mismatch[0])
        line, text = locate(i)
        raise LogParseError(
            path,
            line,
            f"a record of station {expected_station[i]} (every frame has stations {listing})",
            text,
        )
    if station.size % s:
        line, text = locate(station.size - 1)
        raise LogParseError(
            path,
            line,
            f"records of stations {listing} in every frame",
            f"the log ends after station {int(station[-1])}: {text}",
        )
    n = station.size // s
    col = _columns(fields)
    frames = records.reshape(n, s, -1)
    for name in ("frame", "timestamp", "distortion"):
        if name in col:
            values = records[:, col[name].start]
            low, high = (0, 2) if name == "distortion" else (0, 2**32 - 1)
            bad = np.flatnonzero(~integral(values) | (values < low) | (values > high))
            if bad.size:
                line, text = locate(int(bad[0]))
                raise LogParseError(path, line, f"an integer {name} in {low}..{high}", text)
    if "frame" in col:
        counter = frames[:, :, col["frame"].start]
        split = np.flatnonzero((counter != counter[:, :1]).any(axis=1))
        back = np.flatnonzero(np.diff(counter[:, 0]) <= 0) + 1
        if split.size or back.size:
            # The first record whose counter differs from its frame's first
            # record, or the first record of a frame that does not advance.
            candidates = [int(v) * s for v in back[:1]]
            if split.size:
                i = int(split[0])
                candidates.append(i * s + int(np.argmax(counter[i] != counter[i, 0])))
            line, text = locate(min(candidates))
            raise LogParseError(
                path, line, "a frame counter that increases from frame to frame", text
            )
        t = (counter[:, 0] - counter[0, 0]) / rate_hz
    else:
        t = np.arange(n) / rate_hz
    positions = polhemus_to_session_position(frames[:, :, col["position"]] * UNIT_METRES[units])
    if "quaternion" in col:
        orientations = polhemus_to_session_quaternion(frames[:, :, col["quaternion"]])
    elif "euler" in col:
        orientations = polhemus_to_session_quaternion(
            euler_zyx_to_quaternion(frames[:, :, col["euler"]])
        )
    else:
        orientations = np.zeros((n, s, 4))
        orientations[..., 0] = 1.0
    roles = dict(stations or {})
    names = tuple(roles.get(str(v), f"station{v}") for v in numbers)
    return TrackerStream(t=t, positions=positions, orientations=orientations, stations=names)


def read_liberty_ascii(
    path: _Path,
    *,
    fields: Sequence[str] = DEFAULT_FIELDS,
    units: str = "in",
    rate_hz: float = DEFAULT_RATE_HZ,
    stations: Mapping[str, str] | None = None,
) -> TrackerStream:
    """Read a Liberty continuous ASCII log.

    Parameters
    ----------
    path : path-like
        The log; lines end in CR LF or LF; ``#`` lines are comments.
    fields : sequence of str
        The output list, in order (see the module docstring).
    units : {"in", "cm"}
        Unit of the position output.
    rate_hz : float
        Frame rate, Hz; time is ``(frame - first frame) / rate_hz`` when the
        ``frame`` item is present (frames may skip), else record order / rate.
    stations : mapping of str to str, optional
        Station number (``"1"`` .. ``"16"``) to role; other stations get the
        role ``station<n>``. Stations are ordered by number.

    Returns
    -------
    TrackerStream
        ``positions`` (n, stations, 3) metres and ``orientations`` (n, stations,
        4) in the session frame (identity when there is no euler/quaternion
        item).

    Raises
    ------
    DatasetError
        Missing file; ``SessionFormatError`` for unknown units or fields.
    LogParseError
        At the first line that does not parse: a bad number, a wrong count of
        items, an unknown station, a frame missing a station (also a truncated
        last frame), a frame counter that does not increase.
    """
    width = 1 + _check_format(path, fields, units, rate_hz)
    item_list = "station " + " ".join(fields)
    table = read_table(path, read_text(path), width, f"a record: {item_list}", station=True)
    records = table.values
    if records.shape[0] == 0:
        raise LogParseError(path, None, f"at least one record ({item_list})", "an empty log")
    locate = table.locate
    station = records[:, 0]
    bad = np.flatnonzero(~integral(station) | (station < 1) | (station > MAX_STATION))
    if bad.size:
        line, text = locate(int(bad[0]))
        raise LogParseError(path, line, f"a station number 1..{MAX_STATION}", text)
    return _to_stream(path, records, fields, units, rate_hz, stations, locate)


def _polhemus_items(
    stream: TrackerStream, fields: Sequence[str], units: str, rate_hz: float, first_frame: int
) -> dict[str, np.ndarray]:
    """Each output item as an array ``(n, s, width)`` in Polhemus units and frame."""
    n, s = stream.samples, len(stream.stations)
    ticks = np.rint((stream.t - (stream.t[0] if n else 0.0)) * rate_hz).astype(np.int64)
    quaternions = polhemus_to_session_quaternion(stream.orientations)  # the flip is its own inverse
    items = {
        "frame": np.broadcast_to((first_frame + ticks)[:, None, None], (n, s, 1)),
        "timestamp": np.broadcast_to(np.rint(ticks * 1000.0 / rate_hz)[:, None, None], (n, s, 1)),
        "position": polhemus_to_session_position(stream.positions) / UNIT_METRES[units],
        "euler": quaternion_to_euler_zyx(quaternions),
        "quaternion": quaternions,
        "distortion": np.zeros((n, s, 1)),
    }
    return {name: items[name] for name in fields}


def _records_to_write(
    path: _Path,
    stream: TrackerStream,
    fields: Sequence[str],
    units: str,
    rate_hz: float,
    first_frame: int,
    station_numbers: Sequence[int] | None,
) -> tuple[list[int], dict[str, np.ndarray]]:
    """What a writer writes: the station numbers and each item (:func:`_polhemus_items`).

    Raises
    ------
    SessionFormatError
        Unknown ``units`` or ``fields``, or ``station_numbers`` that do not fit.
    """
    _check_format(path, fields, units, rate_hz)
    numbers = (
        list(station_numbers)
        if station_numbers is not None
        else list(range(1, len(stream.stations) + 1))
    )
    if len(numbers) != len(stream.stations) or not all(1 <= v <= MAX_STATION for v in numbers):
        raise SessionFormatError(
            path,
            "station_numbers",
            f"{len(stream.stations)} numbers in 1..{MAX_STATION}, not {numbers}",
        )
    return numbers, _polhemus_items(stream, fields, units, rate_hz, first_frame)


def write_liberty_ascii(
    stream: TrackerStream,
    path: _Path,
    *,
    fields: Sequence[str] = DEFAULT_FIELDS,
    units: str = "in",
    rate_hz: float = DEFAULT_RATE_HZ,
    first_frame: int = 0,
    station_numbers: Sequence[int] | None = None,
) -> None:
    """Write ``stream`` as a Liberty continuous ASCII log (inverse of :func:`read_liberty_ascii`).

    Frame counters are ``first_frame + round((t - t[0]) * rate_hz)``;
    timestamps are milliseconds from the first frame; distortion is 0.
    Station tokens are two digits (``01``); lines end with CR LF.

    Raises
    ------
    SessionFormatError
        Unknown ``units`` or ``fields``, or ``station_numbers`` that do not fit.
    """
    numbers, items = _records_to_write(
        path, stream, fields, units, rate_hz, first_frame, station_numbers
    )
    formats = []
    for name in fields:
        spec = f"%.{_DECIMALS[name]}f" if name in _DECIMALS else "%d"
        formats += [spec] * FIELD_WIDTHS[name]
    row_format = " ".join(formats)
    flat = np.concatenate([items[name] for name in fields], axis=2).reshape(-1, len(formats))
    tokens = [f"{v:02d}" for v in numbers] * stream.samples
    lines = [
        f"{token} {row_format % tuple(row)}"
        for token, row in zip(tokens, flat.tolist(), strict=True)
    ]
    with atomic_write(path, "w") as handle:
        handle.write("\r\n".join(lines) + "\r\n")


def read_liberty_binary(
    path: _Path,
    *,
    fields: Sequence[str] = DEFAULT_FIELDS,
    units: str = "in",
    rate_hz: float = DEFAULT_RATE_HZ,
    stations: Mapping[str, str] | None = None,
) -> TrackerStream:
    """Read a Liberty binary (F1) log; parameters and result as :func:`read_liberty_ascii`.

    Each station record is an 8-byte header (``'L' 'Y'``, uint8 station, uint8
    init command, uint8 error, uint8 reserved, little-endian uint16 payload
    size) and the items as little-endian float32 (uint32 for frame and
    timestamp, int32 for distortion).

    Raises
    ------
    LogParseError
        With ``line=None``; ``expected`` names the record number and byte
        offset of the first bad record (sync bytes, payload size, truncation).
    """
    _check_format(path, fields, units, rate_hz)
    records = _binary.decode_records(path, read_bytes(path), fields)
    locate = _binary.locator(_binary.record_dtype(fields))
    station = records[:, 0]
    bad = np.flatnonzero((station < 1) | (station > MAX_STATION))
    if bad.size:
        raise LogParseError(
            path,
            None,
            f"a station number 1..{MAX_STATION} in {locate(int(bad[0]))[1]}",
            str(int(station[bad[0]])),
        )
    return _to_stream(path, records, fields, units, rate_hz, stations, locate)
