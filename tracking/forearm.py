"""The hand at the free end of a bare forearm, and the window geometry it uses.

CAMShift on a hand with a bare forearm settles on the whole elongated blob;
:func:`continues_beyond` notices the skin going on past the window and
:func:`distal_end` keeps the end of the blob where the skin stops (the hand),
away from the end where the arm enters or touches the frame edge. When the
ends cannot be told apart (a speckled map, a skin-hued object at the hand's
end), :func:`palm_center` keeps the skin around the palm, the peak of the
distance transform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.constraints import Box, HandLimits, clip_box

_CLOSE_3 = np.ones((3, 3), np.uint8)
_CLOSE_5 = np.ones((5, 5), np.uint8)


# How a hand is told from the bare forearm it ends.
#: Quantile of the skin pixels along the blob axis taken as its end (robust to
#: stray pixels).
TIP_QUANTILE = 0.98
#: Mean map value (0-255) beyond a blob end above which the skin is taken to
#: continue there (the forearm side).
CONTINUATION_THRESHOLD = 15.0
#: The forearm's end must continue this many times more than the other end
#: (where sparse fingertips may stick out) for the blob to be cut.
CONTINUATION_RATIO = 2.0
#: Mean map value along one edge of the CAMShift window from which the blob is
#: taken to go on past it (a forearm: a solid band across the edge; fingers
#: crossing it stay below).
EDGE_SKIN_THRESHOLD = 60.0
#: A CAMShift window longer than this many mean hand sizes may run down a bare
#: forearm whose speckled skin map the edge test misses, and is cut as one (at
#: 1.0 a hand whose fingers the window held was cut too; measured on the
#: ``hard`` scenes of ``benchmarks.bench_track``).
LONG_WINDOW = 1.4


@dataclass(frozen=True, eq=False)
class Candidate:
    """A hand the search found, before loss detection: centre (2,) px, box, M00."""

    center: np.ndarray
    box: Box
    m00: float


def box_center(box: Box) -> np.ndarray:
    """Centre of an (x, y, w, h) box, shape (2,), px."""
    return np.array([box[0] + box[2] / 2.0, box[1] + box[3] / 2.0])


def centered(center: np.ndarray, size: np.ndarray, frame_size: tuple[int, int]) -> Box:
    """The box of ``size`` (w, h) around ``center``, clipped to the frame, px."""
    w, h = (float(v) for v in size)
    return clip_box((center[0] - w / 2, center[1] - h / 2, w, h), frame_size)


def union(a: Box, b: Box) -> Box:
    """The smallest box holding both ``a`` and ``b``, px."""
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0)


def intersection(a: Box, b: Box) -> Box:
    """The overlap of two boxes (empty: zero width or height), px."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))

def continues_beyond(prob: np.ndarray, box: Box, threshold: float) -> bool:
    """Whether skin crosses the window's edge (cheap: the four border lines).

    Parameters
    ----------
    prob : ndarray, shape (h, w), uint8
        Skin-probability map.
    box : (x, y, w, h), px
        The CAMShift window.
    threshold : float
        Mean map value (0-255) along one border line from which the skin
        counts as going on past it (:data:`EDGE_SKIN_THRESHOLD`).
    """
    x, y, w, h = box
    height, width = prob.shape
    edges = []
    if y > 0:
        edges.append(prob[y - 1 : y, x : x + w])
    if y + h < height:
        edges.append(prob[y + h : y + h + 1, x : x + w])
    if x > 0:
        edges.append(prob[y : y + h, x - 1 : x])
    if x + w < width:
        edges.append(prob[y : y + h, x + w : x + w + 1])
    # cv2.mean: a few us less than ndarray.mean on a line, four times a frame
    return any(cv2.mean(edge)[0] > threshold for edge in edges if edge.size)


