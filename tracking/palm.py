"""The palm centre the tracker reports (where a person points at "the hand").

CAMShift's window holds the skin of palm *and* fingers, so its centre lies
towards the fingertips: 15-30 px from the palm's centre on an open hand at
640 x 480 (measured on the simulator's ``open-hand`` scenes and reported by
the held-out checks, whose truth is the palm). The palm is the widest part of
the hand's skin: the peak of the distance transform of the skin mask inside
the window (002's window, cut to the distal end of a bare forearm by
:mod:`tracking.forearm`), which fingers (thinner), a fist and a hand seen
edge-on all leave on the palm. CAMShift keeps tracking the window; only the
reported centre is the palm.

Where no solid palm is seen (a real palm is narrower than the simulator's,
and a creased, shaded or speckled one breaks the peak), the fingers are
removed from the window's skin by a morphological opening of a fraction of
the widest half width (a finger is about a fifth of the palm's half width):
when what is left is about as long as it is wide (a palm, not a palm with a
forearm), its centre is the palm; otherwise the window's centre is kept, as
fingers and a forearm pull it opposite ways.

When the window is much larger than a hand (it merged onto the object, a
sleeve, a table edge, a second hand or a skin-hued print), the palm is looked
for in a hand-sized box around where it was, so that the merged skin does
not move it. The palm is smoothed causally: its offset from the window's
centre, which changes slowly while the hand moves fast, is averaged, so the
reported palm does not lag behind a moving hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.constraints import Box, HandLimits, clip_box
from tracking.forearm import centered, intersection, skin_distance

_CLOSE_3 = np.ones((3, 3), np.uint8)

#: A window wider or taller than this many mean hand sizes holds more than the
#: hand: the palm is then searched only in :data:`SEARCH_HAND_SIZES` around
#: the last one.
MERGED_HAND_SIZES = 1.4
#: The side of the box (mean hand sizes) the palm is searched in when the
#: window merged: a hand moves at most about half its size a frame.
SEARCH_HAND_SIZES = 1.5
#: The palm is the skin at least this fraction of the distance transform's
#: peak (the palm's half width) from the mask's edge, connected to the peak:
#: fingers side by side, a bare forearm (0.6-0.8 of its width) stay out.
CORE_FRACTION = 0.9
#: The palm is looked for this many mean hand sizes beyond the window's sides.
GROW_HAND_SIZES = 0.25
#: When the window merged, the palm is the skin whose distance transform,
#: capped at this many times the palm's half width (as seen before the merge),
#: less :data:`PULL` per px from where the palm was expected, is highest.
RADIUS_SLACK = 1.2
PULL = 0.25
#: The palm is read from the map when the peak's radius (its half width) is
#: at least the first of these fractions of the priors' mean hand size (its
#: short side), fully from the second: below, the skin map holds no solid
#: palm (a palm shaded darker than the fingers, creased, seen edge-on, or a
#: fragment of skin), its peak lies on the fingers or the forearm, and the
#: window's centre is kept. Between the two bounds the two are blended. The
#: simulator's palms give 0.30-0.36, the first independent check's scenes
#: (their palms shaded darker than the fingers, the peak on the fingers or
#: the forearm on half of the frames) 0.08-0.26 (10th-90th percentiles, every
#: third frame of 24 simulated and 24 of its videos; blending from 0.24 or
#: 0.25 cost 2-4 % of its webcam frames within 20 px).
SOLID_PALM = (0.26, 0.31)
#: While the window is merged the palm is expected where it was, moved by
#: its last move for this many frames, then held (the merged frames' moves
#: are not measured, and a hand merged with something still soon stops).
HOLD_FRAMES = 3
#: The weight of a new palm-to-window offset in its running average (the rest
#: is the average's): 0.5 halves a one-frame jump of the peak.
OFFSET_WEIGHT = 0.5
#: Without a solid palm, the fingers are opened away by a disc of this
#: fraction of the skin's widest half width: fingers (about 0.2 of a palm's
#: half width on the real hands of ``benchmarks/bench_palm.py``) go, the palm
#: (1) and a forearm (0.7-0.8) stay.
OPEN_FRACTION = 0.4
#: What the opening leaves is a palm when its long axis is at most this many
#: times its short one (a palm is about as long as wide, 1-1.3; with a
#: forearm it is 2 or more), else the window's centre is kept.
PALM_ASPECT = 1.6


@dataclass(frozen=True)
class Palm:
    """The palm in one frame, px: its centre (2,) and its half width (the peak)."""

    center: np.ndarray
    radius: float


def palm_peak(prob: np.ndarray, region: Box, skin_threshold: int,
              near: np.ndarray | None = None, cap: float = np.inf) -> Palm | None:
    """The palm in ``region`` of a skin map: the peak of the distance transform.

    The skin mask (the map at or above ``skin_threshold``) is closed (a
    textured hand back-projects speckled) and given a zero border, so that
    the region's edge is not skin going on (its holes are not filled: a
    cup's skin-hued rim would become a disc wider than any palm). The centre
    is the middle of the skin connected to the peak whose distance is at
    least :data:`CORE_FRACTION` of it, weighted by the distance (a plateau's
    middle, not the first of its equal maxima: a palm seen edge-on is a bar
    of equal width).

    With ``near`` (a point, px), the peak is the best of the distance, capped
    at ``cap``, less :data:`PULL` per px from ``near``, and the plateau is
    kept within twice its radius: skin merged with the hand that is wider
    than a palm (a box, a second hand) does not win over the palm where it
    was, nor join it.

    Returns
    -------
    Palm or None
        None when the region holds no skin at least 2 px from its edge.
    """
    x, y, w, h = region
    if w <= 0 or h <= 0:
        return None
    skin = (prob[y : y + h, x : x + w] >= skin_threshold).astype(np.uint8)
    dist = skin_distance(skin, _CLOSE_3)
    if near is None:
        _, radius, _, (px, py) = cv2.minMaxLoc(dist)
    else:
        dx = np.arange(x - near[0], x + w - near[0], dtype=np.float32)[:w]
        dy = np.arange(y - near[1], y + h - near[1], dtype=np.float32)[:h]
        away = np.sqrt(dy[:, None] ** 2 + dx[None, :] ** 2)
        score = np.minimum(dist, np.float32(cap)) - np.float32(PULL) * away
        _, _, _, (px, py) = cv2.minMaxLoc(score)
        radius = float(dist[py, px])
    if radius < 2:
        return None
    # the plateau around the peak; near where the palm was, within twice its
    # radius (merged skin wider than the palm may join it beyond)
    x0 = y0 = 0
    near_peak = dist
    if near is not None:
        r = int(2.0 * radius) + 1
        x0, y0 = max(0, px - r), max(0, py - r)
        near_peak = dist[y0 : py + r + 1, x0 : px + r + 1]
    core = (near_peak >= CORE_FRACTION * radius).astype(np.uint8)
    _, labels = cv2.connectedComponents(core, connectivity=8)
    weights = near_peak * (labels == labels[py - y0, px - x0])
    mass = float(weights.sum())
    cols, rows = weights.sum(axis=0), weights.sum(axis=1)
    center = np.array([float(cols @ np.arange(x0, x0 + len(cols))) / mass + x,
                       float(rows @ np.arange(y0, y0 + len(rows))) / mass + y])
    return Palm(center, float(radius))


def fingerless_center(prob: np.ndarray, window: Box, skin_threshold: int) -> np.ndarray | None:
    """The centre of the window's skin with the fingers opened away, px.

    The skin mask in ``window`` (closed 3 x 3, a zero border, as
    :func:`palm_peak`) is opened by a disc of :data:`OPEN_FRACTION` of its
    widest half width: what is thinner - fingers, spread or side by side,
    and a thumb - goes. The centre is the map-weighted centroid of what is
    left, when that is about as long as it is wide (:data:`PALM_ASPECT`): a
    palm. None when the window holds no skin, or what is left is elongated
    (a palm with its forearm, or two things).
    """
    x, y, w, h = window
    if w <= 0 or h <= 0:
        return None
    patch = prob[y : y + h, x : x + w]
    skin = (patch >= skin_threshold).astype(np.uint8)
    dist = skin_distance(skin, _CLOSE_3)
    rho = OPEN_FRACTION * float(dist.max())
    if rho < 1:
        return None
    # an opening by a disc: the disc swept over the skin at least its radius deep
    k = int(np.ceil(rho))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    kept = cv2.bitwise_and(cv2.dilate((dist >= rho).astype(np.uint8), disc), skin)
    m = cv2.moments(patch * kept)
    if m["m00"] <= 0:
        return None
    # the axes of the kept skin's second moments: their ratio is its elongation
    a, b, c = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = float(np.hypot((a - b) / 2.0, c))
    low, high = (a + b) / 2.0 - spread, (a + b) / 2.0 + spread
    if high > PALM_ASPECT**2 * max(low, 1e-9):
        return None
    return np.array([m["m10"] / m["m00"] + x, m["m01"] / m["m00"] + y])


class PalmFollower:
    """The palm centre of each frame's hand window, smoothed causally.

    Parameters
    ----------
    limits : HandLimits
        Hand sizes in the map's pixels.
    skin_threshold : int
        Map value (0-255) from which a pixel counts as skin.
    """

    def __init__(self, limits: HandLimits, skin_threshold: int) -> None:
        self.limits, self.skin_threshold = limits, skin_threshold
        self.palm: np.ndarray | None = None  # the last reported palm
        self._offset: np.ndarray | None = None  # its running offset from the window centre
        self._step = np.zeros(2)  # the palm's last move
        self._radius: float | None = None  # its half width while the window held the hand
        self._merged = False
        self._held = 0  # merged frames in a row the palm was expected, not read
        #: whether this frame's palm was read from the map (not carried over)
        self.read = False

    def reset(self) -> None:
        """Forget the palm (the hand was lost or the tracker restarted elsewhere)."""
        self.palm = self._offset = self._radius = None
        self._step = np.zeros(2)
        self._merged = False
        self._held = 0

    def update(self, prob: np.ndarray, window: Box, window_center: np.ndarray) -> np.ndarray:
        """The palm centre for this frame's window (its centre when no palm is found), px."""
        mean = self.limits.mean_size
        frame_size = (prob.shape[1], prob.shape[0])
        widest = 0.5 * float(self.limits.max_size.min())  # a palm is narrower than a hand
        merged = window[2] > MERGED_HAND_SIZES * mean[0] or \
            window[3] > MERGED_HAND_SIZES * mean[1]
        # where the palm goes on from where it was: its last move again, for
        # the first HOLD_FRAMES merged frames (their moves are not measured)
        held = self._held < HOLD_FRAMES
        expected = None if self.palm is None else self.palm + held * self._step
        if merged and expected is not None:
            # the hand-sized box around it: the merged skin does not move it
            side = SEARCH_HAND_SIZES * float(mean.max())
            region = intersection(window, centered(expected, np.array([side, side]), frame_size))
        else:
            # a little beyond the window: it may end across the palm (a
            # window that shrank onto the fingers)
            grow = GROW_HAND_SIZES * mean
            region = clip_box((window[0] - grow[0], window[1] - grow[1],
                               window[2] + 2 * grow[0], window[3] + 2 * grow[1]), frame_size)
        cap = np.inf if self._radius is None else RADIUS_SLACK * self._radius
        found = palm_peak(prob, region, self.skin_threshold, near=expected, cap=cap)
        # how palm-like the peak is: 0 below SOLID_PALM[0] of a hand, 1 above [1]
        low, high = SOLID_PALM
        trust = 0.0 if found is None or found.radius > widest else \
            min(1.0, max(0.0, (found.radius / float(mean.min()) - low) / (high - low)))
        self.read = trust > 0
        if merged and expected is not None:
            # the palm where it was seen, unless a solid one is found near it
            palm = found.center if found is not None and trust >= 0.5 else expected
            offset = palm - window_center
        else:
            # no solid palm: the window's skin without its fingers, when that
            # is a palm, else the window's centre
            rest = fingerless_center(prob, window, self.skin_threshold) if trust < 1 else None
            offset = np.zeros(2) if rest is None else (1.0 - trust) * (rest - window_center)
            if found is not None and trust > 0:
                offset = offset + trust * (found.center - window_center)
                self._radius = found.radius if self._radius is None else \
                    0.8 * self._radius + 0.2 * found.radius
            if self._offset is not None and not self._merged:
                # halfway a frame towards the new offset
                offset = OFFSET_WEIGHT * offset + (1.0 - OFFSET_WEIGHT) * self._offset
        palm = window_center + offset
        self._step = np.zeros(2) if self.palm is None else palm - self.palm
        self._held = self._held + 1 if merged and not (found is not None and trust >= 0.5) else 0
        self._offset, self.palm, self._merged = offset, palm, merged
        return palm

