"""The state model's bounds: at most MAX_STATES training states, queries in blocks."""

from __future__ import annotations

import numpy as np
import pytest

from fusion import neighbours
from fusion.neighbours import StateNeighbours


def _states(m: int) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(3)
    labels = ["a" if i % 3 else "b" for i in range(m)]
    shift = np.array([[1.0 if v == "a" else -1.0] * 4 for v in labels])
    return rng.normal(size=(m, 4)) + shift, labels


def test_above_the_cap_an_evenly_spaced_subsample_is_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    x, labels = _states(1000)
    monkeypatch.setattr(neighbours, "MAX_STATES", 250)
    model = StateNeighbours().fit(x, labels)
    assert model.states_.shape == (250, 4)
    assert abs(model.class_states_[0] / 250 - 2 / 3) < 0.01  # the classes keep their shares
    again = StateNeighbours().fit(x, labels)
    np.testing.assert_array_equal(model.states_, again.states_)  # deterministic
    under = StateNeighbours().fit(x[:250], labels[:250])  # at the cap: every state
    assert under.states_.shape == (250, 4)


def test_queries_judged_in_blocks_give_the_same_likelihoods(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    x, labels = _states(400)
    model = StateNeighbours(k=7).fit(x, labels)
    queries = np.random.default_rng(4).normal(size=(50, 4))
    whole = model.log_likelihood(queries)
    monkeypatch.setattr(neighbours, "_BLOCK", 400 * 3)  # 3 queries a block
    np.testing.assert_array_equal(model.log_likelihood(queries), whole)
    assert whole.shape == (50, 2) and np.ptp(whole[:, 0]) > 0
