"""The camera commands of the CLI: calibrate and track."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets._video_motion import MotionConfig
from datasets.mcap_io import read_session_mcap
from datasets.synthetic_video import VideoConfig, VideoTruth, simulate_video, write_object_template
from perception.calibration import Calibration
from tests.prehension._cli import assert_one_line_error, run

#: About 2 s trials (as in tests/tracking/test_video.py): fewer frames to render and track.
SHORT = MotionConfig(still_s=0.2, reach_s=0.7, load_s=0.15, transport_s=0.5, lift_s=0.35,
                     hold_s=0.1, release_s=0.15, withdraw_s=0.4)
#: Frames the tracker's grasp may be off the rendered touch (tests/tracking uses 6).
GRASP_TOLERANCE_FRAMES = 6




# ---------------------------------------------------------------- calibrate
def _pairs(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tracker points in a 0.4 m box 1 m in front of a 640 x 480 camera, and their pixels."""
    xyz = rng.uniform(-0.2, 0.2, size=(n, 3)) + [0.0, 0.0, 1.0]
    intrinsics = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    angle = 0.2
    rotation = np.array([[np.cos(angle), 0.0, np.sin(angle)], [0.0, 1.0, 0.0],
                         [-np.sin(angle), 0.0, np.cos(angle)]])
    projection = intrinsics @ np.column_stack([rotation, [0.05, -0.02, 0.1]])
    image = np.column_stack([xyz, np.ones(n)]) @ projection.T
    return xyz, image[:, :2] / image[:, 2:], projection


def _write_pairs(path: Path, xyz: np.ndarray, uv: np.ndarray) -> None:
    lines = ["# x y z (m)  u v (px)"]
    lines += [" ".join(f"{v:.12g}" for v in (*p, *q)) for p, q in zip(xyz, uv, strict=True)]
    path.write_text("\n".join(lines) + "\n")


