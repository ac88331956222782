"""Rotation conversions used at import: Euler angles, matrices, quaternions.

Quaternions are ``(w, x, y, z)``, unit norm, ``w >= 0``. All functions are
vectorised over leading axes.
"""

from __future__ import annotations

import numpy as np


def euler_zyx_to_quaternion(degrees: np.ndarray) -> np.ndarray:
    """Azimuth, elevation, roll (Z-Y'-X'' intrinsic, degrees) to quaternions.

    Parameters
    ----------
    degrees : ndarray, shape (..., 3)
        Azimuth (about z), elevation (about the new y), roll (about the new x).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.

    Examples
    --------
    >>> euler_zyx_to_quaternion(np.array([90.0, 0.0, 0.0])).round(4)
    array([0.7071, 0.    , 0.    , 0.7071])
    """
    half = np.radians(np.asarray(degrees, dtype=float)) / 2.0
    cz, sz = np.cos(half[..., 0]), np.sin(half[..., 0])
    cy, sy = np.cos(half[..., 1]), np.sin(half[..., 1])
    cx, sx = np.cos(half[..., 2]), np.sin(half[..., 2])
    q = np.stack(
        [
            cz * cy * cx + sz * sy * sx,
            cz * cy * sx - sz * sy * cx,
            cz * sy * cx + sz * cy * sx,
            sz * cy * cx - cz * sy * sx,
        ],
        axis=-1,
    )
    return canonical_quaternion(q)


def quaternion_to_euler_zyx(q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_zyx_to_quaternion`: degrees ``(azimuth, elevation, roll)``."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    azimuth = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    elevation = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return np.degrees(np.stack([azimuth, elevation, roll], axis=-1))


def canonical_quaternion(q: np.ndarray) -> np.ndarray:
    """Normalise quaternions and make ``w >= 0`` (q and -q are the same rotation)."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    q = q / np.where(norm > 0, norm, 1.0)
    return np.where(q[..., :1] < 0, -q, q)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` to rotation matrices ``(..., 3, 3)``."""
    q = canonical_quaternion(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` to unit quaternions ``(..., 4)``.

    Uses Shepperd's method, choosing per matrix the best-conditioned branch, so
    it is stable for half turns; matrices that are slightly non-orthonormal (as
    printed in a ``.traj`` file) give the nearest rotation's quaternion closely.
    """
    m = np.asarray(m, dtype=float)
    flat = m.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    tr = flat[:, 0, 0] + flat[:, 1, 1] + flat[:, 2, 2]
    diag = np.stack([flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], axis=1)
    choice = np.where(tr > diag.max(axis=1), 3, diag.argmax(axis=1))
    for branch in range(4):
        sel = choice == branch
        if not sel.any():
            continue
        r = flat[sel]
        if branch == 3:
            s = np.sqrt(np.maximum(1.0 + tr[sel], 1e-12)) * 2
            out[sel] = np.stack(
                [0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                 (r[:, 1, 0] - r[:, 0, 1]) / s], axis=1)
        else:
            i, j, k = branch, (branch + 1) % 3, (branch + 2) % 3
            s = np.sqrt(np.maximum(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k], 1e-12)) * 2
            q = np.empty((r.shape[0], 4))
            q[:, 0] = (r[:, k, j] - r[:, j, k]) / s
            q[:, 1 + i] = 0.25 * s
            q[:, 1 + j] = (r[:, j, i] + r[:, i, j]) / s
            q[:, 1 + k] = (r[:, k, i] + r[:, i, k]) / s
            out[sel] = q
    return canonical_quaternion(out.reshape(m.shape[:-2] + (4,)))


def polhemus_to_session_position(p: np.ndarray) -> np.ndarray:
    """Positions in the Polhemus frame ``(..., 3)`` to the session frame (z up)."""
    return np.asarray(p, dtype=float) * np.array([1.0, -1.0, -1.0])


def polhemus_to_session_quaternion(q: np.ndarray) -> np.ndarray:
    """Orientations in the Polhemus frame to the session frame.

    R_s = C R_p C^T with C = diag(1, -1, -1), which for a quaternion flips the
    signs of its y and z components.
    """
    return canonical_quaternion(np.asarray(q, dtype=float) * np.array([1.0, 1.0, -1.0, -1.0]))
