"""Raw session folders: round trips through the device formats and every error path."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from datasets.errors import DatasetError, LogParseError, SessionFormatError
from datasets.folder import is_raw_folder, read_raw_folder, write_raw_folder
from datasets.rotations import canonical_quaternion
from datasets.session import (
    Event,
    GloveStream,
    Phase,
    Session,
    TactileStream,
    TrackerStream,
)
from tests.datasets.liberty_files import make_binary_folder

ROLES = ("thumb", "index", "middle", "ring", "pinky", "object")
AREA = 1.61e-5


def make_session(seed: int = 0, *, t0: float = 0.0) -> Session:
    """Tracker, 22-sensor glove and tactile grip with consistent forces and ground truth."""
    rng = np.random.default_rng(seed)
    n = 120
    t = t0 + np.arange(n) / 240.0
    tracker = TrackerStream(t, rng.uniform(-0.5, 0.5, (n, len(ROLES), 3)),
                            canonical_quaternion(rng.normal(size=(n, len(ROLES), 4))), ROLES)
    g = 50
    glove = GloveStream(np.round(0.02 + np.arange(g) / 100.0, 6), rng.integers(0, 256, (g, 22)),
                        tuple(f"s{i}" for i in range(22)))
    pressure = np.round(rng.random((30, 5, 4)) * 90.0, 3)
    pressure[:, 2, 3] = np.nan
    force = np.nansum(pressure, axis=(1, 2)) * 1e3 * AREA
    tactile = TactileStream(t0 + np.arange(30) / 100.0, pressure, force, AREA)
    return Session(
        name="whatever", labels={"subject": "s03", "task": "pick-and-lift", "trial": "4"},
        tracker=tracker, glove=glove, tactile=tactile,
        truth_phases=(Phase("reach", 0.0, 0.2), Phase("lift", 0.2, 0.45)),
        truth_events=(Event("grasp", 0.2, (0.1, -0.2, 0.05)), Event("release", float("nan"))),
        object_position=np.array([0.3, 0.1, 0.0]),
    )


def angle_between(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions, radians."""
    return 2 * np.arccos(np.clip(np.abs((q1 * q2).sum(axis=-1)), 0.0, 1.0))


@pytest.mark.parametrize(("fmt", "units"), [("ascii", "in"), ("binary", "cm")])
def test_round_trip_within_format_precision(tmp_path: Path, fmt: str, units: str) -> None:
    session = make_session()
    folder = tmp_path / "s03_trial4"
    write_raw_folder(session, folder)
    if fmt == "binary":
        assert session.tracker is not None
        make_binary_folder(folder, session.tracker, units=units, first_frame=1234)
    assert is_raw_folder(folder)
    back = read_raw_folder(folder)
    assert back.name == "s03_trial4"
    assert back.labels == session.labels
    assert back.tracker is not None and session.tracker is not None
    assert back.tracker.stations == ROLES and back.tracker.samples == session.tracker.samples
    np.testing.assert_allclose(back.tracker.t, session.tracker.t, atol=1e-9)
    # ASCII keeps 1e-4 in; binary is float32 (about 1e-7 relative).
    np.testing.assert_allclose(back.tracker.positions, session.tracker.positions, atol=5e-6)
    assert angle_between(back.tracker.orientations, session.tracker.orientations).max() < 1e-4
    assert back.glove is not None and session.glove is not None
    np.testing.assert_array_equal(back.glove.raw, session.glove.raw)
    np.testing.assert_allclose(back.glove.t, session.glove.t, atol=1e-6)
    assert back.tactile is not None and session.tactile is not None
    np.testing.assert_allclose(back.tactile.pressure_kpa, session.tactile.pressure_kpa,
                               rtol=1e-8, equal_nan=True)
    np.testing.assert_allclose(back.tactile.total_force_n, session.tactile.total_force_n,
                               rtol=1e-8)
    np.testing.assert_allclose(back.tactile.t, session.tactile.t, atol=1e-9)
    assert back.truth_phases == session.truth_phases
    assert back.truth_events[0] == session.truth_events[0]
    assert np.isnan(back.truth_events[1].t) and back.truth_events[1].position is None
    np.testing.assert_array_equal(back.object_position, session.object_position)
    assert back.source["tracker"] == ("polhemus.txt" if fmt == "ascii" else "polhemus.bin")
    assert back.source["tracker.units"] == units and back.source["glove.sensors"] == "22"