def test_calibrate_writes_a_projection_that_reproduces_the_pixels(tmp_path: Path) -> None:
    xyz, uv, _ = _pairs(12, np.random.default_rng(3))
    pairs, calib = tmp_path / "pairs.txt", tmp_path / "calib.json"
    _write_pairs(pairs, xyz, uv)
    result = run("calibrate", pairs, "-o", calib, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["pairs"] == 12 and report["reprojection_error_px"] < 1e-3
    loaded = Calibration.load(calib)
    np.testing.assert_allclose(loaded.project(xyz), uv, atol=1e-3)
    refused = run("calibrate", pairs, "-o", calib)
    assert refused.exit_code == 1 and "--overwrite" in refused.stderr
    human = run("calibrate", pairs, "-o", calib, "--overwrite")
    assert human.exit_code == 0 and "reprojection error" in human.stdout


def test_calibrate_with_too_few_pairs_is_one_line(tmp_path: Path) -> None:
    xyz, uv, _ = _pairs(5, np.random.default_rng(4))
    pairs, calib = tmp_path / "pairs.txt", tmp_path / "calib.json"
    _write_pairs(pairs, xyz, uv)
    message = assert_one_line_error(run("calibrate", pairs, "-o", calib), str(pairs))
    assert "6" in message
    assert list(tmp_path.iterdir()) == [pairs]


def test_calibrate_with_a_bad_line_names_it(tmp_path: Path) -> None:
    xyz, uv, _ = _pairs(8, np.random.default_rng(5))
    pairs = tmp_path / "pairs.txt"
    _write_pairs(pairs, xyz, uv)
    text = pairs.read_text().splitlines()
    text[3] = text[3] + " 7"
    pairs.write_text("\n".join(text) + "\n")
    assert_one_line_error(run("calibrate", pairs, "-o", tmp_path / "c.json"), f"{pairs}:4:")
    assert not (tmp_path / "c.json").exists()


# -------------------------------------------------------------------- track
def test_track_an_empty_file_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    video = tmp_path / "empty.mp4"
    video.write_bytes(b"")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    result = run("track", video, "-o", out_dir / "t.mcap", "--annotate", out_dir / "a.mp4")
    assert_one_line_error(result, str(video))
    assert list(out_dir.iterdir()) == []


def test_track_an_unreadable_file_is_one_line(tmp_path: Path) -> None:
    video = tmp_path / "noise.mp4"
    video.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    assert_one_line_error(run("track", video, "-o", tmp_path / "t.mcap"), str(video))
    assert not (tmp_path / "t.mcap").exists()
    missing = run("track", tmp_path / "missing.mp4")
    assert missing.exit_code == 2 and "missing.mp4' does not exist" in missing.output


def test_track_without_a_face_says_to_pass_skin(tmp_path: Path) -> None:
    video = tmp_path / "wall.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, (160, 120))
    for _ in range(5):
        writer.write(np.full((120, 160, 3), (90, 110, 140), np.uint8))  # a coloured wall
    writer.release()
    message = assert_one_line_error(run("track", video, "-o", tmp_path / "t.mcap"), str(video))
    assert "--skin IMAGE" in message
    assert not (tmp_path / "t.mcap").exists()


def test_classify_of_a_video_without_a_face_takes_skin_and_hand(tmp_path: Path) -> None:
    # classify told the user to give --skin, which it did not have (exit 2)
    video = tmp_path / "wall.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, (160, 120))
    for _ in range(5):
        writer.write(np.full((120, 160, 3), (90, 110, 140), np.uint8))
    writer.release()
    skin = tmp_path / "skin.png"
    cv2.imwrite(str(skin), np.full((40, 40, 3), (120, 150, 200), np.uint8))
    assert run("simulate", tmp_path / "sim", "--subjects", "2", "--trials", "1").exit_code == 0
    model = tmp_path / "task.json"
    assert run("train", tmp_path / "sim", "--target", "task", "-o", model).exit_code == 0
    without = assert_one_line_error(run("classify", model, video), str(video))
    assert "--skin IMAGE" in without
    # with a skin sample the video is tracked; this tracker-trained model then
    # refuses the camera track, which only a tracked video can give
    line = assert_one_line_error(
        run("classify", model, video, "--skin", skin, "--hand", "right"), str(video))
    assert "a camera track (hand positions in pixels)" in line


def test_track_a_bad_object_or_skin_image_is_one_line(tmp_path: Path) -> None:
    video = tmp_path / "v.mp4"
    video.write_bytes(b"")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    assert_one_line_error(run("track", video, "--object", junk), str(junk))
    assert_one_line_error(run("track", video, "--skin", junk), str(junk))


def test_track_outputs_follow_the_rule_of_import(tmp_path: Path) -> None:
    """-o and --annotate name their files as import does; they are checked before
    any video is read (these "videos" are empty files)."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    for video in (a / "v.mp4", a / "w.mp4", b / "v.mp4"):
        video.write_bytes(b"")
    two = run("track", a / "v.mp4", a / "w.mp4", "-o", tmp_path / "t.mcap")
    assert two.exit_code == 2 and "several inputs go into a folder" in two.output
    assert_one_line_error(run("track", a / "v.mp4", b / "v.mp4", "-o", tmp_path / "out"),
                          "same source name")
    assert_one_line_error(run("track", a / "v.mp4", a / "w.mp4", "--annotate", a),
                          "is an input of this run")
    assert not (tmp_path / "out").exists() and not (tmp_path / "t.mcap").exists()


@pytest.fixture(scope="module")
def short_video(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, VideoTruth]:
    folder = tmp_path_factory.mktemp("video")
    config = VideoConfig(motion=SHORT)
    path = folder / "s01_pick-and-place_top_t1.mp4"
    truth = simulate_video(path, "pick-and-place", "top", 1, 1, 5, config)
    return path, write_object_template(folder / "object.png", config), truth


def test_track_json_and_outputs(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    video, template, truth = short_video
    out, annotated = tmp_path / "track.mcap", tmp_path / "annotated.mp4"
    result = run("track", video, "--object", template, "-o", out, "--annotate", annotated,
                 "--label", "task=pick-and-place", "--json")
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert set(payload) == {"input", "frames", "grasp_frame", "grasp_from", "fps"}
    assert payload["grasp_from"] == "object"
    assert payload["input"] == str(video)
    frames = payload["frames"]
    assert len(frames) == len(truth.hand_center)
    assert [f["frame"] for f in frames] == list(range(len(frames)))
    for f in frames:
        assert set(f) == {"frame", "t", "hand", "predicted", "object"}
        assert f["hand"] is None or set(f["hand"]) == {"x", "y", "w", "h"}
    assert payload["grasp_frame"] is not None
    assert abs(payload["grasp_frame"] - truth.grasp_frame) <= GRASP_TOLERANCE_FRAMES
    session = read_session_mcap(out)
    assert session.labels == {"task": "pick-and-place"}
    assert session.camera is not None and session.camera.samples == len(frames)
    assert annotated.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["annotated.mp4", "track.mcap"]


def test_track_human_output(short_video: tuple[Path, Path, VideoTruth]) -> None:
    video, _, truth = short_video
    result = run("track", video)
    assert result.exit_code == 0, result.output
    line = result.stdout.strip()
    assert line.startswith(f"{video}: {len(truth.hand_center)} frames")
    assert "no grasp found" in line  # no object template, no grasp
    # the processing speed is told against the video's own rate, not as "240 fps"
    assert re.search(r", processed at \d+\.\dx real time$", line), line


def test_track_hand_option(short_video: tuple[Path, Path, VideoTruth]) -> None:
    video, _, truth = short_video
    # the simulated subject reaches with the right hand, left of the face
    result = run("track", video, "--hand", "right", "--json")
    assert result.exit_code == 0, result.output
    frames = json.loads(result.stdout)["frames"]
    found = [f["hand"] for f in frames]
    hits = [h is not None and np.hypot(h["x"] - x, h["y"] - y) <= 20
            for h, (x, y) in zip(found, truth.palm_center, strict=True)]
    assert np.mean(hits) >= 0.9
    bad = run("track", video, "--hand", "both")
    assert bad.exit_code == 2 and "both" in bad.output


def test_track_a_bad_video_in_a_real_process_prints_one_line(tmp_path: Path) -> None:
    # CliRunner sees only Python's stderr; FFmpeg writes to the process's own.
    video = tmp_path / "empty.mp4"
    video.write_bytes(b"")
    done = subprocess.run(
        [sys.executable, "-c", "from prehension.cli import main; main()", "track", str(video)],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert done.returncode == 1
    assert done.stderr.splitlines() == [
        f"prehension: error: {video}: expected a video OpenCV can decode"]


@pytest.mark.skipif(sys.platform != "linux", reason="file names of any bytes")
def test_a_video_named_in_latin_1_is_tracked_and_annotated(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    # OpenCV was given the name with its surrogate escapes and crashed the
    # process (SIGSEGV, nothing on stderr); a real process, so that a crash fails
    video, template, _ = short_video
    folder = os.fsencode(tmp_path)
    latin = folder + b"/v\xe9.mp4"
    with open(video, "rb") as src, open(latin, "wb") as dst:
        dst.write(src.read())
    done = subprocess.run(
        [sys.executable, "-c", "from prehension.cli import main; main()", "track", latin,
         "--object", str(template), "--annotate", folder + b"/ann\xe9.mp4",
         "-o", folder + b"/out\xe9.mcap"],
        capture_output=True, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    written = sorted(name for name in os.listdir(folder) if name.startswith((b"ann", b"out")))
    assert written == [b"ann\xe9.mp4", b"out\xe9.mcap"]
    assert os.path.getsize(folder + b"/ann\xe9.mp4") > 1000


def test_track_with_a_model_classifies_and_draws_the_probabilities(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    """track --model: the camera track goes through the same recogniser, and the
    annotated video carries its posteriors."""
    from dataclasses import replace

    from prehension import pipeline

    video, template, _ = short_video
    out = tmp_path / "track.mcap"
    assert run("track", video, "--object", template, "-o", out).exit_code == 0
    camera = read_session_mcap(out).camera
    assert camera is not None
    rng = np.random.default_rng(3)
    width = camera.image_size[0]
    sessions = []
    for k in range(6):
        mirrored = k % 2 == 1  # the other class: the same motion mirrored left-right
        center = camera.center + rng.normal(0.0, 1.0, camera.center.shape)
        obj = camera.object_center.copy()
        corners = camera.object_corners.copy()
        if mirrored:
            center[:, 0] = width - center[:, 0]
            obj[:, 0] = width - obj[:, 0]
            corners[..., 0] = width - corners[..., 0]
        track = replace(camera, center=center, object_center=obj, object_corners=corners)
        sessions.append(pipeline.Session(
            name=f"t{k}", camera=track,
            labels={"grasp": "side" if mirrored else "top", "subject": f"s{k // 2}"}))
    model_path = tmp_path / "m.json"
    pipeline.train(sessions, "grasp").save(model_path)
    annotated = tmp_path / "annotated.mp4"
    result = run("track", video, "--object", template, "--model", model_path,
                 "--annotate", annotated, "--json")
    assert result.exit_code == 0, result.output
    classification = json.loads(result.stdout)["classification"]
    assert classification["label"] == "top"
    assert classification["steps"] and classification["steps"][0]["phase"] == "step1"
    assert annotated.stat().st_size > 0


def test_a_plain_template_is_taken_and_an_object_not_found_leaves_the_hand_tracked(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    # issue 8: a template with fewer than 20 SIFT keypoints made `track` exit 1
    # and nothing was tracked, not even the hand; an object not found made the
    # grasp null
    import cv2

    video, _, truth = short_video
    plain = tmp_path / "plain-box.png"
    image = np.full((160, 200, 3), (180, 40, 200), np.uint8)  # a magenta box, not in the video
    cv2.rectangle(image, (0, 0), (199, 159), (140, 30, 160), 4)
    cv2.imwrite(str(plain), image)
    result = run("track", video, "--object", plain, "--json")
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    frames = payload["frames"]
    assert sum(f["hand"] is not None for f in frames) >= 0.8 * len(frames)
    assert all(f["object"] is None for f in frames)
    warnings = result.stderr.splitlines()
    assert len(warnings) == 1 and str(plain) in warnings[0] and "not found" in warnings[0]
    assert payload["grasp_from"] == "hand"
    assert abs(payload["grasp_frame"] - truth.grasp_frame) <= 8, payload["grasp_frame"]


def test_an_object_template_with_too_few_features_is_one_line(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    import cv2

    video, _, _ = short_video
    flat = tmp_path / "flat.png"
    cv2.imwrite(str(flat), np.full((80, 80, 3), 128, np.uint8))
    out = tmp_path / "t.mcap"
    message = assert_one_line_error(run("track", video, "--object", flat, "-o", out), str(flat))
    assert "SIFT keypoints" in message
    assert not out.exists()


def test_segment_and_classify_o_keep_a_camera_sessions_frames_and_camera(
    short_video: tuple[Path, Path, VideoTruth], tmp_path: Path
) -> None:
    # the derived session lost /camera/image and /camera/calibration: the image
    # panel of the Foxglove layout was empty for every segmented or classified track
    from datasets.derived import CameraModel, Derived
    from datasets.mcap_io import read_camera_extras, write_session_mcap

    video, template, _ = short_video
    tracked = tmp_path / "t.mcap"
    assert run("track", video, "--object", template, "-o", tracked).exit_code == 0
    frames, _ = read_camera_extras(tracked)
    assert frames is not None and len(frames.data) > 10
    camera = CameraModel(640, 480, np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]),
                         np.array([[500.0, 0, 320, 0], [0, 500, 240, 0], [0, 0, 1, 0]]))
    session = read_session_mcap(tracked)
    calibrated = tmp_path / "c.mcap"
    write_session_mcap(session, calibrated, Derived(images=frames, camera_model=camera))
    segmented = tmp_path / "s.mcap"
    assert run("segment", calibrated, "-o", segmented).exit_code == 0
    kept, model = read_camera_extras(segmented)
    assert kept is not None and list(kept.data) == list(frames.data)
    np.testing.assert_allclose(kept.t, frames.t)
    assert (kept.format, kept.stride) == (frames.format, frames.stride)
    assert model is not None and np.allclose(model.intrinsic, camera.intrinsic)
