"""JSON message encoding for :mod:`datasets.mcap_io` (layout in that module's docstring).

Floats are written by ``json.dumps`` as their shortest ``repr``, so they read
back bit for bit. No message holds ``null`` where its schema says number: a
NaN sample is left out of its message with a flag that says so (see
:mod:`datasets.schemas`); infinities are refused.
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from datasets.derived import CameraModel, Derived, PosteriorRecord
from datasets.foxglove_schemas import LINE_LOOP, LOG_INFO
from datasets.schemas import posterior_fields
from datasets.session import Session

_SEPARATORS = (",", ":")

#: Highest rate of ``/tf`` (Hz): every k-th tracker frame, Foxglove interpolates between.
TF_MAX_RATE_HZ = 50.0
#: Most points of the hand path line strip in ``/scene``.
PATH_MAX_POINTS = 4000
#: The object drawn in ``/scene`` when its size is unknown: a cylinder, metres.
OBJECT_DIAMETER_M, OBJECT_HEIGHT_M = 0.07, 0.10
#: Frame of the camera images and annotations.
CAMERA_FRAME = "camera"

#: Topic -> (channel metadata, log times in ns, message bytes), in registration order.
Topics = dict[str, tuple[dict[str, str], list[int], list[bytes]]]


def _time(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _dumps(value: Any) -> bytes:
    # allow_nan=False: NaN never reaches here (left out), so this rejects infinities.
    return json.dumps(value, separators=_SEPARATORS, allow_nan=False).encode()


def _point(values: Sequence[float], keys: str = "xy") -> dict[str, float] | None:
    """``{x, y}`` (or the given keys) from a row, None when any value is NaN."""
    if any(v != v for v in values):
        return None
    return dict(zip(keys, values, strict=True))


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


_IDENTITY_POSE = {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                  "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def tracker_message(ns: int, frame: str, positions: list[Any], orientations: list[Any],
                    missing: Sequence[int] = ()) -> bytes:
    """One ``foxglove.PosesInFrame``; ``orientations`` rows are ``(w, x, y, z)``.

    The stations listed in ``missing`` are left out of ``poses`` and named by
    index in ``missing``.
    """
    skip = set(missing)
    poses = [
        {"position": {"x": p[0], "y": p[1], "z": p[2]},
         "orientation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}
        for i, (p, q) in enumerate(zip(positions, orientations, strict=True)) if i not in skip
    ]
    message: dict[str, Any] = {"timestamp": _time(ns), "frame_id": frame, "poses": poses}
    if skip:
        message["missing"] = sorted(skip)
    return _dumps(message)


def glove_message(ns: int, raw: list[Any], angles: list[Any] | None) -> bytes:
    """One ``prehension.GloveSample`` (``angles`` left out when None)."""
    message: dict[str, Any] = {"timestamp": _time(ns), "raw": raw}
    if angles is not None:
        message["angles"] = angles
    return _dumps(message)


def tactile_message(ns: int, rows: Any, cols: Any, pressure: list[Any], force: Any,
                    blanked: Sequence[int] = ()) -> bytes:
    """One ``prehension.TactileFrame`` (``pressure`` row-major, 0 at the ``blanked`` cells)."""
    message: dict[str, Any] = {"timestamp": _time(ns), "rows": rows, "cols": cols,
                               "pressure_kpa": pressure}
    if len(blanked):
        message["blanked"] = list(blanked)
    message["total_force_n"] = force
    return _dumps(message)


def encode_session(
    session: Session, derived: Derived, start_ns: int = 0
) -> tuple[int, Topics]:
    """Every topic's channel metadata, log times (ns) and message bytes.

    ``start_ns`` is the recording's start (ns since the Unix epoch, 0 when
    unknown). Returns the time origin: the session time (ns from the trigger)
    of ``log_time`` 0, ``-start_ns`` unless a device started so long before
    the trigger that log times would go below 0; and the topics in
    registration order.

    Raises
    ------
    ValueError
        When a value cannot be written as JSON (an infinity).
    """
    times: dict[str, np.ndarray] = {}
    streams = {"/tracker": session.tracker, "/glove": session.glove,
               "/tactile": session.tactile, "/camera/hand": session.camera}
    for topic, stream in streams.items():
        if stream is not None:
            times[topic] = np.round(np.asarray(stream.t, dtype=float) * 1e9).astype(np.int64)
    derived_ns = ([round(p.start * 1e9) for p in derived.phases]
                  + [round(p.t * 1e9) for p in derived.posteriors]
                  + [round(e.t * 1e9) for e in derived.events if not math.isnan(e.t)])
    lows = [int(v.min()) for v in times.values() if v.size] + derived_ns
    origin = min([-start_ns, *lows])

    def log_times(ns: np.ndarray | Sequence[int]) -> list[int]:
        return (np.asarray(ns, dtype=np.int64) - origin).tolist()

    topics: Topics = {}
    if session.tracker is not None:
        topics.update(_tracker_topics(session, log_times(times["/tracker"])))
    if session.glove is not None:
        gl = session.glove
        ns = log_times(times["/glove"])
        raw = np.asarray(gl.raw).astype(np.int64).tolist()
        if gl.angles is None:
            angles: list[Any] = [None] * len(ns)
        else:
            good = ~np.isnan(gl.angles).any(axis=1)
            angles = [row if ok else None for row, ok in zip(gl.angles.tolist(), good.tolist(),
                                                             strict=True)]
        topics["/glove"] = (
            {"sensor_names": ",".join(gl.sensor_names)}, ns,
            [glove_message(t, r, a) for t, r, a in zip(ns, raw, angles, strict=True)],
        )
    if session.tactile is not None:
        ta = session.tactile
        ns = log_times(times["/tactile"])
        n, rows, cols = ta.pressure_kpa.shape
        flat = ta.pressure_kpa.reshape(n, rows * cols)
        blank = np.isnan(flat)
        pressure = np.where(blank, 0.0, flat).tolist()
        blanked = [np.flatnonzero(row).tolist() for row in blank] if blank.any() else [[]] * n
        force = ta.total_force_n.tolist()
        topics["/tactile"] = (
            {"sensel_area_m2": repr(float(ta.sensel_area_m2))}, ns,
            [tactile_message(t, rows, cols, p, f, b)
             for t, p, f, b in zip(ns, pressure, force, blanked, strict=True)],
        )
    if session.camera is not None:
        topics.update(_camera_topics(session, log_times(times["/camera/hand"]), derived,
                                     log_times))
    if derived.phases:
        topics["/phases"] = ({}, log_times([round(p.start * 1e9) for p in derived.phases]), [
            _dumps({"name": p.name, "start": p.start, "end": p.end}) for p in derived.phases])
    events = _event_topic(session, derived, log_times)
    if events is not None:
        topics["/events"] = events
    if derived.posteriors:
        topics["/posterior"] = _posterior_topic(derived.posteriors, log_times)
    return origin, topics


def _tracker_topics(session: Session, ns: list[int]) -> Topics:
    """``/tracker`` (every frame), ``/tf`` (at most :data:`TF_MAX_RATE_HZ`) and ``/scene``."""
    tr = session.tracker
    assert tr is not None
    bad = np.isnan(tr.positions).any(axis=2) | np.isnan(tr.orientations).any(axis=2)
    pos = np.where(np.isnan(tr.positions), 0.0, tr.positions).tolist()
    ori = np.where(np.isnan(tr.orientations), 0.0, tr.orientations).tolist()
    missing = [np.flatnonzero(row).tolist() for row in bad] if bad.any() else [[]] * len(ns)
    topics: Topics = {"/tracker": (
        {"stations": ",".join(tr.stations), "frame": tr.frame}, ns,
        [tracker_message(t, tr.frame, p, q, m)
         for t, p, q, m in zip(ns, pos, ori, missing, strict=True)],
    )}
    if not ns:
        return topics
    rate = tr.rate_hz
    stride = max(1, math.ceil(rate / TF_MAX_RATE_HZ)) if rate > 0 else 1
    object_fixed = session.object_position is not None and "object" not in tr.stations
    tf_ns: list[int] = []
    tf_data: list[bytes] = []
    for i in range(0, len(ns), stride):
        transforms = [
            {"timestamp": _time(ns[i]), "parent_frame_id": tr.frame, "child_frame_id": role,
             "translation": {"x": pos[i][s][0], "y": pos[i][s][1], "z": pos[i][s][2]},
             "rotation": {"x": ori[i][s][1], "y": ori[i][s][2], "z": ori[i][s][3],
                          "w": ori[i][s][0]}}
            for s, role in enumerate(tr.stations) if not bad[i, s]
        ]
        if object_fixed and i == 0:
            assert session.object_position is not None
            x, y, z = (float(v) for v in session.object_position)
            transforms.append({
                "timestamp": _time(ns[0]), "parent_frame_id": tr.frame,
                "child_frame_id": "object", "translation": {"x": x, "y": y, "z": z},
                "rotation": dict(_IDENTITY_POSE["orientation"])})
        tf_ns.append(ns[i])
        tf_data.append(_dumps({"transforms": transforms}))
    topics["/tf"] = ({"stride": str(stride)}, tf_ns, tf_data)
    topics["/scene"] = ({}, [ns[0]], [_scene_message(session, ns[0])])
    return topics


def _entity(ns: int, frame: str, name: str, **primitives: list[Any]) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "timestamp": _time(ns), "frame_id": frame, "id": name,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True, "metadata": [],
    }
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                 "models"):
        entity[kind] = primitives.get(kind, [])
    return entity


def _scene_message(session: Session, ns: int) -> bytes:
    """The object (a cylinder in the ``object`` frame), the hand path (a line
    strip in the tracker frame) and the ground-truth event positions (spheres)."""
    tr = session.tracker
    assert tr is not None
    entities = []
    if tr.has("object") or session.object_position is not None:
        cylinder = {"pose": _IDENTITY_POSE,
                    "size": {"x": OBJECT_DIAMETER_M, "y": OBJECT_DIAMETER_M,
                             "z": OBJECT_HEIGHT_M},
                    "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(0.95, 0.6, 0.1, 0.8)}
        entities.append(_entity(ns, "object", "object", cylinders=[cylinder]))
    try:
        hand = tr.hand_position()
    except KeyError:
        hand = np.zeros((0, 3))
    hand = hand[~np.isnan(hand).any(axis=1)]
    if len(hand) >= 2:
        step = max(1, math.ceil(len(hand) / PATH_MAX_POINTS))
        points = [{"x": x, "y": y, "z": z} for x, y, z in hand[::step].tolist()]
        line = {"type": 0, "pose": _IDENTITY_POSE, "thickness": 2.0, "scale_invariant": True,
                "points": points, "color": _color(0.2, 0.6, 1.0), "colors": [], "indices": []}
        entities.append(_entity(ns, tr.frame, "hand_path", lines=[line]))
    spheres = [{"pose": {"position": {"x": float(e.position[0]), "y": float(e.position[1]),
                                      "z": float(e.position[2])},
                         "orientation": _IDENTITY_POSE["orientation"]},
                "size": {"x": 0.02, "y": 0.02, "z": 0.02}, "color": _color(0.9, 0.2, 0.2, 0.9)}
               for e in session.truth_events if e.position is not None]
    if spheres:
        entities.append(_entity(ns, tr.frame, "truth_events", spheres=spheres))
    return _dumps({"deletions": [], "entities": entities})


def _event_topic(session: Session, derived: Derived, log_times: Any) -> Any:
    """``/events`` as ``foxglove.Log``: the derived contact events and the decision."""
    entries: list[tuple[float, str]] = []
    for e in derived.events:
        if math.isnan(e.t):
            continue
        where = "" if e.position is None else " at (" + ", ".join(
            f"{v:.4f}" for v in e.position) + ") m"
        entries.append((e.t, f"{e.name} at {e.t:.3f} s{where}"))
    if derived.decision is not None:
        entries.append((derived.decision.t, f"decision: {derived.decision.message()}"))
    if not entries:
        return None
    entries.sort(key=lambda entry: entry[0])
    ns = log_times([round(t * 1e9) for t, _ in entries])
    return ({}, ns, [
        _dumps({"timestamp": _time(t), "level": LOG_INFO, "message": text,
                "name": "prehension", "file": session.name, "line": 0})
        for t, (_, text) in zip(ns, entries, strict=True)])


def _posterior_topic(posteriors: Sequence[PosteriorRecord], log_times: Any) -> Any:
    classes = list(posteriors[0].probabilities)
    fields = posterior_fields(classes)
    ns = log_times([round(p.t * 1e9) for p in posteriors])
    data = []
    for t, p in zip(ns, posteriors, strict=True):
        probabilities = {c: float(p.probabilities.get(c, math.nan)) for c in classes}
        message: dict[str, Any] = {"timestamp": _time(t), "step": int(p.step),
                                   "phase": p.phase,
                                   "label": max(probabilities, key=probabilities.__getitem__)}
        message.update({f: probabilities[c] for f, c in zip(fields, classes, strict=True)})
        data.append(_dumps(message))
    return ({"classes": json.dumps(classes), "fields": json.dumps(fields)}, ns, data)


def _camera_topics(session: Session, ns: list[int], derived: Derived, log_times: Any) -> Topics:
    cam = session.camera
    assert cam is not None
    meta = {"image_size": f"{int(cam.image_size[0])},{int(cam.image_size[1])}"}
    center, box, predicted = cam.center.tolist(), cam.box.tolist(), cam.predicted.tolist()
    hand = []
    for t, c, b, p, lost in zip(ns, center, box, predicted, cam.lost.tolist(), strict=True):
        message: dict[str, Any] = {"timestamp": _time(t)}
        for key, value in (("center", _point(c)), ("box", _point(b, "xywh")),
                           ("predicted", _point(p))):
            if value is not None:
                message[key] = value
        message["lost"] = bool(lost)
        hand.append(_dumps(message))
    objects = []
    outlines: list[list[dict[str, float]] | None] = []
    for t, c, corners, inliers in zip(ns, cam.object_center.tolist(),
                                      cam.object_corners.tolist(),
                                      cam.object_inliers.tolist(), strict=True):
        middle = _point(c)
        points = [_point(k) for k in corners]
        outline = None if any(k is None for k in points) else points
        outlines.append(outline)  # type: ignore[arg-type]
        found = middle is not None
        message = {"timestamp": _time(t), "found": found}
        if middle is not None:
            message["center"] = middle
        if outline is not None:
            message["corners"] = outline
        message["inliers"] = int(inliers)
        objects.append(_dumps(message))
    topics: Topics = {}
    if derived.images is not None and len(derived.images.data):
        images = derived.images
        image_ns = log_times(np.round(np.asarray(images.t, dtype=float) * 1e9).astype(np.int64))
        topics["/camera/image"] = (
            {"format": images.format, "stride": str(images.stride)}, image_ns,
            [_dumps({"timestamp": _time(t), "frame_id": CAMERA_FRAME,
                     "data": base64.b64encode(blob).decode("ascii"), "format": images.format})
             for t, blob in zip(image_ns, images.data, strict=True)])
    if derived.camera_model is not None and ns:
        topics["/camera/calibration"] = ({}, [ns[0]], [_calibration(derived.camera_model, ns[0])])
    topics["/camera/annotations"] = (dict(meta), list(ns), [
        _annotations(t, b, p, outline)
        for t, b, p, outline in zip(ns, box, predicted, outlines, strict=True)])
    topics["/camera/hand"] = (meta, ns, hand)
    topics["/camera/object"] = (dict(meta), list(ns), objects)
    return topics


_HAND_COLOR = _color(0.1, 0.9, 0.2)
_FORECAST_COLOR = _color(1.0, 0.8, 0.1)
_OBJECT_COLOR = _color(1.0, 0.3, 0.3)
_CLEAR = _color(0.0, 0.0, 0.0, 0.0)


def _annotations(ns: int, box: Sequence[float], predicted: Sequence[float],
                 outline: list[dict[str, float]] | None) -> bytes:
    """``foxglove.ImageAnnotations``: the hand window, the forecast, the object outline."""
    stamp = _time(ns)
    points, circles = [], []
    window = _point(box, "xywh")
    if window is not None:
        x, y, w, h = window["x"], window["y"], window["w"], window["h"]
        corners = [{"x": x, "y": y}, {"x": x + w, "y": y}, {"x": x + w, "y": y + h},
                   {"x": x, "y": y + h}]
        points.append(_loop(stamp, corners, _HAND_COLOR))
    if outline is not None:
        points.append(_loop(stamp, outline, _OBJECT_COLOR))
    forecast = _point(predicted)
    if forecast is not None:
        circles.append({"timestamp": stamp, "position": forecast, "diameter": 12.0,
                        "thickness": 2.0, "fill_color": _CLEAR, "outline_color": _FORECAST_COLOR})
    return _dumps({"timestamp": stamp, "circles": circles, "points": points, "texts": []})


def _loop(stamp: dict[str, int], corners: list[dict[str, float]],
          color: dict[str, float]) -> dict[str, Any]:
    return {"timestamp": stamp, "type": LINE_LOOP, "points": corners, "outline_color": color,
            "outline_colors": [], "fill_color": _CLEAR, "thickness": 2.0}


def _calibration(model: CameraModel, ns: int) -> bytes:
    return _dumps({
        "timestamp": _time(ns), "frame_id": CAMERA_FRAME, "width": int(model.width),
        "height": int(model.height),
        "distortion_model": "plumb_bob" if len(model.distortion) else "",
        "D": np.asarray(model.distortion, dtype=float).tolist(),
        "K": np.asarray(model.intrinsic, dtype=float).ravel().tolist(),
        "R": np.asarray(model.rotation, dtype=float).ravel().tolist(),
        "P": np.asarray(model.projection, dtype=float).ravel().tolist(),
    })
