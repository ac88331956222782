"""Recursive Bayes: hand-computed posteriors, decision step, errors."""

import numpy as np
import pytest

from fusion.bayes import RecursiveBayes, decision_step, logsumexp
from fusion.errors import FusionError


def test_logsumexp_matches_direct_and_survives_extremes():
    values = np.array([[1.0, 2.0, 3.0], [-1000.0, -1000.0, -np.inf]])
    np.testing.assert_allclose(
        logsumexp(values, axis=1), [np.log(np.exp([1, 2, 3]).sum()), -1000.0 + np.log(2)]
    )
    assert logsumexp(np.array([-np.inf, -np.inf])) == -np.inf


def test_two_step_oracle():
    # Uniform prior; P(obs | side, top) = (0.6, 0.3) then (0.2, 0.4).
    # step 1: 0.5*0.6 : 0.5*0.3 -> 2/3, 1/3
    # step 2: 2/3*0.2 : 1/3*0.4 = 0.1333 : 0.1333 -> 1/2, 1/2
    bayes = RecursiveBayes(["side", "top"], min_probability=0.0)
    np.testing.assert_allclose(bayes.update(np.log([0.6, 0.3])), [2 / 3, 1 / 3])
    np.testing.assert_allclose(bayes.update(np.log([0.2, 0.4])), [0.5, 0.5])
    assert len(bayes.history) == 2
    assert bayes.decided is False and bayes.decided_at_step is None


def test_prior_and_none_update():
    bayes = RecursiveBayes(["a", "b"], prior=np.array([3.0, 1.0]), min_probability=0.0)
    np.testing.assert_allclose(bayes.posterior, [0.75, 0.25])
    # 0.75*0.5 : 0.25*1.0 = 0.375 : 0.25 -> 0.6, 0.4
    np.testing.assert_allclose(bayes.update(np.log([0.5, 1.0])), [0.6, 0.4])
    np.testing.assert_allclose(bayes.update(None), [0.6, 0.4])
    assert len(bayes.history) == 2


def test_floor_keeps_a_class_recoverable():
    bayes = RecursiveBayes(["a", "b"], min_probability=1e-6)
    bayes.update(np.array([0.0, -5000.0]))
    assert bayes.posterior[1] == pytest.approx(1e-6, rel=1e-3)
    for _ in range(3):
        bayes.update(np.array([0.0, 20.0]))
    assert bayes.label == "b"


def test_label_confidence_decision():
    bayes = RecursiveBayes(["place", "lift"], threshold=0.7)
    for likelihood in ([0.4, 0.6], [0.7, 0.3], [0.8, 0.2], [0.8, 0.2]):
        bayes.update(np.log(likelihood))
    assert bayes.label == "place"
    assert bayes.confidence == pytest.approx(bayes.posterior.max())
    assert bayes.decided
    # posteriors of "place": 0.4, 0.609, 0.862, 0.961 -> decided from step 3
    assert bayes.decided_at_step == 3


def test_decision_step_cases():
    history = np.array([[0.8, 0.2], [0.3, 0.7], [0.75, 0.25], [0.9, 0.1]])
    assert decision_step(history, 0.7) == 3
    assert decision_step(history[:2], 0.7) == 2
    dip = np.array([[0.8, 0.2], [0.65, 0.35], [0.9, 0.1]])
    assert decision_step(dip, 0.7) == 3
    assert decision_step(dip, 0.6) == 1
    assert decision_step(np.array([[0.6, 0.4]]), 0.7) is None
    assert decision_step(np.zeros((0, 2)), 0.7) is None


def test_errors():
    with pytest.raises(FusionError, match="distinct labels"):
        RecursiveBayes(["a", "a"])
    with pytest.raises(FusionError, match="threshold"):
        RecursiveBayes(["a", "b"], threshold=1.5)
    with pytest.raises(FusionError, match="prior: expected 2"):
        RecursiveBayes(["a", "b"], prior=np.array([1.0, 1.0, 1.0]))
    bayes = RecursiveBayes(["a", "b"])
    with pytest.raises(FusionError, match=r"expected shape \(2,\)"):
        bayes.update(np.zeros(3))
    with pytest.raises(FusionError, match="NaN"):
        bayes.update(np.array([np.nan, 0.0]))
    with pytest.raises(FusionError, match="zero likelihood"):
        bayes.update(np.array([-np.inf, -np.inf]))
    with pytest.raises(FusionError, match="history"):
        decision_step(np.zeros(3), 0.7)
