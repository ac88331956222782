"""Skin colour model: a hue histogram learned from faces, and its back-projection.

002 ("Learning Stage: Low level features"): samples of skin colour are taken
from faces found with Haar-like features, a hue histogram (30 bins over OpenCV's
0-180 hue range) is built for each face and the mean histogram is the model.
Pixels too grey or too dark to carry a reliable hue are masked out (low S/V).
The skin-probability map is the histogram back-projected onto a frame, scaled
so that its most likely hue maps to 255 (002: P_u = min(255 q_u / max(q), 255)).

Against the scene's own colours (:meth:`SkinModel.against_background`): a
hue alone cannot tell skin from a pale wood table or a skin-hued box, and the
saturation floor that keeps grey out drops pale skin under bright light. So
for each video a hue x saturation histogram of the background (the first
frame outside the face) is set against the same histogram of the skin, and
the map is ``255 (1 - P(c | background) / P(c | skin))`` where the
likelihood ratio exceeds 1, else 0: a colour as likely in the scene as on the
skin (a pale table) weighs nothing in CAMShift's moments, and one likelier on
the skin counts whatever its saturation, so the grey floor can be low. A
pixel is skin from 128, the ratio 2.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, fields

import cv2
import numpy as np

from datasets.json_file import read_json, write_json
from perception.errors import NoFaceFound, PerceptionError
from perception.image_file import read_image

__all__ = [
    "FORMAT_VERSION", "HUE_RANGE", "NoFaceFound", "SkinConfig", "SkinModel", "find_faces",
    "inner_box",
]

Box = tuple[int, int, int, int]

#: OpenCV's 8-bit hue range is 0..180 (degrees / 2).
HUE_RANGE = (0.0, 180.0)
#: Version of the JSON written by :meth:`SkinModel.save`.
FORMAT_VERSION = 1
#: Map value from which a pixel counts as skin against the background: the
#: colour is twice as likely on the skin as in the scene (likelihood ratio 2).
RATIO_THRESHOLD = 128


@dataclass(frozen=True)
class SkinConfig:
    """Parameters of the skin model (every default is 002's or OpenCV's usual).

    Attributes
    ----------
    hue_bins : int
        Histogram bins over the hue range 0-180 (002: 30).
    min_saturation : int
        Pixels with S below this (0-255) are masked: grey has no reliable hue.
    min_value : int
        Pixels with V below this are masked: dark pixels have no reliable hue.
    max_value : int
        Pixels with V above this are masked (255 keeps all; lower drops glare).
    face_scale_factor : float
        Haar cascade pyramid step (``detectMultiScale`` ``scaleFactor``); 1.2
        finds the same webcam faces as 1.1 at half the cost.
    face_min_neighbors : int
        Haar cascade ``minNeighbors``: higher means fewer false faces.
    face_min_size_px : int
        Smallest face side searched, px.
    face_inner_fraction : float
        Central fraction of each side of the face box sampled, so hair, eyes'
        surroundings and background at the box edges stay out of the histogram.
    face_frames : int
        How many frames :meth:`SkinModel.fit_faces` reads at most.
    faces_needed : int
        :meth:`SkinModel.fit_faces` stops once this many frames had a face
        (the cascade costs tens of ms a frame; one webcam subject's face does
        not change between frames, several people's faces would).
    face_detect_width_px : int
        Frames wider than this are halved (repeatedly) before the cascade runs,
        which makes face search a few times cheaper at no loss for a webcam face.
    saturation_bins : int
        Saturation bins (over 0-256) of the hue x saturation histograms of the
        skin-against-background model (16).
    ratio_min_saturation : int
        The grey floor of that model: pixels with S below this have no hue
        (16 of 255; grey that the background holds scores as background
        anyway, so the floor only drops noise, not pale skin).
    ratio_smoothing_bins : float
        Both histograms are smoothed by a Gaussian of this many bins (hue
        wraps round): a face gives a few hundred pixels for 480 bins, and the
        hand is a bin away from the face under the camera's drift.
    unseen_colour_share : float
        The share of the scene's distribution spread evenly over every bin
        (0.01): the scene's colours are those of the first frame or any
        colour at all, so a colour neither the face nor the first frame
        holds maps to 0, not to skin; a skin bin stays skin while its
        probability exceeds twice this share spread over the hue x
        saturation bins.
    """

    hue_bins: int = 30
    min_saturation: int = 60
    min_value: int = 32
    max_value: int = 255
    face_scale_factor: float = 1.2
    face_min_neighbors: int = 5
    face_min_size_px: int = 40
    face_inner_fraction: float = 0.6
    face_frames: int = 10
    faces_needed: int = 1
    face_detect_width_px: int = 640
    saturation_bins: int = 16
    ratio_min_saturation: int = 16
    ratio_smoothing_bins: float = 1.0
    unseen_colour_share: float = 0.01


_CASCADE: cv2.CascadeClassifier | None = None


def _cascade() -> cv2.CascadeClassifier:
    global _CASCADE
    if _CASCADE is None:
        folder = cv2.data.haarcascades  # type: ignore[attr-defined]
        path = os.path.join(folder, "haarcascade_frontalface_default.xml")
        cascade = cv2.CascadeClassifier(path)
        if cascade.empty():
            raise PerceptionError(f"{path}: expected OpenCV's Haar face cascade (OpenCV < 5)")
        _CASCADE = cascade
    return _CASCADE


def find_faces(
    frame_bgr: np.ndarray, config: SkinConfig = SkinConfig(), region: Box | None = None
) -> list[Box]:
    """Frontal faces in a frame, largest first.

    Parameters
    ----------
    frame_bgr : ndarray, shape (h, w, 3), uint8
    config : SkinConfig
    region : (x, y, w, h), px, optional
        Search only this part of the frame (e.g.
        ``KinematicConstraints.face_search_region``): the cascade's cost is
        mostly spent on textured areas where no face can be, such as the table.

    Returns
    -------
    list of (x, y, w, h), px in the whole frame, origin top left
    """
    x0 = y0 = 0
    if region is not None:
        x0, y0 = max(int(region[0]), 0), max(int(region[1]), 0)
        frame_bgr = frame_bgr[y0 : y0 + int(region[3]), x0 : x0 + int(region[2])]
        if frame_bgr.size == 0:
            return []
    gray = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY)
    scale = 1
    while gray.shape[1] > config.face_detect_width_px:
        gray = cv2.pyrDown(gray)
        scale *= 2
    min_side = max(8, config.face_min_size_px // scale)
    found = _cascade().detectMultiScale(
        gray,
        scaleFactor=config.face_scale_factor,
        minNeighbors=config.face_min_neighbors,
        minSize=(min_side, min_side),
    )
    boxes: list[Box] = [
        (int(x) * scale + x0, int(y) * scale + y0, int(w) * scale, int(h) * scale)
        for x, y, w, h in found
    ]
    return sorted(boxes, key=lambda b: -b[2] * b[3])


def inner_box(box: Box, fraction: float) -> Box:
    """The central ``fraction`` of a box (same centre), px."""
    x, y, w, h = box
    iw, ih = max(1, int(round(w * fraction))), max(1, int(round(h * fraction)))
    return (x + (w - iw) // 2, y + (h - ih) // 2, iw, ih)


class SkinModel:
    """Hue-histogram skin model (002).

    Parameters
    ----------
    config : SkinConfig

    Attributes
    ----------
    histogram_ : ndarray, shape (hue_bins,), float
        The learned hue distribution (sums to 1).
    face_boxes_ : list of (x, y, w, h)
        The faces :meth:`fit_faces` learned from, one per frame that had one.
    skin_hs_ : ndarray, shape (hue_bins, saturation_bins), float, or None
        The skin's hue x saturation distribution (sums to 1), smoothed; a
        model read from a file has its hue histogram spread evenly over the
        saturations above ``min_saturation``.
    background_hs_ : ndarray, same shape, or None
        The scene's distribution once :meth:`against_background` set it;
        then :meth:`back_project` maps the likelihood ratio.
    """

    def __init__(self, config: SkinConfig = SkinConfig()) -> None:
        self.config = config
        self.histogram_: np.ndarray | None = None
        self.face_boxes_: list[Box] = []
        self.skin_hs_: np.ndarray | None = None
        self.background_hs_: np.ndarray | None = None
        self._lut: np.ndarray | None = None
        self._ratio_lut: np.ndarray | None = None

    # ------------------------------------------------------------------ fitting
    def _hsv_mask(self, hsv: np.ndarray, min_saturation: int | None = None) -> np.ndarray:
        """The pixels with a hue: above the grey floor (the hue model's unless
        given) and within the value limits."""
        c = self.config
        floor = c.min_saturation if min_saturation is None else min_saturation
        return cv2.inRange(hsv, (0, floor, c.min_value), (180, 255, c.max_value))

    def _counts(self, bgr: np.ndarray, mask: np.ndarray | None, min_saturation: int | None,
                channels: list[int], bins: list[int], ranges: list[float]) -> np.ndarray:
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        valid = self._hsv_mask(hsv, min_saturation)
        if mask is not None:
            valid = cv2.bitwise_and(valid, np.where(mask > 0, 255, 0).astype(np.uint8))
        return np.asarray(cv2.calcHist([hsv], channels, valid, bins, ranges), dtype=np.float64)

    def _hue_histogram(self, bgr: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        return self._counts(bgr, mask, None, [0], [self.config.hue_bins],
                            list(HUE_RANGE)).ravel()

    def _hs_counts(self, bgr: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Hue x saturation counts of the pixels above the ratio model's grey floor."""
        c = self.config
        return self._counts(bgr, mask, c.ratio_min_saturation, [0, 1],
                            [c.hue_bins, c.saturation_bins], [*HUE_RANGE, 0.0, 256.0])

    def _smoothed(self, counts: np.ndarray) -> np.ndarray:
        """A distribution (sums to 1) smoothed over neighbouring bins; hue wraps round."""
        sigma = self.config.ratio_smoothing_bins
        if sigma > 0:
            pad = int(np.ceil(3 * sigma))
            wrapped = np.pad(counts, ((pad, pad), (0, 0)), mode="wrap")
            counts = cv2.GaussianBlur(wrapped, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
            counts = counts[pad:-pad]
        total = float(counts.sum())
        return counts / total if total > 0 else counts

    def _set_skin_hs(self, counts: np.ndarray | None) -> None:
        """The skin's hue x saturation distribution; from the hue histogram when
        no pixels are given (a model read from a file)."""
        c = self.config
        if counts is None or counts.sum() <= 0:
            assert self.histogram_ is not None
            edges = np.arange(c.saturation_bins + 1) * 256.0 / c.saturation_bins
            above = np.clip((edges[1:] - c.min_saturation) / np.diff(edges), 0.0, 1.0)
            counts = self.histogram_[:, None] * above[None, :]
        self.skin_hs_ = self._smoothed(counts)
        self.background_hs_ = None
        self._ratio_lut = None

    def against_background(self, frame_bgr: np.ndarray,
                           exclude: Sequence[Box] = ()) -> SkinModel:
        """This model set against a scene's colours: a new model whose map
        follows the likelihood ratio of skin to scene (this one is unchanged).

        Parameters
        ----------
        frame_bgr : ndarray, shape (h, w, 3), uint8
            A frame of the scene (the video's first).
        exclude : sequence of (x, y, w, h), px
            Left out of the background (the face the skin was learned from).

        Returns
        -------
        SkinModel
            Its :meth:`back_project` maps ``255 (1 - P(c|background) /
            P(c|skin))`` for the pixel's hue x saturation bin ``c`` where
            that is positive, else 0 (and 0 under the grey floor);
            :meth:`threshold` is then 128, the ratio 2.
        """
        self._table()
        mask = np.full(frame_bgr.shape[:2], 255, np.uint8)
        for x, y, w, h in exclude:
            mask[max(0, int(y)) : max(0, int(y + h)), max(0, int(x)) : max(0, int(x + w))] = 0
        model = SkinModel(self.config)
        model.histogram_, model._lut = self.histogram_, self._lut
        model.face_boxes_ = list(self.face_boxes_)
        model.skin_hs_ = self.skin_hs_
        # The first frame does not hold every colour the scene will show (a
        # sleeve, an object brought in): the scene's distribution is mixed
        # with a uniform one, so a colour seen in neither is scene (0), not
        # skin, and a first frame with no colour outside the face still
        # gives a model
        seen = self._smoothed(self._hs_counts(frame_bgr, mask))
        unseen = self.config.unseen_colour_share
        background = (1.0 - unseen) * seen + unseen / seen.size
        model.background_hs_ = background
        assert self.skin_hs_ is not None
        skin = self.skin_hs_
        # 255 (1 - 1 / ratio) where skin is the likelier: 0 at and below the
        # ratio 1, so a scene colour that is as likely skin as not (a pale
        # table) weighs nothing in CAMShift's moments, 128 at the ratio 2
        excess = np.clip(1.0 - background / np.maximum(skin, 1e-12), 0.0, 1.0)
        model._ratio_lut = (255.0 * excess).astype(np.float32)
        return model

    def _set_histogram(self, counts: np.ndarray, source: str = "skin sample") -> None:
        total = float(counts.sum())
        if total <= 0:
            raise PerceptionError(
                f"{source}: expected coloured pixels (saturation >= "
                f"{self.config.min_saturation}, value >= {self.config.min_value}), found none"
            )
        self.histogram_ = counts / total
        # 002: P_u = min(255/max(q) * q_u, 255) - the back-projection table
        scaled = np.minimum(255.0 / self.histogram_.max() * self.histogram_, 255.0)
        self._lut = scaled.astype(np.float32).reshape(-1, 1)

    def fit_faces(
        self,
        frames: Iterable[np.ndarray],
        source: str = "video",
        accept: Callable[[Box, tuple[int, int]], bool] | None = None,
        region: Box | None = None,
    ) -> SkinModel:
        """Learn the histogram from faces in the first ``config.face_frames`` frames.

        For every frame with a face, the hue histogram of the inner part of the
        largest face box that holds pixels of reliable hue is normalised; the
        model is their mean (002).

        Parameters
        ----------
        frames : iterable of ndarray, shape (h, w, 3), uint8 BGR
        source : str
            Named in the error message (e.g. the video path).
        accept : callable(box, (width, height)) -> bool, optional
            Keeps only faces it accepts, e.g.
            ``KinematicConstraints.plausible_face``: a Haar false positive on a
            hand would otherwise teach the model and be excluded as a face.
        region : (x, y, w, h), px, optional
            Search faces only there (see :func:`find_faces`).

        Raises
        ------
        NoFaceFound
            When none of the frames searched holds a face.
        """
        histograms, boxes, searched = [], [], 0
        hs_histograms: list[np.ndarray] = []
        for frame in frames:
            if searched >= self.config.face_frames:
                break
            searched += 1
            faces = find_faces(frame, self.config, region)
            if accept is not None:
                size = (frame.shape[1], frame.shape[0])
                faces = [face for face in faces if accept(face, size)]
            # the largest face with colour: a false face on something grey
            # (a white shelf, a rocket on a poster) has no reliable hue and
            # would hide the real face beside it in every frame
            for face in faces:
                x, y, w, h = inner_box(face, self.config.face_inner_fraction)
                counts = self._hue_histogram(frame[y : y + h, x : x + w])
                if counts.sum() > 0:
                    break
            else:
                continue
            histograms.append(counts / counts.sum())
            boxes.append(face)
            hs = self._hs_counts(frame[y : y + h, x : x + w])
            if hs.sum() > 0:
                hs_histograms.append(hs / hs.sum())
            if len(histograms) >= self.config.faces_needed:
                break
        if not histograms:
            raise NoFaceFound(source, searched)
        self._set_histogram(np.mean(histograms, axis=0))
        self._set_skin_hs(np.mean(hs_histograms, axis=0) if hs_histograms else None)
        self.face_boxes_ = boxes
        return self

    def fit_image(self, skin_bgr: np.ndarray, mask: np.ndarray | None = None,
                  source: str = "skin sample") -> SkinModel:
        """Learn the histogram from an image of skin (``--skin IMAGE``).

        Parameters
        ----------
        skin_bgr : ndarray, shape (h, w, 3), uint8
        mask : ndarray, shape (h, w), optional
            Non-zero where the image shows skin; all of it when omitted.
        source : str, default "skin sample"
            The image file, for the error message.

        Raises
        ------
        PerceptionError
            When no pixel is coloured enough to have a hue.
        """
        image = np.asarray(skin_bgr)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise PerceptionError(
                "skin image: expected an (h, w, 3) uint8 BGR image, "
                f"got {image.shape} {image.dtype}"
            )
        self._set_histogram(self._hue_histogram(image, mask), source)
        self._set_skin_hs(self._hs_counts(image, mask))
        self.face_boxes_ = []
        return self

    # ---------------------------------------------------------------- using it
    def threshold(self, coverage: float = 0.9) -> int:
        """The map value from which a pixel counts as skin, derived from the model.

        The most skin-like hue bins that together hold ``coverage`` of the
        learned skin are skin; the threshold is the map value of the least
        likely of them. A model learned from a face whose hue spreads over
        many bins gets a lower threshold than a narrow one - where a fixed
        value (such as 64) drops half the hand of the first and keeps the
        table of the second.

        Raises
        ------
        PerceptionError
            Before the model is fitted or loaded.
        ValueError
            ``coverage`` is not in (0, 1].
        """
        if not 0 < coverage <= 1:
            raise ValueError(f"coverage: expected a value in (0, 1], got {coverage}")
        if self._ratio_lut is not None:
            return RATIO_THRESHOLD
        values = np.sort(self._table().ravel())[::-1]
        assert self.histogram_ is not None
        mass = np.sort(self.histogram_)[::-1]
        k = int(np.searchsorted(np.cumsum(mass), coverage * mass.sum() - 1e-12))
        return max(1, int(values[min(k, len(values) - 1)]))

    def _table(self) -> np.ndarray:
        if self._lut is None:
            raise PerceptionError(
                "SkinModel: not fitted; call fit_faces, fit_image or load first"
            )
        return self._lut

    def back_project(self, frame_bgr: np.ndarray) -> np.ndarray:
        """Skin-probability map of a frame (002 back-projection).

        Parameters
        ----------
        frame_bgr : ndarray, shape (h, w, 3), uint8

        Returns
        -------
        ndarray, shape (h, w), uint8
            255 at the most skin-like hue, 0 where masked (low S or V).

        Raises
        ------
        PerceptionError
            Before the model is fitted or loaded.
        """
        table = self._table()
        hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV)
        if self._ratio_lut is not None:
            prob = cv2.calcBackProject([hsv], [0, 1], self._ratio_lut,
                                       [*HUE_RANGE, 0.0, 256.0], 1)
            return cv2.bitwise_and(prob, self._hsv_mask(hsv, self.config.ratio_min_saturation))
        prob = cv2.calcBackProject([hsv], [0], table, list(HUE_RANGE), 1)
        return cv2.bitwise_and(prob, self._hsv_mask(hsv))

    # --------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the histogram and configuration as JSON (atomically)."""
        if self.histogram_ is None:
            self._table()
        assert self.histogram_ is not None
        payload = {
            "format": "prehension.skin",
            "version": FORMAT_VERSION,
            "config": asdict(self.config),
            "histogram": [float(v) for v in self.histogram_],
        }
        write_json(path, payload)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> SkinModel:
        """A saved model (``.json``, :meth:`load`), or one learned from an image of
        skin only (PNG, JPEG, ...; :meth:`fit_image`): what ``track --skin`` takes.

        Raises
        ------
        ImageReadError
            When the image cannot be read or decoded.
        PerceptionError
            As :meth:`load`.
        """
        if os.fspath(path).lower().endswith(".json"):
            return cls.load(path)
        return cls().fit_image(read_image(
            path, "an image of skin (PNG, JPEG, ...) or a skin model (.json)"),
            source=os.fspath(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkinModel:
        """Read a model written by :meth:`save`.

        Raises
        ------
        PerceptionError
            When the file is missing, not JSON, or a field is wrong (named).
        """
        where = str(path)
        payload = read_json(path, what="skin model", file_format="prehension.skin",
                            version=FORMAT_VERSION, error=PerceptionError)
        known = {f.name for f in fields(SkinConfig)}
        raw_config = payload.get("config", {})
        if not isinstance(raw_config, dict) or set(raw_config) - known:
            raise PerceptionError(f"{where}: field 'config': expected SkinConfig fields")
        config = SkinConfig(**raw_config)
        hist = payload.get("histogram")
        if (
            not isinstance(hist, Sequence)
            or len(hist) != config.hue_bins
            or not all(isinstance(v, int | float) and v >= 0 for v in hist)
        ):
            raise PerceptionError(
                f"{where}: field 'histogram': expected {config.hue_bins} non-negative numbers"
            )
        model = cls(config)
        model._set_histogram(np.asarray(hist, dtype=np.float64))
        model._set_skin_hs(None)
        return model
