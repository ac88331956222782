"""Results where people look: classify -o and segment -o write Foxglove-ready sessions."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from datasets.mcap_io import read_session_mcap
from tests.datasets.derived_topics import read_derived
from tests.foxglove_check import check_mcap, log_times
from tests.prehension._cli import assert_one_line_error, run

#: 2026-01-05, the date ``simulate`` gives its first session.
SIMULATED_DAY_NS = 1767571200 * 1_000_000_000


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Simulated sessions of 3 subjects (through the CLI) and a task model."""
    root = tmp_path_factory.mktemp("results")
    sessions = root / "sessions"
    result = run("simulate", sessions, "--subjects", "3", "--trials", "1", "--seed", "5")
    assert result.exit_code == 0, result.output
    model = root / "task.json"
    result = run("train", sessions, "--target", "task", "-o", model)
    assert result.exit_code == 0, result.output
    return {"sessions": sessions, "model": model, "root": root}


def _topics(path: Path) -> dict[str, tuple[dict[str, str], list[dict[str, object]]]]:
    out: dict[str, tuple[dict[str, str], list[dict[str, object]]]] = {}
    with open(path, "rb") as handle:
        for _, channel, message in make_reader(handle).iter_messages():
            entry = out.setdefault(channel.topic, (dict(channel.metadata), []))
            entry[1].append(json.loads(message.data))
    return out


def test_classify_o_writes_phases_events_and_a_plottable_posterior(
    data: dict[str, Path], tmp_path: Path
) -> None:
    source = sorted(data["sessions"].glob("*.mcap"))[0]
    out = tmp_path / "classified.mcap"
    result = run("classify", data["model"], source, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["input"] == str(source) and record["output"] == str(out)
    counts = check_mcap(out)  # Foxglove's parser rules, own and official schemas
    assert {"/tracker", "/tf", "/scene", "/phases", "/events", "/posterior"} <= set(counts)
    topics = _topics(out)
    posterior = topics["/posterior"][1]
    assert len(posterior) == len(record["steps"])
    last = record["steps"][-1]["posterior"]
    assert posterior[-1]["pick_and_place"] == pytest.approx(last["pick-and-place"], abs=1e-6)
    assert posterior[-1]["label"] == record["label"]
    names = [p["name"] for p in topics["/phases"][1]]
    assert names[0] == "reach" and len(names) >= 3
    messages = [e["message"] for e in topics["/events"][1]]
    assert any(m.startswith("grasp at") for m in messages)
    assert any(m.startswith(f"decision: task = {record['label']}") for m in messages)
    # log times are the recording's date, and the session reads back unchanged
    assert min(min(t) for t in log_times(out).values()) >= SIMULATED_DAY_NS
    back, original = read_session_mcap(out), read_session_mcap(source)
    assert back.labels == original.labels and back.source == original.source
    phases, records = read_derived(out)
    assert len(records) == len(record["steps"]) and phases[0].name == "reach"


def test_classify_o_with_several_inputs_writes_a_folder(
    data: dict[str, Path], tmp_path: Path
) -> None:
    sources = sorted(data["sessions"].glob("*.mcap"))[:2]
    out = tmp_path / "classified"
    result = run("classify", data["model"], *sources, "-o", out)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in sources)
    assert result.stdout.count("wrote ") == 2


def test_classify_o_with_one_bad_input_writes_nothing(
    data: dict[str, Path], tmp_path: Path
) -> None:
    good = sorted(data["sessions"].glob("*.mcap"))[0]
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    out = tmp_path / "out"
    assert_one_line_error(run("classify", data["model"], good, bad, "-o", out), str(bad))
    assert not out.exists() or not any(out.iterdir())


