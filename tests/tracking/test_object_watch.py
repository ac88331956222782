"""Following the object between SIFT detections (tracking._object_watch)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from tracking._object_watch import HOLD_FRAMES, SAME_COLOUR_LEVELS, SEARCH_EVERY, ObjectWatch

SIZE = (640, 480)
CORNERS = np.array([[301.0, 203.0], [421.0, 203.0], [421.0, 313.0], [301.0, 313.0]])


@dataclass(frozen=True)
class _Found:
    corners: np.ndarray
    inliers: int = 30


class _FixedLocator:
    def locate(self, frame: np.ndarray, roi=None) -> _Found:
        return _Found(CORNERS)


def _scene(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    frame = np.full((SIZE[1], SIZE[0], 3), 90, np.uint8)
    patch = rng.integers(0, 255, (6, 6, 3)).astype(np.uint8)
    frame[203:313, 301:421] = cv2.resize(patch, (120, 110), interpolation=cv2.INTER_LINEAR)
    return frame


def _watch(frame: np.ndarray) -> ObjectWatch:
    watch = ObjectWatch(_FixedLocator(), SIZE)
    watch.step(0, frame, hand_near=False)
    assert watch.corners is not None
    return watch


@pytest.mark.parametrize("step", [2, 3])
def test_object_pixels_are_zeroed_on_a_reduced_map(step: int) -> None:
    frame = _scene(1)
    watch = _watch(frame)
    seen = frame.copy()
    seen[240:280, 330:370] = (40, 120, 220)  # a hand in front of the object stays
    full = np.full(SIZE[::-1], 200, np.uint8)
    watch.zero_object_pixels(seen, full)
    small = np.full((SIZE[1] // step, SIZE[0] // step), 200, np.uint8)
    watch.zero_object_pixels(seen, small, step)
    # each map pixel stands for the frame pixel at step times its index
    assert np.array_equal(small, full[::step, ::step][: small.shape[0], : small.shape[1]])
    assert small.min() == 0 and small[260 // step, 350 // step] == 200


def test_score_is_opencv_normalised_correlation() -> None:
    frame = _scene(2)
    watch = _watch(frame)
    template = watch._template
    assert template is not None
    rng = np.random.default_rng(3)
    for _ in range(5):
        window = rng.integers(0, 255, template.shape).astype(np.uint8)
        expected = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)[0, 0]
        assert watch._score(window) == pytest.approx(float(expected), abs=1e-4)
    assert watch._score(np.full(template.shape, 7, np.uint8)) == 0.0


def test_a_moved_object_is_followed() -> None:
    frame = _scene(4)
    watch = _watch(frame)
    moved = np.roll(frame, (5, -7), axis=(0, 1))
    watch.step(1, moved, hand_near=True)
    assert watch.center is not None
    assert np.allclose(watch.center, CORNERS.mean(axis=0) + (-7, 5), atol=1.0)


def test_the_detected_centre_is_followed_not_the_corners_mean() -> None:
    # under perspective the template's projected centre is not the corners' mean
    centre = CORNERS.mean(axis=0) + (3.0, -2.0)

    class _Perspective:
        def locate(self, frame: np.ndarray, roi=None):
            return type("Found", (), {"corners": CORNERS, "inliers": 30, "center": centre})()

    frame = _scene(5)
    watch = ObjectWatch(_Perspective(), SIZE)
    watch.step(0, frame, hand_near=False)
    assert watch.center is not None and np.allclose(watch.center, centre)
    watch.step(1, np.roll(frame, (4, 6), axis=(0, 1)), hand_near=True)
    assert watch.center is not None and np.allclose(watch.center, centre + (6, 4), atol=1.0)


HAND_BGR = (60, 110, 200)


def _with_hand(frame: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    x, y, w, h = box
    seen = frame.copy()
    seen[y : y + h, x : x + w] = HAND_BGR
    return seen


def test_a_detection_while_the_hand_holds_the_object_keeps_the_hand_out_of_the_look() -> None:
    # the hand covers the object for longer than it is held, so it is found
    # again while the hand is on it: that detection's colours show the hand,
    # and a look taken from them would zero the hand wherever it comes back
    frame = _scene(6)
    watch = _watch(frame)
    hand = (296, 216, 140, 110)
    held = _with_hand(frame, hand)
    for index in range(1, HOLD_FRAMES + 3 + SEARCH_EVERY):
        watch.step(index, held, hand_near=True)
    assert watch.detected_at > 0  # found again with the hand on it
    prob = np.full(SIZE[::-1], 200, np.uint8)
    watch.zero_object_pixels(held, prob)
    assert prob[253, 356] == 200  # the hand stays in the skin map
    assert prob[207, 340] == 0  # the object's own pixels are zeroed
    # with no look yet, the pixels under the hand window are left out of it
    fresh = ObjectWatch(_FixedLocator(), SIZE)
    fresh.step(0, held, hand_near=True, hand=hand)
    prob = np.full(SIZE[::-1], 200, np.uint8)
    fresh.zero_object_pixels(held, prob)
    assert prob[253, 356] == 200 and prob[207, 340] == 0


def test_skin_that_goes_on_past_the_outline_is_not_the_objects_own() -> None:
    # a skin-hued part of the object (inside its outline) is zeroed where it
    # still looks the same; skin that continues beyond the outline (a hand
    # resting half inside a wrong outline, an arm) is not
    frame = _scene(7)
    frame[230:260, 320:360] = HAND_BGR  # inside the outline: the object's own
    frame[280:400, 380:430] = HAND_BGR  # crosses the outline's lower right edge

    def skin(patch: np.ndarray) -> np.ndarray:
        return np.all(patch == HAND_BGR, axis=2)

    watch = ObjectWatch(_FixedLocator(), SIZE, skin=skin)
    watch.step(0, frame, hand_near=False)
    prob = np.full(SIZE[::-1], 200, np.uint8)
    watch.zero_object_pixels(frame, prob)
    assert prob[245, 340] == 0
    assert prob[300, 400] == 200


def test_only_the_own_skin_of_an_object_that_is_not_skin_coloured_is_zeroed() -> None:
    # the table seen in the object's box is near the hand's colour (within
    # SAME_COLOUR_LEVELS) but not skin: fingers over it are not the object
    frame = _scene(8)
    table = (90, 130, 170)
    frame[203:223, 301:421] = table  # a strip of beige table inside the box
    frame[260:290, 330:370] = HAND_BGR  # a skin-hued part of the object (coffee)

    def skin(patch: np.ndarray) -> np.ndarray:
        return np.all(patch == HAND_BGR, axis=2)

    watch = _watch(frame)
    watch.keep_own_skin(skin, frame)
    seen = frame.copy()
    seen[205:220, 320:360] = HAND_BGR  # fingers over the table strip
    assert np.abs(np.subtract(HAND_BGR, table)).max() <= SAME_COLOUR_LEVELS
    prob = np.full(SIZE[::-1], 200, np.uint8)
    watch.zero_object_pixels(seen, prob)
    assert prob[212, 340] == 200  # the fingers stay
    assert prob[275, 350] == 0  # the coffee is zeroed


def _plain_box_scene(rng: np.random.Generator, box: bool = True,
                     shift: tuple[int, int] = (0, 0)) -> np.ndarray:
    """A grey table with strokes and, at (300, 220) + ``shift``, a plain orange box 90 x 70."""
    frame = np.clip(rng.normal(118, 3, (SIZE[1], SIZE[0], 3)), 0, 255).astype(np.uint8)
    lines = np.random.default_rng(0)
    for _ in range(60):
        x, y = int(lines.integers(0, SIZE[0])), int(lines.integers(0, SIZE[1]))
        end = (x + int(lines.integers(-30, 30)), y + int(lines.integers(-30, 30)))
        cv2.line(frame, (x, y), end, (80, 90, 85), 2)
    if box:
        x, y = 300 + shift[0], 220 + shift[1]
        cv2.rectangle(frame, (x, y), (x + 89, y + 69), (40, 120, 200), -1)
        cv2.rectangle(frame, (x, y), (x + 89, y + 69), (30, 95, 160), 2)
    return cv2.GaussianBlur(frame, (0, 0), 0.8)


def test_a_plain_object_is_found_followed_kept_while_covered_and_dropped_when_gone() -> None:
    # issue 8: a template with too few SIFT keypoints located nothing
    from perception.sift import ObjectLocator

    template = np.full((124, 160, 3), (40, 120, 200), np.uint8)
    cv2.rectangle(template, (0, 0), (159, 123), (30, 95, 160), 3)
    locator = ObjectLocator(template)
    assert not locator.by_sift
    rng = np.random.default_rng(1)
    watch = ObjectWatch(locator, SIZE)
    watch.step(0, _plain_box_scene(rng), hand_near=False)
    assert watch.center is not None and watch.found_ever
    assert np.hypot(*(watch.center - (345.0, 255.0))) < 4.0, watch.center
    start = watch.center.copy()
    # moved by the hand: followed by its edges, though nothing inside it has texture
    watch.step(1, _plain_box_scene(rng, shift=(6, -4)), hand_near=True)
    assert np.allclose(watch.center, start + (6, -4), atol=1.5), watch.center - start
    moved = watch.center.copy()
    # covered by the hand: the last good outline is kept
    for index in range(2, 30):
        covered = _plain_box_scene(rng, shift=(6, -4))
        cv2.ellipse(covered, (350, 250), (55, 42), 0, 0, 360, (120, 150, 210), -1)
        watch.step(index, covered, hand_near=True)
        assert watch.center is not None and np.allclose(watch.center, moved, atol=1.5)
    # gone (the table where it stood still matches the grown box's edges in
    # part): not reported once it has not been seen for HOLD_FRAMES
    for index in range(30, 30 + HOLD_FRAMES + 2):
        watch.step(index, _plain_box_scene(rng, box=False), hand_near=False)
    assert watch.corners is None


def test_an_object_found_by_its_outline_at_the_face_is_not_taken() -> None:
    @dataclass(frozen=True)
    class _Outlined:
        corners: np.ndarray
        inliers: int = 0
        by_outline: bool = True

    class _AtFace:
        def __init__(self, by_outline: bool) -> None:
            self.by_outline = by_outline

        def locate(self, frame: np.ndarray, roi=None) -> _Outlined:
            box = np.array([[290.0, 40.0], [350.0, 40.0], [350.0, 100.0], [290.0, 100.0]])
            return _Outlined(box, by_outline=self.by_outline)

    frame = _scene(5)
    face = (300, 60, 60, 70)
    watch = ObjectWatch(_AtFace(True), SIZE, face=face)  # hair or skin of its colour
    watch.step(0, frame, hand_near=False)
    assert watch.corners is None
    sift = ObjectWatch(_AtFace(False), SIZE, face=face)  # SIFT's detections as before
    sift.step(0, frame, hand_near=False)
    assert sift.corners is not None
