"""FasTrak .traj trajectories: golden file, round trip, errors, and the whole real dataset."""

from __future__ import annotations

import math
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from datasets.errors import DatasetError, LogParseError
from datasets.fastrak import read_traj, traj_labels
from datasets.rotations import quaternion_to_matrix
from tests.datasets.traj_files import write_traj

H = math.sqrt(0.5)


def test_golden_traj_and_res(test_data: Path) -> None:
    session = read_traj(test_data / "traj" / "user2_b_jug3.traj")
    assert session.name == "user2_b_jug3"
    assert session.labels == {"subject": "user2", "object": "b_jug", "trial": "3"}
    assert session.source == {
        "tracker": "user2_b_jug3.traj",
        "format": "fastrak-traj",
        "rate_hz": "100",
        "units": "m",
    }
    tracker = session.tracker
    assert tracker is not None
    assert tracker.stations == ("wrist",) and tracker.frame == "file"
    np.testing.assert_allclose(tracker.t, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(
        tracker.position("wrist"), [[0.1, 0.2, 0.3], [0.15, 0.25, 0.35], [-0.5, 1.5e-05, 1.25]]
    )
    # Identity, a quarter turn about z, a half turn about z.
    np.testing.assert_allclose(
        tracker.orientation("wrist"),
        np.array([[1, 0, 0, 0], [H, 0, 0, H], [0, 0, 0, 1]]),
        atol=1e-12,
    )
    assert [e.name for e in session.truth_events] == ["change", "change"]
    assert session.truth_events[1].position == (-0.1, 0.2, 1.3)
    assert all(math.isnan(e.t) for e in session.truth_events)


def test_round_trip_and_name_without_labels(tmp_path: Path) -> None:
    rng = np.random.default_rng(11)
    n = 30
    q = rng.normal(size=(n, 4))
    rotations = quaternion_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    positions = rng.uniform(-1, 2, size=(n, 3))
    path = tmp_path / "recording.traj"
    write_traj(path, positions, rotations, events=[(0.1, 0.2, 0.3)])
    session = read_traj(path)
    assert session.labels == {} and session.name == "recording"
    assert session.tracker is not None
    np.testing.assert_allclose(session.tracker.positions[:, 0], positions, atol=1e-8)
    back = quaternion_to_matrix(session.tracker.orientations[:, 0])
    np.testing.assert_allclose(back, rotations, atol=1e-8)
    assert session.truth_events[0].position == (0.1, 0.2, 0.3)
    # No .res beside the file: no events.
    (tmp_path / "recording.traj.res").unlink()
    assert read_traj(path).truth_events == ()


@pytest.mark.parametrize(
    ("name", "labels"),
    [
        ("user1_cup0.traj", {"subject": "user1", "object": "cup", "trial": "0"}),
        ("user3_spray_can17.traj", {"subject": "user3", "object": "spray_can", "trial": "17"}),
        ("cup0.traj", {}),
        ("user1_cup.traj", {}),
    ],
)
def test_labels_from_names(name: str, labels: dict[str, str]) -> None:
    assert traj_labels(name) == labels


SAMPLE = "1 0 0 0.1\n0 1 0 0.2\n0 0 1 0.3\n0 0 0 1\n\n"


@pytest.mark.parametrize(
    ("text", "line", "match"),
    [
        (SAMPLE + "1 0 0 0.1\n0 1 x 0.2\n", 7, "expected a number, found 'x'"),
        (SAMPLE + "1 0 0 0.1\n0 1 0.2\n", 7, r"4 numbers, not 3"),
        (SAMPLE + "1 0 0 0.1\n0 1 0 0.2\n0 0 1 0.3\n", 8, "complete 4x4 matrix"),  # truncated
        # one line missing in the middle: named where the block is short, not at the end
        (SAMPLE + "1 0 0 0.1\n0 1 0 0.2\n0 0 0 1\n\n" + SAMPLE * 3, 8, "complete 4x4 matrix"),
        (SAMPLE + "1 0 0 0.1\n0 1 0 0.2\n0 0 1 0.3\n0 0 1 1\n", 9, "bottom row 0 0 0 1"),
        (
            SAMPLE.replace("0 0 0 1\n", "0 0 0 1\r\n") + "1 0 0 0.1\r\n0 1 0 0.2\r\n0 0 1 0.3\r\n",
            8,
            "complete",
        ),
    ],
)
def test_errors_name_the_line(tmp_path: Path, text: str, line: int, match: str) -> None:
    path = tmp_path / "user1_cup0.traj"
    path.write_text(text)
    with pytest.raises(LogParseError, match=match) as info:
        read_traj(path)
    assert info.value.line == line and str(path) in str(info.value)


def test_bad_res_and_empty_and_missing(tmp_path: Path) -> None:
    path = tmp_path / "a.traj"
    path.write_text(SAMPLE)
    Path(f"{path}.res").write_text("1 2 3\n4 5\n")
    with pytest.raises(LogParseError, match=r"a\.traj\.res:2: expected a change position") as info:
        read_traj(path)
    assert info.value.line == 2
    path.write_text("")
    with pytest.raises(LogParseError, match="empty file"):
        read_traj(path)
    with pytest.raises(DatasetError, match="no such file"):
        read_traj(tmp_path / "missing.traj")


def test_crlf_and_comments(tmp_path: Path, test_data: Path) -> None:
    source = (test_data / "traj" / "user2_b_jug3.traj").read_text()
    path = tmp_path / "user2_b_jug3.traj"
    path.write_bytes(("# exported\n" + source).replace("\n", "\r\n").encode())
    shutil.copy(test_data / "traj" / "user2_b_jug3.traj.res", tmp_path)
    session = read_traj(path)
    assert session.tracker is not None and session.tracker.samples == 3
    assert len(session.truth_events) == 2


def test_whole_polhemus_dataset(polhemus_dataset: Path) -> None:
    files = sorted(polhemus_dataset.glob("*/*.traj"))
    assert len(files) == 330
    res_lines: dict[str, Counter[int]] = {
        "pick_and_place": Counter(),
        "placements_removals": Counter(),
    }
    for path in files:
        session = read_traj(path)
        tracker = session.tracker
        assert tracker is not None
        lines = path.read_bytes().count(b"\n")
        assert tracker.samples == lines // 5, path
        assert tracker.duration_s == pytest.approx(tracker.samples / 100.0)
        assert set(session.labels) == {"subject", "object", "trial"}
        assert session.labels["subject"] in {"user1", "user2", "user3", "user4"}
        assert np.isfinite(tracker.positions).all()
        np.testing.assert_allclose(np.linalg.norm(tracker.orientations, axis=-1), 1.0)
        res_lines[path.parent.name][len(session.truth_events)] += 1
    # Pick and place moves an object: two changes (where it was, where it went);
    # a placement or a removal is one change.
    assert res_lines == {
        "pick_and_place": Counter({2: 110}),
        "placements_removals": Counter({1: 220}),
    }
    objects = {read_traj(p).labels["object"] for p in files[::10]}
    assert objects <= {"cup", "b_jug", "spray_can", "toolbox"}


def test_a_file_read_in_chunks_is_the_file_read_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A large .traj is parsed a chunk at a time (bounded memory); with chunks of a
    few matrices a 200-sample file reads exactly as in one piece, and damage in a
    late chunk is reported at the same line as in a small file."""
    import datasets.fastrak as fastrak

    rng = np.random.default_rng(4)
    n = 200
    angles = rng.uniform(-np.pi, np.pi, n)
    rotations = np.zeros((n, 3, 3))
    rotations[:, 0, 0] = rotations[:, 1, 1] = np.cos(angles)
    rotations[:, 0, 1], rotations[:, 1, 0] = -np.sin(angles), np.sin(angles)
    rotations[:, 2, 2] = 1.0
    long = tmp_path / "user2_b_jug3.traj"
    write_traj(long, rng.normal(0.0, 0.3, (n, 3)), rotations, [[0.1, 0.2, 0.3]])
    whole = read_traj(long)
    monkeypatch.setattr(fastrak, "CHUNK_BYTES", 300)  # about four matrices a chunk
    chunked = read_traj(long)
    assert whole.tracker is not None and chunked.tracker is not None
    assert chunked.tracker.samples == whole.tracker.samples == n
    np.testing.assert_array_equal(chunked.tracker.positions, whole.tracker.positions)
    np.testing.assert_array_equal(chunked.tracker.orientations, whole.tracker.orientations)
    np.testing.assert_array_equal(chunked.tracker.t, whole.tracker.t)
    assert [e.position for e in chunked.truth_events] == [(0.1, 0.2, 0.3)]
    path = tmp_path / "user1_cup0.traj"
    path.write_text(SAMPLE * 30 + "1 0 0 0.1\n0 1 x 0.2\n")
    with pytest.raises(LogParseError, match="expected a number, found 'x'") as info:
        read_traj(path)
    assert info.value.line == 30 * 5 + 2