def test_start_offsets_are_recorded_and_restored(tmp_path: Path) -> None:
    session = make_session(1, t0=0.25)
    folder = tmp_path / "late"
    write_raw_folder(session, folder)
    doc = json.loads((folder / "session.json").read_text())
    assert doc["polhemus"]["start_offset_s"] == 0.25
    assert doc["tekscan"]["start_offset_s"] == 0.25
    assert "start_offset_s" not in doc["cyberglove"]  # the glove's times are written as they are
    glove_log = (folder / "cyberglove.txt").read_text().splitlines()
    assert glove_log[1].startswith("0.020000 ")
    # A glove whose own clock started 0.5 s after the session's.
    doc["cyberglove"]["start_offset_s"] = 0.5
    (folder / "session.json").write_text(json.dumps(doc))
    back = read_raw_folder(folder)
    assert back.tracker is not None and back.glove is not None and back.tactile is not None
    np.testing.assert_allclose(back.tracker.t[0], 0.25, atol=1e-12)
    np.testing.assert_allclose(back.glove.t, session.glove.t + 0.5,  # type: ignore[union-attr]
                               atol=1e-6)
    np.testing.assert_allclose(back.tactile.t[0], 0.25, atol=1e-12)


def write_doc(folder: Path, doc: Any, logs: tuple[str, ...] = ("polhemus.txt",)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "session.json").write_text(doc if isinstance(doc, str) else json.dumps(doc))
    for name in logs:
        (folder / name).write_text("01 0 1.0 2.0 3.0 0.0 0.0 0.0\r\n")
    return folder


def test_spec_example_minimal_tracker_and_extra_labels(tmp_path: Path) -> None:
    doc = {"subject": "s03", "trial": 4, "room": "lab2", "gain": 1.5,
           "polhemus": {"file": "polhemus.txt", "stations": {"01": "wrist"}}}
    back = read_raw_folder(write_doc(tmp_path / "one", doc))
    assert back.labels == {"subject": "s03", "trial": "4", "room": "lab2", "gain": "1.5"}
    assert back.tracker is not None and back.tracker.stations == ("wrist",)
    np.testing.assert_allclose(back.tracker.positions[0, 0], [0.0254, -0.0508, -0.0762])
    assert back.glove is None and back.tactile is None and back.truth_phases == ()


def test_missing_session_json(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"empty: expected a raw session folder holding "
                                           r"session\.json"):
        (tmp_path / "empty").mkdir()
        read_raw_folder(tmp_path / "empty")


def test_broken_json_names_line_and_column(tmp_path: Path) -> None:
    folder = write_doc(tmp_path / "b", '{\n  "subject": "s03",\n  "task" "pick"\n}\n')
    with pytest.raises(LogParseError, match=r"session\.json:3: expected JSON \(Expecting ':' "
                                            r"delimiter at column 10\)"):
        read_raw_folder(folder)


