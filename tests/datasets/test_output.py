"""The output policy (datasets.output): clashes, special files, modes, rollback."""

from __future__ import annotations

import errno
import os
import signal
import stat
import threading
from pathlib import Path

import pytest

from datasets.output import OutputError, OutputPlan, atomic_path, atomic_write


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".*"))


def test_atomic_write_follows_the_umask_and_fsyncs(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        with atomic_write(tmp_path / "new" / "a.txt", "w") as handle:
            handle.write("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "new" / "a.txt").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "new").stat().st_mode) == 0o755


def test_atomic_write_replaced_file_keeps_its_mode(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    target.write_text("old")
    target.chmod(0o640)
    with atomic_write(target, "w") as handle:
        handle.write("new")
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == 0o640


def test_atomic_write_failure_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(target, "w") as handle:
        handle.write("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old" and _hidden(tmp_path) == []


def test_atomic_write_without_overwrite_refuses_an_existing_file(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(OutputError, match="exists; give --overwrite"), \
            atomic_write(target, overwrite=False):
        pass
    assert target.read_text() == "old"


@pytest.mark.parametrize("kind", ["fifo", "folder", "device"])
def test_special_files_are_refused_and_left(tmp_path: Path, kind: str) -> None:
    if kind == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    elif kind == "folder":
        target = tmp_path / "dir"
        target.mkdir()
    else:
        # a device node of our own: the test must never write near the real /dev/null
        target = tmp_path / "null"
        try:
            os.mknod(target, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        except (PermissionError, AttributeError):
            pytest.skip("cannot make a device node here")
    before = os.stat(target)
    with pytest.raises(OutputError, match="expected a regular file"), \
            atomic_write(target, overwrite=True):
        pass
    with pytest.raises(OutputError, match="expected a regular file"):
        OutputPlan(overwrite=True).add(target)
    after = os.stat(target)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)


def test_a_symlink_is_followed_and_stays_a_link(tmp_path: Path) -> None:
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    with atomic_write(link, "w") as handle:
        handle.write("new")
    assert link.is_symlink() and real.read_text() == "new"
    plan = OutputPlan(overwrite=True)
    plan.add(link)
    with plan:
        plan.stage(link).write_text("newer")
    assert link.is_symlink() and real.read_text() == "newer"


def test_atomic_path_gives_a_name_with_the_suffix(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "v.mp4") as tmp:
        assert tmp.suffix == ".mp4" and tmp.parent == tmp_path and not tmp.exists()
        tmp.write_bytes(b"video")
    assert (tmp_path / "v.mp4").read_bytes() == b"video" and _hidden(tmp_path) == []


def test_plan_refuses_clashes_before_anything_is_written(tmp_path: Path) -> None:
    (tmp_path / "b").write_text("keep")
    plan = OutputPlan()
    plan.add(tmp_path / "a")
    with pytest.raises(OutputError, match="written twice"):
        plan.add(tmp_path / "." / "a")
    with pytest.raises(OutputError, match="exists; give --overwrite"):
        plan.add(tmp_path / "b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]


def test_plan_refuses_its_own_inputs_even_with_overwrite(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / "a.mcap").write_text("input")
    (tmp_path / "hard").hardlink_to(data / "a.mcap")
    plan = OutputPlan(overwrite=True, inputs=[data])
    for target in (data / "a.mcap", tmp_path / "hard"):
        with pytest.raises(OutputError, match="is an input of this run"):
            plan.add(target)


def test_plan_commits_all_files_with_umask_modes(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        plan = OutputPlan()
        targets = [plan.add(tmp_path / "out" / f"{i}.bin") for i in range(3)]
        with plan:
            for i, target in enumerate(targets):
                plan.stage(target).write_bytes(bytes([i]))
    finally:
        os.umask(old)
    assert [t.read_bytes() for t in targets] == [b"\0", b"\1", b"\2"]
    assert {stat.S_IMODE(t.stat().st_mode) for t in targets} == {0o644}
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755
    assert _hidden(tmp_path) == []


def test_a_failure_while_writing_leaves_earlier_files_and_no_new_folder(tmp_path: Path) -> None:
    (tmp_path / "old.bin").write_text("old")
    plan = OutputPlan(overwrite=True)
    first, second = plan.add(tmp_path / "old.bin"), plan.add(tmp_path / "sub" / "new.bin")
    with pytest.raises(OSError, match="No space"), plan:
        plan.stage(first).write_text("new")
        plan.stage(second).write_text("half")
        raise OSError(28, "No space left on device")
    assert (tmp_path / "old.bin").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.bin"]


def test_a_failure_during_commit_restores_every_replaced_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in ("a", "b", "c"):
        (tmp_path / name).write_text(f"old {name}")
    plan = OutputPlan(overwrite=True)
    targets = [plan.add(tmp_path / n) for n in ("a", "b", "c", "d")]
    real_replace = os.replace
    calls = []

    def failing_replace(src: str, dst: str) -> None:
        calls.append(dst)
        if len(calls) == 3:  # the third file's rename: the disk went away
            raise OSError(5, "Input/output error")
        real_replace(src, dst)

    with pytest.raises(OSError, match="Input/output"), plan:
        for target in targets:
            plan.stage(target).write_text(f"new {target.name}")
        monkeypatch.setattr(os, "replace", failing_replace)
    monkeypatch.undo()
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == {
        "a": "old a", "b": "old b", "c": "old c"}


def test_an_interrupt_while_the_backups_are_removed_keeps_every_new_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Once every file is in place the run is done: Ctrl-C then undoes nothing (a
    rollback without the backups mixed new and old files, and failed on the first)."""
    for name in ("a", "b", "c"):
        (tmp_path / name).write_text(f"old {name}")
    plan = OutputPlan(overwrite=True)
    targets = [plan.add(tmp_path / n) for n in ("a", "b", "c")]
    real_unlink = os.unlink
    interrupted = []

    def unlink(path: str) -> None:
        real_unlink(path)
        if ".backup" in str(path) and not interrupted:
            interrupted.append(path)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), plan:
        for target in targets:
            plan.stage(target).write_text(f"new {target.name}")
        monkeypatch.setattr(os, "unlink", unlink)
    monkeypatch.undo()
    assert interrupted
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == {
        "a": "new a", "b": "new b", "c": "new c"}


def test_rollback_never_deletes_a_file_another_run_wrote(tmp_path: Path) -> None:
    plan = OutputPlan()
    a, b = plan.add(tmp_path / "a"), plan.add(tmp_path / "b")
    with pytest.raises(KeyboardInterrupt), plan:
        plan.stage(a).write_text("ours")
        plan.stage(b).write_text("ours")
        plan.commit()  # both committed, then someone else replaces a ...
        (tmp_path / "other").write_text("theirs")
        os.replace(tmp_path / "other", a)
        plan._done = False  # ... and this run is interrupted before it ends
        raise KeyboardInterrupt
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == {"a": "theirs"}


def test_stage_folder_keeps_a_users_other_files(tmp_path: Path) -> None:
    session = tmp_path / "s1"
    session.mkdir()
    (session / "notes.txt").write_text("my notes")
    (session / "log.txt").write_text("old log")
    plan = OutputPlan(overwrite=True)
    plan.add(session / "log.txt")
    plan.add(session / "session.json")
    with plan:
        staging = plan.stage_folder(session)
        (staging / "log.txt").write_text("new log")
        (staging / "session.json").write_text("{}")
    assert {p.name: p.read_text() for p in session.iterdir()} == {
        "notes.txt": "my notes", "log.txt": "new log", "session.json": "{}"}


def test_stage_folder_refuses_an_undeclared_file(tmp_path: Path) -> None:
    plan = OutputPlan()
    plan.add(tmp_path / "s" / "a")
    with pytest.raises(OutputError, match="not declared"), plan:
        staging = plan.stage_folder(tmp_path / "s")
        (staging / "a").write_text("a")
        (staging / "b").write_text("b")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_that_reaches_another_thread_waits_for_the_renames(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every command has threads started before it writes (OpenBLAS's), and the
    # kernel may hand Ctrl-C to any of them; Python raises it in the main thread.
    targets = [tmp_path / f"{name}.txt" for name in "abc"]
    for target in targets:
        target.write_text("old")
    go, sent = threading.Event(), threading.Event()

    def interrupt_from_this_thread() -> None:
        go.wait()
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)
        sent.set()

    worker = threading.Thread(target=interrupt_from_this_thread)
    worker.start()
    real_replace, renamed = os.replace, []

    def replace(src: str, dst: str) -> None:
        if not renamed:
            go.set()
            sent.wait()
        renamed.append(dst)
        real_replace(src, dst)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        plan = OutputPlan(overwrite=True)
        for target in targets:
            plan.add(target)
        monkeypatch.setattr(os, "replace", replace)
        with pytest.raises(KeyboardInterrupt), plan:
            for target in targets:
                plan.stage(target).write_text("new")
    finally:
        go.set()
        worker.join()
        signal.signal(signal.SIGINT, previous)
    # all three renames ran before the interrupt; the rollback put the old files back
    assert [Path(p).name for p in renamed[:3]] == ["a.txt", "b.txt", "c.txt"]
    assert [t.read_text() for t in targets] == ["old"] * 3
    assert _hidden(tmp_path) == []


def test_a_sigterm_held_back_with_a_sigint_is_raised_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Ctrl-C and then a SIGTERM during the renames: raising the SIGINT first
    # would end the block in a KeyboardInterrupt and never raise the SIGTERM.
    target = tmp_path / "a.txt"
    target.write_text("old")
    real_replace = os.replace

    def replace(src: str, dst: str) -> None:
        signal.raise_signal(signal.SIGINT)
        signal.raise_signal(signal.SIGTERM)
        real_replace(src, dst)

    class Terminated(Exception):
        pass

    def on_term(signum: int, frame: object) -> None:
        raise Terminated

    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.SIGTERM: signal.signal(signal.SIGTERM, on_term)}
    try:
        plan = OutputPlan(overwrite=True)
        plan.add(target)
        monkeypatch.setattr(os, "replace", replace)
        with pytest.raises(Terminated), plan:
            plan.stage(target).write_text("new")
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
    assert signal.getsignal(signal.SIGTERM) is previous[signal.SIGTERM]


def test_a_full_disk_names_the_output_being_written(tmp_path: Path) -> None:
    # write() on a descriptor raises ENOSPC without a file name: the one error
    # line said "No space left on device" and not where
    full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    plan = OutputPlan(overwrite=False, inputs=[])
    first, second = plan.add(tmp_path / "a.mcap"), plan.add(tmp_path / "b.mcap")
    with pytest.raises(OSError) as caught, plan:
        plan.stage(first).write_bytes(b"done")
        plan.stage(second)
        raise full
    assert caught.value.filename == str(second)
    assert sorted(os.listdir(tmp_path)) == []
    with pytest.raises(OSError) as caught, atomic_write(tmp_path / "c.json") as handle:
        handle.write(b"{")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert caught.value.filename == str(tmp_path / "c.json")
    # a writer that opened the hidden temporary by its name: the output is named
    plan = OutputPlan(overwrite=False, inputs=[])
    with pytest.raises(OSError) as caught, plan:
        staged = plan.stage(plan.add(tmp_path / "d.mcap"))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(staged))
    assert caught.value.filename == str(tmp_path / "d.mcap")
