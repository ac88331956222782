"""Tests of tasks.orientation: hand plane normal, top/side classes, wrist sensor."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.rotations import euler_zyx_to_quaternion
from tasks.curvature import feature_counts
from tasks.errors import TaskError
from tasks.orientation import (
    ORIENTATIONS,
    hand_plane_normal,
    orientation_classes,
    sensor_orientation_classes,
)

TOP, SIDE = ORIENTATIONS.index("top"), ORIENTATIONS.index("side")


def rotation_x(degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


#: Fingertips of a flat hand, palm down: index, middle, ring across the hand (y),
#: the middle finger longer (x).
FLAT = np.array([[0.10, 0.02, 0.0], [0.11, 0.0, 0.0], [0.10, -0.02, 0.0]])


def test_flat_hand_normal_is_vertical_with_a_consistent_sign() -> None:
    index, middle, ring = (np.tile(FLAT[i], (3, 1)) for i in range(3))
    normals = hand_plane_normal(index, middle, ring)
    # (middle - index) x (ring - index) = (0.01, -0.02, 0) x (0, -0.04, 0) = (0, 0, -4e-4)
    np.testing.assert_allclose(normals, np.tile([0.0, 0.0, -1.0], (3, 1)))
    np.testing.assert_array_equal(orientation_classes(normals), [TOP] * 3)


def test_known_rotation_turns_the_hand_from_top_to_side() -> None:
    angles = [0.0, 30.0, 44.0, 46.0, 90.0, 150.0]
    tips = np.stack([FLAT @ rotation_x(a).T for a in angles])  # (6, 3 fingers, 3)
    normals = hand_plane_normal(tips[:, 0], tips[:, 1], tips[:, 2])
    expected = np.stack([rotation_x(a) @ [0.0, 0.0, -1.0] for a in angles])
    np.testing.assert_allclose(normals, expected, atol=1e-12)
    # 150 degrees: palm up, 30 degrees from the vertical line -> top.
    np.testing.assert_array_equal(
        orientation_classes(normals), [TOP, TOP, TOP, SIDE, SIDE, TOP]
    )


def test_collinear_fingertips_take_the_previous_normal() -> None:
    index, middle, ring = (np.tile(FLAT[i], (4, 1)) for i in range(3))
    middle[0] = middle[2] = (index[0] + ring[0]) / 2  # collinear in samples 0 and 2
    middle[1, 2] = 0.05  # sample 1 tilted
    normals = hand_plane_normal(index, middle, ring)
    np.testing.assert_allclose(normals[0], normals[1])
    np.testing.assert_allclose(normals[2], normals[1])
    np.testing.assert_allclose(normals[3], [0.0, 0.0, -1.0])
    with pytest.raises(TaskError, match="collinear in every sample"):
        hand_plane_normal(index[[0]], middle[[0]], ring[[0]])


def test_wrist_sensor_orientation_uses_the_rotated_axis() -> None:
    # Elevation (about y) of 0, 40, 60 and 90 degrees tilts the sensor z axis.
    quaternions = euler_zyx_to_quaternion(
        np.array([[0.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 60.0, 0.0], [0.0, 90.0, 0.0]])
    )
    np.testing.assert_array_equal(
        sensor_orientation_classes(quaternions), [TOP, TOP, SIDE, SIDE]
    )
    # The sensor x axis lies horizontal at 0 and vertical at 90 degrees.
    np.testing.assert_array_equal(
        sensor_orientation_classes(quaternions, axis=(1, 0, 0)), [SIDE, SIDE, TOP, TOP]
    )


def test_orientation_feature_counts_reproduce_000_table_1_part_1() -> None:
    # Part 1 of 000 Table 1: side - top = 5 - 4.
    classes = np.array([SIDE, TOP, SIDE, SIDE, TOP, TOP, SIDE, TOP, SIDE, TOP, TOP])
    counts = feature_counts(classes, len(ORIENTATIONS), np.array([0, 9, 11]))
    np.testing.assert_array_equal(counts[0], [4, 5])
    np.testing.assert_array_equal(counts[1], [2, 0])


def test_bad_orientation_input_is_rejected() -> None:
    with pytest.raises(TaskError, match=r"quaternions: expected a finite array of shape \(n, 4\)"):
        sensor_orientation_classes(np.zeros((3, 3)))
    with pytest.raises(TaskError, match="threshold_deg"):
        orientation_classes(np.array([[0.0, 0.0, 1.0]]), threshold_deg=120.0)
    with pytest.raises(TaskError, match="index, middle, ring: expected equal shapes"):
        hand_plane_normal(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((3, 3)))
