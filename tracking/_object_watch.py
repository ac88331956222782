"""Keeping the object located between SIFT detections (private to tracking.video).

SIFT costs tens of milliseconds a frame, the rest of the camera path about one,
so the object is found with SIFT once and then *followed*: its grey patch at
the last detection is matched (normalised cross-correlation, half resolution,
a few px around where it was) in every frame, which also tells whether it is
unchanged (score near 1), moved (peak elsewhere) or covered by the hand (low
score). SIFT runs again only when needed: the object was never found, it has
been followed for long, or it is lost to the template while the hand is away.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import cv2
import numpy as np

from perception.constraints import Box, clip_box


class Locator(Protocol):
    """What is needed of a ``perception.sift.ObjectLocator``."""

    def locate(self, frame_bgr: np.ndarray, roi: Box | None = None) -> Any: ...


# When SIFT runs again and how the object is followed in between.
#: SIFT re-detection period while the hand is away from the object, frames
#: (corrects slow drift of the template following).
REDETECT_EVERY = 90
#: Least frames between two re-detections after the template lost the object.
REDETECT_MIN_INTERVAL = 10
#: Period of whole-frame SIFT searches while the object is not found, frames.
SEARCH_EVERY = 15
#: Re-detection searches the object's box grown by this many object sizes.
ROI_MARGIN = 0.25
#: Resolution of the template following, fraction of the frame's (a 150 px
#: object is a 37 px template, its sub-pixel peak within about a px of the
#: frame's; a third cheaper than 0.5 at the same object error).
FOLLOW_SCALE = 0.25
#: Farthest the object is followed from one frame to the next, px.
MAX_SHIFT_PX = 16
#: Score at the current place from which the object is taken as unmoved (the
#: search is skipped).
UNCHANGED_NCC = 0.93
#: Below this best score the template has lost the object (covered, turned).
FOLLOW_MIN_NCC = 0.5
#: The object is reported where it was last seen for at most this many frames
#: after the template lost it.
HOLD_FRAMES = 60
#: A detection whose size differs from the first one's by more than this
#: fraction is rejected (a degenerate homography).
MAX_SIZE_CHANGE = 0.3
#: A pixel of the object's box "still shows the object" when no BGR channel
#: differs by more than this from the object's look at the last detection
#: (grey levels; above lighting drift and noise).
SAME_COLOUR_LEVELS = 40
#: Skin seen at a detection is the object's own (a skin-hued part of it, the
#: coffee in a cup) when at most this fraction of its connected skin lies
#: beyond the outline grown by :data:`OUTLINE_SLACK` of the object's size; skin
#: that goes on past the outline is something else (a hand or an arm over or
#: beside it, a wrong outline around a resting hand) and is left out of the look.
FOREIGN_OUTSIDE = 0.1
OUTLINE_SLACK = 0.06
#: The look's skin is examined in the object's box grown by this fraction of its
#: size on each side (enough to see skin go on past the outline).
LOOK_MARGIN = 0.2
#: A look pixel left out (a hand was there): no frame pixel is within
#: :data:`SAME_COLOUR_LEVELS` of it.
NO_LOOK = -4 * SAME_COLOUR_LEVELS - 255
#: While the hand is away and the object was last seen unmoved, it is followed
#: only every this many frames: nothing else moves it.
FAR_CHECK_EVERY = 5
#: An object found by its outline (``by_outline``: a plain one, no texture to
#: follow inside it) is followed with its box grown by this many object sizes
#: on each side: its edges against the table are what the template sees.
OUTLINE_FOLLOW_MARGIN = 0.2
#: An object found by its outline is lost to the following (covered, or gone
#: from where it is followed, whose table the grown box still matches) when
#: its colour fills less than this fraction of its outline as at the detection.
OUTLINE_KEPT = 0.5
#: An object found by its outline is not where the hand window is (a resting
#: hand of a skin-hued object's colour), nor where the face is: not within the
#: face box grown by this many face sizes on each side (hair above it, the
#: neck below; a skin-hued or blond object's colour is the face's or the hair's).
FACE_MARGIN = 0.6


def _inside(point: np.ndarray, box: Box | None) -> bool:
    """Whether ``point`` (px) lies in ``box`` (x, y, w, h px; False for None)."""
    if box is None:
        return False
    x, y, w, h = box
    return bool(x <= point[0] <= x + w and y <= point[1] <= y + h)


def _outline_size(corners: np.ndarray) -> float:
    """Square root of the outline's area, px (0 for a non-convex outline)."""
    quad = np.asarray(corners, dtype=np.float32).reshape(-1, 1, 2)
    if not cv2.isContourConvex(quad):
        return 0.0
    return float(np.sqrt(abs(cv2.contourArea(quad))))


