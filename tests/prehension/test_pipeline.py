"""The Python API of docs/cli.md (load, train, classify, evaluate, Model) and the issue's
acceptance.

Acceptance, on simulated multimodal sessions of subjects the model never saw:
task and grasp accuracy >= 0.95 each; the fused classifier not worse than the
best single model; the decision above 0.7 and stable by the end of the lift
phase in >= 80 % of trials.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import prehension
from datasets.errors import DatasetError
from datasets.mcap_io import write_session_mcap
from datasets.session import Session
from datasets.synthetic import simulate_dataset
from fusion.errors import FusionError, ModelMismatchError
from fusion.model_file import save_model
from prehension.pipeline import Classification, Model

#: Fields of one ``classify --json`` line (docs/cli.md).
CLASSIFY_FIELDS = {"input", "target", "label", "confidence", "decided", "decided_at_step",
                   "steps", "models", "weights", "in_distribution"}
STEP_FIELDS = {"step", "phase", "t_end", "complete", "posterior"}
#: Acceptance thresholds of the issue.
MIN_ACCURACY = 0.95
MIN_DECIDED_BY_LIFT = 0.8
THRESHOLD = 0.7


# -- the Python API on MCAP files -----------------------------------------------------
@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three subjects, one trial of each (task, grasp) pair, as MCAP files."""
    root = tmp_path_factory.mktemp("mcap")
    for session in simulate_dataset(3, 1, 5):
        write_session_mcap(session, root / f"{session.name}.mcap")
    return root


@pytest.fixture(scope="module")
def loaded(folder: Path) -> list[Session]:
    return prehension.load(folder)


@pytest.fixture(scope="module")
def task_model(loaded: list[Session]) -> Model:
    return prehension.train(loaded, target="task")


def test_load_reads_every_mcap_file_with_its_labels(folder: Path, loaded: list[Session]) -> None:
    originals = {s.name: s for s in simulate_dataset(3, 1, 5)}
    assert sorted(s.name for s in loaded) == sorted(originals)
    for session in loaded:
        original = originals[session.name]
        assert session.labels == original.labels
        assert session.tracker is not None and original.tracker is not None
        np.testing.assert_allclose(session.tracker.positions, original.tracker.positions,
                                   atol=1e-9)
        assert session.glove is not None and session.tactile is not None
    extra = prehension.load(folder / f"{loaded[0].name}.mcap", labels={"room": "lab"})
    assert len(extra) == 1 and extra[0].labels["room"] == "lab"


def test_train_gives_a_readable_model(task_model: Model) -> None:
    assert task_model.target == "task"
    assert task_model.classes == ("pick-and-lift", "pick-and-place")
    assert task_model.n_sessions == 12
    text = repr(task_model)
    assert text.startswith("Model(target='task', classes=['pick-and-lift', 'pick-and-place']")
    assert "sessions=12" in text and "trajectory" in text
    assert task_model.grasp_model is not None  # every session has a glove


def test_saved_model_loads_and_classifies_identically(
    task_model: Model, loaded: list[Session], tmp_path: Path
) -> None:
    path = tmp_path / "task.json"
    task_model.save(path)
    json.loads(path.read_text())
    again = Model.load(path)
    assert repr(again) == repr(task_model)
    assert again.step_config == task_model.step_config
    for session in loaded[:4]:
        a = prehension.classify(task_model, session)
        b = prehension.classify(again, session)
        np.testing.assert_array_equal(a.recognition.history, b.recognition.history)
        assert a.to_dict() == b.to_dict()


