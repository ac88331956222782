"""The sessions as Foxglove reads them: parser rules, official schemas, scene, log times."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from datasets import foxglove_schemas as fox
from datasets.derived import CameraFrames, CameraModel, Decision, Derived, PosteriorRecord
from datasets.loader import load_source
from datasets.mcap_io import read_session_mcap, write_session_mcap
from datasets.recording_time import parse_start_time, with_start_time
from datasets.schemas import TOPIC_SCHEMAS, posterior_schema
from datasets.session import Event, Phase
from datasets.synthetic import simulate_dataset
from tests.datasets.derived_topics import read_derived
from tests.datasets.test_mcap_io import assert_same, make_session
from tests.foxglove_check import OFFICIAL, check_mcap, log_times, official_schema, parser_errors

#: 2000-01-01 in ns: a log time before it is not a real recording date.
Y2000_NS = int(datetime(2000, 1, 1, tzinfo=UTC).timestamp()) * 1_000_000_000
CLASSES = ("pick-and-place", "pick-and-lift")


def test_the_rules_accept_every_official_schema() -> None:
    names = sorted(p.stem for p in OFFICIAL.glob("*.json"))
    assert len(names) >= 7
    for name in names:
        assert parser_errors(official_schema(f"foxglove.{name}")) == [], name


@pytest.mark.parametrize(("schema", "why"), [
    ({"type": "object", "properties": {"p": {"type": "array", "items": {
        "type": ["number", "null"]}}}}, "unsupported array item type"),
    ({"type": "object", "properties": {"c": {"type": ["object", "null"], "properties": {}}}},
     "unsupported type"),
    ({"type": "object", "properties": {"p": {"type": "object",
                                             "additionalProperties": {"type": "number"}}}},
     "without properties"),
    ({"type": "object", "properties": {"a": {"type": "array", "items": {"type": "array"}}}},
     "unsupported array item type"),
    ({"type": "object", "properties": {"n": {"type": "null"}}}, "unsupported type"),
    ({"type": "object", "properties": {"e": {"oneOf": [{"const": "a"}]}}}, "number constants"),
])
def test_the_rules_refuse_what_foxglove_refuses(schema: dict[str, Any], why: str) -> None:
    # the three schemas of the issue (union items, nullable object, no properties) and more
    errors = parser_errors(schema)
    assert errors and why in errors[0]


def test_every_topic_schema_passes_the_parser_rules() -> None:
    schemas = [*TOPIC_SCHEMAS.values(), posterior_schema(CLASSES),
               posterior_schema(["top", "side", "3-finger", "step"])]
    for schema in schemas:
        assert parser_errors(schema) == [], schema["title"]


def _compatible(ours: dict[str, Any], official: dict[str, Any], where: str) -> list[str]:
    """Where ``ours`` is not a part of ``official`` (same types, all required kept)."""
    problems = []
    if "oneOf" in official:
        same = [a["const"] for a in ours.get("oneOf", [])] == [a["const"] for a in
                                                                 official["oneOf"]]
        return [] if same else [f"{where}: enumeration differs"]
    if ours.get("type") != official.get("type"):
        return [f"{where}: type {ours.get('type')} vs {official.get('type')}"]
    if ours.get("contentEncoding") != official.get("contentEncoding"):
        problems.append(f"{where}: contentEncoding")
    if official.get("type") == "array":
        return problems + _compatible(ours["items"], official["items"], where + "[]")
    if official.get("type") == "object":
        if set(official.get("required", [])) - set(ours.get("required", [])):
            problems.append(f"{where}: does not require all of {official['required']}")
        for name, sub in ours["properties"].items():
            if name not in official["properties"]:
                if (where, name) != ("foxglove.PosesInFrame", "missing"):  # documented extra
                    problems.append(f"{where}.{name}: not in the official schema")
                continue
            problems += _compatible(sub, official["properties"][name], f"{where}.{name}")
    return problems


@pytest.mark.parametrize("schema", [s for s in vars(fox).values()
                                    if isinstance(s, dict) and str(s.get("title", ""))
                                    in {f"foxglove.{p.stem}" for p in OFFICIAL.glob("*.json")}],
                         ids=lambda s: s["title"])
def test_our_foxglove_schemas_are_parts_of_the_official_ones(schema: dict[str, Any]) -> None:
    assert _compatible(schema, official_schema(schema["title"]), schema["title"]) == []


def _derived() -> dict[str, Any]:
    return {
        "phases": (Phase("reach", 0.0, 0.21), Phase("load", 0.21, 0.4)),
        "events": (Event("grasp", 0.21, (0.1, 0.2, 0.3)), Event("release", 0.38)),
        "posteriors": (PosteriorRecord(0.21, 1, {CLASSES[0]: 0.6, CLASSES[1]: 0.4}, "reach"),
                       PosteriorRecord(0.4, 2, {CLASSES[0]: 0.9, CLASSES[1]: 0.1}, "load")),
        "decision": Decision(0.4, "task", CLASSES[0], 0.9, True, 2),
    }


def test_a_session_with_every_stream_and_gaps_is_valid_foxglove(tmp_path: Path) -> None:
    session = with_start_time(make_session(), parse_start_time("2026-03-01T10:00:00Z"), "test")
    cam = session.camera
    assert cam is not None
    images = CameraFrames(cam.t[::4], [b"\xff\xd8jpeg"] * len(cam.t[::4]), stride=4)
    model = CameraModel(640, 480, np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]),
                        np.array([[500.0, 0, 320, 0], [0, 500, 240, 0], [0, 0, 1, 0]]))
    path = tmp_path / "s.mcap"
    write_session_mcap(session, path, Derived(images=images, camera_model=model, **_derived()))
    counts = check_mcap(path)
    assert counts["/tracker"] == 97 and counts["/tf"] >= 97 // 5 and counts["/scene"] == 1
    assert counts["/camera/image"] == 3 and counts["/camera/annotations"] == 12
    assert counts["/camera/calibration"] == 1
    assert counts["/phases"] == 2 and counts["/posterior"] == 2
    assert counts["/events"] == 3  # grasp, release, decision
    # the gaps come back as NaN: the formats flag them instead of writing null
    back = read_session_mcap(path)
    assert session.tracker is not None and back.tracker is not None
    assert_same(back.tracker.positions, session.tracker.positions)
    assert session.tactile is not None and back.tactile is not None
    assert_same(back.tactile.pressure_kpa, session.tactile.pressure_kpa)
    assert back.camera is not None
    assert_same(back.camera.center, cam.center)
    assert_same(back.camera.object_corners, cam.object_corners)
    assert back.source["start_time"] == "2026-03-01T10:00:00Z"
    np.testing.assert_allclose(back.tracker.t, session.tracker.t, rtol=0, atol=1e-9)
    first = min(t for times in log_times(path).values() for t in times)
    assert first == parse_start_time("2026-03-01T10:00:00Z")
    phases, posteriors = read_derived(path)
    assert phases == _derived()["phases"] and posteriors == _derived()["posteriors"]


def test_posterior_has_one_plottable_field_per_class(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_session_mcap(make_session(camera=False), path, Derived(**_derived()))
    from mcap.reader import make_reader

    with open(path, "rb") as handle:
        reader = make_reader(handle)
        schema, channel, message = next(iter(reader.iter_messages(topics=["/posterior"])))
    properties = json.loads(schema.data)["properties"]
    assert properties["pick_and_place"]["type"] == "number"
    assert properties["pick_and_lift"]["type"] == "number"
    body = json.loads(message.data)
    assert body["pick_and_place"] == 0.6 and body["label"] == "pick-and-place"
    assert json.loads(channel.metadata["classes"]) == list(CLASSES)


def test_scene_has_the_station_frames_the_object_and_the_path(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_session_mcap(make_session(camera=False), path)
    from mcap.reader import make_reader

    with open(path, "rb") as handle:
        messages = {c.topic: json.loads(m.data)
                    for _, c, m in make_reader(handle).iter_messages(topics=["/tf", "/scene"])
                    if c.topic == "/scene" or m.log_time == 0}
    frames = {t["child_frame_id"] for t in messages["/tf"]["transforms"]}
    assert frames == {"thumb", "index", "middle", "ring", "pinky", "object"}
    assert {t["parent_frame_id"] for t in messages["/tf"]["transforms"]} == {"session"}
    entities = {e["id"]: e for e in messages["/scene"]["entities"]}
    assert entities["object"]["frame_id"] == "object" and entities["object"]["cylinders"]
    path_line = entities["hand_path"]["lines"][0]
    # LINE_STRIP of the finger mean; frame 5 misses a finger and is left out
    assert path_line["type"] == 0 and len(path_line["points"]) == 96
    assert entities["truth_events"]["spheres"][0]["pose"]["position"] == {
        "x": 0.1, "y": 0.2, "z": 0.3}


def test_a_simulated_session_is_valid_foxglove(tmp_path: Path) -> None:
    session = next(iter(simulate_dataset(1, 1, 0)))
    path = tmp_path / "sim.mcap"
    write_session_mcap(session, path)
    counts = check_mcap(path)
    assert {"/tracker", "/tf", "/scene", "/glove", "/tactile"} <= set(counts)


def test_an_imported_traj_log_is_valid_foxglove_with_a_real_date(
    tmp_path: Path, test_data: Path
) -> None:
    traj = test_data / "traj" / "user2_b_jug3.traj"
    session = load_source(traj)[0]
    assert session.source["start_time.from"] == "file modification time"
    path = tmp_path / "traj.mcap"
    write_session_mcap(session, path)
    counts = check_mcap(path)
    assert counts["/tf"] and counts["/scene"] == 1
    times = log_times(path)
    assert min(min(v) for v in times.values()) > Y2000_NS
    # the log was last written when the recording ended
    end_ns = max(times["/tracker"])
    assert abs(end_ns - traj.stat().st_mtime_ns) < 0.02e9


def test_session_json_start_time_dates_the_log_times(tmp_path: Path) -> None:
    from datasets.folder import read_raw_folder, write_raw_folder

    session = with_start_time(make_session(camera=False, nan_tracker=False),
                              parse_start_time("2025-11-02T08:30:00.25+01:00"), "test")
    write_raw_folder(session, tmp_path / "raw")
    doc = json.loads((tmp_path / "raw" / "session.json").read_text())
    assert doc["start_time"] == "2025-11-02T07:30:00.250000Z"
    back = read_raw_folder(tmp_path / "raw")
    assert back.source["start_time.from"] == "session.json"
    assert "start_time" not in back.labels
    path = tmp_path / "raw.mcap"
    write_session_mcap(back, path)
    assert min(log_times(path)["/tracker"]) == parse_start_time("2025-11-02T07:30:00.25Z")


def test_a_bad_start_time_in_session_json_names_the_field(tmp_path: Path) -> None:
    from datasets.errors import DatasetError
    from datasets.folder import read_raw_folder, write_raw_folder

    write_raw_folder(make_session(camera=False, nan_tracker=False), tmp_path / "raw")
    doc_path = tmp_path / "raw" / "session.json"
    doc = json.loads(doc_path.read_text())
    doc["start_time"] = "yesterday"
    doc_path.write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match=r"session.json.*start_time.*ISO 8601"):
        read_raw_folder(tmp_path / "raw")


def test_the_shipped_layout_names_what_the_sessions_hold() -> None:
    layout = json.loads((Path(__file__).resolve().parents[2] / "docs" / "foxglove"
                         / "prehension-layout.json").read_text())
    panels = layout["configById"]
    kinds = {name.split("!")[0] for name in panels}
    assert {"3D", "Image", "Plot", "StateTransitions"} <= kinds
    paths = [p["value"] for panel in panels.values() for p in panel.get("paths", [])]
    topics = set(panels["3D!prehension"]["topics"]) | {panels["Image!prehension"]["imageMode"][
        "imageTopic"]} | set(panels["Image!prehension"]["imageMode"]["annotations"])
    fields = set(posterior_schema([*CLASSES, "place-or-remove", "top", "side"])["properties"])
    for path in paths:
        topic, field = path.split(".", 1)
        topics.add(topic)
        schema = posterior_schema(()) if topic == "/posterior" else TOPIC_SCHEMAS[topic]
        assert field in (fields if topic == "/posterior" else schema["properties"]), path
    assert topics <= set(TOPIC_SCHEMAS), topics - set(TOPIC_SCHEMAS)
