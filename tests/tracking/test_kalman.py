"""Constant-velocity Kalman predictor."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.errors import NoMeasurementYet
from tracking.holt import one_step_predictions
from tracking.kalman import KalmanPredictor, fit_kalman


def test_tracks_constant_velocity() -> None:
    line = np.column_stack([10 + np.arange(60.0) * 4, 300 - np.arange(60.0) * 2])
    pred = one_step_predictions(line, KalmanPredictor(0.01, 1.0))
    np.testing.assert_allclose(pred[-5:], line[-5:], atol=0.05)


def test_lost_frames_follow_velocity() -> None:
    p = KalmanPredictor(0.01, 1.0)
    for k in range(30):
        p.update([5.0 * k, 100.0])
    p.update(None)
    p.update(None)
    np.testing.assert_allclose(p.predict(), [5.0 * 32, 100.0], atol=0.5)


def test_predict_state_unchanged() -> None:
    p = KalmanPredictor()
    p.update([1.0, 2.0])
    p.update([2.0, 3.0])
    np.testing.assert_array_equal(p.predict(), p.predict())


def test_errors() -> None:
    with pytest.raises(NoMeasurementYet, match="no measurement yet"):
        KalmanPredictor().predict()
    with pytest.raises(ValueError, match="process_noise: expected a positive"):
        KalmanPredictor(process_noise=0.0)
    with pytest.raises(ValueError, match="at least 2 finite"):
        fit_kalman(np.full((4, 2), np.nan))


def test_fit_kalman_beats_extremes() -> None:
    rng = np.random.default_rng(5)
    t = np.arange(150.0)
    track = np.column_stack([300 + 120 * np.sin(t / 15), 200 + 60 * np.sin(t / 9)])
    noisy = track + rng.normal(scale=1.0, size=track.shape)
    q, r, mse = fit_kalman(noisy)
    for q_other in (1e-3, 1e4):
        p = one_step_predictions(noisy, KalmanPredictor(q_other, r))
        assert np.nanmean(np.sum((p - noisy) ** 2, axis=1)) >= mse
