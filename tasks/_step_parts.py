"""Private parts of :mod:`tasks.steps`: step boundaries, counts per step,
descriptors and the object reference."""

from __future__ import annotations

from typing import Any

import numpy as np

from datasets.session import CameraStream, Session
from tasks.curvature import feature_counts
from tasks.grasp_event import grasp_frame
from tasks.preprocess import slice_boundaries

#: Action phases in the order they happen (003 §4.1, Johansson & Flanagan).
CANONICAL_PHASES = ("reach", "load", "lift", "hold", "transport", "release", "withdraw")

#: The state of the motion at a step's end (:func:`motion_state`): positions in
#: metres relative to :func:`reference_point` (pixels, y up, for camera tracks),
#: times in seconds from the first sample.
DESCRIPTOR_NAMES = (
    "elapsed_s", "x", "y", "z", "vx", "vy", "vz", "stops", "since_stop_s",
    "stop_x", "stop_y", "stop_z", "path", "speed", "start_x", "start_y", "start_z",
    "palm_vertical", "aperture", "object_rise", "object_travel",
)

#: Number of descriptors per step.
N_DESCRIPTORS = len(DESCRIPTOR_NAMES)

#: The descriptors the sequence kernel compares step by step: where the hand is,
#: how it moves, the hand's shape and the object's displacement. Measured on the
#: real cut files (``benchmarks/RESULTS.md``, "Online steps"), adding the wrist
#: sensor's orientation lost 0.05-0.1 at every fraction (it is a trait of the
#: person more than of the task).
SEQUENCE_COLUMNS = tuple(
    DESCRIPTOR_NAMES.index(n) for n in
    ("x", "y", "z", "vx", "vy", "vz", "palm_vertical", "aperture", "object_rise",
     "object_travel")
)


def image_height(cam: CameraStream) -> float:
    """Image height in px (from the stream, else the lowest tracked centre)."""
    return float(cam.image_size[1] or np.nanmax(cam.center[:, 1]) + 1)


def object_position(session: Session, points: np.ndarray) -> np.ndarray | None:
    """The object's first known position in the coordinates of ``points``: its
    sensor, the session's known object position, or the located object in a
    camera track (image y flipped like the hand's); None when unknown."""
    tracker = session.tracker
    if tracker is not None and tracker.has("object"):
        return tracker.position("object")[0]
    if session.object_position is not None and points.shape[1] == 3:
        return np.asarray(session.object_position, dtype=float)
    cam = session.camera
    if tracker is None and cam is not None:
        seen = np.flatnonzero(np.isfinite(cam.object_center).all(axis=1))
        if seen.size:
            x, y = cam.object_center[seen[0]]
            return np.array([x, image_height(cam) - y])
    return None


#: Where a camera track's hand is at the grasp, relative to the object
#: (:func:`camera_approach_counts`): not grasped yet, over the object, beside it.
APPROACHES = ("none", "over", "beside")


def camera_approach_counts(session: Session, t: np.ndarray, t_end: np.ndarray) -> np.ndarray | None:
    """The ``approach`` family of a camera track: one count per step, ``none``
    until the step holding the grasp, then where the hand arrived.

    A top grasp brings the hand over the object - in the image, its centre
    above the object's centre by more than it is off to either side; a side
    grasp beside it, at its height. The offset is taken at the grasp frame
    (:func:`tasks.grasp_event.grasp_frame`), in the image, so it is the same
    for any object size, for a mirrored view and for either hand; a reach
    shape (2D curvature) differs with where the arm comes from, this does not.

    Returns
    -------
    ndarray, shape (k, 3), int, or None for a session without a camera track
    """
    cam = session.camera
    if session.tracker is not None or cam is None:
        return None
    out = np.zeros((len(t_end), len(APPROACHES)), dtype=np.int64)
    out[:, 0] = 1
    index = grasp_frame(cam.center, cam.box, cam.object_corners)
    if index is None or not np.isfinite(cam.object_center[index]).all():
        return out
    dx, dy = cam.center[index] - cam.object_center[index]
    kind = 1 if -dy > abs(dx) else 2
    after = t_end >= t[index] - 1e-9
    out[after, 0] = 0
    out[after, kind] = 1
    return out


