"""Drawing helpers of the webcam simulator (:mod:`datasets.synthetic_video`).

The scene is a desk seen by a webcam: a wall and the subject's head at the
top, a textured table below, a cup on the table and the subject's arm
entering from the bottom edge. The head and the cup are real photographs, so that the
Haar face cascade and SIFT meet real image statistics: crops of scikit-image's
``astronaut`` (public domain, NASA) and ``coffee`` (CC0, Rachel Michetti),
shipped in ``datasets/assets/`` so that a seed gives the same video whatever
is installed (see ``datasets/assets/README.md``).

All coordinates are pixels, ``(x, y)`` with the origin top-left; colours BGR
``uint8``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

#: The shipped photographs: rows 0-215, columns 130-320 of ``skimage.data.astronaut()``
#: and rows 10-310, columns 165-425 of ``skimage.data.coffee()``, BGR, lossless PNG.
ASSETS = Path(__file__).resolve().parent / "assets"
HEAD_PHOTO = ASSETS / "astronaut-head.png"
CUP_PHOTO = ASSETS / "coffee-cup.png"
#: Head ellipse inside that crop: centre and semi-axes (px) - keeps hair, drops the flag.
_HEAD_ELLIPSE = ((95, 105), (80, 100))
#: Where OpenCV's frontal-face cascade finds the face in the crop: x, y, w, h (px).
_FACE_IN_HEAD = (47.0, 66.0, 95.0, 95.0)
#: Skin patches of the astronaut's face in the head crop (cheeks, forehead):
#: row0, row1, col0, col1.
_SKIN_PATCHES = ((120, 140, 57, 75), (120, 140, 115, 132), (75, 92, 70, 120))
#: Skin-like hues (OpenCV scale 0-180) of the cup glaze and of the espresso.
_WARM_HUE_MAX = 25
#: How much darker skin is at a shape's rim than inside it (rounded look). Kept
#: light: a hand darkened by 28 % at its rim made the Haar face cascade fire on
#: a third of the frames; 12 % on one in twenty.
_RIM_SHADE = 0.12


@dataclass(frozen=True, eq=False)
class SceneAssets:
    """Images the simulator composes, loaded once per process.

    Attributes
    ----------
    head_bgr : ndarray, shape (h, w, 3), uint8
    head_alpha : ndarray, shape (h, w), float32 in [0, 1]
    face_box : ndarray, shape (4,)
        x, y, w, h of the face inside ``head_bgr`` (px).
    cup_bgr : ndarray, shape (h, w, 3), uint8
        The object as drawn in the ``plain`` variant; also the SIFT template.
    mug_bgr : ndarray, shape (h, w, 3), uint8
        The same object with its glaze recoloured to skin hue (``brown-mug``).
    cup_alpha : ndarray, shape (h, w), float32 in [0, 1]
        Where the cup is inside its crop (the rest of the crop is background).
    skin_palette : ndarray, shape (k, 3), uint8
        Skin pixels of the face, sampled to texture the hands.
    """

    head_bgr: np.ndarray
    head_alpha: np.ndarray
    face_box: np.ndarray
    cup_bgr: np.ndarray
    mug_bgr: np.ndarray
    cup_alpha: np.ndarray
    skin_palette: np.ndarray


def _ellipse_alpha(shape: tuple[int, int], center: tuple[int, int], axes: tuple[int, int],
                   feather: int) -> np.ndarray:
    """A soft-edged elliptical alpha mask, float32 in [0, 1]."""
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, center, axes, 0, 0, 360, 255, -1)
    soft = cv2.GaussianBlur(mask, (0, 0), feather)
    return soft.astype(np.float32) / 255.0


def _cup_alpha(shape: tuple[int, int]) -> np.ndarray:
    """Outline of the coffee cup (rim, body, handle, spoon) inside its crop."""
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, (125, 100), (118, 92), 0, 0, 360, 255, -1)
    body = np.array([(8, 100), (243, 100), (215, 232), (185, 276), (70, 276), (35, 232)])
    cv2.fillPoly(mask, [body.astype(np.int32)], 255)
    cv2.ellipse(mask, (62, 255), (35, 42), 0, 0, 360, 255, -1)
    cv2.ellipse(mask, (200, 262), (42, 36), 0, 0, 360, 255, -1)
    return cv2.GaussianBlur(mask, (0, 0), 2).astype(np.float32) / 255.0


def _rotate_chroma(bgr: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Turn the cup's warm colours to the opposite hue, keeping lightness (Lab).

    SIFT works on grey levels, so keeping L keeps the keypoints; the cup then
    holds no skin-hued pixel in the ``plain`` variant.
    """
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB).astype(np.int16)
    inside = alpha > 0.05
    lab[..., 1:][inside] = 256 - lab[..., 1:][inside]
    return cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)


def _turn_chroma(bgr: np.ndarray, alpha: np.ndarray, degrees: float) -> np.ndarray:
    """Turn the object's colours by ``degrees`` round the grey axis, keeping lightness (Lab)."""
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB).astype(np.float32)
    inside = alpha > 0.05
    a, b = lab[..., 1] - 128.0, lab[..., 2] - 128.0
    cos, sin = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    lab[..., 1] = np.where(inside, 128.0 + cos * a - sin * b, lab[..., 1])
    lab[..., 2] = np.where(inside, 128.0 + sin * a + cos * b, lab[..., 2])
    return cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)


