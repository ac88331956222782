"""prehension.parallel: the same results in the same order, whichever workers run them."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from datasets.errors import LogParseError
from prehension import parallel
from prehension.parallel import SchedulerError, Workers, check_scheduler, map_inputs


def _square_slowly(item: int) -> tuple[int, int]:
    # the first items take longest: a pool finishes them last
    time.sleep(0.05 * (4 - item) if item < 4 else 0)
    return item * item, os.getpid()


def _scaled(item: int, factor: int) -> int:
    return item * factor


def _is_none(item: int, shared: object) -> bool:
    return shared is None


def _parse(item: int) -> int:
    if item == 3:
        raise LogParseError("session3.txt", 7, "a station number", "'x'")
    return item


def test_a_pool_returns_the_results_in_input_order_from_several_processes() -> None:
    results = list(map_inputs(_square_slowly, range(8), Workers(jobs=2)))
    assert [r for r, _ in results] == [i * i for i in range(8)]
    pids = {pid for _, pid in results}
    assert len(pids) == 2 and os.getpid() not in pids


def test_jobs_one_runs_in_this_process() -> None:
    results = list(map_inputs(_square_slowly, [5, 6], Workers(jobs=1)))
    assert results == [(25, os.getpid()), (36, os.getpid())]


def test_the_shared_argument_reaches_every_call() -> None:
    assert list(map_inputs(_scaled, [1, 2, 3], Workers(jobs=2), shared=10)) == [10, 20, 30]
    assert list(map_inputs(_scaled, [1, 2, 3], Workers(jobs=1), shared=3)) == [3, 6, 9]
    assert list(map_inputs(_is_none, [1, 2], Workers(jobs=2), shared=None)) == [True, True]


def test_an_input_error_comes_back_with_its_type_message_and_fields() -> None:
    """LogParseError builds its message in __init__: plain pickle cannot rebuild it."""
    with pytest.raises(LogParseError) as caught:
        list(map_inputs(_parse, range(6), Workers(jobs=2)))
    error = caught.value
    assert str(error) == str(LogParseError("session3.txt", 7, "a station number", "'x'"))
    assert error.line == 7


def test_only_a_window_of_inputs_is_taken_ahead_of_the_results() -> None:
    taken: list[int] = []

    def items() -> Iterator[int]:
        for i in range(100):
            taken.append(i)
            yield i

    results = map_inputs(_scaled, items(), Workers(jobs=2), shared=1, window=3)
    assert next(results) == 0
    assert len(taken) <= 4
    results.close()  # the pool stops; nothing is left running
    assert len(taken) <= 5


def test_workers_check_their_arguments() -> None:
    assert Workers(jobs=0).processes >= 1
    with pytest.raises(ValueError, match="jobs: expected 0"):
        Workers(jobs=-1)
    assert check_scheduler("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    for bad in ("127.0.0.1:8786", "tcp://host", "http://h:1"):
        with pytest.raises(ValueError, match="tcp://HOST:PORT"):
            check_scheduler(bad)


def test_a_scheduler_that_does_not_answer_is_one_error(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1)
    # port 9 (discard) on loopback: nothing listens there
    with pytest.raises(SchedulerError, match="tcp://127.0.0.1:9"):
        map_inputs(_scaled, [1], Workers(scheduler="tcp://127.0.0.1:9"), shared=1)


# A script run in its own interpreter: the fork server (and its preload) is started
# once per process, and a hang must fail the test rather than the test session.
_STOP_SCRIPT = '''
import sys, time
from prehension.parallel import Workers, map_inputs

def big(item):
    # results larger than a pipe's buffer: a worker is often mid-write
    time.sleep(0.02 * (item % 3))
    return bytes(8_000_000)

def small(item):
    return item

if __name__ == "__main__":
    if sys.argv[1] == "stop":
        results = map_inputs(big, range(40), Workers(jobs=2))
        try:
            for n, _ in enumerate(results):
                if n == 2:
                    raise KeyboardInterrupt  # Ctrl-C while both workers send results
        except KeyboardInterrupt:
            results.close()  # as the command's frame does when the error leaves it
            print("stopped", flush=True)
    else:
        try:
            print(len(list(map_inputs(small, range(8), Workers(jobs=2),
                                      preload=["interrupter"]))), flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
'''

_INTERRUPTER = '''
import os, signal
# imported by the fork server as the pool starts: a Ctrl-C at that moment
os.kill(os.getppid(), signal.SIGINT)
'''


def _run_script(tmp_path: Path, mode: str) -> subprocess.CompletedProcess[str]:
    (tmp_path / "stop_script.py").write_text(_STOP_SCRIPT)
    (tmp_path / "interrupter.py").write_text(_INTERRUPTER)
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(root)])}
    return subprocess.run([sys.executable, str(tmp_path / "stop_script.py"), mode],
                          capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="signals of a POSIX process group")
def test_a_pool_stopped_while_its_workers_send_results_ends_at_once(tmp_path: Path) -> None:
    # Workers used to be killed half-way through writing a result: the pool's
    # reader then waited for the rest for ever, and so did the interpreter's exit
    done = _run_script(tmp_path, "stop")
    assert done.returncode == 0 and done.stdout.strip() == "stopped"
    assert "leaked" not in done.stderr and "Traceback" not in done.stderr


@pytest.mark.skipif(sys.platform == "win32", reason="signals of a POSIX process group")
def test_a_ctrl_c_while_the_pool_starts_is_not_lost(tmp_path: Path) -> None:
    # SIGINT was ignored while the workers started: the run went on to the end
    done = _run_script(tmp_path, "start")
    assert done.stdout.strip() == "interrupted", done.stdout + done.stderr
    assert "Traceback" not in done.stderr
