"""Run every benchmark module's ``main()`` in turn, skipping those that are absent.

Each prints its own markdown; this adds a heading and the wall time of each.

Run: ``.venv/bin/python -m benchmarks.run [NAME ...]`` (names such as
``bench_mcap``; default every module of :data:`MODULES`).
"""

from __future__ import annotations

import importlib
import sys
import time

#: The benchmark modules, in the order RESULTS.md lists them.
MODULES = ("bench_startup", "bench_liberty", "bench_mcap", "bench_track", "bench_palm",
           "bench_classify", "bench_online", "bench_methods", "bench_video_recognition",
           "bench_domain")


def run(names: tuple[str, ...] = MODULES) -> None:
    """Import ``benchmarks.<name>`` for each name and call its ``main()``."""
    for name in names:
        print(f"\n## {name}\n", flush=True)
        try:
            module = importlib.import_module(f"benchmarks.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"benchmarks.{name}":
                raise  # the module exists but one of its imports is missing
            print(f"(skipped: benchmarks/{name}.py is absent)", flush=True)
            continue
        start = time.perf_counter()
        module.main()
        print(f"\n({name} took {time.perf_counter() - start:.0f} s)", flush=True)


def main() -> None:
    run(tuple(sys.argv[1:]) or MODULES)


if __name__ == "__main__":
    main()