def skin_hue(palette: np.ndarray) -> float:
    """The median hue (OpenCV 0-180) of skin pixels."""
    return float(np.median(cv2.cvtColor(palette[None], cv2.COLOR_BGR2HSV)[0, :, 0]))


def tone_skin(bgr: np.ndarray, lightness: float, warmth: float) -> np.ndarray:
    """Another person's skin: lightness scaled, yellow-blue shifted by ``warmth`` (Lab)."""
    if lightness == 1.0 and warmth == 0.0:
        return bgr
    lab = cv2.cvtColor(bgr.reshape(-1, 1, 3), cv2.COLOR_BGR2LAB).astype(np.float32)
    lab[..., 0] *= lightness
    lab[..., 2] += warmth
    toned = cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)
    return toned.reshape(bgr.shape)


#: Objects with too few keypoints for SIFT (:func:`plain_object_picture`).
PLAIN_OBJECTS = ("mug", "block", "beige-box")
#: Letters printed on a simulated box (its brand name and small print).
_LETTERS = "ABCDEFGHKLMNPRSTUVWXYZ0123456789"


def box_picture(seed: int, aspect: float, skin_hued: bool, hue_of_skin: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """A printed box face (a tea or cereal box) drawn from ``seed``: BGR and alpha.

    Its area is that of the cup photograph (279 px square root) and its
    width / height is ``aspect``; a base colour away from skin hue (or at
    it, ``skin_hued``), panels, a brand name, small print and a barcode, so
    that SIFT has corners and blobs to find, as on a real package.
    """
    rng = np.random.default_rng([seed, 31])
    w, h = int(round(279 * np.sqrt(aspect))), int(round(279 / np.sqrt(aspect)))
    hue = hue_of_skin if skin_hued else float(rng.uniform(40, 165))
    saturation = 0.6 * 255 * 0.7 if skin_hued else float(rng.uniform(90, 220))

    def colour(h_: float, s_: float, v_: float) -> tuple[int, int, int]:
        hsv = np.array([[[h_ % 180, np.clip(s_, 0, 255), np.clip(v_, 0, 255)]]], np.uint8)
        b, g, r = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0]
        return int(b), int(g), int(r)

    image = np.empty((h, w, 3), np.uint8)
    image[:] = colour(hue, saturation, rng.uniform(140, 220))
    for _ in range(int(rng.integers(2, 5))):  # panels
        x0, y0 = int(rng.uniform(0, 0.7) * w), int(rng.uniform(0, 0.7) * h)
        x1, y1 = x0 + int(rng.uniform(0.2, 0.5) * w), y0 + int(rng.uniform(0.1, 0.4) * h)
        shade = colour(hue + rng.uniform(-15, 15) if skin_hued else rng.uniform(40, 165),
                       rng.uniform(0.5, 1.0) * saturation, rng.uniform(60, 250))
        cv2.rectangle(image, (x0, y0), (x1, y1), shade, -1)
    for _ in range(int(rng.integers(2, 5))):  # round logos
        centre = (int(rng.uniform(0.15, 0.85) * w), int(rng.uniform(0.15, 0.85) * h))
        cv2.circle(image, centre, int(rng.uniform(0.04, 0.12) * min(w, h)),
                   colour(rng.uniform(0, 180), rng.uniform(0, 255), rng.uniform(20, 250)), -1)
    ink = (20, 20, 20) if rng.random() < 0.5 else (245, 245, 245)
    name = "".join(rng.choice(list(_LETTERS), int(rng.integers(3, 7))))
    scale = 0.9 * w / (30 * len(name))
    cv2.putText(image, name, (int(0.08 * w), int(rng.uniform(0.25, 0.45) * h)),
                cv2.FONT_HERSHEY_DUPLEX, scale, ink, max(1, int(2 * scale)), cv2.LINE_AA)
    for row in range(int(rng.integers(2, 5))):  # small print
        line = "".join(rng.choice(list(_LETTERS + "   "), 18))
        cv2.putText(image, line, (int(0.08 * w), int((0.6 + 0.07 * row) * h)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.35 * w / 180, ink, 1, cv2.LINE_AA)
    bx, by = int(0.62 * w), int(0.78 * h)  # barcode
    cv2.rectangle(image, (bx - 4, by - 4), (int(0.92 * w) + 4, int(0.95 * h) + 4),
                  (245, 245, 245), -1)
    for x in range(bx, int(0.92 * w), 3):
        if rng.random() < 0.5:
            cv2.line(image, (x, by), (x, int(0.95 * h)), (15, 15, 15), int(rng.integers(1, 3)))
    cv2.rectangle(image, (0, 0), (w - 1, h - 1), colour(hue, saturation, 90), 3)
    noise = rng.normal(0, 3, image.shape)
    image = np.clip(cv2.GaussianBlur(image, (0, 0), 0.7) + noise, 0, 255).astype(np.uint8)
    alpha = np.zeros((h, w), np.float32)
    alpha[1:-1, 1:-1] = 1.0
    return image, alpha


#: A plain object's template is photographed on a plain backdrop of this grey
#: level (a sheet of paper behind it), BGR.
_BACKDROP_BGR = (214.0, 218.0, 222.0)


def plain_object_picture(kind: str, aspect: float, seed: int, hue_of_skin: float,
                         skin_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A plain object, few keypoints on it: BGR and alpha, the area of the cup photograph.

    ``"mug"``: the cup's outline in one colour (white half of the time, else
    any hue, saturation 60-200), shaded as a cylinder lit from one side, on a
    plain backdrop; ``"block"``: a wooden block (grain, a knot or two) of
    width / height ``aspect``; ``"beige-box"``: a plain box near the
    subject's skin colour (hue within 8, saturation and value x0.7-1.2), a
    darker edge. What a person grabs from a desk that is not a printed package.
    """
    rng = np.random.default_rng([seed, 37])
    if kind == "mug":
        alpha = _cup_alpha((300, 260))
        h, w = alpha.shape
        if rng.random() < 0.5:
            base = np.full(3, rng.uniform(200.0, 245.0))
        else:
            hsv = np.array([[[rng.uniform(0, 180), rng.uniform(60, 200), rng.uniform(120, 230)]]],
                           np.uint8)
            base = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0].astype(np.float64)
        xx = np.arange(w, dtype=np.float64)[None, :]
        light = rng.uniform(0.3, 0.7)  # where across the body the light falls
        shade = 0.78 + 0.22 * np.cos(np.clip((xx / w - light) * 2.2, -np.pi / 2, np.pi / 2))
        body = base[None, None] * shade[..., None] * np.ones((h, 1, 1))
        inside = np.zeros((h, w), np.uint8)  # the rim's inside, in shadow
        cv2.ellipse(inside, (125, 100), (100, 74), 0, 0, 360, 1, -1)
        body[inside > 0] *= 0.8
        ground = np.array(_BACKDROP_BGR) * rng.uniform(0.9, 1.05)
        image = body * alpha[..., None] + ground[None, None] * (1 - alpha[..., None])
        if aspect != 1.0:
            size = (int(round(w * np.sqrt(aspect))), int(round(h / np.sqrt(aspect))))
            image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
            alpha = cv2.resize(alpha, size, interpolation=cv2.INTER_AREA)
    else:
        w, h = int(round(279 * np.sqrt(aspect))), int(round(279 / np.sqrt(aspect)))
        alpha = np.zeros((h, w), np.float32)
        alpha[1:-1, 1:-1] = 1.0
        if kind == "block":
            wood = np.array([[[rng.uniform(10, 20), rng.uniform(110, 170), rng.uniform(120, 200)]]],
                            np.uint8)
            base = cv2.cvtColor(wood, cv2.COLOR_HSV2BGR)[0, 0].astype(np.float64)
            return clutter_picture("wood", w, h, base, rng), alpha
        pixel = np.clip(np.asarray(skin_bgr, np.float64), 0, 255).astype(np.uint8).reshape(1, 1, 3)
        hue, sat, val = (float(v) for v in cv2.cvtColor(pixel, cv2.COLOR_BGR2HSV)[0, 0])
        hsv = np.array([[[(hue_of_skin + rng.uniform(-8, 8)) % 180,
                          np.clip(sat * rng.uniform(0.7, 1.2), 0, 255),
                          np.clip(val * rng.uniform(0.7, 1.2), 0, 255)]]], np.uint8)
        base = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0].astype(np.float64)
        yy = np.arange(h, dtype=np.float64)[:, None, None]
        image = base[None, None] * (1.04 - 0.08 * yy / h) * np.ones((1, w, 1))
        cv2.rectangle(image, (0, 0), (w - 1, h - 1), tuple(float(c) for c in 0.8 * base), 4)
    noise = rng.normal(0, 2, image.shape)
    return np.clip(cv2.GaussianBlur(image, (0, 0), 0.8) + noise, 0, 255).astype(np.uint8), alpha


def object_picture(kind: str, turn_deg: float, aspect: float, seed: int, skin_hued: bool,
                   assets: SceneAssets, palette: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The object as photographed (the SIFT template) and its alpha, full resolution.

    ``kind`` ``"cup"``: the cup photograph, its colours turned by ``turn_deg``
    round the grey axis (or glazed at skin hue, ``skin_hued``: the palette's),
    stretched to width / height ``aspect`` times its own at the same area;
    ``"box"``: :func:`box_picture`; one of :data:`PLAIN_OBJECTS`:
    :func:`plain_object_picture`.
    """
    skin = palette if palette is not None else assets.skin_palette
    hue = skin_hue(skin)
    if kind == "box":
        return box_picture(seed, aspect, skin_hued, hue)
    if kind in PLAIN_OBJECTS:
        return plain_object_picture(kind, aspect, seed, hue, np.median(skin, axis=0))
    alpha = assets.cup_alpha
    if skin_hued:
        bgr = assets.mug_bgr if palette is None else \
            _skin_glaze(_read_photo(CUP_PHOTO), alpha, hue)
    else:
        bgr = assets.cup_bgr if turn_deg == 0 else _turn_chroma(assets.cup_bgr, alpha, turn_deg)
    if aspect != 1.0:
        h, w = bgr.shape[:2]
        size = (int(round(w * np.sqrt(aspect))), int(round(h / np.sqrt(aspect))))
        bgr = cv2.resize(bgr, size, interpolation=cv2.INTER_AREA)
        alpha = cv2.resize(alpha, size, interpolation=cv2.INTER_AREA)
    return bgr, alpha


def _skin_glaze(bgr: np.ndarray, alpha: np.ndarray, skin_hue: float) -> np.ndarray:
    """Recolour the saturated red-brown glaze to the face's skin hue (``brown-mug``)."""
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    hue = hsv[..., 0].astype(np.int16)
    glaze = (alpha > 0.05) & ((hue <= _WARM_HUE_MAX) | (hue >= 170)) & (hsv[..., 1] > 150)
    hsv[..., 0][glaze] = np.uint8(round(skin_hue))
    hsv[..., 1][glaze] = (hsv[..., 1][glaze] * 0.6).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


@functools.lru_cache(maxsize=1)
def load_assets() -> SceneAssets:
    """The photographs of the scene, read from ``datasets/assets/``."""
    head = _read_photo(HEAD_PHOTO)
    palette = np.concatenate(
        [head[r0:r1, c0:c1].reshape(-1, 3) for r0, r1, c0, c1 in _SKIN_PATCHES]
    )
    crop = _read_photo(CUP_PHOTO)
    alpha = _cup_alpha(crop.shape[:2])
    (cx, cy), (ax, ay) = _HEAD_ELLIPSE
    return SceneAssets(
        head_bgr=head,
        head_alpha=_ellipse_alpha(head.shape[:2], (cx, cy), (ax, ay), 4),
        face_box=np.array(_FACE_IN_HEAD),
        cup_bgr=_rotate_chroma(crop, alpha),
        mug_bgr=_skin_glaze(crop, alpha, skin_hue(palette)),
        cup_alpha=alpha,
        skin_palette=palette,
    )


def _read_photo(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:  # an installation without its package data: a bug, not bad input
        raise FileNotFoundError(f"{path}: the simulator's photograph is missing")
    return image


def blend(canvas: np.ndarray, patch: np.ndarray, alpha: np.ndarray, x: int, y: int) -> None:
    """Alpha-blend ``patch`` onto ``canvas`` with its top-left at (x, y), clipped in place."""
    h, w = patch.shape[:2]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, canvas.shape[1]), min(y + h, canvas.shape[0])
    if x1 <= x0 or y1 <= y0:
        return
    sub = patch[y0 - y:y1 - y, x0 - x:x1 - x].astype(np.float32)
    a = alpha[y0 - y:y1 - y, x0 - x:x1 - x, None]
    region = canvas[y0:y1, x0:x1].astype(np.float32)
    canvas[y0:y1, x0:x1] = (a * sub + (1.0 - a) * region).astype(np.uint8)


def skin_texture(palette: np.ndarray, size: int, rng: np.random.Generator) -> np.ndarray:
    """A square skin texture whose pixels are drawn from the face's own skin pixels."""
    picks = palette[rng.integers(0, len(palette), (size, size))]
    return cv2.GaussianBlur(picks, (0, 0), 1.2)


def background(width: int, height: int, table_y: int, rng: np.random.Generator,
               assets: SceneAssets, head_scale: float, look: Look | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Wall, head, shoulders and a textured table top (coloured as ``look`` says).

    Returns
    -------
    image : ndarray, shape (height, width, 3), uint8
    face_box : ndarray, shape (4,)
        x, y, w, h of the face in the image (px).
    """
    look = look if look is not None else Look()
    image = np.empty((height, width, 3), np.uint8)
    level = look.wall_level
    wall = np.linspace(level, level * 125 / 150, table_y)[:, None, None] * np.array(look.wall_tint)
    image[:table_y] = wall.astype(np.uint8)
    # Table: a cool green-grey with coarse blotches and fine grain, so that a
    # scene without the cup still offers SIFT some distracting keypoints.
    coarse = cv2.resize(rng.normal(0, 14, (12, 16)), (width, height - table_y),
                        interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.normal(0, 10, (height - table_y, width)), (0, 0), 1.0)
    shade = (coarse + fine)[..., None]
    table = np.array(look.table_bgr, np.float64) + shade
    image[table_y:] = np.clip(table, 0, 255).astype(np.uint8)
    for _ in range(40):
        x, y = int(rng.integers(0, width)), int(rng.integers(table_y + 5, height))
        length = int(rng.integers(15, 60))
        tone = tuple(int(c) for c in np.array(look.table_bgr) - (25, 23, 21)
                     + rng.integers(-15, 15, 3))
        cv2.line(image, (x, y), (x + length, y + int(rng.integers(-3, 4))), tone, 1, cv2.LINE_AA)
    edge = tuple(int(c) for c in np.clip(np.array(look.table_bgr) - (45, 48, 36), 0, 255))
    cv2.line(image, (0, table_y), (width, table_y), edge, 2)
    # Shoulders of a navy shirt, then the head on top of them.
    shoulders = np.array([(width // 2 - 150, table_y), (width // 2 - 110, table_y - 55),
                          (width // 2 + 110, table_y - 55), (width // 2 + 150, table_y)])
    cv2.fillPoly(image, [shoulders.astype(np.int32)], look.shirt_bgr)
    head_bgr = tone_skin(assets.head_bgr, look.skin_lightness, look.skin_warmth)
    head = cv2.resize(head_bgr, None, fx=head_scale, fy=head_scale,
                      interpolation=cv2.INTER_AREA)
    alpha = cv2.resize(assets.head_alpha, (head.shape[1], head.shape[0]))
    hx, hy = width // 2 - head.shape[1] // 2, 2
    blend(image, head, alpha, hx, hy)
    face_box = assets.face_box * head_scale + np.array([hx, hy, 0.0, 0.0])
    return image, face_box


@dataclass(frozen=True)
class Look:
    """How the room and the subject look (the defaults: the ``fixed`` look).

    Attributes
    ----------
    wall_level : float
        Grey level of the wall's top (150); it darkens to 5/6 of it at the table.
    wall_tint : (b, g, r)
        Per-channel factors of the wall ((1.0, 0.95, 0.88): a warm white).
    table_bgr : (b, g, r)
        Mean colour of the table top ((105, 118, 96): a cool green-grey).
    shirt_bgr : (b, g, r)
        The shoulders' shirt ((90, 45, 30): navy).
    skin_lightness, skin_warmth : float
        The subject's skin (face and hands) against the photograph's: Lab
        lightness scaled by the first, yellow shifted by the second (1.0, 0.0).
    """

    wall_level: float = 150.0
    wall_tint: tuple[float, float, float] = (1.0, 0.95, 0.88)
    table_bgr: tuple[int, int, int] = (105, 118, 96)
    shirt_bgr: tuple[int, int, int] = (90, 45, 30)
    skin_lightness: float = 1.0
    skin_warmth: float = 0.0


@dataclass(frozen=True)
class HandPose:
    """Where a hand is drawn: palm centre (px), pointing angle (rad), finger
    opening 0-1, and the fingers' spread: the angle between neighbouring
    fingers (rad; 0: side by side, an open hand 0.15-0.3)."""

    x: float
    y: float
    angle: float
    opening: float
    spread: float = 0.0


def hand_mask(shape: tuple[int, int], pose: HandPose, size: float) -> np.ndarray:
    """Binary mask (uint8 0/255) of a palm ellipse, four fingers and a thumb.

    ``size`` is the palm's half length in pixels; every other part scales with it.
    """
    mask = np.zeros(shape, np.uint8)
    along = np.array([np.cos(pose.angle), np.sin(pose.angle)])
    across = np.array([-along[1], along[0]])
    centre = np.array([pose.x, pose.y])
    degrees = float(np.degrees(pose.angle))

    def ellipse(c: np.ndarray, half_len: float, half_wid: float, extra_deg: float = 0.0) -> None:
        cv2.ellipse(mask, (int(round(c[0])), int(round(c[1]))),
                    (max(int(half_len), 1), max(int(half_wid), 1)),
                    degrees + extra_deg, 0, 360, 255, -1)

    ellipse(centre, size, 0.82 * size)
    finger_len = size * (0.45 + 0.45 * pose.opening)
    for k, offset in enumerate((-0.54, -0.18, 0.18, 0.54)):
        length = finger_len * (0.85, 1.0, 0.95, 0.75)[k]
        base = centre + along * 0.8 * size + across * offset * size
        if pose.spread == 0.0:
            ellipse(base + along * length * 0.8, length, 0.17 * size)
            continue
        # fanned out from the knuckles, the outer fingers most
        turn = (k - 1.5) * pose.spread
        way = along * np.cos(turn) + across * np.sin(turn)
        ellipse(base + way * length * 0.8, length, 0.17 * size, float(np.degrees(turn)))
    thumb_base = centre - across * 0.75 * size
    if pose.spread == 0.0:
        ellipse(thumb_base + along * 0.3 * size - across * 0.3 * size, 0.55 * size, 0.2 * size,
                -40.0)
    else:
        # an open hand's thumb stands out further from the palm
        out = np.radians(-40.0) - 1.5 * pose.spread
        way = along * np.cos(out) + across * np.sin(out)
        ellipse(thumb_base + way * 0.45 * size, 0.6 * size, 0.2 * size, float(np.degrees(out)))
    return mask


def paint_skin(canvas: np.ndarray, mask: np.ndarray, texture: np.ndarray,
               shade_px: float) -> None:
    """Fill ``mask`` with skin texture, darker towards its rim (rounded shading), in place."""
    x0, y0, bw, bh = cv2.boundingRect(mask)
    if bw == 0 or bh == 0:
        return
    x1, y1 = x0 + bw, y0 + bh
    sub = mask[y0:y1, x0:x1]
    depth = cv2.distanceTransform(sub, cv2.DIST_L2, 3)
    shade = 1.0 - _RIM_SHADE + _RIM_SHADE * np.minimum(depth / shade_px, 1.0)
    h, w = sub.shape
    tile = np.tile(texture, (h // texture.shape[0] + 1, w // texture.shape[1] + 1, 1))[:h, :w]
    region = canvas[y0:y1, x0:x1]
    inside = sub > 0
    region[inside] = (tile[inside] * shade[inside, None]).astype(np.uint8)


def draw_arm(canvas: np.ndarray, wrist: np.ndarray, elbow: np.ndarray, width: int,
             sleeve_bgr: tuple[int, int, int], skin: np.ndarray | None,
             bare_fraction: float) -> None:
    """A forearm from ``elbow`` to ``wrist``, sleeved, or bare skin near the wrist.

    ``skin`` is a texture; when given, the ``bare_fraction`` of the forearm
    nearest the wrist is skin and the rest sleeve.
    """
    w_pt = (int(round(wrist[0])), int(round(wrist[1])))
    e_pt = (int(round(elbow[0])), int(round(elbow[1])))
    dark = tuple(int(c * 0.7) for c in sleeve_bgr)
    cv2.line(canvas, e_pt, w_pt, dark, width, cv2.LINE_AA)
    cv2.line(canvas, e_pt, w_pt, sleeve_bgr, int(width * 0.6), cv2.LINE_AA)
    if skin is None or bare_fraction <= 0:
        return
    cuff = wrist + (elbow - wrist) * bare_fraction
    mask = np.zeros(canvas.shape[:2], np.uint8)
    cv2.line(mask, w_pt, (int(round(cuff[0])), int(round(cuff[1]))), 255, int(width * 0.85))
    paint_skin(canvas, mask, skin, width * 0.3)


def draw_hand(canvas: np.ndarray, pose: HandPose, elbow: np.ndarray, size: float,
              arm_width: int, sleeve_bgr: tuple[int, int, int], texture: np.ndarray) -> None:
    """The subject's other hand on its sleeved forearm from ``elbow``, in place
    (its wrist a palm's half length behind the palm centre)."""
    along = np.array([np.cos(pose.angle), np.sin(pose.angle)])
    wrist = np.array([pose.x, pose.y]) - along * size
    draw_arm(canvas, wrist, elbow, arm_width, sleeve_bgr, None, 0.0)
    paint_skin(canvas, hand_mask(canvas.shape[:2], pose, size), texture, size * 0.4)


@dataclass(frozen=True)
class Props:
    """What of the scene stands still, and where (px, BGR).

    Attributes
    ----------
    width, height, table_y : int
    head_scale : float
    hand_size_px : float
    arm_width_px : int
    sleeve_bgr : tuple of int
    distractors : tuple of str
        Which of ``second-hand`` and ``skin-box`` to draw (others are ignored here).
    second_hand_place : str
        ``beside`` the acting hand's rest, ``between`` it and the cup, ``far``
        on the other side of the table.
    rest_xy, cup_xy : (x, y)
        Where the acting hand rests and the cup stands at the start.
    clutter : tuple of str
        Where static skin-hued things stand (:data:`CLUTTER_PLACES`;
        :func:`paint_clutter`), drawn from ``clutter_seed``.
    cup_half_px : (half width, half height)
        Of the object in the frame, px (the clutter keeps off it).
    """

    width: int
    height: int
    table_y: int
    head_scale: float
    hand_size_px: float
    arm_width_px: int
    sleeve_bgr: tuple[int, int, int]
    distractors: tuple[str, ...]
    second_hand_place: str
    rest_xy: tuple[float, float]
    cup_xy: tuple[float, float]
    clutter: tuple[str, ...] = ()
    clutter_seed: int = 0
    cup_half_px: tuple[float, float] = (65.0, 75.0)


def _second_hand_xy(props: Props, rng: np.random.Generator) -> np.ndarray:
    """Where the resting hand lies, kept at least two palms from the acting hand's rest."""
    w, h = props.width, props.height
    rest, cup = np.asarray(props.rest_xy), np.asarray(props.cup_xy)
    if props.second_hand_place == "between":
        # on the way, but below the cup so that its palm does not cover it
        place = rest + rng.uniform(0.4, 0.6) * (cup - rest) + (0.0, 0.12 * h)
    elif props.second_hand_place == "far":
        place = np.array([rng.uniform(0.82, 0.9) * w, rng.uniform(0.8, 0.88) * h])
    else:
        side = -1.0 if rest[0] > 0.3 * w else 1.0
        place = rest + np.array([side * rng.uniform(3.2, 4.5) * props.hand_size_px,
                                 rng.uniform(-0.3, 0.3) * props.hand_size_px])
    margin = 1.5 * props.hand_size_px
    return np.clip(place, [margin, props.table_y + margin], [w - margin, h - margin])


def static_layer(props: Props, rng: np.random.Generator,
                 assets: SceneAssets, texture: np.ndarray,
                 look: Look | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Everything that does not move: wall, face, table, and the distractors."""
    image, face_box = background(props.width, props.height, props.table_y, rng,
                                 assets, props.head_scale, look)
    h, w, size = props.height, props.width, props.hand_size_px
    if props.clutter:
        paint_clutter(image, props, texture, face_box)
    if "second-hand" in props.distractors:
        x, y = _second_hand_xy(props, rng)
        pose = HandPose(x=float(x), y=float(y), angle=-np.pi / 2 + rng.uniform(-0.5, 0.5),
                        opening=float(rng.uniform(0.5, 1.0)))
        along = np.array([np.cos(pose.angle), np.sin(pose.angle)])
        elbow = np.array([pose.x, pose.y]) - along * size - along * 1.2 * h
        draw_hand(image, pose, elbow, size, props.arm_width_px, props.sleeve_bgr, texture)
    if "skin-box" in props.distractors:
        mask = np.zeros((h, w), np.uint8)
        bw, bh = int(rng.uniform(0.09, 0.13) * w), int(rng.uniform(0.07, 0.1) * h)
        rest = np.asarray(props.rest_xy)
        side = 1.0 if rest[0] < 0.5 * w else -1.0
        if rest[0] < 0.25 * w:
            # the hand rests at the left edge: the box stands above it
            x0, y0 = rest[0] - bw / 2, rest[1] - 2.2 * size - bh
        else:
            x0 = rest[0] + side * rng.uniform(2.6, 3.4) * size - (bw if side < 0 else 0)
            y0 = rest[1] - rng.uniform(0.6, 1.8) * size - bh / 2
        x0 = float(np.clip(x0, 2, w - bw - 2))
        y0 = float(np.clip(y0, props.table_y + 5, h - bh - 2))
        cv2.rectangle(mask, (int(x0), int(y0)), (int(x0) + bw, int(y0) + bh), 255, -1)
        paint_skin(image, mask, texture, 10.0)
    return image, face_box


#: Where static skin-hued clutter stands (``clutter`` variant): a poster or a
#: wooden panel on the wall beside the head; a wooden door or wall at the
#: frame's left or right edge, down into the table; a cardboard box or a board
#: beside the hand's start; one beside or behind the object; a board under the
#: hand's start (it rests on it).
CLUTTER_PLACES = ("wall", "door", "start", "object", "under")
#: What may stand at each place.
_CLUTTER_KINDS = {"wall": ("poster", "wood"), "door": ("wood",), "start": ("cardboard", "wood"),
                  "object": ("cardboard", "wood", "poster"), "under": ("wood", "cardboard")}


def clutter_picture(kind: str, w: int, h: int, base_bgr: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
    """A skin-hued static thing of ``w`` x ``h`` px: wood grain (a door, a
    board), cardboard (corrugation, tape, print) or a warm poster, BGR."""
    base = np.asarray(base_bgr, np.float64)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    if kind == "wood":
        # grain along the longer side, warped by a slow noise, knots darker
        along, across = (yy, xx) if h > w else (xx, yy)
        warp = cv2.resize(rng.normal(0, 6.0, (6, 6)), (w, h), interpolation=cv2.INTER_CUBIC)
        period = rng.uniform(5.0, 14.0)
        grain = 0.5 + 0.5 * np.sin(2 * np.pi * (across + warp + 0.02 * along) / period)
        shade = 1.0 - rng.uniform(0.08, 0.25) * grain ** 3
        for _ in range(int(rng.integers(0, 3))):
            cx, cy = rng.uniform(0, w), rng.uniform(0, h)
            r = rng.uniform(3, 9)
            shade *= 1.0 - 0.25 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * r * r))
        image = base[None, None] * shade[..., None]
    elif kind == "cardboard":
        spacing = rng.uniform(4.0, 7.0)
        ribs = 1.0 - 0.04 * (0.5 + 0.5 * np.sin(2 * np.pi * yy / spacing))
        image = base[None, None] * ribs[..., None]
        tape = int(rng.uniform(0.15, 0.3) * w)
        x0 = int(rng.uniform(0.2, 0.6) * w)
        image[:, x0 : x0 + tape] = np.clip(base * (1.1, 1.12, 1.05), 0, 255)
        for row in range(int(rng.integers(1, 3))):
            word = str(rng.choice(["FRAGILE", "THIS SIDE UP", "HANDLE", "No 4", "KEEP DRY"]))
            cv2.putText(image, word, (int(0.08 * w), int((0.3 + 0.3 * row) * h)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.3 + 0.003 * w, (40, 40, 50), 1, cv2.LINE_AA)
    else:
        # a warm print: two warm colours graded across it, shapes, a pale border
        other = np.clip(base * rng.uniform(0.7, 1.2, 3), 0, 255)
        u = (xx / max(w - 1, 1) * rng.uniform(0.3, 1.0) + yy / max(h - 1, 1) * 0.5)[..., None]
        image = base[None, None] * (1 - u / 1.5) + other[None, None] * (u / 1.5)
        for _ in range(int(rng.integers(2, 6))):
            centre = (int(rng.uniform(0.1, 0.9) * w), int(rng.uniform(0.1, 0.9) * h))
            tone = tuple(float(c) for c in np.clip(base * rng.uniform(0.5, 1.2, 3), 0, 255))
            cv2.circle(image, centre, int(rng.uniform(0.05, 0.25) * min(w, h)), tone, -1)
        cv2.rectangle(image, (0, 0), (w - 1, h - 1), (225, 230, 235), max(2, w // 30))
    noise = rng.normal(0, 3, image.shape)
    return np.clip(cv2.GaussianBlur(image, (0, 0), 0.8) + noise, 0, 255).astype(np.uint8)


def _clutter_colour(skin_bgr: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A colour near the subject's skin (hue within 10 degrees, saturation
    x0.6-1.3, value x0.6-1.15): wood, cardboard and warm prints as a camera
    shows them beside a hand."""
    pixel = np.clip(np.asarray(skin_bgr, np.float64), 0, 255).astype(np.uint8).reshape(1, 1, 3)
    hsv = cv2.cvtColor(pixel, cv2.COLOR_BGR2HSV)
    hue, sat, val = (float(v) for v in hsv[0, 0])
    hsv = np.array([[[(hue + rng.uniform(-5, 5)) % 180,
                      np.clip(sat * rng.uniform(0.6, 1.3), 0, 255),
                      np.clip(val * rng.uniform(0.6, 1.15), 0, 255)]]], np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0].astype(np.float64)


def paint_clutter(image: np.ndarray, props: Props, texture: np.ndarray,
                  face_box: np.ndarray) -> None:
    """Static skin-hued things at ``props.clutter``'s places, in place.

    Their sizes and where exactly they stand are drawn from
    ``props.clutter_seed``; they keep off the face and the object's start box
    (the object is drawn over them per frame).
    """
    rng = np.random.default_rng([props.clutter_seed, 41])
    h, w, size, top = props.height, props.width, props.hand_size_px, props.table_y
    rest, cup = np.asarray(props.rest_xy), np.asarray(props.cup_xy)
    half = np.asarray(props.cup_half_px)
    skin = np.median(texture.reshape(-1, 3), axis=0)
    fx, fy, fw, fh = (float(v) for v in face_box)
    for place in props.clutter:
        kind = str(rng.choice(_CLUTTER_KINDS[place]))
        if place == "wall":
            pw, ph = int(rng.uniform(70, 150)), int(rng.uniform(50, top - 15))
            left = bool(rng.random() < 0.5)
            lo, hi = (5.0, fx - fw * 0.4 - pw) if left else (fx + fw * 1.4, w - 5.0 - pw)
            x0, y0 = rng.uniform(lo, max(hi, lo + 1)), rng.uniform(5, max(top - ph - 5, 6))
        elif place == "door":
            pw = int(rng.uniform(50, 120))
            ph = int(top + rng.uniform(0.0, 0.6) * (h - top))
            x0, y0 = (0.0 if rng.random() < 0.5 else float(w - pw)), 0.0
        elif place == "under":
            pw, ph = int(rng.uniform(3.0, 5.0) * size), int(rng.uniform(2.5, 4.0) * size)
            x0 = rest[0] - rng.uniform(0.3, 0.7) * pw
            y0 = rest[1] - rng.uniform(0.3, 0.7) * ph
        else:
            pw, ph = int(rng.uniform(1.5, 3.2) * size), int(rng.uniform(1.2, 2.5) * size)
            if place == "start":
                side = rng.choice([-1.0, 1.0])
                x0 = rest[0] + side * rng.uniform(1.8, 3.0) * size - (pw if side < 0 else 0)
                y0 = rest[1] - rng.uniform(0.2, 1.5) * size - ph / 2
            else:
                where = str(rng.choice(["left", "right", "behind"]))
                gap = rng.uniform(0.2, 1.0) * size
                if where == "behind":
                    x0 = cup[0] - pw / 2 + rng.uniform(-0.5, 0.5) * half[0]
                    y0 = cup[1] - half[1] - ph + rng.uniform(0.2, 0.6) * ph
                else:
                    x0 = cup[0] - half[0] - gap - pw if where == "left" else cup[0] + half[0] + gap
                    y0 = cup[1] - ph / 2 + rng.uniform(-0.5, 0.5) * half[1]
                y0 = max(y0, top + 2.0)
        x0 = float(np.clip(x0, 0, max(w - pw, 0)))
        y0 = float(np.clip(y0, 0, max(h - ph, 0)))
        picture = clutter_picture(kind, pw, ph, _clutter_colour(skin, rng), rng)
        x, y = int(x0), int(y0)
        mask = np.ones((ph, pw), np.float32)
        # never over the face: the skin model is learned there
        ox0, oy0 = max(int(fx - x), 0), max(int(fy - y), 0)
        ox1, oy1 = min(int(fx + fw - x), pw), min(int(fy + fh - y), ph)
        if ox1 > ox0 and oy1 > oy0:
            mask[oy0:oy1, ox0:ox1] = 0.0
        blend(image, picture, mask, x, y)
