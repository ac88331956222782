"""Recursive Bayes classification: the posterior of step k is the prior of step k+1.

000 eq. 19-20 and 001 eq. 7: starting from a (by default uniform) prior over
the classes, every step multiplies the belief by the likelihood of what was
observed in that step and normalises. The update runs in log space so that
long products do not underflow. The decision is the most probable class; it
counts as *decided* when that probability reaches the threshold (0.7 in the
papers).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fusion.errors import FusionError

DEFAULT_THRESHOLD = 0.7
"""Decision threshold on the highest posterior (000 §V.B)."""

DEFAULT_MIN_PROBABILITY = 1e-6
"""Floor on every class's posterior after each step.

Laplace smoothing keeps every likelihood positive, but with the multinomial
update one step holding many samples can still push a class to ~1e-300, from
which no later evidence brings it back in practice. Flooring at 1e-6 keeps
the recursion able to change its mind (a log-likelihood ratio of ~14 is
enough) while leaving any posterior above 1e-6 unchanged up to
renormalisation.
"""


def logsumexp(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """``log(sum(exp(values)))`` along ``axis`` without overflow.

    Parameters
    ----------
    values : ndarray
        Log-domain values; ``-inf`` entries are allowed.
    axis : int, default -1

    Returns
    -------
    ndarray
        The input shape without ``axis``; ``-inf`` where every entry is ``-inf``.
    """
    array = np.asarray(values, dtype=np.float64)
    peak = np.max(array, axis=axis, keepdims=True)
    # Shifting by the maximum keeps exp() in range; an all -inf slice has no
    # finite maximum, so shift it by 0 and let the log of 0 give -inf.
    peak = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):
        total = np.log(np.sum(np.exp(array - peak), axis=axis, keepdims=True))
    return np.asarray(np.squeeze(total + peak, axis=axis))


def shrink_by_sample(posteriors: np.ndarray, sessions_per_class: int) -> np.ndarray:
    """Posteriors shrunk toward the uniform prior by the size of the training set.

    Laplace's rule of succession with one pseudo-session per class: a model
    that learned from ``n`` sessions of each of ``K`` classes reports

        p'(c) = (n p(c) + 1) / (n + K),

    the posterior it would give were every class seen once more with no
    evidence either way. It can claim at most ``(n + 1) / (n + K)``: 2/3 from
    one session per class of two, 0.9 from 8, 0.99 from 98, so a posterior of
    0.998 from a handful of training sessions (a subject unlike the few seen)
    is reported as what so few sessions can support. The map is increasing
    and the same for every class, so the most probable class - the label,
    hence every accuracy - never changes; the confidence, whether it reaches
    the decision threshold, and when, do.

    Parameters
    ----------
    posteriors : ndarray, shape (..., n_classes)
        Probabilities summing to 1 along the last axis.
    sessions_per_class : int
        ``n``: the training sessions of the least represented class (>= 1).

    Returns
    -------
    ndarray
        Same shape, still summing to 1 along the last axis.
    """
    if sessions_per_class < 1:
        raise FusionError(f"sessions_per_class: expected an integer >= 1, got "
                          f"{sessions_per_class}")
    p = np.asarray(posteriors, dtype=np.float64)
    n, k = float(sessions_per_class), p.shape[-1]
    return (n * p + 1.0) / (n + k)


def decision_step(history: np.ndarray, threshold: float = DEFAULT_THRESHOLD) -> int | None:
    """First step from which the decision never changes and stays above threshold.

    Parameters
    ----------
    history : ndarray, shape (k, n_classes)
        Posterior after each of ``k`` steps.
    threshold : float, default 0.7

    Returns
    -------
    int or None
        1-based step ``s`` such that for every step from ``s`` to ``k`` the
        most probable class is the final one and its probability is
        ``>= threshold``; None if the final posterior is below the threshold
        (or there are no steps).

    Raises
    ------
    FusionError
        If ``history`` is not 2-d.
    """
    posteriors = np.asarray(history, dtype=np.float64)
    if posteriors.ndim != 2:
        raise FusionError(f"history: expected shape (k, n_classes), got {posteriors.shape}")
    if posteriors.shape[0] == 0:
        return None
    winners = np.argmax(posteriors, axis=1)
    good = (winners == winners[-1]) & (posteriors.max(axis=1) >= threshold)
    if not good[-1]:
        return None
    # Walk back from the end over the run of good steps.
    bad = np.flatnonzero(~good)
    return int(bad[-1]) + 2 if bad.size else 1


class RecursiveBayes:
    """Online classifier: multiplicative update of beliefs (000 eq. 19-20, 001 eq. 7).

    Parameters
    ----------
    classes : sequence of str
        Class labels, in the order of the likelihood vectors.
    threshold : float, default 0.7
        A decision counts when the highest posterior is ``>= threshold``.
    prior : ndarray, shape (n_classes,), optional
        Initial belief; uniform by default (the papers). Normalised on entry.
    min_probability : float, default 1e-6
        Floor applied to every posterior after each step (see
        :data:`DEFAULT_MIN_PROBABILITY`); 0 disables it.

    Attributes
    ----------
    posterior : ndarray, shape (n_classes,)
        Current belief (the prior before the first update).
    history : list of ndarray
        Posterior after each step.

    Examples
    --------
    >>> bayes = RecursiveBayes(["side", "top"])
    >>> bayes.update(np.log([0.8, 0.2])).round(2).tolist()
    [0.8, 0.2]
    >>> bayes.update(np.log([0.8, 0.2])).round(3).tolist()
    [0.941, 0.059]
    >>> bayes.label, bayes.decided, bayes.decided_at_step
    ('side', True, 1)
    """

    def __init__(
        self,
        classes: Sequence[str],
        threshold: float = DEFAULT_THRESHOLD,
        prior: np.ndarray | None = None,
        min_probability: float = DEFAULT_MIN_PROBABILITY,
    ) -> None:
        self.classes = tuple(str(name) for name in classes)
        if len(self.classes) == 0 or len(set(self.classes)) != len(self.classes):
            raise FusionError(f"classes: expected distinct labels, got {list(self.classes)}")
        if not 0.0 <= threshold <= 1.0:
            raise FusionError(f"threshold: expected a probability in [0, 1], got {threshold}")
        n_classes = len(self.classes)
        if not 0.0 <= min_probability < 1.0 / n_classes:
            raise FusionError(
                f"min_probability: expected a value in [0, 1/{n_classes}), got {min_probability}"
            )
        self.threshold = float(threshold)
        self.min_probability = float(min_probability)
        if prior is None:
            start = np.full(n_classes, 1.0 / n_classes)
        else:
            start = np.asarray(prior, dtype=np.float64)
            if start.shape != (n_classes,) or np.any(start < 0) or not start.sum() > 0:
                raise FusionError(
                    f"prior: expected {n_classes} non-negative probabilities, got {start.tolist()}"
                )
            start = start / start.sum()
        self.prior = start
        self.reset()

    def reset(self) -> None:
        """Forget all evidence: back to the prior, empty history."""
        self.posterior = self.prior.copy()
        self.history: list[np.ndarray] = []

    def update(self, log_likelihood: np.ndarray | None) -> np.ndarray:
        """Fold one step's evidence into the belief.

        Parameters
        ----------
        log_likelihood : ndarray, shape (n_classes,), or None
            ``log P(observation | class)`` for this step (any additive
            constant). None means no evidence: the step is recorded with the
            posterior unchanged.

        Returns
        -------
        ndarray, shape (n_classes,)
            The new posterior (a copy).

        Raises
        ------
        FusionError
            If the likelihood has the wrong length, holds NaN or +inf, or is
            ``-inf`` for every class.
        """
        if log_likelihood is not None:
            evidence = np.asarray(log_likelihood, dtype=np.float64)
            if evidence.shape != (len(self.classes),):
                raise FusionError(
                    f"log_likelihood: expected shape ({len(self.classes)},), got {evidence.shape}"
                )
            if np.any(np.isnan(evidence)) or np.any(evidence == np.inf):
                raise FusionError(
                    "log_likelihood: expected finite values or -inf, found NaN or +inf"
                )
            if np.all(evidence == -np.inf):
                raise FusionError("log_likelihood: every class has zero likelihood")
            with np.errstate(divide="ignore"):
                # P(G_{k+1} | c_{k+1}, i) ∝ P(c_{k+1} | G, i) P(G_k)   (000 eq. 19)
                log_joint = np.log(self.posterior) + evidence
            posterior = np.exp(log_joint - logsumexp(log_joint))
            if self.min_probability > 0:
                posterior = np.maximum(posterior, self.min_probability)
                posterior /= posterior.sum()
            self.posterior = posterior
        self.history.append(self.posterior.copy())
        return self.posterior.copy()

    @property
    def label(self) -> str:
        """Most probable class now (the first one on a tie)."""
        return self.classes[int(np.argmax(self.posterior))]

    @property
    def confidence(self) -> float:
        """Posterior probability of :attr:`label`."""
        return float(np.max(self.posterior))

    @property
    def decided(self) -> bool:
        """Whether the current highest posterior reaches the threshold."""
        return self.confidence >= self.threshold

    @property
    def decided_at_step(self) -> int | None:
        """1-based first step from which the decision never changes and stays above threshold."""
        if not self.history:
            return None
        return decision_step(np.stack(self.history), self.threshold)

    def __repr__(self) -> str:
        belief = ", ".join(
            f"{name}={p:.3f}" for name, p in zip(self.classes, self.posterior, strict=True)
        )
        return f"RecursiveBayes({belief}; steps={len(self.history)}, decided={self.decided})"
