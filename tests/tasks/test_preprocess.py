"""Tests of tasks.preprocess: rescaling, mean filter, arc length, slicing, resampling."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest

from tasks.errors import TaskError, TrajectoryTooShort
from tasks.preprocess import (
    arc_length,
    mean_filter,
    resample_by_arc_length,
    rescale_transform,
    slice_boundaries,
)


def test_rescale_per_axis_follows_eq_1_and_maps_a_flat_axis_to_zero() -> None:
    points = np.array([[1.0, 10.0, 3.0], [3.0, 20.0, 3.0], [2.0, 40.0, 3.0]])
    # R = X / (max - min) * (cur - min), X = 2
    expected = np.array([[0.0, 0.0, 0.0], [2.0, 2 / 3, 0.0], [1.0, 2.0, 0.0]])
    offset, scale = rescale_transform(points, "per-axis", size=2.0)
    np.testing.assert_allclose((points - offset) * scale, expected)


def test_rescale_uniform_keeps_the_shape() -> None:
    points = np.array([[0.0, 0.0, 0.0], [4.0, 1.0, 0.0], [8.0, 2.0, 0.0]])
    offset, scale = rescale_transform(points, "uniform")
    scaled = (points - offset) * scale
    np.testing.assert_allclose(scaled[:, 0], [0.0, 0.5, 1.0])
    np.testing.assert_allclose(scaled[:, 1], [0.0, 0.125, 0.25])
    offset, scale = rescale_transform(np.ones((4, 3)), "uniform")
    np.testing.assert_allclose((np.ones((4, 3)) - offset) * scale, np.zeros((4, 3)))


def test_rescale_transform_maps_the_object_like_the_trajectory() -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(30, 3))
    modes: tuple[Literal["per-axis", "uniform"], ...] = ("per-axis", "uniform")
    for mode in modes:
        offset, scale = rescale_transform(points, mode)
        scaled = (points - offset) * scale
        extent = np.ptp(points, axis=0)
        if mode == "per-axis":
            np.testing.assert_allclose(np.ptp(scaled, axis=0), 1.0)
        else:
            np.testing.assert_allclose(np.ptp(scaled, axis=0), extent / extent.max())
    with pytest.raises(TaskError, match="mode: expected one of"):
        rescale_transform(points, "log")


def test_mean_filter_is_a_centred_nine_point_mean_with_cut_ends() -> None:
    points = np.column_stack([np.arange(20.0) ** 2, np.zeros(20)])
    smoothed = mean_filter(points, half_width=4)
    assert smoothed.shape == points.shape
    np.testing.assert_allclose(smoothed[10, 0], np.mean(np.arange(6, 15) ** 2))
    np.testing.assert_allclose(smoothed[0, 0], np.mean(np.arange(0, 5) ** 2))
    np.testing.assert_allclose(smoothed[19, 0], np.mean(np.arange(15, 20) ** 2))
    np.testing.assert_allclose(mean_filter(points, 0), points)


def test_arc_length_is_cumulative_from_zero() -> None:
    points = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]])
    np.testing.assert_allclose(arc_length(points), [0.0, 5.0, 7.0])


def test_slice_boundaries_split_the_arc_length_equally() -> None:
    # 33 samples on a line; steps of 1 for the first 16, then of 3.
    x = np.concatenate([np.arange(17.0), 16.0 + 3.0 * np.arange(1, 17)])
    points = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    boundaries = slice_boundaries(points, n_slices=4)
    # Total 64: slices start at arc length 0, 16, 32, 48 -> samples 0, 16, 22, 27.
    np.testing.assert_array_equal(boundaries, [0, 16, 22, 27, 33])
    assert boundaries.dtype == np.int64


def test_slice_boundaries_of_a_motionless_trajectory_split_the_samples() -> None:
    np.testing.assert_array_equal(slice_boundaries(np.zeros((16, 3)), 8), np.arange(0, 17, 2))


def test_too_short_trajectories_say_how_many_samples_were_needed() -> None:
    needed = "points: needed at least 16 samples for 8 slices, given 10"
    with pytest.raises(TrajectoryTooShort, match=needed):
        slice_boundaries(np.zeros((10, 3)), 8)
    with pytest.raises(TrajectoryTooShort, match="given 0"):
        rescale_transform(np.zeros((0, 3)))
    with pytest.raises(TaskError, match=r"expected an array of shape \(n, 2\) or \(n, 3\)"):
        arc_length(np.zeros((5, 4)))
    with pytest.raises(TaskError, match="finite"):
        arc_length(np.full((5, 3), np.nan))


def test_resample_by_arc_length_spaces_points_equally() -> None:
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 3.0, 0.0]])
    resampled = resample_by_arc_length(points, 5)
    np.testing.assert_allclose(
        resampled, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 2, 0], [1, 3, 0]], atol=1e-12
    )
    np.testing.assert_allclose(np.diff(arc_length(resampled)), 1.0)
