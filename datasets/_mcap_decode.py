"""Reading the records of an MCAP session for :mod:`datasets.mcap_io`.

The records come from the mcap library's reader. Each message is decoded by
``msgspec`` straight into the typed records below (a few C calls per
message, checked against the schema as it goes), then the numbers go into
arrays through ``operator.attrgetter`` and ``numpy.fromiter``. The first
message that does not fit (another writer's layout, damage) is named, with
what does not fit: msgspec's reason and the field's path in the message, or
the count that is off.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from itertools import chain
from operator import attrgetter
from typing import IO, Annotated, Any

import msgspec
import numpy as np
from mcap.reader import make_reader

#: Topic -> log times (ns) and message data, in log-time order.
Messages = dict[str, tuple[list[int], list[bytes]]]

# An integer field is read into int64 arrays: a larger one is a shape error
# naming the field, not an OverflowError from numpy.
_Int = Annotated[int, msgspec.Meta(ge=-(2**63), le=2**63 - 1)]


# The parts of the messages the session needs (other fields are ignored); a
# number field may be null (NaN, in files written before the Foxglove
# layout), every other field is required unless it has a default. gc=False:
# the records hold no cycles, so the garbage collector need not walk them.
class _Vector(msgspec.Struct, gc=False):
    x: float | None
    y: float | None
    z: float | None


class _Quaternion(msgspec.Struct, gc=False):
    x: float | None
    y: float | None
    z: float | None
    w: float | None


class _Pose(msgspec.Struct, gc=False):
    position: _Vector
    orientation: _Quaternion


class _PosesInFrame(msgspec.Struct, gc=False):
    poses: list[_Pose]
    missing: list[_Int] = msgspec.field(default_factory=list)  # stations left out


class _GloveSample(msgspec.Struct, gc=False):
    raw: list[_Int]
    angles: list[float | None] | None = None  # left out when not measured


class _TactileFrame(msgspec.Struct, gc=False):
    rows: _Int
    cols: _Int
    pressure_kpa: list[float | None]
    total_force_n: float | None
    blanked: list[_Int] = msgspec.field(default_factory=list)  # cells that read NaN


class _Point(msgspec.Struct, gc=False):
    x: float | None
    y: float | None


class _Box(msgspec.Struct, gc=False):
    x: float | None
    y: float | None
    w: float | None
    h: float | None


# A point or box left out (or null, in files of format 1 before the Foxglove fix): unknown.
class _HandTrack(msgspec.Struct, gc=False):
    lost: bool
    center: _Point | None = None
    box: _Box | None = None
    predicted: _Point | None = None


class _ObjectDetection(msgspec.Struct, gc=False):
    inliers: _Int
    center: _Point | None = None
    corners: list[_Point] | None = None


_POSITION = attrgetter("position.x", "position.y", "position.z")
_ORIENTATION = attrgetter("orientation.w", "orientation.x", "orientation.y", "orientation.z")


class MessageShapeError(ValueError):
    """A message does not have the shape of its topic's schema."""

    def __init__(self, index: int, expected: str) -> None:
        self.index = index
        super().__init__(expected)


def read_records(
    stream: IO[bytes],
) -> tuple[str, dict[str, str], dict[str, dict[str, str]], Messages]:
    """Profile, ``session`` metadata, channel metadata and messages by topic.

    Raises whatever the mcap library raises for a damaged file; the caller
    maps that to DatasetError.
    """
    reader = make_reader(stream)
    profile = reader.get_header().profile
    metadata: dict[str, str] = {}
    for entry in reader.iter_metadata():
        if entry.name == "session":
            metadata = dict(entry.metadata)
    messages: Messages = {}
    channel_meta: dict[str, dict[str, str]] = {}
    summary = reader.get_summary()
    # Channels without messages (an empty stream) are listed only in the summary.
    for channel in summary.channels.values() if summary is not None else ():
        channel_meta[channel.topic] = dict(channel.metadata)
        messages[channel.topic] = ([], [])
    by_channel: dict[int, tuple[list[int], list[bytes]]] = {}
    for _, channel, message in reader.iter_messages(log_time_order=False):
        if channel.id not in by_channel:
            channel_meta[channel.topic] = dict(channel.metadata)
            by_channel[channel.id] = messages.setdefault(channel.topic, ([], []))
        times, blobs = by_channel[channel.id]
        times.append(message.log_time)
        blobs.append(message.data)
    for topic, (times, blobs) in messages.items():
        if any(a > b for a, b in zip(times, times[1:], strict=False)):
            order = sorted(range(len(times)), key=times.__getitem__)
            messages[topic] = ([times[i] for i in order], [blobs[i] for i in order])
    return profile, metadata, channel_meta, messages


def _records(blobs: Sequence[bytes], record: Any, expected: str) -> list[Any]:
    """Every message decoded as ``record``; the first that does not fit is named."""
    decode = msgspec.json.Decoder(record).decode
    records = []
    for i, blob in enumerate(blobs):
        try:
            records.append(decode(blob))
        except msgspec.ValidationError as exc:
            raise MessageShapeError(i, f"{expected}; {exc}") from None
        except msgspec.DecodeError as exc:
            raise MessageShapeError(i, f"JSON ({exc})") from None
    return records


def _floats(values: Iterable[Any], shape: tuple[int, ...]) -> np.ndarray:
    """``values`` (floats, ints or None for NaN) as a float array of ``shape``."""
    flat = list(values)
    return np.fromiter(flat, float, len(flat)).reshape(shape)