class ObjectWatch:
    """The object's position frame by frame, from rare SIFT detections.

    Attributes
    ----------
    corners : ndarray, shape (4, 2), px, or None when not found
    inliers : int, RANSAC inliers of the detection being followed
    """

    def __init__(self, locator: Locator, frame_size: tuple[int, int],
                 skin: Callable[[np.ndarray], np.ndarray] | None = None,
                 face: Box | None = None):
        self.locator = locator
        #: the face box (px): an object found by its outline is not there
        self.face = face
        #: some detection was made (the object was found in the video)
        self.found_ever = False
        self._by_outline = False  # the detection followed was by outline
        self._outline_fill = 0.0  # its colour's fill of its outline then
        #: the skin mask (bool) of a BGR patch: when given, only the object's
        #: own skin is in the look (:meth:`keep_own_skin`); None: the whole box
        self.skin = skin
        self.frame_size = frame_size
        self.corners: np.ndarray | None = None
        # the template's centre as detected, moved with the outline: under
        # perspective it is not the mean of the corners (several px apart)
        self._center_offset = np.zeros(2)
        self.inliers = 0
        self._template: np.ndarray | None = None
        self._template_zero = np.zeros(0, np.float32)  # raveled, minus its mean
        self._template_energy = 0.0  # sum of squares of _template_zero
        self._look: np.ndarray | None = None  # colour patch of the box at detection
        self._look_offset = np.zeros(2)  # its top left less the object's centre then, px
        self._look_clean = False  # taken while the hand was away from the object
        #: (x0, y0, x1, y1) in the look of its pixels that can match, or None
        self._look_span: tuple[int, int, int, int] | None = None
        self._origin = np.zeros(2)  # top left of the template box, px (float)
        self._first_size = 0.0
        self._last_try = -(10**9)
        self._last_detect = -(10**9)
        self._last_good = -(10**9)
        self._last_follow = -(10**9)
        self._unmoved = False
        self._derived_of: np.ndarray | None = None  # the outline _derived_cache is of
        self._derived_cache: tuple[np.ndarray, Box] = (np.zeros(2), (0, 0, 1, 1))

    @property
    def center(self) -> np.ndarray | None:
        """Object centre, shape (2,), px, or None."""
        if self.corners is None:
            return None
        return self._derived()[0].copy()

    @property
    def detected_at(self) -> int:
        """The frame of the detection being followed (a large negative number before any)."""
        return self._last_detect

    @property
    def size(self) -> float:
        """Object size (square root of the outline's area), px."""
        return 0.0 if self.corners is None else _outline_size(self.corners)

    @property
    def box(self) -> Box | None:
        """Axis-aligned box around the outline, px."""
        if self.corners is None:
            return None
        return self._derived()[1]

    def _derived(self) -> tuple[np.ndarray, Box]:
        """The centre and the box of the current outline, computed once per outline.

        They are read several times a frame, and the outline changes only where
        a new array is assigned to ``corners`` (never in place).
        """
        corners = self.corners
        assert corners is not None
        if self._derived_of is not corners:
            x0, y0 = np.floor(corners.min(axis=0))
            x1, y1 = np.ceil(corners.max(axis=0))
            box = clip_box((x0, y0, x1 - x0, y1 - y0), self.frame_size)
            self._derived_cache = (corners.mean(axis=0) + self._center_offset, box)
            self._derived_of = corners
        return self._derived_cache

    # ---------------------------------------------------------------- SIFT
    def _detect(self, index: int, frame: np.ndarray, hand_near: bool = False,
                hand: Box | None = None) -> None:
        roi = None
        box = self.box
        if box is not None:
            grow = ROI_MARGIN * self.size
            x, y, w, h = box
            roi = clip_box((x - grow, y - grow, w + 2 * grow, h + 2 * grow), self.frame_size)
        self._last_try = index
        found = self.locator.locate(frame, roi=roi)
        if found is None and roi is not None and self._by_outline:
            # a plain object is looked for by its outline in the whole frame at
            # a tenth of SIFT's cost: where the hand set it down, once it is away
            found = self.locator.locate(frame)
        if found is None:
            return
        corners = np.asarray(found.corners, dtype=np.float64).reshape(4, 2)
        size = _outline_size(corners)
        if size <= 0:
            return
        by_outline = bool(getattr(found, "by_outline", False))
        if by_outline and (self._at_face(corners.mean(axis=0))
                           or _inside(corners.mean(axis=0), hand)):
            return
        self._by_outline = by_outline
        if self._first_size and abs(size / self._first_size - 1.0) > MAX_SIZE_CHANGE:
            return
        self._first_size = self._first_size or size
        self.corners = corners
        center = getattr(found, "center", None)  # a stand-in locator may give none
        self._center_offset = np.zeros(2) if center is None else \
            np.asarray(center, dtype=np.float64).reshape(2) - corners.mean(axis=0)
        self._derived_of = None
        self.inliers = int(found.inliers)
        self._last_detect = self._last_good = index
        self.found_ever = True
        self._take_template(frame, OUTLINE_FOLLOW_MARGIN * size if by_outline else 0.0)
        if by_outline:
            fill = getattr(self.locator, "outline_fill", None)
            self._outline_fill = 0.0 if fill is None or self.box is None else \
                float(fill(frame, self.box))
        self._take_look(frame, hand_near, hand)

    def _shows_colour(self, frame: np.ndarray) -> bool:
        """Whether the followed outline still shows the object's colour
        (:data:`OUTLINE_KEPT`); True for a locator that cannot tell."""
        fill = getattr(self.locator, "outline_fill", None)
        box = self.box
        if fill is None or box is None:
            return True
        return bool(fill(frame, box) >= OUTLINE_KEPT * self._outline_fill)

    def _at_face(self, point: np.ndarray) -> bool:
        """Whether ``point`` (px) lies in the face box grown by :data:`FACE_MARGIN`."""
        if self.face is None:
            return False
        x, y, w, h = self.face
        grow_x, grow_y = FACE_MARGIN * w, FACE_MARGIN * h
        return bool(x - grow_x <= point[0] <= x + w + grow_x
                    and y - grow_y <= point[1] <= y + h + grow_y)

    def _take_template(self, frame: np.ndarray, margin: float = 0.0) -> None:
        box = self.box
        if box is None:
            return
        x, y, w, h = box
        if margin > 0:
            x, y, w, h = clip_box((x - margin, y - margin, w + 2 * margin, h + 2 * margin),
                                  self.frame_size)
        grey = cv2.cvtColor(frame[y : y + h, x : x + w], cv2.COLOR_BGR2GRAY)
        s = FOLLOW_SCALE
        small = cv2.resize(grey, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        self._template = small if min(small.shape) >= 8 else None
        zero = small.astype(np.float32).ravel()
        zero -= zero.mean()
        self._template_zero, self._template_energy = zero, float(zero @ zero)
        self._unmoved = False
        self._origin = np.array([x, y], dtype=np.float64)

    def _take_look(self, frame: np.ndarray, hand_near: bool, hand: Box | None) -> None:
        """Keep the object's colours as this detection shows them, unless a hand
        may be in them.

        A detection made while the hand is at the object (it holds it, or has
        just let go) sees the hand over part of the box; a look taken then
        would later zero the hand wherever it comes back to the same place
        (:meth:`zero_object_pixels`). So a look taken while the hand was away
        is kept, moved with the object, over one taken while it is near; and
        when there is none yet, the pixels under the hand window are left out
        of the look until a detection with the hand away replaces it.
        """
        box = self.box
        if box is None:
            return
        if hand_near and self._look is not None and self._look_clean:
            return
        x, y, w, h = box
        look = frame[y : y + h, x : x + w].astype(np.int16)
        if hand_near and hand is not None:
            hx, hy, hw, hh = hand
            look[max(hy - y, 0) : max(hy + hh - y, 0), max(hx - x, 0) : max(hx + hw - x, 0)] = \
                NO_LOOK
        own = self._own_skin(frame)
        if own is not None:
            look[~own] = NO_LOOK
        self._look, self._look_clean = look, not hand_near
        self._look_offset = np.array([x, y], dtype=np.float64) - self._derived()[0]
        self._look_changed()

    def keep_own_skin(self, skin: Callable[[np.ndarray], np.ndarray],
                      frame: np.ndarray) -> None:
        """From now on keep only the object's own skin in its look (this
        frame's look too, when it was taken from ``frame``).

        For an object that is not skin-coloured as a whole: where it (or the
        table seen in its box) is not skin it does not attract CAMShift, and
        what is skin there in a later frame - within
        :data:`SAME_COLOUR_LEVELS` of its colour or not, a hand's fingers over
        a beige table - is something in front of it.
        """
        self.skin = skin
        if self._look is not None and self._last_detect == self._last_try:
            own = self._own_skin(frame)
            if own is not None and own.shape == self._look.shape[:2]:
                self._look[~own] = NO_LOOK
                self._look_changed()

    def _own_skin(self, frame: np.ndarray) -> np.ndarray | None:
        """The pixels of the object's box that are its own skin-hued ones,
        shape (h, w) of the box, or None when no skin model is given: skin
        (:attr:`skin`) that does not go on past the outline
        (:data:`FOREIGN_OUTSIDE`)."""
        box, corners = self.box, self.corners
        if self.skin is None or box is None or corners is None:
            return None
        size = max(self.size, 1.0)
        grow = LOOK_MARGIN * size
        x, y, w, h = box
        rx, ry, rw, rh = clip_box((x - grow, y - grow, w + 2 * grow, h + 2 * grow),
                                  self.frame_size)
        skin = np.asarray(self.skin(frame[ry : ry + rh, rx : rx + rw]), dtype=np.uint8)
        count, labels = cv2.connectedComponents(skin, connectivity=8)
        inside = np.zeros((rh, rw), np.uint8)
        cv2.fillConvexPoly(inside, np.round(corners - (rx, ry)).astype(np.int32), 1)
        radius = max(1, int(round(OUTLINE_SLACK * size)))
        grown = cv2.dilate(inside, cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1)))
        total = np.bincount(labels.ravel(), minlength=count)
        outside = np.bincount(labels[grown == 0], minlength=count)
        own = outside <= FOREIGN_OUTSIDE * total
        own[0] = False  # not skin
        return own[labels][y - ry : y - ry + h, x - rx : x - rx + w]

    def _look_changed(self) -> None:
        """Note the part of the look that can still match (not :data:`NO_LOOK`)."""
        look = self._look
        self._look_span = None
        if look is None:
            return
        rows = np.flatnonzero((look[..., 0] != NO_LOOK).any(axis=1))
        if rows.size:
            cols = np.flatnonzero((look[rows[0] : rows[-1] + 1, :, 0] != NO_LOOK).any(axis=0))
            self._look_span = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)

    def zero_object_pixels(self, frame: np.ndarray, prob: np.ndarray, step: int = 1,
                           within: Box | None = None) -> None:
        """Zero ``prob`` where the frame still shows the object as it looked.

        For a skin-coloured object: its own pixels must not attract CAMShift,
        but a hand in front of it differs from the stored look and is kept -
        unlike zeroing the whole box, which would cut the hand off at the grasp.

        Parameters
        ----------
        frame : ndarray, shape (h, w, 3), uint8
        prob : ndarray, shape (h // step, w // step), uint8
            The skin map, modified in place.
        step : int
            Pixel (i, j) of ``prob`` stands for pixel (step i, step j) of the
            frame, which alone is compared (a map at 1 / step resolution).
        within : (x, y, w, h) of ``prob``'s pixels, or None
            Only this part of the map is looked at (where it is zero
            already, e.g. outside the tracker's search region, there is
            nothing to zero).
        """
        span = self._look_span
        if self._look is None or self.corners is None or span is None:
            return
        x0, y0 = (int(v) for v in np.round(self._derived()[0] + self._look_offset))
        # the part of the look that can match, in frame px
        sx0, sy0, sx1, sy1 = x0 + span[0], y0 + span[1], x0 + span[2], y0 + span[3]
        # the first map pixel whose frame pixel lies in it, and the end
        mx0, my0 = -(-max(sx0, 0) // step), -(-max(sy0, 0) // step)
        mx1 = min(-(-min(sx1, frame.shape[1]) // step), prob.shape[1])
        my1 = min(-(-min(sy1, frame.shape[0]) // step), prob.shape[0])
        if within is not None:
            wx, wy, ww, wh = within
            mx0, my0 = max(mx0, wx), max(my0, wy)
            mx1, my1 = min(mx1, wx + ww), min(my1, wy + wh)
        if mx1 <= mx0 or my1 <= my0:
            return
        fx0, fy0, fx1, fy1 = mx0 * step, my0 * step, mx1 * step, my1 * step
        look = self._look[fy0 - y0 : fy1 - y0 : step, fx0 - x0 : fx1 - x0 : step]
        seen = frame[fy0:fy1:step, fx0:fx1:step]
        diff = np.abs(seen.astype(np.int16) - look).max(axis=2)
        region = prob[my0:my1, mx0:mx1]
        region[diff <= SAME_COLOUR_LEVELS] = 0

    # ------------------------------------------------------------ following
    def _score(self, window: np.ndarray) -> float:
        """Normalised cross-correlation of one template-sized window with the template.

        ``cv2.TM_CCOEFF_NORMED`` at one place, computed directly: OpenCV's
        matchTemplate costs as much for one place as for the whole search.
        """
        values = window.astype(np.float32).ravel()
        values -= values.mean()
        energy = float(values @ values) * self._template_energy
        return float(values @ self._template_zero) / np.sqrt(energy) if energy > 0 else 0.0

    def _follow(self, frame: np.ndarray) -> float:
        """Move the outline to the template's best match nearby; return its score."""
        if self._template is None or self.corners is None:
            return 0.0
        s = FOLLOW_SCALE
        th, tw = self._template.shape
        x, y = int(round(self._origin[0])), int(round(self._origin[1]))
        m = MAX_SHIFT_PX
        rx, ry, rw, rh = clip_box(
            (x - m, y - m, tw / s + 2 * m, th / s + 2 * m), self.frame_size
        )
        grey = cv2.cvtColor(frame[ry : ry + rh, rx : rx + rw], cv2.COLOR_BGR2GRAY)
        region = cv2.resize(grey, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        if region.shape[0] < th or region.shape[1] < tw:
            return 0.0
        # where the template was, in the region (plain min / max: np.clip costs
        # more than the match here)
        hx = min(max(round((x - rx) * s), 0), region.shape[1] - tw)
        hy = min(max(round((y - ry) * s), 0), region.shape[0] - th)
        window = region[hy : hy + th, hx : hx + tw]
        score_here = self._score(window)
        if score_here >= UNCHANGED_NCC:
            return score_here
        scores = cv2.matchTemplate(region, self._template, cv2.TM_CCOEFF_NORMED)
        _, best, _, (bx, by) = cv2.minMaxLoc(scores)
        if best < FOLLOW_MIN_NCC:
            return float(best)
        # sub-pixel peak: a parabola through the best score and its neighbours
        peak = np.array([bx, by], dtype=np.float64)
        for axis, (lo, hi) in enumerate(((bx - 1, bx + 1), (by - 1, by + 1))):
            limit = scores.shape[1 - axis]
            if 0 <= lo and hi < limit:
                if axis == 0:
                    a, b, cc = scores[by, lo], scores[by, bx], scores[by, hi]
                else:
                    a, b, cc = scores[lo, bx], scores[by, bx], scores[hi, bx]
                denominator = a - 2 * b + cc
                if denominator < 0:
                    peak[axis] += 0.5 * (a - cc) / denominator
        origin = np.array([rx, ry]) + peak / s
        shift = origin - self._origin
        self._origin = origin
        self.corners = self.corners + shift
        return float(best)

    def step(self, index: int, frame: np.ndarray, hand_near: bool,
             hand: Box | None = None) -> None:
        """Follow the object in this frame and re-detect it when due.

        ``hand_near``: the hand is at the object (its window, ``hand``, frame
        px, when known), so a detection now may see the hand over it.
        """
        if self.corners is None:
            if index - self._last_try >= SEARCH_EVERY:
                self._detect(index, frame, hand_near, hand)
            return
        away = not hand_near
        if away and self._unmoved and index - self._last_follow < FAR_CHECK_EVERY:
            # the object stands where it was last seen unmoved: only the hand moves it
            self._last_good = index
            return
        score = self._follow(frame)
        if self._by_outline and score >= FOLLOW_MIN_NCC and not self._shows_colour(frame):
            score = 0.0
        self._last_follow = index
        self._unmoved = score >= UNCHANGED_NCC
        if score >= FOLLOW_MIN_NCC:
            self._last_good = index
        periodic = away and index - self._last_detect >= REDETECT_EVERY
        lost = score < FOLLOW_MIN_NCC and away
        if (periodic or lost) and index - self._last_try >= REDETECT_MIN_INTERVAL:
            self._detect(index, frame, hand_near, hand)
        if self.corners is not None and index - self._last_good > HOLD_FRAMES:
            self.corners, self._template, self.inliers = None, None, 0
