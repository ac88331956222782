"""A plain object by its colour and outline: where SIFT has nothing to match.

A single-colour mug, a wooden block or a plain box holds a handful of SIFT
keypoints, too few for a homography. What a person sees of it is its colour
and its outline: a region of the object's colour, of the template's shape and
of a size an object on the table can have, that the colour does not go on
past. So (002's object localisation, for an object without texture):

1. the object's colours are the template's pixels that are not its backdrop
   (the colour of the template's border, where it surrounds the object), as a
   histogram in Lab (lightness coarse, chroma fine, smoothed over neighbouring
   bins, so a light or white-balance change between the template and the scene
   moves a colour within it);
2. each pixel of the frame, reduced to :data:`SEARCH_SCALE`, gets the
   likelihood ratio of the object's colours against the frame's own -
   ``P(c | object) / P(c | frame)``, the same test as the skin model's
   (``perception.skin``) - mapped to ``1 - 1 / ratio`` where it exceeds 1, so
   a table or wall of the object's colour (common in the frame) is not the
   object;
3. the template's silhouette (and its mirror image), at sizes spaced
   :data:`SIZE_STEP` apart, is slid over that map: its *fill* is the mean of
   the map inside the silhouette, its *spill* the mean in a ring around it
   (:data:`RING`). The best place by fill less spill is the object when the
   colour fills the outline (:data:`MIN_FILL`) and stops at it
   (:data:`MAX_SPILL`); it is refined at twice the resolution.

An object is never reported where the gates do not hold: a hand or an arm of
a skin-hued box's colour goes on past the outline, and a region of the
object's colour that is not of its shape does not fill it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: The frame is searched reduced to this (160 x 120 for 640 x 480) ...
SEARCH_SCALE = 0.25
#: ... and the best place refined at this, around it.
REFINE_SCALE = 0.5
#: Sizes of the object's longer side in the frame searched, px: a 640 x 480
#: webcam sees an object on the desk at 70-240 px. Below 72 px a resting
#: hand's palm and fingers (50-65 px) or the hair above a face pass the gates
#: for a skin-hued or wooden object: on the 56 videos of the first independent
#: check, 12 plain templates none of them holds, searched every 15th frame,
#: were "found" in 139 of 11,388 searches from 60 px, nearly all smaller than 72 ...
SIDES_PX = (72.0, 240.0)
#: ... spaced by this factor (the refinement steps a third of it).
SIZE_STEP = 1.2
#: The ring around the silhouette where the colour must stop, object sizes
#: (square root of the silhouette's area) out from it.
RING = 0.2
#: Least mean colour map inside the outline: most of the object shows its colour.
MIN_FILL = 0.45
#: Largest mean colour map in the ring: the colour does not go on past the
#: outline (a table, a wall, an arm of the object's colour).
MAX_SPILL = 0.15
#: Least fill less spill at the best place.
MIN_CONTRAST = 0.35
#: Least Bhattacharyya coefficient between the colours inside the outline and
#: the template's (both histograms smoothed), once the region's colours are
#: brought back to the template's light (:data:`LIGHT_GAIN`,
#: :data:`LIGHT_CAST`): the region holds the object's colours in the object's
#: proportions, not merely colours rarer in the frame than in the object (a
#: blotch of a table near its hue).
MIN_LIKENESS = 0.88
#: An object's colour changes *at* its outline: on each of its four sides the
#: colour difference across the outline within :data:`EDGE_NEAR_PX` of it is
#: at least this fraction of the difference between :data:`EDGE_FAR_PX`
#: inside and outside (a blotch of a table, whose colour changes over tens
#: of px, 0.0-0.23 on the tests' tables, hair above a face 0.0-0.15; the
#: simulator's plain objects, blurred and compressed as by a webcam,
#: 0.36-0.82 where nothing covers them).
MIN_SHARPNESS = 0.35
#: px at the refining resolution
EDGE_NEAR_PX = 3.0
EDGE_FAR_PX = (6.0, 12.0)
#: The scene's light may differ from the template's by an overall gain within
#: these bounds (exposure, another room) ...
LIGHT_GAIN = (0.6, 1.6)
#: ... and each colour channel's gain from that overall one by these factors
#: (a colour cast, white balance): a region that needs more is another colour.
LIGHT_CAST = (0.8, 1.25)
#: Lab histogram bins: lightness, and each of the two chroma axes.
LIGHT_BINS = 6
CHROMA_BINS = 24
#: A template pixel is backdrop when no BGR channel differs from the median
#: of the template's border by more than this (the template smoothed first, so
#: wood grain or print does not count), and it is connected to the border.
BACKDROP_LEVELS = 20
#: Backdrop covering less or more than these fractions of the template is
#: none: the object fills its picture (a close crop of a box or a block).
BACKDROP_FRACTION = (0.05, 0.7)
#: The template is refused when its grey levels vary by less than this
#: (standard deviation) and it has no keypoints: a picture of one flat colour.
MIN_TEMPLATE_STD = 2.0


@dataclass(frozen=True, eq=False)
class OutlineMatch:
    """Where the template's outline was found.

    Attributes
    ----------
    box : (x, y, w, h), float, px
        The template's rectangle in the frame (its aspect kept).
    fill, spill : float
        Mean colour map inside the outline and in the ring around it.
    likeness : float
        Bhattacharyya coefficient of the colours inside the outline and the
        template's.
    sharpness : float
        The colour difference across the outline near it against that farther
        from it (:data:`MIN_SHARPNESS`).
    mirrored : bool
        The mirrored silhouette matched.
    """

    box: tuple[float, float, float, float]
    fill: float
    spill: float
    likeness: float
    sharpness: float
    mirrored: bool


def object_mask(template_bgr: np.ndarray) -> np.ndarray:
    """The template's pixels that are the object, bool (h, w): all but the
    backdrop (see :data:`BACKDROP_LEVELS`), or every pixel when the object
    fills its picture."""
    image = np.asarray(template_bgr)
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    h, w = image.shape[:2]
    soft = cv2.GaussianBlur(image, (0, 0), max(1.0, 0.01 * max(h, w)))
    border = np.concatenate([soft[0], soft[-1], soft[:, 0], soft[:, -1]])
    ground = np.median(border, axis=0)
    near = (np.abs(soft.astype(np.int16) - ground).max(axis=2) <= BACKDROP_LEVELS)
    count, labels = cv2.connectedComponents(near.astype(np.uint8), connectivity=4)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    backdrop = np.isin(labels, edge[edge > 0])
    fraction = float(backdrop.mean())
    if not BACKDROP_FRACTION[0] <= fraction <= BACKDROP_FRACTION[1]:
        return np.ones((h, w), bool)
    return ~backdrop


def flat(template_bgr: np.ndarray) -> bool:
    """Whether the template is one flat colour (nothing to find it by)."""
    grey = np.asarray(template_bgr)
    if grey.ndim == 3:
        grey = cv2.cvtColor(grey, cv2.COLOR_BGR2GRAY)
    return float(grey.std()) < MIN_TEMPLATE_STD


def _smooth(hist: np.ndarray) -> np.ndarray:
    """The histogram spread over neighbouring bins ([1, 2, 1] / 4 on each axis)."""
    out = hist
    for axis in range(3):
        padded = np.concatenate([out.take([0], axis), out, out.take([-1], axis)], axis)
        n = out.shape[axis]
        out = 0.25 * padded.take(range(0, n), axis) + 0.5 * padded.take(range(1, n + 1), axis) \
            + 0.25 * padded.take(range(2, n + 2), axis)
    return out


def _bins(bgr: np.ndarray) -> np.ndarray:
    """Each pixel's histogram bin, flat index, shape (h, w)."""
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB)
    light = (lab[..., 0].astype(np.int32) * LIGHT_BINS) >> 8
    a = (lab[..., 1].astype(np.int32) * CHROMA_BINS) >> 8
    b = (lab[..., 2].astype(np.int32) * CHROMA_BINS) >> 8
    return (light * CHROMA_BINS + a) * CHROMA_BINS + b


