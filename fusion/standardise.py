"""The standardisation the sequence, state and logistic models share.

Each model learns, from its training vectors, a per-coordinate mean and
spread and judges every vector in those units; a coordinate that never
varies in training (spread below 1e-9) keeps unit scale instead of a
division by zero.
"""

from __future__ import annotations

import numpy as np

__all__ = ["standardisation"]


def standardisation(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-coordinate mean and scale of training vectors along axis 0.

    Parameters
    ----------
    x : ndarray, shape (m, ...)

    Returns
    -------
    mean, scale : ndarray, shape x.shape[1:]
        ``(x - mean) / scale`` is the standardised vector; ``scale`` is the
        standard deviation, or 1 where it is below 1e-9.
    """
    spread = x.std(axis=0)
    return x.mean(axis=0), np.where(spread > 1e-9, spread, 1.0)
