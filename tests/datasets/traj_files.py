"""Writing ``.traj`` files (and their ``.res``) for the tests: no command writes
them, the project only reads the FasTrak recordings (datasets.fastrak)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def write_traj(
    path: str | os.PathLike[str],
    positions: np.ndarray,
    rotations: np.ndarray,
    events: Sequence[Sequence[float]] | np.ndarray | None = None,
) -> None:
    """Write a ``.traj`` file (and ``<path>.res`` when ``events`` is given).

    Parameters
    ----------
    path : path-like
    positions : ndarray, shape (n, 3), metres
    rotations : ndarray, shape (n, 3, 3), rotation matrices
    events : array-like, shape (m, 3), optional
        Positions of the changes on the table, metres.

    Raises
    ------
    ValueError
        When the shapes do not match.
    """
    positions = np.asarray(positions, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    n = positions.shape[0]
    if positions.shape != (n, 3) or rotations.shape != (n, 3, 3):
        raise ValueError(
            "positions (n, 3) and rotations (n, 3, 3) expected, "
            f"got {positions.shape} and {rotations.shape}"
        )
    matrices = np.zeros((n, 4, 4))
    matrices[:, :3, :3] = rotations
    matrices[:, :3, 3] = positions
    matrices[:, 3, 3] = 1.0
    # 9 significant digits keep a round trip well below the tracker's resolution.
    samples = [
        "\n".join(" ".join(f"{v:.9g}" for v in row) for row in m) + "\n\n"
        for m in matrices.tolist()
    ]
    Path(path).write_text("".join(samples))
    if events is not None:
        points = np.asarray(events, dtype=float).reshape(-1, 3)
        Path(f"{os.fspath(path)}.res").write_text(
            "".join(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in points.tolist()))
