"""Raw session folders: ``session.json`` plus one log per device.

The layout is in docs/formats.md#raw-session-folders.

``session.json`` holds the labels at the top level (``subject``, ``task``,
``grasp``, ``object``, ``trial``; any other top-level string or number is a
label too) and one block per device::

    "polhemus":   {"file": "polhemus.txt", "format": "ascii" | "binary",
                   "units": "in" | "cm", "rate_hz": 240,
                   "fields": ["frame", "position", "euler"],
                   "stations": {"1": "thumb", ...}, "frame": "polhemus"}
    "cyberglove": {"file": "cyberglove.txt", "sensors": 22, "rate_hz": 100}
    "tekscan":    {"file": "tekscan.csv"}

Every block may give ``"start_offset_s"``, added to that device's times (all
logs otherwise start at the trigger, t = 0). Only ``polhemus`` is required: a
session needs a hand trajectory. Defaults: ``format`` ascii, ``units`` in,
``rate_hz`` 240, ``fields`` frame/position/euler, ``frame`` polhemus,
``sensors`` 22.

An optional top-level ``"start_time"`` (ISO 8601, e.g.
``"2026-03-01T10:00:00Z"``; UTC when no zone is given) dates the recording
(:mod:`datasets.recording_time`); without it, the tracker log's modification
time minus the recording's duration does.

Prehension extension, ignored when absent: a top-level ``"truth"`` object
with ``"phases"`` (list of ``{"name", "start", "end"}``, seconds),
``"events"`` (list of ``{"name", "t", "position"}``; ``t`` null when unknown,
``position`` ``[x, y, z]`` metres in the session frame or null) and
``"object_position"`` (``[x, y, z]``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from datasets import _folder_json as fj
from datasets.cyberglove import read_cyberglove, write_cyberglove
from datasets.errors import DatasetError, LogParseError, SessionFormatError
from datasets.fields import truth_from_json, truth_to_json
from datasets.liberty import (
    DEFAULT_FIELDS,
    DEFAULT_RATE_HZ,
    read_liberty_ascii,
    read_liberty_binary,
    write_liberty_ascii,
)
from datasets.output import OutputPlan
from datasets.recording_time import (
    START_FROM_KEY,
    START_KEY,
    dated_by_file,
    format_start_time,
    parse_start_time,
)
from datasets.session import (
    GloveStream,
    Session,
    TactileStream,
    TrackerStream,
)
from datasets.tekscan import read_tekscan, write_tekscan

#: The description file every raw session folder holds.
SESSION_FILE = "session.json"
#: Top-level keys that are not labels.
DEVICE_KEYS = ("polhemus", "cyberglove", "tekscan")
RESERVED_KEYS = (*DEVICE_KEYS, "truth", START_KEY)
#: File names :func:`write_raw_folder` gives each log.
LOG_NAMES = {"polhemus": "polhemus.txt", "cyberglove": "cyberglove.txt", "tekscan": "tekscan.csv"}

_Path = str | os.PathLike[str]


def is_raw_folder(path: _Path) -> bool:
    """Whether ``path`` is a folder holding ``session.json``."""
    return (Path(path) / SESSION_FILE).is_file()


def read_raw_folder(folder: _Path) -> Session:
    """Read a raw session folder (docs/formats.md#raw-session-folders).

    Parameters
    ----------
    folder : path-like
        The folder holding ``session.json`` and the device logs.

    Returns
    -------
    Session
        Named after the folder; labels as strings; ``tracker`` (always),
        ``glove`` and ``tactile`` when their blocks are present, each with its
        ``start_offset_s`` added to its times; ``source`` naming the device
        files, formats, units and rates.

    Raises
    ------
    DatasetError
        No ``session.json``; ``LogParseError`` for broken JSON (line and
        column); ``SessionFormatError`` for a field of the wrong type or
        value, a device file that does not exist, or no ``polhemus`` block;
        the device readers' errors for a damaged log.
    """
    root = Path(folder)
    path = root / SESSION_FILE
    if not path.is_file():
        what = "folder" if root.is_dir() else "existing folder"
        raise DatasetError(f"{root}: expected a raw session {what} holding {SESSION_FILE}")
    doc = _load_json(path)
    labels = fj.labels(path, doc, RESERVED_KEYS)
    source: dict[str, str] = {}
    if "polhemus" not in doc:
        raise SessionFormatError(path, "polhemus", "a tracker block (a session needs a hand "
                                                   "trajectory)")
    tracker = _read_polhemus(root, path, fj.block(path, doc, "polhemus"), source)
    glove = None
    if "cyberglove" in doc:
        glove = _read_cyberglove(root, path, fj.block(path, doc, "cyberglove"), source)
    tactile = None
    if "tekscan" in doc:
        tactile = _read_tekscan(root, path, fj.block(path, doc, "tekscan"), source)
    truth = {} if doc.get("truth") is None else doc["truth"]
    if not isinstance(truth, dict):
        raise SessionFormatError(path, "truth", "an object with phases, events, object_position")
    phases, events, object_position = truth_from_json(
        path, truth.get("phases"), truth.get("events"), truth.get("object_position"))
    if START_KEY in doc:
        start = doc[START_KEY]
        try:
            start_ns = parse_start_time(start) if isinstance(start, str) else None
        except ValueError:
            start_ns = None
        if start_ns is None:
            raise SessionFormatError(path, START_KEY, "an ISO 8601 date and time "
                                     "(e.g. 2026-03-01T10:00:00Z), found " + json.dumps(start))
        source[START_KEY] = format_start_time(start_ns)
        source[START_FROM_KEY] = SESSION_FILE
    session = Session(
        name=root.resolve().name, labels=labels, tracker=tracker, glove=glove, tactile=tactile,
        truth_phases=phases, truth_events=events, object_position=object_position,
        source=source,
    )
    return dated_by_file(session, root / source["tracker"])


def _load_json(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read: {exc}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        lines = text.splitlines()
        # a file cut short fails past its last line: show the end of the file
        found = lines[exc.lineno - 1] if exc.lineno <= len(lines) else "the end of the file"
        raise LogParseError(path, exc.lineno, f"JSON ({exc.msg} at column {exc.colno})",
                            found.strip()) from None
    if not isinstance(doc, dict):
        raise SessionFormatError(path, "(top level)", "a JSON object")
    return doc


def _log_file(root: Path, path: Path, block: Mapping[str, Any], device: str) -> Path:
    name = fj.string(path, block, device, "file")
    log = root / name
    if not log.is_file():
        raise SessionFormatError(path, f"{device}.file",
                                 f"an existing file; {name!r} is not in {root}")
    return log


def _offset(t: Any, offset: float) -> Any:
    return t + offset if offset else t


def _read_polhemus(
    root: Path, path: Path, block: Mapping[str, Any], source: dict[str, str]
) -> TrackerStream:
    fmt = fj.choice(path, block, "polhemus", "format", ("ascii", "binary"), "ascii")
    units = fj.choice(path, block, "polhemus", "units", ("in", "cm"), "in")
    rate = fj.number(path, block, "polhemus", "rate_hz", DEFAULT_RATE_HZ, positive=True)
    fields = fj.fields(path, block, DEFAULT_FIELDS)
    stations = fj.stations(path, block)
    fj.choice(path, block, "polhemus", "frame", ("polhemus",), "polhemus")
    offset = fj.number(path, block, "polhemus", "start_offset_s", 0.0)
    log = _log_file(root, path, block, "polhemus")
    reader = read_liberty_ascii if fmt == "ascii" else read_liberty_binary
    stream = reader(log, fields=fields, units=units, rate_hz=rate, stations=stations)
    source.update({"tracker": log.name, "tracker.format": f"liberty-{fmt}",
                   "tracker.units": units, "tracker.rate_hz": fj.text(rate),
                   "tracker.fields": ",".join(fields)})
    return TrackerStream(_offset(stream.t, offset), stream.positions, stream.orientations,
                         stream.stations, stream.frame)


def _read_cyberglove(
    root: Path, path: Path, block: Mapping[str, Any], source: dict[str, str]
) -> GloveStream:
    sensors = fj.choice(path, block, "cyberglove", "sensors", (18, 22), 22)
    offset = fj.number(path, block, "cyberglove", "start_offset_s", 0.0)
    log = _log_file(root, path, block, "cyberglove")
    stream = read_cyberglove(log, sensors=sensors)
    source.update({"glove": log.name, "glove.format": "cyberglove-ascii",
                   "glove.sensors": str(sensors)})
    if "rate_hz" in block:
        rate = fj.number(path, block, "cyberglove", "rate_hz", 0.0, positive=True)
        source["glove.rate_hz"] = fj.text(rate)
    return GloveStream(_offset(stream.t, offset), stream.raw, stream.sensor_names, stream.angles)


def _read_tekscan(
    root: Path, path: Path, block: Mapping[str, Any], source: dict[str, str]
) -> TactileStream:
    offset = fj.number(path, block, "tekscan", "start_offset_s", 0.0)
    log = _log_file(root, path, block, "tekscan")
    stream = read_tekscan(log)
    source.update({"tactile": log.name, "tactile.format": "tekscan-ascii"})
    return TactileStream(_offset(stream.t, offset), stream.pressure_kpa, stream.total_force_n,
                         stream.sensel_area_m2)


def write_raw_folder(session: Session, folder: _Path) -> None:
    """Write ``session`` as a raw session folder (inverse of :func:`read_raw_folder`).

    Writes ``session.json`` and ``polhemus.txt`` (ASCII, inches, frames from 0),
    ``cyberglove.txt`` and ``tekscan.csv`` for the streams present (see
    :func:`raw_folder_files`) through one :class:`datasets.output.OutputPlan`:
    they appear all together or not at all. Those files replace the ones of
    an existing folder; any other file in it (a user's ``notes.txt``) stays.

    Parameters
    ----------
    session : Session
        Needs a tracker stream in the session frame. Camera streams, glove
        angles and the session name (the folder's name is used) are not part
        of the raw format and are not written.
    folder : path-like

    Liberty and Tekscan logs count time from their first frame, so the
    stream's first time is subtracted from theirs and recorded as their
    ``start_offset_s``; the glove's times are written as they are.

    Raises
    ------
    DatasetError
        No tracker, a tracker in a file's own frame or with NaN samples, or a label that
        clashes with a device key.
    """
    target = Path(folder)
    tracker = session.tracker
    if tracker is None or tracker.samples == 0:
        raise DatasetError(f"{target}: session {session.name!r} has no tracker samples; "
                           "a raw folder needs a hand trajectory")
    if tracker.frame != "session":
        raise DatasetError(f"{target}: session {session.name!r} has a tracker in its file's "
                           "own frame; a Polhemus log holds session-frame poses only")
    if not (np.isfinite(tracker.positions).all() and np.isfinite(tracker.orientations).all()):
        raise DatasetError(f"{target}: session {session.name!r} has missing (NaN) tracker "
                           "samples; a Liberty log cannot hold them")
    clash = [k for k in session.labels if k in RESERVED_KEYS]
    if clash:
        raise SessionFormatError(target / SESSION_FILE, clash[0],
                                 "a label name other than " + ", ".join(RESERVED_KEYS))
    doc: dict[str, Any] = dict(session.labels)
    plan = OutputPlan(overwrite=True)
    for name in raw_folder_files(session):
        plan.add(target / name)
    with plan:
        tmp = plan.stage_folder(target)
        offset = float(tracker.t[0])
        fields = list(DEFAULT_FIELDS)
        rate = _nice_rate(tracker.rate_hz) if tracker.samples > 1 else DEFAULT_RATE_HZ
        shifted = TrackerStream(tracker.t - offset, tracker.positions, tracker.orientations,
                                tracker.stations, tracker.frame)
        write_liberty_ascii(shifted, tmp / LOG_NAMES["polhemus"], fields=fields, rate_hz=rate)
        doc["polhemus"] = {
            "file": LOG_NAMES["polhemus"], "format": "ascii", "units": "in", "rate_hz": rate,
            "fields": fields,
            "stations": {str(i + 1): role for i, role in enumerate(tracker.stations)},
            "frame": "polhemus", **_offset_entry(offset),
        }
        if session.glove is not None:
            glove = session.glove
            write_cyberglove(glove, tmp / LOG_NAMES["cyberglove"])
            doc["cyberglove"] = {"file": LOG_NAMES["cyberglove"],
                                 "sensors": int(glove.raw.shape[1])}
            if glove.samples > 1:
                doc["cyberglove"]["rate_hz"] = _nice_rate(glove.rate_hz)
        if session.tactile is not None and session.tactile.samples:
            tactile = session.tactile
            offset = float(tactile.t[0])
            write_tekscan(TactileStream(tactile.t - offset, tactile.pressure_kpa,
                                        tactile.total_force_n, tactile.sensel_area_m2),
                          tmp / LOG_NAMES["tekscan"])
            doc["tekscan"] = {"file": LOG_NAMES["tekscan"], **_offset_entry(offset)}
        if START_KEY in session.source:
            doc[START_KEY] = session.source[START_KEY]
        truth = truth_to_json(session)
        if truth:
            doc["truth"] = truth
        (tmp / SESSION_FILE).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


def raw_folder_files(session: Session | None = None) -> tuple[str, ...]:
    """The files :func:`write_raw_folder` writes for ``session``.

    Parameters
    ----------
    session : Session, optional
        Without one, every file a session with all three devices gets.
    """
    names = [SESSION_FILE, LOG_NAMES["polhemus"]]
    if session is None or session.glove is not None:
        names.append(LOG_NAMES["cyberglove"])
    if session is None or (session.tactile is not None and session.tactile.samples):
        names.append(LOG_NAMES["tekscan"])
    return tuple(names)


def _offset_entry(offset: float) -> dict[str, float]:
    return {"start_offset_s": offset} if offset else {}


def _nice_rate(rate: float) -> float:
    """A measured rate, snapped to the integer it is within 1e-6 Hz of."""
    nearest = round(rate)
    return float(nearest) if abs(rate - nearest) < 1e-6 else rate