def distal_end(
    prob: np.ndarray, region: Box, limits: HandLimits, blob_step_px: int,
    skin_threshold: int, min_blob_px: int, window: Box | None = None,
) -> Candidate | None:
    """The hand at the free end of an elongated skin blob (hand + bare forearm).

    The blob's principal axis is found from its weighted skin pixels; the end
    beyond which skin continues (or which touches the frame edge) is the arm's,
    the other the hand's: the pixels within one hand length of it are the hand.

    Parameters
    ----------
    prob : ndarray, shape (h, w), uint8
        Skin-probability map.
    region : (x, y, w, h), px
        Where the blob lies.
    limits : HandLimits
        Hand sizes; the mean size's long side is the hand length kept.
    blob_step_px : int
        The blob's axis and free end are found from every ``blob_step_px``-th
        pixel in x and y.
    skin_threshold : int
        Map value (0-255) from which a pixel counts as skin.
    min_blob_px : int
        Smallest blob (pixels) that can be a hand.
    window : (x, y, w, h), px, optional
        The CAMShift window: of the skin regions in ``region``, the blob is
        the one holding most of the window (else the largest).

    Returns
    -------
    Candidate or None
        None when the blob is too small, or neither end continues, or both
        alike (not an arm).
    """
    x, y, w, h = region
    step = blob_step_px
    # the blob's weights: the map where it counts as skin, 0 elsewhere
    patch = prob[y : y + h : step, x : x + w : step]
    skin = cv2.threshold(patch, skin_threshold - 1, 0, cv2.THRESH_TOZERO)[1]
    count = cv2.countNonZero(skin)
    if count * step * step < min_blob_px:
        return None
    # one blob: the (closed) skin region holding most of the window, else the
    # largest; remnants of other things in the region (a box's edges, a speck
    # of the mug) would tilt its axis
    binary = cv2.threshold(patch, skin_threshold - 1, 1, cv2.THRESH_BINARY)[1]
    closed = cv2.morphologyEx(binary, cv2.MORPH_CLOSE, _CLOSE_3)
    # without stats: OpenCV's statistics pass costs 3x the labelling itself
    n, labels = cv2.connectedComponents(closed, connectivity=8)
    if n > 2:
        votes = None
        if window is not None:
            wx, wy, ww, wh = window
            inner = labels[max(0, (wy - y) // step) : max(0, -(-(wy + wh - y) // step)),
                           max(0, (wx - x) // step) : max(0, -(-(wx + ww - x) // step))]
            if inner.size and inner.max() > 0:
                votes = np.bincount(inner.ravel(), minlength=n)
        if votes is None:  # the areas
            votes = np.bincount(labels.ravel(), minlength=n)
        votes[0] = 0
        skin[labels != int(np.argmax(votes))] = 0
        count = cv2.countNonZero(skin)
        if count * step * step < min_blob_px:
            return None
    # mean and covariance of the weighted pixels in one pass (sample units)
    m = cv2.moments(skin)
    mx, my = m["m10"] / m["m00"], m["m01"] / m["m00"]
    mean = np.array([x + step * mx, y + step * my])
    # principal axis of the 2x2 covariance (closed form; eigh costs more here)
    angle = 0.5 * math.atan2(2.0 * m["mu11"], m["mu20"] - m["mu02"])
    axis = np.array([math.cos(angle), math.sin(angle)])
    found = cv2.findNonZero(skin)  # (n, 1, 2) x, y; 4x faster than np.nonzero
    xs, ys = found[:, 0, 0], found[:, 0, 1]
    along = ((xs - mx) * (step * axis[0])) + ((ys - my) * (step * axis[1]))
    n = len(along)
    k = min(n - 1, int(TIP_QUANTILE * (n - 1)))
    ordered = np.partition(along, (n - 1 - k, k))
    low, high = float(ordered[n - 1 - k]), float(ordered[k])
    height, width = prob.shape
    hand_length = float(limits.mean_size.max())
    minor = float(limits.mean_size.min())

    ax, ay = math.cos(angle), math.sin(angle)
    half = minor / 2

    def continuation(end: float, sign: float) -> float:
        """Mean map value just beyond an end (255 at the frame edge)."""
        tx, ty = float(mean[0]) + ax * end, float(mean[1]) + ay * end
        if min(tx, ty, width - 1 - tx, height - 1 - ty) < half:
            return 255.0
        bx, by = tx + sign * ax * half, ty + sign * ay * half
        px, py, pw, ph = clip_box((bx - half, by - half, minor, minor), (width, height))
        return cv2.mean(prob[py : py + ph, px : px + pw])[0]

    at_low, at_high = continuation(low, -1.0), continuation(high, 1.0)
    # the forearm continues solidly past its end; fingers end in sparse skin
    if max(at_low, at_high) < CONTINUATION_THRESHOLD:
        return None
    if max(at_low, at_high) < CONTINUATION_RATIO * min(at_low, at_high):
        return None
    low_is_arm = at_low > at_high
    keep = along >= high - hand_length if low_is_arm else along <= low + hand_length
    if keep.sum() * step * step < min_blob_px:
        return None
    # per axis: a reduction over an (n, 2) array's rows costs several times more
    kx, ky = xs[keep], ys[keep]
    weights = skin[ky, kx].astype(np.float64)
    mass = float(weights.sum())
    center = np.array([weights @ (kx * step + x), weights @ (ky * step + y)]) / mass
    x0, y0 = int(kx.min()) * step + x, int(ky.min()) * step + y
    x1, y1 = int(kx.max()) * step + x, int(ky.max()) * step + y
    box = (x0, y0, x1 - x0 + step, y1 - y0 + step)
    return Candidate(center, box, mass * step * step)


def skin_distance(skin: np.ndarray, close: np.ndarray) -> np.ndarray:
    """Each pixel's distance (px) to the nearest pixel that is not skin, in a
    0/1 ``skin`` mask closed by the kernel ``close`` first (the skin map of a
    textured hand is speckled), with a zero border (the mask's edge is not
    skin going on): its peak is the palm, the widest part of a hand."""
    closed = np.zeros((skin.shape[0] + 2, skin.shape[1] + 2), np.uint8)
    closed[1:-1, 1:-1] = cv2.morphologyEx(skin, cv2.MORPH_CLOSE, close)
    return cv2.distanceTransform(closed, cv2.DIST_L2, 3)[1:-1, 1:-1]


def palm_center(
    prob: np.ndarray, region: Box, limits: HandLimits, skin_threshold: int, min_blob_px: int,
) -> Candidate | None:
    """The hand around the palm: the widest part of the skin in ``region``.

    For a hand on a bare forearm whose ends :func:`distal_end` cannot tell
    apart, the palm is still the peak of the distance transform (wider than
    the forearm, which is wider than the fingers); the hand is the skin within
    half a hand length of it.
    """
    x, y, w, h = region
    patch = prob[y : y + h, x : x + w]
    skin = (patch >= skin_threshold).astype(np.uint8)
    if cv2.countNonZero(skin) < min_blob_px:
        return None
    dist = skin_distance(skin, _CLOSE_5)
    _, radius, _, (px, py) = cv2.minMaxLoc(dist)
    if radius < 2 or 2 * radius > float(limits.mean_size.min()):
        return None  # no skin, or wider than a hand: not a palm
    reach = 0.5 * float(limits.mean_size.max())
    # the skin pixels within reach of the palm, from the square around it only
    r = int(math.ceil(reach))
    sx, sy = max(0, px - r), max(0, py - r)
    found = cv2.findNonZero(skin[sy : py + r + 1, sx : px + r + 1])
    if found is None:
        return None
    xs, ys = found[:, 0, 0] + sx, found[:, 0, 1] + sy
    near = (xs - px) ** 2 + (ys - py) ** 2 <= reach * reach
    xs, ys = xs[near], ys[near]
    if len(xs) < min_blob_px:
        return None
    weights = patch[ys, xs].astype(np.float64)
    center = np.array([weights @ (xs + x), weights @ (ys + y)]) / weights.sum()
    x0, y0, x1, y1 = int(xs.min()) + x, int(ys.min()) + y, int(xs.max()) + x, int(ys.max()) + y
    size = np.minimum([x1 - x0 + 1, y1 - y0 + 1], limits.max_size)
    box = clip_box((center[0] - size[0] / 2, center[1] - size[1] / 2, size[0], size[1]),
                   (prob.shape[1], prob.shape[0]))
    return Candidate(center, box, float(weights.sum()))
