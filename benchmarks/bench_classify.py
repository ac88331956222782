"""Classification speed and training scaling of the recogniser pipeline.

(a) ``classify`` over a folder of simulated MCAP sessions - what the CLI runs
per file: :func:`datasets.mcap_io.read_session_mcap` then
:func:`prehension.pipeline.classify` with a model trained beforehand - against
two references measured in the same run over the same files:

* the mcap library's plain loop, ``for _ in make_reader(f).iter_messages(): pass``
  (no decoding; the acceptance reference, bound :data:`MAX_RATIO`), and
* the same loop plus ``json.loads`` of every message payload.

Each is timed best of :attr:`ClassifyBenchConfig.repeats`, alternating runs so
load on a shared machine hits all alike. "x real time" is the total recorded
duration of the sessions over the classify wall time (bound :data:`MIN_REALTIME`).

(b) ``pipeline.train`` on 10, 100 and 1000 simulated sessions (simulation time
excluded), in seconds and seconds per session, wall and CPU, to show how
training scales.

Run: ``.venv/bin/python -m benchmarks.bench_classify``
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader

from datasets.mcap_io import read_session_mcap, write_session_mcap
from datasets.session import Session
from datasets.synthetic import simulate_dataset
from prehension import pipeline

#: Acceptance bound: read + classify within this factor of the plain mcap loop.
MAX_RATIO = 3.0
#: Acceptance bound: classify at least this many times faster than real time.
MIN_REALTIME = 100.0


@dataclass(frozen=True)
class ClassifyBenchConfig:
    """Sizes and timing of the benchmark.

    subjects : int, default 10; with one trial of each of the 4 (task, grasp)
        pairs this gives 40 files
    trials : int, default 1
    seed : int, default 7
    train_subjects : int, default 6, subjects (x 4 pairs x 2 trials) of the
        model trained beforehand, a seed apart from the classified files
    repeats : int, default 3, best of this many runs
    train_sizes : tuple of int, default (10, 100, 1000), sessions of (b)
    """

    subjects: int = 10
    trials: int = 1
    seed: int = 7
    train_subjects: int = 6
    repeats: int = 3
    train_sizes: tuple[int, ...] = (10, 100, 1000)


@dataclass(frozen=True)
class ClassifyTiming:
    """Best times (s) of the three loops over the same files."""

    files: int
    megabytes: float
    duration_s: float
    plain_s: float
    json_s: float
    classify_s: float
    correct: int
    plain_cpu_s: float
    json_cpu_s: float
    classify_cpu_s: float


def _plain_loop(paths: Sequence[Path]) -> None:
    for path in paths:
        with open(path, "rb") as handle:
            for _schema, _channel, _message in make_reader(handle).iter_messages():
                pass


def _json_loop(paths: Sequence[Path]) -> None:
    for path in paths:
        with open(path, "rb") as handle:
            for _schema, _channel, message in make_reader(handle).iter_messages():
                json.loads(message.data)


def _classify_loop(model: pipeline.Model, paths: Sequence[Path]) -> int:
    correct = 0
    for path in paths:
        session = read_session_mcap(path)
        result = pipeline.classify(model, session, name=path.name)
        correct += result.label == session.labels.get(model.target)
    return correct


def _best_interleaved(functions: Sequence[Callable[[], object]],
                      repeats: int) -> list[tuple[float, float]]:
    """Best (wall, CPU) seconds of each function, alternating runs so that load
    hits all alike; CPU time shows what a shared machine's wall time hides."""
    times: list[list[tuple[float, float]]] = [[] for _ in functions]
    for _ in range(repeats):
        for fn, bucket in zip(functions, times, strict=True):
            start, cpu = time.perf_counter(), time.process_time()
            fn()
            bucket.append((time.perf_counter() - start, time.process_time() - cpu))
    return [(min(w for w, _ in b), min(c for _, c in b)) for b in times]


def _duration(session: Session) -> float:
    t = session.tracker.t  # type: ignore[union-attr]
    return float(t[-1] - t[0])


