"""Tests of tasks.grasp_types: flexure prototypes learned with and without labels."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tasks.errors import NotFittedError, TaskError
from tasks.grasp_types import GraspTypeModel

#: Mean raw flexure (22 sensors) of three synthetic hand shapes.
OPEN, CYLINDER, FIST = 30.0, 120.0, 220.0


def glove_frames(rng: np.random.Generator, levels: list[float], per_level: int) -> np.ndarray:
    """Raw 0-255 frames: a per-sensor pattern scaled to each flexion level, plus noise."""
    pattern = np.linspace(0.8, 1.2, 22)
    frames = [
        np.clip(level * pattern + rng.normal(0.0, 8.0, size=(per_level, 22)), 0, 255)
        for level in levels
    ]
    return np.vstack(frames).round()


def test_unsupervised_types_recover_flexion_levels_ordered_by_flexure() -> None:
    rng = np.random.default_rng(11)
    frames = glove_frames(rng, [FIST, OPEN, CYLINDER], per_level=60)
    model = GraspTypeModel(n_types=3, seed=4).fit(frames)
    predicted = model.predict(frames)
    # Types are numbered by increasing flexure: open 0, cylinder 1, fist 2.
    np.testing.assert_array_equal(predicted, np.repeat([2, 0, 1], 60))
    assert model.type_names_ == ("type-0", "type-1", "type-2")
    again = GraspTypeModel(n_types=3, seed=99).fit(frames)
    np.testing.assert_allclose(again.prototypes_, model.prototypes_)


def test_supervised_prototypes_are_per_label_means() -> None:
    rng = np.random.default_rng(5)
    frames = glove_frames(rng, [OPEN, FIST], per_level=40)
    labels = ["low"] * 40 + ["high"] * 40
    model = GraspTypeModel().fit(frames, labels)
    assert model.type_names_ == ("high", "low")
    np.testing.assert_allclose(model.prototypes_[1], frames[:40].mean(axis=0) / 255.0)
    new = glove_frames(rng, [FIST, OPEN], per_level=10)
    np.testing.assert_array_equal(model.predict(new), np.repeat([0, 1], 10))
    counts = model.counts(new, np.array([0, 5, 20]))
    np.testing.assert_array_equal(counts, [[5, 0], [5, 10]])


def test_unit_normalisation_ignores_overall_flexion() -> None:
    frames = np.array([[10.0, 200.0], [20.0, 400.0], [200.0, 10.0], [100.0, 5.0]])
    model = GraspTypeModel(n_types=2, normalization="unit").fit(frames)
    labels = model.predict(frames)
    assert labels[0] == labels[1] and labels[2] == labels[3] and labels[0] != labels[2]


def test_json_round_trip_predicts_the_same() -> None:
    rng = np.random.default_rng(2)
    frames = glove_frames(rng, [OPEN, CYLINDER, FIST], per_level=20)
    model = GraspTypeModel(n_types=3).fit(frames)
    restored = GraspTypeModel.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_array_equal(restored.predict(frames), model.predict(frames))
    broken = model.to_dict()
    del broken["prototypes"]
    with pytest.raises(TaskError, match="model: missing field 'grasp_model.prototypes'"):
        GraspTypeModel.from_dict(broken)
    with pytest.raises(TaskError, match="field 'grasp_model.version': expected an integer in "
                                        r"\[1, 1\], found 7"):
        GraspTypeModel.from_dict({**model.to_dict(), "version": 7})


def test_errors_before_fit_and_on_bad_frames() -> None:
    with pytest.raises(NotFittedError, match="call fit"):
        GraspTypeModel().predict(np.zeros((2, 22)))
    model = GraspTypeModel(n_types=2).fit(np.array([[0.0] * 22, [255.0] * 22]))
    with pytest.raises(TaskError, match="expected 22 sensors as at fit, got 18"):
        model.predict(np.zeros((3, 18)))
    with pytest.raises(TaskError, match="needed at least n_types=4 distinct frames, given 1"):
        GraspTypeModel(n_types=4).fit(np.zeros((10, 22)))
    with pytest.raises(TaskError, match="labels: expected 2 labels"):
        GraspTypeModel().fit(np.zeros((2, 22)), ["a"])