@pytest.mark.parametrize(
    ("polhemus", "field", "expected"),
    [
        ({"file": "polhemus.txt", "units": "mm"}, "polhemus.units", "one of in, cm"),
        ({"file": "polhemus.txt", "format": "csv"}, "polhemus.format", "one of ascii, binary"),
        ({"file": "polhemus.txt", "rate_hz": "fast"}, "polhemus.rate_hz", "a positive number"),
        ({"file": "polhemus.txt", "fields": ["frame", "speed"]}, "polhemus.fields",
         "a list of items from"),
        ({"file": "polhemus.txt", "stations": ["thumb"]}, "polhemus.stations",
         "an object of station number to role"),
        ({"file": "polhemus.txt", "frame": "session"}, "polhemus.frame", "one of polhemus"),
        ({"file": "polhemus.txt", "start_offset_s": None}, "polhemus.start_offset_s",
         "a number"),
        ({"file": 3}, "polhemus.file", "a file name"),
        ({"file": "gone.txt"}, "polhemus.file", "an existing file; 'gone.txt' is not in"),
        ("polhemus.txt", "polhemus", "an object"),
    ],
)
def test_wrong_field_is_named(tmp_path: Path, polhemus: Any, field: str, expected: str) -> None:
    folder = write_doc(tmp_path / "w", {"task": "pick", "polhemus": polhemus})
    with pytest.raises(SessionFormatError, match=rf"session\.json: field '{field}': "
                                                 rf"expected {expected}"):
        read_raw_folder(folder)


def test_wrong_glove_and_label_fields(tmp_path: Path) -> None:
    base = {"polhemus": {"file": "polhemus.txt"}}
    folder = write_doc(tmp_path / "g", {**base, "cyberglove": {"file": "cyberglove.txt",
                                                               "sensors": 20}})
    with pytest.raises(SessionFormatError, match=r"'cyberglove\.sensors': expected one of 18, 22"):
        read_raw_folder(folder)
    folder = write_doc(tmp_path / "t", {**base, "tekscan": {"file": "grip.csv"}})
    with pytest.raises(SessionFormatError, match=r"'tekscan\.file': expected an existing file; "
                                                 r"'grip\.csv'"):
        read_raw_folder(folder)
    folder = write_doc(tmp_path / "l", {**base, "task": ["pick"]})
    with pytest.raises(SessionFormatError, match=r"field 'task': expected a string or a number"):
        read_raw_folder(folder)
    folder = write_doc(tmp_path / "tr", {**base, "truth": {"phases": [{"name": "reach"}]}})
    with pytest.raises(SessionFormatError, match=r"'truth\.phases\[0\]'"):
        read_raw_folder(folder)
    folder = write_doc(tmp_path / "tl", {**base, "truth": {"events": 5}})
    with pytest.raises(SessionFormatError, match=r"field 'truth\.events': expected a list"):
        read_raw_folder(folder)


def test_no_tracker(tmp_path: Path) -> None:
    folder = write_doc(tmp_path / "n", {"task": "pick"}, logs=())
    with pytest.raises(SessionFormatError, match=r"field 'polhemus': expected a tracker block"):
        read_raw_folder(folder)


def test_damaged_log_is_reported_by_its_reader(tmp_path: Path) -> None:
    folder = write_doc(tmp_path / "d", {"polhemus": {"file": "polhemus.txt"}})
    (folder / "polhemus.txt").write_text("01 0 1.0 2.0 3.0 0.0 0.0 0.0\r\n01 1 x 2 3 0 0 0\r\n")
    with pytest.raises(LogParseError, match=r"polhemus\.txt:2: expected a number"):
        read_raw_folder(folder)


def test_write_errors_leave_nothing(tmp_path: Path) -> None:
    session = make_session()
    with pytest.raises(DatasetError, match="no tracker samples"):
        write_raw_folder(Session("x", glove=session.glove), tmp_path / "a")
    clash = session.with_labels({"truth": "yes"})
    with pytest.raises(SessionFormatError, match=r"field 'truth': expected a label name"):
        write_raw_folder(clash, tmp_path / "b")
    assert session.glove is not None
    bad_glove = GloveStream(session.glove.t, session.glove.raw + 300, session.glove.sensor_names)
    with pytest.raises(ValueError, match="0..255"):
        write_raw_folder(Session("x", tracker=session.tracker, glove=bad_glove), tmp_path / "c")
    assert list(tmp_path.iterdir()) == []
