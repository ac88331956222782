"""The grasp event of a camera track (002: "hand close to object").

A person sees the grasp where the hand *arrives at the object*: the gap
between the hand and the object's outline has closed and the hand has slowed
down, or, failing that, where the object starts to move with the hand. When
the object is never located (too plain, hidden, or no template), the hand
alone says it: where it first comes to a stop out on its reach
(:func:`hand_stop_frame`). The
gap is measured between the hand window and the object outline's box, not
between their centres: a centre distance in object sizes fires early for a
top grasp (the hand's centre stays above the rim) and late for a side grasp
(beside the body), differently for every object size. Speed alone is not
enough either: a reach slows down asymptotically, and from above the hand
passes over the object in the image before it touches it.

:func:`grasp_frame` works on whole arrays, so the live tracker
(:mod:`tracking.video`) and the steps of the classifier (:mod:`tasks.steps`,
a track read back from MCAP) apply the one rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datasets.session import CameraStream, Event, Phase

#: The gap between hand window and object box counts as closed up to this many
#: hand sizes (square root of the window's area): a tolerance for the skin
#: window, which misses the shaded rim of the hand.
GAP_HAND_SIZES = 0.15
#: Frames over which the hand's speed is measured (130 ms at 30 fps).
SPEED_FRAMES = 4
#: The hand has slowed *and stays* slow: its speed over this many frames
#: after the frame is below :data:`SETTLE_SPEED_FACTOR` times the slow
#: threshold too. A tracked window jitters (it jumps ahead onto the object's
#: rim, then lags), so a reach still 50-70 px out shows one slow step; on the
#: independent check's scenes the speed before the frame alone fired 7-15
#: frames early in 9 of 56 videos.
SETTLE_FRAMES = 3
#: Looser than the slow threshold: a window that flickers between two blobs
#: while the hand holds still steps 3-5 px a frame (4 frames and 1x cost
#: 2 of 204 grasps on the simulator's scenes, seeds 21/33/45, against 0).
SETTLE_SPEED_FACTOR = 1.5
#: The object has started to move when its centre is this many object sizes
#: from where it stood at first sight (8 px for a 100 px mug: above the 1-2 px
#: of following it with a template).
OBJECT_MOVED_SIZES = 0.08
#: The hand *arrives* once it has moved: its centre (averaged over
#: :data:`SPEED_FRAMES` frames, so that a window flickering between two blobs
#: does not count as a move) has been this many hand sizes from where it was
#: at an earlier frame. A hand resting beside a small object before it moves
#: has its window touching the object's box and is slow, yet it has not
#: reached anything. A reach of 640 x 480 webcam scenes spans 1-4 hand sizes
#: (0.85 for a cup near the start); measured from the first frame alone, a
#: window that starts on the wrong blob never "moves".
REACH_HAND_SIZES = 0.75
#: When the object starts to move, the grasp is where the hand arrived at the
#: place it moves the object from: back from the onset while the hand stays
#: within this many hand sizes of where it was then (the scale of the hand's
#: last approach to the rim; unbounded, a top grasp whose window overlapped
#: the outline's box from far out went back to the start of the overlap).
HOLD_HAND_SIZES = 0.25
#: Where the object is never located, the grasp is where the hand alone stops
#: after its reach: the first frame, once it has moved, where it is slow and
#: stays slow, at least this fraction of the farthest it goes from where it
#: was first seen (a rest after entering the frame, or the return to the
#: start, is nearer; the object, reached and then moved or lifted, is out there).
HAND_STOP_REACH = 0.5


@dataclass(frozen=True)
class GraspConfig:
    """Parameters of the grasp test.

    Attributes
    ----------
    max_speed_hand_sizes : float, default 0.03
        The hand has slowed when its speed over :data:`SPEED_FRAMES` frames is
        below this many hand sizes per frame (2 px/frame for a 70 px hand:
        a 640 x 480 webcam at 30 fps sees a reaching hand move 5-15).
    """

    max_speed_hand_sizes: float = 0.03


def outline_size(corners: np.ndarray) -> np.ndarray:
    """Square root of the area of quadrilaterals, shape (n, 4, 2) -> (n,), px."""
    c = np.asarray(corners, dtype=float)
    x, y = c[..., 0], c[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1))
    return np.sqrt(area)


def box_gap(hand_box: np.ndarray, object_corners: np.ndarray) -> np.ndarray:
    """Distance between hand windows and the boxes of object outlines, px (0: they touch).

    Parameters
    ----------
    hand_box : ndarray, shape (n, 4), x, y, w, h px
    object_corners : ndarray, shape (n, 4, 2), px

    Returns
    -------
    ndarray, shape (n,), NaN where either is missing
    """
    box = np.asarray(hand_box, dtype=float)
    corners = np.asarray(object_corners, dtype=float)
    with np.errstate(invalid="ignore"):
        low, high = corners.min(axis=1), corners.max(axis=1)
        gap_x = np.maximum(0.0, np.maximum(low[:, 0] - (box[:, 0] + box[:, 2]),
                                           box[:, 0] - high[:, 0]))
        gap_y = np.maximum(0.0, np.maximum(low[:, 1] - (box[:, 1] + box[:, 3]),
                                           box[:, 1] - high[:, 1]))
    return np.hypot(gap_x, gap_y)


def _speed(center: np.ndarray, k: int) -> np.ndarray:
    """Speed over the last ``k`` frames, px/frame (inf where a position is missing)."""
    n = len(center)
    speed = np.full(n, np.inf)
    if n > k:
        step = np.hypot(*(center[k:] - center[:-k]).T) / k
        speed[k:] = np.where(np.isfinite(step), step, np.inf)
    return speed


def _speed_after(center: np.ndarray, k: int) -> np.ndarray:
    """Speed over the next ``k`` frames, px/frame (inf where a position is
    missing and in the last ``k`` frames, whose future is not seen)."""
    n = len(center)
    speed = np.full(n, np.inf)
    if n > k:
        speed[:-k] = _speed(center, k)[k:]
    return speed


def _reached(center: np.ndarray, hand_size: np.ndarray, k: int, sizes: float) -> np.ndarray:
    """Whether the hand has moved: from the first frame whose centre (averaged
    over ``k`` frames) lies at least ``sizes`` hand sizes from the averaged
    centre of an earlier frame, on."""
    n = len(center)
    reached = np.zeros(n, dtype=bool)
    if n < k or not np.isfinite(center).all(axis=1).any():
        return reached
    # the centre averaged over k frames (NaN where one of them is missing)
    kernel = np.ones(k) / k
    mean = np.column_stack([np.convolve(center[:, i], kernel, mode="valid") for i in (0, 1)])
    valid = np.flatnonzero(np.isfinite(mean).all(axis=1) & np.isfinite(hand_size[k - 1:]))
    if valid.size == 0:
        return reached
    points, need = mean[valid], sizes * hand_size[k - 1:][valid]
    # a cheap bound first: the farthest corner of the box around the earlier
    # centres; only where it reaches far enough are the centres themselves read
    low = np.minimum.accumulate(points, axis=0)
    high = np.maximum.accumulate(points, axis=0)
    far = np.hypot(np.maximum(points[:, 0] - low[:, 0], high[:, 0] - points[:, 0]),
                   np.maximum(points[:, 1] - low[:, 1], high[:, 1] - points[:, 1]))
    for i in np.flatnonzero(far >= need):
        # i > 0: the first centre has no earlier one (far and, for a window
        # of zero width or height, need are 0 there)
        if i and np.hypot(*(points[:i] - points[i]).T).max() >= need[i]:
            reached[valid[i] + k - 1:] = True
            break
    return reached


def _last_approach(center: np.ndarray, object_center: np.ndarray, hand_size: np.ndarray,
                   arrived: np.ndarray, first: int, onset: int) -> int:
    """Of the arrivals before the object's move, the last that brought the hand
    :data:`REACH_HAND_SIZES` closer to the object than the one taken.

    A hand that enters the frame and rests beside the cup, its window touching
    the cup's box, has arrived by the test; when it then moves on, closer to
    the cup, before the cup moves, the rest was not the grasp (on the
    independent check's scenes a 1-2 s rest beside the cup fired 60-75 frames
    early). Closer to the object, not merely elsewhere: the object's move is
    seen late under a top grasp, and the hand set down at the place is
    farther from the outline still held where it was.
    """
    chosen = first
    with np.errstate(invalid="ignore"):
        distance = np.hypot(*(center - object_center).T)
    for frame in arrived[(arrived > first) & (arrived <= onset)]:
        if distance[frame] <= distance[chosen] - REACH_HAND_SIZES * hand_size[frame]:
            chosen = int(frame)
    return chosen


def grasp_frame(
    hand_center: np.ndarray, hand_box: np.ndarray, object_corners: np.ndarray,
    config: GraspConfig = GraspConfig(),
) -> int | None:
    """The frame where the hand arrives at the object.

    The first frame where the gap is closed and the hand, come from a reach,
    has slowed and stays slow (its speed over the :data:`SPEED_FRAMES` frames
    before, and over the :data:`SETTLE_FRAMES` after), or a later one before
    the object moves if the hand came closer to it from there (a rest beside
    the object is no grasp: :func:`_last_approach`); when the object starts
    to move before any such frame, the first frame, leading into the move, of
    the closed gap with the hand within :data:`HOLD_HAND_SIZES` of where it
    was at the onset. The frames after are read too: in a track cut just
    after the grasp it is found :data:`SETTLE_FRAMES` frames later.

    Parameters
    ----------
    hand_center : ndarray, shape (n, 2), px (NaN where the hand was lost)
    hand_box : ndarray, shape (n, 4), x, y, w, h px (NaN where lost)
    object_corners : ndarray, shape (n, 4, 2), px (NaN where not located)
    config : GraspConfig

    Returns
    -------
    int or None
    """
    center = np.asarray(hand_center, dtype=float)
    box = np.asarray(hand_box, dtype=float)
    corners = np.asarray(object_corners, dtype=float)
    if len(center) == 0:
        return None
    hand_size = np.sqrt(np.abs(box[:, 2] * box[:, 3]))
    with np.errstate(invalid="ignore"):
        closed = box_gap(box, corners) <= GAP_HAND_SIZES * hand_size
    slow = _slow(center, hand_size, config)
    closed &= _reached(center, hand_size, SPEED_FRAMES, REACH_HAND_SIZES)
    arrived = np.flatnonzero(closed & slow)
    first = int(arrived[0]) if arrived.size else None
    # the object starting to move: its centre leaves where it was first seen
    object_center = corners.mean(axis=1)
    seen = np.flatnonzero(np.isfinite(object_center).all(axis=1))
    if seen.size == 0:
        return hand_stop_frame(center, box, config)
    # the outlines of the frames where the object was seen are all finite: the
    # plain median (np.nanmedian of so few values imports numpy.ma, 8 ms of start-up)
    size = float(np.median(outline_size(corners[seen])))
    with np.errstate(invalid="ignore"):
        moved = np.hypot(*(object_center - object_center[seen[0]]).T) \
            > OBJECT_MOVED_SIZES * size
    onsets = np.flatnonzero(moved)
    if onsets.size and first is not None and first <= onsets[0]:
        return _last_approach(center, object_center, hand_size, arrived, first, int(onsets[0]))
    if onsets.size == 0:
        return first
    onset = int(onsets[0])
    if not closed[onset]:
        return first
    # back from the onset over the frames where the gap stayed closed and the
    # hand near where it moves the object from
    hold = HOLD_HAND_SIZES * hand_size[onset]
    with np.errstate(invalid="ignore"):
        near = np.hypot(*(center - center[onset]).T) <= hold
    start = onset
    while start > 0 and closed[start - 1] and near[start - 1]:
        start -= 1
    return start


def hand_stop_frame(hand_center: np.ndarray, hand_box: np.ndarray,
                    config: GraspConfig = GraspConfig()) -> int | None:
    """The grasp from the hand alone: where it comes to a stop out on its reach.

    The first frame where the hand, once it has moved
    (:data:`REACH_HAND_SIZES`), is slow and stays slow (the same test as
    :func:`grasp_frame`'s) at least :data:`HAND_STOP_REACH` of the farthest it
    goes from where it was first seen. :func:`grasp_frame` falls back to it
    when the object is never located. A hand that rests after entering the
    frame, or back at the start, is not out on its reach; a reach that stops
    on the way (a pause before a long reach) would be taken.

    Parameters
    ----------
    hand_center : ndarray, shape (n, 2), px (NaN where the hand was lost)
    hand_box : ndarray, shape (n, 4), x, y, w, h px (NaN where lost)
    config : GraspConfig

    Returns
    -------
    int or None
    """
    center = np.asarray(hand_center, dtype=float)
    box = np.asarray(hand_box, dtype=float)
    if len(center) == 0:
        return None
    hand_size = np.sqrt(np.abs(box[:, 2] * box[:, 3]))
    valid = np.flatnonzero(np.isfinite(center).all(axis=1))
    if valid.size == 0:
        return None
    distance = np.hypot(*(center - center[valid[0]]).T)
    farthest = float(np.max(distance[valid]))
    if farthest <= 0:
        return None
    with np.errstate(invalid="ignore"):
        out = distance >= HAND_STOP_REACH * farthest
    stops = np.flatnonzero(_slow(center, hand_size, config) & out
                           & _reached(center, hand_size, SPEED_FRAMES, REACH_HAND_SIZES))
    return int(stops[0]) if stops.size else None


def _slow(center: np.ndarray, hand_size: np.ndarray, config: GraspConfig) -> np.ndarray:
    """Whether the hand has slowed and stays slow at each frame: its speed
    over the :data:`SPEED_FRAMES` frames before below the threshold, and over
    the :data:`SETTLE_FRAMES` after below :data:`SETTLE_SPEED_FACTOR` times it."""
    with np.errstate(invalid="ignore"):
        limit = config.max_speed_hand_sizes * hand_size
        return (_speed(center, SPEED_FRAMES) <= limit) & \
            (_speed_after(center, SETTLE_FRAMES) <= SETTLE_SPEED_FACTOR * limit)


def camera_phases(camera: CameraStream, config: GraspConfig = GraspConfig()
                  ) -> tuple[tuple[Phase, ...], tuple[Event, ...]]:
    """The phases of a camera track: ``reach`` until the grasp, then
    ``manipulation`` to the end (002 tells no finer phases from the image),
    and the ``grasp`` event (no position: the track is in pixels).

    Returns
    -------
    phases, events : tuples of Phase and Event, seconds from the first frame
    """
    t = np.asarray(camera.t, dtype=float)
    if t.size == 0:
        return (), ()
    start, end = float(t[0]), float(t[-1])
    frame = grasp_frame(camera.center, camera.box, camera.object_corners, config)
    if frame is None:
        return (Phase("reach", start, end),), ()
    grasp = float(t[frame])
    return (Phase("reach", start, grasp), Phase("manipulation", grasp, end)), \
        (Event("grasp", grasp, None),)