def test_classify_result_has_the_spec_fields(task_model: Model, loaded: list[Session]) -> None:
    result = prehension.classify(task_model, loaded[0])
    assert isinstance(result, Classification)
    text = repr(result)
    assert text.startswith(f"Classification({loaded[0].name!r}: task={result.label} p=")
    assert "decided_at_step=" in text
    d = result.to_dict()
    assert set(d) == CLASSIFY_FIELDS
    assert d["input"] == loaded[0].name and d["target"] == "task"
    assert d["label"] in task_model.classes
    assert 0.5 <= d["confidence"] <= 1.0
    assert d["decided"] == (d["confidence"] >= THRESHOLD)
    assert d["decided_at_step"] is None or 1 <= d["decided_at_step"] <= len(d["steps"])
    assert [s["phase"] for s in d["steps"]][:3] == ["reach", "load", "lift"]
    for i, step in enumerate(d["steps"]):
        assert set(step) == STEP_FIELDS
        assert step["step"] == i + 1
        assert set(step["posterior"]) == set(task_model.classes)
        assert sum(step["posterior"].values()) == pytest.approx(1.0, abs=1e-5)
    assert set(d["models"]) == set(task_model.recogniser.model_names())
    assert sum(d["weights"].values()) == pytest.approx(1.0, abs=1e-5)
    json.dumps(d, allow_nan=False)
    assert prehension.classify(task_model, loaded[0], name="x.mcap").to_dict()["input"] == "x.mcap"


def test_classify_refuses_a_session_of_other_classes(
    task_model: Model, loaded: list[Session]
) -> None:
    other = loaded[0].with_labels({"task": "place-or-remove"})
    with pytest.raises(ModelMismatchError, match=r"other\.mcap: task='place-or-remove' is not a "
                                                 r"class of the model"):
        prehension.classify(task_model, other, name="other.mcap")


def test_errors_of_a_trial_name_the_input(task_model: Model, loaded: list[Session]) -> None:
    from tasks.errors import TaskError

    glove_only = Session(name=loaded[0].name, glove=loaded[0].glove)
    with pytest.raises(TaskError, match=r"^gloves\.mcap: no tracker or camera stream"):
        prehension.classify(task_model, glove_only, name="gloves.mcap")
    two = loaded[0].until(float(loaded[0].tracker.t[1]))  # type: ignore[union-attr]
    with pytest.raises(TaskError, match=r"^short\.mcap: hand trajectory: needed at least 3"):
        prehension.classify(task_model, two, name="short.mcap")


def test_train_errors(loaded: list[Session]) -> None:
    with pytest.raises(FusionError, match="--target: expected one of task, grasp, got 'object'"):
        prehension.train(loaded, target="object")
    unlabelled = [Session(name="bare", tracker=loaded[0].tracker), *loaded[1:]]
    with pytest.raises(DatasetError, match="bare: label 'task' is missing"):
        prehension.train(unlabelled, target="task")
    places = [s for s in loaded if s.labels["task"] == "pick-and-place"]
    with pytest.raises(FusionError, match="at least two classes"):
        prehension.train(places, target="task")


def test_model_load_refuses_other_files(tmp_path: Path) -> None:
    path = tmp_path / "baseline.json"
    save_model(path, {"kind": "baseline", "target": "task", "classes": ["a", "b"],
                      "recogniser": {}, "step_config": {}})
    with pytest.raises(ModelMismatchError, match="baseline.json: field 'kind': expected one of "
                                                 "'recogniser', found 'baseline'"):
        Model.load(path)


def test_evaluate_reports_the_spec_fields(loaded: list[Session]) -> None:
    result = prehension.evaluate(loaded, target="grasp", folds="subject")
    d = result.to_dict()
    assert {"target", "folds", "n", "accuracy", "confusion", "early", "baseline"} <= set(d)
    assert d["target"] == "grasp" and d["folds"] == "subject" and d["n"] == 12
    assert sum(sum(row.values()) for row in d["confusion"].values()) == 12
    correct = sum(d["confusion"][c].get(c, 0) for c in d["confusion"])
    assert d["accuracy"] == pytest.approx(correct / 12, abs=1e-4)
    assert [e["fraction"] for e in d["early"]] == [0.2, 0.4, 0.6, 0.8, 1.0]
    assert d["early"][-1]["accuracy"] == d["accuracy"]
    assert set(d["baseline"]) >= {"name", "accuracy"}
    assert set(result.per_fold) == {"s01", "s02", "s03"}
    with pytest.raises(FusionError, match="--folds: expected 'subject' or a number"):
        prehension.evaluate(loaded, target="grasp", folds="half")


