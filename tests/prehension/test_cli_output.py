"""Scenarios of the output policy through the CLI (docs/cli.md "Writing", issue 9):
run the command as a careless user would, interrupt it, then look at the folder."""

from __future__ import annotations

import hashlib
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from datasets.mcap_io import read_session_mcap
from tests.datasets.traj_files import write_traj
from tests.prehension._cli import assert_one_line_error, run

# Ctrl-C raises KeyboardInterrupt in the command even when this suite runs with SIGINT
# ignored (as a background job of a script is started), which the child would inherit.
_CLI = [sys.executable, "-c", "import signal; signal.signal(signal.SIGINT, "
        "signal.default_int_handler); from prehension.cli import main; main()"]


def _digests(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _hidden(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob(".*")]


def _trajectories(folder: Path, n: int, samples: int = 400) -> Path:
    """``n`` small wrist trajectories (.traj), each a different smooth path."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    for i in range(n):
        path = np.hstack([0.3 * t, 0.1 * np.sin(3 * t + i), 0.05 * t * t]) + 0.01 * i
        write_traj(folder / f"user{i % 4 + 1}_cup{i}.traj", path,
                   np.tile(np.eye(3), (samples, 1, 1)))
    return folder


@pytest.fixture
def sources(tmp_path: Path) -> Path:
    return _trajectories(tmp_path / "src", 6)


def test_a_second_import_into_the_same_folder_refuses_and_keeps_every_file(
    sources: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    assert run("import", sources, "-o", out).exit_code == 0
    before = _digests(out)
    message = assert_one_line_error(run("import", sources, "-o", out, "--label", "task=x"),
                                    str(out / "user1_cup0.mcap"), "--overwrite")
    assert "nothing was written" in message
    assert _digests(out) == before
    result = run("import", sources, "-o", out, "--label", "task=x", "--overwrite")
    assert result.exit_code == 0, result.output
    assert read_session_mcap(out / "user1_cup0.mcap").labels["task"] == "x"
    assert _hidden(out) == []


def test_two_sources_with_one_name_refuse_before_writing(sources: Path, tmp_path: Path) -> None:
    other = _trajectories(tmp_path / "other", 1)
    out = tmp_path / "out"
    assert_one_line_error(run("import", sources, other, "-o", out), "user1_cup0")
    assert not out.exists()


def test_output_onto_a_fifo_refuses_and_leaves_it(sources: Path, tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    for flags in ((), ("--overwrite",)):
        assert_one_line_error(run("import", sources / "user1_cup0.traj", "-o", fifo, *flags),
                              str(fifo), "FIFO")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_output_through_a_symlink_writes_its_target(sources: Path, tmp_path: Path) -> None:
    real = tmp_path / "real.mcap"
    link = tmp_path / "link.mcap"
    link.symlink_to(real)  # dangling: the target is created
    assert run("import", sources / "user1_cup0.traj", "-o", link).exit_code == 0
    assert link.is_symlink() and read_session_mcap(real).tracker is not None


def test_no_command_writes_over_its_own_input(sources: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert run("import", sources, "-o", out).exit_code == 0
    a, b = out / "user1_cup0.mcap", out / "user2_cup1.mcap"
    before = _digests(out)
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("0 0 0 1 1\n")
    video = tmp_path / "v.mp4"
    video.write_bytes(b"not decoded: the output is checked first")
    for command in (["train", a, b, "--target", "task", "-o", a],
                    ["train", out, "--target", "task", "-o", b],
                    ["calibrate", pairs, "-o", pairs],
                    ["track", video, "--annotate", video],
                    ["import", a, "-o", a]):
        message = assert_one_line_error(run(*command, "--overwrite"), "is an input of this run")
        assert str(command[-1]) in message
    assert _digests(out) == before
    assert pairs.read_text() == "0 0 0 1 1\n"


def test_simulate_raw_keeps_a_users_notes_and_refuses_without_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "d"
    assert run("simulate", out, "--raw", "--subjects", "1", "--trials", "1").exit_code == 0
    folder = next(p for p in out.iterdir() if p.is_dir())
    (folder / "notes.txt").write_text("subject sneezed at 3 s")
    before = _digests(out)
    assert_one_line_error(run("simulate", out, "--raw", "--subjects", "1", "--trials", "1",
                              "--seed", "5"), "session.json", "--overwrite")
    assert _digests(out) == before
    result = run("simulate", out, "--raw", "--subjects", "1", "--trials", "1", "--seed", "5",
                 "--overwrite")
    assert result.exit_code == 0, result.output
    assert (folder / "notes.txt").read_text() == "subject sneezed at 3 s"
    assert _digests(out) != before and _hidden(out) == []


def test_files_and_folders_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        out = tmp_path / "d"
        assert run("simulate", out, "--raw", "--subjects", "1", "--trials", "1").exit_code == 0
        assert run("import", out, "-o", tmp_path / "m").exit_code == 0
    finally:
        os.umask(old)
    for path in [out, *out.rglob("*"), tmp_path / "m", *(tmp_path / "m").iterdir()]:
        expected = 0o755 if path.is_dir() else 0o644
        assert stat.S_IMODE(path.stat().st_mode) == expected, path


def test_a_full_disk_during_a_reimport_keeps_the_earlier_sessions(
    sources: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import datasets.mcap_io as mcap_io

    out = tmp_path / "out"
    assert run("import", sources, "-o", out).exit_code == 0
    (out / "mine.txt").write_text("a file of the user's")
    before = _digests(out)
    real = mcap_io.write_session_mcap
    calls = []

    def disk_fills(session: object, path: Path) -> None:
        calls.append(path)
        if len(calls) == 4:
            Path(path).write_bytes(b"half a sess")
            raise OSError(28, "No space left on device", str(path))
        real(session, path)  # type: ignore[arg-type]

    monkeypatch.setattr(mcap_io, "write_session_mcap", disk_fills)
    assert_one_line_error(run("import", sources, "-o", out, "--overwrite", "--label", "task=x"),
                          "No space left on device")
    assert _digests(out) == before and _hidden(out) == []


def test_ctrl_c_exits_130_and_leaves_nothing(
    sources: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import datasets.mcap_io as mcap_io

    def interrupted(session: object, path: Path) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(mcap_io, "write_session_mcap", interrupted)
    result = run("import", sources, "-o", tmp_path / "out")
    assert result.exit_code == 130
    assert "interrupted" in result.stderr and "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_reimport_keeps_every_earlier_session(
    tmp_path: Path, signum: int, code: int
) -> None:
    sources = _trajectories(tmp_path / "src", 40, samples=1500)
    out = tmp_path / "out"
    assert run("import", sources, "-o", out).exit_code == 0
    before = _digests(out)
    process = subprocess.Popen([*_CLI, "import", str(sources), "-o", str(out), "--overwrite",
                                "--label", "task=changed"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    # wait until the run is writing its temporaries, then interrupt it
    while process.poll() is None and time.monotonic() < deadline:
        if len(_hidden(out)) >= 2:
            process.send_signal(signum)
            break
        time.sleep(0.001)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == code, stderr
    assert b"Traceback" not in stderr
    assert _hidden(out) == []
    after = _digests(out)
    assert after.keys() == before.keys()
    # the interrupt lands before the renames (all old) or after them (all new), never between
    changed = {name for name in after if after[name] != before[name]}
    assert changed in (set(), set(after)), sorted(changed)
    for path in out.iterdir():
        read_session_mcap(path)
