"""Logistic-regression evidence of the motion's current state.

The state model (:mod:`fusion.neighbours`) judges a state by its nearest
training states: every coordinate counts alike, so coordinates that tell
nothing about the class (and differ between people) dilute those that do.
This model is its discriminative counterpart, learned from the same training
states (the motion at the end of every step of every training trial, so from
prefixes of every length): a multinomial logistic regression of the class on
the standardised state,

    log p(c | s)  =  w_c . s + b_c - log sum_c' exp(w_c' . s + b_c')

fitted by Newton's method with an L2 penalty. Each class's states weigh
alike in the fit (a class with longer trials has more states), so
``log p(c | s)`` is ``log p(s | c)`` up to a term shared by the classes: it
enters the recursive Bayes of :mod:`fusion.recogniser` as a level, like the
state model's. Measured on the real cut files (``benchmarks/RESULTS.md``,
"Online recognition"): the two together beat either alone at every fraction.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from datasets.fields import Fields
from fusion.bayes import logsumexp
from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.standardise import standardisation

__all__ = ["StateLogistic"]

#: Newton iterations at most; the penalised log loss is strictly convex, so
#: it converges in a few (5-8 on the real data's 6,600 states).
MAX_ITERATIONS = 50


class StateLogistic:
    """Multinomial logistic likelihood of a motion state, learned from every prefix.

    Parameters
    ----------
    penalty : float, default 1e-3
        L2 penalty on the weights (standardised units, per state of the mean
        log loss); the bias is not penalised. Not tuned: 1e-2 was measured too
        (``benchmarks/RESULTS.md``) and gave the same accuracy to within 0.01.

    Attributes
    ----------
    classes_ : tuple of str
    mean_, scale_ : ndarray, shape (d,)
        Standardisation of the states.
    coef_ : ndarray, shape (d + 1, n_classes)
        Weights and (last row) bias per class; the last class's column is 0.
    """

    def __init__(self, penalty: float = 1e-3) -> None:
        self.penalty = penalty

    def fit(self, states: np.ndarray, labels: Sequence[str]) -> StateLogistic:
        """Fit the regression on training states.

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
        if not self.penalty > 0:
            raise FusionError(f"penalty: expected a number > 0, got {self.penalty}")
        names = [str(v) for v in labels]
        self.classes_ = tuple(sorted(set(names)))
        y = np.array([self.classes_.index(v) for v in names], dtype=np.int64)
        self.mean_, self.scale_ = standardisation(x)
        z = self._design(x)
        n_classes = len(self.classes_)
        # every class's states weigh alike, the weights averaging 1
        weight = (len(y) / (n_classes * np.bincount(y, minlength=n_classes)))[y]
        self.coef_ = np.zeros((z.shape[1], n_classes))
        self.coef_[:, :-1] = _newton(z, np.eye(n_classes)[y], weight, self.penalty)
        return self

    def _design(self, states: np.ndarray) -> np.ndarray:
        z = (states - self.mean_) / self.scale_
        return np.column_stack([z, np.ones(len(z))])

    def _check(self) -> None:
        if not hasattr(self, "coef_"):
            raise NotFittedError(type(self).__name__)

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        """``log p(s | c)`` of each state, up to a term shared by the classes.

        Parameters
        ----------
        states : ndarray, shape (q, d)

        Returns
        -------
        ndarray, shape (q, n_classes)
        """
        self._check()
        x = np.asarray(states, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.mean_.shape[0]:
            raise FusionError(f"states: expected shape (q, {self.mean_.shape[0]}), got {x.shape}")
        scores = self._design(x) @ self.coef_
        return np.asarray(scores - logsumexp(scores, axis=1)[:, None])

    def to_dict(self) -> dict[str, Any]:
        self._check()
        return {
            "penalty": self.penalty,
            "classes": list(self.classes_),
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "coef": self.coef_.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "logistic"
                  ) -> StateLogistic:
        """Rebuild a fitted model from :meth:`to_dict` output (``where``: its
        dotted place in the file, for the messages).

        Raises
        ------
        ModelMismatchError
            A field missing, of the wrong type, range or shape.
        """
        fields = Fields(data, source, where, ModelMismatchError)
        model = cls(fields.number("penalty", 0, low_open=True))
        model.classes_ = fields.names("classes", 2)
        model.mean_ = fields.array("mean", (None,))
        dims = model.mean_.shape[0]
        if dims == 0:
            fields.fail("mean", "at least one value", "an empty list")
        model.scale_ = fields.array("scale", (dims,), 0, low_open=True)
        model.coef_ = fields.array("coef", (dims + 1, len(model.classes_)))
        return model


def _newton(z: np.ndarray, onehot: np.ndarray, weight: np.ndarray, penalty: float
            ) -> np.ndarray:
    """Coefficients (d + 1, K - 1) of the weighted, L2-penalised multinomial
    logistic regression with the last class as reference, by Newton's method
    with step halving (the loss is strictly convex)."""
    n, dims = z.shape
    free = onehot.shape[1] - 1
    ridge = np.full(dims, penalty)
    ridge[-1] = 0.0  # the bias is not penalised

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        scores = np.column_stack([z @ w, np.zeros(n)])
        log_p = scores - logsumexp(scores, axis=1)[:, None]
        value = -float(np.sum(weight * np.sum(onehot * log_p, axis=1))) / n
        return value + 0.5 * float(np.sum(ridge[:, None] * w * w)), np.exp(log_p)

    w = np.zeros((dims, free))
    value, p = loss(w)
    for _ in range(MAX_ITERATIONS):
        grad = z.T @ (weight[:, None] * (p[:, :free] - onehot[:, :free])) / n + ridge[:, None] * w
        hess = np.zeros((dims * free, dims * free))
        for a in range(free):
            for b in range(free):
                curv = p[:, a] * ((a == b) - p[:, b]) * weight / n
                hess[a * dims:(a + 1) * dims, b * dims:(b + 1) * dims] = (z * curv[:, None]).T @ z
        hess += np.diag(np.tile(ridge, free))
        # the bias row has no ridge: a tiny one keeps a separable class solvable
        hess += 1e-9 * np.eye(dims * free)
        step = np.linalg.solve(hess, grad.T.ravel()).reshape(free, dims).T
        scale = 1.0
        while scale > 1e-6:
            trial = w - scale * step
            new_value, new_p = loss(trial)
            if new_value <= value:
                break
            scale /= 2.0
        else:
            break
        done = value - new_value < 1e-10
        w, value, p = trial, new_value, new_p
        if done:
            break
    return w
