"""Discrete trajectory curvatures: 2D slopes (001) and 3D cylindrical directions (000).

Both detectors label every small piece of a trajectory with an index into a
tuple of feature names; :func:`feature_counts` turns the labels into the
per-slice histograms the learning tables are built from (000 eq. 16,
001 Table 1).

3D conventions
--------------
Positions are taken in cylindrical coordinates ``(r, theta, h)`` about the
object position ``center`` with the axis along ``vertical`` (z up by
default). For each step between consecutive samples (000 eq. 10, 11, 13)::

    h     = z2 - z1                  height change (eq. 11)
    theta = theta2 - theta1          pan change, wrapped to (-pi, pi] (eq. 10)
    r     = r2 - r1                  radial change in the (x, y) plane (eq. 13)

Eq. 12 compares these with 0 ("~0"). The height and the pan are compared on
one length scale: the pan as its tangential displacement ``r_mid * theta``
(``r_mid`` the mean radius of the step). A component counts as ~0 when its
magnitude is at most ``tolerance`` times the step's length, so the rule is
scale free (a trajectory rescaled to size 1 gets the same labels). A step
shorter than ``still_fraction`` times the trajectory's median step (or a
given reference length) is no movement ("none", 000 §IV.B last paragraph).
The radial change ``r`` does not select a class: 000 drops *closer* /
*further*, so a purely radial step (both h and the pan ~0) is "none" too.

Eq. 12 labels ``theta > 0`` as *right* while the text of §IV.B calls an
increasing angle *left*; the equation is followed here.
"""

from __future__ import annotations

import numpy as np

from tasks._checks import check_boundaries, check_length, check_points
from tasks.errors import TaskError

#: 2D curvature classes of 001 eq. 5, in label order (k = -1, 0, 1).
CURVATURE_2D = ("down", "line", "up")

#: 3D curvature classes of 000 eq. 12, in label order.
CURVATURE_3D = (
    "none",
    "up",
    "down",
    "left",
    "right",
    "up-left",
    "up-right",
    "down-left",
    "down-right",
)

#: Label of a sample that carries no feature (e.g. a motionless object step);
#: :func:`feature_counts` skips it.
NO_FEATURE = -1

#: 001 eq. 5: |d2 - d1| above this is a curvature, below it a line.
DEFAULT_THRESHOLD_2D = 0.7

#: A cylindrical component is "~0" (000 eq. 12) when it is at most this
#: fraction of the step length (0.3: within about 17 degrees of the plane
#: perpendicular to it).
DEFAULT_TOLERANCE = 0.3

#: A step shorter than this fraction of the median step is "none".
DEFAULT_STILL_FRACTION = 0.1

#: An object step shorter than this (metres) is the object resting.
DEFAULT_OBJECT_STILL_DISTANCE = 0.001


