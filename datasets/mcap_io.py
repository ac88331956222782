"""One session per MCAP file (docs/formats.md#mcap-sessions): writing and reading.

Layout
------
Header profile ``prehension``; zstd-compressed chunks; JSON messages with
``jsonschema`` schemas (:mod:`datasets.schemas`, :mod:`datasets.foxglove_schemas`)
that Foxglove parses, interleaved in log-time order. ``log_time`` and
``publish_time`` are integer nanoseconds since the Unix epoch: the recording's
start (:mod:`datasets.recording_time`) plus ``round(t * 1e9)``; the message
``timestamp`` holds the same instant as ``{sec, nsec}``. Times therefore come
back rounded to the nanosecond; every other value is written as the shortest
``repr`` of its float64 and comes back bit for bit. A NaN sample is left out
of its message (with a flag: ``missing``, ``blanked``, ``lost``, ``found``)
and read back as NaN; infinities cannot be written.

Topics and their channel metadata:

- ``/tracker`` (``foxglove.PosesInFrame``): ``stations`` (comma-joined roles in
  pose order), ``frame`` (``session`` or ``file``).
- ``/tf`` (``foxglove.FrameTransforms``): the tracker frame to one frame per
  station, named by role, and to ``object`` (a fixed object position), at
  most 50 Hz (``stride``: every k-th tracker frame).
- ``/scene`` (``foxglove.SceneUpdate``): the object (a cylinder in the
  ``object`` frame), the hand path (a line strip) and ground-truth event
  positions (spheres), once at the start.
- ``/glove`` (``prehension.GloveSample``): ``sensor_names`` (comma-joined).
- ``/tactile`` (``prehension.TactileFrame``): ``sensel_area_m2`` (repr float).
- ``/camera/hand`` (``prehension.HandTrack``), ``/camera/object``
  (``prehension.ObjectDetection``) and ``/camera/annotations``
  (``foxglove.ImageAnnotations``: hand window, forecast, object outline),
  one message each per video frame: ``image_size`` (``"w,h"``);
  ``/camera/image`` (``foxglove.CompressedImage``, ``format``, ``stride``)
  and ``/camera/calibration`` (``foxglove.CameraCalibration``) when given.
- ``/phases`` (``prehension.Phase``), ``/events`` (``foxglove.Log``) and
  ``/posterior`` (``prehension.Posterior``, ``classes`` and ``fields``: JSON
  lists of the class names and their message fields): derived records.

The metadata record named ``session`` maps strings to strings:

- ``name``: the session name; ``format_version``: ``"1"``;
- ``label.<key>``: one entry per label (``label.task``, ``label.subject``, ...);
- ``source.<key>``: one entry per source item (``source.tracker``, ...);
- ``truth_phases``: JSON list of ``{"name", "start", "end"}`` (seconds);
- ``truth_events``: JSON list of ``{"name", "t", "position"}`` (``t`` null
  when unknown, ``position`` ``[x, y, z]`` or null);
- ``object_position``: JSON ``[x, y, z]``, only when known;
- ``time_origin_ns``: the session time of ``log_time`` 0 in nanoseconds from
  the trigger (minus the start since the epoch; lower when a device started
  before the trigger), left out when 0; reading adds it to every log time.
"""

from __future__ import annotations

import base64
import io
import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer

from datasets import _mcap_decode as codec
from datasets._mcap_decode import read_records
from datasets._mcap_encode import encode_session
from datasets.derived import CameraFrames, CameraModel, Derived
from datasets.errors import DatasetError, SessionFormatError
from datasets.fields import truth_from_json, truth_to_json
from datasets.output import atomic_write
from datasets.recording_time import start_time_ns
from datasets.schemas import PROFILE, TOPIC_SCHEMAS, posterior_schema
from datasets.session import (
    CameraStream,
    GloveStream,
    Session,
    TactileStream,
    TrackerStream,
)