def write_folder(folder: Path, config: ClassifyBenchConfig) -> list[Path]:
    """Write the simulated sessions to ``folder`` as MCAP files; returns their paths."""
    paths = []
    for i, session in enumerate(simulate_dataset(config.subjects, config.trials, config.seed)):
        path = folder / f"{i:03d}_{session.name}.mcap"
        write_session_mcap(session, path)
        paths.append(path)
    return paths


def time_classify(config: ClassifyBenchConfig = ClassifyBenchConfig()) -> ClassifyTiming:
    """Benchmark (a): read + classify a folder against the mcap loops."""
    model = pipeline.train(list(simulate_dataset(config.train_subjects, 2, config.seed + 1)),
                           "task")
    with tempfile.TemporaryDirectory() as tmp:
        paths = write_folder(Path(tmp), config)
        duration = sum(_duration(read_session_mcap(p)) for p in paths)
        size = sum(p.stat().st_size for p in paths) / 1e6
        correct = _classify_loop(model, paths)
        plain, decoded, ours = _best_interleaved(
            [lambda: _plain_loop(paths), lambda: _json_loop(paths),
             lambda: _classify_loop(model, paths)], config.repeats)
    return ClassifyTiming(len(paths), size, duration, plain[0], decoded[0], ours[0], correct,
                          plain[1], decoded[1], ours[1])


def time_training(sizes: Sequence[int], seed: int = 3) -> list[tuple[int, float, float]]:
    """Benchmark (b): seconds of ``pipeline.train`` on each number of sessions,
    wall and CPU (on a shared machine the CPU time is the steadier figure).

    Sessions are simulated (4 per subject, one per (task, grasp) pair) before
    the clock starts.
    """
    out = []
    for n in sizes:
        subjects = max(1, -(-n // 4))
        sessions = list(simulate_dataset(subjects, 1, seed))[:n]
        start, cpu = time.perf_counter(), time.process_time()
        pipeline.train(sessions, "task")
        out.append((n, time.perf_counter() - start, time.process_time() - cpu))
    return out


def main() -> None:
    """Print both benchmarks as markdown tables."""
    config = ClassifyBenchConfig()
    r = time_classify(config)
    ratio = r.classify_s / r.plain_s
    realtime = r.duration_s / r.classify_s
    print(f"Classify {r.files} simulated MCAP files ({r.megabytes:.1f} MB, "
          f"{r.duration_s:.0f} s recorded), best of {config.repeats}; "
          f"{r.correct}/{r.files} correct (task).\n")
    print("| loop | wall | per file | vs plain loop | CPU | CPU vs plain loop |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for name, wall, cpu in (
        ("mcap iter_messages, no decoding", r.plain_s, r.plain_cpu_s),
        ("mcap iter_messages + json.loads", r.json_s, r.json_cpu_s),
        ("read_session_mcap + pipeline.classify", r.classify_s, r.classify_cpu_s),
    ):
        print(f"| {name} | {wall * 1e3:.0f} ms | {wall / r.files * 1e3:.1f} ms | "
              f"{wall / r.plain_s:.2f} | {cpu * 1e3:.0f} ms | {cpu / r.plain_cpu_s:.2f} |")
    ratio_verdict = "pass" if ratio <= MAX_RATIO else "FAIL"
    rt_verdict = "pass" if realtime >= MIN_REALTIME else "FAIL"
    print(f"\nratio {ratio:.2f} (bound {MAX_RATIO:g}x: {ratio_verdict}); "
          f"{realtime:.0f}x real time (bound {MIN_REALTIME:g}x: {rt_verdict}); "
          f"vs json loop {r.classify_s / r.json_s:.2f}x; on CPU time "
          f"{r.classify_cpu_s / r.plain_cpu_s:.2f}x the plain loop and "
          f"{r.duration_s / r.classify_cpu_s:.0f}x real time\n")
    print("| training sessions | train time | per session | CPU | CPU per session |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for n, seconds, cpu in time_training(config.train_sizes):
        print(f"| {n} | {seconds:.2f} s | {seconds / n * 1e3:.1f} ms | {cpu:.2f} s | "
              f"{cpu / n * 1e3:.1f} ms |")


if __name__ == "__main__":
    main()