def _histogram(bins: np.ndarray) -> np.ndarray:
    """Normalised, smoothed histogram of flat bin indices."""
    size = LIGHT_BINS * CHROMA_BINS * CHROMA_BINS
    hist = np.bincount(bins.ravel(), minlength=size).astype(np.float64)
    hist = _smooth(hist.reshape(LIGHT_BINS, CHROMA_BINS, CHROMA_BINS)).ravel()
    return hist / max(hist.sum(), 1.0)


class OutlineLocator:
    """Finds a plain object by its colour and outline (module docstring).

    Parameters
    ----------
    template_bgr : ndarray, shape (h, w, 3), uint8
    mirrored : bool
        Also try the mirrored silhouette (a selfie view).
    """

    def __init__(self, template_bgr: np.ndarray, mirrored: bool = True) -> None:
        template = np.asarray(template_bgr)
        if template.ndim == 2:
            template = cv2.cvtColor(template, cv2.COLOR_GRAY2BGR)
        self.mask = object_mask(template)
        self.shape = template.shape[:2]
        self.mirrored = mirrored
        self.colours = _histogram(_bins(template)[self.mask])
        #: the median colour of the object's pixels, BGR
        self.median = np.median(template[self.mask].reshape(-1, 3), axis=0).astype(np.float64)
        self._kernels: dict[tuple[float, float, bool], tuple[np.ndarray, np.ndarray, int]] = {}
        self._last_lookup: np.ndarray | None = None

    def _kernel(self, side: float, stretch: float, mirror: bool
                ) -> tuple[np.ndarray, np.ndarray, int]:
        """The silhouette and its ring, each normalised to sum 1, for the
        template's longer side ``side`` px (in the searched map's pixels),
        its width times ``stretch``; and the ring's margin, px."""
        key = (round(side, 2), stretch, mirror)
        if key not in self._kernels:
            h, w = self.shape
            f = side / max(h, w)
            size = (max(int(round(w * f * stretch)), 3), max(int(round(h * f)), 3))
            inside = cv2.resize(self.mask.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST)
            if mirror:
                inside = cv2.flip(inside, 1)
            margin = max(2, int(round(RING * np.sqrt(max(inside.sum(), 1)))))
            padded = cv2.copyMakeBorder(inside, margin, margin, margin, margin,
                                        cv2.BORDER_CONSTANT, value=0)
            grown = cv2.dilate(padded, cv2.getStructuringElement(
                cv2.MORPH_ELLIPSE, (2 * margin + 1, 2 * margin + 1)))
            ring = (grown > 0) & (padded == 0)
            fill = padded.astype(np.float32) / max(float(padded.sum()), 1.0)
            spill = ring.astype(np.float32) / max(float(ring.sum()), 1.0)
            self._kernels[key] = (fill, spill, margin)
        return self._kernels[key]

    def _lookup(self, scene_bgr: np.ndarray) -> np.ndarray:
        """Per bin, ``1 - P(c | scene) / P(c | object)`` where positive, float32."""
        scene = _histogram(_bins(scene_bgr))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = self.colours / np.maximum(scene, 1e-9)
            lookup = np.where(self.colours > 0, np.clip(1.0 - 1.0 / ratio, 0.0, 1.0), 0.0)
        return lookup.astype(np.float32)

    def fill_at(self, frame_bgr: np.ndarray, box: tuple[int, int, int, int]) -> float:
        """The mean colour map inside the template's silhouette stretched over
        ``box`` (x, y, w, h px), the object's colours told against the frame of
        the last :meth:`locate` (0 before any): how much of the outline still
        shows the object."""
        if self._last_lookup is None:
            return 0.0
        x, y, w, h = (int(v) for v in box)
        x0, y0 = max(x, 0), max(y, 0)
        part = frame_bgr[y0 : y + h, x0 : x + w]
        s = SEARCH_SCALE
        size = (max(int(round(part.shape[1] * s)), 1), max(int(round(part.shape[0] * s)), 1))
        if part.size == 0:
            return 0.0
        chart = self._last_lookup[_bins(cv2.resize(part, size, interpolation=cv2.INTER_AREA))]
        inside = self._silhouette((max(int(round(h * s)), 1), max(int(round(w * s)), 1)),
                                  (0, 0, w * s, h * s), False)
        inside = inside[round((y0 - y) * s):, round((x0 - x) * s):][: chart.shape[0],
                                                                     : chart.shape[1]]
        chart = chart[: inside.shape[0], : inside.shape[1]]
        return float(chart[inside > 0].mean()) if inside.any() else 0.0

    def colour_map(self, frame_bgr: np.ndarray) -> np.ndarray:
        """How much each pixel is the object's colour against the frame's, float32 (h, w)."""
        return self._lookup(frame_bgr)[_bins(frame_bgr)]

    def _best(self, chart: np.ndarray, sides: np.ndarray, stretches: tuple[float, ...],
              views: tuple[bool, ...]) -> tuple[float, float, float, tuple[float, ...], bool
                                                ] | None:
        """The best place of the outline on ``chart`` by fill less spill:
        (score, fill, spill, (x, y, w, h) in the chart's px, mirrored)."""
        best: tuple[float, float, float, tuple[float, ...], bool] | None = None
        for side in sides:
            for stretch in stretches:
                for mirror in views:
                    fill_k, spill_k, margin = self._kernel(float(side), stretch, mirror)
                    kh, kw = fill_k.shape
                    # beyond the frame's edge the colour goes on as at the edge:
                    # a region cut by the edge does not stop there
                    padded = cv2.copyMakeBorder(chart, margin, margin, margin, margin,
                                                cv2.BORDER_REPLICATE)
                    if padded.shape[0] < kh or padded.shape[1] < kw:
                        continue
                    fill = cv2.matchTemplate(padded, fill_k, cv2.TM_CCORR)
                    spill = cv2.matchTemplate(padded, spill_k, cv2.TM_CCORR)
                    score = fill - spill
                    _, peak, _, (x, y) = cv2.minMaxLoc(score)
                    if best is None or peak > best[0]:
                        box = (float(x), float(y), float(kw - 2 * margin), float(kh - 2 * margin))
                        best = (float(peak), float(fill[y, x]), float(spill[y, x]), box, mirror)
        return best

    def locate(self, frame_bgr: np.ndarray, roi: tuple[int, int, int, int] | None = None
               ) -> OutlineMatch | None:
        """The template's outline in the frame (or in ``roi``, x, y, w, h px; the
        colours are told against the whole frame's), or None where no region
        passes the gates."""
        s = SEARCH_SCALE
        small = cv2.resize(frame_bgr, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        lookup = self._last_lookup = self._lookup(small)
        x0 = y0 = 0
        part = small
        if roi is not None:
            x, y, w, h = (float(v) * s for v in roi)
            x0, y0 = max(int(x), 0), max(int(y), 0)
            part = small[y0:int(np.ceil(y + h)), x0:int(np.ceil(x + w))]
        if min(part.shape[:2]) < 4:
            return None
        chart = lookup[_bins(part)]
        views = (False, True) if self.mirrored else (False,)
        count = int(np.floor(np.log(SIDES_PX[1] / SIDES_PX[0]) / np.log(SIZE_STEP))) + 1
        sides = SIDES_PX[0] * SIZE_STEP ** np.arange(count) * s
        coarse = self._best(chart, sides, (1.0,), views)
        if coarse is None or coarse[0] < MIN_CONTRAST - 0.1:
            return None
        # refine at twice the resolution around the coarse place, px of the frame
        _, _, _, (cx, cy, cw, ch), mirror = coarse
        grow = 0.5 * max(cw, ch) / s
        left, top = max((x0 + cx) / s - grow, 0.0), max((y0 + cy) / s - grow, 0.0)
        right = min((x0 + cx + cw) / s + grow, frame_bgr.shape[1])
        bottom = min((y0 + cy + ch) / s + grow, frame_bgr.shape[0])
        near = frame_bgr[int(top):int(np.ceil(bottom)), int(left):int(np.ceil(right))]
        r = REFINE_SCALE
        if min(near.shape[:2]) * r < 8:
            return None
        fine = lookup[_bins(cv2.resize(near, None, fx=r, fy=r, interpolation=cv2.INTER_AREA))]
        side = max(cw, ch) / s * r
        step = SIZE_STEP ** (1.0 / 3.0)
        sides = side * step ** np.arange(-2, 3)
        sides = sides[sides >= SIDES_PX[0] * r * 0.97]  # never below the smallest size
        refined = self._best(fine, sides, (0.9, 1.0, 1.1), (mirror,))
        if refined is None:
            return None
        score, fill, spill, (bx, by, bw, bh), mirror = refined
        if score < MIN_CONTRAST or fill < MIN_FILL or spill > MAX_SPILL:
            return None
        likeness = self._likeness(near, (bx / r, by / r, bw / r, bh / r), mirror)
        if likeness < MIN_LIKENESS:
            return None
        small_near = cv2.resize(near, None, fx=r, fy=r, interpolation=cv2.INTER_AREA)
        sharpness = self._sharpness(small_near, (bx, by, bw, bh), mirror)
        if sharpness < MIN_SHARPNESS:
            return None
        box = (int(left) + bx / r, int(top) + by / r, bw / r, bh / r)
        return OutlineMatch(box=box, fill=fill, spill=spill, likeness=likeness,
                            sharpness=sharpness, mirrored=mirror)

    def _silhouette(self, shape: tuple[int, int], box: tuple[float, float, float, float],
                    mirror: bool) -> np.ndarray:
        """The silhouette placed at ``box`` in an image of ``shape``, uint8 0/1."""
        x, y, w, h = (int(round(v)) for v in box)
        inside = cv2.resize(self.mask.astype(np.uint8), (max(w, 1), max(h, 1)),
                            interpolation=cv2.INTER_NEAREST)
        if mirror:
            inside = cv2.flip(inside, 1)
        placed = np.zeros(shape, np.uint8)
        x0, y0 = max(x, 0), max(y, 0)
        x1, y1 = min(x + w, shape[1]), min(y + h, shape[0])
        if x1 > x0 and y1 > y0:
            placed[y0:y1, x0:x1] = inside[y0 - y : y1 - y, x0 - x : x1 - x]
        return placed

    def _sharpness(self, image: np.ndarray, box: tuple[float, float, float, float],
                   mirror: bool) -> float:
        """How much of the colour change across the outline happens at it
        (:data:`MIN_SHARPNESS`), ``image`` at the refining resolution."""
        inside = self._silhouette(image.shape[:2], box, mirror)
        if inside.all() or not inside.any():
            return 0.0
        d_in = cv2.distanceTransform(inside, cv2.DIST_L2, 3)
        d_out = cv2.distanceTransform(1 - inside, cv2.DIST_L2, 3)
        colour = image.astype(np.float64)
        # each side on its own (the sector of 90 degrees round the centre): a
        # blotch cut off on one side by a sharp edge (the wall's) is not an object
        ys, xs = np.nonzero(inside)
        yy, xx = np.mgrid[0 : inside.shape[0], 0 : inside.shape[1]]
        angle = np.arctan2(yy - ys.mean(), xx - xs.mean())
        sector = np.floor((angle + np.pi / 4) / (np.pi / 2)).astype(np.int64) % 4

        def across(low: float, high: float, side: np.ndarray) -> float:
            a = side & (d_in > low) & (d_in <= high)
            b = side & (d_out > low) & (d_out <= high)
            if not a.any() or not b.any():
                return 0.0
            return float(np.linalg.norm(colour[a].mean(axis=0) - colour[b].mean(axis=0)))

        sharpness = []
        for k in range(4):
            side = sector == k
            far = across(*EDGE_FAR_PX, side)
            sharpness.append(across(0.0, EDGE_NEAR_PX, side) / far if far > 0 else 0.0)
        return min(sharpness)

    def _likeness(self, image: np.ndarray, box: tuple[float, float, float, float],
                  mirror: bool) -> float:
        """Bhattacharyya coefficient of the colours of ``image`` inside the
        silhouette placed at ``box`` (px of ``image``), brought to the
        template's light, and the template's; 0 when no plausible change of
        light brings them there."""
        x, y, w, h = (int(round(v)) for v in box)
        x0, y0 = max(x, 0), max(y, 0)
        region = image[y0 : y + h, x0 : x + w]
        if region.size == 0:
            return 0.0
        inside = cv2.resize(self.mask.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST)
        if mirror:
            inside = cv2.flip(inside, 1)
        inside = inside[y0 - y : y0 - y + region.shape[0], x0 - x : x0 - x + region.shape[1]]
        pixels = region[inside > 0].astype(np.float64)
        if pixels.size == 0:
            return 0.0
        gains = (np.median(pixels, axis=0) + 1.0) / (self.median + 1.0)
        overall = float(np.exp(np.mean(np.log(gains))))
        cast = gains / overall
        if not (LIGHT_GAIN[0] <= overall <= LIGHT_GAIN[1]
                and LIGHT_CAST[0] <= cast.min() and cast.max() <= LIGHT_CAST[1]):
            return 0.0
        back = np.clip(pixels / gains, 0, 255).astype(np.uint8).reshape(-1, 1, 3)
        return float(np.sum(np.sqrt(_histogram(_bins(back)) * self.colours)))
