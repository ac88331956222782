"""The loader: every input type, folder expansion, labels and error paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from datasets.errors import DatasetError, LogParseError
from datasets.folder import write_raw_folder
from datasets.liberty import write_liberty_ascii
from datasets.loader import VIDEO_SUFFIXES, find_inputs, load_session, load_sessions, load_source
from datasets.mcap_io import read_session_mcap, write_session_mcap
from datasets.rotations import canonical_quaternion
from datasets.session import Session, TrackerStream
from tests.datasets.traj_files import write_traj


def tracker(rng: np.random.Generator, roles: tuple[str, ...], n: int = 48) -> TrackerStream:
    return TrackerStream(
        np.arange(n) / 240.0,
        rng.uniform(-0.4, 0.4, (n, len(roles), 3)),
        canonical_quaternion(rng.normal(size=(n, len(roles), 4))),
        roles,
    )


@pytest.fixture()
def mixed(tmp_path: Path) -> Path:
    """A dataset folder holding one input of every kind, plus things to skip."""
    rng = np.random.default_rng(7)
    root = tmp_path / "data"
    sub = root / "b_sub"
    sub.mkdir(parents=True)
    write_session_mcap(
        Session("m1", {"task": "pick-and-place"}, tracker(rng, ("wrist",))), root / "m1.mcap"
    )
    write_raw_folder(
        Session(
            "ignored", {"task": "pick-and-lift", "subject": "s01"}, tracker(rng, ("index", "thumb"))
        ),
        sub / "raw_trial",
    )
    n = 20
    write_traj(
        sub / "user2_cup3.traj",
        rng.normal(size=(n, 3)),
        np.broadcast_to(np.eye(3), (n, 3, 3)),
        events=[[0.1, 0.2, 0.3]],
    )
    write_liberty_ascii(tracker(rng, ("wrist",)), root / "single.txt")
    (root / "README.txt").write_text("This dataset holds 4 sessions.\n")
    (root / "clip.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42")
    (root / ".hidden.mcap").write_bytes(b"junk")
    (root / "notes.json").write_text("{}")
    return root


def test_find_inputs_lists_sessions_and_videos_in_path_order(mixed: Path) -> None:
    names = [p.relative_to(mixed).as_posix() for p in find_inputs([mixed])]
    assert names == [
        "b_sub/raw_trial",
        "b_sub/user2_cup3.traj",
        "clip.mp4",
        "m1.mcap",
        "single.txt",
    ]


def test_load_source_on_a_mixed_folder(mixed: Path) -> None:
    sessions = load_source(mixed)
    assert [s.name for s in sessions] == ["raw_trial", "user2_cup3", "m1", "single"]
    raw, traj, mcap, single = sessions
    assert raw.labels == {"task": "pick-and-lift", "subject": "s01"}
    assert raw.tracker is not None and raw.tracker.stations == ("index", "thumb")
    assert traj.tracker is not None and traj.tracker.frame == "file"
    assert traj.labels["subject"] == "user2" and len(traj.truth_events) == 1
    assert mcap.labels == {"task": "pick-and-place"}
    assert single.tracker is not None and single.tracker.stations == ("wrist",)
    assert single.tracker.samples == 48 and single.source["tracker"] == "single.txt"


def test_single_inputs_and_labels(mixed: Path) -> None:
    assert load_source(mixed / "m1.mcap")[0].name == "m1"
    assert load_source(mixed / "b_sub" / "raw_trial")[0].name == "raw_trial"
    sessions = load_sessions(
        [mixed / "m1.mcap", mixed / "clip.mp4", mixed / "b_sub"],
        labels={"task": "override", "grasp": "top"},
    )
    assert [s.name for s in sessions] == ["m1", "raw_trial", "user2_cup3"]
    assert all(s.labels["task"] == "override" and s.labels["grasp"] == "top" for s in sessions)
    assert sessions[1].labels["subject"] == "s01"


def test_mcap_of_a_loaded_session_round_trips(mixed: Path, tmp_path: Path) -> None:
    raw = load_source(mixed / "b_sub" / "raw_trial")[0]
    write_session_mcap(raw, tmp_path / "raw.mcap")
    back = read_session_mcap(tmp_path / "raw.mcap")
    assert back.source == raw.source and back.labels == raw.labels
    assert back.tracker is not None and raw.tracker is not None
    np.testing.assert_array_equal(back.tracker.positions, raw.tracker.positions)


def test_six_station_log_gets_the_spec_layout(tmp_path: Path) -> None:
    roles = ("a", "b", "c", "d", "e", "f")
    write_liberty_ascii(tracker(np.random.default_rng(1), roles), tmp_path / "hand.log")
    (session,) = load_source(tmp_path / "hand.log")
    assert session.tracker is not None
    assert session.tracker.stations == ("thumb", "index", "middle", "ring", "pinky", "object")


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(
        DatasetError,
        match=r"nothing\.mcap: no such file or folder; expected a "
        r"\.mcap file, a raw session folder",
    ):
        load_source(tmp_path / "nothing.mcap")
    with pytest.raises(DatasetError, match=r"gone: no such file or folder"):
        find_inputs([tmp_path / "gone"])


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("model.json", r"model\.json: unknown input type '\.json'; expected a \.mcap file"),
        ("noext", r"noext: unknown input type '\(no suffix\)'"),
        ("x.traj.res", r"x\.traj\.res: ground truth of a \.traj file"),
        (f"clip{VIDEO_SUFFIXES[1]}", r"clip\.avi: a video, not a session"),
    ],
)
def test_unknown_file_types(tmp_path: Path, name: str, message: str) -> None:
    (tmp_path / name).write_text("1 2 3\n")
    with pytest.raises(DatasetError, match=message):
        load_source(tmp_path / name)


def test_bad_files_inside_a_folder_are_reported(tmp_path: Path) -> None:
    (tmp_path / "broken.mcap").write_bytes(b"not an mcap at all")
    with pytest.raises(DatasetError, match=r"broken\.mcap: expected an MCAP session file"):
        load_sessions([tmp_path])
    (tmp_path / "broken.mcap").unlink()
    (tmp_path / "log.txt").write_text("01 0 1.0 2.0 3.0 0 0 0\n01 1 1.0 2.0\n")
    with pytest.raises(LogParseError, match=r"log\.txt:2:"):
        load_sessions([tmp_path])


def test_empty_folder_gives_no_sessions(tmp_path: Path) -> None:
    assert load_sessions([tmp_path]) == []


def test_real_dataset_folder_lists_every_trajectory_and_skips_text(polhemus_dataset: Path) -> None:
    inputs = find_inputs([polhemus_dataset])
    assert len(inputs) == 330 and all(p.suffix == ".traj" for p in inputs)
    assert inputs == sorted(inputs)
    (first,) = load_source(inputs[0])
    assert first.tracker is not None and first.tracker.stations == ("wrist",)


def test_load_sessions_passes_videos_to_the_camera_path_and_reports_progress(
    mixed: Path,
) -> None:
    seen: list[list[str]] = []

    def progress(paths: list[Path]) -> list[Path]:
        seen.append([p.name for p in paths])
        return paths

    def camera(video: Path) -> Session:
        return Session(video.stem, {"task": "from-video"})

    sessions = load_sessions([mixed], videos=camera, progress=progress)
    assert [s.name for s in sessions] == ["raw_trial", "user2_cup3", "clip", "m1", "single"]
    assert seen == [["raw_trial", "user2_cup3.traj", "clip.mp4", "m1.mcap", "single.txt"]]
    assert [s.name for s in load_sessions([mixed])] == ["raw_trial", "user2_cup3", "m1", "single"]
    named = load_sessions([mixed / "m1.mcap", mixed / "b_sub"], named_by_input=True)
    assert [s.name for s in named] == [str(mixed / "m1.mcap"), str(mixed / "b_sub" / "raw_trial"),
                                       str(mixed / "b_sub" / "user2_cup3.traj")]


def test_a_symlinked_sub_folder_counts_its_sessions_once(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    root = tmp_path / "data"
    (root / "real").mkdir(parents=True)
    for name in ("a", "b"):
        write_session_mcap(Session(name, {}, tracker(rng, ("wrist",))),
                           root / "real" / f"{name}.mcap")
    (root / "again").symlink_to(root / "real", target_is_directory=True)
    (root / "real" / "loop").symlink_to(root, target_is_directory=True)  # back to the top
    (root / "c.mcap").symlink_to(root / "real" / "a.mcap")
    found = find_inputs([root])
    # each file once, under the first path that reaches it (sorted: again/ before real/)
    assert [p.relative_to(root).as_posix() for p in found] == ["again/a.mcap", "again/b.mcap"]
    assert len(load_sessions([root, root / "again" / "b.mcap"])) == 2


def test_load_session_takes_one_session_or_names_the_input(mixed: Path) -> None:
    assert load_session(mixed / "m1.mcap").name == "m1"
    with pytest.raises(DatasetError, match=r"b_sub: expected one session \(a \.mcap file.*found 2"):
        load_session(mixed / "b_sub", name="b_sub")
