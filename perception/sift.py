"""SIFT object locator: where the object template lies in a frame (002 §Object Localization).

Keypoints of the template are matched to the frame's by Lowe's ratio test,
a homography is fitted to the matches with RANSAC, and the template's corners
and centre are projected through it. A frame without the object still yields a
handful of "good" matches, and RANSAC will happily fit a homography to them,
so a detection must pass two gates: enough inliers, and a homography whose
image of the template is a plausible view of a rigid planar patch - a convex
quadrilateral of sane area, without strong skew or reflection.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.errors import TooFewFeatures
from perception.image_file import read_image
from perception.outline import OutlineLocator, flat

#: A smaller object in the frame holds fewer keypoints: it needs only this many
#: inliers per px of its size (square root of its outline's area), but at
#: least :data:`MIN_INLIERS_SMALL` (12 from 168 px, 6 at 84 px; the
#: plausibility checks keep a 6-inlier fit honest).
INLIERS_PER_PX = 1.0 / 14.0
#: Fewest inliers any detection needs (a homography needs 4).
MIN_INLIERS_SMALL = 6
#: RANSAC inlier threshold, px in the frame.
RANSAC_REPROJ_PX = 5.0
#: The homography is fitted again to those inliers with this tighter
#: threshold, which halves the median centre error on compressed video; the
#: refit is used only if it keeps the inliers a detection needs.
REFINE_REPROJ_PX = 1.0
#: Fewest keypoints a template needs for SIFT: one with fewer (a plain mug, a
#: wooden block, a plain box) is located by its colour and outline alone
#: (:mod:`perception.outline`), and refused only when it is one flat colour.
MIN_TEMPLATE_FEATURES = 20
#: Each reduced template is also taken blurred by these Gaussian sigmas, px,
#: and the keypoints pooled: a webcam frame is soft and compressed, and a sharp
#: template's keypoints then find no partner (on the simulator's webcam scenes
#: 1.5 gives 2-3x the inliers), while on a sharp frame the sharp template
#: localises best.
TEMPLATE_BLUR_PX = (0.0, 1.5)
#: SIFT's ``contrastThreshold`` (OpenCV's default 0.04 finds too few keypoints
#: on a soft, compressed frame).
CONTRAST_THRESHOLD = 0.02
#: Bounds on the projected template's area over its own area, i.e. on the
#: squared scale (between 1/10 and 4 times the template size).
AREA_RATIO = (0.01, 16.0)
#: Largest ratio of the lengths of opposite sides of the projected
#: quadrilateral; a strong perspective beyond this is implausible.
MAX_SIDE_RATIO = 3.0
#: Largest |cos| of an interior angle of the quadrilateral (every angle within
#: 45-135 degrees), bounding skew.
MAX_CORNER_COS = 0.7
#: Lowe's ratio of the coarse pass (looser: fewer features survive).
COARSE_RATIO = 0.8
#: The coarse outline's box is grown by this many object sizes per side (at
#: 0.2 the box can cut the object, and the search in it may accept a wrong
#: outline 40 px off).
COARSE_MARGIN = 0.35


#: The small-object pass (:attr:`SiftConfig.upscale`) looks for an object
#: whose longer side in the frame is within these bounds, px: larger ones the
#: frame's own resolution finds.
SMALL_SIDES_PX = (60.0, 140.0)
#: ... at this many sizes, spaced evenly in log scale.
SMALL_SIZES = 5
#: Where to search for it is proposed by the template's grey look, matched
#: (normalised cross-correlation, the template's background masked out) on
#: the frame reduced by this (25 ms for a 640 x 480 frame, 10 sizes); a SIFT
#: search of the whole enlarged frame finds only 2-4 of its matches among the
#: keypoints of a textured table (Lowe's ratio test fails on repeated texture).
PROPOSE_SCALE = 0.25
#: The proposed box is grown by this many object sizes per side.
PROPOSE_MARGIN = 0.5
#: The small-object pass's template is taken at the proposed size times
#: these (the proposal's sizes are a factor 1.23 apart) ...
SMALL_TEMPLATE_SCALES = (0.8, 1.0, 1.25)
#: ... and blurred by these sigmas, px (a webcam's softness, enlarged). At
#: the proposed size, pooled so, SIFT found the 70-88 px cups of the
#: independent check's `obj` scenes on 26 of 40 frames (every one of the 8
#: videos within 45 frames, none wrong), against 14 with the template at
#: ``template_sides_px`` (the first-pass sizes) and 11 at 1x.
SMALL_TEMPLATE_BLUR_PX = (0.0, 1.5, 2.5)
#: A searched ``roi`` (a re-detection: the object's last box grown by a
#: quarter of its size each side) gets the small-object pass only when at
#: most this many times the largest small object: a larger object's failed
#: re-detection (the hand over it) would pay the enlarged search for nothing.
SMALL_ROI_SIDES = 1.5
#: Lowe's ratio in the small-object pass: in the proposed box there are few
#: keypoints to confuse a match with (0.75 finds 11 of 32 detections on
#: frames of 70-88 px turned cups, 0.8 16, none wrong).
SMALL_RATIO = 0.8
#: A template pixel is background when no BGR channel differs from the median
#: of the template's border by more than this (a photograph on a plain ground).
BACKGROUND_LEVELS = 12


def _small_sides() -> np.ndarray:
    """The small-object pass's sizes of the object's longer side in the frame, px."""
    return np.geomspace(*SMALL_SIDES_PX, SMALL_SIZES)


def _crop(grey: np.ndarray, roi: tuple[int, int, int, int] | None
          ) -> tuple[np.ndarray, int, int]:
    """The part of ``grey`` inside ``roi`` (x, y, w, h, px; None: all of it),
    clipped to the frame, and its top left corner in the frame."""
    if roi is None:
        return grey, 0, 0
    x, y, w, h = (int(v) for v in roi)
    x0, y0 = max(x, 0), max(y, 0)
    return grey[y0:min(y + h, grey.shape[0]), x0:min(x + w, grey.shape[1])], x0, y0


#: A frame's SIFT keypoints: their positions in full-frame px (n, 2) and
#: descriptors (n, 128), or None when it has too few.
_Features = tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class SiftConfig:
    """Parameters of :class:`ObjectLocator`.

    Attributes
    ----------
    ratio : float
        Lowe's ratio test: keep a match when its distance is below ``ratio``
        times the second-best (0.75).
    min_inliers : int
        Fewest RANSAC inliers a detection of a large object needs (12); a
        smaller one needs fewer (:data:`INLIERS_PER_PX`).
    template_sides_px : tuple of int
        The template's keypoints are found at each of these sizes of its
        longer side (``INTER_AREA``) and pooled, mapped back to the template's
        own pixels ((200, 120); a template smaller than a size is used as it
        is). An object seen by a 640 x 480 webcam spans 80-200 px and SIFT
        matches across scale only within an octave or so, so keypoints of a
        large photograph's finest detail are never matched.
    mirrored : bool
        Also look for the mirrored template, as a selfie view (a mirrored
        webcam) shows the object, when the plain one is not found (True).
    upright : bool
        The template must not be seen upside down, its top within 45 degrees
        of straight down (True): an object on a desk is not, while a print of symmetric
        letters and a barcode matches its own mirror image turned upside down
        (a mirrored view) with as many inliers as the right outline.
    coarse_scale : float
        A whole-frame search first runs SIFT on the frame scaled by this
        (0.5: a quarter of the pixels, 3-4x cheaper), which finds too few
        inliers to accept but enough to say roughly where the object is; the
        full-resolution search then runs only in that box (0 disables it).
        When the box holds no detection the whole frame is searched (3x the
        cost: 0.4 or 0.45 fail on some simulated videos where 0.5 does not).
    coarse_min_inliers : int
        RANSAC inliers the coarse pass needs to propose a box (5; matches are
        one to one first). A wrong box costs only a search in it: the
        full-resolution detection still needs ``min_inliers``.
    outline : bool
        When SIFT does not find the object (or the template has fewer than
        :data:`MIN_TEMPLATE_FEATURES` keypoints, when SIFT is not tried), look
        for a region of its colour and outline (:mod:`perception.outline`;
        True).
    upscale : float
        The small-object pass: when neither template is found, a box where
        the object may be (proposed by its look, :data:`PROPOSE_SCALE`; or the
        searched ``roi`` when it is small) is enlarged by this (bicubic) and
        searched again (2.0; 1 disables the pass). A 70-90 px cup, blurred
        and compressed by a webcam, holds too few keypoints at the frame's
        own resolution: on such frames SIFT finds 0-4 inliers at 1x and 9-11
        at 2x. It costs 60-130 ms, paid only when the object is not found.
    """

    ratio: float = 0.75
    min_inliers: int = 12
    template_sides_px: tuple[int, ...] = (200, 120)
    mirrored: bool = True
    upright: bool = True
    coarse_scale: float = 0.5
    coarse_min_inliers: int = 5
    upscale: float = 2.0
    outline: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.ratio < 1:
            raise ValueError(f"ratio: expected a value in (0, 1), got {self.ratio}")
        if self.min_inliers < 4:
            raise ValueError(f"min_inliers: expected at least 4 (a homography), got "
                             f"{self.min_inliers}")
        if not self.template_sides_px or min(self.template_sides_px) < 16:
            raise ValueError(f"template_sides_px: expected sizes of at least 16 px, got "
                             f"{self.template_sides_px}")

    def inliers_needed(self, size_px: float) -> int:
        """Fewest inliers a detection of an object ``size_px`` px in the frame needs."""
        return int(max(MIN_INLIERS_SMALL, min(self.min_inliers, round(INLIERS_PER_PX * size_px))))


@dataclass(frozen=True, eq=False)
class ObjectDetection:
    """Where the object template was found in a frame.

    Attributes
    ----------
    center : ndarray, shape (2,), px
        The template's centre projected into the frame.
    corners : ndarray, shape (4, 2), px
        The template's corners (top-left, top-right, bottom-right, bottom-left)
        projected into the frame.
    inliers : int
        RANSAC inliers supporting the homography.
    homography : ndarray, shape (3, 3)
        Template pixels to frame pixels.
    by_outline : bool
        Found by its colour and outline (:mod:`perception.outline`), not by
        SIFT: ``inliers`` is 0 and the outline is the template's rectangle,
        scaled.
    """

    center: np.ndarray
    corners: np.ndarray
    inliers: int
    homography: np.ndarray
    by_outline: bool = False


def _grey(image: np.ndarray) -> np.ndarray:
    """Single-channel uint8 view of a BGR or grey image."""
    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return image


def _one_to_one(matches: list[cv2.DMatch]) -> list[cv2.DMatch]:
    """The best match of each frame keypoint among ``matches``.

    At the coarse scale several template keypoints often match one frame
    keypoint; the copies would let RANSAC accept a similarity that shrinks the
    template to that point.
    """
    best: dict[int, cv2.DMatch] = {}
    for match in matches:
        kept = best.get(match.trainIdx)
        if kept is None or match.distance < kept.distance:
            best[match.trainIdx] = match
    return list(best.values())


def _plausible(corners: np.ndarray, template_area: float, upright: bool) -> bool:
    """Whether projected template corners form a believable view of the object."""
    if not np.isfinite(corners).all():
        return False
    contour = corners.astype(np.float32).reshape(-1, 1, 2)
    if not cv2.isContourConvex(contour):
        return False
    edges = np.roll(corners, -1, axis=0) - corners
    # Shoelace area, positive for the template's own (clockwise on screen)
    # winding: a negative area is a mirrored view, which a rigid object cannot show.
    area = 0.5 * float(np.sum(corners[:, 0] * np.roll(corners[:, 1], -1)
                              - np.roll(corners[:, 0], -1) * corners[:, 1]))
    ratio = area / template_area
    if not AREA_RATIO[0] <= ratio <= AREA_RATIO[1]:
        return False
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if lengths.min() <= 0:
        return False
    opposite = np.maximum(lengths[:2], lengths[2:]) / np.minimum(lengths[:2], lengths[2:])
    if opposite.max() > MAX_SIDE_RATIO:
        return False
    incoming = -np.roll(edges, 1, axis=0)
    cosines = np.sum(edges * incoming, axis=1) / (lengths * np.roll(lengths, 1))
    up = corners[0] + corners[1] - corners[2] - corners[3]  # bottom to top, x2
    if upright and up[1] > np.sqrt(0.5) * float(np.hypot(*up)):
        return False  # upside down: its top within 45 degrees of straight down
    return bool(np.abs(cosines).max() <= MAX_CORNER_COS)


#: Locators built by :meth:`ObjectLocator.from_image_file`, by file and config.
_FROM_FILE: dict[tuple[str, int, int, SiftConfig], ObjectLocator] = {}


class ObjectLocator:
    """Finds one planar-ish object, given by a template image, in frames.

    Parameters
    ----------
    template_bgr : ndarray, shape (h, w, 3) or (h, w), uint8
        The object's picture (e.g. the ``object.png`` of a simulated dataset).
    config : SiftConfig
    name : str
        How to call the template in error messages (its file name).

    Raises
    ------
    TooFewFeatures
        The template has fewer than :data:`MIN_TEMPLATE_FEATURES` keypoints
        and is one flat colour (nothing to locate it by).
    ValueError
        ``template_bgr`` is not a 2D or 3-channel uint8 image.
    """

    def __init__(self, template_bgr: np.ndarray, config: SiftConfig = SiftConfig(),
                 name: str = "template") -> None:
        template = np.asarray(template_bgr)
        if template.dtype != np.uint8 or template.ndim not in (2, 3) or \
                (template.ndim == 3 and template.shape[2] != 3):
            raise ValueError(f"{name}: expected a uint8 grey or BGR image, got dtype "
                             f"{template.dtype} and shape {template.shape}")
        self.config = config
        self.name = name
        self._sift = cv2.SIFT.create(contrastThreshold=CONTRAST_THRESHOLD)
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)
        grey = _grey(template)
        h, w = template.shape[:2]
        self._grey = grey
        self._colour = template if template.ndim == 3 else template[..., None]
        self._proposers: list[tuple[int, np.ndarray, np.ndarray]] | None = None
        self._small: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._views = [self._keypoints(grey)]
        points, descriptors = self._views[0]
        #: the template has keypoints enough for SIFT (else only its outline is looked for)
        self.keypoints = len(points)
        self.by_sift = self.keypoints >= MIN_TEMPLATE_FEATURES
        if not self.by_sift and (flat(template) or not config.outline):
            raise TooFewFeatures(
                f"{name}: expected at least {MIN_TEMPLATE_FEATURES} SIFT keypoints "
                f"in the object template, or a colour and an outline to find it by, "
                f"found {len(points)} keypoints" + (" in one flat colour" if config.outline
                                                    else ""))
        self._outline = OutlineLocator(template, config.mirrored) if config.outline else None
        self.template_points, self.template_descriptors = points, descriptors
        self.template_corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64)
        self.template_center = np.array([w / 2.0, h / 2.0])

    def _keypoints(self, grey: np.ndarray, sides: tuple[float, ...] | None = None,
                   blurs: tuple[float, ...] = TEMPLATE_BLUR_PX) -> tuple[np.ndarray, np.ndarray]:
        """The template's keypoints at every size of its longer side, pooled:
        points (n, 2) float32 in the template's own pixels, descriptors (n, 128).

        ``sides`` None: ``template_sides_px``, never enlarging the template;
        otherwise exactly these sizes (the small-object pass), blurred by each
        of ``blurs``.
        """
        points, descriptors = [], []
        enlarge = sides is not None
        for side in sorted(set(self.config.template_sides_px if sides is None else sides),
                           reverse=True):
            scale = side / max(grey.shape) if enlarge else min(1.0, side / max(grey.shape))
            small = grey if scale == 1.0 else cv2.resize(
                grey, None, fx=scale, fy=scale,
                interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
            for sigma in blurs:
                soft = cv2.GaussianBlur(small, (0, 0), sigma) if sigma > 0 else small
                found, described = self._sift.detectAndCompute(soft, None)
                if described is None:
                    continue
                xy = np.array([k.pt for k in found], np.float64).reshape(-1, 2)
                # pixel centres of the reduced template back to the template's own
                points.append(((xy + 0.5) / scale - 0.5).astype(np.float32))
                descriptors.append(described)
            if scale == 1.0 and not enlarge:
                break  # smaller sizes would repeat this one
        if not points:
            return np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32)
        return np.concatenate(points), np.concatenate(descriptors)

    @classmethod
    def from_image_file(cls, path: str | os.PathLike[str],
                        config: SiftConfig = SiftConfig()) -> ObjectLocator:
        """A locator for the template stored in an image file.

        The same unchanged file (path, size and modification time) gives the
        same locator within a process: ``track`` checks the template before
        the run and uses it in the run, and ``classify`` / ``evaluate`` of N
        videos with one ``--object`` build it once instead of N times. It
        pays: building it (SIFT on the template at every size and blur) took
        87 ms against 0.02 ms from the cache, 5.5 % of ``track_video`` on a
        16 s video in the same process (load 4.5; ``benchmarks/RESULTS.md``).
        A locator holds OpenCV objects that cannot be pickled, so the jobs of
        ``--jobs`` carry the path and each process builds its own.

        Raises
        ------
        ImageReadError
            The file is missing or is not an image OpenCV can decode.
        TooFewFeatures
            The image has too few keypoints.
        """
        file = Path(path)
        try:
            stat = file.stat()
            key: tuple[str, int, int, SiftConfig] | None = (
                os.path.realpath(file), stat.st_size, stat.st_mtime_ns, config)
        except OSError:
            key = None  # read_image names the problem
        if key is not None and key in _FROM_FILE:
            return _FROM_FILE[key]
        image = read_image(file, "an object template image (PNG, JPEG, ...)")
        locator = cls(image, config, name=str(file))
        if key is not None:
            if len(_FROM_FILE) >= 4:
                _FROM_FILE.clear()
            _FROM_FILE[key] = locator
        return locator

    def locate(self, frame_bgr: np.ndarray,
               roi: tuple[int, int, int, int] | None = None) -> ObjectDetection | None:
        """Find the template in a frame.

        The plain template is tried first, then the mirrored one; the frame's
        keypoints are found once for both. When neither is found the search is
        repeated on the frame (or ``roi``) enlarged by ``SiftConfig.upscale``,
        for an object too small in the image to hold enough keypoints. When
        SIFT does not find it (or the template has too few keypoints for it),
        a region of its colour and outline is looked for
        (``SiftConfig.outline``).

        Parameters
        ----------
        frame_bgr : ndarray, shape (h, w, 3) or (h, w), uint8
        roi : (x, y, w, h), optional
            Search only this window (px); results are in full-frame pixels.

        Returns
        -------
        ObjectDetection or None
            None when the object is not in view: too few ratio-test matches or
            inliers, or an implausible homography.
        """
        found = self._locate_by_sift(frame_bgr, roi) if self.by_sift else None
        if found is None and self._outline is not None and frame_bgr.ndim == 3:
            found = self._locate_by_outline(frame_bgr, roi)
        return found

    def outline_fill(self, frame_bgr: np.ndarray, box: tuple[int, int, int, int]) -> float:
        """How much of the object's outline over ``box`` (x, y, w, h px) still
        shows its colour, 0-1 (:meth:`perception.outline.OutlineLocator.fill_at`):
        a check, between detections, that an object found by its outline
        (``ObjectDetection.by_outline``) is still where it is followed."""
        if self._outline is None or frame_bgr.ndim != 3:
            return 0.0
        return self._outline.fill_at(frame_bgr, box)

    def _locate_by_outline(self, frame_bgr: np.ndarray,
                           roi: tuple[int, int, int, int] | None) -> ObjectDetection | None:
        """The object as a region of its colour and outline (:mod:`perception.outline`)."""
        assert self._outline is not None
        match = self._outline.locate(frame_bgr, roi)
        if match is None:
            return None
        x, y, w, h = match.box
        tw, th = self.template_corners[2]
        homography = np.array([[w / tw, 0.0, x], [0.0, h / th, y], [0.0, 0.0, 1.0]])
        corners = np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], np.float64)
        return ObjectDetection(center=np.array([x + w / 2.0, y + h / 2.0]), corners=corners,
                               inliers=0, homography=homography, by_outline=True)

    def _locate_by_sift(self, frame_bgr: np.ndarray,
                        roi: tuple[int, int, int, int] | None) -> ObjectDetection | None:
        """:meth:`locate` by SIFT alone."""
        grey = _grey(frame_bgr)
        features: dict[tuple[tuple[int, int, int, int] | None, float], _Features] = {}

        def frame_features(box: tuple[int, int, int, int] | None, scale: float) -> _Features:
            key = (box, scale)
            if key not in features:
                features[key] = self._frame_features(grey, box, scale)
            return features[key]

        views = range(2 if self.config.mirrored else 1)
        for view in views:
            points, descriptors = self._view(view)
            if len(points) < 4:
                continue
            if roi is None and self.config.coarse_scale > 0:
                # locate coarsely, then refine at full resolution in the found box
                guess = self._coarse_box(frame_features(None, self.config.coarse_scale),
                                         points, descriptors)
                if guess is not None:
                    found = self._match(frame_features(guess, 1.0), points, descriptors, 1.0)
                    if found is not None:
                        return found
            found = self._match(frame_features(roi, 1.0), points, descriptors, 1.0)
            if found is not None:
                return found
        scale = self.config.upscale
        if scale <= 1.0:
            return None
        if roi is not None and max(roi[2], roi[3]) > SMALL_ROI_SIDES * SMALL_SIDES_PX[1]:
            return None  # a box this large holds no small object
        proposal = self._propose(grey, roi)
        if proposal is None:
            return None
        box, size = proposal
        for view in views:
            points, descriptors = self._small_view(size, view)
            if len(points) < 4:
                continue
            found = self._match(frame_features(box, scale), points, descriptors, scale,
                                SMALL_RATIO)
            if found is not None:
                return found
        return None

    def _propose(self, grey: np.ndarray, roi: tuple[int, int, int, int] | None
                 ) -> tuple[tuple[int, int, int, int], int] | None:
        """Where, in the frame or in ``roi``, a small object most looks like the
        template (plain or mirrored): the box grown by :data:`PROPOSE_MARGIN`,
        px, and which of the small sizes fits it; None in a region too small."""
        grey, x0, y0 = _crop(grey, roi)
        s = PROPOSE_SCALE
        if min(grey.shape) * s < 4:
            return None
        small = cv2.resize(grey, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        best, found = -np.inf, None
        for size, template, mask in self._looks():
            th, tw = template.shape
            if th > small.shape[0] or tw > small.shape[1]:
                continue
            scores = cv2.matchTemplate(small, template, cv2.TM_CCOEFF_NORMED, mask=mask)
            scores[~np.isfinite(scores)] = -1.0  # a flat window has no correlation
            _, peak, _, (x, y) = cv2.minMaxLoc(scores)
            if peak > best:
                best, found = float(peak), ((x0 + x / s, y0 + y / s, tw / s, th / s), size)
        if found is None:
            return None
        (left, top, width, height), size = found
        grow = PROPOSE_MARGIN * float(np.sqrt(width * height))
        return (int(left - grow), int(top - grow), int(width + 2 * grow) + 1,
                int(height + 2 * grow) + 1), size

    def _looks(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """For each small-object size (its index), the grey template and its
        foreground mask reduced to :data:`PROPOSE_SCALE`, plain and (when
        ``mirrored``) mirrored; computed once."""
        if self._proposers is None:
            grey = self._grey
            border = np.concatenate([self._colour[0], self._colour[-1],
                                     self._colour[:, 0], self._colour[:, -1]])
            ground = np.median(border, axis=0)
            away = np.abs(self._colour.astype(np.int16) - ground).max(axis=2)
            mask = (away > BACKGROUND_LEVELS).astype(np.uint8)
            looks = []
            for size, side in enumerate(_small_sides()):
                f = side * PROPOSE_SCALE / max(grey.shape)
                shape = (max(round(grey.shape[1] * f), 3), max(round(grey.shape[0] * f), 3))
                template = cv2.resize(grey, shape, interpolation=cv2.INTER_AREA)
                fore = cv2.resize(mask, shape, interpolation=cv2.INTER_NEAREST)
                if fore.sum() < 9:
                    fore = np.ones_like(fore)
                looks.append((size, template, fore))
                if self.config.mirrored:
                    looks.append((size, cv2.flip(template, 1), cv2.flip(fore, 1)))
            self._proposers = looks
        return self._proposers

    def _small_view(self, size: int, view: int) -> tuple[np.ndarray, np.ndarray]:
        """The template's keypoints for the small-object pass: at the proposed
        size (index into the small sizes) times :data:`SMALL_TEMPLATE_SCALES`,
        enlarged as the frame is, blurred by :data:`SMALL_TEMPLATE_BLUR_PX`;
        plain (0) or mirrored (1); computed once each."""
        key = (size, view)
        if key not in self._small:
            side = _small_sides()[size] * self.config.upscale
            grey = cv2.flip(self._grey, 1) if view else self._grey
            self._small[key] = self._keypoints(
                grey, tuple(side * m for m in SMALL_TEMPLATE_SCALES), SMALL_TEMPLATE_BLUR_PX)
        return self._small[key]

    def _view(self, view: int) -> tuple[np.ndarray, np.ndarray]:
        """The template's keypoints, plain (0) or mirrored (1)."""
        if view == len(self._views):
            # the mirrored template's keypoints, the first time they are needed
            self._views.append(self._keypoints(cv2.flip(self._grey, 1)))
        return self._views[view]

    def _frame_features(self, grey: np.ndarray, roi: tuple[int, int, int, int] | None,
                        scale: float) -> _Features:
        """SIFT keypoints of the frame, or of ``roi``, resized by ``scale``: their
        positions in full-frame px (n, 2) float32 and descriptors, or None."""
        grey, x0, y0 = _crop(grey, roi)
        if grey.size == 0:
            return None
        if scale != 1.0:
            grey = cv2.resize(grey, None, fx=scale, fy=scale,
                              interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC)
        keypoints, found = self._sift.detectAndCompute(grey, None)
        if found is None or len(keypoints) < 2:
            return None
        xy = np.array([k.pt for k in keypoints], np.float64).reshape(-1, 2)
        if scale > 1.0:
            xy = (xy + 0.5) / scale - 0.5  # pixel centres of the enlarged pixels
        elif scale < 1.0:
            xy = xy / scale  # the coarse pass needs only a box
        return xy + (x0, y0), found

    def _coarse_box(self, coarse: _Features, points: np.ndarray,
                    descriptors: np.ndarray) -> tuple[int, int, int, int] | None:
        """Where the object roughly is, from SIFT on a downscaled frame, px (or None)."""
        c = self.config
        if coarse is None:
            return None
        frame_points, found = coarse
        pairs = self._matcher.knnMatch(descriptors, found, k=2)
        good = _one_to_one([p[0] for p in pairs if len(p) == 2 and p[0].distance
                            < COARSE_RATIO * p[1].distance])
        if len(good) < c.coarse_min_inliers:
            return None
        src = points[[m.queryIdx for m in good]]
        dst = frame_points[[m.trainIdx for m in good]].astype(np.float32)
        # a similarity (4 dof), not a homography: from the few coarse matches a
        # homography is mostly degenerate; the box needs only place and scale.
        # The threshold is in full-frame px, where coarse keypoints are coarser.
        similarity, inlier_mask = cv2.estimateAffinePartial2D(
            src, dst, method=cv2.RANSAC, ransacReprojThreshold=RANSAC_REPROJ_PX / c.coarse_scale)
        if similarity is None or int(inlier_mask.sum()) < c.coarse_min_inliers:
            return None
        corners = self.template_corners @ similarity[:, :2].T + similarity[:, 2]
        w, h = self.template_corners[2]
        if not _plausible(corners, float(w * h), c.upright):
            return None
        (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
        grow = COARSE_MARGIN * float(np.sqrt((x1 - x0) * (y1 - y0)))
        x, y = int(max(x0 - grow, 0)), int(max(y0 - grow, 0))
        return (x, y, int(x1 + grow) - x + 1, int(y1 + grow) - y + 1)

    def _match(self, frame: _Features, points: np.ndarray, descriptors: np.ndarray,
               scale: float, ratio: float | None = None) -> ObjectDetection | None:
        """The template's keypoints matched to the frame's, a homography fitted
        with RANSAC and checked (``scale``: how much the frame was enlarged;
        ``ratio``: Lowe's, the config's by default)."""
        if frame is None:
            return None
        frame_points, found = frame
        limit = self.config.ratio if ratio is None else ratio
        pairs = self._matcher.knnMatch(descriptors, found, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < limit * p[1].distance]
        if scale != 1.0:
            # an enlarged frame's keypoints match several template keypoints of
            # one feature; the copies would outvote the others in RANSAC
            good = _one_to_one(good)
        if len(good) < MIN_INLIERS_SMALL:
            return None
        src = points[[m.queryIdx for m in good]]
        dst = frame_points[[m.trainIdx for m in good]]
        homography, inlier_mask = cv2.findHomography(src, dst, cv2.RANSAC, RANSAC_REPROJ_PX)
        if homography is None:
            return None
        # A corner with a non-positive projective depth lies beyond the horizon.
        depth = self.template_corners @ homography[2, :2] + homography[2, 2]
        if (depth <= 0).any():
            return None
        inliers = int(inlier_mask.sum())
        # a small object in the frame holds fewer keypoints: fewer inliers will do
        outline = cv2.perspectiveTransform(self.template_corners[None], homography)[0]
        area = abs(float(cv2.contourArea(outline.astype(np.float32))))
        needed = self.config.inliers_needed(float(np.sqrt(area)))
        if inliers < needed:
            return None
        keep = inlier_mask.ravel().astype(bool)
        refined, refined_mask = cv2.findHomography(src[keep], dst[keep], cv2.RANSAC,
                                                   REFINE_REPROJ_PX)
        # A refit that keeps too few matches (a non-planar or blurred object)
        # is less trustworthy than the first fit.
        if refined is not None and int(refined_mask.sum()) >= needed:
            homography = refined
        projected = cv2.perspectiveTransform(
            np.vstack([self.template_corners, self.template_center])[None], homography
        )[0]
        corners = projected[:4].astype(np.float64)
        w, h = self.template_corners[2]
        if not _plausible(corners, float(w * h), self.config.upright):
            return None
        return ObjectDetection(center=projected[4].astype(np.float64), corners=corners,
                               inliers=inliers, homography=homography)
