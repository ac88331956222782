"""Which skin blob is the acting hand: the one that moves, as a person would see it.

Skin colour alone does not say which blob is the hand: a second hand resting
on the table, a skin-coloured box or a mug glazed near skin hue are perfect
CAMShift targets, and once locked on, a static blob never looks lost. A
person watching the video picks the hand that *moves*. So every frame, at a
coarse resolution and over the whole frame (the hand may enter from any
side):

* colours are re-normalised to the first frame's channel means (grey world),
  so auto-exposure and white-balance drift move neither the skin map nor the
  background;
* a running-average background is kept, *not updated inside the tracked
  window*, so the tracked hand stays foreground while it holds still, and a
  resting distractor becomes background;
* skin that has been background for a while outside the tracked window is a
  resting thing: it is suppressed in the map CAMShift sees (:meth:`suppress`);
* skin blobs are scored: at the start the moving one, else the most
  hand-like (size near the prior's hand, not a filled rectangle); later, when
  the tracked blob stays still while another skin blob moves for a few
  frames, that one is taken instead (:meth:`choose`).

``hand="left"`` or ``"right"`` keeps to the subject's left or right hand for
scenes where both move: a camera facing the subject sees the right hand to the
left of the face (in a mirrored, selfie view, pass the other).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from perception.constraints import Box, HandLimits, clip_box
from perception.skin import SkinModel

#: The ``--hand`` choices.
HANDS = ("auto", "left", "right")


@dataclass(frozen=True)
class HandChoiceConfig:
    """Parameters of :class:`HandChooser`.

    Attributes
    ----------
    hand : str
        One of :data:`HANDS` (``"auto"``).
    scene_step : int
        The whole-frame maps have one pixel per ``scene_step`` x ``scene_step``
        frame pixels (4: 160 x 120 for VGA, a hand still 15 x 15 of them;
        about 1 ms a frame in all).
    background_rate : float
        Running-average learning rate of the background, per frame (0.05: a
        resting thing is background after about a second at 30 fps).
    motion_levels : int
        A scene pixel is foreground when one colour channel differs from the
        background by more than this (20 grey levels: sensor noise of sigma 5
        averages to about 1.3 over 4 x 4 pixels; skin on a table differs by
        40-100).
    still_frames : int
        Skin that has been background this many frames, outside the tracked
        window, is a resting thing suppressed in CAMShift's map (10).
    mover_hand_area : float
        A blob moves when its moving skin covers this fraction of the mean
        hand area (0.15).
    still_fraction : float
        The tracked blob is still when under this fraction of its skin moves (0.05).
    switch_frames : int
        Looked-at frames another blob must move while the tracked one is
        still before it is taken as the hand (3: 0.2 s at 30 fps with
        ``every_frames`` 2, above one-frame flicker).
    min_hand_area : float
        Smallest blob taken as a hand, fraction of the mean hand area (0.2).
    window_grow : float
        The tracked window is grown by this fraction per side where the
        background is not learned and skin is not suppressed (0.25).
    every_frames : int
        The whole frame is looked at every this many frames (2: 15 times a
        second at 30 fps, enough to see a hand start to move; it halves the
        cost, which is a third of the camera path's). Rates and frame counts
        above count the frames looked at.
    """

    hand: str = "auto"
    scene_step: int = 4
    background_rate: float = 0.05
    motion_levels: int = 20
    still_frames: int = 10
    mover_hand_area: float = 0.15
    still_fraction: float = 0.05
    switch_frames: int = 3
    min_hand_area: float = 0.2
    window_grow: float = 0.25
    every_frames: int = 2

    def __post_init__(self) -> None:
        if self.hand not in HANDS:
            raise ValueError(f"hand: expected one of {', '.join(HANDS)}, got {self.hand!r}")
        if self.scene_step < 1 or self.every_frames < 1:
            raise ValueError(f"scene_step, every_frames: expected whole numbers >= 1, got "
                             f"{self.scene_step}, {self.every_frames}")


@dataclass(frozen=True, eq=False)
class Blob:
    """A skin blob of the scene map, in frame px.

    Attributes
    ----------
    box : (x, y, w, h)
    center : ndarray, shape (2,)
    area : float, px² (frame)
    moving : float, px² of its skin that is foreground
    fill : float, area over box area (a box fills it, a hand ~0.6)
    moving_center : ndarray, shape (2,)
        Centre of its moving skin (``center`` when none moves): on a hand
        with a bare forearm, nearer the hand, which moves most.
    label : int
        Its label in :attr:`HandChooser.labels`.
    """

    box: Box
    center: np.ndarray
    area: float
    moving: float
    fill: float
    moving_center: np.ndarray
    label: int = 0


class Streak:
    """Counts the looked-at frames in a row on which a condition held, and
    says when it has held for ``frames`` of them (then starts again)."""

    def __init__(self, frames: int):
        self.frames = frames
        self.count = 0

    def held(self, now: bool) -> bool:
        """Count this frame (``now``: the condition holds); True on the
        ``frames``-th frame in a row."""
        self.count = self.count + 1 if now else 0
        if self.count < self.frames:
            return False
        self.count = 0
        return True


class HandChooser:
    """The whole-frame view that tells the acting hand from resting skin.

    Parameters
    ----------
    config : HandChoiceConfig
    skin : SkinModel
    skin_threshold : int
        Map value from which a pixel counts as skin.
    frame_size : (width, height), px
    limits : HandLimits
        Hand sizes in frame px.
    face_out : (x, y, w, h) or None
        The face (and neck) box never taken as a hand, frame px.
    face_center_x : float or None
        The face's centre column, for ``hand="left"/"right"``.
    """

    def __init__(self, config: HandChoiceConfig, skin: SkinModel, skin_threshold: int,
                 frame_size: tuple[int, int], limits: HandLimits, face_out: Box | None,
                 face_center_x: float | None = None) -> None:
        self.config, self.skin, self.skin_threshold = config, skin, skin_threshold
        self.frame_size, self.limits = frame_size, limits
        s = config.scene_step
        self.size = (frame_size[0] // s, frame_size[1] // s)
        self.face_out = None if face_out is None else self._to_scene(face_out)
        self.split_x = face_center_x if face_center_x is not None else frame_size[0] / 2
        self.background: np.ndarray | None = None
        self.reference: np.ndarray | None = None
        #: the grey-world gains of the last observed frame, as the diagonal
        #: matrix cv2.transform applies to a BGR image
        self.gain_matrix = np.eye(3)
        self.still = np.full((self.size[1], self.size[0]), config.still_frames, np.int32)
        self.skin_map = np.zeros((self.size[1], self.size[0]), np.uint8)
        self.moving = np.zeros_like(self.skin_map, dtype=bool)
        #: scene pixels that have been foreground at some looked-at frame
        self.moved_ever = np.zeros_like(self.moving)
        self.blobs: list[Blob] = []
        #: the skin blobs' labels in the scene map (0: not skin)
        self.labels = np.zeros((self.size[1], self.size[0]), np.int32)
        self._label_count = 1  # labels' values are below it
        self._skin = np.zeros_like(self.moving)  # skin_map >= skin_threshold
        self._resting = np.zeros_like(self.moving)  # resting skin (see suppress)
        self._switch = Streak(config.switch_frames)  # another blob moved, the tracked one still
        self._kernel = np.ones((3, 3), np.uint8)
        self._hand_area = float(np.prod(limits.mean_size)) * 0.6  # a hand fills ~60 % of its box
        #: the least moving skin of a mover, frame px
        self._mover_area = config.mover_hand_area * self._hand_area

    def _to_scene(self, box: Box) -> Box:
        s = self.config.scene_step
        x, y, w, h = box
        return clip_box((x / s, y / s, w / s, h / s), self.size)

    def _window(self, box: Box | None) -> Box | None:
        if box is None:
            return None
        g = self.config.window_grow
        x, y, w, h = box
        return self._to_scene(clip_box((x - g * w, y - g * h, w * (1 + 2 * g), h * (1 + 2 * g)),
                                       self.frame_size))

    # ------------------------------------------------------------ per frame
    def observe(self, frame: np.ndarray, tracked: Box | None,
                zero: Callable[[np.ndarray, np.ndarray, int], None] | None = None) -> None:
        """Take in one frame; ``tracked`` is the current hand window (frame px) or None.

        ``zero(frame, skin_map, step)``, when given, zeroes in place what is
        skin-coloured but known not to be the hand (a skin-coloured object
        where it still looks as it did) before the blobs are found, so that
        the hand reaching it is not one blob with it.
        """
        c = self.config
        # the middle pixel (s // 2, s // 2) of every s x s block: a tenth of
        # INTER_AREA's cost, and the noise it keeps is what the opening below
        # removes. A resize by the whole factor s with INTER_NEAREST_EXACT picks
        # exactly those pixels, in a sixth of the time of numpy's strided copy.
        s = c.scene_step
        width, height = self.size
        small = cv2.resize(frame[: height * s, : width * s], (width, height),
                           interpolation=cv2.INTER_NEAREST_EXACT)
        means = np.asarray(cv2.mean(small)[:3])
        if self.reference is None:
            self.reference = means
        self.gain_matrix = np.diag(self.reference / np.maximum(means, 1.0))
        small = cv2.transform(small, self.gain_matrix)
        window = self._window(tracked)
        if self.background is None:
            self.background = small.astype(np.float32)
        diff = cv2.absdiff(small, cv2.convertScaleAbs(self.background))
        # the largest channel difference (cv2: numpy's max over the channel axis
        # costs as much as all the rest of this method)
        b, g, r = cv2.split(diff)
        diff = cv2.max(cv2.max(b, g), r)
        # an opening drops the one-pixel seams that camera shake and JPEG
        # blocks leave along every strong edge; a moving hand is a solid region
        moving = cv2.morphologyEx((diff > c.motion_levels).astype(np.uint8), cv2.MORPH_OPEN,
                                  self._kernel)
        self.moving = moving > 0
        self.moved_ever |= self.moving

        keep = None
        if window is not None:
            x, y, w, h = window
            keep = self.background[y : y + h, x : x + w].copy()
        cv2.accumulateWeighted(small.astype(np.float32), self.background, c.background_rate)
        if keep is not None and window is not None:
            x, y, w, h = window
            self.background[y : y + h, x : x + w] = keep
        # frames each scene pixel has been background, in place
        still = self.still
        np.add(still, 1, out=still)
        np.minimum(still, 10**6, out=still)
        still[self.moving] = 0
        prob = self.skin.back_project(small)
        if self.face_out is not None:
            x, y, w, h = self.face_out
            prob[y : y + h, x : x + w] = 0
        if zero is not None:
            zero(frame, prob, s)
        self.skin_map = prob
        self._skin = prob >= self.skin_threshold
        # skin that has been background long enough to be a resting thing
        self._resting = (self.still >= c.still_frames) & self._skin
        self.blobs = self._blobs(self._skin, moving)

    def _blobs(self, mask: np.ndarray, moving_map: np.ndarray) -> list[Blob]:
        s = self.config.scene_step
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(
            mask.astype(np.uint8), connectivity=8)
        self.labels = np.asarray(labels, dtype=np.int32)
        self._label_count = count
        # the moving pixels' x, y in row order, as np.nonzero gives them (half its cost)
        found = cv2.findNonZero(moving_map)
        xs, ys = (found[:, 0, 0], found[:, 0, 1]) if found is not None else \
            (np.zeros(0, np.intp), np.zeros(0, np.intp))
        moving_labels = labels[ys, xs]
        moving = np.bincount(moving_labels, minlength=count)
        sum_x = np.bincount(moving_labels, weights=xs, minlength=count)
        sum_y = np.bincount(moving_labels, weights=ys, minlength=count)
        least = self.config.min_hand_area * self._hand_area / (s * s)
        blobs = []
        for label in range(1, count):
            bx, by, bw, bh, area = (int(v) for v in stats[label])
            if area < least:
                continue
            center = (centroids[label] + 0.5) * s - 0.5
            moved = center
            if moving[label] > 0:
                moved = (np.array([sum_x[label], sum_y[label]]) / moving[label] + 0.5) * s - 0.5
            blobs.append(Blob(box=(bx * s, by * s, bw * s, bh * s), center=center,
                              area=float(area * s * s), moving=float(moving[label] * s * s),
                              fill=area / float(bw * bh), moving_center=moved,
                              label=label))
        return blobs

    def start_window(self, blob: Blob) -> Box:
        """A hand-sized window where tracking a blob starts, frame px: around its
        moving skin, so that a bare forearm's box does not become the window."""
        w, h = (float(v) for v in self.limits.mean_size)
        if blob.box[2] <= self.limits.max_size[0] and blob.box[3] <= self.limits.max_size[1]:
            return blob.box
        cx, cy = blob.moving_center
        return clip_box((cx - w / 2, cy - h / 2, w, h), self.frame_size)

    def suppress(self, prob: np.ndarray, step: int, tracked: Box | None,
                 region: Box | None = None) -> None:
        """Zero resting skin in a work map (``step`` frame px a pixel), in place.

        ``region`` (x, y, w, h, work px): the map is zero outside it (the
        tracker's search region), so only it is looked at.

        Skin that has been background for ``still_frames`` frames is a resting
        thing. In the tracked window the hand may hold still where it has
        become background (resting before it moves, or at the grasp), so there
        the skin blobs that move are kept whole (a hand sliding over where it
        rested moves only at its edges), and only the window's other blobs - a
        resting hand or a box the window grew over - are suppressed; while no
        blob in the window moves, all of it is kept.
        """
        c = self.config
        # both maps change only when a frame is observed; this runs every frame
        skin, resting = self._skin, self._resting.copy()
        window = self._window(tracked)
        if window is not None:
            x, y, w, h = window
            labels = self.labels[y : y + h, x : x + w]
            moving = labels[self.moving[y : y + h, x : x + w] & skin[y : y + h, x : x + w]]
            counts = np.bincount(moving, minlength=self._label_count)
            counts[0] = 0
            least = self._mover_area / (c.scene_step * c.scene_step)
            active = counts >= 0.25 * least
            if active.any():
                resting[y : y + h, x : x + w] &= ~active[labels]
            else:
                resting[y : y + h, x : x + w] = False
        if not resting.any():
            return
        size = (prob.shape[1], prob.shape[0])
        scale = c.scene_step // step if c.scene_step % step == 0 else 0
        if scale >= 1:
            # each scene pixel as scale x scale work pixels (a nearest-neighbour
            # resize by a whole factor), zeroed by multiplying with 0 / 1: 5x
            # cheaper than np.repeat and a boolean index; only over the scene
            # pixels under the region (a twentieth of the map for a hand)
            rows, cols = resting.shape
            x0, y0, w, h = region if region is not None else (0, 0, size[0], size[1])
            x1, y1 = min(x0 + w, cols * scale, size[0]), min(y0 + h, rows * scale, size[1])
            if x1 <= x0 or y1 <= y0:
                return
            sx, sy = x0 // scale, y0 // scale
            part = resting[sy : -(-y1 // scale), sx : -(-x1 // scale)]
            grown = cv2.resize(part.view(np.uint8), (part.shape[1] * scale, part.shape[0] * scale),
                               interpolation=cv2.INTER_NEAREST)
            ox, oy = x0 - sx * scale, y0 - sy * scale
            target = prob[y0:y1, x0:x1]
            target *= 1 - grown[oy : oy + y1 - y0, ox : ox + x1 - x0]
        else:
            up = cv2.resize(resting.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST)
            prob[up > 0] = 0

    # ------------------------------------------------------------- choosing
    def _on_side(self, blob: Blob) -> bool:
        hand = self.config.hand
        if hand == "auto":
            return True
        # a camera facing the subject sees the right hand left of the face
        left_of_face = float(blob.center[0]) < self.split_x
        return left_of_face == (hand == "right")

    def _candidates(self, avoid: Box | None) -> list[Blob]:
        blobs = self.blobs
        if avoid is not None:
            # a skin-coloured object is not the hand, wherever the map shows it
            ax, ay, aw, ah = avoid
            blobs = [b for b in blobs if not (ax <= b.center[0] <= ax + aw
                                              and ay <= b.center[1] <= ay + ah)]
        sided = [b for b in blobs if self._on_side(b)]
        return sided if sided else blobs

    def movers(self, avoid: Box | None = None) -> list[Blob]:
        """The candidate blobs whose moving skin is at least ``mover_hand_area``
        of a hand's area (``avoid`` as in :meth:`first`)."""
        return [b for b in self._candidates(avoid) if b.moving >= self._mover_area]

    def tracked_label(self, tracked: Box) -> int:
        """The label of the blob holding most of the skin in the tracked
        window (frame px, grown as :meth:`choose` looks at it), -1 when none."""
        window = self._window(tracked)
        assert window is not None
        x, y, w, h = window
        counts = np.bincount(self.labels[y : y + h, x : x + w].ravel(), minlength=2)
        counts[0] = 0
        return int(np.argmax(counts)) if counts.any() else -1

    def has_moved(self, blob: Blob) -> bool:
        """Whether a blob has moved at some frame since the first: as much of
        its skin as a mover's has been foreground at some looked-at frame
        (what has never moved - a wall, a box, a hand resting since the
        start - has none). Only for the blobs of the last observed frame."""
        s = self.config.scene_step
        moved = int(np.count_nonzero(self.moved_ever[self.labels == blob.label])) * s * s
        return moved >= self._mover_area

    def window_motion(self, tracked: Box) -> tuple[int, int, int]:
        """The tracked blob (:meth:`tracked_label`, -1 when none) and, in the
        window grown as :meth:`choose` looks at it, how many of its scene
        pixels move and how many it has."""
        window = self._window(tracked)
        assert window is not None
        x, y, w, h = window
        # the tracked blob: the one holding most of the window's skin;
        # another hand passing through the window does not make it move
        label = self.tracked_label(tracked)
        labels = self.labels[y : y + h, x : x + w]
        own = labels == label if label >= 0 else labels > 0
        return label, int((self.moving[y : y + h, x : x + w] & own).sum()), int(own.sum())

    def tracked_moves(self, tracked: Box) -> bool:
        """Whether the tracked blob's skin in the window moves as a mover's
        does (:meth:`movers`): as much of it as ``mover_hand_area`` of a hand
        differs from the background."""
        _, moving, _ = self.window_motion(tracked)
        s = self.config.scene_step
        return moving * s * s >= self._mover_area

    def _hand_likeness(self, blob: Blob) -> float:
        """Higher for a blob the size of a hand that does not fill its box."""
        size = abs(np.log(max(blob.area, 1.0) / self._hand_area))
        return -size - 2.0 * max(0.0, blob.fill - 0.7)

    def first(self, avoid: Box | None = None) -> Blob | None:
        """The blob to start tracking from: the moving one, else one that has
        moved before (:meth:`has_moved`: a hand lost while it rests), else
        the most hand-like - which may be a wall or a box: tracking it is
        provisional until it moves (:class:`tracking.frame_tracker.FrameTracker`).

        ``avoid`` is the box of a skin-coloured object (frame px): no blob
        centred in it is taken.
        """
        movers = self.movers(avoid)
        if movers:
            return max(movers, key=lambda b: b.moving)
        candidates = self._candidates(avoid)
        if not candidates:
            return None
        return max(candidates, key=lambda b: (self.has_moved(b), self._hand_likeness(b)))

    def choose(self, tracked: Box | None, avoid: Box | None = None,
               static: bool = False) -> Blob | None:
        """A blob to take instead of the tracked one, or None to keep it.

        Another blob must have moved for ``switch_frames`` frames in a row
        while the tracked window's skin held still (or the hand was lost:
        ``tracked`` None). ``avoid`` as in :meth:`first`. A ``static``
        window counts as still whatever its skin does (a provisional track
        that has stayed in place: a wall, a box, or skin an arm uncovered,
        which differs from a background learned with the arm there).
        """
        still = True
        others = self.movers(avoid)
        if tracked is not None:
            window = self._window(tracked)
            assert window is not None
            x, y, w, h = window
            tracked_label, moving, own = self.window_motion(tracked)
            still = static or moving <= self.config.still_fraction * max(own, 1)
            # what moves must be another blob, or far in this one: a bare
            # forearm may join a resting box into one blob, whose moving skin
            # is still far from the box
            cx, cy = x + w / 2.0, y + h / 2.0
            s = self.config.scene_step
            reach = float(self.limits.mean_size.max())
            others = [b for b in others
                      if b.label != tracked_label
                      or np.hypot(b.moving_center[0] - cx * s, b.moving_center[1] - cy * s)
                      > reach]
        if not self._switch.held(still and bool(others)):
            return None
        return max(others, key=lambda b: b.moving)
