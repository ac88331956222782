"""Kernel sequence model: classification, the chain rule, persistence, fit checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fusion.bayes import logsumexp
from fusion.errors import FusionError, NotFittedError
from fusion.kernel import BANDWIDTH_GRID, KernelSequenceModel

N_STEPS, DIMS = 5, 3


def _two_classes(rng: np.random.Generator, per_class: int) -> tuple[np.ndarray, list[str]]:
    """Class "a" around 0, class "b" around +1.5 in every step and dimension (unit noise)."""
    a = rng.normal(0.0, 1.0, (per_class, N_STEPS, DIMS))
    b = rng.normal(1.5, 1.0, (per_class, N_STEPS, DIMS))
    return np.concatenate([a, b]), ["a"] * per_class + ["b"] * per_class


@pytest.fixture(scope="module")
def fitted() -> KernelSequenceModel:
    x, y = _two_classes(np.random.default_rng(3), 40)
    return KernelSequenceModel().fit(x, y)


def test_held_out_points_are_classified(fitted: KernelSequenceModel) -> None:
    x, y = _two_classes(np.random.default_rng(4), 50)
    predicted = [fitted.classes_[int(np.argmax(fitted.log_densities(trial)[-1]))] for trial in x]
    accuracy = np.mean([p == t for p, t in zip(predicted, y, strict=True)])
    # the Bayes rule's error for a 1.5-sigma shift in 15 dimensions is ~1e-5
    assert accuracy >= 0.97
    assert fitted.classes_ == ("a", "b")
    assert fitted.bandwidth_ in BANDWIDTH_GRID


def test_evidence_grows_with_the_steps_seen(fitted: KernelSequenceModel) -> None:
    x, y = _two_classes(np.random.default_rng(5), 30)
    accuracy = []
    for k in (1, N_STEPS):
        hits = [fitted.classes_[int(np.argmax(fitted.log_densities(trial)[k - 1]))] == label
                for trial, label in zip(x, y, strict=True)]
        accuracy.append(np.mean(hits))
    assert accuracy[1] >= accuracy[0]
    assert accuracy[1] == 1.0


def test_each_prefix_density_is_the_mean_kernel_over_each_class(
    fitted: KernelSequenceModel,
) -> None:
    trial = np.random.default_rng(7).normal(0.2, 1.0, (N_STEPS, DIMS))
    densities = fitted.log_densities(trial)
    assert densities.shape == (N_STEPS, 2)
    for k in range(1, N_STEPS + 1):
        z = (trial[:k] - fitted.mean_[:k]) / fitted.scale_[:k]
        d2 = ((fitted.references_[:, :k] - z) ** 2).sum(axis=(1, 2))
        log_k = -d2 / (2.0 * fitted.bandwidth_ ** 2 * k * DIMS)
        expected = [logsumexp(log_k[fitted.labels_ == c]) - np.log(np.sum(fitted.labels_ == c))
                    for c in range(2)]
        np.testing.assert_allclose(densities[k - 1], expected, atol=1e-12)
    assert fitted.log_densities(trial[:0]).shape == (0, 2)


def test_steps_beyond_the_learned_ones_use_the_learned_ones(fitted: KernelSequenceModel) -> None:
    trial = np.random.default_rng(8).normal(0.0, 1.0, (N_STEPS + 3, DIMS))
    densities = fitted.log_densities(trial)
    np.testing.assert_array_equal(densities[:N_STEPS], fitted.log_densities(trial[:N_STEPS]))
    np.testing.assert_array_equal(densities[N_STEPS:], np.tile(densities[N_STEPS - 1], (3, 1)))


def test_round_trip_gives_identical_outputs(fitted: KernelSequenceModel) -> None:
    copy = KernelSequenceModel.from_dict(json.loads(json.dumps(fitted.to_dict())))
    assert copy.classes_ == fitted.classes_
    assert copy.bandwidth_ == fitted.bandwidth_
    trials = np.random.default_rng(9).normal(0.5, 1.2, (10, N_STEPS, DIMS))
    for trial in trials:
        np.testing.assert_array_equal(copy.log_densities(trial), fitted.log_densities(trial))


def test_fixed_bandwidth_is_kept() -> None:
    x, y = _two_classes(np.random.default_rng(10), 5)
    assert KernelSequenceModel(bandwidth=0.5).fit(x, y).bandwidth_ == 0.5


def test_predicting_before_fit_raises() -> None:
    model = KernelSequenceModel()
    with pytest.raises(NotFittedError, match="KernelSequenceModel is not fitted"):
        model.log_densities(np.zeros((2, DIMS)))
    with pytest.raises(NotFittedError):
        model.to_dict()


def test_bad_shapes_raise(fitted: KernelSequenceModel) -> None:
    with pytest.raises(FusionError, match=r"descriptors: expected shape \(n_trials >= 2"):
        KernelSequenceModel().fit(np.zeros((3, DIMS)), ["a", "b", "a"])
    with pytest.raises(FusionError, match="one label per trial"):
        KernelSequenceModel().fit(np.zeros((3, 2, DIMS)), ["a", "b"])
    with pytest.raises(FusionError, match=f"expected {DIMS} values per step, got 2"):
        fitted.log_densities(np.zeros((2, 2)))


def test_malformed_model_dict_names_the_source(fitted: KernelSequenceModel) -> None:
    data = fitted.to_dict()
    del data["references"]
    with pytest.raises(FusionError, match="m.json: missing field 'kernel.references'"):
        KernelSequenceModel.from_dict(data, "m.json")
    data = fitted.to_dict()
    data["references"] = [[0.0]]
    with pytest.raises(FusionError, match=r"m.json: field 'kernel.references': expected an array "
                                          r"of shape n x n x n, found 'shape \(1, 1\)'"):
        KernelSequenceModel.from_dict(data, "m.json")
