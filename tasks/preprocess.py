"""Trajectory preprocessing: rescaling, smoothing, arc length, slicing, resampling.

The papers compare trajectories by their shape, not their timing or size
(000 §IV.A): each trajectory is rescaled to size 1 per axis (000 eq. 1,
001 eq. 1), smoothed by a 9-point centred mean (4 samples before, 4 after),
and split into 8 slices of equal arc length (001 Fig. 5). The camera path's
periods of 7 frames (002, "Curvature Trajectory Learning") are the ``period``
layout of :mod:`tasks.steps`.

Slices are given as *boundaries*: an int array ``b`` of length ``k + 1`` with
slice ``i`` holding samples ``b[i]:b[i + 1]``, ``b[0] == 0`` and
``b[-1] == n``. The same convention holds for action phases.
"""

from __future__ import annotations

import numpy as np

from tasks import _signal
from tasks._checks import check_length, check_points
from tasks.errors import TaskError

#: Rescaling modes of :func:`rescale_transform`.
RESCALE_MODES = ("per-axis", "uniform")

#: Trajectories may be 2-D (image plane) or 3-D (tracker).
_DIMS = (2, 3)


def rescale_transform(
    points: np.ndarray, mode: str = "per-axis", size: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Offset and per-axis factor of a rescaling, ``R = (c - offset) * scale``.

    Per axis this is 000 eq. 1 (001 eq. 1),
    ``R_a = size / (max_a - min_a) * (c_a - min_a)``; an axis along which the
    trajectory does not move (zero range) maps to 0.

    Apply the same transform to other positions in the trajectory's frame
    (e.g. the object position that :func:`tasks.curvature.curvature_3d`
    takes as its centre) so that they stay aligned with the rescaled points.

    Parameters
    ----------
    points : ndarray, shape (n, d), d in {2, 3}
    mode : {"per-axis", "uniform"}
        ``"per-axis"``: every axis to [0, size] (000 eq. 1); ``"uniform"``: one
        factor for all axes (keeps the shape).
    size : float
        The new extent.

    Returns
    -------
    offset : ndarray, shape (d,)
        The per-axis minimum.
    scale : ndarray, shape (d,)
        ``size / range`` per axis (0 for an axis of zero range) for
        ``"per-axis"``, one factor ``size / largest range`` for ``"uniform"``.

    Raises
    ------
    TaskError
        When ``points`` is not a finite non-empty trajectory or ``mode`` is unknown.
    """
    points = check_points(points, dims=_DIMS)
    check_length(points, 1, "points", "rescaling")
    if mode not in RESCALE_MODES:
        raise TaskError(f"mode: expected one of {RESCALE_MODES}, got {mode!r}")
    low = points.min(axis=0)
    extent = points.max(axis=0) - low
    if mode == "uniform":
        extent = np.full_like(extent, extent.max())
    # A motionless axis has no scale: map it to 0 instead of dividing by 0.
    return low, np.divide(size, extent, out=np.zeros_like(extent), where=extent > 0)


def mean_filter(points: np.ndarray, half_width: int = 4) -> np.ndarray:
    """Centred moving mean over ``2 * half_width + 1`` samples (000 §IV.A, 001 §IV.A).

    Each sample becomes the mean of itself, the ``half_width`` samples before
    and the ``half_width`` after. Near the ends the window is cut to the
    samples that exist, so the output has the input's length.

    Parameters
    ----------
    points : ndarray, shape (n, d), d in {2, 3}
    half_width : int
        Samples on each side (4 in the papers: a 9-point mean).

    Returns
    -------
    ndarray, shape (n, d)

    Raises
    ------
    TaskError
        When ``half_width`` is negative or ``points`` is not a finite trajectory.
    """
    points = check_points(points, dims=_DIMS)
    if half_width < 0:
        raise TaskError(f"half_width: expected an integer >= 0, got {half_width}")
    return _signal.moving_average(points, half_width, half_width)


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length along a trajectory, starting at 0.

    Parameters
    ----------
    points : ndarray, shape (n, d), d in {2, 3}

    Returns
    -------
    ndarray, shape (n,), units of ``points``

    Raises
    ------
    TaskError
        When ``points`` is not a finite trajectory.
    """
    points = check_points(points, dims=_DIMS)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([np.zeros(min(len(points), 1)), np.cumsum(steps)])


def slice_boundaries(points: np.ndarray, n_slices: int = 8) -> np.ndarray:
    """Split a trajectory into ``n_slices`` parts of equal arc length (001 Fig. 5).

    Slice ``i`` starts at the first sample whose arc length reaches
    ``i / n_slices`` of the total. A single step longer than a slice can leave
    a slice empty; a trajectory that does not move at all is split into equal
    sample counts instead.

    Parameters
    ----------
    points : ndarray, shape (n, d), d in {2, 3}
    n_slices : int
        Number of slices (8 in 000 and 001).

    Returns
    -------
    ndarray, shape (n_slices + 1,), int64
        Boundaries: slice ``i`` is ``points[b[i]:b[i + 1]]``; ``b[-1] == n``.

    Raises
    ------
    TrajectoryTooShort
        When there are fewer than ``2 * n_slices`` samples.
    TaskError
        When ``n_slices < 1`` or ``points`` is not a finite trajectory.
    """
    points = check_points(points, dims=_DIMS)
    if n_slices < 1:
        raise TaskError(f"n_slices: expected an integer >= 1, got {n_slices}")
    check_length(points, 2 * n_slices, "points", f"{n_slices} slices")
    s = arc_length(points)
    n = len(points)
    if s[-1] <= 0:
        boundaries = np.linspace(0, n, n_slices + 1).round().astype(np.int64)
    else:
        targets = s[-1] * np.arange(n_slices) / n_slices
        boundaries = np.append(np.searchsorted(s, targets, side="left"), n).astype(np.int64)
    return boundaries


def resample_by_arc_length(points: np.ndarray, n: int) -> np.ndarray:
    """Resample a trajectory at ``n`` positions equally spaced in arc length.

    Parameters
    ----------
    points : ndarray, shape (m, d), d in {2, 3}
    n : int
        Number of output positions (>= 2); the first and last are the ends.

    Returns
    -------
    ndarray, shape (n, d)
        Linear interpolation of the polyline; a motionless trajectory gives
        ``n`` copies of its first point.

    Raises
    ------
    TrajectoryTooShort
        When ``points`` has fewer than 2 samples.
    TaskError
        When ``n < 2`` or ``points`` is not a finite trajectory.
    """
    points = check_points(points, dims=_DIMS)
    check_length(points, 2, "points", "resampling")
    if n < 2:
        raise TaskError(f"n: expected an integer >= 2, got {n}")
    s = arc_length(points)
    if s[-1] <= 0:
        return np.repeat(points[:1], n, axis=0)
    # np.interp needs strictly increasing abscissae: drop repeated samples.
    moving = np.concatenate([[True], np.diff(s) > 0])
    s, points = s[moving], points[moving]
    targets = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(targets, s, points[:, a]) for a in range(points.shape[1])])