def decode_tracker(blobs: Sequence[bytes], stations: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, stations, 3) and quaternions ``(w, x, y, z)`` (n, stations, 4)."""
    records = _records(blobs, _PosesInFrame, "poses of position {x,y,z}, orientation {x,y,z,w}")
    present = np.ones((len(records), stations), dtype=bool)
    for i, record in enumerate(records):
        skipped = record.missing
        if skipped:
            if len(set(skipped)) != len(skipped) or not all(0 <= k < stations for k in skipped):
                raise MessageShapeError(
                    i, f"missing: distinct station indices in 0..{stations - 1}")
            present[i, skipped] = False
        if len(record.poses) != stations - len(skipped):
            raise MessageShapeError(i, f"{stations - len(skipped)} poses (less the missing), "
                                       f"found {len(record.poses)}")
    poses = list(chain.from_iterable(r.poses for r in records))
    positions = np.full((len(records), stations, 3), np.nan)
    orientations = np.full((len(records), stations, 4), np.nan)
    positions[present] = _floats(chain.from_iterable(map(_POSITION, poses)), (len(poses), 3))
    orientations[present] = _floats(chain.from_iterable(map(_ORIENTATION, poses)),
                                    (len(poses), 4))
    return positions, orientations


def decode_glove(blobs: Sequence[bytes], sensors: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Raw flexure (n, sensors) int64 and angles (n, sensors) rad or None."""
    n = len(blobs)
    records = _records(blobs, _GloveSample, f"raw with {sensors} integers")
    for i, record in enumerate(records):
        if len(record.raw) != sensors or (
                record.angles is not None and len(record.angles) != sensors):
            raise MessageShapeError(i, f"raw (and angles) of {sensors} values")
    raw_values = np.array([r.raw for r in records], dtype=np.int64).reshape(n, sensors)
    measured = [r.angles is not None for r in records]
    if not any(measured):
        return raw_values, None
    # A sample whose angles were not measured leaves them out: NaN.
    angle_values = np.full((n, sensors), np.nan)
    angle_values[measured] = _floats(
        chain.from_iterable(r.angles for r in records if r.angles is not None),
        (sum(measured), sensors))
    return raw_values, angle_values


def decode_tactile(blobs: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """Pressure (n, rows, cols) kPa (NaN where blanked) and total force (n,) N."""
    n = len(blobs)
    if n == 0:
        return np.zeros((0, 0, 0)), np.zeros(0)
    records = _records(blobs, _TactileFrame, "rows, cols, pressure_kpa, blanked and total_force_n")
    rows, cols = records[0].rows, records[0].cols
    if rows < 0 or cols < 0:
        raise MessageShapeError(0, "rows and cols >= 0")
    cells = rows * cols
    for i, record in enumerate(records):
        if record.rows != rows or record.cols != cols:
            raise MessageShapeError(i, f"{rows} x {cols} sensels in every frame")
        if len(record.pressure_kpa) != cells:
            raise MessageShapeError(i, f"{cells} pressures, found {len(record.pressure_kpa)}")
        if not all(0 <= k < cells for k in record.blanked):
            raise MessageShapeError(i, f"blanked cell indices in 0..{cells - 1}")
    pressure = _floats(chain.from_iterable(r.pressure_kpa for r in records), (n, cells))
    for i, record in enumerate(records):
        if record.blanked:
            pressure[i, record.blanked] = np.nan
    return pressure.reshape(n, rows, cols), _floats((r.total_force_n for r in records), (n,))


def _xy(point: Any, keys: str = "xy") -> list[Any]:
    """A point's or a box's values; NaN for a point left out (unknown)."""
    return [None] * len(keys) if point is None else [getattr(point, k) for k in keys]


def decode_hand_tracks(
    blobs: Sequence[bytes],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centre (n, 2), box (n, 4), predicted (n, 2) and lost (n,) from HandTrack messages."""
    records = _records(blobs, _HandTrack, "center, box, predicted and lost")
    for i, record in enumerate(records):
        box = record.box
        if box is not None and any(v is not None and v < 0 for v in (box.w, box.h)):
            raise MessageShapeError(i, f"a box of width and height >= 0, found {box.w} x {box.h}")
    n = len(records)
    return (_floats(chain.from_iterable(_xy(r.center) for r in records), (n, 2)),
            _floats(chain.from_iterable(_xy(r.box, "xywh") for r in records), (n, 4)),
            _floats(chain.from_iterable(_xy(r.predicted) for r in records), (n, 2)),
            np.array([r.lost for r in records], dtype=bool).reshape(n))


def decode_object_detections(blobs: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre (n, 2), corners (n, 4, 2) and inliers (n,) from ObjectDetection messages."""
    records = _records(blobs, _ObjectDetection, "center, corners and inliers")
    for i, record in enumerate(records):
        if record.corners is not None and len(record.corners) != 4:
            raise MessageShapeError(i, "4 corners")
    n = len(records)
    corners = (_xy(None) * 4 if r.corners is None else chain.from_iterable(map(_xy, r.corners))
               for r in records)
    return (_floats(chain.from_iterable(_xy(r.center) for r in records), (n, 2)),
            _floats(chain.from_iterable(corners), (n, 4, 2)),
            np.array([r.inliers for r in records], dtype=np.int64).reshape(n))
