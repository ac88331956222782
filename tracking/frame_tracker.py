"""The per-frame work of the camera path: the hand, and the object once located.

Each frame (002): follow the object (:mod:`tracking._object_watch`), look at
the whole frame coarsely to tell the acting hand from resting skin
(:mod:`tracking.hand_choice`), back-project the skin model in the tracker's
search region only, reduced to work pixels (``TrackConfig.work_scale``), zero
what is not the hand (face, resting skin, a skin-coloured object) and track
the hand with CAMShift (:mod:`tracking.camshift`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from perception.constraints import Box, HandLimits, KinematicConstraints, clip_box
from perception.skin import SkinConfig, SkinModel
from tasks.grasp_event import GraspConfig, box_gap
from tracking._object_watch import ObjectWatch
from tracking.camshift import MAX_BRIDGE_FRAMES, CamshiftConfig, CamshiftTracker, Predictor
from tracking.errors import VideoError
from tracking.hand_choice import Blob, HandChoiceConfig, HandChooser, Streak
from tracking.holt import HoltPredictor
from tracking.palm import PalmFollower

#: The object is skin-coloured when this fraction of its box is skin; then the
#: skin map is zeroed where the frame still shows the object as it looked at its
#: detection (a hand in front of it stays). For any other object only its own
#: skin-hued parts are (:meth:`tracking._object_watch.ObjectWatch.keep_own_skin`).
SKIN_OBJECT_FRACTION = 0.2
#: The excluded face box is grown by this fraction of its size on each side and
#: by twice that downwards (neck).
FACE_GROW = 0.25
#: The object is being carried when its centre moved this fraction of a hand
#: length between the frames :data:`CARRY_FRAMES` apart (a transport or a lift
#: moves it 3-5 px a frame; a detection's jitter is about 1 px).
CARRY_SHIFT = 0.25
CARRY_FRAMES = 10
#: A provisional track (a blob taken for its skin and shape, which has not
#: shown it is the hand) is confirmed once its blob moves against the
#: background and its centre moved this fraction of a hand length from where
#: it started: a wall, a box or skin an arm uncovered stays where it is.
#: Until then, a window that moved less than :data:`STATIC_SHIFT` of a hand
#: length over :data:`CARRY_FRAMES` frames is still for the switch rule
#: whatever its skin does.
CONFIRM_SHIFT = 0.5
STATIC_SHIFT = 0.25
#: The frames a backfill set to a resting hand's blob take the palm's offset
#: from this many frames tracked on it: on the first, its resting skin is
#: still zeroed as scenery outside the window the tracker left, and the
#: palm there lay 40 px off on the fingers.
PALM_SETTLE_FRAMES = 3


@dataclass(frozen=True)
class TrackConfig:
    """Parameters of :func:`tracking.video.track_video`.

    Attributes
    ----------
    predictor : str
        ``"holt"`` (002) or ``"kalman"`` (constant velocity, with the variances
        of :mod:`tracking.kalman`).
    grasp : GraspConfig
        The grasp rule (:func:`tasks.grasp_event.grasp_frame`).
    work_scale : float
        Skin back-projection and CAMShift run on the search region reduced to
        this fraction of the frame's resolution (``1 / work_scale`` a whole
        number; ``cv2.INTER_AREA``); windows and centres are scaled back. At
        0.5 they cost about a quarter, and 20 px at full resolution are still
        10 px, well within a hand. 1.0 tracks at full resolution.
    camshift : CamshiftConfig
        In full-resolution px (scaled with :meth:`CamshiftConfig.scaled`).
    hand_choice : HandChoiceConfig
        Telling the acting hand from resting skin, ``--hand``.
    skin : SkinConfig
        Used when the skin model is learned from the video's faces (its
        ``face_frames`` first frames are read to find the face).
    against_background : bool
        Set the skin model against the first frame's colours outside the
        face (:meth:`perception.skin.SkinModel.against_background`): the map
        follows the likelihood ratio of skin to scene, 128 (the ratio 2) the
        threshold. False keeps 002's hue
        histogram, skin from :meth:`perception.skin.SkinModel.threshold` (the
        hue bins holding 0.9 of the learned skin).
    """

    predictor: str = "holt"
    grasp: GraspConfig = field(default_factory=GraspConfig)
    work_scale: float = 0.5
    camshift: CamshiftConfig = field(default_factory=CamshiftConfig)
    hand_choice: HandChoiceConfig = field(default_factory=HandChoiceConfig)
    skin: SkinConfig = field(default_factory=SkinConfig)
    against_background: bool = True

    def __post_init__(self) -> None:
        if self.predictor not in ("holt", "kalman"):
            raise ValueError(f"predictor: expected 'holt' or 'kalman', got {self.predictor!r}")
        step = 1.0 / self.work_scale if self.work_scale > 0 else 0.0
        if not (0 < self.work_scale <= 1 and abs(step - round(step)) < 1e-9):
            raise ValueError(
                f"work_scale: expected 1 / n for a whole n >= 1, got {self.work_scale}"
            )

    @property
    def work_step(self) -> int:
        """Frame pixels per work-map pixel along each axis (``1 / work_scale``)."""
        return round(1.0 / self.work_scale)

    def make_predictor(self, scale: float = 1.0) -> Predictor:
        """A fresh predictor of the configured kind, for positions in px times ``scale``."""
        if self.predictor == "kalman":
            # filterpy imports scipy.stats (0.6-0.8 s): only when Kalman is chosen
            from tracking.kalman import MEASUREMENT_NOISE, PROCESS_NOISE, KalmanPredictor

            # both variances are in px squared
            return KalmanPredictor(PROCESS_NOISE * scale**2, MEASUREMENT_NOISE * scale**2)
        return HoltPredictor()  # its defaults: the one Holt setting of the project


@dataclass(frozen=True, eq=False)
class FrameTrack:
    """One frame's tracks (pixels, origin top left).

    Attributes
    ----------
    frame : int, 0-based index
    t : float, seconds from the first frame
    hand : (x, y, w, h) or None
        The hand window; None when lost.
    predicted : (x, y)
        The forecast the search started from.
    object : (x, y) or None
        Object centre; None when not found.
    object_corners : ndarray, shape (4, 2), or None
    lost : bool
    hand_center : (x, y) or None
        Centre of skin mass of the hand (not always the window's centre).
    object_inliers : int
        RANSAC inliers of the detection in use (0 when none).
    """

    frame: int
    t: float
    hand: tuple[int, int, int, int] | None
    predicted: tuple[float, float]
    object: tuple[float, float] | None
    object_corners: np.ndarray | None
    lost: bool
    hand_center: tuple[float, float] | None = None
    object_inliers: int = 0

    def to_dict(self) -> dict[str, Any]:
        """The ``track --json`` frame object of docs/cli.md."""
        hand = None
        if self.hand is not None:
            cx, cy = self.hand_center if self.hand_center is not None else (
                self.hand[0] + self.hand[2] / 2, self.hand[1] + self.hand[3] / 2)
            hand = {"x": round(cx, 2), "y": round(cy, 2), "w": self.hand[2], "h": self.hand[3]}
        return {
            "frame": self.frame,
            "t": round(self.t, 6),
            "hand": hand,
            "predicted": {"x": round(self.predicted[0], 2), "y": round(self.predicted[1], 2)},
            "object": None if self.object is None else {
                "x": round(self.object[0], 2), "y": round(self.object[1], 2)},
        }


def _is_skin_coloured(frame: np.ndarray, box: Box, skin: SkinModel, threshold: int,
                      fraction: float) -> bool:
    """Whether enough of the object's box is skin that it would attract CAMShift."""
    x, y, w, h = box
    prob = skin.back_project(frame[y : y + h, x : x + w])
    return float(np.mean(prob >= threshold)) >= fraction


def _face_exclusion(face: Box, grow: float, frame_size: tuple[int, int]) -> Box:
    x, y, w, h = face
    return clip_box((x - grow * w, y - grow * h, w * (1 + 2 * grow), h * (1 + 3 * grow)),
                    frame_size)


def _to_work(box: Box, step: int) -> Box:
    """The work-map pixels covering a box of frame pixels (``step`` frame px each)."""
    x, y, w, h = box
    x0, y0 = x // step, y // step
    return (x0, y0, -(-(x + w) // step) - x0, -(-(y + h) // step) - y0)


class FrameTracker:
    """The per-frame work of :func:`tracking.video.track_video`.

    The hand is tracked on a skin map of work pixels (``config.work_step``
    frame px each) and reported in frame px.

    Parameters
    ----------
    config : TrackConfig
    skin : SkinModel
    constraints : KinematicConstraints
    face : (x, y, w, h) or None
        The face found at the start, frame px.
    frame_size : (width, height), px
    video_fps : float
    source : str
        The video, named in errors.
    watch : ObjectWatch or None
        Follows the object (None: no object template).
    background : ndarray, shape (h, w, 3), uint8, or None
        A frame of the scene (the first) the skin model is set against when
        ``config.against_background``.
    """

    def __init__(self, config: TrackConfig, skin: SkinModel,
                 constraints: KinematicConstraints, face: Box | None,
                 frame_size: tuple[int, int], video_fps: float, source: str,
                 watch: ObjectWatch | None = None,
                 background: np.ndarray | None = None) -> None:
        face_out = None if face is None else _face_exclusion(face, FACE_GROW, frame_size)
        if config.against_background and background is not None:
            skin = skin.against_background(background, [] if face_out is None else [face_out])
        self.config, self.skin, self.constraints = config, skin, constraints
        self.frame_size, self.video_fps, self.source = frame_size, video_fps, source
        self.step = config.work_step
        self.work_size = (frame_size[0] // self.step, frame_size[1] // self.step)
        self.face = None if face is None else _to_work(face, self.step)
        self.face_out = None if face_out is None else _to_work(face_out, self.step)
        self.skin_threshold = skin.threshold()
        self.camshift = replace(config.camshift.scaled(config.work_scale),
                                skin_threshold=self.skin_threshold)
        self.prob = np.zeros((self.work_size[1], self.work_size[0]), np.uint8)
        # work px -> frame px: a work pixel's centre is its frame pixels' centre
        self.offset = (self.step - 1) / 2.0
        self.watch = watch
        limits = constraints.hand_limits(face, frame_size)
        self.chooser = HandChooser(
            config.hand_choice, skin, self.skin_threshold, frame_size, limits, face_out,
            None if face is None else face[0] + face[2] / 2.0)
        self.near = False
        self.skin_object: bool | None = None
        self.hand_box: Box | None = None  # the hand window, frame px (None when lost)
        self.start_box: Box | None = None  # where the tracker was last started, frame px
        self.tracker = self._tracker(None)
        # the reported centre: the palm in the window, on the work map
        self.palm = PalmFollower(HandLimits(limits.mean_size / self.step,
                                            limits.max_size / self.step,
                                            limits.min_size / self.step), self.skin_threshold)
        #: looked-at frames in a row another blob carried the object
        self._carry = Streak(config.hand_choice.switch_frames)
        #: every frame's tracks so far; :meth:`_backfill` and
        #: :meth:`_drop_provisional` may correct earlier ones
        self.tracks: list[FrameTrack] = []
        #: whether the blob tracked since the last start has shown it is the
        #: hand by moving; until then its frames are provisional, from
        #: ``provisional_from`` on
        self.confirmed = False
        self.provisional_from: int | None = None
        #: where the hand was last seen while confirmed, frame px
        self.last_seen: tuple[float, float] | None = None
        #: frames :meth:`_backfill` set to a resting blob's centre, not yet to
        #: its palm, and the frames since tracked on it whose palm was read
        self._unpalmed: list[int] = []
        self._palms_read = 0
        self._blobs: list[list[Blob]] = []

    def _skin_map(self, patch: np.ndarray) -> np.ndarray:
        """The skin map of a BGR patch as the tracker sees it: the chooser's
        colour gains applied, then the skin model's back-projection (uint8)."""
        return self.skin.back_project(cv2.transform(patch, self.chooser.gain_matrix))

    def _skin_mask(self, patch: np.ndarray) -> np.ndarray:
        """Which pixels of a BGR patch are skin, as the tracker's map sees them."""
        return self._skin_map(patch) >= self.skin_threshold

    def _tracker(self, window: Box | None) -> CamshiftTracker:
        """A fresh CAMShift tracker, started at ``window`` (frame px) when given."""
        c = self.config
        tracker = CamshiftTracker(self.camshift, c.make_predictor(c.work_scale),
                                  self.constraints, self.face)
        if window is not None:
            tracker.start(_to_work(window, self.step))
        return tracker

    def _near(self) -> bool:
        """Whether the hand is close enough that the object must be followed every frame."""
        watch = self.watch
        if self.hand_box is None or watch is None or watch.corners is None:
            return self.near
        x, y, w, h = self.hand_box
        gap = box_gap(np.array([self.hand_box], float), watch.corners[None])[0]
        return bool(gap <= np.sqrt(w * h))

    def _choose(self) -> None:
        """Restart the tracker on another blob when the hand choice says so."""
        chooser, tracker = self.chooser, self.tracker
        avoid = self.watch.box if self.watch is not None and self.skin_object else None
        lost_long = tracker.window is None or \
            tracker.lost_frames >= MAX_BRIDGE_FRAMES
        reach = float(chooser.limits.mean_size.max())
        blob = chooser.first(avoid) if lost_long else \
            chooser.choose(self.hand_box, avoid, static=not self.confirmed and
                           self._moved(CARRY_FRAMES) < STATIC_SHIFT * reach)
        carrier = None if blob is not None or lost_long else self._carrier(avoid)
        blob = blob if carrier is None else carrier
        index = len(self.tracks)  # the frame being tracked
        if blob is not None:
            self._drop_provisional(index)
            self.start_box = chooser.start_window(blob)
            self.tracker = self._tracker(self.start_box)
            # the hand: a blob that moved for switch_frames looked-at frames
            # while the tracked one held still (or carried the object), or
            # one where the hand was last seen (lost while it rests).
            # Provisional until the track moves: one taken for its skin and
            # shape alone, or for differing from a background learned while
            # an arm covered it
            self.confirmed = not lost_long or self._where_last_seen(blob.center)
            self.provisional_from = None if self.confirmed else index
            self.palm.reset()
            if not lost_long:
                self._backfill(blob, anchor=carrier is None)
        elif not self.confirmed and self.provisional_from is not None and \
                self.hand_box is not None and chooser.tracked_moves(self.hand_box) and \
                self._moved(len(self.tracks) - self.provisional_from) >= CONFIRM_SHIFT * reach:
            # it moves against the background and it moved away from where it
            # was taken: CAMShift wandering over a poster has no motion, skin an
            # arm uncovered does not go anywhere
            self.confirmed, self.provisional_from = True, None

    def _where_last_seen(self, center: Any) -> bool:
        """Whether ``center`` (frame px) is within a hand length of where the
        confirmed hand was last seen (False when it never was)."""
        if self.last_seen is None:
            return False
        reach = float(self.chooser.limits.mean_size.max())
        return float(np.hypot(center[0] - self.last_seen[0],
                              center[1] - self.last_seen[1])) <= reach

    def _moved(self, frames: int) -> float:
        """How far the track's hand moved over the last ``frames`` frames, px
        (0 when it was not seen at both ends)."""
        if frames < 1 or len(self.tracks) < frames:
            return 0.0
        then, now = self.tracks[-frames].hand_center, self.tracks[-1].hand_center
        if then is None or now is None:
            return 0.0
        return float(np.hypot(now[0] - then[0], now[1] - then[1]))

    def _drop_provisional(self, end: int) -> None:
        """The frames of a provisional track (a blob taken for its skin and
        shape alone, which never moved) up to ``end`` report no hand: it was
        a wall, a box or a resting hand, not the acting hand."""
        start = self.provisional_from
        if self.confirmed or start is None:
            return
        for j in range(start, min(end, len(self.tracks))):
            track = self.tracks[j]
            if track.hand is not None:
                self.tracks[j] = replace(track, hand=None, hand_center=None, lost=True)
        self.provisional_from = None

    def finish(self) -> list[FrameTrack]:
        """Every frame's tracks once the video has ended (a provisional track
        that never moved reports no hand)."""
        self._drop_provisional(len(self.tracks))
        return self.tracks

    def _carrier(self, avoid: Box | None) -> Blob | None:
        """Another blob that carries the object while the tracked hand does not.

        The acting hand is the one that moves the object (a person watching
        takes the hand that goes to the object and moves it). When both hands
        move, "the tracked blob still while another moves" cannot tell them
        apart; the object can. It is moving: its centre moved
        :data:`CARRY_SHIFT` of a hand length over the last
        :data:`CARRY_FRAMES` frames, followed (not found again by a new
        detection meanwhile). The tracked window did not move with it (less
        than half of that along the same way), and another moving skin
        blob touches its outline (within a quarter hand length) and moved
        with it (a blob stood where it is less the object's shift), for
        ``switch_frames`` looked-at frames in a row; it is one of the blobs
        the chooser would take (:meth:`HandChooser.movers`: on ``--hand``'s
        side, not centred in ``avoid``). A hand paused at the
        object is never left by this rule (the object does not move), nor a
        hand that carries it.
        """
        watch, chooser, hand, tracks = self.watch, self.chooser, self.hand_box, self.tracks
        found = None
        # the object's way over the last frames, not a jump to a new detection
        if watch is not None and watch.corners is not None and hand is not None \
                and len(tracks) >= CARRY_FRAMES \
                and watch.detected_at < len(tracks) - CARRY_FRAMES:
            reach = float(chooser.limits.mean_size.max())
            shift, along = self._object_way(len(tracks) - 1)
            moved = float(np.hypot(*shift))
            corners = watch.corners[None]
            if moved >= CARRY_SHIFT * reach and along < 0.5 * moved:
                own = chooser.tracked_label(hand)
                # the carrier moved with the object: a blob stood where it is
                # less the object's shift, CARRY_FRAMES frames ago
                earlier = self._blobs[-CARRY_FRAMES]
                slack = max(0.5 * moved, 0.5 * reach)

                def carries(b: Blob) -> bool:
                    if b.label == own or \
                            box_gap(np.array([b.box], float), corners)[0] > 0.25 * reach:
                        return False
                    start = b.center - shift
                    return any(np.hypot(*(e.center - start)) <= slack for e in earlier)

                touching = [b for b in chooser.movers(avoid) if carries(b)]
                found = max(touching, key=lambda b: b.moving) if touching else None
        return found if self._carry.held(found is not None) else None

    def _object_way(self, j: int) -> tuple[np.ndarray, float]:
        """How far the object moved over the :data:`CARRY_FRAMES` frames to
        frame ``j`` (a vector, px), and how far the track's hand moved along
        that way meanwhile (px; the object's distance when either is unknown,
        or when the object did not move)."""
        then, now = self.tracks[j - CARRY_FRAMES + 1], self.tracks[j]
        shift = np.zeros(2)
        if then.object is not None and now.object is not None:
            shift = np.subtract(now.object, then.object)
        moved = float(np.hypot(*shift))
        if moved == 0 or then.hand_center is None or now.hand_center is None:
            return shift, moved
        return shift, float(np.dot(np.subtract(now.hand_center, then.hand_center), shift)) / moved

    def _backfill(self, blob: Blob, anchor: bool = True) -> None:
        """Put the hand where it rested in the frames tracked on another blob.

        A hand that rests before it moves looks like any resting skin; once it
        moves and is taken (:meth:`HandChooser.choose`), the frames before are
        set to the blob it rested as, followed back from where it started to
        move for as long as a blob stands where it rested and the track was
        elsewhere. With ``anchor`` False (a hand taken as it carries the
        object), the chain follows the blob back along its way instead: a
        hand that moved all along is where the blob nearest to it a frame
        later stood. That chain stops at the last frame where the track
        itself moved with the object, within a hand length of it: there the
        tracked hand was the one carrying it. So when the other hand pushes
        the cup after the task, it is taken from the push on, and the task's
        own reach and transport are not rewritten onto it.
        """
        reach = float(self.chooser.limits.mean_size.max())
        ref = blob.moving_center
        anchored = False
        for j in range(len(self.tracks) - 1, -1, -1):
            if not anchor and j >= CARRY_FRAMES:
                shift, along = self._object_way(j)
                moved = float(np.hypot(*shift))
                held = self.tracks[j]
                if moved >= CARRY_SHIFT * reach and along >= 0.5 * moved and \
                        held.object is not None and held.hand_center is not None and \
                        np.hypot(held.hand_center[0] - held.object[0],
                                 held.hand_center[1] - held.object[1]) <= reach:
                    return
            near = [b for b in self._blobs[j] if np.hypot(*(b.center - ref)) <= reach]
            if not near:
                return
            rest = min(near, key=lambda b: float(np.hypot(*(b.center - ref))))
            window = self.chooser.start_window(rest)
            center = (window[0] + window[2] / 2.0, window[1] + window[3] / 2.0) \
                if window != rest.box else (float(rest.center[0]), float(rest.center[1]))
            track = self.tracks[j]
            if track.hand_center is not None and \
                    np.hypot(track.hand_center[0] - center[0],
                             track.hand_center[1] - center[1]) <= reach:
                return
            self.tracks[j] = replace(track, hand=window, hand_center=center, lost=False)
            self._unpalmed.append(j)
            self._palms_read = 0
            if not anchor:
                ref = rest.center
            elif not anchored:
                # the hand rested in one place: the chain does not wander from
                # it to other resting things (a box beside the rest position)
                ref, anchored = rest.center, True

    def _palm_backfilled(self, offset: np.ndarray) -> None:
        """Move the frames :meth:`_backfill` put at a resting blob's centre to
        its palm: by the palm's offset from the skin's centre in the
        :data:`PALM_SETTLE_FRAMES`-th frame tracked on it since whose palm
        was read (the hand rested in the posture it starts moving in)."""
        dx, dy = (float(v) for v in offset)
        for j in self._unpalmed:
            track = self.tracks[j]
            if track.hand_center is not None:
                x, y = track.hand_center
                self.tracks[j] = replace(track, hand_center=(x + dx, y + dy))
        self._unpalmed = []

    def track(self, index: int, frame: np.ndarray) -> FrameTrack:
        """The tracks of one frame."""
        config, watch, step, prob = self.config, self.watch, self.step, self.prob
        if frame.shape[:2] != (self.frame_size[1], self.frame_size[0]):
            width, height = self.frame_size
            raise VideoError(self.source,
                             f"frames of {width} x {height} (frame {index} differs)")
        excluded = [self.face_out] if self.face_out is not None else []
        obj_center = obj_corners = None
        if watch is not None:
            watch.step(index, frame, self.near, self.hand_box)
            obj_center, obj_corners, object_box = watch.center, watch.corners, watch.box
            if object_box is not None and self.skin_object is None:
                self.skin_object = _is_skin_coloured(frame, object_box, self.skin,
                                                     self.skin_threshold,
                                                     SKIN_OBJECT_FRACTION)
                if not self.skin_object:
                    # only its skin-hued parts are zeroed (the coffee in a cup)
                    watch.keep_own_skin(self._skin_mask, frame)
        if index % config.hand_choice.every_frames == 0 or self.tracker.window is None:
            zero = watch.zero_object_pixels if watch is not None and obj_center is not None \
                else None
            self.chooser.observe(frame, self.hand_box, zero)
            self._choose()
        self._blobs.append(self.chooser.blobs)
        x, y, w, h = self.tracker.search_region(self.work_size)
        prob.fill(0)
        if w > 0 and h > 0:
            patch = frame[y * step : (y + h) * step, x * step : (x + w) * step]
            if step > 1:
                patch = cv2.resize(patch, (w, h), interpolation=cv2.INTER_AREA)
            prob[y : y + h, x : x + w] = self._skin_map(patch)
        self.chooser.suppress(prob, step, self.hand_box if self.hand_box is not None
                              else self.start_box, (x, y, w, h))
        if watch is not None and obj_center is not None:
            watch.zero_object_pixels(frame, prob, step, (x, y, w, h))
        lost_for = self.tracker.lost_frames
        hand = self.tracker.update(prob, excluded)
        if hand.lost:
            self.palm.reset()
            center = None
        else:
            palm = self.palm.update(prob, hand.box, hand.center)
            center = (float(palm[0]) * step + self.offset, float(palm[1]) * step + self.offset)
            if self._unpalmed and self.palm.read:
                self._palms_read += 1
                if self._palms_read >= PALM_SETTLE_FRAMES:
                    self._palm_backfilled((palm - hand.center) * step)
        bx, by, bw, bh = hand.box
        self.hand_box = None if hand.lost else (bx * step, by * step, bw * step, bh * step)
        self.near = self._near()
        track = FrameTrack(
            frame=index,
            t=index / self.video_fps,
            hand=self.hand_box,
            predicted=(float(hand.predicted[0]) * step + self.offset,
                       float(hand.predicted[1]) * step + self.offset),
            object=None if obj_center is None else (float(obj_center[0]), float(obj_center[1])),
            object_corners=None if obj_corners is None else obj_corners.copy(),
            lost=hand.lost,
            hand_center=center,
            object_inliers=0 if watch is None or obj_center is None else watch.inliers,
        )
        if lost_for and center is not None and self.confirmed and \
                not self._where_last_seen(center):
            # the CAMShift tracker found a blob by itself after losing the hand,
            # away from where it was last seen (a door or a wall once the hand
            # has left the view): provisional, as the chooser's takes after a
            # long loss are, until it moves
            self.confirmed, self.provisional_from = False, None
        self.tracks.append(track)
        if self.confirmed and center is not None:
            self.last_seen = center
        elif center is not None and self.provisional_from is None:
            # the CAMShift tracker found a blob by itself (the chooser had
            # none to take): as provisional as one taken for its skin and shape
            self.provisional_from = len(self.tracks) - 1
        return track