def _slopes(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Slope of each step: dy/dx, dy when dx == 0, 0 when dy == 0 (001 eq. 2-3, 002)."""
    slope = np.divide(dy, dx, out=dy.copy(), where=dx != 0)
    slope[dy == 0] = 0.0
    return slope


def curvature_2d(points_xy: np.ndarray, threshold: float = DEFAULT_THRESHOLD_2D) -> np.ndarray:
    """Label every three consecutive points *down*, *line* or *up* (001 eq. 2-5).

    ``d1`` is the slope from point 1 to 2, ``d2`` from 2 to 3; a step with
    ``dx == 0`` has slope ``dy`` (002 slides; docs/design.md#methods) and one with
    ``dy == 0`` slope 0. The curvature ``d2 - d1`` is *down* below
    ``-threshold``, *up* above ``threshold`` and *line* otherwise.

    Parameters
    ----------
    points_xy : ndarray, shape (n, 2) or (n, 3)
        Trajectory; only x and y are used (001 §IV.B).
    threshold : float
        Discretisation threshold (0.7 in 001).

    Returns
    -------
    ndarray, shape (n - 2,), int64
        Indices into :data:`CURVATURE_2D`; label ``j`` belongs to points
        ``j, j + 1, j + 2``.

    Raises
    ------
    TrajectoryTooShort
        When there are fewer than 3 points.
    TaskError
        When ``points_xy`` is not a finite trajectory.

    Examples
    --------
    >>> curvature_2d(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 2.0]]))
    array([2])
    """
    points = check_points(points_xy, "points_xy", dims=(2, 3))
    check_length(points, 3, "points_xy", "a 2D curvature")
    dx = np.diff(points[:, 0])
    dy = np.diff(points[:, 1])
    slope = _slopes(dx, dy)
    curvature = slope[1:] - slope[:-1]  # 001 eq. 4
    label = np.ones(len(curvature), dtype=np.int64)
    label[curvature < -threshold] = CURVATURE_2D.index("down")
    label[curvature > threshold] = CURVATURE_2D.index("up")
    return label


def _vertical_basis(vertical: np.ndarray) -> np.ndarray:
    """Rows e1, e2, e3 of a right-handed orthonormal basis with e3 along ``vertical``."""
    e3 = vertical / np.linalg.norm(vertical)
    helper = np.array([1.0, 0.0, 0.0]) if abs(e3[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = helper - e3 * (helper @ e3)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(e3, e1), e3])


def _check_vector(value: object, name: str) -> np.ndarray:
    vector = np.asarray(value, dtype=float)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise TaskError(f"{name}: expected 3 finite numbers, got {value!r}")
    return vector


def curvature_3d(
    points: np.ndarray,
    center: object = (0.0, 0.0, 0.0),
    tolerance: float = DEFAULT_TOLERANCE,
    still_fraction: float = DEFAULT_STILL_FRACTION,
    vertical: object = (0.0, 0.0, 1.0),
    reference_step: float | None = None,
) -> np.ndarray:
    """Label every step of a 3D trajectory with one of nine directions (000 eq. 2-15).

    See the module docstring for the cylindrical differences and how "~0"
    is decided. The rules of 000 eq. 12, with ``h`` the height change and
    ``p = r_mid * theta`` the tangential (pan) displacement:

    ======================  ==========================
    both ~0, or still step  none
    h > 0, p ~ 0            up
    h < 0, p ~ 0            down
    h ~ 0, p < 0            left
    h ~ 0, p > 0            right
    h > 0, p < 0            up-left   (and so on)
    ======================  ==========================

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Trajectory, any length unit.
    center : array_like, shape (3,)
        Object position, the origin of the cylindrical coordinates, in the
        units and frame of ``points``.
    tolerance : float
        A component is ~0 when ``|component| <= tolerance * step length``.
    still_fraction : float
        Steps shorter than ``still_fraction * median step length`` are none.
    vertical : array_like, shape (3,)
        The up direction (the cylinder axis); z for the session frame.
    reference_step : float, optional
        The step length the still test is relative to; by default the median
        step of ``points``. A reader that labels a piece of a longer trajectory
        passes the median step of the trajectory up to the piece's end, so that
        the piece's labels do not depend on what comes after it.

    Returns
    -------
    ndarray, shape (n - 1,), int64
        Indices into :data:`CURVATURE_3D`; label ``j`` is the step from point
        ``j`` to ``j + 1``.

    Raises
    ------
    TrajectoryTooShort
        When there are fewer than 2 points.
    TaskError
        When an argument is not finite or of the wrong shape, or
        ``tolerance`` / ``still_fraction`` is negative.

    Examples
    --------
    >>> names = [CURVATURE_3D[i] for i in curvature_3d(
    ...     np.array([[1.0, 0, 0], [1.0, 0, 1], [1.0, 0, 1.01], [1.0, 0.5, 1.01]]))]
    >>> names
    ['up', 'none', 'right']
    """
    points = check_points(points)
    check_length(points, 2, "points", "a 3D curvature")
    if tolerance < 0 or still_fraction < 0:
        raise TaskError(
            f"tolerance, still_fraction: expected values >= 0, got {tolerance}, {still_fraction}"
        )
    basis = _vertical_basis(_check_vector(vertical, "vertical"))
    local = (points - _check_vector(center, "center")) @ basis.T
    radius = np.hypot(local[:, 0], local[:, 1])  # 000 eq. 14-15
    angle = np.arctan2(local[:, 1], local[:, 0])  # 000 eq. 6-8
    height = np.diff(local[:, 2])  # 000 eq. 11
    # 000 eq. 10, wrapped so that crossing the -pi/pi cut is a small turn.
    turn = np.pi - np.mod(np.pi - np.diff(angle), 2.0 * np.pi)
    pan = 0.5 * (radius[1:] + radius[:-1]) * turn
    step = np.linalg.norm(np.diff(local, axis=0), axis=1)

    near_zero = tolerance * step
    flat = np.abs(height) <= near_zero
    straight = np.abs(pan) <= near_zero
    reference = np.median(step) if reference_step is None else reference_step
    still = step <= still_fraction * reference

    up, down = height > 0, height < 0
    left, right = pan < 0, pan > 0
    label = np.zeros(len(step), dtype=np.int64)
    rules = (
        ("up", up & straight),
        ("down", down & straight),
        ("left", flat & left),
        ("right", flat & right),
        ("up-left", up & left & ~flat & ~straight),
        ("up-right", up & right & ~flat & ~straight),
        ("down-left", down & left & ~flat & ~straight),
        ("down-right", down & right & ~flat & ~straight),
    )
    for name, mask in rules:
        label[mask] = CURVATURE_3D.index(name)
    label[(flat & straight) | still] = CURVATURE_3D.index("none")
    return label


def object_curvature(
    points: np.ndarray,
    center: object | None = None,
    still_distance: float = DEFAULT_OBJECT_STILL_DISTANCE,
    tolerance: float = DEFAULT_TOLERANCE,
    vertical: object = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """3D curvature of the object's own trajectory (003 eq. 5, ``c_obj``).

    The object rests for most of a trial; its resting steps carry no
    direction, so they are labelled :data:`NO_FEATURE` (skipped by
    :func:`feature_counts`) instead of flooding the histogram with "none".
    Labels stay aligned with the steps, so slice or phase boundaries of the
    samples still apply.

    Parameters
    ----------
    points : ndarray, shape (n, 3), metres
        Object positions.
    center : array_like, shape (3,), optional
        Origin of the cylindrical coordinates; defaults to the first sample
        (where the object rests before the lift), so a straight lift is "up".
    still_distance : float
        Steps no longer than this (metres) are the object at rest.
    tolerance : float
        As in :func:`curvature_3d`.
    vertical : array_like, shape (3,)
        The up direction.

    Returns
    -------
    ndarray, shape (n - 1,), int64
        Indices into :data:`CURVATURE_3D`, or :data:`NO_FEATURE` for resting steps.

    Raises
    ------
    TrajectoryTooShort
        When there are fewer than 2 points.
    TaskError
        When an argument is not finite or of the wrong shape.
    """
    points = check_points(points)
    check_length(points, 2, "points", "an object curvature")
    origin = points[0] if center is None else center
    # Resting steps are removed here, so no step is "still" relative to the median.
    label = curvature_3d(points, origin, tolerance, still_fraction=0.0, vertical=vertical)
    resting = np.linalg.norm(np.diff(points, axis=0), axis=1) <= still_distance
    label[resting] = NO_FEATURE
    return label


def feature_counts(labels: np.ndarray, n_classes: int, boundaries: np.ndarray) -> np.ndarray:
    """Histogram of labels in every slice (the counts behind 000 eq. 16, 001 Table 1).

    Boundaries may index the *points* (as :func:`tasks.preprocess.slice_boundaries`
    returns) while there are fewer labels than points (one per step or
    triple): they are clipped to the number of labels, so label ``j`` counts
    in the slice holding point ``j``. Labels equal to :data:`NO_FEATURE` are
    skipped.

    Parameters
    ----------
    labels : ndarray, shape (m,), int
        Feature indices in ``[0, n_classes)`` or :data:`NO_FEATURE`.
    n_classes : int
        Number of feature classes (3 for 2D curvature, 9 for 3D, 2 for orientation).
    boundaries : ndarray, shape (k + 1,), int
        Non-decreasing slice boundaries starting at 0 or above.

    Returns
    -------
    ndarray, shape (k, n_classes), int64

    Raises
    ------
    TaskError
        When a label is outside ``[0, n_classes)`` (other than NO_FEATURE) or
        the boundaries are not non-decreasing non-negative integers.

    Examples
    --------
    >>> feature_counts(np.array([0, 2, 2, 1, 0]), 3, np.array([0, 3, 5]))
    array([[1, 0, 2],
           [1, 1, 0]])
    """
    labels = np.asarray(labels)
    if labels.ndim != 1 or (labels.size and not np.issubdtype(labels.dtype, np.integer)):
        raise TaskError(f"labels: expected a 1-D integer array, got {labels.dtype} {labels.shape}")
    valid = labels != NO_FEATURE
    if np.any((labels[valid] < 0) | (labels[valid] >= n_classes)):
        raise TaskError(f"labels: expected values in [0, {n_classes}) or {NO_FEATURE}")
    bounds = np.minimum(check_boundaries(boundaries, None), len(labels))
    counts = np.zeros((len(bounds) - 1, n_classes), dtype=np.int64)
    for k, (start, stop) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        part = labels[start:stop]
        counts[k] = np.bincount(part[part != NO_FEATURE], minlength=n_classes)
    return counts
