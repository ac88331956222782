"""A model knows what it can judge (issue 9), through the CLI.

A model trained on wrist-only tracker sessions (metres)
refuses a camera track (pixels), flags a session 12 times longer than any it
saw and one with streams it never saw, and keeps a recording cut early in
distribution; a model trained with glove and tactile refuses a tracker-only
session.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from datasets.mcap_io import write_session_mcap
from datasets.session import CameraStream, Session, TrackerStream
from datasets.synthetic import simulate_dataset
from tests.prehension._cli import assert_one_line_error, run


def _tracker_only(session: Session) -> Session:
    """The hand sensor alone, as the wrist of the real .traj recordings."""
    tracker = session.tracker
    assert tracker is not None
    k = tracker.stations.index(tracker.hand_role())
    wrist = TrackerStream(tracker.t, tracker.positions[:, k : k + 1],
                          tracker.orientations[:, k : k + 1], ("wrist",), tracker.frame)
    return replace(session, tracker=wrist, glove=None, tactile=None)


def _repeated(session: Session, times: int) -> Session:
    tracker = session.tracker
    assert tracker is not None
    period = float(tracker.t[-1] - tracker.t[0]) + float(np.median(np.diff(tracker.t)))
    t = np.concatenate([tracker.t + k * period for k in range(times)])
    return replace(session, tracker=TrackerStream(
        t, np.tile(tracker.positions, (times, 1, 1)), np.tile(tracker.orientations, (times, 1, 1)),
        tracker.stations, tracker.frame))


def _scaled(session: Session, factor: float) -> Session:
    """The positions times ``factor``: a recording in other units."""
    tracker = session.tracker
    assert tracker is not None
    return replace(session, tracker=replace(tracker, positions=tracker.positions * factor))


def _still(session: Session) -> Session:
    """The first sample held for the whole recording: a hand that never moves."""
    tracker = session.tracker
    assert tracker is not None
    n = tracker.samples
    return replace(session, tracker=replace(
        tracker, positions=np.repeat(tracker.positions[:1], n, axis=0),
        orientations=np.repeat(tracker.orientations[:1], n, axis=0)))


def _camera(session: Session) -> Session:
    tracker = session.tracker
    assert tracker is not None
    n = tracker.samples
    centre = tracker.hand_position()[:, :2] * 400.0 + 320.0
    box = np.column_stack([centre - 20.0, np.full((n, 2), 40.0)])
    return Session(name=session.name, labels=dict(session.labels), camera=CameraStream(
        tracker.t, centre, box, centre, np.zeros(n, bool), np.full((n, 2), np.nan),
        np.full((n, 4, 2), np.nan), np.zeros(n, np.int64), (640, 480)))


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("domain")
    sessions = list(simulate_dataset(2, 1, 8))
    folders = {"tracker": root / "tracker", "full": root / "full"}
    for folder in folders.values():
        folder.mkdir()
    for s in sessions:
        write_session_mcap(_tracker_only(s), folders["tracker"] / f"{s.name}.mcap")
        write_session_mcap(s, folders["full"] / f"{s.name}.mcap")
    held = next(s for s in simulate_dataset(3, 1, 8) if s.labels["subject"] == "s03")
    inputs = {
        "held": _tracker_only(held),
        "cut": _tracker_only(held).until(float(held.tracker.t[0]) + 0.4),  # type: ignore[union-attr]
        "long": _repeated(_tracker_only(held), 12),
        "small": _scaled(_tracker_only(held), 1e-3),
        "still": _still(_tracker_only(held)),
        "full": held,
        "camera": _camera(held),
    }
    paths = {name: root / f"{name}.mcap" for name in inputs}
    for name, session in inputs.items():
        write_session_mcap(session, paths[name])
    for name, folder in folders.items():
        model = root / f"{name}.json"
        result = run("train", folder, "--target", "task", "-o", model)
        assert result.exit_code == 0, result.output
        paths[f"{name}-model"] = model
    return paths


def _classified(model: Path, session: Path) -> tuple[dict[str, object], str]:
    result = run("classify", model, session, "--json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout), result.stderr


def test_the_model_records_what_it_was_trained_on(setup: dict[str, Path]) -> None:
    domain = json.loads(setup["tracker-model"].read_text())["input"]
    assert domain["modality"] == "tracker" and domain["units"] == "metres"
    assert domain["streams"] == ["tracker"]
    low, high = domain["duration_s"]
    assert 0 < low <= high < 10
    full = json.loads(setup["full-model"].read_text())["input"]
    assert full["streams"] == ["tracker", "glove", "tactile"]


def test_an_unseen_subject_and_a_cut_recording_are_in_distribution(
    setup: dict[str, Path],
) -> None:
    for name in ("held", "cut"):
        record, stderr = _classified(setup["tracker-model"], setup[name])
        assert record["in_distribution"] is True and "outside" not in record, name
        assert stderr == "", stderr


def test_a_recording_far_longer_than_any_seen_is_flagged(setup: dict[str, Path]) -> None:
    record, stderr = _classified(setup["tracker-model"], setup["long"])
    assert record["in_distribution"] is False
    assert "s long; the model was trained on" in record["outside"][0]  # type: ignore[index]
    assert stderr.startswith("prehension: warning: ") and str(setup["long"]) in stderr
    assert len(stderr.splitlines()) == 1


def test_smaller_units_and_a_hand_that_never_moves_are_flagged(setup: dict[str, Path]) -> None:
    # millimetres read as metres, and a still hand: nothing a training recording
    # did by the same elapsed time (the cut recording above stays in distribution)
    for name in ("small", "still"):
        record, stderr = _classified(setup["tracker-model"], setup[name])
        assert record["in_distribution"] is False, name
        assert "every training recording had moved at least" in record["outside"][0], name
        assert len(stderr.splitlines()) == 1 and "warning" in stderr


def test_streams_the_model_never_saw_are_flagged(setup: dict[str, Path]) -> None:
    record, stderr = _classified(setup["tracker-model"], setup["full"])
    assert record["in_distribution"] is False
    assert record["outside"] == ["it has glove and tactile, which the model was not trained on"]
    assert "warning" in stderr


def test_another_modality_is_refused(setup: dict[str, Path]) -> None:
    line = assert_one_line_error(run("classify", setup["tracker-model"], setup["camera"]),
                                 str(setup["camera"]))
    assert "a camera track (hand positions in pixels)" in line
    assert "trained on tracker sessions (hand positions in metres" in line


def test_a_missing_stream_the_model_needs_is_refused(setup: dict[str, Path]) -> None:
    line = assert_one_line_error(run("classify", setup["full-model"], setup["held"]),
                                 str(setup["held"]))
    assert "no glove or tactile stream" in line and "streams: tracker, glove, tactile" in line


def test_training_on_mixed_modalities_is_refused(setup: dict[str, Path]) -> None:
    result = run("train", setup["held"], setup["camera"], "--target", "task",
                 "-o", setup["held"].with_name("mixed.json"))
    line = assert_one_line_error(result)
    assert "train one model per modality" in line
    assert not setup["held"].with_name("mixed.json").exists()
