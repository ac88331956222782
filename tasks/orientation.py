"""Hand orientation: the hand plane against the vertical, top or side (000 §IV.C).

With fingertip sensors the hand plane passes through the index, middle and
ring fingertips, "the three parallel fingers that usually remain parallel"
(000 §IV.C); with a single 6DoF wrist sensor the sensor's own orientation
stands in for the hand (docs/design.md#methods). A hand whose palm normal is close to the
vertical (either sign: palm down or up) approaches from the top, otherwise
from the side.
"""

from __future__ import annotations

import numpy as np

from datasets.rotations import quaternion_to_matrix
from tasks._checks import check_length, check_points
from tasks.errors import TaskError

#: Orientation classes, in label order.
ORIENTATIONS = ("top", "side")

#: Largest angle (degrees) between the palm normal line and the vertical
#: that still counts as a top grasp: halfway between palm down and palm sideways.
DEFAULT_THRESHOLD_DEG = 45.0

#: Cross products shorter than this (squared length units) mean collinear tips.
_DEGENERATE_AREA = 1e-18


def _check_direction(value: object, name: str) -> np.ndarray:
    vector = np.asarray(value, dtype=float)
    norm = float(np.linalg.norm(vector)) if vector.shape == (3,) else 0.0
    if not np.isfinite(norm) or norm == 0.0:
        raise TaskError(f"{name}: expected a non-zero finite 3-vector, got {value!r}")
    return vector / norm


def hand_plane_normal(index: np.ndarray, middle: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Unit normal of the plane through the index, middle and ring fingertips (000 §IV.C).

    ``n = (middle - index) x (ring - index) / |...|``. The fixed finger order
    gives every sample of a hand the same side of the plane (for a right
    hand, pointing out of the back of the fingers), so the sign is
    consistent along a trial. Samples whose tips are collinear take the
    normal of the nearest earlier valid sample (the first valid one for a
    leading run).

    Parameters
    ----------
    index, middle, ring : ndarray, shape (n, 3)
        Fingertip positions, same units and frame.

    Returns
    -------
    ndarray, shape (n, 3)
        Unit normals.

    Raises
    ------
    TrajectoryTooShort
        When there are no samples.
    TaskError
        When the arrays differ in shape or are not finite, or the tips are
        collinear in every sample.

    Examples
    --------
    >>> hand_plane_normal(np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]),
    ...                   np.array([[0.0, 1, 0]]))
    array([[0., 0., 1.]])
    """
    index = check_points(index, "index")
    middle = check_points(middle, "middle")
    ring = check_points(ring, "ring")
    if not index.shape == middle.shape == ring.shape:
        raise TaskError(
            f"index, middle, ring: expected equal shapes, got "
            f"{index.shape}, {middle.shape}, {ring.shape}"
        )
    check_length(index, 1, "index", "a hand plane")
    normal = np.cross(middle - index, ring - index)
    norm = np.linalg.norm(normal, axis=1)
    valid = norm**2 > _DEGENERATE_AREA
    if not np.any(valid):
        raise TaskError("index, middle, ring: fingertips are collinear in every sample")
    # Forward fill: each sample uses the last valid sample at or before it.
    source = np.maximum.accumulate(np.where(valid, np.arange(len(valid)), -1))
    source[source < 0] = int(np.argmax(valid))
    return normal[source] / norm[source, None]


def orientation_classes(
    normals: np.ndarray,
    vertical: object = (0.0, 0.0, 1.0),
    threshold_deg: float = DEFAULT_THRESHOLD_DEG,
) -> np.ndarray:
    """Top or side per sample from palm normals (000 §IV.C).

    Parameters
    ----------
    normals : ndarray, shape (n, 3)
        Palm normals (need not be unit length).
    vertical : array_like, shape (3,)
        The up direction of the frame (z in the session frame).
    threshold_deg : float
        A normal within this angle of the vertical line, pointing up or
        down, is *top*; anything else is *side*.

    Returns
    -------
    ndarray, shape (n,), int64
        Indices into :data:`ORIENTATIONS`.

    Raises
    ------
    TaskError
        When the arrays are not finite or of the wrong shape, a normal is
        zero, or ``threshold_deg`` is outside [0, 90].
    """
    normals = check_points(normals, "normals")
    up = _check_direction(vertical, "vertical")
    if not 0.0 <= threshold_deg <= 90.0:
        raise TaskError(f"threshold_deg: expected a value in [0, 90], got {threshold_deg}")
    length = np.linalg.norm(normals, axis=1)
    if np.any(length == 0):
        raise TaskError("normals: expected non-zero vectors, found a zero row")
    cosine = np.abs(normals @ up) / length
    side = cosine < np.cos(np.radians(threshold_deg))
    return side.astype(np.int64)  # 0 = top, 1 = side


def sensor_orientation_classes(
    quaternions: np.ndarray,
    axis: object = (0.0, 0.0, 1.0),
    vertical: object = (0.0, 0.0, 1.0),
    threshold_deg: float = DEFAULT_THRESHOLD_DEG,
) -> np.ndarray:
    """Top or side per sample from one 6DoF wrist sensor's orientation (docs/design.md#methods).

    The palm normal is the sensor axis ``axis`` (in the sensor's own frame)
    rotated into the world frame, ``n = R(q) @ axis``; then as
    :func:`orientation_classes`.

    Parameters
    ----------
    quaternions : ndarray, shape (n, 4)
        Sensor orientations ``(w, x, y, z)`` (normalised here).
    axis : array_like, shape (3,)
        The sensor axis that stands for the palm normal; depends on how the
        sensor is strapped to the wrist.
    vertical : array_like, shape (3,)
        The up direction of the world frame.
    threshold_deg : float
        As in :func:`orientation_classes`.

    Returns
    -------
    ndarray, shape (n,), int64
        Indices into :data:`ORIENTATIONS`.

    Raises
    ------
    TaskError
        When the quaternions are not a finite non-zero ``(n, 4)`` array or an
        argument is invalid.
    """
    q = np.asarray(quaternions, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4 or not np.all(np.isfinite(q)):
        raise TaskError(f"quaternions: expected a finite array of shape (n, 4), got {q.shape}")
    if np.any(np.linalg.norm(q, axis=1) == 0):
        raise TaskError("quaternions: expected non-zero rows, found a zero quaternion")
    palm = _check_direction(axis, "axis")
    normals = quaternion_to_matrix(q) @ palm
    return orientation_classes(normals, vertical, threshold_deg)
