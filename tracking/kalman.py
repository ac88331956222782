"""Constant-velocity Kalman predictor: the alternative to Holt smoothing.

State ``[x, vx, y, vy]`` per frame (dt = 1 frame), position measured. The
process noise is a discrete white-noise acceleration of variance ``q``
(px²/frame⁴), the measurement noise ``r`` (px²); with ``q/r`` as the only
free ratio the steady-state filter is a g-h filter like Holt's, so the two
are directly comparable (benchmarks/bench_track.py).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from tracking.errors import NoMeasurementYet
from tracking.holt import one_step_mse

#: Process-noise variances (px²/frame⁴) :func:`fit_kalman` tries, with r fixed.
DEFAULT_Q_GRID = tuple(float(v) for v in np.logspace(-2, 3, 21))
#: Default variances: process noise (px²/frame⁴) and measurement noise (px²).
PROCESS_NOISE, MEASUREMENT_NOISE = 1.0, 4.0


class KalmanPredictor:
    """Online constant-velocity Kalman predictor of a 2D position.

    Parameters
    ----------
    process_noise : float > 0
        Variance of the white-noise acceleration, px²/frame⁴.
    measurement_noise : float > 0
        Variance of a position measurement, px².
    initial_velocity_var : float > 0
        Prior variance of the velocity at the first measurement, (px/frame)².

    Attributes
    ----------
    filter : filterpy.kalman.KalmanFilter or None
        The underlying filter, None before the first measurement.
    """

    def __init__(
        self,
        process_noise: float = PROCESS_NOISE,
        measurement_noise: float = MEASUREMENT_NOISE,
        initial_velocity_var: float = 100.0,
    ) -> None:
        for name, value in (
            ("process_noise", process_noise),
            ("measurement_noise", measurement_noise),
            ("initial_velocity_var", initial_velocity_var),
        ):
            if not float(value) > 0.0:
                raise ValueError(f"{name}: expected a positive variance, got {value}")
        self.process_noise = float(process_noise)
        self.measurement_noise = float(measurement_noise)
        self.initial_velocity_var = float(initial_velocity_var)
        self.filter: KalmanFilter | None = None

    @property
    def initialized(self) -> bool:
        """Whether a measurement has been seen."""
        return self.filter is not None

    def _start(self, z: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        # x' = F x with x = [x, vx, y, vy], one frame per step
        kf.F = np.array([[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]], dtype=float)
        kf.H = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], dtype=float)
        kf.Q = Q_discrete_white_noise(dim=2, dt=1.0, var=self.process_noise, block_size=2)
        kf.R = np.eye(2) * self.measurement_noise
        kf.P = np.diag(
            [self.measurement_noise, self.initial_velocity_var] * 2
        ).astype(float)
        kf.x = np.array([[z[0]], [0.0], [z[1]], [0.0]])
        return kf

    def predict(self) -> np.ndarray:
        """The position forecast for the next step, shape (2,); state unchanged.

        Raises
        ------
        NoMeasurementYet
            Before the first measurement.
        """
        if self.filter is None:
            raise NoMeasurementYet(
                "KalmanPredictor.predict: no measurement yet; call update(z) first"
            )
        x = self.filter.F @ self.filter.x
        return np.array([x[0, 0], x[2, 0]])

    def update(self, z: np.ndarray | list[float] | None) -> None:
        """Advance one step with measurement ``z`` (shape (2,), px) or ``None`` (lost)."""
        if z is None:
            if self.filter is not None:
                self.filter.predict()
            return
        y = np.asarray(z, dtype=np.float64).reshape(2)
        if self.filter is None:
            self.filter = self._start(y)
            return
        self.filter.predict()
        self.filter.update(y)


class KalmanFit(NamedTuple):
    """The noise variances of minimum one-step MSE and that MSE (px² per step)."""

    process_noise: float
    measurement_noise: float
    mse: float


def fit_kalman(
    series: np.ndarray | list[np.ndarray],
    q_grid: tuple[float, ...] = DEFAULT_Q_GRID,
    measurement_noise: float = MEASUREMENT_NOISE,
) -> KalmanFit:
    """Choose the process noise by minimum one-step-ahead MSE, like :func:`fit_holt`.

    Only the ratio q/r shapes the steady-state forecasts, so r is held fixed
    and q is searched on ``q_grid``.

    Parameters
    ----------
    series : ndarray, shape (n, 2), or a list of them
    q_grid : tuple of float
        Candidate process-noise variances, px²/frame⁴.
    measurement_noise : float
        The fixed measurement variance, px².

    Raises
    ------
    ValueError
        When no series has two finite observations.
    """
    tracks = [series] if isinstance(series, np.ndarray) else list(series)
    best: KalmanFit | None = None
    for q in q_grid:
        mse = one_step_mse(tracks, partial(KalmanPredictor, q, measurement_noise), "Kalman")
        if best is None or mse < best.mse:
            best = KalmanFit(float(q), measurement_noise, mse)
    if best is None:
        raise ValueError("q_grid: expected at least one candidate value")
    return best
