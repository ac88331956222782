"""Following the object between SIFT detections (tracking._object_watch)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from tracking._object_watch import ObjectWatch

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