#: Version of the metadata key scheme above.
FORMAT_VERSION = "1"


def write_session_mcap(session: Session, path: str | Path, derived: Derived | None = None) -> None:
    """Write ``session`` (and what was derived from it) to one MCAP file.

    Parameters
    ----------
    session : Session
        Its ``source["start_time"]`` (:mod:`datasets.recording_time`) dates
        the log times; without one they count from the Unix epoch.
    path : path-like
        The ``.mcap`` file to create or replace (atomically).
    derived : Derived, optional
        Phases, events, classifier steps and decision, video frames and
        camera model, each written to its topic (:class:`datasets.derived.Derived`).

    Raises
    ------
    DatasetError
        When a value cannot be written (an infinite sample, a non-string
        label, a ``start_time`` that is not ISO 8601); no file is left behind.
    """
    target = Path(path)
    derived = derived or Derived()
    try:
        start = start_time_ns(session)
    except ValueError:
        raise SessionFormatError(target, "source.start_time",
                                 "an ISO 8601 date and time") from None
    try:
        origin, topics = encode_session(session, derived, start or 0)
    except ValueError as exc:
        raise DatasetError(f"{target}: cannot write session {session.name!r}: {exc}") from None
    metadata = _session_metadata(session, target)
    if origin != 0:
        metadata["time_origin_ns"] = str(origin)
    # Interleave the topics in log-time order so that players can stream them.
    order = sorted(
        (t, rank, i) for rank, (_, ns, _) in enumerate(topics.values()) for i, t in enumerate(ns)
    )
    classes = list(derived.posteriors[0].probabilities) if derived.posteriors else []
    with atomic_write(target, "wb") as handle:
        writer = Writer(handle, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library="prehension")
        channel_ids: list[int] = []
        blobs: list[list[bytes]] = []
        for topic, (channel_meta, _, data) in topics.items():
            schema = posterior_schema(classes) if topic == "/posterior" else TOPIC_SCHEMAS[topic]
            schema_id = writer.register_schema(
                name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
            )
            channel_ids.append(writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id, metadata=channel_meta
            ))
            blobs.append(data)
        for log_time, rank, i in order:
            writer.add_message(
                channel_id=channel_ids[rank], log_time=log_time, data=blobs[rank][i],
                publish_time=log_time,
            )
        writer.add_metadata("session", metadata)
        writer.finish()


def read_session_mcap(path: str | Path) -> Session:
    """Read the session stored in an MCAP file written by :func:`write_session_mcap`.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Session
        Same sample counts and values as written (times to the nanosecond).

    Raises
    ------
    DatasetError
        When the file cannot be read, is not an MCAP file, is truncated, has
        another profile than ``prehension``, or holds a message that does not
        match its topic's schema.
    """
    contents = _read_contents(Path(path))
    return _build_session(contents)


def read_camera_extras(path: str | Path) -> tuple[CameraFrames | None, CameraModel | None]:
    """The video frames (``/camera/image``) and camera model (``/camera/calibration``)
    that ``track -o`` stored beside a camera session, to carry into a session
    derived from it (``segment -o``, ``classify -o``); None for what it lacks.

    Raises
    ------
    DatasetError
        As :func:`read_session_mcap`, and for a frame or calibration message
        that is not what its schema says.
    """
    contents = _read_contents(Path(path))
    frames = None
    if contents.has("/camera/image"):
        blobs = []
        for index, raw in enumerate(contents.messages["/camera/image"][1]):
            try:
                blobs.append(base64.b64decode(json.loads(raw)["data"], validate=True))
            except (ValueError, KeyError, TypeError) as exc:
                raise _bad_message(contents.path, "/camera/image", index, exc) from None
        try:
            stride = int(contents.channel("/camera/image", "stride"))
        except ValueError:
            raise SessionFormatError(contents.path, "/camera/image.metadata.stride",
                                     "an integer") from None
        frames = CameraFrames(contents.times("/camera/image"), blobs,
                              contents.channel("/camera/image", "format"), stride)
    model = None
    if contents.has("/camera/calibration"):
        try:
            calib = json.loads(contents.messages["/camera/calibration"][1][0])
            model = CameraModel(
                int(calib["width"]), int(calib["height"]),
                np.asarray(calib["K"], dtype=float).reshape(3, 3),
                np.asarray(calib["P"], dtype=float).reshape(3, 4),
                np.asarray(calib["R"], dtype=float).reshape(3, 3),
                np.asarray(calib["D"], dtype=float))
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            raise _bad_message(contents.path, "/camera/calibration", 0, exc) from None
    return frames, model


