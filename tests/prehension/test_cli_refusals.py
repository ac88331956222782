"""Inputs that used to crash or be answered without a word (issue 9), through the CLI:
each is one line naming the file (and the line or sample), or a right answer."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets.folder import write_raw_folder
from datasets.mcap_io import read_session_mcap, write_session_mcap
from datasets.session import Session, TrackerStream
from datasets.synthetic import simulate_dataset
from tests.prehension._cli import assert_one_line_error, run

BLOCK = "1 0 0 {x}\n0 1 0 0.2\n0 0 1 0.3\n0 0 0 1\n\n"


@pytest.fixture(scope="module")
def session() -> Session:
    return next(iter(simulate_dataset(1, 1, 6)))


def _traj(path: Path, xs: list[float]) -> Path:
    path.write_text("".join(BLOCK.format(x=x) for x in xs))
    return path


def test_a_session_json_cut_short_is_one_line(session: Session, tmp_path: Path) -> None:
    folder = tmp_path / "raw"
    write_raw_folder(session, folder)
    (folder / "session.json").write_text('{"task": \n')  # cut: the error is past the end
    line = assert_one_line_error(run("import", folder, "-o", tmp_path / "out.mcap"),
                                 str(folder / "session.json"))
    assert "the end of the file" in line
    assert not (tmp_path / "out.mcap").exists()


def test_a_file_name_that_is_not_utf8_imports(tmp_path: Path) -> None:
    source = tmp_path / "in"
    source.mkdir()
    name = b"user1_caf\xe90.traj".decode("utf-8", "surrogateescape")  # as os.listdir gives it
    _traj(source / name, [0.1 * k for k in range(20)])
    out = tmp_path / "out"
    result = run("import", source, "-o", out)
    assert result.exit_code == 0, result.output
    written = list(out.iterdir())
    assert len(written) == 1 and written[0].name == name.replace(".traj", ".mcap")
    assert read_session_mcap(written[0]).tracker is not None


def test_a_nan_in_an_mcap_names_the_file_and_the_sample(session: Session, tmp_path: Path) -> None:
    tracker = session.tracker
    assert tracker is not None
    positions = tracker.positions.copy()
    positions[100, :, 0] = np.nan
    path = tmp_path / "nan.mcap"
    write_session_mcap(replace(session, tracker=TrackerStream(
        tracker.t, positions, tracker.orientations, tracker.stations, tracker.frame)), path)
    for command in ("segment", "generalize"):
        args = [command, path] if command == "segment" else [
            command, path, "--target", "task", "-o", tmp_path / "g.json"]
        line = assert_one_line_error(run(*args), str(path))
        assert "at sample 101 of" in line, line


def test_too_short_for_segment_names_the_file(tmp_path: Path) -> None:
    path = _traj(tmp_path / "short.traj", [0.1, 0.2])
    line = assert_one_line_error(run("segment", path), str(path))
    assert "needed at least 10 samples" in line


def test_a_still_hand_has_no_events(tmp_path: Path) -> None:
    path = _traj(tmp_path / "still.traj", [0.1] * 300)  # 300 identical samples
    result = run("segment", path, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["events"] == []
    moving = _traj(tmp_path / "moving.traj",
                   list(0.3 * np.sin(np.linspace(0, 2 * np.pi, 300)) ** 2))
    assert json.loads(run("segment", moving, "--json").stdout)["events"]


def test_coplanar_calibration_points_name_the_file(tmp_path: Path) -> None:
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("".join(f"{0.1 * x} {0.1 * y} 0.5 {100 + 10 * x} {100 + 12 * y}\n"
                             for x in range(3) for y in range(3)))
    line = assert_one_line_error(run("calibrate", pairs, "-o", tmp_path / "c.json"), str(pairs))
    assert "coplanar" in line
    assert not (tmp_path / "c.json").exists()


def _video(path: Path, size: tuple[int, int], frame: np.ndarray) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, size)
    for _ in range(12):
        writer.write(frame)
    writer.release()
    return path


def test_a_tiny_video_with_a_skin_sample_is_one_line(tmp_path: Path) -> None:
    skin = tmp_path / "skin.png"
    cv2.imwrite(str(skin), np.full((20, 20, 3), (90, 130, 210), np.uint8))
    video = _video(tmp_path / "one.avi", (1, 1), np.full((1, 1, 3), (90, 130, 210), np.uint8))
    line = assert_one_line_error(run("track", video, "--skin", skin), str(video))
    assert "found 1 x 1" in line


def test_a_grayscale_video_is_told_so(tmp_path: Path) -> None:
    frame = np.zeros((120, 160, 3), np.uint8)
    frame[30:90, 40:120] = 140
    video = _video(tmp_path / "gray.avi", (160, 120), frame)
    line = assert_one_line_error(run("track", video), str(video))
    assert "grayscale" in line and "frontal face" not in line


def test_a_skin_sample_without_colour_names_the_image(tmp_path: Path) -> None:
    skin = tmp_path / "grey.png"
    cv2.imwrite(str(skin), np.full((20, 20, 3), 128, np.uint8))
    video = _video(tmp_path / "v.avi", (64, 48), np.full((48, 64, 3), (90, 130, 210), np.uint8))
    assert_one_line_error(run("track", video, "--skin", skin), str(skin))


def test_a_symlinked_sub_folder_does_not_inflate_the_sessions(tmp_path: Path) -> None:
    data = tmp_path / "data"
    (data / "real").mkdir(parents=True)
    for s in simulate_dataset(2, 1, 6):
        write_session_mcap(s, data / "real" / f"{s.name}.mcap")
    (data / "link").symlink_to(data / "real", target_is_directory=True)
    lines = run("inspect", data, "--json").stdout.splitlines()
    assert len(lines) == 8
    # every command reads its sessions the same way (evaluate saw 16 before): train, the
    # cheapest that reads them all, sees 8
    result = run("train", data, "--target", "task", "-o", tmp_path / "m.json", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["sessions"] == 8
