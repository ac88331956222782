"""Nearest-neighbour evidence of the motion's current state.

An online recogniser must judge a trial from any prefix, without knowing how
much of it is still to come. This model learns from prefixes of every length:
each training trial contributes the state of its motion at the end of every
step (:data:`tasks.steps.DESCRIPTOR_NAMES`: elapsed time, where the hand is
and how it moves, the stops so far...), and a new state is judged by the
classes of its ``k`` nearest training states in standardised units,

    p(s | c)  ∝  (n_c(s) + laplace) / N_c

where ``n_c(s)`` counts the neighbours of class ``c`` and ``N_c`` the
training states of class ``c`` (a class with longer trials has more states,
which must not count as evidence). Elapsed time is one of the coordinates,
so a state is compared with states seen at about the same moment of other
trials, whatever fraction of them that was.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from datasets.fields import Fields
from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.standardise import standardisation

__all__ = ["MAX_STATES", "StateNeighbours"]

#: Most training states kept: above it, an evenly spaced subsample of them (in
#: trial order, so every trial and class keeps its share). It bounds the cost of
#: a judgement, which grows with the states; the real FasTrak model, trained on
#: all 330 files, has 6,631, and 1,000 simulated multimodal sessions (each seen
#: whole and every 0.25 s) about 29,000.
MAX_STATES = 10_000

#: Distances computed at once, queries x states (32 MB of float64), for queries
#: judged in blocks of rows.
_BLOCK = 1 << 22


class StateNeighbours:
    """k-nearest-neighbour likelihood of a motion state, learned from every prefix.

    Parameters
    ----------
    k : int, default 25
        Neighbours counted. Measured on the real FasTrak cut files
        leaving one user out (``benchmarks/RESULTS.md``, "Online steps"):
        10, 25 and 50 were within 0.01 of each other, 25 the best at 20 %.
    laplace : float, default 1.0
        Pseudo-count added to every class's neighbour count, so that no
        state is impossible for a class.

    Attributes
    ----------
    classes_ : tuple of str
    states_ : ndarray, shape (m, d)
        Standardised training states.
    labels_ : ndarray, shape (m,), int
    mean_, scale_ : ndarray, shape (d,)
    class_states_ : ndarray, shape (n_classes,)
        Training states per class.
    """

    def __init__(self, k: int = 25, laplace: float = 1.0) -> None:
        self.k = k
        self.laplace = laplace

    def fit(self, states: np.ndarray, labels: Sequence[str]) -> StateNeighbours:
        """Keep the standardised states of the training prefixes (at most
        :data:`MAX_STATES`, evenly spaced, when there are more).

        Parameters
        ----------
        states : ndarray, shape (m, d)
        labels : sequence of str, one per state

        Returns
        -------
        self
        """
        x = np.asarray(states, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != len(labels) or x.shape[0] < 2:
            raise FusionError(
                f"states: expected shape (m >= 2, d) with one label per state, got {x.shape} "
                f"and {len(labels)} labels"
            )
        if self.k < 1 or self.laplace <= 0:
            raise FusionError(f"k, laplace: expected k >= 1 and laplace > 0, got {self.k}, "
                              f"{self.laplace}")
        names = [str(v) for v in labels]
        self.classes_ = tuple(sorted(set(names)))
        self.labels_ = np.array([self.classes_.index(v) for v in names], dtype=np.int64)
        if len(x) > MAX_STATES:
            keep = np.round(np.linspace(0, len(x) - 1, MAX_STATES)).astype(np.int64)
            x, self.labels_ = x[keep], self.labels_[keep]
        self.mean_, self.scale_ = standardisation(x)
        self.states_ = (x - self.mean_) / self.scale_
        self._norms = np.einsum("ij,ij->i", self.states_, self.states_)
        self.class_states_ = np.bincount(self.labels_, minlength=len(self.classes_))
        return self

    def _check(self) -> None:
        if not hasattr(self, "states_"):
            raise NotFittedError(type(self).__name__)

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        """``log p(s | c)`` of each state, up to a constant shared by the classes.

        Parameters
        ----------
        states : ndarray, shape (q, d)

        Returns
        -------
        ndarray, shape (q, n_classes)
        """
        self._check()
        z = (np.asarray(states, dtype=np.float64) - self.mean_) / self.scale_
        if z.ndim != 2 or z.shape[1] != self.mean_.shape[0]:
            raise FusionError(f"states: expected shape (q, {self.mean_.shape[0]}), got {z.shape}")
        if len(z) == 0:
            return np.zeros((0, len(self.classes_)))
        ref = self.states_
        k = min(self.k, ref.shape[0])
        rows = max(1, _BLOCK // ref.shape[0])
        nearest = np.empty((len(z), k), dtype=np.int64)
        for lo in range(0, len(z), rows):
            block = z[lo : lo + rows]
            # |a - b|^2 = |a|^2 + |b|^2 - 2 a.b: one matrix product for every state
            # (the training states' |b|^2 is kept from fit: a step in progress is
            # one state, for which recomputing it cost as much as the product)
            d2 = (np.einsum("ij,ij->i", block, block)[:, None] + self._norms[None, :]
                  - 2.0 * (block @ ref.T))
            nearest[lo : lo + rows] = np.argpartition(d2, k - 1, axis=1)[:, :k]
        votes = self.labels_[nearest]
        counts = np.stack([(votes == c).sum(axis=1) for c in range(len(self.classes_))], axis=1)
        return np.asarray(np.log((counts + self.laplace) / self.class_states_[None, :]))

    def to_dict(self) -> dict[str, Any]:
        self._check()
        return {
            "k": self.k,
            "laplace": self.laplace,
            "classes": list(self.classes_),
            "labels": self.labels_.tolist(),
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "states": self.states_.round(6).tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "neighbours"
                  ) -> StateNeighbours:
        """Rebuild a fitted model from :meth:`to_dict` output (``where``: its
        dotted place in the file, for the messages).

        Raises
        ------
        ModelMismatchError
            A field missing, of the wrong type, range or shape, or a class
            without states.
        """
        fields = Fields(data, source, where, ModelMismatchError)
        model = cls(fields.integer("k", 1), fields.number("laplace", 0, low_open=True))
        model.classes_ = fields.names("classes", 2)
        model.states_ = fields.array("states", (None, None))
        m, dims = model.states_.shape
        if m < 2 or dims == 0:
            fields.fail("states", "states x values, at least 2 states",
                        f"shape {model.states_.shape}")
        model.labels_ = fields.array("labels", (m,), 0, len(model.classes_) - 1, integer=True)
        model.mean_ = fields.array("mean", (dims,))
        model.scale_ = fields.array("scale", (dims,), 0, low_open=True)
        model._norms = np.einsum("ij,ij->i", model.states_, model.states_)
        model.class_states_ = np.bincount(model.labels_, minlength=len(model.classes_))
        if np.any(model.class_states_ == 0):
            fields.fail("labels", "at least one state of every class", model.labels_.tolist())
        return model
