"""Tests of tasks.generalize: the general trajectory of noisy trials (003 §4.2-4.4)."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.session import Session, TrackerStream
from tasks.curvature import CURVATURE_3D
from tasks.errors import MissingStream, TaskError, TrajectoryTooShort
from tasks.generalize import (
    GeneralizeConfig,
    generalize,
    generalize_sessions,
    object_center,
    session_vertical,
)
from tasks.preprocess import mean_filter


def reach_curve(u: np.ndarray) -> np.ndarray:
    """A reach-and-lift-like arc, metres: forward, up and over, down to the object."""
    return np.column_stack([0.6 * u, 0.15 * np.sin(np.pi * u), 0.25 * np.sin(np.pi * u) ** 2])


def distance_to_curve(points: np.ndarray) -> np.ndarray:
    dense = reach_curve(np.linspace(0.0, 1.0, 5001))
    return np.min(np.linalg.norm(points[:, None, :] - dense[None], axis=2), axis=1)


@pytest.mark.parametrize(("half_width", "min_support"), [(0, 0.0), (4, 0.5)])
def test_generalizing_noisy_copies_returns_the_curve(half_width: int, min_support: float) -> None:
    rng = np.random.default_rng(20)
    sigma = 0.01
    trials = []
    for _ in range(15):
        n = int(rng.integers(80, 160))
        # Trials differ in timing (warped parameter) and carry sensor noise.
        u = np.sort(rng.uniform(0.0, 1.0, n))
        u[0], u[-1] = 0.0, 1.0
        noisy = reach_curve(u) + rng.normal(0.0, sigma, size=(n, 3))
        trials.append(mean_filter(noisy, half_width))
    config = GeneralizeConfig(n_points=40, min_support=min_support)
    general = generalize(trials, config=config, center=(0.6, 0.0, 0.0))
    assert general.points.shape == (40, 3) and general.n_trials == 15
    # Each noisy sample is sigma * sqrt(3) = 0.017 m from the curve on average.
    assert distance_to_curve(general.points).mean() < sigma / 2
    assert distance_to_curve(general.feature_points).mean() < sigma
    np.testing.assert_allclose(general.probabilities.sum(axis=1), 1.0)
    assert general.kept[0] and general.kept[-1]


def test_identical_trials_agree_everywhere_and_keep_their_features() -> None:
    u = np.linspace(0.0, 1.0, 200)
    trial = reach_curve(u)
    general = generalize([trial, trial.copy(), trial.copy()], n_points=30)
    np.testing.assert_allclose(general.support, 1.0)
    assert general.kept.all()
    assert np.max(distance_to_curve(general.points)) < 2e-3
    # The arc rises over its first half and falls over its second.
    assert "up" in general.label_names[:15]
    assert any(name.startswith("down") for name in general.label_names[15:])
    assert all(name in CURVATURE_3D for name in general.label_names)


def test_feature_coordinates_are_the_least_squares_mean_of_agreeing_trials() -> None:
    line = np.column_stack([np.zeros(20), np.zeros(20), np.linspace(0.0, 1.0, 20)])
    shifted = line + [0.01, 0.0, 0.0]
    general = generalize([line, shifted], config=GeneralizeConfig(n_points=5, window=3))
    np.testing.assert_allclose(general.feature_points[:, 0], 0.005)
    np.testing.assert_allclose(general.feature_points[:, 2], np.linspace(0.0, 1.0, 5))
    assert set(general.label_names) == {"up"}


def test_bad_generalize_input() -> None:
    with pytest.raises(TaskError, match="expected at least one trial"):
        generalize([])
    with pytest.raises(TrajectoryTooShort, match=r"trajectories\[1\]: needed at least 2"):
        generalize([np.zeros((5, 3)), np.zeros((1, 3))])
    with pytest.raises(TaskError, match="window: expected an integer >= 3"):
        GeneralizeConfig(window=2)


def test_generalize_sessions_curves_about_the_object_the_sessions_know() -> None:
    rng = np.random.default_rng(3)
    sessions = []
    for i in range(4):
        n = 120
        points = reach_curve(np.linspace(0.0, 1.0, n)) + rng.normal(0.0, 0.002, size=(n, 3))
        tracker = TrackerStream(np.arange(n) / 100.0, points[:, None, :],
                                np.tile([1.0, 0.0, 0.0, 0.0], (n, 1, 1)), ("wrist",))
        sessions.append(Session(f"t{i}", {"task": "reach"}, tracker,
                                object_position=np.array([0.6, 0.0, 0.01 * i])))
    assert np.allclose(object_center(sessions), [0.6, 0.0, 0.015])
    assert np.array_equal(session_vertical(sessions), [0.0, 0.0, 1.0])
    config = GeneralizeConfig(n_points=30)
    general = generalize_sessions(sessions, config)
    expected = generalize([s.tracker.hand_position() for s in sessions if s.tracker is not None],
                          config=config, center=(0.6, 0.0, 0.015))
    np.testing.assert_array_equal(general.points, expected.points)
    with pytest.raises(MissingStream, match="t9: no tracker stream, needed for a general"):
        generalize_sessions([Session("t9", {"task": "reach"})])
