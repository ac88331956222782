"""Tests of tasks.curvature: 2D slopes (001), 3D cylindrical directions (000), counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tasks.curvature import (
    CURVATURE_2D,
    CURVATURE_3D,
    NO_FEATURE,
    curvature_2d,
    curvature_3d,
    feature_counts,
    object_curvature,
)
from tasks.errors import TaskError, TrajectoryTooShort
from tasks.preprocess import mean_filter, rescale_transform, slice_boundaries

DOWN, LINE, UP = (CURVATURE_2D.index(n) for n in ("down", "line", "up"))


def names3(labels: np.ndarray) -> list[str]:
    return [CURVATURE_3D[i] for i in labels]


def test_curvature_2d_hand_computed_slopes() -> None:
    points = np.array(
        [
            [0.0, 0.0],
            [1.0, 0.0],  # d = 0 / 1 = 0
            [2.0, 2.0],  # d = 2 / 1 = 2   -> 2 - 0 = 2 > 0.7: up
            [3.0, 2.5],  # d = 0.5         -> 0.5 - 2 = -1.5: down
            [4.0, 3.0],  # d = 0.5         -> 0: line
            [4.0, 5.0],  # dx = 0: d = dy = 2 -> 1.5: up
            [6.0, 5.0],  # dy = 0: d = 0   -> -2: down
            [6.0, 5.0],  # dx = dy = 0: 0  -> 0: line
            [6.8, 5.56],  # d = 0.7         -> 0.7: line (threshold is strict)
        ]
    )
    np.testing.assert_array_equal(
        curvature_2d(points), [UP, DOWN, LINE, UP, DOWN, LINE, LINE]
    )


def test_curvature_2d_of_a_circle_turns_one_way_between_the_poles() -> None:
    # Counter-clockwise upper half circle, x decreasing: the slope of each
    # chord is about -cot(angle), rising from -4.9 to +4.9.
    angle = np.linspace(0.2, np.pi - 0.2, 40)
    points = np.column_stack([np.cos(angle), np.sin(angle)])
    labels = curvature_2d(points, threshold=0.0)
    # The slopes grow at every triple: d2 - d1 > 0 everywhere.
    assert np.all(labels == UP)
    assert set(curvature_2d(points).tolist()) <= {LINE, UP}


def test_curvature_2d_uses_x_and_y_of_a_3d_trajectory_and_needs_three_points() -> None:
    points = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, -3.0], [2.0, 2.0, 9.0]])
    np.testing.assert_array_equal(curvature_2d(points), [UP])
    with pytest.raises(TrajectoryTooShort, match="needed at least 3 samples"):
        curvature_2d(points[:2])


def test_curvature_3d_straight_vertical_motion_is_up_and_down() -> None:
    z = np.linspace(0.0, 1.0, 11)
    rise = np.column_stack([np.full(11, 0.5), np.full(11, 0.2), z])
    assert set(names3(curvature_3d(rise))) == {"up"}
    assert set(names3(curvature_3d(rise[::-1]))) == {"down"}


def test_curvature_3d_pan_about_the_center_is_left_or_right() -> None:
    angle = np.linspace(0.0, 1.0, 12)
    arc = np.column_stack([2.0 + np.cos(angle), 3.0 + np.sin(angle), np.full(12, 0.4)])
    center = (2.0, 3.0, 0.0)
    # theta increasing is "right" in 000 eq. 12.
    assert set(names3(curvature_3d(arc, center))) == {"right"}
    assert set(names3(curvature_3d(arc[::-1], center))) == {"left"}


def test_curvature_3d_diagonals_radial_steps_and_the_angle_wrap() -> None:
    center = np.zeros(3)
    # Rising while turning: up-right; the turn crosses theta = pi.
    angle = np.linspace(np.pi - 0.3, np.pi + 0.3, 10)
    helix = np.column_stack([np.cos(angle), np.sin(angle), 0.3 * np.arange(10) / 9])
    assert set(names3(curvature_3d(helix, center))) == {"up-right"}
    descending_left = helix[::-1]
    assert set(names3(curvature_3d(descending_left, center))) == {"down-left"}
    # Moving straight towards the object: no height, no pan -> none.
    radial = np.column_stack([np.linspace(1.0, 0.2, 9), np.zeros(9), np.zeros(9)])
    assert set(names3(curvature_3d(radial, center))) == {"none"}


def test_curvature_3d_is_scale_free_and_marks_still_steps_none() -> None:
    rng = np.random.default_rng(3)
    points = np.cumsum(rng.normal(size=(60, 3)), axis=0)
    labels = curvature_3d(points, (1.0, 2.0, 0.0))
    np.testing.assert_array_equal(curvature_3d(points * 0.01, (0.01, 0.02, 0.0)), labels)
    paused = np.insert(points, 30, points[30] + 1e-6, axis=0)
    assert names3(curvature_3d(paused, (1.0, 2.0, 0.0)))[30] == "none"


def test_curvature_3d_vertical_axis_can_be_another_direction() -> None:
    y = np.linspace(0.0, 1.0, 6)
    rise_along_y = np.column_stack([np.full(6, 0.3), y, np.full(6, 0.1)])
    assert set(names3(curvature_3d(rise_along_y, vertical=(0, 1, 0)))) == {"up"}
    assert set(names3(curvature_3d(rise_along_y, vertical=(0, -1, 0)))) == {"down"}
    with pytest.raises(TaskError, match="vertical: expected 3 finite numbers"):
        curvature_3d(rise_along_y, vertical=(0, 1))


def test_object_curvature_skips_the_resting_object() -> None:
    rest = np.tile([[0.5, 0.5, 0.0]], (5, 1))
    lift = np.column_stack([np.full(5, 0.5), np.full(5, 0.5), 0.02 * np.arange(1, 6)])
    labels = object_curvature(np.vstack([rest, lift, lift[-1:].repeat(3, axis=0)]))
    assert labels.shape == (12,)
    assert np.all(labels[:4] == NO_FEATURE) and np.all(labels[-3:] == NO_FEATURE)
    assert set(names3(labels[4:9])) == {"up"}
    counts = feature_counts(labels, len(CURVATURE_3D), np.array([0, 6, 13]))
    assert counts.sum() == 5


def test_feature_counts_reproduce_001_table_1_slices_1_and_6() -> None:
    # Slice 1 of 001 Table 1: D-L-U = 3-2-5; slice 6: 1-0-3.
    slice_1 = [DOWN, UP, UP, LINE, DOWN, UP, DOWN, UP, LINE, UP]
    slice_6 = [UP, DOWN, UP, UP]
    labels = np.array(slice_1 + slice_6)
    counts = feature_counts(labels, 3, np.array([0, 10, 16]))  # point boundaries, clipped
    np.testing.assert_array_equal(counts, [[3, 2, 5], [1, 0, 3]])


def test_feature_counts_reject_bad_labels_and_boundaries() -> None:
    with pytest.raises(TaskError, match=r"labels: expected values in \[0, 3\)"):
        feature_counts(np.array([0, 3]), 3, np.array([0, 2]))
    with pytest.raises(TaskError, match="boundaries: expected non-decreasing"):
        feature_counts(np.array([0, 1]), 3, np.array([0, 2, 1]))


def test_default_tolerance_is_not_degenerate_on_the_real_wrist_trajectories(
    polhemus_dataset: Path,
) -> None:
    from datasets.fastrak import read_traj

    labels, slice_sizes = [], []
    for path in sorted((polhemus_dataset / "pick_and_place").glob("*.traj"))[::11]:
        session = read_traj(path)
        assert session.tracker is not None
        raw = session.tracker.positions[:, 0]
        offset, scale = rescale_transform(raw)
        points = mean_filter((raw - offset) * scale, 4)  # 000 §IV.A: rescale, then smooth
        center = (np.asarray(session.truth_events[0].position) - offset) * scale
        slice_sizes.append(np.diff(slice_boundaries(points)))
        labels.append(curvature_3d(points, center))
    shares = np.bincount(np.concatenate(labels), minlength=len(CURVATURE_3D))
    shares = shares / shares.sum()
    # Measured on all 330 files: 15% none, up 22%, down 30%, diagonals 28%.
    assert 0.05 < shares[CURVATURE_3D.index("none")] < 0.3
    assert np.count_nonzero(shares > 0.02) >= 7
    assert np.min(slice_sizes) >= 3
