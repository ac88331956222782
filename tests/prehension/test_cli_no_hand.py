"""A camera track in which no hand was seen classifies as the prior, undecided (SPEC §3:
a session cut at any point classifies), on every path of the CLI.

A video where the hand never showed, or a recording cut before it did, is a
valid input: exit 0, the prior with no step, ``decided`` false and one warning
line on stderr naming the input; in a batch the other inputs are classified
as before. ``train`` leaves such a session out (it holds no evidence).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from datasets.mcap_io import write_session_mcap
from datasets.session import CameraStream, Session
from datasets.synthetic import simulate_dataset
from datasets.synthetic_video import VideoConfig, render_video
from tasks.errors import TrajectoryTooShort
from tasks.steps import extract_steps
from tests.prehension._cli import run

WARNING = "no hand was seen"


def _camera(session: Session, seen: bool = True) -> Session:
    """The hand of a simulated session as a camera track (pixels); ``seen=False``:
    the same frames with no hand position on any of them."""
    tracker = session.tracker
    assert tracker is not None
    n = tracker.samples
    centre = tracker.hand_position()[:, :2] * 400.0 + 320.0
    if not seen:
        centre = np.full((n, 2), np.nan)
    box = np.column_stack([centre - 20.0, np.full((n, 2), 40.0)])
    return Session(name=session.name, labels=dict(session.labels), camera=CameraStream(
        tracker.t, centre, box, centre, ~np.isfinite(centre).all(axis=1),
        np.full((n, 2), np.nan), np.full((n, 4, 2), np.nan), np.zeros(n, np.int64),
        (640, 480)))


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("nohand")
    train = root / "train"
    train.mkdir()
    for s in simulate_dataset(2, 1, 8):
        write_session_mcap(_camera(s), train / f"{s.name}.mcap")
    held = next(s for s in simulate_dataset(3, 1, 8) if s.labels["subject"] == "s03")
    paths = {"train": train, "seen": root / "seen.mcap", "unseen": root / "unseen.mcap",
             "model": root / "model.json", "video": root / "nohand.mp4"}
    write_session_mcap(_camera(held), paths["seen"])
    write_session_mcap(_camera(held, seen=False), paths["unseen"])
    result = run("train", train, "--target", "task", "-o", paths["model"])
    assert result.exit_code == 0, result.output
    # a webcam video of the subject with the hand out of view on all 40 frames
    render_video(paths["video"], np.tile([-400.0, 1100.0], (40, 1)), VideoConfig())
    return paths


def _undecided(record: dict[str, object], name: str) -> None:
    assert record["input"] == name
    assert record["decided"] is False and record["decided_at_step"] is None
    assert record["steps"] == [] and record["models"] == {}
    assert record["confidence"] == 0.5  # the uniform prior of two classes
    assert record["label"] in ("pick-and-lift", "pick-and-place")


def _one_warning(stderr: str, name: str) -> None:
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("prehension: warning: "), stderr
    assert name in lines[0] and WARNING in lines[0]


def test_no_hand_classifies_as_the_prior_and_a_batch_goes_on(setup: dict[str, Path]) -> None:
    result = run("classify", setup["model"], setup["seen"], setup["unseen"], "--json")
    assert result.exit_code == 0, result.output
    seen, unseen = (json.loads(line) for line in result.stdout.splitlines())
    assert seen["input"] == str(setup["seen"]) and len(seen["steps"]) > 3
    _undecided(unseen, str(setup["unseen"]))
    _one_warning(result.stderr, str(setup["unseen"]))
    text = run("classify", setup["model"], setup["unseen"])
    assert text.exit_code == 0 and "undecided" in text.stdout and "no step" in text.stdout


def test_until_and_o_on_a_track_with_no_hand(setup: dict[str, Path], tmp_path: Path) -> None:
    cut = run("classify", setup["model"], setup["unseen"], "--until", "0.5", "--json")
    assert cut.exit_code == 0, cut.output
    _undecided(json.loads(cut.stdout), str(setup["unseen"]))
    out = tmp_path / "classified.mcap"
    written = run("classify", setup["model"], setup["unseen"], "-o", out)
    assert written.exit_code == 0, written.output
    assert out.is_file() and run("inspect", out).exit_code == 0


def test_plot_with_a_model_of_a_track_with_no_hand(setup: dict[str, Path],
                                                  tmp_path: Path) -> None:
    out = tmp_path / "plot.png"
    result = run("plot", setup["unseen"], "--model", setup["model"], "-o", out)
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _one_warning(result.stderr, str(setup["unseen"]))


def test_training_leaves_a_track_with_no_hand_out(setup: dict[str, Path],
                                                 tmp_path: Path) -> None:
    model = tmp_path / "m.json"
    result = run("train", setup["train"], setup["unseen"], "--target", "task", "-o", model,
                 "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["sessions"] == 8
    assert WARNING in result.stderr and "left out" in result.stderr
    evaluated = run("evaluate", setup["train"], setup["seen"], setup["unseen"],
                    "--target", "task", "--json")
    assert evaluated.exit_code == 0, evaluated.output
    assert json.loads(evaluated.stdout)["n"] == 10


def test_a_video_with_no_hand_classifies_through_classify_and_track(
        setup: dict[str, Path], tmp_path: Path) -> None:
    video = setup["video"]
    result = run("classify", setup["model"], video, "--json")
    assert result.exit_code == 0, result.output
    _undecided(json.loads(result.stdout), str(video))
    out, drawn = tmp_path / "t.mcap", tmp_path / "t.mp4"
    tracked = run("track", video, "--model", setup["model"], "-o", out, "--annotate", drawn,
                  "--json")
    assert tracked.exit_code == 0, tracked.output
    record = json.loads(tracked.stdout)
    assert all(f["hand"] is None for f in record["frames"])
    _undecided(record["classification"], str(video))
    assert out.is_file() and drawn.is_file()
    assert WARNING in tracked.stderr


def test_the_steps_of_a_camera_track_with_no_hand() -> None:
    held = next(iter(simulate_dataset(1, 1, 8)))
    steps = extract_steps(_camera(held, seen=False))
    assert steps.n_steps == 0 and steps.descriptors.shape[0] == 0
    # fewer frames than any evidence needs is still refused, as a tracker log is
    two = _camera(held, seen=False).until(float(held.tracker.t[1]))  # type: ignore[union-attr]
    with pytest.raises(TrajectoryTooShort):
        extract_steps(two)
