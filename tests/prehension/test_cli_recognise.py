"""The recognition commands (train, classify, evaluate, demo) and their bad input (docs/cli.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.bench_online_multimodal import cut_raw_folder
from datasets.mcap_io import write_session_mcap
from datasets.session import Session
from datasets.synthetic import simulate_dataset
from tests.prehension._cli import PREFIX, assert_one_line_error, run

CLASSIFY_FIELDS = {"input", "target", "label", "confidence", "decided", "decided_at_step",
                   "steps", "models", "weights", "in_distribution"}
EVALUATE_FIELDS = {"target", "folds", "n", "accuracy", "confusion", "early", "baseline"}




@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """MCAP sessions of 3 subjects, a task model trained on them, and bad sessions."""
    root = tmp_path_factory.mktemp("recognise")
    sessions = root / "sessions"
    sessions.mkdir()
    simulated = list(simulate_dataset(3, 1, 5))
    for session in simulated:
        write_session_mcap(session, sessions / f"{session.name}.mcap")
    first = simulated[0]
    bad = root / "bad"
    bad.mkdir()
    write_session_mcap(first.with_labels({"task": "place-or-remove"}), bad / "removal.mcap")
    write_session_mcap(Session(name=first.name, labels=dict(first.labels), glove=first.glove),
                       bad / "gloves.mcap")
    write_session_mcap(first.until(0.02), bad / "short.mcap")
    model = root / "task.json"
    result = run("train", sessions, "--target", "task", "-o", model)
    assert result.exit_code == 0, result.output
    return {"sessions": sessions, "model": model, "bad": bad, "root": root}


def test_train_writes_a_model_and_says_so(data: dict[str, Path], tmp_path: Path) -> None:
    assert data["model"].is_file()
    document = json.loads(data["model"].read_text())
    assert document["kind"] == "recogniser" and document["target"] == "task"
    out = tmp_path / "grasp.json"
    result = run("train", data["sessions"], "--target", "grasp", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["model"] == str(out) and summary["classes"] == ["side", "top"]
    assert summary["sessions"] == 12
    assert out.is_file()
    plain = run("train", data["sessions"], "--target", "grasp", "-o", tmp_path / "g2.json")
    assert plain.stdout.startswith("trained grasp model on 12 sessions (side, top)")


def test_classify_json_prints_one_line_per_input(data: dict[str, Path]) -> None:
    inputs = sorted(data["sessions"].glob("*.mcap"))[:3]
    result = run("classify", data["model"], *inputs, "--json")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 3
    for line, path in zip(lines, inputs, strict=True):
        record = json.loads(line)
        assert set(record) == CLASSIFY_FIELDS
        assert record["input"] == str(path)
        assert record["target"] == "task"
        assert record["label"] == path.stem.split("_")[1]
        assert record["steps"][0]["phase"] == "reach"
        assert set(record["steps"][0]) == {"step", "phase", "t_end", "complete", "posterior"}
    folder = run("classify", data["model"], data["sessions"], "--json", "--target", "task")
    assert len(folder.stdout.splitlines()) == 12


def test_classify_prints_the_per_step_table(data: dict[str, Path]) -> None:
    path = sorted(data["sessions"].glob("*.mcap"))[0]
    result = run("classify", data["model"], path)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith(f"{path}: task = ")
    assert "pick-and-lift" in lines[1] and "pick-and-place" in lines[1]
    assert [line.split()[1] for line in lines[2:5]] == ["reach", "load", "lift"]


def test_classify_of_labelled_inputs_ends_with_the_accuracy(data: dict[str, Path],
                                                            tmp_path: Path) -> None:
    inputs = sorted(data["sessions"].glob("*.mcap"))
    result = run("classify", data["model"], *inputs)
    assert result.exit_code == 0, result.output
    last = result.stdout.splitlines()[-1]
    correct = sum(
        json.loads(line)["label"] == path.stem.split("_")[1]
        for line, path in zip(run("classify", data["model"], *inputs, "--json").stdout.splitlines(),
                              inputs, strict=True))
    assert last.startswith(f"accuracy {correct}/{len(inputs)} = ")
    # An input without the target label: nothing to score, so no accuracy line.
    first = next(iter(simulate_dataset(1, 1, 9)))
    unlabelled = tmp_path / "unlabelled.mcap"
    write_session_mcap(Session(name="u", labels={}, tracker=first.tracker, glove=first.glove,
                               tactile=first.tactile), unlabelled)
    mixed = run("classify", data["model"], inputs[0], unlabelled)
    assert mixed.exit_code == 0, mixed.output
    assert not any(line.startswith("accuracy") for line in mixed.stdout.splitlines())


def _four_sessions(data: dict[str, Path], folder: Path) -> Path:
    """Two sessions of each grasp (links): an evaluation at a third of the cost."""
    for path in sorted(data["sessions"].glob("s0[12]_pick-and-place_*.mcap")):
        (folder / path.name).symlink_to(path)
    return folder


def test_evaluate_says_how_many_folds_it_used(data: dict[str, Path], tmp_path: Path) -> None:
    four = _four_sessions(data, tmp_path)
    result = run("evaluate", four, "--target", "grasp", "--folds", "1000", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["folds"] == "4"
    human = run("evaluate", four, "--target", "grasp", "--folds", "1000")
    assert "folds = 4 (asked for 1000; there are 4 sessions)" in human.stdout


def test_evaluate_of_one_subject_says_so(data: dict[str, Path], tmp_path: Path) -> None:
    # leave-one-subject-out of one subject trains on nothing: it said "training
    # needs at least two classes of 'task', found []" of a folder holding both
    for path in sorted(data["sessions"].glob("s01_*.mcap")):
        (tmp_path / path.name).symlink_to(path)
    line = assert_one_line_error(run("evaluate", tmp_path, "--target", "task"))
    assert "--folds subject: expected sessions of at least 2 subjects, found 1 (s01)" in line
    assert "--folds N" in line


def test_evaluate_json_has_the_spec_fields(data: dict[str, Path], tmp_path: Path) -> None:
    result = run("evaluate", data["sessions"], "--target", "grasp", "--json")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert EVALUATE_FIELDS <= set(record)
    assert record["target"] == "grasp" and record["folds"] == "subject" and record["n"] == 12
    assert set(record["confusion"]) == {"side", "top"}
    assert all({"fraction", "accuracy"} <= set(e) for e in record["early"])
    assert {"name", "accuracy"} <= set(record["baseline"])
    text = run("evaluate", _four_sessions(data, tmp_path), "--target", "grasp", "--folds", "2")
    assert text.exit_code == 0, text.output
    assert text.stdout.startswith("grasp: 4 sessions, folds = 2")
    assert "early recognition" in text.stdout


def test_demo_prints_the_per_phase_table() -> None:
    result = run("demo", "--subjects", "3", "--trials", "1")
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert out.startswith("simulated 12 sessions of 3 subjects")
    assert "== task: accuracy" in out and "== grasp: accuracy" in out
    assert out.count("per-phase probabilities") == 2
    for phase in ("reach", "load", "lift", "transport", "release", "withdraw"):
        assert f" {phase} " in out
    assert out.rstrip().splitlines()[-1].startswith("done in ")


def test_demo_refuses_too_few_subjects() -> None:
    result = run("demo", "--subjects", "2")
    assert result.exit_code == 2
    assert "expected at least 3 subjects" in result.stderr


# -- bad input ---------------------------------------------------------------------------
def test_model_of_another_target(data: dict[str, Path]) -> None:
    path = sorted(data["sessions"].glob("*.mcap"))[0]
    result = run("classify", data["model"], path, "--target", "grasp")
    line = assert_one_line_error(result, str(data["model"]), "target 'task'", "not 'grasp'")
    assert line.count(PREFIX) == 1


def test_model_of_other_classes(data: dict[str, Path]) -> None:
    path = data["bad"] / "removal.mcap"
    assert_one_line_error(run("classify", data["model"], path), str(path),
                          "task='place-or-remove'", "pick-and-place")


def test_session_without_a_tracker_stream(data: dict[str, Path]) -> None:
    path = data["bad"] / "gloves.mcap"
    assert_one_line_error(run("classify", data["model"], path, "--json"), str(path),
                          "no tracker or camera stream")


def _cut_to_frames(source: Path, target: Path, frames: int) -> None:
    """``source`` (a raw session folder) as if the recording had stopped after
    ``frames`` tracker frames (each device file cut at that time)."""
    meta = json.loads((source / "session.json").read_text())
    polhemus = (source / meta["polhemus"]["file"]).read_text().split()
    stations = len(meta["polhemus"]["stations"])
    numbers = sorted({int(v) for v in polhemus[1::8]})  # frame numbers, 8 columns a row
    assert len(polhemus) % 8 == 0 and len(numbers) * stations * 8 == len(polhemus)
    cut_raw_folder(source, target, (numbers[frames - 1] + 0.5) / numbers[-1])


def test_a_multimodal_recording_of_a_few_samples_is_undecided_not_refused(
    data: dict[str, Path],
) -> None:
    """Only fewer than 3 tracker samples hold no evidence; a raw folder cut after 3
    or 10 frames (a few milliseconds, far too short for the paper's 9-point
    filter) classifies with exit 0: the reach in progress, nothing decided."""
    raw = data["root"] / "raw"
    assert run("simulate", raw, "--raw", "--subjects", "1", "--trials", "1",
               "--seed", "8").exit_code == 0
    source = sorted(raw.iterdir())[0]
    for frames in (3, 10):
        cut = data["root"] / f"cut{frames}"
        _cut_to_frames(source, cut, frames)
        result = run("classify", data["model"], cut, "--json")
        assert result.exit_code == 0, result.output
        record = json.loads(result.stdout)
        assert record["decided"] is False and record["confidence"] < 0.6
        assert [(s["phase"], s["complete"]) for s in record["steps"]] == [("reach", False)]
    two = data["root"] / "cut2"
    _cut_to_frames(source, two, 2)
    assert_one_line_error(run("classify", data["model"], two, "--json"), str(two),
                          "needed at least 3 samples", "given 2")
    short = data["bad"] / "short.mcap"  # 5 samples
    assert run("classify", data["model"], short, "--json").exit_code == 0


def test_training_on_one_class_leaves_no_model(data: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    places = [p for p in data["sessions"].glob("*.mcap") if "pick-and-place" in p.name]
    result = run("train", *places, "--target", "task", "-o", out)
    assert_one_line_error(result, "labels", "at least two classes")
    assert not out.exists()


def test_unreadable_model_file(data: dict[str, Path], tmp_path: Path) -> None:
    model = tmp_path / "junk.json"
    model.write_text("{not json")
    path = sorted(data["sessions"].glob("*.mcap"))[0]
    assert_one_line_error(run("classify", model, path), str(model))


@pytest.mark.parametrize("command", ["train", "evaluate", "classify"])
def test_unknown_target_is_a_usage_error(command: str, data: dict[str, Path]) -> None:
    if command == "classify":
        args: list[str | Path] = [data["model"], data["sessions"]]
    else:
        args = [data["sessions"], "-o", data["root"] / "x.json"] if command == "train" else [
            data["sessions"]]
    result = run(command, *args, "--target", "object")
    assert result.exit_code == 2, result.output
    assert "'object' is not one of 'task', 'grasp'" in result.stderr
    assert "Traceback" not in result.output
    assert not (data["root"] / "x.json").exists()
