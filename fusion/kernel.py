"""Kernel class-conditional density of a trial's step descriptors.

The learning tables (000 eq. 18) treat the steps of a trial as independent
given the class and keep one mode per class. Real demonstrations are
multi-modal - subjects start from different places, objects stand in
different spots - and consecutive steps are strongly dependent. This model
keeps every training trial: the density of the descriptors seen so far,
``x_1..k``, under class ``c`` is a Gaussian-kernel mixture over the class's
training trials,

    p(x_1..k | c) = mean_i  N(x_1..k ; x^i_1..k, h^2 I)       (standardised units)

and the evidence of step ``k`` is the chain-rule increment
``log p(x_1..k | c) - log p(x_1..k-1 | c)``. Fed to
:class:`fusion.bayes.RecursiveBayes`, whose posterior of step k is the prior of
step k+1 (000 eq. 19-20), the recursion is then exact Bayes rather than naive
Bayes. The bandwidth ``h`` is chosen on the training trials by leave-one-out
likelihood - leave-one-*subject*-out when the trials' subjects are given, so
that the width suits a new person rather than another trial of a known one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from datasets.fields import Fields
from fusion.bayes import logsumexp
from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.standardise import standardisation

#: Bandwidths (in standard deviations per dimension) tried by :meth:`KernelSequenceModel.fit`.
#: Measured (pipeline.train, default method, target task): leave-one-out chooses 0.25
#: on the 330 real FasTrak trajectories, 0.4 on 12 simulated sessions (seed 3) and
#: 0.15, the grid's lower end, on 24 and 48 (seeds 3 and 7); a lower grid is not measured.
BANDWIDTH_GRID = (0.15, 0.25, 0.4, 0.6, 0.9, 1.3)


class KernelSequenceModel:
    """Gaussian-kernel density over the descriptors of the first k steps.

    Parameters
    ----------
    bandwidth : float or None, default None
        Kernel width in pooled standard deviations; None chooses it from
        :data:`BANDWIDTH_GRID` by leave-one-out log-likelihood of the true class.

    Attributes
    ----------
    classes_ : tuple of str
    references_ : ndarray, shape (n_trials, n_steps, d)
        Standardised training descriptors.
    labels_ : ndarray, shape (n_trials,), int
    mean_, scale_ : ndarray, shape (n_steps, d)
        Standardisation per step and dimension.
    bandwidth_ : float
    """

    def __init__(self, bandwidth: float | None = None) -> None:
        self.bandwidth = bandwidth

    def fit(
        self, descriptors: np.ndarray, labels: Sequence[str],
        groups: Sequence[str] | None = None,
    ) -> KernelSequenceModel:
        """Keep the standardised training trials and choose the bandwidth.

        Parameters
        ----------
        descriptors : ndarray, shape (n_trials, n_steps, d)
        labels : sequence of str
        groups : sequence of str, optional
            Subject of each trial: the bandwidth is then chosen leaving out all
            trials of the same subject (when there are at least two subjects).

        Returns
        -------
        self
        """
        x = np.asarray(descriptors, dtype=np.float64)
        if x.ndim != 3 or x.shape[0] != len(labels) or x.shape[0] < 2:
            raise FusionError(
                f"descriptors: expected shape (n_trials >= 2, n_steps, d) with one label per "
                f"trial, got {x.shape} and {len(labels)} labels"
            )
        names = [str(v) for v in labels]
        self.classes_ = tuple(sorted(set(names)))
        self.labels_ = np.array([self.classes_.index(v) for v in names])
        self.mean_, self.scale_ = standardisation(x)
        self.references_ = (x - self.mean_) / self.scale_
        if self.bandwidth is not None:
            self.bandwidth_ = float(self.bandwidth)
        else:
            self.bandwidth_ = self._choose_bandwidth(groups)
        return self

    def _choose_bandwidth(self, groups: Sequence[str] | None) -> float:
        ref = self.references_.reshape(len(self.references_), -1)
        # |a - b|^2 = |a|^2 + |b|^2 - 2 a.b: n x n memory, not n x n x dims
        sq = np.einsum("ij,ij->i", ref, ref)
        d2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * (ref @ ref.T), 0.0)
        np.fill_diagonal(d2, np.inf)
        if groups is not None and len(set(groups)) >= 2:
            g = np.asarray([str(v) for v in groups])
            d2[g[:, None] == g[None, :]] = np.inf
        # a trial whose class has no other (unmasked) trial cannot be scored
        scorable = np.array([np.isfinite(d2[i, self.labels_ == self.labels_[i]]).any()
                             for i in range(len(ref))])
        dims = ref.shape[1]
        best, best_h = -np.inf, BANDWIDTH_GRID[0]
        for h in BANDWIDTH_GRID:
            log_k = -d2 / (2.0 * h * h * dims)
            per_class = np.stack(
                [logsumexp(np.where(self.labels_[None, :] == c, log_k, -np.inf), axis=1)
                 for c in range(len(self.classes_))], axis=1)
            score = per_class[np.arange(len(ref)), self.labels_] - logsumexp(per_class, axis=1)
            total = float(np.mean(score[scorable])) if scorable.any() else 0.0
            if total > best:
                best, best_h = total, h
        return best_h

    def _check(self) -> None:
        if not hasattr(self, "references_"):
            raise NotFittedError(type(self).__name__)

    def log_densities(self, descriptors: np.ndarray) -> np.ndarray:
        """``log p(x_1..j | c)`` for every prefix ``j = 1..k`` of a trial, up to a
        constant shared by the classes; row ``j - 1`` minus row ``j - 2`` is the
        evidence of step ``j`` (the chain-rule increment).

        Parameters
        ----------
        descriptors : ndarray, shape (k, d)
            The first k steps of a trial.

        Returns
        -------
        ndarray, shape (k, n_classes); prefixes beyond the learned steps repeat
        the last learned one (they use only the learned steps).
        """
        self._check()
        x = np.asarray(descriptors, dtype=np.float64)
        n_classes = len(self.classes_)
        if len(x) == 0:
            return np.zeros((0, n_classes))
        if x.shape[1] != self.references_.shape[2]:
            raise FusionError(
                f"descriptors: expected {self.references_.shape[2]} values per step, got "
                f"{x.shape[1]}"
            )
        k = min(len(x), self.references_.shape[1])
        z = (x[:k] - self.mean_[:k]) / self.scale_[:k]
        # squared distance of every prefix: cumulative over the steps
        per_step = ((self.references_[:, :k, :] - z[None]) ** 2).sum(axis=2)
        d2 = np.cumsum(per_step, axis=1)  # (n_trials, k)
        dims = x.shape[1] * np.arange(1, k + 1)
        log_k = -d2 / (2.0 * self.bandwidth_ ** 2 * dims[None, :])
        out = np.empty((len(x), n_classes))
        for c in range(n_classes):
            mine = log_k[self.labels_ == c]
            out[:k, c] = logsumexp(mine, axis=0) - np.log(len(mine))
        out[k:] = out[k - 1]
        return out

    def to_dict(self) -> dict[str, Any]:
        self._check()
        return {
            "classes": list(self.classes_),
            "labels": self.labels_.tolist(),
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "references": self.references_.tolist(),
            "bandwidth": self.bandwidth_,
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "kernel"
                  ) -> KernelSequenceModel:
        """Rebuild a fitted model from :meth:`to_dict` output (``where``: its
        dotted place in the file, for the messages).

        Raises
        ------
        ModelMismatchError
            A field missing, of the wrong type, range or shape.
        """
        fields = Fields(data, source, where, ModelMismatchError)
        bandwidth = fields.number("bandwidth", 0, low_open=True)
        model = cls(bandwidth=bandwidth)
        model.bandwidth_ = bandwidth
        model.classes_ = fields.names("classes", 2)
        references = fields.array("references", (None, None, None))
        n, steps, dims = references.shape
        if n < 2 or steps == 0 or dims == 0:
            fields.fail("references", "trials x steps x values, at least 2 trials",
                        f"shape {references.shape}")
        model.references_ = references
        model.labels_ = fields.array("labels", (n,), 0, len(model.classes_) - 1, integer=True)
        if len(set(model.labels_.tolist())) != len(model.classes_):
            fields.fail("labels", "at least one trial of every class", model.labels_.tolist())
        model.mean_ = fields.array("mean", (steps, dims))
        model.scale_ = fields.array("scale", (steps, dims), 0, low_open=True)
        return model
