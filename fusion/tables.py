"""Learning tables: per class and step, the smoothed histogram of a feature (000 §V.A).

A learning table holds ``P(F = f | G = g, step i)`` for every class ``g``, step
``i`` (a slice of the trajectory or an action phase) and feature value ``f``
(e.g. the 9 curvature types, or top/side orientation). It is learned as the
mean histogram of the training trials of each class, smoothed by Laplace's
rule of succession (000 eq. 18) so that a feature never seen in training does
not rule a class out for ever in the multiplicative Bayes update.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from datasets.fields import Fields
from fusion.errors import FusionError, ModelMismatchError, NotFittedError

Update = Literal["dominant", "counts", "mean"]
UPDATES: tuple[str, ...] = ("dominant", "counts", "mean")
"""How a step's feature counts become a likelihood (:meth:`LearningTable.log_likelihood`)."""


def check_counts(counts: Any, name: str, ndim: int) -> np.ndarray:
    """Coerce feature counts to a float64 array of ``ndim`` dimensions.

    Raises
    ------
    FusionError
        If the array has another number of dimensions, or holds negative or
        non-finite values.
    """
    try:
        array = np.asarray(counts, dtype=np.float64)
    except (TypeError, ValueError):
        raise FusionError(f"{name}: expected an array of feature counts") from None
    if array.ndim != ndim:
        raise FusionError(f"{name}: expected a {ndim}-d array of counts, got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise FusionError(f"{name}: expected finite, non-negative counts")
    return array


class LearningTable:
    """Per-class, per-step feature distribution with Laplace succession (000 eq. 18).

    Parameters
    ----------
    laplace : float, default 1.0
        Pseudo-count added to every feature value: ``P_i = (n_i + laplace) /
        (n + laplace * |F|)``. The papers use 1. Must be > 0, otherwise an
        unseen feature would give a class probability 0 for ever.
    update : {"counts", "dominant", "mean"}, default "counts"
        How the counts of one step of a new trial become a likelihood; see
        :meth:`log_likelihood`.

    Attributes
    ----------
    classes_ : tuple of str
        Sorted class labels.
    tables_ : ndarray, shape (n_classes, n_steps, n_features)
        ``P(f | class, step)``; each ``tables_[c, i]`` sums to 1.
    n_steps_ : int

    Notes
    -----
    "Mean histogram" and eq. 18 are combined as follows: ``n_i`` is the *mean*
    count of feature ``i`` over the class's training trials at that step and
    ``n`` is its sum over features, i.e. eq. 18 is applied to the average
    trial. The pseudo-count thus weighs against one typical trial's worth of
    evidence, whatever the number of training trials (pooling the sums would
    make the smoothing vanish as the data set grows, and the papers average
    per-trial tables).
    """

    def __init__(self, laplace: float = 1.0, update: Update = "counts") -> None:
        self.laplace = laplace
        self.update = update

    def _check_params(self) -> None:
        if not (np.isfinite(self.laplace) and self.laplace > 0):
            raise FusionError(f"laplace: expected a positive number, got {self.laplace!r}")
        if self.update not in UPDATES:
            raise FusionError(f"update: expected one of {', '.join(UPDATES)}, got {self.update!r}")

    def fit(self, counts: np.ndarray, labels: Sequence[str]) -> LearningTable:
        """Learn the tables from labelled trials.

        Parameters
        ----------
        counts : ndarray, shape (n_trials, n_steps, n_features)
            How often each feature value occurred in each step of each trial
            (counts, or any non-negative weights).
        labels : sequence of str, length n_trials
            Class of each trial.

        Returns
        -------
        self

        Raises
        ------
        FusionError
            On bad parameters, a counts array that is not 3-d and non-negative,
            or a label count that differs from the number of trials.
        """
        self._check_params()
        array = check_counts(counts, "counts", 3)
        names = [str(label) for label in labels]
        if len(names) != array.shape[0]:
            raise FusionError(
                f"labels: expected one label per trial ({array.shape[0]}), got {len(names)}"
            )
        if array.shape[0] == 0 or array.shape[1] == 0 or array.shape[2] == 0:
            raise FusionError(
                f"counts: expected at least one trial, step and feature, got shape {array.shape}"
            )
        classes = tuple(sorted(set(names)))
        label_index = np.array([classes.index(name) for name in names])
        mean_counts = np.stack([array[label_index == c].mean(axis=0) for c in range(len(classes))])
        self.classes_ = classes
        self.tables_ = _laplace(mean_counts, float(self.laplace))
        return self

    @property
    def n_steps_(self) -> int:
        return int(self._fitted_tables().shape[1])

    def _fitted_tables(self) -> np.ndarray:
        tables = getattr(self, "tables_", None)
        if tables is None:
            raise NotFittedError(type(self).__name__)
        return np.asarray(tables)

    def log_likelihood(self, step: int, counts: np.ndarray) -> np.ndarray:
        """Log-likelihood of one step's feature counts under every class.

        Parameters
        ----------
        step : int
            0-based step index (slice or phase). Steps at or beyond the learned
            number use the last step's table, so a trial longer than the
            training trials can still be classified online.
        counts : ndarray, shape (n_features,)
            Feature counts observed in that step.

        Returns
        -------
        ndarray, shape (n_classes,)
            With ``update="dominant"`` (the papers, 000 eq. 19-20): ``log P(c |
            G, i)`` of the step's most frequent feature ``c`` (first one on a
            tie). With ``"counts"`` (multinomial): ``sum_f n_f log P_f``. With
            ``"mean"``: the counts normalised to sum 1, ``sum_f p_f log P_f``,
            a tempered version of ``"counts"`` worth one observation per step.
            A step with no counts at all gives zeros (no evidence).

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        FusionError
            If ``step`` is negative or ``counts`` has the wrong length.
        """
        tables = self._fitted_tables()
        if step < 0:
            raise FusionError(f"step: expected a 0-based index >= 0, got {step}")
        observed = check_counts(counts, "counts", 1)
        if observed.shape[0] != tables.shape[2]:
            raise FusionError(
                f"counts: expected {tables.shape[2]} feature counts, got {observed.shape[0]}"
            )
        log_table = np.log(tables[:, min(step, tables.shape[1] - 1), :])
        total = observed.sum()
        if total == 0:
            return np.zeros(tables.shape[0])
        if self.update == "dominant":
            return np.asarray(log_table[:, int(np.argmax(observed))])
        if self.update == "mean":
            return np.asarray(log_table @ (observed / total))
        return np.asarray(log_table @ observed)

    def to_dict(self) -> dict[str, Any]:
        """The fitted table as JSON-able values (for the model file).

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        """
        tables = self._fitted_tables()
        return {
            "laplace": float(self.laplace),
            "update": self.update,
            "classes": list(self.classes_),
            "tables": tables.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "table") -> LearningTable:
        """Rebuild a fitted table from :meth:`to_dict` output.

        ``where`` is the table's dotted place in the file, for the messages.

        Raises
        ------
        ModelMismatchError
            If a field is missing, of the wrong type or shape, or the rows are
            not probabilities (positive, summing to 1).
        """
        fields = Fields(data, source, where, ModelMismatchError)
        table = cls(laplace=fields.number("laplace", 0, low_open=True),
                    update=fields.text("update", UPDATES))  # type: ignore[arg-type]
        classes = fields.names("classes", 2)
        tables = fields.array("tables", (len(classes), None, None), 0, 1, low_open=True)
        if tables.shape[1] == 0 or tables.shape[2] == 0 or not np.allclose(
                tables.sum(axis=2), 1.0):
            fields.fail("tables", "rows of probabilities summing to 1",
                        f"shape {tables.shape}")
        table.classes_ = classes
        table.tables_ = tables
        return table


def _laplace(counts: np.ndarray, laplace: float) -> np.ndarray:
    """Laplace succession along the last axis: ``(n_i + a) / (n + a |F|)`` (000 eq. 18)."""
    n_features = counts.shape[-1]
    return (counts + laplace) / (counts.sum(axis=-1, keepdims=True) + laplace * n_features)
