"""Holt predictor against filterpy's g-h filter (same recursion, g=a, h=a*b)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.gh import GHFilter

from tracking.errors import NoMeasurementYet
from tracking.holt import HoltPredictor, fit_holt, one_step_predictions


@pytest.mark.parametrize(("alpha", "beta"), [(0.5, 0.3), (0.9, 0.05), (0.2, 0.8)])
def test_holt_matches_gh_filter(alpha: float, beta: float) -> None:
    rng = np.random.default_rng(7)
    series = np.cumsum(rng.normal(size=(200, 2)) * 3.0, axis=0) + 100.0
    holt = HoltPredictor(alpha, beta)
    holt.update(series[0])
    gh = GHFilter(x=series[0].copy(), dx=np.zeros(2), dt=1.0, g=alpha, h=alpha * beta)
    for z in series[1:]:
        gh_forecast = gh.x + gh.dx
        np.testing.assert_allclose(holt.predict(), gh_forecast, rtol=0, atol=1e-9)
        holt.update(z)
        gh.update(z)
        np.testing.assert_allclose(np.asarray(holt.level), gh.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.asarray(holt.trend), gh.dx, rtol=0, atol=1e-9)


def test_lost_frame_extrapolates_trend() -> None:
    p = HoltPredictor(0.5, 0.5)
    for z in ([0.0, 0.0], [2.0, 1.0], [4.0, 2.0], [6.0, 3.0]):
        p.update(z)
    before = p.predict()
    trend = np.array(p.trend)
    p.update(None)
    np.testing.assert_allclose(p.predict(), before + trend)


def test_predict_before_update_raises() -> None:
    with pytest.raises(NoMeasurementYet, match="no measurement yet"):
        HoltPredictor().predict()


def test_bad_alpha_raises() -> None:
    with pytest.raises(ValueError, match="alpha: expected a value in"):
        HoltPredictor(alpha=1.5)


def test_one_step_on_a_line_is_exact_after_warm_up() -> None:
    line = np.column_stack([np.arange(50.0) * 3, np.arange(50.0) * -2])
    pred = one_step_predictions(line, HoltPredictor(0.8, 0.8))
    np.testing.assert_allclose(pred[-5:], line[-5:], atol=1e-6)


def test_fit_holt_prefers_trend_on_smooth_motion() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(120.0)
    smooth = np.column_stack([200 + 150 * np.sin(t / 20), 240 + 80 * np.cos(t / 25)])
    alpha, beta, mse = fit_holt(smooth + rng.normal(scale=0.2, size=smooth.shape))
    assert alpha > 0.5
    assert mse < 1.0
    # a grid point no better than the chosen one
    worse = one_step_predictions(smooth, HoltPredictor(0.1, 0.1))
    assert np.nanmean(np.sum((worse - smooth) ** 2, axis=1)) > mse


def test_fit_holt_rejects_empty() -> None:
    with pytest.raises(ValueError, match="at least 2 finite"):
        fit_holt(np.full((5, 2), np.nan))
