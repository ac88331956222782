"""A plain object located by its colour and outline (perception.outline, via ObjectLocator)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from datasets._video_scene import load_assets, plain_object_picture, skin_hue
from perception.outline import OutlineLocator, object_mask
from perception.sift import MIN_TEMPLATE_FEATURES, ObjectLocator


def _template(kind: str, seed: int) -> np.ndarray:
    skin = load_assets().skin_palette
    bgr, _ = plain_object_picture(kind, 1.2 if kind != "mug" else 1.0, seed, skin_hue(skin),
                                  np.median(skin, axis=0))
    return bgr


def _table(rng: np.random.Generator) -> np.ndarray:
    """A grey-green table with blotches and strokes, and a pale wall above it."""
    h, w = 480, 640
    coarse = cv2.resize(rng.normal(0, 18, (8, 10, 3)), (w, h), interpolation=cv2.INTER_CUBIC)
    frame = np.clip(np.array([105, 118, 96]) + coarse + rng.normal(0, 4, (h, w, 3)), 0, 255)
    frame[:150] = (175, 180, 185)
    for _ in range(40):
        x, y = int(rng.integers(0, w)), int(rng.integers(150, h))
        cv2.line(frame, (x, y), (x + int(rng.integers(-40, 40)), y + int(rng.integers(-20, 20))),
                 (70, 80, 70), 2)
    return frame.astype(np.uint8)


def _paste(frame: np.ndarray, template: np.ndarray, side: float, at: tuple[int, int]
           ) -> np.ndarray:
    """The template's object (its backdrop left out), its longer side ``side``
    px, its top left at ``at``; softened and JPEG-compressed as a webcam does."""
    h, w = template.shape[:2]
    f = side / max(h, w)
    small = cv2.resize(template, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
    mask = cv2.resize(object_mask(template).astype(np.uint8), (small.shape[1], small.shape[0]),
                      interpolation=cv2.INTER_NEAREST) > 0
    x, y = at
    region = frame[y : y + small.shape[0], x : x + small.shape[1]]
    region[mask] = small[mask]
    soft = cv2.GaussianBlur(frame, (0, 0), 1.0)
    _, jpeg = cv2.imencode(".jpg", soft, [cv2.IMWRITE_JPEG_QUALITY, 50])
    return cv2.imdecode(jpeg, cv2.IMREAD_COLOR)


@pytest.mark.parametrize(("kind", "seed"), [("mug", 3), ("block", 0), ("beige-box", 5)])
def test_a_plain_object_with_few_keypoints_is_found_by_its_colour_and_outline(kind, seed):
    # issue 8: a template with fewer than 20 SIFT keypoints made `track` exit 1
    template = _template(kind, seed)
    locator = ObjectLocator(template)
    assert locator.keypoints < MIN_TEMPLATE_FEATURES and not locator.by_sift
    rng = np.random.default_rng(seed)
    h, w = template.shape[:2]
    for side, at in ((90.0, (380, 260)), (150.0, (150, 230))):
        frame = _paste(_table(rng), template, side, at)
        found = locator.locate(frame)
        f = side / max(h, w)
        centre = np.array(at) + (w * f / 2, h * f / 2)
        assert found is not None and found.by_outline, (kind, side)
        assert np.hypot(*(found.center - centre)) < 0.06 * side, (kind, side, found.center, centre)


@pytest.mark.parametrize(("kind", "seed"), [("mug", 3), ("block", 0), ("beige-box", 5)])
def test_no_plain_object_is_reported_where_there_is_none_or_it_is_covered(kind, seed):
    template = _template(kind, seed)
    locator = OutlineLocator(template)
    rng = np.random.default_rng(100 + seed)
    for _ in range(4):
        assert locator.locate(_paste(_table(rng), template, 1.0, (0, 0))) is None
    # the object under a sleeve-blue cloth: not seen, so not reported
    frame = _table(rng)
    h, w = template.shape[:2]
    covered = _paste(frame, template, 120.0, (300, 250))
    cv2.rectangle(covered, (290, 240), (300 + int(120 * w / max(h, w)) + 10,
                                        250 + int(120 * h / max(h, w)) + 10), (130, 70, 40), -1)
    assert locator.locate(covered) is None


def test_a_region_of_the_objects_colour_that_goes_on_past_its_outline_is_not_it():
    # a skin-hued box's template against a bare arm of its colour across the table
    template = _template("beige-box", 5)
    colour = np.median(template.reshape(-1, 3), axis=0)
    frame = _table(np.random.default_rng(9))
    cv2.line(frame, (100, 470), (420, 260), tuple(float(c) for c in colour), 60)
    cv2.circle(frame, (430, 255), 38, tuple(float(c) for c in colour), -1)
    assert OutlineLocator(template).locate(frame) is None


def test_the_backdrop_of_a_photographed_object_is_not_its_colour():
    mug = _template("mug", 3)
    mask = object_mask(mug)
    assert 0.3 < mask.mean() < 0.9  # the mug, not the paper behind it
    assert object_mask(_template("block", 0)).all()  # a close crop: all object