def curvature_center(session: Session, points: np.ndarray, events: list) -> np.ndarray:
    """Centre of the cylindrical coordinates of the 3D curvature (000 eq. 2-15):
    the object, else the first contact, else the trajectory's end."""
    known = object_position(session, points)
    if known is not None:
        return known
    if events:
        return np.asarray(events[0][2], dtype=float)[: points.shape[1]]
    return points[-1]


def period_boundaries(
    t: np.ndarray, period_s: float
) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Fixed periods from the first sample, and the step in progress.

    Step ``j`` covers ``t0 + j * period_s <= t < t0 + (j + 1) * period_s``; it
    is complete once a sample at or after its end has arrived, so a session
    cut at time t (:meth:`datasets.session.Session.until`) holds exactly the
    complete steps of the whole session that end by t. The samples after the
    last complete step form a partial step ending at the last sample.

    Returns
    -------
    names : list of str
    b : ndarray, shape (k + 1,), int
        Sample boundaries (``b[-1] == n``).
    t_end : ndarray, shape (k,)
    complete : ndarray, shape (k,), bool
    """
    eps = 1e-9
    n_complete = int(np.floor((t[-1] - t[0]) / period_s + eps))
    edges = t[0] + period_s * np.arange(n_complete + 1)
    b = np.searchsorted(t, edges - eps, side="left")
    t_end = list(edges[1:])
    complete = [True] * n_complete
    if b[-1] < len(t):
        # the step in progress: the samples after the last complete step
        b = np.append(b, len(t))
        t_end.append(float(t[-1]))
        complete.append(False)
    names = [f"step{i + 1}" for i in range(len(t_end))]
    return names, b, np.asarray(t_end, dtype=float), np.asarray(complete, dtype=bool)


def boundaries(
    layout: str, t: np.ndarray, points: np.ndarray, phases: list, n_steps: int,
    in_progress: Any = None,
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Step names, sample boundaries and end times (k,) of an offline layout.

    Boundaries are (k+1,) sample indices for slices and (2k,) (start, end)
    pairs for phases, whose absent members are empty. ``in_progress`` (a
    phase) is the phase found after ``phases``, not yet ended: the absent
    phases before it in the canonical order are known to be absent once it has
    begun, and end at its start (they used to appear only when it had ended,
    dated at its start: a hold absent from a pick-and-place showed up 1 s
    after the time it carried).
    """
    n = len(t)
    if layout == "slices":
        b = slice_boundaries(points, n_steps)
        names = [f"slice{i + 1}" for i in range(n_steps)]
        return names, b, t[np.minimum(b[1:], n - 1)]
    # phases: canonical order; an absent phase ends when the next present one starts
    found = {p.name: p for p in phases}
    names, starts, ends = [], [], []
    last_present = max((CANONICAL_PHASES.index(p.name) for p in phases
                        if p.name in CANONICAL_PHASES), default=-1)
    if in_progress is not None and in_progress.name in CANONICAL_PHASES:
        # the absent ones before the phase in progress, which is not a step here
        last_present = max(last_present, CANONICAL_PHASES.index(in_progress.name) - 1)
        found_next = {in_progress.name: in_progress}
    else:
        found_next = {}
    cursor = float(t[0])
    for i, name in enumerate(CANONICAL_PHASES[: last_present + 1]):
        if name in found:
            starts.append(found[name].start)
            ends.append(found[name].end)
            cursor = found[name].end
        else:
            later = [(found.get(m) or found_next[m]).start for m in CANONICAL_PHASES[i + 1 :]
                     if m in found or m in found_next]
            starts.append(later[0] if later else cursor)
            ends.append(later[0] if later else cursor)
        names.append(name)
    b_start = np.searchsorted(t, np.array(starts), side="left")
    b_end = np.searchsorted(t, np.array(ends), side="left")
    return names, np.stack([b_start, b_end], axis=1).ravel(), np.array(ends, dtype=float)


