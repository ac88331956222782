"""The peer baseline: 1-nearest-neighbour on resampled trajectories (Euclidean).

Generic peers classify the wrist trajectories of the hand-polhemus dataset by
resampling each one to 100 points by time index and taking the label of the
nearest training trajectory under the Euclidean distance of the stacked
points (they also report dynamic time warping, 0.985 against Euclidean's 0.991
on these folds). This module reproduces the Euclidean peer so ``prehension
evaluate`` can report it on the same folds as the paper methods.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fusion.errors import FusionError, NotFittedError

DEFAULT_POINTS = 100
"""Points per resampled trajectory (the peers' choice)."""


def check_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    """Coerce a trajectory to a finite float64 array of shape (n, d), n >= 2.

    Raises
    ------
    FusionError
        Otherwise.
    """
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < 2 or array.shape[1] == 0:
        raise FusionError(f"{name}: expected shape (n >= 2, d), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise FusionError(f"{name}: expected finite coordinates")
    return array


def resample(points: np.ndarray, n_points: int = DEFAULT_POINTS) -> np.ndarray:
    """Linear resampling of a trajectory to ``n_points`` by sample index, as the peers
    did (for a constant-rate recording the same as by time).

    Parameters
    ----------
    points : ndarray, shape (n, d)
        Positions (any unit).
    n_points : int, default 100

    Returns
    -------
    ndarray, shape (n_points, d)
        First and last points are kept exactly.

    Raises
    ------
    FusionError
        If ``points`` has fewer than 2 rows, or ``n_points < 2``.
    """
    array = check_points(points)
    if n_points < 2:
        raise FusionError(f"n_points: expected at least 2, got {n_points}")
    source = np.arange(array.shape[0], dtype=np.float64)
    target = np.linspace(source[0], source[-1], n_points)
    return np.stack([np.interp(target, source, array[:, k]) for k in range(array.shape[1])], axis=1)


def on_time_grid(t: np.ndarray, points: np.ndarray, dt: float, n_points: int) -> np.ndarray:
    """A trajectory at ``n_points`` instants ``t[0] + j * dt``, the last sample held after its end.

    What a peer that does not know the trial's length sees: absolute time is
    kept, and a prefix is padded by holding its last sample (so neither the
    fraction seen nor the total length is given).

    Parameters
    ----------
    t : ndarray, shape (n,), seconds, increasing
    points : ndarray, shape (n, d)
    dt : float, seconds
    n_points : int

    Returns
    -------
    ndarray, shape (n_points, d)
    """
    array = check_points(points)
    grid = float(t[0]) + dt * np.arange(n_points)
    # np.interp holds the end values outside the samples' range
    return np.stack([np.interp(grid, t, array[:, k]) for k in range(array.shape[1])], axis=1)


def euclidean_distances(queries: np.ndarray, references: np.ndarray) -> np.ndarray:
    """Euclidean distance between the stacked points of every query and reference.

    Parameters
    ----------
    queries : ndarray, shape (q, n, d)
    references : ndarray, shape (r, n, d)

    Returns
    -------
    ndarray, shape (q, r)
    """
    left = np.asarray(queries, dtype=np.float64).reshape(len(queries), -1)
    right = np.asarray(references, dtype=np.float64).reshape(len(references), -1)
    if left.shape[1] != right.shape[1]:
        raise FusionError(
            f"queries, references: expected the same number of points, got {left.shape[1]} "
            f"and {right.shape[1]} coordinates"
        )
    squared = (left**2).sum(1)[:, None] + (right**2).sum(1)[None, :] - 2.0 * left @ right.T
    return np.sqrt(np.maximum(squared, 0.0))


class NearestNeighbour:
    """1-nearest-neighbour classifier of trajectories (the peer baseline).

    Parameters
    ----------
    n_points : int, default 100
        Each trajectory is resampled to this many points by sample index.

    Attributes
    ----------
    references_ : ndarray, shape (n_train, n_points, d)
        Resampled training trajectories.
    labels_ : tuple of str
    classes_ : tuple of str
    """

    def __init__(self, n_points: int = DEFAULT_POINTS) -> None:
        self.n_points = n_points

    def _prepare(self, trajectories: Sequence[np.ndarray], name: str) -> np.ndarray:
        prepared = [resample(check_points(points, f"{name}[{k}]"), self.n_points)
                    for k, points in enumerate(trajectories)]
        if not prepared:
            raise FusionError(f"{name}: expected at least one trajectory")
        dims = {p.shape[1] for p in prepared}
        if len(dims) != 1:
            raise FusionError(f"{name}: expected trajectories of one dimension, got {sorted(dims)}")
        return np.stack(prepared)

    def fit(self, trajectories: Sequence[np.ndarray], labels: Sequence[str]) -> NearestNeighbour:
        """Store the resampled training trajectories.

        Parameters
        ----------
        trajectories : sequence of ndarray, each shape (n_k, d)
            Positions sampled at a constant rate.
        labels : sequence of str

        Returns
        -------
        self

        Raises
        ------
        FusionError
            On a bad trajectory or a label count that does not match.
        """
        references = self._prepare(trajectories, "trajectories")
        names = tuple(str(label) for label in labels)
        if len(names) != len(references):
            raise FusionError(
                f"labels: expected one label per trajectory ({len(references)}), got {len(names)}"
            )
        self.references_ = references
        self.labels_ = names
        self.classes_ = tuple(sorted(set(names)))
        return self

    def distances(self, trajectories: Sequence[np.ndarray]) -> np.ndarray:
        """Distance of each trajectory to each training trajectory; shape (q, n_train).

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        FusionError
            If the trajectories' dimension differs from the training data.
        """
        references = getattr(self, "references_", None)
        if references is None:
            raise NotFittedError(type(self).__name__)
        queries = self._prepare(trajectories, "trajectories")
        if queries.shape[2] != references.shape[2]:
            raise FusionError(
                f"trajectories: expected {references.shape[2]}-d points like the training data, "
                f"got {queries.shape[2]}-d"
            )
        return euclidean_distances(queries, references)

    def predict(self, trajectories: Sequence[np.ndarray]) -> list[str]:
        """Label of the nearest training trajectory for each trajectory.

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        FusionError
            On a bad trajectory.
        """
        nearest = np.argmin(self.distances(trajectories), axis=1)
        return [self.labels_[k] for k in nearest]
