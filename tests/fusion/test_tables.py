"""Learning tables: Laplace succession, likelihood modes, round trip, errors."""

import numpy as np
import pytest

from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.tables import LearningTable


def counts_two_classes() -> tuple[np.ndarray, list[str]]:
    # 3 trials, 2 steps, 3 features; classes "top" (2 trials), "side" (1 trial)
    counts = np.array(
        [
            [[4, 0, 0], [1, 1, 0]],  # top
            [[2, 2, 0], [3, 1, 0]],  # top
            [[0, 0, 5], [0, 2, 2]],  # side
        ],
        dtype=float,
    )
    return counts, ["top", "top", "side"]


def test_laplace_on_mean_histogram():
    counts, labels = counts_two_classes()
    table = LearningTable().fit(counts, labels)
    assert table.classes_ == ("side", "top")
    assert table.tables_.shape == (2, 2, 3)
    # top, step 0: mean counts (3, 1, 0), n = 4, |F| = 3 -> (4, 2, 1) / 7
    np.testing.assert_allclose(table.tables_[1, 0], [4 / 7, 2 / 7, 1 / 7])
    # zero counts give (0 + 1) / (n + |F|): side, step 0, n = 5
    assert table.tables_[0, 0, 0] == pytest.approx(1 / 8)
    np.testing.assert_allclose(table.tables_.sum(axis=2), 1.0)


def test_laplace_parameter():
    counts, labels = counts_two_classes()
    table = LearningTable(laplace=0.5).fit(counts, labels)
    # side, step 1: counts (0, 2, 2), n = 4 -> (0.5, 2.5, 2.5) / 5.5
    np.testing.assert_allclose(table.tables_[0, 1], np.array([0.5, 2.5, 2.5]) / 5.5)


def test_update_modes():
    counts, labels = counts_two_classes()
    observed = np.array([1.0, 0.0, 3.0])
    dominant = LearningTable(update="dominant").fit(counts, labels)
    multinomial = LearningTable(update="counts").fit(counts, labels)
    tempered = LearningTable(update="mean").fit(counts, labels)
    log_p = np.log(multinomial.tables_[:, 0, :])
    np.testing.assert_allclose(dominant.log_likelihood(0, observed), log_p[:, 2])
    np.testing.assert_allclose(multinomial.log_likelihood(0, observed), log_p @ observed)
    np.testing.assert_allclose(tempered.log_likelihood(0, observed), log_p @ (observed / 4))
    np.testing.assert_allclose(multinomial.log_likelihood(1, np.zeros(3)), [0.0, 0.0])


def test_steps_beyond_learned_use_last_table():
    counts, labels = counts_two_classes()
    table = LearningTable().fit(counts, labels)
    observed = np.array([0.0, 2.0, 1.0])
    np.testing.assert_allclose(table.log_likelihood(7, observed), table.log_likelihood(1, observed))


def test_round_trip():
    rng = np.random.default_rng(5)
    counts = rng.integers(0, 6, size=(12, 8, 9)).astype(float)
    labels = ["side" if k % 3 else "top" for k in range(12)]
    table = LearningTable(laplace=2.0, update="mean").fit(counts, labels)
    again = LearningTable.from_dict(table.to_dict())
    assert again.classes_ == table.classes_ and again.update == "mean" and again.laplace == 2.0
    np.testing.assert_allclose(again.tables_, table.tables_)
    observed = rng.integers(0, 4, size=9)
    np.testing.assert_allclose(again.log_likelihood(3, observed), table.log_likelihood(3, observed))


def test_errors():
    counts, labels = counts_two_classes()
    with pytest.raises(NotFittedError, match="LearningTable is not fitted"):
        LearningTable().log_likelihood(0, np.zeros(3))
    table = LearningTable().fit(counts, labels)
    with pytest.raises(FusionError, match="expected 3 feature counts, got 9"):
        table.log_likelihood(0, np.zeros(9))
    with pytest.raises(FusionError, match="step: expected a 0-based index"):
        table.log_likelihood(-1, np.zeros(3))
    with pytest.raises(FusionError, match="one label per trial"):
        LearningTable().fit(counts, ["top"])
    with pytest.raises(FusionError, match="3-d array"):
        LearningTable().fit(counts[0], ["top", "top"])
    with pytest.raises(FusionError, match="non-negative"):
        LearningTable().fit(-counts, labels)
    with pytest.raises(FusionError, match="laplace: expected a positive"):
        LearningTable(laplace=0.0).fit(counts, labels)
    with pytest.raises(FusionError, match="update: expected one of"):
        LearningTable(update="median").fit(counts, labels)  # type: ignore[arg-type]
    data = table.to_dict()
    del data["tables"]
    with pytest.raises(ModelMismatchError, match="m.json: missing field 'table.tables'"):
        LearningTable.from_dict(data, "m.json")
