"""Grasp types learned from data-glove flexure (003 §4.3).

"After a learning stage by analyzing many observations of the same gesture
it is possible to know the degree of flexure for each finger for each grasp
type" (003 §4.3). A :class:`GraspTypeModel` learns one flexure prototype per
grasp type - the mean normalised flexure of the frames labelled with that
type, or, without labels, the centres of a seeded k-means - and labels each
new frame with its nearest prototype. The per-phase counts of these types
give ``P(H | G A)`` of the joint classifier (003 eq. 5).

Unsupervised types are numbered by increasing mean flexure, so type 0 is
the most open hand and the numbering does not depend on the k-means seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from datasets.fields import Fields
from tasks.curvature import feature_counts
from tasks.errors import NotFittedError, TaskError

#: How raw flexure is normalised before the prototypes are compared.
#: ``"range"``: raw / 255 (keeps the degree of flexure, low / medium / high);
#: ``"unit"``: each frame scaled to unit length (the hand shape, whatever the
#: overall flexion).
NORMALIZATIONS = ("range", "unit")

#: Largest raw CyberGlove value (docs/formats.md#device-logs: integers 0-255).
RAW_MAX = 255.0

#: Version of the dictionary written by :meth:`GraspTypeModel.to_dict`.
FORMAT_VERSION = 1


class GraspTypeModel:
    """Nearest-prototype grasp types of glove flexure.

    Parameters
    ----------
    n_types : int
        Number of types learned without labels (ignored when ``fit`` gets
        labels: there is one type per distinct label).
    normalization : {"range", "unit"}
        See :data:`NORMALIZATIONS`.
    n_init : int
        k-means restarts; the one with the smallest within-cluster sum of
        squares is kept.
    max_iter : int
        Lloyd iterations per restart.
    seed : int
        Seed of the k-means++ initialisation.

    Attributes
    ----------
    prototypes_ : ndarray, shape (n_types_, sensors)
        Normalised flexure of each type.
    type_names_ : tuple of str
        Name of each type: the labels (sorted) or ``"type-0"``, ``"type-1"``, ...
    """

    def __init__(
        self,
        n_types: int = 4,
        *,
        normalization: str = "range",
        n_init: int = 5,
        max_iter: int = 100,
        seed: int = 0,
    ) -> None:
        self.n_types = n_types
        self.normalization = normalization
        self.n_init = n_init
        self.max_iter = max_iter
        self.seed = seed

    def _normalise(self, raw_frames: object, n_sensors: int | None = None) -> np.ndarray:
        frames = np.asarray(raw_frames, dtype=float)
        if frames.ndim != 2 or frames.shape[0] == 0 or not np.all(np.isfinite(frames)):
            raise TaskError(
                f"raw_frames: expected a finite non-empty (m, sensors) array, got {frames.shape}"
            )
        if n_sensors is not None and frames.shape[1] != n_sensors:
            raise TaskError(
                f"raw_frames: expected {n_sensors} sensors as at fit, got {frames.shape[1]}"
            )
        if self.normalization == "range":
            return frames / RAW_MAX
        if self.normalization == "unit":
            norm = np.linalg.norm(frames, axis=1, keepdims=True)
            return np.divide(frames, norm, out=np.zeros_like(frames), where=norm > 0)
        raise TaskError(
            f"normalization: expected one of {NORMALIZATIONS}, got {self.normalization!r}"
        )

    def fit(self, raw_frames: np.ndarray, labels: Sequence[str] | None = None) -> GraspTypeModel:
        """Learn the prototypes.

        Parameters
        ----------
        raw_frames : ndarray, shape (m, sensors)
            Raw flexure, 0-255 (docs/formats.md#device-logs).
        labels : sequence of str, length m, optional
            Grasp type of each frame (e.g. ``"top"`` / ``"side"``, or
            ``"low"`` / ``"medium"`` / ``"high"`` flexion). Without labels the
            types are learned by k-means.

        Returns
        -------
        GraspTypeModel
            ``self``.

        Raises
        ------
        TaskError
            When the frames are not a finite 2-D array, the labels do not
            match them, or there are fewer distinct frames than ``n_types``.
        """
        frames = self._normalise(raw_frames)
        if labels is not None:
            names = np.asarray(labels, dtype=str)
            if names.shape != (len(frames),):
                raise TaskError(
                    f"labels: expected {len(frames)} labels, one per frame, got {names.shape}"
                )
            self.type_names_ = tuple(str(n) for n in np.unique(names))
            self.prototypes_ = np.stack([frames[names == n].mean(axis=0) for n in self.type_names_])
            return self
        if self.n_types < 1 or len(np.unique(frames, axis=0)) < self.n_types:
            raise TaskError(
                f"raw_frames: needed at least n_types={self.n_types} distinct frames, "
                f"given {len(np.unique(frames, axis=0))}"
            )
        centres = _kmeans(frames, self.n_types, self.n_init, self.max_iter, self.seed)
        self.prototypes_ = centres[np.argsort(centres.mean(axis=1), kind="stable")]
        self.type_names_ = tuple(f"type-{i}" for i in range(self.n_types))
        return self

    def _check_fitted(self) -> np.ndarray:
        if not hasattr(self, "prototypes_"):
            raise NotFittedError("GraspTypeModel", "fit() or from_dict()")
        prototypes: np.ndarray = self.prototypes_
        return prototypes

    def predict(self, raw_frames: np.ndarray) -> np.ndarray:
        """Nearest prototype of every frame.

        Parameters
        ----------
        raw_frames : ndarray, shape (m, sensors)
            Raw flexure, as at fit.

        Returns
        -------
        ndarray, shape (m,), int64
            Indices into ``type_names_``.

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        TaskError
            When the frames are not finite or have another sensor count.
        """
        prototypes = self._check_fitted()
        frames = self._normalise(raw_frames, prototypes.shape[1])
        return _nearest(frames, prototypes)

    def counts(self, raw_frames: np.ndarray, boundaries: np.ndarray) -> np.ndarray:
        """Grasp-type counts per phase or slice, ``(k, n_types_)`` (for ``P(H | G A)``).

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        TaskError
            As :meth:`predict` and :func:`tasks.curvature.feature_counts`.
        """
        return feature_counts(self.predict(raw_frames), len(self.type_names_), boundaries)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dictionary of parameters and prototypes.

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        """
        prototypes = self._check_fitted()
        return {
            "kind": "grasp-types",
            "version": FORMAT_VERSION,
            "n_types": self.n_types,
            "normalization": self.normalization,
            "n_init": self.n_init,
            "max_iter": self.max_iter,
            "seed": self.seed,
            "type_names": list(self.type_names_),
            "prototypes": prototypes.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "grasp_model"
                  ) -> GraspTypeModel:
        """Rebuild a fitted model from :meth:`to_dict` output, every field checked
        (``source`` and ``where``, the dotted place in the file, name it in messages).

        Raises
        ------
        TaskError
            When a field is missing, of the wrong type, range or shape, or the
            version is unknown.
        """
        fields = Fields(data, source, where, TaskError)
        fields.text("kind", ("grasp-types",))
        fields.integer("version", FORMAT_VERSION, FORMAT_VERSION)
        model = cls(
            fields.integer("n_types", 1),
            normalization=fields.text("normalization", NORMALIZATIONS),
            n_init=fields.integer("n_init", 1),
            max_iter=fields.integer("max_iter", 1),
            seed=fields.integer("seed", 0),
        )
        names = fields.names("type_names", 1)
        model.type_names_ = names
        model.prototypes_ = fields.array("prototypes", (len(names), None), 0)
        if model.prototypes_.shape[1] == 0:
            fields.fail("prototypes", "one value per glove sensor", "empty rows")
        return model


def _nearest(frames: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Index of the nearest centre of every frame (squared Euclidean distance)."""
    squared = ((frames[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
    return np.argmin(squared, axis=1).astype(np.int64)


def _kmeans(
    frames: np.ndarray, k: int, n_init: int, max_iter: int, seed: int
) -> np.ndarray:
    """Lloyd's k-means with k-means++ seeding; the best of ``n_init`` restarts."""
    rng = np.random.default_rng(seed)
    best, best_inertia = frames[:k], np.inf
    for _ in range(max(n_init, 1)):
        centres = _kmeans_plus_plus(frames, k, rng)
        for _ in range(max_iter):
            assign = _nearest(frames, centres)
            moved = np.stack(
                [frames[assign == c].mean(axis=0) if np.any(assign == c) else centres[c]
                 for c in range(k)]
            )
            if np.allclose(moved, centres):
                break
            centres = moved
        inertia = float(((frames - centres[_nearest(frames, centres)]) ** 2).sum())
        if inertia < best_inertia:
            best, best_inertia = centres, inertia
    return best


def _kmeans_plus_plus(frames: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding: each new centre drawn with probability ~ squared distance."""
    centres = [frames[rng.integers(len(frames))]]
    for _ in range(1, k):
        squared = ((frames[:, None, :] - np.array(centres)[None]) ** 2).sum(axis=2).min(axis=1)
        total = squared.sum()
        if total <= 0:
            centres.append(frames[rng.integers(len(frames))])
            continue
        centres.append(frames[rng.choice(len(frames), p=squared / total)])
    return np.array(centres)
