"""Task recogniser on simulated sessions: held-out accuracy, decisions, fusion, persistence."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from datasets.synthetic import simulate_dataset
from fusion.bayes import RecursiveBayes, shrink_by_sample
from fusion.errors import FusionError, NotFittedError
from fusion.recogniser import (
    RecogniserConfig,
    Recognition,
    TaskRecogniser,
    paper_config,
)
from tasks.steps import StepConfig, StepFeatures, extract_steps

#: Subjects held out of training.
HELD_OUT = ("s05", "s06")
#: The papers' steps (docs/design.md#methods): 8 arc-length slices after a per-axis rescale.
PAPER_STEPS = StepConfig(steps="slices", n_steps=8, rescale="per-axis")


@dataclass(frozen=True)
class Split:
    train: list[StepFeatures]
    test: list[StepFeatures]
    train_labels: dict[str, list[str]]
    test_labels: dict[str, list[str]]


def _split(config: StepConfig) -> Split:
    sessions = list(simulate_dataset(6, 2, 0))
    train = [s for s in sessions if s.labels["subject"] not in HELD_OUT]
    test = [s for s in sessions if s.labels["subject"] in HELD_OUT]
    return Split(
        [extract_steps(s, config) for s in train],
        [extract_steps(s, config) for s in test],
        {t: [s.labels[t] for s in train] for t in ("task", "grasp")},
        {t: [s.labels[t] for s in test] for t in ("task", "grasp")},
    )


@pytest.fixture(scope="module")
def split() -> Split:
    return _split(StepConfig())


@pytest.fixture(scope="module")
def fitted(split: Split) -> dict[str, TaskRecogniser]:
    return {t: TaskRecogniser(t).fit(split.train, split.train_labels[t]) for t in ("task", "grasp")}


@pytest.fixture(scope="module")
def results(split: Split, fitted: dict[str, TaskRecogniser]) -> dict[str, list[Recognition]]:
    return {t: [m.classify(f) for f in split.test] for t, m in fitted.items()}


@pytest.mark.parametrize("target", ["task", "grasp"])
def test_held_out_subjects_are_recognised(
    target: str, split: Split, results: dict[str, list[Recognition]]
) -> None:
    truth = split.test_labels[target]
    accuracy = np.mean([r.label == t for r, t in zip(results[target], truth, strict=True)])
    assert accuracy >= 0.9, accuracy
    assert all(r.target == target for r in results[target])


def test_decided_at_step_is_the_first_step_of_a_stable_confident_decision(
    results: dict[str, list[Recognition]],
) -> None:
    threshold = RecogniserConfig().threshold
    for r in [r for rs in results.values() for r in rs]:
        history = r.history
        assert history.shape == (len(r.steps), 2)
        np.testing.assert_allclose(history.sum(axis=1), 1.0)
        final = int(np.argmax(history[-1]))
        assert r.label == ("pick-and-lift", "pick-and-place", "side", "top")[
            final + (2 if r.target == "grasp" else 0)]
        assert r.confidence == pytest.approx(history[-1, final])
        assert r.decided == (r.confidence >= threshold)
        if r.decided_at_step is None:
            assert not r.decided
            continue
        s = r.decided_at_step
        stable = history[s - 1 :]
        assert np.all(np.argmax(stable, axis=1) == final)
        assert np.all(stable.max(axis=1) >= threshold)
        if s > 1:
            before = history[s - 2]
            assert int(np.argmax(before)) != final or before.max() < threshold


def test_steps_carry_the_phase_time_and_fused_posterior(
    split: Split, results: dict[str, list[Recognition]]
) -> None:
    r, features = results["task"][0], split.test[0]
    assert [s.step for s in r.steps] == list(range(1, features.n_steps + 1))
    assert tuple(s.phase for s in r.steps) == features.names
    np.testing.assert_allclose([s.t_end for s in r.steps], features.t_end)
    for s, row in zip(r.steps, r.history, strict=True):
        np.testing.assert_allclose(list(s.posterior.values()), row)
    d = r.to_dict()
    assert set(d) == {"target", "label", "confidence", "decided", "decided_at_step", "steps",
                      "models", "weights"}
    json.dumps(d, allow_nan=False)


def test_online_prefix_matches_the_full_run_so_far(
    split: Split, fitted: dict[str, TaskRecogniser]
) -> None:
    model, features = fitted["task"], split.test[3]
    full = model.classify(features)
    for k in (1, 3, 5):
        part = model.classify(features.prefix(k))
        np.testing.assert_allclose(part.history, full.history[:k], atol=1e-12)


def test_joint_fusion_of_one_model_is_that_models_recursion(split: Split) -> None:
    config = RecogniserConfig(families=("orientation",), kernel=False, neighbours=False,
                              logistic=False)
    model = TaskRecogniser("grasp", config).fit(split.train, split.train_labels["grasp"])
    assert model.used_ == ("orientation",)
    for features in split.test[:4]:
        r = model.classify(features)
        np.testing.assert_allclose(list(r.models["orientation"].values()), r.history[-1])


def test_joint_fusion_adds_the_used_models_evidence(
    split: Split, fitted: dict[str, TaskRecogniser]
) -> None:
    model = fitted["grasp"]
    features = split.test[1]
    r = model.classify(features)
    # 003 eq. 5: one recursive Bayes over the sum of the used models' log-likelihoods,
    # each weighted by the exponent fitted on held-out subjects
    bayes = RecursiveBayes(model.classes_, model.config.threshold,
                           min_probability=model.config.min_probability)
    per_model = model._log_likelihoods(features)
    for i in range(features.n_steps):
        parts = [model.evidence_weights_[m] * ll for m in model.used_
                 if (ll := per_model[m][i]) is not None]
        bayes.update(np.sum(parts, axis=0))
    # reported shrunk by the training set's size (fusion.bayes.shrink_by_sample)
    expected = shrink_by_sample(np.stack(bayes.history), min(model.class_counts_.values()))
    np.testing.assert_allclose(r.history, expected, atol=1e-12)
    assert set(model.used_) < set(model.model_names())  # the selection dropped some
    assert set(model.evidence_weights_) == set(model.used_)
    assert all(0.0 <= w <= 1.0 for w in model.evidence_weights_.values())


def test_calibration_makes_held_out_posteriors_less_extreme(
    split: Split, fitted: dict[str, TaskRecogniser]
) -> None:
    model = fitted["task"]
    # many correlated families: the raw product is overconfident, so some evidence is tempered
    assert min(model.evidence_weights_.values()) < 1.0
    raw = TaskRecogniser("task", RecogniserConfig(calibrate=False)).fit(
        split.train, split.train_labels["task"])
    first_raw = [abs(raw.classify(f).history[0][0] - 0.5) for f in split.test]
    first_cal = [abs(model.classify(f).history[0][0] - 0.5) for f in split.test]
    assert np.mean(first_cal) < np.mean(first_raw)


def test_small_training_sets_cap_the_confidence_but_never_change_the_label(
    split: Split, fitted: dict[str, TaskRecogniser]
) -> None:
    model = fitted["grasp"]
    n, k = min(model.class_counts_.values()), len(model.classes_)
    assert n == 16  # 4 training subjects, 4 sessions of each grasp each
    stored = model.to_dict()
    unshrunk = TaskRecogniser.from_dict({**stored, "config": {**stored["config"], "shrink": False}})
    for features in split.test:
        r, raw = model.classify(features), unshrunk.classify(features)
        assert r.label == raw.label
        assert r.confidence <= (n + 1) / (n + k) + 1e-12
        np.testing.assert_allclose(r.history, (n * raw.history + 1) / (n + k), atol=1e-12)
        np.testing.assert_allclose(r.history.sum(axis=1), 1.0)
    # one session per class of two can never reach the 0.7 decision threshold
    assert shrink_by_sample(np.array([1.0, 0.0]), 1).max() == pytest.approx(2 / 3)
    with pytest.raises(FusionError, match="sessions_per_class"):
        shrink_by_sample(np.array([0.5, 0.5]), 0)


@pytest.fixture(scope="module")
def paper() -> tuple[dict[str, TaskRecogniser], Split]:
    split = _split(PAPER_STEPS)
    models = {t: TaskRecogniser(t, paper_config()).fit(split.train, split.train_labels[t])
              for t in ("task", "grasp")}
    return models, split


def test_paper_config_is_the_papers_choice() -> None:
    config = paper_config()
    assert config.method == "paper"
    assert config.update == "dominant"
    assert config.fusion == "entropy"
    assert not config.kernel
    assert not config.select_models


@pytest.mark.parametrize("target", ["task", "grasp"])
def test_paper_config_runs_with_entropy_weights(
    target: str, paper: tuple[dict[str, TaskRecogniser], Split]
) -> None:
    models, split = paper
    model = models[target]
    assert model.kernel_ is None
    assert set(model.model_names()) <= set(paper_config().families or ())
    assert sum(model.weights_.values()) == pytest.approx(1.0)
    assert all(w >= 0.0 for w in model.weights_.values())
    results = [model.classify(f) for f in split.test]
    truth = split.test_labels[target]
    accuracy = np.mean([r.label == t for r, t in zip(results, truth, strict=True)])
    # the papers' tables are weaker than the default but clearly better than chance
    assert accuracy >= 0.75, accuracy
    r = results[0]
    assert len(r.steps) == 8
    # entropy fusion (000 eq. 23): the fused final posterior is the weighted sum
    expected = np.sum([model.weights_[m] * np.array([r.models[m][c] for c in model.classes_])
                       for m in model.weights_], axis=0)
    np.testing.assert_allclose(r.history[-1], expected / expected.sum(), atol=1e-9)


def test_round_trip_gives_equal_posteriors(
    split: Split, fitted: dict[str, TaskRecogniser], paper: tuple[dict[str, TaskRecogniser], Split]
) -> None:
    pairs = [(fitted["task"], split.test), (paper[0]["grasp"], paper[1].test)]
    for model, trials in pairs:
        copy = TaskRecogniser.from_dict(json.loads(json.dumps(model.to_dict())))
        assert copy.model_names() == model.model_names()
        assert copy.used_ == model.used_
        for features in trials[:6]:
            a, b = model.classify(features), copy.classify(features)
            np.testing.assert_array_equal(a.history, b.history)
            assert a.models == b.models and a.decided_at_step == b.decided_at_step


def test_one_class_training_raises(split: Split) -> None:
    with pytest.raises(FusionError, match="at least two classes of 'task'"):
        TaskRecogniser("task").fit(split.train[:4], ["pick-and-place"] * 4)


def test_unknown_fusion_raises(split: Split) -> None:
    with pytest.raises(FusionError, match="fusion: expected one of joint, entropy"):
        TaskRecogniser("task", RecogniserConfig(fusion="sum")).fit(
            split.train, split.train_labels["task"])


def test_classify_before_fit_raises(split: Split) -> None:
    with pytest.raises(NotFittedError, match="TaskRecogniser is not fitted"):
        TaskRecogniser("task").classify(split.test[0])


def test_trial_without_the_models_features_raises(split: Split) -> None:
    config = RecogniserConfig(families=("orientation",), kernel=False, neighbours=False,
                              logistic=False)
    model = TaskRecogniser("task", config).fit(split.train, split.train_labels["task"])
    bare = StepFeatures("period", split.test[0].names, split.test[0].t_end, {},
                        split.test[0].descriptors)
    with pytest.raises(FusionError, match="none of the model's feature families"):
        model.classify(bare)


def test_malformed_model_names_the_source(fitted: dict[str, TaskRecogniser]) -> None:
    data = fitted["task"].to_dict()
    del data["classes"]
    with pytest.raises(FusionError, match="m.json: missing field 'recogniser.classes'"):
        TaskRecogniser.from_dict(data, "m.json")
