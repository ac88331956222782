"""The reported hand centre is the palm's, on the simulator's own hands."""

from __future__ import annotations

import numpy as np
import pytest

from datasets._video_scene import HandPose, hand_mask
from perception.constraints import HandLimits
from tracking.palm import PalmFollower, palm_peak

#: The simulator's palm half length at 640 x 480 (36 px), on the tracker's
#: half-resolution work map.
SIZE = 18.0
LIMITS = HandLimits(mean_size=np.array([46.0, 60.0]), max_size=np.array([66.0, 84.0]),
                    min_size=np.array([20.0, 26.0]))
THRESHOLD = 64


def hand_map(pose: HandPose, shape: tuple[int, int] = (240, 320)) -> np.ndarray:
    """The skin map of a drawn hand on its sleeved wrist (0 / 200)."""
    return (hand_mask(shape, pose, SIZE) > 0).astype(np.uint8) * 200


def window_of(prob: np.ndarray) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """The skin's bounding box and centroid (what CAMShift settles on)."""
    ys, xs = np.nonzero(prob)
    box = (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1),
           int(ys.max() - ys.min() + 1))
    return box, np.array([xs.mean(), ys.mean()])


@pytest.mark.parametrize(("name", "pose"), [
    ("stretched fingers", HandPose(160, 120, -np.pi / 2, 1.0, 0.0)),
    ("open hand, fingers spread", HandPose(160, 120, -np.pi / 2 + 0.3, 1.0, 0.3)),
    ("side grasp, turned", HandPose(160, 120, -np.pi / 2 + 0.9, 0.5, 0.0)),
    ("top grasp", HandPose(160, 120, -np.pi / 2, 0.5, 0.0)),
    ("fist", HandPose(160, 120, 0.2, 0.0, 0.0)),
])
def test_the_palm_is_the_peak_of_the_distance_transform(name, pose):
    prob = hand_map(pose)
    box, centroid = window_of(prob)
    palm = palm_peak(prob, box, THRESHOLD)
    assert palm is not None
    assert np.hypot(*(palm.center - (pose.x, pose.y))) <= 2.5, name
    if pose.opening == 1.0:  # the skin's centre is far off the palm on an open hand
        assert np.hypot(*(centroid - (pose.x, pose.y))) >= 5.0, name


def test_a_hand_seen_edge_on_lands_on_the_palm():
    # a side view: the palm a thick bar, the fingers a thinner one beyond it
    prob = np.zeros((240, 320), np.uint8)
    prob[100:140, 150:166] = 200  # the palm, 16 work px thick
    prob[60:100, 153:162] = 200  # the fingers, 9 px
    box, _ = window_of(prob)
    palm = palm_peak(prob, box, THRESHOLD)
    assert palm is not None
    assert abs(palm.center[1] - 119.5) <= 4 and abs(palm.center[0] - 157.5) <= 1


def test_the_follower_reports_the_palm_not_the_window_centre():
    follower = PalmFollower(LIMITS, THRESHOLD)
    pose = HandPose(160, 120, -np.pi / 2, 1.0, 0.2)
    prob = hand_map(pose)
    box, centroid = window_of(prob)
    for _ in range(3):
        reported = follower.update(prob, box, centroid)
    assert np.hypot(*(reported - (pose.x, pose.y))) <= 2.5
    assert np.hypot(*(centroid - (pose.x, pose.y))) >= 5.0


def test_a_window_merged_onto_a_skin_box_does_not_move_the_palm():
    follower = PalmFollower(LIMITS, THRESHOLD)
    pose = HandPose(120, 140, -np.pi / 2, 1.0, 0.0)
    prob = hand_map(pose)
    box, centroid = window_of(prob)
    follower.update(prob, box, centroid)
    # a skin-coloured box touching the hand, wider than a palm: the window
    # spreads over both, its centre between them
    merged = prob.copy()
    merged[110:190, 138:230] = 200
    wide, middle = window_of(merged)
    assert wide[2] > 1.4 * LIMITS.mean_size[0]
    for _ in range(3):
        reported = follower.update(merged, wide, middle)
    assert np.hypot(*(reported - (pose.x, pose.y))) <= 4.0
    # without a palm to follow, the merged window's peak is the box's
    fresh = PalmFollower(LIMITS, THRESHOLD).update(merged, wide, middle)
    assert np.hypot(*(fresh - (pose.x, pose.y))) > 10.0


def test_the_palm_follows_a_moving_hand_without_lag():
    follower = PalmFollower(LIMITS, THRESHOLD)
    errors = []
    for i in range(12):
        pose = HandPose(80 + 12 * i, 120, -np.pi / 2, 1.0, 0.2)  # 24 px a frame at 640 x 480
        prob = hand_map(pose)
        box, centroid = window_of(prob)
        reported = follower.update(prob, box, centroid)
        errors.append(float(np.hypot(*(reported - (pose.x, pose.y)))))
    assert max(errors[2:]) <= 2.5
