"""Liberty ASCII reader speed against numpy.loadtxt on the same numbers.

Writes a realistic Liberty log (6 stations, 240 Hz, 60 s, frame + position +
euler, CR LF, station tokens ``01`` .. ``06``) and the same numbers as a plain
whitespace table, then times :func:`datasets.liberty.read_liberty_ascii`
(parsing, validation, unit and frame conversion) against
:func:`numpy.loadtxt` (parsing only), best of 5 each, alternating in the same run.

Run as ``.venv/bin/python -m benchmarks.bench_liberty``; prints one markdown
table row with wall and CPU times. The reader parses with loadtxt itself, so
the ratio is what reading the file, checking every record and converting
units, frame and Euler angles add to the parse.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from datasets.liberty import read_liberty_ascii, write_liberty_ascii
from datasets.rotations import canonical_quaternion
from datasets.session import TrackerStream

STATIONS = 6
RATE_HZ = 240.0
DURATION_S = 60.0
REPEATS = 5
SEED = 7


def realistic_stream(rng: np.random.Generator) -> TrackerStream:
    """Smooth hand-like motion: a random walk of positions and orientations."""
    n = int(RATE_HZ * DURATION_S)
    steps = rng.normal(scale=0.002, size=(n, STATIONS, 3))
    positions = 0.3 + np.cumsum(steps, axis=0)
    turns = rng.normal(scale=0.01, size=(n, STATIONS, 4))
    orientations = canonical_quaternion(np.array([1.0, 0.0, 0.0, 0.0]) + np.cumsum(turns, axis=0))
    roles = tuple(f"station{i + 1}" for i in range(STATIONS))
    return TrackerStream(
        t=np.arange(n) / RATE_HZ, positions=positions, orientations=orientations, stations=roles
    )


def best_of_interleaved(
    ours: Callable[[], object], reference: Callable[[], object], repeats: int = REPEATS
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Shortest wall and CPU times of each function over ``repeats`` alternating calls, s.

    Alternating keeps both exposed to the same machine load; CPU time is the
    steadier figure on a shared machine.
    """
    wall = [float("inf"), float("inf")]
    cpu = [float("inf"), float("inf")]
    for _ in range(repeats):
        for i, fn in enumerate((ours, reference)):
            start, start_cpu = time.perf_counter(), time.process_time()
            fn()
            wall[i] = min(wall[i], time.perf_counter() - start)
            cpu[i] = min(cpu[i], time.process_time() - start_cpu)
    return (wall[0], wall[1]), (cpu[0], cpu[1])


def main() -> None:
    rng = np.random.default_rng(SEED)
    stream = realistic_stream(rng)
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "polhemus.txt"
        table = Path(folder) / "table.txt"
        write_liberty_ascii(stream, log, first_frame=123456)
        text = log.read_text()
        # The same numbers without the station token, as loadtxt's reference input.
        plain = "\n".join(line.split(" ", 1)[1] for line in text.splitlines())
        table.write_text(plain + "\n")
        (ours, reference), (ours_cpu, reference_cpu) = best_of_interleaved(
            lambda: read_liberty_ascii(log), lambda: np.loadtxt(table)
        )
        lines = len(text.splitlines())
        size_mb = log.stat().st_size / 1e6
    print(
        "| benchmark | lines | MB | read_liberty_ascii s | numpy.loadtxt s | ratio "
        "| cpu ours s | cpu loadtxt s | cpu ratio |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print(
        f"| liberty ascii {STATIONS}x{RATE_HZ:.0f}Hzx{DURATION_S:.0f}s | {lines} | {size_mb:.1f} "
        f"| {ours:.3f} | {reference:.3f} | {ours / reference:.2f} "
        f"| {ours_cpu:.3f} | {reference_cpu:.3f} | {ours_cpu / reference_cpu:.2f} |"
    )


if __name__ == "__main__":
    main()