def _utf8(text: str) -> str:
    """``text`` as MCAP can hold it (UTF-8): the bytes of a file name that is not
    UTF-8 (which Python keeps as lone surrogates) become U+FFFD."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        try:
            raw = text.encode("utf-8", "surrogateescape")
        except UnicodeEncodeError:
            raw = text.encode("utf-8", "surrogatepass")
        return raw.decode("utf-8", "replace")
    return text


def _session_metadata(session: Session, path: Path) -> dict[str, str]:
    """The ``session`` metadata record (see the module docstring)."""
    meta = {"name": _utf8(session.name), "format_version": FORMAT_VERSION}
    for prefix, values in (("label.", session.labels), ("source.", session.source)):
        for key, value in values.items():
            if not isinstance(value, str):
                raise SessionFormatError(path, f"{prefix}{key}", "a string")
            meta[_utf8(prefix + key)] = _utf8(value)
    truth = truth_to_json(session)
    meta["truth_phases"] = json.dumps(truth.get("phases", []))
    meta["truth_events"] = json.dumps(truth.get("events", []))
    if "object_position" in truth:
        meta["object_position"] = json.dumps(truth["object_position"])
    return meta


@dataclass(frozen=True)
class _Contents:
    """The raw records of one MCAP session file, by topic."""

    path: Path
    metadata: dict[str, str]
    channel_meta: dict[str, dict[str, str]]
    messages: dict[str, tuple[list[int], list[bytes]]]
    origin_ns: int

    def has(self, topic: str) -> bool:
        return topic in self.messages

    def times(self, topic: str) -> np.ndarray:
        ns = self.messages.get(topic, ([], []))[0]
        return (np.asarray(ns, dtype=np.int64) + self.origin_ns) / 1e9

    def channel(self, topic: str, key: str) -> str:
        try:
            return self.channel_meta[topic][key]
        except KeyError:
            raise SessionFormatError(self.path, f"{topic}.metadata.{key}",
                                     "a channel metadata entry") from None


def _bad_message(path: Path, topic: str, index: int, exc: BaseException) -> DatasetError:
    schema = TOPIC_SCHEMAS.get(topic, {}).get("title", "its schema")
    return SessionFormatError(path, f"{topic} message {index}", f"a {schema} ({exc})")


def _read_contents(path: Path) -> _Contents:
    """Read header, metadata, channels and messages, mapping every failure to DatasetError."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        profile, metadata, channels, messages = read_records(io.BytesIO(data))
    except (McapError, struct.error, EOFError, ValueError, KeyError, zstandard.ZstdError,
            UnicodeDecodeError, StopIteration) as exc:
        raise DatasetError(
            f"{path}: expected an MCAP session file (profile {PROFILE!r}), "
            f"could not read it: {exc}"
        ) from None
    if profile != PROFILE:
        raise SessionFormatError(path, "header.profile", f"{PROFILE!r}, found {profile!r}")
    try:
        origin = int(metadata.get("time_origin_ns", "0"))
    except ValueError:
        raise SessionFormatError(path, "session.time_origin_ns", "an integer") from None
    return _Contents(path, metadata, channels, messages, origin)


