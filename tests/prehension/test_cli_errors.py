"""Bad input through the CLI: one line on stderr, exit code 1, nothing written (docs/cli.md).

Every reader, each way its file can be wrong, goes through
``prehension import SOURCE -o out.mcap``; the line must name the file, and the
line number where the damage is on one line.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from datasets.folder import write_raw_folder
from datasets.synthetic import simulate_dataset
from tests.datasets.liberty_files import make_binary_folder
from tests.prehension._cli import assert_one_line_error, run


@pytest.fixture(scope="module")
def raw_session(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One simulated session as a raw folder with every device, ASCII and binary Liberty."""
    root = tmp_path_factory.mktemp("raw")
    session = next(simulate_dataset(1, 1, 5))
    write_raw_folder(session, root / "ascii")
    write_raw_folder(session, root / "binary")
    assert session.tracker is not None
    make_binary_folder(root / "binary", session.tracker)
    return {"ascii": root / "ascii", "binary": root / "binary"}


def _lines(path: Path) -> list[bytes]:
    return path.read_bytes().split(b"\n")


def _edit(path: Path, index: int, change: Callable[[bytes], bytes]) -> int:
    """Change line ``index`` (0-based, negative from the end) of ``path``; its 1-based number."""
    lines = _lines(path)
    index = index % len(lines)
    lines[index] = change(lines[index])
    path.write_bytes(b"\n".join(lines))
    return index + 1


def _token(position: int, new: bytes) -> Callable[[bytes], bytes]:
    def change(line: bytes) -> bytes:
        tokens = line.rstrip(b"\r").split()
        tokens[position] = new
        return b" ".join(tokens) + b"\r"

    return change


def _drop_last_token(line: bytes) -> bytes:
    return b" ".join(line.rstrip(b"\r").split()[:-1]) + b"\r"


def _line_index(path: Path, start: bytes) -> int:
    return next(i for i, line in enumerate(_lines(path)) if line.startswith(start))


# Each damage takes the copied folder and returns (file, 1-based line or None).
def liberty_token(folder: Path) -> tuple[str, int | None]:
    return "polhemus.txt", _edit(folder / "polhemus.txt", 9, _token(3, b"abc"))


def liberty_short_row(folder: Path) -> tuple[str, int | None]:
    return "polhemus.txt", _edit(folder / "polhemus.txt", 19, _drop_last_token)


def liberty_truncated_last(folder: Path) -> tuple[str, int | None]:
    # The file ends with CR LF, so the last record is the second-to-last split.
    return "polhemus.txt", _edit(folder / "polhemus.txt", -2, lambda line: line[:12])


def glove_token(folder: Path) -> tuple[str, int | None]:
    return "cyberglove.txt", _edit(folder / "cyberglove.txt", 5, _token(4, b"x7"))


def glove_short_row(folder: Path) -> tuple[str, int | None]:
    return "cyberglove.txt", _edit(folder / "cyberglove.txt", 6, _drop_last_token)


def glove_truncated_last(folder: Path) -> tuple[str, int | None]:
    return "cyberglove.txt", _edit(folder / "cyberglove.txt", -2, lambda line: line[:10])


def tekscan_too_few_rows(folder: Path) -> tuple[str, int | None]:
    path = folder / "tekscan.csv"
    lines = _lines(path)
    frame = _line_index(path, b"Frame 2")
    del lines[frame + 3]
    path.write_bytes(b"\n".join(lines))
    # The frame's 16 rows now end one line early: the blank line is where row 16 was.
    return "tekscan.csv", frame + 1 + 16


def tekscan_unknown_unit(folder: Path) -> tuple[str, int | None]:
    path = folder / "tekscan.csv"
    return "tekscan.csv", _edit(path, _line_index(path, b"UNITS"), lambda _: b"UNITS furlongs\r")


def tekscan_token(folder: Path) -> tuple[str, int | None]:
    path = folder / "tekscan.csv"
    row = _line_index(path, b"Frame 3") + 2
    return "tekscan.csv", _edit(path, row, lambda line: b"0,0,zz," + line.split(b",", 3)[3])


def session_json_broken(folder: Path) -> tuple[str, int | None]:
    # A missing comma is found where the next member starts, one line down.
    line = _edit(folder / "session.json", 3, lambda line: line.rstrip(b","))
    return "session.json", line + 1


def missing_device_file(folder: Path) -> tuple[str, int | None]:
    (folder / "cyberglove.txt").unlink()
    return "session.json", None


