"""Peer baseline: Euclidean distances, resampling, 1-NN, errors."""

import numpy as np
import pytest

from fusion.baseline import NearestNeighbour, euclidean_distances, resample
from fusion.errors import FusionError, NotFittedError


def test_euclidean_distance_is_that_of_the_stacked_points():
    t = np.linspace(0, 2 * np.pi, 60)
    a = np.stack([np.sin(t), np.cos(t), t], axis=1)[None]
    b = np.stack([np.sin(t - 0.4), np.cos(t - 0.4), t - 0.4], axis=1)[None]
    assert euclidean_distances(a, a)[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert euclidean_distances(a, b)[0, 0] == pytest.approx(np.linalg.norm(a - b))


def test_resample_by_index():
    points = np.array([[0.0, 0, 0], [1, 2, 0], [2, 4, 0]])
    np.testing.assert_allclose(resample(points, 5)[:, 1], [0, 1, 2, 3, 4])


def test_nearest_neighbour_separates_two_shapes():
    rng = np.random.default_rng(32)

    def trial(kind: str) -> np.ndarray:
        n = int(rng.integers(80, 160))
        s = np.linspace(0, 1, n)
        # lift: rises and stays up on a curved path; place: up and down on a straight one
        height = 0.3 * (s if kind == "lift" else np.sin(np.pi * s))
        path = np.stack([s, 0.5 * s**2 if kind == "lift" else 0.5 * s, height], axis=1)
        return path + rng.normal(scale=0.01, size=path.shape)

    kinds = ["lift", "place"] * 6
    model = NearestNeighbour(n_points=40)
    model.fit([trial(k) for k in kinds], kinds)
    assert model.classes_ == ("lift", "place")
    truth = ["place", "lift", "lift", "place"]
    assert model.predict([trial(k) for k in truth]) == truth


def test_errors():
    with pytest.raises(NotFittedError, match="NearestNeighbour is not fitted"):
        NearestNeighbour().predict([np.zeros((5, 3))])
    model = NearestNeighbour(n_points=10).fit([np.zeros((5, 3)), np.ones((7, 3))], ["a", "b"])
    with pytest.raises(FusionError, match="expected 3-d points like the training data, got 2-d"):
        model.predict([np.zeros((5, 2))])
    with pytest.raises(FusionError, match=r"trajectories\[1\]: expected shape \(n >= 2, d\)"):
        model.predict([np.zeros((5, 3)), np.zeros((1, 3))])
    with pytest.raises(FusionError, match="one label per trajectory"):
        NearestNeighbour().fit([np.zeros((5, 3))], ["a", "b"])
    with pytest.raises(FusionError, match="n_points: expected at least 2"):
        resample(np.zeros((3, 3)), 1)


def load_polhemus(root):
    """Wrist positions, class folder and user of every trajectory of the real dataset."""
    from datasets.fastrak import read_traj

    rows = []
    for folder in ("pick_and_place", "placements_removals"):
        for path in sorted((root / folder).glob("*.traj")):
            user = path.name.split("_")[0]
            tracker = read_traj(path).tracker
            assert tracker is not None
            rows.append((tracker.positions[:, 0, :], folder, user))
    return rows


def leave_one_user_out(rows, model, users=None):
    correct = total = 0
    for user in users or sorted({row[2] for row in rows}):
        train = [row for row in rows if row[2] != user]
        test = [row for row in rows if row[2] == user]
        model.fit([row[0] for row in train], [row[1] for row in train])
        predicted = model.predict([row[0] for row in test])
        correct += sum(p == row[1] for p, row in zip(predicted, test, strict=True))
        total += len(test)
    return correct / total


def test_peer_accuracy_on_real_folds(polhemus_dataset):
    """The peers report 1-NN Euclidean 0.991 on these folds (100 points); 327/330 = 0.991
    when measured."""
    rows = load_polhemus(polhemus_dataset)
    assert len(rows) == 330
    assert leave_one_user_out(rows, NearestNeighbour()) >= 0.985
