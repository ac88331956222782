"""Grip aperture (001 §IV.C): the thumb-index fingertip distance.

The hand opens while it reaches, closes on the object and opens again to
release; the aperture's maximum marks the pre-shaping of the hand (001 §IV.C,
Jeannerod). The steps read it as a feature (:mod:`tasks.steps`).
"""

from __future__ import annotations

import numpy as np

from tasks._checks import check_points
from tasks.errors import TaskError


def grip_aperture(thumb: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Thumb-index fingertip distance per sample (001 §IV.C).

    Parameters
    ----------
    thumb, index : ndarray, shape (n, 3)
        Fingertip positions, length unit L.

    Returns
    -------
    ndarray, shape (n,), L

    Raises
    ------
    TaskError
        When the arrays are not finite ``(n, 3)`` arrays of equal shape.
    """
    thumb = check_points(thumb, "thumb")
    index = check_points(index, "index")
    if thumb.shape != index.shape:
        raise TaskError(f"thumb, index: expected equal shapes, got {thumb.shape}, {index.shape}")
    return np.linalg.norm(index - thumb, axis=1)
