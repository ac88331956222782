"""The reported palm on photographed hands (tests/data/real_hands: MediaPipe landmarks)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.constraints import HandLimits
from tracking.palm import PalmFollower, fingerless_center

DATA = Path(__file__).resolve().parent.parent / "data" / "real_hands"
THRESHOLD = 64
#: Hand length on the tracker's half-resolution work map (a 90 px hand at 640 x 480).
LENGTH = 45.0


def real_hand(name: str, length: float = LENGTH) -> tuple[np.ndarray, np.ndarray]:
    """A real hand's silhouette as a skin map (0 / 200) ``length`` px long
    (2.2 x wrist to middle knuckle), framed by a margin, and its palm centre
    (midpoint of the wrist and the mean of the finger bases), px."""
    marks = np.array(json.loads((DATA / "landmarks.json").read_text())[name], float)
    mask = cv2.imread(str(DATA / f"{name}.mask.png"), cv2.IMREAD_GRAYSCALE)
    scale = length / (2.2 * float(np.linalg.norm(marks[9] - marks[0])))
    small = cv2.resize(mask, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    prob = np.zeros((small.shape[0] + 40, small.shape[1] + 40), np.uint8)
    prob[20:-20, 20:-20] = (small > 127).astype(np.uint8) * 200
    palm = 0.5 * (marks[0] + marks[[5, 9, 13, 17]].mean(axis=0)) * scale + 20
    return prob, palm


def window_of(prob: np.ndarray) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """The skin's bounding box and centroid (what CAMShift settles on)."""
    ys, xs = np.nonzero(prob)
    box = (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1),
           int(ys.max() - ys.min() + 1))
    return box, np.array([xs.mean(), ys.mean()])


def limits_for(length: float) -> HandLimits:
    """The priors' hand sizes for a face at the hand's scale (1/1.3 of its length)."""
    face = length / 1.3
    return HandLimits(mean_size=np.array([1.4, 1.4]) * face, max_size=np.array([2.6, 2.6]) * face,
                      min_size=np.array([0.35, 0.35]) * face)


@pytest.mark.parametrize("name", ["hands0", "hands1"])
def test_a_real_spread_hand_is_reported_at_its_palm(name):
    # the backs of two spread hands: their palms' half widths are 0.25-0.26
    # of the priors' mean hand, at the solid-palm gate's lower end, so the
    # window's centre, among the fingers, was reported (0.19-0.21 hand
    # lengths off)
    prob, palm = real_hand(name)
    box, centroid = window_of(prob)
    assert np.hypot(*(centroid - palm)) >= 0.15 * LENGTH
    follower = PalmFollower(limits_for(LENGTH), THRESHOLD)
    for _ in range(4):
        reported = follower.update(prob, box, centroid)
    assert np.hypot(*(reported - palm)) <= 0.1 * LENGTH


def test_a_palm_with_its_forearm_is_not_taken_for_a_palm():
    # what the opening leaves is a palm and a forearm of its width: elongated,
    # so the window's centre is kept (fingers and a forearm pull it opposite ways)
    prob = np.zeros((120, 200), np.uint8)
    cv2.circle(prob, (60, 60), 14, 200, -1)  # the palm
    prob[50:70, 60:180] = 200  # a bare forearm, 20 px wide
    assert fingerless_center(prob, (40, 40, 150, 40), THRESHOLD) is None


def test_fingers_are_opened_away_from_a_drawn_spread_hand():
    prob = np.zeros((160, 160), np.uint8)
    cv2.circle(prob, (80, 100), 16, 200, -1)  # the palm
    for angle in np.linspace(-2.4, -0.7, 5):  # five spread fingers, 4 px wide
        tip = (int(80 + 40 * np.cos(angle)), int(100 + 40 * np.sin(angle)))
        cv2.line(prob, (80, 100), tip, 200, 4)
    box, centroid = window_of(prob)
    rest = fingerless_center(prob, box, THRESHOLD)
    assert rest is not None
    assert np.hypot(*(rest - (80, 100))) <= 1.5
    assert np.hypot(*(centroid - (80, 100))) >= 5.0