def _build_session(contents: _Contents) -> Session:
    """Turn the decoded records into a Session."""
    path, meta = contents.path, contents.metadata
    if "name" not in meta:
        raise SessionFormatError(path, "session metadata", "a 'session' record with a 'name'")
    labels = {k[6:]: v for k, v in meta.items() if k.startswith("label.")}
    source = {k[7:]: v for k, v in meta.items() if k.startswith("source.")}
    fields = ("session.truth_phases", "session.truth_events", "session.object_position")
    truth = []
    for name in fields:
        key = name.removeprefix("session.")
        try:
            truth.append(json.loads(meta[key]) if key in meta else None)
        except ValueError:
            raise SessionFormatError(path, name, "JSON") from None
    phases, events, object_position = truth_from_json(path, truth[0], truth[1], truth[2], fields)
    return Session(
        name=meta["name"],
        labels=labels,
        tracker=_tracker(contents) if contents.has("/tracker") else None,
        glove=_glove(contents) if contents.has("/glove") else None,
        tactile=_tactile(contents) if contents.has("/tactile") else None,
        camera=_camera(contents) if contents.has("/camera/hand") else None,
        truth_phases=phases,
        truth_events=events,
        object_position=object_position,
        source=source,
    )


def _tracker(contents: _Contents) -> TrackerStream:
    stations_text = contents.channel("/tracker", "stations")
    stations = tuple(stations_text.split(",")) if stations_text else ()
    frame = contents.channel_meta["/tracker"].get("frame", "session")
    blobs = contents.messages["/tracker"][1]
    try:
        positions, orientations = codec.decode_tracker(blobs, len(stations))
    except codec.MessageShapeError as exc:
        raise _bad_message(contents.path, "/tracker", exc.index, exc) from None
    return TrackerStream(contents.times("/tracker"), positions, orientations, stations, frame)


def _glove(contents: _Contents) -> GloveStream:
    names_text = contents.channel("/glove", "sensor_names")
    names = tuple(names_text.split(",")) if names_text else ()
    try:
        raw, angles = codec.decode_glove(contents.messages["/glove"][1], len(names))
    except codec.MessageShapeError as exc:
        raise _bad_message(contents.path, "/glove", exc.index, exc) from None
    return GloveStream(contents.times("/glove"), raw, names, angles)


def _tactile(contents: _Contents) -> TactileStream:
    try:
        area = float(contents.channel("/tactile", "sensel_area_m2"))
    except ValueError:
        raise SessionFormatError(contents.path, "/tactile.metadata.sensel_area_m2",
                                 "a number") from None
    try:
        pressure, force = codec.decode_tactile(contents.messages["/tactile"][1])
    except codec.MessageShapeError as exc:
        raise _bad_message(contents.path, "/tactile", exc.index, exc) from None
    return TactileStream(contents.times("/tactile"), pressure, force, area)


def _camera(contents: _Contents) -> CameraStream:
    size = contents.channel("/camera/hand", "image_size")
    try:
        width, height = (int(v) for v in size.split(","))
    except ValueError:
        width = height = -1
    if width < 0 or height < 0:
        raise SessionFormatError(contents.path, "/camera/hand.metadata.image_size",
                                 f"'w,h', two integers >= 0, found {size!r}")
    hand = contents.messages.get("/camera/hand", ([], []))[1]
    objects = contents.messages.get("/camera/object", ([], []))[1]
    if len(objects) != len(hand):
        raise SessionFormatError(contents.path, "/camera/object",
                                 f"one message per /camera/hand frame ({len(hand)})")
    try:
        track = codec.decode_hand_tracks(hand)
    except codec.MessageShapeError as exc:
        raise _bad_message(contents.path, "/camera/hand", exc.index, exc) from None
    try:
        center, corners, inliers = codec.decode_object_detections(objects)
    except codec.MessageShapeError as exc:
        raise _bad_message(contents.path, "/camera/object", exc.index, exc) from None
    return CameraStream(
        contents.times("/camera/hand"), *track, center, corners, inliers, (width, height)
    )
