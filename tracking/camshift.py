"""CAMShift hand tracker with prediction, exclusion, loss detection and recovery.

002: the skin-probability map is searched with CAMShift (mean shift on the map,
window size adapted from the zeroth moment M00) starting from a window placed
by the kinematic constraints; Holt prediction places each next window.

CAMShift alone drifts to whatever skin-coloured mass is nearest (users report
it jumping to the face, the forearm, or a skin-coloured object), so around the
bare algorithm this tracker:

* zeroes *excluded* boxes in the map (the face, a skin-coloured object);
* starts every search from a hand-sized window at the predictor's forecast, so
  the window cannot keep growing over two blobs;
* cuts an elongated blob (hand plus bare forearm) down to its *distal end* -
  the end where the skin does not continue, away from where the arm enters -
  or, when its two ends look alike, to the skin around the palm;
* declares the hand *lost* when the window collapses, M00 is near zero, the
  blob is larger than a hand could be (constraints) or the centre jumps too far;
* bridges lost frames with the predictor and re-acquires the hand from the
  skin blobs inside a window that widens with every lost frame, nearest to
  the prediction first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import cv2
import numpy as np

from perception.constraints import Box, HandLimits, KinematicConstraints
from tracking.forearm import (
    EDGE_SKIN_THRESHOLD,
    LONG_WINDOW,
    Candidate,
    box_center,
    centered,
    continues_beyond,
    distal_end,
    palm_center,
    union,
)
from tracking.holt import HoltPredictor

#: The closing that joins a speckled skin map into blobs (3 x 3).
_CLOSE = np.ones((3, 3), np.uint8)


class Predictor(Protocol):
    """What the tracker needs of a predictor (Holt, Kalman)."""

    @property
    def initialized(self) -> bool: ...

    def predict(self) -> np.ndarray: ...

    def update(self, z: np.ndarray | None) -> None: ...


#: CAMShift termination: at most this many mean-shift iterations.
ITERATIONS = 10
#: Lost when M00 / (255 * window area) is below this: the window holds almost
#: no skin probability.
MIN_M00_FRACTION = 0.05
#: The back-projected region around the search window, in hand sizes per side
#: (CAMShift may grow the window into it).
SEARCH_MARGIN = 1.0
#: Each lost frame widens the recovery window by this many hand sizes per side.
RECOVERY_GROWTH = 0.75
#: After this many lost frames the whole frame is searched.
MAX_BRIDGE_FRAMES = 15


@dataclass(frozen=True)
class CamshiftConfig:
    """Parameters of :class:`CamshiftTracker`.

    Attributes
    ----------
    eps : float
        CAMShift termination: stop when the window moves less than this, px
        (or after :data:`ITERATIONS` mean-shift iterations).
    max_jump_px : float
        Lost when the new centre is further than this from the forecast, px
        (widened by :data:`RECOVERY_GROWTH` per lost frame during recovery). 60 px
        at 640 x 480 and 30 fps: about twice the largest error of the Holt
        forecast (0.7, 0.3) of the true hand centre in 12 simulated videos
        (seed 3: 1,570 frames, median 3 px, 99th percentile 19 px, largest
        32 px; the hand moves at most 40 px a frame). On the truth tracks of
        36 harder simulated videos (hard, webcam and combined scenes) the
        largest one-step error of the default Holt forecast is 38 px and the
        largest step of the hand 48 px a frame. Scaled with the frame
        (:meth:`scaled`).
    min_size_px : int
        Lost when the CAMShift box is narrower than this: a collapsed window.
    skin_threshold : int
        Map value (0-255) from which a pixel counts as skin for blob analysis.
    min_blob_px : int
        Smallest skin blob (pixels) that can be a hand.
    exclude_margin_px : int
        Excluded boxes are grown by this on every side before zeroing, px.
    blob_step_px : int
        The hand is cut from a bare forearm's blob by its axis and free end,
        found from every ``blob_step_px``-th pixel in x and y (2: 4x cheaper
        than every pixel, the centre moves < 1 px).
    """

    eps: float = 1.0
    max_jump_px: float = 60.0
    min_size_px: int = 6
    skin_threshold: int = 64
    min_blob_px: int = 40
    exclude_margin_px: int = 6
    blob_step_px: int = 2

    def scaled(self, factor: float) -> CamshiftConfig:
        """The same tracker for maps ``factor`` times the frame's resolution.

        Lengths in px scale by ``factor``, the blob area by its square; map
        values, iteration counts and fractions of hand sizes do not change.
        The blob is still sampled every ``blob_step_px`` pixels where that
        leaves at least a pixel between samples of the full frame.
        """
        if not 0 < factor <= 1:
            raise ValueError(f"factor: expected a value in (0, 1], got {factor}")
        return replace(
            self,
            eps=self.eps * factor,
            max_jump_px=self.max_jump_px * factor,
            min_size_px=max(1, round(self.min_size_px * factor)),
            min_blob_px=max(1, round(self.min_blob_px * factor * factor)),
            exclude_margin_px=max(1, round(self.exclude_margin_px * factor)),
            blob_step_px=max(1, round(self.blob_step_px * factor)),
        )


@dataclass(frozen=True, eq=False)
class HandObservation:
    """The hand in one frame.

    Attributes
    ----------
    center : ndarray, shape (2,), px
        Centre of skin mass of the hand; the forecast when ``lost``.
    box : (x, y, w, h), px
        The hand window (the last one when ``lost``).
    m00 : float
        Zeroth moment of the map in the window (sum of 0-255 values).
    lost : bool
        Whether the hand was not found in this frame.
    predicted : ndarray, shape (2,), px
        The forecast the search started from.
    """

    center: np.ndarray
    box: Box
    m00: float
    lost: bool
    predicted: np.ndarray


class CamshiftTracker:
    """Track the hand on skin-probability maps, one frame per :meth:`update`.

    Parameters
    ----------
    config : CamshiftConfig
    predictor : Holt or Kalman predictor, optional
        Forecasts each next window; ``HoltPredictor()`` when omitted.
    constraints : KinematicConstraints, optional
        Hand size and position priors; ``KinematicConstraints.default()`` when omitted.
    face_box : (x, y, w, h), optional
        The face the constraints are relative to (the prior's face when None).
    """

    def __init__(
        self,
        config: CamshiftConfig = CamshiftConfig(),
        predictor: Predictor | None = None,
        constraints: KinematicConstraints | None = None,
        face_box: Box | None = None,
    ) -> None:
        self.config = config
        self.predictor: Predictor = predictor if predictor is not None else HoltPredictor()
        self.constraints = (
            constraints if constraints is not None else KinematicConstraints.default()
        )
        self.face_box = face_box
        self.window: Box | None = None
        self.lost_frames = 0
        self._start: Box | None = None
        self._limits_cache: tuple[tuple[int, int], HandLimits] | None = None

    # ----------------------------------------------------------------- state
    def start(self, window: Box) -> None:
        """Place the first search window (e.g. ``constraints.initial_window``)."""
        self._start = window
        self.window = None
        self.lost_frames = 0

    def _limits(self, frame_size: tuple[int, int]) -> HandLimits:
        # the face does not move during a video: the limits are computed once
        if self._limits_cache is None or self._limits_cache[0] != frame_size:
            limits = self.constraints.hand_limits(self.face_box, frame_size)
            self._limits_cache = (frame_size, limits)
        return self._limits_cache[1]

    def forecast(self, frame_size: tuple[int, int]) -> np.ndarray:
        """Where the hand is expected in the next frame, shape (2,), px."""
        if self.predictor.initialized:
            return np.asarray(self.predictor.predict(), dtype=np.float64)
        if self.window is not None:
            return box_center(self.window)
        if self._start is not None:
            return box_center(self._start)
        window = self.constraints.initial_window(self.face_box, frame_size)
        return box_center(window)

    def search_region(self, frame_size: tuple[int, int]) -> Box:
        """The part of the next frame :meth:`update` will read, px.

        Callers may back-project only this region (the rest of the map zero):
        it is what keeps tracking several times cheaper than the full frame.
        """
        limits = self._limits(frame_size)
        size = limits.mean_size
        if self.window is not None:
            size = np.maximum(size, np.asarray(self.window[2:], dtype=float))
        if self.window is None and self._start is None:
            return (0, 0, frame_size[0], frame_size[1])
        if self.lost_frames >= MAX_BRIDGE_FRAMES:
            return (0, 0, frame_size[0], frame_size[1])
        grow = SEARCH_MARGIN + self.lost_frames * RECOVERY_GROWTH
        if self.window is None and self._start is not None:
            size = np.maximum(size, np.asarray(self._start[2:], dtype=float))
            grow = max(grow, 2.0)
        center = self.forecast(frame_size)
        return centered(center, size * (1.0 + 2.0 * grow), frame_size)

    # ---------------------------------------------------------------- update
    def update(
        self, prob_map: np.ndarray, exclude_boxes: Sequence[Box] = ()
    ) -> HandObservation:
        """Find the hand in one skin-probability map.

        Parameters
        ----------
        prob_map : ndarray, shape (h, w), uint8
            Skin probability (SkinModel.back_project), 0 outside the search region.
        exclude_boxes : sequence of (x, y, w, h)
            Regions that are skin-coloured but not the hand (face, object).

        Returns
        -------
        HandObservation
        """
        if prob_map.ndim != 2 or prob_map.dtype != np.uint8:
            raise ValueError(
                f"prob_map: expected an (h, w) uint8 map, got {prob_map.shape} {prob_map.dtype}"
            )
        height, width = prob_map.shape
        frame_size = (width, height)
        prob = prob_map
        if exclude_boxes:
            prob = prob_map.copy()
            m = self.config.exclude_margin_px
            for x, y, w, h in exclude_boxes:
                prob[max(0, y - m) : max(0, y + h + m), max(0, x - m) : max(0, x + w + m)] = 0
        predicted = self.forecast(frame_size)
        limits = self._limits(frame_size)
        candidate: Candidate | None = None
        if self.window is not None and self.lost_frames == 0:
            # the window's size clipped to the limits (plain min / max: np.clip
            # costs several times more on two numbers)
            size = np.array([min(max(float(v), float(lo)), float(hi)) for v, lo, hi in
                             zip(self.window[2:], limits.min_size, limits.max_size,
                                 strict=True)])
            candidate = self._camshift(prob, centered(predicted, size, frame_size), limits)
            candidate = self._gated(candidate, predicted, 0, frame_size)
        if candidate is None:
            region = self.search_region(frame_size)
            candidate = self._acquire(prob, region, predicted, limits)
            candidate = self._gated(candidate, predicted, self.lost_frames + 1, frame_size)
        if candidate is None:
            self.predictor.update(None)
            self.lost_frames += 1
            box = self.window if self.window is not None else centered(
                predicted, limits.mean_size, frame_size
            )
            return HandObservation(predicted, box, 0.0, True, predicted)
        self.predictor.update(candidate.center)
        self.window = candidate.box
        self.lost_frames = 0
        return HandObservation(candidate.center, candidate.box, candidate.m00, False, predicted)

    def _gated(
        self,
        candidate: Candidate | None,
        predicted: np.ndarray,
        lost: int,
        frame_size: tuple[int, int],
    ) -> Candidate | None:
        """Loss detection: a candidate too far from the forecast or implausible is dropped."""
        if candidate is None:
            return None
        if self.predictor.initialized and lost < MAX_BRIDGE_FRAMES:
            reach = self.config.max_jump_px * (1.0 + lost * RECOVERY_GROWTH)
            if float(np.hypot(*(candidate.center - predicted))) > reach:
                return None
        if not self.constraints.plausible_hand(candidate.box, self.face_box, frame_size):
            return None
        return candidate

    def _camshift(self, prob: np.ndarray, window: Box, limits: HandLimits) -> Candidate | None:
        c = self.config
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, ITERATIONS, c.eps)
        rotated, box = cv2.CamShift(prob, window, criteria)
        (cx, cy), (rw, rh), _ = rotated
        if min(rw, rh) < c.min_size_px or box[2] < c.min_size_px or box[3] < c.min_size_px:
            return None  # collapsed window
        x, y, w, h = (int(v) for v in box)
        box = (x, y, w, h)
        m00 = float(prob[y : y + h, x : x + w].sum(dtype=np.float64))
        if m00 < MIN_M00_FRACTION * 255.0 * w * h:
            return None
        too_big = max(rw, rh) > limits.max_size.max()
        # much longer than a hand: the window may run down a bare forearm
        # whose skin map is too speckled for the edge test
        long = max(w, h) > LONG_WINDOW * limits.mean_size.max()
        if too_big or long or continues_beyond(prob, box, EDGE_SKIN_THRESHOLD):
            # the blob goes on past the window (a bare forearm) or is wider than
            # a hand: find the hand at the blob's free end, else around the palm
            frame_size = (prob.shape[1], prob.shape[0])
            around = centered(box_center(window), 3 * limits.mean_size, frame_size)
            found = distal_end(prob, union(box, around), limits, c.blob_step_px, c.skin_threshold,
                               c.min_blob_px, window=box)
            if found is not None:
                return found
            found = palm_center(prob, box, limits, c.skin_threshold, c.min_blob_px)
            if found is not None:
                return found
            if too_big:
                return self._mean_shift(prob, window)
        return Candidate(np.array([cx, cy], dtype=np.float64), box, m00)

    def _mean_shift(self, prob: np.ndarray, window: Box) -> Candidate | None:
        """Fixed-size mean shift: the local mass centre when the blob is ambiguous."""
        c = self.config
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, ITERATIONS, c.eps)
        _, box = cv2.meanShift(prob, window, criteria)
        x, y, w, h = (int(v) for v in box)
        patch = prob[y : y + h, x : x + w]
        moments = cv2.moments(patch)
        if moments["m00"] < MIN_M00_FRACTION * 255.0 * w * h:
            return None
        center = np.array([x + moments["m10"] / moments["m00"],
                           y + moments["m01"] / moments["m00"]])
        return Candidate(center, (x, y, w, h), float(patch.sum(dtype=np.float64)))

    def _acquire(
        self, prob: np.ndarray, region: Box, predicted: np.ndarray, limits: HandLimits
    ) -> Candidate | None:
        """Recovery: the hand-like skin blob in ``region`` nearest the forecast."""
        c = self.config
        x, y, w, h = region
        # a textured hand back-projects as speckled skin: one blob once closed
        mask = cv2.morphologyEx((prob[y : y + h, x : x + w] >= c.skin_threshold).astype(np.uint8),
                                cv2.MORPH_CLOSE, _CLOSE)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        best: Candidate | None = None
        best_distance = np.inf
        for label in range(1, count):
            bx, by, bw, bh, area = (int(v) for v in stats[label])
            if area < c.min_blob_px or (bw < limits.min_size[0] and bh < limits.min_size[1]):
                continue  # a speck, smaller than a hand could be
            box = (bx + x, by + y, bw, bh)
            if bw > limits.max_size[0] or bh > limits.max_size[1]:
                found = distal_end(prob, box, limits, c.blob_step_px, c.skin_threshold,
                                   c.min_blob_px)
                if found is None:
                    found = palm_center(prob, box, limits, c.skin_threshold, c.min_blob_px)
                if found is None:
                    continue  # larger than a hand could be (002 constraints)
                candidate = found
            else:
                patch = prob[box[1] : box[1] + bh, box[0] : box[0] + bw]
                sel = labels[by : by + bh, bx : bx + bw] == label
                weights = patch * sel
                # not cv2.moments: it reads an (n, 2) float array - a blob 2 px
                # wide - as a list of n points, whose centre is off the frame
                mass = float(weights.sum(dtype=np.float64))
                if mass <= 0:
                    continue
                center = np.array([box[0] + weights.sum(axis=0) @ np.arange(bw) / mass,
                                   box[1] + weights.sum(axis=1) @ np.arange(bh) / mass])
                candidate = Candidate(center, box, mass)
            distance = float(np.hypot(*(candidate.center - predicted)))
            if distance < best_distance:
                best, best_distance = candidate, distance
        return best
