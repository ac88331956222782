"""Holt double-exponential smoothing: the hand-position predictor of 002.

Holt's linear-trend model keeps a level ``L_t`` and a trend ``T_t`` per image
axis (002 slides, "Hand position and velocity prediction step")::

    L_t = a Y_t + (1 - a) (L_{t-1} + T_{t-1})        0 < a < 1
    T_t = b (L_t - L_{t-1}) + (1 - b) T_{t-1}        0 < b < 1
    Y_hat_t(h) = L_t + h T_t                          h > 0

It is the g-h filter with ``g = a`` and ``h = a b`` (time step 1): writing the
forecast as ``P = L + T`` and the residual ``y = Y - P``, the level update is
``L' = P + a y`` and the trend update reduces to ``T' = T + a b y``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import NamedTuple, Protocol

import numpy as np

from tracking.errors import NoMeasurementYet

#: The (alpha, beta) grid :func:`fit_holt` searches by default.
DEFAULT_GRID = tuple(np.round(np.arange(0.05, 1.0, 0.05), 2))


def _check_unit_open(name: str, value: float) -> float:
    value = float(value)
    if not 0.0 < value <= 1.0:
        raise ValueError(f"{name}: expected a value in (0, 1], got {value}")
    return value


class HoltPredictor:
    """Online Holt predictor of a 2D (or any-dimension) position.

    Parameters
    ----------
    alpha : float in (0, 1]
        Level smoothing ``a``; larger follows the measurements more closely
        (0.7).
    beta : float in (0, 1]
        Trend smoothing ``b`` (0.3).

    The defaults (0.7, 0.3) are those the camera path is measured with in
    ``benchmarks/RESULTS.md`` (``bench_track``). 002 chooses them by minimum
    one-step MSE (:func:`fit_holt`); on the simulator's truth hand tracks that
    fit gives (0.95, 0.95), reported beside them, but it has not been measured
    as the tracker's forecast, which starts each CAMShift search.

    Attributes
    ----------
    level : ndarray, shape (d,), or None
        ``L_t``, None before the first measurement.
    trend : ndarray, shape (d,), or None
        ``T_t`` per frame, None before the first measurement.

    Examples
    --------
    >>> p = HoltPredictor(alpha=0.5, beta=0.5)
    >>> for z in ([0.0, 0.0], [1.0, 2.0], [2.0, 4.0]):
    ...     p.update(z)
    >>> p.predict().round(3).tolist()
    [1.938, 3.875]
    """

    def __init__(self, alpha: float = 0.7, beta: float = 0.3) -> None:
        self.alpha = _check_unit_open("alpha", alpha)
        self.beta = _check_unit_open("beta", beta)
        self.level: np.ndarray | None = None
        self.trend: np.ndarray | None = None

    @property
    def initialized(self) -> bool:
        """Whether a measurement has been seen (so :meth:`predict` can forecast)."""
        return self.level is not None

    def predict(self, h: float = 1.0) -> np.ndarray:
        """Forecast ``L_t + h T_t`` ``h`` steps ahead; does not change the state.

        Returns
        -------
        ndarray, shape (d,)

        Raises
        ------
        NoMeasurementYet
            Before the first measurement.
        """
        if self.level is None or self.trend is None:
            raise NoMeasurementYet(
                "HoltPredictor.predict: no measurement yet; call update(z) first"
            )
        # Y_hat_t(h) = L_t + h T_t  (002)
        return self.level + h * self.trend

    def update(self, z: np.ndarray | list[float] | None) -> None:
        """Take the measurement of the next step, or ``None`` for a lost frame.

        The first measurement sets the level, with zero trend. ``None`` bridges a
        lost frame: the level moves on by the trend, the trend is kept.
        """
        if z is None:
            if self.level is not None and self.trend is not None:
                self.level = self.level + self.trend
            return
        y = np.asarray(z, dtype=np.float64)
        if self.level is None or self.trend is None:
            self.level = y.copy()
            self.trend = np.zeros_like(y)
            return
        a, b = self.alpha, self.beta
        previous = self.level
        # L_t = a*Y_t + (1-a)*(L_{t-1} + T_{t-1})  (Holt)
        self.level = a * y + (1.0 - a) * (previous + self.trend)
        # T_t = b*(L_t - L_{t-1}) + (1-b)*T_{t-1}
        self.trend = b * (self.level - previous) + (1.0 - b) * self.trend


class Predictor(Protocol):
    """What :func:`one_step_predictions` needs: :class:`HoltPredictor` or
    :class:`tracking.kalman.KalmanPredictor`."""

    @property
    def initialized(self) -> bool: ...

    def predict(self) -> np.ndarray: ...

    def update(self, z: np.ndarray | None) -> None: ...


def one_step_predictions(series: np.ndarray, predictor: Predictor) -> np.ndarray:
    """One-step-ahead forecasts of a series by a fresh ``predictor``.

    Parameters
    ----------
    series : ndarray, shape (n, d) or (n,)
        Observations; NaN rows are lost frames (bridged by the predictor).
    predictor : a predictor that has seen nothing yet

    Returns
    -------
    ndarray, same shape as ``series``
        Row ``t`` is the forecast of row ``t`` from rows ``0..t-1``; row 0 is
        NaN (nothing to forecast from).
    """
    y = np.asarray(series, dtype=np.float64)
    flat = y.reshape(len(y), -1)
    out = np.full_like(flat, np.nan)
    for t, row in enumerate(flat):
        if predictor.initialized:
            out[t] = predictor.predict()
        predictor.update(None if np.isnan(row).any() else row)
    return out.reshape(y.shape)


def one_step_mse(tracks: list[np.ndarray], make: Callable[[], Predictor], name: str) -> float:
    """The one-step-ahead MSE pooled over ``tracks``, a fresh ``make()`` for each.

    Raises
    ------
    ValueError
        When no track has two finite observations (``name``: the model fitted).
    """
    squared, count = 0.0, 0
    for track in tracks:
        y = np.asarray(track, dtype=np.float64).reshape(len(track), -1)
        p = one_step_predictions(y, make())
        ok = np.isfinite(y).all(axis=1) & np.isfinite(p).all(axis=1)
        squared += float(np.sum((y[ok] - p[ok]) ** 2))
        count += int(ok.sum())
    if count == 0:
        raise ValueError(f"series: expected at least 2 finite observations to fit {name}")
    return squared / count


class HoltFit(NamedTuple):
    """The (alpha, beta) of minimum one-step MSE and that MSE (px² per step)."""

    alpha: float
    beta: float
    mse: float


def fit_holt(
    series: np.ndarray | list[np.ndarray],
    grid: tuple[float, ...] = DEFAULT_GRID,
) -> HoltFit:
    """Choose alpha and beta by minimum one-step-ahead MSE (002: "found using MSE").

    Parameters
    ----------
    series : ndarray, shape (n, d) or (n,), or a list of them
        One or several tracks (NaN rows are lost frames); the MSE is pooled.
    grid : tuple of float
        Candidate values, each in (0, 1], tried for both alpha and beta.

    Returns
    -------
    HoltFit
        Unpack as ``alpha, beta, mse = fit_holt(...)``.

    Raises
    ------
    ValueError
        When no series has two finite observations or a grid value is out of range.
    """
    tracks = [series] if isinstance(series, np.ndarray) else list(series)
    best: HoltFit | None = None
    for a in grid:
        for b in grid:
            mse = one_step_mse(tracks, partial(HoltPredictor, a, b), "Holt")
            if best is None or mse < best.mse:
                best = HoltFit(float(a), float(b), mse)
    if best is None:
        raise ValueError("grid: expected at least one candidate value")
    return best