def per_step(labels: np.ndarray, n_classes: int, b: np.ndarray, paired: bool) -> np.ndarray:
    """Counts per step for contiguous boundaries, or for (start, end) pairs."""
    if not paired:
        return feature_counts(labels, n_classes, b)
    pairs = b.reshape(-1, 2)
    out = np.zeros((len(pairs), n_classes), dtype=np.int64)
    m = len(labels)
    for k, (lo, hi) in enumerate(pairs):
        seg = labels[min(lo, m) : min(hi, m)]
        seg = seg[seg >= 0]
        out[k] = np.bincount(seg, minlength=n_classes)[:n_classes]
    return out


def step_ranges(b: np.ndarray, paired: bool) -> np.ndarray:
    return b.reshape(-1, 2) if paired else np.stack([b[:-1], b[1:]], axis=1)


def motion_state(
    session: Session, t: np.ndarray, points: np.ndarray, velocity: np.ndarray,
    stops: np.ndarray, palm_vertical: np.ndarray, aperture: np.ndarray,
) -> np.ndarray:
    """The state of the motion at every sample, shape (n, N_DESCRIPTORS).

    Row ``i`` depends on samples ``0..i`` only when its inputs do (the
    ``period`` layout passes causal positions, velocities and stops): see
    :data:`DESCRIPTOR_NAMES` for the columns. Before the first stop the
    "since stop" time is the elapsed time and the stop position the start.
    """
    n = len(t)
    d = points.shape[1]
    out = np.zeros((n, N_DESCRIPTORS))
    origin = reference_point(session, points)
    elapsed = t - t[0]
    col = {name: i for i, name in enumerate(DESCRIPTOR_NAMES)}
    out[:, col["elapsed_s"]] = elapsed
    out[:, col["x"] : col["x"] + d] = points - origin
    out[:, col["vx"] : col["vx"] + d] = velocity
    seen = np.searchsorted(stops, np.arange(n), side="right")  # stops at or before i
    out[:, col["stops"]] = seen
    last = np.where(seen > 0, stops[np.maximum(seen - 1, 0)] if len(stops) else 0, 0)
    out[:, col["since_stop_s"]] = elapsed - np.where(seen > 0, elapsed[last], 0.0)
    out[:, col["stop_x"] : col["stop_x"] + d] = points[last] - origin
    steps = np.zeros(n)
    steps[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1)
    out[:, col["path"]] = np.cumsum(steps)
    out[:, col["speed"]] = np.linalg.norm(velocity, axis=1)
    out[:, col["start_x"] : col["start_x"] + d] = points[0] - origin
    out[:, col["palm_vertical"]] = palm_vertical
    out[:, col["aperture"]] = aperture
    tracker = session.tracker
    if tracker is not None and tracker.has("object"):
        # (the first n samples: ``t`` may be a prefix of the session's)
        rel = tracker.position("object")[:n] - tracker.position("object")[0]
        out[:, col["object_rise"]] = rel[:, 2]
        out[:, col["object_travel"]] = np.linalg.norm(rel[:, :2], axis=1)
    return out


def reference_point(session: Session, points: np.ndarray) -> np.ndarray:
    """Where hand positions are measured from: the object's first known position,
    so that a subject who sits elsewhere is described by the same motion;
    without an object, the recording's own frame (for a fixed tracker set-up,
    such as the FasTrak table, where things happen is itself evidence)."""
    known = object_position(session, points)
    return known if known is not None else np.zeros(points.shape[1])


def camera_events(session: Session, t: np.ndarray, points: np.ndarray) -> list:
    """The grasp event of a camera track (002), by :func:`tasks.grasp_event.grasp_frame`."""
    cam = session.camera
    assert cam is not None
    index = grasp_frame(cam.center, cam.box, cam.object_corners)
    if index is None:
        return []
    return [("grasp", float(t[index]), points[index])]