def unknown_polhemus_unit(folder: Path) -> tuple[str, int | None]:
    path = folder / "session.json"
    doc = json.loads(path.read_text())
    doc["polhemus"]["units"] = "mm"
    path.write_text(json.dumps(doc))
    return "session.json", None


DAMAGES = [liberty_token, liberty_short_row, liberty_truncated_last, glove_token,
           glove_short_row, glove_truncated_last, tekscan_too_few_rows, tekscan_unknown_unit,
           tekscan_token, session_json_broken, missing_device_file, unknown_polhemus_unit]


@pytest.mark.parametrize("damage", DAMAGES, ids=[d.__name__ for d in DAMAGES])
def test_acceptance_damaged_raw_folder(
    damage: Callable[[Path], tuple[str, int | None]], raw_session: dict[str, Path],
    tmp_path: Path,
) -> None:
    folder = tmp_path / "session"
    shutil.copytree(raw_session["ascii"], folder)
    name, line = damage(folder)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    result = run("import", folder, "-o", out_dir / "out.mcap")
    where = f"{folder / name}:{line}:" if line is not None else str(folder / name)
    message = assert_one_line_error(result, where)
    assert "expected" in message
    assert list(out_dir.iterdir()) == []  # neither out.mcap nor a temporary file


def test_damaged_session_json_field_is_named(
    raw_session: dict[str, Path], tmp_path: Path
) -> None:
    folder = tmp_path / "session"
    shutil.copytree(raw_session["ascii"], folder)
    unknown_polhemus_unit(folder)
    message = assert_one_line_error(run("import", folder, "-o", tmp_path / "o.mcap"),
                                    "polhemus.units")
    assert "in, cm" in message


def test_liberty_binary_truncated_and_bad_header(
    raw_session: dict[str, Path], tmp_path: Path
) -> None:
    for cut in ("truncated", "header"):
        folder = tmp_path / cut
        shutil.copytree(raw_session["binary"], folder)
        log = folder / "polhemus.bin"
        data = log.read_bytes()
        log.write_bytes(data[:-10] if cut == "truncated" else data[:36] + b"QQ" + data[38:])
        result = run("import", folder, "-o", tmp_path / f"{cut}.mcap")
        assert_one_line_error(result, str(log))
        assert not (tmp_path / f"{cut}.mcap").exists()


TRAJ_DAMAGES = {
    # name: (change to the golden text, 1-based line reported)
    "token": (lambda text: text.replace("0.2", "0.2x", 1), 2),
    "short_row": (lambda text: text.replace("0 0 1 0.35", "0 0 1", 1), 8),
    "truncated_last": (lambda text: "\n".join(text.splitlines()[:-2]) + "\n", 13),
}


@pytest.mark.parametrize("kind", sorted(TRAJ_DAMAGES))
def test_acceptance_damaged_traj(kind: str, test_data: Path, tmp_path: Path) -> None:
    change, line = TRAJ_DAMAGES[kind]
    path = tmp_path / "user2_b_jug3.traj"
    path.write_text(change((test_data / "traj" / "user2_b_jug3.traj").read_text()))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    result = run("import", path, "-o", out_dir / "out.mcap")
    assert_one_line_error(result, f"{path}:{line}:")
    assert list(out_dir.iterdir()) == []


def test_damaged_traj_res(test_data: Path, tmp_path: Path) -> None:
    path = tmp_path / "user2_b_jug3.traj"
    shutil.copy(test_data / "traj" / "user2_b_jug3.traj", path)
    Path(f"{path}.res").write_text("0.5 0.6 0.7\n0.5 0.6\n")
    result = run("import", path, "-o", tmp_path / "o.mcap")
    assert_one_line_error(result, f"{path}.res:2:")
    assert not (tmp_path / "o.mcap").exists()


def test_damaged_single_liberty_log(test_data: Path, tmp_path: Path) -> None:
    path = tmp_path / "log.txt"
    lines = (test_data / "liberty" / "frame_position_euler_in.txt").read_bytes().split(b"\n")
    number = next(i for i, line in enumerate(lines) if line[:1].isdigit()) + 1
    lines[number - 1] = lines[number - 1].replace(b".", b"..", 1)
    path.write_bytes(b"\n".join(lines))
    assert_one_line_error(run("import", path, "-o", tmp_path / "o.mcap"), f"{path}:{number}:")
    assert not (tmp_path / "o.mcap").exists()


