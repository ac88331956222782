"""Logistic state model: the fit against the known posterior, balance, persistence, checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.logistic import StateLogistic


def _logistic_data(rng: np.random.Generator, n: int) -> tuple[np.ndarray, list[str]]:
    """Labels drawn from a known logistic posterior: p(b | x) = sigmoid(2 x0 - x1 + 0.5)."""
    x = rng.normal(0.0, 1.0, (n, 3))
    p_b = 1.0 / (1.0 + np.exp(-(2.0 * x[:, 0] - x[:, 1] + 0.5)))
    return x, ["b" if u < p else "a" for u, p in zip(rng.random(n), p_b, strict=True)]


def test_the_fit_recovers_a_known_logistic_posterior() -> None:
    x, y = _logistic_data(np.random.default_rng(0), 20_000)
    model = StateLogistic().fit(x, y)
    probe = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 3.0], [0.0, 1.0, -2.0]])
    log_odds = np.diff(model.log_likelihood(probe), axis=1)[:, 0]
    # balanced classes shift the log odds by log(n_a / n_b), the prior the fit removes
    prior = np.log(y.count("a") / y.count("b"))
    np.testing.assert_allclose(log_odds, 2.0 * probe[:, 0] - probe[:, 1] + 0.5 + prior, atol=0.1)


def test_each_class_weighs_alike_whatever_its_number_of_states() -> None:
    rng = np.random.default_rng(1)
    # one feature that carries nothing: the evidence must be even, not the class ratio
    x = rng.normal(size=(4000, 1))
    y = ["a"] * 3000 + ["b"] * 1000
    ll = StateLogistic().fit(x, y).log_likelihood(np.zeros((1, 1)))
    assert abs(ll[0, 0] - ll[0, 1]) < 0.1


def test_three_classes_and_a_constant_coordinate() -> None:
    rng = np.random.default_rng(2)
    centres = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    labels = rng.integers(0, 3, 900)
    x = np.column_stack([centres[labels] + rng.normal(size=(900, 2)), np.ones(900)])
    model = StateLogistic().fit(x, [str(v) for v in labels])
    predicted = np.argmax(model.log_likelihood(x), axis=1)
    assert np.mean(predicted == labels) > 0.9  # the Bayes rule: about 0.95
    assert model.classes_ == ("0", "1", "2")


def test_round_trip_through_json() -> None:
    x, y = _logistic_data(np.random.default_rng(3), 500)
    model = StateLogistic().fit(x, y)
    again = StateLogistic.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_allclose(again.log_likelihood(x[:20]), model.log_likelihood(x[:20]))


def test_bad_input_and_bad_files_are_refused() -> None:
    with pytest.raises(NotFittedError):
        StateLogistic().log_likelihood(np.zeros((1, 2)))
    with pytest.raises(FusionError, match="states"):
        StateLogistic().fit(np.zeros((3, 2)), ["a", "b"])
    with pytest.raises(FusionError, match="penalty"):
        StateLogistic(penalty=0.0).fit(np.zeros((3, 2)), ["a", "b", "a"])
    model = StateLogistic().fit(np.arange(8.0).reshape(4, 2), ["a", "b", "a", "b"])
    with pytest.raises(FusionError, match="states"):
        model.log_likelihood(np.zeros((1, 3)))
    document = model.to_dict()
    document["coef"] = document["coef"][:-1]
    with pytest.raises(ModelMismatchError, match="logistic.coef"):
        StateLogistic.from_dict(document)