# -- the acceptance ------------------------------------------------------------
@dataclass(frozen=True)
class Outcome:
    """Unseen-subject results of one target."""

    truth: list[str]
    results: list[Classification]

    def accuracy(self) -> float:
        return float(np.mean([r.label == t for r, t in zip(self.results, self.truth,
                                                              strict=True)]))

    def model_accuracy(self) -> dict[str, float]:
        """Accuracy of each single model's final posterior."""
        def label(posterior: dict[str, float]) -> str:
            return max(posterior, key=lambda c: posterior[c])

        names = self.results[0].recognition.models
        return {m: float(np.mean([label(r.recognition.models[m]) == t
                                  for r, t in zip(self.results, self.truth, strict=True)]))
                for m in names}

    def decided_by_lift(self) -> float:
        """Share of trials decided (>= 0.7, never changing after) by the end of the lift."""
        hits = []
        for r in self.results:
            phases = [s.phase for s in r.recognition.steps]
            step = r.decided_at_step
            hits.append(step is not None and step <= phases.index("lift") + 1)
        return float(np.mean(hits))


@pytest.fixture(scope="module")
def split() -> tuple[dict[str, Model], list[Session]]:
    """Models trained on 5 simulated subjects, and 3 others' sessions (2 trials of each pair)."""
    sessions = list(simulate_dataset(8, 2, 13))
    held_out = {"s06", "s07", "s08"}
    train = [s for s in sessions if s.labels["subject"] not in held_out]
    test = [s for s in sessions if s.labels["subject"] in held_out]
    return {t: prehension.train(train, target=t) for t in ("task", "grasp")}, test


@pytest.fixture(scope="module")
def unseen(split: tuple[dict[str, Model], list[Session]]) -> dict[str, Outcome]:
    models, test = split
    return {target: Outcome([s.labels[target] for s in test],
                            [prehension.classify(model, s) for s in test])
            for target, model in models.items()}


def test_sessions_cut_during_the_reach_classify_with_the_task_undecided(
    split: tuple[dict[str, Model], list[Session]],
) -> None:
    """Before contact the reach is the step in progress; the task cannot show yet."""
    models, test = split
    confidence = []
    for session in test:
        contact = session.truth_phases[0].end
        for target, model in models.items():
            result = prehension.classify(model, session, until=0.6 * contact).recognition
            assert [(s.phase, s.complete) for s in result.steps] == [("reach", False)]
            if target == "task":
                confidence.append(result.confidence)
    assert np.mean(confidence) < THRESHOLD, confidence


@pytest.mark.parametrize("target", ["task", "grasp"])
def test_acceptance_unseen_subjects_are_recognised(
    target: str, unseen: dict[str, Outcome]
) -> None:
    assert unseen[target].accuracy() >= MIN_ACCURACY, unseen[target].accuracy()


@pytest.mark.parametrize("target", ["task", "grasp"])
def test_acceptance_fusion_is_not_worse_than_the_best_single_model(
    target: str, unseen: dict[str, Outcome]
) -> None:
    single = unseen[target].model_accuracy()
    assert unseen[target].accuracy() >= max(single.values()), single


@pytest.mark.parametrize("target", ["task", "grasp"])
def test_acceptance_decided_by_the_end_of_the_lift(
    target: str, unseen: dict[str, Outcome]
) -> None:
    assert unseen[target].decided_by_lift() >= MIN_DECIDED_BY_LIFT, unseen[target].decided_by_lift()


def test_a_fusion_error_names_the_input(task_model: Model, loaded: list[Session],
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(trial: object) -> None:
        raise FusionError("every class has zero likelihood")

    monkeypatch.setattr(task_model.recogniser, "classify", refuse)
    with pytest.raises(FusionError, match=r"^s\.mcap: every class has zero likelihood$"):
        prehension.classify(task_model, loaded[0], name="s.mcap")