def test_one_bad_source_among_several_writes_nothing(
    raw_session: dict[str, Path], tmp_path: Path
) -> None:
    good, bad = tmp_path / "good", tmp_path / "bad"
    shutil.copytree(raw_session["ascii"], good)
    shutil.copytree(raw_session["ascii"], bad)
    glove_token(bad)
    out = tmp_path / "out"
    result = run("import", good, bad, "-o", out)
    assert_one_line_error(result, str(bad / "cyberglove.txt"))
    assert not out.exists() or list(out.iterdir()) == []


def test_two_sources_with_one_name_are_refused(test_data: Path, tmp_path: Path) -> None:
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        shutil.copy(test_data / "traj" / "user2_b_jug3.traj", tmp_path / sub)
    out = tmp_path / "out"
    result = run("import", tmp_path / "a" / "user2_b_jug3.traj",
                 tmp_path / "b" / "user2_b_jug3.traj", "-o", out)
    assert_one_line_error(result, "same source name")
    assert not out.exists()


def test_nonexistent_input_is_a_usage_error(tmp_path: Path) -> None:
    # docs/cli.md: a path on the command line that does not exist is a usage error (2).
    missing = tmp_path / "nope"
    commands: list[list[str | Path]] = [
        ["import", missing, "-o", tmp_path / "o.mcap"], ["inspect", missing],
        ["segment", missing], ["train", missing, "--target", "task", "-o", tmp_path / "o.mcap"],
        ["evaluate", missing, "--target", "task"], ["calibrate", missing, "-o", tmp_path / "o"],
        ["track", missing, "-o", tmp_path / "o.mcap"],
        ["generalize", missing, "-o", tmp_path / "o"],
    ]
    for command in commands:
        result = run(*command)
        assert result.exit_code == 2, (command, result.output)
        assert f"{missing}' does not exist" in result.output, result.output
        assert "Traceback" not in result.output
    assert sorted(tmp_path.iterdir()) == []


def test_folds_that_are_not_a_number_are_a_usage_error(tmp_path: Path) -> None:
    for folds in ("abc", "1", "-3"):
        result = run("evaluate", tmp_path, "--target", "task", "--folds", folds)
        assert result.exit_code == 2, result.output
        assert "--folds" in result.output and "number of folds" in result.output


def test_unwritable_output_is_one_line(test_data: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = run("import", test_data / "traj" / "user2_b_jug3.traj", "-o", blocker / "o.mcap")
    assert_one_line_error(result, str(blocker))


def test_not_an_mcap_file_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "junk.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 20)
    assert_one_line_error(run("inspect", path), str(path))


@pytest.mark.parametrize("label", ["task", "=x", "task=", "9lives=x"])
def test_malformed_label_is_a_usage_error(label: str, test_data: Path, tmp_path: Path) -> None:
    result = run("import", test_data / "traj" / "user2_b_jug3.traj", "-o",
                 tmp_path / "o.mcap", "--label", label)
    assert result.exit_code == 2
    assert "--label" in result.stderr and "key=value" in result.stderr
    assert not (tmp_path / "o.mcap").exists()


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    assert run("import", tmp_path).exit_code == 2  # no -o
    assert run("simulate", tmp_path, "--subjects", "0").exit_code == 2
    assert run("no-such-command").exit_code == 2


def test_a_failing_second_write_removes_the_first(test_data: Path, tmp_path: Path) -> None:
    for stem in ("a", "b"):
        shutil.copy(test_data / "traj" / "user2_b_jug3.traj", tmp_path / f"{stem}.traj")
    out = tmp_path / "out"
    (out / "b.mcap").mkdir(parents=True)  # b's target cannot be replaced by a file
    result = run("import", tmp_path / "a.traj", tmp_path / "b.traj", "-o", out)
    assert_one_line_error(result, "b.mcap")
    assert sorted(p.name for p in out.iterdir()) == ["b.mcap"]


def test_segment_a_log_without_a_hand_station_is_one_line(test_data: Path) -> None:
    # Two unnamed Liberty stations: nothing says which one is the hand.
    path = test_data / "liberty" / "frame_position_euler_in.txt"
    message = assert_one_line_error(run("segment", path), str(path))
    assert "wrist or a finger" in message


def test_generalize_a_log_without_a_hand_station_is_one_line(
    test_data: Path, tmp_path: Path
) -> None:
    labelled = tmp_path / "log.mcap"
    source = test_data / "liberty" / "frame_position_euler_in.txt"
    assert run("import", source, "-o", labelled, "--label", "task=pick-and-lift").exit_code == 0
    out = tmp_path / "general.json"
    message = assert_one_line_error(
        run("generalize", labelled, "--target", "task", "-o", out), str(labelled)
    )
    assert "wrist or a finger" in message and "a general trajectory" in message
    assert not out.exists()