def test_segment_o_writes_phases_and_events(data: dict[str, Path], tmp_path: Path) -> None:
    source = sorted(data["sessions"].glob("*.mcap"))[1]
    out = tmp_path / "segmented.mcap"
    result = run("segment", source, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["output"] == str(out)
    counts = check_mcap(out)
    assert counts["/phases"] == len(record["phases"])
    assert counts["/events"] == len(record["events"])
    assert "/posterior" not in counts
    phases, _ = read_derived(out)
    assert [p.name for p in phases] == [p["name"] for p in record["phases"]]


def assert_picture(data: bytes, min_ink: float = 0.02) -> None:
    """A PNG that decodes, of a useful size, with ink on it (not blank or one colour)."""
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None, "not a decodable image"
    assert image.shape[0] >= 200 and image.shape[1] >= 200, image.shape
    ink = (image.astype(int).sum(axis=2) < 600).mean()  # darker than near-white
    assert ink >= min_ink, f"only {ink:.3%} of the pixels are drawn on"
    colours = len(np.unique(image.reshape(-1, 3)[::7], axis=0))
    assert colours > 20, f"{colours} colours"


def test_plot_with_a_model_draws_a_readable_picture(data: dict[str, Path],
                                                    tmp_path: Path) -> None:
    source = sorted(data["sessions"].glob("*.mcap"))[0]
    png = tmp_path / "session.png"
    result = run("plot", source, "--model", data["model"], "-o", png, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["input"] == str(source) and record["phases"] == "multimodal"
    assert_picture(png.read_bytes())
    svg = tmp_path / "session.svg"
    assert run("plot", source, "-o", svg).exit_code == 0
    assert svg.read_text().lstrip().startswith("<?xml") and "<svg" in svg.read_text()


def test_plot_refuses_another_format_as_a_usage_error(data: dict[str, Path],
                                                      tmp_path: Path) -> None:
    source = sorted(data["sessions"].glob("*.mcap"))[0]
    result = run("plot", source, "-o", tmp_path / "x.jpg")
    assert result.exit_code == 2 and ".png or .svg" in result.stderr
    assert not (tmp_path / "x.jpg").exists()


def test_report_writes_a_page_with_its_figures(data: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "report"
    result = run("report", data["sessions"], "--target", "task", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    page = (out / "index.html").read_text()
    shown = re.findall(r'<img src="([^"]+)"', page)
    assert {"confusion.png", "early.png", "per_subject.png", "trajectories.png",
            "posteriors.png", "general.png"} <= set(shown)
    for name in shown:
        assert_picture((out / name).read_bytes())
    assert record["output"] == str(out / "index.html") and 0 <= record["accuracy"] <= 1
    assert f"{record['accuracy']:.3f}" in page


@pytest.fixture(scope="module")
def camera(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A simulated webcam video with its object template, and a calibration file."""
    root = tmp_path_factory.mktemp("camera")
    result = run("simulate", root / "sim", "--subjects", "1", "--trials", "1", "--seed", "3",
                 "--video")
    assert result.exit_code == 0, result.output
    calib = root / "calib.json"
    pairs = Path(__file__).resolve().parents[2] / "docs" / "examples" / "calibration-pairs.txt"
    assert run("calibrate", pairs, "-o", calib).exit_code == 0
    video = root / "sim" / "video"
    return {"video": video / "s01_pick-and-place_top_t1.mp4", "object": video / "object.png",
            "calib": calib}


def test_track_o_writes_a_camera_session_foxglove_shows(
    camera: dict[str, Path], tmp_path: Path
) -> None:
    out, drawn = tmp_path / "track.mcap", tmp_path / "annotated.mp4"
    result = run("track", camera["video"], "--object", camera["object"], "-o", out,
                 "--annotate", drawn, "--calib", camera["calib"], "--image-stride", "5")
    assert result.exit_code == 0, result.output
    assert "note:" not in result.stderr  # H.264 was written
    counts = check_mcap(out)
    frames = counts["/camera/hand"]
    assert counts["/camera/annotations"] == frames
    assert counts["/camera/image"] == (frames + 4) // 5
    assert counts["/camera/calibration"] == 1
    assert counts["/phases"] == 2 and counts["/events"] == 1  # reach, manipulation; grasp
    topics = _topics(out)
    image = topics["/camera/image"][1][0]
    assert image["format"] == "jpeg" and image["frame_id"] == "camera"
    jpeg = cv2.imdecode(np.frombuffer(base64.b64decode(str(image["data"])), np.uint8),
                        cv2.IMREAD_COLOR)
    assert jpeg is not None and jpeg.shape[:2] == (480, 640)
    k = topics["/camera/calibration"][1][0]["K"]
    assert isinstance(k, list) and len(k) == 9 and k[8] == 1.0
    # dated by the video file: its modification time less the video's duration
    assert min(min(t) for t in log_times(out).values()) > 946684800 * 10**9  # after 2000
    # segment accepts the camera session it wrote
    segmented = run("segment", out, "--json")
    assert segmented.exit_code == 0, segmented.output
    assert [p["name"] for p in json.loads(segmented.stdout)["phases"]] == ["reach",
                                                                          "manipulation"]
    import av

    with av.open(str(drawn)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264" and stream.frames == frames


def test_the_annotated_video_labels_every_frame_on_a_background(
    camera: dict[str, Path], tmp_path: Path
) -> None:
    drawn = tmp_path / "annotated.mp4"
    assert run("track", camera["video"], "--annotate", drawn).exit_code == 0
    raw, annotated = cv2.VideoCapture(str(camera["video"])), cv2.VideoCapture(str(drawn))
    darkened = []
    while True:
        ok_a, a = raw.read()
        ok_b, b = annotated.read()
        if not (ok_a and ok_b):
            break
        # the information panel (frame, time, phase) darkens the top-left corner
        darkened.append(float(b[12:50, 12:150].mean()) < 0.8 * float(a[12:50, 12:150].mean()))
    assert darkened and all(darkened)  # the last frame too


def test_without_pyav_the_annotated_video_is_mp4v_with_a_note(
    camera: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tracking import annotate

    monkeypatch.setattr(annotate, "h264_available", lambda: False)
    drawn = tmp_path / "annotated.mp4"
    result = run("track", camera["video"], "--annotate", drawn)
    assert result.exit_code == 0, result.output
    assert "mp4v" in result.stderr and "prehension[video]" in result.stderr
    import av

    with av.open(str(drawn)) as container:
        assert container.streams.video[0].codec_context.name == "mpeg4"  # MPEG-4 part 2


def test_simulate_and_import_report_what_they_wrote_as_json_lines(tmp_path: Path) -> None:
    result = run("simulate", tmp_path / "sim", "--subjects", "1", "--trials", "1", "--json")
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(lines) == 4 and all(line["input"] is None for line in lines)
    assert sorted(Path(line["output"]).name for line in lines) == sorted(
        p.name for p in (tmp_path / "sim").glob("*.mcap"))
    assert lines[0]["labels"]["subject"] == "s01"
    imported = run("import", tmp_path / "sim", "-o", tmp_path / "imported", "--json")
    assert imported.exit_code == 0, imported.output
    records = [json.loads(line) for line in imported.stdout.splitlines()]
    assert [r["input"] for r in records] == sorted(line["output"] for line in lines)
    for record in records:
        assert Path(record["output"]).is_file() and record["streams"]["tracker"]["samples"] > 0


def test_every_json_number_has_the_same_rounding(data: dict[str, Path]) -> None:
    source = sorted(data["sessions"].glob("*.mcap"))[0]
    for args in (("segment", source), ("inspect", source),
                 ("classify", data["model"], source)):
        result = run(*args, "--json")
        assert result.exit_code == 0, result.output
        numbers = re.findall(r"-?\d+\.(\d+)(?:[eE][-+]?\d+)?", result.stdout)
        assert numbers and max(len(n) for n in numbers) <= 6, args[0]
    evaluated = run("evaluate", data["sessions"], "--target", "task", "--json")
    assert json.loads(evaluated.stdout)["input"] == [str(data["sessions"])]
